//! # fem-model
//!
//! The generic model layer of the workspace: everything between a model file and a result,
//! for any beam-spring-mass model.
//!
//! - [`spec`]: the RON model format; [`expr`] and [`params`]: parameters and expressions;
//!   [`compose`]: `extends`, generators, includes and load cases.
//! - [`Model`]: the validated model, evaluated per parameter point; [`ModelSolver`]: repeated
//!   solves reusing the pattern and symbolic factorization ([`Model::solver`]), or for a sweep
//!   also the elements and the condensed stiffness that do not depend on the varied
//!   parameters ([`Model::sweep_solver`]).
//! - [`results`]: spring forces (tension positive), reactions, element end forces, DOF values.
//! - [`dynamics`]: modal and transient drivers; [`nonlinear`]: large-rotation statics
//!   (corotational Plane beams and bars, Newton–Raphson along a load path);
//!   [`nonlinear_dynamics`]: their transient (`transient --nonlinear`), contacts included.
//! - [`study`]: parameter studies (axes, outputs, rules, figures, shards).
//! - [`plot`], [`heatmap`], [`output`]: figures (SVG, PNG), atomic files and CSV.
//! - [`vtk`]: ParaView export (`.vtu` grids, `.pvd` time series).
//! - [`plugin`]: how a domain plugin (a domain model) adds model-file sections,
//!   study outputs, rules, figures and report lines.
//! - [`cli`]: the command line as a library; the `fem` binary is `cli::main::<NoPlugin>()`.
//!
//! SI units internally (m, rad, N, Pa); other units only in human-facing output, always
//! labelled.
//!
//! ```
//! use fem_model::{BcMethod, Model};
//! let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../models/examples/cantilever.ron");
//! let model = Model::from_file(path).unwrap();
//! let solution = model.solve(&[], BcMethod::Elimination).unwrap();
//! assert_eq!(solution.solution.displacements.len(), model.dof_map().len());
//! ```

pub mod calibrate;
pub mod cli;
pub mod compose;
pub mod contacts;
pub mod diagrams;
pub mod dynamics;
pub mod elements;
pub mod error;
pub mod expr;
pub mod heatmap;
pub mod io;
mod member_loads;
pub mod model;
pub mod nonlinear;
pub mod nonlinear_dynamics;
pub mod output;
pub mod params;
pub mod plot;
pub mod plugin;
pub mod results;
pub mod spec;
pub mod study;
pub mod units;
pub mod vtk;

pub use error::ModelError;
pub use model::{AnyElement, BcMethod, DynamicData, Instance, Model, ModelSolver, Solution};
pub use plugin::{NoPlugin, Plugin};
