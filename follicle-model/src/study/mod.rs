//! Parameter studies declared as data: a base model, a grid over its parameters, the outputs
//! to record, feasibility rules and figures (the paper's Figs 5–8 are shipped as study files in
//! `models/studies/`).
//!
//! - [`spec`]: the RON format.
//! - [`Study`]: a validated study (names resolved, grid expanded).
//! - [`run`]: the parallel run and the `results.csv` table.
//! - [`figures`]: the study figures.
//! - [`paper`]: the paper's Results as reference values, and our value for each.
//!
//! SI units throughout; µm and mm only in figures and printed tables.
//!
//! ```
//! use follicle_model::study::Study;
//! let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/../models/studies");
//! let study = Study::from_file(format!("{dir}/fig7e.ron")).unwrap();
//! let results = study.run(Some(1), false).unwrap();
//! let r_rs = results.column("r_rs").unwrap();
//! assert!(r_rs.last().unwrap() > r_rs.first().unwrap()); // stiffer support, larger r(RS)
//! ```

pub mod figures;
pub mod paper;
pub mod run;
pub mod spec;

use std::path::{Path, PathBuf};

pub use run::{PointResult, StudyResults};
pub use spec::StudySpec;

use crate::error::ModelError;
use crate::model::{Model, parse_ron, read_file};
use spec::{AxisSpec, DepthSpec, FigureSpec, OutputSpec, RuleSpec, SideSpec, ValuesSpec};

/// Largest grid a study may declare (a typo such as `points: 100000` should fail fast, not hang).
pub const MAX_POINTS: usize = 1_000_000;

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

/// A depth, resolved against the model.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Depth {
    /// The value of parameter #i, in m.
    Param(usize),
    /// A depth in m.
    Metres(f64),
    /// A fraction of the whisker chain from the base.
    Fraction(f64),
}

/// A recorded quantity, resolved against the model.
#[derive(Debug, Clone, PartialEq)]
pub enum Output {
    /// r at a depth, in m.
    R {
        /// Column stem.
        name: String,
        /// Where.
        at: Depth,
    },
    /// k·(u_from − u_to) of spring element #element, in N.
    SpringForce {
        /// Column stem.
        name: String,
        /// Index into the model's elements.
        element: usize,
    },
}

impl Output {
    /// The column stem.
    pub fn name(&self) -> &str {
        match self {
            Output::R { name, .. } | Output::SpringForce { name, .. } => name,
        }
    }
    /// The SI unit of the value.
    pub fn unit(&self) -> &'static str {
        match self {
            Output::R { .. } => "m",
            Output::SpringForce { .. } => "N",
        }
    }
}

/// A feasibility rule, resolved against the model.
#[derive(Debug, Clone, PartialEq)]
pub enum Rule {
    /// |r(at)| < below (m).
    MaxAbsR {
        /// Where.
        at: Depth,
        /// Bound, in m.
        below: f64,
    },
    /// r stays strictly on `side` over [from, to].
    OneSign {
        /// Window start.
        from: Depth,
        /// Window end.
        to: Depth,
        /// Required side.
        side: SideSpec,
    },
}

/// One point along one axis: its variables' values and the parameter overrides they imply.
type AxisPoint = (Vec<f64>, Vec<(usize, f64)>);

/// A validated study.
#[derive(Debug, Clone)]
pub struct Study {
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
    /// Parameters that the axes set, as (index, name): the CSV records their values.
    pub varied_params: Vec<usize>,
    /// The grid, first axis slowest.
    pub points: Vec<GridPoint>,
    /// Recorded quantities.
    pub outputs: Vec<Output>,
    /// Whether the shape class is recorded.
    pub record_shape: bool,
    /// Samples per profile in `profiles.csv` (None: not written).
    pub profile_samples: Option<usize>,
    /// Feasibility rules.
    pub rules: Vec<Rule>,
    /// Figures.
    pub figures: Vec<FigureSpec>,
}

fn values(
    spec: &ValuesSpec,
    what: &str,
    invalid: &dyn Fn(String, String) -> ModelError,
) -> Result<Vec<f64>, ModelError> {
    let check_points = |points: usize| {
        if points == 0 {
            Err(invalid(what.into(), "a grid needs at least 1 point; set `points` to 1 or more".into()))
        } else {
            Ok(())
        }
    };
    let finite = |v: f64, field: &str| {
        if v.is_finite() {
            Ok(())
        } else {
            Err(invalid(what.into(), format!("`{field}` is {v}; give a finite number")))
        }
    };
    let out = match *spec {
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

impl Study {
    /// Loads and validates a study file; its `model` path is relative to the study file.
    pub fn from_file(path: impl AsRef<Path>) -> Result<Self, ModelError> {
        let path = path.as_ref();
        Self::from_ron(&read_file(path)?, path)
    }

    /// Loads and validates study text; `path` labels errors and anchors the model path.
    pub fn from_ron(text: &str, path: &Path) -> Result<Self, ModelError> {
        let label = path.display().to_string();
        let spec: StudySpec = parse_ron(text, &label)?;
        let dir = path.parent().map(Path::to_path_buf).unwrap_or_default();
        Self::try_from_spec(spec, &label, &dir)
    }

    /// Validates a parsed study; `dir` is the folder the model path is relative to.
    pub fn try_from_spec(spec: StudySpec, path: &str, dir: &Path) -> Result<Self, ModelError> {
        let invalid =
            |location: String, message: String| ModelError::Invalid { path: path.to_string(), location, message };
        if spec.schema_version != 1 {
            return Err(invalid(
                "schema_version".into(),
                format!("version {} is not supported; this program reads version 1", spec.schema_version),
            ));
        }
        let model_path: PathBuf = dir.join(&spec.model);
        let model = Model::from_file(&model_path)?;
        if model.follicle().is_none() {
            return Err(invalid(
                "model".into(),
                format!("{} has no `follicle` section, so r(x) is undefined; use a follicle model", spec.model),
            ));
        }
        let params = model.parameters();
        let param = |name: &str, location: String| -> Result<usize, ModelError> {
            params.index(name).ok_or_else(|| {
                invalid(
                    location,
                    format!("unknown parameter `{name}`; the model defines: {}", params.names().join(", ")),
                )
            })
        };
        let unit_of = |i: usize| params.list()[i].unit.clone();

        let mut fixed = Vec::new();
        for (name, v) in &spec.fixed {
            let i = param(name, format!("fixed \"{name}\""))?;
            if !v.is_finite() {
                return Err(invalid(format!("fixed \"{name}\""), format!("{v} is not a finite number")));
            }
            fixed.push((i, *v));
        }

        if spec.vary.is_empty() {
            return Err(invalid(
                "vary".into(),
                "no axes; list at least one, e.g. Param(name: \"k3\", values: Log(from: 1e5, to: 1e6, points: 11))"
                    .into(),
            ));
        }
        let mut variables = Vec::new();
        let mut varied_params: Vec<usize> = Vec::new();
        // Each axis: its points as (variable values, overrides).
        let mut axes: Vec<Vec<AxisPoint>> = Vec::new();
        for (k, axis) in spec.vary.iter().enumerate() {
            match axis {
                AxisSpec::Param { name, values: v } => {
                    let loc = format!("vary[{k}] (parameter \"{name}\")");
                    let i = param(name, loc.clone())?;
                    let vals = values(v, &loc, &invalid)?;
                    variables.push(Variable { name: name.clone(), unit: unit_of(i) });
                    varied_params.push(i);
                    axes.push(vals.into_iter().map(|x| (vec![x], vec![(i, x)])).collect());
                }
                AxisSpec::SumRatio { a, b, sum, ratio } => {
                    let loc = format!("vary[{k}] (SumRatio of \"{a}\" and \"{b}\")");
                    let ia = param(a, loc.clone())?;
                    let ib = param(b, loc.clone())?;
                    if ia == ib {
                        return Err(invalid(loc, "`a` and `b` must be different parameters".into()));
                    }
                    let sums = values(sum, &format!("{loc} field sum"), &invalid)?;
                    let ratios = values(ratio, &format!("{loc} field ratio"), &invalid)?;
                    if let Some(r) = ratios.iter().find(|r| **r <= 0.0) {
                        return Err(invalid(
                            format!("{loc} field ratio"),
                            format!("the ratio {r} is not positive; a/b must be > 0"),
                        ));
                    }
                    variables.push(Variable { name: format!("{a}+{b}"), unit: unit_of(ia) });
                    variables.push(Variable { name: format!("{a}/{b}"), unit: "-".into() });
                    varied_params.extend([ia, ib]);
                    let mut pts = Vec::new();
                    for &s in &sums {
                        for &r in &ratios {
                            pts.push((vec![s, r], vec![(ia, s * r / (1.0 + r)), (ib, s / (1.0 + r))]));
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
        let total = axes.iter().try_fold(1usize, |acc, a| acc.checked_mul(a.len()));
        match total {
            Some(n) if n <= MAX_POINTS => {}
            _ => return Err(invalid("vary".into(), format!("the grid exceeds {MAX_POINTS} points; use fewer values"))),
        }
        let mut points = vec![GridPoint { vars: Vec::new(), overrides: fixed.clone() }];
        for axis in &axes {
            points = points
                .iter()
                .flat_map(|p| {
                    axis.iter().map(move |(v, o)| {
                        let mut q = p.clone();
                        q.vars.extend(v);
                        // An axis value replaces a fixed value of the same parameter.
                        q.overrides.retain(|(i, _)| !o.iter().any(|(j, _)| j == i));
                        q.overrides.extend(o);
                        q
                    })
                })
                .collect();
        }

        let depth = |d: &DepthSpec, location: String| -> Result<Depth, ModelError> {
            match *d {
                DepthSpec::Param(ref name) => Ok(Depth::Param(param(name, location)?)),
                DepthSpec::Metres(x) if x.is_finite() => Ok(Depth::Metres(x)),
                DepthSpec::Fraction(f) if (0.0..=1.0).contains(&f) => Ok(Depth::Fraction(f)),
                DepthSpec::Metres(x) => Err(invalid(location, format!("depth {x} m is not finite"))),
                DepthSpec::Fraction(f) => {
                    Err(invalid(location, format!("fraction {f} is outside [0, 1] (0 = follicle base, 1 = entrance)")))
                }
            }
        };
        let mut outputs = Vec::new();
        let mut record_shape = false;
        let mut profile_samples = None;
        let mut names: Vec<String> = variables.iter().map(|v| v.name.clone()).collect();
        for (k, o) in spec.outputs.iter().enumerate() {
            let loc = format!("outputs[{k}]");
            let mut claim = |name: &str| -> Result<(), ModelError> {
                if names.iter().any(|n| n == name) {
                    return Err(invalid(
                        loc.clone(),
                        format!("the name `{name}` is used twice; give each output its own"),
                    ));
                }
                names.push(name.to_string());
                Ok(())
            };
            match o {
                OutputSpec::R { name, at } => {
                    claim(name)?;
                    outputs.push(Output::R { name: name.clone(), at: depth(at, format!("{loc} field at"))? });
                }
                OutputSpec::SpringForce { name, spring } => {
                    claim(name)?;
                    let element =
                        model.elements().iter().position(|e| e.name == *spring && e.is_spring()).ok_or_else(|| {
                            let springs: Vec<_> =
                                model.elements().iter().filter(|e| e.is_spring()).map(|e| e.name.clone()).collect();
                            invalid(
                                format!("{loc} field spring"),
                                format!("no spring named `{spring}`; the model's springs: {}", springs.join(", ")),
                            )
                        })?;
                    outputs.push(Output::SpringForce { name: name.clone(), element });
                }
                OutputSpec::Shape => record_shape = true,
                OutputSpec::Profiles { samples } => {
                    let n = crate::profile::PROFILE_POINTS - 1;
                    if *samples < 2 || !n.is_multiple_of(samples - 1) {
                        return Err(invalid(
                            format!("{loc} field samples"),
                            format!(
                                "{samples} samples do not subdivide the {n} profile intervals; use 51, 101, 126, 251 or 501"
                            ),
                        ));
                    }
                    profile_samples = Some(*samples);
                }
            }
        }
        let mut rules = Vec::new();
        for (k, r) in spec.feasible.iter().enumerate() {
            let loc = format!("feasible[{k}]");
            rules.push(match r {
                RuleSpec::MaxAbsR { at, below } => {
                    if !(*below > 0.0 && below.is_finite()) {
                        return Err(invalid(
                            format!("{loc} field below"),
                            format!("{below} m must be positive and finite"),
                        ));
                    }
                    Rule::MaxAbsR { at: depth(at, format!("{loc} field at"))?, below: *below }
                }
                RuleSpec::OneSign { from, to, side } => Rule::OneSign {
                    from: depth(from, format!("{loc} field from"))?,
                    to: depth(to, format!("{loc} field to"))?,
                    side: *side,
                },
            });
        }
        let study = Study {
            name: spec.name,
            description: spec.description,
            path: path.to_string(),
            model,
            variables,
            varied_params,
            points,
            outputs,
            record_shape,
            profile_samples,
            rules,
            figures: spec.figures,
        };
        for (k, f) in study.figures.iter().enumerate() {
            figures::validate(&study, f).map_err(|m| invalid(format!("figures[{k}]"), m))?;
        }
        Ok(study)
    }

    /// Index of a grid variable by name.
    pub fn variable(&self, name: &str) -> Option<usize> {
        self.variables.iter().position(|v| v.name == name)
    }

    /// Index of an output by name.
    pub fn output(&self, name: &str) -> Option<usize> {
        self.outputs.iter().position(|o| o.name() == name)
    }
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
    fn scientific_labels() {
        use figures::sci;
        assert_eq!(sci(1e4), "10⁴");
        assert_eq!(sci(4.6415888e4), "4.6×10⁴");
        assert_eq!(sci(2e5), "2×10⁵");
        assert_eq!(sci(0.05), "0.05");
        assert_eq!(sci(20.0), "20");
        assert_eq!(sci(100.0), "10²");
        assert_eq!(figures::log_ticks(1e5, 1e6), [1e5, 2e5, 5e5, 1e6]);
    }
}
