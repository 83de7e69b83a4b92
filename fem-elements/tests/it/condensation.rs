//! Static condensation (`StaticSolver::set_varying`) against the general path: the same
//! displacements and reactions for any values of the varying springs, correct results when the
//! declaration is wrong, and the same mechanism report.

use fem_core::{
    Assembler, ConstraintMethod, CoreError, Dof, DofKind, DofMap, Element, MatrixKind, NodeId, StaticSolution,
    StaticSolver,
};
use fem_elements::{EulerBernoulliBeam, Spring};
use proptest::prelude::*;

#[derive(Debug, Clone)]
enum E {
    B(EulerBernoulliBeam),
    S(Spring),
}

impl Element for E {
    fn dofs(&self) -> &[Dof] {
        match self {
            E::B(b) => b.dofs(),
            E::S(s) => s.dofs(),
        }
    }
    fn stiffness_into(&self, k: &mut [f64]) {
        match self {
            E::B(b) => b.stiffness_into(k),
            E::S(s) => s.stiffness_into(k),
        }
    }
}

fn uy(n: usize) -> Dof {
    Dof::new(NodeId(n), DofKind::Uy)
}
fn rz(n: usize) -> Dof {
    Dof::new(NodeId(n), DofKind::Rz)
}

/// A follicle-like model: a whisker of 4 beams (nodes 0–4) and a stiff wall of 3 beams
/// (nodes 5–8), springs `k[0..4]` between whisker node i and wall node 5 + i, springs `k[4..6]`
/// from wall nodes 5 and 8 to ground node 9; the whisker's apex (node 4) is driven by prescribed
/// Uy and Rz, ground is fixed.
fn model(k: &[f64; 6]) -> (DofMap, Vec<E>, Vec<Dof>) {
    let (l, ei) = (0.25e-3, 1e-7);
    let mut elements = Vec::new();
    for i in 0..4 {
        elements.push(E::B(EulerBernoulliBeam::try_new(NodeId(i), NodeId(i + 1), l, ei, 1.0).unwrap()));
    }
    for i in 5..8 {
        elements
            .push(E::B(EulerBernoulliBeam::try_new(NodeId(i), NodeId(i + 1), l * 4.0 / 3.0, 1e4 * ei, 1.0).unwrap()));
    }
    for (i, &ki) in k[..4].iter().enumerate() {
        elements.push(E::S(Spring::try_new(uy(i), uy(5 + i.min(3)), ki).unwrap()));
    }
    elements.push(E::S(Spring::try_new(uy(5), uy(9), k[4]).unwrap()));
    elements.push(E::S(Spring::try_new(uy(8), uy(9), k[5]).unwrap()));
    let map = DofMap::from_elements(&elements);
    (map, elements, vec![uy(4), rz(4), uy(9)])
}

const PRESCRIBED: [f64; 3] = [0.0, 0.1745, 0.0];

fn methods() -> [ConstraintMethod; 2] {
    [ConstraintMethod::Elimination, ConstraintMethod::Penalty { beta: 1e7 * 3.5e9 }]
}

struct Pair {
    general: StaticSolver,
    condensed: StaticSolver,
    assembler: Assembler,
    map: DofMap,
}

impl Pair {
    fn new(k: &[f64; 6], varying_springs: &[usize], method: ConstraintMethod) -> Self {
        let (map, elements, constrained) = model(k);
        let assembler = Assembler::try_new(&map, &elements).unwrap();
        let general = StaticSolver::try_new(&map, assembler.pattern().clone(), &constrained, method).unwrap();
        let mut condensed = general.clone();
        let dofs: Vec<usize> = varying_springs
            .iter()
            .flat_map(|&s| elements[7 + s].dofs().to_vec())
            .filter_map(|d| map.index(d))
            .collect();
        assert!(condensed.set_varying(&dofs), "a few DOFs of a 20-DOF system are condensed");
        // Each spring adds its two Uy DOFs, less the ground's if eliminated.
        let mut expected: Vec<Dof> = varying_springs.iter().flat_map(|&s| elements[7 + s].dofs().to_vec()).collect();
        expected.sort_by_key(|d| (d.node.0, d.kind.slot()));
        expected.dedup();
        if method == ConstraintMethod::Elimination {
            expected.retain(|d| !constrained.contains(d));
        }
        assert_eq!(condensed.n_condensed(), expected.len());
        Self { general, condensed, assembler, map }
    }

    fn solve(&mut self, k: &[f64; 6]) -> (Result<StaticSolution, CoreError>, Result<StaticSolution, CoreError>) {
        let (_, elements, _) = model(k);
        let values = self.assembler.assemble(&elements, MatrixKind::Stiffness).unwrap();
        let f = vec![0.0; self.map.len()];
        (self.general.solve(&values, &f, &PRESCRIBED), self.condensed.solve(&values, &f, &PRESCRIBED))
    }
}

/// Relative difference on the largest entry: rounding of two factorizations of the same system.
fn max_rel(a: &[f64], b: &[f64]) -> f64 {
    let scale = a.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
    a.iter().zip(b).fold(0.0_f64, |m, (x, y)| m.max((x - y).abs())) / scale
}

// The two paths factor the same matrix in different orders; with stiffnesses spanning 1e2–1e6
// N/m, a stiff wall (1e4 EI) and β = 3.5e16 the condition number is ~1e12, so differences of
// a few 1e-16 × 1e12 are rounding. 1e-8 is far below any wrong entry (an O(1) change).
const AGREE: f64 = 1e-8;

proptest! {
    #[test]
    fn condensed_solves_equal_the_general_path(
        base in proptest::array::uniform6(2.0f64..6.0),
        sweep in proptest::collection::vec((2.0f64..6.0, 2.0f64..6.0), 1..20),
        elimination in any::<bool>(),
    ) {
        let method = methods()[usize::from(!elimination)];
        let mut k = base.map(|e| 10f64.powf(e));
        let mut pair = Pair::new(&k, &[1, 2], method);
        for (a, b) in sweep {
            (k[1], k[2]) = (10f64.powf(a), 10f64.powf(b));
            let (g, c) = pair.solve(&k);
            let (g, c) = (g.unwrap(), c.unwrap());
            prop_assert!(max_rel(&g.displacements, &c.displacements) < AGREE);
            prop_assert!(max_rel(&g.reactions, &c.reactions) < AGREE);
        }
    }

    /// A spring declared static that changes anyway: the cache notices and condenses afresh.
    #[test]
    fn a_wrong_declaration_costs_time_not_correctness(
        values in proptest::collection::vec(proptest::array::uniform6(2.0f64..6.0), 1..10),
    ) {
        let mut pair = Pair::new(&[1e4; 6], &[1, 2], ConstraintMethod::Elimination);
        for v in values {
            let k = v.map(|e| 10f64.powf(e));
            let (g, c) = pair.solve(&k);
            prop_assert!(max_rel(&g.unwrap().displacements, &c.unwrap().displacements) < AGREE);
        }
    }
}

/// The wall held only by varying springs: with them at zero the wall floats. Both paths report
/// the same mechanism; between such points the condensed path still solves the sound ones.
/// Two layouts: the face springs k5, k6 swept (the wall's end DOFs vary), and the whisker–wall
/// springs k2, k3 swept with every other spring at zero (the floating mode then lives in the
/// Schur complement, whose pivots are rounding noise: only the Rayleigh check can tell).
#[test]
fn mechanisms_are_reported_as_by_the_general_path() {
    let layouts: [(usize, usize, [f64; 6]); 2] = [(4, 5, [1e4; 6]), (1, 2, [0.0, 1e4, 1e4, 0.0, 0.0, 0.0])];
    for method in methods() {
        for (sa, sb, mut k) in layouts {
            let mut pair = Pair::new(&k, &[sa, sb], method);
            for (ka, kb) in [(1e3, 1e5), (0.0, 0.0), (2e4, 3e3), (0.0, 0.0)] {
                (k[sa], k[sb]) = (ka, kb);
                let (g, c) = pair.solve(&k);
                match (g, c) {
                    (Ok(g), Ok(c)) => assert!(max_rel(&g.displacements, &c.displacements) < AGREE),
                    (Err(CoreError::SingularSystem { dofs: a }), Err(CoreError::SingularSystem { dofs: b })) => {
                        assert_eq!(a, b);
                        assert!(a.iter().any(|d| (5..9).contains(&d.node.0)), "the wall is named: {a:?}");
                    }
                    (g, c) => panic!("{method:?}, springs {sa}, {sb} at {ka}, {kb}: general {g:?}, condensed {c:?}"),
                }
            }
        }
    }
}

/// When the static part alone is a mechanism (here the wall hangs on the varying k5 only and
/// can turn about it), A_SS is singular: the condensed path declines, the general one reports
/// the mechanism, and once a static spring holds the wall again the cache condenses afresh.
#[test]
fn a_singular_static_part_falls_back_to_the_general_path() {
    let mut k = [0.0, 0.0, 0.0, 0.0, 1e4, 0.0];
    let mut pair = Pair::new(&k, &[4], ConstraintMethod::Elimination);
    for k5 in [1e4, 2e4] {
        k[4] = k5;
        match pair.solve(&k) {
            (Err(CoreError::SingularSystem { dofs: a }), Err(CoreError::SingularSystem { dofs: b })) => {
                assert_eq!(a, b)
            }
            other => panic!("both paths must report the floating wall: {other:?}"),
        }
    }
    k = [1e4, 2e4, 3e4, 4e4, 5e3, 6e3];
    let (g, c) = pair.solve(&k);
    assert!(max_rel(&g.unwrap().displacements, &c.unwrap().displacements) < AGREE);
}
