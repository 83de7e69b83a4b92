//! The follicle plugin's commands on hostile input: receptor bins, trials, depths, names and
//! options; the kept-points limits of `reproduce` and `geometry`; the geometry search's rules;
//! nonsense follicle sections. Each is refused before anything runs or is allocated, with a
//! message that says what, where and how to fix, and leaves no output. No numeric tolerance:
//! the checks are on messages and files.

use std::path::{Path, PathBuf};

use clap::Parser;
use fem_core::Integrator;
use fem_model::cli::{Cli, run};
use fem_model::dynamics::TransientSettings;
use follicle_model::Follicle;
use follicle_model::receptors::{
    MAX_PSTH_BINS, MAX_SPIKE_DRAWS, MAX_TRIALS, ReceptorsArgs, SpikesSpec, check_run, receptors, respond,
};
use integration_tests::{default_studies_dir, model_path};

struct Tmp(PathBuf);

impl Drop for Tmp {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

fn tmp(name: &str) -> Tmp {
    let dir = std::env::temp_dir().join(format!("follicle-input-limits-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    Tmp(dir)
}

fn abs(name: &str) -> String {
    std::fs::canonicalize(model_path(name)).unwrap().display().to_string()
}

/// The shipped receptors model with `from` replaced by `to` (the base model made absolute), in `dir`.
fn receptors_model(dir: &Path, from: &str, to: &str) -> PathBuf {
    let text = std::fs::read_to_string(model_path("luo2021-receptors.ron")).unwrap();
    let text = text.replace("\"luo2021-dynamic.ron\"", &format!("{:?}", abs("luo2021-dynamic.ron")));
    assert!(text.contains(from), "the shipped model lacks `{from}`");
    let path = dir.join("receptors.ron");
    std::fs::write(&path, text.replacen(from, to, 1)).unwrap();
    path
}

fn load_error(dir: &Path, from: &str, to: &str) -> String {
    follicle_model::load(receptors_model(dir, from, to)).expect_err("bad receptors accepted").to_string()
}

fn has(message: &str, needles: &[&str]) {
    for n in needles {
        assert!(message.contains(n), "message lacks `{n}`: {message}");
    }
}

fn args(model: PathBuf, out: &Path) -> ReceptorsArgs {
    ReceptorsArgs { model, t_end: 0.2, dt: 1e-4, set: vec![], sweep: None, t_ramp: None, out: Some(out.to_path_buf()) }
}

fn settings(dt: f64) -> TransientSettings {
    TransientSettings { dt, t_end: 0.2, integrator: Integrator::AverageAcceleration }
}

#[test]
fn a_tiny_psth_bin_is_refused_before_allocating() {
    let t = tmp("bin");
    // 1e-300 s panicked ("capacity overflow"); 1e-6 s gives twice the bins allowed over 0.2 s.
    for bin in ["1e-300", "1e-6"] {
        let path = receptors_model(&t.0, "psth_bin: 0.01", &format!("psth_bin: {bin}"));
        let out = t.0.join("out");
        let e = follicle_model::receptors::run(&args(path, &out)).expect_err("tiny bin accepted").to_string();
        has(&e, &["receptors.ron", "psth_bin", "PSTH bins", &MAX_PSTH_BINS.to_string(), "--t-end"]);
        assert!(!out.join("psth.csv").exists() && !out.join("rates.csv").exists(), "nothing written");
    }
    // At the limit, accepted (checked without running).
    let model = follicle_model::load(model_path("luo2021-receptors.ron")).unwrap();
    let mut rec = receptors(&model).unwrap().clone();
    rec.spikes = None;
    rec.psth_bin = 0.2 / MAX_PSTH_BINS as f64 * (1.0 + 1e-9);
    check_run(&model, &rec, settings(1e-4)).unwrap();
    rec.psth_bin = 0.2 / (2 * MAX_PSTH_BINS) as f64;
    has(&check_run(&model, &rec, settings(1e-4)).unwrap_err().to_string(), &["psth_bin", "PSTH bins"]);
}

#[test]
fn trials_are_bounded() {
    let t = tmp("trials");
    let e = load_error(&t.0, "trials: 100,", "trials: 1000000000000,");
    has(&e, &["receptors.ron", "spikes.trials", &MAX_TRIALS.to_string(), "use at most"]);
    // The draws of a run (trials × steps × types × conditions) are bounded too.
    let model = follicle_model::load(model_path("luo2021-receptors.ron")).unwrap();
    let mut rec = receptors(&model).unwrap().clone();
    rec.spikes = Some(SpikesSpec { trials: MAX_TRIALS, seed: 1 });
    let steps = 0.2 / 1e-5 + 1.0;
    assert!(MAX_TRIALS as f64 * steps * (rec.types.len() * rec.conditions.len()) as f64 > MAX_SPIKE_DRAWS);
    let e = check_run(&model, &rec, settings(1e-5)).unwrap_err().to_string();
    has(&e, &["spikes.trials", "random draws", "fewer trials"]);
    // The shipped settings pass.
    check_run(&model, receptors(&model).unwrap(), settings(1e-4)).unwrap();
}

#[test]
fn receptor_depths_must_be_finite_and_inside_the_follicle() {
    let t = tmp("depths");
    for (at, needle) in [("\"0/0\"", "finite"), ("\"5\"", "outside"), ("\"-1\"", "outside")] {
        let e = load_error(&t.0, "R(at: \"x_rrc\"", &format!("R(at: {at}"));
        has(&e, &["receptors.ron", "receptors type #1 \"RRC-Merkel\" field at", needle]);
    }
    // A condition that moves a depth out of the chain is refused when it runs.
    let path =
        receptors_model(&t.0, "set: [(\"theta_deg\", 10.0)]", "set: [(\"theta_deg\", 10.0), (\"x_club\", 2e-3)]");
    let model = follicle_model::load(path).unwrap();
    let e = respond(&model, &[], settings(1e-4)).unwrap_err().to_string();
    has(&e, &["\"club-like\" field at", "outside", "whisker chain"]);
}

#[test]
fn t_ramp_is_validated() {
    let t = tmp("tramp");
    let out = t.0.join("out");
    for bad in [f64::NAN, 0.0, -1e-3, 1e300, 0.3, f64::INFINITY] {
        let mut a = args(model_path("luo2021-receptors.ron"), &out);
        a.t_ramp = Some(bad);
        a.sweep = Some("k3=1e5,2e5".into());
        let e = follicle_model::receptors::run(&a).expect_err("bad --t-ramp accepted").to_string();
        has(&e, &["option --t-ramp", "0 < t_ramp ≤ --t-end"]);
        assert!(!out.exists(), "nothing written for --t-ramp {bad}");
    }
}

#[test]
fn duplicate_type_and_condition_names_are_refused() {
    let t = tmp("dups");
    let e = load_error(&t.0, "name: \"lanceolate\"", "name: \"RRC-Merkel\"");
    has(&e, &["receptors type #2 \"RRC-Merkel\"", "type #1 \"RRC-Merkel\"", "distinct name"]);
    // Names that give the same CSV column collide too.
    let e = load_error(&t.0, "name: \"lanceolate\"", "name: \"RRC_Merkel\"");
    has(&e, &["receptors type #2 \"RRC_Merkel\"", "RRC_Merkel", "distinct name"]);
    let e = load_error(&t.0, "Condition(name: \"away\"", "Condition(name: \"toward\"");
    has(&e, &["receptors condition #2 \"toward\"", "condition #1", "distinct name"]);
}

#[test]
fn a_sweep_of_a_parameter_the_conditions_set_is_refused() {
    let t = tmp("sweep");
    let out = t.0.join("out");
    let mut a = args(model_path("luo2021-receptors.ron"), &out);
    a.sweep = Some("theta_deg=1,2".into());
    let e = follicle_model::receptors::run(&a).expect_err("overridden sweep accepted").to_string();
    has(&e, &["option --sweep", "condition \"toward\" sets `theta_deg`", "sweep another parameter"]);
    assert!(!out.exists(), "nothing written");
}

/// The paper's six studies in `dir/studies`, their model made absolute, `fig5.ron`'s k1 axis
/// with `points` values.
fn paper_studies(dir: &Path, k1_points: usize) -> PathBuf {
    let studies = dir.join("studies");
    std::fs::create_dir_all(&studies).unwrap();
    for f in follicle_model::paper::STUDY_FILES {
        let text = std::fs::read_to_string(default_studies_dir().join(f)).unwrap();
        let mut text = text.replace("\"../luo2021.ron\"", &format!("{:?}", abs("luo2021.ron")));
        if f == "fig5.ron" {
            let from = "Param(name: \"k1\", values: Log(from: 1e2, to: 1e6, points: 9))";
            assert!(text.contains(from), "fig5.ron's k1 axis changed");
            text = text
                .replace(from, &format!("Param(name: \"k1\", values: Log(from: 1e2, to: 1e6, points: {k1_points}))"));
        }
        std::fs::write(studies.join(f), text).unwrap();
    }
    studies
}

fn reproduce(studies: &Path, out: &Path) -> String {
    let a = follicle_model::reproduce::ReproduceArgs {
        out: Some(out.to_path_buf()),
        json: false,
        models: None,
        studies: Some(studies.to_path_buf()),
    };
    follicle_model::reproduce::run(&a).expect_err("too many kept points accepted").to_string()
}

#[test]
fn reproduce_applies_the_kept_points_limit() {
    let t = tmp("reproduce-points");
    // 16 (k2, k3) pairs × 62 501 k1 values: just over 10⁶ points.
    let studies = paper_studies(&t.0, 62_501);
    let out = t.0.join("out");
    let e = reproduce(&studies, &out);
    has(
        &e,
        &["fig5.ron", "vary", "1000016 points", &fem_model::cli::study::MAX_KEPT_POINTS.to_string(), "fewer points"],
    );
    assert!(!out.exists(), "nothing written");
}

#[test]
fn kept_profiles_count_against_a_byte_budget() {
    let t = tmp("reproduce-bytes");
    // 16 × 18 750 = 300 000 points, each keeping a 501-sample profile (x and r): ~2.4 GB.
    let studies = paper_studies(&t.0, 18_750);
    let out = t.0.join("out");
    let e = reproduce(&studies, &out);
    has(&e, &["fig5.ron", "vary", "300000 points keep about", "GB budget", "at most"]);
    assert!(!out.exists(), "nothing written");
    // `follicle study` refuses the same file the same way.
    let cli = Cli::try_parse_from([
        "follicle",
        "study",
        studies.join("fig5.ron").to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ])
    .unwrap();
    let e = run::<Follicle>(cli.command).expect_err("over-budget study accepted").to_string();
    has(&e, &["fig5.ron", "figures", "300000 points keep about", "GB budget", "remove `figures`"]);
    assert!(!out.join("results.csv").exists(), "nothing written");
}

/// The shipped geometry search with `from` replaced by `to`, its model made absolute.
fn geometry_study(dir: &Path, from: &str, to: &str) -> PathBuf {
    let text = std::fs::read_to_string(default_studies_dir().join("fig9-geometry.ron")).unwrap();
    let text = text.replace("\"../luo2021-geometry.ron\"", &format!("{:?}", abs("luo2021-geometry.ron")));
    assert!(text.contains(from), "fig9-geometry.ron lacks `{from}`");
    let path = dir.join("geometry.ron");
    std::fs::write(&path, text.replacen(from, to, 1)).unwrap();
    path
}

fn geometry(study: PathBuf, out: &Path) -> String {
    let a = follicle_model::relaxed::GeometryArgs {
        study: Some(study),
        models: Some(model_path("")),
        out: Some(out.to_path_buf()),
        json: false,
    };
    follicle_model::relaxed::run(&a).expect_err("bad geometry search accepted").to_string()
}

#[test]
fn a_geometry_search_needs_its_rules() {
    let t = tmp("geometry-rules");
    let out = t.0.join("out");
    let text = std::fs::read_to_string(default_studies_dir().join("fig9-geometry.ron")).unwrap();
    let start = text.find("    feasible: [").expect("a feasible block");
    let end = start + text[start..].find("    ],\n").unwrap() + "    ],\n".len();
    let e = geometry(geometry_study(&t.0, &text[start..end], ""), &out);
    has(
        &e,
        &["geometry.ron", "feasible", "MaxAbsR(at: Param(\"x_rs\"), below: 12e-6)", "OneSign", "fig9-geometry.ron"],
    );
    // The 4.8 µm bound is not Fig 9A's.
    let e = geometry(geometry_study(&t.0, "below: 12e-6", "below: 4.8e-6"), &out);
    has(&e, &["feasible", "MaxAbsR", "12e-6"]);
    assert!(!e.contains("OneSign rule"), "{e}");
    assert!(!out.exists(), "nothing written");
}

#[test]
fn geometry_applies_the_kept_points_limit() {
    let t = tmp("geometry-points");
    let out = t.0.join("out");
    let from = "Param(name: \"k2\", values: Log(from: 1e3, to: 1e6, points: 21))";
    let e = geometry(geometry_study(&t.0, from, &from.replace("21", "1000")), &out);
    has(&e, &["geometry.ron", "vary", "points are more than the 1000000", "fewer values"]);
    assert!(!out.exists(), "nothing written");
}

/// The baseline model with `from` replaced by `to`, loaded.
fn follicle_error(dir: &Path, from: &str, to: &str) -> String {
    let text = std::fs::read_to_string(model_path("luo2021.ron")).unwrap();
    assert!(text.contains(from), "luo2021.ron lacks `{from}`");
    let path = dir.join("model.ron");
    std::fs::write(&path, text.replacen(from, to, 1)).unwrap();
    follicle_model::load(&path).expect_err("bad follicle section accepted").to_string()
}

#[test]
fn nonsense_follicle_sections_are_refused() {
    let t = tmp("sections");
    let e = follicle_error(&t.0, "wall: [\"F1\", \"F2\", \"F3\", \"F4\"]", "wall: [\"W1\", \"W2\", \"W3\", \"W4\"]");
    has(&e, &["model.ron", "follicle field wall", "node \"W1\" is in both", "r = u − f"]);
    let e = follicle_error(&t.0, "(\"HB\", \"x_hb\")", "(\"HB\", 99)");
    has(&e, &["follicle landmark \"HB\"", "depth 99 m lies outside the follicle", "inside"]);
    let e = follicle_error(&t.0, "(\"CS\", \"x_cs\")", "(\"HB\", \"x_cs\")");
    has(&e, &["follicle landmark \"HB\"", "both called \"HB\"", "distinct name"]);
}
