//! A cantilever whose base rotates against a fixed pole (protraction against an object), on
//! fem-core and fem-elements alone: 40 corotational beams, a point pole in frictionless penalty
//! contact, Newton–Raphson with the base rotation prescribed. Prints, per converged step, the
//! base angle (rad), where the pole touches (element, arc length s along the undeformed
//! chain, deformed x, y, all in m), the gap (m, negative: the penalty's penetration) and the
//! contact force on the beam (N).
//!
//! `cargo run -p fem-elements --example cantilever_pole`

use fem_core::{Assembler, Dof, DofKind, DofMap, Element, NodeId, NonlinearSettings, NonlinearSolver};
use fem_elements::{CorotationalBeam, FrameSection, PENALTY_FACTOR, PoleContact};

fn main() {
    // A steel rod of 1 m, radius 5 mm (EI = 98.2 N·m²); the pole at (0.6, 0.05) m.
    let (n, length, radius, e) = (40usize, 1.0, 5e-3f64, 200e9);
    let (pole, base_rotation) = ([0.6, 0.05], 1.0);
    let h = length / n as f64;
    let section = FrameSection::plane_circular(e, radius);
    let i = section.iz;
    let beams = CorotationalBeam::straight_chain(n, length, &section).expect("beams");
    let mut elements: Vec<Box<dyn Element>> = beams.into_iter().map(|b| Box::new(b) as Box<dyn Element>).collect();
    let chain = CorotationalBeam::straight_chain_nodes(n, length);
    let penalty = PENALTY_FACTOR * e * i / h.powi(3);
    let contact = PoleContact::try_new(NodeId(n + 1), pole, 0.0, &chain, penalty).expect("contact");
    elements.push(Box::new(contact.clone()));
    let dof = |k: usize, kind| Dof::new(NodeId(k), kind);
    let [pole_x, pole_y] = contact.pole_dofs();
    let fixed = [dof(0, DofKind::Ux), dof(0, DofKind::Uy), dof(0, DofKind::Rz), pole_x, pole_y];
    let prescribed = [0.0, 0.0, base_rotation, 0.0, 0.0];
    let map = DofMap::from_elements(&elements);
    let asm = Assembler::try_new(&map, &elements).expect("pattern");
    let settings = NonlinearSettings { steps: 20, ..Default::default() };
    let mut solver = NonlinearSolver::try_new(&map, &asm, &elements, &fixed, settings).expect("solver");
    let rows: Vec<usize> = contact.dofs().iter().map(|d| map.index(*d).expect("contact DOF")).collect();
    println!("penalty {penalty:.4e} N/m (PENALTY_FACTOR {PENALTY_FACTOR} x EI/h^3)");
    println!("base (rad)  element  s (m)     x (m)     y (m)     gap (m)      Fx (N)     Fy (N)     |F| (N)");
    let loads = vec![0.0; map.len()];
    // One row per 5 % of the path (the solver may cut steps finer).
    let mut next = 0.05;
    let solution = solver
        .solve(&asm, &elements, &loads, &prescribed, &mut |step, u| {
            if step.path < next - 1e-12 {
                return;
            }
            next = (step.path / 0.05 + 1e-9).floor() * 0.05 + 0.05;
            let local: Vec<f64> = rows.iter().map(|&r| u[r]).collect();
            let p = contact.contact_point(&local);
            println!(
                "{:9.4}  {:7}  {:8.5}  {:8.5}  {:8.5}  {:11.3e}  {:9.4}  {:9.4}  {:9.4}",
                step.path * base_rotation,
                p.segment,
                p.s,
                p.point[0],
                p.point[1],
                p.gap,
                p.force[0],
                p.force[1],
                p.force[0].hypot(p.force[1])
            );
        })
        .expect("converged");
    let iterations: usize = solution.steps.iter().map(|s| s.iterations).sum();
    println!("{} converged steps, {iterations} Newton iterations", solution.steps.len());
}
