//! The linear-algebra layer: factorizations of symmetric positive-definite matrices on a fixed
//! [`SparsePattern`](crate::SparsePattern), and the check that tells a usable factor from a
//! mechanism or from one too inaccurate to use. It knows matrices, not DOFs or analyses.
//!
//! - [`sparse`]: [`CholeskySolver`], the factor-solve-check front end over two backends;
//! - [`skyline`]: the profile LDLᵀ backend for banded systems ([`Skyline`]);
//! - [`dense`]: the small dense Cholesky of a condensation's Schur complement;
//! - [`mechanism`]: the mechanism check (start direction, scaled Rayleigh quotient, the
//!   threshold rule, [`mechanism_rows`], extreme stiffness ratios);
//! - [`compensated`]: residuals and Rayleigh quotients in twice the working precision, for the
//!   check's slow path and iterative refinement;
//! - [`extended`]: factor, refinement and check in double-double, for systems f64 cannot
//!   resolve (on the profile backend's structure).
//!
//! Within the layer, `sparse` uses the five others, `extended` uses `skyline`, `mechanism` and
//! `compensated`, `mechanism` uses `compensated`, and nothing uses `sparse`.

pub(crate) mod compensated;
pub(crate) mod dense;
pub(crate) mod extended;
pub(crate) mod mechanism;
pub(crate) mod skyline;
pub(crate) mod sparse;

pub use mechanism::{
    DENSE_DIAGNOSIS_LIMIT, FactorError, MIN_SCALED_EIGENVALUE, ROUNDING_MARGIN, STIFFNESS_RATIO_LIMIT, mechanism_rows,
};
pub use skyline::Skyline;
pub use sparse::CholeskySolver;
