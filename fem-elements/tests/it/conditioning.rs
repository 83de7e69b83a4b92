//! Conditioning against mechanism (issue #14.6): a factorization that fails because stiffnesses
//! are too far apart for f64, or because a value overflows, is reported as such, naming the
//! DOFs or the element, and not as a mechanism; true mechanisms still are. On a follicle-like
//! model with the numbers of Luo et al. 2021: a whisker of 4 beams (nodes 0–4), a stiff wall of
//! 3 beams (nodes 5–8), springs k1–k4 between them and k5, k6 from the wall ends to ground
//! nodes 9 and 10, the ground fixed and the whisker's entrance node turned by 10°.

use fem_core::{
    Assembler, ConstraintMethod, CoreError, Dof, DofKind, DofMap, Element, MatrixKind, NodeId, StaticSolution,
    StaticSolver,
};
use fem_elements::{EulerBernoulliBeam, RigidBeam, Spring};

fn uy(n: usize) -> Dof {
    Dof::new(NodeId(n), DofKind::Uy)
}

/// Whisker EI = 3.5 GPa · π (75 µm)⁴ / 4, in N·m².
fn ei() -> f64 {
    3.5e9 * std::f64::consts::PI * 75e-6f64.powi(4) / 4.0
}

/// Node positions along the whisker (m); the wall nodes sit at the first four.
const X: [f64; 5] = [0.0, 0.2e-3, 0.6e-3, 1.0e-3, 1.5e-3];
/// k1 … k6 in N/m (k5, k6 = 3e3 and 7e3 split k_ext = 1e4 as 3 : 7).
const K: [f64; 6] = [1e3, 7.2e3, 1e5, 1e6, 3e3, 7e3];

#[derive(Debug, Clone)]
enum E {
    B(EulerBernoulliBeam),
    R(RigidBeam),
    S(Spring),
}

impl Element for E {
    fn dofs(&self) -> &[Dof] {
        match self {
            E::B(b) => b.dofs(),
            E::R(r) => r.dofs(),
            E::S(s) => s.dofs(),
        }
    }
    fn stiffness_into(&self, k: &mut [f64]) {
        match self {
            E::B(b) => b.stiffness_into(k),
            E::R(r) => r.stiffness_into(k),
            E::S(s) => s.stiffness_into(k),
        }
    }
}

/// The model with springs `k`, wall rigidity `rigid_factor` × EI and, if `tiny` is given, the
/// second whisker beam split at `X[1] + tiny` by node 11 (a beam of `tiny` m, then the rest).
fn model(k: [f64; 6], rigid_factor: f64, tiny: Option<f64>) -> Vec<E> {
    let beam =
        |a: usize, b: usize, l: f64| E::B(EulerBernoulliBeam::try_new(NodeId(a), NodeId(b), l, ei(), 1.0).unwrap());
    let mut elements = Vec::new();
    for i in 0..4 {
        match tiny {
            Some(t) if i == 1 => elements.extend([beam(1, 11, t), beam(11, 2, X[2] - X[1] - t)]),
            _ => elements.push(beam(i, i + 1, X[i + 1] - X[i])),
        }
    }
    for i in 0..3 {
        let wall = RigidBeam::try_new(NodeId(5 + i), NodeId(6 + i), X[i + 1] - X[i], ei(), rigid_factor).unwrap();
        elements.push(E::R(wall));
    }
    for (i, &ki) in k[..4].iter().enumerate() {
        elements.push(E::S(Spring::try_new(uy(i), uy(5 + i), ki).unwrap()));
    }
    elements.push(E::S(Spring::try_new(uy(5), uy(9), k[4]).unwrap()));
    elements.push(E::S(Spring::try_new(uy(8), uy(10), k[5]).unwrap()));
    elements
}

/// Ground fixed, the entrance node W4 turned by −10°.
const FIXED: [Dof; 3] =
    [Dof::new(NodeId(9), DofKind::Uy), Dof::new(NodeId(10), DofKind::Uy), Dof::new(NodeId(3), DofKind::Rz)];
const PRESCRIBED: [f64; 3] = [0.0, 0.0, -0.17453292519943295];

/// The paper's penalty β = 1e7 E.
fn methods() -> [ConstraintMethod; 2] {
    [ConstraintMethod::Elimination, ConstraintMethod::Penalty { beta: 1e7 * 3.5e9 }]
}

/// Solves `elements` by the general path and, if `varying` names springs (indices into k1 …
/// k6), by the condensed path too, checking that both give the same result.
fn solve(elements: &[E], method: ConstraintMethod, varying: &[usize]) -> Result<StaticSolution, CoreError> {
    let map = DofMap::from_elements(elements);
    let assembler = Assembler::try_new(&map, elements)?;
    let k = assembler.assemble(elements, MatrixKind::Stiffness)?;
    let mut general = StaticSolver::try_new(&map, assembler.pattern().clone(), &FIXED, method)?;
    let f = vec![0.0; map.len()];
    let result = general.solve(&k, &f, &PRESCRIBED);
    if !varying.is_empty() {
        let springs = elements.len() - 6;
        let dofs: Vec<usize> =
            varying.iter().flat_map(|&s| elements[springs + s].dofs().to_vec()).filter_map(|d| map.index(d)).collect();
        let mut condensed = general.clone();
        assert!(condensed.set_varying(&dofs));
        assert_eq!(condensed.solve(&k, &f, &PRESCRIBED).map(|_| ()), result.clone().map(|_| ()), "{method:?}");
    }
    result
}

/// Diagonal stiffness (N/m) of the Uy DOF of whisker node `i` from its beams and spring.
fn whisker_uy_diagonal(i: usize, k: &[f64; 6]) -> f64 {
    let beam = |l: f64| 12.0 * ei() / l.powi(3);
    let left = if i > 0 { beam(X[i] - X[i - 1]) } else { 0.0 };
    let right = if i < 4 { beam(X[i + 1] - X[i]) } else { 0.0 };
    left + right + if i < 4 { k[i] } else { 0.0 }
}

#[test]
fn the_baseline_solves_and_a_floating_wall_is_still_a_mechanism() {
    for method in methods() {
        assert!(solve(&model(K, 1e4, None), method, &[2]).is_ok(), "{method:?}");
        // Every spring at zero: the wall floats. Its stiffness is 1e4 times the whisker's, far
        // from the limit of f64, so this is a mechanism, not ill-conditioning.
        match solve(&model([0.0; 6], 1e4, None), method, &[4, 5]) {
            Err(CoreError::SingularSystem { dofs }) => {
                assert!(dofs.iter().all(|d| (5..9).contains(&d.node.0)), "{method:?}: the wall moves: {dofs:?}")
            }
            other => panic!("{method:?}: expected a mechanism, got {other:?}"),
        }
    }
}

#[test]
fn a_spring_of_1e35_next_to_1e5_is_ill_conditioned_at_its_ends() {
    // k3 = 1e35 N/m between W3 (node 2) and F3 (node 7): their diagonals absorb the whisker's
    // and the wall's beams (~1e5 N/m), so the pair's common motion loses its stiffness.
    let mut k = K;
    k[2] = 1e35;
    for method in methods() {
        match solve(&model(k, 1e4, None), method, &[2]) {
            Err(CoreError::IllConditioned { stiffness_ratio, mut dofs }) => {
                dofs.sort();
                assert_eq!(dofs, [uy(2), uy(7)], "{method:?}: the ends of k3");
                // The softest same-kind neighbour of W3 is W2 (W4 carries k4 = 1e6): ratio
                // diag(W2) / diag(W3), to the rounding of assembly (a few ε).
                let expected = whisker_uy_diagonal(1, &k) / whisker_uy_diagonal(2, &k);
                assert!((stiffness_ratio / expected - 1.0).abs() < 1e-12, "{stiffness_ratio} vs {expected}");
            }
            other => panic!("{method:?}: expected IllConditioned, got {other:?}"),
        }
    }
}

#[test]
fn a_rigid_factor_of_1e30_is_ill_conditioned_at_the_wall() {
    // Wall EI = 1e30 × EI: its diagonals (≥ 12·1e30·EI/(0.4 mm)³ ≈ 1.6e34 N/m) absorb the
    // springs and the whisker (≤ ~1.03e6 N/m at W4), so the wall's rigid motions lose theirs.
    let min_wall = 12.0 * 1e30 * ei() / (X[2] - X[1]).powi(3);
    let max_soft = (0..5).map(|i| whisker_uy_diagonal(i, &K)).fold(K[4].max(K[5]), f64::max);
    for method in methods() {
        match solve(&model(K, 1e30, None), method, &[]) {
            Err(CoreError::IllConditioned { stiffness_ratio, dofs }) => {
                assert!(!dofs.is_empty(), "{method:?}");
                assert!(dofs.iter().all(|d| (5..9).contains(&d.node.0) && d.kind == DofKind::Uy), "{dofs:?}");
                assert!(stiffness_ratio <= max_soft / min_wall, "{stiffness_ratio} > {}", max_soft / min_wall);
            }
            other => panic!("{method:?}: expected IllConditioned, got {other:?}"),
        }
    }
}

#[test]
fn an_element_of_1e_18_m_is_ill_conditioned_at_its_nodes() {
    // A beam of 1e-18 m has 12 EI / L³ ≈ 1e48 N/m: the nodes it joins (1 and 11) absorb their
    // neighbours' stiffness (~1e5 N/m).
    let tiny_uy = 12.0 * ei() / 1e-54;
    let max_soft = (0..5).map(|i| whisker_uy_diagonal(i, &K)).fold(0.0, f64::max);
    for method in methods() {
        match solve(&model(K, 1e4, Some(1e-18)), method, &[]) {
            Err(CoreError::IllConditioned { stiffness_ratio, dofs }) => {
                let mut nodes: Vec<usize> = dofs.iter().map(|d| d.node.0).collect();
                nodes.sort();
                nodes.dedup();
                assert_eq!(nodes, [1, 11], "{method:?}: {dofs:?}");
                assert!(stiffness_ratio <= max_soft / tiny_uy * 2.0, "{stiffness_ratio}");
            }
            other => panic!("{method:?}: expected IllConditioned, got {other:?}"),
        }
    }
}

#[test]
fn an_overflow_names_the_element_or_the_dof() {
    // A beam of 1e-110 m: L³ underflows to 0, so EI/L³ = inf in its own matrix (element 4, the
    // wall's first beam, in assembly order: the whisker has 4 beams before it).
    let mut elements = model(K, 1e4, None);
    elements[4] = E::B(EulerBernoulliBeam::try_new(NodeId(5), NodeId(6), 1e-110, ei(), 1.0).unwrap());
    for method in methods() {
        let expected = CoreError::NonFiniteElement { element: 4, matrix: MatrixKind::Stiffness };
        assert_eq!(solve(&elements, method, &[]).unwrap_err(), expected);
    }
    // Two springs of 1e308 N/m on one DOF: each is finite, their sum at node 1 is inf; the
    // second one added (element 1) overflows.
    let springs = [Spring::try_new(uy(0), uy(1), 1e308).unwrap(), Spring::try_new(uy(1), uy(2), 1e308).unwrap()];
    let map = DofMap::from_elements(&springs);
    let assembler = Assembler::try_new(&map, &springs).unwrap();
    let expected = CoreError::NonFiniteElement { element: 1, matrix: MatrixKind::Stiffness };
    assert_eq!(assembler.assemble(&springs, MatrixKind::Stiffness).unwrap_err(), expected);
    // A finite stiffness of 1e308 plus a penalty β = 1e308 overflows in the factored matrix.
    let spring = [Spring::try_new(uy(0), uy(1), 1e308).unwrap()];
    let map = DofMap::from_elements(&spring);
    let assembler = Assembler::try_new(&map, &spring).unwrap();
    let k = assembler.assemble(&spring, MatrixKind::Stiffness).unwrap();
    let method = ConstraintMethod::Penalty { beta: 1e308 };
    let mut solver = StaticSolver::try_new(&map, assembler.pattern().clone(), &[uy(0)], method).unwrap();
    match solver.solve(&k, &[0.0, 1.0], &[0.0]) {
        Err(CoreError::NonFinite { what }) => assert!(what.contains("node #0 Uy"), "{what}"),
        other => panic!("expected NonFinite, got {other:?}"),
    }
}
