//! The planar Euler–Bernoulli beam element (the paper's Eq. 2).

use fem_core::{Dof, DofKind, DoubleDouble, Element, MassLumping, NodeId};
use nalgebra::{Matrix4, Vector4, matrix};

use crate::error::{ElementError, non_negative, positive};

/// A two-node Euler–Bernoulli beam bending in the x–y plane.
///
/// Local DOF order `[Uy_a, Rz_a, Uy_b, Rz_b]` (m, rad, m, rad), rotation counter-clockwise
/// positive, node `a` at the smaller x. The stiffness is the standard cubic-Hermite matrix
///
/// ```text
///         ⎡ 12   6L  −12   6L ⎤
/// EI/L³ · ⎢ 6L  4L²  −6L  2L² ⎥
///         ⎢−12  −6L   12  −6L ⎥
///         ⎣ 6L  2L²  −6L  4L² ⎦
/// ```
///
/// (Przemieniecki, *Theory of Matrix Structural Analysis*, 1968, §5.2; Luo et al. 2021, Eq. 2).
/// Axial and shear deformation are neglected.
///
/// With a mass per unit length μ = ρA (kg/m, zero by default: a massless beam), the consistent
/// mass matrix from the same Hermite shape functions is (Przemieniecki 1968, §11.3)
///
/// ```text
///          ⎡ 156   22L    54   −13L ⎤
/// μL/420 · ⎢ 22L   4L²   13L   −3L² ⎥
///          ⎢  54   13L   156   −22L ⎥
///          ⎣−13L  −3L²  −22L    4L² ⎦
/// ```
///
/// and the lumped one is diag(μL/2, 0, μL/2, 0): half the mass at each node, no rotary inertia
/// (the rotations are then massless and are condensed out by modal analysis).
#[derive(Debug, Clone, PartialEq)]
pub struct EulerBernoulliBeam {
    dofs: [Dof; 4],
    /// Mass per unit length μ = ρA, in kg/m (0: massless).
    pub mass_per_length: f64,
    /// Element length, in m.
    pub length: f64,
    /// Young's modulus E, in Pa.
    pub youngs_modulus: f64,
    /// Second moment of area I of the cross-section, in m⁴.
    pub second_moment_of_area: f64,
}

impl EulerBernoulliBeam {
    const NAME: &'static str = "Euler-Bernoulli beam";

    /// A beam from node `a` to node `b` of `length` (m), modulus (Pa) and second moment (m⁴).
    pub fn try_new(
        a: NodeId,
        b: NodeId,
        length: f64,
        youngs_modulus: f64,
        second_moment_of_area: f64,
    ) -> Result<Self, ElementError> {
        Ok(Self {
            dofs: beam_dofs(Self::NAME, a, b)?,
            length: positive(Self::NAME, "length (m)", length)?,
            youngs_modulus: positive(Self::NAME, "Young's modulus (Pa)", youngs_modulus)?,
            second_moment_of_area: positive(Self::NAME, "second moment of area (m^4)", second_moment_of_area)?,
            mass_per_length: 0.0,
        })
    }

    /// The same beam with mass per unit length μ = ρA (kg/m, finite and ≥ 0).
    pub fn try_with_mass_per_length(mut self, mass_per_length: f64) -> Result<Self, ElementError> {
        self.mass_per_length = non_negative(Self::NAME, "mass per length (kg/m)", mass_per_length)?;
        Ok(self)
    }

    /// The local mass matrix, in kg (translation pairs), kg·m (mixed) and kg·m² (rotation pairs).
    pub fn local_mass(&self, lumping: MassLumping) -> Matrix4<f64> {
        hermite_mass(self.mass_per_length, self.length, lumping)
    }

    /// Flexural rigidity EI, in N·m².
    pub fn flexural_rigidity(&self) -> f64 {
        self.youngs_modulus * self.second_moment_of_area
    }

    /// The local stiffness matrix (Eq. 2), units N/m, N, N, N·m per DOF pair.
    pub fn local_stiffness(&self) -> Matrix4<f64> {
        hermite_stiffness(self.flexural_rigidity(), self.length)
    }

    /// The nodes `(a, b)`.
    pub fn nodes(&self) -> (NodeId, NodeId) {
        (self.dofs[0].node, self.dofs[2].node)
    }
}

/// The local DOFs `[Uy_a, Rz_a, Uy_b, Rz_b]` of a planar beam element between two different nodes.
pub(crate) fn beam_dofs(element: &'static str, a: NodeId, b: NodeId) -> Result<[Dof; 4], ElementError> {
    if a == b {
        return Err(ElementError {
            element,
            field: "end nodes",
            value: a.0 as f64,
            requirement: "two different nodes",
        });
    }
    Ok([Dof::new(a, DofKind::Uy), Dof::new(a, DofKind::Rz), Dof::new(b, DofKind::Uy), Dof::new(b, DofKind::Rz)])
}

/// The Eq. 2 matrix for flexural rigidity `ei` (N·m²) and length `l` (m).
pub fn hermite_stiffness(ei: f64, l: f64) -> Matrix4<f64> {
    let k = ei / (l * l * l);
    k * matrix![
        12.0,      6.0 * l,      -12.0,      6.0 * l;
        6.0 * l,   4.0 * l * l,  -6.0 * l,   2.0 * l * l;
        -12.0,     -6.0 * l,     12.0,       -6.0 * l;
        6.0 * l,   2.0 * l * l,  -6.0 * l,   4.0 * l * l
    ]
}

/// The beam mass matrix for mass per length `mu` (kg/m) and length `l` (m): consistent
/// (Przemieniecki 1968, §11.3) or lumped diag(μL/2, 0, μL/2, 0). Local order [Uy_a, Rz_a, Uy_b, Rz_b].
pub fn hermite_mass(mu: f64, l: f64, lumping: MassLumping) -> Matrix4<f64> {
    match lumping {
        MassLumping::Consistent => {
            (mu * l / 420.0)
                * matrix![
                    156.0,      22.0 * l,      54.0,       -13.0 * l;
                    22.0 * l,   4.0 * l * l,   13.0 * l,   -3.0 * l * l;
                    54.0,       13.0 * l,      156.0,      -22.0 * l;
                    -13.0 * l,  -3.0 * l * l,  -22.0 * l,  4.0 * l * l
                ]
        }
        MassLumping::Lumped => Matrix4::from_diagonal(&Vector4::new(mu * l / 2.0, 0.0, mu * l / 2.0, 0.0)),
    }
}

/// Cubic Hermite shape functions at ξ = (x − x_a)/L ∈ [0, 1], in the local DOF order. The
/// rotation functions carry the factor L so that `N · [u_a, θ_a, u_b, θ_b]` is a deflection in m.
pub fn hermite_shape(xi: f64, length: f64) -> Vector4<f64> {
    let (x2, x3) = (xi * xi, xi * xi * xi);
    Vector4::new(1.0 - 3.0 * x2 + 2.0 * x3, length * (xi - 2.0 * x2 + x3), 3.0 * x2 - 2.0 * x3, length * (x3 - x2))
}

/// Deflection (m) at ξ ∈ [0, 1] of a beam of `length` (m) with nodal values
/// `[u_a, θ_a, u_b, θ_b]` (m, rad). Exact for an element without distributed load.
pub fn hermite_deflection(xi: f64, length: f64, nodal: [f64; 4]) -> f64 {
    hermite_deflection_with(&hermite_shape(xi, length).into(), nodal)
}

/// [`hermite_deflection`] (m) from the shape functions of [`hermite_shape`] as evaluated before,
/// bit for bit: a caller that reads many deflections at one ξ and L forms them once.
pub fn hermite_deflection_with(shape: &[f64; 4], nodal: [f64; 4]) -> f64 {
    Vector4::from(*shape).dot(&Vector4::from(nodal))
}

impl Element for EulerBernoulliBeam {
    fn dofs(&self) -> &[Dof] {
        &self.dofs
    }

    fn stiffness_into(&self, k: &mut [f64]) {
        k.copy_from_slice(self.local_stiffness().as_slice());
    }

    /// Eq. 2 evaluated in double-double from the f64 E, I and L (EI exact), so that the rigid
    /// translation and rotation of the element leave a residue of ~1e-32, not f64's ~1e-16,
    /// relative to the entries: what a chain of 10⁵ elements needs.
    fn stiffness_extended_into(&self, k: &mut [DoubleDouble]) {
        k.copy_from_slice(&hermite_stiffness_extended(self.youngs_modulus, self.second_moment_of_area, self.length));
    }

    /// Eq. 2 in double-double: the rigid residue is ~1e-32 (test below).
    fn extended_stiffness_is_exact_in_rigid_motions(&self) -> bool {
        true
    }

    fn mass_into(&self, m: &mut [f64], lumping: MassLumping) {
        m.copy_from_slice(self.local_mass(lumping).as_slice());
    }
}

/// The Eq. 2 matrix in double-double for modulus `e` (Pa), second moment `i` (m⁴) and length
/// `l` (m), column-major (it is symmetric): EI = e·i is exact in double-double, and each entry
/// is within a few units of 2⁻¹⁰⁶ of its exact value for these f64 inputs.
pub fn hermite_stiffness_extended(e: f64, i: f64, l: f64) -> [DoubleDouble; 16] {
    let d = DoubleDouble::from;
    let l = d(l);
    let c = d(e) * d(i) / (l * l * l);
    let (a, b, p, q) = (c * d(12.0), c * d(6.0) * l, c * d(4.0) * l * l, c * d(2.0) * l * l);
    [a, b, -a, b, b, p, -b, q, -a, -b, a, -b, b, q, -b, p]
}

#[cfg(test)]
mod tests {
    use super::*;

    fn beam(l: f64, ei: f64) -> EulerBernoulliBeam {
        EulerBernoulliBeam::try_new(NodeId(0), NodeId(1), l, ei, 1.0).unwrap()
    }

    #[test]
    fn the_extended_matrix_rounds_to_the_f64_one_and_keeps_rigid_modes_to_double_double() {
        // E·I is not exact in f64; the extended entries must round to the f64 matrix's within
        // its own rounding (a few ulps), and the rigid rotation [0, 1, L, 1] must leave a
        // residue of double-double rounding (≤ 1e-30 of the entries), which f64 cannot.
        let (l, e, i) = (1e-5, 3.3e9, 7.7e-17);
        let b = EulerBernoulliBeam::try_new(NodeId(0), NodeId(1), l, e, i).unwrap();
        let k = b.local_stiffness();
        let x = hermite_stiffness_extended(e, i, l);
        let scale = k.abs().max();
        for (p, v) in x.iter().enumerate() {
            assert!((v.0 - k.as_slice()[p]).abs() <= 1e-15 * scale, "entry {p}");
        }
        let mode = [0.0, 1.0, l, 1.0].map(DoubleDouble::from);
        for r in 0..4 {
            let mut sum = DoubleDouble::ZERO;
            for c in 0..4 {
                sum = sum.add_accurate(x[4 * c + r] * mode[c]);
            }
            assert!(sum.0.abs() <= 1e-30 * scale, "row {r}: {sum:?}");
        }
    }

    #[test]
    fn entries_match_closed_form() {
        let (l, ei) = (0.2e-3, 8.7e-8);
        let k = beam(l, ei).local_stiffness();
        let close = |a: f64, b: f64| (a - b).abs() <= 1e-14 * b.abs();
        assert!(close(k[(0, 0)], 12.0 * ei / l.powi(3)));
        assert!(close(k[(0, 1)], 6.0 * ei / l.powi(2)));
        assert!(close(k[(1, 1)], 4.0 * ei / l));
        assert!(close(k[(1, 3)], 2.0 * ei / l));
        assert!(close(k[(2, 3)], -6.0 * ei / l.powi(2)));
        assert_eq!(k, k.transpose());
    }

    #[test]
    fn rigid_body_modes_cost_nothing_and_bending_does() {
        let l = 0.3;
        let k = beam(l, 2.0).local_stiffness();
        let translation = Vector4::new(1.0, 0.0, 1.0, 0.0);
        let rotation = Vector4::new(0.0, 1.0, l, 1.0); // rotation about node a
        // Exact zero up to rounding of entries of size ~EI/L³.
        let scale = k.abs().max();
        assert!((k * translation).abs().max() <= 1e-13 * scale);
        assert!((k * rotation).abs().max() <= 1e-13 * scale);
        let eig = k.symmetric_eigen().eigenvalues;
        let positive = eig.iter().filter(|&&v| v > 1e-9 * scale).count();
        assert_eq!(positive, 2, "two rigid-body modes, two bending modes: {eig}");
    }

    #[test]
    fn shape_functions_interpolate_nodes_and_rigid_motion() {
        let l = 0.7;
        let nodal = [0.1, -0.3, 0.4, 0.25];
        assert!((hermite_deflection(0.0, l, nodal) - 0.1).abs() < 1e-15);
        assert!((hermite_deflection(1.0, l, nodal) - 0.4).abs() < 1e-15);
        // A rigid rotation θ about node a: u(x) = u_a + θ x, reproduced exactly.
        let theta = 0.2;
        for xi in [0.1, 0.5, 0.9] {
            let u = hermite_deflection(xi, l, [1.0, theta, 1.0 + theta * l, theta]);
            assert!((u - (1.0 + theta * xi * l)).abs() < 1e-14);
        }
    }

    #[test]
    fn consistent_mass_matches_przemieniecki_and_carries_the_total_mass() {
        let (l, mu) = (0.25, 3.0);
        let b = beam(l, 1.0).try_with_mass_per_length(mu).unwrap();
        let m = b.local_mass(MassLumping::Consistent);
        let close = |a: f64, r: f64| (a - r).abs() <= 1e-14 * r.abs();
        assert!(close(m[(0, 0)], 156.0 * mu * l / 420.0));
        assert!(close(m[(0, 3)], -13.0 * mu * l * l / 420.0));
        assert!(close(m[(1, 1)], 4.0 * mu * l.powi(3) / 420.0));
        assert_eq!(m, m.transpose());
        // A rigid translation of unit speed carries kinetic energy ½ μL (total mass μL), for both
        // lumpings; a rigid rotation about the centre carries ½ μL³/12.
        let t = Vector4::new(1.0, 0.0, 1.0, 0.0);
        let rot = Vector4::new(-l / 2.0, 1.0, l / 2.0, 1.0);
        for lumping in [MassLumping::Consistent, MassLumping::Lumped] {
            let m = b.local_mass(lumping);
            assert!(close(t.dot(&(m * t)), mu * l), "{lumping:?}");
        }
        assert!(close(rot.dot(&(m * rot)), mu * l.powi(3) / 12.0));
        let eig = m.symmetric_eigen().eigenvalues;
        assert!(eig.iter().all(|&v| v > 0.0), "consistent mass is positive definite: {eig}");
        assert!(beam(l, 1.0).try_with_mass_per_length(-1.0).is_err());
    }

    #[test]
    fn invalid_parameters_are_rejected() {
        assert!(EulerBernoulliBeam::try_new(NodeId(0), NodeId(1), 0.0, 1.0, 1.0).is_err());
        assert!(EulerBernoulliBeam::try_new(NodeId(0), NodeId(1), 1.0, f64::NAN, 1.0).is_err());
        assert!(EulerBernoulliBeam::try_new(NodeId(0), NodeId(1), 1.0, 1.0, -1.0).is_err());
        assert!(EulerBernoulliBeam::try_new(NodeId(2), NodeId(2), 1.0, 1.0, 1.0).is_err());
    }
}
