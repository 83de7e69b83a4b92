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

    /// Whether [`Element::stiffness_extended_into`] carries no f64 rounding into the energy of a
    /// rigid motion: the residue K_e·u of every rigid translation and rotation u is at
    /// double-double level (~1e-32 of the entries), as for a Hermite beam computed in
    /// double-double, or an element whose f64 entries are exact (a spring's ±k, a mass's zeros). Only then can double-double overturn
    /// an f64 mechanism verdict (see [`crate::StaticSolver::solve_elements_into`]): a promoted
    /// f64 matrix whose rigid motions cost ~1e-16 of its entries (a frame member's rounded
    /// 6EI/L² against 12EI/L³·L/2, its f64 direction cosines) makes a true mechanism look, to
    /// double-double's far smaller rounding noise, like a very soft but valid structure.
    /// Default: `false` (unknown), which keeps an f64 mechanism verdict.
    fn extended_stiffness_is_exact_in_rigid_motions(&self) -> bool {
        false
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

    /// Writes the internal force vector f(u) into `f` (N or N·m per DOF, the forces the nodes
    /// apply to the element, in [`Element::dofs`] order) at the element's total displacements
    /// `u` from its reference configuration (m or rad, same order). The nonlinear solver
    /// ([`crate::NonlinearSolver`]) seeks f(u) = external loads. Default: the linear K u.
    fn internal_force_into(&self, u: &[f64], f: &mut [f64]) {
        let n = u.len();
        let mut k = vec![0.0; n * n];
        self.stiffness_into(&mut k);
        for (i, fi) in f.iter_mut().enumerate() {
            *fi = (0..n).map(|j| k[j * n + i] * u[j]).sum();
        }
    }

    /// Writes the tangent stiffness ∂f/∂u at displacements `u` into `k` (column-major, as
    /// [`Element::stiffness_into`]). Default: the linear stiffness, whatever `u`.
    fn tangent_into(&self, u: &[f64], k: &mut [f64]) {
        let _ = u;
        self.stiffness_into(k);
    }

    /// Whether [`Element::internal_force_into`] depends nonlinearly on `u` (a large-rotation
    /// beam, a contact). Default: false (f = K u).
    fn is_nonlinear(&self) -> bool {
        false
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
    fn extended_stiffness_is_exact_in_rigid_motions(&self) -> bool {
        (**self).extended_stiffness_is_exact_in_rigid_motions()
    }
    fn mass_into(&self, m: &mut [f64], lumping: MassLumping) {
        (**self).mass_into(m, lumping)
    }
    fn damping_into(&self, c: &mut [f64]) {
        (**self).damping_into(c)
    }
    fn internal_force_into(&self, u: &[f64], f: &mut [f64]) {
        (**self).internal_force_into(u, f)
    }
    fn tangent_into(&self, u: &[f64], k: &mut [f64]) {
        (**self).tangent_into(u, k)
    }
    fn is_nonlinear(&self) -> bool {
        (**self).is_nonlinear()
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
    fn extended_stiffness_is_exact_in_rigid_motions(&self) -> bool {
        (**self).extended_stiffness_is_exact_in_rigid_motions()
    }
    fn mass_into(&self, m: &mut [f64], lumping: MassLumping) {
        (**self).mass_into(m, lumping)
    }
    fn damping_into(&self, c: &mut [f64]) {
        (**self).damping_into(c)
    }
    fn internal_force_into(&self, u: &[f64], f: &mut [f64]) {
        (**self).internal_force_into(u, f)
    }
    fn tangent_into(&self, u: &[f64], k: &mut [f64]) {
        (**self).tangent_into(u, k)
    }
    fn is_nonlinear(&self) -> bool {
        (**self).is_nonlinear()
    }
}
