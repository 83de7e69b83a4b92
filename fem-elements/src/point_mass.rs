//! A point mass with rotary inertia at one node.

use fem_core::{Dof, DofKind, Element, MassLumping, NodeId};

use crate::error::{ElementError, non_negative};

/// A concentrated mass m (kg) with rotary inertia J (kg·m²) about z at one node:
///
/// ```text
/// M = ⎡ m  0 ⎤      local DOF order [Uy, Rz]
///     ⎣ 0  J ⎦
/// ```
///
/// The same matrix for both lumpings (it is already diagonal). With J = 0 the element connects
/// only `[Uy]`, so it can sit on a node that has no rotation DOF (a spring-only node). It has no
/// stiffness or damping (Clough & Penzien, *Dynamics of Structures*, 1993, §2-1).
#[derive(Debug, Clone, PartialEq)]
pub struct PointMass {
    dofs: [Dof; 6],
    /// Diagonal of the mass matrix, in the order of `dofs` (kg or kg·m²).
    diagonal: [f64; 6],
    n_dofs: usize,
    /// Translational mass m, in kg.
    pub mass: f64,
    /// Rotary inertia J about the z axis, in kg·m².
    pub rotary_inertia: f64,
}

impl PointMass {
    /// A point mass `mass` (kg, ≥ 0) with `rotary_inertia` (kg·m², ≥ 0) at `node`.
    pub fn try_new(node: NodeId, mass: f64, rotary_inertia: f64) -> Result<Self, ElementError> {
        let mass = non_negative("point mass", "mass (kg)", mass)?;
        let rotary_inertia = non_negative("point mass", "rotary inertia (kg m^2)", rotary_inertia)?;
        let mut dofs = [Dof::new(node, DofKind::Uy); 6];
        dofs[1] = Dof::new(node, DofKind::Rz);
        let mut diagonal = [0.0; 6];
        diagonal[..2].copy_from_slice(&[mass, rotary_inertia]);
        Ok(Self { dofs, diagonal, n_dofs: if rotary_inertia > 0.0 { 2 } else { 1 }, mass, rotary_inertia })
    }

    /// A point mass on the translations `translations` (each carrying `mass`, kg) and, when
    /// `rotary_inertia` is given (kg·m², the same about every axis), the rotations `rotations`
    /// of `node`: the form for plane (Ux, Uy; Rz) and space frames (Ux, Uy, Uz; Rx, Ry, Rz).
    pub fn try_on(
        node: NodeId,
        translations: &[DofKind],
        rotations: &[DofKind],
        mass: f64,
        rotary_inertia: Option<f64>,
    ) -> Result<Self, ElementError> {
        let mut p = Self::try_new(node, mass, rotary_inertia.unwrap_or(0.0))?;
        let rotations = if rotary_inertia.is_some() { rotations } else { &[] };
        p.n_dofs = 0;
        for (&kind, value) in
            translations.iter().map(|k| (k, p.mass)).chain(rotations.iter().map(|k| (k, p.rotary_inertia)))
        {
            if p.n_dofs == 6 {
                break;
            }
            p.dofs[p.n_dofs] = Dof::new(node, kind);
            p.diagonal[p.n_dofs] = value;
            p.n_dofs += 1;
        }
        Ok(p)
    }
}

impl PointMass {
    /// As [`PointMass::try_new`], but always on `[Uy, Rz]`, even with J = 0: for a model whose
    /// rotary inertia is a parameter, so that its DOFs do not depend on the value.
    pub fn try_with_rotation(node: NodeId, mass: f64, rotary_inertia: f64) -> Result<Self, ElementError> {
        let mut p = Self::try_new(node, mass, rotary_inertia)?;
        p.n_dofs = 2;
        Ok(p)
    }
}

impl Element for PointMass {
    fn dofs(&self) -> &[Dof] {
        &self.dofs[..self.n_dofs]
    }

    fn stiffness_into(&self, k: &mut [f64]) {
        k.fill(0.0);
    }

    /// Its entries are exact in f64 (±k, or zero): promoted, they carry no rounding.
    fn extended_stiffness_is_exact_in_rigid_motions(&self) -> bool {
        true
    }

    fn mass_into(&self, m: &mut [f64], _lumping: MassLumping) {
        m.fill(0.0);
        let n = self.n_dofs;
        for i in 0..n {
            m[i * n + i] = self.diagonal[i];
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use fem_core::MatrixKind;

    #[test]
    fn mass_matrix_is_diagonal_and_dofs_follow_rotary_inertia() {
        let p = PointMass::try_new(NodeId(3), 2.0, 0.5).unwrap();
        assert_eq!(p.dofs().len(), 2);
        let mut m = [9.0; 4];
        p.matrix_into(MatrixKind::Mass(MassLumping::Lumped), &mut m);
        assert_eq!(m, [2.0, 0.0, 0.0, 0.5]);
        let q = PointMass::try_new(NodeId(3), 2.0, 0.0).unwrap();
        assert_eq!(q.dofs(), &[Dof::new(NodeId(3), DofKind::Uy)]);
        let mut m1 = [9.0; 1];
        q.matrix_into(MatrixKind::Mass(MassLumping::Consistent), &mut m1);
        assert_eq!(m1, [2.0]);
        assert!(PointMass::try_new(NodeId(0), -1.0, 0.0).is_err());
        assert!(PointMass::try_new(NodeId(0), 1.0, f64::NAN).is_err());
    }
}
