//! The sweep path (`Model::sweep_solver`: static condensation onto the DOFs of the swept
//! springs, only the elements that change rebuilt) against the general solver, on the paper's
//! model (Luo et al. 2021): same displacements and reactions at every point, whatever is varied,
//! and a study's r(RS) equal to a direct solve's.

use follicle_model::Study;
use follicle_model::profile::FollicleResult;
use follicle_model::{BcMethod, Model, Solution};
use integration_tests::model_path;

fn luo() -> Model {
    follicle_model::load(model_path("luo2021.ron")).unwrap()
}

/// Largest difference relative to the largest entry.
fn max_rel(a: &[f64], b: &[f64]) -> f64 {
    let scale = a.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
    a.iter().zip(b).fold(0.0_f64, |m, (x, y)| m.max((x - y).abs())) / scale
}

// Two factorizations of the same penalty system (β = 1e7·E against springs of 1e3–1e6 N/m:
// condition ~1e12) differ by rounding times the condition number, ~1e-11 of the largest
// displacement at most (3.8e-11 was the worst over the 1e6-point Fig 6 grid). 1e-9 leaves room
// and still fails on any wrong entry, which changes results at the 1e-3 level or more.
const AGREE: f64 = 1e-9;

/// A deterministic spread of spring constants over the paper's range, 1e2–1e6 N/m.
fn spring(i: usize) -> f64 {
    10f64.powf(2.0 + 4.0 * ((i * 2_654_435_761) % 1000) as f64 / 1000.0)
}

#[test]
fn the_sweep_solver_matches_the_general_solver() {
    let model = luo();
    let p = |n: &str| model.parameters().index(n).unwrap();
    let (k2, k3, k_ext, x_rs) = (p("k2"), p("k3"), p("k_ext"), p("x_rs"));
    for method in [BcMethod::Penalty, BcMethod::Elimination] {
        let mut general = model.solver(method).unwrap();
        let mut sweep = model.sweep_solver(method, &[k2, k3]).unwrap();
        let (mut a, mut b) = (Solution::default(), Solution::default());
        for i in 0..300 {
            // Every 50th point also moves k_ext (so k5 and k6), which the sweep solver was told is
            // fixed: its cache must notice and rebuild.
            let mut overrides = vec![(k2, spring(2 * i)), (k3, spring(2 * i + 1))];
            if i % 50 == 49 {
                overrides.push((k_ext, spring(i + 7)));
            }
            let values = model.evaluate(&overrides).unwrap();
            general.solve_into(&values, &mut a).unwrap();
            sweep.solve_into(&values, &mut b).unwrap();
            let (d, r) = (&a.solution, &b.solution);
            assert!(max_rel(&d.displacements, &r.displacements) < AGREE, "{method:?} point {i}");
            assert!(max_rel(&d.reactions, &r.reactions) < AGREE, "{method:?} point {i}");
            // The springs k2 and k3 are refreshed in place, and the loads and prescribed values
            // (which read neither) kept: the instance must still be the one built afresh.
            assert_eq!(a.instance, b.instance, "{method:?} point {i}: the refreshed instance is the full one");
        }
        // A sweep of the prescribed rotation θ8 (with k2): the prescribed values are evaluated
        // again at every point (a kept one would leave every point at the first θ8).
        let theta = p("theta_deg");
        let mut sweep = model.sweep_solver(method, &[k2, theta]).unwrap();
        for i in 0..20 {
            let values = model.evaluate(&[(k2, spring(i)), (theta, -20.0 + 0.9 * i as f64)]).unwrap();
            general.solve_into(&values, &mut a).unwrap();
            sweep.solve_into(&values, &mut b).unwrap();
            assert!(max_rel(&a.solution.displacements, &b.solution.displacements) < AGREE, "{method:?} θ {i}");
            assert_eq!(a.instance, b.instance, "{method:?} θ {i}");
        }
        // A geometric sweep: the RS node moves, so the beams on either side change length.
        let mut sweep = model.sweep_solver(method, &[x_rs]).unwrap();
        for i in 0..20 {
            let values = model.evaluate(&[(x_rs, 0.3e-3 + 0.5e-3 * i as f64 / 19.0)]).unwrap();
            general.solve_into(&values, &mut a).unwrap();
            sweep.solve_into(&values, &mut b).unwrap();
            assert!(max_rel(&a.solution.displacements, &b.solution.displacements) < AGREE, "{method:?} x_rs {i}");
            assert_eq!(a.instance, b.instance);
        }
    }
}

/// The sweep solver lends its instance to the `out` it fills and takes it back at the next call
/// (no per-point copy): handing it other `out`s (fresh, alternating, a clone of a filled one)
/// and cloning the solver itself must not change any result or instance.
#[test]
fn the_sweep_solver_lends_its_instance_safely() {
    let model = luo();
    let p = |n: &str| model.parameters().index(n).unwrap();
    let (k2, k3, k_ext) = (p("k2"), p("k3"), p("k_ext"));
    let mut general = model.solver(BcMethod::Penalty).unwrap();
    let mut sweep = model.sweep_solver(BcMethod::Penalty, &[k2, k3]).unwrap();
    let mut outs = [Solution::default(), Solution::default()];
    let mut expected = Solution::default();
    for i in 0..60 {
        let mut overrides = vec![(k2, spring(2 * i)), (k3, spring(2 * i + 1))];
        if i % 7 == 6 {
            overrides.push((k_ext, spring(i + 3))); // a static part changes: full rebuild
        }
        let values = model.evaluate(&overrides).unwrap();
        general.solve_into(&values, &mut expected).unwrap();
        let out = match i % 5 {
            0 | 1 => 0, // the same out twice: the instance comes back
            2 => 1,     // another one, then back to the first
            3 => {
                outs[0] = outs[1].clone(); // a clone carries no loan
                0
            }
            _ => {
                sweep = sweep.clone(); // a cloned solver lends nothing yet
                1
            }
        };
        sweep.solve_into(&values, &mut outs[out]).unwrap();
        let got = &outs[out];
        assert!(max_rel(&expected.solution.displacements, &got.solution.displacements) < AGREE, "point {i}");
        assert_eq!(expected.instance, got.instance, "point {i}: the instance of this point");
    }
}

#[test]
fn the_sweep_solver_reports_what_the_general_solver_reports() {
    // k5 = k6 = 0 with every whisker–wall spring at zero leaves the wall floating.
    let model = luo();
    let names = ["k1", "k2", "k3", "k4", "k5", "k6"];
    let idx: Vec<usize> = names.iter().map(|n| model.parameters().index(n).unwrap()).collect();
    let values = model.evaluate(&idx.iter().map(|&i| (i, 0.0)).collect::<Vec<_>>()).unwrap();
    let general = model.solver(BcMethod::Penalty).unwrap().solve(&values).unwrap_err().to_string();
    let swept = model.sweep_solver(BcMethod::Penalty, &idx[4..]).unwrap().solve(&values).unwrap_err().to_string();
    assert_eq!(general, swept);
    assert!(general.contains("mechanism") || general.contains("singular"), "{general}");
}

#[test]
fn a_spring_refreshed_in_place_refuses_what_a_built_one_refuses() {
    // After a good point the sweep refreshes k2's spring in place: a negative stiffness must give
    // the fresh build's error (element, field, how to fix), and the next good point its result.
    let model = luo();
    let k2 = model.parameters().index("k2").unwrap();
    let mut general = model.solver(BcMethod::Penalty).unwrap();
    let mut sweep = model.sweep_solver(BcMethod::Penalty, &[k2]).unwrap();
    let mut out = Solution::default();
    for (i, k) in [7.2e3, -5.0, 3e4].into_iter().enumerate() {
        let values = model.evaluate(&[(k2, k)]).unwrap();
        match (general.solve(&values), sweep.solve_into(&values, &mut out)) {
            (Ok(a), Ok(())) => assert_eq!(a.instance, out.instance, "point {i}"),
            (Err(a), Err(b)) => {
                assert_eq!(a.to_string(), b.to_string());
                assert!(a.to_string().contains("stiffness"), "{a}");
            }
            (a, b) => panic!("point {i}: general {:?}, sweep {:?}", a.map(|_| ()), b),
        }
    }
}

#[test]
fn study_points_equal_direct_solves() {
    let study = Study::from_file(model_path("studies/fig6.ron")).unwrap();
    let results = study.run(Some(2), false).unwrap();
    let model = luo();
    let r_rs = results.study.output("r_rs").expect("fig6 records r_rs");
    for (point, result) in study.points.iter().zip(&results.points).step_by(37) {
        let direct = model.solve(&point.overrides, BcMethod::Penalty).unwrap();
        let f = FollicleResult::try_new(&model, &direct).unwrap();
        let (a, b) = (result.outputs[r_rs], f.r_rs);
        // r(RS) is a difference of displacements ~10× larger than it: 10 × AGREE.
        assert!((a - b).abs() <= 10.0 * AGREE * b.abs().max(1e-7), "{a} vs {b}");
        assert_eq!(result.ext.shape, f.shape);
    }
}

#[test]
fn chains_read_through_found_indices_are_the_chains_read_by_name() {
    use follicle_model::profile::{Chain, ChainIndices, follicle_chains_indexed_into, follicle_chains_into};
    use follicle_model::sections::follicles;
    // Every shipped model with follicles that a linear solve takes, every follicle: the study's
    // indexed read gives the general read's chains bit for bit; a Space model has no indices
    // (its chains are components along ψ, read by the general path).
    let mut compared = 0;
    for name in ["luo2021.ron", "luo2021-8springs.ron", "luo2021-geometry.ron", "whisker-row.ron", "luo2021-3d.ron"] {
        let model = follicle_model::load(model_path(name)).unwrap();
        let solution = model.solve(&[], BcMethod::Penalty).unwrap();
        for index in 0..follicles(&model).len() {
            let Some(indices) = ChainIndices::try_new(&model, index) else {
                assert!(follicles(&model)[index].direction.is_some(), "{name} {index}: only Space models have none");
                continue;
            };
            let (mut a, mut b) = ((Chain::default(), Chain::default()), (Chain::default(), Chain::default()));
            follicle_chains_into(&model, &solution, index, &mut a.0, &mut a.1).unwrap();
            follicle_chains_indexed_into(&model, &solution, &indices, &mut b.0, &mut b.1).unwrap();
            assert_eq!(a, b, "{name} follicle {index}");
            compared += 1;
        }
    }
    assert!(compared >= 5, "the row's follicles and the single models: {compared}");
}
