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
