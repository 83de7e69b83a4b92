//! `merge DIR... --out DIR`: joins the outputs of `study --shard I/N`, after checking that they
//! belong together (same study content hash) and are complete and intact (row and column
//! counts, each row's `point` index, every cell of the kind its column holds, and the
//! checksum each shard recorded of its results file), reading them line by line. Nothing is
//! left in `--out` unless the whole merge succeeds.

use std::io::{BufRead, BufReader, Read, Write};
use std::path::{Path, PathBuf};

use super::study::{ColumnKind, ShardInfo};
use crate::error::ModelError;
use crate::io::{MAX_MODEL_BYTES, read_text};
use crate::output::ensure_dir;
use crate::study::feasible::column_label;
use crate::study::{Fnv1a, Format};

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
        let info = ShardInfo::from_json(&read_text(&info_path, MAX_MODEL_BYTES)?, &info_path)?;
        parts.push((info, dir));
    }
    parts.sort_by_key(|(info, _)| info.shard);
    let first = &parts[0].0;
    let (study, count, total) = (first.study.clone(), first.of, first.total);
    // First that they belong together, then that they cover the grid once.
    for (info, dir) in &parts {
        // Which key differs, not its values: shard.json is not a model file, and its strings
        // are not quoted back.
        let differs = if info.study != study {
            Some("another study name")
        } else if info.hash != first.hash {
            Some(
                "another content hash (the study file, its model, a model that one extends or includes, or its \
                 table was edited between the shards)",
            )
        } else if info.of != count {
            Some("another number of shards")
        } else if info.total != total {
            Some("another number of points")
        } else if info.region_inputs != first.region_inputs {
            Some("other region input columns")
        } else {
            None
        };
        if let Some(differs) = differs {
            return Err(invalid(
                dir,
                format!(
                    "shard {}/{} does not belong with shard {}/{count}: its shard.json records {differs}; merge the \
                     shards of one run of one study file, or run this shard again",
                    info.shard, info.of, first.shard
                ),
            ));
        }
    }
    for (info, dir) in &parts {
        if info.columns != first.columns || info.checksum.is_some() != first.checksum.is_some() {
            return Err(invalid(
                dir,
                format!(
                    "shard {}/{count} was written by another version of the program than shard {}/{count} (its \
                     shard.json records other columns or checksums); run every shard with the same version",
                    info.shard, first.shard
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
        let names: Vec<&str> = header.trim_end().split(',').collect();
        let kinds = column_kinds(info, &names, dir)?;
        let again = format!("run shard {}/{} again", info.shard, info.of);
        let table = Table { names: &names, kinds: &kinds, path: &path, again: &again };
        let mut n = 0;
        while let Some(row) = lines.next()? {
            table.check_row(&row, info.start + n, n + 2)?;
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
        check_checksum(info, lines.hash.finish(), &path)?;
        rows += n;
    }
    Ok(rows)
}

/// Refuses a results file whose bytes hash to `got` when its `shard.json` recorded another
/// checksum (shards of earlier versions record none).
fn check_checksum(info: &ShardInfo, got: u64, path: &Path) -> Result<(), ModelError> {
    match &info.checksum {
        Some(want) if *want != format!("{got:016x}") => Err(invalid(
            path,
            format!(
                "is not the file shard {}/{} wrote: its checksum differs from the one its shard.json recorded (the \
                 file was changed or damaged since); run shard {}/{} again",
                info.shard, info.of, info.shard, info.of
            ),
        )),
        _ => Ok(()),
    }
}

/// The kind of each column of a shard's table: as its `shard.json` records them, or, for a
/// shard of an earlier version, what is known without them (`point`, the region's inputs and
/// `feasible`; other columns are taken as text, unchecked).
fn column_kinds(info: &ShardInfo, names: &[&str], dir: &Path) -> Result<Vec<ColumnKind>, ModelError> {
    if !info.columns.is_empty() {
        if info.columns.len() != names.len() {
            return Err(invalid(
                dir,
                format!(
                    "its shard.json describes {} columns but its results.csv has {}; run the shard again",
                    info.columns.len(),
                    names.len()
                ),
            ));
        }
        return Ok(info.columns.clone());
    }
    let inputs = info.region_inputs.len();
    Ok((0..names.len())
        .map(|j| match j {
            0 if names[0] == "point" => ColumnKind::Point,
            j if j >= 1 && j <= inputs => ColumnKind::Input,
            j if inputs > 0 && j + 1 == names.len() => ColumnKind::Feasible,
            _ => ColumnKind::Text,
        })
        .collect())
}

/// A shard's `results.csv` as its rows are checked: column names and kinds, the file, and how
/// to rewrite it.
struct Table<'a> {
    names: &'a [&'a str],
    kinds: &'a [ColumnKind],
    path: &'a Path,
    again: &'a str,
}

impl Table<'_> {
    /// A shard's row must have the header's column count, in its `point` column the grid index
    /// the shard's slice gives it (a row repeated, lost or reordered fails), and in every other
    /// cell what the study writes in that column. A bad cell is named, not quoted.
    fn check_row(&self, row: &str, point: usize, line: usize) -> Result<(), ModelError> {
        let at = |message: String| invalid(self.path, format!("line {line}: {message}; {}", self.again));
        let cells = row.strip_suffix('\n').unwrap_or(row);
        let got = cells.split(',').count();
        if got != self.names.len() {
            return Err(at(format!("{got} columns, the header {}", self.names.len())));
        }
        for ((cell, &kind), name) in cells.split(',').zip(self.kinds).zip(self.names) {
            let ok = match kind {
                ColumnKind::Point => {
                    if cell.parse::<usize>().ok() != Some(point) {
                        return Err(at(format!("not grid point {point}")));
                    }
                    true
                }
                ColumnKind::Input => cell.parse::<f64>().is_ok_and(f64::is_finite),
                // As `{:e}` writes an output: finite, or NaN/inf where it is undefined.
                ColumnKind::Output => {
                    matches!(cell, "NaN" | "inf" | "-inf") || cell.parse::<f64>().is_ok_and(f64::is_finite)
                }
                ColumnKind::Integer => cell.parse::<i64>().is_ok(),
                ColumnKind::Text => true,
                ColumnKind::Feasible => matches!(cell, "true" | "false"),
            };
            if !ok {
                let expected = match kind {
                    ColumnKind::Input => "a finite number",
                    ColumnKind::Output => "a number (or NaN, inf, -inf)",
                    ColumnKind::Integer => "a whole number",
                    _ => "true or false",
                };
                return Err(at(format!("column {} is not {expected}, as the study writes it", column_label(name))));
            }
        }
        Ok(())
    }
}

/// A text file read line by line (newline kept), every line at most [`MAX_LINE`] bytes.
struct Lines {
    reader: BufReader<std::fs::File>,
    path: PathBuf,
    /// Of the bytes read so far ([`ShardInfo::checksum`]).
    hash: Fnv1a,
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
        let reader = BufReader::new(std::fs::File::open(path).map_err(io)?);
        Ok(Lines { reader, path: path.to_path_buf(), hash: Fnv1a::default() })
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
        self.hash.write(&line);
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

/// The results format of the shards: all `results.csv` or all `results.parquet`.
fn shards_format(shards: &[PathBuf]) -> Result<Format, ModelError> {
    for dir in shards {
        if !dir.is_dir() {
            let why = if dir.exists() {
                "is not a folder; give the output folders of the shards (each with shard.json)"
            } else {
                "does not exist; check the path (give the output folders of the shards)"
            };
            return Err(invalid(dir, why.into()));
        }
    }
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
    let merged = crate::study::columnar::merge_parquet(files, &rows, out, label)?;
    // The pages were copied without decoding: the checksum is what vouches for them. Checked
    // after the copy, so that a cut file or a bad `point` column gets its own, more specific
    // error; the merged file is still only a temporary one.
    for (info, dir) in parts.iter().filter(|(info, _)| info.checksum.is_some()) {
        let path = dir.join("results.parquet");
        let io = |source| ModelError::Io { path: path.clone(), source };
        let mut file = std::fs::File::open(&path).map_err(io)?;
        let (mut hash, mut buf) = (Fnv1a::default(), vec![0; 1 << 20]);
        loop {
            let n = file.read(&mut buf).map_err(io)?;
            if n == 0 {
                break;
            }
            hash.write(&buf[..n]);
        }
        check_checksum(info, hash.finish(), &path)?;
    }
    Ok(merged)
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
    let mut staged = Staged(Vec::new());
    let table = staged.file(&path);
    {
        let io = |source| ModelError::Io { path: path.clone(), source };
        let file = std::fs::File::create(&table).map_err(io)?;
        let mut w = std::io::BufWriter::new(file);
        match format {
            Format::Csv => merge_csv(&parts, &mut w, &path)?,
            Format::Parquet => merge_parquet(&parts, &mut w, &path)?,
        };
        w.into_inner().map_err(|e| io(e.into_error()))?.sync_all().map_err(io)?;
    }
    let mut text =
        format!("merged     {} shards into {}/{}\n", args.shards.len(), args.out.display(), format.file_name());
    // The region's bins need the whole table's ranges: it is read from the shards in grid
    // order, as a single run's table would be ([`crate::study::feasible::write`]; the same
    // bytes), from their decoded and checked values, before anything is put in place.
    let names = &first.region_inputs;
    if !names.is_empty() {
        let tables: Vec<PathBuf> = parts.iter().map(|(_, dir)| dir.join(format.file_name())).collect();
        let region = crate::study::feasible::region_of(&tables, format, names, "run the shard that wrote it again")?;
        for (name, bytes) in region.files() {
            let final_path = args.out.join(name);
            let tmp = staged.file(&final_path);
            std::fs::write(&tmp, bytes).map_err(|source| ModelError::Io { path: final_path, source })?;
        }
        let (feasible, all) = region.counts();
        text += &format!("           feasible.csv, feasible_marginals.csv ({feasible} of {all} points feasible)\n");
    }
    staged.commit()?;
    super::print(&text)
}

/// Output files written under temporary names, put in place together by [`Staged::commit`]
/// (the results table last) and removed if the merge fails before, so that a failed merge
/// leaves no partial output.
struct Staged(Vec<(PathBuf, PathBuf)>);

impl Staged {
    /// The temporary name for `path`, in its folder (a rename stays on one file system).
    fn file(&mut self, path: &Path) -> PathBuf {
        let mut name = path.file_name().map(|n| n.to_os_string()).unwrap_or_default();
        name.push(format!(".tmp-{}", std::process::id()));
        let tmp = path.with_file_name(name);
        self.0.push((tmp.clone(), path.to_path_buf()));
        tmp
    }

    fn commit(mut self) -> Result<(), ModelError> {
        let files = std::mem::take(&mut self.0);
        // The table first staged, last in place: a table in --out comes with its summaries.
        for (k, (tmp, path)) in files.iter().enumerate().rev() {
            if let Err(source) = std::fs::rename(tmp, path) {
                files[..=k].iter().for_each(|(t, _)| {
                    let _ = std::fs::remove_file(t);
                });
                return Err(ModelError::Io { path: path.clone(), source });
            }
        }
        Ok(())
    }
}

impl Drop for Staged {
    fn drop(&mut self) {
        for (tmp, _) in &self.0 {
            let _ = std::fs::remove_file(tmp);
        }
    }
}

#[cfg(test)]
mod tests {
    use std::path::{Path, PathBuf};

    use clap::Parser as _;

    use crate::NoPlugin;
    use crate::cli::{Cli, run};

    /// A temporary folder, removed when dropped (also when a test fails).
    struct Tmp(PathBuf);

    impl Tmp {
        fn new(name: &str) -> Self {
            let dir = std::env::temp_dir().join(format!("fem-merge-{name}-{}", std::process::id()));
            let _ = std::fs::remove_dir_all(&dir);
            std::fs::create_dir_all(&dir).unwrap();
            Tmp(dir)
        }

        fn path(&self, name: &str) -> String {
            self.0.join(name).to_str().unwrap().to_string()
        }
    }

    impl Drop for Tmp {
        fn drop(&mut self) {
            let _ = std::fs::remove_dir_all(&self.0);
        }
    }

    fn fem(args: &[&str]) -> Result<(), String> {
        let mut argv = vec!["fem"];
        argv.extend_from_slice(args);
        run::<NoPlugin>(Cli::try_parse_from(argv).map_err(|e| e.to_string())?.command).map_err(|e| e.to_string())
    }

    /// The shipped cantilever study (20 points over E and length, one rule), its model given
    /// by absolute path, without figures (shards draw none anyway).
    fn cantilever_study(t: &Tmp) -> String {
        let models = Path::new(env!("CARGO_MANIFEST_DIR")).join("../models");
        let text = std::fs::read_to_string(models.join("studies/cantilever.ron")).unwrap();
        let model = models.join("examples/cantilever.ron");
        let text = text.replace("\"../examples/cantilever.ron\"", &format!("{:?}", model.to_str().unwrap()));
        let path = t.path("cantilever.ron");
        std::fs::write(&path, text).unwrap();
        path
    }

    /// Runs `study` in three shards `s1`..`s3` in `format`.
    fn three_shards(t: &Tmp, study: &str, format: &str) {
        for i in 1..=3 {
            let (shard, out) = (format!("{i}/3"), t.path(&format!("s{i}")));
            fem(&["study", study, "--shard", &shard, "--out", &out, "--format", format, "--threads", "1"]).unwrap();
        }
    }

    fn merge_into(t: &Tmp, out: &str) -> Result<(), String> {
        fem(&["merge", &t.path("s1"), &t.path("s2"), &t.path("s3"), "--out", &t.path(out)])
    }

    /// Whether `dir` holds no file at all (no merged table, summary or temporary file).
    fn empty(dir: &str) -> bool {
        std::fs::read_dir(dir).map(|mut d| d.next().is_none()).unwrap_or(true)
    }

    /// Replaces cell `column` of data row `row` (0-based) of a shard's results.csv.
    fn replace_cell(path: &str, row: usize, column: usize, with: &str) {
        let text = std::fs::read_to_string(path).unwrap();
        let mut lines: Vec<String> = text.lines().map(String::from).collect();
        let mut cells: Vec<String> = lines[row + 1].split(',').map(String::from).collect();
        cells[column] = with.into();
        lines[row + 1] = cells.join(",");
        std::fs::write(path, lines.join("\n") + "\n").unwrap();
    }

    #[test]
    fn merge_refuses_a_bad_cell_naming_line_and_column_and_leaves_no_output() {
        let t = Tmp::new("cells");
        let study = cantilever_study(&t);
        three_shards(&t, &study, "csv");
        merge_into(&t, "good").unwrap();
        let table = t.path("s2/results.csv");
        let original = std::fs::read(&table).unwrap();
        // Column 1 is E_Pa (an input), column 3 tip_m (an output), the last `feasible`; data
        // row 1 is line 3. NaN is what the writer puts in an undefined output, never an input.
        let header = String::from_utf8(original.clone()).unwrap().lines().next().unwrap().to_string();
        let names: Vec<&str> = header.split(',').collect();
        assert_eq!((names[1], names[3], *names.last().unwrap()), ("E_Pa", "tip_m", "feasible"));
        for (column, cell, name) in [
            (1, "SECRETCELL", "`E_Pa`"),
            (1, "NaN", "`E_Pa`"),
            (1, "", "`E_Pa`"),
            (3, "SECRETCELL", "`tip_m`"),
            (names.len() - 1, "SECRETCELL", "`feasible`"),
        ] {
            std::fs::write(&table, &original).unwrap();
            replace_cell(&table, 1, column, cell);
            let out = format!("bad-{column}-{}", cell.len());
            let err = merge_into(&t, &out).unwrap_err();
            for phrase in ["s2/results.csv", "line 3", name, "run shard 2/3 again"] {
                assert!(err.contains(phrase), "{phrase:?} not in {err}");
            }
            assert!(!err.contains("SECRETCELL"), "{err}");
            assert!(empty(&t.path(&out)), "{out} is not empty");
        }
        // Every cell of an input column bad: refused too (this panicked in the quantiles).
        let text = String::from_utf8(original.clone()).unwrap();
        let rows = text.lines().count() - 1;
        std::fs::write(&table, &original).unwrap();
        (0..rows).for_each(|r| replace_cell(&table, r, 1, "SECRETCELL"));
        let err = merge_into(&t, "bad-all").unwrap_err();
        assert!(err.contains("line 2") && !err.contains("SECRETCELL"), "{err}");
        assert!(empty(&t.path("bad-all")));
    }

    #[test]
    fn merge_refuses_a_results_file_changed_after_its_shard_wrote_it() {
        // A plausible number edited (no cell check can tell): only the checksum that
        // `study --shard` records in shard.json shows it, for CSV and Parquet alike.
        let t = Tmp::new("checksum");
        let study = cantilever_study(&t);
        three_shards(&t, &study, "csv");
        let info = std::fs::read_to_string(t.path("s3/shard.json")).unwrap();
        assert!(info.contains("\"checksum\"") && info.contains("\"columns\""), "{info}");
        let table = t.path("s3/results.csv");
        let text = std::fs::read_to_string(&table).unwrap();
        let tip = text.lines().nth(1).unwrap().split(',').nth(3).unwrap().to_string();
        let changed: f64 = tip.parse::<f64>().unwrap() * 2.0;
        replace_cell(&table, 0, 3, &format!("{changed:e}"));
        let err = merge_into(&t, "bad").unwrap_err();
        for phrase in ["s3/results.csv", "checksum", "run shard 3/3 again"] {
            assert!(err.contains(phrase), "{phrase:?} not in {err}");
        }
        assert!(empty(&t.path("bad")));

        let t = Tmp::new("checksum-pq");
        three_shards(&t, &study, "parquet");
        merge_into(&t, "good").unwrap();
        let table = t.0.join("s1/results.parquet");
        let mut bytes = std::fs::read(&table).unwrap();
        // The last byte of an output's column chunk (tip_m, column 3; pages are copied, not
        // decoded): the file still opens and its points are right.
        let end = {
            use parquet::file::reader::{FileReader, SerializedFileReader};
            let reader = SerializedFileReader::new(std::fs::File::open(&table).unwrap()).unwrap();
            let column = reader.metadata().row_group(0).column(3).clone();
            assert_eq!(column.column_descr().name(), "tip_m");
            let (start, len) = column.byte_range();
            (start + len) as usize - 1
        };
        bytes[end] ^= 0x01;
        std::fs::write(&table, &bytes).unwrap();
        let err = merge_into(&t, "bad").unwrap_err();
        assert!(err.contains("s1/results.parquet") && err.contains("checksum"), "{err}");
        assert!(empty(&t.path("bad")));
    }

    #[test]
    fn merge_of_parquet_shards_refuses_a_non_finite_input_for_the_feasible_summaries() {
        // A shard of an earlier version records no checksum: the region's inputs are decoded
        // and checked instead of being binned (NaN went to the first bin).
        let t = Tmp::new("pq-nan");
        let study = cantilever_study(&t);
        three_shards(&t, &study, "parquet");
        for i in 1..=3 {
            let info = t.0.join(format!("s{i}/shard.json"));
            let mut json: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&info).unwrap()).unwrap();
            json.as_object_mut().unwrap().remove("checksum");
            std::fs::write(&info, serde_json::to_vec(&json).unwrap()).unwrap();
        }
        merge_into(&t, "good").unwrap();
        rewrite_parquet(
            &t.0.join("s2/results.parquet"),
            |row, column, v| {
                if (row, column) == (1, 1) { f64::NAN } else { v }
            },
        );
        let err = merge_into(&t, "bad").unwrap_err();
        for phrase in ["s2/results.parquet", "`E_Pa`", "not a finite number"] {
            assert!(err.contains(phrase), "{phrase:?} not in {err}");
        }
        assert!(empty(&t.path("bad")));
    }

    /// Rewrites a results.parquet of INT64, DOUBLE and BOOLEAN columns (a generic study's) in
    /// one row group, each DOUBLE passed through `edit(row, column, value)`.
    fn rewrite_parquet(path: &Path, edit: impl Fn(usize, usize, f64) -> f64) {
        use parquet::column::reader::ColumnReader;
        use parquet::data_type::{BoolType, DoubleType, Int64Type};
        use parquet::file::reader::{FileReader, SerializedFileReader};
        enum Column {
            Int(Vec<i64>),
            Double(Vec<f64>),
            Bool(Vec<bool>),
        }
        let reader = SerializedFileReader::new(std::fs::File::open(path).unwrap()).unwrap();
        let schema = reader.metadata().file_metadata().schema_descr().root_schema_ptr();
        let n = reader.metadata().file_metadata().schema_descr().num_columns();
        let mut columns: Vec<Column> = Vec::new();
        for g in 0..reader.metadata().num_row_groups() {
            let group = reader.get_row_group(g).unwrap();
            for j in 0..n {
                let read = |c: &mut dyn FnMut() -> usize| while c() > 0 {};
                let column = match group.get_column_reader(j).unwrap() {
                    ColumnReader::Int64ColumnReader(mut c) => {
                        let mut v = Vec::new();
                        read(&mut || c.read_records(1 << 16, None, None, &mut v).unwrap().0);
                        Column::Int(v)
                    }
                    ColumnReader::DoubleColumnReader(mut c) => {
                        let mut v = Vec::new();
                        read(&mut || c.read_records(1 << 16, None, None, &mut v).unwrap().0);
                        Column::Double(v.iter().enumerate().map(|(i, &x)| edit(i, j, x)).collect())
                    }
                    ColumnReader::BoolColumnReader(mut c) => {
                        let mut v = Vec::new();
                        read(&mut || c.read_records(1 << 16, None, None, &mut v).unwrap().0);
                        Column::Bool(v)
                    }
                    _ => panic!("column {j}: not a generic study's type"),
                };
                assert_eq!(g, 0, "one row group");
                columns.push(column);
            }
        }
        let props = std::sync::Arc::new(parquet::file::properties::WriterProperties::builder().build());
        let file = std::fs::File::create(path).unwrap();
        let mut writer = parquet::file::writer::SerializedFileWriter::new(file, schema, props).unwrap();
        let mut group = writer.next_row_group().unwrap();
        for column in &columns {
            let mut c = group.next_column().unwrap().unwrap();
            match column {
                Column::Int(v) => c.typed::<Int64Type>().write_batch(v, None, None),
                Column::Double(v) => c.typed::<DoubleType>().write_batch(v, None, None),
                Column::Bool(v) => c.typed::<BoolType>().write_batch(v, None, None),
            }
            .unwrap();
            c.close().unwrap();
        }
        group.close().unwrap();
        writer.close().unwrap();
    }

    #[test]
    fn a_bad_shard_json_is_named_by_key_and_position_without_its_value() {
        let t = Tmp::new("json");
        let study = cantilever_study(&t);
        three_shards(&t, &study, "csv");
        let info = t.path("s1/shard.json");
        let original = std::fs::read_to_string(&info).unwrap();
        let shard_line = original.lines().position(|l| l.contains("\"shard\"")).unwrap() + 1;
        let edits = [
            ("\"shard\": 1", "\"shard\": \"SECRETVALUE42\"", "key `shard`"),
            ("\"study\": \"cantilever\"", "\"study\": [\"SECRETVALUE42\"]", "key `study`"),
            ("\"region_inputs\": [", "\"region_inputs\": [\"SECRETVALUE42\", 7, ", "key `region_inputs`"),
        ];
        for (from, to, key) in edits {
            assert!(original.contains(from), "{original}");
            std::fs::write(&info, original.replace(from, to)).unwrap();
            let err = merge_into(&t, "bad").unwrap_err();
            assert!(err.contains("s1/shard.json") && err.contains(key), "{err}");
            assert!(!err.contains("SECRETVALUE42"), "{err}");
        }
        std::fs::write(&info, original.replace("\"shard\": 1", "\"shard\": \"SECRETVALUE42\"")).unwrap();
        let err = merge_into(&t, "bad").unwrap_err();
        assert!(err.contains(&format!("shard.json:{shard_line}:")), "line {shard_line} not in {err}");
        for text in ["SECRET_PASSWORD=SECRETVALUE42\n", "\"SECRETVALUE42\"", "{\"study\": \"SECRETVALUE42"] {
            std::fs::write(&info, text).unwrap();
            let err = merge_into(&t, "bad").unwrap_err();
            assert!(err.contains("s1/shard.json:1:") && err.contains("run the shard again"), "{err}");
            assert!(!err.contains("SECRETVALUE42"), "{err}");
        }
        // Well-formed but foreign values, in the first shard or another: the key that differs
        // is named, its value is not.
        std::fs::write(&info, &original).unwrap();
        for shard in ["s1", "s2"] {
            let info = t.path(&format!("{shard}/shard.json"));
            let original = std::fs::read_to_string(&info).unwrap();
            let hash_line = original.lines().find(|l| l.contains("\"hash\"")).unwrap();
            for (from, to, differs) in [
                ("\"study\": \"cantilever\"", "\"study\": \"SECRETVALUE42\"", "another study name"),
                (hash_line, "  \"hash\": \"SECRETVALUE42\",", "another content hash"),
            ] {
                std::fs::write(&info, original.replace(from, to)).unwrap();
                let err = merge_into(&t, "bad").unwrap_err();
                assert!(err.contains("does not belong") && err.contains(differs), "{err}");
                assert!(!err.contains("SECRETVALUE42"), "{err}");
            }
            std::fs::write(&info, &original).unwrap();
        }
        assert!(empty(&t.path("bad")));
    }

    #[test]
    fn merge_of_a_folder_that_does_not_exist_says_so() {
        let t = Tmp::new("nope");
        let err = fem(&["merge", &t.path("nope"), "--out", &t.path("out")]).unwrap_err();
        assert!(err.contains("nope") && err.contains("does not exist") && err.contains("check the path"), "{err}");
        assert!(!err.contains("run the shard again"), "{err}");
    }

    #[test]
    fn shards_of_a_study_whose_table_or_base_model_changed_do_not_merge() {
        // The content hash covers every input: the study, its model, the models that one
        // extends or includes (recursively), and a Table design's table.
        let t = Tmp::new("inputs");
        let models = Path::new(env!("CARGO_MANIFEST_DIR")).join("../models");
        let base = std::fs::read_to_string(models.join("examples/cantilever.ron")).unwrap();
        std::fs::write(t.0.join("base.ron"), &base).unwrap();
        std::fs::write(
            t.0.join("extra.ron"),
            "Model(schema_version: 1, name: \"extra\", parameters: [Param(name: \"spare\", value: 1.0, unit: \"-\")])",
        )
        .unwrap();
        std::fs::write(t.0.join("mid.ron"), "Model(schema_version: 1, name: \"mid\", extends: \"base.ron\")").unwrap();
        std::fs::write(
            t.0.join("top.ron"),
            "Model(schema_version: 1, name: \"top\", extends: \"mid.ron\", \
             generators: [Include(file: \"extra.ron\", prefix: \"X_\")])",
        )
        .unwrap();
        std::fs::write(t.0.join("points.csv"), "E,length\n2e11,1\n1e11,2\n1.5e11,1.5\n").unwrap();
        let study = t.path("table.ron");
        std::fs::write(
            &study,
            "Study(schema_version: 1, name: \"table\", model: \"top.ron\", design: Table(file: \"points.csv\"), \
             outputs: [Dof(name: \"tip\", node: \"N10\", dof: Uy)])",
        )
        .unwrap();
        let hash = || crate::study::Study::<NoPlugin>::from_file(&study).unwrap().source_hash;
        let mut seen = vec![hash()];
        // Each edit leaves the points and results alone, so only the hash can tell.
        for (file, edit) in [
            ("points.csv", "E,length\n2e11,1\n1e11,2\n1.5e11,1.50\n"),
            ("base.ron", &format!("{base}\n// edited\n")),
            (
                "extra.ron",
                "Model(schema_version: 1, name: \"extra\", parameters: [Param(name: \"spare\", value: 2.0, unit: \"-\")])",
            ),
            ("mid.ron", "Model(schema_version: 1, name: \"mid\", extends: \"base.ron\") // edited"),
        ] {
            std::fs::write(t.0.join(file), edit).unwrap();
            let h = hash();
            assert!(!seen.contains(&h), "editing {file} left the content hash unchanged");
            seen.push(h);
        }
        // Shards run on either side of an edit of the table are refused.
        fem(&["study", &study, "--shard", "1/2", "--out", &t.path("s1")]).unwrap();
        std::fs::write(t.0.join("points.csv"), "E,length\n2e11,1\n1e11,2\n1.5e11,1.5\n").unwrap();
        fem(&["study", &study, "--shard", "2/2", "--out", &t.path("s2")]).unwrap();
        let err = fem(&["merge", &t.path("s1"), &t.path("s2"), "--out", &t.path("bad")]).unwrap_err();
        assert!(err.contains("does not belong"), "{err}");
        assert!(empty(&t.path("bad")));
    }
}
