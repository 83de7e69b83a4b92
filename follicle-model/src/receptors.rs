//! Mechanoreceptor responses from transient results (the paper's Fig 9B: a time series r(x, t)
//! mapped to the responses of each receptor type, shown as peri-stimulus time histograms).
//!
//! A receptor is a location, a mechanical signal taken there and a transduction:
//!
//! - **signal** s(t), SI: the relative displacement r(x) = u − f at a depth seen from one side
//!   of the whisker (`R(at, side)`: s = side · r, positive when the whisker moves toward that
//!   side, i.e. compresses the tissue there), a DOF's value (`Dof`) or a spring's tension
//!   (`SpringForce`), each optionally as its rate ds/dt (`rate: true`);
//! - **adapting filter**: y = s − A · LP_τ\[s\], with LP_τ a first-order low-pass of time constant
//!   τ (s) and A ∈ [0, 1] the adapting fraction: A = 0 does not adapt, A = 1 responds to change
//!   only (in the hold, y decays to 0 with τ);
//! - **rectification** of y: `Positive` (compression only, as Merkel cells [the paper, refs
//!   54–57]), `Negative`, `Full` (|y|, direction-insensitive) or `Linear` (no rectification;
//!   negative drive only lowers the rate);
//! - **gain and saturation**: rate = spontaneous + max_rate · tanh(gain · y⁺ / max_rate), clamped
//!   at 0, in Hz (gain in Hz per SI unit of the signal);
//! - optionally **Poisson spike trains** (inhomogeneous, a Bernoulli draw per time step with a
//!   fixed seed) binned into PSTHs.
//!
//! The model file declares the receptor types in a `receptors` section with the stimulus
//! conditions (parameter sets, e.g. each direction of deflection); `follicle receptors` runs a
//! transient per condition and writes rates, PSTHs and figures. Nothing here knows about
//! Merkel cells: the shipped types are data (`models/luo2021-receptors.ron`).

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use fem_core::{Dof, DofKind, Integrator};
use fem_model::dynamics::{Transient, TransientSettings};
use fem_model::expr::Expr;
use fem_model::plot::{Figure as _, LineFigure, PALETTE, Series};
use fem_model::spec::ValueSpec;
use fem_model::{AnyElement, Model, ModelError};
use serde::{Deserialize, Serialize};

use crate::probe::FollicleProbe;

/// The `receptors` section of a model file.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, rename = "Receptors")]
pub struct ReceptorsSpec {
    /// Stimulus conditions, each a set of parameter overrides (e.g. the direction of deflection).
    pub conditions: Vec<ConditionSpec>,
    /// PSTH bin width, in s.
    pub psth_bin: f64,
    /// Poisson spike trains (None: PSTHs are the bin-averaged rates).
    #[serde(default)]
    pub spikes: Option<SpikesSpec>,
    /// The receptor types.
    pub types: Vec<ReceptorSpec>,
}

/// One stimulus condition.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, rename = "Condition")]
pub struct ConditionSpec {
    /// Name (figure legends and CSV columns).
    pub name: String,
    /// Parameter overrides (name, value in the parameter's unit), applied after `--set`.
    #[serde(default)]
    pub set: Vec<(String, f64)>,
}

/// Poisson spike-train settings.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, rename = "Spikes")]
pub struct SpikesSpec {
    /// Trials per condition (the PSTH averages them).
    pub trials: usize,
    /// Seed of the random number generator (the same seed gives the same spikes).
    pub seed: u64,
}

/// The mechanical signal of a receptor.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub enum SignalSpec {
    /// side · r(at), in m: r = u − f at depth `at` (m, an expression), seen from the side
    /// `side` (+1: the +y side of the whisker, −1: the −y side).
    R {
        /// Depth from the follicle base, in m.
        at: ValueSpec,
        /// +1 or −1.
        side: f64,
    },
    /// sign · u of a DOF (m or rad).
    Dof {
        /// Node name.
        node: String,
        /// DOF kind.
        dof: DofKind,
        /// Multiplier (+1 or −1).
        #[serde(default = "one")]
        sign: f64,
    },
    /// sign · the tension k (u_to − u_from) of a spring, in N.
    SpringForce {
        /// Spring element name.
        spring: String,
        /// Multiplier (+1: tension, −1: compression positive).
        #[serde(default = "one")]
        sign: f64,
    },
}

fn one() -> f64 {
    1.0
}

/// How the filtered drive y is rectified.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Serialize)]
pub enum Rectify {
    /// max(y, 0): responds to positive drive only (compression, for an `R` signal).
    Positive,
    /// max(−y, 0).
    Negative,
    /// |y|: either sign.
    Full,
    /// y itself (negative drive lowers the spontaneous rate).
    Linear,
}

/// One receptor type.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, rename = "Receptor")]
pub struct ReceptorSpec {
    /// Name, e.g. "RS-Merkel".
    pub name: String,
    /// The signal.
    pub signal: SignalSpec,
    /// Use ds/dt instead of s (the signal's unit per s).
    #[serde(default)]
    pub rate: bool,
    /// Adapting fraction A ∈ [0, 1].
    pub adaptation: f64,
    /// Adaptation time constant τ, in s (> 0).
    pub tau_adapt: f64,
    /// Rectification.
    pub rectify: Rectify,
    /// Gain, in Hz per SI unit of the signal (Hz/m for `R`, Hz/N for `SpringForce`; per s more
    /// with `rate: true`).
    pub gain: f64,
    /// Saturation: the largest rate above the spontaneous one, in Hz (> 0).
    pub max_rate: f64,
    /// Spontaneous rate, in Hz (≥ 0).
    #[serde(default)]
    pub spontaneous: f64,
    /// Where the values come from (assumptions labelled as such).
    pub source: String,
}

/// A receptor's signal, resolved against the model.
#[derive(Debug, Clone, PartialEq)]
pub enum Signal {
    /// side · r at a depth (an expression over the parameters), in m.
    R {
        /// Depth, in m.
        at: Expr,
        /// ±1.
        side: f64,
    },
    /// sign · u[equation index].
    Dof {
        /// Equation index.
        index: usize,
        /// Multiplier.
        sign: f64,
    },
    /// sign · tension of element #element.
    SpringForce {
        /// Element index in file order.
        element: usize,
        /// Multiplier.
        sign: f64,
    },
}

/// The transduction of one receptor type (everything but the signal), SI.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Transduction {
    /// Use ds/dt.
    pub rate: bool,
    /// Adapting fraction A.
    pub adaptation: f64,
    /// τ, in s.
    pub tau_adapt: f64,
    /// Rectification.
    pub rectify: Rectify,
    /// Hz per signal unit.
    pub gain: f64,
    /// Hz.
    pub max_rate: f64,
    /// Hz.
    pub spontaneous: f64,
}

/// A receptor type, resolved.
#[derive(Debug, Clone, PartialEq)]
pub struct ReceptorDef {
    /// Name.
    pub name: String,
    /// Signal.
    pub signal: Signal,
    /// Transduction.
    pub transduction: Transduction,
    /// Source text.
    pub source: String,
}

/// The resolved `receptors` section (attached to the model).
#[derive(Debug, Clone, PartialEq)]
pub struct Receptors {
    /// Conditions (name, overrides by parameter index).
    pub conditions: Vec<(String, Vec<(usize, f64)>)>,
    /// PSTH bin, s.
    pub psth_bin: f64,
    /// Spike settings.
    pub spikes: Option<SpikesSpec>,
    /// Types.
    pub types: Vec<ReceptorDef>,
}

/// Most PSTH bins of a run (t_end / psth_bin): the PSTHs, `psth.csv` and the figures are sized
/// by it.
pub const MAX_PSTH_BINS: usize = 100_000;

/// Most Poisson trials per condition (`spikes.trials`).
pub const MAX_TRIALS: usize = 100_000;

/// Most Bernoulli draws of one run: trials × time steps × receptor types × conditions (about a
/// second per 10⁸ on one core).
pub const MAX_SPIKE_DRAWS: f64 = 1e9;

/// Resolves `spec` against `model` (names, expressions and value ranges checked, errors located).
pub fn resolve(model: &Model, spec: &ReceptorsSpec) -> Result<Receptors, ModelError> {
    let bad = |loc: String, m: String| model.invalid(loc, m);
    if !(spec.psth_bin > 0.0 && spec.psth_bin.is_finite()) {
        return Err(bad("receptors field psth_bin".into(), format!("{} s must be positive and finite", spec.psth_bin)));
    }
    if let Some(s) = spec.spikes {
        if s.trials == 0 {
            return Err(bad("receptors field spikes".into(), "give at least one trial".into()));
        }
        if s.trials > MAX_TRIALS {
            return Err(bad(
                "receptors field spikes.trials".into(),
                format!(
                    "{} trials are more than the {MAX_TRIALS} allowed per condition; use at most {MAX_TRIALS} \
                     trials (the PSTH's noise falls as 1/√trials)",
                    s.trials
                ),
            ));
        }
    }
    if spec.conditions.is_empty() {
        return Err(bad("receptors field conditions".into(), "give at least one condition".into()));
    }
    let mut conditions = Vec::new();
    for (k, c) in spec.conditions.iter().enumerate() {
        if let Some(j) = spec.conditions[..k].iter().position(|o| column(&o.name) == column(&c.name)) {
            return Err(bad(
                format!("receptors condition #{} \"{}\"", k + 1, c.name),
                format!(
                    "the name is the same as condition #{} \"{}\" in CSV columns (`{}`); give each condition a \
                     distinct name",
                    j + 1,
                    spec.conditions[j].name,
                    column(&c.name)
                ),
            ));
        }
        let o = model
            .overrides(&c.set)
            .map_err(|e| bad(format!("receptors condition #{} \"{}\"", k + 1, c.name), e.to_string()))?;
        conditions.push((c.name.clone(), o));
    }
    let mut types = Vec::new();
    for (k, r) in spec.types.iter().enumerate() {
        let loc = format!("receptors type #{} \"{}\"", k + 1, r.name);
        if let Some(j) = spec.types[..k].iter().position(|o| column(&o.name) == column(&r.name)) {
            return Err(bad(
                loc,
                format!(
                    "the name is the same as type #{} \"{}\" in CSV columns and figure files (`{}`); give each \
                     receptor type a distinct name",
                    j + 1,
                    spec.types[j].name,
                    column(&r.name)
                ),
            ));
        }
        let signal = match &r.signal {
            SignalSpec::R { at, side } => {
                let Some(f) = crate::sections::follicle(model) else {
                    return Err(bad(loc, "an `R` signal needs a `follicle` section".into()));
                };
                if side.abs() != 1.0 {
                    return Err(bad(format!("{loc} field side"), format!("{side}: use +1 or -1")));
                }
                let at = model.compile(at, &format!("{loc} field at"))?;
                let base = model.evaluate(&[])?;
                let xs = model.node_positions(&base)?;
                let span = (xs[f.whisker[0].0], xs[f.whisker[f.whisker.len() - 1].0]);
                check_depth(at.eval(&base), span).map_err(|m| bad(format!("{loc} field at"), m))?;
                Signal::R { at, side: *side }
            }
            SignalSpec::Dof { node, dof, sign } => {
                let n = model.node(node, &format!("{loc} field node"))?;
                let index = model
                    .dof_map()
                    .index(Dof::new(n, *dof))
                    .ok_or_else(|| bad(format!("{loc} field dof"), format!("node \"{node}\" has no {dof} DOF")))?;
                Signal::Dof { index, sign: *sign }
            }
            SignalSpec::SpringForce { spring, sign } => {
                let element = model
                    .elements()
                    .iter()
                    .position(|e| &e.name == spring && e.is_spring())
                    .ok_or_else(|| bad(format!("{loc} field spring"), format!("no spring named \"{spring}\"")))?;
                Signal::SpringForce { element, sign: *sign }
            }
        };
        let t = Transduction {
            rate: r.rate,
            adaptation: r.adaptation,
            tau_adapt: r.tau_adapt,
            rectify: r.rectify,
            gain: r.gain,
            max_rate: r.max_rate,
            spontaneous: r.spontaneous,
        };
        if !(0.0..=1.0).contains(&t.adaptation) {
            return Err(bad(format!("{loc} field adaptation"), format!("{}: use 0 ≤ A ≤ 1", t.adaptation)));
        }
        for (v, what) in [(t.tau_adapt, "tau_adapt"), (t.max_rate, "max_rate")] {
            if !(v > 0.0 && v.is_finite()) {
                return Err(bad(format!("{loc} field {what}"), format!("{v} must be positive and finite")));
            }
        }
        if !(t.gain.is_finite() && t.spontaneous >= 0.0 && t.spontaneous.is_finite()) {
            return Err(bad(loc, "gain must be finite and spontaneous ≥ 0".into()));
        }
        types.push(ReceptorDef { name: r.name.clone(), signal, transduction: t, source: r.source.clone() });
    }
    Ok(Receptors { conditions, psth_bin: spec.psth_bin, spikes: spec.spikes, types })
}

/// A receptor depth `x` (m) must be finite and on the whisker chain `span` (m, base to entrance).
fn check_depth(x: f64, span: (f64, f64)) -> Result<(), String> {
    if !x.is_finite() {
        return Err(format!("the depth evaluates to {x} m; give a finite depth inside the follicle"));
    }
    if x < span.0 || x > span.1 {
        return Err(format!(
            "depth {x} m lies outside the follicle's whisker chain [{} m, {} m]; give a depth inside it",
            span.0, span.1
        ));
    }
    Ok(())
}

/// Refuses a run of `rec` with `settings` whose PSTHs or spike trains would be too large
/// ([`MAX_PSTH_BINS`], [`MAX_SPIKE_DRAWS`]), before anything is allocated.
pub fn check_run(model: &Model, rec: &Receptors, settings: TransientSettings) -> Result<(), ModelError> {
    let (t_end, dt) = (settings.t_end, settings.dt);
    // A bad --t-end or --dt is the transient's to report.
    if !(t_end > 0.0 && t_end.is_finite() && dt > 0.0 && dt.is_finite()) {
        return Ok(());
    }
    let bins = (t_end / rec.psth_bin).ceil();
    if bins > MAX_PSTH_BINS as f64 {
        return Err(model.invalid(
            "receptors field psth_bin".into(),
            format!(
                "{:e} s gives {} PSTH bins over --t-end {t_end} s, more than the {MAX_PSTH_BINS} allowed; use \
                 psth_bin ≥ {:e} s or a shorter --t-end",
                rec.psth_bin,
                if bins < 1e15 { format!("{bins}") } else { format!("{bins:.3e}") },
                t_end / MAX_PSTH_BINS as f64
            ),
        ));
    }
    if let Some(sp) = rec.spikes {
        let steps = (t_end / dt).ceil() + 1.0;
        let draws = sp.trials as f64 * steps * rec.types.len() as f64 * rec.conditions.len() as f64;
        if draws > MAX_SPIKE_DRAWS {
            return Err(model.invalid(
                "receptors field spikes.trials".into(),
                format!(
                    "{} trials × {steps} time steps × {} types × {} conditions = {draws:.3e} random draws, more than \
                     the {MAX_SPIKE_DRAWS:e} allowed per run; use fewer trials, a larger --dt or a shorter --t-end",
                    sp.trials,
                    rec.types.len(),
                    rec.conditions.len()
                ),
            ));
        }
    }
    Ok(())
}

/// The receptors of `model`, if it has the section.
pub fn receptors(model: &Model) -> Option<&Receptors> {
    model.extension::<crate::sections::Follicles>()?.receptors.as_ref()
}

/// Evaluates receptor signals for any displacement vector of one instance.
pub struct SignalProbe {
    probe: Option<FollicleProbe>,
    /// Per type: how to read it.
    reads: Vec<Read>,
}

enum Read {
    R { x: f64, side: f64 },
    Dof { index: usize, sign: f64 },
    Spring { a: usize, b: usize, k: f64, sign: f64 },
}

impl SignalProbe {
    /// The signals of `types` at `instance` of `model`.
    pub fn try_new(model: &Model, instance: &fem_model::Instance, types: &[ReceptorDef]) -> Result<Self, ModelError> {
        let probe = match crate::sections::follicle(model) {
            Some(_) => Some(FollicleProbe::try_new(model, instance)?),
            None => None,
        };
        let map = model.dof_map();
        if let Some(p) = &probe {
            for (k, t) in types.iter().enumerate() {
                if let Signal::R { at, .. } = &t.signal {
                    check_depth(at.eval(&instance.parameters), p.span())
                        .map_err(|m| model.invalid(format!("receptors type #{} \"{}\" field at", k + 1, t.name), m))?;
                }
            }
        }
        let reads = types
            .iter()
            .map(|t| match &t.signal {
                Signal::R { at, side } => Read::R { x: at.eval(&instance.parameters), side: *side },
                Signal::Dof { index, sign } => Read::Dof { index: *index, sign: *sign },
                Signal::SpringForce { element, sign } => match &instance.elements[*element] {
                    AnyElement::Spring(s) => {
                        let d = fem_core::Element::dofs(s);
                        Read::Spring {
                            a: map.index(d[0]).expect("numbered"),
                            b: map.index(d[1]).expect("numbered"),
                            k: s.stiffness,
                            sign: *sign,
                        }
                    }
                    _ => unreachable!("resolved as a spring"),
                },
            })
            .collect();
        Ok(Self { probe, reads })
    }

    /// The signal of each type for displacements `u` (SI), into `out`.
    pub fn values_into(&self, u: &[f64], out: &mut Vec<f64>) {
        out.clear();
        out.extend(self.reads.iter().map(|r| match *r {
            Read::R { x, side } => side * self.probe.as_ref().and_then(|p| p.r(u, x)).unwrap_or(f64::NAN),
            Read::Dof { index, sign } => sign * u[index],
            Read::Spring { a, b, k, sign } => sign * k * (u[b] - u[a]),
        }));
    }
}

/// The static nonlinearity: rate (Hz) for drive y (signal units).
pub fn rate_of_drive(t: &Transduction, y: f64) -> f64 {
    let y = match t.rectify {
        Rectify::Positive => y.max(0.0),
        Rectify::Negative => (-y).max(0.0),
        Rectify::Full => y.abs(),
        Rectify::Linear => y,
    };
    (t.spontaneous + t.max_rate * (t.gain * y / t.max_rate).tanh()).max(0.0)
}

/// Firing rates (Hz) of a receptor for a signal sampled every `dt` s from rest (s = 0 before
/// t = 0): derivative by backward differences (if `rate`), the low-pass by its exact update for
/// a signal linear over each step, then the nonlinearity.
pub fn rates(t: &Transduction, dt: f64, signal: &[f64]) -> Vec<f64> {
    let alpha = (-dt / t.tau_adapt).exp();
    // Exact update of τ da/dt = x − a for an input linear over the step (from x to x'):
    // a' = α a + w_new x' + w_old x, α = e^(−dt/τ), so that the filter has no step-size bias.
    let w_new = 1.0 - (t.tau_adapt / dt) * (1.0 - alpha);
    let w_old = (t.tau_adapt / dt) * (1.0 - alpha) - alpha;
    let (mut prev, mut lp) = (0.0, 0.0);
    let mut prev_in = 0.0;
    signal
        .iter()
        .map(|&s| {
            let x = if t.rate { (s - prev) / dt } else { s };
            prev = s;
            lp = alpha * lp + w_old * prev_in + w_new * x;
            prev_in = x;
            rate_of_drive(t, x - t.adaptation * lp)
        })
        .collect()
}

/// A SplitMix64 generator (a fixed, documented algorithm: the same seed gives the same spikes on
/// every platform).
#[derive(Debug, Clone)]
pub struct SplitMix64(u64);

impl SplitMix64 {
    /// A generator with `seed`.
    pub fn new(seed: u64) -> Self {
        Self(seed)
    }
    /// A uniform number in [0, 1).
    pub fn uniform(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        (z >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// Spike times (s) of an inhomogeneous Poisson process with `rate` (Hz) sampled every `dt` s:
/// one Bernoulli draw of probability rate·dt per step (needs rate·dt ≪ 1; the caller checks).
pub fn spikes(rate: &[f64], dt: f64, rng: &mut SplitMix64) -> Vec<f64> {
    rate.iter().enumerate().filter(|(_, r)| rng.uniform() < **r * dt).map(|(k, _)| k as f64 * dt).collect()
}

/// A PSTH (Hz per bin) of spike trains over [0, t_end] with bins of `bin` s.
pub fn psth(trains: &[Vec<f64>], bin: f64, t_end: f64) -> Vec<f64> {
    let n = (t_end / bin).ceil().max(1.0) as usize;
    let mut counts = vec![0.0; n];
    for train in trains {
        for &t in train {
            counts[((t / bin) as usize).min(n - 1)] += 1.0;
        }
    }
    counts.iter().map(|c| c / (trains.len() as f64 * bin)).collect()
}

/// The PSTH (Hz per bin, as [`psth`]) of `trials` spike trains drawn by [`spikes`] from `rng`,
/// counted as they are drawn (no train is kept).
pub fn poisson_psth(rate: &[f64], dt: f64, trials: usize, rng: &mut SplitMix64, bin: f64, t_end: f64) -> Vec<f64> {
    let n = (t_end / bin).ceil().max(1.0) as usize;
    let mut counts = vec![0.0; n];
    for _ in 0..trials {
        for (k, r) in rate.iter().enumerate() {
            if rng.uniform() < *r * dt {
                let t = k as f64 * dt;
                counts[((t / bin) as usize).min(n - 1)] += 1.0;
            }
        }
    }
    counts.iter().map(|c| c / (trials as f64 * bin)).collect()
}

/// The bin-averaged rate (Hz) of a rate sampled every `dt` s, in bins of `bin` s.
pub fn binned(rate: &[f64], dt: f64, bin: f64, t_end: f64) -> Vec<f64> {
    let n = (t_end / bin).ceil().max(1.0) as usize;
    let (mut sum, mut count) = (vec![0.0; n], vec![0usize; n]);
    for (k, r) in rate.iter().enumerate() {
        let i = ((k as f64 * dt / bin) as usize).min(n - 1);
        sum[i] += r;
        count[i] += 1;
    }
    sum.iter().zip(&count).map(|(s, &c)| if c > 0 { s / c as f64 } else { 0.0 }).collect()
}

/// The responses under one condition.
#[derive(Debug, Clone, PartialEq)]
pub struct ConditionResponse {
    /// Condition name.
    pub name: String,
    /// Times, in s.
    pub t: Vec<f64>,
    /// Per type: the signal (SI).
    pub signals: Vec<Vec<f64>>,
    /// Per type: the rate, in Hz.
    pub rates: Vec<Vec<f64>>,
    /// Per type: the PSTH, in Hz per bin.
    pub psth: Vec<Vec<f64>>,
}

/// Runs a transient of `model` at `overrides` (then each condition's) and maps it to the
/// receptor responses.
pub fn respond(
    model: &Model,
    overrides: &[(usize, f64)],
    settings: TransientSettings,
) -> Result<Vec<ConditionResponse>, ModelError> {
    let rec = receptors(model).ok_or_else(|| {
        model.invalid(
            "receptors".into(),
            "the model has no `receptors` section; see models/luo2021-receptors.ron".into(),
        )
    })?;
    respond_with(model, rec, overrides, settings)
}

/// As [`respond`], with receptor types and conditions `rec` instead of the model's.
pub fn respond_with(
    model: &Model,
    rec: &Receptors,
    overrides: &[(usize, f64)],
    settings: TransientSettings,
) -> Result<Vec<ConditionResponse>, ModelError> {
    check_run(model, rec, settings)?;
    let mut out = Vec::new();
    for (c, (name, set)) in rec.conditions.iter().enumerate() {
        let mut o = overrides.to_vec();
        o.extend(set.iter().copied());
        let values = model.evaluate(&o)?;
        let mut run = Transient::try_new(model, &values, settings)?;
        let instance = model.instance(&values)?;
        let probe = SignalProbe::try_new(model, &instance, &rec.types)?;
        let (mut t, mut signals) = (Vec::new(), vec![Vec::new(); rec.types.len()]);
        let mut buf = Vec::new();
        run.run_with(|time, u, _, _| {
            t.push(time);
            probe.values_into(u, &mut buf);
            for (s, v) in signals.iter_mut().zip(&buf) {
                s.push(*v);
            }
        })?;
        let rates: Vec<Vec<f64>> =
            rec.types.iter().zip(&signals).map(|(r, s)| rates(&r.transduction, settings.dt, s)).collect();
        if rec.spikes.is_some() {
            let worst = rates.iter().flatten().fold(0.0_f64, |m, r| m.max(*r)) * settings.dt;
            if worst > 0.1 {
                return Err(model.invalid(
                    "option --dt".into(),
                    format!("rate × dt reaches {worst:.3}; Poisson spikes need rate × dt ≤ 0.1, use a smaller --dt"),
                ));
            }
        }
        let psth = rates
            .iter()
            .enumerate()
            .map(|(k, r)| match rec.spikes {
                Some(sp) => {
                    // One stream per (condition, type), so that adding a type changes no other's spikes.
                    let mut rng = SplitMix64::new(sp.seed ^ ((c as u64) << 32) ^ k as u64);
                    poisson_psth(r, settings.dt, sp.trials, &mut rng, rec.psth_bin, settings.t_end)
                }
                None => binned(r, settings.dt, rec.psth_bin, settings.t_end),
            })
            .collect();
        out.push(ConditionResponse { name: name.clone(), t, signals, rates, psth });
    }
    Ok(out)
}

fn column(name: &str) -> String {
    name.chars().map(|c| if c.is_ascii_alphanumeric() { c } else { '_' }).collect()
}

/// `rates.csv`: t_s, then `<type>__<condition>_Hz` for every type and condition (every
/// `stride`-th step).
pub fn rates_csv(rec: &Receptors, responses: &[ConditionResponse], stride: usize) -> Vec<u8> {
    let mut s = String::from("t_s");
    for r in responses {
        for t in &rec.types {
            let _ = write!(s, ",{}__{}_Hz", column(&t.name), column(&r.name));
        }
    }
    s.push('\n');
    let n = responses.first().map_or(0, |r| r.t.len());
    for k in (0..n).filter(|k| k % stride.max(1) == 0 || *k == n - 1) {
        let _ = write!(s, "{:e}", responses[0].t[k]);
        for r in responses {
            for rate in &r.rates {
                let _ = write!(s, ",{:e}", rate[k]);
            }
        }
        s.push('\n');
    }
    s.into_bytes()
}

/// `psth.csv`: bin_start_s, bin_end_s, then `<type>__<condition>_Hz`.
pub fn psth_csv(rec: &Receptors, responses: &[ConditionResponse]) -> Vec<u8> {
    let mut s = String::from("bin_start_s,bin_end_s");
    for r in responses {
        for t in &rec.types {
            let _ = write!(s, ",{}__{}_Hz", column(&t.name), column(&r.name));
        }
    }
    s.push('\n');
    let n = responses.first().map_or(0, |r| r.psth.first().map_or(0, Vec::len));
    for i in 0..n {
        let _ = write!(s, "{:e},{:e}", i as f64 * rec.psth_bin, (i + 1) as f64 * rec.psth_bin);
        for r in responses {
            for p in &r.psth {
                let _ = write!(s, ",{:e}", p[i]);
            }
        }
        s.push('\n');
    }
    s.into_bytes()
}

/// One PSTH figure per receptor type: a step curve per condition, with the rate as a thin line.
pub fn psth_figures(model: &Model, rec: &Receptors, responses: &[ConditionResponse]) -> Vec<(String, LineFigure)> {
    rec.types
        .iter()
        .enumerate()
        .map(|(k, ty)| {
            let mut series = Vec::new();
            for (c, r) in responses.iter().enumerate() {
                let color = PALETTE[c % PALETTE.len()];
                let (mut x, mut y) = (Vec::new(), Vec::new());
                for (i, v) in r.psth[k].iter().enumerate() {
                    x.extend([i as f64 * rec.psth_bin * 1e3, (i + 1) as f64 * rec.psth_bin * 1e3]);
                    y.extend([*v, *v]);
                }
                let label = if rec.spikes.is_some() { "PSTH" } else { "binned rate" };
                series.push(Series { label: format!("{}: {label}", r.name), x, y, color, width: 3 });
                let picked = fem_model::cli::transient::thin(r.t.len(), 2000);
                series.push(Series {
                    label: format!("{}: rate", r.name),
                    x: picked.iter().map(|&i| r.t[i] * 1e3).collect(),
                    y: picked.iter().map(|&i| r.rates[k][i]).collect(),
                    color,
                    width: 1,
                });
            }
            (
                format!("psth_{}", column(&ty.name)),
                LineFigure {
                    title: format!("{}: {} under each condition", model.name, ty.name),
                    x_label: "time t (ms)".into(),
                    y_label: "firing rate (Hz)".into(),
                    series,
                    markers: vec![],
                    zero_line: true,
                },
            )
        })
        .collect()
}

/// Summary numbers of one response: (peak rate in the first `t_ramp` s, mean rate over the last
/// half of the run), in Hz.
pub fn ramp_and_hold(rate: &[f64], t: &[f64], t_ramp: f64) -> (f64, f64) {
    let t_end = *t.last().unwrap_or(&0.0);
    let peak = rate.iter().zip(t).filter(|(_, ti)| **ti <= t_ramp).map(|(r, _)| *r).fold(0.0, f64::max);
    let late: Vec<f64> = rate.iter().zip(t).filter(|(_, ti)| **ti >= 0.5 * t_end).map(|(r, _)| *r).collect();
    (peak, late.iter().sum::<f64>() / late.len().max(1) as f64)
}

/// Arguments of `follicle receptors`.
#[derive(Debug, Clone, clap::Args)]
pub struct ReceptorsArgs {
    /// A model file with a `receptors` section (e.g. models/luo2021-receptors.ron).
    pub model: PathBuf,
    /// End time, in s.
    #[arg(long, default_value_t = 0.2)]
    pub t_end: f64,
    /// Time step, in s.
    #[arg(long, default_value_t = 1e-4)]
    pub dt: f64,
    /// Override a parameter (NAME=VALUE, the parameter's unit); repeatable.
    #[arg(long = "set", value_name = "NAME=VALUE")]
    pub set: Vec<String>,
    /// Repeat the experiment at each value of one parameter (NAME=V1,V2,...) and write
    /// `sweep.csv` and a figure of the peak and hold rates.
    #[arg(long, value_name = "NAME=V1,V2,...")]
    pub sweep: Option<String>,
    /// The ramp duration used to split ramp and hold in the summaries, in s (default: the
    /// model's `t_ramp` parameter).
    #[arg(long)]
    pub t_ramp: Option<f64>,
    /// Output folder for `rates.csv`, `psth.csv` and the PSTH figures.
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
}

fn summary(model: &Model, rec: &Receptors, responses: &[ConditionResponse], t_ramp: f64) -> String {
    let mut s = format!(
        "{}: receptor responses (Hz): peak during the ramp (t ≤ {:.1} ms), mean over the second half of the hold\n",
        model.name,
        t_ramp * 1e3
    );
    let _ = writeln!(s, "{:<14} {:<28} {:>10} {:>10}", "type", "condition", "peak", "hold");
    for (k, ty) in rec.types.iter().enumerate() {
        for r in responses {
            let (p, h) = ramp_and_hold(&r.rates[k], &r.t, t_ramp);
            let _ = writeln!(s, "{:<14} {:<28} {:>10.2} {:>10.2}", ty.name, r.name, p, h);
        }
    }
    s
}

/// Runs `follicle receptors`.
pub fn run(args: &ReceptorsArgs) -> Result<(), ModelError> {
    let model = crate::load(&args.model)?;
    let pairs = fem_model::cli::parse_overrides(&args.set)?;
    let overrides = model.overrides(&pairs)?;
    let settings = TransientSettings { dt: args.dt, t_end: args.t_end, integrator: Integrator::AverageAcceleration };
    let t_ramp = match args.t_ramp {
        Some(t) => {
            if !(t > 0.0 && t.is_finite() && t <= args.t_end) {
                return Err(model.invalid(
                    "option --t-ramp".into(),
                    format!("{t:e} s: give a finite ramp duration with 0 < t_ramp ≤ --t-end ({} s), in s", args.t_end),
                ));
            }
            t
        }
        None => {
            let values = model.evaluate(&overrides)?;
            model.parameters().index("t_ramp").map(|i| values[i]).ok_or_else(|| {
                model.invalid("option --t-ramp".into(), "the model has no `t_ramp` parameter; pass --t-ramp".into())
            })?
        }
    };
    // The sweep is parsed and checked before anything runs or is written.
    let sweep_values = match &args.sweep {
        Some(sw) => {
            let (name, list) = sw
                .split_once('=')
                .ok_or_else(|| model.invalid("option --sweep".into(), format!("`{sw}`: write NAME=V1,V2,...")))?;
            let values = list
                .split(',')
                .map(|v| {
                    v.trim()
                        .parse::<f64>()
                        .map_err(|_| model.invalid("option --sweep".into(), format!("`{v}` is not a number")))
                })
                .collect::<Result<Vec<_>, _>>()?;
            check_sweep(&model, name)?;
            Some((name, values))
        }
        None => None,
    };
    let responses = respond(&model, &overrides, settings)?;
    let rec = receptors(&model).expect("checked by respond");
    let mut text = summary(&model, rec, &responses, t_ramp);
    let rows = match &sweep_values {
        Some((name, values)) => Some(sweep(&model, &overrides, settings, name, values, t_ramp)?),
        None => None,
    };
    if let Some(dir) = &args.out {
        write_outputs(&model, rec, &responses, dir)?;
    }
    if let (Some((name, _)), Some(rows)) = (&sweep_values, &rows) {
        text.push_str(&sweep_table(rec, &responses, name, rows));
        if let Some(dir) = &args.out {
            fem_model::output::write_atomic(&dir.join("sweep.csv"), &sweep_csv(rec, &responses, name, rows))?;
            let fig = sweep_figure(&model, rec, &responses, name, rows);
            fig.write(&dir.join(format!("sweep_{}", column(name))), (1000, 640))?;
        }
    }
    fem_model::cli::print(&text)
}

/// Writes `rates.csv`, `psth.csv` and the PSTH figures into `dir`.
pub fn write_outputs(
    model: &Model,
    rec: &Receptors,
    responses: &[ConditionResponse],
    dir: &Path,
) -> Result<(), ModelError> {
    fem_model::output::ensure_dir(dir)?;
    let stride = responses.first().map_or(1, |r| r.t.len().div_ceil(20_000).max(1));
    fem_model::output::write_atomic(&dir.join("rates.csv"), &rates_csv(rec, responses, stride))?;
    fem_model::output::write_atomic(&dir.join("psth.csv"), &psth_csv(rec, responses))?;
    for (stem, fig) in psth_figures(model, rec, responses) {
        fig.write(&dir.join(stem), (960, 600))?;
    }
    Ok(())
}

/// One row of a sweep: the value and, per (condition, type), (peak, hold) rates in Hz.
pub type SweepRow = (f64, Vec<Vec<(f64, f64)>>);

/// The index of the swept parameter `name`, refused if a receptors condition sets it (the
/// condition's value would replace every swept one).
pub fn check_sweep(model: &Model, name: &str) -> Result<usize, ModelError> {
    let i = model.overrides(&[(name.to_string(), 0.0)])?[0].0;
    if let Some(rec) = receptors(model)
        && let Some((c, _)) = rec.conditions.iter().find(|(_, set)| set.iter().any(|&(j, _)| j == i))
    {
        return Err(model.invalid(
            "option --sweep".into(),
            format!(
                "the receptors condition \"{c}\" sets `{name}`, which would override every swept value; sweep \
                 another parameter or remove `{name}` from the conditions' `set`"
            ),
        ));
    }
    Ok(i)
}

/// The experiment at each value of parameter `name`.
pub fn sweep(
    model: &Model,
    overrides: &[(usize, f64)],
    settings: TransientSettings,
    name: &str,
    values: &[f64],
    t_ramp: f64,
) -> Result<Vec<SweepRow>, ModelError> {
    let i = check_sweep(model, name)?;
    values
        .iter()
        .map(|&v| {
            let mut o = overrides.to_vec();
            o.push((i, v));
            let resp = respond(model, &o, settings)?;
            let cells =
                resp.iter().map(|r| r.rates.iter().map(|rate| ramp_and_hold(rate, &r.t, t_ramp)).collect()).collect();
            Ok((v, cells))
        })
        .collect()
}

fn sweep_table(rec: &Receptors, responses: &[ConditionResponse], name: &str, rows: &[SweepRow]) -> String {
    let mut s = format!("\nsweep of {name}: peak / hold rate (Hz)\n{:>12}", name);
    for r in responses {
        for t in &rec.types {
            let _ = write!(s, " {:>22}", format!("{} {}", t.name, r.name).chars().take(22).collect::<String>());
        }
    }
    s.push('\n');
    for (v, cells) in rows {
        let _ = write!(s, "{v:>12.4e}");
        for c in cells {
            for (p, h) in c {
                let _ = write!(s, " {:>22}", format!("{p:.1} / {h:.1}"));
            }
        }
        s.push('\n');
    }
    s
}

fn sweep_csv(rec: &Receptors, responses: &[ConditionResponse], name: &str, rows: &[SweepRow]) -> Vec<u8> {
    let mut s = column(name);
    for r in responses {
        for t in &rec.types {
            let (a, b) = (column(&t.name), column(&r.name));
            let _ = write!(s, ",{a}__{b}_peak_Hz,{a}__{b}_hold_Hz");
        }
    }
    s.push('\n');
    for (v, cells) in rows {
        let _ = write!(s, "{v:e}");
        for c in cells {
            for (p, h) in c {
                let _ = write!(s, ",{p:e},{h:e}");
            }
        }
        s.push('\n');
    }
    s.into_bytes()
}

fn sweep_figure(
    model: &Model,
    rec: &Receptors,
    responses: &[ConditionResponse],
    name: &str,
    rows: &[SweepRow],
) -> LineFigure {
    let unit = model.parameters().index(name).map(|i| model.parameters().list()[i].unit.clone()).unwrap_or_default();
    let mut series = Vec::new();
    let mut color = 0;
    for (c, r) in responses.iter().enumerate() {
        for (k, t) in rec.types.iter().enumerate() {
            // Only responses that are not silent at every value.
            if rows.iter().all(|row| row.1[c][k].0 == 0.0 && row.1[c][k].1 == 0.0) {
                continue;
            }
            let col = PALETTE[color % PALETTE.len()];
            color += 1;
            let x: Vec<f64> = rows.iter().map(|row| row.0.log10()).collect();
            series.push(Series {
                label: format!("{} {}: peak (ramp)", t.name, r.name),
                x: x.clone(),
                y: rows.iter().map(|row| row.1[c][k].0).collect(),
                color: col,
                width: 3,
            });
            series.push(Series {
                label: format!("{} {}: hold", t.name, r.name),
                x,
                y: rows.iter().map(|row| row.1[c][k].1).collect(),
                color: col,
                width: 1,
            });
        }
    }
    LineFigure {
        title: format!("{}: receptor responses against {name}", model.name),
        x_label: format!("log10 {name} ({name} in {unit})"),
        y_label: "firing rate (Hz): thick peak during the ramp, thin mean in the hold".into(),
        series,
        markers: vec![],
        zero_line: true,
    }
}
