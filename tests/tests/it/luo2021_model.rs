//! Luo, Bresee, Rudnicki & Hartmann (2021), "Constraints on the deformation of the vibrissa within
//! the follicle", PLOS Comput Biol — the 13-element, 20-DOF model of Methods (Eqs. 1–7) on the
//! shipped baseline `models/luo2021.ron`.
//!
//! Parameters: E = 3.5 GPa, R = 75 µm, L = 1 mm, RS at 0.6 mm (paper); HB at 0, CS at 0.2 mm,
//! k1 = 1e3, k2 = 7.2e3, k3 = 1e5, k4 = 1e6, k5 + k6 = 1e4 N/m, k6/k5 = 7/3 (paper and baseline fit).
//! θ8 = −10°, u19 = u20 = 0, β = 1e7·E.

use fem_core::{DofKind, Element};
use follicle_model::profile::{FollicleResult, Shape, reactions, spring_forces};
use follicle_model::{BcMethod, Model};
use integration_tests::{model_path, rel_diff};

fn baseline() -> Model {
    follicle_model::load(model_path("luo2021.ron")).expect("the shipped model loads")
}

fn solve(model: &Model, set: &[(&str, f64)], bc: BcMethod) -> (follicle_model::Solution, FollicleResult) {
    let pairs: Vec<(String, f64)> = set.iter().map(|(n, v)| (n.to_string(), *v)).collect();
    let overrides = model.overrides(&pairs).unwrap();
    let solution = model.solve(&overrides, bc).unwrap();
    let result = FollicleResult::try_new(model, &solution).unwrap();
    (solution, result)
}

#[test]
fn topology_is_the_papers_13_elements_and_20_dofs_in_eq1_order() {
    let model = baseline();
    assert_eq!(model.elements().len(), 13);
    let map = model.dof_map();
    assert_eq!(map.len(), 20);
    let labels: Vec<String> = (0..20).map(|i| model.dof_label(i)).collect();
    let eq1: Vec<String> =
        (1..=20).map(|i| if i <= 18 && i % 2 == 0 { format!("θ{i}") } else { format!("u{i}") }).collect();
    assert_eq!(labels, eq1, "Eq. 1: u1, θ2, ..., u17, θ18, u19, u20");
    // Element 10 (k3) connects DOFs [5, 15] (the paper's example after Eq. 3); element 1 [1, 2, 3, 4].
    let instance = model.instance(&model.evaluate(&[]).unwrap()).unwrap();
    let dofs_of = |e: usize| -> Vec<usize> {
        instance.elements[e - 1].dofs().iter().map(|&d| map.index(d).unwrap() + 1).collect()
    };
    assert_eq!(dofs_of(10), vec![5, 15]);
    assert_eq!(dofs_of(1), vec![1, 2, 3, 4]);
    assert_eq!(dofs_of(13), vec![17, 20]);
    // The imposed rotation is θ8; the fixed ground DOFs are u19 and u20.
    let constrained: Vec<usize> = model.constraints().iter().map(|c| map.index(c.dof).unwrap() + 1).collect();
    assert_eq!(constrained, vec![19, 20, 8]);
}

#[test]
fn baseline_r_at_rs_matches_fig8_base_value() {
    // Paper, Fig 8 text: r(x)|x=0.6 mm = 2.86 µm at k3 = 1e5 N/m, k6/k5 = 7/3. The paper prints three
    // digits and does not state HB and CS, which the baseline fits; 1 % covers the last printed digit
    // (0.35 %) plus the fit of the two unstated depths.
    let (_, r) = solve(&baseline(), &[], BcMethod::Penalty);
    assert!(r.r_rs > 0.0, "positive: the whisker at the RS moves opposite to the deflection");
    assert!(rel_diff(r.r_rs * 1e6, 2.86) < 0.01, "r(RS) = {} µm", r.r_rs * 1e6);
}

#[test]
fn stiff_ring_sinus_reduces_r_to_fig8_end_value() {
    // Paper, Fig 8: k3 = 1e6 N/m gives 0.32 µm, 11.17 % of the base value. 0.32 has two printed
    // digits (±1.6 %); 2 % allows for that. The ratio is printed to four digits; 1 % allows for the
    // baseline fit of HB and CS.
    let model = baseline();
    let (_, base) = solve(&model, &[], BcMethod::Penalty);
    let (_, stiff) = solve(&model, &[("k3", 1e6)], BcMethod::Penalty);
    assert!(rel_diff(stiff.r_rs * 1e6, 0.32) < 0.02, "r(RS) = {} µm", stiff.r_rs * 1e6);
    assert!(rel_diff(stiff.r_rs / base.r_rs, 0.1117) < 0.01, "ratio {}", stiff.r_rs / base.r_rs);
}

#[test]
fn penalty_and_elimination_agree_to_1e6() {
    // The penalty method violates each constraint by ~K/β ≈ 1e9 / 3.5e16 ≈ 3e-8 relative, so the
    // two strategies must agree to 1e-6 relative (issue #2), measured on each DOF kind's largest value.
    let model = baseline();
    for set in [&[][..], &[("k3", 1e6)][..], &[("k2", 1e3), ("k_ext", 1e5)][..]] {
        let (p, rp) = solve(&model, set, BcMethod::Penalty);
        let (e, re) = solve(&model, set, BcMethod::Elimination);
        for kind in [DofKind::Uy, DofKind::Rz] {
            let idx: Vec<usize> = (0..20).filter(|&i| model.dof_map().dofs()[i].kind == kind).collect();
            let scale = idx.iter().map(|&i| e.solution.displacements[i].abs()).fold(0.0, f64::max);
            for &i in &idx {
                let (a, b) = (p.solution.displacements[i], e.solution.displacements[i]);
                assert!((a - b).abs() <= 1e-6 * scale, "{set:?} {}: {a} vs {b}", model.dof_label(i));
            }
        }
        assert!(rel_diff(rp.r_rs, re.r_rs) < 1e-6);
        for (a, b) in p.solution.reactions.iter().zip(&e.solution.reactions) {
            assert!(rel_diff(*a, *b) < 1e-6, "{a} vs {b}");
        }
    }
}

#[test]
fn reactions_are_in_static_equilibrium() {
    // No external load: the ground reactions at G5 (x = 0) and G6 (x = L) and the moment that
    // imposes θ8 must balance: ΣF = 0 and ΣM about x = 0 is 0, where a transverse force F at x has
    // the counter-clockwise moment x·F (the sign convention of Rz).
    let model = baseline();
    for bc in [BcMethod::Penalty, BcMethod::Elimination] {
        let (s, _) = solve(&model, &[], bc);
        let r = reactions(&model, &s);
        let (g5, g6, m) = (r[0].value, r[1].value, r[2].value);
        assert_eq!((r[0].dof.as_str(), r[1].dof.as_str(), r[2].dof.as_str()), ("G5 Uy", "G6 Uy", "W4 Rz"));
        // Rounding: each reaction is a sum of K·u terms of size up to k4·u ≈ 1e6 · 1e-5 = 10 N, so a
        // residual below 1e-9 of the terms' scale is equilibrium.
        assert!((g5 + g6).abs() <= 1e-9 * g5.abs().max(1.0), "ΣF = {}", g5 + g6);
        // Counter-clockwise moments about x = 0: a force F_y at x gives +x·F_y.
        let l = s.instance.node_x[model.node_names().iter().position(|n| n == "G6").unwrap()];
        assert!((m + l * g6).abs() <= 1e-9 * m.abs(), "ΣM = {}", m + l * g6);
    }
}

#[test]
fn spring_forces_follow_hookes_law_and_transmit_the_ground_reactions() {
    let model = baseline();
    let (s, _) = solve(&model, &[], BcMethod::Elimination);
    let forces = spring_forces(&model, &s);
    assert_eq!(forces.iter().map(|f| f.name.as_str()).collect::<Vec<_>>(), ["k1", "k2", "k3", "k4", "k5", "k6"]);
    let r = reactions(&model, &s);
    // k5 runs F1 → G5 with tension T = k5 (u19 − u11); it pulls G5 with −T, so the ground must push
    // with R_G5 = +T. Likewise R_G6 = k6 (u20 − u17). Both reactions come from K·u − f, an
    // independent computation; 1e-9 covers rounding in sums of terms up to 1e4 times larger.
    let (k5, k6) = (&forces[4], &forces[5]);
    assert!(rel_diff(k5.force, k5.stiffness * k5.elongation) < 1e-12);
    assert!(rel_diff(r[0].value, k5.force) < 1e-9, "{} vs {}", r[0].value, k5.force);
    assert!(rel_diff(r[1].value, k6.force) < 1e-9, "{} vs {}", r[1].value, k6.force);
}

#[test]
fn follicle_wall_moves_as_a_rigid_body() {
    // The wall is Eq. 2 with EI × 1e4: its bending relative to the whisker's is ~1e-4, so f(x) is a
    // straight line to about that relative accuracy.
    let model = baseline();
    let (_, r) = solve(&model, &[], BcMethod::Elimination);
    let p = &r.profile;
    let n = p.x.len() - 1;
    let slope = (p.f[n] - p.f[0]) / (p.x[n] - p.x[0]);
    let scale = p.f.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
    for i in 0..=n {
        let line = p.f[0] + slope * (p.x[i] - p.x[0]);
        assert!((p.f[i] - line).abs() <= 1e-3 * scale, "x = {}: {} vs {}", p.x[i], p.f[i], line);
    }
}

#[test]
fn rigid_factor_results_converge() {
    // A stiffer wall changes r(RS) by O(1/rigid_factor): from 1e4 to 1e6 the change must be below
    // 1e-3 relative, showing the paper's "rigid beam" is resolved by the default factor.
    let model = baseline();
    let (_, a) = solve(&model, &[], BcMethod::Elimination);
    let (_, b) = solve(&model, &[("rigid_factor", 1e6)], BcMethod::Elimination);
    assert!(rel_diff(a.r_rs, b.r_rs) < 1e-3, "{} vs {}", a.r_rs, b.r_rs);
}

#[test]
fn baseline_profile_is_s_shaped_and_pinned_at_the_entrance() {
    // Paper, Fig 6: the feasible profiles (r(RS) < 4.8 µm) are S1 or S2, never C; the baseline is
    // feasible, so it must be S-shaped. The entrance spring k4 = 1e6 N/m pins r near zero at x = L.
    let (_, r) = solve(&baseline(), &[], BcMethod::Penalty);
    assert!(r.r_rs < 4.8e-6);
    assert!(matches!(r.shape, Shape::S1 | Shape::S2), "shape {}", r.shape);
    let peak = r.profile.r.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
    assert!(r.profile.r.last().unwrap().abs() < 0.1 * peak);
}
