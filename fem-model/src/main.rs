//! The `fem` command: solve, study, modal, transient and merge for any model.

fn main() -> std::process::ExitCode {
    fem_model::cli::main::<fem_model::NoPlugin>()
}
