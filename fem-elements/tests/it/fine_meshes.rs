//! Fine meshes and the mechanism check (issue #14): a finely meshed clamped cantilever is solved,
//! while pinned, hinged and floating chains of the same size are still reported as mechanisms;
//! up to 10⁴ elements in f64, at 10⁵ in double-double (f64 cannot resolve it and says so, and
//! `solve_elements_into` then solves again in double-double).
//!
//! The Jacobi-scaled smallest eigenvalue of a clamped cantilever of N Hermite elements is
//! ≈ 0.5 N⁻⁴ (5e-13 at N = 1e3, 5e-17 at N = 1e4, 5e-21 at 1e5): the old absolute bound of 1e-12
//! refused every cantilever above ~850 elements as a mechanism, and at N = 1e4 the direct solve
//! alone is off by 1.4e-2 (measured), so these tests fail without both the scaled rule and the
//! refinement; at 1e5 the f64 factor's forward error is O(1), and the rounding of the f64 element
//! entries alone moves the tip by ~ε·N² ≈ 2e-6, so that test fails without double-double
//! element matrices, assembly and factorization.

use fem_core::{
    Assembler, ConstraintMethod, CoreError, Dof, DofKind, DofMap, DoubleDouble, Element, MatrixKind, NodeId, Precision,
    StaticSolution, StaticSolver,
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
    fn stiffness_extended_into(&self, k: &mut [DoubleDouble]) {
        match self {
            E::B(b) => b.stiffness_extended_into(k),
            E::S(s) => s.stiffness_extended_into(k),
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
    elements: Vec<E>,
    map: DofMap,
    assembler: Assembler,
    k: Vec<f64>,
}

impl Structure {
    fn new(elements: Vec<E>) -> Self {
        let map = DofMap::from_elements(&elements);
        let assembler = Assembler::try_new(&map, &elements).unwrap();
        let k = assembler.assemble(&elements, MatrixKind::Stiffness).unwrap();
        Self { elements, map, assembler, k }
    }

    /// A solver with the DOFs `fixed` held at zero, the load vector with P on `loaded`, and
    /// the prescribed values.
    fn setup(&self, fixed: &[Dof], loaded: Dof, method: ConstraintMethod) -> (StaticSolver, Vec<f64>, Vec<f64>) {
        let mut f = vec![0.0; self.map.len()];
        f[self.map.index(loaded).unwrap()] = P;
        let solver = StaticSolver::try_new(&self.map, self.assembler.pattern().clone(), fixed, method).unwrap();
        (solver, f, vec![0.0; fixed.len()])
    }

    /// Solves in f64 only.
    fn solve(&self, fixed: &[Dof], loaded: Dof, method: ConstraintMethod) -> Result<StaticSolution, CoreError> {
        let (mut solver, f, prescribed) = self.setup(fixed, loaded, method);
        solver.solve(&self.k, &f, &prescribed)
    }

    /// Solves in the precision the system needs, and says which.
    fn solve_as_needed(
        &self,
        fixed: &[Dof],
        loaded: Dof,
        method: ConstraintMethod,
    ) -> Result<(StaticSolution, Precision), CoreError> {
        let (mut solver, f, prescribed) = self.setup(fixed, loaded, method);
        let mut out = StaticSolution::default();
        let precision =
            solver.solve_elements_into(&self.assembler, &self.elements, &self.k, &f, &prescribed, &mut out)?;
        Ok((out, precision))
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
        let cantilever = Structure::new(beams(0, n).collect());
        for method in [ConstraintMethod::Elimination, PENALTY] {
            let solution = cantilever.solve(&[uy(0), rz(0)], uy(n), method);
            let solution = solution.unwrap_or_else(|e| panic!("N = {n}, {method:?}: {e}"));
            let tip = solution.displacements[cantilever.map.index(uy(n)).unwrap()];
            assert!((tip / exact - 1.0).abs() < 1e-6, "N = {n}, {method:?}: tip {tip} m, exact {exact} m");
            // Where f64 suffices, choosing the precision by need changes nothing, bit for bit.
            let (same, precision) = cantilever.solve_as_needed(&[uy(0), rz(0)], uy(n), method).unwrap();
            assert_eq!((same, precision), (solution, Precision::F64), "N = {n}, {method:?}");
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
    let pinned = Structure::new(beams(0, n).collect());
    let hinge = Structure::new(hinged(n));
    // Held at one end, with a second chain floating beside it.
    let mut springs = floating_springs(n);
    springs.extend(floating_springs(n + 3)[n + 1..].iter().cloned());
    let springs = Structure::new(springs);
    for method in [ConstraintMethod::Elimination, PENALTY] {
        assert_mechanism(pinned.solve(&[uy(0)], uy(n), method), &format!("pinned, {method:?}"));
        assert_mechanism(hinge.solve(&[uy(0), rz(0)], uy(2 * n + 1 - n / 2), method), &format!("hinged, {method:?}"));
        assert_mechanism(springs.solve(&[uy(0)], uy(n), method), &format!("floating, {method:?}"));
    }
}

/// A 10⁵-element chain is slow to assemble and solve unoptimised; fem-core and fem-elements
/// are optimised in the dev profile (see Cargo.toml), which keeps this test to seconds.
const N_FINE: usize = 100_000;

#[test]
fn at_1e5_elements_f64_says_it_cannot_and_double_double_solves_the_cantilever() {
    // f64 alone: the factor's forward error is O(1) and the cantilever's scaled smallest
    // eigenvalue (5e-21) is ~1/300 of the energy that rounding of the f64 entries gives a
    // mechanism, so f64 refuses, as too ill-conditioned for f64 (not as a mechanism and not with
    // a wrong answer). By need: double-double element matrices, assembly and factor (scaled
    // condition ~2e20, forward error ~2e20 × 5e-32 ≈ 1e-11, entry rounding moving the tip by
    // ~ε₂·N² ≈ 5e-22): within 1e-6 of PL³/3EI with a margin of 1e4 at least (the penalty's own
    // error is 6e-20, see PENALTY).
    let n = N_FINE;
    let exact = P * L.powi(3) / (3.0 * EI);
    let beam = Structure::new(beams(0, n).collect());
    for method in [ConstraintMethod::Elimination, PENALTY] {
        match beam.solve(&[uy(0), rz(0)], uy(n), method) {
            Err(CoreError::InaccurateFactorization { condition, dofs, precision: Precision::F64 }) => {
                // A lower bound from the probe: at least 1/ε.
                assert!(condition > 1.0 / f64::EPSILON && !dofs.is_empty(), "{condition}, {dofs:?}");
            }
            other => panic!("{method:?}: expected InaccurateFactorization in f64, got {:?}", other.map(|_| ())),
        }
        let (solution, precision) =
            beam.solve_as_needed(&[uy(0), rz(0)], uy(n), method).unwrap_or_else(|e| panic!("{method:?}: {e}"));
        assert_eq!(precision, Precision::DoubleDouble);
        let tip = solution.displacements[beam.map.index(uy(n)).unwrap()];
        assert!((tip / exact - 1.0).abs() < 1e-6, "{method:?}: tip {tip} m, exact {exact} m");
        // The clamp carries the load: reaction −P (N) and moment −PL (N·m), to the same 1e-6.
        let [force, moment] = solution.reactions[..] else { panic!("two reactions") };
        assert!((force + P).abs() < 1e-6 * P && (moment + P * L).abs() < 1e-6 * P * L, "{force} N, {moment} N·m");
    }
}

#[test]
fn pinned_hinged_and_floating_chains_of_1e5_elements_are_mechanisms_in_double_double_too() {
    let n = N_FINE;
    let pinned = Structure::new(beams(0, n).collect());
    let hinge = Structure::new(hinged(n));
    let mut springs = floating_springs(n);
    springs.extend(floating_springs(n + 3)[n + 1..].iter().cloned());
    let springs = Structure::new(springs);
    for method in [ConstraintMethod::Elimination, PENALTY] {
        let mechanism = |r: Result<(StaticSolution, Precision), CoreError>| r.map(|(s, _)| s);
        assert_mechanism(mechanism(pinned.solve_as_needed(&[uy(0)], uy(n), method)), &format!("pinned, {method:?}"));
        let hinged = hinge.solve_as_needed(&[uy(0), rz(0)], uy(2 * n + 1 - n / 2), method);
        assert_mechanism(mechanism(hinged), &format!("hinged, {method:?}"));
        assert_mechanism(mechanism(springs.solve_as_needed(&[uy(0)], uy(n), method)), &format!("floating, {method:?}"));
    }
}
