//! Fig 9A (models/studies/fig9a.ron): the Fig 6 grid with |r(RS)| < 12 µm. The claims of
//! `follicle reproduce` are checked by a second method: every grid point re-solved directly
//! (`Model::solve`, the general solver, not the study's condensed sweep solver) and classified
//! by `FollicleResult`, against the paper's bound of 12 µm.

use fem_model::BcMethod;
use follicle_model::profile::{FollicleResult, Shape};
use follicle_model::relaxed::{BOUND_MAX, R_RS_BASE, claims, fit_k2, nearest_c};
use follicle_model::{Study, load};
use integration_tests::{default_studies_dir, model_path};

#[test]
fn fig9a_claims_match_direct_solves() {
    let dir = default_studies_dir();
    let (s6, s9) = (Study::from_file(dir.join("fig6.ron")).unwrap(), Study::from_file(dir.join("fig9a.ron")).unwrap());
    let all = vec![s6.run(None, false).unwrap(), s9.run(None, false).unwrap()];
    let claims = claims(&all).unwrap();
    let model = load(model_path("luo2021.ron")).unwrap();
    let mut direct_min = f64::INFINITY;
    for p in &s9.points {
        let s = model.solve(&p.overrides, BcMethod::Penalty).unwrap();
        let f = FollicleResult::try_new(&model, &s).unwrap();
        if f.shape == Shape::C {
            direct_min = direct_min.min(f.r_rs.abs());
        }
    }
    let (_, study_min) = nearest_c(&all[1]).unwrap();
    // Sweep and direct solver agree to rounding (the README's 4e-11 over the fine Fig 6).
    assert!((study_min - direct_min).abs() <= 1e-9 * direct_min, "{study_min} vs {direct_min}");
    let c9 = claims.iter().find(|c| c.id == "fig9a.c_feasible").unwrap();
    // With no C under the paper's 12 µm, the claim must say so (disagreement); otherwise agree.
    assert_eq!(c9.agrees, direct_min < BOUND_MAX, "{c9:?}");
    assert!(c9.ours.contains(&format!("{:.1} µm", direct_min * 1e6)), "{c9:?}");
    let c6 = claims.iter().find(|c| c.id == "fig6.no_c_feasible").unwrap();
    assert!(c6.agrees, "Fig 6B: no C feasible at 4.8 µm ({c6:?})");
}

#[test]
fn k2_fit_meets_the_fig8_base_value() {
    let study = Study::from_file(default_studies_dir().join("fig9-geometry.ron")).unwrap();
    let geometry = vec![("x_hb".to_string(), 0.0), ("cs_above_hb".to_string(), 0.2e-3)];
    let k2 = fit_k2(&study, &geometry).unwrap().expect("a k2 in [1e3, 1e6] N/m");
    let model = &study.model;
    let mut pairs = geometry.clone();
    pairs.push(("k2".into(), k2));
    let s = model.solve(&model.overrides(&pairs).unwrap(), BcMethod::Elimination).unwrap();
    let r = FollicleResult::try_new(model, &s).unwrap().r_rs;
    // Bisection to 1e-6 in k2; r(RS) moves by less than that relative (its slope in log k2 is
    // below 1), and penalty vs elimination differ by < 1e-6: 1e-5 covers both.
    assert!((r - R_RS_BASE).abs() < 1e-5 * R_RS_BASE, "r(RS) = {r} at k2 = {k2}");
}
