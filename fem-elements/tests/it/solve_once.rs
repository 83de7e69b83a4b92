//! The single-solve path `StaticSolver::solve_once` (issue #15, item 7): on a beam on an elastic
//! foundation large enough for its direct path (assembly straight into the profile factor of the
//! reduced system) it gives the general path's solution, checked against that path (assembler,
//! full stiffness, elimination) and against equilibrium and the infinite-beam closed form; and a
//! floating model is still a mechanism, reported as the general path reports it.

use fem_core::{
    Assembler, Constraint, ConstraintMethod, CoreError, DIRECT_MIN_DOFS, Dof, DofKind, DofMap, Element, MatrixKind,
    NodeId, OncePath, Precision, StaticSolution, StaticSolver,
};
use fem_elements::{EulerBernoulliBeam, Spring};

/// Beam elements of the models here: 3000 gives 6003 DOFs, above `DIRECT_MIN_DOFS` (4096).
const N: usize = 3000;

/// A beam element or a foundation spring.
#[derive(Debug, Clone)]
enum Part {
    Beam(EulerBernoulliBeam),
    Spring(Spring),
}

impl Element for Part {
    fn dofs(&self) -> &[Dof] {
        match self {
            Part::Beam(b) => b.dofs(),
            Part::Spring(s) => s.dofs(),
        }
    }
    fn stiffness_into(&self, k: &mut [f64]) {
        match self {
            Part::Beam(b) => b.stiffness_into(k),
            Part::Spring(s) => s.stiffness_into(k),
        }
    }
}

fn uy(node: usize) -> Dof {
    Dof::new(NodeId(node), DofKind::Uy)
}

/// Spring stiffness (N/m) of the foundation of a unit beam (L = 1 m, EI = 1 N·m²) of `n` elements:
/// 1e-6 × 12 EI/h³, a characteristic length of about 25 elements (as in the scale example).
fn spring_stiffness(n: usize) -> f64 {
    let h = 1.0 / n as f64;
    1e-6 * 12.0 / (h * h * h)
}

/// Element `i` of a beam of `n` elements on springs to a ground node `n + 1` (beams first).
fn part(i: usize, n: usize) -> Part {
    let h = 1.0 / n as f64;
    if i < n {
        Part::Beam(EulerBernoulliBeam::try_new(NodeId(i), NodeId(i + 1), h, 1.0, 1.0).unwrap())
    } else {
        Part::Spring(Spring::try_new(uy(i - n), uy(n + 1), spring_stiffness(n)).unwrap())
    }
}

/// The general path on the same elements: assembler, full stiffness, elimination.
fn general(map: &DofMap, elements: &[Part], fixed: &[Constraint], f: &[f64]) -> Result<StaticSolution, CoreError> {
    let asm = Assembler::try_new(map, elements)?;
    let k = asm.assemble(elements, MatrixKind::Stiffness)?;
    let dofs: Vec<Dof> = fixed.iter().map(|c| c.dof).collect();
    let values: Vec<f64> = fixed.iter().map(|c| c.value).collect();
    let mut solver = StaticSolver::try_new(map, asm.pattern().clone(), &dofs, ConstraintMethod::Elimination)?;
    let mut out = StaticSolution::default();
    solver.solve_elements_into(&asm, elements, &k, f, &values, &mut out)?;
    Ok(out)
}

/// Largest entry magnitude of `v`.
fn peak(v: &[f64]) -> f64 {
    v.iter().fold(0.0, |m, x| m.max(x.abs()))
}

/// The largest beam element force (N) in displacements `u`: 12 EI/h³ × max |u|. The rounding
/// of a row of K u is a few ε of it: the reactions and equilibrium sums are exact to that scale,
/// not to the (much smaller) loads, because neighbouring element forces cancel.
fn force_scale(u: &[f64]) -> f64 {
    12.0 * (N as f64).powi(3) * peak(u)
}

/// Loads at a few nodes (N), on the numbering of `map`.
fn loads(map: &DofMap) -> Vec<f64> {
    let mut f = vec![0.0; map.len()];
    for (node, value) in [(N / 2, 1.0), (N / 3, -0.4), (7, 0.25)] {
        f[map.index(uy(node)).unwrap()] = value;
    }
    f
}

#[test]
fn the_direct_path_gives_the_general_solution_with_zero_fixes() {
    let count = 2 * N + 1;
    let elements: Vec<Part> = (0..count).map(|i| part(i, N)).collect();
    let map = DofMap::from_element_fn(count, |i| part(i, N));
    assert_eq!(map, DofMap::from_elements(&elements));
    assert!(map.len() > DIRECT_MIN_DOFS);
    let f = loads(&map);
    let ground = [Constraint { dof: uy(N + 1), value: 0.0 }];
    let (direct, path) = StaticSolver::solve_once(&map, count, |i| part(i, N), &ground, &f).unwrap();
    assert_eq!(path, OncePath::Direct);
    let reference = general(&map, &elements, &ground, &f).unwrap();
    // With zero prescribed values the reduced system, its factor and both substitutions are the
    // same sums in the same order as the general path's: identical displacements.
    assert_eq!(direct.displacements, reference.displacements);
    // The ground reaction is the sum of the 3001 spring forces, here per element, there along
    // the ground's row: the same terms in another grouping, a few ulps of the largest apart.
    let reaction = direct.reactions[0];
    assert!((reaction - reference.reactions[0]).abs() < 1e-12 * reaction.abs(), "{reaction} vs {:?}", reference);
    // Equilibrium of the free body: the ground carries the total load (0.85 N), to the
    // rounding of the solve, at most a rounding of a row of K u (ε × the force scale) in each
    // of the 6003 rows.
    let total: f64 = f.iter().sum();
    let tolerance = map.len() as f64 * f64::EPSILON * force_scale(&direct.displacements);
    assert!((reaction + total).abs() < tolerance, "reaction {reaction}, load {total}, tolerance {tolerance}");
    // The infinite beam on a Winkler foundation k_f (N/m²) under a point load P deflects
    // P β / (2 k_f) under the load, β = (k_f / 4EI)^¼ (1/β = 24 elements); mid-span is 62
    // characteristic lengths from the ends and 21 from the nearest other load, whose influence
    // there is below e^-21 ≈ 1e-9.
    // Discrete springs and cubic elements, 25 per characteristic length, err by O((βh)²)
    // ≈ 2e-3; 1e-2 leaves room for that and fails for any assembly or solve error.
    let k_f = spring_stiffness(N) * N as f64;
    let beta = (k_f / 4.0).powf(0.25);
    let closed_form = beta / (2.0 * k_f);
    let mid = direct.displacements[map.index(uy(N / 2)).unwrap()];
    assert!((mid / closed_form - 1.0).abs() < 1e-2, "{mid} vs {closed_form}");
}

#[test]
fn the_direct_path_gives_the_general_solution_with_prescribed_values() {
    let count = 2 * N + 1;
    let elements: Vec<Part> = (0..count).map(|i| part(i, N)).collect();
    let map = DofMap::from_elements(&elements);
    let f = loads(&map);
    // A rotation and a settlement at the ends as well as the ground: nonzero K_fp ū terms, and
    // fixed DOFs at the start, the end and inside the numbering, given out of order.
    let fixed = [
        Constraint { dof: uy(N), value: -2e-4 },
        Constraint { dof: uy(N + 1), value: 0.0 },
        Constraint { dof: Dof::new(NodeId(0), DofKind::Rz), value: 1e-3 },
        Constraint { dof: uy(N / 4), value: 5e-5 },
    ];
    let (direct, path) = StaticSolver::solve_once(&map, count, |i| elements[i].clone(), &fixed, &f).unwrap();
    assert_eq!(path, OncePath::Direct);
    let reference = general(&map, &elements, &fixed, &f).unwrap();
    for c in &fixed {
        assert_eq!(direct.displacements[map.index(c.dof).unwrap()], c.value);
    }
    // K_fp ū enters the right-hand side per element here and summed there: a relative rounding
    // of a few ε in a few entries of b, which the factor (condition of the Jacobi-scaled system
    // ~1e6 at 25 elements per characteristic length) amplifies to at most ~1e-10; measured
    // differences are ~1e-15 relative, so 1e-12 is a tight and fair bound.
    let scale = peak(&reference.displacements);
    for (i, (a, b)) in direct.displacements.iter().zip(&reference.displacements).enumerate() {
        assert!((a - b).abs() <= 1e-12 * scale, "DOF {i}: {a} vs {b}");
    }
    // Reactions: the same element forces (up to 6e7 N here, cancelling to ~800 N) summed in
    // another grouping: equal to a few roundings of the largest, 16 ε × the force scale.
    let scale = force_scale(&reference.displacements);
    for (a, b) in direct.reactions.iter().zip(&reference.reactions) {
        assert!((a - b).abs() <= 16.0 * f64::EPSILON * scale, "reaction {a} vs {b}");
    }
    // Vertical equilibrium: the translational reactions carry the total load, to the rounding
    // of the solve (as in the test above).
    let vertical: f64 = direct.reactions[0] + direct.reactions[1] + direct.reactions[3];
    let total: f64 = f.iter().sum();
    let tolerance = map.len() as f64 * f64::EPSILON * scale;
    assert!((vertical + total).abs() < tolerance, "{vertical} vs {total}, tolerance {tolerance}");
}

#[test]
fn an_unsupported_beam_on_springs_is_still_a_mechanism() {
    // The ground is not fixed: beam, springs and ground translate together at no energy.
    let count = 2 * N + 1;
    let elements: Vec<Part> = (0..count).map(|i| part(i, N)).collect();
    let map = DofMap::from_elements(&elements);
    let f = loads(&map);
    let err = StaticSolver::solve_once(&map, count, |i| part(i, N), &[], &f).unwrap_err();
    assert!(matches!(err, CoreError::SingularSystem { .. }), "{err}");
    assert_eq!(err, general(&map, &elements, &[], &f).unwrap_err());
}

#[test]
fn a_floating_chain_is_still_a_mechanism() {
    // Beams only, nothing fixed: a rigid translation and a rigid rotation.
    let elements: Vec<Part> = (0..N).map(|i| part(i, N)).collect();
    let map = DofMap::from_elements(&elements);
    let mut f = vec![0.0; map.len()];
    f[map.index(uy(N / 2)).unwrap()] = 1.0;
    let err = StaticSolver::solve_once(&map, N, |i| part(i, N), &[], &f).unwrap_err();
    assert!(matches!(err, CoreError::SingularSystem { .. }), "{err}");
    assert_eq!(err, general(&map, &elements, &[], &f).unwrap_err());
}

#[test]
fn small_models_take_the_general_path() {
    let n = 100;
    let map = DofMap::from_element_fn(2 * n + 1, |i| part(i, n));
    let mut f = vec![0.0; map.len()];
    f[map.index(uy(n / 2)).unwrap()] = 1.0;
    let ground = [Constraint { dof: uy(n + 1), value: 0.0 }];
    let (solution, path) = StaticSolver::solve_once(&map, 2 * n + 1, |i| part(i, n), &ground, &f).unwrap();
    assert_eq!(path, OncePath::General(Precision::F64));
    assert!((solution.reactions[0] + 1.0).abs() < 1e-12, "the ground carries the unit load");
}
