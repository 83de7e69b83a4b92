//! # follicle-model
//!
//! The whisker-follicle model of Luo, Bresee, Rudnicki & Hartmann, "Constraints on the
//! deformation of the vibrissa within the follicle", PLOS Comput Biol 2021, as a plugin of the
//! generic model layer [`fem_model`]: the model itself is data (`models/luo2021.ron`); this
//! crate adds what is the follicle's.
//!
//! - [`sections`]: the `follicle` and `follicles` sections of a model file (whisker and wall
//!   chains, landmarks).
//! - [`profile`]: u(x), f(x) and r(x) = u − f, r at the ring sinus, the C / S1 / S2 shape class.
//! - [`study`], [`study_spec`], [`figures`]: r-based study outputs, rules and the paper's figures.
//! - [`probe`]: r(x, t) in transient runs; [`paper`], [`reproduce`]: the paper's Results;
//!   [`relaxed`]: Fig 9A (the relaxed RS bound) and the search of the unstated geometry;
//!   [`receptors`]: mechanoreceptor rate models and PSTHs from transient runs (Fig 9B).
//! - [`entrance`]: the force and moment a shaft outside the follicle passes in at the entrance.
//! - [`Follicle`]: the [`fem_model::Plugin`] that ties them in; `follicle` is the generic
//!   command line with this plugin and `reproduce`.
//!
//! SI units internally (m, rad, N, Pa); µm, mm and degrees only in human-facing output, always
//! labelled.
//!
//! ```
//! use fem_model::{BcMethod, Model};
//! use follicle_model::{Follicle, profile::FollicleResult};
//! let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../models/luo2021.ron");
//! let model = Model::load::<Follicle>(path, None).unwrap();
//! let solution = model.solve(&[], BcMethod::Penalty).unwrap();
//! let result = FollicleResult::try_new(&model, &solution).unwrap();
//! assert!(result.r_rs > 0.0); // the whisker at the RS moves opposite to the deflection
//! ```

pub mod entrance;
pub mod figures;
pub mod paper;
pub mod plugin;
pub mod probe;
pub mod profile;
pub mod push_figure;
pub mod receptors;
pub mod relaxed;
pub mod reproduce;
pub mod sections;
pub mod space_figures;
pub mod study;
pub mod study_spec;

pub use fem_model::{BcMethod, Instance, Model, ModelError, ModelSolver, Solution};
pub use plugin::Follicle;

/// Loads a model file with the follicle sections (see [`Model::load`]).
pub fn load(path: impl AsRef<std::path::Path>) -> Result<Model, ModelError> {
    Model::load::<Follicle>(path, None)
}

/// A study with the follicle's items.
pub type Study = fem_model::study::Study<Follicle>;
/// The results of a follicle study.
pub type StudyResults<'s> = fem_model::study::StudyResults<'s, Follicle>;
/// One study point with the follicle record.
pub type PointResult = fem_model::study::PointResult<Follicle>;
