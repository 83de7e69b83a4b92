//! `follicle reproduce [--out DIR] [--json] [--studies DIR]`: runs the paper's studies, prints
//! the paper-vs-ours table and writes every figure.

use std::path::{Path, PathBuf};

use serde::Serialize;

use super::study::write_outputs;
use crate::error::ModelError;
use crate::study::paper::{Row, STUDY_FILES, default_studies_dir, load_studies, rows, table};
use crate::study::{Study, StudyResults};

/// Arguments of `follicle reproduce`.
#[derive(Debug, Clone, clap::Args)]
pub struct ReproduceArgs {
    /// Output folder; each study writes into a subfolder named after it (default: `reproduce`).
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Print `{"rows": [{"id", "quantity", "paper", "ours", "rel_diff", ...}]}` instead of the table.
    #[arg(long)]
    pub json: bool,
    /// The folder holding fig5.ron ... fig8.ron (default: this source tree's models/studies).
    #[arg(long, value_name = "DIR")]
    pub studies: Option<PathBuf>,
}

#[derive(Serialize)]
struct Report<'a> {
    rows: &'a [Row],
}

/// The `--json` document: `{"rows": [{"id", "quantity", "paper", "paper_value", "ours", "rel_diff", "unit"}]}`.
pub fn json(rows: &[Row]) -> String {
    serde_json::to_string(&Report { rows }).expect("serializable rows")
}

/// Runs all the paper's studies (each in parallel) and returns their results.
pub fn run_all(studies: &[Study]) -> Result<Vec<StudyResults<'_>>, ModelError> {
    studies.iter().map(|s| s.run(None, true)).collect()
}

/// Runs the studies in `studies_dir`, writes their tables and figures under `out/<study>/` and
/// returns the paper-vs-ours rows.
pub fn reproduce(studies_dir: &Path, out: &Path) -> Result<Vec<Row>, ModelError> {
    let studies = load_studies(studies_dir)?;
    let results = run_all(&studies)?;
    let rows = rows(&results)?;
    // Figures render in parallel: they are independent and dominate the run time.
    let written: Vec<Result<(), ModelError>> = {
        use rayon::prelude::*;
        results.par_iter().map(|r| write_outputs(r, &out.join(&r.study.name))).collect()
    };
    written.into_iter().collect::<Result<(), _>>()?;
    Ok(rows)
}

/// Runs `follicle reproduce`.
pub fn run(args: &ReproduceArgs) -> Result<(), ModelError> {
    let dir = args.studies.clone().unwrap_or_else(default_studies_dir);
    let out = args.out.clone().unwrap_or_else(|| PathBuf::from("reproduce"));
    let rows = reproduce(&dir, &out)?;
    if args.json {
        println!("{}", json(&rows));
    } else {
        print!("{}", table(&rows));
        println!("\nwrote figures and results.csv for {} studies under {}", STUDY_FILES.len(), out.display());
    }
    Ok(())
}
