//! `study FILE.ron [--out DIR] [--threads N] [--shard I/N]`

use std::path::PathBuf;
use std::time::Instant;

use crate::error::ModelError;
use crate::output::{ensure_dir, write_atomic};
use crate::plugin::{Plugin, StudyExtension};
use crate::study::{Study, StudyResults, figures};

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
    pub study: String,
    /// Shard index, 1-based.
    pub shard: usize,
    /// Number of shards.
    pub of: usize,
    /// First grid point of the shard (0-based).
    pub start: usize,
    /// One past the last grid point.
    pub end: usize,
    /// Points in the whole grid.
    pub total: usize,
    /// Content hash of the study file and its model file (hex FNV-1a 64), so that shards of
    /// different studies (or of an edited study) are not merged.
    pub hash: String,
}

/// Writes a study's tables and figures into `dir`.
pub fn write_outputs<P: Plugin>(
    results: &StudyResults<'_, P>,
    dir: &std::path::Path,
) -> Result<Vec<PathBuf>, ModelError> {
    ensure_dir(dir)?;
    write_atomic(&dir.join("results.csv"), &results.csv())?;
    let ext = results.study.ext();
    for (name, bytes) in ext.files(results) {
        write_atomic(&dir.join(name), &bytes)?;
    }
    let mut files = figures::draw_all(results, dir)?;
    files.extend(ext.draw(results, dir)?);
    Ok(files)
}

/// Runs `study`.
pub fn run<P: Plugin>(args: &StudyArgs) -> Result<(), ModelError> {
    let reading = Instant::now();
    let study = Study::<P>::from_file(&args.study)?;
    let grid = reading.elapsed();
    if let Some((index, count)) = args.shard {
        if count > study.points.len() {
            return Err(ModelError::Invalid {
                path: study.path.clone(),
                location: "option --shard".into(),
                message: format!(
                    "{count} shards for {} points; use at most {} shards",
                    study.points.len(),
                    study.points.len()
                ),
            });
        }
        let range = study.shard_range(index, count);
        let results = study.run_range(range.clone(), args.threads.map(usize::from), true)?;
        let dir =
            args.out.clone().unwrap_or_else(|| PathBuf::from(format!("study-{}-shard{index}of{count}", study.name)));
        ensure_dir(&dir)?;
        let info = ShardInfo {
            study: study.name.clone(),
            shard: index,
            of: count,
            start: range.start,
            end: range.end,
            total: study.points.len(),
            hash: format!("{:016x}", study.source_hash),
        };
        write_atomic(&dir.join("results.csv"), &results.csv())?;
        write_atomic(&dir.join("shard.json"), &serde_json::to_vec_pretty(&info).expect("serializable"))?;
        return super::print(&format!(
            "study      {} ({}), shard {index}/{count}\npoints     {} of {} (grid points {}..{})\nwrote      {}/results.csv, shard.json\n",
            study.name,
            study.path,
            range.len(),
            info.total,
            range.start,
            range.end,
            dir.display()
        ));
    }
    let solving = Instant::now();
    let results = study.run(args.threads.map(usize::from), true)?;
    let solved = solving.elapsed();
    let dir = args.out.clone().unwrap_or_else(|| PathBuf::from(format!("study-{}", study.name)));
    let writing = Instant::now();
    let files = write_outputs(&results, &dir)?;
    let written = writing.elapsed();
    let feasible = results.points.iter().filter(|p| p.feasible).count();
    let mut text = format!("study      {} ({})\npoints     {}\n", study.name, study.path, results.points.len());
    text += &format!(
        "time       read and grid {:.2} s, solve {:.2} s, write {:.2} s\n",
        grid.as_secs_f64(),
        solved.as_secs_f64(),
        written.as_secs_f64()
    );
    if !study.bounds.is_empty() || study.ext().has_rules() {
        text += &format!("feasible   {feasible}\n");
    }
    text += &format!("wrote      {}/results.csv\n", dir.display());
    for f in files.iter().filter(|f| f.extension().is_some_and(|e| e == "svg")) {
        text += &format!("           {}\n", f.with_extension("{svg,png}").display());
    }
    super::print(&text)
}
