//! Values beyond the range of f64 (a load of 1e298 N, a Young's modulus of 1e-320 Pa, a penalty
//! of 1e-300 N/m) make a static solve fail as if the model had a mechanism; `fem solve` says
//! what actually overflows or underflows instead, and keeps the mechanism message for real ones.

use std::path::Path;
use std::process::{Command, Stdio};

mod common;

/// `fem solve <model> <extra>`: exit code and stderr.
fn solve(model: &Path, extra: &[&str]) -> (i32, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_fem"))
        .arg("solve")
        .arg(model)
        .args(extra)
        .stdin(Stdio::null())
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr).into_owned();
    assert!(!err.contains("panicked"), "{err}");
    (out.status.code().unwrap_or(-1), err)
}

/// `fem solve <model> <extra>` refused (exit 1) with a message that does not call the failure a
/// mechanism: its stderr.
fn refused_not_as_mechanism(model: &Path, extra: &[&str]) -> String {
    let (code, err) = solve(model, extra);
    assert_eq!(code, 1, "{err}");
    assert!(!err.contains("mechanism moves"), "{extra:?}: {err}");
    err
}

/// A cantilever of two beams (1 m, r = 1 mm) fixed at N0 with `loads` and extra `constraints`;
/// E and P are parameters.
fn cantilever(e: &str, p: &str, constraints: &str, extra: &str) -> String {
    format!(
        r#"Model(schema_version: 1, name: "c",
    parameters: [
        Param(name: "E", value: {e}, unit: "Pa", source: "test"),
        Param(name: "P", value: {p}, unit: "N", source: "test"),
    ],
    nodes: [Node(name: "N0", x: 0.0), Node(name: "N1", x: 0.5), Node(name: "N2", x: 1.0)],
    elements: [
        Beam(name: "b1", from: "N0", to: "N1", youngs_modulus: "E", section: Circular(radius: 1e-3)),
        Beam(name: "b2", from: "N1", to: "N2", youngs_modulus: "E", section: Circular(radius: 1e-3)),
    ],
    constraints: [Fix(node: "N0", dof: Uy), Fix(node: "N0", dof: Rz){constraints}],
    loads: [Force(node: "N2", dof: Uy, value: "P")],
    {extra}
)"#
    )
}

#[test]
fn a_load_whose_displacement_overflows_is_named_not_called_a_mechanism() {
    let d = common::Dir::new("magnitudes", "load");
    // u = P L³ / (3 E I) with I = π (1e-3)⁴ / 4 ≈ 7.85e-13 m⁴: 1e298 / 2.4e-12 ≈ 4e309 > 1.8e308.
    let model = d.file("m.ron", &cantilever("1.0", "1e298", "", ""));
    for bc in ["penalty", "elimination"] {
        let err = refused_not_as_mechanism(&model, &["--bc", bc]);
        assert!(err.contains("load #1 field value: the value 1e298 (reads P) overflows f64"), "{bc}: {err}");
        assert!(err.contains("rescale the model's units"), "{bc}: {err}");
    }
    // The same model at P = 1 solves: the check above is about magnitude alone.
    assert_eq!(solve(&d.file("ok.ron", &cantilever("1.0", "1.0", "", "")), &[]).0, 0);
}

#[test]
fn a_prescribed_value_whose_penalty_load_overflows_is_named() {
    let d = common::Dir::new("magnitudes", "prescribed");
    // β ū = 1e10 · 1e300 overflows, although u = 1e300 m would not.
    let prescribe = r#", Prescribe(node: "N2", dof: Rz, value: 1e300)"#;
    let model = d.file("m.ron", &cantilever("1e9", "1.0", prescribe, "penalty: 1e10,"));
    let err = refused_not_as_mechanism(&model, &[]);
    assert!(err.contains("constraint #3") && err.contains("the value 1e300 overflows f64"), "{err}");
    assert!(err.contains("--bc elimination"), "{err}");
}

#[test]
fn a_subnormal_youngs_modulus_is_reported_as_an_underflow() {
    let d = common::Dir::new("magnitudes", "subnormal");
    // E I = 1e-320 · 7.85e-13 rounds to 0: the beams have no stiffness at all.
    let model = d.file("m.ron", &cantilever("1e-320", "1.0", "", ""));
    let err = refused_not_as_mechanism(&model, &[]);
    assert!(err.contains(r#"element #1 "b1": its stiffness underflows f64"#), "{err}");
    assert!(err.contains("youngs_modulus = 1e-320") && err.contains("(reads E)"), "{err}");
}

#[test]
fn a_penalty_lost_in_rounding_is_named() {
    let d = common::Dir::new("magnitudes", "penalty");
    // β = 1e-300 next to a diagonal of 12 E I / L³ ≈ 75 N/m at N0 Uy (E = 1e9): lost.
    let model = d.file("m.ron", &cantilever("1e9", "1.0", "", "penalty: 1e-300,"));
    let err = refused_not_as_mechanism(&model, &[]);
    assert!(err.contains("penalty: β = 1e-300 N/m is lost in rounding"), "{err}");
    // Elimination does not use β: the model solves.
    assert_eq!(solve(&model, &["--bc", "elimination"]).0, 0);
}

#[test]
fn a_real_mechanism_keeps_its_message_even_with_a_huge_load() {
    let d = common::Dir::new("magnitudes", "mechanism");
    // No support at all, and a load far from overflow and one near it: a mechanism both times.
    for p in ["1.0", "1e298"] {
        let text = cantilever("1e9", p, "", "").replace(r#"Fix(node: "N0", dof: Uy), Fix(node: "N0", dof: Rz)"#, "");
        let (code, err) = solve(&d.file("m.ron", &text), &[]);
        assert_eq!(code, 1, "{err}");
        assert!(err.contains("the model is singular: a mechanism moves"), "P = {p}: {err}");
    }
}

/// `fem transient <model> --t-end 0.01 --dt 1e-4`: exit code and stderr.
fn transient(model: &Path) -> (i32, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_fem"))
        .arg("transient")
        .arg(model)
        .args(["--t-end", "0.01", "--dt", "1e-4"])
        .stdin(Stdio::null())
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr).into_owned();
    assert!(!err.contains("panicked"), "{err}");
    (out.status.code().unwrap_or(-1), err)
}

/// A mass `m` on a spring of 1e10 N/m, forced with history `time`, with `dynamics` settings.
fn oscillator(m: &str, time: &str, dynamics: &str) -> String {
    format!(
        r#"Model(schema_version: 1, name: "o",
    nodes: [Node(name: "A", x: 0.0), Node(name: "B", x: 1.0)],
    elements: [
        Spring(name: "k", from: "A", to: "B", stiffness: 1e10),
        PointMass(name: "m", node: "B", mass: {m}),
    ],
    constraints: [Fix(node: "A", dof: Uy)],
    loads: [Force(node: "B", dof: Uy, value: 1.0, time: {time})],
    dynamics: Dynamics(mass_lumping: Consistent{dynamics}),
)"#
    )
}

#[test]
fn transient_overflows_name_the_mass_the_damping_or_the_frequency() {
    let d = common::Dir::new("magnitudes", "transient");
    let ramp = "RampHold(ramp: 1e-3)";
    // Sanity: the oscillator itself runs.
    assert_eq!(transient(&d.file("ok.ron", &oscillator("1.0", ramp, ""))).0, 0);
    // M/(β dt²) = 1e308 · 4e8: the mass term of the effective stiffness overflows.
    let (code, err) = transient(&d.file("m.ron", &oscillator("1e308", ramp, "")));
    assert_eq!(code, 1, "{err}");
    assert!(err.contains(r#"overflows f64 at node "B" Uy: its mass term"#), "{err}");
    assert!(!err.contains("check the element parameters"), "{err}");
    // C = 1e300 · 1e10 overflows already: the coefficient is named.
    let (code, err) = transient(&d.file("c.ron", &oscillator("1.0", ramp, ", rayleigh_stiffness: 1e300")));
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("dynamics field rayleigh_stiffness: rayleigh_stiffness = 1e300 s"), "{err}");
    // C = 1e305 · 1 fits, γ C / (β dt) = 2e4 · 1e305 does not: the damping term is named.
    let (code, err) = transient(&d.file("a.ron", &oscillator("1.0", ramp, ", rayleigh_mass: 1e305")));
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("its damping term") && err.contains("rayleigh_mass"), "{err}");
    // (2π · 1e300)² overflows: the frequency is refused where it is written.
    let (code, err) = transient(&d.file("f.ron", &oscillator("1.0", "Sine(frequency: 1e300)", "")));
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("load #1 field time: Sine frequency = 1e300 Hz is too large"), "{err}");
}

#[test]
fn huge_values_in_errors_are_printed_compactly() {
    let d = common::Dir::new("magnitudes", "compact");
    // `{}` writes -1e300 as a 301-digit decimal; the messages keep six significant digits.
    let (code, err) = transient(&d.file("r.ron", &oscillator("1.0", "Constant", ", rayleigh_mass: -1e300")));
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("rayleigh_mass = -1e300 1/s is invalid"), "{err}");
    let (code, err) = solve(&d.file("p.ron", &cantilever("1e9", "1.0", "", "penalty: -1.234567891e300,")), &[]);
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("β = -1.23457e300 N/m is invalid"), "{err}");
    assert!(!err.contains("00000000"), "{err}");
}
