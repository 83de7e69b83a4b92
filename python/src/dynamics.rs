//! `Model.modal` and `Model.transient`: the CLI's `modal` and `transient` drivers, results as
//! NumPy arrays.

use std::sync::Arc;

use fem_core::Integrator;
use fem_model::Model;
use fem_model::dynamics::{Transient, TransientSettings, modal};
use follicle_model::probe::FollicleProbe;
use follicle_model::profile::profile_depths_into;
use numpy::{AllowTypeChange, PyArray1, PyArray2, PyArrayLike1, PyArrayMethods};
use pyo3::prelude::*;

use crate::model::PyModel;
use crate::{bad_argument, to_py};

/// A row-major `rows × cols` array from a flat vector.
fn matrix<'py>(py: Python<'py>, flat: Vec<f64>, rows: usize, cols: usize) -> PyResult<Bound<'py, PyArray2<f64>>> {
    PyArray1::from_vec(py, flat).reshape([rows, cols])
}

/// Natural frequencies and mode shapes (as `follicle modal --json`), SI units.
#[pyclass(name = "Modal", module = "follicle_fem", frozen)]
#[derive(Debug, Clone)]
pub struct PyModal {
    frequencies_hz: Vec<f64>,
    eigenvalues: Vec<f64>,
    shapes: Vec<Vec<f64>>,
    dof_labels: Vec<String>,
    massless: Vec<String>,
}

#[pymethods]
impl PyModal {
    /// Natural frequencies f = ω/2π, in Hz, ascending (0 for a rigid-body mode).
    #[getter]
    fn frequencies<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, &self.frequencies_hz)
    }

    /// Angular frequencies ω, in rad/s.
    #[getter]
    fn omega<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        let w: Vec<f64> = self.eigenvalues.iter().map(|w2| w2.sqrt()).collect();
        PyArray1::from_vec(py, w)
    }

    /// Mode shapes, shape (modes, DOFs), one row per mode in `dof_labels` order, M-orthonormal
    /// (φᵀMφ = 1: m/√kg for translations); constrained DOFs are 0; the largest entry of each
    /// mode is positive.
    #[getter]
    fn shapes<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let cols = self.dof_labels.len();
        matrix(py, self.shapes.concat(), self.shapes.len(), cols)
    }

    /// DOF labels "NODE KIND" of the shape columns.
    #[getter]
    fn dof_labels(&self) -> Vec<String> {
        self.dof_labels.clone()
    }

    /// DOFs without mass, condensed out statically ("NODE KIND").
    #[getter]
    fn massless(&self) -> Vec<String> {
        self.massless.clone()
    }

    fn __repr__(&self) -> String {
        format!("Modal(frequencies_hz={:?})", self.frequencies_hz)
    }
}

fn labels(model: &Model) -> Vec<String> {
    model.dof_map().dofs().iter().map(|&d| model.dof_name(d)).collect()
}

/// Runs `follicle modal` on `m` with `overrides` (the GIL released).
pub(crate) fn run_modal(py: Python<'_>, m: &PyModel, modes: usize, values: Vec<f64>) -> PyResult<PyModal> {
    let model = Arc::clone(&m.model);
    let (_, result) = py.detach(|| modal(&model, &values, modes)).map_err(to_py)?;
    let dofs = model.dof_map().dofs();
    Ok(PyModal {
        frequencies_hz: result.frequencies_hz,
        eigenvalues: result.eigenvalues,
        shapes: result.shapes,
        dof_labels: labels(&model),
        massless: result.massless.iter().map(|&i| model.dof_name(dofs[i])).collect(),
    })
}

/// A transient run (as `follicle transient`): every step's state, SI units.
#[pyclass(name = "Transient", module = "follicle_fem", frozen)]
#[derive(Debug, Clone)]
pub struct PyTransient {
    t: Vec<f64>,
    /// Displacements, row-major (steps + 1) × DOFs.
    u: Vec<f64>,
    dof_labels: Vec<String>,
    probe: Option<FollicleProbe>,
}

impl PyTransient {
    fn rows(&self) -> impl Iterator<Item = &[f64]> {
        self.u.chunks(self.dof_labels.len().max(1))
    }

    fn probe(&self) -> PyResult<&FollicleProbe> {
        self.probe.as_ref().ok_or_else(|| {
            bad_argument(
                "the model has no `follicle` section, so r(x, t) is not defined; add one naming the whisker and wall \
                 nodes"
                    .into(),
            )
        })
    }
}

#[pymethods]
impl PyTransient {
    /// Times t_k = k·dt, in s (t_0 = 0).
    #[getter]
    fn t<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, &self.t)
    }

    /// Displacements, shape (times, DOFs), in m and rad, columns in `dof_labels` order.
    #[getter]
    fn u<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        matrix(py, self.u.clone(), self.t.len(), self.dof_labels.len())
    }

    /// DOF labels "NODE KIND" of the columns of `u`.
    #[getter]
    fn dof_labels(&self) -> Vec<String> {
        self.dof_labels.clone()
    }

    /// r(RS, t) at the ring sinus, in m, one value per time (None without a follicle).
    #[getter]
    fn r_rs<'py>(&self, py: Python<'py>) -> Option<Bound<'py, PyArray1<f64>>> {
        let p = self.probe.as_ref()?;
        let r: Vec<f64> = self.rows().map(|u| p.r(u, p.x_rs).unwrap_or(f64::NAN)).collect();
        Some(PyArray1::from_vec(py, r))
    }

    /// Depth of the ring sinus, in m (None without a follicle).
    #[getter]
    fn x_rs(&self) -> Option<f64> {
        self.probe.as_ref().map(|p| p.x_rs)
    }

    /// The default depths of `r()`: the profile samples from the follicle base to the
    /// entrance, in m (as `Solution.profile["x"]`).
    #[getter]
    fn depths<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let (x0, x1) = self.probe()?.span();
        let mut x = Vec::new();
        profile_depths_into(x0, x1, &mut x);
        Ok(PyArray1::from_vec(py, x))
    }

    /// r(x, t) = u − f, in m: shape (times, depths), at the depths `x` (m from the follicle base,
    /// inside the whisker chain; default `depths`). The GIL is released while it is computed.
    #[pyo3(signature = (x = None))]
    fn r<'py>(
        &self,
        py: Python<'py>,
        x: Option<PyArrayLike1<'py, f64, AllowTypeChange>>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let p = self.probe()?;
        let xs: Vec<f64> = match x {
            Some(a) => a.as_array().to_vec(),
            None => {
                let (x0, x1) = p.span();
                let mut x = Vec::new();
                profile_depths_into(x0, x1, &mut x);
                x
            }
        };
        let (x0, x1) = p.span();
        if let Some(bad) = xs.iter().find(|x| !(x0..=x1).contains(*x)) {
            return Err(bad_argument(format!(
                "r(x): depth {bad} m lies outside the whisker chain [{x0} m, {x1} m]; give depths inside the follicle"
            )));
        }
        let n = xs.len();
        let flat = py.detach(|| {
            let mut out = Vec::with_capacity(self.t.len() * n);
            for u in self.rows() {
                out.extend(xs.iter().map(|&x| p.r(u, x).unwrap_or(f64::NAN)));
            }
            out
        });
        matrix(py, flat, self.t.len(), n)
    }

    fn __repr__(&self) -> String {
        format!("Transient(steps={}, dofs={})", self.t.len().saturating_sub(1), self.dof_labels.len())
    }
}

/// Runs `follicle transient` on `m` (the GIL released).
pub(crate) fn run_transient(
    py: Python<'_>,
    m: &PyModel,
    t_end: f64,
    dt: f64,
    hht: Option<f64>,
    values: Vec<f64>,
) -> PyResult<PyTransient> {
    let integrator = match hht {
        None => Integrator::AverageAcceleration,
        Some(alpha) => Integrator::Hht { alpha },
    };
    let settings = TransientSettings { dt, t_end, integrator };
    let model = Arc::clone(&m.model);
    let (result, probe) = py
        .detach(|| {
            let result = Transient::try_new(&model, &values, settings)?.run()?;
            let probe = match follicle_model::sections::follicle(&model) {
                Some(_) => Some(FollicleProbe::try_new(&model, &result.instance)?),
                None => None,
            };
            Ok::<_, fem_model::ModelError>((result, probe))
        })
        .map_err(to_py)?;
    Ok(PyTransient { u: result.u.concat(), t: result.t, dof_labels: labels(&model), probe })
}
