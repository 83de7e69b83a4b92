//! Dynamics of the shipped models (issue #4): the dynamic follicle `models/luo2021-dynamic.ron`
//! (Luo et al. 2021 baseline plus whisker mass and tissue dashpots, θ8 ramped to −10° over 10 ms
//! and held) and the uniform cantilever `models/examples/cantilever.ron`.
//!
//! References: the static solution of the same file (a second method, `follicle solve`), and the
//! Euler–Bernoulli cantilever frequencies (βₙL)² √(EI/ρAL⁴)/2π, βₙL = 1.8751, 4.6941, 7.8548.

use fem_core::{Integrator, MassLumping};
use fem_model::dynamics::{TransientSettings, modal, transient};
use follicle_model::probe::FollicleProbe;
use follicle_model::{BcMethod, Model};

fn model(rel: &str) -> Model {
    follicle_model::load(format!("{}/../models/{rel}", env!("CARGO_MANIFEST_DIR"))).unwrap()
}

fn param(m: &Model, values: &[f64], name: &str) -> f64 {
    values[m.parameters().index(name).unwrap()]
}

#[test]
fn dynamic_follicle_settles_to_the_static_solution_after_ramp_and_hold() {
    let m = model("luo2021-dynamic.ron");
    let values = m.evaluate(&[]).unwrap();
    // 10 ms ramp, then 40 ms of hold = 40 tissue relaxation times (τ = c/k = 1 ms): the transient
    // decays as e^{−40}; Δt = 10 µs resolves the ramp with 1000 steps.
    let settings = TransientSettings { dt: 1e-5, t_end: 0.05, integrator: Integrator::AverageAcceleration };
    let run = transient(&m, &values, settings).unwrap();
    assert_eq!(run.t.len(), 5001);
    let probe = FollicleProbe::try_new(&m, &run.instance).unwrap();
    let u_end = run.u.last().unwrap();
    for bc in [BcMethod::Elimination, BcMethod::Penalty] {
        let st = m.solve(&[], bc).unwrap();
        let u_st = &st.solution.displacements;
        let scale = u_st.iter().fold(0.0_f64, |a, v| a.max(v.abs()));
        let diff = u_end.iter().zip(u_st).fold(0.0_f64, |a, (x, y)| a.max((x - y).abs())) / scale;
        let r_end = probe.r(u_end, probe.x_rs).unwrap();
        let r_st = probe.r(u_st, probe.x_rs).unwrap();
        let r_err = (r_end / r_st - 1.0).abs();
        eprintln!("{bc:?}: max |u − u_static| / max |u_static| = {diff:.3e}; r_RS error {r_err:.3e}");
        // The issue asks for 0.1 %. (Penalty differs from elimination by ~1/β relative, far less.)
        assert!(diff < 1e-3, "{bc:?}: {diff:.3e}");
        assert!(r_err < 1e-3, "{bc:?}: r_RS {r_end} vs {r_st}");
    }
    // The stimulus is applied: θ8 is half-way at 5 ms and at −10° from 10 ms on.
    let theta = m.dof_map().index(m.constraints()[2].dof).unwrap();
    let at = |t: f64| &run.u[(t / 1e-5).round() as usize];
    let target = -10f64.to_radians();
    assert!((at(0.005)[theta] / target - 0.5).abs() < 1e-12);
    assert!((at(0.02)[theta] / target - 1.0).abs() < 1e-12);
    assert_eq!(run.u[0][theta], 0.0);
}

#[test]
fn static_solve_of_the_dynamic_model_equals_the_baseline() {
    // Dashpots and masses carry no stiffness and the held value of the ramp is θ8 = −10°, so
    // `follicle solve` gives the baseline's displacements (same DOF order) to rounding.
    let dynamic = model("luo2021-dynamic.ron").solve(&[], BcMethod::Penalty).unwrap();
    let baseline = model("luo2021.ron").solve(&[], BcMethod::Penalty).unwrap();
    let a = &dynamic.solution.displacements;
    let b = &baseline.solution.displacements;
    let scale = b.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
    for (x, y) in a.iter().zip(b) {
        assert!((x - y).abs() <= 1e-12 * scale, "{x} vs {y}");
    }
}

#[test]
fn cantilever_model_frequencies_match_the_closed_form() {
    let m = model("examples/cantilever.ron");
    let values = m.evaluate(&[]).unwrap();
    let (e, r, rho, l) = (
        param(&m, &values, "E"),
        param(&m, &values, "radius"),
        param(&m, &values, "density"),
        param(&m, &values, "length"),
    );
    let (i, a) = (std::f64::consts::PI * r.powi(4) / 4.0, std::f64::consts::PI * r * r);
    let base = (e * i / (rho * a * l.powi(4))).sqrt() / (2.0 * std::f64::consts::PI);
    let (_, modes) = modal(&m, &values, 3).unwrap();
    assert_eq!(m.mass_lumping(), MassLumping::Consistent);
    for (j, bl) in [1.875_104_068_711_96_f64, 4.694_091_132_974_17, 7.854_757_438_237_61].iter().enumerate() {
        let exact = bl * bl * base;
        let err = (modes.frequencies_hz[j] / exact - 1.0).abs();
        eprintln!("cantilever.ron mode {}: {:.5} Hz vs {exact:.5} Hz, error {err:.2e}", j + 1, modes.frequencies_hz[j]);
        // The 0.5 %; 10 consistent-mass elements reach ~1e-4 for mode 3.
        assert!(err < 5e-3, "mode {}: {err:.3e}", j + 1);
    }
    // Frequencies scale as √E: a parameter override reaches the modal analysis.
    let stiffer = m.evaluate(&m.overrides(&[("E".into(), 4.0 * e)]).unwrap()).unwrap();
    let (_, modes4) = modal(&m, &stiffer, 1).unwrap();
    assert!((modes4.frequencies_hz[0] / modes.frequencies_hz[0] - 2.0).abs() < 1e-10);
}

#[test]
fn lumped_mass_option_of_the_model_file() {
    // `dynamics: Dynamics(mass_lumping: Lumped)`: the rotations become massless and are condensed.
    // Lumped mass converges as h²: 40 elements give 2.9e-4 on mode 1 (fem-elements tests), so 10
    // give 16× that, 4.6e-3 (measured); 1 % bounds it while catching a wrong lumping (e.g. all
    // mass at one node gives tens of %).
    let path = format!("{}/../models/examples/cantilever.ron", env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(&path).unwrap().replace("mass_lumping: Consistent", "mass_lumping: Lumped");
    let lumped = Model::from_ron_with::<follicle_model::Follicle>(&text, "lumped.ron").unwrap();
    assert_eq!(lumped.mass_lumping(), MassLumping::Lumped);
    let values = lumped.evaluate(&[]).unwrap();
    let (_, lm) = modal(&lumped, &values, 2).unwrap();
    let (_, cm) = modal(&model("examples/cantilever.ron"), &values, 2).unwrap();
    assert_eq!(lm.massless.len(), 10);
    let err = (lm.frequencies_hz[0] / cm.frequencies_hz[0] - 1.0).abs();
    eprintln!("lumped vs consistent mode 1: {err:.3e}");
    assert!(err < 1e-2, "{err:.3e}");
}

#[test]
fn modal_analysis_of_the_follicle_condenses_the_massless_wall() {
    let m = model("luo2021-dynamic.ron");
    let values = m.evaluate(&[]).unwrap();
    let (_, modes) = modal(&m, &values, 4).unwrap();
    // The wall (F1..F4, Uy and Rz) has no mass; the ground DOFs and θ8 are eliminated.
    assert_eq!(modes.massless.len(), 8);
    assert!(modes.frequencies_hz.windows(2).all(|w| w[1] >= w[0]));
    assert!(modes.frequencies_hz[0] > 0.0);
    // Without density the baseline has no mass: a clear error, not a NaN.
    let base = model("luo2021.ron");
    let err = modal(&base, &base.evaluate(&[]).unwrap(), 2).unwrap_err().to_string();
    assert!(err.contains("no free DOF carries mass") && err.contains("density"), "{err}");
}

fn with(text: &str, from: &str, to: &str) -> String {
    assert!(text.contains(from), "{from}");
    text.replacen(from, to, 1)
}

#[test]
fn bad_dynamic_input_gets_a_clear_error() {
    let path = format!("{}/../models/luo2021-dynamic.ron", env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(&path).unwrap();
    let m = follicle_model::load(&path).unwrap();
    let values = m.evaluate(&[]).unwrap();
    // Non-positive dt, t_end < dt, HHT α out of range.
    for (dt, t_end, integrator, needle) in [
        (0.0, 0.01, Integrator::AverageAcceleration, "--dt"),
        (-1e-5, 0.01, Integrator::AverageAcceleration, "--dt"),
        (1e-3, 1e-4, Integrator::AverageAcceleration, "--t-end"),
        (1e-5, 0.01, Integrator::Hht { alpha: 0.5 }, "--hht"),
    ] {
        let e = transient(&m, &values, TransientSettings { dt, t_end, integrator }).unwrap_err().to_string();
        assert!(e.contains(needle), "{e}");
    }
    // Negative density, damping, mass; a bad ramp.
    let cases = [
        (with(&text, "value: 1200.0, unit: \"kg/m^3\"", "value: -1200.0, unit: \"kg/m^3\""), "density"),
        (with(&text, "value: 1e-3, unit: \"s\"", "value: -1e-3, unit: \"s\""), "damping"),
        (with(&text, "value: 0.01, unit: \"s\"", "value: 0.0, unit: \"s\""), "ramp"),
        (
            with(
                &text,
                "        Dashpot(name: \"c1\"",
                "        PointMass(name: \"m1\", node: \"W1\", mass: -1.0),\n        Dashpot(name: \"c1\"",
            ),
            "mass",
        ),
    ];
    for (bad, needle) in cases {
        let e = Model::from_ron_with::<follicle_model::Follicle>(&bad, "bad.ron").unwrap_err().to_string();
        eprintln!("{e}");
        // Names the file, the item and the rule to follow (">= 0" or "> 0").
        assert!(e.starts_with("bad.ron: ") && e.contains(needle) && (e.contains(">= 0") || e.contains("> 0")), "{e}");
    }
    // An unknown field in the new syntax is caught with its position.
    let e =
        Model::from_ron_with::<follicle_model::Follicle>(&with(&text, "RampHold(ramp:", "RampHold(rmp:"), "bad.ron")
            .unwrap_err()
            .to_string();
    assert!(e.starts_with("bad.ron:") && e.contains("rmp"), "{e}");
}
