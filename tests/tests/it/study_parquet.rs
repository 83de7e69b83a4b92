//! `--format parquet` (issue #15): `results.parquet` holds the cells of `results.csv`, typed.
//! The check decodes the Parquet file with the parquet crate's row reader (not the writer's
//! code) and compares every cell with the CSV's, exactly: the CSV writes each f64 in its
//! shortest round-trip form, so parsing it back gives the same bits. Shards written as Parquet
//! and merged give the single run's rows.

use std::path::{Path, PathBuf};

use clap::Parser;
use fem_model::cli::{Cli, run};
use fem_model::study::Format;
use follicle_model::{Follicle, Study};
use integration_tests::model_path;
use parquet::file::reader::{FileReader, SerializedFileReader};
use parquet::record::Field;

/// One table cell, from either file.
#[derive(Debug, Clone, PartialEq)]
enum Cell {
    Num(f64),
    Text(String),
    Bool(bool),
}

fn same(a: &Cell, b: &Cell) -> bool {
    match (a, b) {
        (Cell::Num(x), Cell::Num(y)) => x == y || (x.is_nan() && y.is_nan()),
        _ => a == b,
    }
}

fn csv_table(bytes: &[u8]) -> (Vec<String>, Vec<Vec<Cell>>) {
    let text = std::str::from_utf8(bytes).unwrap();
    let mut lines = text.lines();
    let header = lines.next().unwrap().split(',').map(String::from).collect();
    let cell = |f: &str| match f {
        "true" => Cell::Bool(true),
        "false" => Cell::Bool(false),
        f => f.parse().map(Cell::Num).unwrap_or_else(|_| Cell::Text(f.into())),
    };
    (header, lines.map(|l| l.split(',').map(cell).collect()).collect())
}

fn parquet_table(path: &Path) -> (Vec<String>, Vec<Vec<Cell>>, usize) {
    let reader = SerializedFileReader::new(std::fs::File::open(path).unwrap()).unwrap();
    let meta = reader.metadata();
    let names = meta.file_metadata().schema_descr().columns().iter().map(|c| c.name().to_string()).collect();
    let groups = meta.num_row_groups();
    let rows = reader
        .get_row_iter(None)
        .unwrap()
        .map(|row| {
            row.unwrap()
                .get_column_iter()
                .map(|(_, f)| match f {
                    Field::Long(n) => Cell::Num(*n as f64),
                    Field::Double(x) => Cell::Num(*x),
                    Field::Str(s) => Cell::Text(s.clone()),
                    Field::Bool(b) => Cell::Bool(*b),
                    other => panic!("unexpected cell {other:?}"),
                })
                .collect()
        })
        .collect();
    (names, rows, groups)
}

fn assert_same_table(csv: &(Vec<String>, Vec<Vec<Cell>>), pq: &(Vec<String>, Vec<Vec<Cell>>)) {
    assert_eq!(csv.0, pq.0, "column names");
    assert_eq!(csv.1.len(), pq.1.len(), "rows");
    for (i, (a, b)) in csv.1.iter().zip(&pq.1).enumerate() {
        assert!(a.len() == b.len() && a.iter().zip(b).all(|(x, y)| same(x, y)), "row {i}: {a:?} vs {b:?}");
    }
}

pub(crate) struct Tmp(pub(crate) PathBuf);
impl Drop for Tmp {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

fn follicle(args: &[&str]) -> Result<(), String> {
    let mut argv = vec!["follicle"];
    argv.extend_from_slice(args);
    run::<Follicle>(Cli::try_parse_from(argv).map_err(|e| e.to_string())?.command).map_err(|e| e.to_string())
}

#[test]
fn parquet_holds_the_csv_cells_in_row_groups_of_a_chunk_for_any_threads() {
    // 190² = 36100 points: two chunks (32768 + 3332), so two row groups.
    let text =
        std::fs::read_to_string(model_path("studies/fig6-fine.ron")).unwrap().replace("points: 1000", "points: 190");
    let study = Study::from_ron(&text, &model_path("studies/fig6-fine.ron")).unwrap();
    let n = study.points.len();
    let t = Tmp(std::env::temp_dir().join(format!("follicle-parquet-{}", std::process::id())));
    std::fs::create_dir_all(&t.0).unwrap();
    let mut csv = Vec::new();
    study.run_streaming(0..n, Some(2), false, false, &mut csv, Path::new("t")).unwrap();
    let mut files = Vec::new();
    for threads in [1, 2] {
        let mut bytes = Vec::new();
        let s = study
            .run_streaming_as(Format::Parquet, 0..n, Some(threads), false, false, &mut bytes, Path::new("t"))
            .unwrap();
        assert_eq!(s.bytes, bytes.len() as u64);
        files.push(bytes);
    }
    assert!(files[0] == files[1], "the Parquet bytes do not depend on the thread count");
    let path = t.0.join("results.parquet");
    std::fs::write(&path, &files[0]).unwrap();
    let (names, rows, groups) = parquet_table(&path);
    assert_eq!(groups, n.div_ceil(fem_model::study::stream::CHUNK));
    assert!(
        names[0] == "point" && names.iter().any(|c| c == "shape") && names.last().unwrap() == "feasible",
        "{names:?}"
    );
    assert_same_table(&csv_table(&csv), &(names, rows));
    // Compressed binary columns: smaller than the CSV.
    assert!(files[0].len() < csv.len(), "{} B Parquet vs {} B CSV", files[0].len(), csv.len());
}

#[test]
fn parquet_shards_merge_into_the_single_run_and_mixed_formats_are_refused() {
    let t = Tmp(std::env::temp_dir().join(format!("follicle-parquet-shards-{}", std::process::id())));
    // The fine Fig 6 study on a 31 × 31 grid: no figures, so the whole run is a table too.
    std::fs::create_dir_all(&t.0).unwrap();
    let text = std::fs::read_to_string(model_path("studies/fig6-fine.ron"))
        .unwrap()
        .replace("points: 1000", "points: 31")
        .replace("\"../luo2021.ron\"", &format!("{:?}", model_path("luo2021.ron")));
    let study = t.0.join("fine31.ron");
    std::fs::write(&study, text).unwrap();
    let study = study.to_str().unwrap();
    let dir = |name: &str| t.0.join(name).to_str().unwrap().to_string();
    follicle(&["study", study, "--out", &dir("csv"), "--format", "csv"]).unwrap();
    for i in 1..=3 {
        follicle(&[
            "study",
            study,
            "--shard",
            &format!("{i}/3"),
            "--out",
            &dir(&format!("s{i}")),
            "--format",
            "parquet",
        ])
        .unwrap();
    }
    follicle(&["merge", &dir("s1"), &dir("s3"), &dir("s2"), "--out", &dir("merged")]).unwrap();
    let single = csv_table(&std::fs::read(t.0.join("csv/results.csv")).unwrap());
    let (names, rows, groups) = parquet_table(&t.0.join("merged/results.parquet"));
    assert_eq!(groups, 3, "one row group per shard, copied");
    assert_same_table(&single, &(names, rows));
    // The feasible region of the merged Parquet table, read back from its columns, and of a
    // single Parquet run, accumulated while it streamed, are the single CSV run's, byte for byte
    // (three routes to the same counts: streamed, CSV text read back, Parquet columns read back).
    follicle(&["study", study, "--out", &dir("pq"), "--format", "parquet"]).unwrap();
    for file in ["feasible.csv", "feasible_marginals.csv"] {
        let reference = std::fs::read(t.0.join("csv").join(file)).unwrap();
        for folder in ["merged", "pq"] {
            assert!(std::fs::read(t.0.join(folder).join(file)).unwrap() == reference, "{folder}/{file}");
        }
    }
    // A CSV shard among Parquet ones, or a cut file, is refused and leaves nothing behind.
    follicle(&["study", study, "--shard", "2/3", "--out", &dir("c2")]).unwrap();
    let err = follicle(&["merge", &dir("s1"), &dir("c2"), &dir("s3"), "--out", &dir("bad")]).unwrap_err();
    assert!(err.contains("--format"), "{err}");
    let cut = t.0.join("s2/results.parquet");
    let bytes = std::fs::read(&cut).unwrap();
    std::fs::write(&cut, &bytes[..bytes.len() / 2]).unwrap();
    let err = follicle(&["merge", &dir("s1"), &dir("s2"), &dir("s3"), "--out", &dir("bad")]).unwrap_err();
    assert!(err.contains("not a complete Parquet file"), "{err}");
    assert!(!t.0.join("bad/results.parquet").exists() && !t.0.join("bad/results.csv").exists());
}
