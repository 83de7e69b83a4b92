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
    // A spreadsheet's byte-order mark is not part of the first column's name; rows past the
    // study's `max_points` are refused (counted before the values are stored).
    std::fs::write(dir.join("points.csv"), "\u{feff}k2,k3\n1e3,1e4\n").unwrap();
    assert_eq!(Study::from_ron(&text, &dir.join("t.ron")).unwrap().points.len(), 1);
    std::fs::write(dir.join("points.csv"), "k2,k3\n1e3,1e4\n2e3,1e4\n3e3,1e4\n").unwrap();
    let capped = text.replace("design: Table", "max_points: 2, design: Table");
    let err = Study::from_ron(&capped, &dir.join("t.ron")).unwrap_err().to_string();
    assert!(err.contains("line 4") && err.contains("max_points"), "{err}");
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

/// A cantilever study (generic outputs) with `design`, `vary`, `outputs` and `figures` spliced in.
fn cantilever(design: &str, vary: &str, outputs: &str, figures: &str) -> Result<Study, String> {
    let text = format!(
        r#"Study(schema_version: 1, name: "c", model: "../examples/cantilever.ron", design: {design}, max_points: 5000000000,
            vary: [{vary}], outputs: [{outputs}], figures: [{figures}])"#
    );
    Study::from_ron(&text, &model_path("studies/designs.ron")).map_err(|e| e.to_string())
}

const TIP: &str = r#"Dof(name: "tip", node: "N10", dof: Uy)"#;
const LENGTH: &str = r#"Param(name: "length", values: Uniform(from: 0.5, to: 2.0))"#;

#[test]
fn the_largest_latin_hypercube_runs_and_one_more_point_is_refused() {
    // 2³² strata do not fit the 32-bit permutation (which then never ended); 2³² − 1 do.
    let err = cantilever("LatinHypercube(points: 4294967296, seed: 1)", LENGTH, TIP, "").unwrap_err();
    assert!(err.contains("design field points") && err.contains("2^32 − 1"), "{err}");
    let s = cantilever("LatinHypercube(points: 4294967295, seed: 1)", LENGTH, TIP, "").unwrap();
    let last = s.points.get(4294967294).expect("the last point");
    assert!((0.5..=2.0).contains(&last.vars[0]), "{last:?}");
}

#[test]
fn saltelli_resamples_and_bases_are_checked_before_the_run() {
    for (resamples, why) in [("0", "no interval"), ("1000000000", "8 GB of resamples")] {
        let design = format!("Saltelli(base: 16, seed: 1, resamples: {resamples})");
        let err = cantilever(&design, LENGTH, TIP, "").unwrap_err();
        assert!(err.contains("design field resamples") && err.contains("give 1 to"), "{why}: {err}");
    }
    let err = cantilever("Saltelli(base: 18446744073709551615, seed: 1)", LENGTH, TIP, "").unwrap_err();
    assert!(err.contains("design field base") && err.contains("overflows"), "{err}");
}

#[test]
fn a_sampled_range_wider_than_an_f64_is_refused() {
    // Its width overflows to inf, which put every draw at the upper end.
    let vary = r#"Param(name: "density", values: Uniform(from: -1.7e308, to: 1.7e308))"#;
    let err = cantilever("Random(points: 8, seed: 1)", vary, TIP, "").unwrap_err();
    assert!(err.contains("vary[0]") && err.contains("overflows"), "{err}");
}

#[test]
fn heat_maps_need_points_on_a_grid_of_few_enough_cells() {
    let vary2 = r#"Param(name: "length", values: Uniform(from: 0.5, to: 2.0)),
                   Param(name: "E", values: LogUniform(from: 7e10, to: 2.1e11))"#;
    let map = r#"HeatMap(file: "m", x: "length", y: "E", value: "tip")"#;
    let err = cantilever("Random(points: 2000, seed: 1)", vary2, TIP, map).unwrap_err();
    assert!(err.contains("figures[0]") && err.contains("Grid design"), "{err}");
    // 600 × 600 values: more cells than a map draws.
    let grid = r#"Param(name: "length", values: Linear(from: 0.5, to: 2.0, points: 600)),
                  Param(name: "E", values: Log(from: 7e10, to: 2.1e11, points: 600))"#;
    let err = cantilever("Grid", grid, TIP, map).unwrap_err();
    assert!(err.contains("600 × 600 cells"), "{err}");
    let small = grid.replace("600", "6");
    cantilever("Grid", &small, TIP, map).expect("a 6 × 6 map");
}

#[test]
fn two_columns_or_figures_of_one_name_are_refused() {
    // Column names are stems and units: a unitless output named `w_m` is `w_m`, as the output
    // `w` in m is; `point` and `feasible` are the index and feasibility columns.
    for clash in ["w_m", "point", "feasible"] {
        let text = format!(
            r#"Study(schema_version: 1, name: "c", model: "../luo2021.ron",
                vary: [Param(name: "k3", values: List([1e4, 1e5]))],
                outputs: [Dof(name: "w", node: "W4", dof: Uy), Parameter(name: "{clash}", param: "k6_over_k5")],
                feasible: [Bounds(output: "w", max: 1.0)])"#
        );
        let err = study(&text).unwrap_err();
        assert!(err.contains(&format!("two columns named `{clash}`")), "{clash}: {err}");
    }
    let grid = r#"Param(name: "length", values: Linear(from: 0.5, to: 2.0, points: 3))"#;
    let curves = r#"Curve(file: "same", x: "length", y: ["tip"]), Curve(file: "same", x: "length", y: ["tip"])"#;
    let err = cantilever("Grid", grid, TIP, curves).unwrap_err();
    assert!(err.contains("figures[1]") && err.contains("another figure writes"), "{err}");
    let chart = r#"Curve(file: "sensitivity_tip_m", x: "length", y: ["tip"])"#;
    let err = cantilever("Saltelli(base: 8, seed: 1)", LENGTH, TIP, chart).unwrap_err();
    assert!(err.contains("sensitivity_"), "{err}");
    let text = format!(
        r#"Study(schema_version: 1, name: "c", model: "../examples/cantilever.ron", fixed: [("E", 1e11), ("E", 2e11)],
            vary: [{grid}], outputs: [{TIP}])"#
    );
    let err = Study::from_ron(&text, &model_path("studies/designs.ron")).unwrap_err().to_string();
    assert!(err.contains("fixed \"E\"") && err.contains("twice"), "{err}");
}
