//! `transient --nonlinear` through the model layer (issue #13 item 7): the model file
//! models/examples/whisk-pole.ron against the same problem built by hand on the Rust API
//! (fem-core's `NonlinearTransientSolver`, as fem-elements' whisk_pole example), the linear
//! transient as the limit without nonlinear elements, the trapezoidal equation of motion
//! checked from the stored states alone, and the errors of bad options.

use std::f64::consts::PI;

use fem_core::{
    Assembler, Dof, DofKind, DofMap, Element, Excitation, Integrator, MassLumping, MatrixKind, NodeId,
    NonlinearTransientSettings, NonlinearTransientSolver, TimeFunction,
};
use fem_elements::{CorotationalBeam, FrameAxes, FrameBeam, FrameDim, PoleContact, circular_second_moment};
use fem_model::Model;
use fem_model::dynamics::{TransientResult, TransientSettings};
use fem_model::nonlinear::NonlinearOverrides;
use fem_model::nonlinear_dynamics::{NonlinearTransientReport, contact_histories, transient};
use integration_tests::model_path;

fn load(name: &str) -> Model {
    Model::from_file(model_path(name)).unwrap_or_else(|e| panic!("{e}"))
}

fn values(model: &Model, set: &[(&str, f64)]) -> Vec<f64> {
    let pairs: Vec<(String, f64)> = set.iter().map(|(n, v)| (n.to_string(), *v)).collect();
    model.evaluate(&model.overrides(&pairs).unwrap()).unwrap()
}

/// The whisk started at θ = 0 (phase 0: θ = 0.4 sin(2π·8 t), the base turning at 20 rad/s)
/// with the pole 0.03 rad ahead: contact is made at about 4.6 ms (the whisker, at rest at the
/// start, lags the base), so a 5 or 6 ms run touches without the full 125 ms cycle. (A pole between the start angle −0.4 rad and 0 would not do: the
/// static path to the initial state sweeps the whisker through it.)
const NEAR_POLE: [(&str, f64); 2] = [("phase", 0.0), ("pole_angle", 0.03)];

fn whisk(set: &[(&str, f64)], dt: f64, t_end: f64) -> (Model, TransientResult, NonlinearTransientReport) {
    let model = load("examples/whisk-pole.ron");
    let v = values(&model, set);
    let settings = TransientSettings { dt, t_end, integrator: Integrator::AverageAcceleration };
    let (run, report) = transient(&model, &v, settings, NonlinearOverrides::default()).unwrap();
    assert!(report.steps >= run.t.len() - 1 && report.iterations >= report.steps);
    (model, run, report)
}

/// The whisk_pole example's problem on the Rust API, with the model's node ids and positions
/// (the model file's generator places the nodes; the elements, mass, contact, excitation and
/// initial state are built here from the example's constants): (map, u at every step).
fn rust_api_run(model: &Model, [phase, pole_angle]: [f64; 2], dt: f64, t_end: f64) -> (DofMap, Vec<Vec<f64>>) {
    let (length, radii, young, density, amplitude, frequency, distance) =
        (0.03, [50e-6, 10e-6], 3e9, 1200.0, 0.4, 8.0, 0.02_f64);
    let n = 30;
    let node = |k: usize| match k {
        0 => model.node("base", "test").unwrap(),
        k if k == n => model.node("tip", "test").unwrap(),
        k => model.node(&format!("w{k}"), "test").unwrap(),
    };
    let h = length / n as f64;
    let radius = |k: usize| radii[0] + (radii[1] - radii[0]) * k as f64 / n as f64;
    let mut elements: Vec<Box<dyn Element>> = (0..n)
        .map(|k| {
            let (pa, pb) = ([k as f64 * h, 0.0, 0.0], [(k + 1) as f64 * h, 0.0, 0.0]);
            let axes = FrameAxes::try_new(FrameDim::Plane, pa, pb, [0.0; 3]).unwrap();
            let beam = FrameBeam::try_tapered(
                FrameDim::Plane,
                node(k),
                node(k + 1),
                axes,
                young,
                0.0,
                [radius(k), radius(k + 1)],
                density,
            )
            .unwrap();
            Box::new(CorotationalBeam::try_from_frame(&beam).unwrap()) as Box<dyn Element>
        })
        .collect();
    let chain: Vec<(NodeId, [f64; 2])> = (0..=n).map(|k| (node(k), [k as f64 * h, 0.0])).collect();
    let penalty = 100.0 * 3.0 * young * circular_second_moment(radii[0]) / distance.powi(3);
    let pole = model.node("P", "test").unwrap();
    let at = [distance * pole_angle.cos(), distance * pole_angle.sin()];
    elements.push(Box::new(PoleContact::try_new(pole, at, 0.0, &chain, penalty).unwrap()));
    let map = DofMap::from_elements(&elements);
    let asm = Assembler::try_new(&map, &elements).unwrap();
    let m = asm.assemble(&elements, MatrixKind::Mass(MassLumping::Lumped)).unwrap();
    let c = vec![0.0; m.len()];
    let d = |k: NodeId, kind| Dof::new(k, kind);
    let fixed = [
        d(node(0), DofKind::Ux),
        d(node(0), DofKind::Uy),
        d(node(0), DofKind::Rz),
        d(pole, DofKind::Ux),
        d(pole, DofKind::Uy),
    ];
    let mut prescribed = vec![(0.0, TimeFunction::Constant); fixed.len()];
    prescribed[2] = (amplitude, TimeFunction::Sine { frequency, phase });
    let excitation = Excitation { forces: vec![], prescribed };
    // At rest at θ₀ = Θ sin(phase): the straight whisker rigidly rotated (closed form).
    let mut u0 = vec![0.0; map.len()];
    let theta0 = amplitude * phase.sin();
    let (s, co) = theta0.sin_cos();
    for &(id, [x, _]) in chain.iter().skip(1) {
        u0[map.index(d(id, DofKind::Ux)).unwrap()] = x * (co - 1.0);
        u0[map.index(d(id, DofKind::Uy)).unwrap()] = x * s;
        u0[map.index(d(id, DofKind::Rz)).unwrap()] = theta0;
    }
    let settings = NonlinearTransientSettings::new(Integrator::AverageAcceleration, dt);
    let mut solver = NonlinearTransientSolver::try_new(&map, &asm, &elements, &fixed, &m, &c, settings).unwrap();
    let mut u = Vec::new();
    solver
        .run(&asm, &elements, &excitation, &u0, &vec![0.0; map.len()], t_end, |step, x, _, _| {
            // The nominal times k Δt only (not the sub-steps of cut steps).
            if (step.time / dt - (step.time / dt).round()).abs() < 1e-9 {
                u.push(x.to_vec());
            }
        })
        .unwrap();
    (map, u)
}

/// max |u_model − u_api| / max |u_api| over every DOF and stored step.
fn difference(model: &Model, run: &TransientResult, map: &DofMap, api: &[Vec<f64>]) -> f64 {
    assert_eq!(run.u.len(), api.len());
    let scale = api.iter().flatten().fold(0.0_f64, |m, v| m.max(v.abs()));
    let mut worst = 0.0_f64;
    for (i, dof) in model.dof_map().dofs().iter().enumerate() {
        let j = map.index(*dof).expect("the same DOFs");
        for (a, b) in run.u.iter().zip(api) {
            worst = worst.max((a[i] - b[j]).abs() / scale);
        }
    }
    worst
}

#[test]
fn the_model_file_run_equals_the_rust_api_run() {
    let (dt, t_end) = (5e-5, 6e-3);
    let (model, run, _) = whisk(&NEAR_POLE, dt, t_end);
    let (map, api) = rust_api_run(&model, [0.0, 0.03], dt, t_end);
    assert_eq!(run.u.len(), 121);
    let worst = difference(&model, &run, &map, &api);
    // The same algorithm on the same elements: the differences are rounding (the node
    // positions and radii written as expressions, ~1e-16 relative); 1e-9 leaves room for their
    // growth over 120 steps and through the contact's making.
    eprintln!("max |u_model − u_api| / max |u| = {worst:.3e}");
    assert!(worst < 1e-9, "max |u_model − u_api| / max |u| = {worst:.3e}");
    // The run is a contact run: the pole is touched.
    let h = contact_histories(&model, &run).unwrap();
    assert!(!h[0].made.is_empty() && h[0].peak_force > 0.0, "{:?}", h[0].made);
}

#[test]
fn the_shipped_whisk_starts_at_rest_from_the_rigidly_rotated_whisker() {
    // The file as shipped: θ(0) = −0.4 rad. The model's initial state is the Newton solution of
    // the static problem at θ = −0.4 rad, the API's the closed-form rigid rotation (an exact
    // zero of the corotational f_int); Newton's quadratic convergence leaves ~1e-15 between
    // them, and 20 steps keep the runs within 1e-9.
    let dt = 5e-5;
    let (model, run, _) = whisk(&[], dt, 20.0 * dt);
    let (map, api) = rust_api_run(&model, [-PI / 2.0, 0.1], dt, 20.0 * dt);
    let worst = difference(&model, &run, &map, &api);
    eprintln!("max |u_model − u_api| / max |u| = {worst:.3e}");
    assert!(worst < 1e-9, "max |u_model − u_api| / max |u| = {worst:.3e}");
    let tip = model.dof_map().index(Dof::new(model.node("tip", "t").unwrap(), DofKind::Rz)).unwrap();
    assert!((run.u[0][tip] + 0.4).abs() < 1e-12, "{}", run.u[0][tip]);
}

#[test]
fn without_nonlinear_elements_the_nonlinear_run_equals_the_linear_transient() {
    // luo2021-dynamic.ron: a Line model (springs, dashpots, Line beams, masses: all linear), θ8
    // ramped from 0. Newton on f_int = K u converges in one iteration to the linear step's
    // solution, and the HHT residual forms are the same, so the runs agree to rounding;
    // 1e-8 relative is the tolerance the Newton test itself allows.
    let model = follicle_model::load(model_path("luo2021-dynamic.ron")).unwrap();
    let v = model.evaluate(&[]).unwrap();
    for integrator in [Integrator::AverageAcceleration, Integrator::Hht { alpha: 0.1 }] {
        let settings = TransientSettings { dt: 1e-5, t_end: 2e-3, integrator };
        let linear = fem_model::dynamics::transient(&model, &v, settings).unwrap();
        let (nl, report) = transient(&model, &v, settings, NonlinearOverrides::default()).unwrap();
        assert_eq!(nl.t, linear.t);
        assert_eq!(report.cut_steps, 0);
        let scale = linear.u.iter().flatten().fold(0.0_f64, |m, x| m.max(x.abs()));
        assert!(scale > 0.0);
        let worst =
            nl.u.iter().flatten().zip(linear.u.iter().flatten()).fold(0.0_f64, |m, (a, b)| m.max((a - b).abs()));
        eprintln!("{integrator:?}: max |u_nl − u_lin| / max |u| = {:.3e}", worst / scale);
        assert!(worst < 1e-8 * scale, "{integrator:?}: {worst:e} vs scale {scale:e}");
    }
}

#[test]
fn the_stored_states_satisfy_the_trapezoidal_equation_of_motion() {
    // Average acceleration (undamped, no loads): u_{k+1} − 2u_k + u_{k−1} = Δt²/4 (a_{k+1} + 2a_k
    // + a_{k−1}) and M a = −f_int(u) on the free DOFs, so
    //   M (u_{k+1} − 2u_k + u_{k−1}) / Δt² + (f_int(u_{k+1}) + 2 f_int(u_k) + f_int(u_{k−1})) / 4 = 0,
    // checked here from the stored displacements alone, f_int summed element by element by the
    // test, through the contact's making.
    let dt = 5e-5;
    let (model, run, report) = whisk(&NEAR_POLE, dt, 5e-3);
    // A cut step is several trapezoidal steps between two stored states: none here.
    assert_eq!(report.cut_steps, 0);
    let instance = &run.instance;
    let elements = fem_model::nonlinear::elements(&model, instance).unwrap();
    let map = model.dof_map();
    let asm = model.assembler();
    let m = asm.assemble(&elements, MatrixKind::Mass(MassLumping::Lumped)).unwrap();
    let f_int = |u: &[f64]| {
        let mut f = vec![0.0; map.len()];
        for e in &elements {
            let rows: Vec<usize> = e.dofs().iter().map(|d| map.index(*d).unwrap()).collect();
            let local: Vec<f64> = rows.iter().map(|&r| u[r]).collect();
            let mut fe = vec![0.0; rows.len()];
            e.internal_force_into(&local, &mut fe);
            rows.iter().zip(&fe).for_each(|(&r, x)| f[r] += x);
        }
        f
    };
    let fixed: Vec<usize> = model.constraints().iter().map(|c| map.index(c.dof).unwrap()).collect();
    let forces: Vec<Vec<f64>> = run.u.iter().map(|u| f_int(u)).collect();
    let mut worst = 0.0_f64;
    for k in 1..run.u.len() - 1 {
        let d2: Vec<f64> =
            (0..map.len()).map(|i| (run.u[k + 1][i] - 2.0 * run.u[k][i] + run.u[k - 1][i]) / (dt * dt)).collect();
        let mut inertia = vec![0.0; map.len()];
        asm.pattern().mul_vec_into(&m, &d2, &mut inertia);
        let (mut r2, mut scale2) = (0.0, 0.0_f64);
        for i in (0..map.len()).filter(|i| !fixed.contains(i)) {
            let f = (forces[k + 1][i] + 2.0 * forces[k][i] + forces[k - 1][i]) / 4.0;
            r2 += (inertia[i] + f).powi(2);
            scale2 = scale2.max(inertia[i].abs()).max(f.abs());
        }
        worst = worst.max(r2.sqrt() / scale2);
    }
    // Each step's residual is converged to 1e-8 of its force scale; three steps and the
    // cancellation in the second difference leave it well below 1e-5.
    eprintln!("largest relative residual of the trapezoidal equation of motion {worst:.3e}");
    assert!(worst < 1e-5, "relative residual {worst:.3e}");
    let h = contact_histories(&model, &run).unwrap();
    assert!(!h[0].made.is_empty(), "the run makes contact");
}

fn fem_transient(args: &[&str]) -> Result<(), fem_model::ModelError> {
    use clap::Parser;
    let mut argv = vec!["fem", "transient"];
    argv.extend_from_slice(args);
    fem_model::cli::run::<fem_model::NoPlugin>(fem_model::cli::Cli::try_parse_from(argv).unwrap().command)
}

#[test]
fn bad_nonlinear_transient_options_are_refused_clearly() {
    let pole = model_path("examples/whisk-pole.ron");
    let pole = pole.to_str().unwrap();
    let err = |args: &[&str]| fem_transient(args).unwrap_err().to_string();
    let e = err(&[pole, "--t-end", "1e-3", "--dt", "1e-4", "--hht", "0.5"]);
    assert!(e.contains("--hht") && e.contains("1/3"), "{e}");
    let e = err(&[pole, "--t-end", "1e-3", "--dt", "1e-4", "--tolerance", "2"]);
    assert!(e.contains("tolerance") && e.contains("(0, 1)"), "{e}");
    let e = err(&[pole, "--t-end", "1e-3", "--dt", "0"]);
    assert!(e.contains("--dt"), "{e}");
    // --tolerance without a nonlinear run says how to get one.
    let cantilever = model_path("examples/cantilever.ron");
    let e = err(&[cantilever.to_str().unwrap(), "--t-end", "1e-3", "--dt", "1e-4", "--tolerance", "1e-6"]);
    assert!(e.contains("--nonlinear"), "{e}");
    // The linear transient of a model with contacts (the Rust API) says to use --nonlinear.
    let model = load("examples/whisk-pole.ron");
    let v = model.evaluate(&[]).unwrap();
    let settings = TransientSettings { dt: 1e-4, t_end: 1e-3, integrator: Integrator::AverageAcceleration };
    let e = fem_model::dynamics::transient(&model, &v, settings).unwrap_err().to_string();
    assert!(e.contains("contact #0 \"pole\"") && e.contains("--nonlinear"), "{e}");
}

#[test]
fn a_bad_pole_radius_names_the_contact_field() {
    // cantilever-pole.ron's pole radius is the parameter pole_radius.
    let model = load("examples/cantilever-pole.ron");
    for bad in [-1e-3, -1.0] {
        let v = values(&model, &[("pole_radius", bad)]);
        let e = fem_model::nonlinear::solve(&model, &v, NonlinearOverrides::default(), &mut |_, _| ())
            .unwrap_err()
            .to_string();
        assert!(e.contains("contact #0 \"pole\" field radius"), "{bad}: {e}");
        assert!(e.contains("≥ 0 m") && e.contains("point pole"), "{bad}: {e}");
    }
}
