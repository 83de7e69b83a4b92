//! Closed-form checks of the elements through the whole fem-core pipeline: assembly, constraint
//! strategies and the sparse solve.

use fem_core::{
    Assembler, ConstraintMethod, CoreError, Dof, DofKind, DofMap, Element, MatrixKind, NodeId, StaticSolution,
    StaticSolver,
};
use fem_elements::{EulerBernoulliBeam, Spring};

fn uy(n: usize) -> Dof {
    Dof::new(NodeId(n), DofKind::Uy)
}
fn rz(n: usize) -> Dof {
    Dof::new(NodeId(n), DofKind::Rz)
}

/// A clamped-free beam of `n` equal elements and total length `l`, loaded at the tip.
fn cantilever(n: usize, l: f64, ei: f64, load: (DofKind, f64), method: ConstraintMethod) -> (DofMap, StaticSolution) {
    let beams: Vec<EulerBernoulliBeam> =
        (0..n).map(|i| EulerBernoulliBeam::try_new(NodeId(i), NodeId(i + 1), l / n as f64, ei, 1.0).unwrap()).collect();
    let map = DofMap::from_elements(&beams);
    let assembler = Assembler::try_new(&map, &beams).unwrap();
    let k = assembler.assemble(&beams, MatrixKind::Stiffness).unwrap();
    let mut f = vec![0.0; map.len()];
    f[map.index(Dof::new(NodeId(n), load.0)).unwrap()] = load.1;
    let mut solver = StaticSolver::try_new(&map, assembler.pattern().clone(), &[uy(0), rz(0)], method).unwrap();
    let sol = solver.solve(&k, &f, &[0.0, 0.0]).unwrap();
    (map, sol)
}

// Rounding in a well-conditioned banded solve of ~2n equations: relative error a few ulps times
// the condition number of a short cantilever (~1e4), so 1e-10 is a safe bound that a wrong
// matrix entry (an O(1) error) would still violate by many orders of magnitude.
const TIGHT: f64 = 1e-10;
// With the penalty method the constraint is violated by ~K/β; β = 1e7·E here with K entries of
// order EI/L³, so the relative error of any result is ~1e-7 and 1e-6 is a safe bound.
const PENALTY: f64 = 1e-6;

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

#[test]
fn cantilever_tip_load_matches_pl3_over_3ei() {
    let (l, ei, p) = (1.0e-3, 8.7e-8, 1e-3);
    for method in [ConstraintMethod::Elimination, ConstraintMethod::Penalty { beta: 1e7 * 3.5e9 }] {
        let tol = if method == ConstraintMethod::Elimination { TIGHT } else { PENALTY };
        let (map, sol) = cantilever(4, l, ei, (DofKind::Uy, p), method);
        let tip = sol.displacements[map.index(uy(4)).unwrap()];
        let slope = sol.displacements[map.index(rz(4)).unwrap()];
        assert!(rel(tip, p * l.powi(3) / (3.0 * ei)) < tol, "{method:?}: tip {tip}");
        assert!(rel(slope, p * l * l / (2.0 * ei)) < tol, "{method:?}: slope {slope}");
        // Reactions: the clamp pushes back with −P and the moment −P·L.
        assert!(rel(sol.reactions[0], -p) < tol);
        assert!(rel(sol.reactions[1], -p * l) < tol);
    }
}

#[test]
fn cantilever_tip_moment_matches_ml_over_ei() {
    let (l, ei, m) = (2.0, 5.0, 0.3);
    let (map, sol) = cantilever(3, l, ei, (DofKind::Rz, m), ConstraintMethod::Elimination);
    assert!(rel(sol.displacements[map.index(uy(3)).unwrap()], m * l * l / (2.0 * ei)) < TIGHT);
    assert!(rel(sol.displacements[map.index(rz(3)).unwrap()], m * l / ei) < TIGHT);
}

#[test]
fn subdividing_a_beam_leaves_shared_nodal_results_unchanged() {
    // Cubic Hermite elements are exact for end loads, so 2 and 8 elements agree at the nodes they
    // share (x = L/2 and x = L).
    let (l, ei, p) = (1.0, 1.0, 1.0);
    let (map2, coarse) = cantilever(2, l, ei, (DofKind::Uy, p), ConstraintMethod::Elimination);
    let (map8, fine) = cantilever(8, l, ei, (DofKind::Uy, p), ConstraintMethod::Elimination);
    for (c, f) in [(1, 4), (2, 8)] {
        for kind in [DofKind::Uy, DofKind::Rz] {
            let a = coarse.displacements[map2.index(Dof::new(NodeId(c), kind)).unwrap()];
            let b = fine.displacements[map8.index(Dof::new(NodeId(f), kind)).unwrap()];
            assert!(rel(a, b) < TIGHT, "node {c}/{f} {kind}: {a} vs {b}");
        }
    }
    // And the midspan value is the closed form P x²(3L − x)/(6EI) at x = L/2.
    let mid = coarse.displacements[map2.index(uy(1)).unwrap()];
    assert!(rel(mid, p * 0.25 * (3.0 - 0.5) / 6.0) < TIGHT);
}

fn spring_system(
    springs: &[Spring],
    fixed: &[Dof],
    prescribed: &[f64],
    method: ConstraintMethod,
) -> (DofMap, StaticSolution) {
    let map = DofMap::from_elements(springs);
    let assembler = Assembler::try_new(&map, springs).unwrap();
    let k = assembler.assemble(springs, MatrixKind::Stiffness).unwrap();
    let mut solver = StaticSolver::try_new(&map, assembler.pattern().clone(), fixed, method).unwrap();
    let sol = solver.solve(&k, &vec![0.0; map.len()], prescribed).unwrap();
    (map, sol)
}

#[test]
fn springs_in_series_and_parallel() {
    let (k1, k2, d) = (100.0, 300.0, 2e-3);
    for method in [ConstraintMethod::Elimination, ConstraintMethod::Penalty { beta: 1e12 }] {
        // Penalty error ~ k/β = 3e-10.
        let tol = if method == ConstraintMethod::Elimination { TIGHT } else { 1e-8 };
        let series = [Spring::try_new(uy(0), uy(1), k1).unwrap(), Spring::try_new(uy(1), uy(2), k2).unwrap()];
        let (map, sol) = spring_system(&series, &[uy(0), uy(2)], &[0.0, d], method);
        let k_series = k1 * k2 / (k1 + k2);
        assert!(rel(sol.reactions[1], k_series * d) < tol, "{method:?} {:?}", sol);
        assert!(rel(sol.displacements[map.index(uy(1)).unwrap()], k_series * d / k1) < tol);
        let parallel = [Spring::try_new(uy(0), uy(1), k1).unwrap(), Spring::try_new(uy(0), uy(1), k2).unwrap()];
        let (_, sol) = spring_system(&parallel, &[uy(0), uy(1)], &[0.0, d], method);
        assert!(rel(sol.reactions[1], (k1 + k2) * d) < tol);
        assert!(rel(sol.reactions[0], -(k1 + k2) * d) < tol);
    }
}

#[test]
fn unconstrained_stiffness_is_symmetric_with_rigid_body_null_space() {
    let beams: Vec<Box<dyn Element>> = vec![
        Box::new(EulerBernoulliBeam::try_new(NodeId(0), NodeId(1), 0.2, 3.0, 1.0).unwrap()),
        Box::new(EulerBernoulliBeam::try_new(NodeId(1), NodeId(2), 0.5, 3.0, 1.0).unwrap()),
    ];
    let map = DofMap::from_elements(&beams);
    let assembler = Assembler::try_new(&map, &beams).unwrap();
    let k = assembler.assemble(&beams, MatrixKind::Stiffness).unwrap();
    let p = assembler.pattern();
    assert!(p.is_symmetric(&k));
    let x = [0.0, 0.2, 0.7];
    let mut y = vec![0.0; map.len()];
    let scale = k.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
    // Translation: every Uy = 1, Rz = 0. Rotation about the origin: Uy = x, Rz = 1.
    for mode in [|_: f64| (1.0, 0.0), |x: f64| (x, 1.0)] {
        let v: Vec<f64> = map
            .dofs()
            .iter()
            .map(|d| {
                let (u, t) = mode(x[d.node.0]);
                if d.kind == DofKind::Uy { u } else { t }
            })
            .collect();
        p.mul_vec_into(&k, &v, &mut y);
        assert!(y.iter().all(|r| r.abs() <= 1e-13 * scale), "{y:?}");
    }
}

#[test]
fn a_floating_spring_chain_is_reported_as_a_mechanism_naming_its_dofs() {
    // Node 2–3 spring is attached to nothing else: it can translate freely.
    let springs = [Spring::try_new(uy(0), uy(1), 10.0).unwrap(), Spring::try_new(uy(2), uy(3), 10.0).unwrap()];
    let map = DofMap::from_elements(&springs);
    let assembler = Assembler::try_new(&map, &springs).unwrap();
    let k = assembler.assemble(&springs, MatrixKind::Stiffness).unwrap();
    for method in [ConstraintMethod::Elimination, ConstraintMethod::Penalty { beta: 1e9 }] {
        let mut solver = StaticSolver::try_new(&map, assembler.pattern().clone(), &[uy(0)], method).unwrap();
        match solver.solve(&k, &[0.0, 1.0, 0.0, 0.0], &[0.0]) {
            Err(CoreError::SingularSystem { dofs }) => {
                let mut nodes: Vec<usize> = dofs.iter().map(|d| d.node.0).collect();
                nodes.sort();
                assert_eq!(nodes, vec![2, 3], "{method:?}");
            }
            other => panic!("expected a mechanism, got {other:?}"),
        }
    }
}

#[test]
fn a_beam_with_a_hinge_mechanism_is_reported() {
    // A cantilever whose clamp fixes only the translation: it rotates freely about node 0.
    let beams = [EulerBernoulliBeam::try_new(NodeId(0), NodeId(1), 1.0, 1.0, 1.0).unwrap()];
    let map = DofMap::from_elements(&beams);
    let assembler = Assembler::try_new(&map, &beams).unwrap();
    let k = assembler.assemble(&beams, MatrixKind::Stiffness).unwrap();
    let mut solver =
        StaticSolver::try_new(&map, assembler.pattern().clone(), &[uy(0)], ConstraintMethod::Elimination).unwrap();
    let err = solver.solve(&k, &[0.0, 0.0, 1.0, 0.0], &[0.0]).unwrap_err();
    assert!(matches!(err, CoreError::SingularSystem { ref dofs } if dofs.len() == 3), "{err}");
}

#[test]
fn long_beam_on_elastic_foundation_matches_hetenyi() {
    // Infinite beam on a Winkler foundation of modulus k_f (N/m²) under a point load P:
    // u(0) = P β / (2 k_f), β = (k_f / 4EI)^¼ (Hetényi, Beams on Elastic Foundation, 1946).
    // A beam of length 1 m with β = 100 /m is "infinite" (e^(−βL/2) = e^(−50)). The foundation is
    // lumped into a spring k_f·h at each node: second-order accurate in βh = 0.05, so an error of
    // order (βh)² ≈ 2.5e-3; 0.5 % bounds it. The scaled stiffness matrix here has eigenvalues down
    // to ~(βh)⁴/12 ≈ 5e-7, a well-posed but ill-conditioned system that must not be flagged.
    let (n, ei, beta, p) = (2000usize, 1.0, 100.0_f64, 1.0);
    let k_f = 4.0 * ei * beta.powi(4);
    let h = 1.0 / n as f64;
    let ground = NodeId(n + 1);
    let mut elements: Vec<Box<dyn Element>> = Vec::new();
    for i in 0..n {
        elements.push(Box::new(EulerBernoulliBeam::try_new(NodeId(i), NodeId(i + 1), h, ei, 1.0).unwrap()));
    }
    for i in 0..=n {
        let share = if i == 0 || i == n { 0.5 } else { 1.0 };
        elements.push(Box::new(Spring::try_new(uy(i), Dof::new(ground, DofKind::Uy), share * k_f * h).unwrap()));
    }
    let map = DofMap::from_elements(&elements);
    let assembler = Assembler::try_new(&map, &elements).unwrap();
    let k = assembler.assemble(&elements, MatrixKind::Stiffness).unwrap();
    let mut f = vec![0.0; map.len()];
    f[map.index(uy(n / 2)).unwrap()] = p;
    for method in [ConstraintMethod::Elimination, ConstraintMethod::Penalty { beta: 1e20 }] {
        let mut solver =
            StaticSolver::try_new(&map, assembler.pattern().clone(), &[Dof::new(ground, DofKind::Uy)], method).unwrap();
        let sol = solver.solve(&k, &f, &[0.0]).unwrap();
        let u_mid = sol.displacements[map.index(uy(n / 2)).unwrap()];
        assert!(rel(u_mid, p * beta / (2.0 * k_f)) < 5e-3, "{method:?}: {u_mid}");
        // The ground reaction carries the whole load.
        assert!(rel(sol.reactions[0], -p) < 1e-6, "{method:?}: {}", sol.reactions[0]);
    }
}

#[test]
fn conical_cantilever_tip_deflection_converges_to_the_closed_form() {
    // Cantilever clamped at x = 0 (radius R0), tip at x = L (radius R1), tip load P. By the unit-load
    // method δ = ∫ P (L − x)² / (E I(x)) dx with I = π r⁴ / 4 and r = R0 + s x, s = (R1 − R0)/L:
    //   δ = 4P / (E π s³) · [ R1²/(3 R0³) − R1/R0² + 1/R0 − 1/(3 R1) ].
    // Rat whisker-like numbers: L = 40 mm, R0 = 75 µm, R1 = 5 µm, E = 3.5 GPa.
    use fem_elements::TaperedBeam;
    let (l, r0, r1, e, p): (f64, f64, f64, f64, f64) = (0.04, 75e-6, 5e-6, 3.5e9, 1e-6);
    let s = (r1 - r0) / l;
    let exact = 4.0 * p / (e * std::f64::consts::PI * s.powi(3))
        * (r1 * r1 / (3.0 * r0.powi(3)) - r1 / (r0 * r0) + 1.0 / r0 - 1.0 / (3.0 * r1));
    let tip = |n: usize| -> f64 {
        let h = l / n as f64;
        let radius = |i: usize| r0 + (r1 - r0) * i as f64 / n as f64;
        let beams: Vec<TaperedBeam> = (0..n)
            .map(|i| TaperedBeam::try_new(NodeId(i), NodeId(i + 1), h, e, radius(i), radius(i + 1)).unwrap())
            .collect();
        let map = DofMap::from_elements(&beams);
        let assembler = Assembler::try_new(&map, &beams).unwrap();
        let k = assembler.assemble(&beams, MatrixKind::Stiffness).unwrap();
        let mut f = vec![0.0; map.len()];
        f[map.index(uy(n)).unwrap()] = p;
        let mut solver =
            StaticSolver::try_new(&map, assembler.pattern().clone(), &[uy(0), rz(0)], ConstraintMethod::Elimination)
                .unwrap();
        solver.solve(&k, &f, &[0.0, 0.0]).unwrap().displacements[map.index(uy(n)).unwrap()]
    };
    let (coarse, fine) = (rel(tip(10), exact), rel(tip(80), exact));
    // The Hermite interpolation is not the exact deflection of a taper, so the error falls with
    // refinement (observed second order); 80 elements for a 15:1 taper must be within 1e-3, and
    // refining must help by more than an order of magnitude.
    assert!(fine < 1e-3, "80 elements: relative error {fine}");
    assert!(fine < coarse / 10.0, "no convergence: {coarse} -> {fine}");
}
