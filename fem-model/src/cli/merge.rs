//! `merge DIR... --out DIR`: joins the outputs of `study --shard I/N`, after checking that they
//! belong together (same study content hash) and are complete (row and column counts).

use std::path::{Path, PathBuf};

use super::study::ShardInfo;
use crate::error::ModelError;
use crate::io::{MAX_TABLE_BYTES, read_text};
use crate::output::{ensure_dir, write_atomic};

/// Arguments of `merge`.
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
        let info: ShardInfo = serde_json::from_str(&read_text(&info_path, MAX_TABLE_BYTES)?)
            .map_err(|e| invalid(&info_path, format!("not a shard description: {e}")))?;
        parts.push((info, read_text(&dir.join("results.csv"), MAX_TABLE_BYTES)?, dir));
    }
    parts.sort_by_key(|(info, _, _)| info.shard);
    let first = &parts[0].0;
    let (study, count, total) = (first.study.clone(), first.of, first.total);
    // First that they belong together, then that they cover the grid once.
    for (info, _, dir) in &parts {
        if info.study != study || info.of != count || info.total != total || info.hash != first.hash {
            return Err(invalid(
                dir,
                format!(
                    "shard {}/{} of study \"{}\" ({} points, content hash {}) does not belong with shard {}/{} of \"{study}\" \
                     ({total} points, content hash {}); merge shards of one run of one study file",
                    info.shard, info.of, info.study, info.total, info.hash, first.shard, count, first.hash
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
        check_rows(rows, header.split(',').count(), info_rows(&parts[k].0), dir)?;
        out.push_str(rows);
    }
    Ok(out.into_bytes())
}

fn info_rows(info: &ShardInfo) -> usize {
    info.end - info.start
}

/// A shard's rows must be complete: as many as its `shard.json` declares, each with the
/// header's column count, the last ending in a newline (a cut file fails here).
fn check_rows(rows: &str, columns: usize, expected: usize, dir: &Path) -> Result<(), ModelError> {
    if !rows.is_empty() && !rows.ends_with('\n') {
        return Err(invalid(
            dir,
            "its results.csv ends in the middle of a row (cut short?); run the shard again".into(),
        ));
    }
    let mut n = 0;
    for (i, row) in rows.lines().enumerate() {
        let got = row.split(',').count();
        if got != columns {
            return Err(invalid(
                dir,
                format!(
                    "row {} of its results.csv has {got} columns, the header {columns}; run the shard again",
                    i + 2
                ),
            ));
        }
        n += 1;
    }
    if n != expected {
        return Err(invalid(
            dir,
            format!("its results.csv has {n} rows but its shard.json declares {expected}; run the shard again"),
        ));
    }
    Ok(())
}

/// Runs `merge`.
pub fn run(args: &MergeArgs) -> Result<(), ModelError> {
    let merged = merge(&args.shards)?;
    ensure_dir(&args.out)?;
    write_atomic(&args.out.join("results.csv"), &merged)?;
    super::print(&format!("merged     {} shards into {}/results.csv\n", args.shards.len(), args.out.display()))
}
