//! The model file format: serde types that mirror the RON text one to one.
//!
//! Every numeric field is a [`ValueSpec`]: a literal number or an expression over the model's
//! named parameters (see [`crate::expr`]). Units are SI unless a parameter's `unit` says otherwise
//! (the only non-SI parameter in the shipped models is an angle in degrees, converted where it is
//! used with `* pi / 180`).

use fem_core::{DofKind, MassLumping};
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
    /// Another model file (relative to this one) that this one starts from; see
    /// [`crate::compose`]. Entries below with an inherited name replace the inherited ones.
    #[serde(default)]
    pub extends: Option<String>,
    /// Names of inherited parameters, nodes or elements to delete (needs `extends`).
    #[serde(default)]
    pub remove: Vec<String>,
    /// Named parameters, referred to by name from everything below.
    #[serde(default)]
    pub parameters: Vec<ParameterSpec>,
    /// Nodes, each with a position along the x axis.
    #[serde(default)]
    pub nodes: Vec<NodeSpec>,
    /// Optional explicit global DOF order; by default DOFs are numbered node by node in the order
    /// of `nodes`, and within a node in the order Ux, Uy, Rz.
    #[serde(default)]
    pub dof_order: Option<Vec<(String, DofKind)>>,
    /// The elements.
    #[serde(default)]
    pub elements: Vec<ElementSpec>,
    /// Named load cases: extra loads and constraints applied only when the case is selected
    /// (`follicle solve --case NAME`). A case's constraint replaces the model's on the same DOF.
    #[serde(default)]
    pub load_cases: Vec<LoadCaseSpec>,
    /// Generators of nodes and elements (beam chains, springs along a chain, included models),
    /// expanded in order after `extends`; see [`crate::compose`].
    #[serde(default)]
    pub generators: Vec<crate::compose::GeneratorSpec>,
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
    /// More follicles to post-process (e.g. the neighbours in a whisker row), each with a `name`.
    #[serde(default)]
    pub follicles: Vec<FollicleSpec>,
    /// Settings of dynamic analyses (mass lumping, Rayleigh damping). Optional: without it the
    /// mass matrix is consistent and there is no Rayleigh damping.
    #[serde(default)]
    pub dynamics: Option<DynamicsSpec>,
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
/// A static analysis (`follicle solve`) uses the value itself: the held value of a ramp, the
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
        /// Cross-section area A, in m² (needed only with a beam `density`).
        #[serde(default)]
        area: Option<ValueSpec>,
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
        /// Mass density ρ, in kg/m³ (default: massless). The beam's mass per length is ρA.
        #[serde(default)]
        density: Option<ValueSpec>,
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
    /// Euler–Bernoulli beam of solid circular section tapering linearly between the end radii.
    TaperedBeam {
        /// Unique element name.
        name: String,
        /// Start node (smaller x).
        from: String,
        /// End node (larger x).
        to: String,
        /// Young's modulus, in Pa.
        youngs_modulus: ValueSpec,
        /// Radius at `from`, in m.
        radius_from: ValueSpec,
        /// Radius at `to`, in m.
        radius_to: ValueSpec,
        /// Mass density ρ, in kg/m³ (default: massless).
        #[serde(default)]
        density: Option<ValueSpec>,
    },
    /// Linear viscous dashpot between the same DOF of two nodes (dynamics only).
    Dashpot {
        /// Unique element name.
        name: String,
        /// First node.
        from: String,
        /// Second node.
        to: String,
        /// Damping coefficient, in N·s/m (N·m·s/rad for `dof: Rz`).
        damping: ValueSpec,
        /// Which DOF the dashpot connects (default Uy).
        #[serde(default = "default_spring_dof")]
        dof: DofKind,
    },
    /// Point mass with optional rotary inertia at a node (dynamics only).
    PointMass {
        /// Unique element name.
        name: String,
        /// The node.
        node: String,
        /// Mass, in kg.
        mass: ValueSpec,
        /// Rotary inertia about z, in kg·m² (default 0: the element then uses only Uy).
        #[serde(default)]
        rotary_inertia: Option<ValueSpec>,
    },
}

fn default_spring_dof() -> DofKind {
    DofKind::Uy
}

impl ElementSpec {
    /// The element's name.
    pub fn name(&self) -> &str {
        match self {
            ElementSpec::Beam { name, .. }
            | ElementSpec::RigidBeam { name, .. }
            | ElementSpec::TaperedBeam { name, .. }
            | ElementSpec::Spring { name, .. }
            | ElementSpec::Dashpot { name, .. }
            | ElementSpec::PointMass { name, .. } => name,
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
        /// Prescribed value, in m or rad (the held value or amplitude of `time`).
        value: ValueSpec,
        /// Time history for transient analyses (default `Constant`).
        #[serde(default)]
        time: TimeSpec,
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
        /// Magnitude, in N or N·m (the held value or amplitude of `time`).
        value: ValueSpec,
        /// Time history for transient analyses (default `Constant`).
        #[serde(default)]
        time: TimeSpec,
    },
}

/// Post-processing description of a follicle: two beam chains and the landmarks.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, rename = "Follicle")]
pub struct FollicleSpec {
    /// A name for the report (needed for the entries of `follicles`).
    #[serde(default)]
    pub name: Option<String>,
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
