//! Frictionless point contact of a rigid pole with a chain of plane beams, by a penalty.
//!
//! The pole is a disc of radius R (0: a point) whose centre c is a node with DOFs Ux, Uy:
//! prescribe them to move the pole, fix them to hold it (their reactions are then the contact
//! force). The chain is the polyline through its nodes' deformed positions x + u (the chords of
//! the beams; the rotations do not enter). At each state the contact point q is the point of the
//! deformed chain closest to c, searched over every segment, so it slides along the chain as it
//! deforms. With the gap g = |c − q| − R, the contact stores the energy ½ k ⟨−g⟩² (k the
//! penalty stiffness, N/m): no force while g ≥ 0, a force k (−g) along the normal n = (c − q)/|c − q|
//! once the pole penetrates (pushing the chain away from the pole, the pole away from the chain).
//! The normal is the chord's normal inside a segment and the direction to the node at a vertex,
//! so the force has no tangential part: frictionless. The internal force and the tangent are
//! the exact first and second derivatives of that energy (the tangent carries the geometric
//! term of the turning normal while the penetration is small, see [`GEOMETRIC_LIMIT`]), so
//! Newton converges quadratically while the contact point stays on one segment.
//!
//! A penalty lets the pole penetrate by F/k: the error of a force against a rigid pole is
//! about k_s/(k_s + k) relative, k_s the structure's stiffness at the contact point.
//! [`PENALTY_FACTOR`] gives a default k from the chain's bending stiffness.

use fem_core::{Dof, DofKind, Element, NodeId};

use crate::error::{ElementError, non_negative, positive};

/// Default penalty stiffness, in units of EI/h³ of the chain (EI its largest bending stiffness
/// in N·m², h its shortest element in m): k = 100 EI/h³ N/m. A cantilever of length a ≫ h
/// pressed at a has k_s = 3EI/a³, so the force error k_s/(k_s + k) is 3e-2 (h/a)³ (3e-5 at
/// a = 10 h). A stiffer penalty makes Newton's region of convergence shrink (an iterate's
/// penetration error of the chain's second-order motion, times k, becomes a huge force):
/// 1e4 EI/h³ needed steps cut eightfold where 100 EI/h³ converges in 4–5 iterations a step.
pub const PENALTY_FACTOR: f64 = 1e2;

/// The tangent keeps the geometric term of the turning normal while the penetration is below
/// this fraction of the length over which the normal turns (a segment's length, or the distance
/// to a vertex), and drops it beyond (a Newton overshoot), keeping the tangent positive
/// semi-definite there.
pub const GEOMETRIC_LIMIT: f64 = 1e-3;

/// Where and how hard the pole touches the chain at one state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContactPoint {
    /// Segment (chain element) index of the contact point, from the chain's first node.
    pub segment: usize,
    /// Position along that segment, 0 at its first node, 1 at its second (-).
    pub xi: f64,
    /// Arc length of the contact point along the undeformed chain from its first node, in m
    /// (the material point touched).
    pub s: f64,
    /// The contact point on the deformed chain, in m.
    pub point: [f64; 2],
    /// Gap |c − q| − R, in m: negative when the pole penetrates (in contact).
    pub gap: f64,
    /// Force of the pole on the chain, in N (zero when the gap is positive); the force on the
    /// pole is its opposite.
    pub force: [f64; 2],
}

/// A rigid pole in frictionless penalty contact with a chain of plane beams (module docs).
#[derive(Debug, Clone, PartialEq)]
pub struct PoleContact {
    /// Pole Ux, Uy, then Ux, Uy of every chain node in order.
    dofs: Vec<Dof>,
    /// Reference positions: the pole centre, then the chain nodes, in m.
    reference: Vec<[f64; 2]>,
    radius: f64,
    penalty: f64,
    /// The side of the chain the pole is on: +1 left of the chain's direction (first node to
    /// last), −1 right; from the reference configuration.
    side: f64,
}

const NAME: &str = "pole contact";

/// The closest point of the chain to the pole at one state.
enum Closest {
    /// Inside segment `seg` at ξ in (0, 1).
    Segment { seg: usize, xi: f64 },
    /// At chain node `node` (an end, or a corner the pole faces).
    Vertex { node: usize, seg: usize, xi: f64 },
}

impl PoleContact {
    /// A pole of centre `pole` (m, reference position of node `pole_node`) and `radius` (m, ≥ 0)
    /// against the chain through `chain` (node and reference position, m, in order along the
    /// chain, at least 2), with penalty stiffness `penalty` (N/m, > 0).
    pub fn try_new(
        pole_node: NodeId,
        pole: [f64; 2],
        radius: f64,
        chain: &[(NodeId, [f64; 2])],
        penalty: f64,
    ) -> Result<Self, ElementError> {
        non_negative(NAME, "radius (m)", radius)?;
        positive(NAME, "penalty (N/m)", penalty)?;
        if chain.len() < 2 {
            let value = chain.len() as f64;
            return Err(ElementError { element: NAME, field: "chain nodes", value, requirement: "at least 2" });
        }
        for p in std::iter::once(&pole).chain(chain.iter().map(|(_, p)| p)) {
            if !(p[0].is_finite() && p[1].is_finite()) {
                let value = if p[0].is_finite() { p[1] } else { p[0] };
                return Err(ElementError { element: NAME, field: "position (m)", value, requirement: "finite" });
            }
        }
        for w in chain.windows(2) {
            let l = (w[1].1[0] - w[0].1[0]).hypot(w[1].1[1] - w[0].1[1]);
            positive(NAME, "segment length (m)", l)?;
        }
        let mut dofs = vec![Dof::new(pole_node, DofKind::Ux), Dof::new(pole_node, DofKind::Uy)];
        for (n, _) in chain {
            dofs.extend([Dof::new(*n, DofKind::Ux), Dof::new(*n, DofKind::Uy)]);
        }
        let mut reference = vec![pole];
        reference.extend(chain.iter().map(|(_, p)| *p));
        let (place, _) = Self::closest(&reference);
        let seg = match place {
            Closest::Segment { seg, .. } | Closest::Vertex { seg, .. } => seg,
        };
        let side = signed_distance(&reference, seg).signum();
        if signed_distance(&reference, seg) == 0.0 {
            return Err(ElementError {
                element: NAME,
                field: "pole centre's distance from the chain's line (m)",
                value: 0.0,
                requirement: "non-zero: start the pole's centre off the chain, on the side it presses from",
            });
        }
        Ok(Self { dofs, reference, radius, penalty, side })
    }

    /// The pole node's DOFs (Ux, Uy, in m): constrain both to hold the pole or move it.
    pub fn pole_dofs(&self) -> [Dof; 2] {
        [self.dofs[0], self.dofs[1]]
    }

    /// The penalty stiffness, in N/m.
    pub fn penalty(&self) -> f64 {
        self.penalty
    }

    /// The pole radius, in m.
    pub fn radius(&self) -> f64 {
        self.radius
    }

    /// Deformed positions (pole centre, then chain nodes) at local displacements `u`.
    fn positions(&self, u: &[f64]) -> Vec<[f64; 2]> {
        self.reference.iter().enumerate().map(|(i, p)| [p[0] + u[2 * i], p[1] + u[2 * i + 1]]).collect()
    }

    /// The closest point of the deformed chain `x[1..]` to the pole `x[0]`, and its distance.
    fn closest(x: &[[f64; 2]]) -> (Closest, f64) {
        let c = x[0];
        let mut best = (Closest::Vertex { node: 0, seg: 0, xi: 0.0 }, f64::INFINITY);
        for seg in 0..x.len() - 2 {
            let (a, b) = (x[seg + 1], x[seg + 2]);
            let t = [b[0] - a[0], b[1] - a[1]];
            let w = [c[0] - a[0], c[1] - a[1]];
            let xi = ((w[0] * t[0] + w[1] * t[1]) / (t[0] * t[0] + t[1] * t[1])).clamp(0.0, 1.0);
            let d = (w[0] - xi * t[0]).hypot(w[1] - xi * t[1]);
            if d < best.1 {
                let place = if xi <= 0.0 {
                    Closest::Vertex { node: seg, seg, xi }
                } else if xi >= 1.0 {
                    Closest::Vertex { node: seg + 1, seg, xi }
                } else {
                    Closest::Segment { seg, xi }
                };
                best = (place, d);
            }
        }
        best
    }

    /// The gap at the closest place `place` at distance `d` from the deformed positions `x`:
    /// signed inside a segment (negative once the centre crosses the chord from its side), the
    /// distance minus R at a vertex.
    fn gap(&self, x: &[[f64; 2]], place: &Closest, d: f64) -> f64 {
        match place {
            Closest::Segment { seg, .. } => self.side * signed_distance(x, *seg) - self.radius,
            Closest::Vertex { .. } => d - self.radius,
        }
    }

    /// The contact at local displacements `u` (m, in [`Element::dofs`] order).
    pub fn contact_point(&self, u: &[f64]) -> ContactPoint {
        let x = self.positions(u);
        let (place, d) = Self::closest(&x);
        let gap = self.gap(&x, &place, d);
        let (seg, xi) = match place {
            Closest::Segment { seg, xi } | Closest::Vertex { seg, xi, .. } => (seg, xi),
        };
        let (a, b) = (x[seg + 1], x[seg + 2]);
        let point = [a[0] + xi * (b[0] - a[0]), a[1] + xi * (b[1] - a[1])];
        let length = |i: usize| {
            let (p, q) = (self.reference[i + 1], self.reference[i + 2]);
            (q[0] - p[0]).hypot(q[1] - p[1])
        };
        let s = (0..seg).map(length).sum::<f64>() + xi * length(seg);
        let mut f = vec![0.0; self.dofs.len()];
        self.internal_force_into(u, &mut f);
        ContactPoint { segment: seg, xi, s, point, gap, force: [f[0], f[1]] }
    }

    /// The gap g (m), its gradient (local DOFs), its Hessian (column-major) and the length (m)
    /// over which its normal turns (the segment's length, or the distance to the vertex), when the pole
    /// penetrates; None when it does not (or its centre lies exactly on a chain node, where the
    /// normal is undefined).
    fn active(&self, u: &[f64]) -> Option<(f64, Vec<f64>, Vec<f64>, f64)> {
        let x = self.positions(u);
        let (place, d) = Self::closest(&x);
        let g = self.gap(&x, &place, d);
        if g >= 0.0 || (d == 0.0 && matches!(place, Closest::Vertex { .. })) {
            return None;
        }
        let n = self.dofs.len();
        let (mut grad, mut hess) = (vec![0.0; n], vec![0.0; n * n]);
        let c = x[0];
        let mut scale = d;
        match place {
            Closest::Vertex { node, .. } => {
                // g = |c − a| − R: gradient (ν, −ν), Hessian of |r| is (I − ννᵀ)/d.
                let a = x[node + 1];
                let nu = [(c[0] - a[0]) / d, (c[1] - a[1]) / d];
                let idx = [0, 1, 2 + 2 * node, 3 + 2 * node];
                let sign = [1.0, 1.0, -1.0, -1.0];
                for (k, &i) in idx.iter().enumerate() {
                    grad[i] = sign[k] * nu[k % 2];
                }
                for (p, &i) in idx.iter().enumerate() {
                    for (q, &j) in idx.iter().enumerate() {
                        let delta = if p % 2 == q % 2 { 1.0 } else { 0.0 };
                        hess[j * n + i] = sign[p] * sign[q] * (delta - nu[p % 2] * nu[q % 2]) / d;
                    }
                }
            }
            Closest::Segment { seg, xi } => {
                Self::segment_gap(&x, seg, xi, &mut grad, &mut hess);
                scale = (x[seg + 2][0] - x[seg + 1][0]).hypot(x[seg + 2][1] - x[seg + 1][1]);
                grad.iter_mut().chain(hess.iter_mut()).for_each(|v| *v *= self.side);
            }
        }
        Some((g, grad, hess, scale))
    }

    /// Gradient and Hessian of the distance from the pole to the line of segment `seg` (the pole
    /// inside it, at ξ). With w = c − a, t = b − a, l = |t|, e = t/l, ν₀ = (−e_y, e_x) and the
    /// signed distance h = (t × w)/l: ∂h/∂w = ν₀, ∂h/∂t = −ξ ν₀, ∂²h/∂w² = 0,
    /// ∂²h/∂w∂t = −e ν₀ᵀ/l, ∂²h/∂t² = ξ (ν₀eᵀ + eν₀ᵀ)/l − h ν₀ν₀ᵀ/l²; w, t map to (c, a, b) by
    /// w = c − a, t = b − a. The caller multiplies by the pole's side.
    fn segment_gap(x: &[[f64; 2]], seg: usize, xi: f64, grad: &mut [f64], hess: &mut [f64]) {
        let n = grad.len();
        let (a, b) = (x[seg + 1], x[seg + 2]);
        let t = [b[0] - a[0], b[1] - a[1]];
        let l = t[0].hypot(t[1]);
        let e = [t[0] / l, t[1] / l];
        let nu0 = [-e[1], e[0]];
        let h = signed_distance(x, seg);
        // Hessian of h in (w, t), 4×4 row-major.
        let mut hwt = [[0.0; 4]; 4];
        for i in 0..2 {
            for j in 0..2 {
                hwt[i][2 + j] = -e[i] * nu0[j] / l;
                hwt[2 + j][i] = hwt[i][2 + j];
                hwt[2 + i][2 + j] = xi * (nu0[i] * e[j] + e[i] * nu0[j]) / l - h * nu0[i] * nu0[j] / (l * l);
            }
        }
        // d(w, t)/d(c, a, b): w = c − a, t = b − a; the local indices of c, a, b.
        let cols = [[0, 1], [2 + 2 * seg, 3 + 2 * seg], [4 + 2 * seg, 5 + 2 * seg]];
        let jac = |row: usize, node: usize| -> f64 {
            // row 0..2: w components; 2..4: t components; node 0 c, 1 a, 2 b (same component).
            match (row / 2, node) {
                (0, 0) | (1, 2) => 1.0,
                (0, 1) | (1, 1) => -1.0,
                _ => 0.0,
            }
        };
        let g_wt = [nu0[0], nu0[1], -xi * nu0[0], -xi * nu0[1]];
        for (p, cp) in cols.iter().enumerate() {
            for comp in 0..2 {
                let i = cp[comp];
                grad[i] = (0..2).map(|r| jac(2 * r + comp, p) * g_wt[2 * r + comp]).sum::<f64>();
                for (q, cq) in cols.iter().enumerate() {
                    for comp2 in 0..2 {
                        let j = cq[comp2];
                        let mut v = 0.0;
                        for r in 0..2 {
                            for s in 0..2 {
                                v += jac(2 * r + comp, p) * hwt[2 * r + comp][2 * s + comp2] * jac(2 * s + comp2, q);
                            }
                        }
                        hess[j * n + i] = v;
                    }
                }
            }
        }
    }
}

/// Signed distance (m) of the pole `x[0]` from the line of segment `seg` of the chain `x[1..]`,
/// positive on its left.
fn signed_distance(x: &[[f64; 2]], seg: usize) -> f64 {
    let (c, a, b) = (x[0], x[seg + 1], x[seg + 2]);
    let (t, w) = ([b[0] - a[0], b[1] - a[1]], [c[0] - a[0], c[1] - a[1]]);
    (t[0] * w[1] - t[1] * w[0]) / t[0].hypot(t[1])
}

impl Element for PoleContact {
    fn dofs(&self) -> &[Dof] {
        &self.dofs
    }
    /// The tangent at the reference state (zero unless the pole starts penetrating).
    fn stiffness_into(&self, k: &mut [f64]) {
        let u = vec![0.0; self.dofs.len()];
        self.tangent_into(&u, k)
    }
    fn internal_force_into(&self, u: &[f64], f: &mut [f64]) {
        f.fill(0.0);
        if let Some((g, grad, _, _)) = self.active(u) {
            f.iter_mut().zip(&grad).for_each(|(fi, gi)| *fi = self.penalty * g * gi);
        }
    }
    fn tangent_into(&self, u: &[f64], k: &mut [f64]) {
        k.fill(0.0);
        let n = self.dofs.len();
        if let Some((g, grad, hess, scale)) = self.active(u) {
            // The turning normal's term k g ∂²g is indefinite; it is kept near a solution (Newton
            // quadratic there) and dropped in a deep overshoot, where it would spoil the
            // factorization (k g ∂²g ~ F/scale grows without bound with the penetration).
            let geometric = if -g <= GEOMETRIC_LIMIT * scale { g } else { 0.0 };
            for j in 0..n {
                for i in 0..n {
                    k[j * n + i] = self.penalty * (grad[i] * grad[j] + geometric * hess[j * n + i]);
                }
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

    /// A two-segment bent chain and a pole of radius 0.1 penetrating it.
    fn contact() -> PoleContact {
        let chain = [(NodeId(1), [0.0, 0.0]), (NodeId(2), [1.0, 0.1]), (NodeId(3), [2.0, -0.2])];
        PoleContact::try_new(NodeId(0), [0.6, 0.1], 0.1, &chain, 3.0).unwrap()
    }

    fn force(c: &PoleContact, u: &[f64]) -> Vec<f64> {
        let mut f = vec![0.0; u.len()];
        c.internal_force_into(u, &mut f);
        f
    }

    /// The tangent is the derivative of the force: central differences (step 1e-6 m, error
    /// O(step²) ~ 1e-12 relative to entries of order k = 3) agree to 1e-7, inside a segment
    /// and at the end vertex, with the penetration 1e-5 m below [`GEOMETRIC_LIMIT`] times the
    /// turning length; beyond, the tangent is k ∇g ∇gᵀ.
    #[test]
    fn tangent_is_the_derivative_of_the_force() {
        let n = contact().dofs().len();
        let states: [Vec<f64>; 2] = [
            vec![0.01, -0.02, 0.0, 0.0, 0.003, 0.01, -0.002, 0.004],
            // The pole beyond the far end: vertex contact with node 3.
            vec![1.45, -0.28, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        ];
        for (state, u) in states.iter().enumerate() {
            let deep = contact();
            let p = deep.contact_point(u);
            assert!(p.gap < 0.0, "state {state} must be in contact: {p:?}");
            let mut k = vec![0.0; n * n];
            deep.tangent_into(u, &mut k);
            let (_, grad, _, _) = deep.active(u).unwrap();
            let main = (0..n * n).all(|ij| (k[ij] - 3.0 * grad[ij % n] * grad[ij / n]).abs() < 1e-14);
            assert!(main, "state {state}: deep overshoot keeps k grad grad^T");
            let chain = [(NodeId(1), [0.0, 0.0]), (NodeId(2), [1.0, 0.1]), (NodeId(3), [2.0, -0.2])];
            let radius = 0.1 + p.gap + 1e-5;
            let c = PoleContact::try_new(NodeId(0), [0.6, 0.1], radius, &chain, 3.0).unwrap();
            assert!((c.contact_point(u).gap + 1e-5).abs() < 1e-12);
            let mut k = vec![0.0; n * n];
            c.tangent_into(u, &mut k);
            let h = 1e-6;
            for j in 0..n {
                let (mut up, mut um) = (u.clone(), u.clone());
                up[j] += h;
                um[j] -= h;
                let (fp, fm) = (force(&c, &up), force(&c, &um));
                for i in 0..n {
                    let fd = (fp[i] - fm[i]) / (2.0 * h);
                    assert!((fd - k[j * n + i]).abs() < 1e-7, "state {state} K[{i},{j}] = {} vs {fd}", k[j * n + i]);
                }
            }
        }
    }

    /// Frictionless: the force is normal to the segment touched, and the forces balance.
    #[test]
    fn force_is_normal_and_balanced() {
        let c = contact();
        let u = [0.0; 8];
        let f = force(&c, &u);
        let p = c.contact_point(&u);
        assert_eq!(p.segment, 0);
        let t = [1.0, 0.1];
        assert!((p.force[0] * t[0] + p.force[1] * t[1]).abs() < 1e-14, "{p:?}");
        for comp in 0..2 {
            let sum: f64 = (0..4).map(|i| f[2 * i + comp]).sum();
            assert!(sum.abs() < 1e-14, "{f:?}");
        }
        // Penetration R − d: d = |(t × w)|/|t| with w = (0.6, 0.1).
        let d = (1.0f64 * 0.1 - 0.1 * 0.6).abs() / 1.01f64.sqrt();
        let magnitude = p.force[0].hypot(p.force[1]);
        assert!((magnitude - 3.0 * (0.1 - d)).abs() < 1e-14, "{magnitude}");
    }

    #[test]
    fn no_force_when_apart_and_bad_input_is_refused() {
        let chain = [(NodeId(1), [0.0, 0.0]), (NodeId(2), [1.0, 0.0])];
        let c = PoleContact::try_new(NodeId(0), [0.5, 0.2], 0.1, &chain, 1.0).unwrap();
        assert!(force(&c, &[0.0; 6]).iter().all(|&v| v == 0.0));
        assert!((c.contact_point(&[0.0; 6]).gap - 0.1).abs() < 1e-15);
        assert!(PoleContact::try_new(NodeId(0), [0.5, 0.2], -0.1, &chain, 1.0).is_err());
        assert!(PoleContact::try_new(NodeId(0), [0.5, 0.2], 0.1, &chain, 0.0).is_err());
        assert!(PoleContact::try_new(NodeId(0), [0.5, 0.2], 0.1, &chain[..1], 1.0).is_err());
        let same = [(NodeId(1), [0.0, 0.0]), (NodeId(2), [0.0, 0.0])];
        assert!(PoleContact::try_new(NodeId(0), [0.5, 0.2], 0.1, &same, 1.0).is_err());
        assert!(PoleContact::try_new(NodeId(0), [0.5, 0.0], 0.1, &chain, 1.0).is_err(), "no side");
        // A point pole (R = 0) pushed through the chord from above is pushed back up.
        let point = PoleContact::try_new(NodeId(0), [0.5, 0.2], 0.0, &chain, 1.0).unwrap();
        let p = point.contact_point(&[0.0, -0.3, 0.0, 0.0, 0.0, 0.0]);
        assert!((p.gap + 0.1).abs() < 1e-15 && (p.force[1] + 0.1).abs() < 1e-15, "{p:?}");
    }
}
