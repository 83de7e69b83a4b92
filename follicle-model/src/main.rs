//! The `follicle` command: the generic `fem` subcommands with the follicle plugin, and
//! `reproduce`.

use clap::Subcommand;
use follicle_model::Follicle;
use follicle_model::reproduce::ReproduceArgs;

/// The follicle's own subcommands.
#[derive(Debug, Subcommand)]
enum Extra {
    /// Run the paper's studies (Figs 5-8), print paper vs ours and write every figure.
    Reproduce(ReproduceArgs),
}

fn main() -> std::process::ExitCode {
    fem_model::cli::main_with::<Follicle, Extra>(
        "follicle",
        "follicle: the whisker-follicle model of Luo et al. (2021) and other beam-and-spring models",
        |e| match e {
            Extra::Reproduce(args) => follicle_model::reproduce::run(&args),
        },
    )
}
