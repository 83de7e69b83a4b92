//! The two-DOF linear spring (the paper's Eq. 3).

use fem_core::{Dof, Element};

use crate::error::{ElementError, non_negative};

/// A linear spring between two DOFs of the same kind:
///
/// ```text
/// K = k · ⎡ 1  −1 ⎤
///         ⎣−1   1 ⎦
/// ```
///
/// with local DOF order `[a, b]` (Luo et al. 2021, Eq. 3). Its force is k (u_b − u_a), positive in
/// tension. Stiffness in N/m for translations (N·m/rad for rotations). A zero stiffness is
/// allowed: it stands for a spring removed from a model without changing its topology.
#[derive(Debug, Clone, PartialEq)]
pub struct Spring {
    dofs: [Dof; 2],
    /// Stiffness k, in N/m (translational) or N·m/rad (rotational).
    pub stiffness: f64,
}

impl Spring {
    /// A spring of `stiffness` between DOFs `a` and `b`.
    pub fn try_new(a: Dof, b: Dof, stiffness: f64) -> Result<Self, ElementError> {
        if a == b || a.kind != b.kind {
            return Err(ElementError {
                element: "spring",
                field: "end DOFs",
                value: f64::NAN,
                requirement: "two different DOFs of the same kind",
            });
        }
        Ok(Self { dofs: [a, b], stiffness: non_negative("spring", "stiffness (N/m)", stiffness)? })
    }

    /// The force k (u_b − u_a), in N (tension positive), for end displacements in m.
    pub fn force(&self, u_a: f64, u_b: f64) -> f64 {
        self.stiffness * (u_b - u_a)
    }
}

impl Element for Spring {
    fn dofs(&self) -> &[Dof] {
        &self.dofs
    }

    fn stiffness_into(&self, k: &mut [f64]) {
        let s = self.stiffness;
        k.copy_from_slice(&[s, -s, -s, s]);
    }
}
