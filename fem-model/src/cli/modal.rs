//! `modal MODEL.ron [--set NAME=VALUE ...] [--modes N] [--json] [--out DIR]`

use std::fmt::Write as _;
use std::path::PathBuf;

use fem_core::{Dof, DofKind, Modes};
use serde::Serialize;

use super::{OutputArgs, parse_overrides};
use crate::dynamics::modal;
use crate::error::ModelError;
use crate::model::{Instance, Model};
use crate::output::{ensure_dir, write_atomic};
use crate::plot::{Figure, LineFigure, PALETTE, Series};
use crate::plugin::{ModalView, Plugin};

/// Arguments of `modal`.
#[derive(Debug, Clone, clap::Args)]
pub struct ModalArgs {
    /// The model file (RON); it needs mass (beam `density` or `PointMass` elements).
    pub model: PathBuf,
    /// Override a parameter, e.g. `--set density=1300` (value in the parameter's unit; repeatable).
    #[arg(long = "set", value_name = "NAME=VALUE")]
    pub set: Vec<String>,
    /// Number of modes to report (lowest first); more than the model has reports all of them,
    /// with a note on stderr.
    #[arg(long, default_value_t = 6)]
    pub modes: usize,
    /// Output options.
    #[command(flatten)]
    pub output: OutputArgs,
}

/// The machine-readable report of `modal --json` (SI units).
#[derive(Debug, Clone, Serialize)]
pub struct ModalReport {
    /// Model name.
    pub model: String,
    /// Model file.
    pub file: String,
    /// Natural frequencies, in Hz, ascending.
    pub frequencies_hz: Vec<f64>,
    /// Angular frequencies ω, in rad/s.
    pub omega_rad_s: Vec<f64>,
    /// Mode shapes, one full DOF vector per mode (equation order), M-orthonormal (φᵀMφ = 1):
    /// m/√kg for translations, rad/√(kg·m²)-scaled for rotations; constrained DOFs are 0.
    pub modes: Vec<Vec<f64>>,
    /// DOF labels of the vector entries ("u1 W1 Uy").
    pub dofs: Vec<String>,
    /// DOFs without mass, condensed out statically.
    pub massless: Vec<String>,
    /// Mass lumping used.
    pub mass_lumping: fem_core::MassLumping,
}

/// Runs `modal`.
pub fn run<P: Plugin>(args: &ModalArgs) -> Result<(), ModelError> {
    let model = Model::load::<P>(&args.model, None)?;
    let pairs = parse_overrides(&args.set)?;
    let values = model.evaluate(&model.overrides(&pairs)?)?;
    let (instance, modes) = modal(&model, &values, args.modes)?;
    if modes.frequencies_hz.len() < args.modes {
        // Clamped, not refused: "as many as there are" is what asking for many means.
        eprintln!(
            "note: --modes {} is more than the model has: {} (one per free DOF that carries mass); all {} are \
             reported",
            args.modes,
            modes.frequencies_hz.len(),
            modes.frequencies_hz.len()
        );
    }
    let map = model.dof_map();
    let report = ModalReport {
        model: model.name.clone(),
        file: model.path().to_string(),
        frequencies_hz: modes.frequencies_hz.clone(),
        omega_rad_s: modes.eigenvalues.iter().map(|w2| w2.sqrt()).collect(),
        modes: modes.shapes.clone(),
        dofs: (0..map.len()).map(|i| format!("{} {}", model.dof_label(i), model.dof_name(map.dofs()[i]))).collect(),
        massless: modes.massless.iter().map(|&i| model.dof_name(map.dofs()[i])).collect(),
        mass_lumping: model.mass_lumping(),
    };
    if let Some(dir) = &args.output.out {
        ensure_dir(dir)?;
        write_atomic(&dir.join("modal.json"), &serde_json::to_vec_pretty(&report).expect("serializable"))?;
        write_atomic(&dir.join("frequencies.csv"), &frequencies_csv(&modes))?;
        write_atomic(&dir.join("modes.csv"), &modes_csv(&model, &instance, &modes))?;
        let view = P::modal_view(&model, &instance).unwrap_or_else(|| default_view(&model, &instance));
        mode_figure(&model, &instance, &modes, &view).write(&dir.join("mode_shapes"), (960, 600))?;
        if args.output.vtk {
            write_atomic(&dir.join("model.vtu"), crate::vtk::model_grid(&model, &instance, None, 0.0, &[]).as_bytes())?;
            crate::vtk::write_modes(dir, &model, &instance, &modes)?;
        }
    }
    if args.output.json {
        let json = serde_json::json!({"frequencies_hz": report.frequencies_hz, "modes": report.modes,
            "omega_rad_s": report.omega_rad_s, "dofs": report.dofs, "massless": report.massless,
            "model": report.model, "file": report.file, "mass_lumping": report.mass_lumping});
        super::print(&format!("{json}\n"))
    } else {
        super::print(&summary(&model, &modes, args))
    }
}

fn frequencies_csv(modes: &Modes) -> Vec<u8> {
    let mut w = csv::Writer::from_writer(Vec::new());
    w.write_record(["mode", "frequency_hz", "omega_rad_s"]).expect("in-memory");
    for (j, f) in modes.frequencies_hz.iter().enumerate() {
        w.write_record([(j + 1).to_string(), format!("{f:e}"), format!("{:e}", modes.eigenvalues[j].sqrt())])
            .expect("in-memory");
    }
    w.into_inner().expect("in-memory")
}

fn modes_csv(model: &Model, instance: &Instance, modes: &Modes) -> Vec<u8> {
    let mut w = csv::Writer::from_writer(Vec::new());
    let mut header = vec!["label".to_string(), "node".into(), "kind".into(), "x_m".into(), "unit".into()];
    header.extend((1..=modes.shapes.len()).map(|j| format!("mode_{j}")));
    w.write_record(&header).expect("in-memory");
    for (i, dof) in model.dof_map().dofs().iter().enumerate() {
        let unit = if dof.kind.is_rotation() { "rad/sqrt(kg m^2)" } else { "m/sqrt(kg)" };
        let mut row = vec![
            model.dof_label(i),
            model.node_names()[dof.node.0].clone(),
            dof.kind.to_string(),
            format!("{:e}", instance.node_x[dof.node.0]),
            unit.to_string(),
        ];
        row.extend(modes.shapes.iter().map(|s| format!("{:e}", s[i])));
        w.write_record(&row).expect("in-memory");
    }
    w.into_inner().expect("in-memory")
}

/// The default view: every node with Uy and Rz DOFs, in order of x.
fn default_view(model: &Model, instance: &Instance) -> ModalView {
    let map = model.dof_map();
    let has = |n: fem_core::NodeId, k| map.index(Dof::new(n, k)).is_some();
    let nodes = (0..model.node_names().len())
        .map(fem_core::NodeId)
        .filter(|&n| has(n, DofKind::Uy) && has(n, DofKind::Rz))
        .collect();
    let (_, unit) = crate::units::scale_for_all(instance.node_x.iter().copied(), "m");
    ModalView { nodes, markers: Vec::new(), x_label: format!("position x ({unit})") }
}

/// Deflection at `x` of the cubic Hermite interpolation through nodes at `xs` with values `u`
/// and slopes `theta` (None outside).
fn hermite_at(xs: &[f64], u: &[f64], theta: &[f64], x: f64) -> Option<f64> {
    let n = xs.len();
    if n < 2 || x < xs[0] || x > xs[n - 1] {
        return None;
    }
    let i = xs.partition_point(|&xi| xi <= x).clamp(1, n - 1) - 1;
    let l = xs[i + 1] - xs[i];
    Some(fem_elements::hermite_deflection((x - xs[i]) / l, l, [u[i], theta[i], u[i + 1], theta[i + 1]]))
}

/// Mode shapes (transverse deflection, each normalized to a peak of 1) along the view's nodes.
pub fn mode_figure(model: &Model, instance: &Instance, modes: &Modes, view: &ModalView) -> LineFigure {
    let map = model.dof_map();
    let mut nodes = view.nodes.clone();
    nodes.sort_by(|a, b| instance.node_x[a.0].total_cmp(&instance.node_x[b.0]));
    nodes.dedup_by(|a, b| instance.node_x[a.0] == instance.node_x[b.0]);
    let value = |shape: &[f64], n: fem_core::NodeId, k| map.index(Dof::new(n, k)).map_or(0.0, |i| shape[i]);
    let x: Vec<f64> = nodes.iter().map(|n| instance.node_x[n.0]).collect();
    let (xf, _) = crate::units::scale_for_all(x.iter().copied(), "m");
    let series = modes
        .shapes
        .iter()
        .enumerate()
        .map(|(j, shape)| {
            let u: Vec<f64> = nodes.iter().map(|&n| value(shape, n, DofKind::Uy)).collect();
            let theta: Vec<f64> = nodes.iter().map(|&n| value(shape, n, DofKind::Rz)).collect();
            let (x0, x1) = (x.first().copied().unwrap_or(0.0), x.last().copied().unwrap_or(0.0));
            let xs: Vec<f64> = (0..=200).map(|k| x0 + (x1 - x0) * k as f64 / 200.0).collect();
            let ys: Vec<f64> = xs.iter().map(|&xi| hermite_at(&x, &u, &theta, xi).unwrap_or(0.0)).collect();
            let peak = ys.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
            let scale = if peak > 0.0 { 1.0 / peak } else { 1.0 };
            Series {
                // Four significant digits with a prefix ("82.30 kHz"): more is noise on a figure.
                label: format!(
                    "mode {}: {}",
                    j + 1,
                    crate::units::format_si(modes.frequencies_hz[j], "Hz", 4).trim_start_matches('+')
                ),
                x: xs.iter().map(|v| v / xf).collect(),
                y: ys.iter().map(|v| v * scale).collect(),
                color: PALETTE[j % PALETTE.len()],
                width: 2,
            }
        })
        .collect();
    LineFigure {
        title: format!("{}: mode shapes (transverse deflection, peak-normalized)", model.name),
        x_label: view.x_label.clone(),
        y_label: "normalized deflection (-)".into(),
        series,
        markers: view.markers.iter().map(|(n, x)| (n.clone(), x / xf)).collect(),
        zero_line: true,
    }
}

fn summary(model: &Model, modes: &Modes, args: &ModalArgs) -> String {
    let mut s = String::new();
    let map = model.dof_map();
    let _ = writeln!(s, "model      {} ({})", model.name, model.path());
    let _ = writeln!(s, "mass       {:?}; constrained DOFs eliminated", model.mass_lumping());
    if !modes.massless.is_empty() {
        let names: Vec<String> = modes.massless.iter().map(|&i| model.dof_name(map.dofs()[i])).collect();
        let _ = writeln!(s, "condensed  {} massless DOFs: {}", names.len(), names.join(", "));
    }
    let _ = writeln!(s, "\n  {:>4}  {:>16}  {:>16}  largest entries", "mode", "f (Hz)", "ω (rad/s)");
    for (j, shape) in modes.shapes.iter().enumerate() {
        let mut idx: Vec<usize> = (0..shape.len()).filter(|&i| map.dofs()[i].kind == DofKind::Uy).collect();
        idx.sort_by(|&a, &b| shape[b].abs().total_cmp(&shape[a].abs()));
        let top: Vec<String> = idx.iter().take(2).map(|&i| model.dof_name(map.dofs()[i])).collect();
        let _ = writeln!(
            s,
            "  {:>4}  {:>16.6}  {:>16.6e}  {}",
            j + 1,
            modes.frequencies_hz[j],
            modes.eigenvalues[j].sqrt(),
            top.join(", ")
        );
    }
    if let Some(dir) = &args.output.out {
        let _ = writeln!(s, "\nwrote {}", dir.display());
        if args.output.vtk {
            let _ = writeln!(s, "  ParaView: model.vtu, modes.pvd (modes/mode_NN.vtu, one per mode)");
        }
    }
    s
}
