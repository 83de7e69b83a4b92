//! A tapered whisker whisked against a pole, in time: 30 corotational tapered beams (a cone of
//! 30 mm, base radius 50 µm, tip 10 µm, E = 3 GPa, ρ = 1200 kg/m³, lumped mass), its base
//! rotating as θ(t) = −Θ cos(2π f t) (Θ = 0.4 rad, f = 8 Hz: from rest at −Θ, protraction to
//! +Θ at 62.5 ms, retraction back to −Θ at 125 ms) against a fixed point pole 20 mm from the
//! base at 0.1 rad, in frictionless penalty contact. Newmark average acceleration with Newton
//! iterations in every step (fem-core's `NonlinearTransientSolver`), Δt = 10 µs, no damping.
//!
//! Prints every 2.5 ms: time (s), base angle (rad), contact force on the whisker (N), the
//! contact's arc length from the base along the undeformed whisker (m, `-` without contact)
//! and the tip deflection from the rigidly rotated straight whisker (m, positive towards +θ);
//! then when contact was first made and last broken, and how often it bounced in between.
//!
//! `cargo run --release -p fem-elements --example whisk_pole`

use std::f64::consts::PI;

use fem_core::{
    Assembler, Dof, DofKind, DofMap, Element, Excitation, Integrator, MassLumping, MatrixKind, NodeId,
    NonlinearTransientSettings, NonlinearTransientSolver, TimeFunction,
};
use fem_elements::{CorotationalBeam, FrameAxes, FrameBeam, FrameDim, PoleContact, circular_second_moment};

/// Whisker length (m), base and tip radii (m), Young's modulus (Pa), density (kg/m³).
const LENGTH: f64 = 0.03;
const RADII: [f64; 2] = [50e-6, 10e-6];
const YOUNG: f64 = 3e9;
const DENSITY: f64 = 1200.0;
/// Whisking amplitude (rad) and frequency (Hz).
const AMPLITUDE: f64 = 0.4;
const FREQUENCY: f64 = 8.0;

fn whisker(n: usize) -> Vec<CorotationalBeam> {
    let h = LENGTH / n as f64;
    let radius = |k: usize| RADII[0] + (RADII[1] - RADII[0]) * k as f64 / n as f64;
    (0..n)
        .map(|k| {
            let (pa, pb) = ([k as f64 * h, 0.0, 0.0], [(k + 1) as f64 * h, 0.0, 0.0]);
            let axes = FrameAxes::try_new(FrameDim::Plane, pa, pb, [0.0; 3]).expect("axes");
            let (a, b) = (NodeId(k), NodeId(k + 1));
            let radii = [radius(k), radius(k + 1)];
            let beam = FrameBeam::try_tapered(FrameDim::Plane, a, b, axes, YOUNG, 0.0, radii, DENSITY).expect("beam");
            CorotationalBeam::try_from_frame(&beam).expect("plane beam")
        })
        .collect()
}

/// The prescribed base angle at time `t` (s), in rad.
fn base_angle(t: f64) -> f64 {
    -AMPLITUDE * (2.0 * PI * FREQUENCY * t).cos()
}

fn main() {
    let n = 30;
    let (pole_distance, pole_angle) = (0.02, 0.1);
    let pole = [pole_distance * f64::cos(pole_angle), pole_distance * f64::sin(pole_angle)];
    let chain = CorotationalBeam::straight_chain_nodes(n, LENGTH);
    // Penalty 100 times the base's cantilever stiffness at the pole, 3EI₀/a³ (0.55 N/m): the
    // pole penetrates about 1 % of the deflection there, and the contact oscillation
    // √(k/m_node) ≈ 2e4 rad/s is resolved by Δt = 10 µs.
    let penalty = 100.0 * 3.0 * YOUNG * circular_second_moment(RADII[0]) / pole_distance.powi(3);
    let contact = PoleContact::try_new(NodeId(n + 1), pole, 0.0, &chain, penalty).expect("contact");
    let beams = whisker(n);
    let mut elements: Vec<Box<dyn Element>> = beams.iter().map(|b| Box::new(b.clone()) as Box<dyn Element>).collect();
    elements.push(Box::new(contact.clone()));
    let map = DofMap::from_elements(&elements);
    let asm = Assembler::try_new(&map, &elements).expect("pattern");
    let m = asm.assemble(&elements, MatrixKind::Mass(MassLumping::Lumped)).expect("mass");
    let c = vec![0.0; m.len()];
    let dof = |k: usize, kind| Dof::new(NodeId(k), kind);
    let [pole_x, pole_y] = contact.pole_dofs();
    let fixed = [dof(0, DofKind::Ux), dof(0, DofKind::Uy), dof(0, DofKind::Rz), pole_x, pole_y];
    let mut prescribed = vec![(0.0, TimeFunction::Constant); fixed.len()];
    prescribed[2] = (AMPLITUDE, TimeFunction::Sine { frequency: FREQUENCY, phase: -PI / 2.0 });
    let excitation = Excitation { forces: vec![], prescribed };
    // At rest at −Θ: the straight whisker rigidly rotated.
    let mut u0 = vec![0.0; map.len()];
    let (s, co) = (-AMPLITUDE).sin_cos();
    for (k, &(_, [x, _])) in chain.iter().enumerate().skip(1) {
        u0[map.index(dof(k, DofKind::Ux)).expect("Ux")] = x * (co - 1.0);
        u0[map.index(dof(k, DofKind::Uy)).expect("Uy")] = x * s;
        u0[map.index(dof(k, DofKind::Rz)).expect("Rz")] = -AMPLITUDE;
    }
    let dt = 1e-5;
    let settings = NonlinearTransientSettings::new(Integrator::AverageAcceleration, dt);
    let mut solver =
        NonlinearTransientSolver::try_new(&map, &asm, &elements, &fixed, &m, &c, settings).expect("solver");
    let rows: Vec<usize> = contact.dofs().iter().map(|d| map.index(*d).expect("contact DOF")).collect();
    let (tip_x, tip_y, base) = (
        map.index(dof(n, DofKind::Ux)).unwrap(),
        map.index(dof(n, DofKind::Uy)).unwrap(),
        map.index(dof(0, DofKind::Rz)).unwrap(),
    );
    println!("penalty {penalty:.4} N/m, dt {dt:e} s, {n} elements");
    println!("    t (s)  base (rad)  contact force (N)  contact s (m)  tip deflection (m)");
    let (mut events, mut touching, mut peak) = (Vec::new(), false, (0.0f64, 0.0));
    let every = 2.5e-3;
    let summary = solver
        .run(&asm, &elements, &excitation, &u0, &vec![0.0; map.len()], 1.0 / FREQUENCY, |step, u, _, _| {
            let local: Vec<f64> = rows.iter().map(|&r| u[r]).collect();
            let p = contact.contact_point(&local);
            let force = p.force[0].hypot(p.force[1]);
            if (force > 0.0) != touching {
                touching = force > 0.0;
                events.push((step.time, touching));
            }
            if force > peak.0 {
                peak = (force, step.time);
            }
            let phase = step.time / every;
            if (phase - phase.round()).abs() > 1e-6 {
                return;
            }
            let theta = u[base];
            // The tip's offset from the rigidly rotated straight whisker, along the normal.
            let (st, ct) = theta.sin_cos();
            let (x, y) = (LENGTH + u[tip_x] - LENGTH * ct, u[tip_y] - LENGTH * st);
            let deflection = -st * x + ct * y;
            let s = if force > 0.0 { format!("{:13.5e}", p.s) } else { format!("{:>13}", "-") };
            println!("{:9.4}  {:10.4}  {force:17.4e}  {s}  {deflection:18.4e}", step.time, theta);
        })
        .expect("converged");
    // The undamped whisker vibrates and bounces on the pole: summarise the contacts.
    let made: Vec<f64> = events.iter().filter(|e| e.1).map(|e| e.0).collect();
    let broken: Vec<f64> = events.iter().filter(|e| !e.1).map(|e| e.0).collect();
    let total: f64 = made.iter().zip(&broken).map(|(a, b)| b - a).sum();
    match (made.first(), broken.last()) {
        (Some(first), Some(last)) => println!(
            "contact first made at t = {first:.5} s (base {:.4} rad), last broken at t = {last:.5} s (base {:.4} rad): \
             {} separate contacts, {total:.5} s in contact",
            base_angle(*first),
            base_angle(*last),
            made.len()
        ),
        _ => println!("no contact"),
    }
    println!("peak contact force {:.4e} N at t = {:.5} s", peak.0, peak.1);
    println!(
        "{} steps ({} cut), {} Newton iterations, largest relative residual {:.1e}",
        summary.steps, summary.cut_steps, summary.iterations, summary.max_residual
    );
}
