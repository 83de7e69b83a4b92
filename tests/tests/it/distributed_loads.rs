//! Distributed loads, self-weight and internal forces along frame members (issue #11, items 3,
//! 4 and the distributed-load part of 7), each against its closed form, statics or a second
//! way to write the same load.
//!
//! For a uniform member the consistent nodal loads are the exact fixed-end forces and the
//! shape functions plus the clamped particular solution are the exact deflection, so the closed
//! forms hold to rounding (1e-9 relative covers solves whose entries span EA/L ~ 1e9 to
//! 12EI/L³ ~ 1e5) unless a comment says otherwise.

use fem_core::{Dof, DofKind};
use fem_model::results::{all_member_forces, end_forces, member_forces};
use fem_model::{BcMethod, Model, Solution};

const E: f64 = 2.0e11;
const AREA: f64 = 4.0e-4;
const I: f64 = 3.0e-6;

fn solve(text: &str) -> (Model, Solution) {
    let model = Model::from_ron(text, "loads.ron").unwrap_or_else(|e| panic!("{e}\n{text}"));
    let solution = model.solve(&[], BcMethod::Elimination).unwrap_or_else(|e| panic!("{e}\n{text}"));
    (model, solution)
}

fn close(a: f64, b: f64, rel: f64) -> bool {
    (a - b).abs() <= rel * b.abs().max(f64::MIN_POSITIVE)
}

/// A straight Plane beam from (0, 0) along angle `alpha` of length `l` in `n` elements named
/// b0.., nodes n0..n{n}, with `constraints` and `loads` (RON text) and extra beam fields.
fn straight(n: usize, l: f64, alpha: f64, extra: &str, constraints: &str, loads: &str) -> String {
    let (c, s) = (alpha.cos(), alpha.sin());
    let nodes: String = (0..=n)
        .map(|k| {
            let t = l * k as f64 / n as f64;
            format!("Node(name: \"n{k}\", x: {:e}, y: {:e}),", t * c, t * s)
        })
        .collect();
    let elements: String = (0..n)
        .map(|k| {
            format!(
                "Beam(name: \"b{k}\", from: \"n{k}\", to: \"n{}\", youngs_modulus: {E:e}, \
                 section: General(second_moment_of_area: {I:e}, area: {AREA:e}){extra}),",
                k + 1
            )
        })
        .collect();
    format!(
        "Model(schema_version: 1, name: \"straight\", dimension: Plane, nodes: [{nodes}], elements: [{elements}],
         constraints: [{constraints}], loads: [{loads}])"
    )
}

fn fix(node: &str, kinds: &[&str]) -> String {
    kinds.iter().map(|k| format!("Fix(node: \"{node}\", dof: {k}),")).collect()
}

/// A uniform load on every element of an n-element beam.
fn on_every(n: usize, from: [f64; 3], to: Option<[f64; 3]>, axes: &str) -> String {
    let v = |q: [f64; 3]| format!("({:e}, {:e}, {:e})", q[0], q[1], q[2]);
    (0..n)
        .map(|k| {
            let to = to.map(|t| format!(", to: {}", v(t))).unwrap_or_default();
            format!("Distributed(element: \"b{k}\", axes: {axes}, from: {}{to}),", v(from))
        })
        .collect()
}

/// (N, V, M, uy) at s (m along an n-element beam of length l along x, at a tenth of an
/// element: the stations of `member_forces` at 11 per member).
fn at(model: &Model, sol: &Solution, s: f64, l: f64, n: usize) -> (f64, f64, f64, f64) {
    let e = ((s / l * n as f64) as usize).min(n - 1);
    let m = member_forces(model, sol, e, 11).unwrap();
    let k = ((s - e as f64 * l / n as f64) / m.length * 10.0).round() as usize;
    assert!((m.s[k] + e as f64 * l / n as f64 - s).abs() <= 1e-12 * l, "s = {s} is a station");
    (m.axial[k], m.shear[k], m.moment[k], m.displacement[k][1])
}

#[test]
fn uniform_load_midspan_moment_and_deflection_are_exact_for_every_mesh_and_lumped_loads_converge() {
    // Uniform q downward on a beam of span L. Simply supported: M(L/2) = qL²/8 (sagging, +),
    // δ(L/2) = 5qL⁴/384EI. Clamped at both ends: M(L/2) = qL²/24, M(0) = −qL²/12,
    // δ(L/2) = qL⁴/384EI. With consistent loads every mesh, even one element (midspan inside it:
    // the particular solution), gives these to rounding.
    let (l, q) = (3.0, 2.0e3);
    let clamp = ["Ux", "Uy", "Rz"];
    for n in [1usize, 2, 3, 4, 8] {
        let end = format!("n{n}");
        let simply = format!("{}{}", fix("n0", &["Ux", "Uy"]), fix(&end, &["Uy"]));
        let clamped = format!("{}{}", fix("n0", &clamp), fix(&end, &clamp));
        let load = on_every(n, [0.0, -q, 0.0], None, "Global");
        for (constraints, m_mid, m_end, delta) in [
            (simply, q * l * l / 8.0, 0.0, 5.0 * q * l.powi(4) / (384.0 * E * I)),
            (clamped, q * l * l / 24.0, -q * l * l / 12.0, q * l.powi(4) / (384.0 * E * I)),
        ] {
            let (model, sol) = solve(&straight(n, l, 0.0, "", &constraints, &load));
            let (_, v, m, d) = at(&model, &sol, l / 2.0, l, n);
            assert!(close(m, m_mid, 1e-9), "n = {n}: M(L/2) = {m} vs {m_mid}");
            assert!(v.abs() <= 1e-9 * q * l, "n = {n}: V(L/2) = {v}");
            assert!(close(d, -delta, 1e-9), "n = {n}: δ = {d} vs {}", -delta);
            let (_, _, m0, _) = at(&model, &sol, 0.0, l, n);
            assert!((m0 - m_end).abs() <= 1e-9 * m_mid, "n = {n}: M(0) = {m0} vs {m_end}");
        }
    }
    // The same clamped beam with the load lumped as nodal forces qL/n at the interior nodes
    // (the ends' shares go straight into the clamps): the midspan moment is only approximate
    // and converges as the mesh is refined. n = 2: a midspan force qL/2 gives PL/8 = qL²/16,
    // 50 % above qL²/24; then the error falls as h² (by 4 per halving: at least 3.5 asked).
    let mut errors = Vec::new();
    for n in [2usize, 4, 8, 16] {
        let constraints = format!("{}{}", fix("n0", &clamp), fix(&format!("n{n}"), &clamp));
        let nodal: String =
            (1..n).map(|k| format!("Force(node: \"n{k}\", dof: Uy, value: {:e}),", -q * l / n as f64)).collect();
        let (model, sol) = solve(&straight(n, l, 0.0, "", &constraints, &nodal));
        let (_, _, m, _) = at(&model, &sol, l / 2.0, l, n);
        errors.push((m - q * l * l / 24.0).abs() / (q * l * l / 24.0));
    }
    assert!((errors[0] - 0.5).abs() < 1e-9, "{errors:?}");
    for w in errors.windows(2) {
        assert!(w[1] < w[0] / 3.5 && w[1] > 0.0, "lumped loads converge as h²: {errors:?}");
    }
}

#[test]
fn cantilever_under_uniform_and_triangular_load() {
    // An inclined cantilever (α = 0.4 rad), clamped at n0, in 2 elements, load across its axis
    // given in local axes. Uniform q: tip v = −qL⁴/8EI, root M = −qL²/2, root V = −qL (the
    // section force on the +x face, V = −dM/ds: minus the root's upward reaction qL). Triangular, q₀ at the root
    // falling to 0 at the tip: tip v = −q₀L⁴/30EI, root M = −q₀L²/6.
    let (l, q) = (2.0, 1.5e3);
    let root = fix("n0", &["Ux", "Uy", "Rz"]);
    let (model, sol) = solve(&straight(2, l, 0.4, "", &root, &on_every(2, [0.0, -q, 0.0], None, "Local")));
    let tip = member_forces(&model, &sol, 1, 2).unwrap().displacement[1];
    let (c, s) = (0.4_f64.cos(), 0.4_f64.sin());
    let across = -tip[0] * s + tip[1] * c;
    assert!(close(across, -q * l.powi(4) / (8.0 * E * I), 1e-9), "tip {across}");
    let (_, v0, m0, _) = at(&model, &sol, 0.0, l, 2);
    assert!(close(m0, -q * l * l / 2.0, 1e-9) && close(v0, -q * l, 1e-9), "root M {m0}, V {v0}");
    // The triangle over two elements: 0 at the tip, q₀/2 at the middle node, q₀ at the root.
    let loads = format!(
        "Distributed(element: \"b0\", axes: Local, from: (0, {:e}, 0), to: (0, {:e}, 0)),
         Distributed(element: \"b1\", axes: Local, from: (0, {:e}, 0), to: (0, 0, 0)),",
        -q,
        -q / 2.0,
        -q / 2.0
    );
    let (model, sol) = solve(&straight(2, l, 0.4, "", &root, &loads));
    let tip = member_forces(&model, &sol, 1, 2).unwrap().displacement[1];
    let across = -tip[0] * s + tip[1] * c;
    assert!(close(across, -q * l.powi(4) / (30.0 * E * I), 1e-9), "tip {across}");
    let (_, _, m0, _) = at(&model, &sol, 0.0, l, 2);
    assert!(close(m0, -q * l * l / 6.0, 1e-9), "root M {m0}");
    // The end forces of the root element include its fixed-end forces: at the root they equal
    // minus the section forces there (see fem_model::results), so M_end = q₀L²/6.
    let f = end_forces(&model, &sol, 0);
    assert!(close(f.moment[0], q * l * l / 6.0, 1e-9), "end moment {:?}", f.moment);
}

#[test]
fn internal_forces_at_interior_points_match_statics() {
    // Simply supported, one element, triangular load 0 at x = 0 rising to q₀ at x = L
    // (downward): R_a = q₀L/6, M(x) = q₀x(L² − x²)/(6L), V(x) = −dM/dx = −q₀(L² − 3x²)/(6L)
    // (cubic and quadratic: a nodal interpolation would miss them). An axial load p along the
    // member, with the far end free in x, gives N(x) = p(L − x)... here the x-restraint is at
    // the `from` node, so the member is pulled: N(x) = p(L − x).
    let (l, q0, p) = (4.0, 3.0e3, 500.0);
    let constraints = format!("{}{}", fix("n0", &["Ux", "Uy"]), fix("n1", &["Uy"]));
    let loads = format!("Distributed(element: \"b0\", from: ({p:e}, 0, 0), to: ({p:e}, {:e}, 0)),", -q0);
    let (model, sol) = solve(&straight(1, l, 0.0, "", &constraints, &loads));
    let m = member_forces(&model, &sol, 0, 11).unwrap();
    for (k, &x) in m.s.iter().enumerate() {
        let moment = q0 * x * (l * l - x * x) / (6.0 * l);
        let shear = -q0 * (l * l - 3.0 * x * x) / (6.0 * l);
        assert!((m.moment[k] - moment).abs() <= 1e-9 * q0 * l * l, "M({x}) = {} vs {moment}", m.moment[k]);
        assert!((m.shear[k] - shear).abs() <= 1e-9 * q0 * l, "V({x}) = {} vs {shear}", m.shear[k]);
        assert!((m.axial[k] - p * (l - x)).abs() <= 1e-9 * p * l, "N({x}) = {}", m.axial[k]);
    }
    // The maximum moment q₀L²/(9√3) at x = L/√3.
    let fine = member_forces(&model, &sol, 0, 2001).unwrap();
    let max = fine.moment.iter().fold(f64::NEG_INFINITY, |a, &b| a.max(b));
    // A station lies within L/4000 of the peak, where M is flat to O(h²): 1e-6.
    assert!(close(max, q0 * l * l / (9.0 * 3f64.sqrt()), 1e-6), "max M {max}");
}

#[test]
fn self_weight_of_an_inclined_member_equals_its_distributed_load() {
    // A beam at 0.7 rad with density ρ under g = (0, −9.81, 0) weighs ρAg per length of member:
    // the same as Distributed(Global, (0, −ρAg, 0)) and as its local components
    // (−ρAg sin α, −ρAg cos α, 0). All three solve to the same displacements to rounding.
    let (l, alpha, rho, g) = (2.5, 0.7_f64, 7800.0, 9.81);
    let w = rho * AREA * g;
    let root = fix("n0", &["Ux", "Uy", "Rz"]);
    let density = format!(", density: {rho:e}");
    let weight = straight(3, l, alpha, &density, &root, "SelfWeight(gravity: (0, -9.81, 0)),");
    let global = straight(3, l, alpha, "", &root, &on_every(3, [0.0, -w, 0.0], None, "Global"));
    let local =
        straight(3, l, alpha, "", &root, &on_every(3, [-w * alpha.sin(), -w * alpha.cos(), 0.0], None, "Local"));
    let (_, a) = solve(&weight);
    let scale = a.solution.displacements.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
    assert!(scale > 0.0);
    for text in [global, local] {
        let (_, b) = solve(&text);
        for (x, y) in a.solution.displacements.iter().zip(&b.solution.displacements) {
            assert!((x - y).abs() <= 1e-12 * scale, "{x} vs {y}");
        }
    }
    // The root reaction carries the whole weight ρAgL, and the moment ρAgL²cos α/2.
    let (model, sol) = solve(&weight);
    let r = |k| fem_model::results::reaction_at(&model, &sol, Dof::new(model.node("n0", "t").unwrap(), k)).unwrap();
    assert!(close(r(DofKind::Uy), w * l, 1e-12) && r(DofKind::Ux).abs() <= 1e-12 * w * l);
    assert!(close(r(DofKind::Rz), w * l * l * alpha.cos() / 2.0, 1e-12), "{}", r(DofKind::Rz));
}

#[test]
fn self_weight_of_a_tapered_member_is_its_cone_weight() {
    // A tapered cantilever (radius ra → rb) along y, in Space: the root reaction is the weight of
    // the truncated cone ρgπL(ra² + ra rb + rb²)/3 (the area is quadratic along the member), and
    // its moment about the root the cone's first moment ρgπL²(ra² + 2ra rb + 3rb²)/12.
    let (l, ra, rb, rho) = (0.5, 0.02, 0.01, 1100.0);
    let text = format!(
        "Model(schema_version: 1, name: \"cone\", dimension: Space,
         nodes: [Node(name: \"a\", x: 0), Node(name: \"b\", x: {l:e})],
         elements: [TaperedBeam(name: \"t\", from: \"a\", to: \"b\", youngs_modulus: 3e9, radius_from: {ra:e},
                    radius_to: {rb:e}, density: {rho:e}, poissons_ratio: 0.3)],
         constraints: [{}], loads: [SelfWeight(gravity: (0, 0, -9.81))])",
        fix("a", &["Ux", "Uy", "Uz", "Rx", "Ry", "Rz"])
    );
    let (model, sol) = solve(&text);
    let pi = std::f64::consts::PI;
    let weight = rho * 9.81 * pi * l * (ra * ra + ra * rb + rb * rb) / 3.0;
    let moment = rho * 9.81 * pi * l * l * (ra * ra + 2.0 * ra * rb + 3.0 * rb * rb) / 12.0;
    let r = |k| fem_model::results::reaction_at(&model, &sol, Dof::new(model.node("a", "t").unwrap(), k)).unwrap();
    assert!(close(r(DofKind::Uz), weight, 1e-12), "{} vs {weight}", r(DofKind::Uz));
    // Weight along −z at x > 0: the root's moment about y is −(first moment) (r × F =
    // x·(−W) (x̂ × ẑ) = +xW ŷ on the load, so the reaction is −).
    assert!(close(r(DofKind::Ry), -moment, 1e-12), "{} vs {}", r(DofKind::Ry), -moment);
}

/// The space L-frame of frames.rs (member 1 along x from the clamp J0, member 2 along y),
/// each member in 2 elements, with a load on every member.
fn loaded_l_frame() -> String {
    let beam = |n: &str, a: &str, b: &str| {
        format!(
            "Beam(name: \"{n}\", from: \"{a}\", to: \"{b}\", youngs_modulus: 2e11, shear_modulus: 8e10,
                  section: General(area: 1e-3, second_moment_y: 2e-6, second_moment_z: 3e-6, torsion_constant: 4e-6),
                  density: 7800, orientation: (0.2, 0.3, 1)),"
        )
    };
    format!(
        "Model(schema_version: 1, name: \"L\", dimension: Space,
         nodes: [Node(name: \"A\", x: 0.3, y: -0.2, z: 0.1), Node(name: \"B\", x: 1.0, y: -0.2, z: 0.1),
                 Node(name: \"C\", x: 1.7, y: -0.2, z: 0.1), Node(name: \"D\", x: 1.7, y: 0.4, z: 0.3),
                 Node(name: \"T\", x: 1.7, y: 1.0, z: 0.5)],
         elements: [{}{}{}{}],
         constraints: [{}],
         loads: [SelfWeight(gravity: (0.5, -9.81, -2)),
                 Distributed(element: \"m1a\", axes: Local, from: (100, -300, 200), to: (-50, 400, 0)),
                 Distributed(element: \"m2b\", from: (10, 20, -500)),
                 Force(node: \"T\", dof: Uz, value: -100), Force(node: \"T\", dof: Rx, value: 30)])",
        beam("m1a", "A", "B"),
        beam("m1b", "B", "C"),
        beam("m2a", "C", "D"),
        beam("m2b", "D", "T"),
        fix("A", &["Ux", "Uy", "Uz", "Rx", "Ry", "Rz"])
    )
}

#[test]
fn reactions_balance_the_total_applied_load() {
    // Equilibrium of the whole frame: the reactions at the clamp balance the resultant and the
    // moment about the origin of every load (nodal, distributed in local and global axes,
    // self-weight), computed here independently: each member load is linear along a straight
    // member, so r × q is quadratic and Simpson's rule integrates it exactly.
    let (model, sol) = solve(&loaded_l_frame());
    let members = all_member_forces(&model, &sol, 3);
    let (mut force, mut moment) = ([0.0; 3], [0.0; 3]);
    let cross =
        |a: [f64; 3], b: [f64; 3]| [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]];
    let mut add = |r: [f64; 3], f: [f64; 3], weight: f64| {
        let m = cross(r, f);
        for k in 0..3 {
            force[k] += weight * f[k];
            moment[k] += weight * m[k];
        }
    };
    let rho_a = 7800.0 * 1e-3;
    let g = [0.5, -9.81, -2.0];
    for m in &members {
        // The local axes of the member (as FrameAxes: y = vecxz × x normalised, z = x × y).
        let (pa, pb) = (m.position[0], m.position[2]);
        let x: Vec<f64> = (0..3).map(|k| (pb[k] - pa[k]) / m.length).collect();
        let x = [x[0], x[1], x[2]];
        let y = cross([0.2, 0.3, 1.0], x);
        let ny = (y[0] * y[0] + y[1] * y[1] + y[2] * y[2]).sqrt();
        let y = y.map(|c| c / ny);
        let z = cross(x, y);
        let to_global = |q: [f64; 3]| -> [f64; 3] { std::array::from_fn(|k| q[0] * x[k] + q[1] * y[k] + q[2] * z[k]) };
        let distributed = |xi: f64| -> [f64; 3] {
            let own = match m.name.as_str() {
                "m1a" => to_global([100.0 - 150.0 * xi, -300.0 + 700.0 * xi, 200.0 - 200.0 * xi]),
                "m2b" => [10.0, 20.0, -500.0],
                _ => [0.0; 3],
            };
            std::array::from_fn(|k| own[k] + rho_a * g[k])
        };
        for (xi, w) in [(0.0, 1.0 / 6.0), (0.5, 4.0 / 6.0), (1.0, 1.0 / 6.0)] {
            let r = std::array::from_fn(|k| pa[k] + xi * (pb[k] - pa[k]));
            add(r, distributed(xi), w * m.length);
        }
    }
    add([1.7, 1.0, 0.5], [0.0, 0.0, -100.0], 1.0);
    moment[0] += 30.0;
    let clamp = model.node("A", "t").unwrap();
    let r = |k| fem_model::results::reaction_at(&model, &sol, Dof::new(clamp, k)).unwrap();
    let rf = [r(DofKind::Ux), r(DofKind::Uy), r(DofKind::Uz)];
    let rm = cross([0.3, -0.2, 0.1], rf);
    let rm = [rm[0] + r(DofKind::Rx), rm[1] + r(DofKind::Ry), rm[2] + r(DofKind::Rz)];
    let scale = force.iter().chain(&moment).fold(0.0_f64, |a, b| a.max(b.abs()));
    for k in 0..3 {
        assert!((rf[k] + force[k]).abs() <= 1e-10 * scale, "force {k}: {} vs {}", rf[k], -force[k]);
        assert!((rm[k] + moment[k]).abs() <= 1e-10 * scale, "moment {k}: {} vs {}", rm[k], -moment[k]);
    }
    // And every member is in equilibrium with its neighbours: the section forces at the end of
    // one member equal those at the start of the next (collinear members m1a–m1b).
    let (a, b) = (&members[0], &members[1]);
    for (u, v) in [(&a.axial, &b.axial), (&a.shear, &b.shear), (&a.moment, &b.moment)] {
        assert!((u[2] - v[0]).abs() <= 1e-9 * scale, "{} vs {}", u[2], v[0]);
    }
}

#[test]
fn transient_forces_carry_the_same_consistent_loads() {
    // A transient analysis sees the distributed loads as nodal forces with their time history:
    // with `Constant` they sum to the static load vector.
    let model = Model::from_ron(&loaded_l_frame(), "l.ron").unwrap();
    let values = model.evaluate(&[]).unwrap();
    let instance = model.instance(&values).unwrap();
    let data = model.dynamic_data(&values).unwrap();
    let mut f = vec![0.0; instance.loads.len()];
    for (j, v, _) in &data.forces {
        f[*j] += v;
    }
    let scale = instance.loads.iter().fold(0.0_f64, |a, b| a.max(b.abs()));
    for (a, b) in f.iter().zip(&instance.loads) {
        assert!((a - b).abs() <= 1e-12 * scale, "{a} vs {b}");
    }
}

#[test]
fn bad_distributed_loads_say_what_to_change() {
    let root = fix("n0", &["Ux", "Uy", "Rz"]);
    let err = |text: &str| Model::from_ron(text, "bad.ron").err().map(|e| e.to_string()).unwrap_or_default();
    let e = err(&straight(1, 1.0, 0.0, "", &root, "Distributed(element: \"nope\", from: (0, 1, 0)),"));
    assert!(e.contains("unknown element \"nope\""), "{e}");
    let e = err(&straight(1, 1.0, 0.0, "", &root, "Distributed(element: \"b0\", from: (0, 1, 2)),"));
    assert!(e.contains("field from z") && e.contains("Plane"), "{e}");
    let e = err(&straight(1, 1.0, 0.0, "", &root, "SelfWeight(gravity: (0, -9.81, 1)),"));
    assert!(e.contains("field gravity z"), "{e}");
    let line = "Model(schema_version: 1, name: \"l\", nodes: [Node(name: \"a\", x: 0), Node(name: \"b\", x: 1)],
        elements: [Beam(name: \"b\", from: \"a\", to: \"b\", youngs_modulus: 1e9, section: General(second_moment_of_area: 1e-8))],
        constraints: [Fix(node: \"a\", dof: Uy), Fix(node: \"a\", dof: Rz)],
        loads: [Distributed(element: \"b\", from: (0, -1, 0))])";
    let e = err(line);
    assert!(e.contains("dimension: Plane"), "{e}");
    let spring = "Model(schema_version: 1, name: \"s\", dimension: Plane,
        nodes: [Node(name: \"a\", x: 0), Node(name: \"b\", x: 1)],
        elements: [Spring(name: \"k\", from: \"a\", to: \"b\", stiffness: 1, dof: Ux)],
        constraints: [Fix(node: \"a\", dof: Ux)], loads: [Distributed(element: \"k\", from: (0, -1, 0))])";
    let e = err(spring);
    assert!(e.contains("\"k\" is a Spring"), "{e}");
}

/// A fresh folder under the system temp dir, removed when dropped.
struct TempDir(std::path::PathBuf);
impl TempDir {
    fn new(tag: &str) -> Self {
        let dir = std::env::temp_dir().join(format!("fem-loads-{tag}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        Self(dir)
    }
}
impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

fn fem(args: &[&str]) {
    use clap::Parser;
    let mut argv = vec!["fem"];
    argv.extend_from_slice(args);
    fem_model::cli::run::<fem_model::NoPlugin>(fem_model::cli::Cli::try_parse_from(argv).unwrap().command).unwrap();
}

#[test]
fn the_shipped_portal_frame_carries_its_loads_and_writes_member_forces() {
    // models/examples/portal-frame-loads.ron, solved through the CLI with `--out` and the wind
    // case: the reactions in solution.json balance the roof load, the self-weight and the wind,
    // computed here from the file's parameters; member_forces.csv has a row per station with
    // SI units in its header; the figures are written.
    let path = integration_tests::model_path("examples/portal-frame-loads.ron");
    let dir = TempDir::new("portal");
    let out = dir.0.to_str().unwrap();
    fem(&["solve", path.to_str().unwrap(), "--case", "wind", "--out", out]);
    let json: serde_json::Value = serde_json::from_slice(&std::fs::read(dir.0.join("solution.json")).unwrap()).unwrap();
    let p = |n: &str| json["parameters"][n].as_f64().unwrap_or_else(|| panic!("parameter {n}"));
    let (h, b) = (p("h"), p("b"));
    let weight = p("rho") * p("A") * 9.81 * (2.0 * h + b);
    let wind = (p("w_base") + p("w_top")) * h / 2.0;
    let sum = |kind: &str| -> f64 {
        json["reactions"]
            .as_array()
            .unwrap()
            .iter()
            .filter(|r| r["dof"].as_str().unwrap().ends_with(kind))
            .map(|r| r["value"].as_f64().unwrap())
            .sum()
    };
    // Rounding of the solve: 1e-9 of the load.
    assert!(close(sum(" Uy"), p("q") * b + weight, 1e-9), "vertical {}", sum(" Uy"));
    assert!(close(sum(" Ux"), -wind, 1e-9), "horizontal {}", sum(" Ux"));
    // The existing keys are still there; member_forces is added, 11 stations per member.
    for key in ["dofs", "dof_table", "reactions", "end_forces", "spring_forces"] {
        assert!(json.get(key).is_some(), "{key}");
    }
    let members = json["member_forces"].as_array().unwrap();
    assert_eq!(members.len(), 4);
    assert_eq!(members[0]["moment"].as_array().unwrap().len(), 11);
    assert!(members[0].get("torsion").is_none(), "Plane members have no torsion key");
    let csv = std::fs::read_to_string(dir.0.join("member_forces.csv")).unwrap();
    assert!(csv.starts_with("element,s_m,x_m,y_m,z_m,ux_m,uy_m,uz_m,N_N,V_N,M_N_m\n"), "{}", &csv[..80]);
    assert_eq!(csv.lines().count(), 1 + 4 * 11);
    for f in ["deflected_shape.svg", "deflected_shape.png", "internal_forces.svg", "internal_forces.png"] {
        assert!(dir.0.join(f).is_file(), "{f}");
    }
    let svg = std::fs::read_to_string(dir.0.join("internal_forces.svg")).unwrap();
    assert!(svg.contains("bending moment M") && !svg.contains("NaN"));
}

#[test]
fn a_line_model_report_has_no_member_forces_key() {
    // Existing (Line) models keep their JSON exactly: the new key appears only with frame members.
    let model = Model::from_file(integration_tests::model_path("examples/cantilever.ron")).unwrap();
    let sol = model.solve(&[], BcMethod::Penalty).unwrap();
    let json = serde_json::to_value(fem_model::output::SolveReport::new(&model, &sol, BcMethod::Penalty)).unwrap();
    assert!(json.get("member_forces").is_none());
}

#[test]
fn a_sweep_over_a_load_parameter_solves_as_single_solves() {
    // The sweep solver rebuilds only what depends on the varied parameters; distributed loads
    // depend on them through their values and (self-weight) the members' geometry, and must be
    // recomputed at every point: each point equals a fresh solve to rounding.
    let model = Model::from_file(integration_tests::model_path("examples/portal-frame-loads.ron")).unwrap();
    let params = model.parameters();
    let (q, h) = (params.index("q").unwrap(), params.index("h").unwrap());
    let mut sweep = model.sweep_solver(BcMethod::Elimination, &[q, h]).unwrap();
    for (qv, hv) in [(5e3, 4.0), (2e4, 4.0), (2e4, 5.5)] {
        let values = model.evaluate(&[(q, qv), (h, hv)]).unwrap();
        let a = sweep.solve(&values).unwrap();
        let b = model.solve(&[(q, qv), (h, hv)], BcMethod::Elimination).unwrap();
        let scale = b.solution.displacements.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
        for (x, y) in a.solution.displacements.iter().zip(&b.solution.displacements) {
            assert!((x - y).abs() <= 1e-10 * scale, "q = {qv}, h = {hv}: {x} vs {y}");
        }
    }
}
