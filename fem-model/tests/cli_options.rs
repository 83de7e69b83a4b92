//! Options and inputs that were accepted silently although they did nothing or something other
//! than asked: each is now refused with a message, or (where clamping is what a user expects)
//! explained by a note on stderr.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

mod common;

/// `fem <args>`: exit code, stdout and stderr.
fn fem(args: &[&str]) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_fem")).args(args).stdin(Stdio::null()).output().unwrap();
    let (stdout, stderr) = (String::from_utf8_lossy(&out.stdout).into(), String::from_utf8_lossy(&out.stderr).into());
    assert!(!String::from_utf8_lossy(&out.stderr).contains("panicked"), "{stderr}");
    (out.status.code().unwrap_or(-1), stdout, stderr)
}

fn cantilever() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../models/examples/cantilever.ron")
}

#[test]
fn a_parameter_set_twice_is_refused() {
    let m = cantilever();
    let (code, _, err) = fem(&["solve", m.to_str().unwrap(), "--set", "E=1e9", "--set", "E=2e9"]);
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("`--set E=1e9` and `--set E=2e9` both set parameter `E`; give each parameter once"), "{err}");
    // Two different parameters are fine.
    assert_eq!(fem(&["solve", m.to_str().unwrap(), "--set", "E=1e9", "--set", "density=1000"]).0, 0);
}

#[test]
fn history_without_out_is_refused() {
    let m = cantilever();
    let args = ["transient", m.to_str().unwrap(), "--t-end", "1e-3", "--dt", "1e-4", "--history", "N10:Uy"];
    let (code, _, err) = fem(&args);
    // clap's usage error (exit 2) names the missing option.
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("--out <DIR>"), "{err}");
}

#[test]
fn more_modes_than_the_model_has_are_clamped_with_a_note() {
    // The cantilever: 10 beams, 11 nodes × (Uy, Rz), N0 clamped: 20 free DOFs, all with mass.
    let m = cantilever();
    let (code, out, err) = fem(&["modal", m.to_str().unwrap(), "--modes", "1000", "--json"]);
    assert_eq!(code, 0, "{err}");
    assert!(err.contains("note: --modes 1000 is more than the model has: 20"), "{err}");
    let json: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(json["frequencies_hz"].as_array().unwrap().len(), 20);
    // Within the count: no note.
    let (_, _, err) = fem(&["modal", m.to_str().unwrap(), "--modes", "3"]);
    assert!(!err.contains("note:"), "{err}");
}

#[test]
fn a_transient_without_mass_or_damping_says_it_is_quasi_static() {
    let d = common::Dir::new("options", "massless");
    let model = d.file(
        "m.ron",
        r#"Model(schema_version: 1, name: "s",
    nodes: [Node(name: "A", x: 0.0), Node(name: "B", x: 1.0)],
    elements: [Spring(name: "k", from: "A", to: "B", stiffness: 100.0)],
    constraints: [Fix(node: "A", dof: Uy)],
    loads: [Force(node: "B", dof: Uy, value: 1.0, time: RampHold(ramp: 1e-3))])"#,
    );
    let (code, _, err) = fem(&["transient", model.to_str().unwrap(), "--t-end", "2e-3", "--dt", "1e-4"]);
    assert_eq!(code, 0, "{err}");
    assert!(err.contains("note: the model has no mass and no damping") && err.contains("quasi-static"), "{err}");
    // With a point mass the note goes.
    let text = std::fs::read_to_string(&model)
        .unwrap()
        .replace(r#"stiffness: 100.0)]"#, r#"stiffness: 100.0), PointMass(name: "m", node: "B", mass: 1.0)]"#);
    let (code, _, err) =
        fem(&["transient", d.file("m2.ron", &text).to_str().unwrap(), "--t-end", "2e-3", "--dt", "1e-4"]);
    assert_eq!(code, 0, "{err}");
    assert!(!err.contains("note:"), "{err}");
}

#[test]
fn self_weight_without_any_mass_is_refused() {
    let d = common::Dir::new("options", "selfweight");
    let beam = |density: &str| {
        format!(
            r#"Model(schema_version: 1, name: "p", dimension: Plane,
    nodes: [Node(name: "A", x: 0.0), Node(name: "B", x: 1.0)],
    elements: [Beam(name: "b", from: "A", to: "B", youngs_modulus: 2e11,
        section: General(area: 1e-4, second_moment_of_area: 1e-8){density})],
    constraints: [Fix(node: "A", dof: Ux), Fix(node: "A", dof: Uy), Fix(node: "A", dof: Rz)],
    loads: [SelfWeight(gravity: (0, -9.81, 0))])"#
        )
    };
    let (code, _, err) = fem(&["solve", d.file("m.ron", &beam("")).to_str().unwrap()]);
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("load #1: no element carries mass") && err.contains("SelfWeight would add no load"), "{err}");
    // With a density it loads the beam.
    assert_eq!(fem(&["solve", d.file("m2.ron", &beam(", density: 7850")).to_str().unwrap()]).0, 0);
}
