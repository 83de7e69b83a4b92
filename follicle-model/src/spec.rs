//! The model file format: serde types that mirror the RON text one to one.
//!
//! Every numeric field is a [`ValueSpec`]: a literal number or an expression over the model's
//! named parameters (see [`crate::expr`]). Units are SI unless a parameter's `unit` says otherwise
//! (the only non-SI parameter in the shipped models is an angle in degrees, converted where it is
//! used with `* pi / 180`).

use fem_core::DofKind;
use serde::{Deserialize, Serialize};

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

/// A whole model file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, rename = "Model")]
pub struct ModelSpec {
    /// Must equal [`SCHEMA_VERSION`].
    pub schema_version: u32,
    /// Short identifier of the model.
    pub name: String,
    /// Free text: what the model is and where it comes from.
    #[serde(default)]
    pub description: String,
    /// Named parameters, referred to by name from everything below.
    pub parameters: Vec<ParameterSpec>,
    /// Nodes, each with a position along the x axis.
    pub nodes: Vec<NodeSpec>,
    /// Optional explicit global DOF order; by default DOFs are numbered node by node in the order
    /// of `nodes`, and within a node in the order Ux, Uy, Rz.
    #[serde(default)]
    pub dof_order: Option<Vec<(String, DofKind)>>,
    /// The elements.
    pub elements: Vec<ElementSpec>,
    /// Dirichlet constraints (fixed or prescribed DOFs).
    #[serde(default)]
    pub constraints: Vec<ConstraintSpec>,
    /// Nodal loads.
    #[serde(default)]
    pub loads: Vec<LoadSpec>,
    /// Penalty stiffness β used by the penalty method, in N/m (the paper: β = 1e7·E, with E's
    /// number; Eqs. 5–6). Default: `"1e7 * E"` if a parameter `E` exists.
    #[serde(default)]
    pub penalty: Option<ValueSpec>,
    /// Follicle post-processing: which nodes are the whisker and the wall, and where the
    /// anatomical landmarks are.
    #[serde(default)]
    pub follicle: Option<FollicleSpec>,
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

/// A node.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, rename = "Node")]
pub struct NodeSpec {
    /// Unique name.
    pub name: String,
    /// Position along the x axis (the whisker axis), in m.
    pub x: ValueSpec,
}

/// A beam cross-section.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub enum SectionSpec {
    /// Solid circle of the given radius (m): I = π R⁴ / 4.
    Circular {
        /// Radius, in m.
        radius: ValueSpec,
    },
    /// Any section, given by its second moment of area (m⁴).
    General {
        /// Second moment of area I, in m⁴.
        second_moment_of_area: ValueSpec,
    },
}

/// An element.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub enum ElementSpec {
    /// Euler–Bernoulli beam between two nodes (length from their x positions).
    Beam {
        /// Unique element name.
        name: String,
        /// Start node (smaller x).
        from: String,
        /// End node (larger x).
        to: String,
        /// Young's modulus, in Pa.
        youngs_modulus: ValueSpec,
        /// Cross-section.
        section: SectionSpec,
    },
    /// Stiff beam standing for a rigid body: EI = rigid_factor × E·I of the given section.
    RigidBeam {
        /// Unique element name.
        name: String,
        /// Start node (smaller x).
        from: String,
        /// End node (larger x).
        to: String,
        /// Reference Young's modulus, in Pa.
        youngs_modulus: ValueSpec,
        /// Reference cross-section.
        section: SectionSpec,
        /// Multiplier of the reference EI (dimensionless).
        rigid_factor: ValueSpec,
    },
    /// Linear spring between the same DOF of two nodes (Eq. 3).
    Spring {
        /// Unique element name.
        name: String,
        /// First node.
        from: String,
        /// Second node.
        to: String,
        /// Stiffness, in N/m (N·m/rad for `dof: Rz`).
        stiffness: ValueSpec,
        /// Which DOF the spring connects (default Uy, the transverse translation).
        #[serde(default = "default_spring_dof")]
        dof: DofKind,
    },
}

fn default_spring_dof() -> DofKind {
    DofKind::Uy
}

impl ElementSpec {
    /// The element's name.
    pub fn name(&self) -> &str {
        match self {
            ElementSpec::Beam { name, .. } | ElementSpec::RigidBeam { name, .. } | ElementSpec::Spring { name, .. } => {
                name
            }
        }
    }
}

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
        /// Prescribed value, in m or rad.
        value: ValueSpec,
    },
}

/// A nodal load.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub enum LoadSpec {
    /// A force (N, on Ux/Uy) or moment (N·m, on Rz) at a node.
    Force {
        /// Node name.
        node: String,
        /// DOF kind.
        dof: DofKind,
        /// Magnitude, in N or N·m.
        value: ValueSpec,
    },
}

/// Post-processing description of a follicle: two beam chains and the landmarks.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, rename = "Follicle")]
pub struct FollicleSpec {
    /// Whisker nodes inside the follicle, from the base (smallest x) to the entrance.
    pub whisker: Vec<String>,
    /// Follicle-wall nodes, from the base to the apex, covering the whisker's span.
    pub wall: Vec<String>,
    /// Depth at which r is reported (the ring sinus), in m.
    pub rs: ValueSpec,
    /// Named depths drawn on figures, e.g. ("HB", "x_hb"), in m.
    #[serde(default)]
    pub landmarks: Vec<(String, ValueSpec)>,
}
