//! Hostile and careless input to the `fem` command (issue #14): every case exits non-zero with
//! a located message and writes nothing outside `--out`; none panics.

use std::path::Path;
use std::process::{Command, Stdio};

mod common;

/// A temporary folder for test `tag`.
fn dir(tag: &str) -> common::Dir {
    common::Dir::new("hostile", tag)
}

fn fem(args: &[&str]) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_fem")).args(args).stdin(Stdio::null()).output().unwrap();
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into(),
        String::from_utf8_lossy(&out.stderr).into(),
    )
}

/// Fails (exit 1, not a panic's 101 or a signal) with a message containing every needle.
fn refused(args: &[&str], needles: &[&str]) -> String {
    let (code, _, err) = fem(args);
    assert_eq!(code, 1, "{args:?}: exit {code}, stderr {err}");
    assert!(!err.contains("panicked"), "{args:?}: {err}");
    for n in needles {
        assert!(err.contains(n), "{args:?}: `{n}` not in: {err}");
    }
    err
}

const SPRING: &str = r#"Model(schema_version: 1, name: "s",
    nodes: [Node(name: "A", x: 0.0), Node(name: "B", x: 1.0)],
    elements: [Spring(name: "k", from: "A", to: "B", stiffness: 100.0)],
    constraints: [Fix(node: "A", dof: Uy)], loads: [Force(node: "B", dof: Uy, value: 1.0)])"#;

#[test]
fn files_that_are_not_models_are_refused_without_echo() {
    let d = dir("files");
    refused(&["solve", "/dev/zero"], &["/dev/zero", "not a regular file"]);
    refused(&["solve", d.0.to_str().unwrap()], &["is a folder"]);
    let secret = d.file("secret.txt", "root:x:0:0:TOPSECRET\n");
    let e = refused(&["solve", secret.to_str().unwrap()], &["secret.txt:1:1", "does not look like a model file"]);
    assert!(!e.contains("TOPSECRET") && !e.contains("root"), "{e}");
    let m = d.file("e.ron", &format!(r#"Model(schema_version: 1, name: "e", extends: "{}")"#, secret.display()));
    let e = refused(&["solve", m.to_str().unwrap()], &["does not look like a model file"]);
    assert!(!e.contains("TOPSECRET"), "{e}");
    let m = d.file("m.ron", r#"Model(schema_version: 1, name: "e", extends: "missing.ron")"#);
    refused(&["solve", m.to_str().unwrap()], &["m.ron", "field extends", "missing.ron"]);
    let bad = d.0.join("u.ron");
    std::fs::write(&bad, b"Model(\n  name: \"\xff\")").unwrap();
    refused(&["solve", bad.to_str().unwrap()], &["u.ron:2:", "UTF-8"]);
}

#[cfg(unix)]
#[test]
fn a_fifo_does_not_hang() {
    let d = dir("fifo");
    let fifo = d.0.join("f.ron");
    assert!(Command::new("mkfifo").arg(&fifo).status().unwrap().success());
    refused(&["solve", fifo.to_str().unwrap()], &["not a regular file"]);
}

#[test]
fn a_closed_stdout_is_an_error_not_a_panic() {
    let d = dir("pipe");
    let m = d.file("s.ron", SPRING);
    let mut child = Command::new(env!("CARGO_BIN_EXE_fem"))
        .args(["solve", m.to_str().unwrap(), "--json"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    drop(child.stdout.take()); // the reader goes away before the program writes
    let out = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!err.contains("panicked"), "{err}");
    if Path::new("/dev/full").exists() {
        let full = std::fs::OpenOptions::new().write(true).open("/dev/full").unwrap();
        let out =
            Command::new(env!("CARGO_BIN_EXE_fem")).args(["solve", m.to_str().unwrap()]).stdout(full).output().unwrap();
        assert_eq!(out.status.code(), Some(1));
        assert!(String::from_utf8_lossy(&out.stderr).contains("<stdout>"));
    }
}

#[test]
fn limits_are_checked_before_allocating() {
    let d = dir("limits");
    d.file("s.ron", SPRING);
    d.file(
        "p.ron",
        &SPRING.replace("nodes:", "parameters: [Param(name: \"k\", value: 100.0, unit: \"N/m\"), Param(name: \"c\", value: 1.0, unit: \"N/m\")], nodes:"),
    );
    let st = |vary: &str, extra: &str| {
        d.file(
            "st2.ron",
            &format!(
                "Study(schema_version: 1, name: \"st\", model: \"p.ron\", vary: [{vary}], outputs: [Dof(name: \"u\", node: \"B\", dof: Uy)]{extra})"
            ),
        )
    };
    for points in ["1000000000", "18446744073709551615"] {
        let s = st(&format!("Param(name: \"k\", values: Linear(from: 1, to: 2, points: {points}))"), "");
        refused(&["study", s.to_str().unwrap()], &["st2.ron", "exceed the limit"]);
    }
    let s = st(
        "SumRatio(a: \"k\", b: \"c\", sum: Linear(from: 1, to: 2, points: 1000000), ratio: Linear(from: 1, to: 2, points: 1000000))",
        "",
    );
    refused(&["study", s.to_str().unwrap()], &["exceed the limit"]);
    let s = st("Param(name: \"k\", values: Log(from: 1e-320, to: 1, points: 3))", "");
    refused(&["study", s.to_str().unwrap()], &["smallest normal number"]);
    let s = st("Param(name: \"k\", values: List([1e-320]))", "");
    refused(&["study", s.to_str().unwrap()], &["smallest normal number"]);
    let generator = d.file(
        "g.ron",
        r#"Model(schema_version: 1, name: "g", nodes: [Node(name: "A", x: 0.0), Node(name: "B", x: 1.0)],
        generators: [BeamChain(name: "c", from: "A", to: "B", count: 1000000000, youngs_modulus: 1e9, section: General(second_moment_of_area: 1e-8))])"#,
    );
    refused(&["solve", generator.to_str().unwrap()], &["field count", "at most 1000000"]);
    let t = d.file("s2.ron", SPRING);
    refused(&["transient", t.to_str().unwrap(), "--t-end", "1e7", "--dt", "1e-5"], &["option --dt", "limit"]);
    refused(&["transient", t.to_str().unwrap(), "--t-end", "1", "--dt", "1e-300"], &["option --dt", "limit"]);
}

#[test]
fn outputs_stay_inside_the_output_folder() {
    let d = dir("paths");
    d.file("p.ron", &SPRING.replace("nodes:", "parameters: [Param(name: \"k\", value: 100.0, unit: \"N/m\")], nodes:"));
    for (name, file) in [("st", "../../x"), ("st", "/abs/x"), ("st", ""), ("..", "ok"), ("a/b", "ok")] {
        let s = d.file(
            "st.ron",
            &format!(
                "Study(schema_version: 1, name: \"{name}\", model: \"p.ron\", vary: [Param(name: \"k\", values: List([1, 2]))],
                 outputs: [Dof(name: \"u\", node: \"B\", dof: Uy)], figures: [Curve(file: \"{file}\", x: \"k\", y: [\"u\"])])"
            ),
        );
        refused(
            &["study", s.to_str().unwrap(), "--out", d.0.join("out").to_str().unwrap()],
            &["not a plain file name"],
        );
    }
    assert!(!d.0.join("x.svg").exists() && !Path::new("/abs").exists());
}

#[test]
fn study_typos_are_located() {
    let d = dir("typos");
    d.file("p.ron", &SPRING.replace("nodes:", "parameters: [Param(name: \"k\", value: 100.0, unit: \"N/m\")], nodes:"));
    let s = d.file(
        "st.ron",
        "Study(schema_version: 1, name: \"st\", model: \"p.ron\",\n vary: [Param(name: \"k\", values: Linear(from: 1, to: 2, pointz: 3))],\n outputs: [])",
    );
    refused(&["study", s.to_str().unwrap()], &["st.ron:2:", "pointz"]);
    let s = d.file(
        "st.ron",
        "Study(schema_version: 1, name: \"st\", model: \"p.ron\", vary: [Param(name: \"k\", values: List([1]))],\n outputs: [Dof(name: \"u\", node: \"B\", dof: Uy, titel: \"x\")])",
    );
    refused(&["study", s.to_str().unwrap()], &["st.ron:2:", "titel"]);
}

#[test]
fn merge_checks_each_shard() {
    let d = dir("merge");
    d.file("p.ron", &SPRING.replace("nodes:", "parameters: [Param(name: \"k\", value: 100.0, unit: \"N/m\")], nodes:"));
    let study = |name: &str, n: usize| {
        d.file(
            &format!("{name}.ron"),
            &format!(
                "Study(schema_version: 1, name: \"st\", model: \"p.ron\", vary: [Param(name: \"k\", values: Linear(from: 1, to: 2, points: {n}))], outputs: [Dof(name: \"u\", node: \"B\", dof: Uy)])"
            ),
        )
    };
    let (a, b) = (study("a", 10), study("b", 10));
    let shard = |s: &Path, i: usize, tag: &str| {
        let out = d.0.join(tag);
        let (code, _, err) =
            fem(&["study", s.to_str().unwrap(), "--shard", &format!("{i}/2"), "--out", out.to_str().unwrap()]);
        assert_eq!(code, 0, "{err}");
        out
    };
    let (s1, s2) = (shard(&a, 1, "s1"), shard(&a, 2, "s2"));
    let merged = d.0.join("m");
    let ok = fem(&["merge", s1.to_str().unwrap(), s2.to_str().unwrap(), "--out", merged.to_str().unwrap()]);
    assert_eq!(ok.0, 0, "{}", ok.2);
    std::fs::remove_dir_all(&merged).unwrap();
    // A shard of another study file with the same name and size: another content hash.
    std::fs::write(&b, std::fs::read_to_string(&b).unwrap().replace("to: 2", "to: 3")).unwrap();
    let other = shard(&b, 2, "o2");
    refused(
        &["merge", s1.to_str().unwrap(), other.to_str().unwrap(), "--out", merged.to_str().unwrap()],
        &["content hash"],
    );
    // A results.csv cut mid-row, or with an extra row.
    let csv = s2.join("results.csv");
    let text = std::fs::read_to_string(&csv).unwrap();
    std::fs::write(&csv, &text[..text.len() - 3]).unwrap();
    refused(
        &["merge", s1.to_str().unwrap(), s2.to_str().unwrap(), "--out", merged.to_str().unwrap()],
        &["middle of a row"],
    );
    // A repeated row is caught by its `point` index (and would be by the row count).
    std::fs::write(&csv, format!("{text}{}", text.lines().last().unwrap()) + "\n").unwrap();
    refused(&["merge", s1.to_str().unwrap(), s2.to_str().unwrap(), "--out", merged.to_str().unwrap()], &["grid point"]);
    // Two rows swapped keep the count but not the order.
    let mut lines: Vec<&str> = text.lines().collect();
    lines.swap(1, 2);
    std::fs::write(&csv, lines.join("\n") + "\n").unwrap();
    refused(
        &["merge", s1.to_str().unwrap(), s2.to_str().unwrap(), "--out", merged.to_str().unwrap()],
        &["line 2", "grid point"],
    );
    // A row lost: the count.
    std::fs::write(&csv, text.lines().take(text.lines().count() - 1).collect::<Vec<_>>().join("\n") + "\n").unwrap();
    refused(&["merge", s1.to_str().unwrap(), s2.to_str().unwrap(), "--out", merged.to_str().unwrap()], &["rows"]);
    assert!(!merged.join("results.csv").exists(), "a refused merge leaves no results.csv");
    // A huge shard count is refused, not an empty slice.
    refused(&["study", a.to_str().unwrap(), "--shard", "1/18446744073709551615"], &["--shard", "at most 10"]);
}

#[test]
fn modal_of_a_spring_and_mass_writes_its_figure() {
    // Once a panic (no beam chain to draw). The frequency is √(k/m)/2π = √100/2π = 1.5915 Hz.
    let d = dir("modal");
    let m = d.file(
        "sm.ron",
        r#"Model(schema_version: 1, name: "sm", nodes: [Node(name: "A", x: 0.0), Node(name: "B", x: 1.0)],
        elements: [Spring(name: "k", from: "A", to: "B", stiffness: 100.0), PointMass(name: "m", node: "B", mass: 1.0)],
        constraints: [Fix(node: "A", dof: Uy)])"#,
    );
    let out = d.0.join("out");
    let (code, stdout, err) =
        fem(&["modal", m.to_str().unwrap(), "--modes", "1", "--json", "--out", out.to_str().unwrap()]);
    assert_eq!(code, 0, "{err}");
    let json: serde_json::Value = serde_json::from_str(&stdout).unwrap();
    let f = json["frequencies_hz"][0].as_f64().unwrap();
    assert!((f - 10.0 / (2.0 * std::f64::consts::PI)).abs() < 1e-9, "{f}");
    assert!(out.join("mode_shapes.svg").exists() && out.join("mode_shapes.png").exists());
}

#[test]
fn errors_in_inherited_entries_name_the_file_that_declared_them() {
    let d = dir("origins");
    // The parent's load is on a DOF no element of the child's model uses (the child removes the
    // spring): the error is in the parent's entry, so it must name the parent file.
    d.file(
        "parent.ron",
        r#"Model(schema_version: 1, name: "p",
        nodes: [Node(name: "A", x: 0.0), Node(name: "B", x: 1.0), Node(name: "C", x: 2.0)],
        elements: [Spring(name: "k", from: "A", to: "B", stiffness: 100.0), Spring(name: "k2", from: "B", to: "C", stiffness: 100.0)],
        constraints: [Fix(node: "A", dof: Uy)], loads: [Force(node: "C", dof: Uy, value: 1.0)])"#,
    );
    let child = d.file("child.ron", r#"Model(schema_version: 1, name: "c", extends: "parent.ron", remove: ["k2"])"#);
    refused(&["solve", child.to_str().unwrap()], &["child.ron", "load #1 (from ", "parent.ron)", "C Uy"]);
    // The child's own entries carry no such note.
    let own = d.file(
        "own.ron",
        r#"Model(schema_version: 1, name: "o", extends: "parent.ron", elements: [Spring(name: "k2", from: "B", to: "C", stiffness: -1.0)])"#,
    );
    let e = refused(&["solve", own.to_str().unwrap()], &["element #2 \"k2\""]);
    assert!(!e.contains("(from"), "{e}");
}
