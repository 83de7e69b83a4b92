//! Fine meshes and the mechanism check (issue #14): a finely meshed clamped cantilever is solved,
//! while pinned, hinged and floating chains of the same size are still reported as mechanisms;
//! beyond what f64 resolves, the refusal says so instead of claiming a mechanism.
//!
//! The Jacobi-scaled smallest eigenvalue of a clamped cantilever of N Hermite elements is
//! ≈ 0.5 N⁻⁴ (5e-13 at N = 1e3, 5e-17 at N = 1e4): the old absolute bound of 1e-12 refused every
//! cantilever above ~850 elements as a mechanism, and at N = 1e4 the direct solve alone is off by
//! 1.4e-2 (measured), so these tests fail without both the scaled rule and the refinement.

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

/// Length L (m), flexural rigidity EI (N·m²) and tip load P (N) of every beam here.
const L: f64 = 1.0;
const EI: f64 = 1.0;
const P: f64 = 1.0;

/// The penalty β (N/m and N·m/rad alike): the clamp then yields by P/β and rotates by PL/β, which
/// moves the tip by P(1 + L²)/β, a relative 3EI(1/L³ + 1/L)/β = 6e-20 of PL³/3EI.
const PENALTY: ConstraintMethod = ConstraintMethod::Penalty { beta: 1e20 };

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

/// `n` beams of length L/n from node `first` on.
fn beams(first: usize, n: usize) -> impl Iterator<Item = E> {
    let h = L / n as f64;
    (first..first + n).map(move |i| E::B(EulerBernoulliBeam::try_new(NodeId(i), NodeId(i + 1), h, EI, 1.0).unwrap()))
}

/// An assembled structure, solved under different supports.
struct Structure {
    map: DofMap,
    assembler: Assembler,
    k: Vec<f64>,
}

impl Structure {
    fn new(elements: &[E]) -> Self {
        let map = DofMap::from_elements(elements);
        let assembler = Assembler::try_new(&map, elements).unwrap();
        let k = assembler.assemble(elements, MatrixKind::Stiffness).unwrap();
        Self { map, assembler, k }
    }

    /// Solves with the DOFs `fixed` held at zero and P on `loaded`.
    fn solve(&self, fixed: &[Dof], loaded: Dof, method: ConstraintMethod) -> Result<StaticSolution, CoreError> {
        let mut f = vec![0.0; self.map.len()];
        f[self.map.index(loaded).unwrap()] = P;
        let mut solver = StaticSolver::try_new(&self.map, self.assembler.pattern().clone(), fixed, method).unwrap();
        solver.solve(&self.k, &f, &vec![0.0; fixed.len()])
    }
}

#[test]
fn clamped_cantilevers_of_1e3_and_1e4_elements_match_pl3_over_3ei() {
    // The refinement stops once its last correction is below 1e-10 of the solution, and the
    // element entries' own rounding (relative ε, which breaks an element's rigid rotation by
    // ~ε) moves the tip by ~ε·N² ≈ 2e-8 at N = 1e4: 1e-6 bounds both with a wide margin, and
    // the unrefined solve (1.4e-2 off at N = 1e4) misses it.
    let exact = P * L.powi(3) / (3.0 * EI);
    for n in [1000, 10_000] {
        let cantilever = Structure::new(&beams(0, n).collect::<Vec<_>>());
        for method in [ConstraintMethod::Elimination, PENALTY] {
            let solution = cantilever.solve(&[uy(0), rz(0)], uy(n), method);
            let solution = solution.unwrap_or_else(|e| panic!("N = {n}, {method:?}: {e}"));
            let tip = solution.displacements[cantilever.map.index(uy(n)).unwrap()];
            assert!((tip / exact - 1.0).abs() < 1e-6, "N = {n}, {method:?}: tip {tip} m, exact {exact} m");
        }
    }
}

/// The chain of `n` beams with a hinge at its middle: the second half starts at a node of its
/// own, joined to the first half's end node by a stiff spring on Uy only, so it turns freely.
fn hinged(n: usize) -> Vec<E> {
    let mut elements: Vec<E> = beams(0, n / 2).collect();
    elements.extend(beams(n + 1, n - n / 2));
    elements.push(E::S(Spring::try_new(uy(n / 2), uy(n + 1), 24.0 * EI * (n as f64 / L).powi(3)).unwrap()));
    elements
}

/// A chain of `n` springs with stiffnesses between 500 and 1500 N/m (uneven, so that the
/// assembled diagonals round and the floating mode's energy is rounding noise, not exactly 0).
fn floating_springs(n: usize) -> Vec<E> {
    let k = |i: usize| 1e3 * (1.0 + 0.5 * ((7 * i) as f64).sin());
    (0..n).map(|i| E::S(Spring::try_new(uy(i), uy(i + 1), k(i)).unwrap())).collect()
}

fn assert_mechanism(result: Result<StaticSolution, CoreError>, what: &str) {
    match result {
        Err(CoreError::SingularSystem { dofs }) => assert!(!dofs.is_empty(), "{what}: no DOF named"),
        other => panic!("{what}: expected a mechanism, got {:?}", other.map(|s| s.displacements.len())),
    }
}

#[test]
fn pinned_hinged_and_floating_chains_of_1e4_elements_are_mechanisms() {
    let n = 10_000;
    let pinned = Structure::new(&beams(0, n).collect::<Vec<_>>());
    let hinge = Structure::new(&hinged(n));
    // Held at one end, with a second chain floating beside it.
    let mut springs = floating_springs(n);
    springs.extend(floating_springs(n + 3)[n + 1..].iter().cloned());
    let springs = Structure::new(&springs);
    for method in [ConstraintMethod::Elimination, PENALTY] {
        assert_mechanism(pinned.solve(&[uy(0)], uy(n), method), &format!("pinned, {method:?}"));
        assert_mechanism(hinge.solve(&[uy(0), rz(0)], uy(2 * n + 1 - n / 2), method), &format!("hinged, {method:?}"));
        assert_mechanism(springs.solve(&[uy(0)], uy(n), method), &format!("floating, {method:?}"));
    }
}

#[test]
fn at_1e5_elements_f64_cannot_resolve_a_beam_and_says_so() {
    // At N = 1e5 the cantilever's scaled smallest eigenvalue (5e-21) is ~1/300 of the energy
    // that rounding of the assembled entries gives a mechanism (ν ≈ 1.3e-18), and the factor's
    // forward error is O(1): neither the cantilever nor a pinned beam can be solved or told
    // apart in f64. Both are refused as too ill-conditioned, not as a mechanism and not with
    // a wrong answer; a floating spring chain of that size is still a mechanism.
    let n = 100_000;
    let beam = Structure::new(&beams(0, n).collect::<Vec<_>>());
    for method in [ConstraintMethod::Elimination, PENALTY] {
        match beam.solve(&[uy(0), rz(0)], uy(n), method) {
            Err(CoreError::InaccurateFactorization { condition, dofs }) => {
                // A lower bound from the probe: at least 1/ε.
                assert!(condition > 1.0 / f64::EPSILON && !dofs.is_empty(), "{condition}, {dofs:?}");
            }
            other => panic!("{method:?}: expected InaccurateFactorization, got {:?}", other.map(|_| ())),
        }
        assert!(beam.solve(&[uy(0)], uy(n), method).is_err(), "{method:?}: a pinned beam must not be solved");
    }
    let springs = Structure::new(&floating_springs(n));
    assert_mechanism(springs.solve(&[], uy(n), ConstraintMethod::Elimination), "floating chain");
}
