//! Calibration (issue #15, item 6): `fem calibrate` / `follicle calibrate` fit parameters to
//! target values of outputs. Checked against a closed form (a cantilever's E from its tip
//! deflection, with the linearised uncertainty σ_E/E = σ_δ/δ), by recovering known parameters
//! from targets computed at them, and on the paper's numbers (Figs 7E, 7F, 8A).

use std::path::{Path, PathBuf};

use fem_model::NoPlugin;
use fem_model::calibrate::Calibration;
use follicle_model::Follicle;
use integration_tests::model_path;

/// A calibration file's text in a temporary folder next to nothing else: the model path is
/// absolute.
fn calibration(name: &str, model: &Path, body: &str) -> (PathBuf, String) {
    let dir = std::env::temp_dir().join(format!("calibration-{name}-{}", std::process::id()));
    let text = format!("Calibration(schema_version: 1, name: \"{name}\", model: {model:?}, {body})");
    (dir.join(format!("{name}.ron")), text)
}

#[test]
fn a_cantilevers_modulus_and_its_uncertainty_match_the_closed_form() {
    // δ = P L³ / (3 E I), I = π r⁴ / 4; P = 1 N, L = 1 m, r = 5 mm (the example's values).
    let (p, l, r): (f64, f64, f64) = (1.0, 1.0, 5e-3);
    let inertia = std::f64::consts::PI * r.powi(4) / 4.0;
    let e_true = 150e9;
    let delta = p * l.powi(3) / (3.0 * e_true * inertia);
    let sigma = 0.01 * delta;
    let (path, text) = calibration(
        "cantilever",
        &model_path("examples/cantilever.ron"),
        &format!(
            "fit: [Fit(param: \"E\", start: 20e9, from: 1e9, to: 1e12)],
             outputs: [Dof(name: \"tip\", node: \"N10\", dof: Uy)],
             targets: [Target(output: \"tip\", value: {delta:e}, sigma: {sigma:e})]"
        ),
    );
    let cal = Calibration::<NoPlugin>::from_ron(&text, &path).unwrap();
    let fit = cal.run().unwrap();
    // Hermite beam elements are exact for a tip load: E is recovered to the optimiser's
    // tolerance (a step of 1e-12 of the log range).
    assert!((fit.values[0] / e_true - 1.0).abs() < 1e-8, "E = {:e}", fit.values[0]);
    // δ ∝ 1/E: σ_E/E = σ_δ/δ = 1 %, up to the central difference's O(h²) error (h = 1e-4 of
    // the scaled range, 3 decades): 1e-5 relative is ample.
    let rel = fit.std_errors[0].unwrap() / fit.values[0];
    assert!((rel / 0.01 - 1.0).abs() < 1e-5, "σ_E/E = {rel}");
    assert!(fit.cost < 1e-12 && fit.start_cost > 1e3, "{} {}", fit.cost, fit.start_cost);
}

#[test]
fn known_follicle_stiffnesses_are_recovered_from_far_away() {
    // Targets computed at (k2, k3) = (2e4, 3e5) N/m; the fit starts two decades away.
    let truth = [2e4, 3e5];
    let targets = |values: &[f64]| {
        let conditions =
            ["[(\"k3\", 1e6)]", "[]", "[(\"k5\", 5e4), (\"k6\", 5e4)]", "[(\"k5\", 500.0), (\"k6\", 9500.0)]"];
        conditions
            .iter()
            .zip(values)
            .map(|(at, v)| format!("Target(output: \"r_rs\", at: {at}, value: {v:e}, sigma: 5e-9)"))
            .collect::<Vec<_>>()
            .join(", ")
    };
    let body = |values: &[f64]| {
        format!(
            "fit: [Fit(param: \"k2\", start: 2e2, from: 1e2, to: 1e7), Fit(param: \"k3\", start: 3e3, from: 1e2, to: 1e7)],
             outputs: [R(name: \"r_rs\", at: Param(\"x_rs\"))], targets: [{}]",
            targets(values)
        )
    };
    let (path, text) = calibration("known", &model_path("luo2021.ron"), &body(&[1e-6; 4]));
    let probe = Calibration::<Follicle>::from_ron(&text, &path).unwrap();
    let values = probe.model_values(&truth).unwrap();
    // The condition k3 = 1e6 N/m overrides the fitted k3 at the first target only.
    assert!(values[0] < values[1], "r(RS) falls as k3 grows: {values:?}");
    let (path, text) = calibration("known", &model_path("luo2021.ron"), &body(&values));
    let fit = Calibration::<Follicle>::from_ron(&text, &path).unwrap().run().unwrap();
    for (got, want) in fit.values.iter().zip(truth) {
        // Exact targets: the minimum is at the truth; 1e-6 relative is the optimiser's
        // resolution in these coordinates (steps of 1e-12 of 5 decades of log10 range), widened.
        assert!((got / want - 1.0).abs() < 1e-6, "{:?} vs {truth:?}", fit.values);
    }
    assert!(fit.residuals.iter().all(|r| r.abs() < 1e-3), "{:?}", fit.residuals);
}

#[test]
fn the_papers_numbers_give_its_base_k3_and_a_fit_no_worse_than_the_shipped_one() {
    let cal = Calibration::<Follicle>::from_file(model_path("calibrations/luo2021-k2-k3.ron")).unwrap();
    let fit = cal.run().unwrap();
    // The paper states the base k3 = 1e5 N/m (Fig 8) but our fit uses only r(RS) values: it
    // must find it again. 1 %: the targets are printed to three digits, which moves r(RS) by
    // up to 0.2 %, and r(RS) ∝ roughly k3^-0.9 there.
    assert!((fit.values[1] / 1e5 - 1.0).abs() < 0.01, "k3 = {:e}", fit.values[1]);
    // The optimiser's fit is at least as good as the model file's hand fit of k2 (7.2e3 N/m).
    assert!(fit.cost <= fit.model_cost, "{} > {}", fit.cost, fit.model_cost);
    assert!(fit.std_errors.iter().all(Option::is_some) && fit.correlation.is_some());
}

#[test]
fn bad_calibration_files_are_refused_with_their_location() {
    let model = model_path("examples/cantilever.ron");
    let cases = [
        (
            "fit: [Fit(param: \"E\", start: 1e15, from: 1e9, to: 1e12)], outputs: [Dof(name: \"tip\", node: \"N10\", dof: Uy)], targets: [Target(output: \"tip\", value: 1e-3)]",
            "fit[0]",
        ),
        (
            "fit: [Fit(param: \"E\", start: 2e11, from: 1e9, to: 1e12)], outputs: [Dof(name: \"tip\", node: \"N10\", dof: Uy)], targets: [Target(output: \"tap\", value: 1e-3)]",
            "no output of that name",
        ),
        (
            "fit: [Fit(param: \"E\", start: 2e11, from: 1e9, to: 1e12)], outputs: [Dof(name: \"tip\", node: \"N10\", dof: Uy)], targets: [Target(output: \"tip\", value: 1e-3, sigma: -1.0)]",
            "sigma > 0",
        ),
        (
            "fit: [Fit(param: \"G\", start: 2e11, from: 1e9, to: 1e12)], outputs: [Dof(name: \"tip\", node: \"N10\", dof: Uy)], targets: [Target(output: \"tip\", value: 1e-3)]",
            "G",
        ),
        (
            "fit: [], outputs: [Dof(name: \"tip\", node: \"N10\", dof: Uy)], targets: [Target(output: \"tip\", value: 1e-3)]",
            "at least one",
        ),
        (
            "fit: [Fit(param: \"E\", start: 2e11, from: 1e9, to: 1e12), Fit(param: \"E\", start: 2e11, from: 1e9, to: 1e12)], outputs: [Dof(name: \"tip\", node: \"N10\", dof: Uy)], targets: [Target(output: \"tip\", value: 1e-3)]",
            "fit[1]",
        ),
        (
            "fit: [Fit(param: \"E\", start: 2e11, from: 1e9, to: 1e12)], outputs: [Dof(name: \"tip\", node: \"N10\", dof: Uy)], targets: [Target(output: \"tip\", at: [(\"lenght\", 2.0)], value: 1e-3)]",
            "lenght",
        ),
    ];
    for (body, needle) in cases {
        let (path, text) = calibration("bad", &model, body);
        let err = Calibration::<NoPlugin>::from_ron(&text, &path).unwrap_err().to_string();
        assert!(err.contains(needle), "{body}: {err}");
    }
}

/// The cantilever's fit of E with `fit` and `targets` (RON) and the tip output.
fn cantilever_body(fit: &str, targets: &str) -> String {
    format!("fit: [{fit}], outputs: [Dof(name: \"tip\", node: \"N10\", dof: Uy)], targets: [{targets}]")
}

/// The error of a calibration file that must be refused on loading or when it runs.
fn refusal<P: fem_model::Plugin>(name: &str, model: &Path, body: &str) -> String {
    let (path, text) = calibration(name, model, body);
    match Calibration::<P>::from_ron(&text, &path) {
        Err(e) => e.to_string(),
        Ok(cal) => cal.run().map(|f| format!("no error: {f:?}")).unwrap_or_else(|e| e.to_string()),
    }
}

#[test]
fn a_start_the_model_cannot_solve_is_an_error_naming_the_point_not_a_panic() {
    // E = 0 is no material: the start itself cannot be solved (argmin used to panic here).
    let model = model_path("examples/cantilever.ron");
    let fit = "Fit(param: \"E\", start: 0.0, from: 0.0, to: 1e12, scale: Linear)";
    let err = refusal::<NoPlugin>(
        "e0",
        &model,
        &cantilever_body(fit, "Target(output: \"tip\", value: 6.79e-3, sigma: 1e-5)"),
    );
    for needle in ["calibration point E = 0e0", "Young's modulus", "another start"] {
        assert!(err.contains(needle), "{needle}: {err}");
    }
    // The optimiser's first step (a tenth of the range, inward from the upper bound, where
    // the start is) reaches E = -1e10 Pa: refused before the optimiser starts.
    let fit = "Fit(param: \"E\", start: 1e11, from: -1e12, to: 1e11, scale: Linear)";
    let err = refusal::<NoPlugin>(
        "step",
        &model,
        &cantilever_body(fit, "Target(output: \"tip\", value: 6.79e-3, sigma: 1e-5)"),
    );
    for needle in ["calibration point E = -", "Young's modulus", "first step", "narrower bounds"] {
        assert!(err.contains(needle), "{needle}: {err}");
    }
}

#[test]
fn a_follicle_start_with_its_nodes_out_of_order_is_an_error_with_the_models_message() {
    // x_cs = 0.7 mm puts the CS below the next node of the model file: the model refuses it.
    let err = refusal::<Follicle>(
        "xcs",
        &model_path("luo2021.ron"),
        "fit: [Fit(param: \"k2\", start: 1e5, from: 1e2, to: 1e7), Fit(param: \"x_cs\", start: 0.7e-3, from: 0.05e-3, to: 0.9e-3, scale: Linear)],
         outputs: [R(name: \"r_rs\", at: Param(\"x_rs\"))],
         targets: [Target(output: \"r_rs\", value: 2.86e-6, sigma: 5e-9)]",
    );
    for needle in ["calibration point k2 = ", "x_cs = ", "reverse order", "another start"] {
        assert!(err.contains(needle), "{needle}: {err}");
    }
}

#[test]
fn points_the_model_cannot_solve_inside_the_bounds_do_not_end_the_fit() {
    // E ≤ 0 is inside these bounds, 0.11 of the range below the start; the optimiser's first
    // moves probe it (it used to stop with that point's error) and must move away, to the
    // closed form's E = P L³ / (3 I δ) for the target δ.
    let (p, l, r, delta): (f64, f64, f64, f64) = (1.0, 1.0, 5e-3, 6.79e-3);
    let e_true = p * l.powi(3) / (3.0 * delta * std::f64::consts::PI * r.powi(4) / 4.0);
    let (path, text) = calibration(
        "linneg",
        &model_path("examples/cantilever.ron"),
        &cantilever_body(
            "Fit(param: \"E\", start: 1e11, from: -1e10, to: 1e12, scale: Linear)",
            &format!("Target(output: \"tip\", value: {delta:e}, sigma: {:e})", 0.01 * delta),
        ),
    );
    let fit = Calibration::<NoPlugin>::from_ron(&text, &path).unwrap().run().unwrap();
    assert!(fit.stopped.contains("treated as infinitely costly"), "no unsolvable point met: {}", fit.stopped);
    // 1e-6: the Linear range is 1e12 Pa wide, and the optimiser resolves 1e-12 of it.
    assert!((fit.values[0] / e_true - 1.0).abs() < 1e-6, "E = {:e}; {}", fit.values[0], fit.stopped);
    assert!(fit.std_errors[0].is_some_and(f64::is_finite) && fit.cost.is_finite());
}

#[test]
fn bad_values_in_a_calibration_file_name_its_own_items() {
    let model = model_path("examples/cantilever.ron");
    let fit = "Fit(param: \"E\", start: 1e11, from: 1e10, to: 1e12)";
    let target = |extra: &str| format!("Target(output: \"tip\", value: 6.79e-3, sigma: 1e-5{extra})");
    let cases: Vec<(String, Vec<&str>)> = vec![
        // B13: the file has no `vary` or `List`.
        (
            cantilever_body("Fit(param: \"E\", start: NaN, from: 1e10, to: 1e12)", &target("")),
            vec!["fit[0] (parameter \"E\")", "start is NaN", "finite number"],
        ),
        (
            cantilever_body("Fit(param: \"nope\", start: 1.0, from: 0.5, to: 2.0)", &target("")),
            vec!["fit[0] (parameter \"nope\")", "unknown parameter", "length"],
        ),
        (
            cantilever_body(fit, &format!("{}, {}", target(""), target(", at: [(\"nope\", 1.0)]"))),
            vec!["targets[1].at (parameter \"nope\")", "unknown parameter", "length"],
        ),
        (
            cantilever_body(fit, &target(", at: [(\"length\", NaN)]")),
            vec!["targets[0].at (parameter \"length\")", "NaN is not a finite number"],
        ),
        // B12: a name listed twice.
        (
            cantilever_body(fit, &target(", at: [(\"length\", 1.0), (\"length\", 2.0)]")),
            vec!["targets[0].at (parameter \"length\")", "set twice", "list it once"],
        ),
        (
            format!("fixed: [(\"length\", 1.0), (\"length\", 2.0)], {}", cantilever_body(fit, &target(""))),
            vec!["fixed[1] (parameter \"length\")", "set twice"],
        ),
        (
            format!("fixed: [(\"E\", 2e11)], {}", cantilever_body(fit, &target(""))),
            vec!["fit[0] (parameter \"E\")", "also in `fixed`"],
        ),
        // B2: a Linear range whose width is no number.
        (
            cantilever_body(
                "Fit(param: \"tip_force\", start: 0.5, from: -1.7e308, to: 1.7e308, scale: Linear)",
                &target(""),
            ),
            vec!["fit[0] (parameter \"tip_force\")", "too wide", "narrow it"],
        ),
        // B19: a budget that allows no optimisation (p = 1: a simplex of 2, at least 2 iterations).
        (
            format!("max_evaluations: 0, {}", cantilever_body(fit, &target(""))),
            vec!["max_evaluations", "at least 2 (p + 1) = 4"],
        ),
        // B14: residual scales whose 1/scale² overflows.
        (
            cantilever_body(fit, "Target(output: \"tip\", value: 6.79e-3, sigma: 1e-300)"),
            vec!["targets[0]", "sigma 1e-300", "uncertainty"],
        ),
        (
            cantilever_body(fit, "Target(output: \"tip\", value: 6.79e-3, sigma: 5e-324)"),
            vec!["targets[0]", "sigma 5e-324"],
        ),
        (
            cantilever_body(fit, "Target(output: \"tip\", value: 6.79e-3, weight: 1e308)"),
            vec!["targets[0]", "|value| / weight", "give a weight"],
        ),
        // A residual scale within range whose residual still overflows at the start: a 1e60 m
        // target over a 1e-100 m uncertainty.
        (
            cantilever_body(fit, "Target(output: \"tip\", value: 1e60, sigma: 1e-100)"),
            vec!["calibration point E = 1e11", "targets[0]", "overflows", "larger sigmas"],
        ),
    ];
    for (body, needles) in cases {
        let err = refusal::<NoPlugin>("bad-values", &model, &body);
        for needle in needles {
            assert!(err.contains(needle), "{body}\n{needle}: {err}");
        }
        assert!(!err.contains("vary") && !err.contains("List") && !err.contains("grid"), "{body}: {err}");
    }
}

#[test]
fn the_smallest_evaluation_budget_is_accepted_and_bounds_the_iterations() {
    // p = 1: 2 (p + 1) = 4 evaluations, i.e. p + 1 = 2 Nelder–Mead iterations at most.
    let (path, text) = calibration(
        "budget",
        &model_path("examples/cantilever.ron"),
        &format!(
            "max_evaluations: 4, {}",
            cantilever_body(
                "Fit(param: \"E\", start: 1e11, from: 1e10, to: 1e12)",
                "Target(output: \"tip\", value: 6.79e-3, sigma: 1e-5)"
            )
        ),
    );
    let fit = Calibration::<NoPlugin>::from_ron(&text, &path).unwrap().run().unwrap();
    assert!(fit.iterations <= 2, "{} iterations", fit.iterations);
}
