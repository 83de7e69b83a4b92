//! `follicle study FILE.ron [--out DIR] [--threads N]`

use std::path::PathBuf;

use crate::error::ModelError;
use crate::output::{ensure_dir, write_atomic};
use crate::study::{Study, StudyResults, figures};

/// Arguments of `follicle study`.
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
}

/// Writes a study's tables and figures into `dir`.
pub fn write_outputs(results: &StudyResults<'_>, dir: &std::path::Path) -> Result<(), ModelError> {
    ensure_dir(dir)?;
    write_atomic(&dir.join("results.csv"), &results.csv())?;
    if let Some(p) = results.profiles_csv() {
        write_atomic(&dir.join("profiles.csv"), &p)?;
    }
    figures::write_all(results, dir)
}

/// Runs `follicle study`.
pub fn run(args: &StudyArgs) -> Result<(), ModelError> {
    let study = Study::from_file(&args.study)?;
    let results = study.run(args.threads.map(usize::from), true)?;
    let dir = args.out.clone().unwrap_or_else(|| PathBuf::from(format!("study-{}", study.name)));
    write_outputs(&results, &dir)?;
    let feasible = results.points.iter().filter(|p| p.feasible).count();
    println!("study      {} ({})", study.name, study.path);
    println!("points     {}", results.points.len());
    if !study.rules.is_empty() {
        println!("feasible   {feasible}");
    }
    println!("wrote      {}/results.csv", dir.display());
    for f in &study.figures {
        println!("           {}/{}.{{svg,png}}", dir.display(), figures::file_stem(f));
    }
    Ok(())
}
