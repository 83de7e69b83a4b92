//! Generated chains in Plane and Space (issue #11, item 2): `BeamChain` with a shear modulus,
//! an orientation and a full `General` section, against the closed forms of a cantilever
//! (Hermite frame elements are exact for nodal loads, so the closed forms hold to rounding).

use fem_core::{Dof, DofKind};
use fem_model::{BcMethod, Model};

fn value(model: &Model, s: &fem_model::Solution, node: &str, kind: DofKind) -> f64 {
    let id = model.node(node, "test").unwrap();
    s.solution.displacements[model.dof_map().index(Dof::new(id, kind)).unwrap()]
}

const CLAMP: &str = "Fix(node: \"A\", dof: Ux), Fix(node: \"A\", dof: Uy), Fix(node: \"A\", dof: Uz), \
                     Fix(node: \"A\", dof: Rx), Fix(node: \"A\", dof: Ry), Fix(node: \"A\", dof: Rz)";

#[test]
fn a_space_beam_chain_bends_and_twists_as_its_closed_forms() {
    // A circular cantilever of length L along (1, 1, 0)/√2, in 8 generated elements, with G from
    // ν; tip force along z (bending about the local y axis) and torque about the member axis.
    let (e, nu, r, l, p, t) = (2.0e11_f64, 0.3_f64, 0.01_f64, 2.0_f64, 50.0_f64, 20.0_f64);
    let c = l / 2f64.sqrt();
    let text = format!(
        "Model(schema_version: 1, name: \"chain\", dimension: Space,
           nodes: [Node(name: \"A\", x: 0), Node(name: \"B\", x: {c:e}, y: {c:e})],
           generators: [BeamChain(name: \"s\", from: \"A\", to: \"B\", count: 8, youngs_modulus: {e:e},
                        section: Circular(radius: {r:e}), poissons_ratio: {nu}, orientation: (0, 0, 1))],
           constraints: [{CLAMP}],
           loads: [Force(node: \"B\", dof: Uz, value: {p:e}),
                   Force(node: \"B\", dof: Rx, value: {tx:e}), Force(node: \"B\", dof: Ry, value: {tx:e})])",
        tx = t / 2f64.sqrt()
    );
    let model = Model::from_ron(&text, "chain.ron").unwrap_or_else(|e| panic!("{e}"));
    let s = model.solve(&[], BcMethod::Elimination).unwrap();
    let i = std::f64::consts::PI * r.powi(4) / 4.0;
    let (g, j) = (e / (2.0 * (1.0 + nu)), 2.0 * i);
    let w = value(&model, &s, "B", DofKind::Uz);
    assert!((w - p * l.powi(3) / (3.0 * e * i)).abs() <= 1e-9 * w.abs(), "tip deflection {w}");
    // The twist about the axis (1, 1, 0)/√2: the rotation's component along it, T L / GJ.
    let twist = (value(&model, &s, "B", DofKind::Rx) + value(&model, &s, "B", DofKind::Ry)) / 2f64.sqrt();
    assert!((twist - t * l / (g * j)).abs() <= 1e-9 * twist.abs(), "twist {twist}");
}

#[test]
fn a_plane_beam_chain_takes_a_general_section_with_its_area() {
    // Along x in Plane: axial P L / EA and transverse P L³ / 3EI from a General section.
    let (e, a, i, l, p) = (7.0e10_f64, 3.0e-4_f64, 2.0e-7_f64, 1.5_f64, 40.0_f64);
    let text = format!(
        "Model(schema_version: 1, name: \"chain\", dimension: Plane,
           nodes: [Node(name: \"A\", x: 0), Node(name: \"B\", x: {l:e})],
           generators: [BeamChain(name: \"s\", from: \"A\", to: \"B\", count: 4, youngs_modulus: {e:e},
                        section: General(area: {a:e}, second_moment_of_area: {i:e}))],
           constraints: [Fix(node: \"A\", dof: Ux), Fix(node: \"A\", dof: Uy), Fix(node: \"A\", dof: Rz)],
           loads: [Force(node: \"B\", dof: Ux, value: {p:e}), Force(node: \"B\", dof: Uy, value: {p:e})])"
    );
    let model = Model::from_ron(&text, "chain.ron").unwrap_or_else(|e| panic!("{e}"));
    let s = model.solve(&[], BcMethod::Elimination).unwrap();
    let (u, v) = (value(&model, &s, "B", DofKind::Ux), value(&model, &s, "B", DofKind::Uy));
    assert!((u - p * l / (e * a)).abs() <= 1e-9 * u, "axial {u}");
    assert!((v - p * l.powi(3) / (3.0 * e * i)).abs() <= 1e-9 * v, "transverse {v}");
    // Without the area the Plane chain says what is missing.
    let err = Model::from_ron(&text.replace(&format!("area: {a:e}, "), ""), "chain.ron").unwrap_err().to_string();
    assert!(err.contains("area"), "{err}");
}

#[test]
fn a_curved_chain_lies_on_its_parabola_and_refuses_an_existing_end_node() {
    let (a, len) = (3.0_f64, 0.4_f64);
    let text = format!(
        "Model(schema_version: 1, name: \"curve\", dimension: Plane,
           nodes: [Node(name: \"A\", x: 0.1, y: 0.2)],
           generators: [CurvedChain(name: \"c\", vertex: \"A\", from: \"A\", to: \"T\", end: {len}, curve: Parabola(a: {a}),
                        count: 5, youngs_modulus: 1e9, section: Tapered(radius_from: 1e-3, radius_to: 5e-4))],
           constraints: [Fix(node: \"A\", dof: Ux), Fix(node: \"A\", dof: Uy), Fix(node: \"A\", dof: Rz)])"
    );
    let model = Model::from_ron(&text, "curve.ron").unwrap_or_else(|e| panic!("{e}"));
    for (k, name) in ["c1", "c2", "c3", "c4", "T"].iter().enumerate() {
        let [x, y, z] = model.node_position(model.node(name, "test").unwrap());
        let xi = len * (k + 1) as f64 / 5.0;
        // Rounding of the position expressions (a few operations on numbers below 1 m).
        assert!((x - (0.1 + xi)).abs() < 1e-15 && (y - (0.2 + a * xi * xi)).abs() < 1e-15 && z == 0.0, "{name}");
    }
    let dup = text.replace("nodes: [", "nodes: [Node(name: \"T\", x: 1), ");
    let err = Model::from_ron(&dup, "curve.ron").unwrap_err().to_string();
    assert!(err.contains("\"T\" exists already") && err.contains("CurvedChain \"c\" field to"), "{err}");
}
