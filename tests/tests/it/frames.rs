//! Plane and space frames (issue #11, item 7): each model against its closed form or an
//! invariance. Hermite frame elements are exact for nodal loads (the exact deflection of an
//! unloaded span is cubic, the axial displacement linear, the twist linear), so the closed
//! forms hold to rounding unless a comment says otherwise.

use fem_core::{Dof, DofKind};
use fem_model::results::end_forces;
use fem_model::{BcMethod, Model};

/// Solves model text (elimination: exact constraints) and returns the model and displacements.
fn solve(text: &str) -> (Model, fem_model::Solution) {
    let model = Model::from_ron(text, "frame.ron").unwrap_or_else(|e| panic!("{e}\n{text}"));
    let solution = model.solve(&[], BcMethod::Elimination).unwrap_or_else(|e| panic!("{e}\n{text}"));
    (model, solution)
}

/// The value of `kind` at `node` (m or rad).
fn value(model: &Model, s: &fem_model::Solution, node: &str, kind: DofKind) -> f64 {
    let id = model.node(node, "test").unwrap();
    let i = model.dof_map().index(Dof::new(id, kind)).unwrap_or_else(|| panic!("{node} {kind} is not numbered"));
    s.solution.displacements[i]
}

fn close(a: f64, b: f64, rel: f64) -> bool {
    (a - b).abs() <= rel * b.abs().max(f64::MIN_POSITIVE)
}

const E: f64 = 2.0e11;
const AREA: f64 = 4.0e-4;
const I: f64 = 3.0e-6;

fn fix_all(node: &str, kinds: &[&str]) -> String {
    kinds.iter().map(|k| format!("Fix(node: \"{node}\", dof: {k}),")).collect()
}

#[test]
fn inclined_cantilever_deflects_along_and_across_its_axis() {
    // A cantilever of length L at angle α above the x axis, in 3 elements, tip load P along
    // global −y: across the axis P cos α gives PL³cos α/3EI, along it P sin α gives
    // PL sin α/EA (compression).
    let (l, alpha, p) = (1.5_f64, 0.6_f64, 1.0e3_f64);
    let (c, s) = (alpha.cos(), alpha.sin());
    let nodes: String = (0..=3)
        .map(|k| format!("Node(name: \"n{k}\", x: {:e}, y: {:e}),", l * c * k as f64 / 3.0, l * s * k as f64 / 3.0))
        .collect();
    let elements: String = (0..3)
        .map(|k| {
            format!(
                "Beam(name: \"b{k}\", from: \"n{k}\", to: \"n{}\", youngs_modulus: {E:e}, \
                 section: General(second_moment_of_area: {I:e}, area: {AREA:e})),",
                k + 1
            )
        })
        .collect();
    let text = format!(
        "Model(schema_version: 1, name: \"inclined\", dimension: Plane, nodes: [{nodes}], elements: [{elements}],
         constraints: [{}], loads: [Force(node: \"n3\", dof: Uy, value: {:e})])",
        fix_all("n0", &["Ux", "Uy", "Rz"]),
        -p
    );
    let (model, sol) = solve(&text);
    let (ux, uy) = (value(&model, &sol, "n3", DofKind::Ux), value(&model, &sol, "n3", DofKind::Uy));
    let along = ux * c + uy * s;
    let across = -ux * s + uy * c;
    // Rounding of a 9-DOF solve with stiffnesses EA/L ~ 1e8 and 12EI/L³ ~ 2e6: 1e-10 relative.
    assert!(close(along, -p * s * l / (E * AREA), 1e-10), "along {along}");
    assert!(close(across, -p * c * l.powi(3) / (3.0 * E * I), 1e-10), "across {across}");
    // The tip rotation PL²cos α/2EI, clockwise.
    let rz = value(&model, &sol, "n3", DofKind::Rz);
    assert!(close(rz, -p * c * l * l / (2.0 * E * I), 1e-10), "rotation {rz}");
    // End forces in the local frame: the root element carries N = −P sin α (compression), V and
    // M balancing the load.
    let f = end_forces(&model, &sol, 0);
    assert!(close(f.axial[1], -p * s, 1e-9), "axial {:?}", f.axial);
    assert!(close(f.shear[1], -p * c, 1e-9), "shear {:?}", f.shear);
}

/// The portal frame A–B–C–D (columns AB, DC of height h, beam BC of span b), bases clamped, a
/// lateral load H at B, optionally rotated by `beta` about z and shifted by `shift`, in
/// `dimension` (Space adds the out-of-plane fields).
fn portal(h: f64, b: f64, load: f64, beta: f64, shift: [f64; 2], dimension: &str) -> String {
    let (c, s) = (beta.cos(), beta.sin());
    let at = |x: f64, y: f64| (c * x - s * y + shift[0], s * x + c * y + shift[1]);
    let node = |n: &str, x: f64, y: f64| {
        let (x, y) = at(x, y);
        format!("Node(name: \"{n}\", x: {x:e}, y: {y:e}),")
    };
    let space = dimension == "Space";
    let extra = if space { ", shear_modulus: 8e10" } else { "" };
    let section = if space {
        format!(
            "General(area: 1.0, second_moment_z: {I:e}, second_moment_y: {:e}, torsion_constant: {:e})",
            2.0 * I,
            1.5 * I
        )
    } else {
        format!("General(second_moment_of_area: {I:e}, area: 1.0)")
    };
    let beam = |n: &str, a: &str, z: &str| {
        format!("Beam(name: \"{n}\", from: \"{a}\", to: \"{z}\", youngs_modulus: {E:e}, section: {section}{extra}),")
    };
    let kinds: &[&str] = if space { &["Ux", "Uy", "Uz", "Rx", "Ry", "Rz"] } else { &["Ux", "Uy", "Rz"] };
    format!(
        "Model(schema_version: 1, name: \"portal\", dimension: {dimension},
         nodes: [{}{}{}{}], elements: [{}{}{}],
         constraints: [{}{}],
         loads: [Force(node: \"B\", dof: Ux, value: {:e}), Force(node: \"B\", dof: Uy, value: {:e})])",
        node("A", 0.0, 0.0),
        node("B", 0.0, h),
        node("C", b, h),
        node("D", b, 0.0),
        beam("AB", "A", "B"),
        beam("BC", "B", "C"),
        beam("DC", "D", "C"),
        fix_all("A", kinds),
        fix_all("D", kinds),
        load * c,
        load * s,
    )
}

#[test]
fn portal_frame_sway_matches_slope_deflection() {
    // Slope-deflection, axially rigid members, c = EI/h (columns), g = EI/b (beam):
    // Δ = H h² (2c + 3g) / (12 c (c + 6g)). With EA/(EI/h²) = 1/(3e-6) the axial shortening of
    // the columns changes the sway by O(1e-6): tolerance 1e-5.
    let (h, b, load) = (3.0, 4.0, 1.0e4);
    let (model, sol) = solve(&portal(h, b, load, 0.0, [0.0; 2], "Plane"));
    let (c, g) = (E * I / h, E * I / b);
    let sway = load * h * h * (2.0 * c + 3.0 * g) / (12.0 * c * (c + 6.0 * g));
    for n in ["B", "C"] {
        let u = value(&model, &sol, n, DofKind::Ux);
        assert!(close(u, sway, 1e-5), "{n}: {u} vs {sway}");
    }
    // Joint rotation θ = 3cΔ/(h(2c + 3g)), clockwise for a push to +x.
    let theta = 3.0 * c * sway / (h * (2.0 * c + 3.0 * g));
    assert!(close(value(&model, &sol, "B", DofKind::Rz), -theta, 1e-5));
    // Equilibrium of the reactions: ΣFx = −H.
    let rx: f64 = model
        .constraints()
        .iter()
        .zip(&sol.solution.reactions)
        .filter(|(c, _)| c.dof.kind == DofKind::Ux)
        .map(|(_, r)| r)
        .sum();
    assert!(close(rx, -load, 1e-9), "ΣRx = {rx}");
}

#[test]
fn rotating_and_translating_a_plane_model_rotates_its_solution() {
    let (h, b, load) = (3.0, 4.0, 1.0e4);
    let (m0, s0) = solve(&portal(h, b, load, 0.0, [0.0; 2], "Plane"));
    let beta = 0.7_f64;
    let (m1, s1) = solve(&portal(h, b, load, beta, [12.5, -3.0], "Plane"));
    for n in ["B", "C"] {
        let (ux, uy) = (value(&m0, &s0, n, DofKind::Ux), value(&m0, &s0, n, DofKind::Uy));
        let expect = [beta.cos() * ux - beta.sin() * uy, beta.sin() * ux + beta.cos() * uy];
        let got = [value(&m1, &s1, n, DofKind::Ux), value(&m1, &s1, n, DofKind::Uy)];
        let scale = ux.hypot(uy);
        for k in 0..2 {
            // Rounding of the transformed matrices: 1e-9 of the displacement's size.
            assert!((got[k] - expect[k]).abs() <= 1e-9 * scale, "{n}[{k}]: {got:?} vs {expect:?}");
        }
        let (r0, r1) = (value(&m0, &s0, n, DofKind::Rz), value(&m1, &s1, n, DofKind::Rz));
        assert!(close(r1, r0, 1e-9), "{n} Rz {r1} vs {r0}");
    }
}

#[test]
fn a_plane_model_declared_in_space_gives_the_same_in_plane_answer() {
    let (h, b, load) = (3.0, 4.0, 1.0e4);
    let (mp, sp) = solve(&portal(h, b, load, 0.3, [0.0; 2], "Plane"));
    let (ms, ss) = solve(&portal(h, b, load, 0.3, [0.0; 2], "Space"));
    for n in ["B", "C"] {
        for kind in [DofKind::Ux, DofKind::Uy, DofKind::Rz] {
            let (p, s) = (value(&mp, &sp, n, kind), value(&ms, &ss, n, kind));
            assert!(close(s, p, 1e-10), "{n} {kind}: space {s} vs plane {p}");
        }
        for kind in [DofKind::Uz, DofKind::Rx, DofKind::Ry] {
            let s = value(&ms, &ss, n, kind);
            assert!(s.abs() <= 1e-14, "{n} {kind} = {s} out of plane");
        }
    }
}

/// The space L-frame: member 1 from O along x (L₁), member 2 from the corner J along y (L₂),
/// clamped at O, tip load P along `load` (global), both members in `elements` elements, the
/// whole rotated by `rotation` (rows: images of x, y, z).
fn l_frame(l1: f64, l2: f64, load: [f64; 3], rotation: [[f64; 3]; 3]) -> String {
    let rot = |v: [f64; 3]| -> [f64; 3] {
        [0, 1, 2].map(|i| rotation[0][i] * v[0] + rotation[1][i] * v[1] + rotation[2][i] * v[2])
    };
    let node = |n: &str, p: [f64; 3]| {
        let p = rot(p);
        format!("Node(name: \"{n}\", x: {:e}, y: {:e}, z: {:e}),", p[0], p[1], p[2])
    };
    let o = rot([0.0, 0.0, 1.0]);
    let section = format!("General(area: {AREA:e}, second_moment_of_area: {I:e}, torsion_constant: {:e})", 2.0 * I);
    let beam = |n: &str, a: &str, z: &str| {
        format!(
            "Beam(name: \"{n}\", from: \"{a}\", to: \"{z}\", youngs_modulus: {E:e}, section: {section}, \
             poissons_ratio: 0.25, orientation: ({:e}, {:e}, {:e})),",
            o[0], o[1], o[2]
        )
    };
    let f = rot(load);
    format!(
        "Model(schema_version: 1, name: \"l-frame\", dimension: Space,
         nodes: [{}{}{}{}], elements: [{}{}{}{}],
         constraints: [{}],
         loads: [Force(node: \"T\", dof: Ux, value: {:e}), Force(node: \"T\", dof: Uy, value: {:e}),
                 Force(node: \"T\", dof: Uz, value: {:e})])",
        node("O", [0.0; 3]),
        node("M1", [l1 / 2.0, 0.0, 0.0]),
        node("J", [l1, 0.0, 0.0]),
        node("T", [l1, l2, 0.0]),
        beam("a", "O", "M1"),
        beam("b", "M1", "J"),
        beam("c", "J", "M2"),
        beam("d", "M2", "T"),
        fix_all("O", &["Ux", "Uy", "Uz", "Rx", "Ry", "Rz"]),
        f[0],
        f[1],
        f[2],
    )
    .replace("nodes: [", &format!("nodes: [{}", node("M2", [l1, l2 / 2.0, 0.0])))
}

const IDENTITY: [[f64; 3]; 3] = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];

#[test]
fn space_l_frame_out_of_plane_tip_load_bends_and_twists() {
    // δ = PL₁³/3EI + PL₂³/3EI + PL₁L₂²/GJ, G = E/(2(1 + ν)), ν = 0.25.
    let (l1, l2, p) = (2.0, 1.2, 500.0);
    let (model, sol) = solve(&l_frame(l1, l2, [0.0, 0.0, -p], IDENTITY));
    let g = E / 2.5;
    let j = 2.0 * I;
    let delta = p * l1.powi(3) / (3.0 * E * I) + p * l2.powi(3) / (3.0 * E * I) + p * l1 * l2 * l2 / (g * j);
    let uz = value(&model, &sol, "T", DofKind::Uz);
    assert!(close(uz, -delta, 1e-10), "{uz} vs {}", -delta);
    // Member 1 twists by T L₁/GJ with T = P L₂ (about x): the corner rotation Rx.
    let rx = value(&model, &sol, "J", DofKind::Rx);
    assert!(close(rx, -p * l2 * l1 / (g * j), 1e-10), "twist {rx}");
    // The root element's local end forces: torsion P L₂, moment about local y P L₁ at O.
    let f = end_forces(&model, &sol, 0);
    let torsion = f.torsion.expect("space frames report torsion");
    assert!(close(torsion[0].abs(), p * l2, 1e-9), "torsion {torsion:?}");
    let my = f.moment_y.expect("space frames report the second moment");
    assert!(close(my[0].abs(), p * l1, 1e-9), "moment_y {my:?}");
    assert!(f.shear_z.expect("second shear")[0].abs() > 0.0);
}

#[test]
fn rotating_a_space_model_rotates_its_solution() {
    let (l1, l2, p) = (2.0, 1.2, 500.0);
    let load = [120.0, -40.0, -p];
    let (m0, s0) = solve(&l_frame(l1, l2, load, IDENTITY));
    // A rotation about an oblique axis (rows: images of x, y, z, orthonormal).
    let (a, b) = (0.4_f64, -1.1_f64);
    let rz = [[a.cos(), a.sin(), 0.0], [-a.sin(), a.cos(), 0.0], [0.0, 0.0, 1.0]];
    let rx = [[1.0, 0.0, 0.0], [0.0, b.cos(), b.sin()], [0.0, -b.sin(), b.cos()]];
    let mut r = [[0.0; 3]; 3];
    for i in 0..3 {
        for j in 0..3 {
            r[i][j] = (0..3).map(|k| rz[i][k] * rx[k][j]).sum();
        }
    }
    let (m1, s1) = solve(&l_frame(l1, l2, load, r));
    let apply = |v: [f64; 3]| [0, 1, 2].map(|i| r[0][i] * v[0] + r[1][i] * v[1] + r[2][i] * v[2]);
    for n in ["J", "T", "M1", "M2"] {
        for (kinds, what) in
            [([DofKind::Ux, DofKind::Uy, DofKind::Uz], "u"), ([DofKind::Rx, DofKind::Ry, DofKind::Rz], "θ")]
        {
            let v0 = kinds.map(|k| value(&m0, &s0, n, k));
            let v1 = kinds.map(|k| value(&m1, &s1, n, k));
            let expect = apply(v0);
            let scale = v0.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
            for k in 0..3 {
                // Rounding of rotated matrices: 1e-9 of the vector's size.
                assert!((v1[k] - expect[k]).abs() <= 1e-9 * scale, "{n} {what}: {v1:?} vs {expect:?}");
            }
        }
    }
}

#[test]
fn two_bar_truss_carries_the_closed_form_forces() {
    // Bars A–C and B–C at angle α to the horizontal, load P down at C: N = −P/(2 sin α) in each
    // (compression), δ = P L / (2 EA sin²α) downwards.
    let (half, h, p) = (1.0_f64, 0.75_f64, 2.0e4_f64);
    let l = half.hypot(h);
    let sin = h / l;
    let text = format!(
        "Model(schema_version: 1, name: \"truss\", dimension: Plane,
         nodes: [Node(name: \"A\", x: 0), Node(name: \"B\", x: {:e}), Node(name: \"C\", x: {half:e}, y: {h:e})],
         elements: [Bar(name: \"ac\", from: \"A\", to: \"C\", youngs_modulus: {E:e}, area: {AREA:e}),
                    Bar(name: \"bc\", from: \"B\", to: \"C\", youngs_modulus: {E:e}, area: {AREA:e})],
         constraints: [{}{}], loads: [Force(node: \"C\", dof: Uy, value: {:e})])",
        2.0 * half,
        fix_all("A", &["Ux", "Uy"]),
        fix_all("B", &["Ux", "Uy"]),
        -p
    );
    let (model, sol) = solve(&text);
    let delta = p * l / (2.0 * E * AREA * sin * sin);
    assert!(close(value(&model, &sol, "C", DofKind::Uy), -delta, 1e-10));
    assert!(value(&model, &sol, "C", DofKind::Ux).abs() <= 1e-12 * delta, "symmetric");
    for e in 0..2 {
        let f = end_forces(&model, &sol, e);
        assert!(close(f.axial[1], -p / (2.0 * sin), 1e-10), "bar {e}: {:?}", f.axial);
    }
    // A Bar in a Line model is refused with a pointer to `dimension`.
    let line = text.replace("dimension: Plane,", "").replace(", y: 7.5e-1", "");
    let err = Model::from_ron(&line, "truss.ron").unwrap_err().to_string();
    assert!(err.contains("dimension: Plane"), "{err}");
}

#[test]
fn zero_length_spring_along_a_direction() {
    // A bar A–C along x, its tip C tied by a zero-length spring along (1, 1)/√2 to a fixed node
    // G at the same point, a load P along y at C. The spring adds k/2·[1 1; 1 1] to C's
    // (Ux, Uy), the bar EA/L to Ux: a 2×2 system solved by hand.
    let (l, k, p) = (1.0, 1.0e5, 100.0);
    let text = format!(
        "Model(schema_version: 1, name: \"links\", dimension: Plane,
         nodes: [Node(name: \"A\", x: 0), Node(name: \"C\", x: {l:e}), Node(name: \"G\", x: {l:e})],
         elements: [Bar(name: \"ac\", from: \"A\", to: \"C\", youngs_modulus: {E:e}, area: {AREA:e}),
                    Spring(name: \"diag\", from: \"G\", to: \"C\", stiffness: {k:e}, direction: Vector(1, 1, 0))],
         constraints: [{}{}], loads: [Force(node: \"C\", dof: Uy, value: {p:e})])",
        fix_all("G", &["Ux", "Uy"]),
        fix_all("A", &["Ux", "Uy"]),
    );
    let (model, sol) = solve(&text);
    let ea = E * AREA / l;
    let det = (ea + k / 2.0) * (k / 2.0) - (k / 2.0) * (k / 2.0);
    let uy = (ea + k / 2.0) * p / det;
    let ux = -(k / 2.0) * p / det;
    // Rounding of a 2×2 solve with entries 8e7 and 5e4: 1e-9 relative.
    assert!(close(value(&model, &sol, "C", DofKind::Uy), uy, 1e-9));
    assert!(close(value(&model, &sol, "C", DofKind::Ux), ux, 1e-9));
    let forces = fem_model::results::spring_forces(&model, &sol);
    let diag = forces.iter().find(|f| f.name == "diag").unwrap();
    assert!(close(diag.elongation, (ux + uy) / 2f64.sqrt(), 1e-9));
    assert!(close(diag.force, k * (ux + uy) / 2f64.sqrt(), 1e-9));
    // Along the line between coincident nodes there is no direction: a clear error.
    let between = text.replace("direction: Vector(1, 1, 0)", "direction: BetweenNodes");
    let err = Model::from_ron(&between, "links.ron").unwrap_err().to_string();
    assert!(err.contains("direction"), "{err}");
}

#[test]
fn the_follicle_as_a_plane_model_with_axial_dofs_restrained_gives_the_same_r_of_x() {
    // luo2021.ron declared `dimension: Plane` (no explicit Eq. 1 order: it has no Ux), with Ux
    // fixed at every beam node. The horizontal members' axial and bending parts are uncoupled
    // exactly (direction cosines 1 and 0), so r(x) agrees to the rounding of the two solves.
    use follicle_model::Follicle;
    use follicle_model::profile::FollicleResult;
    let path = integration_tests::model_path("luo2021.ron");
    let line_text = std::fs::read_to_string(&path).unwrap();
    let start = line_text.find("dof_order: [").expect("the shipped model spells out Eq. 1");
    let end = start + line_text[start..].find("],").unwrap() + 2;
    let fixes: String = ["W1", "W2", "W3", "W4", "W5", "F1", "F2", "F3", "F4"]
        .iter()
        .map(|n| format!("Fix(node: \"{n}\", dof: Ux), "))
        .collect();
    let plane_text = format!("{}{}", &line_text[..start], &line_text[end..])
        .replacen("name: \"luo2021\",", "name: \"luo2021-plane\", dimension: Plane,", 1)
        .replacen("constraints: [", &format!("constraints: [{fixes}"), 1);
    let p = path.display().to_string();
    let line = Model::from_ron_with::<Follicle>(&line_text, &p).unwrap();
    let plane = Model::from_ron_with::<Follicle>(&plane_text, &p).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(plane.dof_map().len(), line.dof_map().len() + 9, "one Ux per beam node");
    for bc in [BcMethod::Penalty, BcMethod::Elimination] {
        let r = |m: &Model| {
            let s = m.solve(&[], bc).unwrap();
            FollicleResult::try_new(m, &s).unwrap().profile
        };
        let (a, b) = (r(&line), r(&plane));
        assert_eq!(a.x, b.x);
        let scale = a.r.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
        assert!(scale > 0.0);
        for (ra, rb) in a.r.iter().zip(&b.r) {
            // Rounding of two solves of the same bending system in different DOF orders.
            assert!((ra - rb).abs() <= 1e-9 * scale, "{bc:?}: r {ra} vs {rb}");
        }
    }
}

/// A clamped circular cantilever of `n` elements along the unit vector `dir` (Space).
fn space_cantilever(n: usize, l: f64, dir: [f64; 3], lumping: &str) -> String {
    let nodes: String = (0..=n)
        .map(|k| {
            let s = l * k as f64 / n as f64;
            format!("Node(name: \"n{k}\", x: {:e}, y: {:e}, z: {:e}),", s * dir[0], s * dir[1], s * dir[2])
        })
        .collect();
    let elements: String = (0..n)
        .map(|k| {
            format!(
                "Beam(name: \"b{k}\", from: \"n{k}\", to: \"n{}\", youngs_modulus: {E:e}, section: Circular(radius: 0.01), \
                 density: 7800, poissons_ratio: 0.3, orientation: (0.3, -0.5, 0.8)),",
                k + 1
            )
        })
        .collect();
    format!(
        "Model(schema_version: 1, name: \"cantilever3d\", dimension: Space, nodes: [{nodes}], elements: [{elements}],
         constraints: [{}], dynamics: Dynamics(mass_lumping: {lumping}))",
        fix_all("n0", &["Ux", "Uy", "Uz", "Rx", "Ry", "Rz"])
    )
}

#[test]
fn an_oblique_space_cantilever_has_the_euler_bernoulli_bending_frequency_twice() {
    // f₁ = (1.8751²/2π) √(EI/(ρA L⁴)), twice (Iy = Iz), whatever the member's direction.
    let (l, r, rho) = (1.0_f64, 0.01_f64, 7800.0_f64);
    let dir = {
        let v = [0.48_f64, -0.6, 0.64];
        let n = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
        v.map(|c| c / n)
    };
    let (a, i) = (std::f64::consts::PI * r * r, std::f64::consts::PI * r.powi(4) / 4.0);
    let beta = 1.875_104_068_711_961_f64;
    let f1 = beta * beta / (2.0 * std::f64::consts::PI) * (E * i / (rho * a * l.powi(4))).sqrt();
    // Consistent mass converges as h⁴ (20 elements: ~1e-8), lumped as h² (~1e-3).
    for (lumping, tol) in [("Consistent", 1e-6), ("Lumped", 5e-3)] {
        let model = Model::from_ron(&space_cantilever(20, l, dir, lumping), "c.ron").unwrap();
        let (_, modes) = fem_model::dynamics::modal(&model, &model.evaluate(&[]).unwrap(), 3).unwrap();
        for k in 0..2 {
            let f = modes.frequencies_hz[k];
            assert!(close(f, f1, tol), "{lumping} mode {k}: {f} Hz vs {f1} Hz");
        }
        assert!(modes.frequencies_hz[2] > 5.0 * f1, "next: second bending or torsion");
    }
}

#[test]
fn dof_table_names_all_six_kinds_with_si_units() {
    let model = Model::from_ron(&l_frame(2.0, 1.2, [1.0, 2.0, -3.0], IDENTITY), "l.ron").unwrap();
    let sol = model.solve(&[], BcMethod::Elimination).unwrap();
    let report = fem_model::output::SolveReport::new(&model, &sol, BcMethod::Elimination);
    let json = serde_json::to_value(&report).unwrap();
    let table = json["dof_table"].as_array().unwrap();
    for (kind, unit) in [("Ux", "m"), ("Uy", "m"), ("Uz", "m"), ("Rx", "rad"), ("Ry", "rad"), ("Rz", "rad")] {
        let row = table.iter().find(|r| r["dof"] == format!("T {kind}")).unwrap_or_else(|| panic!("T {kind}"));
        assert_eq!(row["unit"], unit);
        assert!(row["value"].as_f64().unwrap().is_finite());
    }
    assert!(json["end_forces"][0]["torsion"].is_array(), "space members report torsion");
}

#[test]
fn geometry_errors_say_what_to_change() {
    let base =
        "Model(schema_version: 1, name: \"e\", DIM nodes: [Node(name: \"A\", x: 0), Node(name: \"B\", x: 1, COORD)],
        elements: [Beam(name: \"ab\", from: \"A\", to: \"B\", youngs_modulus: 2e11, section: Circular(radius: 0.01))],
        constraints: [Fix(node: \"A\", dof: Uy)])";
    let err = |dim: &str, coord: &str| {
        let text = base.replace("DIM", dim).replace("COORD", coord);
        Model::from_ron(&text, "e.ron").unwrap_err().to_string()
    };
    // A y coordinate in a Line model, a z in a Plane model: name the field and the fix.
    let e = err("", "y: 1");
    assert!(e.contains("node \"B\" field y") && e.contains("dimension: Plane"), "{e}");
    let e = err("dimension: Plane,", "z: 1");
    assert!(e.contains("field z") && e.contains("dimension: Space"), "{e}");
    // A Space beam without a shear modulus; a member parallel to its orientation vector.
    let e = err("dimension: Space,", "y: 0");
    assert!(e.contains("shear_modulus") && e.contains("poissons_ratio"), "{e}");
    let parallel = base
        .replace("DIM", "dimension: Space,")
        .replace("x: 1, COORD", "x: 0, z: 1")
        .replace("Circular(radius: 0.01)", "Circular(radius: 0.01), poissons_ratio: 0.3");
    let e = Model::from_ron(&parallel, "e.ron").unwrap_err().to_string();
    assert!(e.contains("orientation"), "{e}");
    // Ux of a Line beam node still has no such DOF (a Line model has no axial DOFs).
    let line = base.replace("DIM", "").replace(", COORD", "").replace("dof: Uy", "dof: Ux");
    let e = Model::from_ron(&line, "e.ron").unwrap_err().to_string();
    assert!(e.contains("A Ux has no such DOF"), "{e}");
}

#[test]
fn the_shipped_space_l_frame_matches_its_closed_form() {
    // models/examples/space-l-frame.ron: the same L-frame as above, written by hand, with a
    // circular section (I = πR⁴/4, J = πR⁴/2) and G from Poisson's ratio. Its parameters are
    // read back from the file so that editing them keeps the check meaningful.
    let path = integration_tests::model_path("examples/space-l-frame.ron");
    let model = Model::load::<fem_model::NoPlugin>(&path, None).unwrap_or_else(|e| panic!("{e}"));
    let solution = model.solve(&[], BcMethod::Elimination).unwrap_or_else(|e| panic!("{e}"));
    let values = model.parameters().evaluate(&[]).unwrap();
    let param = |n: &str| values[model.parameters().index(n).unwrap_or_else(|| panic!("no parameter {n}"))];
    let (e, nu, r) = (param("E"), param("nu"), param("radius"));
    let (l1, l2, p) = (param("L1"), param("L2"), param("tip_force"));
    let i = std::f64::consts::PI * r.powi(4) / 4.0;
    let (j, g) = (2.0 * i, e / (2.0 * (1.0 + nu)));
    let delta = p * l1.powi(3) / (3.0 * e * i) + p * l2.powi(3) / (3.0 * e * i) + p * l1 * l2 * l2 / (g * j);
    // Exact for nodal loads up to the decimal inputs' rounding: 1e-10.
    let uz = value(&model, &solution, "T", DofKind::Uz);
    assert!(close(uz, -delta, 1e-10), "tip {uz} m vs {} m", -delta);
    let rx = value(&model, &solution, "J", DofKind::Rx);
    assert!(close(rx, -p * l2 * l1 / (g * j), 1e-10), "twist {rx} rad");
}

/// An L-frame O–J–T in space, O held in every DOF but the rotation about `axis` (x, y or z),
/// both members perpendicular to `axis` or along it so that the whole frame spins about the
/// axis through O, and a load at T that drives that spin: a mechanism, whatever the stiffness.
fn spinning_l_frame(axis: char) -> String {
    // (J, T, load DOF): the first member runs along the axis or across it, the second across
    // it, so T is off the axis and the load is along T's spin direction.
    // The member along z needs an orientation other than the default (0, 0, 1); 'x' is the
    // reported model exactly.
    let (j, t, load, orientation) = match axis {
        'x' => ("x: 2", "x: 2, y: 1.2", "Uz", ""),
        'y' => ("x: 0, y: 2", "x: 1.2, y: 2", "Uz", ""),
        _ => ("x: 0, z: 2", "x: 1.2, z: 2", "Uy", ", orientation: (1, 0, 0)"),
    };
    let free = format!("R{axis}");
    let fixes: String = ["Ux", "Uy", "Uz", "Rx", "Ry", "Rz"]
        .iter()
        .filter(|k| **k != free)
        .map(|k| format!("Fix(node: \"O\", dof: {k}),"))
        .collect();
    format!(
        r#"Model(schema_version: 1, name: "mech", dimension: Space,
  nodes: [Node(name: "O", x: 0), Node(name: "J", {j}), Node(name: "T", {t})],
  elements: [Beam(name: "a", from: "O", to: "J", youngs_modulus: 2e11, poissons_ratio: 0.3, section: Circular(radius: 0.02){orientation}),
             Beam(name: "c", from: "J", to: "T", youngs_modulus: 2e11, poissons_ratio: 0.3, section: Circular(radius: 0.02))],
  constraints: [{fixes}],
  loads: [Force(node: "T", dof: {load}, value: -50)])"#
    )
}

#[test]
fn a_space_frame_spinning_about_an_unsupported_axis_is_a_mechanism() {
    // Before the fix f64 found the mechanism, but the double-double re-check (whose frame
    // stiffness is the f64 one promoted, rigid rotations costing f64 rounding) overturned it:
    // "solved" with O Rx = -3.9e14 deg, exit 0. Both constraint methods must refuse it and name
    // the free rotation at O.
    for axis in ['x', 'y', 'z'] {
        let text = spinning_l_frame(axis);
        let model = Model::from_ron(&text, "mech.ron").unwrap_or_else(|e| panic!("{e}\n{text}"));
        for method in [BcMethod::Elimination, BcMethod::Penalty] {
            let err = match model.solve(&[], method) {
                Ok(s) => panic!(
                    "axis {axis}, {method:?}: solved, |u|max = {:e}",
                    s.solution.displacements.iter().fold(0.0_f64, |m, v| m.max(v.abs()))
                ),
                Err(e) => e.to_string(),
            };
            assert!(err.contains("mechanism") && err.contains(&format!("O R{axis}")), "axis {axis}, {method:?}: {err}");
        }
    }
    // Held about that axis too, the same frame is fine (no false positive).
    let held = spinning_l_frame('x').replace("constraints: [", "constraints: [Fix(node: \"O\", dof: Rx),");
    let model = Model::from_ron(&held, "held.ron").unwrap();
    model.solve(&[], BcMethod::Elimination).unwrap();
}
