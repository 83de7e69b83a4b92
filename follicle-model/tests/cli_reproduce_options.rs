//! `follicle reproduce` refuses options that one another would silently override.

use std::process::{Command, Stdio};

#[test]
fn models_and_studies_together_are_refused() {
    // --studies wins over --models, so giving both silently ignored --models; nothing is run.
    let out = Command::new(env!("CARGO_BIN_EXE_follicle"))
        .args(["reproduce", "--models", "nowhere-a", "--studies", "nowhere-b"])
        .stdin(Stdio::null())
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    // clap's usage error: exit 2, naming both options.
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains("--studies <DIR>") && err.contains("--models <DIR>"), "{err}");
}
