//! The follicle's model-file sections, `follicle` and `follicles`, and what they resolve to.
//!
//! A follicle is two beam chains, the whisker and the wall, and named depths. The sections
//! merge under `extends` like every other section (a child's `follicle` replaces the parent's;
//! `follicles` entries replace inherited ones of the same name and add new ones) and are
//! dropped from included models.

use fem_core::NodeId;
use fem_model::expr::Expr;
use fem_model::plugin::Sections;
use fem_model::spec::{Dimension, ValueSpec};
use fem_model::{Model, ModelError};
use serde::Deserialize;
use serde::de::MapAccess;

/// Post-processing description of a follicle: two beam chains and the landmarks.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, rename = "Follicle")]
pub struct FollicleSpec {
    /// A name for the report (needed for the entries of `follicles`).
    #[serde(default)]
    pub name: Option<String>,
    /// Whisker nodes inside the follicle, from the base (smallest x) to the entrance.
    pub whisker: Vec<String>,
    /// Follicle-wall nodes, from the base to the apex, covering the whisker's span.
    pub wall: Vec<String>,
    /// Depth at which r is reported (the ring sinus), in m.
    pub rs: ValueSpec,
    /// Named depths drawn on figures, e.g. ("HB", "x_hb"), in m.
    #[serde(default)]
    pub landmarks: Vec<(String, ValueSpec)>,
    /// `dimension: Space` only: the angle ψ, in rad about the whisker axis x from +y toward +z,
    /// of the direction along which r is signed and its shape classed (default 0: along y, as
    /// in a planar model). The component across it, |r| and r's direction are reported too.
    #[serde(default)]
    pub direction: Option<ValueSpec>,
}

/// The follicle plugin's sections of a model file.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct FollicleSections {
    /// The model's main follicle.
    pub follicle: Option<FollicleSpec>,
    /// More follicles to post-process (e.g. the neighbours in a whisker row), each named.
    pub follicles: Vec<FollicleSpec>,
    /// Mechanoreceptor types and stimulus conditions (see [`crate::receptors`]).
    pub receptors: Option<crate::receptors::ReceptorsSpec>,
}

impl Sections for FollicleSections {
    const FIELDS: &'static [&'static str] = &["follicle", "follicles", "receptors"];

    fn deserialize_field<'de, A: MapAccess<'de>>(&mut self, field: &str, map: &mut A) -> Result<(), A::Error> {
        match field {
            "follicle" => self.follicle = map.next_value()?,
            "receptors" => self.receptors = map.next_value()?,
            _ => self.follicles = map.next_value()?,
        }
        Ok(())
    }

    fn extend(&mut self, child: Self) {
        if child.follicle.is_some() {
            self.follicle = child.follicle;
        }
        if child.receptors.is_some() {
            self.receptors = child.receptors;
        }
        for f in child.follicles {
            match self.follicles.iter_mut().find(|g| g.name == f.name) {
                Some(g) => *g = f,
                None => self.follicles.push(f),
            }
        }
    }

    fn rename_nodes(&mut self, rename: &dyn Fn(&str) -> String) {
        for f in self.follicle.iter_mut().chain(&mut self.follicles) {
            for n in f.whisker.iter_mut().chain(&mut f.wall) {
                *n = rename(n);
            }
        }
    }
}

/// A follicle, resolved against its model.
#[derive(Debug, Clone, PartialEq)]
pub struct FollicleDef {
    /// Name in reports ("" for the model's main `follicle`).
    pub name: String,
    /// Whisker nodes from base to entrance.
    pub whisker: Vec<NodeId>,
    /// Wall nodes from base to apex.
    pub wall: Vec<NodeId>,
    /// Depth of the ring sinus (m), as an expression over the parameters.
    pub rs: Expr,
    /// Landmarks (name, depth in m as an expression).
    pub landmarks: Vec<(String, Expr)>,
    /// In a Space model, the angle ψ (rad) of the direction along which r is signed; None in
    /// Line and Plane models (r is the y displacement).
    pub direction: Option<Expr>,
}

/// The follicles of a model and its receptor types: the data the plugin attaches to it.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Follicles {
    /// The main follicle first, then the `follicles` entries.
    pub follicles: Vec<FollicleDef>,
    /// The resolved `receptors` section.
    pub receptors: Option<crate::receptors::Receptors>,
}

/// The follicles of `model` (empty for a model without the sections).
pub fn follicles(model: &Model) -> &[FollicleDef] {
    model.extension::<Follicles>().map_or(&[], |f| f.follicles.as_slice())
}

/// The main follicle of `model`, if it has one.
pub fn follicle(model: &Model) -> Option<&FollicleDef> {
    follicles(model).first()
}

/// The RS depth and the landmarks of follicle `index` at parameter `values`, in m.
pub fn follicle_depths(model: &Model, index: usize, values: &[f64]) -> Option<(f64, Vec<(String, f64)>)> {
    let f = follicles(model).get(index)?;
    Some((f.rs.eval(values), f.landmarks.iter().map(|(n, e)| (n.clone(), e.eval(values))).collect()))
}

/// Resolves the sections against `model` and attaches them.
pub fn attach(sections: FollicleSections, model: &mut Model) -> Result<(), ModelError> {
    let mut out = Vec::new();
    if let Some(f) = &sections.follicle {
        out.push(resolve(model, f, "follicle")?);
    }
    for (i, f) in sections.follicles.iter().enumerate() {
        let at = format!("follicles #{}", i + 1);
        if f.name.as_deref().is_none_or(str::is_empty) {
            return Err(model.invalid(at, "give each entry of `follicles` a `name`".into()));
        }
        out.push(resolve(model, f, &at)?);
    }
    if !out.is_empty() || sections.receptors.is_some() {
        model.set_extension(Follicles { follicles: out.clone(), receptors: None });
    }
    // After the follicles: an `R` signal needs the follicle attached.
    if let Some(r) = &sections.receptors {
        let receptors = Some(crate::receptors::resolve(model, r)?);
        model.set_extension(Follicles { follicles: out, receptors });
    }
    Ok(())
}

fn resolve(model: &Model, f: &FollicleSpec, at: &str) -> Result<FollicleDef, ModelError> {
    let base = model.evaluate(&[])?;
    let xs = model.node_positions(&base)?;
    let chain = |names: &[String], what: &str| -> Result<Vec<NodeId>, ModelError> {
        let loc = format!("{at} field {what}");
        if names.len() < 2 {
            return Err(model.invalid(loc, "list at least two nodes, base first".into()));
        }
        let nodes = names.iter().map(|n| model.node(n, &loc)).collect::<Result<Vec<_>, _>>()?;
        check_chain(model, &nodes, &xs, &loc)?;
        Ok(nodes)
    };
    let depth = |v: &ValueSpec, loc: String| -> Result<Expr, ModelError> {
        let e = model.compile(v, &loc)?;
        let x = e.eval(&base);
        if !x.is_finite() {
            return Err(model.invalid(loc, format!("evaluates to {x} m; give a finite depth")));
        }
        Ok(e)
    };
    let (whisker, wall) = (chain(&f.whisker, "whisker")?, chain(&f.wall, "wall")?);
    // r = u − f compares two different chains: a node in both would make r vanish there.
    if let Some(n) = whisker.iter().find(|n| wall.contains(n)) {
        return Err(model.invalid(
            format!("{at} field wall"),
            format!(
                "node \"{}\" is in both `whisker` and `wall`, so r = u − f is 0 there; list the whisker's nodes in \
                 `whisker` and the follicle wall's in `wall`",
                model.node_names()[n.0]
            ),
        ));
    }
    // Landmarks are drawn at depths inside the follicle: on the span of the two chains.
    let ends = |c: &[NodeId]| (xs[c[0].0], xs[c[c.len() - 1].0]);
    let ((w0, w1), (f0, f1)) = (ends(&whisker), ends(&wall));
    let (lo, hi) = (w0.min(f0), w1.max(f1));
    let mut landmarks: Vec<(String, Expr)> = Vec::new();
    for (k, (name, v)) in f.landmarks.iter().enumerate() {
        let loc = format!("{at} landmark \"{name}\"");
        if let Some(j) = f.landmarks[..k].iter().position(|(n, _)| n == name) {
            return Err(model.invalid(
                loc,
                format!(
                    "landmarks #{} and #{} are both called \"{name}\"; give each landmark a distinct name",
                    j + 1,
                    k + 1
                ),
            ));
        }
        let e = depth(v, loc.clone())?;
        let x = e.eval(&base);
        if x < lo || x > hi {
            return Err(model.invalid(
                loc,
                format!(
                    "depth {x} m lies outside the follicle [{lo} m, {hi} m] (its chains); give a depth inside it",
                    x = fem_core::Compact(x)
                ),
            ));
        }
        landmarks.push((name.clone(), e));
    }
    Ok(FollicleDef {
        name: f.name.clone().unwrap_or_default(),
        whisker,
        wall,
        rs: depth(&f.rs, format!("{at} field rs"))?,
        landmarks,
        direction: direction(model, f, at)?,
    })
}

/// The follicle's `direction`: required to be finite, allowed only in a Space model (where it
/// defaults to 0, the y axis).
fn direction(model: &Model, f: &FollicleSpec, at: &str) -> Result<Option<Expr>, ModelError> {
    let loc = format!("{at} field direction");
    if model.dimension() != Dimension::Space {
        return match f.direction {
            Some(_) => Err(model.invalid(
                loc,
                format!(
                    "a {:?} model's whisker deflects along y only; `direction` needs `dimension: Space`",
                    model.dimension()
                ),
            )),
            None => Ok(None),
        };
    }
    let e = model.compile(f.direction.as_ref().unwrap_or(&ValueSpec::Number(0.0)), &loc)?;
    let psi = e.eval(&model.evaluate(&[])?);
    if !psi.is_finite() {
        return Err(model.invalid(loc, format!("evaluates to {psi} rad; give a finite angle")));
    }
    Ok(Some(e))
}

/// Each consecutive pair of a chain must be joined by one beam: a node between them (a beam
/// from one of them to a node in between) would make the interpolation of r(x) across it
/// wrong, so it is reported by name.
fn check_chain(model: &Model, nodes: &[NodeId], xs: &[f64], loc: &str) -> Result<(), ModelError> {
    let beams: Vec<[NodeId; 2]> = model.elements().iter().filter_map(|e| e.positioned_nodes()).collect();
    let joined = |a: NodeId, b: NodeId| beams.iter().any(|&[p, q]| (p, q) == (a, b) || (p, q) == (b, a));
    let name = |n: NodeId| &model.node_names()[n.0];
    for w in nodes.windows(2) {
        let (a, b) = (w[0], w[1]);
        if joined(a, b) {
            continue;
        }
        let (lo, hi) = (xs[a.0].min(xs[b.0]), xs[a.0].max(xs[b.0]));
        let between = beams
            .iter()
            .flat_map(|&[p, q]| [(p, q), (q, p)])
            .find(|&(p, q)| (p == a || p == b) && xs[q.0] > lo && xs[q.0] < hi)
            .map(|(_, q)| q);
        let message = match between {
            Some(q) => format!(
                "node \"{}\" lies on the chain between \"{}\" and \"{}\" but is not listed; insert it between them",
                name(q),
                name(a),
                name(b)
            ),
            None => format!(
                "no beam joins \"{}\" and \"{}\"; list the nodes of one beam chain, in order, base first",
                name(a),
                name(b)
            ),
        };
        return Err(model.invalid(loc.to_string(), message));
    }
    Ok(())
}
