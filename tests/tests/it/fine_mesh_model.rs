//! A model file with a 10⁵-element cantilever (issue #14): the `fem`/`follicle` solve path picks
//! double-double by itself when f64 cannot resolve the system, and the tip deflection matches
//! PL³/3EI.

use follicle_model::BcMethod;

#[test]
fn a_model_with_a_1e5_element_cantilever_solves_to_pl3_over_3ei() {
    let dir = std::env::temp_dir().join(format!("fine-mesh-model-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("fine.ron");
    let n = 100_000;
    let text = format!(
        "Model(schema_version: 1, name: \"fine\", \
         parameters: [Param(name: \"E\", value: 200e9, unit: \"Pa\"), Param(name: \"radius\", value: 5e-3, unit: \"m\"), \
                      Param(name: \"P\", value: 1.0, unit: \"N\")], \
         nodes: [Node(name: \"A\", x: \"0\"), Node(name: \"B\", x: \"1\")], \
         elements: [], \
         generators: [BeamChain(name: \"s\", from: \"A\", to: \"B\", count: {n}, youngs_modulus: \"E\", \
                      section: Circular(radius: \"radius\"))], \
         constraints: [Fix(node: \"A\", dof: Uy), Fix(node: \"A\", dof: Rz)], \
         loads: [Force(node: \"B\", dof: Uy, value: \"P\")])"
    );
    std::fs::write(&path, text).unwrap();
    let model = follicle_model::load(&path).unwrap_or_else(|e| panic!("{e}"));
    let _ = std::fs::remove_dir_all(&dir);
    // L = 1 m, EI = E π r⁴ / 4 (N·m²); PL³/3EI with P = 1 N.
    let ei = 200e9 * std::f64::consts::PI * 5e-3_f64.powi(4) / 4.0;
    let exact = 1.0 / (3.0 * ei);
    let b = model.node_names().iter().position(|name| name == "B").unwrap();
    let tip = model.dof_map().index(fem_core::Dof::new(fem_core::NodeId(b), fem_core::DofKind::Uy)).unwrap();
    for bc in [BcMethod::Elimination, BcMethod::Penalty] {
        let solution = model.solve(&[], bc).unwrap_or_else(|e| panic!("{bc:?}: {e}"));
        let deflection = solution.solution.displacements[tip];
        // Element lengths are rounded node spacings (relative ~1e-16 each) and the default
        // penalty yields by ~1e-8 relative at the clamp (DEFAULT_PENALTY_FACTOR): 1e-6 covers
        // both, while f64 alone cannot solve this system at all (fem-elements fine_meshes).
        assert!((deflection / exact - 1.0).abs() < 1e-6, "{bc:?}: {deflection} m vs {exact} m");
    }
}
