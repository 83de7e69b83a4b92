//! The feasible-region summary (issue #15, item 6): `feasible.csv` of a study with rules,
//! checked against the feasible rows of its own `results.csv`, counted and ranged here.

use clap::Parser;
use fem_model::cli::{Cli, run};
use follicle_model::Follicle;
use integration_tests::model_path;

#[test]
fn the_feasible_summary_counts_and_ranges_the_feasible_rows() {
    let dir = std::env::temp_dir().join(format!("feasible-region-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    // The shipped study with 2^10 points (the file has 2^16).
    let text = std::fs::read_to_string(model_path("studies/feasible-region.ron"))
        .unwrap()
        .replace("points: 65536", "points: 1024")
        .replace("\"../luo2021.ron\"", &format!("{:?}", model_path("luo2021.ron")));
    let study = dir.join("fr.ron");
    std::fs::write(&study, text).unwrap();
    let out = dir.join("out");
    let argv = ["follicle", "study", study.to_str().unwrap(), "--out", out.to_str().unwrap()];
    run::<Follicle>(Cli::try_parse_from(argv).unwrap().command).unwrap();
    let results = std::fs::read_to_string(out.join("results.csv")).unwrap();
    let feasible: Vec<Vec<f64>> = results
        .lines()
        .skip(1)
        .filter(|l| l.ends_with(",true"))
        .map(|l| l.split(',').skip(1).take(6).map(|v| v.parse().unwrap()).collect())
        .collect();
    assert!(!feasible.is_empty() && feasible.len() < 1024, "{} feasible", feasible.len());
    let summary = std::fs::read_to_string(out.join("feasible.csv")).unwrap();
    for (k, line) in summary.lines().skip(1).enumerate() {
        let f: Vec<&str> = line.split(',').collect();
        assert_eq!(f[0], format!("k{}_N_per_m", k + 1));
        assert_eq!((f[1], f[2].parse::<usize>().unwrap()), ("1024", feasible.len()));
        let (lo, hi) = feasible.iter().fold((f64::INFINITY, 0f64), |(a, b), r| (a.min(r[k]), b.max(r[k])));
        assert_eq!((f[4].parse::<f64>().unwrap(), f[8].parse::<f64>().unwrap()), (lo, hi), "k{}", k + 1);
        let median: f64 = f[6].parse().unwrap();
        assert!((lo..=hi).contains(&median));
    }
    // Marginals: ten bins per spring whose feasible counts add up to the feasible points.
    let marginals = std::fs::read_to_string(out.join("feasible_marginals.csv")).unwrap();
    let k3: usize = marginals
        .lines()
        .filter(|l| l.starts_with("k3_N_per_m,"))
        .map(|l| l.split(',').nth(4).unwrap().parse::<usize>().unwrap())
        .sum();
    assert_eq!(k3, feasible.len());
    std::fs::remove_dir_all(&dir).unwrap();
}
