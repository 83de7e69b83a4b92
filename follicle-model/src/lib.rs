//! # follicle-model
//!
//! The whisker-follicle model of Luo, Bresee, Rudnicki & Hartmann, "Constraints on the
//! deformation of the vibrissa within the follicle", PLOS Comput Biol 2021, declared as data
//! (`models/luo2021.ron`) and solved with [`fem_core`] and [`fem_elements`].
//!
//! - [`spec`]: the RON model format; [`Model`]: the validated model, evaluated per parameter
//!   point; [`ModelSolver`]: repeated solves reusing the pattern and symbolic factorization
//!   ([`Model::solver`]), or for a sweep over a few parameters also the elements and the
//!   condensed stiffness that do not depend on them ([`Model::sweep_solver`]).
//! - [`profile`]: absolute u(x), wall f(x) and relative r(x) = u − f profiles, r at the ring
//!   sinus, spring forces, and the C / S1 / S2 shape class.
//! - [`plot`]: figures (SVG and PNG) with the follicle landmarks marked.
//!
//! SI units internally (m, rad, N, Pa); µm, mm and degrees only in human-facing output, always
//! labelled.
//!
//! ```
//! use follicle_model::{BcMethod, Model};
//! let model = Model::from_file(concat!(env!("CARGO_MANIFEST_DIR"), "/../models/luo2021.ron")).unwrap();
//! let solution = model.solve(&[], BcMethod::Penalty).unwrap();
//! let result = follicle_model::profile::FollicleResult::try_new(&model, &solution).unwrap();
//! assert!(result.r_rs > 0.0); // the whisker at the RS moves opposite to the deflection
//! ```

pub mod cli;
pub mod compose;
pub mod dynamics;
pub mod error;
pub mod expr;
pub mod heatmap;
pub mod model;
pub mod output;
pub mod params;
pub mod plot;
pub mod profile;
pub mod spec;
pub mod study;

pub use error::ModelError;
pub use model::{AnyElement, BcMethod, DynamicData, Instance, Model, ModelSolver, Solution};
