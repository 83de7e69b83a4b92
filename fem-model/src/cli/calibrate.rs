//! `calibrate FILE.ron [--out DIR] [--json]`: fits parameters to targets
//! ([`crate::calibrate`]), prints the fit, and writes `calibration.json` and `residuals.csv`.

use std::fmt::Write as _;
use std::path::PathBuf;

use serde::Serialize;

use crate::calibrate::{Calibration, FitParam, Fitted, Target};
use crate::error::ModelError;
use crate::output::{csv_text, ensure_dir, write_atomic};
use crate::plugin::Plugin;

/// Arguments of `calibrate`.
#[derive(Debug, Clone, clap::Args)]
pub struct CalibrateArgs {
    /// The calibration file (RON), e.g. models/calibrations/luo2021-k2-k3.ron.
    pub calibration: PathBuf,
    /// Output folder for calibration.json and residuals.csv (default: `calibration-<name>`).
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Print the result as one JSON object on stdout (SI units) instead of the summary.
    #[arg(long)]
    pub json: bool,
}

/// What `calibration.json` holds (SI units).
#[derive(Debug, Serialize)]
pub struct Report<'a> {
    /// Calibration name.
    pub name: &'a str,
    /// The calibration file.
    pub path: &'a str,
    /// The fitted parameters (start, bounds, scale, the model's own value).
    pub parameters: &'a [FitParam],
    /// The targets (conditions, value, residual scale, source).
    pub targets: &'a [Target],
    /// The fit.
    pub fit: &'a Fitted,
}

/// Runs `calibrate`.
pub fn run<P: Plugin>(args: &CalibrateArgs) -> Result<(), ModelError> {
    let cal = Calibration::<P>::from_file(&args.calibration)?;
    let fitted = cal.run()?;
    let dir = args.out.clone().unwrap_or_else(|| PathBuf::from(format!("calibration-{}", cal.name)));
    ensure_dir(&dir)?;
    let report = Report { name: &cal.name, path: &cal.path, parameters: &cal.fit, targets: &cal.targets, fit: &fitted };
    let json = serde_json::to_string_pretty(&report).expect("serializable");
    write_atomic(&dir.join("calibration.json"), json.as_bytes())?;
    write_atomic(&dir.join("residuals.csv"), residuals_csv(&cal, &fitted).as_bytes())?;
    if args.json {
        return super::print(&(json + "\n"));
    }
    super::print(&(summary(&cal, &fitted) + &format!("wrote      {}/calibration.json, residuals.csv\n", dir.display())))
}

/// One row per target: conditions, target, uncertainty, model value and residual (SI).
fn residuals_csv<P: Plugin>(cal: &Calibration<P>, fit: &Fitted) -> String {
    let header = ["target", "output", "at", "value_SI", "residual_scale_SI", "model_SI", "residual"];
    let rows = cal.targets.iter().enumerate().map(|(i, t)| {
        vec![
            i.to_string(),
            t.output.clone(),
            conditions(t),
            format!("{:e}", t.value),
            format!("{:e}", t.scale),
            format!("{:e}", fit.model[i]),
            format!("{:e}", fit.residuals[i]),
        ]
    });
    csv_text(&header, rows)
}

fn conditions(t: &Target) -> String {
    t.at.iter().map(|(n, v)| format!("{n}={v:e}")).collect::<Vec<_>>().join(" ")
}

fn short_conditions(t: &Target) -> String {
    t.at.iter().map(|(n, v)| format!("{n}={v:.3e}")).collect::<Vec<_>>().join(" ")
}

/// The readable summary.
pub fn summary<P: Plugin>(cal: &Calibration<P>, fit: &Fitted) -> String {
    let mut s = format!("calibration {} ({})\n", cal.name, cal.path);
    let _ = writeln!(
        s,
        "{:<12} {:<6} {:>11} {:>11} {:>12} {:>11}",
        "parameter", "unit", "start", "fit", "± 1σ", "model file"
    );
    for (k, f) in cal.fit.iter().enumerate() {
        let err = match fit.std_errors[k] {
            Some(e) => format!("{:.2} %", 100.0 * e / fit.values[k].abs()),
            None => "undetermined".into(),
        };
        let bound = if fit.at_bound[k] { "  (at a bound)" } else { "" };
        let _ = writeln!(
            s,
            "{:<12} {:<6} {:>11.4e} {:>11.4e} {:>12} {:>11.4e}{bound}",
            f.name, f.unit, f.start, fit.values[k], err, f.model_value
        );
    }
    let _ = writeln!(s, "{:<10} {:<28} {:>11} {:>11} {:>9}", "target", "at", "value", "model", "residual");
    for (i, t) in cal.targets.iter().enumerate() {
        let _ = writeln!(
            s,
            "{:<10} {:<28} {:>11.4e} {:>11.4e} {:>8.2}{}",
            t.output,
            short_conditions(t),
            t.value,
            fit.model[i],
            fit.residuals[i],
            if t.has_sigma { "σ" } else { "" }
        );
    }
    let _ = writeln!(
        s,
        "cost       ½Σr²: {:.4e} at the start, {:.4e} at the fit, {:.4e} at the model file's values",
        fit.start_cost, fit.cost, fit.model_cost
    );
    let sv: Vec<String> = fit.singular_values.iter().map(|v| format!("{v:.3e}")).collect();
    let _ = writeln!(
        s,
        "optimiser  {} Nelder–Mead iterations, {} evaluations. {}\n           singular values of J (coordinates scaled to each range): {}",
        fit.iterations,
        fit.evaluations,
        fit.stopped,
        sv.join(", ")
    );
    s
}
