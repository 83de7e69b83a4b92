//! Calibration: fit model parameters to target values of study outputs.
//!
//! A calibration file names the parameters to fit (each with a start value and bounds, fitted
//! in log10 for a positive range unless `scale: Linear`), the outputs (as in a study: generic or
//! the plugin's), and the targets: an output's value at stated parameter values (the target's
//! conditions, e.g. `k3 = 1e6 N/m`), with an uncertainty `sigma` (SI, absolute) or a `weight`
//! (on the relative misfit). The fit minimises ½ Σ rᵢ², rᵢ = (modelᵢ − valueᵢ)/σᵢ (or
//! wᵢ (modelᵢ − valueᵢ)/|valueᵢ|), by Nelder–Mead (the `argmin` crate) in the scaled
//! coordinates, then reports the local uncertainty from the Jacobian J of r (central
//! differences): Cov = s² (JᵀJ)⁻¹, s² = 1 with sigmas, 2·cost/(n − p) with weights; the
//! singular values of J show which directions the targets leave undetermined.

use std::cell::RefCell;
use std::collections::VecDeque;
use std::path::Path;

use argmin::core::{CostFunction, Executor, State as _};
use argmin::solver::neldermead::NelderMead;
use serde::{Deserialize, Serialize};

use crate::error::ModelError;
use crate::model::Model;
use crate::plugin::{Item, NoVariants, Plugin, Variants};
use crate::study::run::StudyWorker;
use crate::study::spec::{AxisSpec, DesignSpec, OutputSpec, StudySpec, ValuesSpec};
use crate::study::{GridPoint, Study};

/// A calibration file, with the study outputs `O` of a plugin.
#[derive(Debug, Clone, Deserialize)]
#[serde(rename = "Calibration", deny_unknown_fields, bound(deserialize = "O: Variants"))]
pub struct CalibrationSpec<O = NoVariants> {
    /// Format version; must be 1.
    pub schema_version: u32,
    /// Short identifier (the default output folder is `calibration-<name>`).
    pub name: String,
    /// One-line description.
    #[serde(default)]
    pub description: String,
    /// The model file, relative to the calibration file.
    pub model: String,
    /// Parameters held at a value other than the model's throughout (SI).
    #[serde(default)]
    pub fixed: Vec<(String, f64)>,
    /// The parameters to fit.
    pub fit: Vec<FitSpec>,
    /// The outputs the targets refer to, as in a study.
    pub outputs: Vec<Item<OutputSpec, O>>,
    /// What the fit should reproduce.
    pub targets: Vec<TargetSpec>,
    /// Budget of Nelder–Mead's model evaluations (one solve per target each; default 4000),
    /// given as an iteration limit: it stops after max_evaluations / 2 iterations and does not
    /// restart once the evaluations reach it. An iteration takes one to p + 2 evaluations (p
    /// fitted parameters), so the count can pass the budget; the Levenberg–Marquardt steps and
    /// the Jacobian after it are not counted. At least 2 (p + 1) ([`min_evaluations`]): a
    /// smaller budget would mean the same.
    #[serde(default)]
    pub max_evaluations: Option<u64>,
}

/// How a fitted parameter is scaled for the optimiser.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Serialize)]
pub enum Scale {
    /// In log10 (a stiffness, any positive quantity spanning decades).
    Log,
    /// As is (a position).
    Linear,
}

/// One parameter to fit.
#[derive(Debug, Clone, Deserialize)]
#[serde(rename = "Fit", deny_unknown_fields)]
pub struct FitSpec {
    /// The model parameter.
    pub param: String,
    /// Where the optimiser starts (SI).
    pub start: f64,
    /// Lower bound (SI).
    pub from: f64,
    /// Upper bound (SI).
    pub to: f64,
    /// Default `Log` when `from` > 0, else `Linear` (whose width `to` − `from` must be finite).
    #[serde(default)]
    pub scale: Option<Scale>,
}

/// One target: an output's value at stated parameter values.
#[derive(Debug, Clone, Deserialize)]
#[serde(rename = "Target", deny_unknown_fields)]
pub struct TargetSpec {
    /// The output's name (from `outputs`).
    pub output: String,
    /// Parameter values (SI) that hold for this target, besides the fitted ones.
    #[serde(default)]
    pub at: Vec<(String, f64)>,
    /// The value to reproduce (SI).
    pub value: f64,
    /// Its uncertainty (SI, within [`RESIDUAL_SCALE_RANGE`]); without it the misfit is
    /// relative, times `weight`.
    #[serde(default)]
    pub sigma: Option<f64>,
    /// Weight of the relative misfit (default 1, > 0), when there is no `sigma`; |value| / weight
    /// must be within [`RESIDUAL_SCALE_RANGE`].
    #[serde(default)]
    pub weight: Option<f64>,
    /// Where the value comes from.
    #[serde(default)]
    pub source: String,
}

/// A fitted parameter, resolved.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FitParam {
    /// Name.
    pub name: String,
    /// Unit.
    pub unit: String,
    /// Its value in the model (SI): the shipped fit, to compare with.
    pub model_value: f64,
    /// Start (SI).
    pub start: f64,
    /// Bounds (SI).
    pub from: f64,
    /// Upper bound (SI).
    pub to: f64,
    /// Scale.
    pub scale: Scale,
    #[serde(skip)]
    index: usize,
}

impl FitParam {
    /// The optimiser's coordinate: 0 at `from`, 1 at `to`, linear in log10 x for `Log`, so
    /// that every parameter moves on the same scale whatever its unit.
    fn coordinate(&self, x: f64) -> f64 {
        (self.s(x) - self.s(self.from)) / (self.s(self.to) - self.s(self.from))
    }
    fn value_at(&self, u: f64) -> f64 {
        let y = self.s(self.from) + u * (self.s(self.to) - self.s(self.from));
        if self.scale == Scale::Log { 10f64.powf(y) } else { y }
    }
    fn s(&self, x: f64) -> f64 {
        if self.scale == Scale::Log { x.log10() } else { x }
    }
    /// dx/du at x.
    fn dx_du(&self, x: f64) -> f64 {
        let span = self.s(self.to) - self.s(self.from);
        if self.scale == Scale::Log { x * std::f64::consts::LN_10 * span } else { span }
    }
    fn bounds_u(&self) -> (f64, f64) {
        (0.0, 1.0)
    }
}

/// A target, resolved.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Target {
    /// Output name.
    pub output: String,
    /// Conditions (parameter name, SI value).
    pub at: Vec<(String, f64)>,
    /// Value to reproduce (SI).
    pub value: f64,
    /// Scale of its residual: sigma (SI), or |value| / weight.
    pub scale: f64,
    /// Whether `scale` is a stated uncertainty (else a weight on the relative misfit).
    pub has_sigma: bool,
    /// Source.
    pub source: String,
    #[serde(skip)]
    column: usize,
    #[serde(skip)]
    overrides: Vec<(usize, f64)>,
    /// (position in `overrides`, index into the fit) of the fitted values this target takes
    /// (all but those its conditions set).
    #[serde(skip)]
    fitted: Vec<(usize, usize)>,
}

/// A validated calibration.
#[derive(Debug, Clone)]
pub struct Calibration<P: Plugin> {
    /// Identifier.
    pub name: String,
    /// Description.
    pub description: String,
    /// The calibration file.
    pub path: String,
    /// The parameters to fit, in file order.
    pub fit: Vec<FitParam>,
    /// The targets, in file order.
    pub targets: Vec<Target>,
    /// Budget of Nelder–Mead model evaluations ([`CalibrationSpec::max_evaluations`]).
    pub max_evaluations: u64,
    /// The study whose worker evaluates the outputs (its axes: every parameter a fit or a
    /// target sets).
    study: Study<P>,
}

/// The result of a fit (SI throughout).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Fitted {
    /// Fitted values, in [`Calibration::fit`] order.
    pub values: Vec<f64>,
    /// Linearised standard errors (SI; None where the targets do not determine the value).
    pub std_errors: Vec<Option<f64>>,
    /// Whether each value ended at a bound.
    pub at_bound: Vec<bool>,
    /// Correlation matrix of the fitted (scaled) parameters, when all are determined.
    pub correlation: Option<Vec<Vec<f64>>>,
    /// Singular values of the Jacobian of the residuals in the scaled coordinates, largest first.
    pub singular_values: Vec<f64>,
    /// The model's outputs at the targets, at the fit.
    pub model: Vec<f64>,
    /// The residuals rᵢ at the fit.
    pub residuals: Vec<f64>,
    /// ½ Σ rᵢ² at the fit.
    pub cost: f64,
    /// ½ Σ rᵢ² at the start.
    pub start_cost: f64,
    /// ½ Σ rᵢ² at the model's own values of the fitted parameters (the shipped fit).
    pub model_cost: f64,
    /// Nelder–Mead's model evaluations (each solves every target).
    pub evaluations: u64,
    /// Nelder–Mead iterations.
    pub iterations: u64,
    /// Why the optimiser stopped.
    pub stopped: String,
}

/// Most Nelder–Mead runs (the first and its restarts).
const MAX_RESTARTS: usize = 4;

/// Most Levenberg–Marquardt steps after Nelder–Mead.
const MAX_POLISH_STEPS: u64 = 50;

/// Singular values below this fraction of the largest leave a direction undetermined.
const RANK_TOLERANCE: f64 = 1e-8;

impl<P: Plugin> Calibration<P> {
    /// Loads and validates a calibration file.
    pub fn from_file(path: impl AsRef<Path>) -> Result<Self, ModelError> {
        let path = path.as_ref();
        Self::from_ron(&crate::model::read_file(path)?, path)
    }

    /// Loads and validates calibration text; `path` labels errors and anchors the model path.
    pub fn from_ron(text: &str, path: &Path) -> Result<Self, ModelError> {
        let label = path.display().to_string();
        let spec: CalibrationSpec<P::Output> = crate::model::parse_ron(text, &label, "Calibration")?;
        let dir = path.parent().map(Path::to_path_buf).unwrap_or_default();
        Self::try_from_spec(spec, &label, &dir)
    }

    fn try_from_spec(spec: CalibrationSpec<P::Output>, path: &str, dir: &Path) -> Result<Self, ModelError> {
        let invalid = |location: String, message: String| ModelError::Invalid { path: path.into(), location, message };
        // The checks that need no model come first: the evaluating study below names its items
        // `vary[k]`, which a calibration file does not have, so it must only see valid values.
        let (scales, scale_of_residual) = check_spec(&spec, &invalid)?;
        let study = evaluating_study::<P>(&spec, path, dir, &invalid)?;
        let model = &study.model;
        check_names(&spec, model).map_err(|(location, message)| invalid(location, message))?;
        let fixed = model.overrides(&spec.fixed)?;
        let base = model.evaluate(&fixed)?;
        let mut fit = Vec::new();
        for (f, scale) in spec.fit.iter().zip(scales) {
            let index = model.overrides(&[(f.param.clone(), 0.0)])?[0].0;
            let unit = model.parameters().list()[index].unit.clone();
            fit.push(FitParam {
                name: f.param.clone(),
                unit,
                model_value: base[index],
                start: f.start,
                from: f.from,
                to: f.to,
                scale,
                index,
            });
        }
        let targets = targets_of(&spec, &study, &fit, &fixed, scale_of_residual, &invalid)?;
        Ok(Calibration {
            name: spec.name,
            description: spec.description,
            path: path.into(),
            fit,
            targets,
            max_evaluations: spec.max_evaluations.unwrap_or(DEFAULT_MAX_EVALUATIONS),
            study,
        })
    }

    /// The outputs at every target with the fitted parameters at `values` (SI).
    pub fn model_values(&self, values: &[f64]) -> Result<Vec<f64>, ModelError> {
        let mut w = self.study.worker()?;
        self.evaluate(&mut w, values, "")
    }

    /// The outputs at every target with the fitted parameters at `values` (SI). An error (the
    /// model cannot be solved there, or an output is not a finite number) names the
    /// calibration point and ends with `hint`, how to avoid it.
    fn evaluate(&self, w: &mut StudyWorker<'_, P>, values: &[f64], hint: &str) -> Result<Vec<f64>, ModelError> {
        let mut out = Vec::with_capacity(self.targets.len());
        for (i, t) in self.targets.iter().enumerate() {
            let mut overrides = t.overrides.clone();
            for &(slot, k) in &t.fitted {
                overrides[slot].1 = values[k];
            }
            let point = GridPoint { vars: Vec::new(), overrides };
            let m = match self.study.solve_at(w, point) {
                Ok(outputs) => outputs[t.column],
                Err(e) => return Err(self.point_error(values, i, e.to_string(), hint)),
            };
            if !m.is_finite() {
                return Err(self.point_error(values, i, format!("the output \"{}\" is {m}", t.output), hint));
            }
            out.push(m);
        }
        Ok(out)
    }

    /// An error at the calibration point `values` (the fitted parameters, SI) for target `i`
    /// (its conditions hold there too).
    fn point_error(&self, values: &[f64], i: usize, message: String, hint: &str) -> ModelError {
        let t = &self.targets[i];
        let mut at: Vec<String> = self
            .fit
            .iter()
            .zip(values)
            .filter(|(f, _)| !t.at.iter().any(|(n, _)| *n == f.name))
            .map(|(f, x)| format!("{} = {x:e}", f.name))
            .collect();
        at.extend(t.at.iter().map(|(n, v)| format!("{n} = {v:e}")));
        ModelError::Invalid {
            path: self.path.clone(),
            location: format!("calibration point {} (targets[{i}], output \"{}\")", at.join(", "), t.output),
            message: if hint.is_empty() { message } else { format!("{message}; {hint}") },
        }
    }

    fn residuals_of(&self, model: &[f64]) -> Vec<f64> {
        self.targets.iter().zip(model).map(|(t, m)| (m - t.value) / t.scale).collect()
    }

    /// The fitted values (SI) at the optimiser's coordinates `u`.
    fn values_at(&self, u: &[f64]) -> Vec<f64> {
        self.fit.iter().zip(u).map(|(f, &u)| f.value_at(u)).collect()
    }

    /// Runs the fit.
    pub fn run(&self) -> Result<Fitted, ModelError> {
        let problem = Problem {
            cal: self,
            worker: RefCell::new(self.study.worker()?),
            count: RefCell::new(0),
            pending: RefCell::new(VecDeque::new()),
            failures: RefCell::new((0, None)),
        };
        let (best_u, iterations, stopped) = self.nelder_mead(&problem)?;
        let mut w = problem.worker.borrow_mut();
        let (u, polish, why) = self.polish(&mut w, self.clamp(&best_u))?;
        let stopped = format!("Nelder–Mead: {stopped}; then {polish} Levenberg–Marquardt steps: {why}");
        let evaluations = *problem.count.borrow();
        self.fitted_at(&mut w, &u, (evaluations, iterations, stopped))
    }

    /// Nelder–Mead from the starting values, with restarts: the best scaled coordinates, the
    /// iterations and why it stopped.
    fn nelder_mead(&self, problem: &Problem<'_, P>) -> Result<(Vec<f64>, u64, String), ModelError> {
        let p = self.fit.len();
        let start: Vec<f64> = self.fit.iter().map(|f| f.coordinate(f.start)).collect();
        // Nelder–Mead can stall in a curved valley: restart from the best point with a fresh
        // simplex (a tenth of the last step) until a restart no longer improves the cost.
        let (mut best_u, mut best_cost, mut iterations, mut stopped) = (start.clone(), f64::INFINITY, 0, String::new());
        let mut step = 0.1;
        for restart in 0..MAX_RESTARTS {
            let budget = self.max_evaluations.saturating_sub(*problem.count.borrow());
            if budget == 0 {
                break;
            }
            // argmin unwraps the cost of every starting point: they are evaluated here first.
            // At the start a failure is the user's to fix; a restart just ends the restarts.
            let simplex = match self.start_simplex(problem, &best_u, step) {
                Ok(simplex) => simplex,
                Err(e) if restart == 0 => return Err(e),
                Err(_) => break,
            };
            let solver = NelderMead::new(simplex).with_sd_tolerance(1e-9).map_err(|e| self.error(e.to_string()))?;
            // An iteration costs one to p + 2 evaluations; most take one or two.
            let iters = (budget / 2).max(p as u64 + 1);
            let result = Executor::new(problem, solver).configure(|s| s.max_iters(iters)).run();
            problem.pending.borrow_mut().clear();
            let result = result.map_err(|e| self.error(e.to_string()))?;
            let state = result.state();
            iterations += state.get_iter();
            stopped = state.get_termination_status().to_string();
            let cost = state.get_best_cost();
            let improved = cost < best_cost - 1e-9;
            if cost < best_cost {
                best_cost = cost;
                best_u = state.get_best_param().cloned().unwrap_or(best_u);
            }
            if !improved {
                break;
            }
            step *= 0.1;
        }
        if let (n @ 1.., Some(first)) = &*problem.failures.borrow() {
            stopped += &format!(
                " ({n} points where the model cannot be solved were treated as infinitely costly; the first: {first})"
            );
        }
        Ok((best_u, iterations, stopped))
    }

    /// The fit at scaled coordinates `u`: outputs, residuals, costs (also at the start and the
    /// model's values), linearised errors; `(evaluations, iterations, stopped)` as reported.
    fn fitted_at(
        &self,
        w: &mut StudyWorker<'_, P>,
        u: &[f64],
        (evaluations, iterations, stopped): (u64, u64, String),
    ) -> Result<Fitted, ModelError> {
        let values = self.values_at(u);
        let model = self.evaluate(w, &values, FIT_HINT)?;
        let residuals = self.residuals_of(&model);
        let cost = half_sum_sq(&residuals);
        let starts: Vec<f64> = self.fit.iter().map(|f| f.start).collect();
        let start_cost = half_sum_sq(&self.residuals_of(&self.evaluate(w, &starts, START_HINT)?));
        let shipped: Vec<f64> = self.fit.iter().map(|f| f.model_value).collect();
        let model_cost = half_sum_sq(&self.residuals_of(&self.evaluate(w, &shipped, MODEL_HINT)?));
        let jac = self.jacobian(w, u, &residuals)?;
        // Non-finite derivatives would give NaN errors: refuse them rather than report those.
        let jtj_finite = jac.iter().all(|row| row.iter().all(|d| (d * d * self.targets.len() as f64).is_finite()));
        if !(cost.is_finite() && start_cost.is_finite() && model_cost.is_finite() && jtj_finite) {
            return Err(ModelError::Invalid {
                path: self.path.clone(),
                location: format!("calibration point {}", self.describe(&values)),
                message: "the residuals or their derivatives at the fit are too large to be numbers; give larger \
                          sigmas (or smaller weights)"
                    .into(),
            });
        }
        let (std_u, correlation, singular_values) =
            covariance(&jac, cost, self.targets.len(), self.targets.iter().all(|t| t.has_sigma));
        let std_errors =
            self.fit.iter().zip(&values).zip(&std_u).map(|((f, &x), s)| s.map(|s| f.dx_du(x).abs() * s)).collect();
        let at_bound = self
            .fit
            .iter()
            .zip(u)
            .map(|(f, &u)| {
                let (lo, hi) = f.bounds_u();
                (u - lo).abs() < 1e-6 * (hi - lo) || (hi - u).abs() < 1e-6 * (hi - lo)
            })
            .collect();
        Ok(Fitted {
            values,
            std_errors,
            at_bound,
            correlation,
            singular_values,
            model,
            residuals,
            cost,
            start_cost,
            model_cost,
            evaluations,
            iterations,
            stopped,
        })
    }

    /// `name = value, ...` of the fitted parameters at `values` (SI).
    fn describe(&self, values: &[f64]) -> String {
        self.fit.iter().zip(values).map(|(f, x)| format!("{} = {x:e}", f.name)).collect::<Vec<_>>().join(", ")
    }

    /// Levenberg–Marquardt steps from `u` (bounded by clamping), to converge where
    /// Nelder–Mead creeps along a valley: least squares converge quadratically near a
    /// minimum with a small residual. Returns the point and the steps taken.
    fn polish(&self, w: &mut StudyWorker<'_, P>, mut u: Vec<f64>) -> Result<(Vec<f64>, u64, &'static str), ModelError> {
        let mut r = self.residuals_of(&self.evaluate(w, &self.values_at(&u), FIT_HINT)?);
        let mut cost = half_sum_sq(&r);
        let (mut mu, mut steps) = (1e-3, 0);
        while steps < MAX_POLISH_STEPS {
            steps += 1;
            let Ok(jac) = self.jacobian(w, &u, &r) else {
                return Ok((u, steps, "stopped: the model cannot be solved next to this point"));
            };
            let p = u.len();
            let mut a = vec![vec![0.0; p]; p];
            let mut g = vec![0.0; p];
            for (row, ri) in jac.iter().zip(&r) {
                for i in 0..p {
                    g[i] -= row[i] * ri;
                    for j in 0..p {
                        a[i][j] += row[i] * row[j];
                    }
                }
            }
            if !a.iter().flatten().chain(&g).all(|x| x.is_finite()) {
                return Ok((u, steps, "stopped: the residuals' derivatives are too large to take a step"));
            }
            let mut accepted = false;
            while mu < 1e12 {
                let mut damped = a.clone();
                for i in 0..p {
                    damped[i][i] += mu * a[i][i].max(1e-300);
                }
                let step = solve_symmetric(damped, &g);
                let trial = self.clamp(&u.iter().zip(&step).map(|(x, d)| x + d).collect::<Vec<_>>());
                // A step to a point the model cannot solve (or to no number) is rejected.
                let tr = match trial.iter().all(|x| x.is_finite()) {
                    true => self.evaluate(w, &self.values_at(&trial), "").map(|m| self.residuals_of(&m)).ok(),
                    false => None,
                };
                let tc = tr.as_deref().map_or(f64::INFINITY, half_sum_sq);
                if let Some(tr) = tr
                    && tc < cost
                {
                    let moved = trial.iter().zip(&u).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
                    let gain = cost - tc;
                    (u, r, cost) = (trial, tr, tc);
                    mu = (mu / 3.0).max(1e-12);
                    accepted = true;
                    if moved < 1e-12 || gain < 1e-12 * cost.max(1e-300) {
                        return Ok((u, steps, "converged (the last step changed the cost by < 1e-12 relative)"));
                    }
                    break;
                }
                mu *= 4.0;
            }
            if !accepted {
                return Ok((u, steps, "converged (no step lowers the cost: a local minimum)"));
            }
        }
        Ok((u, steps, "stopped at the step limit; the fit may not have converged"))
    }

    /// The starting simplex at `u`: the point and one step of `step` (of each range) along each
    /// axis, inward at a bound, or the other way where the model cannot be solved. Every point
    /// is evaluated (and counted) here and queued for Nelder–Mead, which would panic on a
    /// failure; an error names the point and says how to avoid it.
    fn start_simplex(&self, problem: &Problem<'_, P>, u: &[f64], step: f64) -> Result<Vec<Vec<f64>>, ModelError> {
        let mut simplex = vec![u.to_vec()];
        let cost = problem.evaluate(u, START_HINT)?;
        if !cost.is_finite() {
            return Err(self.overflow_error(problem, u));
        }
        problem.pending.borrow_mut().push_back((u.to_vec(), cost));
        for k in 0..u.len() {
            let (up, down) = (u[k] + step, u[k] - step);
            let (first, other) = if up <= 1.0 { (up, down) } else { (down, up) };
            let mut v = u.to_vec();
            v[k] = first;
            let mut tried = problem.evaluate(&v, STEP_HINT);
            if !tried.as_ref().is_ok_and(|c| c.is_finite()) && (0.0..=1.0).contains(&other) {
                v[k] = other;
                tried = problem.evaluate(&v, STEP_HINT);
            }
            match tried {
                Ok(cost) if cost.is_finite() => problem.pending.borrow_mut().push_back((v.clone(), cost)),
                Ok(_) => return Err(self.overflow_error(problem, &v)),
                Err(e) => return Err(e),
            }
            simplex.push(v);
        }
        Ok(simplex)
    }

    /// The error for a starting point `u` whose cost is not a finite number: the target whose
    /// residual overflows.
    fn overflow_error(&self, problem: &Problem<'_, P>, u: &[f64]) -> ModelError {
        let values = self.values_at(&self.clamp(u));
        let model = self.evaluate(&mut problem.worker.borrow_mut(), &values, "").unwrap_or_default();
        let i = model.iter().zip(&self.targets).position(|(m, t)| !((m - t.value) / t.scale).powi(2).is_finite());
        let message = match i {
            Some(i) => {
                let t = &self.targets[i];
                format!(
                    "the residual of targets[{i}] (output \"{}\"), (model − value) / scale = ({:e} − {:e}) / {:e}, \
                     has a square that overflows",
                    t.output, model[i], t.value, t.scale
                )
            }
            None => "the cost ½ Σ r² overflows".into(),
        };
        ModelError::Invalid {
            path: self.path.clone(),
            location: format!("calibration point {}", self.describe(&values)),
            message: format!("{message}; give larger sigmas (or smaller weights), or a start nearer the targets"),
        }
    }

    /// Scaled coordinates clamped into their bounds.
    fn clamp(&self, u: &[f64]) -> Vec<f64> {
        self.fit
            .iter()
            .zip(u)
            .map(|(f, &u)| {
                let (lo, hi) = f.bounds_u();
                u.clamp(lo, hi)
            })
            .collect()
    }

    /// ∂rᵢ/∂uⱼ by central differences (one-sided at a bound, or next to a point the model
    /// cannot solve), step 1e-4 of the scaled range; `r0` are the residuals at `u`.
    fn jacobian(&self, w: &mut StudyWorker<'_, P>, u: &[f64], r0: &[f64]) -> Result<Vec<Vec<f64>>, ModelError> {
        let mut jac = vec![vec![0.0; u.len()]; self.targets.len()];
        for (j, f) in self.fit.iter().enumerate() {
            let (lo, hi) = f.bounds_u();
            let h = 1e-4 * (hi - lo);
            let (a, b) = ((u[j] - h).max(lo), (u[j] + h).min(hi));
            let at = |x: f64| {
                let mut v = self.values_at(u);
                v[j] = f.value_at(x);
                v
            };
            let ra = self.evaluate(w, &at(a), FIT_HINT).map(|m| self.residuals_of(&m));
            let rb = self.evaluate(w, &at(b), FIT_HINT).map(|m| self.residuals_of(&m));
            let (ra, a, rb, b) = match (ra, rb) {
                (Ok(ra), Ok(rb)) => (ra, a, rb, b),
                (Ok(ra), Err(_)) if a < u[j] => (ra, a, r0.to_vec(), u[j]),
                (Err(_), Ok(rb)) if b > u[j] => (r0.to_vec(), u[j], rb, b),
                (Err(e), _) | (_, Err(e)) => return Err(e),
            };
            for i in 0..self.targets.len() {
                jac[i][j] = (rb[i] - ra[i]) / (b - a);
            }
        }
        Ok(jac)
    }

    fn error(&self, message: String) -> ModelError {
        ModelError::Invalid {
            path: self.path.clone(),
            location: "fit".into(),
            message: format!(
                "the optimiser (Nelder–Mead) cannot continue: {message}; try another start or narrower bounds"
            ),
        }
    }
}

/// How to avoid a start where the model cannot be solved.
const START_HINT: &str =
    "this is the fit's start: choose another start (or narrower bounds) where the model can be solved";

/// How to avoid a first step of the optimiser where the model cannot be solved.
const STEP_HINT: &str = "the optimiser's first step from the start (a tenth of each range) reaches this point: choose \
                         another start, or narrower bounds inside which the model can be solved";

/// How to avoid a fit next to where the model cannot be solved.
const FIT_HINT: &str = "the fit ends next to where the model cannot be solved: narrow the bounds to where it can";

/// How to repair the model file's own values of the fitted parameters.
const MODEL_HINT: &str = "these are the model file's own values of the fitted parameters (with `fixed`), \
                          reported for comparison: fix the model file or `fixed`";

/// The default budget of Nelder–Mead model evaluations ([`CalibrationSpec::max_evaluations`]).
pub const DEFAULT_MAX_EVALUATIONS: u64 = 4000;

/// The smallest meaningful `max_evaluations` for `p` fitted parameters: Nelder–Mead runs
/// max_evaluations / 2 iterations and at least p + 1, so any smaller budget means the same.
pub fn min_evaluations(p: usize) -> u64 {
    2 * (p as u64 + 1)
}

/// The range of a target's residual scale, sigma or |value| / weight (SI): within it the
/// residual (model − value) / scale and its square neither overflow nor vanish for any output
/// of a realistic size (below 1e50 SI), so the cost keeps its meaning.
pub const RESIDUAL_SCALE_RANGE: (f64, f64) = (1e-100, 1e100);

/// The checks of a calibration file that need no model: per fitted parameter its scale, per
/// target the scale of its residual.
fn check_spec<O>(
    spec: &CalibrationSpec<O>,
    invalid: &dyn Fn(String, String) -> ModelError,
) -> Result<(Vec<Scale>, Vec<f64>), ModelError> {
    if spec.schema_version != 1 {
        return Err(invalid(
            "schema_version".into(),
            format!("version {} is not supported; use 1", spec.schema_version),
        ));
    }
    if spec.fit.is_empty() || spec.targets.is_empty() {
        return Err(invalid("fit".into(), "give at least one parameter in `fit` and one target".into()));
    }
    let min_evaluations = min_evaluations(spec.fit.len());
    if let Some(m) = spec.max_evaluations.filter(|&m| m < min_evaluations) {
        return Err(invalid(
            "max_evaluations".into(),
            format!(
                "{m} is too few for p = {p} fitted parameter(s): Nelder–Mead evaluates the p + 1 = {} points \
                     of its starting simplex and runs max_evaluations / 2 iterations, at least p + 1; give at \
                     least 2 (p + 1) = {min_evaluations} (or leave it out for the default {DEFAULT_MAX_EVALUATIONS})",
                spec.fit.len() + 1,
                p = spec.fit.len(),
            ),
        ));
    }
    for (k, (name, _)) in spec.fixed.iter().enumerate() {
        if spec.fixed[..k].iter().any(|(n, _)| n == name) {
            return Err(invalid(format!("fixed[{k}] (parameter \"{name}\")"), "set twice; list it once".into()));
        }
    }
    let mut scales = Vec::new();
    for (k, f) in spec.fit.iter().enumerate() {
        let loc = format!("fit[{k}] (parameter \"{}\")", f.param);
        if spec.fit[..k].iter().any(|g| g.param == f.param) {
            return Err(invalid(loc, "fitted twice; list it once".into()));
        }
        if spec.fixed.iter().any(|(n, _)| *n == f.param) {
            return Err(invalid(
                loc,
                "is also in `fixed`; a parameter is either fitted or held fixed: remove it from one".into(),
            ));
        }
        scales.push(check_fit(f).map_err(|m| invalid(loc, m))?);
    }
    let mut scale_of_residual = Vec::new();
    for (k, t) in spec.targets.iter().enumerate() {
        for (j, (name, v)) in t.at.iter().enumerate() {
            let loc = format!("targets[{k}].at (parameter \"{name}\")");
            if t.at[..j].iter().any(|(n, _)| n == name) {
                return Err(invalid(loc, "set twice in this target's conditions; list it once".into()));
            }
            if !v.is_finite() {
                return Err(invalid(loc, format!("{v} is not a finite number; give the condition's value (SI)")));
            }
        }
        let loc = format!("targets[{k}] (output \"{}\")", t.output);
        scale_of_residual.push(check_target(t).map_err(|m| invalid(loc, m))?);
    }
    Ok((scales, scale_of_residual))
}

/// The study that evaluates a calibration's outputs: every parameter a fit or a target sets is
/// one of its axes.
fn evaluating_study<P: Plugin>(
    spec: &CalibrationSpec<P::Output>,
    path: &str,
    dir: &Path,
    invalid: &dyn Fn(String, String) -> ModelError,
) -> Result<Study<P>, ModelError> {
    // Every parameter a fit or a target sets is an axis of the evaluating study (one value
    // each), so that its sweep solver knows what varies.
    let mut axes: Vec<(String, f64)> = spec.fit.iter().map(|f| (f.param.clone(), f.start)).collect();
    for t in &spec.targets {
        for (name, v) in &t.at {
            if !axes.iter().any(|(n, _)| n == name) {
                axes.push((name.clone(), *v));
            }
        }
    }
    let study_spec = StudySpec::<P::Output, P::Rule, P::Figure> {
        schema_version: 1,
        name: spec.name.clone(),
        description: spec.description.clone(),
        model: spec.model.clone(),
        fixed: spec.fixed.clone(),
        design: DesignSpec::Grid,
        vary: axes
            .iter()
            .map(|(n, v)| AxisSpec::Param { name: n.clone(), values: ValuesSpec::List(vec![*v]) })
            .collect(),
        max_points: None,
        outputs: spec.outputs.clone(),
        feasible: Vec::new(),
        figures: Vec::new(),
    };
    match Study::<P>::try_from_spec(study_spec, path, dir) {
        Ok(study) => Ok(study),
        Err(e) => {
            // An unknown name is reported by the study as one of its `vary[k]` axes: name the
            // calibration file's own item instead (the model loads again only on this path).
            if let Ok(model) = Model::load::<P>(dir.join(&spec.model), None) {
                check_names(spec, &model).map_err(|(location, message)| invalid(location, message))?;
            }
            Err(e)
        }
    }
}

/// The targets of `spec` for the evaluating `study` and the fitted parameters `fit`, under the
/// `fixed` overrides.
fn targets_of<P: Plugin>(
    spec: &CalibrationSpec<P::Output>,
    study: &Study<P>,
    fit: &[FitParam],
    fixed: &[(usize, f64)],
    scale_of_residual: Vec<f64>,
    invalid: &dyn Fn(String, String) -> ModelError,
) -> Result<Vec<Target>, ModelError> {
    let model = &study.model;
    let mut targets = Vec::new();
    for ((k, t), scale) in spec.targets.iter().enumerate().zip(scale_of_residual) {
        let loc = format!("targets[{k}] (output \"{}\")", t.output);
        let column = study.output(&t.output).ok_or_else(|| {
            let names: Vec<&str> = study.outputs.iter().map(|o| o.name.as_str()).collect();
            invalid(loc.clone(), format!("no output of that name; name one of: {}", names.join(", ")))
        })?;
        let conditions = model.overrides(&t.at)?;
        let mut overrides = fixed.to_vec();
        let mut fitted = Vec::new();
        for (k, f) in fit.iter().enumerate() {
            if !conditions.iter().any(|c| c.0 == f.index) {
                fitted.push((overrides.len(), k));
                overrides.push((f.index, f.start));
            }
        }
        overrides.extend(conditions);
        targets.push(Target {
            output: t.output.clone(),
            at: t.at.clone(),
            value: t.value,
            scale,
            has_sigma: t.sigma.is_some(),
            source: t.source.clone(),
            column,
            overrides,
            fitted,
        });
    }
    Ok(targets)
}

/// Checks a fit's start and bounds; its scale, or what is wrong and how to fix it.
fn check_fit(f: &FitSpec) -> Result<Scale, String> {
    for (field, v) in [("start", f.start), ("from", f.from), ("to", f.to)] {
        if !v.is_finite() {
            return Err(format!("{field} is {v}; give a finite number (SI)"));
        }
    }
    if f.from >= f.to || !(f.from..=f.to).contains(&f.start) {
        return Err(format!(
            "give finite bounds from < to with from <= start <= to (from {}, start {}, to {})",
            f.from, f.start, f.to
        ));
    }
    let scale = f.scale.unwrap_or(if f.from > 0.0 { Scale::Log } else { Scale::Linear });
    if scale == Scale::Log && f.from <= 0.0 {
        return Err("a Log scale needs from > 0; use scale: Linear".into());
    }
    // The optimiser moves in fractions of the range: its width must be a number.
    if scale == Scale::Linear && !(f.to - f.from).is_finite() {
        return Err(format!(
            "the range from {:e} to {:e} is too wide: its width to − from overflows to infinity; narrow it to the \
             values the parameter can take (or use scale: Log for a positive range)",
            f.from, f.to
        ));
    }
    Ok(scale)
}

/// Checks a target's value and its sigma or weight; the scale of its residual (SI), or what is
/// wrong and how to fix it.
fn check_target(t: &TargetSpec) -> Result<f64, String> {
    if !t.value.is_finite() {
        return Err(format!("value {} is not a finite number; give the value to reproduce (SI)", t.value));
    }
    let (lo, hi) = RESIDUAL_SCALE_RANGE;
    match (t.sigma, t.weight) {
        (Some(s), None) if s > 0.0 && s.is_finite() => {
            if (lo..=hi).contains(&s) {
                Ok(s)
            } else {
                Err(format!(
                    "sigma {s:e} is outside {lo:e} to {hi:e} (SI): the residual (model − value) / sigma would \
                     overflow or vanish; give the value's actual uncertainty, in SI units"
                ))
            }
        }
        (None, w) if t.value != 0.0 && w.is_none_or(|w| w > 0.0 && w.is_finite()) => {
            let scale = t.value.abs() / w.unwrap_or(1.0);
            if (lo..=hi).contains(&scale) {
                Ok(scale)
            } else {
                Err(format!(
                    "the residual scale |value| / weight = {scale:e} is outside {lo:e} to {hi:e} (SI): the \
                     weighted residual would overflow or vanish; give a weight between {:.3e} and {:.3e} (default 1), \
                     or a sigma",
                    t.value.abs() / hi,
                    t.value.abs() / lo
                ))
            }
        }
        _ => Err("give either sigma > 0 (SI) or, for a non-zero value, a weight > 0 (or neither)".into()),
    }
}

/// Checks that every fitted parameter and every target condition is one of the model's; else
/// the calibration file's item (location) and what to do.
fn check_names<O>(spec: &CalibrationSpec<O>, model: &Model) -> Result<(), (String, String)> {
    let params = model.parameters();
    let unknown = |name: &str, what: &str| {
        format!("unknown parameter `{name}`; the model defines: {}; {what} one of these", params.names().join(", "))
    };
    for (k, f) in spec.fit.iter().enumerate() {
        if params.index(&f.param).is_none() {
            return Err((format!("fit[{k}] (parameter \"{}\")", f.param), unknown(&f.param, "fit")));
        }
    }
    for (k, t) in spec.targets.iter().enumerate() {
        if let Some((name, _)) = t.at.iter().find(|(name, _)| params.index(name).is_none()) {
            return Err((format!("targets[{k}].at (parameter \"{name}\")"), unknown(name, "set")));
        }
    }
    Ok(())
}

fn half_sum_sq(r: &[f64]) -> f64 {
    0.5 * r.iter().map(|x| x * x).sum::<f64>()
}

/// The optimiser's view: ½ Σ r² at the clamped point, plus a steep penalty outside the bounds
/// (Nelder–Mead has none of its own), so that the minimum is always inside them.
struct Problem<'c, P: Plugin> {
    cal: &'c Calibration<P>,
    worker: RefCell<StudyWorker<'c, P>>,
    /// Model evaluations so far.
    count: RefCell<u64>,
    /// The starting simplex's points and costs, evaluated before Nelder–Mead asks for them.
    pending: RefCell<VecDeque<(Vec<f64>, f64)>>,
    /// Points the optimiser met where the model cannot be solved: how many, and the first.
    failures: RefCell<(u64, Option<String>)>,
}

impl<P: Plugin> Problem<'_, P> {
    /// The cost at `u` (one counted evaluation); an error names the point and ends with `hint`.
    fn evaluate(&self, u: &[f64], hint: &str) -> Result<f64, ModelError> {
        let cal = self.cal;
        let inside = cal.clamp(u);
        let outside: f64 = cal
            .fit
            .iter()
            .zip(u.iter().zip(&inside))
            .map(|(f, (a, b))| {
                let (lo, hi) = f.bounds_u();
                ((a - b) / (hi - lo)).powi(2)
            })
            .sum();
        let values = cal.values_at(&inside);
        *self.count.borrow_mut() += 1;
        let model = cal.evaluate(&mut self.worker.borrow_mut(), &values, hint)?;
        Ok(half_sum_sq(&cal.residuals_of(&model)) * (1.0 + 1e6 * outside) + 1e6 * outside)
    }
}

impl<P: Plugin> CostFunction for &Problem<'_, P> {
    type Param = Vec<f64>;
    type Output = f64;

    fn cost(&self, u: &Vec<f64>) -> Result<f64, argmin::core::Error> {
        let mut pending = self.pending.borrow_mut();
        if pending.front().is_some_and(|(v, _)| v == u) {
            return Ok(pending.pop_front().map_or(f64::INFINITY, |(_, c)| c));
        }
        drop(pending);
        // A point the model cannot solve (a mechanism, an invalid property) or whose cost is no
        // number is infinitely costly: Nelder–Mead moves away from it, as from any worse point.
        match self.evaluate(u, "") {
            Ok(cost) if cost.is_finite() => Ok(cost),
            Ok(_) => Ok(f64::INFINITY),
            Err(e) => {
                let mut failures = self.failures.borrow_mut();
                failures.0 += 1;
                if failures.1.is_none() {
                    failures.1 = Some(match e {
                        ModelError::Invalid { location, .. } => location,
                        other => other.to_string(),
                    });
                }
                Ok(f64::INFINITY)
            }
        }
    }
}

/// Standard errors, correlation matrix (when all are determined) and singular values.
type Uncertainty = (Vec<Option<f64>>, Option<Vec<Vec<f64>>>, Vec<f64>);

/// Standard errors (scaled coordinates), correlation and singular values from the Jacobian.
/// With stated sigmas the residuals are in units of their uncertainty (s² = 1); with weights
/// s² = 2·cost/(n − p) estimates their scale from the misfit (when n > p).
fn covariance(jac: &[Vec<f64>], cost: f64, n: usize, sigmas: bool) -> Uncertainty {
    let p = jac.first().map_or(0, Vec::len);
    let mut jtj = vec![vec![0.0; p]; p];
    for row in jac {
        for a in 0..p {
            for b in 0..p {
                jtj[a][b] += row[a] * row[b];
            }
        }
    }
    let (eig, vecs) = symmetric_eigen(jtj);
    let mut singular: Vec<f64> = eig.iter().map(|&l| l.max(0.0).sqrt()).collect();
    singular.sort_by(|a, b| b.total_cmp(a));
    let largest = singular.first().copied().unwrap_or(0.0);
    let s2 = if sigmas {
        1.0
    } else if n > p {
        2.0 * cost / (n - p) as f64
    } else {
        f64::NAN
    };
    // Cov = s² V diag(1/λ) Vᵀ, over the determined directions only; a parameter with weight in
    // an undetermined direction has no finite error.
    let determined: Vec<bool> = eig.iter().map(|&l| l.max(0.0).sqrt() > RANK_TOLERANCE * largest && l > 0.0).collect();
    let cov = |a: usize, b: usize| {
        (0..p).filter(|&k| determined[k]).map(|k| vecs[a][k] * vecs[b][k] / eig[k]).sum::<f64>() * s2
    };
    let undetermined = |a: usize| (0..p).any(|k| !determined[k] && vecs[a][k].abs() > 1e-6);
    let std: Vec<Option<f64>> =
        (0..p).map(|a| (!undetermined(a) && s2.is_finite()).then(|| cov(a, a).sqrt())).collect();
    let correlation = std
        .iter()
        .all(Option::is_some)
        .then(|| (0..p).map(|a| (0..p).map(|b| cov(a, b) / (cov(a, a) * cov(b, b)).sqrt()).collect()).collect());
    (std, correlation, singular)
}

/// Solves A x = b for a small symmetric positive definite A (by its eigen decomposition).
fn solve_symmetric(a: Vec<Vec<f64>>, b: &[f64]) -> Vec<f64> {
    let n = b.len();
    let (eig, v) = symmetric_eigen(a);
    let mut x = vec![0.0; n];
    for k in 0..n {
        if eig[k] > 0.0 {
            let c: f64 = (0..n).map(|i| v[i][k] * b[i]).sum::<f64>() / eig[k];
            for i in 0..n {
                x[i] += c * v[i][k];
            }
        }
    }
    x
}

/// Eigenvalues and eigenvectors (columns) of a small symmetric matrix, by cyclic Jacobi
/// rotations (exact to rounding for the few parameters a calibration fits).
fn symmetric_eigen(mut a: Vec<Vec<f64>>) -> (Vec<f64>, Vec<Vec<f64>>) {
    let n = a.len();
    let mut v: Vec<Vec<f64>> = (0..n).map(|i| (0..n).map(|j| f64::from(u8::from(i == j))).collect()).collect();
    for _sweep in 0..100 {
        let off: f64 = (0..n)
            .flat_map(|i| (0..n).filter(move |&j| j != i).map(move |j| (i, j)))
            .map(|(i, j)| a[i][j] * a[i][j])
            .sum();
        let diag: f64 = (0..n).map(|i| a[i][i] * a[i][i]).sum();
        if off <= 1e-30 * diag || off == 0.0 {
            break;
        }
        for p in 0..n {
            for q in p + 1..n {
                if a[p][q] == 0.0 {
                    continue;
                }
                let theta = (a[q][q] - a[p][p]) / (2.0 * a[p][q]);
                let t = theta.signum() / (theta.abs() + (theta * theta + 1.0).sqrt());
                let t = if theta == 0.0 { 1.0 } else { t };
                let c = 1.0 / (t * t + 1.0).sqrt();
                let s = t * c;
                for row in a.iter_mut() {
                    let (akp, akq) = (row[p], row[q]);
                    row[p] = c * akp - s * akq;
                    row[q] = s * akp + c * akq;
                }
                let (rp, rq) = (a[p].clone(), a[q].clone());
                for (k, (x, y)) in rp.iter().zip(&rq).enumerate() {
                    a[p][k] = c * x - s * y;
                    a[q][k] = s * x + c * y;
                }
                for row in v.iter_mut() {
                    let (vkp, vkq) = (row[p], row[q]);
                    row[p] = c * vkp - s * vkq;
                    row[q] = s * vkp + c * vkq;
                }
            }
        }
    }
    ((0..n).map(|i| a[i][i]).collect(), v)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn target(value: f64, sigma: Option<f64>, weight: Option<f64>) -> TargetSpec {
        TargetSpec { output: "y".into(), at: Vec::new(), value, sigma, weight, source: String::new() }
    }

    #[test]
    fn residual_scales_are_accepted_exactly_within_the_documented_range() {
        let (lo, hi) = RESIDUAL_SCALE_RANGE;
        // The ends are in; just past them, or where 1/σ² overflows (1e-300, subnormals), out.
        for s in [lo, 1.0, hi] {
            assert_eq!(check_target(&target(2.0, Some(s), None)), Ok(s));
        }
        for s in [lo / 2.0, 2.0 * hi, 1e-300, 5e-324] {
            let err = check_target(&target(2.0, Some(s), None)).unwrap_err();
            assert!(err.contains("sigma") && err.contains("outside"), "{s:e}: {err}");
        }
        // With a weight the scale is |value| / weight: 2 / 1e308 is far below the range.
        assert_eq!(check_target(&target(-2.0, None, Some(4.0))), Ok(0.5));
        let err = check_target(&target(2.0, None, Some(1e308))).unwrap_err();
        assert!(err.contains("|value| / weight") && err.contains("give a weight"), "{err}");
    }

    #[test]
    fn a_linear_range_must_have_a_finite_width() {
        let fit = |from: f64, to: f64| FitSpec { param: "x".into(), start: 0.0, from, to, scale: Some(Scale::Linear) };
        assert_eq!(check_fit(&fit(-1e308, 1e307)), Ok(Scale::Linear));
        // −1.7e308 to 1.7e308: both finite, the width is not.
        let err = check_fit(&fit(-1.7e308, 1.7e308)).unwrap_err();
        assert!(err.contains("too wide"), "{err}");
        let err = check_fit(&FitSpec { start: f64::NAN, ..fit(-1.0, 1.0) }).unwrap_err();
        assert!(err.contains("start is NaN"), "{err}");
    }

    #[test]
    fn jacobi_eigen_of_a_known_matrix() {
        // [[2, 1], [1, 2]]: eigenvalues 1 and 3, eigenvectors (1, ∓1)/√2.
        let (mut e, v) = symmetric_eigen(vec![vec![2.0, 1.0], vec![1.0, 2.0]]);
        for k in 0..2 {
            let (x, y) = (v[0][k], v[1][k]);
            // A v = λ v, to rounding.
            assert!(((2.0 * x + y) - e[k] * x).abs() < 1e-14 && ((x + 2.0 * y) - e[k] * y).abs() < 1e-14);
        }
        e.sort_by(f64::total_cmp);
        assert!((e[0] - 1.0).abs() < 1e-14 && (e[1] - 3.0).abs() < 1e-14, "{e:?}");
    }

    #[test]
    fn a_rank_deficient_jacobian_leaves_the_dependent_parameters_undetermined() {
        // r depends on u0 + u1 only: neither is determined, their sum is.
        let jac = vec![vec![1.0, 1.0], vec![2.0, 2.0]];
        let (std, corr, sv) = covariance(&jac, 0.0, 2, true);
        assert_eq!(std, vec![None, None]);
        assert!(corr.is_none() && sv[1] < 1e-12 * sv[0]);
        // A full-rank linear model: Cov = (JᵀJ)⁻¹ = diag(1/5, 1/2) for J = [[1, 0], [2, 0], [0, 1], [0, 1]].
        let jac = vec![vec![1.0, 0.0], vec![2.0, 0.0], vec![0.0, 1.0], vec![0.0, 1.0]];
        let (std, corr, _) = covariance(&jac, 0.0, 4, true);
        assert!((std[0].unwrap() - 0.2f64.sqrt()).abs() < 1e-14 && (std[1].unwrap() - 0.5f64.sqrt()).abs() < 1e-14);
        assert!(corr.unwrap()[0][1].abs() < 1e-14);
    }
}
