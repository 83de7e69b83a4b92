//! `follicle study` on bad input: a clear error (what, where, how to fix), no panic, no output
//! files. (Supports the reproduction of Luo et al. 2021, Figs 5–8: the study files are data and
//! must fail loudly when wrong.) No numeric tolerance: the checks are on messages and files.

use std::path::{Path, PathBuf};

use clap::Parser;
use fem_model::cli::{Cli, run};
use follicle_model::Follicle;
use integration_tests::model_path;

struct Tmp(PathBuf);

impl Drop for Tmp {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

fn tmp(name: &str) -> Tmp {
    let dir = std::env::temp_dir().join(format!("follicle-study-errors-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    Tmp(dir)
}

/// Writes a study whose `vary` and `outputs` are given, next to a copy of the baseline model.
fn study(dir: &Path, vary: &str, extra: &str) -> PathBuf {
    std::fs::copy(model_path("luo2021.ron"), dir.join("luo2021.ron")).unwrap();
    let text = format!(
        "Study(\n    schema_version: 1,\n    name: \"t\",\n    model: \"luo2021.ron\",\n    vary: [{vary}],\n    \
         outputs: [R(name: \"r_rs\", at: Param(\"x_rs\"))],\n{extra})\n"
    );
    let path = dir.join("study.ron");
    std::fs::write(&path, text).unwrap();
    path
}

fn run_study(path: &Path, out: &Path) -> Result<(), String> {
    let cli = Cli::try_parse_from([
        "follicle",
        "study",
        path.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--threads",
        "2",
    ])
    .map_err(|e| e.to_string())?;
    run::<Follicle>(cli.command).map_err(|e| e.to_string())
}

fn expect_error(vary: &str, extra: &str, needles: &[&str]) {
    // A fresh folder per call: tests run in parallel.
    static NEXT: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
    let t = tmp(&format!("case{}", NEXT.fetch_add(1, std::sync::atomic::Ordering::Relaxed)));
    let path = study(&t.0, vary, extra);
    let out = t.0.join("out");
    let message = run_study(&path, &out).expect_err("bad study accepted");
    for n in needles {
        assert!(message.contains(n), "message lacks `{n}`: {message}");
    }
    assert!(!out.join("results.csv").exists(), "no results written on error");
}

#[test]
fn syntax_error_gives_file_line_and_column() {
    let t = tmp("syntax");
    let path = t.0.join("bad.ron");
    std::fs::write(&path, "Study(\n    schema_version: 1,\n    name: \"x\"\n    model: \"m.ron\",\n)\n").unwrap();
    let message = run_study(&path, &t.0.join("out")).unwrap_err();
    assert!(message.contains("bad.ron:4:"), "{message}");
}

#[test]
fn unknown_field_is_rejected() {
    expect_error(r#"Param(name: "k3", values: List([1e5]))"#, "    colour: 3,\n", &["study.ron:", "colour"]);
}

#[test]
fn unknown_parameter_is_named_with_the_known_ones() {
    expect_error(r#"Param(name: "k9", values: List([1e5]))"#, "", &["unknown parameter `k9`", "k3", "vary[0]"]);
}

#[test]
fn log_spacing_needs_positive_bounds() {
    expect_error(
        r#"Param(name: "k3", values: Log(from: 0.0, to: 1e6, points: 5))"#,
        "",
        &["positive bounds", "Linear"],
    );
}

#[test]
fn zero_points_are_rejected() {
    expect_error(r#"Param(name: "k3", values: Linear(from: 1e5, to: 1e6, points: 0))"#, "", &["at least 1 point"]);
}

#[test]
fn empty_list_and_empty_grid_are_rejected() {
    expect_error(r#"Param(name: "k3", values: List([]))"#, "", &["empty"]);
    expect_error("", "", &["no axes"]);
}

#[test]
fn figure_must_name_a_grid_variable() {
    expect_error(
        r#"Param(name: "k3", values: List([1e5, 1e6]))"#,
        "    figures: [ShapeMap(file: \"m\", x: \"k3\", y: \"k2\")],\n",
        &["figures[0]", "`k2` is not a grid variable", "k3"],
    );
}

#[test]
fn a_singular_point_is_reported_with_its_coordinates() {
    // k5 = k6 = 0 leaves the follicle (whisker and wall, joined by k1..k3) free to translate: a
    // mechanism at that grid point only. (With k1..k4 = 0 as well, the whisker would float at every
    // point.)
    expect_error(
        r#"Param(name: "k_ext", values: List([1e4, 0.0]))"#,
        "    fixed: [(\"k4\", 0.0)],\n",
        &["grid point k_ext = 0e0"],
    );
}

#[test]
fn a_good_study_writes_results_with_units_and_is_thread_independent() {
    let t = tmp("good");
    let path =
        study(&t.0, r#"SumRatio(a: "k5", b: "k6", sum: List([1e4]), ratio: Log(from: 0.05, to: 20.0, points: 5))"#, "");
    run_study(&path, &t.0.join("a")).unwrap();
    let a = std::fs::read_to_string(t.0.join("a/results.csv")).unwrap();
    assert_eq!(a.lines().next().unwrap(), "point,k5_plus_k6_N_per_m,k5_over_k6,k5_N_per_m,k6_N_per_m,r_rs_m");
    assert_eq!(a.lines().count(), 6);
    // k5 + k6 = S and k5/k6 = ρ: k5 = Sρ/(1 + ρ), k6 = S/(1 + ρ); check the first row's coupling.
    let row: Vec<f64> = a.lines().nth(1).unwrap().split(',').map(|v| v.parse().unwrap()).collect();
    assert!((row[3] + row[4] - 1e4).abs() < 1e-9 && (row[3] / row[4] - 0.05).abs() < 1e-12);
    // `point` counts the rows from 0.
    let points: Vec<&str> = a.lines().skip(1).map(|l| l.split(',').next().unwrap()).collect();
    assert_eq!(points, ["0", "1", "2", "3", "4"]);
    let cli = Cli::try_parse_from([
        "follicle",
        "study",
        path.to_str().unwrap(),
        "--out",
        t.0.join("b").to_str().unwrap(),
        "--threads",
        "1",
    ])
    .unwrap();
    run::<Follicle>(cli.command).unwrap();
    assert_eq!(a, std::fs::read_to_string(t.0.join("b/results.csv")).unwrap(), "identical for 1 and 2 threads");
}
