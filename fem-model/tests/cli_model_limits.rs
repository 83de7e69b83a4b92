//! Model files at the edges of composition (issue #15's hardening): the whole model's size is
//! bounded, not only each generator's, includes of includes cannot multiply without end, and a
//! file that is not a model is not quoted.

use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

mod common;

/// A temporary folder for test `tag`.
fn dir(tag: &str) -> common::Dir {
    common::Dir::new("model-limits", tag)
}

/// `fem solve <model>`: exit code and stderr.
fn solve(model: &Path) -> (i32, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_fem"))
        .args(["solve", model.to_str().unwrap()])
        .stdin(Stdio::null())
        .output()
        .unwrap();
    (out.status.code().unwrap_or(-1), String::from_utf8_lossy(&out.stderr).into())
}

const SPRING: &str = r#"Model(schema_version: 1, name: "s",
    nodes: [Node(name: "A", x: 0.0), Node(name: "B", x: 1.0)],
    elements: [Spring(name: "k", from: "A", to: "B", stiffness: 100.0)],
    constraints: [Fix(node: "A", dof: Uy)], loads: [Force(node: "B", dof: Uy, value: 1.0)])"#;

#[test]
fn several_chains_are_limited_together() {
    let d = dir("chains");
    // Four chains of 10⁶ elements: each within its own limit, 4·10⁶ in all.
    let chain = |k: usize| {
        format!(
            r#"BeamChain(name: "c{k}", from: "N{k}", to: "N{}", count: 1000000, youngs_modulus: 1e9,
                section: General(second_moment_of_area: 1e-8))"#,
            k + 1
        )
    };
    let nodes: Vec<String> = (0..5).map(|k| format!(r#"Node(name: "N{k}", x: {k}.0)"#)).collect();
    let chains: Vec<String> = (0..4).map(chain).collect();
    let model = d.file(
        "m.ron",
        &format!(
            r#"Model(schema_version: 1, name: "m", nodes: [{}], generators: [{}],
                constraints: [Fix(node: "N0", dof: Uy)])"#,
            nodes.join(", "),
            chains.join(", ")
        ),
    );
    let start = Instant::now();
    let (code, err) = solve(&model);
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("4000000 elements") && err.contains("fewer or coarser chains"), "{err}");
    // Refused before any chain is made (making 10⁶ elements alone takes seconds).
    assert!(start.elapsed() < Duration::from_secs(30), "took {:?}", start.elapsed());
}

#[test]
fn includes_of_includes_are_limited_in_number() {
    let d = dir("includes");
    d.file("y12.ron", SPRING);
    // Each level includes the next three times: 3¹² reads of the spring at the bottom.
    for i in (0..12).rev() {
        let includes: Vec<String> =
            ["a", "b", "c"].iter().map(|p| format!(r#"Include(file: "y{}.ron", prefix: "{p}{i}")"#, i + 1)).collect();
        d.file(
            &format!("y{i}.ron"),
            &format!(r#"Model(schema_version: 1, name: "y", generators: [{}])"#, includes.join(", ")),
        );
    }
    let start = Instant::now();
    let (code, err) = solve(&d.0.join("y0.ron"));
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("more than 1000 files"), "{err}");
    assert!(start.elapsed() < Duration::from_secs(30), "took {:?}", start.elapsed());
}

#[test]
fn a_file_that_starts_with_a_bare_parenthesis_is_not_quoted() {
    let d = dir("bare");
    d.file("secret.txt", "(SECRET_TOKEN_abc123: 5)");
    let model = d.file("m.ron", &SPRING.replacen("name: \"s\",", "name: \"s\", extends: \"secret.txt\",", 1));
    let (code, err) = solve(&model);
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("does not look like a model file"), "{err}");
    assert!(!err.contains("SECRET"), "{err}");
}

#[test]
fn a_byte_order_mark_before_the_model_is_skipped() {
    let d = dir("bom");
    let model = d.file("m.ron", &format!("\u{feff}{SPRING}"));
    let (code, err) = solve(&model);
    assert_eq!(code, 0, "{err}");
}

#[test]
fn a_value_of_the_wrong_type_says_what_a_value_may_be() {
    let d = dir("value");
    let model = d.file("m.ron", &SPRING.replace("stiffness: 100.0", "stiffness: true"));
    let (code, err) = solve(&model);
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("m.ron:3:") && err.contains("a number") && err.contains("expression"), "{err}");
    assert!(!err.contains("untagged"), "{err}");
}

#[test]
fn an_include_cycle_is_labelled_as_an_include() {
    let d = dir("include-cycle");
    // a includes b, b includes a: the cycle is met at an `Include`, not at an `extends`.
    d.file("a.ron", r#"Model(schema_version: 1, name: "a", generators: [Include(file: "b.ron", prefix: "B_")])"#);
    d.file("b.ron", r#"Model(schema_version: 1, name: "b", generators: [Include(file: "a.ron", prefix: "A_")])"#);
    let (code, err) = solve(&d.0.join("a.ron"));
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("generator #1 (Include): circular inclusion"), "{err}");
    assert!(!err.contains("(extends)"), "{err}");
    // An `extends` cycle keeps its label.
    d.file("c.ron", r#"Model(schema_version: 1, name: "c", extends: "c.ron")"#);
    let (code, err) = solve(&d.0.join("c.ron"));
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("extends: circular inclusion"), "{err}");
}

#[test]
fn empty_node_names_and_names_with_a_colon_are_refused_by_position() {
    let d = dir("node-names");
    // ':' separates node and DOF in `--history W5:Uy` and in output columns.
    for (name, expected) in [
        ("", r#"node #2: the 2nd entry of `nodes` has an empty name"#),
        ("B:Uy", r#"node #2: node name "B:Uy" (the 2nd entry of `nodes`) contains ':'"#),
    ] {
        let text = SPRING.replace(r#""B""#, &format!("{name:?}"));
        let (code, err) = solve(&d.file("m.ron", &text));
        assert_eq!(code, 1, "{err}");
        assert!(err.contains(expected), "{name:?}: {err}");
    }
}
