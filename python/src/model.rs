//! `load`, `loads` and the `Model` class: a validated model with the follicle sections, its
//! parameters and the overrides it carries; it pickles by its source text and overrides.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use fem_model::spec::ModelSpec;
use fem_model::{BcMethod, Model};
use follicle_model::Follicle;
use follicle_model::sections::FollicleSections;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyTuple};

use crate::solution::PySolution;
use crate::{bad_argument, to_py};

/// One parameter of a model: its value after the model's overrides, in its unit.
#[pyclass(name = "Parameter", module = "follicle_fem", frozen, get_all)]
#[derive(Debug, Clone)]
pub struct PyParameter {
    /// Name used in expressions and overrides.
    pub name: String,
    /// Value, in `unit` (SI unless the unit says otherwise).
    pub value: f64,
    /// Unit as written in the file ("N/m", "Pa", "deg", "-").
    pub unit: String,
    /// Where the value comes from (paper, assumption), as written in the file.
    pub source: String,
    /// The expression as written ("k_ext / (1 + k6_over_k5)" or a number).
    pub expression: String,
}

#[pymethods]
impl PyParameter {
    fn __repr__(&self) -> String {
        format!("Parameter(name={:?}, value={:e}, unit={:?})", self.name, self.value, self.unit)
    }
}

/// A validated model (the `follicle` command's view of a model file), with overrides.
#[pyclass(name = "Model", module = "follicle_fem", frozen)]
#[derive(Debug, Clone)]
pub struct PyModel {
    pub(crate) model: Arc<Model>,
    /// The model file's text, the path it is resolved against (absolute for files) and the load
    /// case: with the overrides, what a pickle carries.
    source: String,
    anchor: String,
    case: Option<String>,
    /// Overrides carried by this model (name, value), applied before a call's own.
    base: Vec<(String, f64)>,
}

/// Parses, resolves and validates model text; `anchor` labels errors and is the base of the
/// relative paths of `extends` and `Include` (what `Model::load` does after reading the file).
fn build(text: &str, anchor: &str, case: Option<&str>) -> Result<Model, fem_model::ModelError> {
    let path = Path::new(anchor);
    let spec: ModelSpec<FollicleSections> = fem_model::model::parse_ron(text, anchor, "Model")?;
    let mut spec = fem_model::compose::resolve_spec(spec, path)?;
    if let Some(case) = case {
        spec = fem_model::compose::apply_load_case(spec, case, path)?;
    }
    Model::from_spec_with::<Follicle>(spec, anchor)
}

/// Reads `NAME=value` keyword arguments: finite numbers, names the model defines (checked
/// where they are used, with the CLI's message).
pub(crate) fn read_overrides(kwargs: Option<&Bound<'_, PyDict>>) -> PyResult<Vec<(String, f64)>> {
    let mut out = Vec::new();
    for (k, v) in kwargs.into_iter().flat_map(|d| d.iter()) {
        let name: String = k.extract()?;
        let value: f64 = v.extract().map_err(|_| {
            bad_argument(format!(
                "override `{name}`: the value must be a number (in the parameter's unit), e.g. {name}=1e6"
            ))
        })?;
        out.push((name, value));
    }
    check_finite(&out)?;
    Ok(out)
}

fn check_finite(pairs: &[(String, f64)]) -> PyResult<()> {
    for (name, v) in pairs {
        if !v.is_finite() {
            return Err(to_py(fem_model::ModelError::BadOverride {
                text: format!("{name}={v}"),
                message: "the value must be a finite number".into(),
            }));
        }
    }
    Ok(())
}

/// `base` with `more` applied on top (a later value of a name replaces the earlier one).
fn merged(base: &[(String, f64)], more: &[(String, f64)]) -> Vec<(String, f64)> {
    let mut out = base.to_vec();
    for (name, v) in more {
        match out.iter_mut().find(|(n, _)| n == name) {
            Some(slot) => slot.1 = *v,
            None => out.push((name.clone(), *v)),
        }
    }
    out
}

pub(crate) fn parse_bc(bc: &str) -> PyResult<BcMethod> {
    match bc {
        "penalty" => Ok(BcMethod::Penalty),
        "elimination" => Ok(BcMethod::Elimination),
        other => Err(bad_argument(format!(
            "bc: `{other}` is not a constraint method; use \"penalty\" (the default) or \"elimination\""
        ))),
    }
}

impl PyModel {
    fn new(model: Model, source: String, anchor: String, case: Option<String>) -> Self {
        Self { model: Arc::new(model), source, anchor, case, base: Vec::new() }
    }

    /// The overrides of a call (`more`) on top of the model's own, resolved to indices.
    pub(crate) fn resolved(&self, more: &[(String, f64)]) -> PyResult<Vec<(usize, f64)>> {
        self.model.overrides(&merged(&self.base, more)).map_err(to_py)
    }

    /// Parameter values with the model's and the call's overrides (SI).
    pub(crate) fn values(&self, more: &[(String, f64)]) -> PyResult<Vec<f64>> {
        self.model.evaluate(&self.resolved(more)?).map_err(to_py)
    }
}

/// Loads a model file (RON) with the follicle sections, resolving `extends`, generators and
/// includes (relative to the file's folder); `case` applies one of its `load_cases`.
///
/// Raises `ModelError` with the `follicle` command's message (file, line:column, item).
#[pyfunction]
#[pyo3(signature = (path, case = None))]
pub fn load(path: PathBuf, case: Option<String>) -> PyResult<PyModel> {
    let model = Model::load::<Follicle>(&path, case.as_deref()).map_err(to_py)?;
    let source = fem_model::model::read_file(&path).map_err(to_py)?;
    let anchor = std::fs::canonicalize(&path).unwrap_or(path).display().to_string();
    Ok(PyModel::new(model, source, anchor, case))
}

/// Builds a model from RON text. `path` labels error messages and is the base of the
/// relative paths of `extends` and `Include` (default: `<string>` in the working folder).
#[pyfunction]
#[pyo3(signature = (text, path = "<string>".to_string(), case = None))]
pub fn loads(text: String, path: String, case: Option<String>) -> PyResult<PyModel> {
    let model = build(&text, &path, case.as_deref()).map_err(to_py)?;
    Ok(PyModel::new(model, text, path, case))
}

/// Rebuilds a pickled model (see `Model.__reduce__`).
#[pyfunction]
#[pyo3(name = "_from_state")]
pub fn from_state(source: String, anchor: String, case: Option<String>, base: Vec<(String, f64)>) -> PyResult<PyModel> {
    let model = build(&source, &anchor, case.as_deref()).map_err(to_py)?;
    let mut m = PyModel::new(model, source, anchor, case);
    check_finite(&base)?;
    m.model.overrides(&base).map_err(to_py)?;
    m.base = base;
    Ok(m)
}

#[pymethods]
impl PyModel {
    /// Model name (from the file).
    #[getter]
    fn name(&self) -> &str {
        &self.model.name
    }

    /// Description (from the file).
    #[getter]
    fn description(&self) -> &str {
        &self.model.description
    }

    /// The file the model was read from (as given), or the `path` label of `loads`.
    #[getter]
    fn path(&self) -> &str {
        self.model.path()
    }

    /// The load case applied, if any.
    #[getter]
    fn case(&self) -> Option<&str> {
        self.case.as_deref()
    }

    /// The overrides this model carries, {name: value} (see `with_overrides`).
    #[getter]
    fn overrides<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        for (k, v) in &self.base {
            d.set_item(k, v)?;
        }
        Ok(d)
    }

    /// Every parameter in file order, with its value after the model's overrides.
    #[getter]
    fn parameters(&self) -> PyResult<Vec<PyParameter>> {
        let values = self.values(&[])?;
        Ok(self
            .model
            .parameters()
            .list()
            .iter()
            .zip(values)
            .map(|(p, value)| PyParameter {
                name: p.name.clone(),
                value,
                unit: p.unit.clone(),
                source: p.source.clone(),
                expression: p.text.clone(),
            })
            .collect())
    }

    /// The parameter called `name`; raises `ModelError` listing the known names otherwise.
    fn parameter(&self, name: &str) -> PyResult<PyParameter> {
        let i = self.model.overrides(&[(name.to_string(), 0.0)]).map_err(to_py)?[0].0;
        Ok(self.parameters()?.swap_remove(i))
    }

    /// A copy of this model with parameter overrides (in each parameter's unit) applied before
    /// those of every later call; they are pickled with it.
    #[pyo3(signature = (**overrides))]
    fn with_overrides(&self, overrides: Option<&Bound<'_, PyDict>>) -> PyResult<Self> {
        let more = read_overrides(overrides)?;
        let base = merged(&self.base, &more);
        self.model.evaluate(&self.model.overrides(&base).map_err(to_py)?).map_err(to_py)?;
        Ok(Self { base, ..self.clone() })
    }

    /// DOF labels "NODE KIND" (e.g. "W1 Uy") in the model's equation order, as the CLI's
    /// `dof_table`.
    #[getter]
    fn dof_labels(&self) -> Vec<String> {
        let m = &self.model;
        m.dof_map().dofs().iter().map(|&d| m.dof_name(d)).collect()
    }

    /// Node names, in file order.
    #[getter]
    fn node_names(&self) -> Vec<String> {
        self.model.node_names().to_vec()
    }

    /// Element names, in file order.
    #[getter]
    fn element_names(&self) -> Vec<String> {
        self.model.elements().iter().map(|e| e.name.clone()).collect()
    }

    /// Whether the model has a `follicle` section (so r(x), r_rs and the shape are defined).
    #[getter]
    fn has_follicle(&self) -> bool {
        follicle_model::sections::follicle(&self.model).is_some()
    }

    /// Solves the static problem, as `follicle solve MODEL --bc BC --set NAME=VALUE ...`.
    ///
    /// `bc`: "penalty" (the model's β, the paper's method) or "elimination" (exact).
    /// Keyword arguments override parameters (in each parameter's unit), e.g. `k3=1e6` (N/m).
    #[pyo3(signature = (bc = "penalty", **overrides))]
    fn solve(&self, py: Python<'_>, bc: &str, overrides: Option<&Bound<'_, PyDict>>) -> PyResult<PySolution> {
        let method = parse_bc(bc)?;
        let more = read_overrides(overrides)?;
        let resolved = self.resolved(&more)?;
        let model = Arc::clone(&self.model);
        let solution = py.detach(|| model.solve(&resolved, method)).map_err(to_py)?;
        PySolution::try_new(Arc::clone(&self.model), solution, method)
    }

    /// Solves the model at many parameter points in parallel (the GIL released), through the
    /// study engine of `follicle study` (penalty constraints, the sweep solver).
    ///
    /// Keyword arguments give each swept parameter's values (numbers or 1-D arrays, in its unit):
    /// zipped point by point (equal lengths; a number is used at every point), or with
    /// `grid=True` their Cartesian product, the first argument varying slowest. `outputs` adds
    /// columns: "NODE KIND" (DOF, m or rad), "reaction NODE KIND" (N or N·m), "force SPRING" (N,
    /// tension positive), "end ELEMENT From|To Axial|Shear|Moment" (N or N·m) or a parameter
    /// name. Returns the swept values, `r_rs` (m), `shape` and `sign_changes` (follicle models)
    /// and the outputs: a pandas DataFrame when pandas is installed (or `as_frame=True`),
    /// else a dict of NumPy arrays.
    #[pyo3(signature = (grid = false, outputs = Vec::new(), threads = None, as_frame = None, **values))]
    fn sweep<'py>(
        &self,
        py: Python<'py>,
        grid: bool,
        outputs: Vec<String>,
        threads: Option<usize>,
        as_frame: Option<bool>,
        values: Option<&Bound<'py, PyDict>>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let values = crate::sweep::read_values(values)?;
        crate::sweep::sweep(py, self, values, grid, outputs, threads, as_frame)
    }

    /// The lowest `modes` natural frequencies and mode shapes, as `follicle modal --modes N`
    /// (constrained DOFs held at 0; the model needs mass). Keyword arguments override parameters.
    #[pyo3(signature = (modes = 6, **overrides))]
    fn modal(
        &self,
        py: Python<'_>,
        modes: usize,
        overrides: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<crate::dynamics::PyModal> {
        let values = self.values(&read_overrides(overrides)?)?;
        crate::dynamics::run_modal(py, self, modes, values)
    }

    /// Integrates from rest to `t_end` (s) with step `dt` (s), as `follicle transient --t-end T
    /// --dt DT [--hht ALPHA]`: Newmark average acceleration, or HHT-α with α ∈ [0, 1/3].
    /// Keyword arguments override parameters.
    #[pyo3(signature = (t_end, dt, hht = None, **overrides))]
    fn transient(
        &self,
        py: Python<'_>,
        t_end: f64,
        dt: f64,
        hht: Option<f64>,
        overrides: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<crate::dynamics::PyTransient> {
        let values = self.values(&read_overrides(overrides)?)?;
        crate::dynamics::run_transient(py, self, t_end, dt, hht, values)
    }

    fn __repr__(&self) -> String {
        format!(
            "Model(name={:?}, path={:?}, dofs={}, parameters={}, overrides={:?})",
            self.model.name,
            self.model.path(),
            self.model.dof_map().len(),
            self.model.parameters().len(),
            self.base
        )
    }

    /// Pickles by the model file's text, the (absolute) path it is resolved against, the load
    /// case and the overrides: a worker rebuilds the same model (files that it `extends` or
    /// includes are read again there, from the same paths).
    fn __reduce__<'py>(&self, py: Python<'py>) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyTuple>)> {
        let f = py.import("follicle_fem._native")?.getattr("_from_state")?;
        let args = (self.source.clone(), self.anchor.clone(), self.case.clone(), self.base.clone());
        Ok((f, args.into_pyobject(py)?))
    }
}
