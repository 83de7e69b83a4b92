//! Building models from other models and from generators, before validation.
//!
//! A model file may
//! - start from another file with `extends: "luo2021.ron"` (path relative to the file) and change
//!   only what differs: an entry with the name of an inherited parameter, node or element replaces
//!   it, a new name is added, `remove: ["k1", "W5", "W4 Rz"]` deletes inherited entries (a
//!   "NODE KIND" pair deletes a constraint), and constraints replace inherited ones on the same
//!   (node, DOF);
//! - generate nodes and elements (`generators`): a chain of equal beams between two nodes, a
//!   spring at every node of a chain, or a whole other model with its names prefixed.
//!
//! All of this is a transformation of [`ModelSpec`] values, so the validated [`crate::Model`]
//! never knows where an entry came from; errors name the file and the generator.

use std::collections::HashSet;
use std::path::{Path, PathBuf};

use fem_core::DofKind;
use serde::{Deserialize, Serialize};

use crate::elements::{BeamSpec, SpringSpec, TaperedBeamSpec};
use crate::error::ModelError;
use crate::model::{parse_ron, read_file};
use crate::plugin::Sections;
use crate::spec::{ConstraintSpec, ElementSpec, LoadSpec, ModelSpec, SectionSpec, ValueSpec};

/// Most elements one generator may create (a typo such as `count: 1000000000` must fail at
/// once, not exhaust memory).
pub const MAX_GENERATED: usize = 1_000_000;

/// How deep `extends` and `Include` may nest (a guard against cycles the path check misses).
const MAX_DEPTH: usize = 16;

/// Most elements a composed model may have in all (its generators' and its included files'
/// together): each generator is limited to [`MAX_GENERATED`], but several, or includes of
/// includes, multiply.
pub const MAX_MODEL_ELEMENTS: usize = 2_000_000;

/// Most model files one composition reads, counting a file each time it is included: three
/// includes of a file that includes itself three times, twelve deep, are half a million reads.
pub const MAX_FILE_READS: usize = 1000;

/// The state of one composition: the files being read (outermost first), for cycles and depth,
/// and how many files it has read.
#[derive(Debug, Default)]
struct Composing {
    stack: Vec<PathBuf>,
    reads: usize,
}

/// Cross-section of a generated beam chain: a `Beam` section. A `Tapered` one varies linearly
/// along the whole chain, from `radius_from` at its first node to `radius_to` at its last, and
/// each element is a [`crate::spec::ElementSpec::TaperedBeam`] with its share of the taper.
pub type ChainSection = SectionSpec;

/// The plane curve of a [`GeneratorSpec::CurvedChain`], relative to its vertex node.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub enum CurveSpec {
    /// The parabola y = a ξ², x = ξ (ξ the distance along the vertex tangent, in m), the form
    /// used to describe rat whisker curvature (Towal et al. 2011, PLoS Comput Biol). a = 0 is a
    /// straight chain along +x; a > 0 bends toward +y.
    Parabola {
        /// Curvature coefficient a, in 1/m (the curvature at the vertex is 2a).
        a: ValueSpec,
    },
    /// The circular arc of curvature κ through the vertex, tangent to +x there, with ξ its arc
    /// length (m): x = ξ sinc(κξ), y = (κξ²/2) sinc²(κξ/2), i.e. sin(κξ)/κ and (1 − cos κξ)/κ,
    /// written so that κ = 0 is the straight chain. κ > 0 bends toward +y (radius 1/κ).
    Arc {
        /// Curvature κ, in 1/m.
        curvature: ValueSpec,
    },
}

/// A generator of nodes and elements.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub enum GeneratorSpec {
    /// `count` equal beams from node `from` to node `to`. Creates the interior nodes
    /// `{name}1` … `{name}{count−1}` (evenly spaced in x) and the elements `{name}_e1` … .
    BeamChain {
        /// Prefix of the generated names.
        name: String,
        /// First node (existing).
        from: String,
        /// Last node (existing, larger x).
        to: String,
        /// Number of elements (≥ 1).
        count: usize,
        /// Young's modulus, in Pa.
        youngs_modulus: ValueSpec,
        /// Cross-section.
        section: ChainSection,
        /// Density, in kg/m³ (optional: massless without it).
        #[serde(default)]
        density: Option<ValueSpec>,
        /// Shear modulus G, in Pa (Space; or `poissons_ratio`), as for `Beam`.
        #[serde(default)]
        shear_modulus: Option<ValueSpec>,
        /// Poisson's ratio ν (Space; G = E / (2 (1 + ν))), as for `Beam`.
        #[serde(default)]
        poissons_ratio: Option<ValueSpec>,
        /// Orientation vector of every element's local x–z plane (Space; default (0, 0, 1)).
        #[serde(default)]
        orientation: Option<[ValueSpec; 3]>,
    },
    /// `count` beams along a plane curve, from the existing node `from` to a new node `to`,
    /// an intrinsically curved member such as a whisker shaft. The curve is given in the x–y
    /// plane relative to the node `vertex` (its tangent there is the +x axis); the nodes sit at
    /// evenly spaced values of the curve's parameter ξ from `start` to `end` (see [`CurveSpec`]:
    /// the distance along the tangent for a parabola, the arc length for an arc).
    /// `from` keeps its own position (put it on the curve at ξ = `start`); the interior nodes are
    /// `{name}1` … `{name}{count−1}`, the elements `{name}_e1` … . Needs `dimension: Plane` or
    /// `Space` (the nodes get a y coordinate, even for a straight curve).
    CurvedChain {
        /// Prefix of the generated names.
        name: String,
        /// The curve's origin (existing node): ξ = 0 there, with the tangent along +x.
        vertex: String,
        /// First node (existing), at ξ = `start`.
        from: String,
        /// Last node, created by the generator at ξ = `end`.
        to: String,
        /// Curve parameter at `from`, in m (default 0: `from` is the vertex).
        #[serde(default)]
        start: Option<ValueSpec>,
        /// Curve parameter at `to`, in m.
        end: ValueSpec,
        /// The curve.
        curve: CurveSpec,
        /// Number of elements (≥ 1).
        count: usize,
        /// Young's modulus, in Pa.
        youngs_modulus: ValueSpec,
        /// Cross-section (a `Tapered` radius varies linearly in ξ).
        section: ChainSection,
        /// Density, in kg/m³ (optional: massless without it).
        #[serde(default)]
        density: Option<ValueSpec>,
        /// Shear modulus G, in Pa (Space; or `poissons_ratio`).
        #[serde(default)]
        shear_modulus: Option<ValueSpec>,
        /// Poisson's ratio ν (Space).
        #[serde(default)]
        poissons_ratio: Option<ValueSpec>,
        /// Orientation vector of every element's local x–z plane (Space; default (0, 0, 1)).
        #[serde(default)]
        orientation: Option<[ValueSpec; 3]>,
    },
    /// A spring from every node of a generated chain to node `to`, named `{name}{i}`.
    SpringsAlong {
        /// Prefix of the generated spring names.
        name: String,
        /// The `name` of a `BeamChain` generator above.
        chain: String,
        /// The node every spring connects to (e.g. a ground node).
        to: String,
        /// Stiffness of each spring, in N/m.
        stiffness: ValueSpec,
        /// Also put springs at the chain's two end nodes (default: interior nodes only).
        #[serde(default)]
        ends: bool,
        /// DOF the springs connect (default Uy).
        #[serde(default = "default_uy")]
        dof: DofKind,
    },
    /// Every node, element, constraint and load of another model file, with `prefix` put in
    /// front of node and element names. Its parameters are shared: a parameter this file (or an
    /// earlier include) already defines keeps its value, others are added. Its plugin
    /// sections are dropped.
    Include {
        /// The model file, relative to this one.
        file: String,
        /// Prefix for node and element names, e.g. "C2_".
        prefix: String,
        /// Keep the included model's constraints (default true).
        #[serde(default = "default_true")]
        constraints: bool,
        /// Keep the included model's loads (default true).
        #[serde(default = "default_true")]
        loads: bool,
    },
}

fn default_uy() -> DofKind {
    DofKind::Uy
}

fn default_true() -> bool {
    true
}

fn invalid(path: &Path, location: String, message: String) -> ModelError {
    ModelError::Invalid { path: path.display().to_string(), location, message }
}

/// Reads a model file and resolves `extends` and `generators`, returning a plain specification.
pub fn load_spec<S: Sections>(path: &Path) -> Result<ModelSpec<S>, ModelError> {
    load_at_depth(path, None, &mut Composing::default())
}

/// Resolves `extends` and `generators` of a parsed specification read from `path`.
pub fn resolve_spec<S: Sections>(spec: ModelSpec<S>, path: &Path) -> Result<ModelSpec<S>, ModelError> {
    resolve(spec, path, &mut Composing { stack: vec![canonical(path)], reads: 1 })
}

fn canonical(path: &Path) -> PathBuf {
    std::fs::canonicalize(path).unwrap_or_else(|_| path.to_path_buf())
}

/// Reads and resolves the model file `path`, which the file `via.0` names in its `via.1`
/// (`extends` or a generator's `Include`): where a cycle or a limit is reported.
fn load_at_depth<S: Sections>(
    path: &Path,
    via: Option<(&Path, &str)>,
    c: &mut Composing,
) -> Result<ModelSpec<S>, ModelError> {
    let (referrer, via) = via.unwrap_or((path, "extends"));
    let key = canonical(path);
    if c.stack.contains(&key) {
        let chain: Vec<String> = c.stack.iter().chain(std::iter::once(&key)).map(|p| p.display().to_string()).collect();
        return Err(invalid(referrer, via.into(), format!("circular inclusion: {}", chain.join(" -> "))));
    }
    if c.stack.len() >= MAX_DEPTH {
        return Err(invalid(referrer, via.into(), format!("models nest more than {MAX_DEPTH} deep")));
    }
    c.reads += 1;
    if c.reads > MAX_FILE_READS {
        return Err(invalid(
            referrer,
            via.into(),
            format!(
                "the model reads more than {MAX_FILE_READS} files (counting each include of a file); include \
                 fewer files, or generate repeated parts with generators"
            ),
        ));
    }
    let spec: ModelSpec<S> = parse_ron(&read_file(path)?, &path.display().to_string(), "Model")?;
    c.stack.push(key);
    let out = resolve(spec, path, c);
    c.stack.pop();
    out
}

fn relative(path: &Path, file: &str) -> PathBuf {
    path.parent().unwrap_or(Path::new(".")).join(file)
}

fn resolve<S: Sections>(mut spec: ModelSpec<S>, path: &Path, c: &mut Composing) -> Result<ModelSpec<S>, ModelError> {
    if let Some(base_file) = spec.extends.take() {
        let base = load_at_depth(&relative(path, &base_file), Some((path, "extends")), c)
            .map_err(|e| e.referred_from(&path.display().to_string(), "extends"))?;
        spec = merge(base, spec, path)?;
    } else if !spec.remove.is_empty() {
        return Err(invalid(
            path,
            "remove".into(),
            "`remove` needs `extends`: there is nothing inherited to remove".into(),
        ));
    }
    let generators = std::mem::take(&mut spec.generators);
    // The chains' elements counted before any is made (a count past its own limit is refused
    // by name when its generator is expanded).
    let chained = generators
        .iter()
        .map(|g| match g {
            GeneratorSpec::BeamChain { count, .. } | GeneratorSpec::CurvedChain { count, .. } => {
                if *count > MAX_GENERATED { 0 } else { *count }
            }
            _ => 0,
        })
        .fold(spec.elements.len(), usize::saturating_add);
    if chained > MAX_MODEL_ELEMENTS {
        return Err(invalid(
            path,
            "generators".into(),
            format!(
                "the chains would make {chained} elements, more than the {MAX_MODEL_ELEMENTS} a model may have in \
                 all; use fewer or coarser chains"
            ),
        ));
    }
    for (i, g) in generators.iter().enumerate() {
        // Errors of this file's generator; an included file's own errors keep their location.
        let here = path.display().to_string();
        expand(&mut spec, g, path, c).map_err(|e| match e {
            ModelError::Invalid { path, location, message } if path == here => {
                ModelError::Invalid { path, location: format!("generator #{} ({location})", i + 1), message }
            }
            other => other,
        })?;
    }
    mark_origins(&mut spec, &path.display().to_string());
    Ok(spec)
}

/// Records `file` as the origin of every entry that has none yet (this file's own entries).
fn mark_origins<S>(spec: &mut ModelSpec<S>, file: &str) {
    let keys: Vec<String> = spec
        .parameters
        .iter()
        .map(|p| format!("parameter {}", p.name))
        .chain(spec.nodes.iter().map(|n| format!("node {}", n.name)))
        .chain(spec.elements.iter().map(|e| format!("element {}", e.name())))
        .chain(spec.constraints.iter().map(|c| {
            let (n, k) = constraint_key(c);
            format!("constraint {n} {k}")
        }))
        .collect();
    for k in keys {
        spec.origins.entries.entry(k).or_insert_with(|| file.to_string());
    }
    spec.origins.loads.resize(spec.loads.len(), file.to_string());
}

/// Replaces entries of `base` by name with those of `variant`, appends new ones, applies removals.
fn merge<S: Sections>(mut base: ModelSpec<S>, variant: ModelSpec<S>, path: &Path) -> Result<ModelSpec<S>, ModelError> {
    if variant.schema_version != base.schema_version {
        return Err(invalid(
            path,
            "schema_version".into(),
            format!("{} differs from the extended model's {}", variant.schema_version, base.schema_version),
        ));
    }
    let base_nodes: HashSet<String> = base.nodes.iter().map(|n| n.name.clone()).collect();
    let mut adds_nodes = false;
    // The variant's entries are its own, even where they replace inherited ones.
    let own = |key: String, base: &mut ModelSpec<S>| {
        base.origins.entries.remove(&key);
    };
    for p in &variant.parameters {
        own(format!("parameter {}", p.name), &mut base);
    }
    for n in &variant.nodes {
        own(format!("node {}", n.name), &mut base);
    }
    for e in &variant.elements {
        own(format!("element {}", e.name()), &mut base);
    }
    for c in &variant.constraints {
        let (n, k) = constraint_key(c);
        own(format!("constraint {n} {k}"), &mut base);
    }
    for p in variant.parameters {
        match base.parameters.iter_mut().find(|q| q.name == p.name) {
            Some(q) => *q = p,
            None => base.parameters.push(p),
        }
    }
    for n in variant.nodes {
        match base.nodes.iter_mut().find(|m| m.name == n.name) {
            Some(m) => *m = n,
            None => {
                adds_nodes = true;
                base.nodes.push(n)
            }
        }
    }
    for e in variant.elements {
        match base.elements.iter_mut().find(|f| f.name() == e.name()) {
            Some(f) => *f = e,
            None => base.elements.push(e),
        }
    }
    for c in variant.constraints {
        let key = constraint_key(&c);
        match base.constraints.iter_mut().find(|d| constraint_key(d) == key) {
            Some(d) => *d = c,
            None => base.constraints.push(c),
        }
    }
    base.loads.extend(variant.loads);
    for c in variant.contacts {
        match base.contacts.iter_mut().find(|d| d.name() == c.name()) {
            Some(d) => *d = c,
            None => base.contacts.push(c),
        }
    }
    for case in variant.load_cases {
        match base.load_cases.iter_mut().find(|c| c.name == case.name) {
            Some(c) => *c = case,
            None => base.load_cases.push(case),
        }
    }
    for name in &variant.remove {
        let before = (base.parameters.len(), base.nodes.len(), base.elements.len(), base.constraints.len());
        let contacts = base.contacts.len();
        base.contacts.retain(|c| c.name() != name);
        base.parameters.retain(|p| &p.name != name);
        base.nodes.retain(|n| &n.name != name);
        base.elements.retain(|e| e.name() != name);
        // "NODE KIND", e.g. "W4 Rz", removes an inherited constraint.
        if let Some((node, kind)) = name.split_once(' ') {
            base.constraints.retain(|c| {
                let (n, k) = constraint_key(c);
                !(n == node && k.to_string() == kind)
            });
        }
        let unchanged = contacts == base.contacts.len();
        if unchanged && before == (base.parameters.len(), base.nodes.len(), base.elements.len(), base.constraints.len())
        {
            return Err(invalid(
                path,
                "remove".into(),
                format!(
                    "\"{name}\" is not a parameter, node, element or contact of the extended model, nor a \
                     constrained \"NODE KIND\" such as \"W4 Rz\""
                ),
            ));
        }
    }
    let removes_nodes = base.nodes.len() < base_nodes.len();
    // A dimension the variant changes changes every node's DOFs.
    let redimensions = variant.dimension.is_some_and(|d| d != base.dimension.unwrap_or_default());
    base.dof_order = match variant.dof_order {
        Some(order) => Some(order),
        // An inherited explicit order only fits an unchanged node set and dimension.
        None if adds_nodes || removes_nodes || redimensions => None,
        None => base.dof_order,
    };
    base.name = variant.name;
    if !variant.description.is_empty() {
        base.description = variant.description;
    }
    base.penalty = variant.penalty.or(base.penalty);
    base.dimension = variant.dimension.or(base.dimension);
    base.sections.extend(variant.sections);
    base.dynamics = variant.dynamics.or(base.dynamics);
    base.analysis = variant.analysis.or(base.analysis);
    base.generators = variant.generators;
    Ok(base)
}

fn constraint_key(c: &ConstraintSpec) -> (String, DofKind) {
    match c {
        ConstraintSpec::Fix { node, dof } | ConstraintSpec::Prescribe { node, dof, .. } => (node.clone(), *dof),
    }
}

/// The position expressions (x, y, z; y and z None when not given) of node `name`.
fn node_xyz<S>(spec: &ModelSpec<S>, name: &str, path: &Path, field: &str) -> Result<[Option<String>; 3], ModelError> {
    let t = |v: &Option<ValueSpec>| v.as_ref().map(|v| format!("({})", v.text()));
    spec.nodes
        .iter()
        .find(|n| n.name == name)
        .map(|n| [Some(format!("({})", n.x.text())), t(&n.y), t(&n.z)])
        .ok_or_else(|| {
            invalid(path, format!("field {field}"), format!("unknown node \"{name}\"; define it before the generator"))
        })
}

fn text(v: &ValueSpec) -> String {
    format!("({})", v.text())
}

fn expand<S: Sections>(
    spec: &mut ModelSpec<S>,
    g: &GeneratorSpec,
    path: &Path,
    c: &mut Composing,
) -> Result<(), ModelError> {
    let result = expand_one(spec, g, path, c);
    if result.is_ok() && spec.elements.len() > MAX_MODEL_ELEMENTS {
        return Err(invalid(
            path,
            "elements".into(),
            format!(
                "{} elements after this generator, more than the {MAX_MODEL_ELEMENTS} a model may have in all; use \
                 fewer or coarser chains",
                spec.elements.len()
            ),
        ));
    }
    result
}

fn expand_one<S: Sections>(
    spec: &mut ModelSpec<S>,
    g: &GeneratorSpec,
    path: &Path,
    c: &mut Composing,
) -> Result<(), ModelError> {
    match g {
        GeneratorSpec::BeamChain {
            name,
            from,
            to,
            count,
            youngs_modulus,
            section,
            density,
            shear_modulus,
            poissons_ratio,
            orientation,
        } => {
            let n = chain_count(name, "BeamChain", *count, path)?;
            let nodes = straight_nodes(spec, name, from, to, n, path)?;
            let member = ChainMember { youngs_modulus, section, density, shear_modulus, poissons_ratio, orientation };
            chain_elements(spec, name, &nodes, &member);
            Ok(())
        }
        GeneratorSpec::CurvedChain {
            name,
            vertex,
            from,
            to,
            start,
            end,
            curve,
            count,
            youngs_modulus,
            section,
            density,
            shear_modulus,
            poissons_ratio,
            orientation,
        } => {
            let n = chain_count(name, "CurvedChain", *count, path)?;
            let nodes = curved_nodes(spec, name, [vertex, from, to], [start.as_ref(), Some(end)], curve, n, path)?;
            let member = ChainMember { youngs_modulus, section, density, shear_modulus, poissons_ratio, orientation };
            chain_elements(spec, name, &nodes, &member);
            Ok(())
        }
        GeneratorSpec::SpringsAlong { name, chain, to, stiffness, ends, dof } => {
            let chain_nodes = chain_nodes(spec, chain).ok_or_else(|| {
                invalid(
                    path,
                    format!("SpringsAlong \"{name}\" field chain"),
                    format!("no BeamChain named \"{chain}\" was generated before this generator"),
                )
            })?;
            let range = if *ends { 0..chain_nodes.len() } else { 1..chain_nodes.len().saturating_sub(1) };
            for i in range {
                spec.elements.push(ElementSpec::Spring(SpringSpec {
                    name: format!("{name}{i}"),
                    from: chain_nodes[i].clone(),
                    to: to.clone(),
                    stiffness: stiffness.clone(),
                    dof: Some(*dof),
                    direction: None,
                    law: None,
                }));
            }
            Ok(())
        }
        GeneratorSpec::Include { file, prefix, constraints, loads } => {
            let mut other: ModelSpec<S> = load_at_depth(&relative(path, file), Some((path, "Include")), c)
                .map_err(|e| e.referred_from(&path.display().to_string(), "file"))?;
            prefix_names(&mut other, prefix);
            for (key, file) in std::mem::take(&mut other.origins.entries) {
                let key = match key.split_once(' ') {
                    Some((kind @ ("node" | "element" | "constraint"), rest)) => format!("{kind} {prefix}{rest}"),
                    _ => key,
                };
                spec.origins.entries.entry(key).or_insert(file);
            }
            for p in other.parameters {
                if !spec.parameters.iter().any(|q| q.name == p.name) {
                    spec.parameters.push(p);
                }
            }
            spec.nodes.extend(other.nodes);
            spec.elements.extend(other.elements);
            if *constraints {
                spec.constraints.extend(other.constraints);
            }
            if *loads {
                spec.origins.loads.resize(spec.loads.len(), path.display().to_string());
                spec.origins.loads.extend(other.origins.loads);
                spec.loads.extend(other.loads);
            }
            if spec.penalty.is_none() {
                spec.penalty = other.penalty;
            }
            if spec.dimension.is_none() {
                spec.dimension = other.dimension;
            }
            // The including model's numbering replaces any explicit order.
            spec.dof_order = None;
            Ok(())
        }
    }
}

/// Adds the interior nodes of a straight chain of `n` elements from `from` to `to` (positions
/// interpolated between theirs) and returns all its node names.
fn straight_nodes<S>(
    spec: &mut ModelSpec<S>,
    name: &str,
    from: &str,
    to: &str,
    n: usize,
    path: &Path,
) -> Result<Vec<String>, ModelError> {
    let (pa, pb) = (node_xyz(spec, from, path, "from")?, node_xyz(spec, to, path, "to")?);
    // Interpolates coordinate c between the ends; None when neither end gives it.
    let between = |c: usize, i: usize| -> Option<ValueSpec> {
        if pa[c].is_none() && pb[c].is_none() {
            return None;
        }
        let (a, b) = (pa[c].as_deref().unwrap_or("0"), pb[c].as_deref().unwrap_or("0"));
        Some(ValueSpec::Text(format!("{a} + ({b} - {a}) * {i} / {n}")))
    };
    let nodes = chain_node_names(name, from, to, n);
    for (i, node) in nodes.iter().enumerate().take(n).skip(1) {
        spec.nodes.push(crate::spec::NodeSpec {
            name: node.clone(),
            x: between(0, i).expect("x is always given"),
            y: between(1, i),
            z: between(2, i),
        });
    }
    Ok(nodes)
}

/// Adds the nodes after `from` of a chain of `n` elements along `curve` (relative to `vertex`,
/// at evenly spaced ξ from `start`, default 0, to `end`), the last one `to`, and returns all its
/// node names.
fn curved_nodes<S>(
    spec: &mut ModelSpec<S>,
    name: &str,
    [vertex, from, to]: [&String; 3],
    [start, end]: [Option<&ValueSpec>; 2],
    curve: &CurveSpec,
    n: usize,
    path: &Path,
) -> Result<Vec<String>, ModelError> {
    let pv = node_xyz(spec, vertex, path, "vertex")?;
    node_xyz(spec, from, path, "from")?;
    if spec.nodes.iter().any(|m| &m.name == to) {
        return Err(invalid(
            path,
            format!("CurvedChain \"{name}\" field to"),
            format!("node \"{to}\" exists already; the generator creates its last node, so give a new name"),
        ));
    }
    let (s0, s1) = (start.map_or("0".to_string(), text), end.map_or("0".to_string(), text));
    let (xv, yv) = (pv[0].clone().expect("x is always given"), pv[1].clone().unwrap_or("0".into()));
    let nodes = chain_node_names(name, from, to, n);
    for (i, node) in nodes.iter().enumerate().skip(1) {
        let xi = format!("({s0} + ({s1} - {s0}) * {i} / {n})");
        let (x, y) = match curve {
            CurveSpec::Parabola { a } => (xi.clone(), format!("{} * {xi} ^ 2", text(a))),
            CurveSpec::Arc { curvature } => {
                let k = text(curvature);
                (format!("{xi} * sinc({k} * {xi})"), format!("{k} * {xi} ^ 2 / 2 * sinc({k} * {xi} / 2) ^ 2"))
            }
        };
        spec.nodes.push(crate::spec::NodeSpec {
            name: node.clone(),
            x: ValueSpec::Text(format!("{xv} + {x}")),
            y: Some(ValueSpec::Text(format!("{yv} + {y}"))),
            z: pv[2].clone().map(ValueSpec::Text),
        });
    }
    Ok(nodes)
}

/// `count` checked: at least 1 and at most [`MAX_GENERATED`].
fn chain_count(name: &str, kind: &str, count: usize, path: &Path) -> Result<usize, ModelError> {
    if count == 0 || count > MAX_GENERATED {
        return Err(invalid(
            path,
            format!("{kind} \"{name}\" field count"),
            format!("{count} elements: give at least 1 and at most {MAX_GENERATED}"),
        ));
    }
    Ok(count)
}

/// The node names of a chain of `n` elements: `from`, `{name}1` … `{name}{n−1}`, `to`.
fn chain_node_names(name: &str, from: &str, to: &str, n: usize) -> Vec<String> {
    (0..=n)
        .map(|i| match i {
            0 => from.to_string(),
            i if i == n => to.to_string(),
            i => format!("{name}{i}"),
        })
        .collect()
}

/// The member fields every element of a generated chain shares.
struct ChainMember<'a> {
    youngs_modulus: &'a ValueSpec,
    section: &'a ChainSection,
    density: &'a Option<ValueSpec>,
    shear_modulus: &'a Option<ValueSpec>,
    poissons_ratio: &'a Option<ValueSpec>,
    orientation: &'a Option<[ValueSpec; 3]>,
}

/// Appends the elements `{name}_e1` … joining consecutive `nodes`: a `Beam` each for a uniform
/// section, a `TaperedBeam` each (end radii interpolated by element index) for a tapered one.
fn chain_elements<S>(spec: &mut ModelSpec<S>, name: &str, nodes: &[String], m: &ChainMember) {
    let n = nodes.len() - 1;
    let beam = |i: usize, section: SectionSpec| {
        ElementSpec::Beam(BeamSpec {
            name: format!("{name}_e{}", i + 1),
            from: nodes[i].clone(),
            to: nodes[i + 1].clone(),
            youngs_modulus: m.youngs_modulus.clone(),
            section,
            density: m.density.clone(),
            shear_modulus: m.shear_modulus.clone(),
            poissons_ratio: m.poissons_ratio.clone(),
            orientation: m.orientation.clone(),
        })
    };
    for i in 0..n {
        spec.elements.push(match m.section {
            SectionSpec::Tapered { radius_from, radius_to } => {
                let (ra, rb) = (text(radius_from), text(radius_to));
                let r = |k: usize| ValueSpec::Text(format!("{ra} + ({rb} - {ra}) * {k} / {n}"));
                ElementSpec::TaperedBeam(TaperedBeamSpec {
                    name: format!("{name}_e{}", i + 1),
                    from: nodes[i].clone(),
                    to: nodes[i + 1].clone(),
                    youngs_modulus: m.youngs_modulus.clone(),
                    radius_from: r(i),
                    radius_to: r(i + 1),
                    density: m.density.clone(),
                    shear_modulus: m.shear_modulus.clone(),
                    poissons_ratio: m.poissons_ratio.clone(),
                    orientation: m.orientation.clone(),
                })
            }
            uniform => beam(i, uniform.clone()),
        });
    }
}

/// The nodes of a generated chain `name`, first to last, recovered from the generated elements.
fn chain_nodes<S>(spec: &ModelSpec<S>, name: &str) -> Option<Vec<String>> {
    let prefix = format!("{name}_e");
    let mut nodes = Vec::new();
    for e in &spec.elements {
        let (n, from, to) = match e {
            ElementSpec::Beam(b) => (&b.name, &b.from, &b.to),
            ElementSpec::TaperedBeam(b) => (&b.name, &b.from, &b.to),
            _ => continue,
        };
        if n.strip_prefix(&prefix).is_some_and(|k| k.parse::<usize>().is_ok()) {
            if nodes.is_empty() {
                nodes.push(from.clone());
            }
            nodes.push(to.clone());
        }
    }
    (!nodes.is_empty()).then_some(nodes)
}

/// Puts `prefix` in front of every node and element name (and every reference to them).
fn prefix_names<S: Sections>(spec: &mut ModelSpec<S>, prefix: &str) {
    let p = |s: &mut String| *s = format!("{prefix}{s}");
    for n in &mut spec.nodes {
        p(&mut n.name);
    }
    for e in &mut spec.elements {
        e.rename(&mut |s| p(s));
    }
    for c in &mut spec.constraints {
        match c {
            ConstraintSpec::Fix { node, .. } | ConstraintSpec::Prescribe { node, .. } => p(node),
        }
    }
    for l in &mut spec.loads {
        match l {
            LoadSpec::Force { node, .. } => p(node),
            LoadSpec::Distributed { element, .. } => p(element),
            LoadSpec::SelfWeight { .. } => {}
        }
    }
    // An included model's cases and plugin sections belong to it, not to the including model.
    spec.load_cases.clear();
    if spec.sections.keep_when_included() {
        spec.sections.rename_nodes(&|n| format!("{prefix}{n}"));
    } else {
        spec.sections = S::default();
    }
}

/// Applies the load case `name` of a resolved specification: its loads are added and its
/// constraints replace the model's on the same (node, DOF). The cases are then dropped.
pub fn apply_load_case<S>(mut spec: ModelSpec<S>, name: &str, path: &Path) -> Result<ModelSpec<S>, ModelError> {
    let Some(case) = spec.load_cases.iter().find(|c| c.name == name).cloned() else {
        let known: Vec<&str> = spec.load_cases.iter().map(|c| c.name.as_str()).collect();
        return Err(invalid(
            path,
            "load_cases".into(),
            if known.is_empty() {
                format!("there is no load case \"{name}\": the model defines none")
            } else {
                format!("there is no load case \"{name}\"; known cases: {}", known.join(", "))
            },
        ));
    };
    spec.loads.extend(case.loads);
    for c in case.constraints {
        let key = constraint_key(&c);
        match spec.constraints.iter_mut().find(|d| constraint_key(d) == key) {
            Some(d) => *d = c,
            None => spec.constraints.push(c),
        }
    }
    spec.load_cases.clear();
    Ok(spec)
}
