//! New models as files (issue: reuse): the follicle with eight springs, a row of three coupled
//! follicles and a whole whisker with a tapered shaft, all built from `models/luo2021.ron` with
//! `extends`, generators and includes, and checked against limiting cases and equilibrium.

use follicle_model::profile::{FollicleResult, reactions};
use follicle_model::{BcMethod, Model, Solution};
use integration_tests::{model_path, rel_diff};

fn load(name: &str) -> Model {
    follicle_model::load(model_path(name)).unwrap_or_else(|e| panic!("{name}: {e}"))
}

fn solve(model: &Model, set: &[(&str, f64)], bc: BcMethod) -> Solution {
    let pairs: Vec<(String, f64)> = set.iter().map(|(n, v)| (n.to_string(), *v)).collect();
    model.solve(&model.overrides(&pairs).unwrap(), bc).unwrap()
}

/// The value of DOF "node kind" in a solution.
fn dof(model: &Model, s: &Solution, node: &str, kind: fem_core::DofKind) -> f64 {
    let id = model.node_names().iter().position(|n| n == node).unwrap_or_else(|| panic!("no node {node}"));
    s.solution.displacements[model.dof_map().index(fem_core::Dof::new(fem_core::NodeId(id), kind)).unwrap()]
}

#[test]
fn every_shipped_model_loads_and_solves() {
    let dir = model_path("");
    let mut files: Vec<_> = std::fs::read_dir(&dir).unwrap().map(|e| e.unwrap().path()).collect();
    files.extend(std::fs::read_dir(dir.join("examples")).into_iter().flatten().map(|e| e.unwrap().path()));
    let models: Vec<_> = files.into_iter().filter(|p| p.extension().is_some_and(|e| e == "ron")).collect();
    assert!(models.len() >= 5, "{models:?}");
    for path in models {
        let model = follicle_model::load(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        if model.contacts().is_empty() {
            model.solve(&[], BcMethod::Elimination).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        } else {
            // Contacts act only in the nonlinear solve (a linear one is refused).
            let values = model.evaluate(&[]).unwrap();
            let o = fem_model::nonlinear::NonlinearOverrides::default();
            fem_model::nonlinear::solve(&model, &values, o, &mut |_, _| ())
                .unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        }
    }
}

#[test]
fn eight_springs_with_the_extra_four_at_zero_reproduce_the_baseline() {
    // Splitting a Hermite beam at a node is exact and a zero spring adds nothing, so the variant
    // must give the baseline to rounding. Two differently numbered and factored systems with a
    // condition number of ~1e9 (the wall is 1e4 times stiffer than the whisker, soft k5, k6) agree
    // to ~eps·cond; observed 1e-9 with both strategies, so the bound is 1e-7 (any modelling
    // difference, e.g. a misplaced node, shows up at 1e-3 or more).
    let base = load("luo2021.ron");
    let eight = load("luo2021-8springs.ron");
    assert_eq!(eight.elements().iter().filter(|e| e.is_spring()).count(), 10, "8 internal + k5, k6");
    let zero = [("ka", 0.0), ("kb", 0.0), ("kc", 0.0), ("kd", 0.0)];
    for bc in [BcMethod::Penalty, BcMethod::Elimination] {
        let tol = 1e-7;
        let sb = solve(&base, &[("k3", 2e5)], bc);
        let se = solve(&eight, &[zero[0], zero[1], zero[2], zero[3], ("k3", 2e5)], bc);
        let rb = FollicleResult::try_new(&base, &sb).unwrap();
        let re = FollicleResult::try_new(&eight, &se).unwrap();
        assert!(rel_diff(re.r_rs, rb.r_rs) < tol, "{bc:?}: {} vs {}", re.r_rs, rb.r_rs);
        for node in ["W1", "W2", "W3", "W4", "F1", "F4"] {
            for kind in [fem_core::DofKind::Uy, fem_core::DofKind::Rz] {
                let (a, b) = (dof(&eight, &se, node, kind), dof(&base, &sb, node, kind));
                assert!((a - b).abs() <= tol * b.abs().max(1e-9), "{bc:?} {node} {kind}: {a} vs {b}");
            }
        }
        // With the extra springs on, the profile changes (the file is not a no-op).
        let on = FollicleResult::try_new(&eight, &solve(&eight, &[("k3", 2e5)], bc)).unwrap();
        assert!(rel_diff(on.r_rs, rb.r_rs) > 1e-3);
    }
}

#[test]
fn uncoupled_whisker_row_is_one_follicle_and_still_neighbours() {
    let row = load("whisker-row.ron");
    let single = load("luo2021.ron");
    let s = solve(&row, &[("k_intrinsic", 0.0)], BcMethod::Penalty);
    let r = FollicleResult::try_new(&row, &s).unwrap();
    let r1 = FollicleResult::try_new(&single, &solve(&single, &[], BcMethod::Penalty)).unwrap();
    // Same equations, numbered differently: rounding only.
    assert!(rel_diff(r.r_rs, r1.r_rs) < 1e-9, "{} vs {}", r.r_rs, r1.r_rs);
    // The neighbours' equations are decoupled with zero right-hand side: exactly at rest.
    for (i, name) in row.node_names().iter().enumerate() {
        if name.starts_with("C1_") || name.starts_with("C3_") {
            for (j, d) in row.dof_map().dofs().iter().enumerate() {
                if d.node.0 == i {
                    assert_eq!(s.solution.displacements[j], 0.0, "{name} {}", d.kind);
                }
            }
        }
    }
}

#[test]
fn coupled_whisker_row_moves_the_neighbours_and_balances_forces() {
    let row = load("whisker-row.ron");
    let s = solve(&row, &[], BcMethod::Elimination);
    // The deflected follicle pulls its neighbours' walls along through the coupling springs.
    let u_c1 = dof(&row, &s, "C1_F4", fem_core::DofKind::Uy);
    let u_c2 = dof(&row, &s, "C2_F4", fem_core::DofKind::Uy);
    assert!(u_c1.abs() > 1e-3 * u_c2.abs(), "C1 apex {u_c1} vs C2 apex {u_c2}");
    // Symmetric row: C1 and C3 move alike (rounding only).
    let u_c3 = dof(&row, &s, "C3_F4", fem_core::DofKind::Uy);
    assert!(rel_diff(u_c1, u_c3) < 1e-9);
    // No external force: the ground reactions sum to zero (relative to their size).
    let r = reactions(&row, &s);
    let forces: Vec<f64> = r.iter().filter(|r| r.unit == "N").map(|r| r.value).collect();
    let scale = forces.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
    assert!(forces.iter().sum::<f64>().abs() < 1e-9 * scale);
    // Every follicle is reported. The neighbours' whiskers only follow their walls: r is at
    // rounding level and has no shape (C, no sign change), while the deflected one is S-shaped.
    assert_eq!(
        follicle_model::sections::follicles(&row).iter().map(|f| f.name.as_str()).collect::<Vec<_>>(),
        ["C2", "C1", "C3"]
    );
    let c1 = FollicleResult::try_new_for(&row, &s, 1).unwrap();
    let wall = c1.profile.f.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
    assert!(c1.r_rs.abs() < 1e-9 * wall, "r {} vs wall {}", c1.r_rs, wall);
    assert_eq!(c1.sign_changes, 0);
    assert_ne!(FollicleResult::try_new(&row, &s).unwrap().sign_changes, 0);
}

#[test]
fn whole_whisker_with_a_rigid_follicle_reduces_to_a_tapered_cantilever_on_its_supports() {
    // With k1..k6 → 1e12 N/m and a stiffer wall, the whisker inside the follicle is a continuous
    // beam pinned at W1..W4 (spans 0.2, 0.4, 0.4 mm); the shaft is a conical cantilever from W4.
    // A force P at distance a gives at the contact δ = δ_cone(a) + θ4·a, where the three-moment
    // equations (M1 = 0) give M2 = M4/11, M3 = −3 M4/11 and the end rotation of the last span
    // θ4 = L3 (M3 + 2 M4) / (6 EI) = 19 L3 M4 / (66 EI), M4 = P a; the cone's tip deflection is
    // δ_cone = 4P / (E π s³) [R1²/(3 R0³) − R1/R0² + 1/R0 − 1/(3 R1)], s = (R1 − R0)/a.
    // Tolerance 2e-3: the 20 Hermite elements of the cone (their error falls as h²; 1e-3 at 80
    // elements for a 15:1 taper, here a 1.9:1 taper) and the 1e-12 relative spring compliance.
    let model = load("whole-whisker.ron");
    let rigid = [("k1", 1e12), ("k2", 1e12), ("k3", 1e12), ("k4", 1e12), ("k_ext", 1e12), ("rigid_factor", 1e8)];
    let s = solve(&model, &rigid, BcMethod::Elimination);
    let p = |name: &str| s.instance.parameters[model.parameters().index(name).unwrap()];
    let (e, r0, a, force) = (p("E"), p("radius"), p("contact_distance"), p("contact_force"));
    let r1 = p("r_contact");
    let ei = e * std::f64::consts::PI * r0.powi(4) / 4.0;
    let slope = (r1 - r0) / a;
    let cone = 4.0 * force / (e * std::f64::consts::PI * slope.powi(3))
        * (r1 * r1 / (3.0 * r0.powi(3)) - r1 / (r0 * r0) + 1.0 / r0 - 1.0 / (3.0 * r1));
    let l3 = p("x_entrance") - p("x_rs");
    let theta4 = 19.0 * l3 * force * a / (66.0 * ei);
    let expected = cone + theta4 * a;
    let got = dof(&model, &s, "contact", fem_core::DofKind::Uy);
    assert!(rel_diff(got, expected) < 2e-3, "contact deflection {got} vs {expected}");
    // The rotation at the entrance alone (the follicle's share) matches θ4 to the same order.
    let theta = dof(&model, &s, "W4", fem_core::DofKind::Rz);
    assert!(rel_diff(theta, theta4) < 2e-3, "θ8 {theta} vs {theta4}");
}

#[test]
fn whole_whisker_reactions_balance_the_contact_force() {
    let model = load("whole-whisker.ron");
    let s = solve(&model, &[], BcMethod::Penalty);
    let force = s.instance.parameters[model.parameters().index("contact_force").unwrap()];
    let r = reactions(&model, &s);
    let total: f64 = r.iter().map(|r| r.value).sum::<f64>() + force;
    // ΣF = 0: rounding relative to the reactions (each ~ the force times lever ratios ~20 mm/1 mm).
    let scale = r.iter().fold(force.abs(), |m, r| m.max(r.value.abs()));
    assert!(total.abs() < 1e-9 * scale, "ΣF = {total}");
    // A contact outside maps to a deformation inside: r(RS) is not zero.
    let f = FollicleResult::try_new(&model, &s).unwrap();
    assert!(f.r_rs.abs() > 1e-9);
}

#[test]
fn composition_errors_name_the_file_and_the_problem() {
    let dir = std::env::temp_dir().join(format!("follicle-compose-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let base = model_path("luo2021.ron");
    let write = |name: &str, text: String| {
        let p = dir.join(name);
        std::fs::write(&p, text).unwrap();
        p
    };
    let header = |extends: &str| format!("Model(schema_version: 1, name: \"v\", extends: \"{extends}\", ");
    let cases = [
        (header(base.to_str().unwrap()) + "remove: [\"k9\"])", vec!["remove", "\"k9\""]),
        (
            header(base.to_str().unwrap())
                + "generators: [BeamChain(name: \"s\", from: \"W4\", to: \"nowhere\", count: 3, youngs_modulus: \"E\", \
                   section: Circular(radius: \"radius\"))])",
            vec!["generator #1", "unknown node \"nowhere\""],
        ),
        (
            header(base.to_str().unwrap())
                + "generators: [BeamChain(name: \"s\", from: \"W4\", to: \"W5\", count: 0, youngs_modulus: \"E\", \
                   section: Circular(radius: \"radius\"))])",
            vec!["count", "at least 1"],
        ),
        (header("missing.ron") + ")", vec!["missing.ron"]),
        (header("self.ron") + ")", vec!["circular inclusion"]),
        (
            header(base.to_str().unwrap())
                + "parameters: [Param(name: \"k5\", value: \"k_ext / (k6_over_k5 - k6_over_k5)\", unit: \"N/m\")])",
            vec!["parameter \"k5\"", "inf"],
        ),
    ];
    for (i, (text, needles)) in cases.iter().enumerate() {
        let name = if text.contains("self.ron") { "self.ron".to_string() } else { format!("case{i}.ron") };
        let path = write(&name, text.clone());
        let err = follicle_model::load(&path).map(|_| ()).unwrap_err().to_string();
        for n in needles {
            assert!(err.contains(n), "case {i}: `{n}` missing from: {err}");
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn load_cases_add_prescribed_motions_and_unknown_cases_are_named() {
    let path = model_path("whole-whisker.ron");
    let moved = Model::load::<follicle_model::Follicle>(&path, Some("contact_displacement")).unwrap();
    let s = moved.solve(&[], BcMethod::Elimination).unwrap();
    let target = s.instance.parameters[moved.parameters().index("contact_displacement").unwrap()];
    // Elimination imposes the value exactly.
    assert_eq!(dof(&moved, &s, "contact", fem_core::DofKind::Uy), target);
    // The paper's stimulus on the whole whisker: θ8 = −10° at the entrance.
    let rotated = Model::load::<follicle_model::Follicle>(&path, Some("entrance_rotation")).unwrap();
    let s = rotated.solve(&[], BcMethod::Elimination).unwrap();
    assert!((dof(&rotated, &s, "W4", fem_core::DofKind::Rz) - (-10f64).to_radians()).abs() < 1e-15);
    let err = Model::load::<follicle_model::Follicle>(&path, Some("nope")).unwrap_err().to_string();
    assert!(err.contains("no load case \"nope\"") && err.contains("contact_displacement"), "{err}");
}
