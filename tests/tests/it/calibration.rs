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
