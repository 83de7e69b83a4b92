//! Corotational plane elements for large displacements and rotations with small strains: the
//! frame beam (uniform, tapered or stiffened) and the bar.
//!
//! The element's rigid motion is followed exactly and its deformation, measured in a frame that
//! moves with its chord, is small and linear (Crisfield, *Non-linear Finite Element Analysis of
//! Solids and Structures*, vol. 1, 1991, §7.3; Battini, *Co-rotational beam elements in
//! instability problems*, KTH 2002, ch. 3). For a beam of initial length L₀ and chord angle
//! β₀, with current chord length lₙ and angle β:
//!
//! - basic deformations: ū = lₙ − L₀ (axial), θ̄ᵢ = θᵢ − (β − β₀) at each end (rotation from the
//!   chord, taken in (−π, π], so that nodal rotations stay total angles however far the chord
//!   turns);
//! - basic forces (N, M₁, M₂) = K_b (ū, θ̄₁, θ̄₂), K_b the beam's own small-strain stiffness
//!   condensed onto these three (EA/L₀ and the bending rows of its local matrix, so the tapered
//!   beam's exact bending matrix carries over);
//! - internal forces f = Bᵀ q and tangent K_t = Bᵀ K_b B + (N/lₙ) z zᵀ + ((M₁ + M₂)/lₙ²)(r zᵀ + z rᵀ),
//!   with r = (−c, −s, 0, c, s, 0) and z = (s, −c, 0, −s, c, 0), c = cos β, s = sin β.
//!
//! Mass and damping are those of the underlying linear element (the reference configuration).

use fem_core::{Dof, Element, MassLumping, NodeId};
use nalgebra::Matrix3;

use crate::error::ElementError;
use crate::frame::{AxialLink, FrameAxes, FrameBeam, FrameDim, FrameSection, LinkKind};

/// The chord of a two-node element at end displacements (Δx, Δy) = u_b − u_a (m): its length
/// lₙ, the change of length lₙ − L₀ (without cancellation), and cos β, sin β.
fn chord(x0: [f64; 2], d: [f64; 2]) -> (f64, f64, f64, f64) {
    let (x, y) = (x0[0] + d[0], x0[1] + d[1]);
    let ln = x.hypot(y);
    let l0 = x0[0].hypot(x0[1]);
    // lₙ² − L₀² = 2 X₀·d + d·d, divided by lₙ + L₀: exact to rounding even for tiny stretches.
    let stretch = (2.0 * (x0[0] * d[0] + x0[1] * d[1]) + d[0] * d[0] + d[1] * d[1]) / (ln + l0);
    (ln, stretch, x / ln, y / ln)
}

/// A corotational plane frame beam: a Plane [`FrameBeam`] (uniform, tapered or stiffened)
/// followed through large rotations. Global DOFs per node Ux, Uy, Rz, as the beam's.
#[derive(Debug, Clone, PartialEq)]
pub struct CorotationalBeam {
    beam: FrameBeam,
    /// Initial chord vector b − a, in m.
    x0: [f64; 2],
    /// Basic stiffness on (ū, θ̄₁, θ̄₂): N/m on the axial, N·m/rad on the rotations.
    k_basic: Matrix3<f64>,
}

impl CorotationalBeam {
    /// A straight Plane chain of `n` (≥ 1) equal corotational beams of `section` along +x from
    /// the origin, `length` (m) in all: beam k joins `NodeId(k)` at x = k h to `NodeId(k + 1)`,
    /// h = length / n. A cantilever, an elastica, a whisker against a pole; the chain a
    /// [`PoleContact`](crate::PoleContact) takes is [`CorotationalBeam::straight_chain_nodes`].
    pub fn straight_chain(n: usize, length: f64, section: &FrameSection) -> Result<Vec<Self>, ElementError> {
        if n == 0 {
            return Err(ElementError {
                element: "corotational chain",
                field: "number of beams",
                value: 0.0,
                requirement: "at least 1",
            });
        }
        let h = length / n as f64;
        (0..n)
            .map(|k| {
                let (pa, pb) = ([k as f64 * h, 0.0, 0.0], [(k + 1) as f64 * h, 0.0, 0.0]);
                let axes = FrameAxes::try_new(FrameDim::Plane, pa, pb, [0.0; 3])?;
                Self::try_from_frame(&FrameBeam::try_uniform(FrameDim::Plane, NodeId(k), NodeId(k + 1), axes, section)?)
            })
            .collect()
    }

    /// The nodes of [`CorotationalBeam::straight_chain`]`(n, length, _)` with their positions
    /// (m): `(NodeId(k), [k h, 0])` for k = 0..=n, h = length / n, the chain a
    /// [`PoleContact`](crate::PoleContact) takes (the same positions as the beams' ends). Empty
    /// for n = 0, as there is no such chain.
    pub fn straight_chain_nodes(n: usize, length: f64) -> Vec<(NodeId, [f64; 2])> {
        if n == 0 {
            return Vec::new();
        }
        let h = length / n as f64;
        (0..=n).map(|k| (NodeId(k), [k as f64 * h, 0.0])).collect()
    }

    /// The corotational form of a Plane frame beam (a Space beam is refused).
    pub fn try_from_frame(beam: &FrameBeam) -> Result<Self, ElementError> {
        if beam.dim() != FrameDim::Plane {
            return Err(ElementError {
                element: "corotational beam",
                field: "dimension",
                value: f64::NAN,
                requirement: "a Plane frame beam (large rotations are implemented in the plane only)",
            });
        }
        let k = beam.local_stiffness();
        let at = |r: usize, c: usize| k[c * 6 + r];
        let k_basic = Matrix3::new(at(3, 3), 0.0, 0.0, 0.0, at(2, 2), at(2, 5), 0.0, at(5, 2), at(5, 5));
        let (l, rot) = (beam.axes.length, beam.axes.rotation);
        Ok(Self { beam: beam.clone(), x0: [l * rot[(0, 0)], l * rot[(0, 1)]], k_basic })
    }

    /// The underlying linear beam.
    pub fn beam(&self) -> &FrameBeam {
        &self.beam
    }

    /// Basic forces (N in N, tension positive; M₁, M₂ in N·m) and the chord (lₙ, c, s) at
    /// element displacements `u` (Ux, Uy, Rz of both nodes; m, rad).
    pub fn basic_forces(&self, u: &[f64]) -> ([f64; 3], (f64, f64, f64)) {
        let (p, chord) = self.basic_deformations(u);
        let q = self.k_basic * nalgebra::Vector3::from(p);
        ([q[0], q[1], q[2]], chord)
    }

    /// Strain energy ½ pᵀ K_b p (J) at element displacements `u` (m, rad), p the basic
    /// deformations: the potential whose gradient is [`Element::internal_force_into`].
    pub fn strain_energy(&self, u: &[f64]) -> f64 {
        let (p, _) = self.basic_deformations(u);
        let p = nalgebra::Vector3::from(p);
        0.5 * p.dot(&(self.k_basic * p))
    }

    /// Basic deformations (ū in m, θ̄₁, θ̄₂ in rad) and the chord (lₙ, c, s) at `u`.
    fn basic_deformations(&self, u: &[f64]) -> ([f64; 3], (f64, f64, f64)) {
        let (ln, stretch, c, s) = chord(self.x0, [u[3] - u[0], u[4] - u[1]]);
        let l0 = self.beam.axes.length;
        let (c0, s0) = (self.x0[0] / l0, self.x0[1] / l0);
        // The chord's rotation α from its initial direction, as cos α and sin α.
        let (ca, sa) = (c0 * c + s0 * s, c0 * s - s0 * c);
        let relative = |theta: f64| {
            let (st, ct) = theta.sin_cos();
            (st * ca - ct * sa).atan2(ct * ca + st * sa)
        };
        ([stretch, relative(u[2]), relative(u[5])], (ln, c, s))
    }
}

/// r, z and the rows of B of a corotational beam at chord (lₙ, c, s).
fn beam_vectors(ln: f64, c: f64, s: f64) -> ([f64; 6], [f64; 6], [[f64; 6]; 3]) {
    let r = [-c, -s, 0.0, c, s, 0.0];
    let z = [s, -c, 0.0, -s, c, 0.0];
    let mut b1 = z.map(|v| -v / ln);
    let mut b2 = b1;
    b1[2] += 1.0;
    b2[5] += 1.0;
    (r, z, [r, b1, b2])
}

impl Element for CorotationalBeam {
    fn dofs(&self) -> &[Dof] {
        self.beam.dofs()
    }
    fn stiffness_into(&self, k: &mut [f64]) {
        self.beam.stiffness_into(k)
    }
    fn mass_into(&self, m: &mut [f64], lumping: MassLumping) {
        self.beam.mass_into(m, lumping)
    }
    fn damping_into(&self, c: &mut [f64]) {
        self.beam.damping_into(c)
    }
    fn internal_force_into(&self, u: &[f64], f: &mut [f64]) {
        let ([n, m1, m2], (ln, c, s)) = self.basic_forces(u);
        let (_, _, b) = beam_vectors(ln, c, s);
        for (i, fi) in f.iter_mut().enumerate() {
            *fi = b[0][i] * n + b[1][i] * m1 + b[2][i] * m2;
        }
    }
    fn tangent_into(&self, u: &[f64], k: &mut [f64]) {
        let ([n, m1, m2], (ln, c, s)) = self.basic_forces(u);
        let (r, z, b) = beam_vectors(ln, c, s);
        let (gz, gm) = (n / ln, (m1 + m2) / (ln * ln));
        for col in 0..6 {
            // K_b B, column `col`.
            let kb: [f64; 3] = std::array::from_fn(|i| (0..3).map(|j| self.k_basic[(i, j)] * b[j][col]).sum());
            for row in 0..6 {
                let material = (0..3).map(|i| b[i][row] * kb[i]).sum::<f64>();
                let geometric = gz * z[row] * z[col] + gm * (r[row] * z[col] + z[row] * r[col]);
                k[col * 6 + row] = material + geometric;
            }
        }
    }
    fn is_nonlinear(&self) -> bool {
        true
    }
}

/// A corotational plane bar (truss member): force N = k (lₙ − L₀) along its current chord, k =
/// EA/L₀ in N/m. Global DOFs Ux, Uy of both nodes, as the [`AxialLink`] it comes from.
#[derive(Debug, Clone, PartialEq)]
pub struct CorotationalBar {
    link: AxialLink,
    x0: [f64; 2],
}

impl CorotationalBar {
    /// The corotational form of a Plane bar of initial `length` (m, > 0) along its direction.
    pub fn try_from_link(link: &AxialLink, length: f64) -> Result<Self, ElementError> {
        let refuse =
            |field, requirement| ElementError { element: "corotational bar", field, value: length, requirement };
        if link.kind != LinkKind::Bar || link.dofs().len() != 4 {
            return Err(refuse("kind", "a bar in a Plane model"));
        }
        if !(length > 0.0 && length.is_finite()) {
            return Err(refuse("length (m)", "> 0: a bar between two distinct nodes"));
        }
        Ok(Self { link: link.clone(), x0: [length * link.direction[0], length * link.direction[1]] })
    }

    /// Axial force N (N, tension positive) and the chord (lₙ, c, s) at displacements `u`.
    pub fn axial_force(&self, u: &[f64]) -> (f64, (f64, f64, f64)) {
        let (ln, stretch, c, s) = chord(self.x0, [u[2] - u[0], u[3] - u[1]]);
        (self.link.value * stretch, (ln, c, s))
    }
}

impl Element for CorotationalBar {
    fn dofs(&self) -> &[Dof] {
        self.link.dofs()
    }
    fn stiffness_into(&self, k: &mut [f64]) {
        self.link.stiffness_into(k)
    }
    fn mass_into(&self, m: &mut [f64], lumping: MassLumping) {
        self.link.mass_into(m, lumping)
    }
    fn internal_force_into(&self, u: &[f64], f: &mut [f64]) {
        let (n, (_, c, s)) = self.axial_force(u);
        f.copy_from_slice(&[-c * n, -s * n, c * n, s * n]);
    }
    fn tangent_into(&self, u: &[f64], k: &mut [f64]) {
        let (n, (ln, c, s)) = self.axial_force(u);
        let r = [-c, -s, c, s];
        let z = [s, -c, -s, c];
        for col in 0..4 {
            for row in 0..4 {
                k[col * 4 + row] = self.link.value * r[row] * r[col] + n / ln * z[row] * z[col];
            }
        }
    }
    fn is_nonlinear(&self) -> bool {
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_straight_chain_joins_its_nodes_in_order_and_spans_its_length() {
        let s = section();
        let chain = CorotationalBeam::straight_chain(5, 2.0, &s).unwrap();
        for (k, b) in chain.iter().enumerate() {
            let nodes: Vec<NodeId> = b.dofs().iter().map(|d| d.node).collect();
            assert_eq!((nodes[0], nodes[nodes.len() - 1]), (NodeId(k), NodeId(k + 1)));
        }
        // Its stiffness is that of each beam built by hand (the same positions, k·h).
        let h = 2.0 / 5.0;
        let by_hand = beam([2.0 * h, 0.0, 0.0], [3.0 * h, 0.0, 0.0]);
        let (mut a, mut b) = (vec![0.0; 36], vec![0.0; 36]);
        chain[2].stiffness_into(&mut a);
        by_hand.stiffness_into(&mut b);
        assert_eq!(a, b);
        assert!(CorotationalBeam::straight_chain(0, 1.0, &s).is_err());
        // Its node list: beam k's ends are nodes k and k + 1 at the list's positions (the same
        // products k·h, so equal bit for bit), from 0 to the length (5 · 0.4 rounds to 2).
        let nodes = CorotationalBeam::straight_chain_nodes(5, 2.0);
        assert_eq!(nodes.len(), chain.len() + 1);
        for (k, &(id, [x, y])) in nodes.iter().enumerate() {
            assert_eq!((id, x, y), (NodeId(k), k as f64 * h, 0.0));
        }
        assert_eq!((nodes[0].1[0], nodes[5].1[0]), (0.0, 2.0));
        assert!(CorotationalBeam::straight_chain_nodes(0, 1.0).is_empty());
    }

    fn section() -> FrameSection {
        FrameSection {
            youngs_modulus: 1e7,
            shear_modulus: 0.0,
            area: 1e-2,
            iy: 0.0,
            iz: 2e-5,
            torsion_constant: 0.0,
            density: 0.0,
        }
    }

    fn beam(pa: [f64; 3], pb: [f64; 3]) -> CorotationalBeam {
        let axes = FrameAxes::try_new(FrameDim::Plane, pa, pb, [0.0; 3]).unwrap();
        let s = section();
        CorotationalBeam::try_from_frame(
            &FrameBeam::try_uniform(FrameDim::Plane, NodeId(0), NodeId(1), axes, &s).unwrap(),
        )
        .unwrap()
    }

    fn force(e: &impl Element, u: &[f64]) -> Vec<f64> {
        let mut f = vec![0.0; u.len()];
        e.internal_force_into(u, &mut f);
        f
    }

    #[test]
    fn a_rigid_rotation_by_any_angle_costs_nothing() {
        let b = beam([0.1, 0.2, 0.0], [0.5, 0.5, 0.0]);
        // Rotate both nodes about node a by φ (up to three turns): zero force.
        for phi in [0.3, 2.5, -3.0, 7.0, 19.0] {
            let (s, c) = f64::sin_cos(phi);
            let d = [0.4, 0.3];
            let u = [0.0, 0.0, phi, c * d[0] - s * d[1] - d[0], s * d[0] + c * d[1] - d[1], phi];
            let f = force(&b, &u);
            assert!(f.iter().all(|v| v.abs() < 1e-6), "φ = {phi}: {f:?}");
        }
    }

    #[test]
    fn small_displacements_give_the_linear_forces_and_the_tangent_is_the_derivative() {
        let b = beam([0.0, 0.0, 0.0], [0.3, 0.4, 0.0]);
        let u = [1e-3, -2e-3, 0.05, 3e-3, 1e-3, -0.02];
        let eps = 1e-7;
        let scaled: Vec<f64> = u.iter().map(|v| v * eps).collect();
        let mut k = [0.0; 36];
        b.stiffness_into(&mut k);
        let f = force(&b, &scaled);
        for i in 0..6 {
            let linear: f64 = (0..6).map(|j| k[j * 6 + i] * scaled[j]).sum();
            // Second-order terms are eps smaller than the linear ones (relative to the largest).
            assert!((f[i] - linear).abs() < 1e-5 * f.iter().fold(0.0f64, |m, v| m.max(v.abs())), "{i}");
        }
        // Tangent against central differences of the internal force, at a large state.
        let mut kt = [0.0; 36];
        b.tangent_into(&u, &mut kt);
        let scale = kt.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        for j in 0..6 {
            let h = 1e-6;
            let (mut up, mut um) = (u, u);
            up[j] += h;
            um[j] -= h;
            let (fp, fm) = (force(&b, &up), force(&b, &um));
            for i in 0..6 {
                let d = (fp[i] - fm[i]) / (2.0 * h);
                // Central differences: error O(h²·f''') plus rounding f/h ~ 1e-10 of the scale.
                assert!((d - kt[j * 6 + i]).abs() < 1e-6 * scale, "K[{i},{j}] {} vs {d}", kt[j * 6 + i]);
            }
        }
    }

    /// The internal force is the gradient of the strain energy: central differences (step
    /// 1e-6, error O(h²) and rounding U·ε/h ~ 1e-9 relative) at a large state agree to 1e-6
    /// of the largest force; a rigid rotation stores nothing.
    #[test]
    fn the_internal_force_is_the_gradient_of_the_strain_energy() {
        let b = beam([0.0, 0.0, 0.0], [0.3, 0.4, 0.0]);
        let u = [1e-3, -2e-3, 0.6, -0.1, 0.05, 0.9];
        let f = force(&b, &u);
        let scale = f.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        for j in 0..6 {
            let (mut up, mut um) = (u, u);
            up[j] += 1e-6;
            um[j] -= 1e-6;
            let d = (b.strain_energy(&up) - b.strain_energy(&um)) / 2e-6;
            assert!((d - f[j]).abs() < 1e-6 * scale, "dU/du[{j}] = {d} vs f = {}", f[j]);
        }
        let phi = 2.0f64;
        let (s, c) = phi.sin_cos();
        let rigid = [0.0, 0.0, phi, 0.3 * c - 0.4 * s - 0.3, 0.3 * s + 0.4 * c - 0.4, phi];
        assert!(b.strain_energy(&rigid) < 1e-12 * b.strain_energy(&u));
    }

    #[test]
    fn the_bar_tangent_is_the_derivative_of_its_force() {
        let link =
            AxialLink::try_new(FrameDim::Plane, LinkKind::Bar, NodeId(0), NodeId(1), [3.0, 4.0, 0.0], 1e4).unwrap();
        let bar = CorotationalBar::try_from_link(&link, 5.0).unwrap();
        let u = [0.1, -0.2, -0.5, -3.0];
        let mut kt = [0.0; 16];
        bar.tangent_into(&u, &mut kt);
        for j in 0..4 {
            let (mut up, mut um) = (u, u);
            up[j] += 1e-6;
            um[j] -= 1e-6;
            let (fp, fm) = (force(&bar, &up), force(&bar, &um));
            for i in 0..4 {
                let d = (fp[i] - fm[i]) / 2e-6;
                assert!((d - kt[j * 4 + i]).abs() < 1e-5 * 1e4, "K[{i},{j}] {} vs {d}", kt[j * 4 + i]);
            }
        }
        // A rigid half turn of the bar costs nothing.
        let f = force(&bar, &[0.0, 0.0, -6.0, -8.0]);
        assert!(f.iter().all(|v| v.abs() < 1e-9), "{f:?}");
    }
}
