//! The FEM core reused for biomechanics models that are not follicles (issue #10, item 9): a
//! fracture-fixation plate on three screw springs (`models/examples/bone-plate.ron`, and the same
//! plate as a Rust program, `fem-elements/examples/bone_plate.rs`) and a tendon chain with a
//! Kelvin–Voigt segment under a ramp-and-hold stretch (`models/examples/tendon-chain.ron`).
//! Every number is compared with a closed form derived below; SI units throughout.

use clap::Parser;
use fem_core::{Dof, DofKind, Integrator, NodeId};
use fem_model::NoPlugin;
use fem_model::cli::{Cli, run};
use fem_model::dynamics::{Transient, TransientSettings};
use fem_model::results::{reactions, spring_forces};
use fem_model::{BcMethod, Model, Solution};
use integration_tests::{model_path, rel_diff};

/// The example program, compiled here too so that its numbers can be compared with the model
/// file's (its `main` is unused in this crate).
#[path = "../../../fem-elements/examples/bone_plate.rs"]
#[allow(dead_code)]
mod bone_plate_example;

fn load(name: &str) -> Model {
    Model::from_file(model_path(name)).unwrap_or_else(|e| panic!("{name}: {e}"))
}

fn solve(model: &Model, set: &[(&str, f64)], bc: BcMethod) -> Solution {
    let pairs: Vec<(String, f64)> = set.iter().map(|(n, v)| (n.to_string(), *v)).collect();
    model.solve(&model.overrides(&pairs).unwrap(), bc).unwrap()
}

fn param(model: &Model, values: &[f64], name: &str) -> f64 {
    values[model.parameters().index(name).unwrap_or_else(|| panic!("no parameter {name}"))]
}

/// Equation index of DOF "node kind".
fn index(model: &Model, node: &str, kind: DofKind) -> usize {
    let id = model.node_names().iter().position(|n| n == node).unwrap_or_else(|| panic!("no node {node}"));
    model.dof_map().index(Dof::new(NodeId(id), kind)).unwrap_or_else(|| panic!("{node} has no {kind}"))
}

fn force(model: &Model, s: &Solution, spring: &str) -> f64 {
    spring_forces(model, s).into_iter().find(|f| f.name == spring).unwrap_or_else(|| panic!("no {spring}")).force
}

fn follicle(args: &[&str]) {
    let mut argv = vec!["follicle"];
    argv.extend_from_slice(args);
    run::<NoPlugin>(Cli::try_parse_from(argv).unwrap().command).unwrap();
}

// ---------------------------------------------------------------------------------------------
// The bone plate.
//
// A free plate (beam, flexural rigidity EI, length L) on three screws of stiffness k at x = 0,
// L/2 and L, loaded by a transverse force P (signed, +y) at x = L/4. The screw forces are
// S_i = k w(x_i) (the spring force of the model, from the bone to the plate: compression when
// negative); on the plate they act as −S_i.
//
// Statics: S1 + S2 + S3 = P and, about x = 0, S2 L/2 + S3 L = P L/4. Three unknowns, two
// equations: the third is compatibility. Write w(x) = w1 + (w3 − w1) x/L + δ(x), the chord through
// the end screws plus the deflection δ of the plate as a beam simply supported at 0 and L, loaded
// by P at L/4 and −S2 at L/2. For such a beam with a force F at x = a (b = L − a), the deflection
// at x ≥ a is F a (L − x)(L² − a² − (L − x)²)/(6 L EI), at x = a it is F a² b²/(3 L EI), and the
// end slope is θ(0) = F a b (L + b)/(6 L EI) (Gere & Goodno, Mechanics of Materials, App. D). So
//   δ(L/2) = (L³/EI)(11 P/768 − S2/48),
//   δ(L/4) = (L³/EI)(3 P/256 − 11 S2/768)   (the S2 term by Maxwell's reciprocity),
//   δ'(0)  = (L²/EI)(7 P/128 − S2/16).
// Compatibility at the middle screw, w(L/2) = S2/k = (S1 + S3)/(2k) + δ(L/2) with S1 + S3 = P − S2
// and ψ = k L³/EI:
//   S2 (3/2 + ψ/48) = P (1/2 + 11ψ/768)  ⇒  S2 = P (384 + 11ψ)/(1152 + 16ψ),
//   S3 = P/4 − S2/2,  S1 = 3P/4 − S2/2,
//   w(L/4) = S1/k + (S3 − S1)/(4k) + δ(L/4),  θ(0) = (S3 − S1)/(k L) + δ'(0).
// Limits, as independent checks of this algebra: ψ → 0 (rigid plate on equal springs,
// rigid-body statics) gives S = (7/12, 1/3, 1/12) P; ψ → ∞ (rigid supports: the two-span
// continuous beam loaded at the middle of one span) gives (13/32, 11/16, −3/32) P.
// ---------------------------------------------------------------------------------------------

/// The closed form of the plate: screw forces (N), deflections at s1, gap, s2, s3 (m) and θ(0) (rad).
#[derive(Debug, Clone, Copy)]
struct PlateClosedForm {
    s: [f64; 3],
    w: [f64; 4],
    theta0: f64,
}

fn plate_closed_form(ei: f64, l: f64, k: f64, p: f64) -> PlateClosedForm {
    let psi = k * l.powi(3) / ei;
    let s2 = p * (384.0 + 11.0 * psi) / (1152.0 + 16.0 * psi);
    let (s1, s3) = (0.75 * p - s2 / 2.0, 0.25 * p - s2 / 2.0);
    let w_gap = s1 / k + (s3 - s1) / (4.0 * k) + l.powi(3) / ei * (3.0 * p / 256.0 - 11.0 * s2 / 768.0);
    let theta0 = (s3 - s1) / (k * l) + l * l / ei * (7.0 * p / 128.0 - s2 / 16.0);
    PlateClosedForm { s: [s1, s2, s3], w: [s1 / k, w_gap, s2 / k, s3 / k], theta0 }
}

/// (E I in N·m², L in m, P in N) of a solved plate, from the primary parameters (I = b h³/12 of
/// the rectangular section, not the model's derived `second_moment`).
fn plate_values(model: &Model, s: &Solution) -> (f64, f64, f64) {
    let p = |n| param(model, &s.instance.parameters, n);
    (p("E") * p("width") * p("thickness").powi(3) / 12.0, p("length"), p("load"))
}

#[test]
fn plate_closed_form_has_the_rigid_plate_and_rigid_screw_limits() {
    // The algebra above against two textbook results it must reduce to. ψ = 1e-9 and 1e12: the
    // distance to the limit is O(ψ) and O(1/ψ) (coefficients < 1), far below the 1e-6 bound.
    let (ei, l, p) = (7.04, 0.1, 1.0);
    let rigid_plate = plate_closed_form(ei, l, 1e-9 * ei / l.powi(3), p);
    let rigid_screws = plate_closed_form(ei, l, 1e12 * ei / l.powi(3), p);
    for (got, want) in rigid_plate.s.iter().zip([7.0 / 12.0, 1.0 / 3.0, 1.0 / 12.0]) {
        assert!((got - want).abs() < 1e-6, "rigid plate: {got} vs {want}");
    }
    for (got, want) in rigid_screws.s.iter().zip([13.0 / 32.0, 11.0 / 16.0, -3.0 / 32.0]) {
        assert!((got - want).abs() < 1e-6, "rigid screws: {got} vs {want}");
    }
}

#[test]
fn plate_screw_forces_deflections_and_equilibrium_match_the_closed_form() {
    // A sweep of the screw stiffness over four decades (ψ = 1.4 … 1.4e4: from a plate stiffer
    // than its screws to one much softer), with both constraint methods.
    //
    // Tolerances. The Hermite beam is exact for loads at nodes, so with elimination only rounding
    // separates the FE solution from the closed form: errors ≲ 1e-12 of the force scale |P|
    // (observed 2e-14); bound 1e-9. With the penalty method each bone constraint is a spring
    // β = 1e8 k in series with its screw (k → k(1 − 1e-8)), which moves the forces by
    // 1e-8 ψ |dS/dψ| ≤ 1e-9 |P| (ψ |dS2/dψ| = 6528 ψ/(1152 + 16ψ)² |P| ≤ 0.09 |P|; observed 8e-10);
    // bound 1e-8. The bone nodes themselves move by S/β = 1e-8 S/k, which shifts the plate's
    // deflections by 1e-8 of the screw deflections S/k (≤ 1.3 |w(L/4)|): bound 3e-8 of |w(L/4)|.
    // A modelling error (a load at the wrong node, a wrong I) is ≥ 1e-3 |P|.
    let model = load("examples/bone-plate.ron");
    let mut worst = [0.0_f64; 2];
    for k in [1e4, 1e5, 1e6, 1e7, 1e8] {
        for (bc, tol, tol_w) in [(BcMethod::Elimination, 1e-9, 1e-9), (BcMethod::Penalty, 1e-8, 3e-8)] {
            let s = solve(&model, &[("k_screw", k)], bc);
            let (ei, l, p) = plate_values(&model, &s);
            let cf = plate_closed_form(ei, l, k, p);
            let u = &s.solution.displacements;
            for (i, screw) in ["screw1", "screw2", "screw3"].iter().enumerate() {
                let got = force(&model, &s, screw);
                let slot = &mut worst[usize::from(bc == BcMethod::Penalty)];
                *slot = slot.max((got - cf.s[i]).abs() / p.abs());
                assert!((got - cf.s[i]).abs() <= tol * p.abs(), "k = {k:e} {bc:?} {screw}: {got} vs {}", cf.s[i]);
            }
            // Deflections relative to the load point's, their scale (the screws' are ≤ 1.3 times
            // it over this sweep) and never zero (P w(L/4) > 0: the flexibility is positive).
            let w_scale = cf.w[1].abs();
            for (node, want) in ["s1", "gap", "s2", "s3"].iter().zip(cf.w) {
                let got = u[index(&model, node, DofKind::Uy)];
                assert!((got - want).abs() <= tol_w * w_scale, "k = {k:e} {bc:?} w({node}): {got} vs {want}");
            }
            let theta = u[index(&model, "s1", DofKind::Rz)];
            assert!(
                (theta - cf.theta0).abs() <= tol_w * w_scale / l,
                "k = {k:e} {bc:?} θ(0): {theta} vs {}",
                cf.theta0
            );
            // Equilibrium of the whole (plate + screws): the bone reactions balance P in force
            // and in moment about x = 0; rounding only, relative to |P| (and |P| L).
            let r: Vec<f64> = reactions(&model, &s).iter().map(|r| r.value).collect();
            assert!((r.iter().sum::<f64>() + p).abs() <= 1e-9 * p.abs(), "k = {k:e} {bc:?}: ΣF, {r:?}");
            let moment = r[1] * l / 2.0 + r[2] * l + p * l / 4.0;
            assert!(moment.abs() <= 1e-9 * p.abs() * l, "k = {k:e} {bc:?}: ΣM = {moment}");
        }
    }
    eprintln!("plate: worst |S − S_closed| / |P| = {:.1e} (elimination), {:.1e} (penalty)", worst[0], worst[1]);
}

#[test]
fn plate_example_program_agrees_with_the_model_file() {
    // The same equations assembled twice (the RON model and the Rust example), so they agree to
    // rounding: 1e-10 of |P| (the two differ in DOF order and hence in the factorization's
    // rounding, ≲ 1e-12 observed scale).
    let model = load("examples/bone-plate.ron");
    for k in [1e5, 1e6, 1e7] {
        let s = solve(&model, &[("k_screw", k)], BcMethod::Elimination);
        let v = &s.instance.parameters;
        let plate = bone_plate_example::Plate {
            e: param(&model, v, "E"),
            i: param(&model, v, "width") * param(&model, v, "thickness").powi(3) / 12.0,
            length: param(&model, v, "length"),
            k_screw: k,
            load: param(&model, v, "load"),
        };
        let (forces, w_load) = bone_plate_example::solve(&plate);
        for (f, screw) in forces.iter().zip(["screw1", "screw2", "screw3"]) {
            let want = force(&model, &s, screw);
            assert!((f - want).abs() <= 1e-10 * plate.load.abs(), "k = {k:e} {screw}: {f} vs {want}");
        }
        let want = s.solution.displacements[index(&model, "gap", DofKind::Uy)];
        assert!(rel_diff(w_load, want) <= 1e-10, "k = {k:e} w: {w_load} vs {want}");
    }
}

#[test]
fn plate_cli_solve_with_an_override_matches_the_closed_form() {
    // `follicle solve --set k_screw=1e7 --bc elimination --out DIR`: the CLI's solution.json (SI)
    // against the closed form; rounding only, as in the library test (1e-9 |P|).
    let dir = std::env::temp_dir().join(format!("reuse-core-plate-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let path = model_path("examples/bone-plate.ron");
    follicle(&[
        "solve",
        path.to_str().unwrap(),
        "--set",
        "k_screw=1e7",
        "--bc",
        "elimination",
        "--out",
        dir.to_str().unwrap(),
    ]);
    let json: serde_json::Value = serde_json::from_slice(&std::fs::read(dir.join("solution.json")).unwrap()).unwrap();
    let par = |name: &str| json["parameters"][name].as_f64().unwrap_or_else(|| panic!("parameter {name}: {json}"));
    assert_eq!(par("k_screw"), 1e7);
    let p = par("load");
    let cf = plate_closed_form(par("E") * par("width") * par("thickness").powi(3) / 12.0, par("length"), 1e7, p);
    let forces = json["spring_forces"].as_array().unwrap();
    assert_eq!(forces.len(), 3);
    for (f, want) in forces.iter().zip(cf.s) {
        let got = f["force"].as_f64().unwrap();
        assert!((got - want).abs() <= 1e-9 * p.abs(), "{}: {got} vs {want}", f["name"]);
    }
    let _ = std::fs::remove_dir_all(&dir);
}

// ---------------------------------------------------------------------------------------------
// The tendon chain.
//
// Three segments in series along Ux: k1 (bone–n1), k2 with a dashpot c beside it (n1–n2, a
// Kelvin–Voigt element), k3 (n2–muscle); the bone end fixed, the muscle end prescribed to
// δ h(t), h the half-cosine ramp (1 − cos ωt)/2 over [0, T], ω = π/T, then 1.
//
// Static (held stretch): one force F through springs in series, F = k_chain δ with
// 1/k_chain = 1/k1 + 1/k2 + 1/k3; u(n1) = F/k1, u(n2) = F/k1 + F/k2.
//
// Transient: the inner nodes carry no mass, so at every instant each segment carries the same
// force, F = k1 u1 = k2 e + c ė = k3 (δh − u2), e = u2 − u1 the Kelvin–Voigt stretch. Summing the
// stretches, δh = F/k1 + e + F/k3, so F = k_s (δh − e) with k_s = k1 k3/(k1 + k3), and
//   c ė + (k2 + k_s) e = k_s δ h(t),  e(0) = 0:
// a first-order system with the time constant τ = c/(k2 + k_s) (shorter than the element's own
// retardation time c/k2: the series springs let it relax faster). With g = k_s δ/(2c), on [0, T]
//   e = A + B cos ωt + C sin ωt + D e^{−t/τ},
//   A = g τ,  B = −g τ/(1 + ω²τ²),  C = −g ω τ²/(1 + ω²τ²),  D = −(A + B),
// (substitute: A/τ = g; the cos and sin terms balance −g cos ωt; D sets e(0) = 0), and for t ≥ T
//   e = e∞ + (e(T) − e∞) e^{−(t−T)/τ},  e∞ = k_s δ/(k2 + k_s),
// so the force relaxes from its peak to F∞ = k_s (δ − e∞) = k_chain δ with the time constant τ.
//
// The integrator: Newmark average acceleration (β = 1/4, γ = 1/2) enforces C v + K u = f at each
// t_{n+1} with v_{n+1} = 2(u_{n+1} − u_n)/Δt − v_n; on massless DOFs (K̂ = K + 2C/Δt stays
// positive definite, the initial acceleration is 0 and, with γ = 1/2, β = 1/4, never feeds back)
// this is the trapezoidal rule for the ODE above. Its local error is Δt³/12 · e‴(ξ) and its
// amplification factor (1 − Δt/2τ)/(1 + Δt/2τ) has modulus < 1, so the global error in e is at
// most Δt²/12 · Σ_n Δt sup|e‴| ≤ Δt²/12 · [(T + Δt) M_ramp + (τ + Δt) M_hold], with
// M_ramp = (|B| + |C|) ω³ + |D|/τ³ and M_hold = |e(T) − e∞|/τ³; the force error is k_s times it.
// No point mass is needed.
// ---------------------------------------------------------------------------------------------

/// The tendon's closed form at its parameter values.
#[derive(Debug, Clone, Copy)]
struct Tendon {
    k1: f64,
    k2: f64,
    k3: f64,
    c: f64,
    delta: f64,
    ramp: f64,
}

impl Tendon {
    fn from_values(model: &Model, v: &[f64]) -> Self {
        // From the primary parameters: k_i = E A / L_i of a uniform rod, c = τ_kv k2.
        let p = |n| param(model, v, n);
        let ea = p("E_tendon") * p("area");
        let k2 = ea / p("L2");
        Self { k1: ea / p("L1"), k2, k3: ea / p("L3"), c: p("tau_kv") * k2, delta: p("stretch"), ramp: p("ramp") }
    }
    fn k_s(&self) -> f64 {
        self.k1 * self.k3 / (self.k1 + self.k3)
    }
    fn k_chain(&self) -> f64 {
        1.0 / (1.0 / self.k1 + 1.0 / self.k2 + 1.0 / self.k3)
    }
    /// τ = c/(k2 + k_s), in s.
    fn tau(&self) -> f64 {
        self.c / (self.k2 + self.k_s())
    }
    fn h(&self, t: f64) -> f64 {
        if t >= self.ramp { 1.0 } else { 0.5 * (1.0 - (std::f64::consts::PI * t / self.ramp).cos()) }
    }
    /// (A, B, C, D) of the ramp phase, in m.
    fn coefficients(&self) -> (f64, f64, f64, f64) {
        let (tau, w) = (self.tau(), std::f64::consts::PI / self.ramp);
        let g = self.k_s() * self.delta / (2.0 * self.c);
        let den = 1.0 + (w * tau).powi(2);
        let (a, b, c) = (g * tau, -g * tau / den, -g * w * tau * tau / den);
        (a, b, c, -(a + b))
    }
    fn e_inf(&self) -> f64 {
        self.k_s() * self.delta / (self.k2 + self.k_s())
    }
    /// The Kelvin–Voigt stretch e(t), in m.
    fn e(&self, t: f64) -> f64 {
        let (tau, w) = (self.tau(), std::f64::consts::PI / self.ramp);
        let (a, b, c, d) = self.coefficients();
        let ramp_phase = |t: f64| a + b * (w * t).cos() + c * (w * t).sin() + d * (-t / tau).exp();
        if t <= self.ramp {
            ramp_phase(t)
        } else {
            self.e_inf() + (ramp_phase(self.ramp) - self.e_inf()) * (-(t - self.ramp) / tau).exp()
        }
    }
    /// The chain force F(t) = k_s (δ h − e), in N.
    fn force(&self, t: f64) -> f64 {
        self.k_s() * (self.delta * self.h(t) - self.e(t))
    }
    /// The a-priori bound on the trapezoidal rule's force error at step `dt` (s), in N.
    fn force_error_bound(&self, dt: f64) -> f64 {
        let (tau, w) = (self.tau(), std::f64::consts::PI / self.ramp);
        let (_, b, c, d) = self.coefficients();
        let m_ramp = (b.abs() + c.abs()) * w.powi(3) + d.abs() / tau.powi(3);
        let m_hold = (self.e(self.ramp) - self.e_inf()).abs() / tau.powi(3);
        self.k_s() * dt * dt / 12.0 * ((self.ramp + dt) * m_ramp + (tau + dt) * m_hold)
    }
}

#[test]
fn tendon_static_stretch_is_the_series_stiffness_with_one_force_in_every_segment() {
    // Elimination: two free DOFs, rounding only (1e-12). Penalty: each constraint is a spring
    // β = 1e8 k1 in series with the chain, F = δ/(1/k_chain + 2/β), 2 k_chain/β = 4e-9 relative
    // below the ideal; bound 1e-8.
    let model = load("examples/tendon-chain.ron");
    for (bc, tol) in [(BcMethod::Elimination, 1e-12), (BcMethod::Penalty, 1e-8)] {
        let s = solve(&model, &[], bc);
        let t = Tendon::from_values(&model, &s.instance.parameters);
        let f = t.k_chain() * t.delta;
        for seg in ["seg1", "seg2", "seg3"] {
            let got = force(&model, &s, seg);
            assert!(rel_diff(got, f) <= tol, "{bc:?} {seg}: {got} N vs k_chain δ = {f} N");
        }
        let u = &s.solution.displacements;
        let u1 = u[index(&model, "n1", DofKind::Ux)];
        let u2 = u[index(&model, "n2", DofKind::Ux)];
        assert!(rel_diff(u1, f / t.k1) <= tol, "{bc:?} u(n1) = {u1}");
        assert!(rel_diff(u2, f / t.k1 + f / t.k2) <= tol, "{bc:?} u(n2) = {u2}");
        // The bone pulls back with −F, the muscle end with +F.
        let r: Vec<f64> = reactions(&model, &s).iter().map(|r| r.value).collect();
        assert!(rel_diff(-r[0], f) <= tol && rel_diff(r[1], f) <= tol, "{bc:?} reactions {r:?} vs ±{f}");
    }
}

/// Integrates the tendon at step `dt` to `t_end` and returns, per step, (t, F in segment 1,
/// F in the Kelvin–Voigt segment k2 e + c ė, F in segment 3), in s and N.
fn tendon_run(model: &Model, dt: f64, t_end: f64) -> Vec<[f64; 4]> {
    let values = model.evaluate(&[]).unwrap();
    let t = Tendon::from_values(model, &values);
    let settings = TransientSettings { dt, t_end, integrator: Integrator::AverageAcceleration };
    let [i1, i2, im] = ["n1", "n2", "muscle"].map(|n| index(model, n, DofKind::Ux));
    let mut out = Vec::new();
    Transient::try_new(model, &values, settings)
        .unwrap()
        .run_with(|time, u, v, _| {
            let kv = t.k2 * (u[i2] - u[i1]) + t.c * (v[i2] - v[i1]);
            out.push([time, t.k1 * u[i1], kv, t.k3 * (u[im] - u[i2])]);
        })
        .unwrap();
    out
}

#[test]
fn tendon_transient_relaxes_with_the_closed_form_time_constant() {
    let model = load("examples/tendon-chain.ron");
    let t = Tendon::from_values(&model, &model.evaluate(&[]).unwrap());
    let (dt, t_end) = (1e-4, 0.5);
    let run = tendon_run(&model, dt, t_end);
    assert_eq!(run.len(), 5001);
    let f_scale = t.k_s() * t.delta;
    // The whole history against the closed form, within the trapezoidal rule's a-priori bound
    // (≈ 3e-3 N on a peak of ≈ 1.7e3 N) plus rounding (1e-9 of the force scale).
    let bound = t.force_error_bound(dt) + 1e-9 * f_scale;
    let mut worst = 0.0_f64;
    for &[time, f1, fkv, f3] in &run {
        let want = t.force(time);
        worst = worst.max((f1 - want).abs());
        assert!((f1 - want).abs() <= bound, "t = {time} s: F = {f1} N vs closed form {want} N (bound {bound} N)");
        // Massless nodes: every segment carries the same force at every step (the equations are
        // enforced exactly at each t_n; rounding only: 1e-9 of the force scale).
        assert!((fkv - f1).abs() <= 1e-9 * f_scale && (f3 - f1).abs() <= 1e-9 * f_scale, "t = {time}: {f1} {fkv} {f3}");
    }
    eprintln!("tendon: τ = {:.6} s, worst |F − F_closed| = {worst:.3e} N (bound {bound:.3e} N)", t.tau());
    // The relaxation time read off the run between t1 = 50 ms and t2 = 250 ms (both after the
    // ramp): τ_fit = (t2 − t1)/ln((F(t1) − F∞)/(F(t2) − F∞)). A force error ε moves it by at most
    // τ²/(t2 − t1) · (ε/|F(t1) − F∞| + ε/|F(t2) − F∞|) (first order).
    let f_inf = t.k_chain() * t.delta;
    let at = |time: f64| run[(time / dt).round() as usize];
    let (t1, t2) = (0.05, 0.25);
    let (d1, d2) = (at(t1)[1] - f_inf, at(t2)[1] - f_inf);
    let tau_fit = (t2 - t1) / (d1 / d2).ln();
    let tau_tol = t.tau().powi(2) / (t2 - t1) * (bound / d1.abs() + bound / d2.abs());
    assert!((tau_fit - t.tau()).abs() <= tau_tol, "τ_fit = {tau_fit} s vs c/(k2 + k_s) = {} s", t.tau());
    // … which is not the element's own retardation time c/k2 (0.1 s here).
    assert!((tau_fit - t.c / t.k2).abs() > 100.0 * tau_tol);
    // The peak force (reached just before the end of the ramp, where δh stops growing while the
    // dashpot still yields) lies between the held force k_chain δ and the locked-dashpot force
    // k_s δ, and equals the closed form's maximum on the same time grid within the bound.
    let peak = run.iter().map(|r| r[1]).fold(f64::MIN, f64::max);
    let peak_closed = run.iter().map(|r| t.force(r[0])).fold(f64::MIN, f64::max);
    assert!(peak > f_inf && peak < f_scale, "peak {peak} N");
    assert!((peak - peak_closed).abs() <= bound, "peak {peak} N vs closed form {peak_closed} N");
    eprintln!(
        "tendon: k_s δ = {f_scale:.4} N, peak {peak:.4} N, F(T) = {:.4} N, F(t_end) = {:.4} N, F∞ = {f_inf:.4} N, τ_fit = {tau_fit:.6} s",
        t.force(t.ramp),
        run.last().unwrap()[1]
    );
}

#[test]
fn tendon_transient_converges_to_the_closed_form_at_second_order() {
    // Halving Δt must divide the worst error by ≈ 4 (the trapezoidal rule is second order); the
    // closed form is the limit only if it is the solution of the model's equations. The errors
    // (≈ 3.5e-3 and 8.8e-4 N) are far above rounding (≈ 1e-12 N), so the ratio is that of the
    // truncation errors; [3.5, 4.5] leaves room for the higher-order terms (observed 4.00).
    let model = load("examples/tendon-chain.ron");
    let t = Tendon::from_values(&model, &model.evaluate(&[]).unwrap());
    let worst =
        |dt: f64| tendon_run(&model, dt, 0.1).iter().map(|r| (r[1] - t.force(r[0])).abs()).fold(0.0_f64, f64::max);
    let (e1, e2) = (worst(2e-4), worst(1e-4));
    let ratio = e1 / e2;
    eprintln!("tendon: worst force error {e1:.3e} N at Δt = 0.2 ms, {e2:.3e} N at 0.1 ms, ratio {ratio:.3}");
    assert!((3.5..=4.5).contains(&ratio), "errors {e1:.3e} N, {e2:.3e} N: ratio {ratio}");
}

#[test]
fn tendon_cli_transient_writes_the_closed_form_history() {
    // `follicle transient --t-end 0.5 --dt 1e-4 --out DIR`: timeseries.csv (t in s, Ux in m)
    // against the closed form F = k1 u(n1), within the bound of the library test.
    let model = load("examples/tendon-chain.ron");
    let t = Tendon::from_values(&model, &model.evaluate(&[]).unwrap());
    let dir = std::env::temp_dir().join(format!("reuse-core-tendon-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let path = model_path("examples/tendon-chain.ron");
    follicle(&["transient", path.to_str().unwrap(), "--t-end", "0.5", "--dt", "1e-4", "--out", dir.to_str().unwrap()]);
    let text = std::fs::read_to_string(dir.join("timeseries.csv")).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    assert_eq!(header[0], "t_s");
    let col = header.iter().position(|h| h.contains("_n1_Ux_m")).unwrap_or_else(|| panic!("{header:?}"));
    let bound = t.force_error_bound(1e-4) + 1e-9 * t.k_s() * t.delta;
    let mut rows = 0;
    for line in lines {
        let v: Vec<f64> = line.split(',').map(|x| x.parse().unwrap()).collect();
        let (time, f) = (v[0], t.k1 * v[col]);
        assert!((f - t.force(time)).abs() <= bound, "t = {time} s: {f} N vs {} N", t.force(time));
        rows += 1;
    }
    assert_eq!(rows, 5001);
    let _ = std::fs::remove_dir_all(&dir);
}
