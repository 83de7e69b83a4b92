//! A rigid pole in frictionless penalty contact with a corotational cantilever (issue #13 item
//! 4), through the nonlinear solver, against references independent of the program: the
//! linear cantilever 3EIδ/a³, the statics of the whole (reactions against the contact force),
//! a finer mesh, and the solve without the pole.

use fem_core::{
    Assembler, Dof, DofKind, DofMap, Element, NodeId, NonlinearSettings, NonlinearSolution, NonlinearSolver,
};
use fem_elements::{ContactPoint, CorotationalBeam, FrameSection, PENALTY_FACTOR, PoleContact};

fn dof(n: usize, kind: DofKind) -> Dof {
    Dof::new(NodeId(n), kind)
}

/// Bending stiffness EI (N·m²) of the unit-length cantilever; EA = 1e8 N keeps the axial strain
/// below 1e-7 (inextensible for the references).
const EI: f64 = 1.0;

/// A pole pressed on a cantilever of unit length along x, clamped at node 0, in `n`
/// corotational elements; the pole is node n + 1.
struct Case {
    n: usize,
    /// Pole centre (m) and radius (m).
    pole: [f64; 2],
    radius: f64,
    /// Final pole displacement (m) and root rotation (rad), both scaled by the path parameter.
    pole_motion: [f64; 2],
    root_rotation: f64,
    /// Tip force across the axis (N), scaled by the load factor.
    tip_force: f64,
    steps: usize,
    /// Whether the pole is there at all.
    with_pole: bool,
}

impl Case {
    fn new(n: usize, pole: [f64; 2], radius: f64) -> Self {
        Self { n, pole, radius, pole_motion: [0.0; 2], root_rotation: 0.0, tip_force: 0.0, steps: 10, with_pole: true }
    }
}

/// The outcome: the solution, the DOF map, the contact at every converged step (with its path
/// parameter), and the contact element.
struct Outcome {
    solution: NonlinearSolution,
    map: DofMap,
    contacts: Vec<(f64, ContactPoint)>,
    contact: PoleContact,
}

fn run(case: &Case) -> Outcome {
    let h = 1.0 / case.n as f64;
    let s = FrameSection {
        youngs_modulus: 1e8,
        shear_modulus: 0.0,
        area: 1.0,
        iy: 0.0,
        iz: EI / 1e8,
        torsion_constant: 0.0,
        density: 0.0,
    };
    let beams = CorotationalBeam::straight_chain(case.n, 1.0, &s).unwrap();
    let mut elements: Vec<Box<dyn Element>> = beams.into_iter().map(|b| Box::new(b) as Box<dyn Element>).collect();
    let chain = CorotationalBeam::straight_chain_nodes(case.n, 1.0);
    let penalty = PENALTY_FACTOR * EI / h.powi(3);
    let contact = PoleContact::try_new(NodeId(case.n + 1), case.pole, case.radius, &chain, penalty).unwrap();
    let mut fixed = vec![dof(0, DofKind::Ux), dof(0, DofKind::Uy), dof(0, DofKind::Rz)];
    let mut prescribed = vec![0.0, 0.0, case.root_rotation];
    if case.with_pole {
        elements.push(Box::new(contact.clone()));
        fixed.extend(contact.pole_dofs());
        prescribed.extend(case.pole_motion);
    }
    let map = DofMap::from_elements(&elements);
    let asm = Assembler::try_new(&map, &elements).unwrap();
    let mut f = vec![0.0; map.len()];
    f[map.index(dof(case.n, DofKind::Uy)).unwrap()] = case.tip_force;
    let settings = NonlinearSettings { steps: case.steps, ..Default::default() };
    let mut solver = NonlinearSolver::try_new(&map, &asm, &elements, &fixed, settings).unwrap();
    let rows: Vec<Option<usize>> = contact.dofs().iter().map(|d| map.index(*d)).collect();
    let local = |u: &[f64]| rows.iter().map(|r| r.map_or(0.0, |i| u[i])).collect::<Vec<f64>>();
    let mut contacts = Vec::new();
    let solution = solver
        .solve(&asm, &elements, &f, &prescribed, &mut |step, u| {
            contacts.push((step.path, contact.contact_point(&local(u))))
        })
        .unwrap();
    Outcome { solution, map, contacts, contact }
}

fn magnitude(f: [f64; 2]) -> f64 {
    f[0].hypot(f[1])
}

/// Linear limit: a pole touching the cantilever at a (its radius R = 1 mm resting on the beam)
/// moved δ = 1e-4 m across pushes with F = 3EIδ/a³ (a rigid pole; with the penalty k the pole
/// penetrates F/k, so F = δ/(a³/3EI + 1/k): relative error (3EI/a³)/k = 3e-5 at the default
/// k = 100 EI/h³, checked to be below 4e-5). At a node the chord deflection is the exact one
/// (Hermite beams are exact for nodal loads): agreement with the penalty's F to 1e-5 (the
/// rest: rotations of θ ≈ 3e-4 rad moving the contact point by Rθ, and (δ/a)² ~ 1e-8), with
/// 3EIδ/a³ to 1e-4 (penalty error included). Between nodes the chord
/// interpolates the deflection and the force goes to the nodes without moments: an error of
/// order (h/a)², 1e-2 with h = 0.05, a = 0.525.
#[test]
fn small_push_gives_the_linear_cantilever_force() {
    for (a, tolerance) in [(0.5, 1e-4), (0.525, 1e-2)] {
        let radius = 1e-3;
        let delta = 1e-4;
        let mut case = Case::new(20, [a, radius], radius);
        case.pole_motion = [0.0, -delta];
        case.steps = 2;
        let out = run(&case);
        let (_, p) = *out.contacts.last().unwrap();
        let linear = 3.0 * EI * delta / a.powi(3);
        let with_penalty = delta / (a.powi(3) / (3.0 * EI) + 1.0 / out.contact.penalty());
        assert!((linear - with_penalty) / linear < 4e-5, "penalty error {}", (linear - with_penalty) / linear);
        let f = magnitude(p.force);
        if a == 0.5 {
            assert!(((f - with_penalty) / with_penalty).abs() < 1e-5, "F = {f} N, penalty's {with_penalty} N");
        }
        assert!(((f - linear) / linear).abs() < tolerance, "a = {a}: F = {f} N, 3EIδ/a³ = {linear} N");
        assert!(p.force[1] < 0.0 && p.force[0].abs() < 1e-3 * f, "pushes down: {p:?}");
        assert!((p.s - a).abs() < 1e-5, "contact at s = {} m, a = {a} m", p.s);
        assert!((p.gap + f / out.contact.penalty()).abs() < 1e-12, "penetration F/k: {p:?}");
    }
}

/// Frictionless, at large deflection (the pole driven 0.25 m across at 0.6 m from the root):
/// the contact force is normal to the deformed chord it touches; the root's reaction is the
/// contact force reversed and its moment that of the contact force about the root
/// (equilibrium of the whole, to the solver's residual tolerance 1e-8: checked to 1e-6); the
/// force is normal to the beam itself (the nodes' rotations interpolated at the contact point)
/// to the chord's angle error, of order h·κ = 0.05 m × 1 /m: checked to 0.03 rad.
#[test]
fn contact_force_is_normal_and_balances_the_root() {
    let mut case = Case::new(20, [0.6, 0.02], 0.02);
    case.pole_motion = [0.0, -0.25];
    case.steps = 10;
    let out = run(&case);
    let (_, p) = *out.contacts.last().unwrap();
    let u = &out.solution.displacements;
    let pos = |i: usize| {
        let x = i as f64 / case.n as f64;
        [x + u[out.map.index(dof(i, DofKind::Ux)).unwrap()], u[out.map.index(dof(i, DofKind::Uy)).unwrap()]]
    };
    let (a, b) = (pos(p.segment), pos(p.segment + 1));
    let chord = [b[0] - a[0], b[1] - a[1]];
    let f = magnitude(p.force);
    assert!(f > 0.5, "a real push: {p:?}");
    assert!((p.force[0] * chord[0] + p.force[1] * chord[1]).abs() < 1e-12 * f * magnitude(chord), "{p:?}");
    let r = &out.solution.reactions;
    let scale = 1e-6 * f;
    assert!((r[0] + p.force[0]).abs() < scale && (r[1] + p.force[1]).abs() < scale, "{r:?} vs {p:?}");
    let moment = p.point[0] * p.force[1] - p.point[1] * p.force[0];
    assert!((r[2] + moment).abs() < scale * magnitude(p.point), "root moment {} vs {moment}", r[2]);
    // The pole's reactions are the force on the chain (the support holds the pole against it).
    assert!((r[3] - p.force[0]).abs() < scale && (r[4] - p.force[1]).abs() < scale, "{r:?}");
    let rz = |i: usize| u[out.map.index(dof(i, DofKind::Rz)).unwrap()];
    let theta = (1.0 - p.xi) * rz(p.segment) + p.xi * rz(p.segment + 1);
    let normal_angle = p.force[1].atan2(p.force[0]);
    let off = (normal_angle - (theta - std::f64::consts::FRAC_PI_2)).abs();
    assert!(off < 0.03, "force at {normal_angle} rad, beam normal {} rad", theta - std::f64::consts::FRAC_PI_2);
}

/// The base rotating (to 1 rad) against a fixed point pole at (0.6, 0.05) m: once in contact
/// the contact point slides monotonically towards the tip (from s = |c| = 0.602 m, measured to
/// 0.659 m), and the final contact point and force converge with the mesh (second order:
/// halving h from 10 to 20 elements cuts the difference from the 40-element answer at least
/// threefold; h² convergence predicts fivefold, 4.6 and 4.2 measured).
#[test]
fn contact_point_slides_as_the_base_rotates() {
    let outcome = |n: usize| {
        let mut case = Case::new(n, [0.6, 0.05], 0.0);
        case.root_rotation = 1.0;
        case.steps = 20;
        run(&case)
    };
    let fine = outcome(40);
    let touching: Vec<&(f64, ContactPoint)> = fine.contacts.iter().filter(|(_, p)| p.gap < 0.0).collect();
    assert!(touching.len() >= 10, "contact in most steps: {}", touching.len());
    assert!(touching.windows(2).all(|w| w[1].1.s > w[0].1.s), "s must grow: {touching:?}");
    // The point pole touches the material point at arc length s, at least the straight
    // distance |c| from the root (arc ≥ chord), reached when the beam first touches still
    // straight; the slide is a sanity bound only (5.7 cm measured).
    let reach = 0.6f64.hypot(0.05);
    assert!(touching.iter().all(|(_, p)| p.s >= reach - 1e-9), "arc >= chord");
    let (first, last) = (touching[0].1.s, touching.last().unwrap().1.s);
    assert!(first - reach < 1e-3, "first touch at s = {first} m, |c| = {reach} m");
    assert!(last - first > 0.01, "slides {} m to {last} m", last - first);
    let end = |o: &Outcome| {
        let p = o.contacts.last().unwrap().1;
        (p.s, magnitude(p.force))
    };
    let (sf, ff) = end(&fine);
    let (s10, f10) = end(&outcome(10));
    let (s20, f20) = end(&outcome(20));
    assert!((s20 - sf).abs() * 3.0 < (s10 - sf).abs(), "s: {s10} {s20} {sf}");
    assert!((f20 - ff).abs() * 3.0 < (f10 - ff).abs(), "F: {f10} {f20} {ff}");
}

/// No contact: a pole that never reaches the beam (gap 4 cm, moved 3 cm) exerts no force and
/// the cantilever under its tip force (PL²/EI = 0.5, a large deflection away from the pole)
/// takes exactly the solution without the pole.
#[test]
fn a_pole_out_of_reach_changes_nothing() {
    let mut case = Case::new(10, [0.5, 0.05], 0.01);
    case.pole_motion = [0.0, -0.03];
    case.tip_force = -0.5;
    let with = run(&case);
    case.with_pole = false;
    let without = run(&case);
    for (_, p) in &with.contacts {
        assert!(p.gap > 0.0 && p.force == [0.0; 2], "{p:?}");
    }
    for (i, d) in without.map.dofs().iter().enumerate() {
        let j = with.map.index(*d).unwrap();
        let (a, b) = (with.solution.displacements[j], without.solution.displacements[i]);
        // The same Newton path: the extra (inactive) pole DOFs change only the rounding.
        assert!((a - b).abs() < 1e-12, "{d:?}: {a} vs {b}");
    }
    let tip = without.solution.displacements[without.map.index(dof(10, DofKind::Uy)).unwrap()];
    assert!(tip < -0.1, "a large deflection: {tip} m");
}
