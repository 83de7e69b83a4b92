//! A stiff beam standing in for a rigid body (a stiff wall or bone segment).

use fem_core::{Dof, Element, NodeId};
use nalgebra::Matrix4;

use crate::beam::EulerBernoulliBeam;
use crate::error::{ElementError, positive};

/// A beam whose flexural rigidity is `rigid_factor` times a reference EI.
///
/// This is how Luo et al. (2021) model a stiff tissue wall: Eq. 2 with a much larger EI, so that the wall
/// moves almost only by translation and rotation. It is a penalty-like approximation of a rigid
/// body; its bending relative to the reference beam scales as 1/`rigid_factor`. Local DOF order
/// and sign convention are those of [`EulerBernoulliBeam`].
#[derive(Debug, Clone, PartialEq)]
pub struct RigidBeam {
    beam: EulerBernoulliBeam,
    /// The factor by which the reference EI is multiplied (dimensionless).
    pub rigid_factor: f64,
}

impl RigidBeam {
    /// A stiff beam from `a` to `b` of `length` (m) with EI = `rigid_factor` × `reference_rigidity`
    /// (N·m²).
    pub fn try_new(
        a: NodeId,
        b: NodeId,
        length: f64,
        reference_rigidity: f64,
        rigid_factor: f64,
    ) -> Result<Self, ElementError> {
        let rigid_factor = positive("rigid beam", "rigid_factor (-)", rigid_factor)?;
        let reference = positive("rigid beam", "reference flexural rigidity (N m^2)", reference_rigidity)?;
        let beam = EulerBernoulliBeam::try_new(a, b, length, reference * rigid_factor, 1.0)?;
        Ok(Self { beam, rigid_factor })
    }

    /// The underlying stiff beam.
    pub fn beam(&self) -> &EulerBernoulliBeam {
        &self.beam
    }

    /// The local stiffness matrix.
    pub fn local_stiffness(&self) -> Matrix4<f64> {
        self.beam.local_stiffness()
    }
}

impl Element for RigidBeam {
    fn dofs(&self) -> &[Dof] {
        self.beam.dofs()
    }

    fn stiffness_into(&self, k: &mut [f64]) {
        self.beam.stiffness_into(k)
    }

    fn stiffness_extended_into(&self, k: &mut [fem_core::DoubleDouble]) {
        self.beam.stiffness_extended_into(k)
    }

    fn extended_stiffness_is_exact_in_rigid_motions(&self) -> bool {
        self.beam.extended_stiffness_is_exact_in_rigid_motions()
    }
}
