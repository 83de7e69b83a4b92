//! The follicle in space (issue #11, item 6): models/luo2021-3d.ron against the planar
//! luo2021.ron.
//!
//! The members lie along x, so the space model's stiffness splits exactly into the y system
//! (Uy, Rz: the planar model with k1 … k6) and the z system (Uz, −Ry: the planar model with
//! k1_dv … k6_dv), plus axial and torsion parts no load reaches. The entrance rotation θ about
//! (0, −sin φ, cos φ) drives the y system with θ cos φ and the z system with θ sin φ. Hence, by
//! linearity, r_y(x) = cos φ r_planar(x; k) and r_z(x) = sin φ r_planar(x; k_dv): with equal
//! stiffness the planar solution rotated by φ, with unequal stiffness a vector off the plane.

use fem_core::{Dof, DofKind};
use fem_model::{BcMethod, Model, Solution};
use follicle_model::Follicle;
use follicle_model::profile::FollicleResult;

fn load(name: &str) -> Model {
    Model::load::<Follicle>(integration_tests::model_path(name), None).unwrap_or_else(|e| panic!("{e}"))
}

fn solve(model: &Model, set: &[(&str, f64)], bc: BcMethod) -> (Solution, FollicleResult) {
    let overrides: Vec<(usize, f64)> = set.iter().map(|(n, v)| (model.parameters().index(n).unwrap(), *v)).collect();
    let s = model.solve(&overrides, bc).unwrap_or_else(|e| panic!("{e}"));
    let r = FollicleResult::try_new(model, &s).unwrap();
    (s, r)
}

fn dof(model: &Model, s: &Solution, node: &str, kind: DofKind) -> f64 {
    let id = model.node(node, "test").unwrap();
    s.solution.displacements[model.dof_map().index(Dof::new(id, kind)).unwrap()]
}

fn scale(v: &[f64]) -> f64 {
    v.iter().fold(0.0_f64, |m, x| m.max(x.abs()))
}

/// |a_k − b_k| ≤ rel · scale for every sample.
fn assert_close(a: &[f64], b: &[f64], scale: f64, rel: f64, what: &str) {
    assert!(scale > 0.0);
    for (k, (x, y)) in a.iter().zip(b).enumerate() {
        assert!((x - y).abs() <= rel * scale, "{what}: sample {k}: {x} vs {y}");
    }
}

const NODES: [&str; 9] = ["W1", "W2", "W3", "W4", "W5", "F1", "F2", "F3", "F4"];

#[test]
fn with_equal_stiffness_the_space_follicle_is_the_planar_one_rotated() {
    let (space, planar) = (load("luo2021-3d.ron"), load("luo2021.ron"));
    for bc in [BcMethod::Penalty, BcMethod::Elimination] {
        let (sp, p) = solve(&planar, &[], bc);
        let s_p = scale(&p.profile.r);
        for phi_deg in [0.0, 30.0, 90.0, 135.0, 250.0_f64] {
            let (ss, s) = solve(&space, &[("phi_deg", phi_deg)], bc);
            let what = format!("{bc:?}, phi = {phi_deg} deg");
            // Two solves of the same bending systems in other DOF orders, with the rotation's
            // components scaled by cos φ and sin φ: rounding, far below 1e-9 of the profile.
            assert_close(&s.profile.r, &p.profile.r, s_p, 1e-9, &format!("{what}: r along phi"));
            let t = s.transverse.as_ref().expect("a Space follicle reports the vector");
            assert_close(&t.r_across, &vec![0.0; t.r_across.len()], s_p, 1e-9, &format!("{what}: r across"));
            assert!((t.r_rs_magnitude - p.r_rs.abs()).abs() <= 1e-9 * p.r_rs.abs(), "{what}");
            let phi = phi_deg.to_radians();
            // r(RS) > 0 points along +φ: its angle is φ (mod 2π).
            let turn = (t.r_rs_angle - phi).rem_euclid(std::f64::consts::TAU);
            assert!(turn.min(std::f64::consts::TAU - turn) <= 1e-9, "{what}: angle {}", t.r_rs_angle);
            assert_eq!(s.shape, p.shape, "{what}");
            // Every node: (Uy, Uz) = u_planar (cos φ, sin φ), (Rz, −Ry) = θ_planar (cos φ, sin φ).
            let nodal = |n: &str, k: DofKind| dof(&space, &ss, n, k);
            let u_scale = NODES.iter().map(|n| dof(&planar, &sp, n, DofKind::Uy).abs()).fold(0.0, f64::max);
            let t_scale = NODES.iter().map(|n| dof(&planar, &sp, n, DofKind::Rz).abs()).fold(0.0, f64::max);
            for n in NODES {
                let (u, th) = (dof(&planar, &sp, n, DofKind::Uy), dof(&planar, &sp, n, DofKind::Rz));
                let (s, c) = phi.sin_cos();
                for (got, want, sc) in [
                    (nodal(n, DofKind::Uy), u * c, u_scale),
                    (nodal(n, DofKind::Uz), u * s, u_scale),
                    (nodal(n, DofKind::Rz), th * c, t_scale),
                    (-nodal(n, DofKind::Ry), th * s, t_scale),
                ] {
                    assert!((got - want).abs() <= 1e-9 * sc, "{what}: {n}: {got} vs {want}");
                }
            }
        }
    }
}

#[test]
fn with_unequal_stiffness_the_whisker_leaves_the_plane_of_deflection() {
    // The RS ten times stiffer dorsoventrally (Fig 8's k3 range), and the external support
    // softer: two planar solutions give the two components.
    let (space, planar) = (load("luo2021-3d.ron"), load("luo2021.ron"));
    let dv = [("k3", 1e6), ("k_ext", 3e3)];
    let (_, p_rc) = solve(&planar, &[], BcMethod::Penalty);
    let (_, p_dv) = solve(&planar, &dv, BcMethod::Penalty);
    for phi_deg in [20.0, 45.0, 70.0_f64] {
        let (_, s) =
            solve(&space, &[("phi_deg", phi_deg), ("k3_dv", dv[0].1), ("k_ext_dv", dv[1].1)], BcMethod::Penalty);
        let (sn, cs) = phi_deg.to_radians().sin_cos();
        // r_y = cos φ r_rc, r_z = sin φ r_dv; along φ: cos φ r_y + sin φ r_z; across: −sin φ r_y + cos φ r_z.
        let along: Vec<f64> =
            p_rc.profile.r.iter().zip(&p_dv.profile.r).map(|(a, b)| cs * cs * a + sn * sn * b).collect();
        let across: Vec<f64> = p_rc.profile.r.iter().zip(&p_dv.profile.r).map(|(a, b)| sn * cs * (b - a)).collect();
        let sc = scale(&p_rc.profile.r).max(scale(&p_dv.profile.r));
        let what = format!("phi = {phi_deg} deg");
        assert_close(&s.profile.r, &along, sc, 1e-9, &format!("{what}: along"));
        let t = s.transverse.as_ref().unwrap();
        assert_close(&t.r_across, &across, sc, 1e-9, &format!("{what}: across"));
        let (ry, rz) = (cs * p_rc.r_rs, sn * p_dv.r_rs);
        assert!((t.r_rs_magnitude - ry.hypot(rz)).abs() <= 1e-9 * sc, "{what}: |r|");
        assert!((t.r_rs_angle - rz.atan2(ry)).abs() <= 1e-9, "{what}: angle {} vs {}", t.r_rs_angle, rz.atan2(ry));
        // Out of the plane: the stiffer RS direction gives way less, so r turns toward y.
        assert!(t.r_rs_across.abs() > 0.05 * t.r_rs_magnitude, "{what}: r stays in the plane");
        assert!(t.r_rs_angle < phi_deg.to_radians(), "{what}");
    }
}

#[test]
fn space_only_fields_say_they_need_a_space_model() {
    let path = integration_tests::model_path("luo2021.ron");
    let text = std::fs::read_to_string(&path).unwrap().replacen("rs: \"x_rs\",", "rs: \"x_rs\", direction: 0.5,", 1);
    let err = Model::from_ron_with::<Follicle>(&text, &path.display().to_string()).unwrap_err().to_string();
    assert!(err.contains("follicle field direction") && err.contains("dimension: Space"), "{err}");
}

#[test]
fn the_transient_probe_reads_r_along_the_same_direction() {
    // The probe's r(x) of a displacement vector is the static result's r for the static one.
    let space = load("luo2021-3d.ron");
    let (s, r) = solve(&space, &[("phi_deg", 40.0), ("k3_dv", 1e6)], BcMethod::Penalty);
    let probe = follicle_model::probe::FollicleProbe::try_new(&space, &s.instance).unwrap();
    for (k, &x) in r.profile.x.iter().enumerate().step_by(50) {
        let p = probe.r(&s.solution.displacements, x).unwrap();
        // The same cubic Hermite evaluation of the same projected nodal values.
        assert!((p - r.profile.r[k]).abs() <= 1e-12 * scale(&r.profile.r), "x = {x}: {p} vs {}", r.profile.r[k]);
    }
}

#[test]
fn the_phi_study_records_the_vector_of_each_point() {
    // Every point of models/studies/luo2021-3d-phi.ron against a single solve at its values.
    let study = follicle_model::Study::from_file(integration_tests::model_path("studies/luo2021-3d-phi.ron")).unwrap();
    let results = study.run(Some(2), false).unwrap();
    assert_eq!(results.points.len(), 50, "2 values of k3_dv x 25 of phi");
    let col = |n: &str| results.column(n).unwrap_or_else(|| panic!("no column {n}"));
    let (k3, phi) = (col("k3_dv"), col("phi_deg"));
    let (along, across, magnitude, angle) = (col("r_rs"), col("r_rs_across"), col("r_rs_magnitude"), col("r_rs_angle"));
    let space = load("luo2021-3d.ron");
    for k in (0..50).step_by(7) {
        let (_, r) = solve(&space, &[("phi_deg", phi[k]), ("k3_dv", k3[k])], BcMethod::Penalty);
        let t = r.transverse.unwrap();
        // The same model at the same point; the study's sweep solver reuses what the varied
        // parameters leave unchanged, so the two differ by rounding (1e-12 seen), not more.
        for (got, want) in [(along[k], r.r_rs), (across[k], t.r_rs_across), (magnitude[k], t.r_rs_magnitude)] {
            assert!((got - want).abs() <= 1e-9 * r.r_rs.abs().max(t.r_rs_magnitude), "point {k}: {got} vs {want}");
        }
        assert!((angle[k] - t.r_rs_angle).abs() <= 1e-9, "point {k}");
    }
    // Components other than `Along` need a Space follicle.
    let text = std::fs::read_to_string(integration_tests::model_path("studies/luo2021-3d-phi.ron"))
        .unwrap()
        .replace("../luo2021-3d.ron", "../luo2021.ron")
        .replace("Param(name: \"k3_dv\", values: List([1e5, 1e6])),", "")
        .replace("Param(name: \"phi_deg\"", "Param(name: \"k3\"");
    let path = integration_tests::model_path("studies/planar.ron");
    let err = follicle_model::Study::from_ron(&text, &path).unwrap_err().to_string();
    assert!(err.contains("field component") && err.contains("dimension: Space"), "{err}");
}
