//! The curved whisker (issue #11, item 5): models/whole-whisker-curved.ron, a tapered shaft
//! along y = a ξ² outside the follicle of luo2021.ron, pushed along its normal at a contact.
//!
//! Checks: a = 0 is the straight whole-whisker.ron; mirroring the curve and the load mirrors
//! r(x); and a second method for every a: the shaft is a cantilever hanging from the entrance,
//! so by statics the follicle feels exactly the contact force's resultant at the entrance, the
//! shear V = F_y and the moment M = F_y ξc − F_x yc (about W4, contact at (ξc, yc) from it). The
//! follicle alone, loaded by (V, M) at W4 and solved as a Line model, must give the same r(x).

use fem_model::{BcMethod, Model};
use follicle_model::Follicle;
use follicle_model::profile::FollicleResult;

/// The curved model with parameters `set` (name, SI value).
fn curved(set: &[(&str, f64)]) -> (Model, Vec<f64>, FollicleResult) {
    let path = integration_tests::model_path("whole-whisker-curved.ron");
    let model = Model::load::<Follicle>(&path, None).unwrap_or_else(|e| panic!("{e}"));
    solve(model, set)
}

fn solve(model: Model, set: &[(&str, f64)]) -> (Model, Vec<f64>, FollicleResult) {
    let overrides: Vec<(usize, f64)> = set.iter().map(|(n, v)| (model.parameters().index(n).unwrap(), *v)).collect();
    let values = model.evaluate(&overrides).unwrap();
    let s = model.solve(&overrides, BcMethod::Elimination).unwrap_or_else(|e| panic!("{e}"));
    let r = FollicleResult::try_new(&model, &s).unwrap();
    (model, values, r)
}

fn param(model: &Model, values: &[f64], name: &str) -> f64 {
    values[model.parameters().index(name).unwrap_or_else(|| panic!("no parameter {name}"))]
}

/// |a − b| ≤ rel · max |b| over the profile (r is near zero at places, so the bound is relative
/// to the profile's scale, not pointwise).
fn assert_profiles_close(a: &[f64], b: &[f64], sign: f64, rel: f64, what: &str) {
    let scale = b.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
    assert!(scale > 0.0, "{what}: a zero profile proves nothing");
    for (k, (x, y)) in a.iter().zip(b).enumerate() {
        assert!((x - sign * y).abs() <= rel * scale, "{what}: sample {k}: {x} vs {}", sign * y);
    }
}

#[test]
fn a_straight_curve_is_the_straight_whole_whisker() {
    let (_, _, c) = curved(&[("a", 0.0)]);
    let path = integration_tests::model_path("whole-whisker.ron");
    let straight = Model::load::<Follicle>(&path, None).unwrap();
    let (_, _, s) = solve(straight, &[]);
    assert_eq!(c.profile.x, s.profile.x);
    // The same bending system (Plane adds uncoupled axial DOFs) in another DOF order: rounding.
    assert_profiles_close(&c.profile.r, &s.profile.r, 1.0, 1e-9, "a = 0 vs whole-whisker.ron");
    assert_eq!(c.shape, s.shape);
}

#[test]
fn mirroring_curve_and_load_mirrors_r() {
    for a in [5.0, 20.0] {
        let (_, _, p) = curved(&[("a", a)]);
        let (_, _, m) = curved(&[("a", -a), ("contact_force", 1e-5)]);
        // The mirror image about the x axis: the same system with y → −y, so r → −r to rounding.
        assert_profiles_close(&m.profile.r, &p.profile.r, -1.0, 1e-9, &format!("mirror at a = {a}"));
        // Linearity: the same push on the mirrored whisker, i.e. with the curvature instead of
        // against it, gives the same r(x).
        let (_, _, with) = curved(&[("a", -a)]);
        assert_profiles_close(&with.profile.r, &p.profile.r, 1.0, 1e-9, &format!("with vs against at a = {a}"));
    }
}

#[test]
fn the_follicle_feels_the_contact_force_resultant_at_the_entrance() {
    // The follicle of luo2021.ron without its free segment and imposed rotation, loaded at the
    // entrance W4 (a Line model: the follicle's members are straight along x).
    let base = integration_tests::model_path("whole-whisker-curved.ron");
    let follicle_only = |v: f64, m: f64| {
        let text = format!(
            "Model(schema_version: 1, name: \"follicle-at-entrance\", extends: \"luo2021.ron\",
               remove: [\"4\", \"W5\", \"x_tip\", \"W4 Rz\"],
               loads: [Force(node: \"W4\", dof: Uy, value: {v:e}), Force(node: \"W4\", dof: Rz, value: {m:e})])"
        );
        Model::from_ron_with::<Follicle>(&text, &base.display().to_string()).unwrap_or_else(|e| panic!("{e}"))
    };
    let mut previous: Option<Vec<f64>> = None;
    for a in [-20.0, 5.0, 20.0] {
        let (model, values, c) = curved(&[("a", a)]);
        let p = |n: &str| param(&model, &values, n);
        let (xc, yc) = (p("contact_distance"), a * p("contact_distance").powi(2));
        let (fx, fy) = (p("contact_force_x"), p("contact_force_y"));
        // The normal force is as long as the model's contact_force (the parameters are derived).
        assert!((fx.hypot(fy) - p("contact_force").abs()).abs() <= 1e-12 * p("contact_force").abs());
        let (_, _, f) = solve(follicle_only(fy, fy * xc - fx * yc), &[]);
        // Two solves of systems with different conditioning (the shaft's nodes, the penalty-free
        // elimination in both): agreement to 1e-9 of the profile's scale.
        assert_profiles_close(&c.profile.r, &f.profile.r, 1.0, 1e-9, &format!("resultant at a = {a}"));
        // Curvature does change r (the shear drops by cos α and the moment arm changes), so the
        // comparison above is not of two identical straight cases.
        if let Some(prev) = previous.replace(c.profile.r.clone()) {
            let d = prev.iter().zip(&c.profile.r).fold(0.0_f64, |m, (x, y)| m.max((x - y).abs()));
            assert!(d > 1e-6 * c.r_rs.abs(), "a = {a}: r unchanged by the curvature");
        }
    }
}

#[test]
fn the_curved_shaft_converges_when_meshed_finer() {
    // Under a prescribed contact displacement the contact force, and so r(x), depends on the
    // shaft's compliance, which the chain of straight chords approximates: halving the elements
    // must shrink the change of r(RS) by about 4 (the chords' O(h²) error; 4.05 seen at a = 20 /m),
    // and the finest two meshes must agree to 1e-4 (1.4e-5 seen).
    let path = integration_tests::model_path("whole-whisker-curved.ron");
    let text = std::fs::read_to_string(&path).unwrap();
    let r_rs = |scale: usize| {
        let t = text.replacen("count: 20,", &format!("count: {},", 20 * scale), 1).replacen(
            "count: 10,",
            &format!("count: {},", 10 * scale),
            1,
        );
        let spec = fem_model::compose::resolve_spec::<follicle_model::sections::FollicleSections>(
            fem_model::model::parse_ron(&t, &path.display().to_string(), "Model").unwrap(),
            &path,
        )
        .unwrap();
        let spec = fem_model::compose::apply_load_case(spec, "contact_displacement", &path).unwrap();
        let model = Model::from_spec_with::<Follicle>(spec, &path.display().to_string()).unwrap();
        let (_, _, r) = solve(model, &[("a", 20.0)]);
        r.r_rs
    };
    let (r1, r2, r4) = (r_rs(1), r_rs(2), r_rs(4));
    let (d1, d2) = ((r2 - r1).abs(), (r4 - r2).abs());
    assert!(d1 > 0.0, "the mesh changes nothing: the test would prove nothing");
    assert!(d2 < d1 / 3.0, "no second-order convergence: {d1:e} then {d2:e}");
    assert!(d2 < 1e-4 * r4.abs(), "finest meshes differ by {d2:e} of {r4:e}");
}
