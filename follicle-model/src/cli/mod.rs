//! The `follicle` command line: one module per subcommand.

use std::path::PathBuf;

use clap::{Parser, Subcommand};

use crate::error::ModelError;

pub mod merge;
pub mod modal;
pub mod reproduce;
pub mod solve;
pub mod study;
pub mod transient;

/// follicle: the whisker-follicle model of Luo et al. (2021) and other beam-and-spring models.
#[derive(Debug, Parser)]
#[command(name = "follicle", version, about, long_about = None)]
pub struct Cli {
    /// What to run.
    #[command(subcommand)]
    pub command: Command,
}

/// The subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Solve a model statically and report displacements, r(x) and its shape.
    Solve(solve::SolveArgs),
    /// Run a parameter study (RON): the grid in parallel, results.csv and its figures.
    Study(study::StudyArgs),
    /// Run the paper's studies (Figs 5-8), print paper vs ours and write every figure.
    Reproduce(reproduce::ReproduceArgs),
    /// Join the outputs of `follicle study --shard I/N` runs into one results.csv.
    Merge(merge::MergeArgs),
    /// Natural frequencies and mode shapes (K φ = ω² M φ, constraints eliminated).
    Modal(modal::ModalArgs),
    /// Time integration (Newmark or HHT-α) under the model's time-varying loads and motions.
    Transient(transient::TransientArgs),
}

/// Runs a parsed command line.
pub fn run(cli: Cli) -> Result<(), ModelError> {
    match cli.command {
        Command::Solve(args) => solve::run(&args),
        Command::Study(args) => study::run(&args),
        Command::Reproduce(args) => reproduce::run(&args),
        Command::Merge(args) => merge::run(&args),
        Command::Modal(args) => modal::run(&args),
        Command::Transient(args) => transient::run(&args),
    }
}

/// Parses `NAME=VALUE` (VALUE a number, SI units unless the parameter says otherwise).
pub fn parse_override(text: &str) -> Result<(String, f64), ModelError> {
    let bad = |message: &str| ModelError::BadOverride { text: text.to_string(), message: message.to_string() };
    let (name, value) = text.split_once('=').ok_or_else(|| bad("missing `=`"))?;
    let name = name.trim();
    if name.is_empty() {
        return Err(bad("missing parameter name before `=`"));
    }
    let value: f64 = value.trim().parse().map_err(|_| bad(&format!("`{}` is not a number", value.trim())))?;
    if !value.is_finite() {
        return Err(bad("the value must be a finite number"));
    }
    Ok((name.to_string(), value))
}

/// Common output options.
#[derive(Debug, Clone, clap::Args)]
pub struct OutputArgs {
    /// Print one JSON object on stdout instead of the readable summary (SI units).
    #[arg(long)]
    pub json: bool,
    /// Write tables (CSV) and figures (SVG, PNG) into this folder (created if needed).
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
}
