//! `transient MODEL.ron --t-end T --dt DT [--set NAME=VALUE ...] [--hht ALPHA] [--stride N]
//! [--nonlinear [--tolerance TOL]] [--json] [--out DIR]`

use std::fmt::Write as _;
use std::path::PathBuf;
use std::time::Instant;

use fem_core::{DofKind, Integrator};

use super::{OutputArgs, parse_overrides};
use crate::dynamics::{Transient, TransientResult, TransientSettings};
use crate::error::ModelError;
use crate::model::{BcMethod, Model};
use crate::nonlinear::NonlinearOverrides;
use crate::nonlinear_dynamics::{ContactHistory, NonlinearTransientReport};
use crate::output::{csv_bytes, ensure_dir, write_atomic};
use crate::plot::{Figure, LineFigure, PALETTE, Series};
use crate::plugin::Plugin;

/// Arguments of `transient`.
#[derive(Debug, Clone, clap::Args)]
pub struct TransientArgs {
    /// The model file (RON), with masses and time histories (`time: RampHold(...)` etc.).
    pub model: PathBuf,
    /// End time, in s.
    #[arg(long = "t-end", value_name = "SECONDS", allow_hyphen_values = true)]
    pub t_end: f64,
    /// Time step, in s.
    #[arg(long, value_name = "SECONDS", allow_hyphen_values = true)]
    pub dt: f64,
    /// Use HHT-α with this α ∈ [0, 1/3] (numerical damping of high frequencies) instead of
    /// Newmark average acceleration.
    #[arg(long, value_name = "ALPHA", allow_hyphen_values = true)]
    pub hht: Option<f64>,
    /// Write every N-th step to the time-series CSV (the first and last step always).
    #[arg(long, default_value_t = 1, value_name = "N")]
    pub stride: usize,
    /// Also draw the history of this DOF, `NODE:DOF` (DOF `Ux`, `Uy` or `Rz`), as
    /// `history_NODE_DOF.svg/png` in `--out` (repeatable; needs `--out`, where the figures go).
    #[arg(long, value_name = "NODE:DOF", requires = "out")]
    pub history: Vec<String>,
    /// Override a parameter, e.g. `--set tau_tissue=2e-3` (value in the parameter's unit; repeatable).
    #[arg(long = "set", value_name = "NAME=VALUE")]
    pub set: Vec<String>,
    /// Integrate nonlinearly (large rotations of Plane beams and bars, contacts; Newton
    /// iterations in every step), starting at rest from the nonlinear static equilibrium at the
    /// t = 0 values of the histories. A model with `contacts` or `analysis: Nonlinear(...)` is
    /// integrated so without the flag.
    #[arg(long)]
    pub nonlinear: bool,
    /// Residual and increment tolerance of the Newton iterations (relative; overrides the
    /// model's `analysis` tolerance; default 1e-8).
    #[arg(long, value_name = "TOL")]
    pub tolerance: Option<f64>,
    /// Output options.
    #[command(flatten)]
    pub output: OutputArgs,
}

/// Runs `transient`.
pub fn run<P: Plugin>(args: &TransientArgs) -> Result<(), ModelError> {
    let model = Model::load::<P>(&args.model, None)?;
    let pairs = parse_overrides(&args.set)?;
    let overrides = model.overrides(&pairs)?;
    let values = model.evaluate(&overrides)?;
    if args.stride == 0 {
        return Err(ModelError::Invalid {
            path: model.path().into(),
            location: "option --stride".into(),
            message: "the stride must be at least 1".into(),
        });
    }
    let integrator = match args.hht {
        None => Integrator::AverageAcceleration,
        Some(alpha) => Integrator::Hht { alpha },
    };
    let histories = args.history.iter().map(|h| history_dof(&model, h)).collect::<Result<Vec<_>, _>>()?;
    let settings = TransientSettings { dt: args.dt, t_end: args.t_end, integrator };
    let o = NonlinearOverrides { steps: None, tolerance: args.tolerance };
    note_if_quasi_static(&model, &values)?;
    let started = Instant::now();
    let (result, nl) = integrate(&model, &values, settings, args)?;
    let elapsed = started.elapsed().as_secs_f64();
    let contacts = match nl {
        Some(_) if !model.contacts().is_empty() => crate::nonlinear_dynamics::contact_histories(&model, &result)?,
        _ => Vec::new(),
    };
    let probe = P::probe(&model, &result.instance)?;
    let series: Option<Vec<f64>> = probe.as_ref().map(|p| result.u.iter().map(|u| p.value(u)).collect());
    let statics = static_reference(&model, &overrides, &result, nl.is_some(), o)?;
    let u_final = result.u.last().expect("at least the initial state");
    let settle = statics.as_ref().ok().map(|u_static| {
        let scale = u_static.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
        u_final.iter().zip(u_static).fold(0.0_f64, |m, (a, b)| m.max((a - b).abs())) / scale.max(f64::MIN_POSITIVE)
    });
    let u_static = statics.as_ref().ok();
    let static_value = probe.as_ref().zip(u_static).map(|(p, u)| p.value(u));
    let report = match (&probe, &series, static_value) {
        (Some(p), Some(r), Some(st)) => Some(p.report(&model, &result, r, st)),
        _ => None,
    };
    let column = probe.as_ref().zip(series.as_deref()).map(|(p, r)| (format!("{}_{}", p.name(), p.unit()), r));

    if let Some(dir) = &args.output.out {
        ensure_dir(dir)?;
        write_atomic(&dir.join("timeseries.csv"), &timeseries_csv(&model, &result, column, args.stride))?;
        match &report {
            Some(rep) => {
                for (name, bytes) in &rep.files {
                    write_atomic(&dir.join(name), bytes)?;
                }
                for (stem, fig) in &rep.lines {
                    fig.write(&dir.join(stem), (960, 600))?;
                }
                for (stem, fig) in &rep.maps {
                    fig.write(&dir.join(stem), (1000, 600))?;
                }
            }
            None => dof_figure(&model, &result).write(&dir.join("displacement"), (960, 600))?,
        }
        write_contacts(dir, &model, &result, &contacts, args.stride)?;
        for &(i, ref text) in &histories {
            let stem = format!("history_{}", text.replace(':', "_"));
            history_figure(&model, &result, i).write(&dir.join(stem), (960, 600))?;
        }
        if args.output.vtk {
            let frames = vtk_frames(result.t.len(), args.stride);
            crate::vtk::write_transient(dir, &model, &result.instance, &result.t, &result.u, &frames)?;
        }
    }
    if args.output.json {
        let mut json = serde_json::json!({
            "model": model.name, "file": model.path(), "dt": args.dt, "t_end": args.t_end,
            "integrator": format!("{integrator:?}"), "steps": result.t.len() - 1,
            "units": {"t": "s", "u": "m or rad", "probe": probe.as_ref().map(|p| p.unit())},
            "t": result.t, "u_final": u_final, "u_static": u_static, "settle_relative_difference": settle,
        });
        if let Err(note) = &statics {
            json["settle_note"] = serde_json::json!(note);
        }
        if let Some(report) = &nl {
            json["nonlinear"] = serde_json::json!(report);
        }
        if !contacts.is_empty() {
            json["contacts"] = serde_json::json!(contacts);
        }
        if let (Some(p), Some(r)) = (&probe, &series) {
            json[p.name()] = serde_json::json!(r);
            json[format!("{}_static", p.name())] = serde_json::json!(static_value);
        }
        super::print(&format!("{json}\n"))
    } else {
        let mut extra = report.as_ref().map_or(String::new(), |r| r.text.clone());
        if let Some(report) = &nl {
            nonlinear_summary(&mut extra, report, &contacts);
        }
        let settle = settle.ok_or_else(|| statics.as_ref().err().cloned().unwrap_or_default());
        super::print(&summary(&model, &result, &extra, settle, elapsed, args, nl.is_some()))
    }
}

fn timeseries_csv(model: &Model, result: &TransientResult, probe: Option<(String, &[f64])>, stride: usize) -> Vec<u8> {
    let map = model.dof_map();
    let mut header: Vec<String> = vec!["t_s".into()];
    header.extend(
        map.dofs().iter().enumerate().map(|(i, d)| {
            format!("{}_{}_{}_{}", model.dof_label(i), model.node_names()[d.node.0], d.kind, d.kind.unit())
        }),
    );
    if let Some((name, _)) = &probe {
        header.push(name.clone());
    }
    let header: Vec<&str> = header.iter().map(String::as_str).collect();
    let last = result.t.len() - 1;
    csv_bytes(
        &header,
        (0..result.t.len()).filter(|k| k % stride == 0 || *k == last).map(|k| {
            let mut row = Vec::with_capacity(header.len());
            row.push(result.t[k]);
            row.extend_from_slice(&result.u[k]);
            if let Some((_, r)) = &probe {
                row.push(r[k]);
            }
            row
        }),
    )
}

/// The steps a `--vtk` export writes: every `stride`-th and the last, thinned evenly to at most
/// [`crate::vtk::MAX_FRAMES`].
pub fn vtk_frames(n: usize, stride: usize) -> Vec<usize> {
    let strided: Vec<usize> = (0..n).filter(|k| k % stride == 0 || *k == n - 1).collect();
    if strided.len() <= crate::vtk::MAX_FRAMES {
        return strided;
    }
    let mut picked: Vec<usize> = thin(strided.len(), crate::vtk::MAX_FRAMES).into_iter().map(|i| strided[i]).collect();
    picked.dedup();
    picked
}

/// Evenly spaced indices into `0..n`, about `max` of them, always including the last.
pub fn thin(n: usize, max: usize) -> Vec<usize> {
    let step = n.div_ceil(max).max(1);
    let mut f: Vec<usize> = (0..n).step_by(step).collect();
    if f.last() != Some(&(n - 1)) {
        f.push(n - 1);
    }
    f
}

/// The equation index of `NODE:DOF` (for `--history`), with the text as given.
fn history_dof(model: &Model, text: &str) -> Result<(usize, String), ModelError> {
    let location = format!("option --history {text}");
    let (node, kind) = text
        .split_once(':')
        .ok_or_else(|| model.invalid(location.clone(), "write NODE:DOF, e.g. W5:Uy (DOF Ux, Uy or Rz)".into()))?;
    let kind = DofKind::ALL
        .into_iter()
        .find(|k| k.to_string() == kind.trim())
        .ok_or_else(|| model.invalid(location.clone(), format!("unknown DOF `{kind}`; use Ux, Uy or Rz")))?;
    let dof = fem_core::Dof::new(model.node(node.trim(), &location)?, kind);
    let i = model.dof_map().index(dof).ok_or_else(|| crate::results::no_such_dof(model, dof, &location))?;
    crate::study::check_file_name(&text.replace(':', "_")).map_err(|m| model.invalid(location, m))?;
    Ok((i, text.to_string()))
}

/// For models without a probe: the translation with the largest peak, against time.
fn dof_figure(model: &Model, result: &TransientResult) -> LineFigure {
    let map = model.dof_map();
    let peak = |i: usize| result.u.iter().fold(0.0_f64, |m, u| m.max(u[i].abs()));
    let i = (0..map.len())
        .filter(|&i| map.dofs()[i].kind != DofKind::Rz)
        .max_by(|&a, &b| peak(a).total_cmp(&peak(b)))
        .unwrap_or(0);
    history_figure(model, result, i)
}

/// DOF `i` against time: translations in SI-prefixed metres, rotations in degrees.
fn history_figure(model: &Model, result: &TransientResult, i: usize) -> LineFigure {
    let map = model.dof_map();
    let rotation = map.dofs()[i].kind.is_rotation();
    let (factor, unit) = if rotation {
        (std::f64::consts::PI / 180.0, "deg".to_string())
    } else {
        crate::units::scale_for_all(result.u.iter().map(|u| u[i]), "m")
    };
    let what = if rotation { "rotation" } else { "displacement" };
    LineFigure {
        title: format!("{}: {what} of {}", model.name, model.dof_name(map.dofs()[i])),
        x_label: "time t (ms)".into(),
        y_label: format!("{} ({unit})", model.dof_name(map.dofs()[i])),
        series: vec![Series {
            label: String::new(),
            x: thin(result.t.len(), 4000).iter().map(|&k| result.t[k] * 1e3).collect(),
            y: thin(result.t.len(), 4000).iter().map(|&k| result.u[k][i] / factor).collect(),
            color: PALETTE[0],
            width: 2,
        }],
        markers: vec![],
        zero_line: true,
    }
}

/// A note on stderr when the model has neither mass nor damping: the run is then a sequence of
/// static solutions, which a user asking for dynamics should know.
fn note_if_quasi_static(model: &Model, values: &[f64]) -> Result<(), ModelError> {
    let (_, _, mats) = crate::dynamics::assemble(model, values)?;
    if mats.mass.iter().chain(&mats.damping).all(|&v| v == 0.0) {
        eprintln!(
            "note: the model has no mass and no damping (no beam or bar `density`, no `PointMass`, no \
             `Dashpot`, no Rayleigh damping): each step is the static solution under that time's loads \
             (quasi-static); give the elements a density or point masses for a dynamic response"
        );
    }
    Ok(())
}

/// Integrates linearly, or nonlinearly with `--nonlinear` or when the model has contacts or
/// declares `analysis: Nonlinear(...)` (then with the run's report).
fn integrate(
    model: &Model,
    values: &[f64],
    settings: TransientSettings,
    args: &TransientArgs,
) -> Result<(TransientResult, Option<NonlinearTransientReport>), ModelError> {
    if args.nonlinear || model.analysis().is_some() {
        let o = NonlinearOverrides { steps: None, tolerance: args.tolerance };
        let (r, report) = crate::nonlinear_dynamics::transient(model, values, settings, o)?;
        return Ok((r, Some(report)));
    }
    if args.tolerance.is_some() {
        return Err(model.invalid(
            "option --tolerance".into(),
            "it sets up a nonlinear run: add --nonlinear, or declare `analysis: Nonlinear(...)` in the model".into(),
        ));
    }
    Ok((Transient::try_new(model, values, settings)?.run()?, None))
}

/// `contacts_timeseries.csv` and `contact_force_vs_time` in `dir` (nothing without contacts).
fn write_contacts(
    dir: &std::path::Path,
    model: &Model,
    result: &TransientResult,
    contacts: &[ContactHistory],
    stride: usize,
) -> Result<(), ModelError> {
    if contacts.is_empty() {
        return Ok(());
    }
    let csv = crate::nonlinear_dynamics::contacts_csv(result, contacts, stride);
    write_atomic(&dir.join("contacts_timeseries.csv"), &csv)?;
    let fig = crate::nonlinear_dynamics::contact_force_figure(model, result, contacts);
    fig.write(&dir.join("contact_force_vs_time"), (960, 600))
}

/// The static solution the final state is compared with: the linear solve at the held values,
/// or (nonlinear) the nonlinear equilibrium at the t_end values; Err(note) where the latter
/// fails (reported instead of the comparison).
fn static_reference(
    model: &Model,
    overrides: &[(usize, f64)],
    result: &TransientResult,
    nonlinear: bool,
    o: NonlinearOverrides,
) -> Result<Result<Vec<f64>, String>, ModelError> {
    if !nonlinear {
        return Ok(Ok(model.solve(overrides, BcMethod::Elimination)?.solution.displacements));
    }
    let t_end = *result.t.last().expect("at least the initial state");
    Ok(crate::nonlinear_dynamics::equilibrium(model, &result.instance, o, t_end)
        .map_err(|e| format!("no comparison with statics: the nonlinear static solve at the t_end values failed: {e}")))
}

/// The nonlinear run's lines of the summary: iterations, cuts and each contact's events.
fn nonlinear_summary(s: &mut String, nl: &NonlinearTransientReport, contacts: &[ContactHistory]) {
    let _ = writeln!(
        s,
        "nonlinear   {} steps ({} nominal steps cut), {} Newton iterations, largest relative residual {:.1e} \
         (tolerances {:e}, {:e})",
        nl.steps, nl.cut_steps, nl.iterations, nl.max_residual, nl.tolerances[0], nl.tolerances[1]
    );
    for c in contacts {
        let times = |v: &[f64]| v.iter().map(|t| format!("{:.4}", t * 1e3)).collect::<Vec<_>>().join(", ");
        let _ = writeln!(
            s,
            "contact     \"{}\": made at t = [{}] ms, broken at t = [{}] ms; peak force {} at t = {:.4} ms",
            c.name,
            times(&c.made),
            times(&c.broken),
            crate::units::format_si(c.peak_force, "N", 4),
            c.peak_time * 1e3
        );
    }
}

fn summary(
    model: &Model,
    result: &TransientResult,
    extra: &str,
    settle: Result<f64, String>,
    elapsed: f64,
    args: &TransientArgs,
    nonlinear: bool,
) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "model       {} ({})", model.name, model.path());
    let scheme = match args.hht {
        None => "Newmark average acceleration (β = 1/4, γ = 1/2)".to_string(),
        Some(a) => format!("HHT-α, α = {a}"),
    };
    let start = if nonlinear {
        "Newton iterations in every step; constraints eliminated; start at rest from the nonlinear static \
         equilibrium at t = 0"
    } else {
        "constraints eliminated; start from rest"
    };
    let _ = writeln!(s, "integrator  {scheme}; {start}");
    let _ = writeln!(
        s,
        "time        {} steps of {:.4e} s to {:.4e} s ({:.3} s wall time)",
        result.t.len() - 1,
        args.dt,
        result.t.last().expect("non-empty"),
        elapsed
    );
    s.push_str(extra);
    let what = if nonlinear { "nonlinear static solution at the t_end values" } else { "static solution" };
    match settle {
        Ok(d) => {
            let _ = writeln!(s, "final state vs {what}: max |u(t_end) − u_static| / max |u_static| = {d:.3e}");
        }
        Err(note) => {
            let _ = writeln!(s, "{note}");
        }
    }
    if let Some(dir) = &args.output.out {
        let _ = writeln!(s, "\nwrote {}", dir.display());
        if args.output.vtk {
            let frames = vtk_frames(result.t.len(), args.stride).len();
            let _ = writeln!(s, "  ParaView: timeseries.pvd ({frames} steps in timeseries/), model.vtu");
        }
    }
    s
}
