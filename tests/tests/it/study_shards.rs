//! Sweeps past one machine: `follicle study --shard I/N` runs deterministic slices of a grid and
//! `follicle merge` joins them into the `results.csv` a single run writes, byte for byte (the
//! paper's Fig 6 grid, Luo et al. 2021). No tolerance: the files must be identical.

use std::path::PathBuf;

use clap::Parser;
use fem_model::cli::{Cli, run};
use follicle_model::Follicle;
use integration_tests::model_path;

fn follicle(args: &[&str]) -> Result<(), String> {
    let mut argv = vec!["follicle"];
    argv.extend_from_slice(args);
    run::<Follicle>(Cli::try_parse_from(argv).map_err(|e| e.to_string())?.command).map_err(|e| e.to_string())
}

#[test]
fn merged_shards_equal_the_single_run_byte_for_byte() {
    let dir = std::env::temp_dir().join(format!("follicle-shards-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let study = model_path("studies/fig6.ron");
    let study = study.to_str().unwrap();
    let out = |name: &str| -> PathBuf { dir.join(name) };
    follicle(&["study", study, "--out", out("full").to_str().unwrap(), "--threads", "2"]).unwrap();
    // Four uneven shards (961 points), run with different thread counts.
    for (i, threads) in [(1, "1"), (2, "2"), (3, "1"), (4, "2")] {
        let shard = format!("{i}/4");
        follicle(&[
            "study",
            study,
            "--shard",
            &shard,
            "--out",
            out(&format!("s{i}")).to_str().unwrap(),
            "--threads",
            threads,
        ])
        .unwrap();
    }
    // Given in any order.
    let shards: Vec<String> =
        [3, 1, 4, 2].iter().map(|i| out(&format!("s{i}")).to_str().unwrap().to_string()).collect();
    let mut args = vec!["merge"];
    args.extend(shards.iter().map(String::as_str));
    let merged = out("merged");
    args.extend(["--out", merged.to_str().unwrap()]);
    follicle(&args).unwrap();
    let single = std::fs::read(out("full").join("results.csv")).unwrap();
    assert_eq!(std::fs::read(merged.join("results.csv")).unwrap(), single);
    assert_eq!(String::from_utf8(single).unwrap().lines().count(), 1 + 31 * 31);
    // The merged table's feasible region (read back from it) is the single run's (accumulated
    // while it streamed); a shard alone writes none (its bins would span only its slice).
    for file in ["feasible.csv", "feasible_marginals.csv"] {
        let reference = std::fs::read(out("full").join(file)).unwrap();
        assert!(std::fs::read(merged.join(file)).unwrap() == reference, "{file}");
        assert!(!out("s1").join(file).exists(), "{file} in a shard");
    }

    // A missing shard, a shard of another study and a bad --shard are errors.
    let err = follicle(&["merge", &shards[0], &shards[1], "--out", out("bad").to_str().unwrap()]).unwrap_err();
    assert!(err.contains("shard 2 is missing"), "{err}");
    let other = out("other");
    follicle(&[
        "study",
        model_path("studies/fig8.ron").to_str().unwrap(),
        "--shard",
        "2/4",
        "--out",
        other.to_str().unwrap(),
    ])
    .unwrap();
    let err =
        follicle(&["merge", &shards[0], other.to_str().unwrap(), "--out", out("bad").to_str().unwrap()]).unwrap_err();
    assert!(err.contains("does not belong"), "{err}");
    // A shard.json whose region columns are not the table's (edited by hand) is refused before
    // anything is written.
    for i in 1..=4 {
        let info = out(&format!("s{i}")).join("shard.json");
        let text = std::fs::read_to_string(&info).unwrap();
        assert!(text.contains("\"k3_N_per_m\""), "{text}");
        std::fs::write(&info, text.replace("\"k3_N_per_m\"", "\"k4_N_per_m\"")).unwrap();
    }
    let bad = out("bad");
    let mut args = vec!["merge"];
    args.extend(shards.iter().map(String::as_str));
    args.extend(["--out", bad.to_str().unwrap()]);
    let err = follicle(&args).unwrap_err();
    assert!(err.contains("region input column"), "{err}");
    let err = follicle(&["study", study, "--shard", "5/4"]).unwrap_err();
    assert!(err.contains("I/N"), "{err}");
    assert!(!out("bad").join("results.csv").exists() && !out("bad").join("feasible.csv").exists());
    let _ = std::fs::remove_dir_all(&dir);
}
