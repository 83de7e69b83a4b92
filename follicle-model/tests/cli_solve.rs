//! The `follicle solve` command end to end: readable, JSON and file output, and clear errors for
//! bad input (non-zero exit, a message that locates the problem, never a panic).

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn baseline_path() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../models/luo2021.ron")
}

fn baseline_text() -> String {
    std::fs::read_to_string(baseline_path()).unwrap()
}

fn follicle(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_follicle")).args(args).output().expect("the binary runs")
}

/// A fresh folder under the system temp dir for one test, removed when the test is done.
struct Scratch(PathBuf);

impl std::ops::Deref for Scratch {
    type Target = Path;
    fn deref(&self) -> &Path {
        &self.0
    }
}

impl AsRef<Path> for Scratch {
    fn as_ref(&self) -> &Path {
        &self.0
    }
}

impl Drop for Scratch {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

fn scratch(name: &str) -> Scratch {
    let dir = std::env::temp_dir().join(format!("follicle-cli-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    Scratch(dir)
}

/// Writes `text` as a model file and runs `follicle solve` on it; returns (exit ok, stderr).
fn solve_text(name: &str, text: &str, extra: &[&str]) -> (bool, String) {
    let dir = scratch(name);
    let path = dir.join("model.ron");
    std::fs::write(&path, text).unwrap();
    let mut args = vec!["solve", path.to_str().unwrap()];
    args.extend_from_slice(extra);
    let out = follicle(&args);
    let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
    assert!(!stderr.contains("panicked"), "{name}: panic: {stderr}");
    (out.status.success(), stderr)
}

/// Asserts that the modified baseline fails with a message containing every `needle`.
fn assert_rejected(name: &str, text: &str, extra: &[&str], needles: &[&str]) {
    let (ok, stderr) = solve_text(name, text, extra);
    assert!(!ok, "{name}: expected a failure");
    for n in needles {
        assert!(stderr.contains(n), "{name}: `{n}` missing from: {stderr}");
    }
}

fn replaced(from: &str, to: &str) -> String {
    let text = baseline_text();
    assert!(text.contains(from), "test setup: `{from}` not in the baseline");
    text.replacen(from, to, 1)
}

#[test]
fn json_output_has_the_documented_fields() {
    let out = follicle(&["solve", baseline_path().to_str().unwrap(), "--json"]);
    assert!(out.status.success());
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("one JSON object on stdout");
    assert_eq!(v["dofs"].as_array().unwrap().len(), 20);
    // θ8 is imposed: −10° in rad (penalty error ~1e-8 relative).
    let theta8 = v["dofs"][7].as_f64().unwrap();
    assert!((theta8 - (-10f64).to_radians()).abs() < 1e-8);
    let r_rs = v["r_rs"].as_f64().unwrap();
    assert!(r_rs > 1e-6 && r_rs < 1e-5, "r_rs in m: {r_rs}");
    assert!(["C", "S1", "S2"].contains(&v["shape"].as_str().unwrap()));
    for key in ["x", "u", "f", "r"] {
        assert_eq!(v["profile"][key].as_array().unwrap().len(), v["profile"]["x"].as_array().unwrap().len());
    }
    // r = u − f at every sample.
    let p = &v["profile"];
    for i in (0..p["x"].as_array().unwrap().len()).step_by(50) {
        let (u, f, r) = (p["u"][i].as_f64().unwrap(), p["f"][i].as_f64().unwrap(), p["r"][i].as_f64().unwrap());
        assert!((u - f - r).abs() <= 1e-15 * u.abs().max(f.abs()).max(1e-12));
    }
}

#[test]
fn set_overrides_a_parameter_and_changes_the_result() {
    let run = |extra: &[&str]| -> f64 {
        let mut args = vec!["solve", baseline_path().to_str().unwrap().to_owned().leak() as &str, "--json"];
        args.extend_from_slice(extra);
        let out = follicle(&args);
        assert!(out.status.success());
        let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
        v["r_rs"].as_f64().unwrap()
    };
    let base = run(&[]);
    let stiff = run(&["--set", "k3=1e6"]);
    // Paper, Fig 8: a tenfold k3 reduces r(RS) to about 11 % (checked precisely in the
    // integration tests); here only that --set reaches the model.
    assert!(stiff < 0.2 * base, "{stiff} vs {base}");
    let elim = run(&["--bc", "elimination"]);
    assert!((elim - base).abs() < 1e-6 * base);
}

#[test]
fn out_dir_gets_csv_svg_png_and_json() {
    let dir = scratch("out");
    let out = follicle(&["solve", baseline_path().to_str().unwrap(), "--out", dir.to_str().unwrap()]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let csv = std::fs::read_to_string(dir.join("profile.csv")).unwrap();
    assert_eq!(csv.lines().next().unwrap(), "x_m,u_m,f_m,r_m");
    assert_eq!(csv.lines().count(), 1 + follicle_model::profile::PROFILE_POINTS);
    let png = std::fs::read(dir.join("r_profile.png")).unwrap();
    assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
    let svg = std::fs::read_to_string(dir.join("r_profile.svg")).unwrap();
    assert!(svg.contains("<svg") && svg.contains("r (µm)"));
    let json: serde_json::Value = serde_json::from_slice(&std::fs::read(dir.join("solution.json")).unwrap()).unwrap();
    assert!(json["r_rs"].is_number());
    // No temporary files are left behind.
    assert!(std::fs::read_dir(&dir).unwrap().all(|e| !e.unwrap().file_name().to_string_lossy().contains(".tmp-")));
}

#[test]
fn human_summary_shows_units_r_and_shape() {
    let out = follicle(&["solve", baseline_path().to_str().unwrap()]);
    assert!(out.status.success());
    let text = String::from_utf8(out.stdout).unwrap();
    for needle in ["µm", "deg", "θ8", "r = +", "shape of r(x): S", "reactions"] {
        assert!(text.contains(needle), "`{needle}` missing:\n{text}");
    }
}

#[test]
fn ron_syntax_errors_report_line_and_column() {
    // Drop the comma after the first parameter entry: an error on that line.
    let text =
        replaced("source: \"paper, Methods: Young's modulus of the vibrissa 3.5 GPa [43,44]\"),", "source: \"x\")");
    let line = text.lines().position(|l| l.contains("source: \"x\")")).unwrap() + 2;
    let (ok, stderr) = solve_text("syntax", &text, &[]);
    assert!(!ok);
    assert!(stderr.contains(&format!("model.ron:{line}:")), "expected line {line}: {stderr}");
}

#[test]
fn unknown_fields_are_rejected_with_the_expected_ones() {
    assert_rejected(
        "unknown-field",
        &replaced("stiffness: \"k1\")", "stifness: \"k1\")"),
        &[],
        &["stifness", "stiffness"],
    );
}

#[test]
fn references_to_missing_nodes_and_parameters_are_named() {
    assert_rejected(
        "missing-node",
        &replaced("Spring(name: \"k3\", from: \"W3\"", "Spring(name: \"k3\", from: \"W9\""),
        &[],
        &["element #10 \"k3\"", "unknown node \"W9\"", "known nodes"],
    );
    assert_rejected(
        "missing-param",
        &replaced("stiffness: \"k4\"", "stiffness: \"k44\""),
        &[],
        &["element #11 \"k4\"", "unknown parameter `k44`", "known parameters"],
    );
}

#[test]
fn impossible_values_are_rejected_with_the_element_and_field() {
    assert_rejected(
        "negative-k",
        &replaced("stiffness: \"k3\"", "stiffness: \"-k3\""),
        &[],
        &["\"k3\"", "stiffness", ">= 0"],
    );
    assert_rejected("zero-modulus", &replaced("value: 3.5e9", "value: 0.0"), &[], &["Young's modulus", "> 0"]);
    assert_rejected("nan-radius", &replaced("value: 75e-6", "value: NaN"), &[], &["radius"]);
    assert_rejected("inf-k", &replaced("value: 1e6, unit: \"N/m\"", "value: inf, unit: \"N/m\""), &[], &["k4"]);
    assert_rejected(
        "coincident",
        &replaced("Node(name: \"W2\", x: \"x_cs\")", "Node(name: \"W2\", x: \"x_hb\")"),
        &[],
        &["element #1", "coincide"],
    );
    assert_rejected("div-zero", &replaced("value: \"7 / 3\"", "value: \"7 / 0\""), &[], &["k6_over_k5", "inf"]);
}

#[test]
fn an_unconstrained_model_is_reported_as_a_mechanism() {
    // Without u19 = u20 = 0 the whole structure can translate and rotate freely.
    let text = replaced("Fix(node: \"G5\", dof: Uy),", "").replacen("Fix(node: \"G6\", dof: Uy),", "", 1);
    for bc in ["penalty", "elimination"] {
        assert_rejected(&format!("mechanism-{bc}"), &text, &["--bc", bc], &["singular", "mechanism", "G5 Uy"]);
    }
}

#[test]
fn bad_overrides_are_rejected() {
    let text = baseline_text();
    assert_rejected("unknown-set", &text, &["--set", "k7=1"], &["unknown parameter `k7`", "k1, k2"]);
    assert_rejected("bad-set", &text, &["--set", "k3"], &["NAME=VALUE"]);
    assert_rejected("nan-set", &text, &["--set", "k3=abc"], &["not a number"]);
    let (ok, _) = solve_text("missing-file", &text, &[]);
    assert!(ok);
    let out = follicle(&["solve", "/nonexistent/model.ron"]);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("/nonexistent/model.ron"));
}

#[test]
fn follicle_sections_are_checked_at_load() {
    // A landmark that evaluates to infinity (x_hb = 0) once reached the JSON as `null`.
    assert_rejected(
        "landmark-inf",
        &replaced(r#"("HB", "x_hb")"#, r#"("HB", "1 / x_hb")"#),
        &[],
        &["landmark \"HB\"", "finite"],
    );
    // A whisker chain that skips a node lying on it (here W2) would interpolate r(x) across it.
    assert_rejected(
        "chain-skips-node",
        &replaced(r#"whisker: ["W1", "W2", "W3", "W4"]"#, r#"whisker: ["W1", "W3", "W4"]"#),
        &[],
        &["follicle field whisker", "\"W2\"", "not listed"],
    );
    // A typo in the section is located.
    assert_rejected("follicle-typo", &replaced("rs: \"x_rs\"", "rz: \"x_rs\""), &[], &["model.ron:", "rz"]);
}

#[test]
fn follicles_under_extends_are_merged() {
    // A child that extends the whisker row and renames nothing keeps the parent's three
    // follicles; once they were dropped without a word.
    let dir = scratch("extends-follicles");
    let row = Path::new(env!("CARGO_MANIFEST_DIR")).join("../models/whisker-row.ron");
    let child = dir.join("child.ron");
    std::fs::write(
        &child,
        format!(r#"Model(schema_version: 1, name: "child", extends: "{}")"#, row.canonicalize().unwrap().display()),
    )
    .unwrap();
    let out = follicle(&["solve", child.to_str().unwrap(), "--json"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let further = v["follicles"].as_array().map_or(0, Vec::len);
    let parent = follicle(&["solve", row.to_str().unwrap(), "--json"]);
    let p: serde_json::Value = serde_json::from_slice(&parent.stdout).unwrap();
    assert_eq!(further, p["follicles"].as_array().map_or(0, Vec::len));
    assert!(further >= 2, "the row has neighbours");
    assert_eq!(v["r_rs"], p["r_rs"]);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn nonlinear_solve_keeps_the_json_form_and_adds_its_path() {
    // A Line model (no corotational elements) solved nonlinearly equals its linear elimination
    // solve to the Newton tolerance, and the plugin's outputs stay.
    let json = |extra: &[&str]| -> serde_json::Value {
        let path = baseline_path();
        let mut args = vec!["solve", path.to_str().unwrap(), "--json"];
        args.extend_from_slice(extra);
        let out = follicle(&args);
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        serde_json::from_slice(&out.stdout).unwrap()
    };
    let (linear, nonlinear) = (json(&["--bc", "elimination"]), json(&["--nonlinear", "--steps", "2"]));
    let (a, b) = (linear["dofs"].as_array().unwrap(), nonlinear["dofs"].as_array().unwrap());
    let scale = a.iter().fold(0.0f64, |m, v| m.max(v.as_f64().unwrap().abs()));
    for (x, y) in a.iter().zip(b) {
        assert!((x.as_f64().unwrap() - y.as_f64().unwrap()).abs() <= 1e-8 * scale);
    }
    let nl = &nonlinear["nonlinear"];
    assert_eq!(nl["load_factors"].as_array().unwrap().len(), 2);
    assert_eq!(nl["iterations"].as_array().unwrap().len(), 2);
    assert_eq!(nl["corotational_elements"], 0);
    assert!(nonlinear["r_rs"].as_f64().is_some() && nonlinear["dof_table"].as_array().is_some());

    // A Plane rod rolled into a circle: its tip rotation is reported as 2π, not wrapped; with
    // --out every step's state is written.
    let dir = scratch("roll-up");
    let model = Path::new(env!("CARGO_MANIFEST_DIR")).join("../models/examples/roll-up.ron");
    let out = follicle(&["solve", model.to_str().unwrap(), "--json", "--out", dir.to_str().unwrap()]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let tip = v["dof_table"].as_array().unwrap().iter().find(|d| d["dof"] == "tip Rz").unwrap();
    assert!((tip["value"].as_f64().unwrap() - 2.0 * std::f64::consts::PI).abs() < 1e-8, "{tip}");
    assert_eq!(v["nonlinear"]["load_factors"].as_array().unwrap().last().unwrap().as_f64(), Some(1.0));
    let steps = std::fs::read_to_string(dir.join("steps.csv")).unwrap();
    assert_eq!(steps.lines().count(), 21, "header and 20 steps");
    assert!(steps.starts_with("step,path (-),load_factor (-),iterations,root Ux (m)"));
    let _ = std::fs::remove_dir_all(&dir);

    // Nonlinear options on a linear solve are refused, not ignored.
    let out = follicle(&["solve", baseline_path().to_str().unwrap(), "--steps", "3"]);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("--nonlinear"));
}

/// A value printed by `format_si` ("+1.234 mN m", "-5.6 N m"), in SI.
fn parse_si(text: &str) -> f64 {
    let mut parts = text.split_whitespace();
    let number: f64 = parts.next().unwrap().parse().unwrap();
    let unit = parts.next().unwrap_or("");
    let factor = match unit.chars().next() {
        Some('p') => 1e-12,
        Some('n') => 1e-9,
        Some('µ') => 1e-6,
        Some('m') => 1e-3,
        Some('k') => 1e3,
        Some('M') => 1e6,
        _ => 1.0,
    };
    number * factor
}

#[test]
fn a_nonlinear_summary_shows_the_chord_frame_member_moments() {
    // cantilever-pole.ron: a 1 m rod in 40 beams, its base turned against a point pole (0.2
    // rad here: a few seconds in debug; the shipped 1 rad needs ~240 cut steps). The rod beyond the contact point is free (no loads), so its moments vanish; towards the
    // root they grow with the lever arm of the contact force. The summary's "frame members"
    // lines must show these (the chord-frame forces, as JSON `end_forces`), not K u of the
    // large-rotation state.
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../models/examples/cantilever-pole.ron");
    let path = path.to_str().unwrap();
    // One run: the summary on stdout, the same report as JSON in solution.json.
    let dir = scratch("chord-moments");
    let out = follicle(&["solve", path, "--set", "base_rotation=0.2", "--out", dir.to_str().unwrap()]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let text = String::from_utf8(out.stdout).unwrap();
    let v: serde_json::Value = serde_json::from_slice(&std::fs::read(dir.join("solution.json")).unwrap()).unwrap();
    let s_contact = v["contacts"][0]["s"].as_f64().unwrap();
    let ends = v["end_forces"].as_array().unwrap();
    let mut moments = Vec::new();
    for line in text.lines().filter(|l| l.trim_start().starts_with("rod_e")) {
        let name = line.split_whitespace().next().unwrap();
        let m = line.split("   M ").nth(1).unwrap().split("   max").next().unwrap();
        let (from, to) = m.split_once(" / ").unwrap();
        let (from, to) = (parse_si(from), parse_si(to));
        let e = ends.iter().find(|e| e["name"] == name).unwrap();
        let (j0, j1) = (e["moment"][0].as_f64().unwrap(), e["moment"][1].as_f64().unwrap());
        // The section moment at `from` is minus the end moment there; 4 digits printed.
        let close = |a: f64, b: f64| (a - b).abs() <= 1e-3 * a.abs().max(b.abs()) + 1e-12;
        assert!(close(from, -j0) && close(to, j1), "{name}: summary {from} / {to}, JSON {j0} / {j1}");
        let k: usize = name.trim_start_matches("rod_e").parse().unwrap();
        moments.push((k, from.abs().max(to.abs())));
    }
    assert_eq!(moments.len(), 40, "{text}");
    let largest = moments.iter().fold(0.0_f64, |m, x| m.max(x.1));
    for &(k, m) in &moments {
        // Element k spans s ∈ [(k−1)/40, k/40] m; wholly beyond the contact it is unloaded.
        if (k - 1) as f64 / 40.0 > s_contact + 1e-9 {
            assert!(m < 1e-6 * largest, "rod_e{k} beyond the contact at s = {s_contact}: |M| = {m}");
        }
    }
    let near_root = moments.iter().find(|x| x.0 == 1).unwrap().1;
    assert!(near_root > 0.5 * largest, "the root carries the largest moment: {near_root} of {largest}");
}
