//! The command line as a library: `fem` is [`main::<NoPlugin>`](main), and a plugin's command
//! is the same with its plugin and extra subcommands ([`main_with`]).

use std::io::Write as _;
use std::path::PathBuf;

use clap::{FromArgMatches, Parser, Subcommand};

use crate::error::ModelError;
use crate::plugin::Plugin;

pub mod calibrate;
pub mod explore;
pub mod merge;
pub mod modal;
pub mod solve;
pub mod study;
pub mod transient;

/// The generic subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Solve a model statically: DOF values, spring forces, reactions, end forces.
    Solve(solve::SolveArgs),
    /// Run a parameter study (RON): the grid in parallel, results.csv and its figures.
    Study(study::StudyArgs),
    /// Join the outputs of `study --shard I/N` runs into one results.csv.
    Merge(merge::MergeArgs),
    /// Natural frequencies and mode shapes (K φ = ω² M φ, constraints eliminated).
    Modal(modal::ModalArgs),
    /// Time integration (Newmark or HHT-α) under the model's time-varying loads and motions.
    Transient(transient::TransientArgs),
    /// A local web page (127.0.0.1) with a slider per parameter, re-solving as a slider moves.
    Explore(explore::ExploreArgs),
    /// Fit parameters to target values of outputs (RON): the fit, its uncertainty, residuals.
    Calibrate(calibrate::CalibrateArgs),
}

/// The `fem` command line.
#[derive(Debug, Parser)]
#[command(name = "fem", version, about = "fem: solve, study, modal and transient analysis of beam-spring-mass models (RON files)", long_about = None)]
pub struct Cli {
    /// What to run.
    #[command(subcommand)]
    pub command: Command,
}

/// Runs a generic subcommand with plugin `P`.
pub fn run<P: Plugin>(command: Command) -> Result<(), ModelError> {
    match command {
        Command::Solve(args) => solve::run::<P>(&args),
        Command::Study(args) => study::run::<P>(&args),
        Command::Merge(args) => merge::run(&args),
        Command::Modal(args) => modal::run::<P>(&args),
        Command::Transient(args) => transient::run::<P>(&args),
        Command::Explore(args) => explore::run::<P>(&args),
        Command::Calibrate(args) => calibrate::run::<P>(&args),
    }
}

/// The `fem` program: parses the command line, runs it, reports errors on stderr with a
/// non-zero exit.
pub fn main<P: Plugin>() -> std::process::ExitCode {
    let cli = Cli::parse();
    exit(run::<P>(cli.command))
}

/// A plugin's program: the generic subcommands plus the plugin's own `E` (a clap
/// `Subcommand` enum), under the name and description given.
pub fn main_with<P: Plugin, E: Subcommand>(
    name: &'static str,
    about: &'static str,
    run_extra: impl FnOnce(E) -> Result<(), ModelError>,
) -> std::process::ExitCode {
    #[derive(Debug)]
    enum Either<E> {
        Generic(Command),
        Extra(E),
    }
    let cmd = clap::Command::new(name).version(env!("CARGO_PKG_VERSION")).about(about).subcommand_required(true);
    let cmd = E::augment_subcommands(Command::augment_subcommands(cmd));
    let matches = cmd.get_matches();
    let parsed = match Command::from_arg_matches(&matches) {
        Ok(c) => Either::Generic(c),
        Err(_) => match E::from_arg_matches(&matches) {
            Ok(e) => Either::Extra(e),
            Err(e) => e.exit(),
        },
    };
    exit(match parsed {
        Either::Generic(c) => run::<P>(c),
        Either::Extra(e) => run_extra(e),
    })
}

fn exit(result: Result<(), ModelError>) -> std::process::ExitCode {
    match result {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            // stderr may be closed too; there is nowhere left to report that.
            let _ = writeln!(std::io::stderr(), "error: {e}");
            std::process::ExitCode::FAILURE
        }
    }
}

/// Writes `text` to stdout; a closed pipe or a full disk is an error, not a panic.
pub fn print(text: &str) -> Result<(), ModelError> {
    let mut out = std::io::stdout().lock();
    out.write_all(text.as_bytes())
        .and_then(|()| out.flush())
        .map_err(|source| ModelError::Io { path: PathBuf::from("<stdout>"), source })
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

/// Every `--set NAME=VALUE` of `set` parsed ([`parse_override`]); a parameter set twice is
/// refused rather than letting the last value win unnoticed.
pub fn parse_overrides(set: &[String]) -> Result<Vec<(String, f64)>, ModelError> {
    let mut pairs: Vec<(String, f64)> = Vec::with_capacity(set.len());
    for (i, text) in set.iter().enumerate() {
        let (name, value) = parse_override(text)?;
        if let Some(j) = pairs.iter().position(|(n, _)| *n == name) {
            return Err(ModelError::RepeatedOverride { name, first: set[j].clone(), second: set[i].clone() });
        }
        pairs.push((name, value));
    }
    Ok(pairs)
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
    /// Also write ParaView / VTK files (`.vtu` grids, `.pvd` time series) into the `--out`
    /// folder: the undeformed and deformed model with nodal displacements and element end forces.
    #[arg(long, requires = "out")]
    pub vtk: bool,
}
