//! The RON study format: the types mirror the file exactly (`deny_unknown_fields`).
//!
//! A study names a base model, the parameters to vary (the grid is the Cartesian product of the
//! axes, the first axis varying slowest), what to record at each point, the feasibility rules
//! and the figures. Values are SI (m, N/m) like the model file.

use serde::Deserialize;

/// A whole study file.
#[derive(Debug, Clone, Deserialize)]
#[serde(rename = "Study", deny_unknown_fields)]
pub struct StudySpec {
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
    /// The grid axes; the grid is their Cartesian product, the first axis varying slowest.
    pub vary: Vec<AxisSpec>,
    /// What to record at each grid point (besides the varied values).
    pub outputs: Vec<OutputSpec>,
    /// Feasibility rules; a point is feasible when it satisfies all of them.
    #[serde(default)]
    pub feasible: Vec<RuleSpec>,
    /// Figures to draw from the results.
    #[serde(default)]
    pub figures: Vec<FigureSpec>,
}

/// A set of values along one axis.
#[derive(Debug, Clone, Deserialize)]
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
}

/// One axis of the grid.
#[derive(Debug, Clone, Deserialize)]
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

/// A depth along the follicle.
#[derive(Debug, Clone, Deserialize)]
pub enum DepthSpec {
    /// The value of a model parameter (e.g. `Param("x_rs")`), in m.
    Param(String),
    /// A depth in m from the follicle base.
    Metres(f64),
    /// A fraction of the whisker chain inside the follicle, from the base (0 = base, 1 = entrance).
    Fraction(f64),
}

/// One recorded quantity.
#[derive(Debug, Clone, Deserialize)]
pub enum OutputSpec {
    /// r(x) at a depth; CSV column `<name>_m`.
    R {
        /// Column stem (e.g. "r_rs").
        name: String,
        /// Where.
        at: DepthSpec,
    },
    /// The force k·r of a spring joining whisker and wall (positive when the whisker presses
    /// against the tissue on the side opposite to the deflection); CSV column `<name>_N`.
    SpringForce {
        /// Column stem (e.g. "f_k3").
        name: String,
        /// The spring element's name in the model.
        spring: String,
    },
    /// The shape class C / S1 / S2 and the number of sign changes (columns `shape`, `sign_changes`).
    Shape,
    /// The whole profile r(x), written to `profiles.csv` with `samples` evenly spaced depths
    /// (samples − 1 must divide 500, e.g. 51, 101, 501).
    Profiles {
        /// Depths per profile.
        samples: usize,
    },
}

/// Which side of the follicle.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
pub enum SideSpec {
    /// r > 0: the whisker moves opposite to the deflection.
    OppositeToDeflection,
    /// r < 0: the whisker moves in the deflection's direction.
    WithDeflection,
}

/// A feasibility rule.
#[derive(Debug, Clone, Deserialize)]
pub enum RuleSpec {
    /// |r(at)| < `below` (m).
    MaxAbsR {
        /// Where.
        at: DepthSpec,
        /// Strict upper bound, in m.
        below: f64,
    },
    /// r keeps one sign, on the given side, over the depth window [from, to] (every profile
    /// sample in the window, and both ends).
    OneSign {
        /// Window start.
        from: DepthSpec,
        /// Window end.
        to: DepthSpec,
        /// The side r must stay on.
        side: SideSpec,
    },
}

/// How profiles are coloured in a profile figure.
#[derive(Debug, Clone, Deserialize)]
pub enum ColoringSpec {
    /// By a grid variable, on a log colour scale with a colour bar.
    LogScale(String),
    /// By the imbalance max(v, 1/v) of a positive ratio variable, on a log scale from 1
    /// (balanced, orange) to the largest imbalance (blue), as in the paper's Fig 7F.
    Balance(String),
    /// All in gray, with the point of each shape class (C, S1, S2) whose r(RS) is the class
    /// median highlighted (the paper's Fig 6A).
    ShapeExamples,
    /// Feasible profiles coloured by shape, infeasible ones in gray (Fig 6B).
    FeasibleByShape,
}

/// A figure of a study (written as `<file>.svg` and `<file>.png`).
#[derive(Debug, Clone, Deserialize)]
pub enum FigureSpec {
    /// Shaded bands of r(x): one band per value of `color_by`, spanning all values of `band_over`,
    /// one panel per value of `panel_by` (the paper's Fig 5).
    Bands {
        /// File stem.
        file: String,
        /// The variable whose values make a band's extent.
        band_over: String,
        /// One panel per value.
        panel_by: String,
        /// One colour per value (log scale).
        color_by: String,
    },
    /// All profiles r(x) in one panel.
    Profiles {
        /// File stem.
        file: String,
        /// Colouring.
        coloring: ColoringSpec,
        /// Panel title (after the study description).
        #[serde(default)]
        title: String,
    },
    /// The grid of two variables on log axes, points marked by shape and feasibility (Fig 6C).
    ShapeMap {
        /// File stem.
        file: String,
        /// Horizontal variable.
        x: String,
        /// Vertical variable.
        y: String,
    },
    /// r at a depth (left axis) and the relative change of a spring force (right axis) against a
    /// variable on a log axis (Fig 8B).
    Response {
        /// File stem.
        file: String,
        /// Horizontal variable.
        x: String,
        /// An `R` output name (left axis, µm).
        r: String,
        /// A `SpringForce` output name (right axis, % of the first point).
        force: String,
    },
}
