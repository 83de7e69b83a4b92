//! `study FILE.ron [--out DIR] [--threads N] [--shard I/N]`

use std::path::{Path, PathBuf};
use std::time::Instant;

use crate::error::ModelError;
use crate::output::{ensure_dir, write_atomic};
use crate::plugin::{Plugin, StudyExtension};
use crate::study::spec::DesignSpec;
use crate::study::{Fnv1a, Format, Study, StudyResults, figures, sensitivity};

/// Arguments of `study`.
#[derive(Debug, Clone, clap::Args)]
pub struct StudyArgs {
    /// The study file (RON), e.g. models/studies/fig8.ron.
    pub study: PathBuf,
    /// Output folder for results.csv, profiles.csv and the figures (default: `study-<name>`).
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Worker threads (default: one per core). The results do not depend on it.
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u16).range(1..))]
    pub threads: Option<u16>,
    /// Run only shard I of N (1-based): a contiguous, deterministic block of the grid. Writes
    /// `results.csv` and `shard.json` (no figures); join shards with `merge`.
    #[arg(long, value_name = "I/N", value_parser = parse_shard)]
    pub shard: Option<(usize, usize)>,
    /// Format of the results table: `csv` (results.csv) or `parquet` (results.parquet: typed,
    /// compressed columns with the same names, for pandas/polars).
    #[arg(long, value_enum, default_value_t = Format::Csv)]
    pub format: Format,
    /// Solve every point nonlinearly (large rotations; see `solve --nonlinear`). Implied when
    /// the study's model declares `analysis: Nonlinear(...)`.
    #[arg(long)]
    pub nonlinear: bool,
}

/// Parses `I/N` with 1 ≤ I ≤ N.
fn parse_shard(text: &str) -> Result<(usize, usize), String> {
    let bad = || format!("`{text}`: write the shard as I/N with 1 <= I <= N, e.g. --shard 3/8");
    let (i, n) = text.split_once('/').ok_or_else(bad)?;
    let (i, n): (usize, usize) = (i.trim().parse().map_err(|_| bad())?, n.trim().parse().map_err(|_| bad())?);
    if i == 0 || n == 0 || i > n {
        return Err(bad());
    }
    Ok((i, n))
}

/// What a shard run records next to its `results.csv`, for `merge`.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ShardInfo {
    /// Study name.
    #[serde(deserialize_with = "text_key")]
    pub study: String,
    /// Shard index, 1-based.
    #[serde(deserialize_with = "shard_key")]
    pub shard: usize,
    /// Number of shards.
    #[serde(deserialize_with = "of_key")]
    pub of: usize,
    /// First grid point of the shard (0-based).
    #[serde(deserialize_with = "start_key")]
    pub start: usize,
    /// One past the last grid point.
    #[serde(deserialize_with = "end_key")]
    pub end: usize,
    /// Points in the whole grid.
    #[serde(deserialize_with = "total_key")]
    pub total: usize,
    /// Content hash of every file the study reads: the study file, its model file, the model
    /// files that one composes (`extends`, `Include`) and a `Table` design's table (hex FNV-1a
    /// 64, [`crate::study::Study::source_hash`]), so that shards of different studies (or of an
    /// edited study or input) are not merged.
    #[serde(deserialize_with = "hash_key")]
    pub hash: String,
    /// The input columns (after `point`) of the feasible region, for a study with rules: `merge`
    /// then writes `feasible.csv` and `feasible_marginals.csv` of the merged table, as a single
    /// run does. Empty (and absent from the file) for a study without rules.
    #[serde(default, skip_serializing_if = "Vec::is_empty", deserialize_with = "names_key")]
    pub region_inputs: Vec<String>,
    /// Hex FNV-1a 64 of the results file's bytes as the shard wrote them, so that `merge`
    /// refuses a file changed or damaged since. Absent in shards of earlier versions.
    #[serde(default, skip_serializing_if = "Option::is_none", deserialize_with = "checksum_key")]
    pub checksum: Option<String>,
    /// What each column of the results table holds, in header order, so that `merge` checks
    /// every cell. Empty (absent) in shards of earlier versions.
    #[serde(default, skip_serializing_if = "Vec::is_empty", deserialize_with = "columns_key")]
    pub columns: Vec<ColumnKind>,
}

/// What a results column holds (the cells the study writes there).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ColumnKind {
    /// The grid index, a whole number ≥ 0.
    Point,
    /// A variable (or coupled parameter): a finite number, in SI units.
    Input,
    /// An output: a number in SI units, or `NaN`/`inf`/`-inf` where it is undefined.
    Output,
    /// A plugin's whole-number column.
    Integer,
    /// A plugin's text column.
    Text,
    /// `true` or `false`.
    Feasible,
}

impl ShardInfo {
    /// Reads a `shard.json`; `path` names it in errors, which give the line:column and the key
    /// but never the value found (the file may not be what its name says).
    pub fn from_json(text: &str, path: &Path) -> Result<Self, ModelError> {
        serde_json::from_str(text).map_err(|e| {
            let what = e.to_string();
            let what = what.strip_suffix(&format!(" at line {} column {}", e.line(), e.column())).unwrap_or(&what);
            let message = match e.classify() {
                // Our own messages (and serde's for a missing or repeated key) name only the key.
                serde_json::error::Category::Data
                    if ["key `", "missing field `", "duplicate field `"].iter().any(|p| what.starts_with(p)) =>
                {
                    format!("{what}; run the shard again to rewrite its shard.json")
                }
                serde_json::error::Category::Data => "not a shard description (a JSON object with the keys study, \
                                                       shard, of, start, end, total and hash); run the shard again"
                    .into(),
                _ => "not valid JSON here (a syntax error, or the file is cut short); run the shard again".into(),
            };
            ModelError::Parse { path: path.display().to_string(), line: e.line(), column: e.column(), message }
        })
    }
}

/// Deserialises `T`, replacing any error (which may quote the value read) by one naming `key`
/// and what it must hold.
fn keyed<'de, D: serde::Deserializer<'de>, T: serde::Deserialize<'de>>(
    d: D,
    key: &str,
    expected: &str,
) -> Result<T, D::Error> {
    T::deserialize(d)
        .map_err(|_| <D::Error as serde::de::Error>::custom(format_args!("key `{key}` must be {expected}")))
}

/// One [`keyed`] reader per field of [`ShardInfo`] (serde's `deserialize_with` takes a path).
macro_rules! key_readers {
    ($($name:ident: $t:ty = $key:literal, $expected:literal;)*) => {$(
        fn $name<'de, D: serde::Deserializer<'de>>(d: D) -> Result<$t, D::Error> {
            keyed(d, $key, $expected)
        }
    )*};
}

key_readers! {
    text_key: String = "study", "a string (the study's name)";
    shard_key: usize = "shard", "a whole number (the shard's 1-based index)";
    of_key: usize = "of", "a whole number (the number of shards)";
    start_key: usize = "start", "a whole number (the shard's first grid point)";
    end_key: usize = "end", "a whole number (one past the shard's last grid point)";
    total_key: usize = "total", "a whole number (the points of the whole grid)";
    hash_key: String = "hash", "a string (the study's content hash)";
    names_key: Vec<String> = "region_inputs", "a list of strings (column names)";
    checksum_key: Option<String> = "checksum", "a string (the results file's checksum)";
    columns_key: Vec<ColumnKind> = "columns", "a list of column kinds (point, input, output, integer, text, feasible)";
}

/// The kinds of the columns of `study`'s results table, in header order.
fn column_kinds<P: Plugin>(study: &Study<P>) -> Vec<ColumnKind> {
    let layout = study.csv_layout();
    let (inputs, numbers) = (layout.input_names().len(), layout.number_columns());
    let mut kinds = vec![ColumnKind::Point];
    kinds.extend((0..numbers).map(|j| if j < inputs { ColumnKind::Input } else { ColumnKind::Output }));
    kinds.extend(study.ext().column_types().iter().map(|t| match t {
        crate::study::columnar::ColumnType::Int => ColumnKind::Integer,
        crate::study::columnar::ColumnType::Text => ColumnKind::Text,
    }));
    if layout.has_rules() {
        kinds.push(ColumnKind::Feasible);
    }
    kinds
}

/// A writer that hashes what goes through it, when asked ([`ShardInfo::checksum`]; a whole
/// run records none and skips the cost, about 1 ns a byte).
struct Hashing<W> {
    inner: W,
    hash: Option<Fnv1a>,
}

impl<W: std::io::Write> std::io::Write for Hashing<W> {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        let n = self.inner.write(buf)?;
        if let Some(h) = &mut self.hash {
            h.write(&buf[..n]);
        }
        Ok(n)
    }

    fn flush(&mut self) -> std::io::Result<()> {
        self.inner.flush()
    }
}

/// Writes a study's tables and figures into `dir`.
pub fn write_outputs<P: Plugin>(
    results: &StudyResults<'_, P>,
    dir: &std::path::Path,
) -> Result<Vec<PathBuf>, ModelError> {
    ensure_dir(dir)?;
    write_atomic(&dir.join("results.csv"), &results.csv())?;
    write_extras(results, dir)
}

/// Writes what a study draws and writes besides `results.csv` (plugin files, figures).
fn write_extras<P: Plugin>(results: &StudyResults<'_, P>, dir: &std::path::Path) -> Result<Vec<PathBuf>, ModelError> {
    let ext = results.study.ext();
    for (name, bytes) in ext.files(results) {
        write_atomic(&dir.join(name), &bytes)?;
    }
    let mut files = figures::draw_all(results, dir)?;
    files.extend(ext.draw(results, dir)?);
    files.extend(sensitivity::write(results, dir)?);
    Ok(files)
}

/// Most points whose results a run holds in memory for figures and plugin files (they need
/// every point; a results.csv alone is streamed at any size).
pub const MAX_KEPT_POINTS: usize = 1_000_000;

/// Most bytes the kept results of a run may hold: the records of [`MAX_KEPT_POINTS`] points
/// without profiles, or fewer points that each keep more (a profile per point).
pub const MAX_KEPT_BYTES: usize = 2 << 30;

/// Refuses to keep the results of `points` points of `study` in memory (for figures, plugin
/// files and sensitivity indices) beyond [`MAX_KEPT_POINTS`] or [`MAX_KEPT_BYTES`], before any
/// point is solved. The error is at `location` and ends with `how` (what to do instead).
pub fn check_kept<P: Plugin>(study: &Study<P>, points: usize, location: &str, how: &str) -> Result<(), ModelError> {
    let invalid =
        |message: String| ModelError::Invalid { path: study.path.clone(), location: location.into(), message };
    if points > MAX_KEPT_POINTS {
        return Err(invalid(format!(
            "{points} points are more than the {MAX_KEPT_POINTS} whose results the figures, profiles and sensitivity \
             indices may hold in memory; {how}"
        )));
    }
    let per_point = std::mem::size_of::<crate::study::PointResult<P>>()
        + 8 * (study.variables.len() + study.varied_params.len() + study.outputs.len())
        + study.ext().kept_bytes_per_point();
    let bytes = points.saturating_mul(per_point);
    if bytes > MAX_KEPT_BYTES {
        return Err(invalid(format!(
            "{points} points keep about {per_point} B each in memory (with what the plugin records per point, e.g. \
             a sampled profile), {:.2} GB in all: more than the {:.2} GB budget of kept results, i.e. at most {} \
             such points; {how}",
            bytes as f64 / 1e9,
            MAX_KEPT_BYTES as f64 / 1e9,
            MAX_KEPT_BYTES / per_point
        )));
    }
    Ok(())
}

/// Runs `study`.
pub fn run<P: Plugin>(args: &StudyArgs) -> Result<(), ModelError> {
    let reading = Instant::now();
    let mut study = Study::<P>::from_file(&args.study)?;
    study.nonlinear = args.nonlinear;
    let grid = reading.elapsed();
    let total = study.points.len();
    let threads = args.threads.map(usize::from);
    let (range, dir) = match args.shard {
        Some((index, count)) => {
            if count > total {
                return Err(ModelError::Invalid {
                    path: study.path.clone(),
                    location: "option --shard".into(),
                    message: format!("{count} shards for {total} points; use at most {total} shards"),
                });
            }
            let dir = args
                .out
                .clone()
                .unwrap_or_else(|| PathBuf::from(format!("study-{}-shard{index}of{count}", study.name)));
            (study.shard_range(index, count), dir)
        }
        None => (0..total, args.out.clone().unwrap_or_else(|| PathBuf::from(format!("study-{}", study.name)))),
    };
    // A shard writes only its rows; a whole run also draws, which needs every point.
    let saltelli = matches!(study.design, DesignSpec::Saltelli { .. });
    let keep = args.shard.is_none() && (!study.figures.is_empty() || study.ext().needs_results() || saltelli);
    if keep {
        check_kept(
            &study,
            range.len(),
            "figures",
            "remove `figures` and `Profiles` to stream results.csv alone, or use fewer points",
        )?;
    }
    // A run refused before it writes leaves no empty folder behind.
    let created = !dir.exists();
    ensure_dir(&dir)?;
    let plan = estimate(&study, range.clone(), threads).and_then(|plan| check_disk(&dir, plan.bytes).map(|()| plan));
    let plan = plan.inspect_err(|_| {
        if created {
            let _ = std::fs::remove_dir(&dir);
        }
    })?;
    let table = args.format.file_name();
    // The Parquet file is smaller than the CSV (compressed, binary): the CSV size bounds it.
    let bound = if args.format == Format::Csv { "about" } else { "at most about" };
    eprintln!(
        "estimate   {} points on {} threads: about {} s, {table} {bound} {}",
        range.len(),
        plan.threads,
        format_seconds(plan.seconds),
        format_bytes(plan.bytes)
    );
    let solving = Instant::now();
    let table_path = dir.join(table);
    // The bytes are hashed as they are written, for the shard's checksum.
    let (summary, checksum) = write_streamed(&table_path, |file| {
        let mut file = Hashing { inner: file, hash: args.shard.map(|_| Fnv1a::default()) };
        let s = match args.format {
            // CSV rows arrive in blocks of tens of kB: no buffer needed.
            Format::Csv => {
                study.run_streaming_as(Format::Csv, range.clone(), threads, true, keep, &mut file, &table_path)?
            }
            // The Parquet writer writes page by page, in many small pieces.
            Format::Parquet => {
                let mut w = std::io::BufWriter::with_capacity(1 << 20, &mut file);
                let s =
                    study.run_streaming_as(Format::Parquet, range.clone(), threads, true, keep, &mut w, &table_path)?;
                std::io::Write::flush(&mut w).map_err(|source| ModelError::Io { path: table_path.clone(), source })?;
                s
            }
        };
        Ok((s, file.hash.map(Fnv1a::finish)))
    })?;
    let solved = solving.elapsed();
    if let Some((index, count)) = args.shard {
        let info = ShardInfo {
            study: study.name.clone(),
            shard: index,
            of: count,
            start: range.start,
            end: range.end,
            total,
            hash: format!("{:016x}", study.source_hash),
            region_inputs: match summary.region {
                Some(_) => study.csv_layout().input_names().to_vec(),
                None => Vec::new(),
            },
            checksum: checksum.map(|h| format!("{h:016x}")),
            columns: column_kinds(&study),
        };
        write_atomic(&dir.join("shard.json"), &serde_json::to_vec_pretty(&info).expect("serializable"))?;
        return super::print(&format!(
            "study      {} ({}), shard {index}/{count}\npoints     {} of {} (grid points {}..{})\nwrote      {}/{table}, shard.json\n",
            study.name,
            study.path,
            range.len(),
            info.total,
            range.start,
            range.end,
            dir.display()
        ));
    }
    let writing = Instant::now();
    let region = match &summary.region {
        Some(region) => Some(region.write(&dir)?),
        _ => None,
    };
    let files = match &summary.kept {
        Some(results) => write_extras(results, &dir)?,
        None => Vec::new(),
    };
    let written = writing.elapsed();
    let mut text = format!("study      {} ({})\npoints     {}\n", study.name, study.path, summary.points);
    text += &format!(
        "time       read and grid {:.2} s, solve and write {table} {:.2} s, figures {:.2} s\n",
        grid.as_secs_f64(),
        solved.as_secs_f64(),
        written.as_secs_f64()
    );
    if !study.bounds.is_empty() || study.ext().has_rules() {
        text += &format!("feasible   {} of {} points\n", summary.feasible, summary.points);
    }
    text += &format!("wrote      {}/{table}\n", dir.display());
    if region.is_some() {
        text += "           feasible.csv, feasible_marginals.csv (the feasible region per variable)\n";
    }
    for f in files.iter().filter(|f| f.extension().is_some_and(|e| e == "svg")) {
        text += &format!("           {}\n", f.with_extension("{svg,png}").display());
    }
    super::print(&text)
}

/// Writes `path` through a temporary file in the same folder, renamed into place only when
/// `fill` succeeds, so that a failed or interrupted run never leaves a partial results file.
pub fn write_streamed<T>(
    path: &Path,
    fill: impl FnOnce(&mut std::fs::File) -> Result<T, ModelError>,
) -> Result<T, ModelError> {
    let io = |source| ModelError::Io { path: path.to_path_buf(), source };
    let guard = crate::output::TempPath::new(path);
    let tmp = guard.path();
    let result = (|| {
        let mut file = std::fs::File::create(tmp).map_err(io)?;
        let value = fill(&mut file)?;
        file.sync_all().map_err(io)?;
        std::fs::rename(tmp, path).map_err(io)?;
        Ok(value)
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(tmp);
    }
    result
}

/// What a run is expected to cost, from a probe of some of its points.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Estimate {
    /// Wall time, in s.
    pub seconds: f64,
    /// Size of results.csv, in bytes.
    pub bytes: u64,
    /// Threads the run uses.
    pub threads: usize,
}

/// Points the estimate solves for the time per point (on one thread, into memory): a few
/// milliseconds.
const PROBE_POINTS: usize = 1024;

/// Points spread evenly over the range whose rows the estimate of the output size measures: a
/// range's first points are not typical of it (their indices are short, and a grid's slow axes
/// sit on their first, often round, values): the first 2048 points of fig6-fine give 12.9 % too
/// few bytes, 1024 spread ones 0.1 %.
const PROBE_SPREAD: usize = 1024;

/// Estimates the run time of `range` from solving its first points and its output size from
/// points spread over it (all of a small range).
pub fn estimate<P: Plugin>(
    study: &Study<P>,
    range: std::ops::Range<usize>,
    threads: Option<usize>,
) -> Result<Estimate, ModelError> {
    let threads = threads.unwrap_or_else(rayon::current_num_threads).max(1);
    let layout = study.csv_layout();
    let header = layout.header_line().len() as u64;
    let probe = range.start..range.end.min(range.start + PROBE_POINTS);
    let start = Instant::now();
    let s = study.run_streaming(probe.clone(), Some(1), false, false, &mut Vec::new(), Path::new("(estimate)"))?;
    let per_point = start.elapsed().as_secs_f64() / probe.len().max(1) as f64;
    let (mut rows, mut row_bytes) = (probe.len(), s.bytes - header);
    if range.len() > PROBE_SPREAD {
        // One worker for all of them: its solver is set up once, as in a run.
        let (mut worker, mut bytes) = (study.worker()?, Vec::new());
        let span = (range.len() - 1) as u128;
        for k in 0..PROBE_SPREAD as u128 {
            let i = range.start + (k * span / (PROBE_SPREAD as u128 - 1)) as usize;
            let (point, feasible) = study.solve_index(&mut worker, i)?;
            let row = (&worker.point.vars[..], &worker.params[..], &worker.outputs[..]);
            layout.push_row::<P>(study.ext(), i, row, &point, feasible, &mut worker.formatted, &mut bytes);
        }
        (rows, row_bytes) = (PROBE_SPREAD, bytes.len() as u64);
    }
    let per_row = row_bytes as f64 / rows.max(1) as f64;
    Ok(Estimate {
        seconds: per_point * range.len() as f64 / threads as f64,
        bytes: header + (per_row * range.len() as f64).ceil() as u64,
        threads,
    })
}

/// Refuses a run whose results would not fit on the disk of `dir` (with 5 % to spare).
fn check_disk(dir: &Path, bytes: u64) -> Result<(), ModelError> {
    match free_bytes(dir) {
        Some(free) if (bytes as f64) * 1.05 > free as f64 => Err(ModelError::Invalid {
            path: dir.display().to_string(),
            location: "option --out".into(),
            message: format!(
                "results.csv needs about {} but the disk has {} free; free some space, write to a larger disk \
                 with --out, or run the study in shards (--shard I/N) on several machines",
                format_bytes(bytes),
                format_bytes(free)
            ),
        }),
        _ => Ok(()),
    }
}

/// Free bytes on the file system of `dir` (None where unknown).
#[cfg(unix)]
fn free_bytes(dir: &Path) -> Option<u64> {
    use std::os::unix::ffi::OsStrExt as _;
    let path = std::ffi::CString::new(dir.as_os_str().as_bytes()).ok()?;
    let mut stat = std::mem::MaybeUninit::<libc::statvfs>::uninit();
    // SAFETY: `path` is a valid NUL-terminated string and `stat` a buffer of the right type,
    // which statvfs fills on success (and which is read only then).
    let stat = unsafe {
        if libc::statvfs(path.as_ptr(), stat.as_mut_ptr()) != 0 {
            return None;
        }
        stat.assume_init()
    };
    #[allow(clippy::unnecessary_cast)] // the field types differ between platforms
    Some(stat.f_bavail as u64 * stat.f_frsize as u64)
}

#[cfg(not(unix))]
fn free_bytes(_: &Path) -> Option<u64> {
    None
}

/// "3.2 GB", "410 kB", SI prefixes.
pub fn format_bytes(bytes: u64) -> String {
    let b = bytes as f64;
    match b {
        b if b >= 1e9 => format!("{:.1} GB", b / 1e9),
        b if b >= 1e6 => format!("{:.1} MB", b / 1e6),
        b if b >= 1e3 => format!("{:.0} kB", b / 1e3),
        b => format!("{b} B"),
    }
}

fn format_seconds(s: f64) -> String {
    if s < 10.0 { format!("{s:.2}") } else { format!("{s:.0}") }
}
