//! Luo, Bresee, Rudnicki & Hartmann (2021), PLOS Comput Biol, Fig 6: shapes of r(x) over the
//! (k2, k3) plane and the profiles consistent with the ex vivo data of Whiteley et al.
//!
//! Parameters (models/studies/fig6.ron): (k2, k3) on a 31 × 31 log grid over [1e3, 1e6]² N/m,
//! k1 = 1e3 N/m and the rest at the baseline of models/luo2021.ron. Feasible: |r(RS)| < 4.8 µm
//! and r keeps one sign, opposite to the deflection, on [0.55 L, 0.65 L].
//!
//! The paper's findings, checked here (qualitative, so no numeric tolerance):
//! - the sampled profiles take C, S1 and S2 shapes (Fig 6A), C at low k2 and k3;
//! - no feasible C-shape ("the C-shape is excluded");
//! - "The feasible space of (k2, k3) depends only weakly on k2, but strongly on k3";
//! - "S1-shaped profiles have smaller values of k2 than do S2-shaped profiles".
//!
//! Where a finding needs a threshold, the threshold is stated with the test.

use follicle_model::profile::Shape;
use follicle_model::{PointResult, Study};
use integration_tests::default_studies_dir;

struct Grid {
    k2: Vec<f64>,
    k3: Vec<f64>,
    points: Vec<PointResult>,
}

fn grid() -> Grid {
    let study = Study::from_file(default_studies_dir().join("fig6.ron")).unwrap();
    let results = study.run(None, false).unwrap();
    let mut k2 = results.column("k2").unwrap();
    let mut k3 = results.column("k3").unwrap();
    k2.dedup();
    k2.sort_by(f64::total_cmp);
    k2.dedup();
    k3.sort_by(f64::total_cmp);
    k3.dedup();
    Grid { k2, k3, points: results.points }
}

fn log_median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

#[test]
fn fig6_grid_spans_the_paper_range() {
    let g = grid();
    assert!(g.k2.len() >= 31 && g.k3.len() >= 31, "at least 31 × 31");
    assert_eq!((g.k2[0], *g.k2.last().unwrap()), (1e3, 1e6));
    assert_eq!((g.k3[0], *g.k3.last().unwrap()), (1e3, 1e6));
}

#[test]
fn fig6a_all_three_shapes_occur_and_c_needs_soft_k2_and_k3() {
    let g = grid();
    for s in [Shape::C, Shape::S1, Shape::S2] {
        assert!(g.points.iter().any(|p| p.ext.shape == s), "no {s} profile on the grid");
    }
    // "C-shapes have relatively low values of both k2 and k3": below the grid's geometric
    // middle (10^4.5 N/m) in both.
    let mid = 10f64.powf(4.5);
    for p in g.points.iter().filter(|p| p.ext.shape == Shape::C) {
        assert!(p.vars[0] < mid && p.vars[1] < mid, "C-shape at k2 = {}, k3 = {}", p.vars[0], p.vars[1]);
    }
}

#[test]
fn fig6b_no_feasible_c_shape() {
    let g = grid();
    let feasible: Vec<_> = g.points.iter().filter(|p| p.feasible).collect();
    assert!(!feasible.is_empty(), "some profiles are feasible");
    assert!(feasible.iter().all(|p| p.ext.shape != Shape::C), "a feasible C-shape exists");
    assert!(feasible.iter().any(|p| p.ext.shape == Shape::S1) && feasible.iter().any(|p| p.ext.shape == Shape::S2));
    for p in &feasible {
        assert!(p.ext.r_rs > 0.0 && p.ext.r_rs < 4.8e-6, "feasible r(RS) = {} m", p.ext.r_rs);
    }
}

#[test]
fn fig6c_feasibility_depends_strongly_on_k3_weakly_on_k2() {
    let g = grid();
    let feasible: Vec<_> = g.points.iter().filter(|p| p.feasible).collect();
    // Weakly on k2: every k2 of the grid (three decades) admits a feasible k3.
    for &k2 in &g.k2 {
        assert!(feasible.iter().any(|p| p.vars[0] == k2), "no feasible point at k2 = {k2}");
    }
    // Strongly on k3: the feasible k3 values span less than one of the grid's three decades,
    // and most k3 rows (more than half) admit no feasible k2 at all.
    let (lo, hi) = feasible.iter().fold((f64::INFINITY, 0.0_f64), |(a, b), p| (a.min(p.vars[1]), b.max(p.vars[1])));
    assert!((hi / lo).log10() < 1.0, "feasible k3 spans [{lo}, {hi}] N/m");
    let empty_rows = g.k3.iter().filter(|&&k3| !feasible.iter().any(|p| p.vars[1] == k3)).count();
    assert!(empty_rows * 2 > g.k3.len(), "{empty_rows} of {} k3 rows have no feasible point", g.k3.len());
}

#[test]
fn fig6c_s1_at_smaller_k2_than_s2() {
    let g = grid();
    let k2_of = |s: Shape| -> Vec<f64> {
        g.points.iter().filter(|p| p.feasible && p.ext.shape == s).map(|p| p.vars[0]).collect()
    };
    let (s1, s2) = (log_median(k2_of(Shape::S1)), log_median(k2_of(Shape::S2)));
    assert!(s1 < s2, "median k2: S1 {s1} N/m, S2 {s2} N/m");
    // Along every k3 row, the S1 points lie left of (at smaller k2 than) the S2 points.
    for &k3 in &g.k3 {
        let row: Vec<_> = g.points.iter().filter(|p| p.vars[1] == k3).collect();
        let max_s1 = row.iter().filter(|p| p.ext.shape == Shape::S1).map(|p| p.vars[0]).fold(0.0, f64::max);
        let min_s2 = row.iter().filter(|p| p.ext.shape == Shape::S2).map(|p| p.vars[0]).fold(f64::INFINITY, f64::min);
        assert!(max_s1 < min_s2, "k3 = {k3}: S1 up to k2 = {max_s1}, S2 from k2 = {min_s2}");
    }
}

#[test]
fn fig6_results_do_not_depend_on_the_thread_count() {
    let study = Study::from_file(default_studies_dir().join("fig6.ron")).unwrap();
    let one = study.run(Some(1), false).unwrap();
    let two = study.run(Some(2), false).unwrap();
    let three = study.run(Some(3), false).unwrap();
    assert_eq!(one.csv(), two.csv());
    assert_eq!(one.points, three.points);
}
