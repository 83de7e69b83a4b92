//! The result of `Model.solve`: the same quantities as `follicle solve --json`, SI units.

use std::sync::Arc;

use fem_model::output::SolveReport;
use fem_model::plugin::Plugin;
use fem_model::{BcMethod, Model, Solution, results};
use follicle_model::Follicle;
use follicle_model::profile::FollicleResult;
use numpy::{PyArray1, PyArrayMethods};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

use crate::{bad_argument, to_py};

/// A solved model at one parameter point (SI: m, rad, N, N·m).
#[pyclass(name = "Solution", module = "follicle_fem", frozen)]
#[derive(Debug, Clone)]
pub struct PySolution {
    model: Arc<Model>,
    solution: Solution,
    bc: BcMethod,
    follicle: Option<FollicleResult>,
}

impl PySolution {
    pub(crate) fn try_new(model: Arc<Model>, solution: Solution, bc: BcMethod) -> PyResult<Self> {
        let follicle = match follicle_model::sections::follicle(&model) {
            Some(_) => Some(FollicleResult::try_new(&model, &solution).map_err(to_py)?),
            None => None,
        };
        Ok(Self { model, solution, bc, follicle })
    }

    fn follicle(&self) -> Option<&FollicleResult> {
        self.follicle.as_ref()
    }
}

fn array<'py>(py: Python<'py>, v: &[f64]) -> Bound<'py, PyArray1<f64>> {
    let a = PyArray1::from_slice(py, v);
    // Results are values, not buffers to write into.
    a.readwrite().make_nonwriteable();
    a
}

#[pymethods]
impl PySolution {
    /// DOF values in the model's equation order (`dof_labels`), in m (Ux, Uy) and rad (Rz).
    #[getter]
    fn dofs<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        array(py, &self.solution.solution.displacements)
    }

    /// DOF labels "NODE KIND" (e.g. "W1 Uy"), the order of `dofs`.
    #[getter]
    fn dof_labels(&self) -> Vec<String> {
        let m = &self.model;
        m.dof_map().dofs().iter().map(|&d| m.dof_name(d)).collect()
    }

    /// The unit of each entry of `dofs`: "m" or "rad".
    #[getter]
    fn dof_units(&self) -> Vec<&'static str> {
        self.model.dof_map().dofs().iter().map(|d| d.kind.unit()).collect()
    }

    /// The value of one DOF by label ("W4 Uy"), in m or rad.
    fn dof(&self, label: &str) -> PyResult<f64> {
        let labels = self.dof_labels();
        match labels.iter().position(|l| l == label) {
            Some(i) => Ok(self.solution.solution.displacements[i]),
            None => Err(bad_argument(format!("no DOF labelled `{label}`; the model's DOFs: {}", labels.join(", ")))),
        }
    }

    /// Constraint method used: "penalty" or "elimination".
    #[getter]
    fn bc(&self) -> &'static str {
        match self.bc {
            BcMethod::Penalty => "penalty",
            BcMethod::Elimination => "elimination",
        }
    }

    /// Penalty stiffness β used, in N/m (N·m/rad for rotations): the model's `penalty` or the
    /// default one (1e8 × the largest diagonal entry of K); None with elimination.
    #[getter]
    fn penalty_beta(&self) -> Option<f64> {
        if self.bc == BcMethod::Penalty { self.model.penalty_used(&self.solution.instance).ok() } else { None }
    }

    /// Parameter values of this solve (after all overrides), {name: value in its unit}.
    #[getter]
    fn parameters<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        for (p, v) in self.model.parameters().list().iter().zip(&self.solution.instance.parameters) {
            d.set_item(&p.name, v)?;
        }
        Ok(d)
    }

    /// Reactions at the constrained DOFs, in constraint order: dicts with `dof` ("NODE KIND"),
    /// `prescribed` (m or rad), `value` (N or N·m, applied by the constraint) and `unit`.
    #[getter]
    fn reactions<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        let list = PyList::empty(py);
        for r in results::reactions(&self.model, &self.solution) {
            let d = PyDict::new(py);
            d.set_item("dof", r.dof)?;
            d.set_item("prescribed", r.prescribed)?;
            d.set_item("value", r.value)?;
            d.set_item("unit", r.unit)?;
            list.append(d)?;
        }
        Ok(list)
    }

    /// Spring forces, in element order: dicts with `name`, `stiffness` (N/m), `elongation`
    /// (u_to − u_from, m) and `force` (k·elongation, N, tension positive).
    #[getter]
    fn spring_forces<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        let list = PyList::empty(py);
        for f in results::spring_forces(&self.model, &self.solution) {
            let d = PyDict::new(py);
            d.set_item("name", f.name)?;
            d.set_item("stiffness", f.stiffness)?;
            d.set_item("elongation", f.elongation)?;
            d.set_item("force", f.force)?;
            list.append(d)?;
        }
        Ok(list)
    }

    /// End forces of every element in its local frame (what the nodes apply to it, K_e·u_e):
    /// dicts with `name` and `axial`, `shear` (N), `moment` (N·m), each a (from, to) pair.
    #[getter]
    fn end_forces<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        let list = PyList::empty(py);
        for f in results::all_end_forces(&self.model, &self.solution) {
            let d = PyDict::new(py);
            d.set_item("name", f.name)?;
            d.set_item("axial", (f.axial[0], f.axial[1]))?;
            d.set_item("shear", (f.shear[0], f.shear[1]))?;
            d.set_item("moment", (f.moment[0], f.moment[1]))?;
            list.append(d)?;
        }
        Ok(list)
    }

    /// r(RS) = u − f at the ring sinus, in m (positive: the whisker moves opposite to the
    /// deflection); None for a model without a `follicle` section.
    #[getter]
    fn r_rs(&self) -> Option<f64> {
        self.follicle().map(|f| f.r_rs)
    }

    /// Depth of the ring sinus from the follicle base, in m (None without a follicle).
    #[getter]
    fn x_rs(&self) -> Option<f64> {
        self.follicle().map(|f| f.x_rs)
    }

    /// Shape class of r(x): "C", "S1" or "S2" (None without a follicle).
    #[getter]
    fn shape(&self) -> Option<String> {
        self.follicle().map(|f| f.shape.to_string())
    }

    /// Sign changes of r(x) on [0, 0.95 L) (None without a follicle).
    #[getter]
    fn sign_changes(&self) -> Option<usize> {
        self.follicle().map(|f| f.sign_changes)
    }

    /// Landmark depths from the follicle base, {name: m} (None without a follicle).
    #[getter]
    fn landmarks<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyDict>>> {
        let Some(f) = self.follicle() else { return Ok(None) };
        let d = PyDict::new(py);
        for (name, x) in &f.landmarks {
            d.set_item(name, x)?;
        }
        Ok(Some(d))
    }

    /// In a Space model, r at the RS as the transverse vector it is: `direction` ψ (rad, the
    /// deflection's direction about x from +y), `r_rs_across` (m, along (0, −sin ψ, cos ψ)),
    /// `r_rs_magnitude` (m), `r_rs_angle` (rad about x from +y toward +z, in (−π, π]) and
    /// `r_across` (m, r across ψ at the profile depths `profile["x"]`), as `follicle solve
    /// --json`'s `transverse`. None in Line and Plane models and without a follicle.
    #[getter]
    fn transverse<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyDict>>> {
        let Some(t) = self.follicle().and_then(|f| f.transverse.as_ref()) else { return Ok(None) };
        let d = PyDict::new(py);
        d.set_item("direction", t.direction)?;
        d.set_item("r_rs_across", t.r_rs_across)?;
        d.set_item("r_rs_magnitude", t.r_rs_magnitude)?;
        d.set_item("r_rs_angle", t.r_rs_angle)?;
        d.set_item("r_across", array(py, &t.r_across))?;
        Ok(Some(d))
    }

    /// The sampled profile over the follicle as NumPy arrays, all in m: `x` (depth from the
    /// base), `u` (whisker), `f` (follicle wall) and `r` = u − f (None without a follicle).
    #[getter]
    fn profile<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyDict>>> {
        let Some(f) = self.follicle() else { return Ok(None) };
        let d = PyDict::new(py);
        let p = &f.profile;
        d.set_item("x", array(py, &p.x))?;
        d.set_item("u", array(py, &p.u))?;
        d.set_item("f", array(py, &p.f))?;
        d.set_item("r", array(py, &p.r))?;
        Ok(Some(d))
    }

    /// The JSON report of `follicle solve --json` for this solve (one line, SI units).
    fn to_json(&self) -> PyResult<String> {
        let mut report = SolveReport::new(&self.model, &self.solution, self.bc);
        report.extras = Follicle::solve_extras(&self.model, &self.solution).map_err(to_py)?.json;
        serde_json::to_string(&report).map_err(|e| bad_argument(format!("cannot write the report: {e}")))
    }

    fn __repr__(&self) -> String {
        let follicle =
            self.follicle().map(|f| format!(", r_rs={:+.4e} m, shape={}", f.r_rs, f.shape)).unwrap_or_default();
        format!("Solution(model={:?}, dofs={}{follicle})", self.model.name, self.model.dof_map().len())
    }
}
