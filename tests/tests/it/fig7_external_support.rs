//! Luo, Bresee, Rudnicki & Hartmann (2021), PLOS Comput Biol, Fig 7E/F: stiffer and more
//! balanced external support (k5, k6) increases the whisker's displacement at the RS.
//!
//! Parameters (models/studies/fig7e.ron, fig7f.ron): 7E: k5 + k6 from 1e4 to 1e5 N/m with
//! k5 = k6; 7F: k5/k6 from 1/20 to 20 at k5 + k6 = 1e4 N/m. Everything else at the baseline of
//! models/luo2021.ron.
//!
//! Reference values from the paper's Results text: 7E r(RS) 2.97 → 3.66 µm (123.10 %); 7F
//! r(RS) 2.97 µm balanced → 1.57 µm (52.94 %) at either end.
//!
//! Tolerance: 4 %. The paper calls its results semi-quantitative and prints three figures; the
//! baseline parameters (k2, x_cs) were fitted to the paper's profiles, not to these numbers,
//! and the single values come within 2.5 %. A ratio of two values combines two such
//! deviations, hence 4 % rather than 2.5 %.

use follicle_model::Study;
use integration_tests::default_studies_dir;
use integration_tests::rel_diff;

const TOL: f64 = 0.04;

fn r_rs(file: &str) -> (Vec<f64>, Vec<f64>) {
    let study = Study::from_file(default_studies_dir().join(file)).unwrap();
    let results = study.run(None, false).unwrap();
    let var = if file == "fig7e.ron" { "k5+k6" } else { "k5/k6" };
    (results.column(var).unwrap(), results.column("r_rs").unwrap().iter().map(|r| r * 1e6).collect())
}

#[test]
fn fig7e_stiffer_support_increases_r_rs() {
    let (sum, r) = r_rs("fig7e.ron");
    assert_eq!((sum[0], *sum.last().unwrap()), (1e4, 1e5));
    let (a, b) = (r[0], *r.last().unwrap());
    assert!(rel_diff(a, 2.97) < TOL, "r(RS) at 1e4 N/m: {a} µm, paper 2.97");
    assert!(rel_diff(b, 3.66) < TOL, "r(RS) at 1e5 N/m: {b} µm, paper 3.66");
    assert!(rel_diff(100.0 * b / a, 123.10) < TOL, "ratio {} %, paper 123.10 %", 100.0 * b / a);
    // "stiffer external support in general prevents the follicle from rotating" → r grows.
    assert!(r.windows(2).all(|w| w[1] > w[0]), "r(RS) increases with k5 + k6: {r:?}");
}

#[test]
fn fig7f_balanced_support_maximises_r_rs() {
    let (ratio, r) = r_rs("fig7f.ron");
    let mid = ratio.len() / 2;
    assert_eq!(ratio[mid], 1.0, "the log grid from 1/20 to 20 has k5/k6 = 1 in the middle");
    let (lo, bal, hi) = (r[0], r[mid], *r.last().unwrap());
    assert!(rel_diff(bal, 2.97) < TOL, "balanced r(RS) {bal} µm, paper 2.97");
    for (end, label) in [(lo, "1/20"), (hi, "20")] {
        assert!(rel_diff(end, 1.57) < TOL, "r(RS) at k5/k6 = {label}: {end} µm, paper 1.57");
        assert!(rel_diff(100.0 * end / bal, 52.94) < TOL, "ratio at {label}: {} %, paper 52.94", 100.0 * end / bal);
    }
    // "more balanced external support will also result in larger whisker deformation".
    let max = r.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    assert_eq!(max, bal, "r(RS) peaks at k5/k6 = 1: {r:?}");
}
