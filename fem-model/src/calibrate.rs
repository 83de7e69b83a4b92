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
use std::path::Path;

use argmin::core::{CostFunction, Executor, State as _};
use argmin::solver::neldermead::NelderMead;
use serde::{Deserialize, Serialize};

use crate::error::ModelError;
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
    /// Budget of model evaluations (one solve per target each) for the optimiser (default
    /// 4000; it stops after max_evaluations / 2 iterations).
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
    /// Default `Log` when `from` > 0, else `Linear`.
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
    /// Its uncertainty (SI, > 0); without it the misfit is relative, times `weight`.
    #[serde(default)]
    pub sigma: Option<f64>,
    /// Weight of the relative misfit (default 1), when there is no `sigma`.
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
    /// Most model evaluations.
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
        if spec.schema_version != 1 {
            return Err(invalid(
                "schema_version".into(),
                format!("version {} is not supported; use 1", spec.schema_version),
            ));
        }
        if spec.fit.is_empty() || spec.targets.is_empty() {
            return Err(invalid("fit".into(), "give at least one parameter in `fit` and one target".into()));
        }
        for (k, f) in spec.fit.iter().enumerate() {
            if spec.fit[..k].iter().any(|g| g.param == f.param) {
                return Err(invalid(
                    format!("fit[{k}] (parameter \"{}\")", f.param),
                    "fitted twice; list it once".into(),
                ));
            }
        }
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
            outputs: spec.outputs,
            feasible: Vec::new(),
            figures: Vec::new(),
        };
        let study = Study::<P>::try_from_spec(study_spec, path, dir)?;
        let model = &study.model;
        let fixed = model.overrides(&spec.fixed)?;
        let base = model.evaluate(&fixed)?;
        let mut fit = Vec::new();
        for (k, f) in spec.fit.iter().enumerate() {
            let loc = format!("fit[{k}] (parameter \"{}\")", f.param);
            let index =
                model.overrides(&[(f.param.clone(), 0.0)]).map_err(|e| invalid(loc.clone(), e.to_string()))?[0].0;
            let scale = f.scale.unwrap_or(if f.from > 0.0 { Scale::Log } else { Scale::Linear });
            let ordered = f.from.is_finite() && f.to.is_finite() && f.from < f.to;
            if !ordered || !(f.from..=f.to).contains(&f.start) {
                return Err(invalid(
                    loc,
                    format!(
                        "give finite bounds from < to with from <= start <= to (from {}, start {}, to {})",
                        f.from, f.start, f.to
                    ),
                ));
            }
            if scale == Scale::Log && f.from <= 0.0 {
                return Err(invalid(loc, "a Log scale needs from > 0; use scale: Linear".into()));
            }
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
        let mut targets = Vec::new();
        for (k, t) in spec.targets.iter().enumerate() {
            let loc = format!("targets[{k}] (output \"{}\")", t.output);
            let column = study.output(&t.output).ok_or_else(|| {
                let names: Vec<&str> = study.outputs.iter().map(|o| o.name.as_str()).collect();
                invalid(loc.clone(), format!("no output of that name; name one of: {}", names.join(", ")))
            })?;
            let scale = match (t.sigma, t.weight) {
                (Some(s), None) if s > 0.0 && s.is_finite() => s,
                (None, w) if t.value != 0.0 && t.value.is_finite() && w.is_none_or(|w| w > 0.0 && w.is_finite()) => {
                    t.value.abs() / w.unwrap_or(1.0)
                }
                _ => {
                    return Err(invalid(
                        loc,
                        "give either sigma > 0 (SI) or, for a non-zero value, a weight > 0 (or neither)".into(),
                    ));
                }
            };
            if !t.value.is_finite() {
                return Err(invalid(loc, format!("value {} is not a finite number", t.value)));
            }
            if let Some((name, v)) = t.at.iter().find(|(_, v)| !v.is_finite()) {
                return Err(invalid(loc, format!("at: {name} = {v} is not a finite number")));
            }
            let conditions = model.overrides(&t.at).map_err(|e| invalid(loc.clone(), e.to_string()))?;
            let mut overrides = fixed.clone();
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
        Ok(Calibration {
            name: spec.name,
            description: spec.description,
            path: path.into(),
            fit,
            targets,
            max_evaluations: spec.max_evaluations.unwrap_or(4000).max(1),
            study,
        })
    }

    /// The outputs at every target with the fitted parameters at `values` (SI).
    pub fn model_values(&self, values: &[f64]) -> Result<Vec<f64>, ModelError> {
        let mut w = self.study.worker()?;
        self.evaluate(&mut w, values)
    }

    fn evaluate(&self, w: &mut StudyWorker<'_, P>, values: &[f64]) -> Result<Vec<f64>, ModelError> {
        let mut out = Vec::with_capacity(self.targets.len());
        for t in &self.targets {
            let mut overrides = t.overrides.clone();
            for &(slot, k) in &t.fitted {
                overrides[slot].1 = values[k];
            }
            let point = GridPoint { vars: Vec::new(), overrides };
            out.push(self.study.solve_at(w, point)?[t.column]);
        }
        Ok(out)
    }

    fn residuals_of(&self, model: &[f64]) -> Vec<f64> {
        self.targets.iter().zip(model).map(|(t, m)| (m - t.value) / t.scale).collect()
    }

    /// Runs the fit.
    pub fn run(&self) -> Result<Fitted, ModelError> {
        let problem = Problem {
            cal: self,
            worker: RefCell::new(self.study.worker()?),
            error: RefCell::new(None),
            count: RefCell::new(0),
        };
        let p = self.fit.len();
        let start: Vec<f64> = self.fit.iter().map(|f| f.coordinate(f.start)).collect();
        // Nelder–Mead can stall in a curved valley: restart from the best point with a fresh
        // simplex (a tenth of the last step) until a restart no longer improves the cost.
        let (mut best_u, mut best_cost, mut iterations, mut stopped) = (start.clone(), f64::INFINITY, 0, String::new());
        let mut step = 0.1;
        for _restart in 0..MAX_RESTARTS {
            let budget = self.max_evaluations.saturating_sub(*problem.count.borrow());
            if budget == 0 {
                break;
            }
            let solver = NelderMead::new(self.simplex(&best_u, step))
                .with_sd_tolerance(1e-9)
                .map_err(|e| self.error(e.to_string()))?;
            // An iteration costs one to p + 2 evaluations; most take one or two.
            let iters = (budget / 2).max(p as u64 + 1);
            let result = Executor::new(&problem, solver).configure(|s| s.max_iters(iters)).run();
            if let Some(e) = problem.error.borrow_mut().take() {
                return Err(e);
            }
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
        let mut w = problem.worker.borrow_mut();
        let (u, polish, why) = self.polish(&mut w, self.clamp(&best_u))?;
        let stopped = format!("Nelder–Mead: {stopped}; then {polish} Levenberg–Marquardt steps: {why}");
        drop(w);
        let values: Vec<f64> = self.fit.iter().zip(&u).map(|(f, &u)| f.value_at(u)).collect();
        let mut w = problem.worker.borrow_mut();
        let model = self.evaluate(&mut w, &values)?;
        let residuals = self.residuals_of(&model);
        let cost = half_sum_sq(&residuals);
        let starts: Vec<f64> = self.fit.iter().map(|f| f.start).collect();
        let start_cost = half_sum_sq(&self.residuals_of(&self.evaluate(&mut w, &starts)?));
        let shipped: Vec<f64> = self.fit.iter().map(|f| f.model_value).collect();
        let model_cost = half_sum_sq(&self.residuals_of(&self.evaluate(&mut w, &shipped)?));
        let jac = self.jacobian(&mut w, &u)?;
        let (std_u, correlation, singular_values) =
            covariance(&jac, cost, self.targets.len(), self.targets.iter().all(|t| t.has_sigma));
        let std_errors =
            self.fit.iter().zip(&values).zip(&std_u).map(|((f, &x), s)| s.map(|s| f.dx_du(x).abs() * s)).collect();
        let at_bound = self
            .fit
            .iter()
            .zip(&u)
            .map(|(f, &u)| {
                let (lo, hi) = f.bounds_u();
                (u - lo).abs() < 1e-6 * (hi - lo) || (hi - u).abs() < 1e-6 * (hi - lo)
            })
            .collect();
        let evaluations = *problem.count.borrow();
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

    /// Levenberg–Marquardt steps from `u` (bounded by clamping), to converge where
    /// Nelder–Mead creeps along a valley: least squares converge quadratically near a
    /// minimum with a small residual. Returns the point and the steps taken.
    fn polish(&self, w: &mut StudyWorker<'_, P>, mut u: Vec<f64>) -> Result<(Vec<f64>, u64, &'static str), ModelError> {
        let at = |u: &[f64]| -> Vec<f64> { self.fit.iter().zip(u).map(|(f, &u)| f.value_at(u)).collect() };
        let mut r = self.residuals_of(&self.evaluate(w, &at(&u))?);
        let mut cost = half_sum_sq(&r);
        let (mut mu, mut steps) = (1e-3, 0);
        while steps < MAX_POLISH_STEPS {
            steps += 1;
            let jac = self.jacobian(w, &u)?;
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
            let mut accepted = false;
            while mu < 1e12 {
                let mut damped = a.clone();
                for i in 0..p {
                    damped[i][i] += mu * a[i][i].max(1e-300);
                }
                let step = solve_symmetric(damped, &g);
                let trial = self.clamp(&u.iter().zip(&step).map(|(x, d)| x + d).collect::<Vec<_>>());
                let tr = self.residuals_of(&self.evaluate(w, &at(&trial))?);
                let tc = half_sum_sq(&tr);
                if tc < cost {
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

    /// A simplex at `u`: the point and one step of `step` (of each range) along each axis,
    /// inward at a bound.
    fn simplex(&self, u: &[f64], step: f64) -> Vec<Vec<f64>> {
        let mut simplex = vec![u.to_vec()];
        for k in 0..u.len() {
            let mut v = u.to_vec();
            v[k] = if v[k] + step <= 1.0 { v[k] + step } else { v[k] - step };
            simplex.push(v);
        }
        simplex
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

    /// ∂rᵢ/∂uⱼ by central differences (one-sided at a bound), step 1e-4 of the scaled range.
    fn jacobian(&self, w: &mut StudyWorker<'_, P>, u: &[f64]) -> Result<Vec<Vec<f64>>, ModelError> {
        let mut jac = vec![vec![0.0; u.len()]; self.targets.len()];
        for (j, f) in self.fit.iter().enumerate() {
            let (lo, hi) = f.bounds_u();
            let h = 1e-4 * (hi - lo);
            let (a, b) = ((u[j] - h).max(lo), (u[j] + h).min(hi));
            let at = |x: f64| {
                let mut v: Vec<f64> = self.fit.iter().zip(u).map(|(f, &u)| f.value_at(u)).collect();
                v[j] = f.value_at(x);
                v
            };
            let ra = self.residuals_of(&self.evaluate(w, &at(a))?);
            let rb = self.residuals_of(&self.evaluate(w, &at(b))?);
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
            message: format!("the optimiser failed: {message}"),
        }
    }
}

fn half_sum_sq(r: &[f64]) -> f64 {
    0.5 * r.iter().map(|x| x * x).sum::<f64>()
}

/// The optimiser's view: ½ Σ r² at the clamped point, plus a steep penalty outside the bounds
/// (Nelder–Mead has none of its own), so that the minimum is always inside them.
struct Problem<'c, P: Plugin> {
    cal: &'c Calibration<P>,
    worker: RefCell<StudyWorker<'c, P>>,
    error: RefCell<Option<ModelError>>,
    count: RefCell<u64>,
}

impl<P: Plugin> CostFunction for &Problem<'_, P> {
    type Param = Vec<f64>;
    type Output = f64;

    fn cost(&self, u: &Vec<f64>) -> Result<f64, argmin::core::Error> {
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
        let values: Vec<f64> = cal.fit.iter().zip(&inside).map(|(f, &u)| f.value_at(u)).collect();
        *self.count.borrow_mut() += 1;
        match cal.evaluate(&mut self.worker.borrow_mut(), &values) {
            Ok(model) => Ok(half_sum_sq(&cal.residuals_of(&model)) * (1.0 + 1e6 * outside) + 1e6 * outside),
            Err(e) => {
                // A point the model cannot solve (a mechanism, say) ends the fit with its error.
                let message = e.to_string();
                *self.error.borrow_mut() = Some(e);
                Err(argmin::core::Error::msg(message))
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
