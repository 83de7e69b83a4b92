//! `follicle reproduce [--out DIR] [--json] [--studies DIR]`: runs the paper's studies, prints
//! the paper-vs-ours table and writes every figure.

use std::path::{Path, PathBuf};

use serde::Serialize;

use fem_model::ModelError;
use fem_model::cli::study::write_outputs;

use crate::paper::{Row, STUDY_FILES, find_models_dir, load_studies, rows, table};
use crate::relaxed::{Claim, claims, claims_table};
use crate::{Study, StudyResults};

/// Arguments of `follicle reproduce`.
#[derive(Debug, Clone, clap::Args)]
pub struct ReproduceArgs {
    /// Output folder; each study writes into a subfolder named after it (default: `reproduce`).
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Print `{"rows": [{"id", "quantity", "paper", "ours", "rel_diff", ...}]}` instead of the table.
    #[arg(long)]
    pub json: bool,
    /// The models folder, holding `studies/fig5.ron` ... `studies/fig9a.ron` (default: the
    /// repository's `models/`, searched from the current folder and the program's location).
    #[arg(long, value_name = "DIR")]
    pub models: Option<PathBuf>,
    /// The studies folder itself (default: `<models>/studies`); not with `--models`, which it
    /// would override.
    #[arg(long, value_name = "DIR", conflicts_with = "models")]
    pub studies: Option<PathBuf>,
}

#[derive(Serialize)]
struct Report<'a> {
    rows: &'a [Row],
    #[serde(skip_serializing_if = "<[Claim]>::is_empty")]
    claims: &'a [Claim],
}

/// The `--json` document: `{"rows": [{"id", "quantity", "paper", "paper_value", "ours", "rel_diff", "unit"}]}`.
pub fn json(rows: &[Row]) -> String {
    json_with_claims(rows, &[])
}

/// The `--json` document with the qualitative claims:
/// `{"rows": [...], "claims": [{"id", "claim", "paper", "ours", "agrees"}]}`.
pub fn json_with_claims(rows: &[Row], claims: &[Claim]) -> String {
    serde_json::to_string(&Report { rows, claims }).expect("serializable rows")
}

/// Runs all the paper's studies (each in parallel) and returns their results.
pub fn run_all(studies: &[Study]) -> Result<Vec<StudyResults<'_>>, ModelError> {
    studies.iter().map(|s| s.run(None, true)).collect()
}

/// Runs the studies in `studies_dir`, writes their tables and figures under `out/<study>/` and
/// returns the paper-vs-ours rows.
pub fn reproduce(studies_dir: &Path, out: &Path) -> Result<Vec<Row>, ModelError> {
    reproduce_with_claims(studies_dir, out).map(|(rows, _)| rows)
}

/// As [`reproduce`], also returning the qualitative claims of Figs 6B and 9A.
pub fn reproduce_with_claims(studies_dir: &Path, out: &Path) -> Result<(Vec<Row>, Vec<Claim>), ModelError> {
    let studies = load_studies(studies_dir)?;
    // Every point of every study is kept (for the rows, claims and figures): the same limits as
    // `follicle study`'s, checked before anything runs.
    for s in &studies {
        fem_model::cli::study::check_kept(
            s,
            s.points.len(),
            "vary",
            "`follicle reproduce` keeps every point for its rows and figures: use fewer points on the `vary` axes \
             (or run the study alone with `follicle study`)",
        )?;
    }
    let results = run_all(&studies)?;
    let rows = rows(&results)?;
    let claims = claims(&results)?;
    // Figures render in parallel: they are independent and dominate the run time.
    let written: Vec<Result<(), ModelError>> = {
        use rayon::prelude::*;
        results.par_iter().map(|r| write_outputs(r, &out.join(&r.study.name)).map(|_| ())).collect()
    };
    written.into_iter().collect::<Result<(), _>>()?;
    Ok((rows, claims))
}

/// Runs `follicle reproduce`.
pub fn run(args: &ReproduceArgs) -> Result<(), ModelError> {
    let dir = match (&args.studies, &args.models) {
        (Some(d), _) => d.clone(),
        (None, Some(m)) => m.join("studies"),
        (None, None) => find_models_dir().map(|m| m.join("studies")).ok_or_else(|| ModelError::Invalid {
            path: "follicle reproduce".into(),
            location: "option --models".into(),
            message: "cannot find the repository's models/ folder (with studies/fig5.ron) from the current folder \
                      or the program's location; pass --models DIR"
                .into(),
        })?,
    };
    let out = args.out.clone().unwrap_or_else(|| PathBuf::from("reproduce"));
    let (rows, claims) = reproduce_with_claims(&dir, &out)?;
    if args.json {
        fem_model::cli::print(&format!("{}\n", json_with_claims(&rows, &claims)))
    } else {
        fem_model::cli::print(&format!(
            "{}{}\nwrote figures and results.csv for {} studies under {}\n",
            table(&rows),
            claims_table(&claims),
            STUDY_FILES.len(),
            out.display()
        ))
    }
}
