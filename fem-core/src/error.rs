//! Errors of the FEM core.

use crate::dof::Dof;

/// Everything that can go wrong in numbering, assembly, constraint handling and solving.
///
/// DOFs are reported as [`Dof`] values; a model layer maps them back to its node names.
#[derive(Debug, thiserror::Error, Clone, PartialEq)]
pub enum CoreError {
    /// The imposed DOF order names a DOF twice.
    #[error("{dof} appears twice in the imposed DOF order; list each (node, kind) once")]
    DuplicateDof {
        /// The repeated DOF.
        dof: Dof,
    },
    /// An element uses a DOF the imposed order leaves out.
    #[error("{dof} is used by an element but missing from the imposed DOF order; add it")]
    MissingDof {
        /// The missing DOF.
        dof: Dof,
    },
    /// The imposed order names a DOF no element uses (it would have no stiffness).
    #[error("{dof} is in the imposed DOF order but no element uses it; remove it or connect an element to it")]
    UnusedDof {
        /// The unused DOF.
        dof: Dof,
    },
    /// A DOF was looked up that is not numbered.
    #[error("{dof} is not numbered: no element uses it")]
    UnknownDof {
        /// The DOF looked up.
        dof: Dof,
    },
    /// The same DOF carries two constraints.
    #[error("{dof} is constrained twice; keep one constraint per DOF")]
    DuplicateConstraint {
        /// The doubly constrained DOF.
        dof: Dof,
    },
    /// The system has a mechanism: a displacement pattern that costs no energy.
    #[error(
        "the system is singular: a mechanism (zero-energy mode) moves {}; constrain one of these DOFs or connect them to the rest with a stiffness",
        list(dofs)
    )]
    SingularSystem {
        /// The DOFs that take part in the mechanism, largest participation first.
        dofs: Vec<Dof>,
    },
    /// A matrix or vector entry is NaN or infinite.
    #[error("non-finite value in {what}; check the element parameters")]
    NonFinite {
        /// Which input held the value.
        what: String,
    },
    /// A vector passed in has the wrong length.
    #[error("{what} has length {got}, expected {expected}")]
    LengthMismatch {
        /// Which input.
        what: &'static str,
        /// Length passed.
        got: usize,
        /// Length required.
        expected: usize,
    },
    /// Analysis settings out of range (time step, end time, number of modes, ...).
    #[error("invalid analysis settings: {message}")]
    InvalidAnalysis {
        /// What is wrong and how to fix it.
        message: String,
    },
    /// The mass matrix is negative or not positive definite on the DOFs that carry mass.
    #[error(
        "the mass matrix is not positive definite on {}; check the densities, masses and rotary inertias there (they must be >= 0)",
        list(dofs)
    )]
    IndefiniteMass {
        /// The DOFs concerned.
        dofs: Vec<Dof>,
    },
    /// No free DOF carries mass, so there is nothing to vibrate.
    #[error("no free DOF carries mass; give the beams a density or add point masses")]
    NoMass,
    /// A failure inside the linear-algebra backend (out of memory, invalid structure).
    #[error("linear-algebra backend failed: {0}")]
    Backend(String),
}

fn list(dofs: &[Dof]) -> String {
    dofs.iter().map(ToString::to_string).collect::<Vec<_>>().join(", ")
}
