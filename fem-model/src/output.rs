//! Writing results: atomic file writes, CSV tables and the JSON report of a solve.

use std::io::Write;
use std::path::{Path, PathBuf};

use serde::Serialize;

use crate::error::ModelError;
use crate::model::{BcMethod, Model, Solution};
use crate::results::{
    EndForces, MemberForces, REPORT_STATIONS, Reaction, SpringForce, all_end_forces, all_member_forces, reactions,
    spring_forces,
};

fn io_error(path: &Path) -> impl FnOnce(std::io::Error) -> ModelError + '_ {
    move |source| ModelError::Io { path: path.to_path_buf(), source }
}

/// Creates `dir` (and parents) if needed; an existing file there is refused (`--out` and the
/// folders inside it are folders).
pub fn ensure_dir(dir: &Path) -> Result<(), ModelError> {
    if dir.exists() && !dir.is_dir() {
        return Err(ModelError::Io {
            path: dir.to_path_buf(),
            source: std::io::Error::other("exists and is not a folder; give --out a new or existing folder"),
        });
    }
    std::fs::create_dir_all(dir).map_err(io_error(dir))
}

/// Temporary files being written: removed if the process is interrupted.
static IN_PROGRESS: std::sync::Mutex<Vec<PathBuf>> = std::sync::Mutex::new(Vec::new());

/// A temporary file `<path>.tmp-<pid>` next to `path`, registered while it lives so that an
/// interrupted process (SIGINT, SIGTERM or SIGHUP) removes it before it exits (with status
/// 130): an interrupted run leaves no partial file behind, under any name.
#[derive(Debug)]
pub struct TempPath(PathBuf);

impl TempPath {
    /// The temporary path for `path`, registered (nothing is created yet).
    pub fn new(path: &Path) -> Self {
        static HANDLER: std::sync::Once = std::sync::Once::new();
        HANDLER.call_once(|| {
            // Another handler (a library user's) takes precedence: then only this is lost.
            let _ = ctrlc::set_handler(|| {
                let list = IN_PROGRESS.lock().unwrap_or_else(|e| e.into_inner());
                for p in list.iter() {
                    let _ = std::fs::remove_file(p);
                }
                std::process::exit(130);
            });
        });
        let mut name = path.file_name().map(|n| n.to_os_string()).unwrap_or_default();
        name.push(format!(".tmp-{}", std::process::id()));
        let tmp = path.with_file_name(name);
        IN_PROGRESS.lock().unwrap_or_else(|e| e.into_inner()).push(tmp.clone());
        TempPath(tmp)
    }

    /// The path.
    pub fn path(&self) -> &Path {
        &self.0
    }
}

impl Drop for TempPath {
    fn drop(&mut self) {
        let mut list = IN_PROGRESS.lock().unwrap_or_else(|e| e.into_inner());
        if let Some(k) = list.iter().position(|p| *p == self.0) {
            list.swap_remove(k);
        }
    }
}

/// Writes `bytes` to `path` through a temporary file in the same folder and a rename, so that a
/// failure never leaves a half-written file behind.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), ModelError> {
    let guard = TempPath::new(path);
    let tmp = guard.path();
    let result = (|| {
        let mut file = std::fs::File::create(tmp)?;
        file.write_all(bytes)?;
        file.sync_all()?;
        std::fs::rename(tmp, path)
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(tmp);
    }
    result.map_err(io_error(path))
}

/// Builds a CSV document from a header and rows of numbers (full precision, SI).
pub fn csv_bytes(header: &[&str], rows: impl IntoIterator<Item = Vec<f64>>) -> Vec<u8> {
    let mut w = csv::Writer::from_writer(Vec::new());
    w.write_record(header).expect("in-memory write");
    for row in rows {
        w.write_record(row.iter().map(|v| format!("{v:e}"))).expect("in-memory write");
    }
    w.into_inner().expect("in-memory flush")
}

/// Builds a CSV document from a header and rows of text fields (quoted where needed).
pub fn csv_text(header: &[&str], rows: impl IntoIterator<Item = Vec<String>>) -> String {
    let mut w = csv::Writer::from_writer(Vec::new());
    w.write_record(header).expect("in-memory write");
    for row in rows {
        w.write_record(&row).expect("in-memory write");
    }
    String::from_utf8(w.into_inner().expect("in-memory flush")).expect("UTF-8 fields")
}

/// One numbered DOF in the report.
#[derive(Debug, Clone, Serialize)]
pub struct DofValue {
    /// The paper's label ("u1", "θ2", ...).
    pub label: String,
    /// "node kind".
    pub dof: String,
    /// Value in m or rad.
    pub value: f64,
    /// "m" or "rad".
    pub unit: &'static str,
}

/// The machine-readable report of `solve --json` (SI units throughout).
#[derive(Debug, Clone, Serialize)]
pub struct SolveReport {
    /// Model name.
    pub model: String,
    /// Model file.
    pub file: String,
    /// Constraint method.
    pub bc: BcMethod,
    /// Penalty stiffness used, in N/m (null with elimination).
    pub penalty_beta: Option<f64>,
    /// Units of every quantity below.
    pub units: serde_json::Value,
    /// Parameter values after overrides, by name.
    pub parameters: serde_json::Map<String, serde_json::Value>,
    /// DOF values in equation (Eq. 1) order, in m and rad.
    pub dofs: Vec<f64>,
    /// The same values with labels.
    pub dof_table: Vec<DofValue>,
    /// Spring forces.
    pub spring_forces: Vec<SpringForce>,
    /// Constraint reactions.
    pub reactions: Vec<Reaction>,
    /// End forces of every element in its local frame (N, N·m; see [`crate::results`]).
    pub end_forces: Vec<EndForces>,
    /// Internal forces and displacements along every frame member at [`REPORT_STATIONS`]
    /// stations (absent for a model without frame members).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub member_forces: Vec<MemberForces>,
    /// What the model's plugin adds (e.g. a derived profile and its classification).
    #[serde(flatten)]
    pub extras: serde_json::Map<String, serde_json::Value>,
}

impl SolveReport {
    /// Collects the report of a solved model.
    pub fn new(model: &Model, solution: &Solution, bc: BcMethod) -> Self {
        let map = model.dof_map();
        let d = &solution.solution.displacements;
        Self {
            model: model.name.clone(),
            file: model.path().to_string(),
            bc,
            // The model's `penalty`, or the default β the solve took.
            penalty_beta: if bc == BcMethod::Penalty { model.penalty_used(&solution.instance).ok() } else { None },
            units: serde_json::json!({
                "length": "m", "displacement": "m", "rotation": "rad", "force": "N", "moment": "N m",
                "stiffness": "N/m", "modulus": "Pa"
            }),
            parameters: model
                .parameters()
                .list()
                .iter()
                .zip(&solution.instance.parameters)
                .map(|(p, v)| (p.name.clone(), serde_json::json!(v)))
                .collect(),
            dofs: d.clone(),
            dof_table: (0..map.len())
                .map(|i| {
                    let dof = map.dofs()[i];
                    DofValue { label: model.dof_label(i), dof: model.dof_name(dof), value: d[i], unit: dof.kind.unit() }
                })
                .collect(),
            spring_forces: spring_forces(model, solution),
            reactions: reactions(model, solution),
            end_forces: all_end_forces(model, solution),
            member_forces: all_member_forces(model, solution, REPORT_STATIONS),
            extras: serde_json::Map::new(),
        }
    }
}
