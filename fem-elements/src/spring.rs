//! The two-DOF spring: linear (the paper's Eq. 3) or with a nonlinear force law.

use fem_core::{Dof, Element};

use crate::error::{ElementError, non_negative, positive};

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
///
/// With a nonlinear [`SpringLaw`] ([`Spring::try_with_law`]) the force is a function of the
/// elongation e = u_b − u_a; a nonlinear analysis uses it and its tangent
/// ([`Element::internal_force_into`], [`Element::tangent_into`]), a linear one the stiffness at
/// e = 0, k.
#[derive(Debug, Clone, PartialEq)]
pub struct Spring {
    dofs: [Dof; 2],
    /// Stiffness k, in N/m (translational) or N·m/rad (rotational): the slope at e = 0.
    pub stiffness: f64,
    /// Force law (default linear).
    pub law: SpringLaw,
}

/// How a spring's force depends on its elongation e (m or rad), k being its stiffness.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum SpringLaw {
    /// F = k e.
    #[default]
    Linear,
    /// Pushes only (contact-like tissue, a muscle that only pushes): F = k e for e ≤ 0, 0 when
    /// stretched.
    CompressionOnly,
    /// Pulls only (a tendon, a slack fibre): F = k e for e ≥ 0, 0 when compressed.
    TensionOnly,
    /// k up to |e| = `transition`, then `stiffness_2` beyond, in tension and compression alike.
    Bilinear {
        /// Stiffness beyond the transition, in N/m (≥ 0).
        stiffness_2: f64,
        /// Elongation where the stiffness changes, in m (> 0).
        transition: f64,
    },
    /// Soft tissue stiffening with stretch (Fung's exponential toe): F = k e₀ (exp(e/e₀) − 1)
    /// for e ≥ 0, tangent k exp(e/e₀), and F = k e in compression (slope k on both sides).
    ExponentialToe {
        /// The toe's characteristic elongation e₀, in m (> 0): the tangent grows e-fold per e₀.
        toe: f64,
    },
}

/// The tangent a slack (open) compression- or tension-only spring reports, as a fraction of its
/// stiffness: not 0, so that a structure held for a moment by slack springs only (a Newton
/// iterate that opened both) is not singular; its force stays exactly 0, so the converged state
/// is unaffected and only the iteration's convergence rate is (by about this factor).
pub const SLACK_TANGENT: f64 = 1e-6;

impl SpringLaw {
    /// (force in N, tangent in N/m) at elongation `e` for stiffness `k`.
    pub fn force_and_tangent(self, k: f64, e: f64) -> (f64, f64) {
        match self {
            SpringLaw::Linear => (k * e, k),
            SpringLaw::CompressionOnly if e > 0.0 => (0.0, SLACK_TANGENT * k),
            SpringLaw::TensionOnly if e < 0.0 => (0.0, SLACK_TANGENT * k),
            SpringLaw::CompressionOnly | SpringLaw::TensionOnly => (k * e, k),
            SpringLaw::Bilinear { stiffness_2, transition } if e.abs() > transition => {
                (e.signum() * (k * transition + stiffness_2 * (e.abs() - transition)), stiffness_2)
            }
            SpringLaw::Bilinear { .. } => (k * e, k),
            SpringLaw::ExponentialToe { toe } if e >= 0.0 => (k * toe * (e / toe).exp_m1(), k * (e / toe).exp()),
            SpringLaw::ExponentialToe { .. } => (k * e, k),
        }
    }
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
        Ok(Self {
            dofs: [a, b],
            stiffness: non_negative("spring", "stiffness (N/m)", stiffness)?,
            law: SpringLaw::Linear,
        })
    }

    /// Sets the stiffness (N/m, or N·m/rad for rotations; ≥ 0), checked as [`Spring::try_new`]
    /// checks it; on an error the spring is unchanged.
    pub fn set_stiffness(&mut self, stiffness: f64) -> Result<(), ElementError> {
        self.stiffness = non_negative("spring", "stiffness (N/m)", stiffness)?;
        Ok(())
    }

    /// The same spring with force law `law` (its parameters checked: `transition` and `toe`
    /// > 0, `stiffness_2` ≥ 0).
    pub fn try_with_law(mut self, law: SpringLaw) -> Result<Self, ElementError> {
        match law {
            SpringLaw::Bilinear { stiffness_2, transition } => {
                non_negative("spring", "stiffness_2 (N/m)", stiffness_2)?;
                positive("spring", "transition (m)", transition)?;
            }
            SpringLaw::ExponentialToe { toe } => {
                positive("spring", "toe_elongation (m)", toe)?;
            }
            _ => {}
        }
        self.law = law;
        Ok(self)
    }

    /// The force F(u_b − u_a), in N (tension positive), for end displacements in m: k (u_b −
    /// u_a) for the linear law.
    pub fn force(&self, u_a: f64, u_b: f64) -> f64 {
        self.law.force_and_tangent(self.stiffness, u_b - u_a).0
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

    /// Its entries are exact in f64 (±k, or zero): promoted, they carry no rounding.
    fn extended_stiffness_is_exact_in_rigid_motions(&self) -> bool {
        true
    }

    fn internal_force_into(&self, u: &[f64], f: &mut [f64]) {
        let force = self.force(u[0], u[1]);
        f.copy_from_slice(&[-force, force]);
    }

    fn tangent_into(&self, u: &[f64], k: &mut [f64]) {
        let (_, s) = self.law.force_and_tangent(self.stiffness, u[1] - u[0]);
        k.copy_from_slice(&[s, -s, -s, s]);
    }

    fn is_nonlinear(&self) -> bool {
        self.law != SpringLaw::Linear
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use fem_core::{DofKind, NodeId};

    #[test]
    fn a_stiffness_set_in_place_is_checked_as_a_new_springs() {
        let (a, b) = (Dof::new(NodeId(0), DofKind::Uy), Dof::new(NodeId(1), DofKind::Uy));
        let mut s = Spring::try_new(a, b, 7.0).unwrap();
        s.set_stiffness(3e4).unwrap();
        assert_eq!(s, Spring::try_new(a, b, 3e4).unwrap());
        for bad in [-1.0, f64::NAN, f64::INFINITY] {
            let refused = s.set_stiffness(bad).unwrap_err();
            assert_eq!(refused.to_string(), Spring::try_new(a, b, bad).unwrap_err().to_string());
            assert_eq!(s.stiffness, 3e4, "unchanged by a refused value");
        }
    }

    #[test]
    fn each_law_has_its_force_and_its_tangent_is_the_derivative() {
        let dof = |n| Dof::new(NodeId(n), DofKind::Uy);
        let k = 100.0;
        let laws = [
            SpringLaw::Linear,
            SpringLaw::CompressionOnly,
            SpringLaw::TensionOnly,
            SpringLaw::Bilinear { stiffness_2: 400.0, transition: 0.01 },
            SpringLaw::ExponentialToe { toe: 0.02 },
        ];
        for law in laws {
            let s = Spring::try_new(dof(0), dof(1), k).unwrap().try_with_law(law).unwrap();
            for e in [-0.05, -0.003, 0.004, 0.03] {
                let (f, t) = law.force_and_tangent(k, e);
                let h = 1e-7;
                let d = (law.force_and_tangent(k, e + h).0 - law.force_and_tangent(k, e - h).0) / (2.0 * h);
                // Central difference on a smooth branch (no kink within h of e): error O(h²); a
                // slack spring's tangent is SLACK_TANGENT·k instead of 0.
                let slack = if f == 0.0 { SLACK_TANGENT * k } else { 0.0 };
                assert!((d + slack - t).abs() < 1e-5 * t.abs().max(1.0), "{law:?} e = {e}: {t} vs {d}");
                let mut fv = [0.0; 2];
                s.internal_force_into(&[0.01, 0.01 + e], &mut fv);
                assert!((fv[1] - f).abs() < 1e-9 && (fv[0] + f).abs() < 1e-9, "{law:?}");
            }
        }
        // The closed forms at one elongation each.
        let at = |law: SpringLaw, e: f64| law.force_and_tangent(k, e).0;
        assert_eq!(at(SpringLaw::CompressionOnly, 0.01), 0.0);
        assert_eq!(at(SpringLaw::CompressionOnly, -0.01), -1.0);
        assert_eq!(at(SpringLaw::TensionOnly, -0.01), 0.0);
        assert!((at(SpringLaw::Bilinear { stiffness_2: 400.0, transition: 0.01 }, -0.02) + 5.0).abs() < 1e-12);
        let toe = at(SpringLaw::ExponentialToe { toe: 0.02 }, 0.02);
        assert!((toe - 100.0 * 0.02 * (std::f64::consts::E - 1.0)).abs() < 1e-12);
    }

    #[test]
    fn bad_law_parameters_are_refused() {
        let s = Spring::try_new(Dof::new(NodeId(0), DofKind::Uy), Dof::new(NodeId(1), DofKind::Uy), 1.0).unwrap();
        assert!(s.clone().try_with_law(SpringLaw::ExponentialToe { toe: 0.0 }).is_err());
        assert!(s.try_with_law(SpringLaw::Bilinear { stiffness_2: -1.0, transition: 1.0 }).is_err());
    }
}
