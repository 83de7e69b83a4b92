//! The `follicle` command: the generic `fem` subcommands with the follicle plugin, and
//! `reproduce`.

use clap::Subcommand;
use follicle_model::Follicle;
use follicle_model::reproduce::ReproduceArgs;

/// The follicle's own subcommands.
#[derive(Debug, Subcommand)]
enum Extra {
    /// Run the paper's studies (Figs 5-8 and 9A), print paper vs ours and write every figure.
    Reproduce(ReproduceArgs),
    /// Search the unstated geometry (x_hb, x_cs; k1, k4) for settings that satisfy Figs 5, 7, 8
    /// and 9A together (runs models/studies/fig9-geometry.ron).
    Geometry(follicle_model::relaxed::GeometryArgs),
    /// Mechanoreceptor responses (rates, PSTHs) of a model with a `receptors` section under each
    /// of its stimulus conditions (a transient run each).
    Receptors(follicle_model::receptors::ReceptorsArgs),
}

fn main() -> std::process::ExitCode {
    fem_model::cli::main_with::<Follicle, Extra>(
        "follicle",
        "follicle: the whisker-follicle model of Luo et al. (2021) and other beam-and-spring models",
        |e| match e {
            Extra::Reproduce(args) => follicle_model::reproduce::run(&args),
            Extra::Geometry(args) => follicle_model::relaxed::run(&args),
            Extra::Receptors(args) => follicle_model::receptors::run(&args),
        },
    )
}
