//! The follicle plugin's study items: r-based outputs, rules and figures (RON variants that a
//! study file names next to the generic ones of [`fem_model::study::spec`]).

use serde::Deserialize;

/// A depth along the follicle.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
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
#[serde(deny_unknown_fields)]
pub enum OutputSpec {
    /// r(x) at a depth; CSV column `<name>_m` (`<name>_rad` for the `Angle` component).
    R {
        /// Column stem (e.g. "r_rs").
        name: String,
        /// Where.
        at: DepthSpec,
        /// Which part of r (default `Along`; the others need a `dimension: Space` follicle).
        #[serde(default)]
        component: RComponent,
    },
    /// The shape class C / S1 / S2 and the number of sign changes (columns `shape`, `sign_changes`).
    Shape,
    /// The shaft's load on the follicle at the entrance ([`crate::entrance`]), in N or N·m;
    /// CSV column `<name>_N` (`<name>_N·m` for `Moment`).
    Entrance {
        /// Column stem (e.g. "entrance_fy").
        name: String,
        /// Which component.
        component: EntranceComponent,
    },
    /// The whole profile r(x), written to `profiles.csv` with `samples` evenly spaced depths
    /// (samples − 1 must divide 500, e.g. 51, 101, 501).
    Profiles {
        /// Depths per profile.
        samples: usize,
    },
}

/// A component of the entrance load (global axes).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
pub enum EntranceComponent {
    /// Force along x, N.
    Fx,
    /// Force along y, N.
    Fy,
    /// Moment about z, N·m.
    Moment,
}

/// Which part of r an `R` output records. In a Space model r is a vector across the whisker
/// axis; `Along` is its component along the follicle's `direction` ψ (the planar r).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize)]
pub enum RComponent {
    /// Along (0, cos ψ, sin ψ), in m: in Line and Plane models r itself.
    #[default]
    Along,
    /// Across ψ, along (0, −sin ψ, cos ψ), in m (Space).
    Across,
    /// |r|, in m (Space).
    Magnitude,
    /// The direction of r, in rad about x from +y toward +z, in (−π, π] (Space).
    Angle,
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
#[serde(deny_unknown_fields)]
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
#[serde(deny_unknown_fields)]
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
    /// As `FeasibleByShape`, with feasible C shapes in dark gray as in the paper's Fig 9A; when
    /// no C shape is feasible, the C shape nearest to feasibility (smallest |r(RS)|) is drawn
    /// thick in dark gray and labelled infeasible.
    RelaxedByShape,
}

/// A figure of a study (written as `<file>.svg` and `<file>.png`).
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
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
        /// One colour per value (up to four: distinct hues, each with its own edge dash; more: an
        /// ordered ramp).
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
    /// The grid of two variables, points marked by shape and feasibility (Fig 6C); each axis is
    /// log or linear as its values are spaced, lengths linear in mm or µm.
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
    /// r at a depth (µm) against the push of an object (mm), one curve per value of `group`,
    /// each with the linear prediction (the tangent at zero push) beside it
    /// ([`crate::push_figure`]).
    PushResponse {
        /// File stem.
        file: String,
        /// The push: an output or grid variable, in m (e.g. a `Parameter` output of the pole's
        /// displacement).
        push: String,
        /// One curve per value of this grid variable.
        group: String,
        /// An `R` output name.
        r: String,
        /// Title (after the study description).
        #[serde(default)]
        title: String,
    },
}

fem_model::derived_variants!(OutputSpec, ["R", "Shape", "Profiles", "Entrance"]);
fem_model::derived_variants!(RuleSpec, ["MaxAbsR", "OneSign"]);
fem_model::derived_variants!(FigureSpec, ["Bands", "Profiles", "ShapeMap", "Response", "PushResponse"]);
