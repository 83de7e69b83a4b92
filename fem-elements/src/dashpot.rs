//! The two-DOF linear viscous dashpot.

use fem_core::{Dof, Element};

use crate::error::{ElementError, non_negative};

/// A linear viscous dashpot between two DOFs of the same kind:
///
/// ```text
/// C = c · ⎡ 1  −1 ⎤
///         ⎣−1   1 ⎦
/// ```
///
/// with local DOF order `[a, b]`; its force is c (v_b − v_a), positive in extension. Damping
/// coefficient c in N·s/m (N·m·s/rad for rotations). It has no stiffness and no mass, so it
/// changes no static result (Clough & Penzien, *Dynamics of Structures*, 1993, §1-5; the dashpot
/// of a Kelvin–Voigt element when placed beside a [`crate::Spring`]).
#[derive(Debug, Clone, PartialEq)]
pub struct Dashpot {
    dofs: [Dof; 2],
    /// Damping coefficient c, in N·s/m (translational) or N·m·s/rad (rotational).
    pub damping: f64,
}

impl Dashpot {
    /// A dashpot of coefficient `damping` (finite, ≥ 0) between DOFs `a` and `b`.
    pub fn try_new(a: Dof, b: Dof, damping: f64) -> Result<Self, ElementError> {
        if a == b || a.kind != b.kind {
            return Err(ElementError {
                element: "dashpot",
                field: "end DOFs",
                value: f64::NAN,
                requirement: "two different DOFs of the same kind",
            });
        }
        Ok(Self { dofs: [a, b], damping: non_negative("dashpot", "damping (N s/m)", damping)? })
    }

    /// The force c (v_b − v_a), in N, for end velocities in m/s.
    pub fn force(&self, v_a: f64, v_b: f64) -> f64 {
        self.damping * (v_b - v_a)
    }
}

impl Element for Dashpot {
    fn dofs(&self) -> &[Dof] {
        &self.dofs
    }

    fn stiffness_into(&self, k: &mut [f64]) {
        k.fill(0.0);
    }

    /// Its entries are exact in f64 (±k, or zero): promoted, they carry no rounding.
    fn extended_stiffness_is_exact_in_rigid_motions(&self) -> bool {
        true
    }

    fn damping_into(&self, c: &mut [f64]) {
        let s = self.damping;
        c.copy_from_slice(&[s, -s, -s, s]);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use fem_core::{DofKind, MassLumping, MatrixKind, NodeId};

    #[test]
    fn damping_matrix_and_force() {
        let uy = |n| Dof::new(NodeId(n), DofKind::Uy);
        let d = Dashpot::try_new(uy(0), uy(1), 2.5).unwrap();
        let mut c = [0.0; 4];
        d.matrix_into(MatrixKind::Damping, &mut c);
        assert_eq!(c, [2.5, -2.5, -2.5, 2.5]);
        d.matrix_into(MatrixKind::Stiffness, &mut c);
        assert_eq!(c, [0.0; 4]);
        d.matrix_into(MatrixKind::Mass(MassLumping::Consistent), &mut c);
        assert_eq!(c, [0.0; 4]);
        assert_eq!(d.force(1.0, 3.0), 5.0);
        assert!(Dashpot::try_new(uy(0), uy(1), -1.0).is_err());
        assert!(Dashpot::try_new(uy(0), uy(0), 1.0).is_err());
        assert!(Dashpot::try_new(uy(0), Dof::new(NodeId(1), DofKind::Rz), 1.0).is_err());
    }
}
