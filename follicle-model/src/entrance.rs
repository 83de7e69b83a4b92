//! The load a whisker shaft outside the follicle passes in at the entrance: the force and
//! moment of the shaft's first element on the entrance node (the whisker chain's last node),
//! from its internal force at the solved state (corotational for Plane beams, so the same in a
//! linear solve to first order and exact in a nonlinear one).

use fem_core::Element;
use fem_model::nonlinear::NonlinearElement;
use fem_model::{Model, Solution};
use serde::Serialize;

use crate::sections::follicle;

/// The shaft's load on the follicle at the entrance (global axes).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Entrance {
    /// The entrance node (the follicle's last whisker node).
    pub node: String,
    /// The shaft element joined to it.
    pub element: String,
    /// Force of the shaft on the entrance node [Fx, Fy], N.
    pub force: [f64; 2],
    /// Moment of the shaft on the entrance node about z, N·m.
    pub moment: f64,
}

/// The entrance load of a Plane follicle model with a shaft (a Plane beam from the entrance
/// node to a node outside the whisker chain); None otherwise.
pub fn entrance(model: &Model, solution: &Solution) -> Option<Entrance> {
    let f = follicle(model)?;
    let node = *f.whisker.last()?;
    let instance = &solution.instance;
    let (e, element) = instance.elements.iter().enumerate().find_map(|(i, e)| {
        let ne = NonlinearElement::of(instance, e);
        let nodes: Vec<_> = ne.dofs().iter().map(|d| d.node).collect();
        let outer = nodes.iter().any(|n| !f.whisker.contains(n) && !f.wall.contains(n));
        let beam = matches!(ne, NonlinearElement::Beam(_));
        (beam && nodes.contains(&node) && outer).then_some((i, ne))
    })?;
    let u: Vec<f64> = element
        .dofs()
        .iter()
        .map(|d| model.dof_map().index(*d).map_or(0.0, |i| solution.solution.displacements[i]))
        .collect();
    let mut fe = vec![0.0; u.len()];
    element.internal_force_into(&u, &mut fe);
    // fe is what the nodes apply to the element; the element applies the opposite to them.
    let at = |kind| element.dofs().iter().position(|d| d.node == node && d.kind == kind).map(|i| -fe[i]);
    use fem_core::DofKind::{Rz, Ux, Uy};
    Some(Entrance {
        node: model.node_names()[node.0].clone(),
        element: model.elements()[e].name.clone(),
        force: [at(Ux)?, at(Uy)?],
        moment: at(Rz)?,
    })
}
