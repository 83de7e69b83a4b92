//! `follicle merge DIR... --out DIR`: joins the outputs of `follicle study --shard I/N`.

use std::path::{Path, PathBuf};

use super::study::ShardInfo;
use crate::error::ModelError;
use crate::model::read_file;
use crate::output::{ensure_dir, write_atomic};

/// Arguments of `follicle merge`.
#[derive(Debug, Clone, clap::Args)]
pub struct MergeArgs {
    /// Shard output folders (each with `results.csv` and `shard.json`), in any order.
    #[arg(required = true)]
    pub shards: Vec<PathBuf>,
    /// Folder for the merged `results.csv` (created if needed).
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
}

fn invalid(path: &Path, message: String) -> ModelError {
    ModelError::Invalid { path: path.display().to_string(), location: "merge".into(), message }
}

/// Merges shard tables into the `results.csv` a single run writes (the same bytes: the header
/// once, then every shard's rows in grid order).
pub fn merge(shards: &[PathBuf]) -> Result<Vec<u8>, ModelError> {
    let mut parts: Vec<(ShardInfo, String, &PathBuf)> = Vec::new();
    for dir in shards {
        let info_path = dir.join("shard.json");
        let info: ShardInfo = serde_json::from_str(&read_file(&info_path)?)
            .map_err(|e| invalid(&info_path, format!("not a shard description: {e}")))?;
        parts.push((info, read_file(&dir.join("results.csv"))?, dir));
    }
    parts.sort_by_key(|(info, _, _)| info.shard);
    let first = &parts[0].0;
    let (study, count, total) = (first.study.clone(), first.of, first.total);
    // First that they belong together, then that they cover the grid once.
    for (info, _, dir) in &parts {
        if info.study != study || info.of != count || info.total != total {
            return Err(invalid(
                dir,
                format!(
                    "shard {}/{} of study \"{}\" ({} points) does not belong with shard {}/{} of \"{study}\" ({total} points)",
                    info.shard, info.of, info.study, info.total, first.shard, count
                ),
            ));
        }
    }
    let mut expected_start = 0;
    for (k, (info, _, dir)) in parts.iter().enumerate() {
        if info.shard != k + 1 || info.start != expected_start {
            return Err(invalid(
                dir,
                format!("shard {} is missing or given twice; pass all {count} shard folders once", k + 1),
            ));
        }
        expected_start = info.end;
    }
    if parts.len() != count || expected_start != total {
        return Err(invalid(
            parts[0].2,
            format!("{} of {count} shards given; pass all {count} shard folders", parts.len()),
        ));
    }
    let mut out = String::new();
    for (k, (_, text, dir)) in parts.iter().enumerate() {
        let (header, rows) = text.split_once('\n').unwrap_or((text.as_str(), ""));
        if k == 0 {
            out.push_str(header);
            out.push('\n');
        } else if !out.starts_with(&format!("{header}\n")) {
            return Err(invalid(dir, "its results.csv has other columns than the first shard's".into()));
        }
        out.push_str(rows);
    }
    Ok(out.into_bytes())
}

/// Runs `follicle merge`.
pub fn run(args: &MergeArgs) -> Result<(), ModelError> {
    let merged = merge(&args.shards)?;
    ensure_dir(&args.out)?;
    write_atomic(&args.out.join("results.csv"), &merged)?;
    println!("merged     {} shards into {}/results.csv", args.shards.len(), args.out.display());
    Ok(())
}
