//! Parameter studies declared as data: a base model, a grid over its parameters, the outputs
//! to record, feasibility rules and figures. Generic outputs (DOF values, reactions, spring
//! forces, element end forces, parameters), rules (bounds on any output) and figures (curves,
//! heat maps) work for any model; a [`Plugin`] adds its own (derived profiles, classifications and
//! domain figures).
//!
//! - [`spec`]: the RON format.
//! - [`Study`]: a validated study (names resolved, grid expanded).
//! - [`run`]: the parallel run and the `results.csv` table.
//! - [`figures`]: the generic study figures.
//!
//! SI units throughout.
//!
//! ```
//! use fem_model::{NoPlugin, study::Study};
//! let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/../models/studies");
//! let study = Study::<NoPlugin>::from_file(format!("{dir}/cantilever.ron")).unwrap();
//! let results = study.run(Some(1), false).unwrap();
//! let tip = results.column("tip").unwrap();
//! assert!(tip.iter().all(|v| *v > 0.0)); // an upward tip load deflects the tip up
//! ```

pub mod columnar;
pub mod design;
pub mod feasible;
pub mod figures;
pub mod memo;
pub mod numfmt;
pub mod run;
pub mod sensitivity;
pub mod spec;
pub mod stream;

use std::path::{Path, PathBuf};

pub use columnar::{ColumnType, Field, Format};
pub use design::Points;
use fem_core::{Dof, DofKind};
pub use run::{PointResult, StudyResults};
pub use spec::StudySpec;

use crate::error::ModelError;
use crate::model::{Model, parse_ron, read_file};
use crate::plugin::{Item, Plugin};
use crate::results::{Component, End};
use design::{AxisValue, Range, SampledAxis, Sampling};
use spec::{AxisSpec, DesignSpec, FigureSpec, OutputSpec, RuleSpec, ValuesSpec};

/// Most values one axis may declare (an axis's values are held in memory; a typo such as
/// `points: 100000000` should fail fast, not allocate).
pub const MAX_POINTS: usize = 1_000_000;

/// Most points a study may have unless its file raises `max_points`: 10⁸ points take about a
/// minute on two cores and 5–10 GB of CSV, so a larger run should be asked for explicitly.
pub const DEFAULT_MAX_POINTS: u64 = 100_000_000;

/// Most bootstrap resamples a Saltelli design may ask for (each costs a pass over the base
/// points per input; the default is 200): a typo such as `resamples: 1000000000` should fail
/// before the run, not allocate after it.
pub const MAX_RESAMPLES: usize = 10_000;

/// A grid variable: a column of the results.
#[derive(Debug, Clone, PartialEq)]
pub struct Variable {
    /// Name as used in figure references ("k3", "k5+k6", "k5/k6").
    pub name: String,
    /// Unit as written in the model ("N/m", "-").
    pub unit: String,
}

/// One point of the grid.
#[derive(Debug, Clone, PartialEq)]
pub struct GridPoint {
    /// The variables' values, in [`Study::variables`] order (SI).
    pub vars: Vec<f64>,
    /// Parameter overrides (index, SI value), the study's fixed values first.
    pub overrides: Vec<(usize, f64)>,
}

/// What a generic output column reads.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum OutputKind {
    /// A DOF's value.
    Dof(Dof),
    /// The reaction at a DOF.
    Reaction(Dof),
    /// The tension of spring element #i.
    SpringForce(usize),
    /// An end-force component of element #i.
    EndForce(usize, End, Component),
    /// Parameter #i.
    Parameter(usize),
    /// Computed by the plugin.
    Plugin,
}

/// A recorded quantity: a column of `results.csv`, `<name>_<unit>`.
#[derive(Debug, Clone, PartialEq)]
pub struct Output {
    /// Column stem.
    pub name: String,
    /// SI unit.
    pub unit: String,
    /// What it reads.
    pub kind: OutputKind,
}

/// A generic feasibility rule, resolved: output #`output` within [min, max].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bounds {
    /// Index into [`Study::outputs`].
    pub output: usize,
    /// Lower bound, SI.
    pub min: f64,
    /// Upper bound, SI.
    pub max: f64,
}

/// A validated study.
#[derive(Debug, Clone)]
pub struct Study<P: Plugin> {
    /// Identifier.
    pub name: String,
    /// Description.
    pub description: String,
    /// The study file.
    pub path: String,
    /// The base model.
    pub model: Model,
    /// Grid variables, axis by axis.
    pub variables: Vec<Variable>,
    /// Parameters that the axes set: the CSV records their values.
    pub varied_params: Vec<usize>,
    /// The grid, first axis slowest, generated point by point on demand.
    pub points: Points,
    /// Most points this study may run (its file's `max_points`, else [`DEFAULT_MAX_POINTS`]).
    pub max_points: u64,
    /// How the points were chosen (the file's `design`).
    pub design: DesignSpec,
    /// Recorded quantities, generic and the plugin's, in file order.
    pub outputs: Vec<Output>,
    /// Generic feasibility rules.
    pub bounds: Vec<Bounds>,
    /// Generic figures.
    pub figures: Vec<FigureSpec>,
    /// The plugin's part (its outputs, rules, figures); set once the generic part is valid.
    pub ext: Option<P::Study>,
    /// FNV-1a 64 hash of the bytes of every file the study reads: the study, its model, the
    /// models that one extends or includes, and a `Table` design's table (recorded by shards).
    pub source_hash: u64,
    /// Solve every point nonlinearly ([`crate::nonlinear`]): set by `study --nonlinear`, and
    /// implied when the model declares `analysis: Nonlinear(...)`.
    pub nonlinear: bool,
}

/// FNV-1a 64 of the byte strings, in order (a content hash, not a cryptographic one).
pub fn fnv1a(parts: &[&[u8]]) -> u64 {
    let mut h = Fnv1a::default();
    for part in parts {
        h.write(part);
        h.end_part();
    }
    h.finish()
}

/// [`fnv1a`] fed piece by piece, for files too large to hold: a part is the bytes written
/// between two [`Fnv1a::end_part`] calls.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Fnv1a(u64);

impl Default for Fnv1a {
    fn default() -> Self {
        Fnv1a(0xcbf2_9ce4_8422_2325)
    }
}

impl Fnv1a {
    /// Adds `bytes` to the current part.
    pub fn write(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.0 = (self.0 ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3);
        }
    }

    /// Ends the current part with a separator, so that ("ab", "c") and ("a", "bc") differ.
    pub fn end_part(&mut self) {
        self.0 = (self.0 ^ 0xff).wrapping_mul(0x0100_0000_01b3);
    }

    /// The hash so far.
    pub fn finish(self) -> u64 {
        self.0
    }
}

fn values(
    spec: &ValuesSpec,
    what: &str,
    invalid: &dyn Fn(String, String) -> ModelError,
) -> Result<Vec<f64>, ModelError> {
    let check_points = |points: usize| {
        if points == 0 {
            Err(invalid(what.into(), "a grid needs at least 1 point; set `points` to 1 or more".into()))
        } else if points > MAX_POINTS {
            Err(invalid(what.into(), format!("{points} points exceed the limit of {MAX_POINTS}; use fewer points")))
        } else {
            Ok(())
        }
    };
    let finite = |v: f64, field: &str| {
        if !v.is_finite() {
            Err(invalid(what.into(), format!("`{field}` is {v}; give a finite number")))
        } else if v != 0.0 && !v.is_normal() {
            // Subnormal numbers have no log and no well-defined axis ticks.
            Err(invalid(
                what.into(),
                format!("`{field}` is {v:e}, below the smallest normal number (2.2e-308); use 0 or a larger magnitude"),
            ))
        } else {
            Ok(())
        }
    };
    let out = match *spec {
        ValuesSpec::Uniform { .. } | ValuesSpec::LogUniform { .. } => {
            return Err(invalid(
                what.into(),
                "Uniform and LogUniform are ranges to sample: give the study a `design` of Random, LatinHypercube or Sobol, \
                 or grid values (List, Linear, Log)"
                    .into(),
            ));
        }
        ValuesSpec::List(ref v) => {
            if v.is_empty() {
                return Err(invalid(what.into(), "the list is empty; give at least one value".into()));
            }
            for &x in v {
                finite(x, "List")?;
            }
            v.clone()
        }
        ValuesSpec::Linear { from, to, points } => {
            check_points(points)?;
            finite(from, "from")?;
            finite(to, "to")?;
            (0..points)
                .map(|i| if points == 1 { from } else { from + (to - from) * i as f64 / (points - 1) as f64 })
                .collect()
        }
        ValuesSpec::Log { from, to, points } => {
            check_points(points)?;
            finite(from, "from")?;
            finite(to, "to")?;
            if from <= 0.0 || to <= 0.0 {
                return Err(invalid(
                    what.into(),
                    format!(
                        "log spacing needs positive bounds, got from: {from}, to: {to}; use Linear for ranges through 0"
                    ),
                ));
            }
            let (a, b) = (from.log10(), to.log10());
            (0..points)
                .map(|i| match i {
                    // The end points exactly as written, not 10^log10(x).
                    0 => from,
                    i if i == points - 1 => to,
                    i => 10f64.powf(a + (b - a) * i as f64 / (points - 1) as f64),
                })
                .collect()
        }
    };
    if out.len() > MAX_POINTS {
        return Err(invalid(what.into(), format!("{} values exceed the limit of {MAX_POINTS}", out.len())));
    }
    Ok(out)
}

/// The range of an axis of a sampled design.
fn range(spec: &ValuesSpec, what: &str, invalid: &dyn Fn(String, String) -> ModelError) -> Result<Range, ModelError> {
    let (from, to, log) = match *spec {
        ValuesSpec::Uniform { from, to } => (from, to, false),
        ValuesSpec::LogUniform { from, to } => (from, to, true),
        _ => {
            return Err(invalid(
                what.into(),
                "a sampled design draws from ranges: give Uniform(from: .., to: ..) or LogUniform(from: .., to: ..)"
                    .into(),
            ));
        }
    };
    if !(from.is_finite() && to.is_finite() && from <= to) {
        return Err(invalid(what.into(), format!("the range [{from}, {to}] is not a finite range; give from ≤ to")));
    }
    // A width that overflows would put every draw at `to`.
    if !(to - from).is_finite() {
        return Err(invalid(
            what.into(),
            format!("the range [{from}, {to}] is wider than an f64 holds (to − from overflows); give a narrower range"),
        ));
    }
    if log && from <= 0.0 {
        return Err(invalid(
            what.into(),
            format!("LogUniform needs positive ends, got from: {from}; use Uniform for ranges through 0"),
        ));
    }
    Ok(Range { from, to, log })
}

/// Most values a `Table` design holds in memory (5·10⁸: 4 GB at 8 bytes each).
pub const MAX_TABLE_VALUES: u64 = 500_000_000;

/// Most sampled inputs of a `Sobol` design (the dimensions `sobol_burley` provides).
const SOBOL_MAX_INPUTS: usize = 256;

/// The points of a `Table` design: a CSV file whose header names parameters (or the
/// `results.csv` columns `<param>_<unit>`) and whose rows are SI values.
fn table(
    path: &Path,
    file: &str,
    model: &Model,
    fixed: Vec<(usize, f64)>,
    max: u64,
    invalid: &dyn Fn(String, String) -> ModelError,
) -> Result<Grid, ModelError> {
    let at = |line: usize, message: String| ModelError::Invalid {
        path: path.display().to_string(),
        location: format!("line {line}"),
        message,
    };
    let text = crate::io::read_text(path, crate::io::MAX_TABLE_BYTES)?;
    // A spreadsheet's "CSV UTF-8" starts with a byte-order mark: not part of the first name.
    let text = text.strip_prefix('\u{feff}').unwrap_or(&text);
    let mut lines = text.lines().enumerate().filter(|(_, l)| !l.trim().is_empty());
    let (_, header) = lines.next().ok_or_else(|| {
        invalid(
            "design field file".into(),
            format!("{file} is empty; give a header of parameter names and one row per point"),
        )
    })?;
    let params = model.parameters();
    let mut columns = Vec::new();
    // Cells are never quoted back: the file may not be what the study says it is.
    for (k, name) in header.split(',').map(str::trim).enumerate() {
        let i = params
            .list()
            .iter()
            .position(|p| p.name == name || format!("{}{}", p.name, run::unit_suffix(&p.unit)) == name)
            .ok_or_else(|| {
                at(
                    1,
                    format!(
                        "header column {} is not a parameter of the model; name parameters ({}) or results.csv columns",
                        k + 1,
                        params.names().join(", ")
                    ),
                )
            })?;
        if columns.contains(&i) {
            return Err(at(1, format!("parameter `{}` has two columns; give each once", params.list()[i].name)));
        }
        columns.push(i);
    }
    // Rows counted first, so that the values are refused or allocated once, at their size.
    let mut rows = 0u64;
    for (n, _) in lines.clone() {
        if rows >= max {
            return Err(at(
                n + 1,
                format!("more than this study's limit of {max} points; raise `max_points` or use fewer rows"),
            ));
        }
        rows += 1;
    }
    let cells = rows.saturating_mul(columns.len() as u64);
    if cells > MAX_TABLE_VALUES {
        return Err(invalid(
            "design field file".into(),
            format!(
                "{file} has {rows} rows × {} columns, more than the {MAX_TABLE_VALUES} values a table design holds in \
                 memory (8 bytes each); split the table over several studies",
                columns.len()
            ),
        ));
    }
    let mut values = Vec::with_capacity(cells as usize);
    for (n, line) in lines {
        let mut count = 0;
        for (k, field) in line.split(',').enumerate() {
            count = k + 1;
            if k >= columns.len() {
                continue; // only counted: the row is refused below
            }
            let v: f64 = field.trim().parse().map_err(|_| at(n + 1, format!("value {} is not a number", k + 1)))?;
            if !v.is_finite() {
                return Err(at(n + 1, format!("value {} is {v}; give a finite number", k + 1)));
            }
            values.push(v);
        }
        if count != columns.len() {
            return Err(at(n + 1, format!("{count} values for {} columns; give one value per column", columns.len())));
        }
    }
    if rows == 0 {
        return Err(invalid(
            "design field file".into(),
            format!("{file} has a header but no rows; give one row per point"),
        ));
    }
    let variables = columns
        .iter()
        .map(|&i| Variable { name: params.list()[i].name.clone(), unit: params.list()[i].unit.clone() })
        .collect();
    Ok((variables, columns.clone(), Points::table(fixed, columns, values)))
}

/// The content hash of everything a study reads ([`Study::source_hash`]): the study text, its
/// model file, the files that model composes (`extends` and `Include`, recursively, base
/// before variant) and a `Table` design's table. With no composed file and no table it is
/// `fnv1a(study, model)`, the hash shards have always recorded.
fn source_hash<P: Plugin>(text: &str, model: &Path, dir: &Path, design: &DesignSpec) -> Result<u64, ModelError> {
    let mut hash = Fnv1a::default();
    hash.write(text.as_bytes());
    hash.end_part();
    let mut texts = Vec::new();
    composed_files::<P>(model, &mut texts, 0)?;
    for text in texts {
        hash.write(text.as_bytes());
        hash.end_part();
    }
    if let DesignSpec::Table { file } = design {
        // Streamed: a table may be gigabytes, and the design already holds its rows.
        let path = dir.join(file);
        let io = |source| ModelError::Io { path: path.clone(), source };
        let mut reader = std::fs::File::open(&path).map_err(io)?;
        let mut buf = vec![0; 1 << 16];
        loop {
            let n = std::io::Read::read(&mut reader, &mut buf).map_err(io)?;
            if n == 0 {
                break;
            }
            hash.write(&buf[..n]);
        }
        hash.end_part();
    }
    Ok(hash.finish())
}

/// Appends the texts of `model` and of the model files it pulls in, as [`crate::compose`]
/// resolves them (`extends` first, then each `Include` generator), depth first. The model was
/// loaded already, so these parse; `depth` guards against a file edited into a cycle meanwhile.
fn composed_files<P: Plugin>(model: &Path, texts: &mut Vec<String>, depth: usize) -> Result<(), ModelError> {
    if depth > 16 {
        return Err(ModelError::Invalid {
            path: model.display().to_string(),
            location: "extends".into(),
            message: "models nest more than 16 deep".into(),
        });
    }
    let text = read_file(model)?;
    let spec: crate::spec::ModelSpec<P::Sections> = parse_ron(&text, &model.display().to_string(), "Model")?;
    texts.push(text);
    let relative = |file: &str| model.parent().unwrap_or(Path::new(".")).join(file);
    if let Some(base) = &spec.extends {
        composed_files::<P>(&relative(base), texts, depth + 1)?;
    }
    for g in &spec.generators {
        if let crate::compose::GeneratorSpec::Include { file, .. } = g {
            composed_files::<P>(&relative(file), texts, depth + 1)?;
        }
    }
    Ok(())
}

impl<P: Plugin> Study<P> {
    /// Loads and validates a study file; its `model` path is relative to the study file.
    pub fn from_file(path: impl AsRef<Path>) -> Result<Self, ModelError> {
        let path = path.as_ref();
        Self::from_ron(&read_file(path)?, path)
    }

    /// Loads and validates study text; `path` labels errors and anchors the model path.
    pub fn from_ron(text: &str, path: &Path) -> Result<Self, ModelError> {
        let label = path.display().to_string();
        let spec: StudySpec<P::Output, P::Rule, P::Figure> = parse_ron(text, &label, "Study")?;
        let dir = path.parent().map(Path::to_path_buf).unwrap_or_default();
        let (model_path, design) = (dir.join(&spec.model), spec.design.clone());
        let mut study = Self::try_from_spec(spec, &label, &dir)?;
        study.source_hash = source_hash::<P>(text, &model_path, &dir, &design)?;
        Ok(study)
    }

    /// Validates a parsed study; `dir` is the folder the model path is relative to.
    pub fn try_from_spec(
        spec: StudySpec<P::Output, P::Rule, P::Figure>,
        path: &str,
        dir: &Path,
    ) -> Result<Self, ModelError> {
        let invalid =
            |location: String, message: String| ModelError::Invalid { path: path.to_string(), location, message };
        if spec.schema_version != 1 {
            return Err(invalid(
                "schema_version".into(),
                format!("version {} is not supported; this program reads version 1", spec.schema_version),
            ));
        }
        check_file_name(&spec.name).map_err(|m| invalid("name".into(), m))?;
        let model_path: PathBuf = dir.join(&spec.model);
        let model = Model::load::<P>(&model_path, None).map_err(|e| e.referred_from(path, "model"))?;
        let (variables, varied_params, points) = grid(&spec, &model, dir, &invalid)?;
        let mut study = Study {
            name: spec.name,
            description: spec.description,
            path: path.to_string(),
            model,
            variables,
            varied_params,
            points,
            max_points: spec.max_points.unwrap_or(DEFAULT_MAX_POINTS),
            design: spec.design.clone(),
            outputs: Vec::new(),
            bounds: Vec::new(),
            figures: Vec::new(),
            ext: None,
            source_hash: 0,
            nonlinear: false,
        };
        let mut plugin_outputs = Vec::new();
        for (k, o) in spec.outputs.into_iter().enumerate() {
            let loc = format!("outputs[{k}]");
            match o {
                Item::Generic(o) => {
                    let out = study.resolve_output(&o, &loc)?;
                    study.claim(&out.name, &loc)?;
                    study.outputs.push(out);
                }
                Item::Plugin(o) => match P::output_column(&o) {
                    Some((name, unit)) => {
                        check_column_name(&name).map_err(|m| invalid(format!("{loc} field name"), m))?;
                        study.claim(&name, &loc)?;
                        plugin_outputs.push((study.outputs.len(), o));
                        study.outputs.push(Output { name, unit, kind: OutputKind::Plugin });
                    }
                    None => plugin_outputs.push((usize::MAX, o)),
                },
            }
        }
        let mut plugin_rules = Vec::new();
        let mut generic_rules = Vec::new();
        for (k, r) in spec.feasible.into_iter().enumerate() {
            match r {
                Item::Generic(r) => generic_rules.push((k, r)),
                Item::Plugin(r) => plugin_rules.push(r),
            }
        }
        let mut plugin_figures = Vec::new();
        for (k, f) in spec.figures.into_iter().enumerate() {
            match f {
                Item::Generic(f) => {
                    check_file_name(f.file())
                        .and_then(|()| study.check_figure_file(f.file(), []))
                        .map_err(|m| invalid(format!("figures[{k}] field file"), m))?;
                    study.figures.push(f);
                }
                Item::Plugin(f) => plugin_figures.push(f),
            }
        }
        let ext = P::study(&study, plugin_outputs, plugin_rules, plugin_figures)?;
        for (k, r) in generic_rules {
            let RuleSpec::Bounds(b) = r;
            let loc = format!("feasible[{k}]");
            let output = study.output(&b.output).ok_or_else(|| {
                invalid(
                    format!("{loc} field output"),
                    format!("no output named `{}`; {}", b.output, study.output_list()),
                )
            })?;
            let (min, max) = (b.min.unwrap_or(f64::NEG_INFINITY), b.max.unwrap_or(f64::INFINITY));
            if min.is_nan() || max.is_nan() || min > max {
                return Err(invalid(loc, format!("the bounds [{min}, {max}] are empty; give min ≤ max")));
            }
            study.bounds.push(Bounds { output, min, max });
        }
        for (k, f) in study.figures.iter().enumerate() {
            figures::validate(&study, f).map_err(|m| invalid(format!("figures[{k}]"), m))?;
        }
        study.ext = Some(ext);
        study.check_columns()?;
        Ok(study)
    }

    /// Whether a figure may write `stem.svg` and `stem.png`: not when a generic figure of the
    /// study, one of `earlier` (a plugin's figures before it) or a Saltelli design's chart
    /// (`sensitivity_<column>`) writes the same files; the message says which and how to fix.
    pub fn check_figure_file<'a>(&self, stem: &str, earlier: impl IntoIterator<Item = &'a str>) -> Result<(), String> {
        let twice = self.figures.iter().any(|f| f.file() == stem) || earlier.into_iter().any(|s| s == stem);
        if twice {
            return Err(format!("another figure writes `{stem}.svg` and `{stem}.png`; give each figure its own file"));
        }
        if matches!(self.design, DesignSpec::Saltelli { .. }) && stem.starts_with("sensitivity_") {
            return Err(format!(
                "a Saltelli design writes its charts as `sensitivity_<column>.svg/png`; give the figure a file \
                 not starting with `sensitivity_` (not `{stem}`)"
            ));
        }
        Ok(())
    }

    /// Refuses a study whose `results.csv` would have two columns of one name (an output named
    /// like a variable's column, or `point` or `feasible`): a reader would take the first.
    fn check_columns(&self) -> Result<(), ModelError> {
        let header = self.csv_layout().header;
        for (k, name) in header.iter().enumerate() {
            if header[..k].contains(name) {
                return Err(ModelError::Invalid {
                    path: self.path.clone(),
                    location: "outputs".into(),
                    message: format!(
                        "results.csv would have two columns named `{name}` (the columns are: {}); rename the output \
                         that makes the second",
                        header.join(", ")
                    ),
                });
            }
        }
        Ok(())
    }

    /// The plugin's part of the study.
    pub fn ext(&self) -> &P::Study {
        self.ext.as_ref().expect("set by try_from_spec")
    }

    fn claim(&self, name: &str, loc: &str) -> Result<(), ModelError> {
        if self.outputs.iter().any(|o| o.name == name) || self.variable(name).is_some() {
            return Err(ModelError::Invalid {
                path: self.path.clone(),
                location: loc.to_string(),
                message: format!("the name `{name}` is used twice; give each output its own"),
            });
        }
        Ok(())
    }

    fn output_list(&self) -> String {
        let names: Vec<&str> = self.outputs.iter().map(|o| o.name.as_str()).filter(|n| !n.is_empty()).collect();
        if names.is_empty() { "the study records no outputs".into() } else { format!("outputs: {}", names.join(", ")) }
    }

    fn resolve_output(&self, o: &OutputSpec, loc: &str) -> Result<Output, ModelError> {
        let model = &self.model;
        let dof = |node: &str, kind: DofKind| -> Result<Dof, ModelError> {
            let d = Dof::new(model.node(node, &format!("{loc} field node")).map_err(|e| self.relabel(e))?, kind);
            model
                .dof_map()
                .index(d)
                .map(|_| d)
                .ok_or_else(|| self.relabel(crate::results::no_such_dof(model, d, &format!("{loc} field dof"))))
        };
        let element = |name: &str, what: &str, ok: &dyn Fn(&crate::model::ElementDef) -> bool| {
            model.elements().iter().position(|e| e.name == name && ok(e)).ok_or_else(|| {
                let known: Vec<_> = model.elements().iter().filter(|e| ok(e)).map(|e| e.name.clone()).collect();
                ModelError::Invalid {
                    path: self.path.clone(),
                    location: format!("{loc} field {what}"),
                    message: format!("no such element `{name}`; the model's: {}", known.join(", ")),
                }
            })
        };
        let (name, unit, kind) = match o {
            OutputSpec::Dof(d) => (&d.name, d.dof.unit().to_string(), OutputKind::Dof(dof(&d.node, d.dof)?)),
            OutputSpec::Reaction(d) => {
                let at = dof(&d.node, d.dof)?;
                if !model.constraints().iter().any(|c| c.dof == at) {
                    return Err(ModelError::Invalid {
                        path: self.path.clone(),
                        location: format!("{loc} field node"),
                        message: format!("{} is not constrained, so it has no reaction", model.dof_name(at)),
                    });
                }
                let unit = if d.dof.is_rotation() { "N m" } else { "N" };
                (&d.name, unit.to_string(), OutputKind::Reaction(at))
            }
            OutputSpec::SpringForce(s) => {
                (&s.name, "N".to_string(), OutputKind::SpringForce(element(&s.spring, "spring", &|e| e.is_spring())?))
            }
            OutputSpec::EndForce(f) => {
                let i = element(&f.element, "element", &|_| true)?;
                (&f.name, f.component.unit().to_string(), OutputKind::EndForce(i, f.end, f.component))
            }
            OutputSpec::Parameter(p) => {
                let i = model.parameters().index(&p.param).ok_or_else(|| ModelError::Invalid {
                    path: self.path.clone(),
                    location: format!("{loc} field param"),
                    message: format!(
                        "unknown parameter `{}`; the model defines: {}",
                        p.param,
                        model.parameters().names().join(", ")
                    ),
                })?;
                (&p.name, model.parameters().list()[i].unit.clone(), OutputKind::Parameter(i))
            }
        };
        check_column_name(name).map_err(|m| ModelError::Invalid {
            path: self.path.clone(),
            location: format!("{loc} field name"),
            message: m,
        })?;
        Ok(Output { name: name.clone(), unit, kind })
    }

    /// A model error re-labelled as this study file's.
    fn relabel(&self, e: ModelError) -> ModelError {
        match e {
            ModelError::Invalid { location, message, .. } => {
                ModelError::Invalid { path: self.path.clone(), location, message }
            }
            other => other,
        }
    }

    /// Index of a grid variable by name.
    pub fn variable(&self, name: &str) -> Option<usize> {
        self.variables.iter().position(|v| v.name == name)
    }

    /// Index of an output by name.
    pub fn output(&self, name: &str) -> Option<usize> {
        self.outputs.iter().position(|o| o.name == name)
    }
}

/// A name used as a file stem: plain, so that it cannot leave the output folder.
pub fn check_file_name(name: &str) -> Result<(), String> {
    let ok = !name.is_empty()
        && name.len() <= 100
        && name != "."
        && name != ".."
        && name.chars().all(|c| c.is_ascii_alphanumeric() || matches!(c, '-' | '_' | '.'));
    if ok {
        Ok(())
    } else {
        Err(format!(
            "`{name}` is not a plain file name; use 1 to 100 letters, digits, `-`, `_` or `.` (no `/`, no `..`)"
        ))
    }
}

/// A column stem: non-empty, without commas, quotes or line breaks (CSV-safe).
fn check_column_name(name: &str) -> Result<(), String> {
    if name.is_empty() || name.chars().any(|c| matches!(c, ',' | '"' | '\n' | '\r')) {
        Err(format!("`{name}` is not a valid column name; use letters, digits and `_`"))
    } else {
        Ok(())
    }
}

/// A study grid: its variables, the parameters they set and the points.
type Grid = (Vec<Variable>, Vec<usize>, Points);

/// The grid of a study: its variables, the parameters they set and the points.
fn grid<O, R, F>(
    spec: &StudySpec<O, R, F>,
    model: &Model,
    dir: &Path,
    invalid: &dyn Fn(String, String) -> ModelError,
) -> Result<Grid, ModelError> {
    let params = model.parameters();
    let param = |name: &str, location: String| -> Result<usize, ModelError> {
        params.index(name).ok_or_else(|| {
            invalid(location, format!("unknown parameter `{name}`; the model defines: {}", params.names().join(", ")))
        })
    };
    let unit_of = |i: usize| params.list()[i].unit.clone();
    let mut fixed: Vec<(usize, f64)> = Vec::new();
    for (name, v) in &spec.fixed {
        let i = param(name, format!("fixed \"{name}\""))?;
        if !v.is_finite() {
            return Err(invalid(format!("fixed \"{name}\""), format!("{v} is not a finite number")));
        }
        if fixed.iter().any(|&(j, _)| j == i) {
            return Err(invalid(format!("fixed \"{name}\""), "is given twice; give each parameter once".into()));
        }
        fixed.push((i, *v));
    }

    let max = spec.max_points.unwrap_or(DEFAULT_MAX_POINTS);
    if max == 0 {
        return Err(invalid("max_points".into(), "0 allows no point; give at least 1 (or leave it out)".into()));
    }
    let sampled = match spec.design {
        DesignSpec::Grid => None,
        DesignSpec::Random { points, seed } => Some((Sampling::Random, points, seed)),
        DesignSpec::LatinHypercube { points, seed } => Some((Sampling::LatinHypercube, points, seed)),
        DesignSpec::Sobol { points, seed } => {
            let inputs: usize =
                spec.vary.iter().map(|a| if matches!(a, AxisSpec::SumRatio { .. }) { 2 } else { 1 }).sum();
            if inputs > SOBOL_MAX_INPUTS {
                return Err(invalid(
                    "design".into(),
                    format!(
                        "{inputs} sampled inputs; a Sobol design has at most {SOBOL_MAX_INPUTS} (use Random or LatinHypercube)"
                    ),
                ));
            }
            Some((Sampling::Sobol, points, seed))
        }
        DesignSpec::Saltelli { base, seed, resamples } => {
            let inputs: usize =
                spec.vary.iter().map(|a| if matches!(a, AxisSpec::SumRatio { .. }) { 2 } else { 1 }).sum();
            if base < 2 {
                return Err(invalid("design field base".into(), format!("{base} base points; give at least 2")));
            }
            // Checked before the run: the indices are computed after results.csv is written.
            if !(1..=MAX_RESAMPLES).contains(&resamples) {
                return Err(invalid(
                    "design field resamples".into(),
                    format!("{resamples} bootstrap resamples: give 1 to {MAX_RESAMPLES} (the default is 200)"),
                ));
            }
            let Some(points) = base.checked_mul(inputs as u64 + 2) else {
                return Err(invalid(
                    "design field base".into(),
                    format!("{base} base points × ({inputs} inputs + 2) overflows; give a smaller base"),
                ));
            };
            Some((Sampling::Saltelli(inputs), points, seed))
        }
        DesignSpec::Table { ref file } => {
            if !spec.vary.is_empty() {
                return Err(invalid(
                    "vary".into(),
                    "a Table design takes its points from the table; leave `vary` out (or empty)".into(),
                ));
            }
            return table(&dir.join(file), file, model, fixed, max, invalid);
        }
    };
    if let Some((sampling, points, _)) = sampled {
        // Latin hypercube strata and Sobol indices are 32-bit: at most 2^32 − 1 points.
        let bounded = matches!(sampling, Sampling::LatinHypercube | Sampling::Sobol);
        let cap = if bounded { max.min(u64::from(u32::MAX)) } else { max };
        if points == 0 || points > cap || usize::try_from(points).is_err() {
            let (field, count) = match sampling {
                Sampling::Saltelli(inputs) => ("base", format!("base × ({inputs} inputs + 2) = {points} points")),
                _ => ("points", format!("{points} points")),
            };
            return Err(invalid(
                format!("design field {field}"),
                format!(
                    "{count}: give 1 to {cap}{}",
                    if cap == max {
                        " (raise `max_points` for more; a Saltelli design has base × (inputs + 2) points)"
                    } else {
                        " (a Latin hypercube or Sobol design has at most 2^32 − 1)"
                    }
                ),
            ));
        }
    }
    if spec.vary.is_empty() {
        return Err(invalid(
            "vary".into(),
            "no axes; list at least one, e.g. Param(name: \"k3\", values: Log(from: 1e5, to: 1e6, points: 11))".into(),
        ));
    }
    let mut sampled_axes: Vec<SampledAxis> = Vec::new();
    let mut variables = Vec::new();
    let mut varied_params: Vec<usize> = Vec::new();
    // Each axis: its points as (variable values, overrides).
    let mut axes: Vec<Vec<AxisValue>> = Vec::new();
    for (k, axis) in spec.vary.iter().enumerate() {
        match axis {
            AxisSpec::Param { name, values: v } => {
                let loc = format!("vary[{k}] (parameter \"{name}\")");
                let i = param(name, loc.clone())?;
                variables.push(Variable { name: name.clone(), unit: unit_of(i) });
                varied_params.push(i);
                if sampled.is_some() {
                    sampled_axes.push(SampledAxis::Param { param: i, range: range(v, &loc, invalid)? });
                    continue;
                }
                let vals = values(v, &loc, invalid)?;
                axes.push(vals.into_iter().map(|x| AxisValue { vars: vec![x], overrides: vec![(i, x)] }).collect());
            }
            AxisSpec::SumRatio { a, b, sum, ratio } => {
                let loc = format!("vary[{k}] (SumRatio of \"{a}\" and \"{b}\")");
                let ia = param(a, loc.clone())?;
                let ib = param(b, loc.clone())?;
                if ia == ib {
                    return Err(invalid(loc, "`a` and `b` must be different parameters".into()));
                }
                if sampled.is_some() {
                    let sum = range(sum, &format!("{loc} field sum"), invalid)?;
                    let ratio = range(ratio, &format!("{loc} field ratio"), invalid)?;
                    if ratio.from <= 0.0 {
                        return Err(invalid(
                            format!("{loc} field ratio"),
                            format!("the ratio range starts at {}; a/b must be > 0", ratio.from),
                        ));
                    }
                    variables.push(Variable { name: format!("{a}+{b}"), unit: unit_of(ia) });
                    variables.push(Variable { name: format!("{a}/{b}"), unit: "-".into() });
                    varied_params.extend([ia, ib]);
                    sampled_axes.push(SampledAxis::SumRatio { a: ia, b: ib, sum, ratio });
                    continue;
                }
                let sums = values(sum, &format!("{loc} field sum"), invalid)?;
                let ratios = values(ratio, &format!("{loc} field ratio"), invalid)?;
                if let Some(r) = ratios.iter().find(|r| **r <= 0.0) {
                    return Err(invalid(
                        format!("{loc} field ratio"),
                        format!("the ratio {r} is not positive; a/b must be > 0"),
                    ));
                }
                variables.push(Variable { name: format!("{a}+{b}"), unit: unit_of(ia) });
                variables.push(Variable { name: format!("{a}/{b}"), unit: "-".into() });
                varied_params.extend([ia, ib]);
                if sums.len().saturating_mul(ratios.len()) > MAX_POINTS {
                    return Err(invalid(
                        loc,
                        format!(
                            "{} × {} points exceed the limit of {MAX_POINTS}; use fewer values",
                            sums.len(),
                            ratios.len()
                        ),
                    ));
                }
                let mut pts = Vec::new();
                for &s in &sums {
                    for &r in &ratios {
                        pts.push(AxisValue {
                            vars: vec![s, r],
                            overrides: vec![(ia, s * r / (1.0 + r)), (ib, s / (1.0 + r))],
                        });
                    }
                }
                axes.push(pts);
            }
        }
    }
    if let Some(dup) = varied_params.iter().enumerate().find(|(n, i)| varied_params[..*n].contains(i)) {
        return Err(invalid(
            "vary".into(),
            format!("parameter `{}` is set by two axes; vary each parameter once", params.list()[*dup.1].name),
        ));
    }
    if let Some((sampling, points, seed)) = sampled {
        let points = Points::sampled(fixed, sampling, seed, points as usize, sampled_axes);
        return Ok((variables, varied_params, points));
    }
    // Checked before anything is allocated per point: the points themselves are generated on
    // demand, so only this count limits a study.
    let total = axes.iter().try_fold(1u64, |acc, a| acc.checked_mul(a.len() as u64));
    match total {
        Some(n) if n <= max && usize::try_from(n).is_ok() => {}
        _ => {
            let sizes: Vec<String> = axes.iter().map(|a| a.len().to_string()).collect();
            let n = axes.iter().fold(1f64, |acc, a| acc * a.len() as f64);
            return Err(invalid(
                "vary".into(),
                format!(
                    "the grid has {} = {n:.3e} points, more than this study's limit of {max}; use fewer values, \
                     or raise the limit with `max_points: {}` if the run is meant to be that large",
                    sizes.join(" × "),
                    n.ceil()
                ),
            ));
        }
    }
    let points = Points::grid(fixed, axes);

    Ok((variables, varied_params, points))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn vals(spec: ValuesSpec) -> Result<Vec<f64>, String> {
        let invalid = |l: String, m: String| ModelError::Invalid { path: "t".into(), location: l, message: m };
        values(&spec, "v", &invalid).map_err(|e| e.to_string())
    }

    #[test]
    fn log_grid_hits_its_ends_exactly_and_is_geometric() {
        let v = vals(ValuesSpec::Log { from: 1e3, to: 1e6, points: 4 }).unwrap();
        assert_eq!((v[0], v[3]), (1e3, 1e6));
        // Geometric: consecutive ratios equal 10 to within rounding of powf.
        for w in v.windows(2) {
            assert!((w[1] / w[0] - 10.0).abs() < 1e-12);
        }
        let sym = vals(ValuesSpec::Log { from: 0.05, to: 20.0, points: 21 }).unwrap();
        assert_eq!(sym[10], 1.0, "a log grid symmetric about 1 has 1 exactly in the middle");
    }

    #[test]
    fn linear_grid_and_single_points() {
        assert_eq!(vals(ValuesSpec::Linear { from: 0.0, to: 1.0, points: 3 }).unwrap(), [0.0, 0.5, 1.0]);
        assert_eq!(vals(ValuesSpec::Log { from: 2.0, to: 5.0, points: 1 }).unwrap(), [2.0]);
    }

    #[test]
    fn bad_grids_are_errors() {
        assert!(vals(ValuesSpec::Log { from: -1.0, to: 5.0, points: 3 }).unwrap_err().contains("positive bounds"));
        assert!(vals(ValuesSpec::Linear { from: 0.0, to: 1.0, points: 0 }).unwrap_err().contains("at least 1"));
        assert!(vals(ValuesSpec::List(vec![])).unwrap_err().contains("empty"));
        assert!(vals(ValuesSpec::List(vec![f64::NAN])).unwrap_err().contains("finite"));
    }

    #[test]
    fn file_names_cannot_leave_the_folder() {
        for bad in ["", "..", "../x", "/abs", "a/b", "a\\b", "x\0"] {
            assert!(check_file_name(bad).is_err(), "{bad:?}");
        }
        assert!(check_file_name("fig6_profiles-2.v1").is_ok());
    }
}
