//! Contacts of the model file (`contacts:`): a rigid pole against a chain of Plane beams.
//!
//! A contact is not a usual element ([`crate::elements`]): its DOF list spans a whole chain of
//! nodes (the pole's Ux, Uy and every chain node's), and it acts only in the nonlinear solve.
//! It is declared here, compiled once with the topology ([`compile`]), and built at each
//! parameter point as a [`fem_elements::PoleContact`] ([`build`]) that
//! [`crate::nonlinear::solve`] adds to its elements. A model with contacts solves nonlinearly
//! (its `analysis` defaults to `Nonlinear`, and the linear solver refuses it).
//!
//! ```ron
//! contacts: [Pole(name: "pole", node: "P", from: "root", to: "tip", radius: 0.0)],
//! ```

use std::collections::{HashMap, VecDeque};
use std::fmt::Write as _;

use fem_core::{DofKind, Element, NodeId};
use fem_elements::{ContactPoint, FrameDim, PENALTY_FACTOR, PoleContact};
use serde::{Deserialize, Serialize};

use crate::diagrams::{FrameFigure, Panel, Polyline, UNDEFORMED};
use crate::error::ModelError;
use crate::expr::Expr;
use crate::model::{AnyElement, Instance, Model, Solution};
use crate::plot::PALETTE;
use crate::spec::ValueSpec;

/// A contact as written in the model file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub enum ContactSpec {
    /// A rigid pole (a disc of `radius`, m, centred on node `node`) in frictionless penalty
    /// contact with a chain of Plane beams: either the nodes `chain` in order, or the path of
    /// beams from node `from` to node `to`. The pole's node gets DOFs Ux, Uy (constrain them:
    /// `Fix` holds the pole, `Prescribe` moves it).
    Pole {
        /// Contact name (unique among the contacts).
        name: String,
        /// The pole centre's node (it may be connected by nothing else).
        node: String,
        /// The chain's nodes in order (or give `from` and `to`).
        #[serde(default)]
        chain: Option<Vec<String>>,
        /// First node of the chain, followed along the beams to `to`.
        #[serde(default)]
        from: Option<String>,
        /// Last node of the chain.
        #[serde(default)]
        to: Option<String>,
        /// Pole radius, m (≥ 0; default 0, a point).
        #[serde(default)]
        radius: Option<ValueSpec>,
        /// Penalty stiffness, N/m (> 0). Default: [`PENALTY_FACTOR`] · EI/h³, EI the chain
        /// beams' largest bending stiffness, h its shortest segment.
        #[serde(default)]
        penalty: Option<ValueSpec>,
    },
}

impl ContactSpec {
    /// The contact's name.
    pub fn name(&self) -> &str {
        let ContactSpec::Pole { name, .. } = self;
        name
    }
}

/// A contact compiled: nodes resolved, values still expressions.
#[derive(Debug, Clone, PartialEq)]
pub struct ContactDef {
    /// Contact name.
    pub name: String,
    /// `contact #1 "pole"` (for messages).
    pub label: String,
    /// The pole centre's node.
    pub pole: NodeId,
    /// The chain's nodes, in order.
    pub chain: Vec<NodeId>,
    /// The model element joining each consecutive pair of chain nodes.
    pub segments: Vec<usize>,
    route: Route,
    radius: Expr,
    penalty: Option<Expr>,
}

/// How a contact's chain was given.
#[derive(Debug, Clone, PartialEq)]
enum Route {
    /// The nodes in order.
    Nodes(Vec<NodeId>),
    /// The path of beams between two nodes.
    Path(NodeId, NodeId),
}

/// The nodes of a Plane frame member (a beam a contact can follow).
fn plane_beam_nodes(e: &AnyElement) -> Option<(NodeId, NodeId)> {
    match e {
        AnyElement::Frame(b) if b.dim() == FrameDim::Plane => Some(b.nodes()),
        _ => None,
    }
}

/// Compiles the `contacts` section: names and values; [`resolve_chains`] then finds the
/// chains among the built elements.
pub fn compile(
    specs: &[ContactSpec],
    node: &dyn Fn(&str, &str) -> Result<NodeId, ModelError>,
    value: &dyn Fn(&ValueSpec, String) -> Result<Expr, ModelError>,
    invalid: &dyn Fn(String, String) -> ModelError,
) -> Result<Vec<ContactDef>, ModelError> {
    let mut out: Vec<ContactDef> = Vec::new();
    for (i, spec) in specs.iter().enumerate() {
        let ContactSpec::Pole { name, node: pole, chain, from, to, radius, penalty } = spec;
        let label = format!("contact #{i} \"{name}\"");
        let at = |field: &str| format!("{label} field {field}");
        if out.iter().any(|d| &d.name == name) {
            return Err(invalid(label, "a contact with this name exists already; give each a unique name".into()));
        }
        let pole = node(pole, &at("node"))?;
        let route = match (chain, from, to) {
            (Some(names), None, None) => {
                Route::Nodes(names.iter().map(|n| node(n, &at("chain"))).collect::<Result<Vec<_>, _>>()?)
            }
            (None, Some(f), Some(t)) => Route::Path(node(f, &at("from"))?, node(t, &at("to"))?),
            _ => {
                return Err(invalid(
                    at("chain"),
                    "give either `chain: [node names in order]` or both `from` and `to`".into(),
                ));
            }
        };
        let radius = match radius {
            Some(v) => value(v, at("radius"))?,
            None => Expr::Number(0.0),
        };
        let penalty = penalty.as_ref().map(|v| value(v, at("penalty"))).transpose()?;
        out.push(ContactDef {
            name: name.clone(),
            label,
            pole,
            route,
            chain: Vec::new(),
            segments: Vec::new(),
            radius,
            penalty,
        });
    }
    Ok(out)
}

/// Finds each contact's chain and the beam of each of its segments among `elements` (built at
/// the base values).
pub fn resolve_chains(
    defs: &mut [ContactDef],
    elements: &[AnyElement],
    node_names: &[String],
    invalid: &dyn Fn(String, String) -> ModelError,
) -> Result<(), ModelError> {
    let mut edges: HashMap<(NodeId, NodeId), usize> = HashMap::new();
    let mut neighbours: HashMap<NodeId, Vec<NodeId>> = HashMap::new();
    for (i, e) in elements.iter().enumerate() {
        if let Some((a, b)) = plane_beam_nodes(e) {
            edges.entry((a, b)).or_insert(i);
            edges.entry((b, a)).or_insert(i);
            neighbours.entry(a).or_default().push(b);
            neighbours.entry(b).or_default().push(a);
        }
    }
    for def in defs {
        let at = |field: &str| format!("{} field {field}", def.label);
        let nodes = match &def.route {
            Route::Nodes(nodes) => nodes.clone(),
            &Route::Path(f, t) => path(&neighbours, f, t).ok_or_else(|| {
                invalid(
                    at("from"),
                    format!(
                        "no chain of Plane beams joins \"{}\" to \"{}\"; check the node names (and `dimension: Plane`)",
                        node_names[f.0], node_names[t.0]
                    ),
                )
            })?,
        };
        if nodes.len() < 2 || nodes.contains(&def.pole) {
            return Err(invalid(
                at("chain"),
                format!("{} nodes; a chain needs at least 2, and not the pole's node", nodes.len()),
            ));
        }
        def.segments = nodes
            .windows(2)
            .map(|w| {
                edges.get(&(w[0], w[1])).copied().ok_or_else(|| {
                    invalid(
                        at("chain"),
                        format!(
                            "nodes \"{}\" and \"{}\" are not joined by a Plane beam; a contact's chain follows beams \
                             (declare `dimension: Plane`)",
                            node_names[w[0].0], node_names[w[1].0]
                        ),
                    )
                })
            })
            .collect::<Result<Vec<_>, _>>()?;
        def.chain = nodes;
    }
    Ok(())
}

/// The shortest path of beams from `from` to `to` (breadth first), nodes in order.
fn path(neighbours: &HashMap<NodeId, Vec<NodeId>>, from: NodeId, to: NodeId) -> Option<Vec<NodeId>> {
    let mut previous: HashMap<NodeId, NodeId> = HashMap::from([(from, from)]);
    let mut queue = VecDeque::from([from]);
    while let Some(n) = queue.pop_front() {
        if n == to {
            let mut nodes = vec![to];
            while *nodes.last()? != from {
                nodes.push(previous[nodes.last()?]);
            }
            nodes.reverse();
            return Some(nodes);
        }
        for &m in neighbours.get(&n).into_iter().flatten() {
            if let std::collections::hash_map::Entry::Vacant(v) = previous.entry(m) {
                v.insert(n);
                queue.push_back(m);
            }
        }
    }
    None
}

/// The default penalty of `def` at instance `elements` (N/m): [`PENALTY_FACTOR`] · EI/h³.
fn default_penalty(def: &ContactDef, elements: &[AnyElement], position: &dyn Fn(NodeId) -> [f64; 2]) -> f64 {
    let ei = def
        .segments
        .iter()
        .filter_map(|&e| match &elements[e] {
            AnyElement::Frame(b) => Some(b.rigidities()[1]),
            _ => None,
        })
        .fold(0.0, f64::max);
    let h = def
        .chain
        .windows(2)
        .map(|w| {
            let (a, b) = (position(w[0]), position(w[1]));
            (b[0] - a[0]).hypot(b[1] - a[1])
        })
        .fold(f64::INFINITY, f64::min);
    PENALTY_FACTOR * ei / h.powi(3)
}

/// Contact `def` of `model` at instance `instance` (its values, positions and elements).
pub fn build(model: &Model, def: &ContactDef, instance: &Instance) -> Result<PoleContact, ModelError> {
    let values = &instance.parameters;
    let position = |n: NodeId| {
        let p = instance.position(n);
        [p[0], p[1]]
    };
    let at = |field: &str| format!("{} field {field}", def.label);
    let radius = model.eval_field(&def.radius, values, || at("radius"))?;
    if radius < 0.0 {
        return Err(model.invalid(
            at("radius"),
            format!(
                "radius = {radius} m is negative; give the pole's radius ≥ 0 m (0 for a point pole)",
                radius = fem_core::Compact(radius)
            ),
        ));
    }
    let penalty = match &def.penalty {
        Some(p) => model.eval_field(p, values, || at("penalty"))?,
        None => default_penalty(def, &instance.elements, &position),
    };
    if penalty <= 0.0 {
        return Err(model.invalid(
            at("penalty"),
            format!(
                "penalty = {penalty} N/m must be > 0; give a stiffness, or leave the field out for the default",
                penalty = fem_core::Compact(penalty)
            ),
        ));
    }
    let chain: Vec<(NodeId, [f64; 2])> = def.chain.iter().map(|&n| (n, position(n))).collect();
    PoleContact::try_new(def.pole, position(def.pole), radius, &chain, penalty)
        .map_err(|e| model.invalid(def.label.clone(), format!("{e}; change the value or the parameter it refers to")))
}

/// Every contact of `model` at `instance`, in file order.
pub fn build_all(model: &Model, instance: &Instance) -> Result<Vec<PoleContact>, ModelError> {
    model.contacts().iter().map(|d| build(model, d, instance)).collect()
}

/// The pole's DOFs a contact adds (Ux, Uy of its node), for the numbering.
pub const POLE_DOFS: [DofKind; 2] = [DofKind::Ux, DofKind::Uy];

/// One contact at one state, as reported (`solve --json` key `contacts`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ContactReport {
    /// Contact name.
    pub name: String,
    /// Chain segment touched, 0 from the chain's first node.
    pub segment: usize,
    /// Position along that segment (0 at its first node, 1 at its second), -.
    pub xi: f64,
    /// Arc length of the contact point along the undeformed chain from its first node, m.
    pub s: f64,
    /// The contact point on the deformed chain [x, y], m.
    pub point: [f64; 2],
    /// Gap |c − q| − R, m (negative: the penalty's penetration, in contact).
    pub gap: f64,
    /// Force of the pole on the chain [Fx, Fy], N.
    pub force: [f64; 2],
    /// Whether the pole presses on the chain.
    pub in_contact: bool,
}

impl ContactReport {
    fn new(name: &str, p: ContactPoint) -> Self {
        let ContactPoint { segment, xi, s, point, gap, force } = p;
        Self { name: name.to_string(), segment, xi, s, point, gap, force, in_contact: gap < 0.0 }
    }
}

/// The contact `c` at displacements `u` (equation order, m and rad).
pub fn contact_point(model: &Model, c: &PoleContact, u: &[f64]) -> ContactPoint {
    let local: Vec<f64> = c.dofs().iter().map(|d| model.dof_map().index(*d).map_or(0.0, |i| u[i])).collect();
    c.contact_point(&local)
}

/// Every contact of a solved `model` at its solution.
pub fn reports(model: &Model, solution: &Solution) -> Result<Vec<ContactReport>, ModelError> {
    let contacts = build_all(model, &solution.instance)?;
    let u = &solution.solution.displacements;
    Ok(model
        .contacts()
        .iter()
        .zip(&contacts)
        .map(|(d, c)| ContactReport::new(&d.name, contact_point(model, c, u)))
        .collect())
}

/// Adds the contacts to `solve`'s outputs: the `contacts` key of the JSON report, a summary
/// section, and, when the step states were kept, `contacts.csv` (one row per step and contact).
pub fn add_to_outputs(
    model: &Model,
    solution: &Solution,
    states: &crate::nonlinear::StepStates,
    extras: &mut crate::plugin::SolveExtras,
) -> Result<(), ModelError> {
    if model.contacts().is_empty() {
        return Ok(());
    }
    let reports = reports(model, solution)?;
    extras.json.insert("contacts".into(), serde_json::to_value(&reports).expect("serializable contacts"));
    let t = &mut extras.text;
    let _ = writeln!(t, "\ncontacts (force of the pole on the chain; s along the undeformed chain)");
    let _ = writeln!(
        t,
        "  {:<12} {:>7} {:>10} {:>12} {:>12} {:>12} {:>12} {:>12} {:>12}  in contact",
        "name", "segment", "xi (-)", "s (m)", "x (m)", "y (m)", "gap (m)", "Fx (N)", "Fy (N)"
    );
    for r in &reports {
        let _ = writeln!(
            t,
            "  {:<12} {:>7} {:>10.6} {:>12.6e} {:>12.6e} {:>12.6e} {:>12.4e} {:>12.6e} {:>12.6e}  {}",
            r.name, r.segment, r.xi, r.s, r.point[0], r.point[1], r.gap, r.force[0], r.force[1], r.in_contact
        );
    }
    if !states.is_empty() {
        let contacts = build_all(model, &solution.instance)?;
        let header = [
            "step",
            "path (-)",
            "contact",
            "segment",
            "xi (-)",
            "s (m)",
            "x (m)",
            "y (m)",
            "gap (m)",
            "Fx (N)",
            "Fy (N)",
            "in_contact",
        ];
        let rows = states.iter().enumerate().flat_map(|(i, (step, u))| {
            contacts.iter().enumerate().map(move |(k, c)| {
                let p = contact_point(model, c, u);
                vec![
                    (i + 1) as f64,
                    step.path,
                    k as f64,
                    p.segment as f64,
                    p.xi,
                    p.s,
                    p.point[0],
                    p.point[1],
                    p.gap,
                    p.force[0],
                    p.force[1],
                    if p.gap < 0.0 { 1.0 } else { 0.0 },
                ]
            })
        });
        extras.files.push(("contacts.csv".into(), crate::output::csv_bytes(&header, rows)));
    }
    Ok(())
}

/// Every pole's deformed centre (x, y, 0; m) and radius (m) at a solution (none where the
/// contact cannot be built).
pub fn poles(model: &Model, solution: &Solution) -> Vec<([f64; 3], f64)> {
    let Ok(contacts) = build_all(model, &solution.instance) else { return Vec::new() };
    let u = &solution.solution.displacements;
    model
        .contacts()
        .iter()
        .zip(&contacts)
        .map(|(d, c)| {
            let p = solution.instance.position(d.pole);
            let at = |k| model.dof_map().index(fem_core::Dof::new(d.pole, k)).map_or(0.0, |i| u[i]);
            ([p[0] + at(DofKind::Ux), p[1] + at(DofKind::Uy), 0.0], c.radius())
        })
        .collect()
}

/// 65 points around the circle of `centre` and `radius` (m) in the x–y plane.
pub fn circle(centre: [f64; 3], radius: f64) -> impl Iterator<Item = [f64; 3]> {
    (0..=64).map(move |k| {
        let t = std::f64::consts::TAU * k as f64 / 64.0;
        [centre[0] + radius * t.cos(), centre[1] + radius * t.sin(), 0.0]
    })
}

/// Most shapes in [`steps_figure`].
const MAX_SHAPES: usize = 6;

/// The chains of the contacts and their poles at up to `MAX_SHAPES` converged steps evenly
/// along the path (true scale, mm), over the undeformed chains: `contact_steps.svg`/`.png` of
/// `solve --out`. None without contacts or kept steps.
pub fn steps_figure(model: &Model, solution: &Solution, states: &crate::nonlinear::StepStates) -> Option<FrameFigure> {
    if model.contacts().is_empty() || states.is_empty() {
        return None;
    }
    let contacts = build_all(model, &solution.instance).ok()?;
    let mm = 1e3;
    let at = |u: &[f64], n: NodeId, k: DofKind| model.dof_map().index(fem_core::Dof::new(n, k)).map_or(0.0, |i| u[i]);
    let place = |u: &[f64], n: NodeId| {
        let p = solution.instance.position(n);
        (mm * (p[0] + at(u, n, DofKind::Ux)), mm * (p[1] + at(u, n, DofKind::Uy)))
    };
    let zero = vec![0.0; model.dof_map().len()];
    // The steps nearest to evenly spaced path parameters (cut steps crowd where it is hard).
    let nearest = |t: f64| {
        (0..states.len()).min_by(|&i, &j| (states[i].0.path - t).abs().total_cmp(&(states[j].0.path - t).abs()))
    };
    let mut picks: Vec<usize> = (1..=MAX_SHAPES).filter_map(|k| nearest(k as f64 / MAX_SHAPES as f64)).collect();
    picks.dedup();
    let shapes = std::iter::once((None, &zero)).chain(picks.iter().map(|&i| (Some(states[i].0.path), &states[i].1)));
    let mut lines = Vec::new();
    for (j, (path, u)) in shapes.enumerate() {
        let (color, width) = match j {
            0 => (UNDEFORMED, 1),
            _ => (PALETTE[(j - 1) % PALETTE.len()], 2),
        };
        for (k, (d, c)) in model.contacts().iter().zip(&contacts).enumerate() {
            let label = match (k, path) {
                (0, None) => "undeformed".into(),
                (0, Some(t)) => format!("path parameter {t:.2}"),
                _ => String::new(),
            };
            lines.push(Polyline { label, points: d.chain.iter().map(|&n| place(u, n)).collect(), color, width });
            let (cx, cy) = place(u, d.pole);
            // A point pole is drawn as a 0.1 mm circle.
            let r = mm * c.radius().max(1e-4);
            let points = circle([cx, cy, 0.0], r).map(|p| (p[0], p[1])).collect();
            lines.push(Polyline { label: String::new(), points, color, width: 1 });
        }
    }
    Some(FrameFigure {
        panels: vec![Panel {
            title: format!("{}: deformed chains and poles along the path (true scale)", model.name),
            x_label: "x (mm)".into(),
            y_label: "y (mm)".into(),
            lines,
            notes: Vec::new(),
        }],
    })
}
