//! Nonlinear transient analysis of a model (`transient --nonlinear`): the elements of
//! [`crate::nonlinear::solve`] (corotational Plane beams and bars, the contacts, every other
//! element linear) integrated by [`fem_core::NonlinearTransientSolver`] (Newmark or HHT-α with
//! Newton iterations in every step).
//!
//! M and C are the linear transient's ([`crate::dynamics::DynamicMatrices`]: the consistent or
//! lumped mass, the dashpots plus Rayleigh α M + β K with K of the reference configuration),
//! constant. The prescribed DOFs follow u_p(t) = ū·h(t) and the loads f(t) = F·h(t) as in the
//! linear analysis, but the histories need not start at 0: the run **starts at rest (v = 0)
//! from the nonlinear static equilibrium with every prescribed value and load at its t = 0
//! value**, ū·h(0) and F·h(0) (for a rigid base rotation without loads, the rigidly rotated
//! structure; when every h(0) is 0, the undeformed state). That equilibrium is found by
//! [`fem_core::NonlinearSolver`] under load control with the model's `analysis` settings.
//! The states are kept at the nominal times k Δt; the sub-steps of cut steps are not.

use fem_core::{
    Control, Excitation, NonlinearSettings, NonlinearSolver, NonlinearTransientSettings, NonlinearTransientSolver,
};
use serde::Serialize;

use crate::dynamics::{TransientResult, TransientSettings, assemble, constrained_dofs};
use crate::error::ModelError;
use crate::model::{Instance, Model};
use crate::nonlinear::{NonlinearElement, NonlinearOverrides};

/// What a nonlinear transient run did (`transient --json` key `nonlinear`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct NonlinearTransientReport {
    /// Converged steps, the sub-steps of cut steps counted one by one.
    pub steps: usize,
    /// Nominal steps that had to be cut (halved) to converge.
    pub cut_steps: usize,
    /// Newton iterations in all converged steps.
    pub iterations: usize,
    /// The largest relative residual of a converged step (dimensionless).
    pub max_residual: f64,
    /// Residual and increment tolerances used (relative, dimensionless).
    pub tolerances: [f64; 2],
}

/// The static settings of `model` (its `analysis`, or the defaults, with `overrides`) under
/// load control, as the initial equilibrium uses them.
fn static_settings(
    model: &Model,
    values: &[f64],
    overrides: NonlinearOverrides,
) -> Result<NonlinearSettings, ModelError> {
    let mut s = crate::nonlinear::settings(model, values, overrides)?;
    s.control = Control::Load;
    Ok(s)
}

/// The excitation of the transient: the loads F·h(t) and prescribed values ū·h(t).
fn excitation(model: &Model, instance: &Instance) -> Result<Excitation, ModelError> {
    let data = model.dynamic_data(&instance.parameters)?;
    let prescribed = instance.prescribed.iter().copied().zip(data.prescribed.iter().copied()).collect();
    Ok(Excitation { forces: data.forces, prescribed })
}

/// The nonlinear static equilibrium (equation order, m and rad) of `elements` under the loads
/// and prescribed values of `excitation` at time `t` (s); zero when they all vanish then.
fn equilibrium_of(
    model: &Model,
    elements: &[NonlinearElement],
    excitation: &Excitation,
    settings: NonlinearSettings,
    t: f64,
) -> Result<Vec<f64>, ModelError> {
    let mut loads = vec![0.0; model.dof_map().len()];
    for &(i, amplitude, h) in &excitation.forces {
        loads[i] += amplitude * h.eval(t).0;
    }
    let prescribed: Vec<f64> = excitation.prescribed.iter().map(|(a, h)| a * h.eval(t).0).collect();
    if loads.iter().chain(&prescribed).all(|&v| v == 0.0) {
        return Ok(loads);
    }
    let asm = model.assembler();
    let mut solver = NonlinearSolver::try_new(model.dof_map(), asm, elements, &constrained_dofs(model), settings)
        .map_err(|e| model.core_error(e))?;
    let sol = solver.solve(asm, elements, &loads, &prescribed, &mut |_, _| {}).map_err(|e| model.core_error(e))?;
    Ok(sol.displacements)
}

/// The nonlinear static equilibrium of `model` at `instance` with every load and prescribed
/// value at its time-`t` value (t in s; equation order, m and rad): the transient's initial
/// state at t = 0, and what a run settles to when the histories hold their values.
pub fn equilibrium(
    model: &Model,
    instance: &Instance,
    overrides: NonlinearOverrides,
    t: f64,
) -> Result<Vec<f64>, ModelError> {
    let settings = static_settings(model, &instance.parameters, overrides)?;
    let elements = crate::nonlinear::elements(model, instance)?;
    equilibrium_of(model, &elements, &excitation(model, instance)?, settings, t)
}

/// Integrates `model` at parameter `values` nonlinearly from the static equilibrium at t = 0
/// (see the module documentation). The tolerances, iteration and cut limits are the model's
/// `analysis` settings (or the defaults) with `overrides`; the result holds every nominal step.
pub fn transient(
    model: &Model,
    values: &[f64],
    settings: TransientSettings,
    overrides: NonlinearOverrides,
) -> Result<(TransientResult, NonlinearTransientReport), ModelError> {
    settings.validate(model)?;
    let s = static_settings(model, values, overrides)?;
    let core = NonlinearTransientSettings {
        integrator: settings.integrator,
        dt: settings.dt,
        max_iterations: s.max_iterations,
        residual_tolerance: s.residual_tolerance,
        increment_tolerance: s.increment_tolerance,
        max_cuts: s.max_cuts,
    };
    let (instance, _, mats) = assemble(model, values)?;
    let elements = crate::nonlinear::elements(model, &instance)?;
    let exc = excitation(model, &instance)?;
    let u0 = equilibrium_of(model, &elements, &exc, s, 0.0)
        .map_err(|e| prefix(e, "the initial state (static equilibrium at t = 0)"))?;
    let asm = model.assembler();
    let constrained = constrained_dofs(model);
    let mut solver = NonlinearTransientSolver::try_new(
        model.dof_map(),
        asm,
        &elements,
        &constrained,
        &mats.mass,
        &mats.damping,
        core,
    )
    .map_err(|e| model.core_error(e))?;
    let (mut t, mut u) = (Vec::new(), Vec::new());
    let v0 = vec![0.0; u0.len()];
    let summary = solver
        .run(asm, &elements, &exc, &u0, &v0, settings.t_end, |step, disp, _, _| {
            // Keep the nominal times k Δt only (a cut step's last sub-step lands on one).
            let k = (step.time / settings.dt).round();
            if (step.time - k * settings.dt).abs() <= 1e-9 * settings.dt {
                t.push(step.time);
                u.push(disp.to_vec());
            }
        })
        .map_err(|e| model.core_error(e))?;
    let report = NonlinearTransientReport {
        steps: summary.steps,
        cut_steps: summary.cut_steps,
        iterations: summary.iterations,
        max_residual: summary.max_residual,
        tolerances: [core.residual_tolerance, core.increment_tolerance],
    };
    Ok((TransientResult { instance, t, u }, report))
}

/// `e` with `what` said first in its message (where it applies).
fn prefix(e: ModelError, what: &str) -> ModelError {
    match e {
        ModelError::Invalid { path, location, message } => {
            ModelError::Invalid { path, location, message: format!("{what}: {message}") }
        }
        other => other,
    }
}

/// One contact over a run: its state at every kept step and when it was made and broken
/// (`transient --json` key `contacts`, `contacts_timeseries.csv`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ContactHistory {
    /// Contact name.
    pub name: String,
    /// |force of the pole on the chain| at every kept step, N.
    #[serde(skip)]
    pub force: Vec<f64>,
    /// Arc length of the contact point along the undeformed chain at every kept step, m.
    #[serde(skip)]
    pub s: Vec<f64>,
    /// Gap |c − q| − R at every kept step, m (negative in contact: the penalty's penetration).
    #[serde(skip)]
    pub gap: Vec<f64>,
    /// The first kept times in contact after a time without (and t = 0 if touching then), s.
    #[serde(rename = "made_s")]
    pub made: Vec<f64>,
    /// The first kept times without contact after a time in contact, s.
    #[serde(rename = "broken_s")]
    pub broken: Vec<f64>,
    /// The largest |force| of the run, N, and when, s.
    #[serde(rename = "peak_force_N")]
    pub peak_force: f64,
    /// When the largest force acted, s.
    #[serde(rename = "peak_time_s")]
    pub peak_time: f64,
}

/// Every contact of `model` along a run.
pub fn contact_histories(model: &Model, run: &TransientResult) -> Result<Vec<ContactHistory>, ModelError> {
    let contacts = crate::contacts::build_all(model, &run.instance)?;
    Ok(model
        .contacts()
        .iter()
        .zip(&contacts)
        .map(|(def, c)| {
            let mut h = ContactHistory {
                name: def.name.clone(),
                force: Vec::new(),
                s: Vec::new(),
                gap: Vec::new(),
                made: Vec::new(),
                broken: Vec::new(),
                peak_force: 0.0,
                peak_time: 0.0,
            };
            let mut touching = false;
            for (&t, u) in run.t.iter().zip(&run.u) {
                let p = crate::contacts::contact_point(model, c, u);
                let force = p.force[0].hypot(p.force[1]);
                if (p.gap < 0.0) != touching {
                    touching = p.gap < 0.0;
                    if touching { h.made.push(t) } else { h.broken.push(t) }
                }
                if force > h.peak_force {
                    (h.peak_force, h.peak_time) = (force, t);
                }
                h.force.push(force);
                h.s.push(p.s);
                h.gap.push(p.gap);
            }
            h
        })
        .collect())
}

/// `contacts_timeseries.csv`: t_s, then per contact its force (N), s (m), gap (m) and
/// in_contact (1 or 0), at every `stride`-th kept step and the last.
pub fn contacts_csv(run: &TransientResult, histories: &[ContactHistory], stride: usize) -> Vec<u8> {
    let mut header = vec!["t_s".to_string()];
    for h in histories {
        header.extend(["force_N", "s_m", "gap_m", "in_contact"].map(|c| format!("{}_{c}", h.name)));
    }
    let header: Vec<&str> = header.iter().map(String::as_str).collect();
    let last = run.t.len() - 1;
    let rows = (0..run.t.len()).filter(|k| k % stride == 0 || *k == last).map(|k| {
        let mut row = vec![run.t[k]];
        for h in histories {
            row.extend([h.force[k], h.s[k], h.gap[k], if h.gap[k] < 0.0 { 1.0 } else { 0.0 }]);
        }
        row
    });
    crate::output::csv_bytes(&header, rows)
}

/// `contact_force_vs_time`: each contact's force magnitude against time (ms), in SI-prefixed N.
pub fn contact_force_figure(
    model: &Model,
    run: &TransientResult,
    histories: &[ContactHistory],
) -> crate::plot::LineFigure {
    let (factor, unit) = crate::units::scale_for_all(histories.iter().flat_map(|h| h.force.iter().copied()), "N");
    let keep = crate::cli::transient::thin(run.t.len(), 4000);
    crate::plot::LineFigure {
        title: format!("{}: contact force of the pole on the chain", model.name),
        x_label: "time t (ms)".into(),
        y_label: format!("contact force |F| ({unit})"),
        series: histories
            .iter()
            .enumerate()
            .map(|(i, h)| crate::plot::Series {
                label: if histories.len() > 1 { h.name.clone() } else { String::new() },
                x: keep.iter().map(|&k| run.t[k] * 1e3).collect(),
                y: keep.iter().map(|&k| h.force[k] / factor).collect(),
                color: crate::plot::PALETTE[i % crate::plot::PALETTE.len()],
                width: 2,
            })
            .collect(),
        markers: vec![],
        zero_line: true,
    }
}
