//! A validated model: names resolved, topology fixed, values computed from parameters on demand.
//!
//! [`Model`] is built once from a [`ModelSpec`]; its DOF numbering and sparsity pattern depend
//! only on the topology. Each parameter point ([`Model::evaluate`]) gives an [`Instance`], the
//! concrete elements and prescribed values, which a [`ModelSolver`] solves reusing the pattern
//! and the symbolic factorization.

use std::any::Any;
use std::collections::HashMap;
use std::path::Path;
use std::sync::Arc;

pub use crate::elements::AnyElement;
use crate::elements::{BuildError, Compiled, Compiler, Inputs, KindDef};
use fem_core::{
    Assembler, ConstraintMethod, CoreError, Dof, DofKind, DofMap, Element, MassLumping, MatrixKind, NodeId,
    StaticSolution, StaticSolver, TimeFunction,
};

use crate::error::ModelError;
use crate::expr::Expr;
use crate::member_loads::{LoadCompiler, MemberLoadDef};
use crate::params::{Parameters, compile_value};
use crate::plugin::{NoPlugin, Plugin};
use crate::spec::{ConstraintSpec, Dimension, LoadSpec, ModelSpec, SCHEMA_VERSION, TimeSpec, ValueSpec};

mod magnitude;

/// Refuses the name of the `i`-th node (0-based) if it is empty or holds a ':', which the
/// outputs use between a node and a DOF kind (`--history W5:Uy`, `W5:Uy` columns).
fn check_node_name(name: &str, i: usize) -> Result<(), String> {
    if name.is_empty() {
        return Err(format!(
            "the {} entry of `nodes` has an empty name; give it a name (letters, digits, '_')",
            ordinal(i + 1)
        ));
    }
    if name.contains(':') {
        return Err(format!(
            "node name \"{name}\" (the {} entry of `nodes`) contains ':', which separates a node from its DOF \
             in outputs and options (`W5:Uy`); rename it, e.g. \"{}\"",
            ordinal(i + 1),
            name.replace(':', "_")
        ));
    }
    Ok(())
}

/// "1st", "2nd", "3rd", "4th", ..., "11th", "21st".
fn ordinal(n: usize) -> String {
    let suffix = match (n % 10, n % 100) {
        (_, 11..=13) => "th",
        (1, _) => "st",
        (2, _) => "nd",
        (3, _) => "rd",
        _ => "th",
    };
    format!("{n}{suffix}")
}

/// How Dirichlet constraints are imposed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, clap::ValueEnum, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum BcMethod {
    /// The paper's penalty method (Eqs. 5–6), β from the model's `penalty`.
    #[default]
    Penalty,
    /// Exact elimination of the constrained DOFs.
    Elimination,
}

/// A time history as declared, its parameters still expressions.
#[derive(Debug, Clone, PartialEq, Default)]
pub(crate) enum TimeDef {
    #[default]
    Constant,
    RampHold(Expr),
    Sine(Expr, Option<Expr>),
}

/// An element as declared: its name, its compiled fields and its kind's data.
#[derive(Debug, Clone, PartialEq)]
pub struct ElementDef {
    /// Element name from the file.
    pub name: String,
    /// Its nodes and value expressions ([`crate::elements::Compiler`]).
    pub compiled: Compiled,
    /// Its kind.
    pub kind: KindDef,
}

impl ElementDef {
    /// Whether this is a spring (its force is reported).
    pub fn is_spring(&self) -> bool {
        matches!(self.kind, KindDef::Spring(_))
    }

    /// Calls `f` with every value expression of the element.
    fn expressions(&self, f: &mut impl FnMut(&Expr)) {
        self.compiled.fields.iter().for_each(|(_, e)| f(e));
    }

    /// The nodes whose positions the element's matrices use (the ends of a beam).
    pub fn positioned_nodes(&self) -> Option<[NodeId; 2]> {
        match self.compiled.nodes.as_slice() {
            &[a, b] if self.kind.positioned() => Some([a, b]),
            _ => None,
        }
    }
}

/// A constraint as declared.
#[derive(Debug, Clone, PartialEq)]
pub struct ConstraintDef {
    /// The constrained DOF.
    pub dof: Dof,
    value: Expr,
    time: TimeDef,
}

/// Dynamic-analysis settings, resolved.
#[derive(Debug, Clone, PartialEq, Default)]
struct DynamicsDef {
    lumping: MassLumping,
    rayleigh_mass: Option<Expr>,
    rayleigh_stiffness: Option<Expr>,
}

/// The time-dependent data of a model at one parameter point, for transient analyses (SI).
#[derive(Debug, Clone, PartialEq)]
pub struct DynamicData {
    /// Mass lumping of the beams.
    pub lumping: MassLumping,
    /// Rayleigh coefficients (α in 1/s, β in s): C += α M + β K.
    pub rayleigh: (f64, f64),
    /// Time history of each constraint, in file order (amplitude: [`Instance::prescribed`]).
    pub prescribed: Vec<TimeFunction>,
    /// Nodal forces (equation index, amplitude in N or N·m, time history), in file order.
    pub forces: Vec<(usize, f64, TimeFunction)>,
}

/// Location labels of a model's entries, e.g. `element #14 "C1_k3" (from models/luo2021.ron)`.
#[derive(Debug, Clone, Default)]
struct Labels {
    nodes: Vec<String>,
    elements: Vec<String>,
    constraints: Vec<String>,
    loads: Vec<String>,
}

/// A validated model.
#[derive(Clone)]
pub struct Model {
    /// Model name.
    pub name: String,
    /// Description from the file.
    pub description: String,
    path: String,
    params: Parameters,
    node_names: Vec<String>,
    node_x: Vec<Expr>,
    /// y and z of every node (`Expr::Number(0.0)` when not given).
    node_yz: Vec<[Expr; 2]>,
    /// Line, Plane or Space.
    dimension: Dimension,
    /// Every node's position at the base parameter values, in m.
    base_positions: Vec<[f64; 3]>,
    elements: Vec<ElementDef>,
    constraints: Vec<ConstraintDef>,
    loads: Vec<(Dof, Expr, TimeDef)>,
    /// Distributed loads and self-weight ([`crate::member_loads`]).
    member_loads: Vec<MemberLoadDef>,
    penalty: Option<Expr>,
    dynamics: DynamicsDef,
    /// The model's nonlinear analysis, if it declares one.
    analysis: Option<crate::nonlinear::NonlinearDef>,
    /// The contacts ([`crate::contacts`]), acting in the nonlinear solve.
    contacts: Vec<crate::contacts::ContactDef>,
    map: DofMap,
    assembler: Assembler,
    node_index: HashMap<String, NodeId>,
    /// Each element's DOFs (fixed by the topology).
    element_dofs: Vec<Vec<Dof>>,
    /// Location labels of nodes, elements, constraints and loads in messages (with the file
    /// an inherited or included entry came from).
    labels: Labels,
    /// The plugin's data of this model ([`crate::plugin::Plugin::attach`]).
    extension: Option<Arc<dyn Any + Send + Sync>>,
}

/// The model at one parameter point: concrete elements and values, SI units.
///
/// [`Model::instance_into`] refills one in place, so a sweep reuses its buffers (and
/// `clone_from` copies into the existing ones).
#[derive(Debug, PartialEq, Default)]
pub struct Instance {
    /// Parameter values, in the order of [`Model::parameters`].
    pub parameters: Vec<f64>,
    /// Node positions along x, in m.
    pub node_x: Vec<f64>,
    /// Node positions along y and z, in m (all 0 in a `Line` model).
    pub node_yz: Vec<[f64; 2]>,
    /// The elements, in file order.
    pub elements: Vec<AnyElement>,
    /// Prescribed values of the constraints, in m or rad, in file order.
    pub prescribed: Vec<f64>,
    /// Nodal load vector in equation order, in N or N·m (with the consistent nodal loads of
    /// distributed loads and self-weight).
    pub loads: Vec<f64>,
    /// The distributed load on each element in its local axes (N/m), in element order; empty
    /// when the model has no `Distributed` or `SelfWeight` load.
    pub member_loads: Vec<fem_elements::MemberLoad>,
    /// Penalty stiffness β, if the model defines one.
    pub penalty: Option<f64>,
}

impl Clone for Instance {
    fn clone(&self) -> Self {
        let mut out = Self::default();
        out.clone_from(self);
        out
    }

    /// Field by field, so that a sweep's per-point copy reuses the target's buffers.
    fn clone_from(&mut self, source: &Self) {
        self.parameters.clone_from(&source.parameters);
        self.node_x.clone_from(&source.node_x);
        self.node_yz.clone_from(&source.node_yz);
        self.elements.clone_from(&source.elements);
        self.prescribed.clone_from(&source.prescribed);
        self.loads.clone_from(&source.loads);
        self.member_loads.clone_from(&source.member_loads);
        self.penalty = source.penalty;
    }
}

impl Instance {
    /// The position (x, y, z) of `node`, in m.
    pub fn position(&self, node: NodeId) -> [f64; 3] {
        let [y, z] = self.node_yz.get(node.0).copied().unwrap_or_default();
        [self.node_x[node.0], y, z]
    }

    /// The distributed load on element `e` (local axes, N/m), if it carries one.
    pub fn member_load(&self, e: usize) -> Option<&fem_elements::MemberLoad> {
        self.member_loads.get(e).filter(|l| !l.is_zero())
    }
}

/// Whether the expression reads a parameter flagged in `marked`.
fn reads_any(e: &Expr, marked: &[bool]) -> bool {
    let mut reads = false;
    e.indices(&mut |i| reads |= marked[i]);
    reads
}

/// A solved instance.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Solution {
    /// The instance solved.
    pub instance: Instance,
    /// Displacements (m, rad) and reactions (N, N·m).
    pub solution: StaticSolution,
    /// Which sweep solver's instance `instance` is, lent to it rather than copied (see
    /// [`ModelSolver::solve_into`]).
    lent: Lent,
}

impl Solution {
    /// A solution of `instance`.
    pub fn new(instance: Instance, solution: StaticSolution) -> Self {
        Self { instance, solution, lent: Lent::default() }
    }
}

/// A sweep solver's loan of its instance to a [`Solution`]: an id unique in the process, new
/// at every call, held by both. Not part of the solution's value (equal for any two), and not
/// carried by a clone of either (a clone owns its copy).
#[derive(Debug, Default)]
struct Lent(Option<(u64, u64)>);

impl Lent {
    /// A new loan: (a number of the calling thread, unique in the process; a count of that
    /// thread's loans). Not one counter shared by all threads: two threads sweeping at a million
    /// points a second each bounced its cache line between their cores, 5–10 % of a point.
    fn new() -> Self {
        static THREADS: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(1);
        thread_local! {
            static LOANS: (u64, std::cell::Cell<u64>) =
                (THREADS.fetch_add(1, std::sync::atomic::Ordering::Relaxed), std::cell::Cell::new(0));
        }
        LOANS.with(|(thread, count)| {
            count.set(count.get() + 1);
            Lent(Some((*thread, count.get())))
        })
    }

    /// Whether `self` and `other` are the same loan.
    fn matches(&self, other: &Lent) -> bool {
        self.0.is_some() && self.0 == other.0
    }
}

impl Clone for Lent {
    fn clone(&self) -> Self {
        Lent(None)
    }
}

impl PartialEq for Lent {
    fn eq(&self, _: &Self) -> bool {
        true
    }
}

fn ron_options() -> ron::Options {
    ron::Options::default().with_default_extension(ron::extensions::Extensions::IMPLICIT_SOME)
}

/// Parses RON text of a `expected` file (`Model`, `Study`) into `T`, reporting errors as
/// `path:line:col: message`. A text that does not start with `expected(` is refused without
/// quoting it ([`crate::io::check_start`]).
pub fn parse_ron<T: serde::de::DeserializeOwned>(text: &str, path: &str, expected: &str) -> Result<T, ModelError> {
    // Some editors start UTF-8 files with a byte-order mark; it is not part of the text.
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    crate::io::check_start(text, expected, path)?;
    ron_options().from_str(text).map_err(|e| ModelError::Parse {
        path: path.to_string(),
        line: e.span.start.line,
        column: e.span.start.col,
        message: crate::io::user_message(&e.code),
    })
}

/// Reads a model or study file (a regular file of at most [`crate::io::MAX_MODEL_BYTES`]).
pub fn read_file(path: &Path) -> Result<String, ModelError> {
    crate::io::read_text(path, crate::io::MAX_MODEL_BYTES)
}

impl std::fmt::Debug for Model {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Model").field("name", &self.name).field("path", &self.path).finish_non_exhaustive()
    }
}

impl Model {
    /// Loads and validates a plain model file (no plugin sections), resolving `extends` and
    /// `generators` (relative paths are taken from the file's folder).
    pub fn from_file(path: impl AsRef<Path>) -> Result<Self, ModelError> {
        Self::load::<NoPlugin>(path, None)
    }

    /// Loads and validates a model file with the sections of plugin `P`, and its load case
    /// `case` applied if given (see [`crate::spec::LoadCaseSpec`]).
    pub fn load<P: Plugin>(path: impl AsRef<Path>, case: Option<&str>) -> Result<Self, ModelError> {
        let path = path.as_ref();
        let mut spec = crate::compose::load_spec::<P::Sections>(path)?;
        if let Some(case) = case {
            spec = crate::compose::apply_load_case(spec, case, path)?;
        }
        Self::from_spec_with::<P>(spec, &path.display().to_string())
    }

    /// Loads and validates plain model text; `path` labels error messages and is the base for
    /// the relative paths of `extends` and `Include`.
    pub fn from_ron(text: &str, path: &str) -> Result<Self, ModelError> {
        Self::from_ron_with::<NoPlugin>(text, path)
    }

    /// As [`Model::from_ron`], with the sections of plugin `P`.
    pub fn from_ron_with<P: Plugin>(text: &str, path: &str) -> Result<Self, ModelError> {
        let spec =
            crate::compose::resolve_spec(parse_ron::<ModelSpec<P::Sections>>(text, path, "Model")?, Path::new(path))?;
        Self::from_spec_with::<P>(spec, path)
    }

    /// Validates a parsed specification and attaches plugin `P`'s sections.
    pub fn from_spec_with<P: Plugin>(mut spec: ModelSpec<P::Sections>, path: &str) -> Result<Self, ModelError> {
        let sections = std::mem::take(&mut spec.sections);
        let mut model = Self::from_spec(spec, path)?;
        P::attach(sections, &mut model)?;
        Ok(model)
    }

    /// Validates a parsed specification.
    pub fn from_spec<S>(spec: ModelSpec<S>, path: &str) -> Result<Self, ModelError> {
        let invalid =
            |location: String, message: String| ModelError::Invalid { path: path.to_string(), location, message };
        // " (from parent.ron)" for an entry that another file (extended or included) declared.
        let origin = |file: Option<&str>| match file {
            Some(f) if f != path => format!(" (from {f})"),
            _ => String::new(),
        };
        let from = |key: &str| origin(spec.origins.of(key));
        let constraint_from = |c: &ConstraintSpec| {
            let (ConstraintSpec::Fix { node, dof } | ConstraintSpec::Prescribe { node, dof, .. }) = c;
            from(&format!("constraint {node} {dof}"))
        };
        let load_from = |i: usize| origin(spec.origins.loads.get(i).map(String::as_str));
        let mut labels = Labels::default();
        if spec.schema_version != SCHEMA_VERSION {
            return Err(invalid(
                "schema_version".into(),
                format!(
                    "version {} is not supported; this program reads version {SCHEMA_VERSION}",
                    spec.schema_version
                ),
            ));
        }
        let params = Parameters::try_new(&spec.parameters).map_err(|e| {
            invalid(format!("parameter \"{}\"{}", e.name, from(&format!("parameter {}", e.name))), e.message)
        })?;
        let lookup = |n: &str| params.index(n);
        let known = || params.names();
        let value =
            |v: &ValueSpec, location: String| compile_value(v, &lookup, &known).map_err(|m| invalid(location, m));

        let time = |t: &TimeSpec, location: String| -> Result<TimeDef, ModelError> {
            Ok(match t {
                TimeSpec::Constant => TimeDef::Constant,
                TimeSpec::RampHold { ramp } => TimeDef::RampHold(value(ramp, format!("{location} ramp"))?),
                TimeSpec::Sine { frequency, phase } => TimeDef::Sine(
                    value(frequency, format!("{location} frequency"))?,
                    phase.as_ref().map(|p| value(p, format!("{location} phase"))).transpose()?,
                ),
            })
        };

        let mut node_index: HashMap<String, NodeId> = HashMap::new();
        let mut node_names = Vec::new();
        let mut node_x = Vec::new();
        let mut node_yz = Vec::new();
        let dimension = spec.dimension.unwrap_or_default();
        for (i, n) in spec.nodes.iter().enumerate() {
            check_node_name(&n.name, i)
                .map_err(|m| invalid(format!("node #{}{}", i + 1, from(&format!("node {}", n.name))), m))?;
            if node_index.insert(n.name.clone(), NodeId(node_names.len())).is_some() {
                return Err(invalid(
                    format!("node \"{}\"", n.name),
                    "defined twice; give each node a unique name".into(),
                ));
            }
            let label = format!("node \"{}\"{}", n.name, from(&format!("node {}", n.name)));
            node_x.push(value(&n.x, format!("{label} field x"))?);
            let coordinate = |v: &Option<ValueSpec>, field: &str, allowed: bool| match v {
                None => Ok(Expr::Number(0.0)),
                Some(_) if !allowed => Err(invalid(
                    format!("{label} field {field}"),
                    format!(
                        "a {dimension:?} model has no {field} coordinate; remove it or declare `dimension: {}`",
                        if field == "y" { "Plane" } else { "Space" }
                    ),
                )),
                Some(v) => value(v, format!("{label} field {field}")),
            };
            node_yz.push([
                coordinate(&n.y, "y", dimension != Dimension::Line)?,
                coordinate(&n.z, "z", dimension == Dimension::Space)?,
            ]);
            labels.nodes.push(label);
            node_names.push(n.name.clone());
        }
        let node = |name: &str, location: &str| {
            node_index.get(name).copied().ok_or_else(|| {
                invalid(
                    location.to_string(),
                    format!("unknown node \"{name}\"; known nodes: {}", node_names.join(", ")),
                )
            })
        };

        let mut elements = Vec::new();
        let mut element_names = HashMap::new();
        for (i, e) in spec.elements.iter().enumerate() {
            let name = e.name().to_string();
            let loc = format!("element #{} \"{name}\"{}", i + 1, from(&format!("element {name}")));
            if element_names.insert(name.clone(), i).is_some() {
                return Err(invalid(
                    loc,
                    "an element with this name exists already; give each element a unique name".into(),
                ));
            }
            let mut compiler = Compiler::new(&node, &value, loc);
            let kind = e.compile(&mut compiler).map_err(|e| match e {
                ModelError::Invalid { path: p, location, message } if p.is_empty() => invalid(location, message),
                other => other,
            })?;
            let compiled = compiler.finish();
            elements.push(ElementDef { name, compiled, kind });
            labels.elements.push(format!(
                "element #{} \"{}\"{}",
                i + 1,
                e.name(),
                from(&format!("element {}", e.name()))
            ));
        }
        if elements.is_empty() {
            return Err(invalid("elements".into(), "the model has no elements; add at least one".into()));
        }

        let mut constraints = Vec::new();
        for (i, c) in spec.constraints.iter().enumerate() {
            let loc = format!("constraint #{}{}", i + 1, constraint_from(c));
            labels.constraints.push(loc.clone());
            let (n, kind, v, t) = match c {
                ConstraintSpec::Fix { node: n, dof } => (n, *dof, Expr::Number(0.0), TimeDef::Constant),
                ConstraintSpec::Prescribe { node: n, dof, value: v, time: t } => {
                    (n, *dof, value(v, format!("{loc} field value"))?, time(t, format!("{loc} field time"))?)
                }
            };
            constraints.push(ConstraintDef {
                dof: Dof::new(node(n, &format!("{loc} field node"))?, kind),
                value: v,
                time: t,
            });
        }
        let mut loads = Vec::new();
        let mut member_loads = Vec::new();
        for (i, l) in spec.loads.iter().enumerate() {
            let loc = format!("load #{}{}", i + 1, load_from(i));
            let (n, dof, v, t) = match l {
                LoadSpec::Force { node, dof, value, time } => (node, dof, value, time),
                other => {
                    let element = |name: &str| element_names.get(name).copied();
                    let c = LoadCompiler { element: &element, value: &value, time: &time, invalid: &invalid };
                    member_loads.extend(crate::member_loads::compile(other, loc, &c)?);
                    continue;
                }
            };
            labels.loads.push(loc.clone());
            loads.push((
                Dof::new(node(n, &format!("{loc} field node"))?, *dof),
                value(v, format!("{loc} field value"))?,
                time(t, format!("{loc} field time"))?,
            ));
        }
        let penalty = spec.penalty.as_ref().map(|v| value(v, "penalty".into())).transpose()?;
        let dynamics = match &spec.dynamics {
            None => DynamicsDef::default(),
            Some(d) => DynamicsDef {
                lumping: d.mass_lumping,
                rayleigh_mass: d
                    .rayleigh_mass
                    .as_ref()
                    .map(|v| value(v, "dynamics field rayleigh_mass".into()))
                    .transpose()?,
                rayleigh_stiffness: d
                    .rayleigh_stiffness
                    .as_ref()
                    .map(|v| value(v, "dynamics field rayleigh_stiffness".into()))
                    .transpose()?,
            },
        };

        let contacts = crate::contacts::compile(&spec.contacts, &node, &value, &invalid)?;
        let mut analysis = match &spec.analysis {
            None => None,
            Some(a) => crate::nonlinear::NonlinearDef::compile(a, &node, &value)?,
        };
        // Contacts act only in the nonlinear solve: a model with contacts solves nonlinearly.
        if !spec.contacts.is_empty() && analysis.is_none() {
            if spec.analysis.is_some() {
                return Err(invalid(
                    "analysis".into(),
                    format!(
                        "`Linear`, but the model has contacts (\"{}\"), which act only in a nonlinear solve; \
                         remove `analysis: Linear` or write `analysis: Nonlinear(...)`",
                        spec.contacts[0].name()
                    ),
                ));
            }
            analysis = Some(crate::nonlinear::NonlinearDef::default());
        }

        // Topology: build the elements once at the base values to learn their DOFs. The empty
        // numbering and assembler are replaced as soon as those are known.
        let empty = DofMap::from_elements::<AnyElement>(&[]);
        let mut model = Model {
            name: spec.name.clone(),
            description: spec.description.clone(),
            path: path.to_string(),
            params,
            node_names: node_names.clone(),
            node_x,
            node_yz,
            dimension,
            base_positions: Vec::new(),
            elements,
            constraints,
            loads,
            member_loads,
            penalty,
            dynamics,
            analysis,
            contacts,
            node_index: HashMap::new(),
            element_dofs: Vec::new(),
            labels,
            extension: None,
            assembler: Assembler::try_new::<AnyElement>(&empty, &[])
                .map_err(|e| invalid("model".into(), e.to_string()))?,
            map: empty,
        };
        let base = model.evaluate(&[])?;
        let mut elements = Vec::new();
        {
            let (mut xs, mut yz) = (Vec::new(), Vec::new());
            model.node_positions_into(&base, &mut xs)?;
            model.node_yz_into(&base, &mut yz)?;
            model.base_positions = xs.iter().zip(&yz).map(|(&x, &[y, z])| [x, y, z]).collect();
            model.build_elements_into(&base, &xs, &yz, &mut elements)?;
            crate::contacts::resolve_chains(&mut model.contacts, &elements, &node_names, &invalid)?;
        }
        // The contacts join the numbering and the pattern (their pole's Ux, Uy and the
        // coupling of the pole with the whole chain); the linear analyses do not use them.
        let contacts = if model.contacts.is_empty() {
            Vec::new()
        } else {
            let instance = Instance {
                parameters: base.clone(),
                node_x: model.base_positions.iter().map(|p| p[0]).collect(),
                node_yz: model.base_positions.iter().map(|p| [p[1], p[2]]).collect(),
                elements: elements.clone(),
                ..Instance::default()
            };
            crate::contacts::build_all(&model, &instance)?
        };
        let topology: Vec<&dyn Element> =
            elements.iter().map(|e| e as &dyn Element).chain(contacts.iter().map(|c| c as &dyn Element)).collect();
        let map = match &spec.dof_order {
            None => DofMap::from_elements(&topology),
            Some(order) => {
                let dofs = order
                    .iter()
                    .map(|(n, k)| Ok(Dof::new(node(n, "dof_order")?, *k)))
                    .collect::<Result<Vec<_>, ModelError>>()?;
                DofMap::try_with_order(&dofs, &topology)
                    .map_err(|e| invalid("dof_order".into(), model.describe_core(&e)))?
            }
        };
        for (i, c) in model.constraints.iter().enumerate() {
            if map.index(c.dof).is_none() {
                return Err(invalid(
                    format!("constraint #{}{}", i + 1, constraint_from(&spec.constraints[i])),
                    format!(
                        "{} has no such DOF: no element uses it; constrain a DOF an element connects",
                        model.dof_name(c.dof)
                    ),
                ));
            }
        }
        crate::member_loads::validate(&model.member_loads, dimension, &elements, &model.elements)
            .map_err(|(location, message)| invalid(location, message))?;
        for (i, (d, _, _)) in model.loads.iter().enumerate() {
            if map.index(*d).is_none() {
                return Err(invalid(
                    model.labels.loads[i].clone(),
                    format!(
                        "{} has no such DOF: no element uses it; load a DOF an element connects",
                        model.dof_name(*d)
                    ),
                ));
            }
        }
        let assembler = Assembler::try_new(&map, &topology).map_err(|e| model.core_error(e))?;
        model.map = map;
        model.assembler = assembler;
        model.node_index = node_index;
        model.element_dofs = elements.iter().map(|e| e.dofs().to_vec()).collect();
        model.instance(&base)?;
        model.dynamic_data(&base)?;
        Ok(model)
    }

    /// The file this model was read from (or the label given).
    pub fn path(&self) -> &str {
        &self.path
    }

    /// The parameter table.
    pub fn parameters(&self) -> &Parameters {
        &self.params
    }

    /// Node names, indexed by `NodeId`.
    pub fn node_names(&self) -> &[String] {
        &self.node_names
    }

    /// The element declarations.
    pub fn elements(&self) -> &[ElementDef] {
        &self.elements
    }

    /// The constraint declarations.
    pub fn constraints(&self) -> &[ConstraintDef] {
        &self.constraints
    }

    /// The plugin data attached to this model, if it is of type `T`.
    pub fn extension<T: Any + Send + Sync>(&self) -> Option<&T> {
        self.extension.as_deref()?.downcast_ref()
    }

    /// Attaches a plugin's data (see [`crate::plugin::Plugin::attach`]).
    pub fn set_extension<T: Any + Send + Sync>(&mut self, data: T) {
        self.extension = Some(Arc::new(data));
    }

    /// The node called `name`, or an error at `location` listing the known nodes.
    pub fn node(&self, name: &str, location: &str) -> Result<NodeId, ModelError> {
        self.node_index.get(name).copied().ok_or_else(|| {
            self.invalid(
                location.to_string(),
                format!("unknown node \"{name}\"; known nodes: {}", self.node_names.join(", ")),
            )
        })
    }

    /// Compiles a value of a plugin section against the model's parameters; errors name
    /// `location`.
    pub fn compile(&self, v: &ValueSpec, location: &str) -> Result<Expr, ModelError> {
        let lookup = |n: &str| self.params.index(n);
        let known = || self.params.names();
        compile_value(v, &lookup, &known).map_err(|m| self.invalid(location.to_string(), m))
    }

    /// Line, Plane or Space.
    pub fn dimension(&self) -> Dimension {
        self.dimension
    }

    /// The position (x, y, z) of `node` at the model's base parameter values, in m ([0, 0, 0]
    /// for an unknown node id). At other values see [`Instance::position`].
    pub fn node_position(&self, node: NodeId) -> [f64; 3] {
        self.base_positions.get(node.0).copied().unwrap_or_default()
    }

    /// The node positions (x, in m) at parameter `values`.
    pub fn node_positions(&self, values: &[f64]) -> Result<Vec<f64>, ModelError> {
        let mut xs = Vec::new();
        self.node_positions_into(values, &mut xs)?;
        Ok(xs)
    }

    /// The global DOF numbering.
    pub fn dof_map(&self) -> &DofMap {
        &self.map
    }

    /// The assembler (pattern built once).
    pub fn assembler(&self) -> &Assembler {
        &self.assembler
    }

    /// "W4 Rz" for a DOF.
    pub fn dof_name(&self, dof: Dof) -> String {
        format!("{} {}", self.node_names.get(dof.node.0).map_or("?", String::as_str), dof.kind)
    }

    /// The paper's label of equation `i` (0-based): "u1", "θ2", ... (Eq. 1).
    pub fn dof_label(&self, i: usize) -> String {
        let symbol = match self.map.dofs()[i].kind {
            DofKind::Ux => "ux",
            DofKind::Uy => "u",
            DofKind::Uz => "uz",
            DofKind::Rx => "θx",
            DofKind::Ry => "θy",
            DofKind::Rz => "θ",
        };
        format!("{symbol}{}", i + 1)
    }

    /// Resolves `NAME=VALUE` pairs to parameter indices.
    pub fn overrides(&self, pairs: &[(String, f64)]) -> Result<Vec<(usize, f64)>, ModelError> {
        pairs
            .iter()
            .map(|(name, v)| {
                self.params
                    .index(name)
                    .map(|i| (i, *v))
                    .ok_or_else(|| ModelError::UnknownParameter { name: name.clone(), known: self.params.names() })
            })
            .collect()
    }

    /// Evaluates all parameters with `overrides` applied.
    pub fn evaluate(&self, overrides: &[(usize, f64)]) -> Result<Vec<f64>, ModelError> {
        let mut values = Vec::new();
        self.evaluate_into(overrides, &mut values)?;
        Ok(values)
    }

    /// As [`Model::evaluate`], refilling `values` in place.
    pub fn evaluate_into(&self, overrides: &[(usize, f64)], values: &mut Vec<f64>) -> Result<(), ModelError> {
        self.params.evaluate_into(overrides, values).map_err(|e| self.parameter_error(e))
    }

    /// As [`Model::evaluate_into`] from point to point of a sweep
    /// ([`crate::params::Parameters::evaluate_incremental`]).
    pub fn evaluate_incremental(
        &self,
        overrides: &[(usize, f64)],
        state: &mut crate::params::Incremental,
        values: &mut Vec<f64>,
    ) -> Result<(), ModelError> {
        self.params.evaluate_incremental(overrides, state, values).map_err(|e| self.parameter_error(e))
    }

    fn parameter_error(&self, e: crate::params::ParameterError) -> ModelError {
        ModelError::Invalid {
            path: self.path.clone(),
            location: format!("parameter \"{}\"", e.name),
            message: e.message,
        }
    }

    /// A validation error of this model at `location`.
    pub fn invalid(&self, location: String, message: String) -> ModelError {
        ModelError::Invalid { path: self.path.clone(), location, message }
    }

    pub(crate) fn eval_field(
        &self,
        expr: &Expr,
        values: &[f64],
        location: impl FnOnce() -> String,
    ) -> Result<f64, ModelError> {
        let v = expr.eval(values);
        if v.is_finite() {
            Ok(v)
        } else {
            Err(self.invalid(location(), format!("evaluates to {v}; check the parameters it uses")))
        }
    }

    /// Rebuilds `out` with the elements at `values`, node positions `xs` and `yz` (m).
    fn build_elements_into(
        &self,
        values: &[f64],
        xs: &[f64],
        yz: &[[f64; 2]],
        out: &mut Vec<AnyElement>,
    ) -> Result<(), ModelError> {
        out.clear();
        for i in 0..self.elements.len() {
            out.push(self.build_element(i, values, xs, yz)?);
        }
        Ok(())
    }

    /// Element `i` at parameter `values` and node positions `xs`, `yz` (m).
    fn build_element(&self, i: usize, values: &[f64], xs: &[f64], yz: &[[f64; 2]]) -> Result<AnyElement, ModelError> {
        self.with_element_inputs(i, (values, xs, yz), |kind, inputs| kind.build(inputs))
    }

    /// Brings `element`, element `i` built at other values, to [`Model::build_element`]'s.
    fn refresh_element(
        &self,
        i: usize,
        (values, xs, yz): (&[f64], &[f64], &[[f64; 2]]),
        element: &mut AnyElement,
    ) -> Result<(), ModelError> {
        self.with_element_inputs(i, (values, xs, yz), |kind, inputs| kind.refresh(inputs, element))
    }

    /// `f` of element `i`'s kind and its inputs at parameter `values` and node positions `xs`,
    /// `yz` (m), with `f`'s error located at the element (or its field).
    fn with_element_inputs<T>(
        &self,
        i: usize,
        (values, xs, yz): (&[f64], &[f64], &[[f64; 2]]),
        f: impl FnOnce(&KindDef, &Inputs) -> Result<T, BuildError>,
    ) -> Result<T, ModelError> {
        let def = &self.elements[i];
        let loc = || self.labels.elements[i].clone();
        // At most a handful of fields per element: a stack buffer, no allocation per point.
        let mut buf = [0.0; 16];
        let fields = &def.compiled.fields;
        let mut heap = Vec::new();
        let vals: &mut [f64] = if fields.len() <= buf.len() {
            &mut buf[..fields.len()]
        } else {
            heap.resize(fields.len(), 0.0);
            &mut heap
        };
        for (v, (field, expr)) in vals.iter_mut().zip(fields) {
            *v = self.eval_field(expr, values, || format!("{} field {field}", loc()))?;
        }
        let inputs = Inputs {
            values: vals,
            fields,
            nodes: &def.compiled.nodes,
            x: xs,
            yz,
            dimension: self.dimension,
            node_names: &self.node_names,
        };
        f(&def.kind, &inputs).map_err(|(field, message)| match field {
            Some(f) => self.invalid(format!("{} field {f}", loc()), message),
            None => self.invalid(loc(), message),
        })
    }

    fn node_positions_into(&self, values: &[f64], out: &mut Vec<f64>) -> Result<(), ModelError> {
        out.clear();
        for (i, x) in self.node_x.iter().enumerate() {
            out.push(self.eval_field(x, values, || format!("{} field x", self.labels.nodes[i]))?);
        }
        Ok(())
    }

    /// y and z of every node at `values` (only evaluated when the model declares any).
    fn node_yz_into(&self, values: &[f64], out: &mut Vec<[f64; 2]>) -> Result<(), ModelError> {
        out.clear();
        for (i, [y, z]) in self.node_yz.iter().enumerate() {
            let field =
                |e: &Expr, f: &str| self.eval_field(e, values, || format!("{} field {f}", self.labels.nodes[i]));
            out.push([field(y, "y")?, field(z, "z")?]);
        }
        Ok(())
    }

    /// The model at parameter values `values` (from [`Model::evaluate`]).
    pub fn instance(&self, values: &[f64]) -> Result<Instance, ModelError> {
        let mut out = Instance::default();
        self.instance_into(values, &mut out)?;
        Ok(out)
    }

    /// As [`Model::instance`], refilling `out` in place: after the first call on a given `out`
    /// it allocates nothing, which is what a parameter sweep needs.
    pub fn instance_into(&self, values: &[f64], out: &mut Instance) -> Result<(), ModelError> {
        out.parameters.clear();
        out.parameters.extend_from_slice(values);
        self.node_positions_into(values, &mut out.node_x)?;
        self.node_yz_into(values, &mut out.node_yz)?;
        self.build_elements_into(values, &out.node_x, &out.node_yz, &mut out.elements)?;
        self.rhs_into(values, out)
    }

    /// The prescribed values, loads and penalty of `out` at `values`.
    fn rhs_into(&self, values: &[f64], out: &mut Instance) -> Result<(), ModelError> {
        out.prescribed.clear();
        for (i, c) in self.constraints.iter().enumerate() {
            out.prescribed
                .push(self.eval_field(&c.value, values, || format!("{} field value", self.labels.constraints[i]))?);
        }
        out.loads.clear();
        out.loads.resize(self.map.len(), 0.0);
        for (i, (dof, expr, _)) in self.loads.iter().enumerate() {
            let v = self.eval_field(expr, values, || format!("{} field value", self.labels.loads[i]))?;
            if let Some(j) = self.map.index(*dof) {
                out.loads[j] += v;
            }
        }
        out.member_loads.clear();
        if !self.member_loads.is_empty() {
            out.member_loads.resize(out.elements.len(), fem_elements::MemberLoad::default());
            for def in &self.member_loads {
                let terms = crate::member_loads::terms(self, def, values, &out.elements)?;
                for (j, v) in terms.nodal(self, &out.elements) {
                    out.loads[j] += v;
                }
                for (e, l) in &terms.members {
                    out.member_loads[*e].add(l);
                }
            }
        }
        out.penalty = match &self.penalty {
            None => None,
            Some(p) => {
                let beta = self.eval_field(p, values, || "penalty".into())?;
                if beta <= 0.0 {
                    return Err(self.invalid(
                        "penalty".into(),
                        format!("β = {beta} N/m is invalid; it must be > 0", beta = fem_core::Compact(beta)),
                    ));
                }
                Some(beta)
            }
        };
        Ok(())
    }

    /// Brings `out`, an instance of this model at values that differ from `values` only in the
    /// parameters `marked` by [`Parameters::dependents`], up to date at `values`: rebuilds the
    /// elements `varying` (and the node positions when `node_x_varies`), and the prescribed
    /// values, loads and penalty when `rhs_varies` ([`Model::rhs_depends`]); the rest is
    /// unchanged by construction.
    fn refresh_instance(
        &self,
        values: &[f64],
        out: &mut Instance,
        varying: &[usize],
        (node_x_varies, rhs_varies): (bool, bool),
    ) -> Result<(), ModelError> {
        out.parameters.clear();
        out.parameters.extend_from_slice(values);
        if node_x_varies {
            self.node_positions_into(values, &mut out.node_x)?;
            self.node_yz_into(values, &mut out.node_yz)?;
        }
        for &e in varying {
            self.refresh_element(e, (values, &out.node_x, &out.node_yz), &mut out.elements[e])?;
        }
        if rhs_varies { self.rhs_into(values, out) } else { Ok(()) }
    }

    /// Whether the prescribed values, loads or penalty of an instance can change with the
    /// parameters `marked`: any of their expressions reads one, or there are member loads
    /// (which read the elements too).
    fn rhs_depends(&self, marked: &[bool]) -> bool {
        let depends = |e: &Expr| reads_any(e, marked);
        !self.member_loads.is_empty()
            || self.constraints.iter().any(|c| depends(&c.value))
            || self.loads.iter().any(|(_, e, _)| depends(e))
            || self.penalty.as_ref().is_some_and(depends)
    }

    fn time_function(&self, t: &TimeDef, values: &[f64], location: &str) -> Result<TimeFunction, ModelError> {
        let f = match t {
            TimeDef::Constant => TimeFunction::Constant,
            TimeDef::RampHold(r) => {
                TimeFunction::RampHold { ramp: self.eval_field(r, values, || format!("{location} ramp"))? }
            }
            TimeDef::Sine(f, p) => TimeFunction::Sine {
                frequency: self.eval_field(f, values, || format!("{location} frequency"))?,
                phase: match p {
                    Some(p) => self.eval_field(p, values, || format!("{location} phase"))?,
                    None => 0.0,
                },
            },
        };
        f.validate().map_err(|m| self.invalid(location.to_string(), format!("{m}; change the value")))?;
        Ok(f)
    }

    /// The nonlinear analysis the model file declares (`analysis: Nonlinear(...)`; the
    /// default one for a model with contacts), if any.
    pub fn analysis(&self) -> Option<&crate::nonlinear::NonlinearDef> {
        self.analysis.as_ref()
    }

    /// The contacts of the model file ([`crate::contacts`]).
    pub fn contacts(&self) -> &[crate::contacts::ContactDef] {
        &self.contacts
    }

    /// Refuses a linear analysis (`what`) of a model with contacts, which act only in the
    /// nonlinear solve.
    pub fn refuse_contacts(&self, what: &str) -> Result<(), ModelError> {
        match self.contacts.first() {
            None => Ok(()),
            Some(c) => Err(self.invalid(
                c.label.clone(),
                format!(
                    "{what} cannot take contacts (they act only in a nonlinear analysis); use `--nonlinear` \
                     (`solve`, `transient`) / `analysis: Nonlinear(...)` (fem_model::nonlinear::solve, \
                     fem_model::nonlinear_dynamics::transient from Rust), or remove the contact"
                ),
            )),
        }
    }

    /// The mass lumping declared in the model's `dynamics` section (consistent by default).
    pub fn mass_lumping(&self) -> MassLumping {
        self.dynamics.lumping
    }

    /// The time histories, forces and Rayleigh coefficients at parameter `values`.
    pub fn dynamic_data(&self, values: &[f64]) -> Result<DynamicData, ModelError> {
        let prescribed = self
            .constraints
            .iter()
            .enumerate()
            .map(|(i, c)| self.time_function(&c.time, values, &format!("{} field time", self.labels.constraints[i])))
            .collect::<Result<Vec<_>, _>>()?;
        let mut forces = Vec::with_capacity(self.loads.len());
        for (i, (dof, expr, t)) in self.loads.iter().enumerate() {
            let amplitude = self.eval_field(expr, values, || format!("{} field value", self.labels.loads[i]))?;
            let time = self.time_function(t, values, &format!("{} field time", self.labels.loads[i]))?;
            if let Some(j) = self.map.index(*dof) {
                forces.push((j, amplitude, time));
            }
        }
        if !self.member_loads.is_empty() {
            let instance = self.instance(values)?;
            for def in &self.member_loads {
                let time = self.time_function(def.time(), values, &format!("{} field time", def.label()))?;
                let terms = crate::member_loads::terms(self, def, values, &instance.elements)?;
                forces.extend(terms.nodal(self, &instance.elements).into_iter().map(|(j, v)| (j, v, time)));
            }
        }
        let coefficient = |e: &Option<Expr>, what: &str, unit: &str| -> Result<f64, ModelError> {
            let Some(e) = e else { return Ok(0.0) };
            let v = self.eval_field(e, values, || format!("dynamics field {what}"))?;
            if v < 0.0 {
                return Err(self.invalid(
                    format!("dynamics field {what}"),
                    format!(
                        "{what} = {v} {unit} is invalid; Rayleigh coefficients must be >= 0",
                        v = fem_core::Compact(v)
                    ),
                ));
            }
            Ok(v)
        };
        Ok(DynamicData {
            lumping: self.dynamics.lumping,
            rayleigh: (
                coefficient(&self.dynamics.rayleigh_mass, "rayleigh_mass", "1/s")?,
                coefficient(&self.dynamics.rayleigh_stiffness, "rayleigh_stiffness", "s")?,
            ),
            prescribed,
            forces,
        })
    }

    /// The penalty stiffness β (N/m, N·m/rad) a penalty solve of `instance` uses: the model's
    /// `penalty`, or by default [`DEFAULT_PENALTY_FACTOR`] × the largest diagonal entry of its
    /// assembled stiffness (what [`ModelSolver::solve_into`] takes).
    pub fn penalty_used(&self, instance: &Instance) -> Result<f64, ModelError> {
        if let Some(beta) = instance.penalty {
            return Ok(beta);
        }
        let k = self.assembler.assemble(&instance.elements, MatrixKind::Stiffness).map_err(|e| self.core_error(e))?;
        Ok(default_penalty(&self.assembler.pattern().diagonal_positions(), &k))
    }

    /// A solver for this model with constraints imposed by `method`.
    pub fn solver(&self, method: BcMethod) -> Result<ModelSolver<'_>, ModelError> {
        Ok(ModelSolver {
            model: self,
            method,
            solver: None,
            k: self.assembler.zero_values(),
            varying_dofs: Vec::new(),
            diagonal: Vec::new(),
            sweep: None,
        })
    }

    /// A solver for a sweep over the parameters `varied` (indices into [`Model::parameters`]):
    /// the stiffness rows that do not depend on them are condensed once
    /// ([`StaticSolver::set_varying`]), so each point factors only the Schur complement on the
    /// DOFs of the elements that change. Points solve to the same values as with
    /// [`Model::solver`] up to rounding, for any values, varied or not.
    pub fn sweep_solver(&self, method: BcMethod, varied: &[usize]) -> Result<ModelSolver<'_>, ModelError> {
        let mut solver = self.solver(method)?;
        solver.varying_dofs = self.varying_dofs(varied);
        let (marked, varying_elements, node_x_varies) = self.dependence(varied);
        solver.sweep = Some(SweepCache {
            rhs_varies: self.rhs_depends(&marked),
            marked,
            varying_elements,
            node_x_varies,
            instance: Instance::default(),
            valid: false,
            k_static: self.assembler.zero_values(),
            lent: Lent::default(),
        });
        Ok(solver)
    }

    /// The equation indices of the DOFs of every element whose matrices depend on the parameters
    /// `varied` (through its values or its nodes' positions), ascending; with a penalty that
    /// depends on them, the constrained DOFs too.
    pub fn varying_dofs(&self, varied: &[usize]) -> Vec<usize> {
        let (marked, elements, _) = self.dependence(varied);
        let depends = |e: &Expr| reads_any(e, &marked);
        let mut dofs = Vec::new();
        let mut add = |dof: Dof| {
            if let Some(i) = self.map.index(dof) {
                dofs.push(i);
            }
        };
        for &e in &elements {
            self.element_dofs[e].iter().for_each(|&d| add(d));
        }
        if self.penalty.as_ref().is_some_and(depends) {
            self.constraints.iter().for_each(|c| add(c.dof));
        }
        dofs.sort_unstable();
        dofs.dedup();
        dofs
    }

    /// Evaluates, builds and solves at `overrides` (convenience for single solves).
    pub fn solve(&self, overrides: &[(usize, f64)], method: BcMethod) -> Result<Solution, ModelError> {
        let values = self.evaluate(overrides)?;
        self.solver(method)?.solve(&values)
    }

    /// For a sweep over `varied`: the parameters that change with them, the elements whose
    /// matrices do (through their values or their nodes' positions), ascending, and whether any
    /// node position does.
    fn dependence(&self, varied: &[usize]) -> (Vec<bool>, Vec<usize>, bool) {
        let marked = self.params.dependents(varied);
        let depends = |e: &Expr| reads_any(e, &marked);
        let elements = (0..self.elements.len())
            .filter(|&i| {
                let def = &self.elements[i];
                let mut varies = false;
                def.expressions(&mut |e| varies |= depends(e));
                varies
                    || def
                        .positioned_nodes()
                        .is_some_and(|nodes| nodes.iter().any(|n| self.position_depends(*n, &depends)))
            })
            .collect();
        let node_x_varies = (0..self.node_x.len()).any(|n| self.position_depends(NodeId(n), &depends));
        (marked, elements, node_x_varies)
    }

    /// Whether any coordinate of `node` satisfies `depends`.
    fn position_depends(&self, node: NodeId, depends: &dyn Fn(&Expr) -> bool) -> bool {
        depends(&self.node_x[node.0]) || self.node_yz[node.0].iter().any(depends)
    }

    fn describe_core(&self, e: &CoreError) -> String {
        let mut text = e.to_string();
        for (i, name) in self.node_names.iter().enumerate() {
            text = text.replace(&format!("node #{i} "), &format!("node \"{name}\" "));
        }
        // The core numbers elements from 0; a user reads them from 1, by name, with the
        // parameters they read (the likely cause of an overflow).
        if let Some(at) = text.find("element #") {
            let digits: String = text[at + 9..].chars().take_while(char::is_ascii_digit).collect();
            if let Some(def) = digits.parse::<usize>().ok().and_then(|i| self.elements.get(i).map(|d| (i, d))) {
                let (i, def) = def;
                let mut params = Vec::new();
                def.expressions(&mut |e| e.indices(&mut |k| params.push(self.params.list()[k].name.clone())));
                params.sort();
                params.dedup();
                let reads =
                    if params.is_empty() { String::new() } else { format!(" (it reads {})", params.join(", ")) };
                text =
                    text.replace(&format!("element #{digits}"), &format!("element #{} \"{}\"{reads}", i + 1, def.name));
            }
        }
        text
    }

    /// "; the elements there: k3 (reads k3), ..." for the elements on `dofs` (at most 6).
    fn elements_at(&self, dofs: &[Dof]) -> String {
        let mut parts = Vec::new();
        for (i, def) in self.elements.iter().enumerate() {
            if !self.element_dofs[i].iter().any(|d| dofs.contains(d)) {
                continue;
            }
            let mut params = Vec::new();
            def.expressions(&mut |e| e.indices(&mut |k| params.push(self.params.list()[k].name.clone())));
            params.sort();
            params.dedup();
            parts.push(if params.is_empty() {
                format!("\"{}\"", def.name)
            } else {
                format!("\"{}\" (reads {})", def.name, params.join(", "))
            });
        }
        let more = parts.len().saturating_sub(6);
        parts.truncate(6);
        if parts.is_empty() {
            return String::new();
        }
        let tail = if more > 0 { format!(" and {more} more") } else { String::new() };
        format!("; the elements there: {}{tail}", parts.join(", "))
    }

    /// Maps a core error to a model error with node names.
    pub fn core_error(&self, e: CoreError) -> ModelError {
        match e {
            CoreError::SingularSystem { dofs } => {
                ModelError::Singular { path: self.path.clone(), dofs: dofs.iter().map(|&d| self.dof_name(d)).collect() }
            }
            CoreError::IllConditioned { ref dofs, .. } | CoreError::InaccurateFactorization { ref dofs, .. } => {
                ModelError::Invalid {
                    path: self.path.clone(),
                    location: "model".into(),
                    message: format!("{}{}", self.describe_core(&e), self.elements_at(dofs)),
                }
            }
            other => ModelError::Invalid {
                path: self.path.clone(),
                location: "model".into(),
                message: self.describe_core(&other),
            },
        }
    }
}

/// The default penalty stiffness β is this factor times the largest diagonal entry of the
/// assembled stiffness (N/m or N·m/rad, as that entry): large enough that a constrained DOF
/// departs from its value by about 1e-8 relative, small enough to leave about 8 significant
/// digits in the solve. A model file's `penalty` overrides it (the paper's β = 1e7·E).
pub const DEFAULT_PENALTY_FACTOR: f64 = 1e8;

/// [`DEFAULT_PENALTY_FACTOR`] × the largest diagonal entry of `k` (1 N/m for an all-zero
/// diagonal, which the solve then reports as a mechanism).
fn default_penalty(diagonal: &[usize], k: &[f64]) -> f64 {
    let largest = diagonal.iter().map(|&p| k[p].abs()).fold(0.0, f64::max);
    DEFAULT_PENALTY_FACTOR * if largest > 0.0 && largest.is_finite() { largest } else { 1.0 }
}

/// Solves a model at many parameter points, reusing pattern, symbolic factorization and buffers.
#[derive(Debug, Clone)]
pub struct ModelSolver<'m> {
    model: &'m Model,
    method: BcMethod,
    solver: Option<(f64, StaticSolver)>,
    k: Vec<f64>,
    /// DOFs whose rows change in a sweep (see [`Model::sweep_solver`]); empty: none declared.
    varying_dofs: Vec<usize>,
    /// What a sweep keeps from point to point (see [`Model::sweep_solver`]).
    sweep: Option<SweepCache>,
    /// Positions of the diagonal in `k`, found once, for the default penalty.
    diagonal: Vec<usize>,
}

/// The parts of a sweep's instance and stiffness that do not depend on the varied parameters.
#[derive(Debug, Clone)]
struct SweepCache {
    /// Parameters that change with the varied ones ([`Parameters::dependents`]).
    marked: Vec<bool>,
    /// Elements whose matrices depend on them, ascending.
    varying_elements: Vec<usize>,
    /// Whether a node position depends on them.
    node_x_varies: bool,
    /// Whether the prescribed values, loads or penalty do ([`Model::rhs_depends`]).
    rhs_varies: bool,
    /// The instance last built; valid for points whose unmarked parameters equal its own.
    instance: Instance,
    valid: bool,
    /// Stiffness values of the elements that do not vary.
    k_static: Vec<f64>,
    /// The loan of `instance` to the solution holding it since the last call, if any.
    lent: Lent,
}

impl ModelSolver<'_> {
    /// Builds and solves the instance at parameter `values`.
    pub fn solve(&mut self, values: &[f64]) -> Result<Solution, ModelError> {
        let mut out = Solution::default();
        self.solve_into(values, &mut out)?;
        Ok(out)
    }

    /// As [`ModelSolver::solve`], refilling `out` in place: a sweep that reuses one `out` per
    /// thread allocates nothing per point. A sweep solver ([`Model::sweep_solver`]) moves its
    /// instance into `out` instead of copying it and takes it back from the same `out` at the
    /// next call: do not modify `out.instance` in between (a clone of `out` is yours to
    /// change; an `out` the solver did not fill is simply refilled).
    pub fn solve_into(&mut self, values: &[f64], out: &mut Solution) -> Result<(), ModelError> {
        let model = self.model;
        model.refuse_contacts("a linear static solve")?;
        match &mut self.sweep {
            None => {
                model.instance_into(values, &mut out.instance)?;
                model
                    .assembler
                    .assemble_into(&out.instance.elements, MatrixKind::Stiffness, &mut self.k)
                    .map_err(|e| model.core_error(e))?;
            }
            Some(c) => {
                // The instance lent to `out` at the last call comes back; any other `out`'s
                // (an older loan, a clone, a fresh one) is not ours, and it is built again.
                if c.lent.matches(&out.lent) {
                    std::mem::swap(&mut c.instance, &mut out.instance);
                } else {
                    c.valid = false;
                }
                (c.lent, out.lent) = (Lent(None), Lent(None));
                let reusable = c.valid
                    && c.instance.parameters.len() == values.len()
                    && c.instance.parameters.iter().zip(values).zip(&c.marked).all(|((a, b), &m)| m || a == b);
                c.valid = false;
                let asm = &model.assembler;
                if reusable {
                    model.refresh_instance(
                        values,
                        &mut c.instance,
                        &c.varying_elements,
                        (c.node_x_varies, c.rhs_varies),
                    )?;
                } else {
                    model.instance_into(values, &mut c.instance)?;
                    c.k_static.fill(0.0);
                    let mut varying = c.varying_elements.iter().peekable();
                    for (e, element) in c.instance.elements.iter().enumerate() {
                        if varying.next_if_eq(&&e).is_none() {
                            asm.add_element_into(e, element, MatrixKind::Stiffness, &mut c.k_static)
                                .map_err(|e| model.core_error(e))?;
                        }
                    }
                }
                // Static entries summed in element order, as a full assembly sums them; only the
                // varying elements' entries are added in another order (rounding only).
                self.k.copy_from_slice(&c.k_static);
                for &e in &c.varying_elements {
                    asm.add_element_into(e, &c.instance.elements[e], MatrixKind::Stiffness, &mut self.k)
                        .map_err(|e| model.core_error(e))?;
                }
                c.valid = true;
                std::mem::swap(&mut c.instance, &mut out.instance);
                c.lent = Lent::new();
                out.lent = Lent(c.lent.0);
            }
        }
        let instance = &out.instance;
        let method = match self.method {
            BcMethod::Elimination => ConstraintMethod::Elimination,
            BcMethod::Penalty => ConstraintMethod::Penalty {
                beta: match instance.penalty {
                    Some(beta) => beta,
                    None => {
                        if self.diagonal.is_empty() {
                            self.diagonal = model.assembler.pattern().diagonal_positions();
                        }
                        default_penalty(&self.diagonal, &self.k)
                    }
                },
            },
        };
        let beta = match method {
            ConstraintMethod::Penalty { beta } => beta,
            ConstraintMethod::Elimination => 0.0,
        };
        if self.solver.as_ref().is_none_or(|(b, _)| *b != beta) {
            let dofs: Vec<Dof> = model.constraints.iter().map(|c| c.dof).collect();
            let mut s = StaticSolver::try_new(&model.map, model.assembler.pattern().clone(), &dofs, method)
                .map_err(|e| model.core_error(e))?;
            if !self.varying_dofs.is_empty() {
                s.set_varying(&self.varying_dofs);
            }
            self.solver = Some((beta, s));
        }
        let (_, solver) = self.solver.as_mut().expect("set above");
        // f64, or double-double when f64 cannot resolve the system (a very fine mesh).
        solver
            .solve_elements_into(
                &model.assembler,
                &instance.elements,
                &self.k,
                &instance.loads,
                &instance.prescribed,
                &mut out.solution,
            )
            .map(|_| ())
            .map_err(|e| model.explain_failure(e, instance, &self.k, method))
    }
}
