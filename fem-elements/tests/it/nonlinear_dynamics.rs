//! Nonlinear transient analysis (`fem_core::NonlinearTransientSolver`) of corotational beams:
//! energy conservation in large-amplitude free vibration, and a cantilever whose base rotates
//! against a pole, the contact making and breaking, with the work of the base motion balancing
//! the energy and the equation of motion re-checked at every step.

use fem_core::{
    Assembler, Dof, DofKind, DofMap, Element, Excitation, Integrator, MassLumping, MatrixKind, NodeId,
    NonlinearTransientSettings, NonlinearTransientSolver, TimeFunction,
};
use fem_elements::{CorotationalBeam, FrameSection, PoleContact};

fn dof(n: usize, kind: DofKind) -> Dof {
    Dof::new(NodeId(n), kind)
}

/// A cantilever of unit length along x in `n` corotational elements: EI = 1 N·m², EA = 1e4 N
/// (slenderness L/r = 100), ρA = 1 kg/m; first bending frequency 3.516/(2π) = 0.560 Hz.
fn cantilever(n: usize) -> Vec<CorotationalBeam> {
    let s = FrameSection {
        youngs_modulus: 1e8,
        shear_modulus: 0.0,
        area: 1e-4,
        iy: 0.0,
        iz: 1e-8,
        torsion_constant: 0.0,
        density: 1e4,
    };
    CorotationalBeam::straight_chain(n, 1.0, &s).unwrap()
}

/// The element's part of a full vector.
fn local(map: &DofMap, e: &impl Element, u: &[f64]) -> Vec<f64> {
    e.dofs().iter().map(|&d| u[map.index(d).unwrap()]).collect()
}

/// Assembled internal forces at `u` (N, N·m), summed here from the elements' own.
fn internal_forces<E: Element>(map: &DofMap, elements: &[E], u: &[f64]) -> Vec<f64> {
    let mut f = vec![0.0; u.len()];
    for e in elements {
        let ul = local(map, e, u);
        let mut fl = vec![0.0; ul.len()];
        e.internal_force_into(&ul, &mut fl);
        for (&d, v) in e.dofs().iter().zip(fl) {
            f[map.index(d).unwrap()] += v;
        }
    }
    f
}

fn strain_energy(map: &DofMap, beams: &[CorotationalBeam], u: &[f64]) -> f64 {
    beams.iter().map(|b| b.strain_energy(&local(map, b, u))).sum()
}

fn norm(v: &[f64]) -> f64 {
    v.iter().map(|x| x * x).sum::<f64>().sqrt()
}

/// Free vibration from a large initial velocity (first-mode-like, tip speed 2 m/s: the tip
/// swings ±0.5 m, 30° of tip rotation), average acceleration, no damping, over 5 periods of
/// the first mode. Kinetic ½vᵀMv plus the exact strain energy (from the basic deformations,
/// not from the integrator's path) is conserved to the rule's O(Δt²) error for a nonlinear
/// system, of order (ω₁Δt)²/4 = 1e-3 at Δt = T₁/100 (ω₁Δt = 0.063): below twice that, and
/// falling at least threefold when Δt halves (4 for second order; 3 allows for the error not
/// yet being asymptotic). Measured 1.4e-3 and 3.7e-4.
#[test]
fn large_amplitude_free_vibration_conserves_energy() {
    let beams = cantilever(10);
    let map = DofMap::from_elements(&beams);
    let asm = Assembler::try_new(&map, &beams).unwrap();
    let m = asm.assemble(&beams, MatrixKind::Mass(MassLumping::Consistent)).unwrap();
    let c = vec![0.0; m.len()];
    let clamp: Vec<Dof> = [DofKind::Ux, DofKind::Uy, DofKind::Rz].iter().map(|&k| dof(0, k)).collect();
    let excitation = Excitation { forces: vec![], prescribed: vec![(0.0, TimeFunction::Constant); 3] };
    let mut v0 = vec![0.0; map.len()];
    for i in 0..=10 {
        let x = i as f64 / 10.0;
        v0[map.index(dof(i, DofKind::Uy)).unwrap()] = 2.0 * x * x;
        v0[map.index(dof(i, DofKind::Rz)).unwrap()] = 4.0 * x;
    }
    let period = 2.0 * std::f64::consts::PI / 3.516;
    let mut errors = Vec::new();
    for dt in [period / 100.0, period / 200.0] {
        let settings = NonlinearTransientSettings::new(Integrator::AverageAcceleration, dt);
        let mut solver = NonlinearTransientSolver::try_new(&map, &asm, &beams, &clamp, &m, &c, settings).unwrap();
        let e0 = 0.5 * asm.pattern().quadratic_form(&m, &v0);
        let (mut worst, mut tip) = (0.0f64, 0.0f64);
        let tip_uy = map.index(dof(10, DofKind::Uy)).unwrap();
        solver
            .run(&asm, &beams, &excitation, &vec![0.0; map.len()], &v0, 5.0 * period, |_, u, v, _| {
                let energy = 0.5 * asm.pattern().quadratic_form(&m, v) + strain_energy(&map, &beams, u);
                worst = worst.max((energy - e0).abs() / e0);
                tip = tip.max(u[tip_uy].abs());
            })
            .unwrap();
        assert!(tip > 0.4, "large amplitude: tip deflection {tip} m");
        errors.push(worst);
    }
    assert!(errors[0] < 2e-3, "energy error {errors:?}");
    assert!(errors[1] < errors[0] / 3.0, "energy error should fall as dt²: {errors:?}");
}

/// One run of the whisking cantilever: per converged step (t in s, contact force magnitude in
/// N, gap in m, work done by the base in J, energy in J, relative residual of the equation of
/// motion recomputed here).
struct Whisk {
    rows: Vec<(f64, f64, f64, f64, f64, f64)>,
    cut_steps: usize,
}

/// A cantilever (16 elements, lumped mass: translations only, right under large rotations)
/// whose base angle follows θ(t) = −Θ cos(2π f t), Θ = 0.5 rad, f = 0.2 Hz: from rest at
/// −0.5 rad (the beam starting there, rigidly rotated) up to +0.5 rad at 2.5 s and back at
/// 5 s, against a fixed point pole 0.7 m from the base at 0.25 rad (penalty 1e3 N/m: the
/// contact oscillation √(k/m_node) = 180 rad/s is resolved by Δt = 1 ms).
fn whisk(dt: f64) -> Whisk {
    let n = 16;
    let beams = cantilever(n);
    let chain: Vec<(NodeId, [f64; 2])> = (0..=n).map(|k| (NodeId(k), [k as f64 / n as f64, 0.0])).collect();
    let pole = [0.7 * 0.25f64.cos(), 0.7 * 0.25f64.sin()];
    let contact = PoleContact::try_new(NodeId(n + 1), pole, 0.0, &chain, 1e3).unwrap();
    let mut elements: Vec<Box<dyn Element>> = beams.iter().map(|b| Box::new(b.clone()) as Box<dyn Element>).collect();
    elements.push(Box::new(contact.clone()));
    let map = DofMap::from_elements(&elements);
    let asm = Assembler::try_new(&map, &elements).unwrap();
    let m = asm.assemble(&elements, MatrixKind::Mass(MassLumping::Lumped)).unwrap();
    let c = vec![0.0; m.len()];
    let fixed = [
        dof(0, DofKind::Ux),
        dof(0, DofKind::Uy),
        dof(0, DofKind::Rz),
        dof(n + 1, DofKind::Ux),
        dof(n + 1, DofKind::Uy),
    ];
    let (theta, frequency) = (0.5, 0.2);
    let mut prescribed = vec![(0.0, TimeFunction::Constant); 5];
    prescribed[2] = (theta, TimeFunction::Sine { frequency, phase: -std::f64::consts::FRAC_PI_2 });
    let excitation = Excitation { forces: vec![], prescribed };
    let mut u0 = vec![0.0; map.len()];
    let (s, co) = (-theta).sin_cos();
    for k in 1..=n {
        let x = k as f64 / n as f64;
        u0[map.index(dof(k, DofKind::Ux)).unwrap()] = x * (co - 1.0);
        u0[map.index(dof(k, DofKind::Uy)).unwrap()] = x * s;
        u0[map.index(dof(k, DofKind::Rz)).unwrap()] = -theta;
    }
    let settings = NonlinearTransientSettings::new(Integrator::AverageAcceleration, dt);
    let mut solver = NonlinearTransientSolver::try_new(&map, &asm, &elements, &fixed, &m, &c, settings).unwrap();
    let fixed_rows: Vec<usize> = fixed.iter().map(|&d| map.index(d).unwrap()).collect();
    let mut rows = Vec::new();
    let (mut work, mut power_old, mut t_old) = (0.0, 0.0, 0.0);
    let mut ma = vec![0.0; map.len()];
    let summary = solver
        .run(&asm, &elements, &excitation, &u0, &vec![0.0; map.len()], 1.0 / frequency, |step, u, v, a| {
            asm.pattern().mul_vec_into(&m, a, &mut ma);
            let f_int = internal_forces(&map, &elements, u);
            // M a + f_int: zero on the free DOFs (the equation of motion), the reactions on
            // the constrained ones.
            let r: Vec<f64> = ma.iter().zip(&f_int).map(|(x, y)| x + y).collect();
            let free: Vec<f64> = (0..r.len()).filter(|i| !fixed_rows.contains(i)).map(|i| r[i]).collect();
            let residual = norm(&free) / norm(&ma).max(norm(&f_int));
            let power: f64 = fixed_rows.iter().map(|&i| r[i] * v[i]).sum();
            work += 0.5 * (step.time - t_old) * (power + power_old);
            (power_old, t_old) = (power, step.time);
            let p = contact.contact_point(&local(&map, &contact, u));
            let penalty = 0.5 * 1e3 * p.gap.min(0.0).powi(2);
            let energy = 0.5 * asm.pattern().quadratic_form(&m, v) + strain_energy(&map, &beams, u) + penalty;
            rows.push((step.time, p.force[0].hypot(p.force[1]), p.gap, work, energy, residual));
        })
        .unwrap();
    Whisk { rows, cut_steps: summary.cut_steps }
}

/// Contact makes and breaks: the beam strikes the pole during protraction, bounces off and
/// strikes again (elastic impacts on a rigid pole; four contact intervals at Δt = 1 ms), and
/// leaves it for good on retraction. The force is positive exactly while the pole penetrates
/// (gap < 0) and zero for t ≤ 1 s and t ≥ 4 s, when the base is below −0.15 rad, 0.4 rad short
/// of the pole's angle 0.25 rad (the free beam's deviation from the rigid rotation is far
/// smaller: its base acceleration Θ(2πf)² = 0.79 rad/s² bends it by about 11ρAθ̈L⁴/120EI =
/// 0.07 m at the tip, 0.1 rad); every contact interval closes before the end. The base's work
/// (trapezoidal in time of the base moment times its prescribed angular velocity) equals the
/// change of kinetic + strain + penalty energy to 1e-3 of the largest energy (the rule's
/// O(Δt²) error, 4e-4 measured at Δt = 1 ms). At every step the equation of motion
/// M a + f_int = 0 holds on the free DOFs to 1e-7 of its terms (the solver's 1e-8 tolerance
/// plus its rounding floor 100 ε max|K̂| ‖u‖, K̂ ≈ 4m/Δt² ≈ 1e5: 2e-9 N against forces of
/// order 0.1 N).
#[test]
fn whisked_cantilever_makes_and_breaks_contact_with_the_work_balanced() {
    let run = whisk(1e-3);
    let mut intervals: Vec<(f64, f64)> = Vec::new();
    for w in run.rows.windows(2) {
        match (w[0].1 > 0.0, w[1].1 > 0.0) {
            (false, true) => intervals.push((w[1].0, f64::NAN)),
            (true, false) => intervals.last_mut().unwrap().1 = w[0].0,
            _ => {}
        }
    }
    for &(t, force, gap, ..) in &run.rows {
        assert_eq!(gap < 0.0, force > 0.0, "t = {t}: force only while penetrating (gap {gap})");
        assert!(force == 0.0 || (t > 1.0 && t < 4.0), "t = {t}: contact out of reach, force {force} N");
    }
    assert!(!intervals.is_empty(), "no contact");
    assert!(intervals.iter().all(|i| i.1 > i.0), "every contact is released: {intervals:?}");
    let peak = run.rows.iter().map(|r| r.1).fold(0.0, f64::max);
    let e_max = run.rows.iter().map(|r| r.4).fold(0.0, f64::max);
    let e0 = run.rows[0].4;
    let imbalance = run.rows.iter().map(|r| (r.3 - (r.4 - e0)).abs()).fold(0.0, f64::max);
    assert!(imbalance < 1e-3 * e_max, "work {imbalance} J off, energy up to {e_max} J");
    let worst = run.rows.iter().map(|r| r.5).fold(0.0, f64::max);
    assert!(worst < 1e-7, "equation of motion residual {worst}");
    eprintln!(
        "contact intervals (s) {intervals:?}, peak {peak} N, imbalance {imbalance:.3e} / {e_max:.3e} J, residual {worst:.2e}, {} cut steps",
        run.cut_steps
    );
}
