//! A planar Euler–Bernoulli beam of circular section whose radius varies linearly (a conical
//! shaft, such as a hair or a tapered rod).

use fem_core::{Dof, Element, MassLumping, NodeId};
use nalgebra::{Matrix4, Vector4};

use crate::beam::{beam_dofs, hermite_shape};
use crate::error::{ElementError, non_negative, positive};

/// Gauss–Legendre points and weights on [0, 1], 4 points: exact for polynomials of degree ≤ 7.
const GAUSS4: [(f64, f64); 4] = [
    (0.069_431_844_202_973_71, 0.173_927_422_568_726_93),
    (0.330_009_478_207_571_9, 0.326_072_577_431_273_07),
    (0.669_990_521_792_428_1, 0.326_072_577_431_273_07),
    (0.930_568_155_797_026_3, 0.173_927_422_568_726_93),
];

/// Gauss–Legendre points and weights on [0, 1], 5 points: exact for degree ≤ 9.
pub(crate) const GAUSS5: [(f64, f64); 5] = [
    (0.046_910_077_030_668_0, 0.118_463_442_528_094_54),
    (0.230_765_344_947_158_45, 0.239_314_335_249_683_23),
    (0.5, 0.284_444_444_444_444_44),
    (0.769_234_655_052_841_6, 0.239_314_335_249_683_23),
    (0.953_089_922_969_332, 0.118_463_442_528_094_54),
];

/// A two-node Euler–Bernoulli beam of solid circular section, radius R(ξ) = R_a + (R_b − R_a) ξ,
/// ξ = (x − x_a)/L, so EI(ξ) = E π R(ξ)⁴ / 4 and ρA(ξ) = ρ π R(ξ)².
///
/// Local DOF order `[Uy_a, Rz_a, Uy_b, Rz_b]` (m, rad), rotation counter-clockwise positive, as for
/// [`crate::EulerBernoulliBeam`]. With the cubic Hermite shape functions N(ξ),
///
/// ```text
/// K = ∫₀ᴸ EI(x) N''(x) N''(x)ᵀ dx,    M = ∫₀ᴸ ρA(x) N(x) N(x)ᵀ dx
/// ```
///
/// integrated exactly: the stiffness integrand is a polynomial of degree 6 in ξ (4-point Gauss
/// is exact to degree 7) and the mass integrand of degree 8 (5-point Gauss, exact to degree 9).
/// The element is exact for a uniform section; for a taper the Hermite interpolation is an
/// approximation that converges with mesh refinement (the exact deflection is not cubic).
/// Reference: Przemieniecki, *Theory of Matrix Structural Analysis* (1968), §5.6, tapered beams.
#[derive(Debug, Clone, PartialEq)]
pub struct TaperedBeam {
    dofs: [Dof; 4],
    /// Element length, in m.
    pub length: f64,
    /// Young's modulus, in Pa.
    pub youngs_modulus: f64,
    /// Radius at node a, in m.
    pub radius_a: f64,
    /// Radius at node b, in m.
    pub radius_b: f64,
    /// Density, in kg/m³ (0: massless).
    pub density: f64,
}

impl TaperedBeam {
    const NAME: &'static str = "tapered beam";

    /// A conical beam from `a` to `b` of `length` (m), modulus (Pa) and end radii (m), massless.
    pub fn try_new(
        a: NodeId,
        b: NodeId,
        length: f64,
        youngs_modulus: f64,
        radius_a: f64,
        radius_b: f64,
    ) -> Result<Self, ElementError> {
        Ok(Self {
            dofs: beam_dofs(Self::NAME, a, b)?,
            length: positive(Self::NAME, "length (m)", length)?,
            youngs_modulus: positive(Self::NAME, "Young's modulus (Pa)", youngs_modulus)?,
            radius_a: positive(Self::NAME, "radius at the start node (m)", radius_a)?,
            radius_b: positive(Self::NAME, "radius at the end node (m)", radius_b)?,
            density: 0.0,
        })
    }

    /// The same beam with density ρ (kg/m³, finite and ≥ 0).
    pub fn try_with_density(mut self, density: f64) -> Result<Self, ElementError> {
        self.density = non_negative(Self::NAME, "density (kg/m^3)", density)?;
        Ok(self)
    }

    fn radius(&self, xi: f64) -> f64 {
        self.radius_a + (self.radius_b - self.radius_a) * xi
    }

    /// Flexural rigidity EI at ξ ∈ [0, 1], in N·m².
    pub fn flexural_rigidity_at(&self, xi: f64) -> f64 {
        self.youngs_modulus * std::f64::consts::PI * self.radius(xi).powi(4) / 4.0
    }

    /// The local stiffness matrix, units as for the uniform beam.
    pub fn local_stiffness(&self) -> Matrix4<f64> {
        let l = self.length;
        let mut k = Matrix4::zeros();
        for (xi, w) in GAUSS4 {
            // N''(x) = (1/L²) d²N/dξ².
            let b =
                Vector4::new(12.0 * xi - 6.0, l * (6.0 * xi - 4.0), 6.0 - 12.0 * xi, l * (6.0 * xi - 2.0)) / (l * l);
            k += (w * l * self.flexural_rigidity_at(xi)) * b * b.transpose();
        }
        k
    }

    /// The local mass matrix: consistent (exact integral) or lumped (each node the mass of its half
    /// of the element, no rotary inertia).
    pub fn local_mass(&self, lumping: MassLumping) -> Matrix4<f64> {
        let l = self.length;
        let mu = |xi: f64| self.density * std::f64::consts::PI * self.radius(xi).powi(2);
        match lumping {
            MassLumping::Consistent => {
                let mut m = Matrix4::zeros();
                for (xi, w) in GAUSS5 {
                    let n = hermite_shape(xi, l);
                    m += (w * l * mu(xi)) * n * n.transpose();
                }
                m
            }
            MassLumping::Lumped => {
                // ∫ of the quadratic μ(ξ) over each half by Simpson's rule (exact for quadratics).
                let half = |a: f64, b: f64| (b - a) * l / 6.0 * (mu(a) + 4.0 * mu(0.5 * (a + b)) + mu(b));
                Matrix4::from_diagonal(&Vector4::new(half(0.0, 0.5), 0.0, half(0.5, 1.0), 0.0))
            }
        }
    }
}

impl Element for TaperedBeam {
    fn dofs(&self) -> &[Dof] {
        &self.dofs
    }

    fn stiffness_into(&self, k: &mut [f64]) {
        k.copy_from_slice(self.local_stiffness().as_slice());
    }

    fn mass_into(&self, m: &mut [f64], lumping: MassLumping) {
        m.copy_from_slice(self.local_mass(lumping).as_slice());
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::beam::{hermite_mass, hermite_stiffness};

    #[test]
    fn uniform_section_reproduces_the_uniform_beam() {
        let (l, e, r, rho) = (2e-3, 3.5e9, 75e-6, 1200.0);
        let t = TaperedBeam::try_new(NodeId(0), NodeId(1), l, e, r, r).unwrap().try_with_density(rho).unwrap();
        let ei = e * std::f64::consts::PI * r.powi(4) / 4.0;
        let k = hermite_stiffness(ei, l);
        // Quadrature of a polynomial it integrates exactly: rounding only.
        assert!((t.local_stiffness() - k).abs().max() <= 1e-12 * k.abs().max());
        let mu = rho * std::f64::consts::PI * r * r;
        for lumping in [MassLumping::Consistent, MassLumping::Lumped] {
            let m = hermite_mass(mu, l, lumping);
            assert!((t.local_mass(lumping) - m).abs().max() <= 1e-12 * m.abs().max(), "{lumping:?}");
        }
    }

    #[test]
    fn consistent_mass_sums_to_the_cone_frustum_mass() {
        // Σ of the translational block of M over a rigid translation = total mass
        // ρ π L (R_a² + R_a R_b + R_b²) / 3.
        let (l, ra, rb, rho) = (0.01, 80e-6, 20e-6, 1100.0);
        let t = TaperedBeam::try_new(NodeId(0), NodeId(1), l, 3e9, ra, rb).unwrap().try_with_density(rho).unwrap();
        let total = rho * std::f64::consts::PI * l * (ra * ra + ra * rb + rb * rb) / 3.0;
        let v = Vector4::new(1.0, 0.0, 1.0, 0.0);
        for lumping in [MassLumping::Consistent, MassLumping::Lumped] {
            let m = (v.transpose() * t.local_mass(lumping) * v)[(0, 0)];
            assert!((m - total).abs() <= 1e-12 * total, "{lumping:?}: {m} vs {total}");
        }
    }

    #[test]
    fn rigid_body_modes_are_in_the_null_space() {
        let (l, ra, rb) = (0.02, 75e-6, 5e-6);
        let k = TaperedBeam::try_new(NodeId(0), NodeId(1), l, 3.5e9, ra, rb).unwrap().local_stiffness();
        let scale = k.abs().max();
        for mode in [Vector4::new(1.0, 0.0, 1.0, 0.0), Vector4::new(0.0, 1.0, l, 1.0)] {
            assert!((k * mode).abs().max() <= 1e-12 * scale);
        }
        assert_eq!(k, k.transpose());
    }
}
