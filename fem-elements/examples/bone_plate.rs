//! A titanium fracture-fixation plate on three screw springs, built on fem-core and fem-elements
//! alone (no model file): the same system as `models/examples/bone-plate.ron`. Prints the screw
//! forces (N) and the deflection under the load (m), and asserts the closed form.
//!
//! `cargo run -p fem-elements --example bone_plate`

use fem_core::{Assembler, ConstraintMethod, Dof, DofKind, DofMap, Element, MatrixKind, NodeId, StaticSolver};
use fem_elements::{EulerBernoulliBeam, Spring};

/// The plate (SI): modulus (Pa), second moment (m⁴), length (m), screw stiffness (N/m), load (N).
pub struct Plate {
    pub e: f64,
    pub i: f64,
    pub length: f64,
    pub k_screw: f64,
    pub load: f64,
}

enum Part {
    Beam(EulerBernoulliBeam),
    Screw(Spring),
}
impl Element for Part {
    fn dofs(&self) -> &[Dof] {
        match self {
            Part::Beam(b) => b.dofs(),
            Part::Screw(s) => s.dofs(),
        }
    }
    fn stiffness_into(&self, k: &mut [f64]) {
        match self {
            Part::Beam(b) => b.stiffness_into(k),
            Part::Screw(s) => s.stiffness_into(k),
        }
    }
}

/// Screw forces k·w at x = 0, L/2, L (N, +y positive) and the deflection at the load, x = L/4 (m).
/// Plate nodes 0..3 at x = 0, L/4 (the load), L/2, L; bone nodes 4, 5, 6 fixed under nodes 0, 2, 3.
pub fn solve(p: &Plate) -> ([f64; 3], f64) {
    let uy = |n| Dof::new(NodeId(n), DofKind::Uy);
    let x = [0.0, p.length / 4.0, p.length / 2.0, p.length];
    let beam = |a: usize| EulerBernoulliBeam::try_new(NodeId(a), NodeId(a + 1), x[a + 1] - x[a], p.e, p.i).unwrap();
    let screw = |plate, bone| Part::Screw(Spring::try_new(uy(bone), uy(plate), p.k_screw).unwrap());
    let mut parts: Vec<Part> = (0..3).map(|a| Part::Beam(beam(a))).collect();
    parts.extend([screw(0, 4), screw(2, 5), screw(3, 6)]);
    let map = DofMap::from_elements(&parts);
    let asm = Assembler::try_new(&map, &parts).unwrap();
    let k = asm.assemble(&parts, MatrixKind::Stiffness).unwrap();
    let bones = [uy(4), uy(5), uy(6)];
    let mut solver = StaticSolver::try_new(&map, asm.pattern().clone(), &bones, ConstraintMethod::Elimination).unwrap();
    let mut f = vec![0.0; map.len()];
    f[map.index(uy(1)).unwrap()] = p.load;
    let u = solver.solve(&k, &f, &[0.0; 3]).unwrap().displacements;
    let w = |n| u[map.index(uy(n)).unwrap()];
    ([0, 2, 3].map(|n| p.k_screw * w(n)), w(1))
}

fn main() {
    // Ti-6Al-4V, 12 mm × 4 mm section, 100 mm long; 1e6 N/m screws; 100 N toward the bone.
    let p = Plate { e: 110e9, i: 12e-3 * 4e-3_f64.powi(3) / 12.0, length: 0.1, k_screw: 1e6, load: -100.0 };
    let ([s1, s2, s3], w_load) = solve(&p);
    println!("screw forces (N, +y): s1 {s1:+.6}, s2 {s2:+.6}, s3 {s3:+.6}; deflection at the load {w_load:+.6e} m");
    // Closed form (derived in tests/tests/it/reuse_core.rs), ψ = k L³/(E I): compatibility at the
    // middle screw gives S2; force and moment balance give S1, S3; the load point is the chord
    // through the end screws plus the simply supported beam's deflection. Exact for Hermite
    // beams loaded at nodes, so only rounding (≪ 1e-9 here) separates the two.
    let (l3_ei, pl) = (p.length.powi(3) / (p.e * p.i), p.load);
    let e2 = pl * (384.0 + 11.0 * p.k_screw * l3_ei) / (1152.0 + 16.0 * p.k_screw * l3_ei);
    let (e1, e3) = (0.75 * pl - e2 / 2.0, 0.25 * pl - e2 / 2.0);
    let w = e1 / p.k_screw + (e3 - e1) / (4.0 * p.k_screw) + l3_ei * (3.0 * pl / 256.0 - 11.0 * e2 / 768.0);
    for (got, want) in [(s1, e1), (s2, e2), (s3, e3), (w_load, w)] {
        assert!((got - want).abs() <= 1e-9 * want.abs(), "{got} vs closed form {want}");
    }
    println!("matches the closed form: S = {e1:+.6} N, {e2:+.6} N, {e3:+.6} N; w = {w:+.6e} m");
}
