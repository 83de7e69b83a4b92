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

#[test]
fn a_tapered_space_chain_stretches_twists_and_bends_as_the_cone() {
    // A conical cantilever (radius 3 mm to 1 mm over 1.2 m) along d = (1, 2, 2)/3, as 40
    // generated TaperedBeams in Space, loaded at the tip along d (stretch), about d (twist) and
    // along u = (2, −1, 0)/√5 ⊥ d (bending). For the cone, with s = (R1 − R0)/L:
    //   stretch  P L / (E π R0 R1)                                 (each element exact)
    //   twist    T 2 L (R0² + R0 R1 + R1²) / (3 G π R0³ R1³)      (each element exact)
    //   bending  4P / (E π s³) [R1²/(3 R0³) − R1/R0² + 1/R0 − 1/(3 R1)]  (Hermite: converging)
    use std::f64::consts::PI;
    let (e, g, r0, r1, l) = (2.0e11_f64, 8.0e10_f64, 3e-3_f64, 1e-3_f64, 1.2_f64);
    let (pa, t, pb) = (100.0_f64, 2.0_f64, 1.0_f64);
    let d = [1.0 / 3.0, 2.0 / 3.0, 2.0 / 3.0];
    let u = [2.0 / 5f64.sqrt(), -1.0 / 5f64.sqrt(), 0.0];
    let f = |k: usize| pa * d[k] + pb * u[k];
    let text = format!(
        "Model(schema_version: 1, name: \"cone\", dimension: Space,
           nodes: [Node(name: \"A\", x: 0), Node(name: \"B\", x: {x:e}, y: {y:e}, z: {z:e})],
           generators: [BeamChain(name: \"s\", from: \"A\", to: \"B\", count: 40, youngs_modulus: {e:e},
                        shear_modulus: {g:e}, section: Tapered(radius_from: {r0:e}, radius_to: {r1:e}))],
           constraints: [{CLAMP}],
           loads: [Force(node: \"B\", dof: Ux, value: {fx:e}), Force(node: \"B\", dof: Uy, value: {fy:e}),
                   Force(node: \"B\", dof: Uz, value: {fz:e}), Force(node: \"B\", dof: Rx, value: {tx:e}),
                   Force(node: \"B\", dof: Ry, value: {ty:e}), Force(node: \"B\", dof: Rz, value: {tz:e})])",
        x = l * d[0],
        y = l * d[1],
        z = l * d[2],
        fx = f(0),
        fy = f(1),
        fz = f(2),
        tx = t * d[0],
        ty = t * d[1],
        tz = t * d[2],
    );
    let model = Model::from_ron(&text, "cone.ron").unwrap_or_else(|e| panic!("{e}"));
    let s = model.solve(&[], BcMethod::Elimination).unwrap();
    let v = |k: DofKind| value(&model, &s, "B", k);
    let dot = |a: [f64; 3], b: [f64; 3]| a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
    let disp = [v(DofKind::Ux), v(DofKind::Uy), v(DofKind::Uz)];
    let rot = [v(DofKind::Rx), v(DofKind::Ry), v(DofKind::Rz)];
    let stretch = pa * l / (e * PI * r0 * r1);
    let twist = t * 2.0 * l * (r0 * r0 + r0 * r1 + r1 * r1) / (3.0 * g * PI * r0.powi(3) * r1.powi(3));
    let sl = (r1 - r0) / l;
    let bend = 4.0 * pb / (e * PI * sl.powi(3))
        * (r1 * r1 / (3.0 * r0.powi(3)) - r1 / (r0 * r0) + 1.0 / r0 - 1.0 / (3.0 * r1));
    // Exact per element, so to the rounding of the solve.
    assert!((dot(disp, d) - stretch).abs() <= 1e-9 * stretch, "stretch {} vs {stretch}", dot(disp, d));
    assert!((dot(rot, d) - twist).abs() <= 1e-9 * twist, "twist {} vs {twist}", dot(rot, d));
    // Hermite bending of a 3:1 taper is an approximation converging with the mesh (5e-7 seen
    // with 40 elements); 1e-5 leaves room while a wrong I or direction is off by order 1.
    assert!((dot(disp, u) - bend).abs() <= 1e-5 * bend, "bending {} vs {bend}", dot(disp, u));
}

#[test]
fn a_beam_with_a_tapered_section_is_the_tapered_beam() {
    // `Beam(section: Tapered(..))` and `TaperedBeam` build the same element in every dimension:
    // the same solution, bit for bit, for an inclined Plane cantilever and a Line one.
    for (dimension, b, fixes, loads) in [
        ("Plane", "x: 0.6, y: 0.8", "Fix(node: \"A\", dof: Ux), ", "Force(node: \"B\", dof: Ux, value: 3), "),
        ("Line", "x: 1", "", ""),
    ] {
        let model = |element: &str| {
            let text = format!(
                "Model(schema_version: 1, name: \"t\", dimension: {dimension},
                   nodes: [Node(name: \"A\", x: 0), Node(name: \"B\", {b})],
                   elements: [{element}],
                   constraints: [{fixes}Fix(node: \"A\", dof: Uy), Fix(node: \"A\", dof: Rz)],
                   loads: [{loads}Force(node: \"B\", dof: Uy, value: -2), Force(node: \"B\", dof: Rz, value: 0.1)])"
            );
            let m = Model::from_ron(&text, "t.ron").unwrap_or_else(|e| panic!("{e}"));
            m.solve(&[], BcMethod::Elimination).unwrap().solution.displacements
        };
        let tapered = model(
            "TaperedBeam(name: \"t\", from: \"A\", to: \"B\", youngs_modulus: 7e10, radius_from: 2e-2, radius_to: 1e-2)",
        );
        let beam = model(
            "Beam(name: \"t\", from: \"A\", to: \"B\", youngs_modulus: 7e10, \
             section: Tapered(radius_from: 2e-2, radius_to: 1e-2))",
        );
        assert_eq!(tapered, beam, "{dimension}");
        assert!(tapered.iter().any(|v| *v != 0.0));
    }
    let rigid = "Model(schema_version: 1, name: \"t\", nodes: [Node(name: \"A\", x: 0), Node(name: \"B\", x: 1)],
        elements: [RigidBeam(name: \"r\", from: \"A\", to: \"B\", youngs_modulus: 1e9, rigid_factor: 10,
                   section: Tapered(radius_from: 2e-2, radius_to: 1e-2))])";
    let err = Model::from_ron(rigid, "t.ron").unwrap_err().to_string();
    assert!(err.contains("field section") && err.contains("for a `Beam`"), "{err}");
}

#[test]
fn a_quarter_circle_cantilever_deflects_as_castigliano_says() {
    // A quarter circle of radius R generated as a CurvedChain Arc (curvature 1/R) from a clamp
    // with tangent +x to the tip at (R, R), tip force P along y. Castigliano with bending only:
    // M(θ) = P R (1 − sin θ), δ_y = ∫ M² / (P E I) R dθ = P R³ / EI (3π/4 − 2). The chain adds
    // axial and chord errors: the axial part is of relative size I / (A R²) = r² / 4R² (1e-6
    // here), the chords' O(h²) error 4e-5 (seen) with 64 elements, so 1e-3.
    use std::f64::consts::PI;
    let (e, r, big_r, p) = (2.0e11_f64, 2e-3_f64, 0.5_f64, 3.0_f64);
    let text = |count: usize, curvature: f64, end: f64| {
        format!(
            "Model(schema_version: 1, name: \"arc\", dimension: Plane,
               nodes: [Node(name: \"A\", x: 0)],
               generators: [CurvedChain(name: \"c\", vertex: \"A\", from: \"A\", to: \"T\", end: {end:e},
                            curve: Arc(curvature: {curvature:e}), count: {count}, youngs_modulus: {e:e},
                            section: Circular(radius: {r:e}))],
               constraints: [Fix(node: \"A\", dof: Ux), Fix(node: \"A\", dof: Uy), Fix(node: \"A\", dof: Rz)],
               loads: [Force(node: \"T\", dof: Uy, value: {p:e})])"
        )
    };
    let model = Model::from_ron(&text(64, 1.0 / big_r, PI * big_r / 2.0), "arc.ron").unwrap_or_else(|e| panic!("{e}"));
    let [x, y, _] = model.node_position(model.node("T", "test").unwrap());
    assert!((x - big_r).abs() < 1e-14 && (y - big_r).abs() < 1e-14, "tip at ({x}, {y})");
    for k in 1..64 {
        let [x, y, _] = model.node_position(model.node(&format!("c{k}"), "test").unwrap());
        assert!((x.hypot(y - big_r) - big_r).abs() < 1e-14, "c{k} is off the circle");
    }
    let s = model.solve(&[], BcMethod::Elimination).unwrap();
    let i = PI * r.powi(4) / 4.0;
    let exact = p * big_r.powi(3) / (e * i) * (3.0 * PI / 4.0 - 2.0);
    let tip = value(&model, &s, "T", DofKind::Uy);
    assert!((tip - exact).abs() <= 1e-3 * exact, "tip {tip} vs {exact}");
    // Zero curvature is the straight cantilever along x: P L³ / 3EI exactly (Hermite).
    let l = 0.8;
    let straight = Model::from_ron(&text(4, 0.0, l), "arc.ron").unwrap();
    let s = straight.solve(&[], BcMethod::Elimination).unwrap();
    let tip = value(&straight, &s, "T", DofKind::Uy);
    assert!((tip - p * l.powi(3) / (3.0 * e * i)).abs() <= 1e-9 * tip, "straight tip {tip}");
}
