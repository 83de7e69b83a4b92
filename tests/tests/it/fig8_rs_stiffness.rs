//! Luo, Bresee, Rudnicki & Hartmann (2021), PLOS Comput Biol, Fig 8A/B: increasing blood
//! pressure (a stiffer RS, larger k3) decreases the whisker displacement at the RS but
//! increases the internal force k3·r(RS).
//!
//! Parameters (models/studies/fig8.ron): k3 from 1e5 to 1e6 N/m (11 log-spaced values), the
//! baseline k6/k5 = 7/3, k5 + k6 = 1e4 N/m.
//!
//! Reference values from the paper's Results text: r(RS) 2.86 → 0.32 µm (11.17 % of its
//! original).
//!
//! Tolerance: 3 %: the paper's results are semi-quantitative and printed to three figures
//! (0.32 µm carries ±1.6 % rounding by itself); the baseline was fitted to the paper's
//! profiles, not to these numbers.

use follicle_model::Study;
use integration_tests::default_studies_dir;
use integration_tests::rel_diff;

const TOL: f64 = 0.03;

#[test]
fn fig8a_stiffer_rs_lowers_r_rs() {
    let study = Study::from_file(default_studies_dir().join("fig8.ron")).unwrap();
    let results = study.run(None, false).unwrap();
    let r: Vec<f64> = results.column("r_rs").unwrap().iter().map(|r| r * 1e6).collect();
    let (a, b) = (r[0], *r.last().unwrap());
    assert!(rel_diff(a, 2.86) < TOL, "r(RS) at k3 = 1e5: {a} µm, paper 2.86");
    assert!(rel_diff(b, 0.32) < TOL, "r(RS) at k3 = 1e6: {b} µm, paper 0.32");
    assert!(rel_diff(100.0 * b / a, 11.17) < TOL, "ratio {} %, paper 11.17 %", 100.0 * b / a);
    assert!(r.windows(2).all(|w| w[1] < w[0]), "r(RS) decreases with k3: {r:?}");
}

#[test]
fn fig8b_internal_force_rises_with_k3() {
    let study = Study::from_file(default_studies_dir().join("fig8.ron")).unwrap();
    let results = study.run(None, false).unwrap();
    let k3 = results.column("k3").unwrap();
    let r = results.column("r_rs").unwrap();
    let f = results.column("force_k3").unwrap();
    for i in 0..k3.len() {
        // The recorded spring force is its tension k3·(u_wall − u_whisker) = −k3·r(RS) (closed
        // form of a linear spring from the whisker to the wall; r > 0 compresses it).
        assert!(rel_diff(f[i], -k3[i] * r[i]) < 1e-9, "force {} vs −k3·r {}", f[i], -k3[i] * r[i]);
    }
    // "although whisker displacement decreases, the product of stiffness and displacement increases".
    assert!(f.windows(2).all(|w| w[1].abs() > w[0].abs()), "|k3·r(RS)| rises: {f:?}");
}
