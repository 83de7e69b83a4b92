//! # follicle-fem-python
//!
//! The Python package `follicle_fem` (its native part, `follicle_fem._native`): PyO3 bindings of
//! the generic model layer [`fem_model`] with the follicle plugin [`follicle_model`]. Nothing
//! here re-implements a solve: every call goes to the same functions as the `follicle` command,
//! so results and error messages are the command's.
//!
//! - [`model`]: `load`, `loads`, `Model` (parameters, overrides, pickling), `Model.solve`.
//! - [`solution`]: the result of a solve (DOFs, reactions, spring and end forces, r(x)).
//! - [`sweep`]: `Model.sweep` (zipped or grid points, the study engine, the GIL released) and
//!   `study` (a RON study file's results table).
//! - [`dynamics`]: `Model.modal` and `Model.transient`.
//!
//! SI units throughout (m, rad, N, N·m, Pa, s, Hz).

use pyo3::prelude::*;

pub mod dynamics;
pub mod model;
pub mod solution;
pub mod sweep;

pyo3::create_exception!(
    follicle_fem,
    ModelError,
    pyo3::exceptions::PyValueError,
    "A model, study or option error, with the command line's located message (file, line:column, \
     element, parameter, option) and how to fix it."
);

/// The Python exception for a model-layer error: the message is the CLI's (without `error: `).
pub(crate) fn to_py(e: fem_model::ModelError) -> PyErr {
    ModelError::new_err(e.to_string())
}

/// A [`ModelError`] with a message of this package's own (an argument the CLI has no flag for).
pub(crate) fn bad_argument(message: String) -> PyErr {
    ModelError::new_err(message)
}

#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("ModelError", m.py().get_type::<ModelError>())?;
    m.add_class::<model::PyModel>()?;
    m.add_class::<model::PyParameter>()?;
    m.add_class::<solution::PySolution>()?;
    m.add_class::<dynamics::PyModal>()?;
    m.add_class::<dynamics::PyTransient>()?;
    m.add_function(wrap_pyfunction!(model::load, m)?)?;
    m.add_function(wrap_pyfunction!(model::loads, m)?)?;
    m.add_function(wrap_pyfunction!(model::from_state, m)?)?;
    m.add_function(wrap_pyfunction!(sweep::study, m)?)?;
    Ok(())
}
