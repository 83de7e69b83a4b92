//! Contacts in the model file and the pole pressing the whisker (issue #13 items 4, 5):
//! `models/examples/cantilever-pole.ron` against the Rust API (a second method), a cantilever
//! pressed by a pole against 3EIδ/a³, and `models/whisker-pole.ron` against the linear model
//! with the contact force as a point load, the statics of the whole, and its study.

use fem_core::{Assembler, Dof, DofKind, DofMap, Element, NodeId, NonlinearSettings, NonlinearSolver};
use fem_elements::{CorotationalBeam, FrameSection, PENALTY_FACTOR, PoleContact};
use fem_model::nonlinear::{NonlinearOverrides, solve};
use fem_model::{BcMethod, Model, Solution};
use follicle_model::Follicle;
use follicle_model::profile::FollicleResult;
use integration_tests::model_path;

fn load(name: &str) -> Model {
    Model::load::<Follicle>(model_path(name), None).unwrap_or_else(|e| panic!("{e}"))
}

fn values(model: &Model, set: &[(&str, f64)]) -> Vec<f64> {
    let o: Vec<(usize, f64)> = set.iter().map(|(n, v)| (model.parameters().index(n).unwrap(), *v)).collect();
    model.evaluate(&o).unwrap()
}

fn solve_nl(model: &Model, set: &[(&str, f64)]) -> Solution {
    solve(model, &values(model, set), NonlinearOverrides::default(), &mut |_, _| ()).unwrap_or_else(|e| panic!("{e}")).0
}

/// The model file and the Rust API (the `cantilever_pole` example's construction) build the
/// same problem: the contact point and force agree to 1e-6 (both converge each step to the
/// residual tolerance 1e-8 of their own DOF order; the paths' step cuts are the same).
#[test]
fn cantilever_pole_model_matches_the_rust_api() {
    let rotation = 0.3;
    let model = load("examples/cantilever-pole.ron");
    let s = solve_nl(&model, &[("base_rotation", rotation)]);
    let from_file = fem_model::contacts::reports(&model, &s).unwrap().remove(0);

    let (n, length, radius, e) = (40usize, 1.0, 5e-3f64, 200e9);
    let h = length / n as f64;
    let section = FrameSection::plane_circular(e, radius);
    let i = section.iz;
    let beams = CorotationalBeam::straight_chain(n, length, &section).unwrap();
    let mut elements: Vec<Box<dyn Element>> = beams.into_iter().map(|b| Box::new(b) as Box<dyn Element>).collect();
    let chain = CorotationalBeam::straight_chain_nodes(n, length);
    let contact =
        PoleContact::try_new(NodeId(n + 1), [0.6, 0.05], 0.0, &chain, PENALTY_FACTOR * e * i / h.powi(3)).unwrap();
    elements.push(Box::new(contact.clone()));
    let dof = |k: usize, kind| Dof::new(NodeId(k), kind);
    let [pole_x, pole_y] = contact.pole_dofs();
    let fixed = [dof(0, DofKind::Ux), dof(0, DofKind::Uy), dof(0, DofKind::Rz), pole_x, pole_y];
    let map = DofMap::from_elements(&elements);
    let asm = Assembler::try_new(&map, &elements).unwrap();
    let settings = NonlinearSettings { steps: 20, ..Default::default() };
    let mut solver = NonlinearSolver::try_new(&map, &asm, &elements, &fixed, settings).unwrap();
    let loads = vec![0.0; map.len()];
    let sol = solver.solve(&asm, &elements, &loads, &[0.0, 0.0, rotation, 0.0, 0.0], &mut |_, _| ()).unwrap();
    let local: Vec<f64> = contact.dofs().iter().map(|d| sol.displacements[map.index(*d).unwrap()]).collect();
    let api = contact.contact_point(&local);

    let f = api.force[0].hypot(api.force[1]);
    assert!(f > 1.0 && from_file.in_contact, "the pole presses: {api:?}");
    assert!((from_file.s - api.s).abs() < 1e-6 * api.s, "s {} vs {}", from_file.s, api.s);
    for k in 0..2 {
        assert!((from_file.force[k] - api.force[k]).abs() < 1e-6 * f, "force {:?} vs {:?}", from_file.force, api.force);
        assert!((from_file.point[k] - api.point[k]).abs() < 1e-9, "point {:?} vs {:?}", from_file.point, api.point);
    }
}

/// A pole resting on a cantilever (EI = 1 N·m², L = 1 m, 20 elements) at a = 0.5 m, a node,
/// moved δ = 1e-4 m across: F = 3EIδ/a³ for a rigid pole; the default penalty k = 100 EI/h³
/// adds the series compliance 1/k, F = δ/(a³/3EI + 1/k), 3e-5 below. The force must match the
/// penalty's value to 1e-5 (Hermite beams are exact for nodal loads; the rest is the (δ/a)²
/// ~ 4e-8 geometric nonlinearity and the pole's radius sliding by Rθ) and 3EIδ/a³ to 1e-4.
#[test]
fn a_pole_pressing_a_cantilever_gives_3_ei_delta_over_a_cubed() {
    let text = r#"Model(schema_version: 1, name: "pressed", dimension: Plane,
        nodes: [Node(name: "root", x: 0), Node(name: "tip", x: 1), Node(name: "P", x: 0.5, y: 1e-3)],
        generators: [BeamChain(name: "b", from: "root", to: "tip", count: 20, youngs_modulus: 1e8,
                               section: General(area: 1, second_moment_of_area: 1e-8))],
        contacts: [Pole(name: "pole", node: "P", from: "root", to: "tip", radius: 1e-3)],
        constraints: [Fix(node: "root", dof: Ux), Fix(node: "root", dof: Uy), Fix(node: "root", dof: Rz),
                      Fix(node: "P", dof: Ux), Prescribe(node: "P", dof: Uy, value: -1e-4)],
        analysis: Nonlinear(steps: 2))"#;
    let model = Model::from_ron(text, "pressed.ron").unwrap_or_else(|e| panic!("{e}"));
    let s = solve_nl(&model, &[]);
    let c = fem_model::contacts::reports(&model, &s).unwrap().remove(0);
    let (ei, a, delta, h) = (1.0, 0.5, 1e-4, 0.05);
    let k = PENALTY_FACTOR * ei / h * 1.0 / (h * h);
    let rigid = 3.0 * ei * delta / a * 1.0 / (a * a);
    let penalty = delta / (a * a * a / (3.0 * ei) + 1.0 / k);
    assert!(c.in_contact && c.force[1] < 0.0, "{c:?}");
    assert!((-c.force[1] - penalty).abs() < 1e-5 * penalty, "F = {} N, penalty's {penalty} N", -c.force[1]);
    assert!((-c.force[1] - rigid).abs() < 1e-4 * rigid, "F = {} N, 3EIδ/a³ = {rigid} N", -c.force[1]);
    assert!((c.s - a).abs() < 1e-5, "contact at s = {} m", c.s);
    // A linear solve of a model with contacts is refused with the way out.
    let err = model.solve(&[], BcMethod::Elimination).unwrap_err().to_string();
    assert!(err.contains("contact #0 \"pole\"") && err.contains("--nonlinear"), "{err}");
}

/// At a push of 1e-4 d (2 µm at d = 20 mm) the pole touches the shaft's node "contact" and the
/// whisker-pole model is linear: its r(x) equals whole-whisker-curved.ron solved linearly with
/// the contact force as a point load at that node, to 1e-3 of the profile's scale (the
/// geometric nonlinearity is of the order of the shaft's turn at the pole, 3δ/2d ~ 1.5e-4).
#[test]
fn small_push_equals_the_linear_model_with_the_contact_force() {
    let model = load("whisker-pole.ron");
    let s = solve_nl(&model, &[("push_ratio", 1e-4)]);
    let c = fem_model::contacts::reports(&model, &s).unwrap().remove(0);
    assert!(c.in_contact && (c.xi - 1.0).abs() < 1e-9, "at the node \"contact\": {c:?}");
    let r_nl = FollicleResult::try_new(&model, &s).unwrap();
    let linear = load("whole-whisker-curved.ron");
    let set = [("contact_force_x", c.force[0]), ("contact_force_y", c.force[1])];
    let o: Vec<(usize, f64)> = set.iter().map(|(n, v)| (linear.parameters().index(n).unwrap(), *v)).collect();
    let l = linear.solve(&o, BcMethod::Elimination).unwrap();
    let r_lin = FollicleResult::try_new(&linear, &l).unwrap();
    let scale = r_lin.profile.r.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
    assert!(scale > 0.0);
    for (k, (a, b)) in r_nl.profile.r.iter().zip(&r_lin.profile.r).enumerate() {
        assert!((a - b).abs() < 1e-3 * scale, "sample {k}: nonlinear {a} vs linear {b} (scale {scale})");
    }
    assert!((r_nl.r_rs - r_lin.r_rs).abs() < 1e-3 * scale, "r(RS) {} vs {}", r_nl.r_rs, r_lin.r_rs);
}

/// At a large push (0.2 d): the pole's reactions are the contact force, the other supports
/// carry it back (their reactions sum to the contact force reversed), and the shaft, loaded by
/// nothing else, passes exactly the contact force and its moment about the deformed entrance
/// into the follicle. Equilibrium holds to the solver's residual tolerance 1e-8: checked to 1e-6.
#[test]
fn the_contact_force_balances_the_reactions_and_reaches_the_entrance() {
    let model = load("whisker-pole.ron");
    let s = solve_nl(&model, &[("push_ratio", 0.2)]);
    let c = fem_model::contacts::reports(&model, &s).unwrap().remove(0);
    let f = c.force[0].hypot(c.force[1]);
    assert!(c.in_contact && f > 0.0, "{c:?}");
    let map = model.dof_map();
    let pole = model.node("P", "test").unwrap();
    let mut others = [0.0; 2];
    for (k, con) in model.constraints().iter().enumerate() {
        let r = s.solution.reactions[k];
        let comp = match con.dof.kind {
            DofKind::Ux => 0,
            DofKind::Uy => 1,
            _ => continue,
        };
        if con.dof.node == pole {
            assert!((r - c.force[comp]).abs() < 1e-6 * f, "pole reaction {r} vs contact force {:?}", c.force);
        } else {
            others[comp] += r;
        }
    }
    for k in 0..2 {
        assert!((others[k] + c.force[k]).abs() < 1e-6 * f, "supports {others:?} vs contact {:?}", c.force);
    }
    let e = follicle_model::entrance::entrance(&model, &s).unwrap();
    let w4 = model.node("W4", "test").unwrap();
    let u = |kind| s.solution.displacements[map.index(Dof::new(w4, kind)).unwrap()];
    let p = s.instance.position(w4);
    let arm = [c.point[0] - p[0] - u(DofKind::Ux), c.point[1] - p[1] - u(DofKind::Uy)];
    let moment = arm[0] * c.force[1] - arm[1] * c.force[0];
    for k in 0..2 {
        assert!((e.force[k] - c.force[k]).abs() < 1e-6 * f, "entrance {:?} vs contact {:?}", e.force, c.force);
    }
    assert!((e.moment - moment).abs() < 1e-6 * moment.abs(), "entrance moment {} vs {moment}", e.moment);
}

/// The shipped study, on a reduced grid (2 distances × 3 pushes), runs nonlinearly at every
/// point, gives finite results, and writes its figures.
#[test]
fn the_whisker_pole_study_runs_with_finite_results() {
    let path = model_path("studies/whisker-pole.ron");
    let text = std::fs::read_to_string(&path).unwrap();
    let (d, push) = (
        "List([5e-3, 10e-3, 20e-3, 30e-3])",
        "List([0.003, 0.03, 0.06, 0.09, 0.12, 0.15, 0.18, 0.21, 0.24, 0.27, 0.30])",
    );
    assert!(text.contains(d) && text.contains(push), "the study's axes changed; update this test");
    let text = text.replace(d, "List([10e-3, 20e-3])").replace(push, "List([0.003, 0.1, 0.2])");
    let study = follicle_model::Study::from_ron(&text, &path).unwrap_or_else(|e| panic!("{e}"));
    let results = study.run(Some(1), false).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(results.points.len(), 6);
    for p in &results.points {
        assert!(p.outputs.iter().all(|v| v.is_finite()), "{:?}", p.outputs);
    }
    let col = |n: &str| results.column(n).unwrap_or_else(|| panic!("no column {n}"));
    let (fy, ey, rs) = (col("contact_fy"), col("entrance_fy"), col("r_rs"));
    for k in 0..fy.len() {
        // The entrance passes the contact force in (statics, as above).
        assert!((fy[k] - ey[k]).abs() < 1e-6 * fy[k].abs(), "point {k}: {} vs {}", fy[k], ey[k]);
        assert!(rs[k] != 0.0);
    }
    let fig = follicle_model::study_spec::FigureSpec::PushResponse {
        file: "r".into(),
        push: "pole_push".into(),
        group: "pole_distance".into(),
        r: "r_rs".into(),
        title: String::new(),
    };
    let figure = follicle_model::push_figure::figure(&results, &fig);
    assert_eq!(figure.series.len(), 4, "nonlinear and linear for each distance");
    let svg = fem_model::plot::Figure::svg(&figure, (1000, 640)).unwrap();
    // A reader's labels: no study names (`pole_push`, `pole_distance`, `r_rs`) anywhere.
    assert!(svg.contains("pole push (mm)") && svg.contains("r at the RS (µm)"), "axis labels");
    assert!(svg.contains("pole distance = 10 mm, linear (tangent at zero push)"), "legend");
    for name in ["pole_push", "pole_distance", "r_rs"] {
        assert!(!svg.contains(name), "internal name {name} in the figure");
    }
    // Each legend swatch is drawn as its line: thick (3 px) for the nonlinear curves, thin (1 px)
    // for the linear ones. The swatches are the last two-point polylines of the SVG (the legend
    // is drawn last; the curves have three points, the axes' lines come first).
    let swatch_widths: Vec<&str> = svg
        .split("<polyline")
        .skip(1)
        .map(|p| &p[..p.find("/>").unwrap()])
        .filter(|p| {
            p.split("points=\"")
                .nth(1)
                .is_some_and(|pts| pts.split('"').next().unwrap().split_whitespace().count() == 2)
        })
        .filter_map(|p| p.split("stroke-width=\"").nth(1).and_then(|w| w.split('"').next()))
        .collect();
    assert!(swatch_widths.len() >= 4, "{swatch_widths:?}");
    assert_eq!(swatch_widths[swatch_widths.len() - 4..], ["3", "1", "3", "1"], "{swatch_widths:?}");
}
