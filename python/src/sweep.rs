//! `Model.sweep` (vectorised solves through the study engine, the GIL released) and `study`
//! (a RON study file's results table, as the CLI's `results.csv`).

use std::path::PathBuf;

use fem_core::{Dof, DofKind};
use fem_model::plugin::Plugin;
use fem_model::results::{Component, End};
use fem_model::study::design::AxisValue;
use fem_model::study::spec::DesignSpec;
use fem_model::study::{MAX_POINTS, Output, OutputKind, Points, Variable};
use fem_model::{Model, ModelError};
use follicle_model::Follicle;
use follicle_model::study_spec::OutputSpec;
use numpy::{AllowTypeChange, PyArray1, PyArrayLike1, PyUntypedArrayMethods};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

use crate::model::PyModel;
use crate::{bad_argument, to_py};

/// The values of one swept parameter: one value for every point, or an array.
pub(crate) enum Values {
    Scalar(f64),
    Array(Vec<f64>),
}

/// Reads the `NAME=values` keyword arguments of a sweep: numbers or 1-D array-likes.
pub(crate) fn read_values(kwargs: Option<&Bound<'_, PyDict>>) -> PyResult<Vec<(String, Values)>> {
    let mut out = Vec::new();
    for (k, v) in kwargs.into_iter().flat_map(|d| d.iter()) {
        let name: String = k.extract()?;
        let values = if let Ok(x) = v.extract::<f64>() {
            Values::Scalar(x)
        } else {
            let a: PyArrayLike1<'_, f64, AllowTypeChange> = v.extract().map_err(|_| {
                bad_argument(format!(
                    "sweep: `{name}` must be a number or a 1-D array of numbers (in the parameter's unit)"
                ))
            })?;
            if a.len() > MAX_POINTS {
                return Err(bad_argument(format!(
                    "sweep: `{name}` has {} values, over the limit of {MAX_POINTS} points; split the sweep",
                    a.len()
                )));
            }
            Values::Array(a.as_array().to_vec())
        };
        let finite = match &values {
            Values::Scalar(x) => x.is_finite(),
            Values::Array(a) => a.iter().all(|x| x.is_finite()),
        };
        if !finite {
            return Err(bad_argument(format!("sweep: `{name}` has a value that is not a finite number (NaN or ±inf)")));
        }
        out.push((name, values));
    }
    Ok(out)
}

/// The points of a sweep: zipped (equal lengths, numbers broadcast) or the Cartesian product
/// (first argument slowest), each as the swept values in argument order.
fn points(values: &[(String, Values)], grid: bool) -> PyResult<Vec<Vec<f64>>> {
    let arrays: Vec<&[f64]> = values
        .iter()
        .map(|(_, v)| match v {
            Values::Scalar(x) => std::slice::from_ref(x),
            Values::Array(a) => a.as_slice(),
        })
        .collect();
    if grid {
        let mut n: usize = 1;
        for a in &arrays {
            n = n.checked_mul(a.len()).filter(|&n| n <= MAX_POINTS).ok_or_else(|| {
                bad_argument(format!("sweep: the grid has more than {MAX_POINTS} points; use fewer values or split it"))
            })?;
        }
        let mut out = Vec::with_capacity(n);
        for k in 0..n {
            let mut rest = k;
            let mut p = vec![0.0; arrays.len()];
            for (j, a) in arrays.iter().enumerate().rev() {
                p[j] = a[rest % a.len()];
                rest /= a.len();
            }
            out.push(p);
        }
        return Ok(out);
    }
    let lengths: Vec<(&str, usize)> = values
        .iter()
        .filter_map(|(name, v)| match v {
            Values::Array(a) => Some((name.as_str(), a.len())),
            Values::Scalar(_) => None,
        })
        .collect();
    let n = lengths.first().map_or(1, |l| l.1);
    if let Some((name, len)) = lengths.iter().find(|l| l.1 != n) {
        return Err(bad_argument(format!(
            "sweep: `{}` has {n} values but `{name}` has {len}; zipped points need equal-length arrays \
             (or pass grid=True for every combination)",
            lengths[0].0
        )));
    }
    Ok((0..n)
        .map(|k| {
            values
                .iter()
                .map(|(_, v)| match v {
                    Values::Scalar(x) => *x,
                    Values::Array(a) => a[k],
                })
                .collect()
        })
        .collect())
}

fn dof_kind(text: &str) -> Option<DofKind> {
    match text {
        "Ux" => Some(DofKind::Ux),
        "Uy" => Some(DofKind::Uy),
        "Rz" => Some(DofKind::Rz),
        _ => None,
    }
}

const OUTPUT_FORMS: &str = "write \"NODE KIND\" for a DOF (e.g. \"W4 Uy\"), \"reaction NODE KIND\", \"force SPRING\", \
                            \"end ELEMENT From|To Axial|Shear|Moment\" or a parameter name";

/// Resolves one requested output: "W4 Uy" (DOF, m or rad), "reaction W1 Rz" (N or N·m),
/// "force k3" (spring tension, N), "end 1 From Moment" (N or N·m), or a parameter name.
fn output(model: &Model, text: &str) -> PyResult<Output> {
    let bad = |message: String| bad_argument(format!("sweep: outputs entry `{text}`: {message}"));
    let words: Vec<&str> = text.split_whitespace().collect();
    let dof = |node: &str, kind: &str| -> PyResult<Dof> {
        let kind = dof_kind(kind).ok_or_else(|| bad(format!("`{kind}` is not a DOF kind; use Ux, Uy or Rz")))?;
        let node = model.node(node, "outputs").map_err(to_py)?;
        let d = Dof::new(node, kind);
        match model.dof_map().index(d) {
            Some(_) => Ok(d),
            None => Err(to_py(fem_model::results::no_such_dof(model, d, "outputs"))),
        }
    };
    let element = |name: &str, spring: bool| -> PyResult<usize> {
        let ok = |e: &fem_model::model::ElementDef| !spring || e.is_spring();
        model.elements().iter().position(|e| e.name == name && ok(e)).ok_or_else(|| {
            let known: Vec<&str> = model.elements().iter().filter(|e| ok(e)).map(|e| e.name.as_str()).collect();
            bad(format!(
                "no such {} `{name}`; the model's: {}",
                if spring { "spring" } else { "element" },
                known.join(", ")
            ))
        })
    };
    let (unit, kind) = match words.as_slice() {
        ["force", name] => ("N".to_string(), OutputKind::SpringForce(element(name, true)?)),
        [node, kind] => {
            let d = dof(node, kind)?;
            (d.kind.unit().to_string(), OutputKind::Dof(d))
        }
        ["reaction", node, kind] => {
            let d = dof(node, kind)?;
            if !model.constraints().iter().any(|c| c.dof == d) {
                return Err(bad(format!("{} is not constrained, so it has no reaction", model.dof_name(d))));
            }
            ((if d.kind.is_rotation() { "N m" } else { "N" }).to_string(), OutputKind::Reaction(d))
        }
        ["end", name, end, component] => {
            let end = match *end {
                "From" => End::From,
                "To" => End::To,
                other => return Err(bad(format!("`{other}` is not an end; use From or To"))),
            };
            let component = match *component {
                "Axial" => Component::Axial,
                "Shear" => Component::Shear,
                "Moment" => Component::Moment,
                other => return Err(bad(format!("`{other}` is not a component; use Axial, Shear or Moment"))),
            };
            (component.unit().to_string(), OutputKind::EndForce(element(name, false)?, end, component))
        }
        [name] => {
            let i = model.parameters().index(name).ok_or_else(|| {
                bad(format!(
                    "unknown parameter `{name}`; {OUTPUT_FORMS}; the model's parameters: {}",
                    model.parameters().names().join(", ")
                ))
            })?;
            (model.parameters().list()[i].unit.clone(), OutputKind::Parameter(i))
        }
        _ => return Err(bad(OUTPUT_FORMS.to_string())),
    };
    Ok(Output { name: text.to_string(), unit, kind })
}

/// What a sweep computes, per point, in grid order.
struct Columns {
    vars: Vec<Vec<f64>>,
    outputs: Vec<Vec<f64>>,
    follicle: Option<(Vec<f64>, Vec<String>, Vec<i64>)>,
}

/// A table as a pandas DataFrame (when `as_frame` says so, or is None and pandas imports) or a
/// dict of NumPy arrays.
fn table<'py>(py: Python<'py>, columns: Bound<'py, PyDict>, as_frame: Option<bool>) -> PyResult<Bound<'py, PyAny>> {
    let pandas = match as_frame {
        Some(false) => None,
        Some(true) => Some(py.import("pandas")?),
        None => py.import("pandas").ok(),
    };
    match pandas {
        Some(pd) => pd.getattr("DataFrame")?.call1((columns,)),
        None => Ok(columns.into_any()),
    }
}

fn float_array<'py>(py: Python<'py>, v: Vec<f64>) -> Bound<'py, PyArray1<f64>> {
    PyArray1::from_vec(py, v)
}

fn str_array<'py>(py: Python<'py>, v: Vec<String>) -> PyResult<Bound<'py, PyAny>> {
    // A NumPy string array ("<U2"), not a list: `r["shape"] == "C"` works elementwise.
    py.import("numpy")?.call_method1("array", (PyList::new(py, v)?, "U"))
}

/// Runs `Model.sweep`; see the Python docstring in `follicle_fem/__init__.pyi`.
pub(crate) fn sweep<'py>(
    py: Python<'py>,
    m: &PyModel,
    values: Vec<(String, Values)>,
    grid: bool,
    outputs: Vec<String>,
    threads: Option<usize>,
    as_frame: Option<bool>,
) -> PyResult<Bound<'py, PyAny>> {
    let model: &Model = &m.model;
    let names: Vec<(String, f64)> = values.iter().map(|(n, _)| (n.clone(), 0.0)).collect();
    let indices: Vec<usize> = model.overrides(&names).map_err(to_py)?.iter().map(|p| p.0).collect();
    let base = m.resolved(&[])?;
    let outputs: Vec<Output> = outputs.iter().map(|o| output(model, o)).collect::<PyResult<_>>()?;
    let active = follicle_model::sections::follicle(model).is_some();
    let mut taken: Vec<&str> = names.iter().map(|n| n.0.as_str()).collect();
    if active {
        taken.extend(["r_rs", "shape", "sign_changes"]);
    }
    for o in &outputs {
        if taken.contains(&o.name.as_str()) {
            return Err(bad_argument(format!("sweep: the column `{}` would appear twice; ask for it once", o.name)));
        }
        taken.push(&o.name);
    }
    let rows: Vec<AxisValue> = points(&values, grid)?
        .into_iter()
        .map(|vars| AxisValue { overrides: indices.iter().copied().zip(vars.iter().copied()).collect(), vars })
        .collect();
    let params = model.parameters().list();
    let mut study = fem_model::study::Study::<Follicle> {
        name: "sweep".into(),
        description: String::new(),
        path: model.path().to_string(),
        model: model.clone(),
        variables: indices
            .iter()
            .map(|&i| Variable { name: params[i].name.clone(), unit: params[i].unit.clone() })
            .collect(),
        varied_params: indices.clone(),
        points: Points::rows(base, rows),
        max_points: MAX_POINTS as u64,
        design: DesignSpec::Grid,
        outputs,
        bounds: Vec::new(),
        figures: Vec::new(),
        ext: None,
        source_hash: 0,
        nonlinear: false,
    };
    let shape = if active { vec![(usize::MAX, OutputSpec::Shape)] } else { Vec::new() };
    study.ext = Some(Follicle::study(&study, shape, Vec::new(), Vec::new()).map_err(to_py)?);
    let n_vars = indices.len();
    let columns = py
        .detach(|| -> Result<Columns, ModelError> {
            let results = study.run(threads, false)?;
            let pts = &results.points;
            Ok(Columns {
                vars: (0..n_vars).map(|j| pts.iter().map(|p| p.vars[j]).collect()).collect(),
                outputs: (0..study.outputs.len()).map(|j| pts.iter().map(|p| p.outputs[j]).collect()).collect(),
                follicle: active.then(|| {
                    (
                        pts.iter().map(|p| p.ext.r_rs).collect(),
                        pts.iter().map(|p| p.ext.shape.to_string()).collect(),
                        pts.iter().map(|p| p.ext.sign_changes as i64).collect(),
                    )
                }),
            })
        })
        .map_err(to_py)?;
    let d = PyDict::new(py);
    for ((name, _), col) in names.iter().zip(columns.vars) {
        d.set_item(name, float_array(py, col))?;
    }
    if let Some((r, shapes, changes)) = columns.follicle {
        d.set_item("r_rs", float_array(py, r))?;
        d.set_item("shape", str_array(py, shapes)?)?;
        d.set_item("sign_changes", PyArray1::from_vec(py, changes))?;
    }
    for (o, col) in study.outputs.iter().zip(columns.outputs) {
        d.set_item(&o.name, float_array(py, col))?;
    }
    table(py, d, as_frame)
}

/// Runs a RON study file as `follicle study STUDY [--threads N] [--out OUT]` and returns its
/// results table: the columns of `results.csv` (same names, SI units in the names), numbers as
/// float64 arrays (`sign_changes` int64), `shape` as strings and `feasible` as booleans; a
/// pandas DataFrame when pandas is installed (or `as_frame=True`), else a dict of NumPy arrays.
/// With `out`, also writes `results.csv` and the study's figures there, as the CLI does.
#[pyfunction]
#[pyo3(signature = (path, threads = None, out = None, as_frame = None))]
pub fn study<'py>(
    py: Python<'py>,
    path: PathBuf,
    threads: Option<usize>,
    out: Option<PathBuf>,
    as_frame: Option<bool>,
) -> PyResult<Bound<'py, PyAny>> {
    let csv = py
        .detach(|| -> Result<Vec<u8>, ModelError> {
            let study = follicle_model::Study::from_file(&path)?;
            let results = study.run(threads, false)?;
            if let Some(dir) = &out {
                fem_model::cli::study::write_outputs(&results, dir)?;
            }
            Ok(results.csv())
        })
        .map_err(to_py)?;
    let text = String::from_utf8_lossy(&csv);
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap_or_default().split(',').collect();
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    let d = PyDict::new(py);
    for (j, name) in header.iter().enumerate() {
        let cells: Vec<&str> = rows.iter().map(|r| r.get(j).copied().unwrap_or_default()).collect();
        let numbers: Option<Vec<f64>> = cells.iter().map(|c| c.parse().ok()).collect();
        if *name == "sign_changes" || *name == "point" {
            let ints: Vec<i64> = cells.iter().map(|c| c.parse().unwrap_or(-1)).collect();
            d.set_item(*name, PyArray1::from_vec(py, ints))?;
        } else if let Some(v) = numbers {
            d.set_item(*name, float_array(py, v))?;
        } else if cells.iter().all(|c| *c == "true" || *c == "false") {
            let b: Vec<bool> = cells.iter().map(|c| *c == "true").collect();
            d.set_item(*name, PyArray1::from_vec(py, b))?;
        } else {
            d.set_item(*name, str_array(py, cells.iter().map(|c| c.to_string()).collect())?)?;
        }
    }
    table(py, d, as_frame)
}
