//! Closed-form checks of the dynamics pipeline: element mass and damping matrices, modal analysis
//! (`fem_core::try_modes`) and Newmark / HHT-α integration (`fem_core::TransientSolver`).

use std::f64::consts::PI;

use fem_core::{
    Assembler, Dof, DofKind, DofMap, Element, Excitation, Integrator, MassLumping, MatrixKind, NodeId, TimeFunction,
    TransientSolver, try_modes,
};
use fem_elements::{Dashpot, EulerBernoulliBeam, PointMass, Spring};

fn uy(n: usize) -> Dof {
    Dof::new(NodeId(n), DofKind::Uy)
}
fn rz(n: usize) -> Dof {
    Dof::new(NodeId(n), DofKind::Rz)
}

/// Everything of an assembled model the analyses need.
struct System {
    map: DofMap,
    asm: Assembler,
    k: Vec<f64>,
    m: Vec<f64>,
    c: Vec<f64>,
}

fn assemble<E: Element>(elements: &[E], lumping: MassLumping) -> System {
    let map = DofMap::from_elements(elements);
    let asm = Assembler::try_new(&map, elements).unwrap();
    let k = asm.assemble(elements, MatrixKind::Stiffness).unwrap();
    let m = asm.assemble(elements, MatrixKind::Mass(lumping)).unwrap();
    let c = asm.assemble(elements, MatrixKind::Damping).unwrap();
    System { map, asm, k, m, c }
}

/// A steel-like cantilever (E = 200 GPa, 10 mm × 10 mm section, ρ = 7800 kg/m³, L = 1 m).
const E: f64 = 200e9;
const I: f64 = 1e-2 * 1e-2 * 1e-2 * 1e-2 / 12.0;
const MU: f64 = 7800.0 * 1e-4;
const L: f64 = 1.0;

fn cantilever(n: usize) -> Vec<EulerBernoulliBeam> {
    (0..n)
        .map(|i| {
            EulerBernoulliBeam::try_new(NodeId(i), NodeId(i + 1), L / n as f64, E, I)
                .unwrap()
                .try_with_mass_per_length(MU)
                .unwrap()
        })
        .collect()
}

/// (βₙL)² √(EI/(ρA L⁴)) / 2π for the clamped-free Euler–Bernoulli beam (e.g. Blevins, *Formulas
/// for natural frequency and mode shape*, 1979, Table 8-1).
fn cantilever_exact_hz(mode: usize) -> f64 {
    let beta_l = [1.875_104_068_711_96, 4.694_091_132_974_17, 7.854_757_438_237_61][mode];
    beta_l * beta_l * (E * I / (MU * L.powi(4))).sqrt() / (2.0 * PI)
}

#[test]
fn cantilever_frequencies_match_the_euler_bernoulli_closed_form() {
    // The issue asks for 0.5 %; 20 consistent-mass Hermite elements are far better (the error
    // falls as h⁴), so the test also bounds it at 1e-4 to catch a wrong mass matrix coefficient.
    let beams = cantilever(20);
    let s = assemble(&beams, MassLumping::Consistent);
    let modes = try_modes(&s.map, s.asm.pattern(), &[uy(0), rz(0)], &s.k, &s.m, 3).unwrap();
    for j in 0..3 {
        let err = (modes.frequencies_hz[j] / cantilever_exact_hz(j) - 1.0).abs();
        eprintln!("consistent mode {}: {:.6} Hz, rel. error {err:.3e}", j + 1, modes.frequencies_hz[j]);
        assert!(err < 1e-4, "mode {}: relative error {err:.3e}", j + 1);
    }
    // M-orthonormality: φᵢᵀ M φⱼ = δᵢⱼ to rounding (1e-10 covers the O(n³) reduction).
    let p = s.asm.pattern();
    let mut mphi = vec![0.0; s.map.len()];
    for i in 0..3 {
        p.mul_vec_into(&s.m, &modes.shapes[i], &mut mphi);
        for j in 0..3 {
            let dot: f64 = modes.shapes[j].iter().zip(&mphi).map(|(a, b)| a * b).sum();
            let expected = if i == j { 1.0 } else { 0.0 };
            assert!((dot - expected).abs() < 1e-10, "φ{i}ᵀ M φ{j} = {dot}");
        }
    }
    // The clamped DOFs do not move.
    assert_eq!(modes.shapes[0][s.map.index(uy(0)).unwrap()], 0.0);
}

#[test]
fn lumped_mass_cantilever_condenses_the_massless_rotations() {
    // Lumped mass: rotations are massless and condensed out statically. The lumped matrix
    // converges as h², so with 40 elements the first three modes are within the 0.5 %.
    let beams = cantilever(40);
    let s = assemble(&beams, MassLumping::Lumped);
    let modes = try_modes(&s.map, s.asm.pattern(), &[uy(0), rz(0)], &s.k, &s.m, 3).unwrap();
    assert_eq!(modes.massless.len(), 40, "one rotation per free node");
    for j in 0..3 {
        let err = (modes.frequencies_hz[j] / cantilever_exact_hz(j) - 1.0).abs();
        eprintln!("lumped mode {}: rel. error {err:.3e}", j + 1);
        assert!(err < 5e-3, "mode {}: relative error {err:.3e}", j + 1);
    }
}

/// A mass m on a spring k and a dashpot c to a fixed node 0: node 1 carries the mass.
fn oscillator(m: f64, k: f64, c: f64) -> (Vec<Box<dyn Element>>, Vec<Dof>) {
    let elements: Vec<Box<dyn Element>> = vec![
        Box::new(Spring::try_new(uy(0), uy(1), k).unwrap()),
        Box::new(Dashpot::try_new(uy(0), uy(1), c).unwrap()),
        Box::new(PointMass::try_new(NodeId(1), m, 0.0).unwrap()),
    ];
    (elements, vec![uy(0)])
}

/// Runs the oscillator and returns (t, u) of node 1.
fn run_oscillator(
    params: (f64, f64, f64),
    integrator: Integrator,
    dt: f64,
    t_end: f64,
    u0: f64,
    force: f64,
) -> Vec<(f64, f64)> {
    let (elements, fixed) = oscillator(params.0, params.1, params.2);
    let s = assemble(&elements, MassLumping::Consistent);
    let mut solver =
        TransientSolver::try_new(&s.map, s.asm.pattern(), &fixed, &s.k, &s.m, &s.c, integrator, dt).unwrap();
    let i = s.map.index(uy(1)).unwrap();
    let mut u_init = vec![0.0; 2];
    u_init[i] = u0;
    let exc = Excitation {
        forces: vec![(i, force, TimeFunction::Constant)],
        prescribed: vec![(0.0, TimeFunction::Constant)],
    };
    let mut out = Vec::new();
    solver.run(&exc, &u_init, &[0.0; 2], t_end, |t, u, _, _| out.push((t, u[i]))).unwrap();
    out
}

#[test]
fn damped_oscillator_free_and_step_responses_match_closed_forms() {
    // m = 2 kg, k = 800 N/m (ω = 20 rad/s), ζ = 0.05 (c = 2ζ√(km) = 4 N·s/m).
    let (m, k, zeta): (f64, f64, f64) = (2.0, 800.0, 0.05);
    let w = (k / m).sqrt();
    let c = 2.0 * zeta * (k * m).sqrt();
    let wd = w * (1.0 - zeta * zeta).sqrt();
    let period = 2.0 * PI / w;
    let dt = period / 2000.0;
    // Newmark's period error is (ωΔt)²/12 ≈ 8e-7 per radian; over 5 periods (31 rad) the phase
    // error is ~3e-5 rad, so 1e-4 of the amplitude bounds the error with margin.
    let tol = 1e-4;
    let u0 = 1e-3;
    for (t, u) in run_oscillator((m, k, c), Integrator::AverageAcceleration, dt, 5.0 * period, u0, 0.0) {
        let exact = u0 * (-zeta * w * t).exp() * ((wd * t).cos() + zeta * w / wd * (wd * t).sin());
        assert!((u - exact).abs() < tol * u0, "free response at t = {t}: {u} vs {exact}");
    }
    let f = 3.0;
    let u_static = f / k;
    let mut max_err = 0.0_f64;
    for (t, u) in run_oscillator((m, k, c), Integrator::AverageAcceleration, dt, 5.0 * period, 0.0, f) {
        let exact = u_static
            * (1.0 - (-zeta * w * t).exp() * ((wd * t).cos() + zeta / (1.0 - zeta * zeta).sqrt() * (wd * t).sin()));
        max_err = max_err.max((u - exact).abs() / u_static);
    }
    eprintln!("step response: max error {max_err:.3e} of F/k");
    assert!(max_err < tol, "step response error {max_err:.3e}");
    // HHT-α is second-order accurate too: 4× smaller step → about 16× smaller error.
    let err_of = |dt: f64| {
        run_oscillator((m, k, c), Integrator::Hht { alpha: 0.1 }, dt, 2.0 * period, 0.0, f)
            .into_iter()
            .map(|(t, u)| {
                let exact = u_static
                    * (1.0
                        - (-zeta * w * t).exp()
                            * ((wd * t).cos() + zeta / (1.0 - zeta * zeta).sqrt() * (wd * t).sin()));
                (u - exact).abs()
            })
            .fold(0.0, f64::max)
    };
    let (e1, e2) = (err_of(period / 100.0), err_of(period / 400.0));
    eprintln!("HHT α = 0.1: errors {e1:.3e}, {e2:.3e}, ratio {:.2}", e1 / e2);
    assert!(e1 / e2 > 12.0 && e1 / e2 < 20.0, "order of HHT: ratio {}", e1 / e2);
}

/// Kinetic plus strain energy ½vᵀMv + ½uᵀKu, in J.
fn energy(s: &System, u: &[f64], v: &[f64]) -> f64 {
    let p = s.asm.pattern();
    let mut tmp = vec![0.0; u.len()];
    p.mul_vec_into(&s.k, u, &mut tmp);
    let strain: f64 = u.iter().zip(&tmp).map(|(a, b)| a * b).sum();
    p.mul_vec_into(&s.m, v, &mut tmp);
    let kinetic: f64 = v.iter().zip(&tmp).map(|(a, b)| a * b).sum();
    0.5 * (strain + kinetic)
}

#[test]
fn undamped_newmark_conserves_energy_and_hht_dissipates_it() {
    // Free vibration of the cantilever released from a tip-deflected state (a static tip-load
    // shape, u = P x²(3L − x)/6EI, θ = P x(2L − x)/2EI). The trapezoidal rule conserves
    // ½vᵀMv + ½uᵀKu exactly in exact arithmetic; 1e4 steps of rounding stay far below 1e-9.
    let n = 10;
    let beams = cantilever(n);
    let s = assemble(&beams, MassLumping::Consistent);
    let mut u0 = vec![0.0; s.map.len()];
    let p = 1.0;
    for node in 0..=n {
        let x = L * node as f64 / n as f64;
        u0[s.map.index(uy(node)).unwrap()] = p * x * x * (3.0 * L - x) / (6.0 * E * I);
        u0[s.map.index(rz(node)).unwrap()] = p * x * (2.0 * L - x) / (2.0 * E * I);
    }
    let first_period = 1.0 / cantilever_exact_hz(0);
    let dt = first_period / 200.0;
    let exc = Excitation { forces: vec![], prescribed: vec![(0.0, TimeFunction::Constant); 2] };
    let e0 = energy(&s, &u0, &vec![0.0; s.map.len()]);
    for (integrator, conserves) in [(Integrator::AverageAcceleration, true), (Integrator::Hht { alpha: 0.1 }, false)] {
        let mut solver =
            TransientSolver::try_new(&s.map, s.asm.pattern(), &[uy(0), rz(0)], &s.k, &s.m, &s.c, integrator, dt)
                .unwrap();
        let mut max_drift = 0.0_f64;
        let mut last = e0;
        let mut max_ratio = f64::NEG_INFINITY;
        let steps = solver
            .run(&exc, &u0, &vec![0.0; s.map.len()], 1e4 * dt, |_, u, v, _| {
                let e = energy(&s, u, v);
                max_ratio = max_ratio.max(e / e0);
                last = e;
                max_drift = max_drift.max((last / e0 - 1.0).abs());
            })
            .unwrap();
        assert_eq!(steps, 10_000);
        eprintln!(
            "{integrator:?}: max |E/E0 − 1| = {max_drift:.3e}, max E/E0 = {max_ratio:.8}, final E/E0 = {:.6}",
            last / e0
        );
        if conserves {
            assert!(max_drift < 1e-9, "energy drift {max_drift:.3e}");
        } else {
            // HHT-α dissipates a modified energy; the plain ½vᵀMv + ½uᵀKu may wiggle by O(αΔt)
            // from step to step but never rises above E0 (stability), and it has measurably
            // dropped (mostly mode 1 at ωΔt = 2π/200 is damped slowly: ~1 % here).
            assert!(max_ratio <= 1.0 + 1e-12, "HHT energy rose to {max_ratio} E0");
            assert!(last < (1.0 - 1e-3) * e0, "HHT must dissipate: E/E0 = {}", last / e0);
        }
    }
}

#[test]
fn prescribed_base_motion_equals_the_relative_coordinate_formulation() {
    // A cantilever whose clamp translates as u_g(t) = U sin Ωt. In relative coordinates
    // w = u − r u_g (r the rigid translation), M ẅ + K w = −M r ü_g = M r U Ω² sin Ωt on the
    // fixed cantilever. This checks the mass coupling −M_fp ü_p of prescribed motion.
    let n = 8;
    let beams = cantilever(n);
    let s = assemble(&beams, MassLumping::Consistent);
    let nd = s.map.len();
    let f1 = cantilever_exact_hz(0);
    let (amp, freq) = (1e-3, 0.3 * f1);
    let dt = 1.0 / (f1 * 400.0);
    let t_end = 2.0 / f1;
    let mut r = vec![0.0; nd];
    for node in 0..=n {
        r[s.map.index(uy(node)).unwrap()] = 1.0;
    }
    let mut mr = vec![0.0; nd];
    s.asm.pattern().mul_vec_into(&s.m, &r, &mut mr);
    let omega = 2.0 * PI * freq;
    let sine = TimeFunction::Sine { frequency: freq, phase: 0.0 };
    let fixed = [uy(0), rz(0)];
    let run = |exc: &Excitation| {
        let mut solver = TransientSolver::try_new(
            &s.map,
            s.asm.pattern(),
            &fixed,
            &s.k,
            &s.m,
            &s.c,
            Integrator::AverageAcceleration,
            dt,
        )
        .unwrap();
        let tip = s.map.index(uy(n)).unwrap();
        let mut out = Vec::new();
        // The base moves with velocity UΩ at t = 0; start the structure moving rigidly with it.
        let v0: Vec<f64> = r.iter().map(|ri| ri * amp * omega).collect();
        let relative = exc.prescribed[0].0 == 0.0;
        let v0 = if relative { vec![0.0; nd] } else { v0 };
        solver.run(exc, &vec![0.0; nd], &v0, t_end, |t, u, _, _| out.push((t, u[tip]))).unwrap();
        out
    };
    let absolute = run(&Excitation { forces: vec![], prescribed: vec![(amp, sine), (0.0, TimeFunction::Constant)] });
    let relative = run(&Excitation {
        forces: (0..nd).filter(|&i| mr[i] != 0.0).map(|i| (i, mr[i] * amp * omega * omega, sine)).collect(),
        prescribed: vec![(0.0, TimeFunction::Constant); 2],
    });
    let peak = relative.iter().fold(0.0_f64, |m, (_, w)| m.max(w.abs()));
    let mut max_err = 0.0_f64;
    for ((t, u), (_, w)) in absolute.iter().zip(&relative) {
        let ug = amp * (omega * t).sin();
        max_err = max_err.max((u - ug - w).abs());
    }
    eprintln!("base motion: max |u − u_g − w| = {max_err:.3e} m, peak w = {peak:.3e} m");
    // The two runs differ only by Newmark's O((ΩΔt)²) error in integrating the rigid motion r u_g,
    // (2π·0.3/400)² ≈ 2e-5 of U; 1e-3 of the relative peak leaves a safe margin.
    assert!(max_err < 1e-3 * peak.max(amp * 1e-2), "error {max_err:.3e}");
}

#[test]
fn bad_time_steps_and_negative_masses_are_rejected() {
    let (elements, fixed) = oscillator(1.0, 1.0, 0.0);
    let s = assemble(&elements, MassLumping::Consistent);
    for dt in [0.0, -1e-3, f64::NAN] {
        let e = TransientSolver::try_new(
            &s.map,
            s.asm.pattern(),
            &fixed,
            &s.k,
            &s.m,
            &s.c,
            Integrator::AverageAcceleration,
            dt,
        )
        .unwrap_err();
        assert!(e.to_string().contains("time step"), "{e}");
    }
    let mut solver = TransientSolver::try_new(
        &s.map,
        s.asm.pattern(),
        &fixed,
        &s.k,
        &s.m,
        &s.c,
        Integrator::AverageAcceleration,
        0.1,
    )
    .unwrap();
    let exc = Excitation { forces: vec![], prescribed: vec![(0.0, TimeFunction::Constant)] };
    let e = solver.run(&exc, &[0.0; 2], &[0.0; 2], 0.05, |_, _, _, _| {}).unwrap_err();
    assert!(e.to_string().contains("end time"), "{e}");
    let negative: Vec<f64> = s.m.iter().map(|v| -v).collect();
    let e = TransientSolver::try_new(
        &s.map,
        s.asm.pattern(),
        &fixed,
        &s.k,
        &negative,
        &s.c,
        Integrator::AverageAcceleration,
        0.1,
    )
    .unwrap_err();
    assert!(e.to_string().contains("negative"), "{e}");
    let e = TransientSolver::try_new(
        &s.map,
        s.asm.pattern(),
        &fixed,
        &s.k,
        &s.m,
        &s.c,
        Integrator::Hht { alpha: 0.5 },
        0.1,
    )
    .unwrap_err();
    assert!(e.to_string().contains("HHT"), "{e}");
    assert!(PointMass::try_new(NodeId(1), -1.0, 0.0).unwrap_err().to_string().contains(">= 0"));
    assert!(Dashpot::try_new(uy(0), uy(1), -2.0).is_err());
}

/// A clamped cantilever of `n` consistent-mass elements whose tip node is numbered second
/// (`tip_second`: node ids 0, 2, 3, …, n, 1 along the beam), so that the DOF numbering couples the
/// first rows to the last, as a model file listing the tip early does; else in order.
fn cantilever_numbered(n: usize, tip_second: bool) -> Vec<EulerBernoulliBeam> {
    let id = |i: usize| {
        if !tip_second || i == 0 {
            i
        } else if i == n {
            1
        } else {
            i + 1
        }
    };
    (0..n)
        .map(|i| {
            EulerBernoulliBeam::try_new(NodeId(id(i)), NodeId(id(i + 1)), L / n as f64, E, I)
                .unwrap()
                .try_with_mass_per_length(MU)
                .unwrap()
        })
        .collect()
}

#[test]
fn cantilever_frequencies_do_not_depend_on_the_node_order() {
    // Before the shift-invert reduction, 90 elements with the tip numbered second gave mode 1 =
    // 0 Hz, 70 gave 3e-4 off, 100 an "indefinite" K. Tolerances on f/f_exact − 1 for mode j:
    // - discretisation: the Hermite element's eigenvalue error is (β_j h)⁴/720 to leading order
    //   (half of it on f); the bound allows twice the leading term on f, (β_j h)⁴/720;
    // - rounding: the assembled f64 entries alone move ω²₁ by ~ε/ρ with ρ ≈ 0.5 N⁻⁴ the scaled
    //   softest eigenvalue (see fem_core's mechanism documentation), so 4 ε N⁴ (5e-7 at N = 150,
    //   6e-8 at 90) bounds it, and bounds the difference between the two numberings too.
    let beta_l = [1.875_104_068_711_96, 4.694_091_132_974_17, 7.854_757_438_237_61];
    for n in [10usize, 70, 90, 150] {
        let rounding = 4.0 * f64::EPSILON * (n as f64).powi(4);
        let mut by_order = Vec::new();
        for tip_second in [false, true] {
            let beams = cantilever_numbered(n, tip_second);
            let s = assemble(&beams, MassLumping::Consistent);
            let modes = try_modes(&s.map, s.asm.pattern(), &[uy(0), rz(0)], &s.k, &s.m, 3).unwrap();
            for (j, &b) in beta_l.iter().enumerate() {
                let err = (modes.frequencies_hz[j] / cantilever_exact_hz(j) - 1.0).abs();
                let bound = (b / n as f64).powi(4) / 720.0 + rounding;
                assert!(err < bound, "N = {n}, tip second {tip_second}, mode {}: error {err:.3e} > {bound:.3e}", j + 1);
            }
            by_order.push(modes.frequencies_hz);
        }
        for (j, (a, b)) in by_order[0].iter().zip(&by_order[1]).enumerate() {
            let diff = (a / b - 1.0).abs();
            assert!(diff < rounding, "N = {n}, mode {}: the orders differ by {diff:.3e}", j + 1);
        }
    }
}

#[test]
fn a_free_free_beam_has_exactly_two_rigid_modes_then_the_closed_form() {
    // Unsupported: a rigid translation and rotation (ω² = 0 exactly: their energy is within
    // rounding noise), then the free-free bending modes, (β L)² = 4.730041² (Blevins Table 8-1),
    // to the same discretisation bound as above (40 elements: 4e-7 on f).
    let n = 40;
    for tip_second in [false, true] {
        let beams = cantilever_numbered(n, tip_second);
        let s = assemble(&beams, MassLumping::Consistent);
        let modes = try_modes(&s.map, s.asm.pattern(), &[], &s.k, &s.m, 3).unwrap();
        assert_eq!(&modes.eigenvalues[..2], &[0.0, 0.0], "tip second {tip_second}");
        let b = 4.730_040_744_862_704;
        let exact = b * b * (E * I / (MU * L.powi(4))).sqrt() / (2.0 * PI);
        let err = (modes.frequencies_hz[2] / exact - 1.0).abs();
        let bound = (b / n as f64).powi(4) / 720.0 + 4.0 * f64::EPSILON * (n as f64).powi(4);
        assert!(err < bound, "tip second {tip_second}: error {err:.3e} > {bound:.3e}");
    }
}

#[test]
fn modal_refuses_more_dofs_than_its_dense_limit_before_allocating() {
    // 1501 elements: 3002 free DOFs > MAX_MODAL_DOFS = 3000. Refused with the count and the fix,
    // before the 72 MB matrices (a 20000-element chain used to abort on allocation).
    let beams = cantilever(fem_core::MAX_MODAL_DOFS / 2 + 1);
    let s = assemble(&beams, MassLumping::Consistent);
    let err = try_modes(&s.map, s.asm.pattern(), &[uy(0), rz(0)], &s.k, &s.m, 3).unwrap_err().to_string();
    assert!(err.contains("3002 free DOFs") && err.contains("3000") && err.contains("fewer elements"), "{err}");
}
