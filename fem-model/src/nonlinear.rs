//! Nonlinear static analysis of a model: large rotations of its Plane frames and bars.
//!
//! Selected by the model file (`analysis: Nonlinear(steps: 20, tolerance: 1e-9)`) or by
//! `solve --nonlinear`. The model's Plane beams (uniform, tapered, rigid stand-ins) become
//! [`CorotationalBeam`]s and its Plane bars [`CorotationalBar`]s; every other element (springs,
//! Line beams, Space frames) keeps its linear force K u. The loads are dead loads (fixed in
//! direction) scaled by the load factor λ, the prescribed values by the path parameter t; the
//! constraints are eliminated exactly whatever `--bc` says. See [`fem_core::NonlinearSolver`]
//! for the iteration and its convergence test.

use fem_core::{Control, Dof, DofKind, Element, MassLumping, NonlinearSettings, NonlinearSolver, NonlinearStep};
use fem_elements::{CorotationalBar, CorotationalBeam, FrameDim, LinkKind, PoleContact};
use serde::{Deserialize, Serialize};

use crate::error::ModelError;
use crate::expr::Expr;
use crate::model::{AnyElement, Instance, Model, Solution};
use crate::results::{EndForces, MemberForces};
use crate::spec::ValueSpec;

/// Which analysis `solve` runs (the model file's `analysis` field).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub enum AnalysisSpec {
    /// Linear statics, K u = f (default).
    #[default]
    Linear,
    /// Nonlinear statics (large rotations), Newton–Raphson along a load path. Every field is
    /// optional; the defaults are [`NonlinearSettings::default`]'s.
    Nonlinear {
        /// Number of equal load steps (default 10).
        #[serde(default)]
        steps: Option<usize>,
        /// Relative residual tolerance (default 1e-8).
        #[serde(default)]
        tolerance: Option<f64>,
        /// Relative displacement-increment tolerance (default: `tolerance`).
        #[serde(default)]
        increment_tolerance: Option<f64>,
        /// Newton iterations per step before the step is cut (default 25).
        #[serde(default)]
        max_iterations: Option<usize>,
        /// How many times a step may be halved (default 10).
        #[serde(default)]
        max_cuts: Option<usize>,
        /// `Load` (default) or `Displacement(node: ..., dof: ..., value: ...)`.
        #[serde(default)]
        control: Option<ControlSpec>,
    },
}

/// What drives the load path.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub enum ControlSpec {
    /// The load factor goes from 0 to 1.
    Load,
    /// The DOF `dof` of `node` goes from 0 to `value` (m or rad); the load factor of the
    /// model's loads is found at each step (it may fall past a limit point).
    Displacement {
        /// Node name.
        node: String,
        /// DOF kind.
        dof: DofKind,
        /// Final value, in m (Ux, Uy, Uz) or rad (rotations).
        value: ValueSpec,
    },
}

/// A model's nonlinear analysis, compiled.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct NonlinearDef {
    /// The settings, the control target still to be evaluated.
    pub settings: NonlinearSettings,
    /// The controlled DOF and its target expression (displacement control).
    pub control: Option<(Dof, Expr)>,
}

impl NonlinearDef {
    /// Compiles the `Nonlinear` variant (`None` for `Linear`): `node` resolves a node name at a
    /// location, `value` compiles an expression.
    pub fn compile(
        spec: &AnalysisSpec,
        node: &dyn Fn(&str, &str) -> Result<fem_core::NodeId, ModelError>,
        value: &dyn Fn(&ValueSpec, String) -> Result<Expr, ModelError>,
    ) -> Result<Option<Self>, ModelError> {
        let AnalysisSpec::Nonlinear { steps, tolerance, increment_tolerance, max_iterations, max_cuts, control } = spec
        else {
            return Ok(None);
        };
        let d = NonlinearSettings::default();
        let tolerance = tolerance.unwrap_or(d.residual_tolerance);
        let settings = NonlinearSettings {
            steps: steps.unwrap_or(d.steps),
            max_iterations: max_iterations.unwrap_or(d.max_iterations),
            residual_tolerance: tolerance,
            increment_tolerance: increment_tolerance.unwrap_or(tolerance),
            max_cuts: max_cuts.unwrap_or(d.max_cuts),
            control: Control::Load,
        };
        let control = match control {
            None | Some(ControlSpec::Load) => None,
            Some(ControlSpec::Displacement { node: n, dof, value: v }) => {
                let at = "analysis field control";
                Some((Dof::new(node(n, &format!("{at} node"))?, *dof), value(v, format!("{at} value"))?))
            }
        };
        Ok(Some(Self { settings, control }))
    }
}

/// Command-line overrides of the model's nonlinear settings.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct NonlinearOverrides {
    /// Number of load steps.
    pub steps: Option<usize>,
    /// Residual and increment tolerance.
    pub tolerance: Option<f64>,
}

/// The path of a nonlinear solve, for reports (`solve --json` key `nonlinear`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct NonlinearReport {
    /// "load" or "displacement".
    pub control: &'static str,
    /// The controlled DOF ("node kind") and its target (m or rad), under displacement control.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub controlled_dof: Option<(String, f64)>,
    /// Load factor λ at each converged step (loads are λ times the model's).
    pub load_factors: Vec<f64>,
    /// Path parameter t (0 to 1) at each converged step.
    pub path: Vec<f64>,
    /// Newton iterations of each converged step.
    pub iterations: Vec<usize>,
    /// Final relative residual of each converged step.
    pub residuals: Vec<f64>,
    /// Residual tolerance and increment tolerance used.
    pub tolerances: [f64; 2],
    /// Elements given a large-rotation (corotational) formulation; the others stay linear.
    pub corotational_elements: usize,
    /// All elements.
    pub elements: usize,
}

/// An element of a nonlinear solve: corotational where the model's element has a
/// large-rotation form, else the element itself.
#[derive(Debug, Clone)]
pub enum NonlinearElement<'a> {
    /// A Plane frame beam.
    Beam(Box<CorotationalBeam>),
    /// A Plane bar.
    Bar(CorotationalBar),
    /// Any other element, linear.
    Linear(&'a AnyElement),
    /// A contact of the model's `contacts` ([`crate::contacts`]).
    Contact(Box<PoleContact>),
}

impl<'a> NonlinearElement<'a> {
    /// The nonlinear form of element `e` of `instance`.
    pub fn of(instance: &Instance, e: &'a AnyElement) -> Self {
        match e {
            AnyElement::Frame(b) if b.dim() == FrameDim::Plane => CorotationalBeam::try_from_frame(b)
                .map(|c| NonlinearElement::Beam(Box::new(c)))
                .unwrap_or(NonlinearElement::Linear(e)),
            AnyElement::Link(l) if l.kind == LinkKind::Bar && l.dofs().len() == 4 => {
                let (a, b) = (instance.position(l.dofs()[0].node), instance.position(l.dofs()[2].node));
                let length = ((b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2)).sqrt();
                CorotationalBar::try_from_link(l, length)
                    .map(NonlinearElement::Bar)
                    .unwrap_or(NonlinearElement::Linear(e))
            }
            _ => NonlinearElement::Linear(e),
        }
    }

    fn inner(&self) -> &dyn Element {
        match self {
            NonlinearElement::Beam(b) => &**b,
            NonlinearElement::Bar(b) => b,
            NonlinearElement::Linear(e) => *e,
            NonlinearElement::Contact(c) => &**c,
        }
    }
}

impl Element for NonlinearElement<'_> {
    fn dofs(&self) -> &[Dof] {
        self.inner().dofs()
    }
    fn stiffness_into(&self, k: &mut [f64]) {
        self.inner().stiffness_into(k)
    }
    fn mass_into(&self, m: &mut [f64], lumping: MassLumping) {
        self.inner().mass_into(m, lumping)
    }
    fn damping_into(&self, c: &mut [f64]) {
        self.inner().damping_into(c)
    }
    fn internal_force_into(&self, u: &[f64], f: &mut [f64]) {
        self.inner().internal_force_into(u, f)
    }
    fn tangent_into(&self, u: &[f64], k: &mut [f64]) {
        self.inner().tangent_into(u, k)
    }
    fn is_nonlinear(&self) -> bool {
        self.inner().is_nonlinear()
    }
}

/// The settings of a nonlinear solve of `model` at parameter `values`: the model's
/// `analysis` (or the defaults), with `overrides` applied and the control target evaluated.
pub fn settings(model: &Model, values: &[f64], overrides: NonlinearOverrides) -> Result<NonlinearSettings, ModelError> {
    let def = model.analysis().cloned().unwrap_or_default();
    let mut s = def.settings;
    if let Some((dof, target)) = &def.control {
        let v = target.eval(values);
        let index = model.dof_map().index(*dof).ok_or_else(|| {
            model.invalid(
                "analysis field control".into(),
                format!(
                    "{} has no such DOF: no element uses it; control a DOF an element connects",
                    model.dof_name(*dof)
                ),
            )
        })?;
        s.control = Control::Displacement { dof: index, target: v };
    }
    if let Some(n) = overrides.steps {
        s.steps = n;
    }
    if let Some(t) = overrides.tolerance {
        s.residual_tolerance = t;
        s.increment_tolerance = t;
    }
    s.validate().map_err(|e| model.invalid("analysis".into(), e.to_string()))?;
    Ok(s)
}

/// The elements of a nonlinear analysis of `model` at `instance`: each model element's
/// [`NonlinearElement::of`], then the contacts in file order.
pub fn elements<'a>(model: &Model, instance: &'a Instance) -> Result<Vec<NonlinearElement<'a>>, ModelError> {
    let contacts = crate::contacts::build_all(model, instance)?;
    Ok(instance
        .elements
        .iter()
        .map(|e| NonlinearElement::of(instance, e))
        .chain(contacts.into_iter().map(|c| NonlinearElement::Contact(Box::new(c))))
        .collect())
}

/// Solves `model` at parameter `values` nonlinearly, calling `on_step` with every converged
/// step and its displacements (equation order, m and rad). The solution's reactions are
/// f_int − λ f at the constraints.
pub fn solve(
    model: &Model,
    values: &[f64],
    overrides: NonlinearOverrides,
    on_step: &mut dyn FnMut(&NonlinearStep, &[f64]),
) -> Result<(Solution, NonlinearReport), ModelError> {
    let s = settings(model, values, overrides)?;
    let instance = model.instance(values)?;
    let elements = elements(model, &instance)?;
    let constrained: Vec<Dof> = model.constraints().iter().map(|c| c.dof).collect();
    let mut solver = NonlinearSolver::try_new(model.dof_map(), model.assembler(), &elements, &constrained, s)
        .map_err(|e| model.core_error(e))?;
    let sol = solver
        .solve(model.assembler(), &elements, &instance.loads, &instance.prescribed, on_step)
        .map_err(|e| model.core_error(e))?;
    let report = NonlinearReport {
        control: match s.control {
            Control::Load => "load",
            Control::Displacement { .. } => "displacement",
        },
        controlled_dof: match s.control {
            Control::Load => None,
            Control::Displacement { dof, target } => Some((model.dof_name(model.dof_map().dofs()[dof]), target)),
        },
        load_factors: sol.steps.iter().map(|s| s.load_factor).collect(),
        path: sol.steps.iter().map(|s| s.path).collect(),
        iterations: sol.steps.iter().map(|s| s.iterations).collect(),
        residuals: sol.steps.iter().map(|s| s.residual).collect(),
        tolerances: [s.residual_tolerance, s.increment_tolerance],
        corotational_elements: elements
            .iter()
            .filter(|e| !matches!(e, NonlinearElement::Contact(_)) && e.is_nonlinear())
            .count(),
        elements: elements.len() - model.contacts().len(),
    };
    let solution = fem_core::StaticSolution { displacements: sol.displacements, reactions: sol.reactions };
    Ok((Solution::new(instance, solution), report))
}

/// End forces of the corotational elements in their current chord frame (the nodes' forces on
/// the element: axial along the deformed chord, shear across it, moments), replacing the
/// linear K_l u_l of [`crate::results`] for them; None for the other elements.
pub fn chord_end_forces(model: &Model, solution: &Solution, e: usize) -> Option<EndForces> {
    let instance = &solution.instance;
    let element = NonlinearElement::of(instance, &instance.elements[e]);
    let u: Vec<f64> = element
        .dofs()
        .iter()
        .map(|d| model.dof_map().index(*d).map_or(0.0, |i| solution.solution.displacements[i]))
        .collect();
    let name = model.elements()[e].name.clone();
    let (axial, shear, moment) = match &element {
        NonlinearElement::Beam(b) => {
            let ([n, m1, m2], (ln, _, _)) = b.basic_forces(&u);
            let v = (m1 + m2) / ln;
            ([-n, n], [v, -v], [m1, m2])
        }
        NonlinearElement::Bar(b) => {
            let (n, _) = b.axial_force(&u);
            ([-n, n], [0.0; 2], [0.0; 2])
        }
        NonlinearElement::Linear(_) | NonlinearElement::Contact(_) => return None,
    };
    Some(EndForces { name, axial, shear, moment, torsion: None, shear_z: None, moment_y: None })
}

/// Member `m`'s section forces from its chord-frame end forces `f` (no member loads in the
/// corotational form): N and V constant, M linear from −M_from to M_to, as
/// [`fem_elements::FrameBeam::section_forces`] turns end forces into section forces.
/// Replaces the section forces of `members` (of a nonlinear `solution`, at any stations) by
/// those of their elements' chord frames: what the corotational elements carry in their final
/// position, not the linear forces of the final displacements.
pub fn chord_member_forces_into(model: &Model, solution: &Solution, members: &mut [MemberForces]) {
    for e in 0..model.elements().len() {
        if let Some(f) = chord_end_forces(model, solution, e)
            && let Some(m) = members.iter_mut().find(|m| m.name == f.name)
        {
            chord_member_forces(m, &f);
        }
    }
}

fn chord_member_forces(m: &mut MemberForces, f: &EndForces) {
    for k in 0..m.s.len() {
        let xi = m.s[k] / m.length;
        m.axial[k] = f.axial[1];
        m.shear[k] = -f.shear[0];
        m.moment[k] = -f.moment[0] * (1.0 - xi) + f.moment[1] * xi;
    }
}

/// A nonlinear solve's converged steps and their displacements (equation order, m and rad).
pub type StepStates = Vec<(NonlinearStep, Vec<f64>)>;

/// Most DOF values `solve --out` keeps for `steps.csv` (8e7 bytes); the steps beyond are left
/// out of the file, and the summary says so.
pub const MAX_STEP_VALUES: usize = 10_000_000;

/// Adds a nonlinear solve to `solve`'s outputs: the `nonlinear` key of the JSON report, the
/// chord-frame end and section forces of the corotational elements (JSON `end_forces`,
/// `member_forces`, the summary's frame members and `member_forces.csv`), the constraints reported as
/// eliminated, a summary section and, when the states were kept, `steps.csv` (one row per
/// converged step: step, path, load factor, iterations, then every DOF in m or rad).
pub fn add_to_outputs(
    model: &Model,
    solution: &Solution,
    nl: &NonlinearReport,
    states: &StepStates,
    extras: &mut crate::plugin::SolveExtras,
    report: &mut crate::output::SolveReport,
) {
    use std::fmt::Write as _;
    report.bc = crate::model::BcMethod::Elimination;
    report.penalty_beta = None;
    for (e, slot) in report.end_forces.iter_mut().enumerate() {
        if let Some(f) = chord_end_forces(model, solution, e) {
            *slot = f;
        }
    }
    chord_member_forces_into(model, solution, &mut report.member_forces);
    extras.json.insert("nonlinear".into(), serde_json::to_value(nl).expect("serializable report"));
    let t = &mut extras.text;
    let _ = writeln!(t, "\nnonlinear solve ({} control, constraints eliminated exactly)", nl.control);
    if let Some((dof, target)) = &nl.controlled_dof {
        let _ = writeln!(t, "  controlled DOF {dof} driven to {target:e} (m or rad)");
    }
    let _ = writeln!(
        t,
        "  {} of {} elements corotational (large rotations); the others linear",
        nl.corotational_elements, nl.elements
    );
    let _ = writeln!(
        t,
        "  {} steps, {} Newton iterations in all; final load factor {:.6}; tolerances {:e} (residual), {:e} (increment)",
        nl.load_factors.len(),
        nl.iterations.iter().sum::<usize>(),
        nl.load_factors.last().copied().unwrap_or(0.0),
        nl.tolerances[0],
        nl.tolerances[1]
    );
    if !states.is_empty() {
        let map = model.dof_map();
        let mut header: Vec<String> =
            ["step", "path (-)", "load_factor (-)", "iterations"].iter().map(|s| s.to_string()).collect();
        header.extend(map.dofs().iter().map(|d| format!("{} ({})", model.dof_name(*d), d.kind.unit())));
        let header: Vec<&str> = header.iter().map(String::as_str).collect();
        let rows = states.iter().enumerate().map(|(i, (s, u))| {
            let mut row = vec![(i + 1) as f64, s.path, s.load_factor, s.iterations as f64];
            row.extend_from_slice(u);
            row
        });
        extras.files.push(("steps.csv".into(), crate::output::csv_bytes(&header, rows)));
        if states.len() < nl.load_factors.len() {
            let _ = writeln!(
                t,
                "  steps.csv holds the first {} of {} steps ({MAX_STEP_VALUES} values at most)",
                states.len(),
                nl.load_factors.len()
            );
        }
    }
}
