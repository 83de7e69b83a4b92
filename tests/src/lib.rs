//! Shared helpers for the cross-crate integration tests.

use std::path::PathBuf;

/// Path of a file under the repository's `models/` folder.
pub fn model_path(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..").join("models").join(name)
}

/// Relative difference |a − b| / |b|.
pub fn rel_diff(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

/// The repository's `models/studies/` folder.
pub fn default_studies_dir() -> PathBuf {
    model_path("studies")
}
