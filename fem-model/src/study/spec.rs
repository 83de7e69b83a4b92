//! The RON study format: the types mirror the file exactly (`deny_unknown_fields`).
//!
//! A study names a base model, the parameters to vary (the grid is the Cartesian product of the
//! axes, the first axis varying slowest), what to record at each point, the feasibility rules
//! and the figures. Values are SI (m, N/m) like the model file.

use fem_core::DofKind;
use serde::Deserialize;
use serde::de::VariantAccess;

use crate::plugin::{Item, NoVariants, Variants, struct_variant};
use crate::results::{Component, End};

/// A whole study file, with the study items `O`, `R`, `F` of a plugin.
#[derive(Debug, Clone, Deserialize)]
#[serde(rename = "Study", deny_unknown_fields, bound(deserialize = "O: Variants, R: Variants, F: Variants"))]
pub struct StudySpec<O = NoVariants, R = NoVariants, F = NoVariants> {
    /// Format version; must be 1.
    pub schema_version: u32,
    /// Short identifier, used in messages and as the default output folder name.
    pub name: String,
    /// One-line description (figure titles start with it).
    #[serde(default)]
    pub description: String,
    /// The base model file, relative to the study file.
    pub model: String,
    /// Parameters held at a value other than the model's for the whole study (SI).
    #[serde(default)]
    pub fixed: Vec<(String, f64)>,
    /// How the points are chosen (default `Grid`: the Cartesian product of `vary`).
    #[serde(default)]
    pub design: DesignSpec,
    /// The axes: for a `Grid` their values, whose Cartesian product is the grid (the first axis
    /// varying slowest); for a sampled design their ranges. Empty for a `Table`.
    #[serde(default)]
    pub vary: Vec<AxisSpec>,
    /// Most points the study may have (default [`super::DEFAULT_MAX_POINTS`], 10⁸): raise it
    /// for a larger run on purpose.
    #[serde(default)]
    pub max_points: Option<u64>,
    /// What to record at each grid point (besides the varied values).
    pub outputs: Vec<Item<OutputSpec, O>>,
    /// Feasibility rules; a point is feasible when it satisfies all of them.
    #[serde(default)]
    pub feasible: Vec<Item<RuleSpec, R>>,
    /// Figures to draw from the results.
    #[serde(default)]
    pub figures: Vec<Item<FigureSpec, F>>,
}

/// How a study chooses its points. Every design is reproducible from the study file: a
/// sampled design's point `i` depends only on its seed and `i`.
#[derive(Debug, Clone, Default, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub enum DesignSpec {
    /// The Cartesian product of the axes' values (`List`, `Linear`, `Log`).
    #[default]
    Grid,
    /// `points` independent uniform samples of the axes' ranges (`Uniform`, `LogUniform`).
    Random {
        /// Number of points (≥ 1).
        points: u64,
        /// Seed of the generator.
        seed: u64,
    },
    /// A Latin hypercube of `points` samples: each axis's range cut into `points` equal strata
    /// (in log for `LogUniform`), each stratum sampled once, strata shuffled per axis.
    LatinHypercube {
        /// Number of points (≥ 1, below 2³²).
        points: u64,
        /// Seed of the shuffles and the jitter.
        seed: u64,
    },
    /// The first `points` points of an Owen-scrambled Sobol sequence (Burley 2020, the
    /// `sobol_burley` crate): low-discrepancy, so sums over the points converge faster than
    /// random draws; fewer than 2³² points, at most 256 sampled inputs; coordinates have 24-bit
    /// resolution (the crate's f32), enough for any stated parameter range.
    Sobol {
        /// Number of points (≥ 1, below 2³²; a power of two keeps the balance properties).
        points: u64,
        /// Seed of the scrambling.
        seed: u64,
    },
    /// Saltelli's design for Sobol sensitivity indices: `base` independent pairs of points
    /// (A, B) and, for each of the k sampled inputs, A with that input taken from B:
    /// base × (k + 2) points, whose indices `sensitivity.csv` reports.
    Saltelli {
        /// Number of base points N (≥ 2).
        base: u64,
        /// Seed of the draws.
        seed: u64,
        /// Bootstrap resamples for the confidence intervals (default 200; 1 to
        /// [`MAX_RESAMPLES`](crate::study::MAX_RESAMPLES)).
        #[serde(default = "default_resamples")]
        resamples: usize,
    },
    /// The points of a CSV table: a header of parameter names (or the `results.csv` column
    /// names `<param>_<unit>`), one row of SI values per point; `vary` stays empty.
    Table {
        /// The table, relative to the study file.
        file: String,
    },
}

fn default_resamples() -> usize {
    200
}

/// A set of values along one axis.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub enum ValuesSpec {
    /// Explicit values.
    List(Vec<f64>),
    /// `points` values evenly spaced from `from` to `to` (inclusive).
    Linear {
        /// First value.
        from: f64,
        /// Last value.
        to: f64,
        /// Number of values (≥ 1; 1 gives `from`).
        points: usize,
    },
    /// `points` values evenly spaced in log10 from `from` to `to` (both > 0, inclusive).
    Log {
        /// First value (> 0).
        from: f64,
        /// Last value (> 0).
        to: f64,
        /// Number of values (≥ 1; 1 gives `from`).
        points: usize,
    },
    /// A range sampled uniformly, for a sampled design (`Random`, `LatinHypercube`).
    Uniform {
        /// Lower end.
        from: f64,
        /// Upper end (≥ `from`).
        to: f64,
    },
    /// A range sampled uniformly in log10 (both ends > 0), for a sampled design.
    LogUniform {
        /// Lower end (> 0).
        from: f64,
        /// Upper end (≥ `from`).
        to: f64,
    },
}

/// One axis of the grid.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub enum AxisSpec {
    /// One model parameter takes the given values.
    Param {
        /// Parameter name in the model.
        name: String,
        /// Its values, in the parameter's unit.
        values: ValuesSpec,
    },
    /// Two parameters coupled by their sum and ratio: `a + b = sum`, `a / b = ratio`, i.e.
    /// a = sum·ratio/(1 + ratio), b = sum/(1 + ratio). The axis runs over every (sum, ratio)
    /// pair, sum varying slowest. Its variables are named `a+b` and `a/b` (e.g. `k5+k6`).
    SumRatio {
        /// First parameter (e.g. "k5").
        a: String,
        /// Second parameter (e.g. "k6").
        b: String,
        /// Values of a + b, in the parameters' unit.
        sum: ValuesSpec,
        /// Values of a / b (dimensionless, > 0).
        ratio: ValuesSpec,
    },
}

/// A generic recorded quantity (any model). Columns are `<name>_<unit>`, SI.
#[derive(Debug, Clone)]
pub enum OutputSpec {
    /// The value of a DOF, in m or rad: `Dof(name: "tip", node: "B", dof: Uy)`.
    Dof(DofOutput),
    /// The reaction at a constrained DOF, in N or N·m: `Reaction(name: "root_moment", node: "A", dof: Rz)`.
    Reaction(DofOutput),
    /// A spring's force k·(u_to − u_from), in N, tension positive: `SpringForce(name: "f3", spring: "k3")`.
    SpringForce(SpringOutput),
    /// An element end force in its local frame: `EndForce(name: "m_root", element: "e1", end: From, component: Moment)`.
    EndForce(EndForceOutput),
    /// A parameter's value, in its unit: `Parameter(name: "I", param: "I")`.
    Parameter(ParameterOutput),
}

/// Fields of [`OutputSpec::Dof`] and [`OutputSpec::Reaction`].
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DofOutput {
    /// Column stem.
    pub name: String,
    /// Node name.
    pub node: String,
    /// DOF kind.
    pub dof: DofKind,
}

/// Fields of [`OutputSpec::SpringForce`].
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SpringOutput {
    /// Column stem.
    pub name: String,
    /// The spring element's name.
    pub spring: String,
}

/// Fields of [`OutputSpec::EndForce`].
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EndForceOutput {
    /// Column stem.
    pub name: String,
    /// The element's name.
    pub element: String,
    /// Which end.
    pub end: End,
    /// Which component.
    pub component: Component,
}

/// Fields of [`OutputSpec::Parameter`].
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ParameterOutput {
    /// Column stem.
    pub name: String,
    /// The parameter's name.
    pub param: String,
}

impl OutputSpec {
    /// The column stem.
    pub fn name(&self) -> &str {
        match self {
            OutputSpec::Dof(o) | OutputSpec::Reaction(o) => &o.name,
            OutputSpec::SpringForce(o) => &o.name,
            OutputSpec::EndForce(o) => &o.name,
            OutputSpec::Parameter(o) => &o.name,
        }
    }
}

impl Variants for OutputSpec {
    const NAMES: &'static [&'static str] = &["Dof", "Reaction", "SpringForce", "EndForce", "Parameter"];
    fn deserialize_variant<'de, V: VariantAccess<'de>>(name: &str, v: V) -> Result<Self, V::Error> {
        Ok(match name {
            "Dof" => OutputSpec::Dof(struct_variant(v)?),
            "Reaction" => OutputSpec::Reaction(struct_variant(v)?),
            "SpringForce" => OutputSpec::SpringForce(struct_variant(v)?),
            "EndForce" => OutputSpec::EndForce(struct_variant(v)?),
            _ => OutputSpec::Parameter(struct_variant(v)?),
        })
    }
}

/// A generic feasibility rule.
#[derive(Debug, Clone)]
pub enum RuleSpec {
    /// `min ≤ output ≤ max` (either bound optional), in the output's SI unit:
    /// `Bounds(output: "tip", max: 1e-3)`.
    Bounds(BoundsRule),
}

/// Fields of [`RuleSpec::Bounds`].
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BoundsRule {
    /// An output name of the study.
    pub output: String,
    /// Lower bound (inclusive), SI.
    #[serde(default)]
    pub min: Option<f64>,
    /// Upper bound (inclusive), SI.
    #[serde(default)]
    pub max: Option<f64>,
}

impl Variants for RuleSpec {
    const NAMES: &'static [&'static str] = &["Bounds"];
    fn deserialize_variant<'de, V: VariantAccess<'de>>(_: &str, v: V) -> Result<Self, V::Error> {
        Ok(RuleSpec::Bounds(struct_variant(v)?))
    }
}

/// A generic study figure (written as `<file>.svg` and `<file>.png`).
#[derive(Debug, Clone)]
pub enum FigureSpec {
    /// Outputs against a grid variable, one curve per output (one panel; log axes optional):
    /// `Curve(file: "tip", x: "E", y: ["tip"], log_x: true)`. Over a multi-axis grid, one curve
    /// per value of the other variables.
    Curve(CurveFigure),
    /// One output over two grid variables as a colour map:
    /// `HeatMap(file: "map", x: "k2", y: "k3", value: "r_rs")`.
    HeatMap(HeatMapFigure),
}

/// Fields of [`FigureSpec::Curve`].
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CurveFigure {
    /// File stem (a plain name: letters, digits, `-`, `_`, `.`).
    pub file: String,
    /// The grid variable on the horizontal axis.
    pub x: String,
    /// Output names on the vertical axis.
    pub y: Vec<String>,
    /// Log horizontal axis (default: linear).
    #[serde(default)]
    pub log_x: bool,
    /// Log vertical axis (default: linear; needs positive values).
    #[serde(default)]
    pub log_y: bool,
    /// Title (default: the study description).
    #[serde(default)]
    pub title: String,
}

/// Fields of [`FigureSpec::HeatMap`].
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HeatMapFigure {
    /// File stem.
    pub file: String,
    /// Horizontal grid variable.
    pub x: String,
    /// Vertical grid variable.
    pub y: String,
    /// The output shown as colour.
    pub value: String,
    /// Title (default: the study description).
    #[serde(default)]
    pub title: String,
}

impl FigureSpec {
    /// The file stem.
    pub fn file(&self) -> &str {
        match self {
            FigureSpec::Curve(f) => &f.file,
            FigureSpec::HeatMap(f) => &f.file,
        }
    }
}

impl Variants for FigureSpec {
    const NAMES: &'static [&'static str] = &["Curve", "HeatMap"];
    fn deserialize_variant<'de, V: VariantAccess<'de>>(name: &str, v: V) -> Result<Self, V::Error> {
        Ok(match name {
            "Curve" => FigureSpec::Curve(struct_variant(v)?),
            _ => FigureSpec::HeatMap(struct_variant(v)?),
        })
    }
}
