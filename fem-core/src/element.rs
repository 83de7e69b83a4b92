//! The element interface shared by every analysis.

use crate::dof::Dof;
use crate::precision::DoubleDouble;

/// How an element's mass is distributed over its DOFs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
pub enum MassLumping {
    /// The consistent mass matrix from the element's own shape functions.
    #[default]
    Consistent,
    /// A diagonal (lumped) mass matrix.
    Lumped,
}

/// Which element matrix an assembly asks for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MatrixKind {
    /// Stiffness K, in N/m, N/rad, N·m/m or N·m/rad depending on the DOF pair.
    Stiffness,
    /// Mass M, in kg (translations) or kg·m² (rotations).
    Mass(MassLumping),
    /// Viscous damping C, in N·s/m (and the rotational counterparts).
    Damping,
}

impl std::fmt::Display for MatrixKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            MatrixKind::Stiffness => "stiffness",
            MatrixKind::Mass(_) => "mass",
            MatrixKind::Damping => "damping",
        })
    }
}

/// A finite element: the DOFs it connects and its local matrices.
///
/// Matrices are written into a caller-provided buffer of length `n²`, `n = dofs().len()`, in
/// column-major order, rows and columns in the order of [`Element::dofs`]. Statics uses only the
/// stiffness; mass and damping default to zero so that elements without inertia need not care.
/// No element sees a time step: integrators combine the matrices.
pub trait Element {
    /// The DOFs the element connects, in local order.
    fn dofs(&self) -> &[Dof];

    /// Writes the local stiffness matrix into `k` (overwriting it).
    fn stiffness_into(&self, k: &mut [f64]);

    /// Writes the local stiffness matrix in double-double (~32 digits) into `k`, for systems
    /// too ill-conditioned for f64 (see [`crate::StaticSolver::solve_elements_into`]). Default:
    /// the f64 matrix of [`Element::stiffness_into`], promoted (exact, but carrying its f64
    /// rounding). Elements whose rounding matters (beams, whose entries must cancel to a small
    /// rigid-body residue) compute it from their f64 parameters in double-double.
    fn stiffness_extended_into(&self, k: &mut [DoubleDouble]) {
        let mut rounded = vec![0.0; k.len()];
        self.stiffness_into(&mut rounded);
        k.iter_mut().zip(rounded).for_each(|(x, v)| *x = DoubleDouble::from(v));
    }

    /// Writes the local mass matrix into `m` (overwriting it). Default: zero.
    fn mass_into(&self, m: &mut [f64], lumping: MassLumping) {
        let _ = lumping;
        m.fill(0.0);
    }

    /// Writes the local viscous damping matrix into `c` (overwriting it). Default: zero.
    fn damping_into(&self, c: &mut [f64]) {
        c.fill(0.0);
    }

    /// Writes the requested matrix into `out`.
    fn matrix_into(&self, kind: MatrixKind, out: &mut [f64]) {
        match kind {
            MatrixKind::Stiffness => self.stiffness_into(out),
            MatrixKind::Mass(lumping) => self.mass_into(out, lumping),
            MatrixKind::Damping => self.damping_into(out),
        }
    }
}

impl<E: Element + ?Sized> Element for &E {
    fn dofs(&self) -> &[Dof] {
        (**self).dofs()
    }
    fn stiffness_into(&self, k: &mut [f64]) {
        (**self).stiffness_into(k)
    }
    fn stiffness_extended_into(&self, k: &mut [DoubleDouble]) {
        (**self).stiffness_extended_into(k)
    }
    fn mass_into(&self, m: &mut [f64], lumping: MassLumping) {
        (**self).mass_into(m, lumping)
    }
    fn damping_into(&self, c: &mut [f64]) {
        (**self).damping_into(c)
    }
}

impl<E: Element + ?Sized> Element for Box<E> {
    fn dofs(&self) -> &[Dof] {
        (**self).dofs()
    }
    fn stiffness_into(&self, k: &mut [f64]) {
        (**self).stiffness_into(k)
    }
    fn stiffness_extended_into(&self, k: &mut [DoubleDouble]) {
        (**self).stiffness_extended_into(k)
    }
    fn mass_into(&self, m: &mut [f64], lumping: MassLumping) {
        (**self).mass_into(m, lumping)
    }
    fn damping_into(&self, c: &mut [f64]) {
        (**self).damping_into(c)
    }
}
