//! Nonlinear statics through the model layer (tracker issue 13, items 2 and 3): the shipped
//! example models against published tables and closed forms, the linear limit, and the errors.

use fem_core::{Dof, DofKind};
use fem_model::nonlinear::{NonlinearOverrides, NonlinearReport, solve};
use fem_model::{BcMethod, Model, Solution};
use integration_tests::model_path;

fn load(name: &str) -> Model {
    Model::from_file(model_path(name)).unwrap_or_else(|e| panic!("{e}"))
}

fn run(model: &Model, set: &[(&str, f64)]) -> Result<(Solution, NonlinearReport), fem_model::ModelError> {
    let pairs: Vec<(String, f64)> = set.iter().map(|(n, v)| (n.to_string(), *v)).collect();
    let values = model.evaluate(&model.overrides(&pairs)?)?;
    solve(model, &values, NonlinearOverrides::default(), &mut |_, _| ())
}

fn value(model: &Model, s: &Solution, node: &str, kind: DofKind) -> f64 {
    let i = model.dof_map().index(Dof::new(model.node(node, "test").unwrap(), kind)).unwrap();
    s.solution.displacements[i]
}

#[test]
fn the_elastica_model_matches_the_published_table() {
    let model = load("examples/elastica.ron");
    // Mattiasson (1981), Table 1: (L − x)/L, y/L, θ (rad) at the tip; L = 1 m. The 40-element
    // mesh's h² error is ~1e-5 at α = 1 and ~1e-4 at α = 10 (fem-elements' large_deflection
    // test measures 1.5e-4 with 32 elements, ×(32/40)²), plus the table's rounding 5e-6.
    for (alpha, table, tol) in [(1.0, [0.05643, 0.30172, 0.46135], 5e-5), (10.0, [0.55500, 0.81061, 1.43029], 1.5e-4)] {
        let (s, report) = run(&model, &[("alpha", alpha)]).unwrap();
        let tip = [
            -value(&model, &s, "tip", DofKind::Ux),
            value(&model, &s, "tip", DofKind::Uy),
            value(&model, &s, "tip", DofKind::Rz),
        ];
        for (got, want) in tip.iter().zip(table) {
            assert!((got - want).abs() < tol, "α = {alpha}: tip {tip:?}, table {table:?}");
        }
        assert_eq!(report.load_factors.len(), 10);
        assert_eq!(report.corotational_elements, 40);
        // The root reactions balance the dead tip load in its final position.
        let p = alpha * 200e9 * std::f64::consts::PI * 5e-3f64.powi(4) / 4.0;
        assert!((s.solution.reactions[1] + p).abs() < 1e-6 * p);
        assert!((s.solution.reactions[2] + p * (1.0 - tip[0])).abs() < 1e-6 * p);
    }
}

#[test]
fn the_roll_up_model_closes_into_a_circle_with_a_total_tip_rotation_of_2_pi() {
    let model = load("examples/roll-up.ron");
    let pi = std::f64::consts::PI;
    for turns in [0.5, 1.0] {
        let (s, _) = run(&model, &[("turns", turns)]).unwrap();
        let (x, y) = (1.0 + value(&model, &s, "tip", DofKind::Ux), value(&model, &s, "tip", DofKind::Uy));
        let theta = value(&model, &s, "tip", DofKind::Rz);
        // The polygon of 40 equal chords turning by 2π·turns: for one turn the tip is back at
        // the root; for half a turn at the top of the circle, (0, 2R), R = h/(2 sin(φ/2)).
        let phi = 2.0 * pi * turns / 40.0;
        let r = (1.0 / 40.0) / (2.0 * (phi / 2.0).sin());
        let want = if turns == 1.0 { (0.0, 0.0) } else { (0.0, 2.0 * r) };
        assert!((x - want.0).abs() < 1e-8 && (y - want.1).abs() < 1e-8, "turns {turns}: tip ({x}, {y})");
        assert!((theta - 2.0 * pi * turns).abs() < 1e-8, "turns {turns}: tip rotation {theta}, not wrapped");
    }
}

#[test]
fn the_von_mises_truss_follows_its_closed_form_through_the_snap() {
    let model = load("examples/von-mises-truss.ron");
    let (s, report) = run(&model, &[]).unwrap();
    let (a, h, ea) = (1.0f64, 0.2f64, 200e9 * 1e-4);
    let l0 = a.hypot(h);
    let closed = |w: f64| {
        let l = a.hypot(h - w);
        2.0 * ea * (l0 - l) / l0 * (h - w) / l
    };
    let peak = closed(h * (1.0 - 1.0 / 3f64.sqrt()));
    assert_eq!(report.control, "displacement");
    for (t, lambda) in report.path.iter().zip(&report.load_factors) {
        let w = 2.5 * h * t;
        // λ is the apex force in N; to the Newton tolerance (1e-8 relative) of the peak.
        assert!((lambda - closed(w)).abs() < 1e-7 * peak, "w = {w}: {lambda} vs {}", closed(w));
    }
    assert!(report.load_factors.iter().any(|&l| l < -0.5 * peak), "the negative branch was followed");
    assert!((value(&model, &s, "apex", DofKind::Uy) + 2.5 * h).abs() < 1e-12);
}

#[test]
fn under_load_control_past_the_limit_the_error_names_the_last_load_factor() {
    let text = std::fs::read_to_string(model_path("examples/von-mises-truss.ron")).unwrap();
    let text = text.replace(r#"control: Displacement(node: "apex", dof: Uy, value: "-2.5 * rise")"#, "control: Load");
    assert!(text.contains("control: Load"));
    let model = Model::from_ron(&text, "von-mises-load.ron").unwrap();
    // The closed-form limit load (≈ 59 kN near w = h(1 − 1/√3)), sampled finely; ask 1.5 times
    // it: the last converged load factor is just below 1/1.5 (within the smallest step, 1e-4).
    let (a, h, ea) = (1.0f64, 0.2f64, 200e9 * 1e-4);
    let closed = |w: f64| 2.0 * ea * (a.hypot(h) - a.hypot(h - w)) / a.hypot(h) * (h - w) / a.hypot(h - w);
    let peak = (0..=100_000).map(|i| closed(h * i as f64 / 1e5)).fold(0.0, f64::max);
    let err = run(&model, &[("reference_load", 1.5 * peak)]).unwrap_err().to_string();
    assert!(err.contains("stopped at load factor 0.66"), "{err}");
    assert!(err.contains("displacement control"), "{err}");
}

#[test]
fn at_small_loads_the_model_solves_as_the_linear_one() {
    let model = load("examples/elastica.ron");
    let alpha = 1e-6;
    let (s, _) = run(&model, &[("alpha", alpha)]).unwrap();
    let overrides = model.overrides(&[("alpha".to_string(), alpha)]).unwrap();
    let linear = model.solve(&overrides, BcMethod::Elimination).unwrap();
    let scale = linear.solution.displacements.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    for (i, (a, b)) in s.solution.displacements.iter().zip(&linear.solution.displacements).enumerate() {
        // The only first-order difference is the second-order shortening along x, ~0.2 α of
        // the deflection; across the axis and in rotation they agree to the Newton tolerance.
        let tol = if model.dof_map().dofs()[i].kind == DofKind::Ux { 0.3 * alpha } else { 1e-8 };
        assert!((a - b).abs() <= tol * scale, "DOF {i}: nonlinear {a}, linear {b}");
    }
}

#[test]
fn bad_nonlinear_settings_are_refused_with_their_location() {
    let text = std::fs::read_to_string(model_path("examples/von-mises-truss.ron")).unwrap();
    let cases = [
        ("analysis: Nonlinear(steps: 25,", "analysis: Nonlinear(steps: 0,", "steps = 0 is invalid"),
        (r#"node: "apex", dof: Uy"#, r#"node: "left", dof: Uy"#, "is constrained"),
        (r#"node: "apex", dof: Uy"#, r#"node: "nowhere", dof: Uy"#, "unknown node \"nowhere\""),
        ("analysis: Nonlinear(steps: 25,", "analysis: Nonlinear(stepz: 25,", "stepz"),
    ];
    for (from, to, needle) in cases {
        let bad = text.replace(from, to);
        assert_ne!(bad, text, "{from}");
        let err = Model::from_ron(&bad, "bad.ron").and_then(|m| run(&m, &[]).map(|_| ()));
        let err = err.unwrap_err().to_string();
        assert!(err.contains(needle) && err.contains("bad.ron"), "{to}: {err}");
    }
}

/// r at the RS (m) and the spring forces (N, tension positive) of a follicle solve.
fn follicle_r_rs(model: &Model, theta_deg: f64, ratio: f64, nonlinear: bool) -> (f64, Vec<f64>, Vec<f64>) {
    let set = [("theta_deg", theta_deg), ("k6_over_k5", ratio)];
    let solution = if nonlinear {
        run(model, &set).unwrap().0
    } else {
        let pairs: Vec<(String, f64)> = set.iter().map(|(n, v)| (n.to_string(), *v)).collect();
        model.solve(&model.overrides(&pairs).unwrap(), BcMethod::Elimination).unwrap()
    };
    let r = follicle_model::profile::FollicleResult::try_new(model, &solution).unwrap();
    let forces = fem_model::results::spring_forces(model, &solution).iter().map(|f| f.force).collect();
    (r.r_rs, forces, solution.solution.displacements)
}

#[test]
fn a_compression_only_apex_support_breaks_the_push_direction_symmetry_of_fig_7f() {
    let pushing = follicle_model::load(model_path("luo2021-pushing-muscle.ron")).unwrap();
    let baseline = follicle_model::load(model_path("luo2021.ron")).unwrap();
    // Fig 7F's ends and middle of k6/k5.
    for ratio in [0.05, 1.0, 20.0] {
        // Pushed into the muscle: the linear solution already compresses k6 (force < 0), so it
        // satisfies the compression-only law and is the nonlinear solution too (to the Newton
        // tolerance).
        let (r_lin, f_lin, u_lin) = follicle_r_rs(&baseline, 10.0, ratio, false);
        assert!(f_lin[5] < 0.0, "k6 compressed in the linear solution");
        let (r_nl, f_nl, u_nl) = follicle_r_rs(&pushing, 10.0, ratio, true);
        let scale = u_lin.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        assert!(u_lin.iter().zip(&u_nl).all(|(a, b)| (a - b).abs() <= 1e-8 * scale), "k6/k5 = {ratio}");
        assert!((r_nl - r_lin).abs() <= 1e-8 * r_lin.abs() + 1e-15, "k6/k5 = {ratio}: {r_nl} vs {r_lin}");
        assert!((f_nl[5] - f_lin[5]).abs() <= 1e-6 * f_lin[5].abs());
        // Pushed away: k6 stretched, slack, carries nothing; the follicle then turns about its
        // base spring k5 as a rigid body (that motion strains nothing), so no spring carries
        // load and r vanishes at the RS (to rounding of the 10° rotation's displacements)
        // where the linear model has r ≠ 0.
        let (r_lin, _, _) = follicle_r_rs(&baseline, -10.0, ratio, false);
        let (r_nl, f_nl, _) = follicle_r_rs(&pushing, -10.0, ratio, true);
        assert_eq!(f_nl[5], 0.0, "k6/k5 = {ratio}: a slack spring has no force");
        assert!(r_lin > 1e-6 && r_nl.abs() < 1e-9 * r_lin, "k6/k5 = {ratio}: r {r_nl} (linear {r_lin})");
        assert!(f_nl.iter().all(|f| f.abs() < 1e-9), "k6/k5 = {ratio}: {f_nl:?}");
    }
}

#[test]
fn spring_laws_are_checked_where_they_are_declared() {
    let text = std::fs::read_to_string(model_path("examples/von-mises-truss.ron")).unwrap();
    // A bilinear DOF spring from the apex to the left support: parses and solves.
    let spring = r#"Spring(name: "s", from: "apex", to: "left", stiffness: 1e3, dof: Ux,
        law: Bilinear(stiffness_2: 1e4, transition: 0.01)),"#;
    let ok = text.replace("elements: [", &format!("elements: [{spring}"));
    assert!(Model::from_ron(&ok, "ok.ron").and_then(|m| run(&m, &[]).map(|_| ())).is_ok());
    for (law, needle) in [
        ("law: ExponentialToe(toe_elongation: 0.0)", "toe_elongation"),
        ("law: Sticky", "Sticky"),
        ("law: CompressionOnly, direction: BetweenNodes", "needs a `dof` spring"),
    ] {
        let bad = text.replace(
            "elements: [",
            &format!(r#"elements: [Spring(name: "s", from: "apex", to: "left", stiffness: 1e3, {law}),"#),
        );
        let err = Model::from_ron(&bad, "bad.ron").map(|_| ()).unwrap_err().to_string();
        assert!(err.contains(needle) && err.contains("bad.ron"), "{law}: {err}");
    }
}

#[test]
fn the_fig_7f_pushing_study_runs_nonlinearly_and_splits_by_push_direction() {
    let dir = integration_tests::default_studies_dir();
    let pushing = follicle_model::Study::from_file(dir.join("fig7f-pushing.ron")).unwrap();
    let results = pushing.run(Some(1), false).unwrap();
    let (theta, r) = (results.column("theta_deg").unwrap(), results.column("r_rs").unwrap());
    let fig7f = follicle_model::Study::from_file(dir.join("fig7f.ron")).unwrap();
    let linear = fig7f.run(Some(1), false).unwrap();
    let r_linear = linear.column("r_rs").unwrap();
    assert_eq!(r.len(), 2 * r_linear.len());
    let n = r_linear.len();
    // Away from the muscle (−10°, the baseline's direction): k6 slack, a rigid pivot, r = 0 to
    // rounding where Fig 7F's linear model has 1.5 to 3 µm.
    assert!(theta[..n].iter().all(|&t| t == -10.0));
    assert!(r[..n].iter().zip(&r_linear).all(|(a, b)| a.abs() < 1e-9 * b.abs()), "{r:?}");
    // Into it (+10°): the linear model mirrored, r(+θ) = −r(−θ), to the penalty method's 1e-7
    // relative (fig7f.ron solves with the paper's penalty; the nonlinear solve eliminates).
    assert!(r[n..].iter().zip(&r_linear).all(|(a, b)| (a + b).abs() < 1e-6 * b.abs()), "{r:?}");
}

/// The internal-force diagrams after a nonlinear solve draw the forces the elements carry in
/// their final position. The elastica at α = 10 (tip rotation θ = 1.43 rad under a dead
/// vertical tip load P): at the clamped root the chord-frame moment is the root reaction
/// (equilibrium of the converged state), and the last element, turned by about θ, carries an
/// axial force of P sin θ (the moment vanishes at the free tip, so its chord is turned by θ to
/// within a fraction of an element's curvature). The linear forces of the final displacements,
/// which the diagram drew before, read the rigid turn as stretch: many times P.
#[test]
fn the_internal_force_diagrams_of_a_nonlinear_solve_carry_the_chord_forces() {
    let model = load("examples/elastica.ron");
    let (s, _) = run(&model, &[("alpha", 10.0)]).unwrap();
    let linear = fem_model::diagrams::figure_member_forces(&model, &s);
    let mut chord = linear.clone();
    fem_model::nonlinear::chord_member_forces_into(&model, &s, &mut chord);
    let root_reaction = s.solution.reactions[2].abs();
    let m_chord = chord[0].moment[0].abs();
    // Equilibrium of the converged state: to the Newton tolerance (1e-8 relative, with margin).
    assert!((m_chord / root_reaction - 1.0).abs() < 1e-6, "chord {m_chord}, reaction {root_reaction}");
    let p = 10.0 * 200e9 * std::f64::consts::PI * 5e-3f64.powi(4) / 4.0;
    let theta = value(&model, &s, "tip", DofKind::Rz);
    let last = chord.len() - 1;
    let (n_chord, n_linear) = (chord[last].axial[0].abs(), linear[last].axial[0].abs());
    // The chord's turn differs from θ by about κ h / 2 near the tip (κ → 0 there): 1 % is ample.
    assert!((n_chord / (p * theta.sin()).abs() - 1.0).abs() < 0.01, "chord N {n_chord}, P sin θ {}", p * theta.sin());
    assert!(n_linear > 10.0 * p, "linear N {n_linear}, P {p}");
    assert!(fem_model::diagrams::internal_force_diagrams_of(&model, &chord).is_some());
}
