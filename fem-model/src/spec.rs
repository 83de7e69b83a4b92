//! The model file format: serde types that mirror the RON text one to one.
//!
//! Every numeric field is a [`ValueSpec`]: a literal number or an expression over the model's
//! named parameters (see [`crate::expr`]). Units are SI unless a parameter's `unit` says otherwise
//! (the only non-SI parameter in the shipped models is an angle in degrees, converted where it is
//! used with `* pi / 180`).

use fem_core::{DofKind, MassLumping};
use serde::{Deserialize, Serialize};

pub use crate::nonlinear::{AnalysisSpec, ControlSpec};
pub use crate::plugin::{NoSections, Sections};

/// The current model-file schema version.
pub const SCHEMA_VERSION: u32 = 1;

/// A number, or an expression over parameters such as `"k_ext / (1 + ratio)"`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum ValueSpec {
    /// A literal number.
    Number(f64),
    /// An expression text.
    Text(String),
}

impl ValueSpec {
    /// The expression text of this value (a number is printed as written).
    pub fn text(&self) -> String {
        match self {
            ValueSpec::Number(v) => format!("{v:e}"),
            ValueSpec::Text(t) => t.clone(),
        }
    }
}

/// A whole model file, with the sections `S` of a plugin (none for plain models; the
/// a plugin adds its own top-level fields).
///
/// Deserialized field by field (see [`crate::plugin::Sections`]), so that an unknown field is
/// an error at its line and column, whichever of the generic or plugin fields it misspells.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ModelSpec<S = NoSections> {
    /// Must equal [`SCHEMA_VERSION`].
    pub schema_version: u32,
    /// Short identifier of the model.
    pub name: String,
    /// Free text: what the model is and where it comes from.
    pub description: String,
    /// Another model file (relative to this one) that this one starts from; see
    /// [`crate::compose`]. Entries below with an inherited name replace the inherited ones.
    pub extends: Option<String>,
    /// Names of inherited parameters, nodes or elements to delete (needs `extends`).
    pub remove: Vec<String>,
    /// Named parameters, referred to by name from everything below.
    pub parameters: Vec<ParameterSpec>,
    /// `Line` (default: nodes on the x axis, beams bending in x–y, DOFs Uy and Rz), `Plane`
    /// (frames in the x–y plane, DOFs Ux, Uy, Rz) or `Space` (all six DOFs). None: inherited
    /// from an extended model, else `Line`.
    pub dimension: Option<Dimension>,
    /// Nodes, each with a position (x, y, z).
    pub nodes: Vec<NodeSpec>,
    /// Optional explicit global DOF order; by default DOFs are numbered node by node in the order
    /// of `nodes`, and within a node in the order Ux, Uy, Rz.
    pub dof_order: Option<Vec<(String, DofKind)>>,
    /// The elements.
    pub elements: Vec<ElementSpec>,
    /// Named load cases: extra loads and constraints applied only when the case is selected
    /// (`--case NAME`). A case's constraint replaces the model's on the same DOF.
    pub load_cases: Vec<LoadCaseSpec>,
    /// Generators of nodes and elements (beam chains, springs along a chain, included models),
    /// expanded in order after `extends`; see [`crate::compose`].
    pub generators: Vec<crate::compose::GeneratorSpec>,
    /// Dirichlet constraints (fixed or prescribed DOFs).
    pub constraints: Vec<ConstraintSpec>,
    /// Nodal loads.
    pub loads: Vec<LoadSpec>,
    /// Penalty stiffness β used by the penalty method, in N/m (for rotations N·m/rad). Default:
    /// [`crate::model::DEFAULT_PENALTY_FACTOR`] times the largest diagonal entry of the
    /// assembled stiffness.
    pub penalty: Option<ValueSpec>,
    /// Settings of dynamic analyses (mass lumping, Rayleigh damping). Optional: without it the
    /// mass matrix is consistent and there is no Rayleigh damping.
    pub dynamics: Option<DynamicsSpec>,
    /// Which static analysis `solve` runs: `Linear` (default) or `Nonlinear(steps: ..,
    /// tolerance: .., ...)` (large rotations; see [`crate::nonlinear`]). None: inherited.
    pub analysis: Option<AnalysisSpec>,
    /// Contacts (a rigid pole against a chain of Plane beams; see [`crate::contacts`]). They
    /// act in the nonlinear solve only; a model with contacts solves nonlinearly.
    pub contacts: Vec<crate::contacts::ContactSpec>,
    /// The plugin's sections.
    pub sections: S,
    /// Which file each entry came from (filled by [`crate::compose`]; not part of the file).
    pub origins: Origins,
}

/// The file each entry of a composed model came from, so that an error in an inherited or
/// included entry names that file. Keys: `parameter NAME`, `node NAME`, `element NAME`,
/// `constraint NODE KIND`; loads by index.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Origins {
    /// Origin file by entry key.
    pub entries: std::collections::HashMap<String, String>,
    /// Origin file of each load, in order.
    pub loads: Vec<String>,
}

impl Origins {
    /// The file entry `key` came from, if recorded.
    pub fn of(&self, key: &str) -> Option<&str> {
        self.entries.get(key).map(String::as_str)
    }
}

/// The generic top-level fields of a model file, in the order of [`ModelSpec`].
pub const MODEL_FIELDS: &[&str] = &[
    "schema_version",
    "name",
    "description",
    "extends",
    "remove",
    "dimension",
    "parameters",
    "nodes",
    "dof_order",
    "elements",
    "load_cases",
    "generators",
    "constraints",
    "loads",
    "penalty",
    "dynamics",
    "analysis",
    "contacts",
];

impl<'de, S: Sections> Deserialize<'de> for ModelSpec<S> {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        d.deserialize_struct("Model", MODEL_FIELDS, ModelVisitor(std::marker::PhantomData))
    }
}

struct ModelVisitor<S>(std::marker::PhantomData<S>);

impl<'de, S: Sections> serde::de::Visitor<'de> for ModelVisitor<S> {
    type Value = ModelSpec<S>;

    fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        f.write_str("a Model(...)")
    }

    fn visit_map<A: serde::de::MapAccess<'de>>(self, mut map: A) -> Result<Self::Value, A::Error> {
        use serde::de::Error;
        let mut spec = ModelSpec::<S>::default();
        let (mut version, mut name) = (None, None);
        let mut seen: Vec<String> = Vec::new();
        while let Some(key) = map.next_key::<String>()? {
            if seen.contains(&key) {
                return Err(A::Error::custom(format!("field `{key}` is given twice; keep one")));
            }
            match key.as_str() {
                "schema_version" => version = Some(map.next_value()?),
                "name" => name = Some(map.next_value()?),
                "description" => spec.description = map.next_value()?,
                "extends" => spec.extends = map.next_value()?,
                "remove" => spec.remove = map.next_value()?,
                "dimension" => spec.dimension = Some(map.next_value()?),
                "parameters" => spec.parameters = map.next_value()?,
                "nodes" => spec.nodes = map.next_value()?,
                "dof_order" => spec.dof_order = map.next_value()?,
                "elements" => spec.elements = map.next_value()?,
                "load_cases" => spec.load_cases = map.next_value()?,
                "generators" => spec.generators = map.next_value()?,
                "constraints" => spec.constraints = map.next_value()?,
                "loads" => spec.loads = map.next_value()?,
                "penalty" => spec.penalty = map.next_value()?,
                "dynamics" => spec.dynamics = map.next_value()?,
                "analysis" => spec.analysis = Some(map.next_value()?),
                "contacts" => spec.contacts = map.next_value()?,
                other if S::FIELDS.contains(&other) => spec.sections.deserialize_field(other, &mut map)?,
                other => return Err(unknown_model_field::<A::Error>(other, S::FIELDS)),
            }
            seen.push(key);
        }
        spec.schema_version = version.ok_or_else(|| A::Error::missing_field("schema_version"))?;
        spec.name = name.ok_or_else(|| A::Error::missing_field("name"))?;
        Ok(spec)
    }
}

fn unknown_model_field<E: serde::de::Error>(field: &str, plugin: &[&str]) -> E {
    let known: Vec<&str> = MODEL_FIELDS.iter().chain(plugin).copied().collect();
    E::custom(format!(
        "unknown field `{field}` of Model; the fields are {} (a plugin's section is read by that plugin's \
         command, not by `fem`)",
        known.join(", ")
    ))
}

/// Model-level settings of modal and transient analyses.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, rename = "Dynamics")]
pub struct DynamicsSpec {
    /// Consistent (default) or lumped beam mass matrices.
    #[serde(default)]
    pub mass_lumping: MassLumping,
    /// Rayleigh damping C += α M: the mass coefficient α, in 1/s (default 0).
    #[serde(default)]
    pub rayleigh_mass: Option<ValueSpec>,
    /// Rayleigh damping C += β K: the stiffness coefficient β, in s (default 0).
    #[serde(default)]
    pub rayleigh_stiffness: Option<ValueSpec>,
}

/// The time history h(t) that multiplies a prescribed value or a load in a transient analysis.
/// A static analysis (`solve`) uses the value itself: the held value of a ramp, the
/// amplitude of a sine.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub enum TimeSpec {
    /// h = 1 from t = 0 on (default).
    #[default]
    Constant,
    /// Half-cosine ramp from 0 to 1 over `ramp` seconds, then hold.
    RampHold {
        /// Ramp duration, in s.
        ramp: ValueSpec,
    },
    /// h = sin(2π f t + phase).
    Sine {
        /// Frequency f, in Hz.
        frequency: ValueSpec,
        /// Phase, in rad (default 0).
        #[serde(default)]
        phase: Option<ValueSpec>,
    },
}

/// A named parameter.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, rename = "Param")]
pub struct ParameterSpec {
    /// Name used in expressions and with `--set NAME=VALUE`.
    pub name: String,
    /// Value or expression.
    pub value: ValueSpec,
    /// Unit of the value, e.g. "Pa", "m", "N/m", "deg", "-".
    pub unit: String,
    /// Where the number comes from (paper equation or text, a fit, an assumption).
    #[serde(default)]
    pub source: String,
}

/// The space a model lives in: which DOFs its nodes carry and how its elements are oriented.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub enum Dimension {
    /// Nodes on the x axis; beams carry transverse bending only (DOFs Uy, Rz), no axial DOFs.
    #[default]
    Line,
    /// Frames in the x–y plane: DOFs Ux, Uy, Rz; members at any angle in the plane.
    Plane,
    /// Frames in space: DOFs Ux, Uy, Uz, Rx, Ry, Rz.
    Space,
}

/// A node.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, rename = "Node")]
pub struct NodeSpec {
    /// Unique name.
    pub name: String,
    /// Position along the x axis, in m.
    pub x: ValueSpec,
    /// Position along y, in m (default 0; must be 0 in a `Line` model).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub y: Option<ValueSpec>,
    /// Position along z, in m (default 0; must be 0 in `Line` and `Plane` models).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub z: Option<ValueSpec>,
}

pub use crate::elements::{ElementSpec, SectionSpec};

/// A Dirichlet constraint.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub enum ConstraintSpec {
    /// The DOF is held at zero.
    Fix {
        /// Node name.
        node: String,
        /// DOF kind.
        dof: DofKind,
    },
    /// The DOF is prescribed to a value, in m (Ux, Uy) or rad (Rz).
    Prescribe {
        /// Node name.
        node: String,
        /// DOF kind.
        dof: DofKind,
        /// Prescribed value, in m or rad (the held value or amplitude of `time`).
        value: ValueSpec,
        /// Time history for transient analyses (default `Constant`).
        #[serde(default)]
        time: TimeSpec,
    },
}

/// The axes in which a distributed load's components are given.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub enum LoadAxes {
    /// Global x, y, z (default).
    #[default]
    Global,
    /// The member's local x (along it, from `from` to `to`), y and z (see `orientation`).
    Local,
}

/// A load: at a node, distributed along a beam, or the self-weight of every element with mass.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub enum LoadSpec {
    /// A force (N, on Ux/Uy) or moment (N·m, on Rz) at a node.
    Force {
        /// Node name.
        node: String,
        /// DOF kind.
        dof: DofKind,
        /// Magnitude, in N or N·m (the held value or amplitude of `time`).
        value: ValueSpec,
        /// Time history for transient analyses (default `Constant`).
        #[serde(default)]
        time: TimeSpec,
    },
    /// A load per unit length of a beam (`Beam`, `TaperedBeam` or `RigidBeam` in a `Plane` or
    /// `Space` model), varying linearly from `from` at the beam's `from` node to `to` at its
    /// `to` node; replaced by its consistent (work-equivalent) nodal loads.
    Distributed {
        /// Element name.
        element: String,
        /// Axes of the components (default `Global`).
        #[serde(default)]
        axes: LoadAxes,
        /// Components (x, y, z) at the beam's `from` node, in N/m (z must be 0 in `Plane`).
        from: [ValueSpec; 3],
        /// Components at the `to` node, in N/m (default: equal to `from`, a uniform load).
        #[serde(default)]
        to: Option<[ValueSpec; 3]>,
        /// Time history for transient analyses (default `Constant`).
        #[serde(default)]
        time: TimeSpec,
    },
    /// The weight of every element with mass in gravity (x, y, z) in m/s²: beams with a
    /// `density` (ρA per length, exact for a tapered beam's varying area), bars and point masses
    /// (`Plane` and `Space`; z must be 0 in `Plane`).
    SelfWeight {
        /// Gravitational acceleration vector, in m/s², e.g. (0, -9.81, 0).
        gravity: [ValueSpec; 3],
        /// Time history for transient analyses (default `Constant`).
        #[serde(default)]
        time: TimeSpec,
    },
}

/// A named load case: loads and prescribed motions added to the model when selected.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, rename = "LoadCase")]
pub struct LoadCaseSpec {
    /// Name used with `--case`.
    pub name: String,
    /// Loads added by the case.
    #[serde(default)]
    pub loads: Vec<LoadSpec>,
    /// Constraints added by the case (replacing the model's on the same node and DOF).
    #[serde(default)]
    pub constraints: Vec<ConstraintSpec>,
}
