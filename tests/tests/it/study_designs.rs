//! Designs beyond the grid (issue #15): random and Latin-hypercube samples reproducible from
//! the study file, points from a CSV table, and Saltelli's design with the Sobol indices of the
//! follicle model. Independent checks: the sampled values lie in their ranges and fill them as
//! designed; a table's points give the same results as the same points on a grid; the indices
//! of a spring that no output depends on are zero.

use follicle_model::Study;
use integration_tests::model_path;

fn study(text: &str) -> Result<Study, String> {
    Study::from_ron(text, &model_path("studies/designs.ron")).map_err(|e| e.to_string())
}

fn sampled(design: &str, axes: &str) -> String {
    format!(
        r#"Study(schema_version: 1, name: "d", model: "../luo2021.ron", design: {design},
            vary: [{axes}], outputs: [R(name: "r_rs", at: Param("x_rs")), Shape])"#
    )
}

const AXES: &str = r#"Param(name: "k2", values: LogUniform(from: 1e3, to: 1e6)),
    SumRatio(a: "k5", b: "k6", sum: Uniform(from: 1e4, to: 1e5), ratio: LogUniform(from: 0.05, to: 20.0))"#;

#[test]
fn random_and_latin_hypercube_points_are_reproducible_and_in_range() {
    for design in ["Random(points: 2000, seed: 3)", "LatinHypercube(points: 2000, seed: 3)"] {
        let s = study(&sampled(design, AXES)).unwrap();
        assert_eq!(s.points.len(), 2000);
        let again = study(&sampled(design, AXES)).unwrap();
        assert!(s.points.iter().zip(again.points.iter()).all(|(a, b)| a == b), "{design}: same file, same points");
        for p in s.points.iter() {
            let [k2, sum, ratio] = p.vars[..] else { panic!("three variables") };
            assert!((1e3..=1e6).contains(&k2) && (1e4..=1e5).contains(&sum) && (0.05..=20.0).contains(&ratio));
        }
        // A slice of the run is the same as the whole run's rows: points depend on their index only.
        let all = s.run(Some(2), false).unwrap();
        let part = s.run_range(1500..1600, Some(1), false).unwrap();
        assert_eq!(part.points, all.points[1500..1600]);
    }
    // Log-uniform: half the draws of k2 lie below the geometric midpoint 10^4.5 (LHS: exactly).
    let s = study(&sampled("LatinHypercube(points: 2000, seed: 3)", AXES)).unwrap();
    let below = s.points.iter().filter(|p| p.vars[0] < 10f64.powf(4.5)).count();
    assert_eq!(below, 1000, "a Latin hypercube puts 1000 of 2000 points in each half of the log range");
}

#[test]
fn sampled_designs_refuse_grid_values_and_grids_refuse_ranges() {
    let err = study(&sampled(
        "Random(points: 10, seed: 1)",
        r#"Param(name: "k2", values: Log(from: 1e3, to: 1e6, points: 3))"#,
    ))
    .unwrap_err();
    assert!(err.contains("LogUniform"), "{err}");
    let err = study(&sampled("Grid", AXES)).unwrap_err();
    assert!(err.contains("design"), "{err}");
    let err = study(&sampled("Random(points: 0, seed: 1)", AXES)).unwrap_err();
    assert!(err.contains("points"), "{err}");
    let err = study(&sampled("Random(points: 1000000000, seed: 1)", AXES)).unwrap_err();
    assert!(err.contains("max_points"), "{err}");
}

#[test]
fn a_table_design_gives_the_results_of_the_same_points_on_a_grid() {
    let dir = std::env::temp_dir().join(format!("follicle-designs-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    // The fig6 grid's first nine points, written as a table (one column with the results.csv
    // name, one with the parameter name).
    let grid = Study::from_file(model_path("studies/fig6.ron")).unwrap();
    let mut csv = String::from("k2_N_per_m,k3\n");
    for p in grid.points.iter().take(9) {
        csv += &format!("{:e},{:e}\n", p.vars[0], p.vars[1]);
    }
    std::fs::write(dir.join("points.csv"), csv).unwrap();
    let text = format!(
        r#"Study(schema_version: 1, name: "t", model: {:?}, design: Table(file: "points.csv"),
            outputs: [R(name: "r_rs", at: Param("x_rs")), Shape])"#,
        model_path("luo2021.ron")
    );
    let table = Study::from_ron(&text, &dir.join("t.ron")).unwrap();
    assert_eq!(table.points.len(), 9);
    let ours = table.run(Some(1), false).unwrap();
    let theirs = grid.run_range(0..9, Some(1), false).unwrap();
    assert_eq!(ours.column("r_rs"), theirs.column("r_rs"));
    // A bad cell is located, and not quoted.
    std::fs::write(dir.join("points.csv"), "k2,k3\n1e3,secret\n").unwrap();
    let err = Study::from_ron(&text, &dir.join("t.ron")).unwrap_err().to_string();
    assert!(err.contains("line 2") && !err.contains("secret"), "{err}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn sobol_indices_of_the_follicle_model() {
    // A small Saltelli design over k2, k3 and k1; r at the RS (0.6 mm) barely depends on the
    // deepest spring k1 (the paper's Fig 5 finding), and strongly on k3 at the RS.
    let text = r#"Study(schema_version: 1, name: "s", model: "../luo2021.ron",
        design: Saltelli(base: 2048, seed: 5, resamples: 50),
        vary: [
            Param(name: "k1", values: LogUniform(from: 1e2, to: 1e6)),
            Param(name: "k2", values: LogUniform(from: 1e3, to: 1e6)),
            Param(name: "k3", values: LogUniform(from: 1e3, to: 1e6)),
        ],
        outputs: [R(name: "r_rs", at: Param("x_rs"))])"#;
    let s = study(text).unwrap();
    assert_eq!(s.points.len(), 2048 * 5);
    let results = s.run(Some(2), false).unwrap();
    let indices = fem_model::study::sensitivity::study_indices(&results).unwrap();
    let (name, ind) = &indices[0];
    assert_eq!(name, "r_rs_m");
    eprintln!("r_rs: S1 {:?}, ST {:?}", ind.first, ind.total);
    // Total indices are at least the first-order ones (up to estimator noise, ~0.05 at N = 2048).
    for (i, (t, f)) in ind.total.iter().zip(&ind.first).enumerate() {
        assert!(*t >= f - 0.05, "input {i}: {ind:?}");
    }
    assert!(ind.total[0] < 0.05, "k1 hardly matters at the RS: S_T = {}", ind.total[0]);
    assert!(ind.total[2] > ind.total[1], "k3 matters more than k2 at the RS: {:?}", ind.total);
    let csv = String::from_utf8(fem_model::study::sensitivity::table_csv(&s, &indices)).unwrap();
    assert_eq!(csv.lines().count(), 1 + 3);
}
