//! Luo, Bresee, Rudnicki & Hartmann (2021), PLOS Comput Biol, Fig 5: "Varying k1 has a
//! negligible effect on whisker deformation near the level of the RS."
//!
//! Parameters (models/studies/fig5.ron): k1 from 1e2 to 1e6 N/m (9 log-spaced values) for
//! k2 ∈ {1e3, 1e4, 1e5, 1e6} N/m × k3 ∈ 4 log-spaced values 1e4–1e6 N/m; the rest at the
//! baseline of models/luo2021.ron (k4 = 1e6, k5 + k6 = 1e4 N/m, k6/k5 = 7/3, θ = −10°).
//!
//! Reference values from the paper's Results text: the band width at the RS averages
//! 0.286 µm over the 16 (k2, k3) pairs; the width at the CS reaches 13.0 µm for the smallest k2.
//!
//! Tolerances: the CS width is a large quantity (≈ r itself) and gets the paper's
//! semi-quantitative 10 %. The RS width is a small difference of two nearly equal r(RS) values
//! (≈ 0.3 µm against r ≈ 3 µm), so a relative error of the r levels of about 2–3 % (what
//! Figs 7–8 show with the baseline fit) is amplified about tenfold: we allow 30 %.

use follicle_model::Study;
use follicle_model::paper::fig5_band_widths;
use integration_tests::default_studies_dir;
use integration_tests::rel_diff;

fn widths() -> Vec<(f64, f64, f64, f64)> {
    let study = Study::from_file(default_studies_dir().join("fig5.ron")).unwrap();
    let results = study.run(None, false).unwrap();
    fig5_band_widths(&results).unwrap()
}

#[test]
fn fig5_rs_band_width_is_small_on_average() {
    let w = widths();
    assert_eq!(w.len(), 16, "4 k2 values × 4 k3 values");
    let mean = w.iter().map(|w| w.2).sum::<f64>() / 16.0 * 1e6;
    assert!(rel_diff(mean, 0.286) < 0.30, "mean RS band width {mean} µm, paper 0.286 µm");
}

#[test]
fn fig5_cs_band_width_is_large_for_the_smallest_k2() {
    let w = widths();
    let max_cs = w.iter().filter(|w| w.0 == 1e3).map(|w| w.3).fold(0.0, f64::max) * 1e6;
    assert!(rel_diff(max_cs, 13.0) < 0.10, "largest CS band width {max_cs} µm at k2 = 1e3, paper 13.0 µm");
}

#[test]
fn fig5_k1_matters_far_less_at_the_rs_than_at_the_cs() {
    // The paper's qualitative claim: "the effect of k1 is negligible in this region" (RS), while
    // the bands are wide at the CS "especially in the top two panels" (k2 = 1e3, 1e4 N/m). We
    // compare the mean RS width with the largest CS width of the top two panels and require a
    // factor of 10 at least. (Not every single pair: with the softest k3 = 1e4 N/m and a stiff
    // k2 the RS band of this model reaches about 2 µm, see the report.)
    let w = widths();
    let mean_rs = w.iter().map(|w| w.2).sum::<f64>() / w.len() as f64;
    let max_cs_top = w.iter().filter(|w| w.0 <= 1e4).map(|w| w.3).fold(0.0, f64::max);
    assert!(mean_rs < 0.1 * max_cs_top, "mean RS width {mean_rs} m vs CS width {max_cs_top} m");
}
