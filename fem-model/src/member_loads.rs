//! Distributed loads on beams and self-weight: from the model file's `Distributed` and
//! `SelfWeight` loads to each frame member's local [`MemberLoad`] and the consistent nodal loads
//! that join the load vector (and, with their time history, a transient analysis's forces).

use fem_core::{Dof, DofKind, Element};
use fem_elements::{LinkKind, MemberLoad};

use crate::error::ModelError;
use crate::expr::Expr;
use crate::model::{AnyElement, ElementDef, Model, TimeDef};
use crate::spec::{Dimension, LoadAxes, LoadSpec, TimeSpec, ValueSpec};

/// A `Distributed` or `SelfWeight` load as declared.
#[derive(Debug, Clone, PartialEq)]
pub(crate) enum MemberLoadDef {
    /// Linear load on one element.
    Distributed {
        /// Element index.
        element: usize,
        /// Components in the member's local axes (else global).
        local: bool,
        /// Components at the `from` node, N/m.
        from: [Expr; 3],
        /// Components at the `to` node (None: as `from`), N/m.
        to: Option<[Expr; 3]>,
        time: TimeDef,
        /// `load #3` (with its origin file).
        label: String,
    },
    /// Weight of every element with mass.
    SelfWeight {
        /// Gravity, m/s².
        gravity: [Expr; 3],
        time: TimeDef,
        label: String,
    },
}

impl MemberLoadDef {
    /// The load's time history.
    pub(crate) fn time(&self) -> &TimeDef {
        match self {
            MemberLoadDef::Distributed { time, .. } | MemberLoadDef::SelfWeight { time, .. } => time,
        }
    }

    /// Where the load is declared, for messages.
    pub(crate) fn label(&self) -> &str {
        match self {
            MemberLoadDef::Distributed { label, .. } | MemberLoadDef::SelfWeight { label, .. } => label,
        }
    }
}

/// The model's compilers of names and values, for [`compile`].
pub(crate) struct LoadCompiler<'a> {
    /// An element's index by name.
    pub element: &'a dyn Fn(&str) -> Option<usize>,
    /// Compiles a value at a location.
    pub value: &'a dyn Fn(&ValueSpec, String) -> Result<Expr, ModelError>,
    /// Compiles a time history at a location.
    pub time: &'a dyn Fn(&TimeSpec, String) -> Result<TimeDef, ModelError>,
    /// A validation error of the model at (location, message).
    pub invalid: &'a dyn Fn(String, String) -> ModelError,
}

/// Compiles a `Distributed` or `SelfWeight` load declared at `loc` (`load #3`); None for a
/// nodal `Force`, which the model compiles itself.
pub(crate) fn compile(l: &LoadSpec, loc: String, c: &LoadCompiler) -> Result<Option<MemberLoadDef>, ModelError> {
    let (value, time) = (c.value, c.time);
    let three = |v: &[ValueSpec; 3], field: &str| -> Result<[Expr; 3], ModelError> {
        let mut out = [Expr::Number(0.0), Expr::Number(0.0), Expr::Number(0.0)];
        for (k, axis) in ["x", "y", "z"].iter().enumerate() {
            out[k] = value(&v[k], format!("{loc} field {field} {axis}"))?;
        }
        Ok(out)
    };
    Ok(Some(match l {
        LoadSpec::Distributed { element: name, axes, from, to, time: t } => {
            let element = (c.element)(name).ok_or_else(|| {
                (c.invalid)(
                    format!("{loc} field element"),
                    format!("unknown element \"{name}\"; name a Beam, TaperedBeam or RigidBeam of the model"),
                )
            })?;
            MemberLoadDef::Distributed {
                element,
                local: *axes == LoadAxes::Local,
                from: three(from, "from")?,
                to: to.as_ref().map(|t| three(t, "to")).transpose()?,
                time: time(t, format!("{loc} field time"))?,
                label: loc,
            }
        }
        LoadSpec::SelfWeight { gravity, time: t } => MemberLoadDef::SelfWeight {
            gravity: three(gravity, "gravity")?,
            time: time(t, format!("{loc} field time"))?,
            label: loc,
        },
        LoadSpec::Force { .. } => return Ok(None),
    }))
}

/// What one load puts on the model at a parameter point.
#[derive(Debug, Clone, Default)]
pub(crate) struct Terms {
    /// (element, its local load) for frame members.
    pub members: Vec<(usize, MemberLoad)>,
    /// Nodal weights of bars and point masses (N).
    pub weights: Vec<(Dof, f64)>,
}

impl Terms {
    /// Every nodal contribution as (equation index, N or N·m): the consistent loads of the
    /// members and the nodal weights.
    pub(crate) fn nodal(&self, model: &Model, elements: &[AnyElement]) -> Vec<(usize, f64)> {
        let map = model.dof_map();
        let mut out = Vec::new();
        for (e, load) in &self.members {
            if let AnyElement::Frame(f) = &elements[*e] {
                let g = f.global_equivalent_loads(load);
                out.extend(f.dofs().iter().zip(g).filter_map(|(d, v)| map.index(*d).map(|j| (j, v))));
            }
        }
        out.extend(self.weights.iter().filter_map(|(d, v)| map.index(*d).map(|j| (j, *v))));
        out
    }
}

/// Refuses loads the model cannot carry: any in a `Line` model, a `Distributed` load on an
/// element that is not a frame member. Errors are (location, message).
pub(crate) fn validate(
    defs: &[MemberLoadDef],
    dimension: Dimension,
    elements: &[AnyElement],
    element_defs: &[ElementDef],
) -> Result<(), (String, String)> {
    for def in defs {
        if dimension == Dimension::Line {
            return Err((
                def.label().to_string(),
                "distributed loads and self-weight need `dimension: Plane` or `dimension: Space` (a Line model's \
                 beams have no axial DOFs); declare the dimension or give nodal `Force` loads"
                    .into(),
            ));
        }
        if let MemberLoadDef::Distributed { element, .. } = def
            && !matches!(elements[*element], AnyElement::Frame(_))
        {
            let d = &element_defs[*element];
            return Err((
                format!("{} field element", def.label()),
                format!(
                    "element \"{}\" is a {}; a Distributed load goes on a Beam, TaperedBeam or RigidBeam",
                    d.name,
                    d.kind.kind_name()
                ),
            ));
        }
    }
    Ok(())
}

/// The global axis of a translation kind.
fn axis(kind: DofKind) -> Option<usize> {
    match kind {
        DofKind::Ux => Some(0),
        DofKind::Uy => Some(1),
        DofKind::Uz => Some(2),
        _ => None,
    }
}

/// Evaluates three components (N/m or m/s²) named `field x`, `field y`, `field z` at `label`;
/// in a Plane model z must be 0.
fn vector(model: &Model, e: &[Expr; 3], values: &[f64], label: &str, field: &str) -> Result<[f64; 3], ModelError> {
    let mut out = [0.0; 3];
    for (k, name) in ["x", "y", "z"].iter().enumerate() {
        out[k] = model.eval_field(&e[k], values, || format!("{label} field {field} {name}"))?;
    }
    if model.dimension() == Dimension::Plane && out[2] != 0.0 {
        return Err(model.invalid(
            format!("{label} field {field} z"),
            format!("z = {} is invalid in a Plane model (no out-of-plane DOFs); set it to 0", out[2]),
        ));
    }
    Ok(out)
}

/// The members' local loads and nodal weights of `def` at `values`, on `elements` (built at
/// the same values).
pub(crate) fn terms(
    model: &Model,
    def: &MemberLoadDef,
    values: &[f64],
    elements: &[AnyElement],
) -> Result<Terms, ModelError> {
    let mut out = Terms::default();
    match def {
        MemberLoadDef::Distributed { element, local, from, to, label, .. } => {
            let a = vector(model, from, values, label, "from")?;
            let b = match to {
                Some(to) => vector(model, to, values, label, "to")?,
                None => a,
            };
            let AnyElement::Frame(f) = &elements[*element] else { return Ok(out) };
            let load = if *local {
                MemberLoad::linear(a, b)
            } else {
                MemberLoad::linear(f.to_local_axes(a), f.to_local_axes(b))
            };
            out.members.push((*element, load));
        }
        MemberLoadDef::SelfWeight { gravity, label, .. } => {
            let g = vector(model, gravity, values, label, "gravity")?;
            for (e, element) in elements.iter().enumerate() {
                match element {
                    AnyElement::Frame(f) if f.mass_per_length.iter().any(|&m| m != 0.0) => {
                        out.members.push((e, MemberLoad::self_weight(f.mass_per_length, f.to_local_axes(g))));
                    }
                    // A bar's consistent load under uniform weight: half at each end.
                    AnyElement::Link(l) if l.kind == LinkKind::Bar && l.mass > 0.0 => {
                        for d in l.dofs() {
                            if let Some(k) = axis(d.kind) {
                                out.weights.push((*d, 0.5 * l.mass * g[k]));
                            }
                        }
                    }
                    AnyElement::PointMass(p) if p.mass > 0.0 => {
                        for d in p.dofs() {
                            if let Some(k) = axis(d.kind) {
                                out.weights.push((*d, p.mass * g[k]));
                            }
                        }
                    }
                    _ => {}
                }
            }
            if out.members.is_empty() && out.weights.is_empty() && g.iter().any(|&v| v != 0.0) {
                return Err(model.invalid(
                    label.clone(),
                    "no element carries mass (no beam or bar with a `density`, no `PointMass`), so this \
                     SelfWeight would add no load; give the elements a density or remove the load"
                        .into(),
                ));
            }
        }
    }
    Ok(out)
}
