//! `follicle solve MODEL.ron [--set NAME=VALUE ...] [--bc penalty|elimination] [--json] [--out DIR]`

use std::fmt::Write as _;
use std::path::PathBuf;

use fem_core::DofKind;

use super::{OutputArgs, parse_override};
use crate::error::ModelError;
use crate::model::{BcMethod, Model, Solution};
use crate::output::{SolveReport, ensure_dir, profile_csv, write_atomic};
use crate::plot::{Figure, LineFigure, PALETTE, Series};
use crate::profile::FollicleResult;

/// Arguments of `follicle solve`.
#[derive(Debug, Clone, clap::Args)]
pub struct SolveArgs {
    /// The model file (RON).
    pub model: PathBuf,
    /// Override a parameter, e.g. `--set k3=1e6` (value in the parameter's unit; repeatable).
    #[arg(long = "set", value_name = "NAME=VALUE")]
    pub set: Vec<String>,
    /// How the constraints are imposed.
    #[arg(long, value_enum, default_value_t = BcMethod::Penalty)]
    pub bc: BcMethod,
    /// Apply the model's named load case (its `load_cases` entry) on top of the model.
    #[arg(long, value_name = "NAME")]
    pub case: Option<String>,
    /// Output options.
    #[command(flatten)]
    pub output: OutputArgs,
}

/// Loads, solves and post-processes a model with the overrides given as `NAME=VALUE` texts.
pub fn solve_model(
    path: &std::path::Path,
    set: &[String],
    bc: BcMethod,
    case: Option<&str>,
) -> Result<(Model, Solution, Option<FollicleResult>), ModelError> {
    let model = match case {
        None => Model::from_file(path)?,
        Some(case) => Model::from_file_with_case(path, case)?,
    };
    let pairs = set.iter().map(|s| parse_override(s)).collect::<Result<Vec<_>, _>>()?;
    let overrides = model.overrides(&pairs)?;
    let solution = model.solve(&overrides, bc)?;
    let follicle = if model.follicle().is_some() { Some(FollicleResult::try_new(&model, &solution)?) } else { None };
    Ok((model, solution, follicle))
}

/// Runs `follicle solve`.
pub fn run(args: &SolveArgs) -> Result<(), ModelError> {
    let (model, solution, follicle) = solve_model(&args.model, &args.set, args.bc, args.case.as_deref())?;
    let mut report = SolveReport::new(&model, &solution, args.bc, follicle.clone());
    report.follicles = (1..model.follicles().len())
        .map(|i| FollicleResult::try_new_for(&model, &solution, i))
        .collect::<Result<_, _>>()?;
    if let Some(dir) = &args.output.out {
        ensure_dir(dir)?;
        let json = serde_json::to_vec_pretty(&report).expect("serializable report");
        write_atomic(&dir.join("solution.json"), &json)?;
        if let Some(f) = &follicle {
            write_atomic(&dir.join("profile.csv"), &profile_csv(f))?;
            profile_figure(&model, f).write(&dir.join("r_profile"), (960, 600))?;
        }
        for f in &report.follicles {
            write_atomic(&dir.join(format!("profile_{}.csv", f.name)), &profile_csv(f))?;
            profile_figure(&model, f).write(&dir.join(format!("r_profile_{}", f.name)), (960, 600))?;
        }
    }
    if args.output.json {
        println!("{}", serde_json::to_string(&report).expect("serializable report"));
    } else {
        print!("{}", summary(&model, &solution, &report, args));
    }
    Ok(())
}

/// The r(x) figure: r in µm against depth in mm, landmarks marked.
pub fn profile_figure(model: &Model, f: &FollicleResult) -> LineFigure {
    let mm = |x: f64| x * 1e3;
    LineFigure {
        title: format!(
            "{}{}: relative displacement r(x) = u(x) − f(x), shape {}",
            model.name,
            if f.name.is_empty() { String::new() } else { format!(" ({})", f.name) },
            f.shape
        ),
        x_label: "depth from follicle base x (mm)".into(),
        y_label: "r (µm)".into(),
        series: vec![Series {
            label: format!("r(x); r(RS) = {:+.3} µm", f.r_rs * 1e6),
            x: f.profile.x.iter().map(|&x| mm(x)).collect(),
            y: f.profile.r.iter().map(|&r| r * 1e6).collect(),
            color: PALETTE[0],
            width: 3,
        }],
        markers: f.landmarks.iter().map(|(n, x)| (n.clone(), mm(*x))).collect(),
        zero_line: true,
    }
}

fn summary(model: &Model, solution: &Solution, report: &SolveReport, args: &SolveArgs) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "model      {} ({})", model.name, model.path());
    let bc = match (args.bc, report.penalty_beta) {
        (BcMethod::Penalty, Some(beta)) => format!("penalty, β = {beta:.3e} N/m"),
        _ => "exact elimination".into(),
    };
    let _ = writeln!(s, "constraints {bc}");
    if let Some(case) = &args.case {
        let _ = writeln!(s, "load case  {case}");
    }
    if !args.set.is_empty() {
        let _ = writeln!(s, "overrides  {}", args.set.join(", "));
    }
    let _ = writeln!(s, "\nnodal values (translations in µm, rotations in degrees)");
    let _ = writeln!(s, "  {:>5}  {:<6} {:>9}  {:>14}", "DOF", "node", "x (mm)", "value");
    let map = model.dof_map();
    for (i, dof) in map.dofs().iter().enumerate() {
        let v = solution.solution.displacements[i];
        let value = match dof.kind {
            DofKind::Rz => format!("{:+.5} deg", v.to_degrees()),
            _ => format!("{:+.4} µm", v * 1e6),
        };
        let x = solution.instance.node_x[dof.node.0] * 1e3;
        let _ =
            writeln!(s, "  {:>5}  {:<6} {:>9.4}  {:>14}", model.dof_label(i), model.node_names()[dof.node.0], x, value);
    }
    if !report.spring_forces.is_empty() {
        let _ = writeln!(s, "\nspring forces (mN, tension positive)");
        for f in &report.spring_forces {
            let _ = writeln!(s, "  {:<8} k = {:>10.3e} N/m   force = {:+12.5} mN", f.name, f.stiffness, f.force * 1e3);
        }
    }
    if !report.reactions.is_empty() {
        let _ = writeln!(s, "\nreactions at constrained DOFs");
        for r in &report.reactions {
            let (scale, unit) = if r.unit == "N" { (1e3, "mN") } else { (1e6, "µN·m") };
            let _ = writeln!(s, "  {:<8} {:+.4} {unit}", r.dof, r.value * scale);
        }
    }
    if let Some(f) = &report.follicle {
        let _ =
            writeln!(s, "\nrelative displacement at the RS (x = {:.3} mm): r = {:+.3} µm", f.x_rs * 1e3, f.r_rs * 1e6);
        let _ = writeln!(s, "  (positive: the whisker moves opposite to the deflection)");
        let _ = writeln!(
            s,
            "shape of r(x): {} ({} sign change{} on [0, 0.95 L))",
            f.shape,
            f.sign_changes,
            if f.sign_changes == 1 { "" } else { "s" }
        );
    }
    if !report.follicles.is_empty() {
        let _ = writeln!(s, "\nfurther follicles (µm; wall f at the base and the apex)");
    }
    for f in &report.follicles {
        let (f0, f1) = (f.profile.f[0], f.profile.f[f.profile.f.len() - 1]);
        let _ = writeln!(
            s,
            "  {:<6} r(RS) = {:+.6} µm   f(base) = {:+.4} µm   f(apex) = {:+.4} µm   shape {}",
            f.name,
            f.r_rs * 1e6,
            f0 * 1e6,
            f1 * 1e6,
            f.shape
        );
    }
    if let Some(dir) = &args.output.out {
        let _ = writeln!(s, "\nwrote {}", dir.display());
    }
    s
}
