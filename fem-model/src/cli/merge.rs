//! `merge DIR... --out DIR`: joins the outputs of `study --shard I/N`, after checking that they
//! belong together (same study content hash) and are complete (row and column counts, and each
//! row's `point` index), reading them line by line.

use std::io::{BufRead, BufReader, Read, Write};
use std::path::{Path, PathBuf};

use super::study::ShardInfo;
use crate::error::ModelError;
use crate::io::{MAX_MODEL_BYTES, read_text};
use crate::output::ensure_dir;
use crate::study::Format;

/// Arguments of `merge`.
#[derive(Debug, Clone, clap::Args)]
pub struct MergeArgs {
    /// Shard output folders (each with `results.csv` or `results.parquet`, and `shard.json`),
    /// in any order.
    #[arg(required = true)]
    pub shards: Vec<PathBuf>,
    /// Folder for the merged `results.csv` or `results.parquet` (created if needed).
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
}

fn invalid(path: &Path, message: String) -> ModelError {
    ModelError::Invalid { path: path.display().to_string(), location: "merge".into(), message }
}

/// The shards' descriptions, checked to belong together and to cover the grid once, in order.
fn shard_infos(shards: &[PathBuf]) -> Result<Vec<(ShardInfo, &PathBuf)>, ModelError> {
    let mut parts: Vec<(ShardInfo, &PathBuf)> = Vec::new();
    for dir in shards {
        let info_path = dir.join("shard.json");
        let info: ShardInfo = serde_json::from_str(&read_text(&info_path, MAX_MODEL_BYTES)?)
            .map_err(|e| invalid(&info_path, format!("not a shard description: {e}")))?;
        parts.push((info, dir));
    }
    parts.sort_by_key(|(info, _)| info.shard);
    let first = &parts[0].0;
    let (study, count, total) = (first.study.clone(), first.of, first.total);
    // First that they belong together, then that they cover the grid once.
    for (info, dir) in &parts {
        if info.study != study
            || info.of != count
            || info.total != total
            || info.hash != first.hash
            || info.region_inputs != first.region_inputs
        {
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
    for (k, (info, dir)) in parts.iter().enumerate() {
        if info.shard != k + 1 || info.start != expected_start || info.end < info.start {
            return Err(invalid(
                dir,
                format!("shard {} is missing or given twice; pass all {count} shard folders once", k + 1),
            ));
        }
        expected_start = info.end;
    }
    if parts.len() != count || expected_start != total {
        return Err(invalid(
            parts[0].1,
            format!("{} of {count} shards given; pass all {count} shard folders", parts.len()),
        ));
    }
    Ok(parts)
}

/// Merges shard tables into `out`: the `results.csv` a single run writes (the same bytes: the
/// header once, then every shard's rows in grid order). Shards are read line by line, so memory
/// does not grow with their size. Returns the number of rows.
pub fn merge<W: Write>(shards: &[PathBuf], out: &mut W, label: &Path) -> Result<usize, ModelError> {
    merge_csv(&shard_infos(shards)?, out, label)
}

/// Shards described by their `shard.json`, checked by [`shard_infos`].
type Parts<'a> = [(ShardInfo, &'a PathBuf)];

/// [`merge`] of checked shards.
fn merge_csv<W: Write>(parts: &Parts<'_>, out: &mut W, label: &Path) -> Result<usize, ModelError> {
    let write_err = |source| ModelError::Io { path: label.to_path_buf(), source };
    let mut first_header: Option<String> = None;
    let mut rows = 0;
    for (info, dir) in parts {
        let path = dir.join("results.csv");
        let mut lines = Lines::open(&path)?;
        let header =
            lines.next()?.ok_or_else(|| invalid(dir, "its results.csv is empty; run the shard again".into()))?;
        match &first_header {
            None => {
                out.write_all(header.as_bytes()).map_err(write_err)?;
                first_header = Some(header.clone());
            }
            Some(h) if *h != header => {
                return Err(invalid(dir, "its results.csv has other columns than the first shard's".into()));
            }
            Some(_) => {}
        }
        let columns = header.trim_end().split(',').count();
        let indexed = header.starts_with("point,");
        let mut n = 0;
        while let Some(row) = lines.next()? {
            check_row(&row, columns, indexed.then_some(info.start + n), n + 2, dir)?;
            out.write_all(row.as_bytes()).map_err(write_err)?;
            n += 1;
        }
        if n != info.end - info.start {
            return Err(invalid(
                dir,
                format!(
                    "its results.csv has {n} rows but its shard.json declares {}; run the shard again",
                    info.end - info.start
                ),
            ));
        }
        rows += n;
    }
    Ok(rows)
}

/// A text file read line by line (newline kept), every line at most [`MAX_LINE`] bytes.
struct Lines {
    reader: BufReader<std::fs::File>,
    path: PathBuf,
}

/// Longest row a results.csv may have (a row of a few hundred numbers is a few kB).
const MAX_LINE: u64 = 1 << 20;

impl Lines {
    fn open(path: &Path) -> Result<Self, ModelError> {
        let io = |source| ModelError::Io { path: path.to_path_buf(), source };
        let meta = std::fs::metadata(path).map_err(io)?;
        if !meta.is_file() {
            return Err(invalid(path, "is not a regular file; give shard folders with their results.csv".into()));
        }
        Ok(Lines { reader: BufReader::new(std::fs::File::open(path).map_err(io)?), path: path.to_path_buf() })
    }

    fn next(&mut self) -> Result<Option<String>, ModelError> {
        let mut line = Vec::new();
        let n = (&mut self.reader)
            .take(MAX_LINE)
            .read_until(b'\n', &mut line)
            .map_err(|source| ModelError::Io { path: self.path.clone(), source })?;
        if n == 0 {
            return Ok(None);
        }
        if !line.ends_with(b"\n") {
            let why = if n as u64 == MAX_LINE {
                "has a line longer than 1 MiB (is it a results.csv?)"
            } else {
                "ends in the middle of a row (cut short?); run the shard again"
            };
            return Err(invalid(&self.path, why.into()));
        }
        String::from_utf8(line)
            .map(Some)
            .map_err(|_| invalid(&self.path, "is not UTF-8 text; run the shard again".into()))
    }
}

/// A shard's row must have the header's column count and, when the table has a `point`
/// column, the grid index the shard's slice gives it (a row repeated, lost or reordered fails).
fn check_row(row: &str, columns: usize, point: Option<usize>, line: usize, dir: &Path) -> Result<(), ModelError> {
    let got = row.trim_end().split(',').count();
    if got != columns {
        return Err(invalid(
            dir,
            format!("line {line} of its results.csv has {got} columns, the header {columns}; run the shard again"),
        ));
    }
    if let Some(expected) = point {
        let first = row.split(',').next().unwrap_or_default();
        if first.parse::<usize>().ok() != Some(expected) {
            return Err(invalid(
                dir,
                format!("line {line} of its results.csv is not grid point {expected}; run the shard again"),
            ));
        }
    }
    Ok(())
}

/// The results format of the shards: all `results.csv` or all `results.parquet`.
fn shards_format(shards: &[PathBuf]) -> Result<Format, ModelError> {
    let format_of = |dir: &PathBuf| match (dir.join("results.csv").is_file(), dir.join("results.parquet").is_file()) {
        (true, false) => Ok(Format::Csv),
        (false, true) => Ok(Format::Parquet),
        (true, true) => {
            Err(invalid(dir, "has both results.csv and results.parquet; keep the one its shard wrote".into()))
        }
        (false, false) => Err(invalid(dir, "has no results.csv or results.parquet; run the shard again".into())),
    };
    let first = format_of(&shards[0])?;
    for dir in &shards[1..] {
        if format_of(dir)? != first {
            return Err(invalid(
                dir,
                format!(
                    "its results are not in the first shard's format ({}); run every shard with the same --format",
                    first.file_name()
                ),
            ));
        }
    }
    Ok(first)
}

/// Merges `results.parquet` shards into `out` (see [`crate::study::columnar::merge_parquet`]).
fn merge_parquet<W: Write + Send>(parts: &Parts<'_>, out: W, label: &Path) -> Result<usize, ModelError> {
    let mut files = Vec::with_capacity(parts.len());
    for (info, dir) in parts {
        let path = dir.join("results.parquet");
        let file = std::fs::File::open(&path).map_err(|source| ModelError::Io { path: path.clone(), source })?;
        files.push((file, info.start, dir.as_path()));
    }
    let rows: Vec<usize> = parts.iter().map(|(info, _)| info.end - info.start).collect();
    crate::study::columnar::merge_parquet(files, &rows, out, label)
}

/// The column names of a shard's results table (`point` first).
fn result_columns(dir: &Path, format: Format) -> Result<Vec<String>, ModelError> {
    let path = dir.join(format.file_name());
    match format {
        Format::Csv => {
            let header = Lines::open(&path)?.next()?.unwrap_or_default();
            Ok(header.trim_end().split(',').map(str::to_string).collect())
        }
        Format::Parquet => {
            use parquet::file::reader::{FileReader, SerializedFileReader};
            let file = std::fs::File::open(&path).map_err(|source| ModelError::Io { path: path.clone(), source })?;
            let reader = SerializedFileReader::new(file).map_err(|e| {
                invalid(dir, format!("its results.parquet is not a complete Parquet file ({e}); run the shard again"))
            })?;
            let schema = reader.metadata().file_metadata().schema_descr_ptr();
            Ok(schema.columns().iter().map(|c| c.name().to_string()).collect())
        }
    }
}

/// Checks that the region's input columns of `shard.json` are the table's first columns after
/// `point`, and that its last is `feasible`: the region is read from those.
fn check_region_columns(dir: &Path, format: Format, names: &[String]) -> Result<(), ModelError> {
    if names.is_empty() {
        return Ok(());
    }
    let columns = result_columns(dir, format)?;
    let n = names.len();
    if columns.len() < n + 2 || columns[1..=n] != *names || columns.last().is_none_or(|c| c != "feasible") {
        return Err(invalid(
            dir,
            format!(
                "its shard.json names {n} region input column(s) that are not the first columns after `point` of its {} \
                 (or the table has no `feasible` column last); run the shard again",
                format.file_name()
            ),
        ));
    }
    Ok(())
}

/// Runs `merge`.
pub fn run(args: &MergeArgs) -> Result<(), ModelError> {
    let format = shards_format(&args.shards)?;
    let parts = shard_infos(&args.shards)?;
    let (first, first_dir) = &parts[0];
    check_region_columns(first_dir, format, &first.region_inputs)?;
    ensure_dir(&args.out)?;
    let path = args.out.join(format.file_name());
    super::study::write_streamed(&path, |file| {
        let mut w = std::io::BufWriter::new(file);
        match format {
            Format::Csv => merge_csv(&parts, &mut w, &path)?,
            Format::Parquet => merge_parquet(&parts, &mut w, &path)?,
        };
        w.flush().map_err(|source| ModelError::Io { path: path.clone(), source })
    })?;
    let mut text =
        format!("merged     {} shards into {}/{}\n", args.shards.len(), args.out.display(), format.file_name());
    // The region's bins need the whole table's ranges: it is read back, as a single run's
    // would be ([`crate::study::feasible::write`]; the same bytes).
    let names = &first.region_inputs;
    if !names.is_empty() {
        let (feasible, all) = match format {
            Format::Csv => crate::study::feasible::write(&path, names, &args.out)?,
            Format::Parquet => crate::study::feasible::write_parquet(&path, names, &args.out)?,
        };
        text += &format!("           feasible.csv, feasible_marginals.csv ({feasible} of {all} points feasible)\n");
    }
    super::print(&text)
}
