//! Post-processing of a follicle solution: continuous profiles u(x), f(x), r(x) = u − f, the
//! relative displacement at the ring sinus, spring forces, reactions and the shape class.
//!
//! Between two nodes of a beam chain the deflection is the cubic Hermite interpolation of the
//! nodal translations and rotations. With loads only at nodes (springs attach at nodes) that is
//! the exact Euler–Bernoulli solution, not an approximation.

use std::fmt;

use fem_core::{Dof, DofKind, Element, NodeId};
use fem_elements::hermite_deflection;
use serde::Serialize;

use crate::error::ModelError;
use crate::model::{AnyElement, Model, Solution};

/// Number of points of a sampled profile (2 µm spacing over the paper's 1 mm follicle; the
/// landmarks at 0, 0.2, 0.6 and 1 mm fall exactly on samples).
pub const PROFILE_POINTS: usize = 501;

/// Fraction of the follicle length, from the base, on which sign changes of r are counted. The
/// entrance spring k4 pins r ≈ 0 at the apex; its residual near x = L is not a crossing.
pub const SHAPE_WINDOW: f64 = 0.95;

/// Shape class of r(x) by its number of sign changes on [0, 0.95 L) (the paper's Fig 6).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Shape {
    /// No sign change: the whisker stays on one side.
    C,
    /// One sign change, below the RS.
    S1,
    /// Two sign changes.
    S2,
    /// Three or more sign changes (not seen in the paper).
    Other(usize),
}

impl Shape {
    /// The class for `n` sign changes.
    pub fn from_sign_changes(n: usize) -> Self {
        match n {
            0 => Shape::C,
            1 => Shape::S1,
            2 => Shape::S2,
            n => Shape::Other(n),
        }
    }
}

impl fmt::Display for Shape {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Shape::C => f.write_str("C"),
            Shape::S1 => f.write_str("S1"),
            Shape::S2 => f.write_str("S2"),
            Shape::Other(n) => write!(f, "S{n}"),
        }
    }
}

impl Serialize for Shape {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.collect_str(self)
    }
}

/// Number of strict sign changes in `values`, ignoring entries of magnitude at most `tol`.
pub fn sign_changes(values: impl IntoIterator<Item = f64>, tol: f64) -> usize {
    let mut last = 0.0_f64;
    let mut count = 0;
    for v in values {
        if v.abs() <= tol {
            continue;
        }
        if last != 0.0 && (v > 0.0) != (last > 0.0) {
            count += 1;
        }
        last = v;
    }
    count
}

/// A beam chain's nodal positions (m), translations (m) and rotations (rad), base first.
#[derive(Debug, Clone, PartialEq)]
pub struct Chain {
    /// Node positions, strictly increasing, in m.
    pub x: Vec<f64>,
    /// Transverse displacements, in m.
    pub u: Vec<f64>,
    /// Rotations, in rad.
    pub theta: Vec<f64>,
}

impl Chain {
    /// Deflections (m) at increasing positions `xs` (m), all inside the chain: one pass over the
    /// segments instead of a search per point (this is the inner loop of every study point).
    pub fn sample(&self, xs: &[f64]) -> Vec<f64> {
        let n = self.x.len();
        // The segment's Hermite cubic in power form, u = c0 + t (c1 + t (c2 + t c3)), t = (x − x_i)/L.
        let segment = |i: usize| {
            let l = self.x[i + 1] - self.x[i];
            let (u0, u1, s0, s1) = (self.u[i], self.u[i + 1], l * self.theta[i], l * self.theta[i + 1]);
            (self.x[i], 1.0 / l, [u0, s0, 3.0 * (u1 - u0) - 2.0 * s0 - s1, 2.0 * (u0 - u1) + s0 + s1])
        };
        let mut i = 0;
        let (mut xi, mut inv_l, mut c) = segment(0);
        xs.iter()
            .map(|&x| {
                if i + 2 < n && x > self.x[i + 1] {
                    while i + 2 < n && x > self.x[i + 1] {
                        i += 1;
                    }
                    (xi, inv_l, c) = segment(i);
                }
                let t = (x - xi) * inv_l;
                c[0] + t * (c[1] + t * (c[2] + t * c[3]))
            })
            .collect()
    }

    /// Deflection at `x` (m) by cubic Hermite interpolation; `None` outside the chain.
    pub fn deflection(&self, x: f64) -> Option<f64> {
        let n = self.x.len();
        if n < 2 || x < self.x[0] || x > self.x[n - 1] {
            return None;
        }
        let i = self.x.partition_point(|&xi| xi <= x).clamp(1, n - 1) - 1;
        let l = self.x[i + 1] - self.x[i];
        let xi = (x - self.x[i]) / l;
        Some(hermite_deflection(xi, l, [self.u[i], self.theta[i], self.u[i + 1], self.theta[i + 1]]))
    }
}

/// Sampled profiles over the follicle, SI units.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Profile {
    /// Depth from the follicle base, in m.
    pub x: Vec<f64>,
    /// Absolute whisker displacement u(x), in m.
    pub u: Vec<f64>,
    /// Follicle-wall displacement f(x), in m.
    pub f: Vec<f64>,
    /// Relative displacement r(x) = u(x) − f(x), in m.
    pub r: Vec<f64>,
}

/// The force in one spring.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SpringForce {
    /// Element name.
    pub name: String,
    /// Stiffness, in N/m.
    pub stiffness: f64,
    /// Elongation u_to − u_from, in m.
    pub elongation: f64,
    /// Force k·(u_to − u_from), in N, tension positive.
    pub force: f64,
}

/// The reaction at one constrained DOF.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Reaction {
    /// The DOF, as "node kind".
    pub dof: String,
    /// Prescribed value, in m or rad.
    pub prescribed: f64,
    /// Reaction force (N) or moment (N·m) applied by the constraint.
    pub value: f64,
    /// "N" or "N m".
    pub unit: &'static str,
}

/// Everything reported about a solved follicle model.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FollicleResult {
    /// The follicle's name ("" for the model's main follicle).
    pub name: String,
    /// Depth of the ring sinus, in m.
    pub x_rs: f64,
    /// r at the ring sinus, in m (positive: opposite to the deflection direction).
    pub r_rs: f64,
    /// Shape class of r(x).
    pub shape: Shape,
    /// Number of sign changes of r on [0, 0.95 L).
    pub sign_changes: usize,
    /// Landmark depths, in m.
    pub landmarks: Vec<(String, f64)>,
    /// Sampled profiles.
    pub profile: Profile,
}

fn chain(model: &Model, solution: &Solution, nodes: &[NodeId], what: &str) -> Result<Chain, ModelError> {
    let map = model.dof_map();
    let d = &solution.solution.displacements;
    let value = |node: NodeId, kind: DofKind| -> Result<f64, ModelError> {
        map.index(Dof::new(node, kind)).map(|i| d[i]).ok_or_else(|| ModelError::Invalid {
            path: model.path().into(),
            location: format!("follicle field {what}"),
            message: format!(
                "node \"{}\" has no {kind} DOF (no beam connects it); list only nodes of a beam chain",
                model.node_names()[node.0]
            ),
        })
    };
    let x: Vec<f64> = nodes.iter().map(|n| solution.instance.node_x[n.0]).collect();
    if x.windows(2).any(|w| w[1] <= w[0]) {
        return Err(ModelError::Invalid {
            path: model.path().into(),
            location: format!("follicle field {what}"),
            message: "the nodes must be listed base first, with strictly increasing x".into(),
        });
    }
    Ok(Chain {
        x,
        u: nodes.iter().map(|&n| value(n, DofKind::Uy)).collect::<Result<_, _>>()?,
        theta: nodes.iter().map(|&n| value(n, DofKind::Rz)).collect::<Result<_, _>>()?,
    })
}

/// Spring forces of a solved instance, in element order.
pub fn spring_forces(model: &Model, solution: &Solution) -> Vec<SpringForce> {
    let map = model.dof_map();
    let d = &solution.solution.displacements;
    model
        .elements()
        .iter()
        .zip(&solution.instance.elements)
        .filter_map(|(def, e)| match e {
            AnyElement::Spring(s) => {
                let dofs = s.dofs();
                let ua = d[map.index(dofs[0]).expect("numbered")];
                let ub = d[map.index(dofs[1]).expect("numbered")];
                Some(SpringForce {
                    name: def.name.clone(),
                    stiffness: s.stiffness,
                    elongation: ub - ua,
                    force: s.force(ua, ub),
                })
            }
            _ => None,
        })
        .collect()
}

/// Reactions of a solved instance, in constraint order.
pub fn reactions(model: &Model, solution: &Solution) -> Vec<Reaction> {
    model
        .constraints()
        .iter()
        .zip(&solution.solution.reactions)
        .zip(&solution.instance.prescribed)
        .map(|((c, &value), &prescribed)| Reaction {
            dof: model.dof_name(c.dof),
            prescribed,
            value,
            unit: if c.dof.kind.is_rotation() { "N m" } else { "N" },
        })
        .collect()
}

impl FollicleResult {
    /// Post-processes a solution of a model that has a `follicle` section.
    pub fn try_new(model: &Model, solution: &Solution) -> Result<Self, ModelError> {
        Self::try_new_for(model, solution, 0)
    }

    /// Post-processes follicle `index` of [`Model::follicles`].
    pub fn try_new_for(model: &Model, solution: &Solution, index: usize) -> Result<Self, ModelError> {
        let def = model.follicles().get(index).ok_or_else(|| ModelError::Invalid {
            path: model.path().into(),
            location: "follicle".into(),
            message:
                "the model has no `follicle` section, so r(x) is not defined; add one naming the whisker and wall nodes"
                    .into(),
        })?;
        let whisker = chain(model, solution, &def.whisker, "whisker")?;
        let wall = chain(model, solution, &def.wall, "wall")?;
        let (x0, x1) = (whisker.x[0], *whisker.x.last().expect("two nodes"));
        if wall.x[0] > x0 || *wall.x.last().expect("two nodes") < x1 {
            return Err(ModelError::Invalid {
                path: model.path().into(),
                location: "follicle field wall".into(),
                message: format!("the wall must span the whisker chain [{x0} m, {x1} m]"),
            });
        }
        let (x_rs, landmarks) =
            model.follicle_depths_of(index, &solution.instance.parameters).expect("follicle present");
        let x: Vec<f64> =
            (0..PROFILE_POINTS).map(|k| x0 + (x1 - x0) * k as f64 / (PROFILE_POINTS - 1) as f64).collect();
        let u = whisker.sample(&x);
        let f = wall.sample(&x);
        let r = u.iter().zip(&f).map(|(u, f)| u - f).collect();
        let profile = Profile { x, u, f, r };
        let r_at = |x: f64| -> Option<f64> { Some(whisker.deflection(x)? - wall.deflection(x)?) };
        let r_rs = r_at(x_rs).ok_or_else(|| ModelError::Invalid {
            path: model.path().into(),
            location: "follicle field rs".into(),
            message: format!("the RS depth {x_rs} m lies outside the whisker chain [{x0} m, {x1} m]"),
        })?;
        // Rounding noise of r = u − f is relative to u and f, not to r: a whisker that only
        // follows its wall (a neighbour in a row) has r at noise level and no shape.
        let nodal = whisker.u.iter().chain(&wall.u);
        let peak = profile.r.iter().chain(nodal).fold(0.0_f64, |m, v| m.max(v.abs()));
        let window_end = x0 + SHAPE_WINDOW * (x1 - x0);
        // Magnitudes below 1e-9 of the peak are rounding noise of a zero, not a side.
        let n = sign_changes(
            profile.x.iter().zip(&profile.r).filter(|(x, _)| **x < window_end).map(|(_, r)| *r),
            1e-9 * peak,
        );
        Ok(Self {
            name: def.name.clone(),
            x_rs,
            r_rs,
            shape: Shape::from_sign_changes(n),
            sign_changes: n,
            landmarks,
            profile,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sign_changes_ignore_noise_and_zeros() {
        assert_eq!(sign_changes([1.0, 2.0, 3.0], 0.0), 0);
        assert_eq!(sign_changes([1.0, -2.0, 3.0], 0.0), 2);
        assert_eq!(sign_changes([1.0, 0.0, 0.0, -1.0], 0.0), 1);
        assert_eq!(sign_changes([1.0, -1e-12, 1.0], 1e-9), 0);
    }

    #[test]
    fn chain_interpolates_a_cubic_exactly() {
        // u(x) = x³ − x has u' = 3x² − 1; cubic Hermite reproduces any cubic exactly.
        let xs = vec![0.0, 0.3, 1.0];
        let c = Chain {
            u: xs.iter().map(|x: &f64| x.powi(3) - x).collect(),
            theta: xs.iter().map(|x: &f64| 3.0 * x * x - 1.0).collect(),
            x: xs,
        };
        let xs = [0.0, 0.1, 0.3, 0.65, 1.0];
        for (x, sampled) in xs.iter().zip(c.sample(&xs)) {
            assert!((c.deflection(*x).unwrap() - (x * x * x - x)).abs() < 1e-15);
            assert!((sampled - (x * x * x - x)).abs() < 1e-15);
        }
        assert!(c.deflection(1.1).is_none());
    }
}
