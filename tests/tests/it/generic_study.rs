//! The generic study engine on a plain model (issue #10 item 4): `models/studies/cantilever.ron`
//! sweeps E and L of a clamped rod and records the tip deflection, the root reaction moment and
//! the root element's end moment, checked against the closed forms P L³ / (3 E I) and −P L.

use fem_model::study::Study;
use fem_model::{Model, NoPlugin};
use integration_tests::model_path;

#[test]
fn cantilever_study_matches_the_closed_forms() {
    let study = Study::<NoPlugin>::from_file(model_path("studies/cantilever.ron")).unwrap();
    let results = study.run(Some(2), false).unwrap();
    assert_eq!(results.points.len(), 20, "5 moduli × 4 lengths");
    let col = |n: &str| results.column(n).unwrap_or_else(|| panic!("no column {n}"));
    let (e, l, tip, root, end, p) =
        (col("E"), col("length"), col("tip"), col("root_moment"), col("b1_moment"), col("tip_force"));
    let radius: f64 = 5e-3; // the model's parameter `radius`, m
    let i = std::f64::consts::PI * radius.powi(4) / 4.0;
    for k in 0..tip.len() {
        // Hermite beam elements are exact for nodal loads; the penalty β = 1e7·E perturbs the
        // clamped DOFs by about K/β ~ 1e-9 relative, so 1e-6 leaves a wide margin while any
        // modelling error (a wrong length, I or sign) shows up at order 1.
        let exact = p[k] * l[k].powi(3) / (3.0 * e[k] * i);
        assert!((tip[k] - exact).abs() < 1e-6 * exact.abs(), "point {k}: tip {} vs {exact}", tip[k]);
        let moment = -p[k] * l[k];
        assert!((root[k] - moment).abs() < 1e-6 * moment.abs(), "point {k}: reaction {} vs {moment}", root[k]);
        assert!((end[k] - moment).abs() < 1e-6 * moment.abs(), "point {k}: end moment {} vs {moment}", end[k]);
    }
    // The bound tip ≤ 5 cm holds exactly where the closed form says so.
    for (k, point) in results.points.iter().enumerate() {
        let exact = p[k] * l[k].powi(3) / (3.0 * e[k] * i);
        assert_eq!(point.feasible, exact <= 0.05, "point {k}");
    }
}

#[test]
fn spring_forces_are_tension_positive_in_solve_and_study() {
    // Two springs in series, the far end pulled 1 mm: both carry +k_series·1 mm in tension.
    let text = r#"Model(schema_version: 1, name: "pull",
        parameters: [Param(name: "k", value: 100.0, unit: "N/m")],
        nodes: [Node(name: "A", x: 0.0), Node(name: "B", x: 1.0), Node(name: "C", x: 2.0)],
        elements: [Spring(name: "s1", from: "A", to: "B", stiffness: "k"),
                   Spring(name: "s2", from: "B", to: "C", stiffness: "3 * k")],
        constraints: [Fix(node: "A", dof: Uy), Prescribe(node: "C", dof: Uy, value: 1e-3)])"#;
    let model = Model::from_ron(text, "pull.ron").unwrap();
    let s = model.solve(&[], fem_model::BcMethod::Elimination).unwrap();
    let forces = fem_model::results::spring_forces(&model, &s);
    // Series stiffness 75 N/m × 1 mm = 0.075 N, the same in both springs (equilibrium).
    for f in &forces {
        assert!((f.force - 0.075).abs() < 1e-12, "{}: {}", f.name, f.force);
    }
    let ends = fem_model::results::end_forces(&model, &s, 0);
    assert!((ends.shear[1] - 0.075).abs() < 1e-12, "the `to` end force is the tension");
}

#[test]
fn the_default_penalty_needs_no_parameter_called_e() {
    let text = r#"Model(schema_version: 1, name: "no_e",
        parameters: [Param(name: "stiff", value: 5e3, unit: "N/m")],
        nodes: [Node(name: "A", x: 0.0), Node(name: "B", x: 1.0)],
        elements: [Spring(name: "s", from: "A", to: "B", stiffness: "stiff")],
        constraints: [Fix(node: "A", dof: Uy)],
        loads: [Force(node: "B", dof: Uy, value: 2.0)])"#;
    let model = Model::from_ron(text, "no_e.ron").unwrap();
    let penalty = model.solve(&[], fem_model::BcMethod::Penalty).unwrap();
    let exact = model.solve(&[], fem_model::BcMethod::Elimination).unwrap();
    // u_B = F/k = 0.4 mm; the default β = 1e8 × max diag K leaves a relative error ~1e-8.
    let (a, b) = (penalty.solution.displacements[1], exact.solution.displacements[1]);
    assert!((b - 2.0 / 5e3).abs() < 1e-15);
    assert!((a - b).abs() < 1e-7 * b, "{a} vs {b}");
}

#[test]
fn bone_plate_study_gives_the_closed_form_screw_forces() {
    let study = Study::<NoPlugin>::from_file(model_path("studies/bone-plate.ron")).unwrap();
    let results = study.run(Some(1), false).unwrap();
    let model = &study.model;
    let base = model.evaluate(&[]).unwrap();
    let param = |n: &str| base[model.parameters().index(n).unwrap()];
    let (p, l) = (param("load"), param("length"));
    let ei = param("E") * param("width") * param("thickness").powi(3) / 12.0;
    let col = |n: &str| results.column(n).unwrap();
    let (k, s1, s2, s3) = (col("k_screw"), col("screw1"), col("screw2"), col("screw3"));
    for i in 0..k.len() {
        // Compatibility at the middle screw (derivation in reuse_core.rs); the screw springs run
        // from bone to plate, so a plate pushed towards the bone (P < 0) compresses them:
        // tension S = k·(w_plate − 0) has the sign of the plate's deflection.
        let psi = k[i] * l.powi(3) / ei;
        let m = p * (384.0 + 11.0 * psi) / (1152.0 + 16.0 * psi);
        let expect = [3.0 * p / 4.0 - m / 2.0, m, p / 4.0 - m / 2.0];
        // Exact to rounding with nodal loads; the penalty default perturbs by ~1e-8 of |P|.
        for (got, want) in [s1[i], s2[i], s3[i]].into_iter().zip(expect) {
            assert!((got - want).abs() < 1e-6 * p.abs(), "k = {}: {got} vs {want}", k[i]);
        }
    }
}
