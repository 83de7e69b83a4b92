//! `solve MODEL.ron [--set NAME=VALUE ...] [--bc penalty|elimination] [--case NAME] [--nonlinear
//! [--steps N] [--tolerance TOL]] [--json] [--out DIR]`

use std::fmt::Write as _;
use std::path::PathBuf;

use super::{OutputArgs, parse_overrides};
use crate::error::ModelError;
use crate::model::{BcMethod, Model, Solution};
use crate::output::{SolveReport, ensure_dir, write_atomic};
use crate::plot::Figure;
use crate::plugin::{Plugin, SolveExtras};
use crate::spec::Dimension;
use crate::units::{format_si, scale_for_all};

/// Arguments of `solve`.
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
    /// Solve nonlinearly (large rotations of Plane beams and bars; Newton–Raphson along a load
    /// path) with the model's `analysis: Nonlinear(...)` settings or the defaults. A model that
    /// declares `analysis: Nonlinear(...)` is solved so without the flag.
    #[arg(long)]
    pub nonlinear: bool,
    /// Number of load steps of a nonlinear solve (overrides the model's `steps`; default 10).
    #[arg(long, value_name = "N")]
    pub steps: Option<usize>,
    /// Residual and increment tolerance of a nonlinear solve (relative; overrides the model's;
    /// default 1e-8).
    #[arg(long, value_name = "TOL")]
    pub tolerance: Option<f64>,
    /// Output options.
    #[command(flatten)]
    pub output: OutputArgs,
}

/// Loads and solves a model (with plugin `P`'s sections) with the overrides given as
/// `NAME=VALUE` texts.
pub fn solve_model<P: Plugin>(
    path: &std::path::Path,
    set: &[String],
    bc: BcMethod,
    case: Option<&str>,
) -> Result<(Model, Solution), ModelError> {
    let model = Model::load::<P>(path, case)?;
    let pairs = parse_overrides(set)?;
    let overrides = model.overrides(&pairs)?;
    let solution = model.solve(&overrides, bc)?;
    Ok((model, solution))
}

/// Runs `solve`.
pub fn run<P: Plugin>(args: &SolveArgs) -> Result<(), ModelError> {
    let model = Model::load::<P>(&args.model, args.case.as_deref())?;
    let pairs = parse_overrides(&args.set)?;
    let overrides = model.overrides(&pairs)?;
    let nonlinear = args.nonlinear || model.analysis().is_some();
    if !nonlinear && (args.steps.is_some() || args.tolerance.is_some()) {
        return Err(model.invalid(
            "options --steps and --tolerance".into(),
            "they set up a nonlinear solve: add --nonlinear, or declare `analysis: Nonlinear(...)` in the model".into(),
        ));
    }
    let (solution, path) = if nonlinear {
        let values = model.evaluate(&overrides)?;
        let o = crate::nonlinear::NonlinearOverrides { steps: args.steps, tolerance: args.tolerance };
        let mut states = Vec::new();
        // Bounded: step cuts can multiply the rows; steps.csv keeps the first ones.
        let keep = if args.output.out.is_some() {
            crate::nonlinear::MAX_STEP_VALUES / model.dof_map().len().max(1)
        } else {
            0
        };
        let (solution, nl) = crate::nonlinear::solve(&model, &values, o, &mut |s, u| {
            if states.len() < keep {
                states.push((*s, u.to_vec()));
            }
        })?;
        (solution, Some((nl, states)))
    } else {
        (model.solve(&overrides, args.bc)?, None)
    };
    let mut extras = P::solve_extras(&model, &solution)?;
    let mut report = SolveReport::new(&model, &solution, args.bc);
    if let Some((nl, states)) = &path {
        crate::nonlinear::add_to_outputs(&model, &solution, nl, states, &mut extras, &mut report);
        crate::contacts::add_to_outputs(&model, &solution, states, &mut extras)?;
    }
    report.extras = extras.json.clone();
    if let Some(dir) = &args.output.out {
        ensure_dir(dir)?;
        let json = serde_json::to_vec_pretty(&report).expect("serializable report");
        write_atomic(&dir.join("solution.json"), &json)?;
        for (name, bytes) in &extras.files {
            write_atomic(&dir.join(name), bytes)?;
        }
        for (stem, figure) in &extras.figures {
            figure.write(&dir.join(stem), (960, 600))?;
        }
        // Every model gets its deflected shape, next to whatever figures its plugin draws; a frame
        // model its members' internal forces as a table and (Plane) as diagrams too.
        if model.dimension() == Dimension::Line {
            crate::plot::deflected_shape(&model, &solution).write(&dir.join("deflected_shape"), (960, 600))?;
        } else {
            let shape = crate::diagrams::frame_deflected_shape(&model, &solution);
            shape.write(&dir.join("deflected_shape"), shape.size())?;
        }
        if let Some(fig) =
            path.as_ref().and_then(|(_, states)| crate::contacts::steps_figure(&model, &solution, states))
        {
            fig.write(&dir.join("contact_steps"), fig.size())?;
        }
        // After a nonlinear solve, the forces the elements carry in their final position (as in
        // member_forces.csv), not the linear forces of the final displacements.
        let mut members = crate::diagrams::figure_member_forces(&model, &solution);
        if path.is_some() {
            crate::nonlinear::chord_member_forces_into(&model, &solution, &mut members);
        }
        if let Some(d) = crate::diagrams::internal_force_diagrams_of(&model, &members) {
            d.write(&dir.join("internal_forces"), d.size())?;
        }
        if !report.member_forces.is_empty() {
            // The report's members: chord-frame forces after a nonlinear solve.
            write_atomic(&dir.join("member_forces.csv"), &crate::results::member_forces_csv(&report.member_forces))?;
        }
        if args.output.vtk {
            crate::vtk::write_static(dir, &model, &solution.instance, &solution.solution.displacements)?;
        }
    }
    let text = if args.output.json {
        format!("{}\n", serde_json::to_string(&report).expect("serializable report"))
    } else {
        summary(&model, &solution, &report, &extras, args)
    };
    super::print(&text)
}

fn summary(model: &Model, solution: &Solution, report: &SolveReport, extras: &SolveExtras, args: &SolveArgs) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "model      {} ({})", model.name, model.path());
    // The report's method: a nonlinear solve eliminates whatever `--bc` says.
    let bc = match (report.bc, report.penalty_beta) {
        (BcMethod::Penalty, Some(beta)) if solution.instance.penalty.is_some() => {
            format!("penalty, β = {beta:.3e} (N/m, N·m/rad)")
        }
        (BcMethod::Penalty, Some(beta)) => format!(
            "penalty, β = {beta:.3e} (N/m, N·m/rad; the model sets no `penalty`: {:e} × the largest diagonal entry of K)",
            crate::model::DEFAULT_PENALTY_FACTOR
        ),
        (BcMethod::Penalty, None) => "penalty".into(),
        (BcMethod::Elimination, _) => "exact elimination".into(),
    };
    let _ = writeln!(s, "constraints {bc}");
    if let Some(case) = &args.case {
        let _ = writeln!(s, "load case  {case}");
    }
    if !args.set.is_empty() {
        let _ = writeln!(s, "overrides  {}", args.set.join(", "));
    }
    let d = &solution.solution.displacements;
    let map = model.dof_map();
    let translations = map.dofs().iter().zip(d).filter(|(k, _)| !k.kind.is_rotation()).map(|(_, v)| *v);
    let (uf, u_unit) = scale_for_all(translations, "m");
    let (xf, x_unit) = scale_for_all(solution.instance.node_x.iter().copied(), "m");
    let _ = writeln!(s, "\nnodal values (translations in {u_unit}, rotations in degrees)");
    if model.dimension() == Dimension::Line {
        let _ = writeln!(s, "  {:>5}  {:<6} {:>9}  {:>16}", "DOF", "node", format!("x ({x_unit})"), "value");
        for (i, dof) in map.dofs().iter().enumerate() {
            let value = match dof.kind {
                k if k.is_rotation() => format!("{:+.5} deg", d[i].to_degrees()),
                _ => format!("{:+.4} {u_unit}", d[i] / uf),
            };
            let x = solution.instance.node_x[dof.node.0] / xf;
            let node = &model.node_names()[dof.node.0];
            let _ = writeln!(s, "  {:>5}  {:<6} {:>9.4}  {:>16}", model.dof_label(i), node, x, value);
        }
    } else {
        frame_nodal_values(&mut s, model, solution, (uf, &u_unit));
        frame_members(&mut s, report);
    }
    if !report.spring_forces.is_empty() {
        let _ = writeln!(s, "\nspring forces (tension positive)");
        for f in &report.spring_forces {
            let _ = writeln!(
                s,
                "  {:<8} k = {:>10.3e} N/m   force = {:>14}",
                f.name,
                f.stiffness,
                format_si(f.force, "N", 6)
            );
        }
    }
    if !report.reactions.is_empty() {
        let _ = writeln!(s, "\nreactions at constrained DOFs");
        for r in &report.reactions {
            let _ = writeln!(s, "  {:<8} {}", r.dof, format_si(r.value, r.unit, 5));
        }
    }
    s.push_str(&extras.text);
    if let Some(dir) = &args.output.out {
        let _ = writeln!(s, "\nwrote {}", dir.display());
        if args.output.vtk {
            let scale = crate::vtk::deformation_scale(model, &solution.instance, &solution.solution.displacements);
            let _ =
                writeln!(s, "  ParaView: model.vtu (undeformed, with results), deformed.vtu (deformation × {scale})");
        }
    }
    s
}

/// The nodal values of a Plane or Space model: each DOF by node and kind, with the node's
/// coordinates (all of them in Space, x and y in Plane).
fn frame_nodal_values(s: &mut String, model: &Model, solution: &Solution, (uf, u_unit): (f64, &str)) {
    let d = &solution.solution.displacements;
    let inst = &solution.instance;
    let space = model.dimension() == Dimension::Space;
    let coords = inst.node_x.iter().chain(inst.node_yz.iter().flatten()).copied();
    let (xf, x_unit) = scale_for_all(coords, "m");
    let axes: &[&str] = if space { &["x", "y", "z"] } else { &["x", "y"] };
    let mut head = format!("  {:<14}", "DOF");
    for a in axes {
        let _ = write!(head, " {:>10}", format!("{a} ({x_unit})"));
    }
    let _ = writeln!(s, "{head}  {:>16}", "value");
    for (i, dof) in model.dof_map().dofs().iter().enumerate() {
        let value = match dof.kind {
            k if k.is_rotation() => format!("{:+.5} deg", d[i].to_degrees()),
            _ => format!("{:+.4} {u_unit}", d[i] / uf),
        };
        let p = inst.position(dof.node);
        let mut line = format!("  {:<14}", model.dof_name(*dof));
        for v in &p[..axes.len()] {
            let _ = write!(line, " {:>10.4}", v / xf);
        }
        let _ = writeln!(s, "{line}  {value:>16}");
    }
}

/// The frame members' section forces at both ends and the largest moment along each (local
/// frame; the signs of [`crate::results::MemberForces`]).
fn frame_members(s: &mut String, report: &SolveReport) {
    if report.member_forces.is_empty() {
        return;
    }
    let _ = writeln!(s, "\nframe members: section forces at from / to (local axes, N tension positive), max |M| along");
    for m in &report.member_forces {
        let ends =
            |v: &[f64], unit: &str| format!("{} / {}", format_si(v[0], unit, 4), format_si(v[v.len() - 1], unit, 4));
        let max = |v: &[f64]| v.iter().fold(0.0_f64, |a, b| a.max(b.abs()));
        let mut line = format!(
            "  {:<8} N {}   V {}   M {}   max |M| {}",
            m.name,
            ends(&m.axial, "N"),
            ends(&m.shear, "N"),
            ends(&m.moment, "N m"),
            format_si(max(&m.moment), "N m", 4).trim_start_matches('+')
        );
        if let (Some(t), Some(my)) = (&m.torsion, &m.moment_y) {
            let _ = write!(line, "   T {}   My {}", ends(t, "N m"), ends(my, "N m"));
        }
        let _ = writeln!(s, "{line}");
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The summary of a Space model names every DOF by node and kind with all three coordinates
    /// (not the Line labels u2, θ6 and x alone), and lists the members' section forces.
    #[test]
    fn a_space_summary_names_dofs_and_coordinates() {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../models/examples/space-l-frame.ron");
        let args = SolveArgs {
            model: path.clone(),
            set: Vec::new(),
            bc: BcMethod::Elimination,
            case: None,
            output: super::super::OutputArgs { json: false, out: None, vtk: false },
            nonlinear: false,
            steps: None,
            tolerance: None,
        };
        let (model, solution) = solve_model::<crate::plugin::NoPlugin>(&path, &[], args.bc, None).unwrap();
        let report = SolveReport::new(&model, &solution, args.bc);
        let text = summary(&model, &solution, &report, &SolveExtras::default(), &args);
        assert!(text.contains("x (m)") && text.contains("y (m)") && text.contains("z (m)"), "{text}");
        // Node T of the file sits at (L1, L2, 0) = (2, 1.2, 0) m.
        let line = text.lines().find(|l| l.trim_start().starts_with("T Uz")).unwrap_or_else(|| panic!("{text}"));
        assert!(line.contains("2.0000") && line.contains("1.2000"), "{line}");
        assert!(!text.contains("θ6") && text.contains("T Rx") && text.contains("frame members"), "{text}");
    }

    /// A model without `penalty` is solved with the default β, and says so: 1e8 × the largest
    /// diagonal entry of K, for one clamped beam max(12 EI/L³, 4 EI/L) (not "exact
    /// elimination", which it printed before).
    #[test]
    fn a_default_penalty_is_reported_with_its_value() {
        let text = r#"Model(schema_version: 1, name: "one-beam",
            parameters: [Param(name: "E", value: 1e9, unit: "Pa")],
            nodes: [Node(name: "A", x: "0"), Node(name: "B", x: "2")],
            elements: [Beam(name: "b", from: "A", to: "B", youngs_modulus: "E", section: Circular(radius: "0.01"))],
            constraints: [Fix(node: "A", dof: Uy), Fix(node: "A", dof: Rz)])"#;
        let model = Model::from_ron(text, "one-beam.ron").unwrap();
        let solution = model.solve(&[], BcMethod::Penalty).unwrap();
        let report = SolveReport::new(&model, &solution, BcMethod::Penalty);
        let (ei, l) = (1e9 * std::f64::consts::PI * 0.01f64.powi(4) / 4.0, 2.0f64);
        let expected = crate::model::DEFAULT_PENALTY_FACTOR * (12.0 * ei / l.powi(3)).max(4.0 * ei / l);
        let beta = report.penalty_beta.expect("a penalty solve reports β");
        // Assembly sums in another order than the closed form: rounding only.
        assert!((beta / expected - 1.0).abs() < 1e-12, "β = {beta:e}, expected {expected:e}");
        let args = SolveArgs {
            model: "one-beam.ron".into(),
            set: Vec::new(),
            bc: BcMethod::Penalty,
            case: None,
            output: super::super::OutputArgs { json: false, out: None, vtk: false },
            nonlinear: false,
            steps: None,
            tolerance: None,
        };
        let summary = summary(&model, &solution, &report, &SolveExtras::default(), &args);
        assert!(summary.contains("penalty, β = ") && summary.contains("sets no `penalty`"), "{summary}");
        assert!(!summary.contains("exact elimination"), "{summary}");
    }
}
