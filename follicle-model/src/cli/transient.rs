//! `follicle transient MODEL.ron --t-end T --dt DT [--set NAME=VALUE ...] [--hht ALPHA] [--stride N]
//! [--json] [--out DIR]`

use std::fmt::Write as _;
use std::path::PathBuf;
use std::time::Instant;

use fem_core::{DofKind, Integrator};

use super::{OutputArgs, parse_override};
use crate::dynamics::{FollicleProbe, Transient, TransientResult, TransientSettings};
use crate::error::ModelError;
use crate::heatmap::HeatMap;
use crate::model::{BcMethod, Model};
use crate::output::{csv_bytes, ensure_dir, write_atomic};
use crate::plot::{Figure, LineFigure, PALETTE, Series};

/// Arguments of `follicle transient`.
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
    /// Override a parameter, e.g. `--set tau_tissue=2e-3` (value in the parameter's unit; repeatable).
    #[arg(long = "set", value_name = "NAME=VALUE")]
    pub set: Vec<String>,
    /// Output options.
    #[command(flatten)]
    pub output: OutputArgs,
}

/// Frames of the r(x, t) heat map (at most), and depths per frame.
const HEATMAP_FRAMES: usize = 400;
const HEATMAP_DEPTHS: usize = 101;

/// Runs `follicle transient`.
pub fn run(args: &TransientArgs) -> Result<(), ModelError> {
    let model = Model::from_file(&args.model)?;
    let pairs = args.set.iter().map(|s| parse_override(s)).collect::<Result<Vec<_>, _>>()?;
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
    let settings = TransientSettings { dt: args.dt, t_end: args.t_end, integrator };
    let started = Instant::now();
    let result = Transient::try_new(&model, &values, settings)?.run()?;
    let elapsed = started.elapsed().as_secs_f64();
    let probe = match model.follicle() {
        Some(_) => Some(FollicleProbe::try_new(&model, &result.instance)?),
        None => None,
    };
    let r_rs: Option<Vec<f64>> =
        probe.as_ref().map(|p| result.u.iter().map(|u| p.r(u, p.x_rs).unwrap_or(f64::NAN)).collect());
    let statics = model.solve(&overrides, BcMethod::Elimination)?;
    let u_static = &statics.solution.displacements;
    let u_final = result.u.last().expect("at least the initial state");
    let scale = u_static.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
    let settle =
        u_final.iter().zip(u_static).fold(0.0_f64, |m, (a, b)| m.max((a - b).abs())) / scale.max(f64::MIN_POSITIVE);
    let static_r_rs = probe.as_ref().and_then(|p| p.r(u_static, p.x_rs));

    if let Some(dir) = &args.output.out {
        ensure_dir(dir)?;
        write_atomic(&dir.join("timeseries.csv"), &timeseries_csv(&model, &result, r_rs.as_deref(), args.stride))?;
        match (&probe, &r_rs) {
            (Some(p), Some(r)) => {
                r_rs_figure(&model, &result, r, static_r_rs, p.x_rs).write(&dir.join("r_rs"), (960, 600))?;
                let (map, csv) = r_xt(&model, &result, p);
                write_atomic(&dir.join("r_xt.csv"), &csv)?;
                map.write(&dir.join("r_xt"), (1000, 600))?;
            }
            _ => dof_figure(&model, &result).write(&dir.join("displacement"), (960, 600))?,
        }
    }
    if args.output.json {
        let mut json = serde_json::json!({
            "model": model.name, "file": model.path(), "dt": args.dt, "t_end": args.t_end,
            "integrator": format!("{integrator:?}"), "steps": result.t.len() - 1,
            "units": {"t": "s", "r_rs": "m", "u": "m or rad"},
            "t": result.t, "u_final": u_final, "u_static": u_static, "settle_relative_difference": settle,
        });
        if let Some(r) = &r_rs {
            json["r_rs"] = serde_json::json!(r);
            json["r_rs_static"] = serde_json::json!(static_r_rs);
        }
        println!("{json}");
    } else {
        print!("{}", summary(&model, &result, r_rs.as_deref(), static_r_rs, settle, elapsed, args));
    }
    Ok(())
}

fn timeseries_csv(model: &Model, result: &TransientResult, r_rs: Option<&[f64]>, stride: usize) -> Vec<u8> {
    let map = model.dof_map();
    let mut header: Vec<String> = vec!["t_s".into()];
    header.extend(
        map.dofs().iter().enumerate().map(|(i, d)| {
            format!("{}_{}_{}_{}", model.dof_label(i), model.node_names()[d.node.0], d.kind, d.kind.unit())
        }),
    );
    if r_rs.is_some() {
        header.push("r_rs_m".into());
    }
    let header: Vec<&str> = header.iter().map(String::as_str).collect();
    let last = result.t.len() - 1;
    csv_bytes(
        &header,
        (0..result.t.len()).filter(|k| k % stride == 0 || *k == last).map(|k| {
            let mut row = Vec::with_capacity(header.len());
            row.push(result.t[k]);
            row.extend_from_slice(&result.u[k]);
            if let Some(r) = r_rs {
                row.push(r[k]);
            }
            row
        }),
    )
}

/// Evenly spaced frame indices, at most `HEATMAP_FRAMES`, always including the last.
fn frames(n: usize) -> Vec<usize> {
    thin(n, HEATMAP_FRAMES)
}

/// Evenly spaced indices into `0..n`, about `max` of them, always including the last.
fn thin(n: usize, max: usize) -> Vec<usize> {
    let step = n.div_ceil(max).max(1);
    let mut f: Vec<usize> = (0..n).step_by(step).collect();
    if f.last() != Some(&(n - 1)) {
        f.push(n - 1);
    }
    f
}

fn r_rs_figure(model: &Model, result: &TransientResult, r: &[f64], r_static: Option<f64>, x_rs: f64) -> LineFigure {
    // At most ~2000 points: more only makes a thick line jagged in the PNG.
    let picked = thin(result.t.len(), 2000);
    let t_ms: Vec<f64> = picked.iter().map(|&k| result.t[k] * 1e3).collect();
    let mut series = vec![Series {
        label: format!("r(RS, t), x = {:.2} mm", x_rs * 1e3),
        x: t_ms.clone(),
        y: picked.iter().map(|&k| r[k] * 1e6).collect(),
        color: PALETTE[0],
        width: 2,
    }];
    if let Some(s) = r_static {
        series.push(Series {
            label: format!("static solution ({:+.3} µm)", s * 1e6),
            x: vec![t_ms[0], *t_ms.last().expect("non-empty")],
            y: vec![s * 1e6; 2],
            color: PALETTE[3],
            width: 1,
        });
    }
    LineFigure {
        title: format!("{}: relative displacement at the ring sinus", model.name),
        x_label: "time t (ms)".into(),
        y_label: "r at RS (µm)".into(),
        series,
        markers: vec![],
        zero_line: true,
    }
}

fn r_xt(model: &Model, result: &TransientResult, probe: &FollicleProbe) -> (HeatMap, Vec<u8>) {
    let (x0, x1) = probe.span();
    let depths: Vec<f64> =
        (0..HEATMAP_DEPTHS).map(|j| x0 + (x1 - x0) * j as f64 / (HEATMAP_DEPTHS - 1) as f64).collect();
    let picked = frames(result.t.len());
    let z: Vec<Vec<f64>> = picked
        .iter()
        .map(|&k| depths.iter().map(|&x| probe.r(&result.u[k], x).unwrap_or(f64::NAN)).collect())
        .collect();
    let csv = csv_bytes(
        &["t_s", "x_m", "r_m"],
        picked.iter().zip(&z).flat_map(|(&k, col)| depths.iter().zip(col).map(move |(&x, &r)| vec![result.t[k], x, r])),
    );
    let map = HeatMap {
        title: format!("{}: r(x, t) = u − f", model.name),
        x_label: "time t (ms)".into(),
        y_label: "depth from follicle base x (mm)".into(),
        z_label: "r (µm)".into(),
        x: picked.iter().map(|&k| result.t[k] * 1e3).collect(),
        y: depths.iter().map(|x| x * 1e3).collect(),
        z: z.iter().map(|c| c.iter().map(|v| v * 1e6).collect()).collect(),
    };
    (map, csv)
}

/// For models without a follicle: the translation with the largest peak, against time.
fn dof_figure(model: &Model, result: &TransientResult) -> LineFigure {
    let map = model.dof_map();
    let peak = |i: usize| result.u.iter().fold(0.0_f64, |m, u| m.max(u[i].abs()));
    let i = (0..map.len())
        .filter(|&i| map.dofs()[i].kind != DofKind::Rz)
        .max_by(|&a, &b| peak(a).total_cmp(&peak(b)))
        .unwrap_or(0);
    LineFigure {
        title: format!("{}: displacement of {}", model.name, model.dof_name(map.dofs()[i])),
        x_label: "time t (ms)".into(),
        y_label: format!("{} (µm)", model.dof_name(map.dofs()[i])),
        series: vec![Series {
            label: String::new(),
            x: thin(result.t.len(), 4000).iter().map(|&k| result.t[k] * 1e3).collect(),
            y: thin(result.t.len(), 4000).iter().map(|&k| result.u[k][i] * 1e6).collect(),
            color: PALETTE[0],
            width: 2,
        }],
        markers: vec![],
        zero_line: true,
    }
}

fn summary(
    model: &Model,
    result: &TransientResult,
    r_rs: Option<&[f64]>,
    r_static: Option<f64>,
    settle: f64,
    elapsed: f64,
    args: &TransientArgs,
) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "model       {} ({})", model.name, model.path());
    let scheme = match args.hht {
        None => "Newmark average acceleration (β = 1/4, γ = 1/2)".to_string(),
        Some(a) => format!("HHT-α, α = {a}"),
    };
    let _ = writeln!(s, "integrator  {scheme}; constraints eliminated; start from rest");
    let _ = writeln!(
        s,
        "time        {} steps of {:.4e} s to {:.4e} s ({:.3} s wall time)",
        result.t.len() - 1,
        args.dt,
        result.t.last().expect("non-empty"),
        elapsed
    );
    if let Some(r) = r_rs {
        let (k_peak, peak) =
            r.iter().enumerate().fold((0, 0.0_f64), |m, (k, v)| if v.abs() > m.1.abs() { (k, *v) } else { m });
        let _ = writeln!(
            s,
            "\nr at the RS (µm): final {:+.4}, peak {:+.4} at t = {:.3} ms",
            r[r.len() - 1] * 1e6,
            peak * 1e6,
            result.t[k_peak] * 1e3
        );
        if let Some(st) = r_static {
            let _ = writeln!(s, "static solution (follicle solve, held values): r = {:+.4} µm", st * 1e6);
        }
    }
    let _ = writeln!(s, "final state vs static solution: max |u(t_end) − u_static| / max |u_static| = {settle:.3e}");
    if let Some(dir) = &args.output.out {
        let _ = writeln!(s, "\nwrote {}", dir.display());
    }
    s
}
