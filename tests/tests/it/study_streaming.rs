//! Streaming studies (issue #15): points generated on demand, solved in ordered chunks and
//! written as they are finished. The streamed `results.csv` must be the bytes of the in-memory
//! table for any thread count and across chunk boundaries (no tolerance: files are compared
//! byte for byte), a study's size is limited only by its `max_points`, and a study with
//! figures refuses a size whose results it cannot hold.

use std::path::Path;

use clap::Parser;
use fem_model::cli::{Cli, run};
use follicle_model::{Follicle, Study};
use integration_tests::model_path;

fn follicle(args: &[&str]) -> Result<(), String> {
    let mut argv = vec!["follicle"];
    argv.extend_from_slice(args);
    run::<Follicle>(Cli::try_parse_from(argv).map_err(|e| e.to_string())?.command).map_err(|e| e.to_string())
}

/// The fine Fig 6 study with `side` × `side` points (and the given extra fields).
fn fine(side: usize, extra: &str) -> Study {
    let text = std::fs::read_to_string(model_path("studies/fig6-fine.ron"))
        .unwrap()
        .replace("points: 1000", &format!("points: {side}"))
        .replace("vary: [", &format!("{extra}\n    vary: ["));
    Study::from_ron(&text, &model_path("studies/fig6-fine.ron")).unwrap()
}

#[test]
fn streamed_csv_equals_the_in_memory_table_for_any_threads_and_chunking() {
    // 210² = 44100 points: more than one chunk (32768), a partial last chunk and block.
    let study = fine(210, "");
    assert!(study.points.len() > fem_model::study::stream::CHUNK);
    let table = study.run(Some(2), false).unwrap().csv();
    for threads in [1, 2, 3] {
        let mut out = Vec::new();
        let s =
            study.run_streaming(0..study.points.len(), Some(threads), false, false, &mut out, Path::new("t")).unwrap();
        assert!(out == table, "{threads} threads: the streamed bytes differ from the in-memory table");
        assert_eq!((s.points, s.bytes), (study.points.len(), table.len() as u64));
        assert_eq!(s.feasible, table.split(|&b| b == b'\n').filter(|l| l.ends_with(b",true")).count());
    }
    // The size printed before a run, from a probe of 2048 points spread over the 44100: within
    // 1 % of the bytes written (the rows differ by a few bytes at most, and the probe sees the
    // index column's lengths and both axes' values across the range).
    let estimate = fem_model::cli::study::estimate(&study, 0..study.points.len(), Some(2)).unwrap();
    let error = estimate.bytes as f64 / table.len() as f64 - 1.0;
    assert!(error.abs() < 0.01, "estimated {} bytes for {}: {:+.2} %", estimate.bytes, table.len(), error * 100.0);
    // A slice streams exactly its rows, and `keep` returns the in-memory results.
    let range = 30_000..40_000;
    let mut out = Vec::new();
    let s = study.run_streaming(range.clone(), Some(2), false, true, &mut out, Path::new("t")).unwrap();
    let kept = s.kept.unwrap();
    assert_eq!(kept.points, study.run_range(range.clone(), Some(1), false).unwrap().points);
    let rows: Vec<&[u8]> = table.split_inclusive(|&b| b == b'\n').collect();
    assert!(out == [rows[0], &rows[1 + range.start..1 + range.end].concat()].concat());
}

#[test]
fn points_are_generated_on_demand_and_limited_by_max_points() {
    // 1e5 × 1e5 = 1e10 points: refused by the default limit, before anything per point.
    let text = |extra: &str| {
        std::fs::read_to_string(model_path("studies/fig6-fine.ron"))
            .unwrap()
            .replace("points: 1000", "points: 100000")
            .replace("vary: [", &format!("{extra}\n    vary: ["))
    };
    let path = model_path("studies/fig6-fine.ron");
    let err = Study::from_ron(&text(""), &path).unwrap_err().to_string();
    assert!(err.contains("100000 × 100000") && err.contains("max_points"), "{err}");
    // Raised, it loads at once: the points are not materialised.
    let study = Study::from_ron(&text("max_points: 10000000000,"), &path).unwrap();
    assert_eq!(study.points.len(), 10_000_000_000);
    let last = study.points.get(study.points.len() - 1).unwrap();
    assert_eq!(last.vars, [1e6, 1e6], "the last point is both axes' ends, as written");
    assert!(Study::from_ron(&text("max_points: 0,"), &path).unwrap_err().to_string().contains("max_points"));
}

#[test]
fn a_study_with_figures_refuses_more_points_than_it_can_hold() {
    let dir = std::env::temp_dir().join(format!("follicle-stream-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let text = std::fs::read_to_string(model_path("studies/fig6.ron"))
        .unwrap()
        .replace("\"../luo2021.ron\"", &format!("{:?}", model_path("luo2021.ron")))
        .replace("points: 31", "points: 1001");
    let path = dir.join("big-figures.ron");
    std::fs::write(&path, text).unwrap();
    let err = follicle(&["study", path.to_str().unwrap(), "--out", dir.join("out").to_str().unwrap()]).unwrap_err();
    assert!(err.contains("1002001 points") && err.contains("figures"), "{err}");
    assert!(!dir.join("out").join("results.csv").exists(), "nothing is written before the check");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn the_streamed_feasible_region_equals_the_one_read_back_from_results_csv() {
    // Two methods: accumulated while solving (any thread count, across chunks) and read back
    // from the written table in two passes. Counts, ranges and quantiles must agree exactly,
    // so the files are compared byte for byte.
    let study = fine(190, "");
    assert!(study.points.len() > fem_model::study::stream::CHUNK);
    let names = study.csv_layout().input_names().to_vec();
    let dir = crate::study_parquet::Tmp(std::env::temp_dir().join(format!("streamed-region-{}", std::process::id())));
    let mut table = Vec::new();
    study.run_streaming(0..study.points.len(), Some(1), false, false, &mut table, Path::new("t")).unwrap();
    std::fs::create_dir_all(&dir.0).unwrap();
    let csv = dir.0.join("results.csv");
    std::fs::write(&csv, &table).unwrap();
    let read_back = dir.0.join("read");
    std::fs::create_dir_all(&read_back).unwrap();
    let counts = fem_model::study::feasible::write(&csv, &names, &read_back).unwrap();
    assert!(counts.0 > 0 && counts.0 < counts.1, "some but not all points are feasible: {counts:?}");
    for threads in [1, 2, 3] {
        let s = study
            .run_streaming(0..study.points.len(), Some(threads), false, false, &mut std::io::sink(), Path::new("t"))
            .unwrap();
        let streamed = dir.0.join(format!("streamed{threads}"));
        std::fs::create_dir_all(&streamed).unwrap();
        assert_eq!(s.region.expect("the study has rules").write(&streamed).unwrap(), counts);
        for file in ["feasible.csv", "feasible_marginals.csv"] {
            let (a, b) = (std::fs::read(read_back.join(file)).unwrap(), std::fs::read(streamed.join(file)).unwrap());
            assert!(a == b, "{threads} threads: {file} differs from the one read back from results.csv");
        }
    }
}
