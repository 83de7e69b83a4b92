//! Distributed loads on frame members: work-equivalent (consistent) nodal loads, section forces
//! along the member from statics, and the deflected shape between the nodes.
//!
//! A load is a polynomial intensity per unit length of the member, in its local axes, of degree
//! ≤ 2 in ξ = s/L (s from node `a`): linear for a trapezoidal load, quadratic for the
//! self-weight of a tapered circular member. For a uniform member the consistent nodal loads
//! ∫Nᵢ p ds with the Hermite and linear shape functions are the exact fixed-end forces, so the
//! nodal displacements are exact; the section forces follow from the equilibrium of the part
//! [0, s] and are exact given the end forces; and the displacement between the nodes is the
//! shape-function interpolation plus the particular (both ends clamped) solution of
//! EI v'''' = p and EA u'' = −p, exact for uniform EI and EA (Przemieniecki 1968, §5.7).

use nalgebra::Vector3;

use crate::beam::hermite_deflection;
use crate::frame::{FrameBeam, FrameDim, block_rotation};

/// Polynomial terms of a load: p(ξ) = c₀ + c₁ξ + c₂ξ².
const TERMS: usize = 3;

/// A distributed load on a frame member, per unit length of the member, in its local axes (N/m):
/// intensity along local axis d (0 = x, along the member; 1 = y; 2 = z) at ξ = s/L is
/// Σₖ `coefficients[d][k]` ξᵏ.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct MemberLoad {
    /// Polynomial coefficients per local axis, in N/m.
    pub coefficients: [[f64; TERMS]; 3],
}

impl MemberLoad {
    /// A load varying linearly from `from` at node `a` to `to` at node `b` (local x, y, z
    /// components, N/m).
    pub fn linear(from: [f64; 3], to: [f64; 3]) -> Self {
        Self { coefficients: std::array::from_fn(|d| [from[d], to[d] - from[d], 0.0]) }
    }

    /// The weight of a member of mass per length `mass_per_length` (coefficients in ξ, kg/m)
    /// under `gravity` given in the member's local axes (m/s²).
    pub fn self_weight(mass_per_length: [f64; 3], gravity: [f64; 3]) -> Self {
        Self { coefficients: std::array::from_fn(|d| mass_per_length.map(|m| m * gravity[d])) }
    }

    /// Adds `other` to this load.
    pub fn add(&mut self, other: &MemberLoad) {
        for (a, b) in self.coefficients.iter_mut().zip(&other.coefficients) {
            a.iter_mut().zip(b).for_each(|(x, y)| *x += y);
        }
    }

    /// Whether every coefficient is zero.
    pub fn is_zero(&self) -> bool {
        self.coefficients.iter().flatten().all(|&c| c == 0.0)
    }

    /// Intensity along local axis `d` at ξ, in N/m.
    pub fn intensity(&self, d: usize, xi: f64) -> f64 {
        self.coefficients[d].iter().rev().fold(0.0, |acc, &c| acc * xi + c)
    }

    /// Σₖ cₖ ξ^(k+p) / ((k+1)…(k+p)) for axis `d`: the p-fold integral of p(ξ) from 0, in ξ.
    fn integral(&self, d: usize, xi: f64, p: i32) -> f64 {
        self.coefficients[d]
            .iter()
            .enumerate()
            .map(|(k, &c)| c * xi.powi(k as i32 + p) / (1..=p).map(|j| (k as i32 + j) as f64).product::<f64>())
            .sum()
    }

    /// The resultant ∫₀ˢ p ds of axis `d` over [0, ξL], in N.
    pub fn resultant(&self, d: usize, xi: f64, length: f64) -> f64 {
        length * self.integral(d, xi, 1)
    }

    /// The moment ∫₀ˢ (s − t) p(t) dt of axis `d` about the station s = ξL, in N·m.
    pub fn first_moment(&self, d: usize, xi: f64, length: f64) -> f64 {
        length * length * self.integral(d, xi, 2)
    }

    /// Consistent nodal loads of the bending of axis `d`: ∫ Hᵢ p ds with the Hermite functions,
    /// [F_a, M_a, F_b, M_b] in Hermite order (N, N·m).
    fn hermite_loads(&self, d: usize, l: f64) -> [f64; 4] {
        let mut f = [0.0; 4];
        for (k, &c) in self.coefficients[d].iter().enumerate() {
            let k = k as f64;
            let h = [
                1.0 / (k + 1.0) - 3.0 / (k + 3.0) + 2.0 / (k + 4.0),
                l * (1.0 / (k + 2.0) - 2.0 / (k + 3.0) + 1.0 / (k + 4.0)),
                3.0 / (k + 3.0) - 2.0 / (k + 4.0),
                l * (1.0 / (k + 4.0) - 1.0 / (k + 3.0)),
            ];
            f.iter_mut().zip(h).for_each(|(f, h)| *f += c * l * h);
        }
        f
    }

    /// Consistent nodal loads of the axial part: ∫ Nᵢ p ds with linear N, [F_a, F_b] (N).
    fn axial_loads(&self, l: f64) -> [f64; 2] {
        let mut f = [0.0; 2];
        for (k, &c) in self.coefficients[0].iter().enumerate() {
            let k = k as f64;
            f[0] += c * l * (1.0 / (k + 1.0) - 1.0 / (k + 2.0));
            f[1] += c * l / (k + 2.0);
        }
        f
    }

    /// The clamped-clamped deflection of axis `d` (1 or 2) under this load with bending
    /// stiffness `ei` (N·m²): q(ξ) − H₃ q(1) − H₄ q'(1), q the quartic-plus particular solution.
    fn clamped_deflection(&self, d: usize, xi: f64, l: f64, ei: f64) -> f64 {
        let q = |x: f64| l.powi(4) / ei * self.integral(d, x, 4);
        let slope_b = l.powi(3) / ei * self.integral(d, 1.0, 3);
        q(xi) - hermite_deflection(xi, l, [0.0, 0.0, q(1.0), slope_b])
    }

    /// The fixed-fixed axial displacement under this load with axial stiffness `ea` (N).
    fn clamped_axial(&self, xi: f64, l: f64, ea: f64) -> f64 {
        let g = |x: f64| -l * l / ea * self.integral(0, x, 2);
        g(xi) - xi * g(1.0)
    }
}

/// Section forces at a station of a frame member, in its local frame, on the face whose outward
/// normal is the local +x (the part beyond the station acting on the part before it): axial
/// tension positive, N = EA u'; M_z = EI_z v'' and V_y = −dM_z/ds; M_y = −EI_y w'' and
/// V_z = dM_y/ds; torsion T = GJ θx'. At the `to` end these are the local end forces there,
/// at the `from` end their negatives.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SectionForces {
    /// Axial force N, in N.
    pub axial: f64,
    /// Shear along local y, in N.
    pub shear_y: f64,
    /// Moment about local z (bending in the local x–y plane), in N·m.
    pub moment_z: f64,
    /// Torsion about local x, in N·m (0 in the plane).
    pub torsion: f64,
    /// Shear along local z, in N (0 in the plane).
    pub shear_z: f64,
    /// Moment about local y (bending in the local x–z plane), in N·m (0 in the plane).
    pub moment_y: f64,
}

/// Local DOF indices of one node's (u, v, w, θx, θy, θz), `None` where the space has none.
fn local_index(dim: FrameDim) -> [Option<usize>; 6] {
    match dim {
        FrameDim::Plane => [Some(0), Some(1), None, None, None, Some(2)],
        FrameDim::Space => [0, 1, 2, 3, 4, 5].map(Some),
    }
}

impl FrameBeam {
    /// (EA in N, EI_z and EI_y in N·m²) of the member, from its stiffness matrix: exact for a
    /// uniform member, the end-stiffness equivalent of a tapered one.
    pub fn rigidities(&self) -> [f64; 3] {
        let l = self.axes.length;
        let s = &self.stiffness;
        [s.axial[(0, 0)] * l, s.bend_z[(0, 0)] * l.powi(3) / 12.0, s.bend_y[(0, 0)] * l.powi(3) / 12.0]
    }

    /// Consistent nodal loads of `load` in the local frame (local DOF order, N and N·m).
    pub fn local_equivalent_loads(&self, load: &MemberLoad) -> Vec<f64> {
        let dim = self.dim();
        let idx = local_index(dim);
        let h = 3 * (1 + usize::from(dim == FrameDim::Space));
        let mut f = vec![0.0; 2 * h];
        let l = self.axes.length;
        let axial = load.axial_loads(l);
        f[0] += axial[0];
        f[h] += axial[1];
        let [fa, ma, fb, mb] = load.hermite_loads(1, l);
        let (v, rz) = (idx[1].expect("v"), idx[5].expect("θz"));
        f[v] += fa;
        f[rz] += ma;
        f[h + v] += fb;
        f[h + rz] += mb;
        if let (Some(w), Some(ry)) = (idx[2], idx[4]) {
            // Hermite order in the x–z plane is (w, −θy).
            let [fa, ma, fb, mb] = load.hermite_loads(2, l);
            f[w] += fa;
            f[ry] -= ma;
            f[h + w] += fb;
            f[h + ry] -= mb;
        }
        f
    }

    /// Consistent nodal loads of `load` in global axes, in [`fem_core::Element::dofs`] order.
    pub fn global_equivalent_loads(&self, load: &MemberLoad) -> Vec<f64> {
        let q = block_rotation(self.dim(), &self.axes.rotation).transpose();
        self.local_equivalent_loads(load)
            .chunks(3)
            .flat_map(|c| (q * Vector3::new(c[0], c[1], c[2])).iter().copied().collect::<Vec<_>>())
            .collect()
    }

    /// End forces in the local frame with the member's distributed load: K_l·u_l − f_eq (N,
    /// N·m), the forces the nodes apply to the element, which include the fixed-end forces.
    pub fn local_end_forces_loaded(&self, global: &[f64], load: Option<&MemberLoad>) -> Vec<f64> {
        let mut f = self.local_end_forces(global);
        if let Some(load) = load {
            f.iter_mut().zip(self.local_equivalent_loads(load)).for_each(|(f, e)| *f -= e);
        }
        f
    }

    /// Section forces at ξ = s/L ∈ [0, 1] from the equilibrium of the part [0, s] under the end
    /// forces at `a` and the load (see [`SectionForces`]); `global` as for
    /// [`FrameBeam::local_end_forces`].
    pub fn section_forces(&self, global: &[f64], load: Option<&MemberLoad>, xi: f64) -> SectionForces {
        let f = self.local_end_forces_loaded(global, load);
        let idx = local_index(self.dim());
        let at = |k: usize| idx[k].map_or(0.0, |i| f[i]);
        let l = self.axes.length;
        let zero = MemberLoad::default();
        let p = load.unwrap_or(&zero);
        let s = xi * l;
        SectionForces {
            axial: -at(0) - p.resultant(0, xi, l),
            shear_y: -at(1) - p.resultant(1, xi, l),
            moment_z: -at(5) + s * at(1) + p.first_moment(1, xi, l),
            torsion: -at(3),
            shear_z: -at(2) - p.resultant(2, xi, l),
            moment_y: -at(4) - s * at(2) - p.first_moment(2, xi, l),
        }
    }

    /// The displacement (u, v, w) at ξ in the local frame (m): linear axial and Hermite
    /// bending interpolation of the end values plus the clamped solution under the load.
    pub fn local_displacement(&self, global: &[f64], load: Option<&MemberLoad>, xi: f64) -> [f64; 3] {
        let u = self.to_local(global);
        let idx = local_index(self.dim());
        let h = u.len() / 2;
        let at = |node: usize, k: usize| idx[k].map_or(0.0, |i| u[node * h + i]);
        let l = self.axes.length;
        let [ea, eiz, eiy] = self.rigidities();
        let mut out = [
            (1.0 - xi) * at(0, 0) + xi * at(1, 0),
            hermite_deflection(xi, l, [at(0, 1), at(0, 5), at(1, 1), at(1, 5)]),
            hermite_deflection(xi, l, [at(0, 2), -at(0, 4), at(1, 2), -at(1, 4)]),
        ];
        if let Some(p) = load {
            out[0] += p.clamped_axial(xi, l, ea);
            out[1] += p.clamped_deflection(1, xi, l, eiz);
            if self.dim() == FrameDim::Space {
                out[2] += p.clamped_deflection(2, xi, l, eiy);
            }
        }
        out
    }

    /// The displacement at ξ in global axes (m; z = 0 in the plane).
    pub fn displacement(&self, global: &[f64], load: Option<&MemberLoad>, xi: f64) -> [f64; 3] {
        let g = self.axes.rotation.transpose() * Vector3::from(self.local_displacement(global, load, xi));
        [g.x, g.y, g.z]
    }

    /// A global vector (per unit length or an acceleration) in the member's local axes.
    pub fn to_local_axes(&self, v: [f64; 3]) -> [f64; 3] {
        (self.axes.rotation * Vector3::from(v)).into()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::FrameAxes;
    use fem_core::{Element, NodeId};

    fn beam(dim: FrameDim, pb: [f64; 3]) -> FrameBeam {
        let s = crate::frame::tests::section();
        let axes = FrameAxes::try_new(dim, [0.1, 0.2, 0.0], pb, [0.3, 0.2, 1.0]).unwrap();
        FrameBeam::try_uniform(dim, NodeId(0), NodeId(1), axes, &s).unwrap()
    }

    /// Classical fixed-end forces (e.g. Przemieniecki, Table 5.1): uniform q gives qL/2 and
    /// qL²/12, a triangular load rising to q at b gives 3qL/20, qL²/30 at a and 7qL/20, qL²/20
    /// at b; axial uniform qL/2 each.
    #[test]
    fn equivalent_loads_match_the_fixed_end_forces() {
        let b = beam(FrameDim::Plane, [2.1, 0.2, 0.0]);
        let l = b.axes.length;
        let q = 1.5e3;
        let f = b.local_equivalent_loads(&MemberLoad::linear([q, q, 0.0], [q, q, 0.0]));
        let want = [q * l / 2.0, q * l / 2.0, q * l * l / 12.0, q * l / 2.0, q * l / 2.0, -q * l * l / 12.0];
        f.iter().zip(want).for_each(|(a, b)| assert!((a - b).abs() <= 1e-12 * q * l * l, "{a} vs {b}"));
        let f = b.local_equivalent_loads(&MemberLoad::linear([0.0; 3], [0.0, q, 0.0]));
        let want = [0.0, 3.0 * q * l / 20.0, q * l * l / 30.0, 0.0, 7.0 * q * l / 20.0, -q * l * l / 20.0];
        f.iter().zip(want).for_each(|(a, b)| assert!((a - b).abs() <= 1e-12 * q * l * l, "{a} vs {b}"));
    }

    /// The section forces at the `to` end equal the local end forces there (the element is in
    /// equilibrium with its load), for an oblique space member with a load on every axis; and
    /// M_z = EI_z v'' from the displacement (second difference, h = 1e-3: O(h²) ≈ 1e-6).
    #[test]
    fn section_forces_close_at_the_far_end_and_match_the_curvature() {
        let b = beam(FrameDim::Space, [0.9, -0.4, 0.6]);
        let load = MemberLoad::linear([100.0, -2e3, 500.0], [-300.0, 700.0, 1.2e3]);
        let u: Vec<f64> = (0..12).map(|i| 1e-4 * ((i * 7 % 5) as f64 - 2.0)).collect();
        let f = b.local_end_forces_loaded(&u, Some(&load));
        let s = b.section_forces(&u, Some(&load), 1.0);
        let scale = f.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
        let got = [s.axial, s.shear_y, s.shear_z, s.torsion, s.moment_y, s.moment_z];
        for (k, g) in got.iter().enumerate() {
            assert!((g - f[6 + k]).abs() <= 1e-9 * scale, "component {k}: {g} vs {}", f[6 + k]);
        }
        let l = b.axes.length;
        let [_, eiz, eiy] = b.rigidities();
        let h = 1e-3;
        let second = |k: usize| {
            let d = |xi: f64| b.local_displacement(&u, Some(&load), xi)[k];
            (d(0.4 + h) - 2.0 * d(0.4) + d(0.4 - h)) / (h * l).powi(2)
        };
        let s = b.section_forces(&u, Some(&load), 0.4);
        assert!((s.moment_z - eiz * second(1)).abs() <= 1e-5 * scale, "{} vs {}", s.moment_z, eiz * second(1));
        assert!((s.moment_y + eiy * second(2)).abs() <= 1e-5 * scale, "{} vs {}", s.moment_y, -eiy * second(2));
        let dofs = b.dofs().len();
        assert_eq!(b.global_equivalent_loads(&load).len(), dofs);
    }
}
