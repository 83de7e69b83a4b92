//! Every element kind and every one of its fields (issue #10 item 3): a sweep over the field
//! (the sweep solver, which rebuilds only the elements that depend on the varied parameter and
//! condenses the rest) equals direct solves at the same values. The fields an element depends on
//! are derived from its declaration (`fem_model::elements`), so this test fails if a kind's
//! value bypassed the compiler or a node position were not tracked.

use fem_model::{BcMethod, Model};

/// A two-beam cantilever A–B–C (clamped at A, tip load at C) with the element under test
/// `extra` added; `params` are extra parameters (name, value). Every numeric field of the element
/// under test is its own parameter, and so is the position of node C.
fn model(extra: &str, params: &[(&str, f64)]) -> Model {
    let mut p = String::new();
    for (n, v) in params {
        p += &format!("Param(name: \"{n}\", value: {v:e}, unit: \"-\"),\n");
    }
    let text = format!(
        r#"Model(schema_version: 1, name: "kinds",
        parameters: [
            Param(name: "E", value: 2e11, unit: "Pa"), Param(name: "r", value: 5e-3, unit: "m"),
            Param(name: "x_c", value: 2.0, unit: "m"),
            {p}
        ],
        nodes: [Node(name: "A", x: 0.0), Node(name: "B", x: 1.0), Node(name: "C", x: "x_c"), Node(name: "G", x: 3.0)],
        elements: [
            Beam(name: "ab", from: "A", to: "B", youngs_modulus: "E", section: Circular(radius: "r")),
            {extra}
        ],
        constraints: [Fix(node: "A", dof: Uy), Fix(node: "A", dof: Rz), Fix(node: "G", dof: Uy)],
        loads: [Force(node: "C", dof: Uy, value: 10.0), Force(node: "B", dof: Rz, value: 1.0)])"#
    );
    Model::from_ron(&text, "kinds.ron").unwrap_or_else(|e| panic!("{e}\n{text}"))
}

/// (kind, element text, its parameters).
type Case = (&'static str, String, Vec<(&'static str, f64)>);

/// The element under test for each kind, with its parameters. A spring from C to a fixed node
/// keeps the model non-singular when the element under test carries no stiffness.
fn cases() -> Vec<Case> {
    let spring = r#"Spring(name: "support", from: "C", to: "G", stiffness: 1e3)"#;
    vec![
        (
            "Beam (circular, density)",
            format!(r#"Beam(name: "t", from: "B", to: "C", youngs_modulus: "p_e", section: Circular(radius: "p_r"), density: "p_rho"), {spring}"#),
            vec![("p_e", 7e10), ("p_r", 4e-3), ("p_rho", 2700.0)],
        ),
        (
            "Beam (general section, area)",
            format!(r#"Beam(name: "t", from: "B", to: "C", youngs_modulus: "p_e", section: General(second_moment_of_area: "p_i", area: "p_a"), density: "p_rho"), {spring}"#),
            vec![("p_e", 7e10), ("p_i", 3e-10), ("p_a", 5e-5), ("p_rho", 2700.0)],
        ),
        (
            "RigidBeam",
            format!(r#"RigidBeam(name: "t", from: "B", to: "C", youngs_modulus: "p_e", section: Circular(radius: "p_r"), rigid_factor: "p_f"), {spring}"#),
            vec![("p_e", 7e10), ("p_r", 4e-3), ("p_f", 3.0)],
        ),
        (
            "TaperedBeam",
            format!(r#"TaperedBeam(name: "t", from: "B", to: "C", youngs_modulus: "p_e", radius_from: "p_ra", radius_to: "p_rb", density: "p_rho"), {spring}"#),
            vec![("p_e", 7e10), ("p_ra", 5e-3), ("p_rb", 2e-3), ("p_rho", 1200.0)],
        ),
        (
            "Spring",
            r#"Beam(name: "bc", from: "B", to: "C", youngs_modulus: "E", section: Circular(radius: "r")), Spring(name: "t", from: "C", to: "G", stiffness: "p_k", dof: Uy)"#.into(),
            vec![("p_k", 4e3)],
        ),
        (
            "Dashpot",
            format!(r#"Beam(name: "bc", from: "B", to: "C", youngs_modulus: "E", section: Circular(radius: "r")), Dashpot(name: "t", from: "C", to: "G", damping: "p_c"), {spring}"#),
            vec![("p_c", 2.0)],
        ),
        (
            "PointMass",
            format!(r#"Beam(name: "bc", from: "B", to: "C", youngs_modulus: "E", section: Circular(radius: "r")), PointMass(name: "t", node: "C", mass: "p_m", rotary_inertia: "p_j"), {spring}"#),
            vec![("p_m", 0.5), ("p_j", 1e-3)],
        ),
    ]
}

#[test]
fn every_field_of_every_kind_sweeps_like_direct_solves() {
    for (kind, extra, params) in cases() {
        let m = model(&extra, &params);
        let t = m.elements().iter().position(|e| e.name == "t").expect("element under test");
        // Every field of the element under test reads its own parameter: the declaration
        // recorded them all.
        let fields: Vec<&str> = m.elements()[t].compiled.fields.iter().map(|(f, _)| *f).collect();
        assert_eq!(fields.len(), params.len(), "{kind}: fields {fields:?}");
        let mut names: Vec<&str> = params.iter().map(|p| p.0).collect();
        names.push("x_c");
        for name in names {
            let i = m.parameters().index(name).unwrap();
            let base = m.evaluate(&[]).unwrap()[i];
            let mut sweep = m.sweep_solver(BcMethod::Penalty, &[i]).unwrap();
            for factor in [1.0, 1.7, 0.7, 2.5] {
                let o = [(i, base * factor)];
                let values = m.evaluate(&o).unwrap();
                let swept = sweep.solve(&values).unwrap().solution.displacements;
                let direct = m.solve(&o, BcMethod::Penalty).unwrap().solution.displacements;
                // Two factorizations of the same ~1e6-conditioned system (condensed vs full):
                // agreement to ~1e-12 relative is rounding; a stale element is off by order 1.
                let scale = direct.iter().fold(0.0_f64, |a, v| a.max(v.abs()));
                for (a, b) in swept.iter().zip(&direct) {
                    assert!((a - b).abs() <= 1e-9 * scale, "{kind}, {name} × {factor}: {a} vs {b}");
                }
            }
        }
    }
}

#[test]
fn a_point_mass_with_inertia_set_to_zero_keeps_its_dofs() {
    // The rotary inertia is a parameter; at 0 the element still connects Uy and Rz, so that the
    // model's DOFs (and the assembled pattern) do not depend on a value.
    let m = model(
        r#"Beam(name: "bc", from: "B", to: "C", youngs_modulus: "E", section: Circular(radius: "r")), PointMass(name: "t", node: "C", mass: 1.0, rotary_inertia: "p_j"), Spring(name: "support", from: "C", to: "G", stiffness: 1e3)"#,
        &[("p_j", 0.0)],
    );
    let i = m.parameters().index("p_j").unwrap();
    let values = m.evaluate(&[(i, 2e-3)]).unwrap();
    let (_, modes) = fem_model::dynamics::modal(&m, &values, 1).expect("modal with J > 0");
    assert!(modes.frequencies_hz[0] > 0.0);
    m.solve(&[(i, 0.0)], BcMethod::Elimination).expect("J = 0 solves too");
}
