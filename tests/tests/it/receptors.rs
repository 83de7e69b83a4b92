//! Receptor models on the dynamic follicle (issue #17, models/luo2021-receptors.ron): the
//! qualitative facts that follow from the models' structure, not from their tuned values.
//!
//! - slowly adapting (A < 1) types fire through the hold, fully adapting ones (A = 1) only while
//!   the signal changes: after the ramp their drive decays as e^(−t/τ);
//! - compression-only (Positive) types respond to one direction of deflection only;
//! - the mechanics is linear, so the drive scales exactly with the deflection: inverting the
//!   static nonlinearity recovers a drive ratio of 2 for 10° vs 5°;
//! - with every dashpot at zero, the rates are those of the quasi-static profiles
//!   s(t) = s_static · h(t) (h the half-cosine ramp), the whisker's inertia being negligible
//!   (lowest mode 82 kHz against a 10 ms ramp: (f_ramp/f_1)² ≈ 4e-7).

use fem_core::Integrator;
use fem_model::BcMethod;
use fem_model::dynamics::TransientSettings;
use follicle_model::receptors::{ConditionResponse, Rectify, SignalProbe, rates, receptors, respond, respond_with};
use integration_tests::model_path;

const T_END: f64 = 0.06;
const DT: f64 = 1e-4;
const T_RAMP: f64 = 0.01;

fn settings() -> TransientSettings {
    TransientSettings { dt: DT, t_end: T_END, integrator: Integrator::AverageAcceleration }
}

fn model() -> follicle_model::Model {
    follicle_model::load(model_path("luo2021-receptors.ron")).unwrap()
}

fn by_name<'a>(r: &'a [ConditionResponse], name: &str) -> &'a ConditionResponse {
    r.iter().find(|c| c.name == name).unwrap()
}

#[test]
fn adaptation_direction_and_amplitude() {
    let model = model();
    let rec = receptors(&model).unwrap().clone();
    let resp = respond(&model, &[], settings()).unwrap();
    let late = |rate: &[f64]| rate[rate.len() - 1];
    let peak = |rate: &[f64]| rate.iter().copied().fold(0.0, f64::max);
    for (k, ty) in rec.types.iter().enumerate() {
        let t = ty.transduction;
        let (toward, away) = (&by_name(&resp, "toward").rates[k], &by_name(&resp, "away").rates[k]);
        if t.rectify == Rectify::Positive {
            // Compression only: silent in one direction at every step, active in the other.
            let silent = toward.iter().all(|r| *r == 0.0) || away.iter().all(|r| *r == 0.0);
            assert!(silent, "{}: a compression-only type answers one direction only", ty.name);
            assert!(peak(toward).max(peak(away)) > 0.0, "{} responds to one direction", ty.name);
        }
        for rate in [toward, away] {
            if peak(rate) == 0.0 {
                continue;
            }
            if t.adaptation < 1.0 {
                // Slowly adapting: at the end of the hold the drive is at least (1 − A) of the
                // held signal, so the rate stays a fixed fraction of the peak (half of (1 − A)
                // leaves room for tanh's compression and the tissue's relaxation).
                assert!(late(rate) > 0.5 * (1.0 - t.adaptation) * peak(rate), "{}: SA fires through the hold", ty.name);
            } else {
                // Fully adapting: 50 ms after the ramp the drive is below e^(−50 ms/τ) of its peak
                // (τ ≤ 5 ms: < 5e-5), so the rate is below 1e-3 of its peak.
                assert!(late(rate) < 1e-3 * peak(rate), "{}: RA fires during the ramp only", ty.name);
            }
        }
    }
    // Amplitude: conditions at half the deflection.
    let mut half = rec.clone();
    for (_, set) in &mut half.conditions {
        for (_, v) in set.iter_mut() {
            *v *= 0.5;
        }
    }
    let small = respond_with(&model, &half, &[], settings()).unwrap();
    for (k, ty) in rec.types.iter().enumerate() {
        let t = ty.transduction;
        let drive = |r: f64| (((r - t.spontaneous) / t.max_rate).atanh() * t.max_rate / t.gain).abs();
        for (big, little) in resp.iter().zip(&small) {
            for (a, b) in big.rates[k].iter().zip(&little.rates[k]) {
                assert!(*a >= *b, "{}: responses grow with amplitude", ty.name);
                if *b > 1e-3 * t.max_rate && *a < 0.95 * t.max_rate {
                    // Linear mechanics and a linear filter: the drive doubles exactly; 1e-6
                    // allows for rounding through atanh near its steep end.
                    let ratio = drive(*a) / drive(*b);
                    assert!((ratio - 2.0).abs() < 1e-6, "{}: drive ratio {ratio}", ty.name);
                }
            }
        }
    }
}

/// The quasi-static rates of `model` under the "away" condition: static signals times h(t).
fn quasi_static(model: &follicle_model::Model, overrides: &[(usize, f64)]) -> Vec<Vec<f64>> {
    let rec = receptors(model).unwrap();
    let (_, set) = rec.conditions.iter().find(|c| c.0 == "away").unwrap();
    let mut o = overrides.to_vec();
    o.extend(set.iter().copied());
    let statics = model.solve(&o, BcMethod::Elimination).unwrap();
    let probe = SignalProbe::try_new(model, &statics.instance, &rec.types).unwrap();
    let mut s = Vec::new();
    probe.values_into(&statics.solution.displacements, &mut s);
    let steps = (T_END / DT).round() as usize;
    let h = |t: f64| if t < T_RAMP { 0.5 * (1.0 - (std::f64::consts::PI * t / T_RAMP).cos()) } else { 1.0 };
    rec.types
        .iter()
        .zip(&s)
        .map(|(ty, s)| {
            let signal: Vec<f64> = (0..=steps).map(|k| s * h(k as f64 * DT)).collect();
            rates(&ty.transduction, DT, &signal)
        })
        .collect()
}

#[test]
fn without_damping_the_rates_are_quasi_static() {
    let model = model();
    let worst = |overrides: &[(usize, f64)]| {
        let qs = quasi_static(&model, overrides);
        let resp = respond(&model, overrides, settings()).unwrap();
        let away = by_name(&resp, "away");
        let mut worst = 0.0_f64;
        for (dynamic, qs) in away.rates.iter().zip(&qs) {
            let scale = qs.iter().copied().fold(0.0, f64::max).max(1e-12);
            for (a, b) in dynamic.iter().zip(qs) {
                worst = worst.max((a - b).abs() / scale);
            }
        }
        worst
    };
    let undamped = model.overrides(&[("tau_tissue".into(), 0.0)]).unwrap();
    let w0 = worst(&undamped);
    // Inertia alone: (f_ramp / f_1)² ≈ 4e-7 of the signal; 1e-4 allows for the filters' gain on
    // the residual 82 kHz oscillation, which Newmark neither resolves nor damps at this step.
    assert!(w0 < 1e-4, "undamped: worst relative difference {w0}");
    // The shipped tissue relaxation (τ = 1 ms against a 10 ms ramp) must show: it lags r by
    // about τ / t_ramp = 10 % during the ramp, so the same comparison fails by > 1 %.
    let w1 = worst(&[]);
    assert!(w1 > 1e-2, "damped: the comparison can fail ({w1})");
}
