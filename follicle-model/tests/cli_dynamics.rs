//! The `follicle modal` and `follicle transient` command lines: JSON shape, files written, and
//! clear errors with a non-zero exit for bad input.

use std::process::Command;

fn follicle(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_follicle"))
        .args(args)
        .current_dir(concat!(env!("CARGO_MANIFEST_DIR"), "/.."))
        .output()
        .expect("run follicle")
}

fn json(out: &std::process::Output) -> serde_json::Value {
    assert!(out.status.success(), "stderr: {}", String::from_utf8_lossy(&out.stderr));
    serde_json::from_slice(&out.stdout).expect("one JSON object on stdout")
}

#[test]
fn modal_json_has_frequencies_and_full_mode_vectors() {
    let v = json(&follicle(&["modal", "models/examples/cantilever.ron", "--modes", "3", "--json"]));
    let f = v["frequencies_hz"].as_array().unwrap();
    let modes = v["modes"].as_array().unwrap();
    assert_eq!(f.len(), 3);
    assert_eq!(modes.len(), 3);
    assert_eq!(modes[0].as_array().unwrap().len(), 22, "11 nodes × (Uy, Rz)");
    // f1 = 1.8751² √(EI/ρAL⁴)/2π = 7.0614 Hz for the example's steel rod.
    assert!((f[0].as_f64().unwrap() / 7.0614 - 1.0).abs() < 1e-4, "{}", f[0]);
}

#[test]
fn transient_json_and_files() {
    let dir = std::env::temp_dir().join(format!("follicle-transient-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let out = follicle(&[
        "transient",
        "models/luo2021-dynamic.ron",
        "--t-end",
        "0.02",
        "--dt",
        "2e-5",
        "--json",
        "--out",
        dir.to_str().unwrap(),
    ]);
    let v = json(&out);
    let t = v["t"].as_array().unwrap();
    let r = v["r_rs"].as_array().unwrap();
    assert_eq!(t.len(), 1001);
    assert_eq!(r.len(), t.len());
    assert_eq!(t[0].as_f64(), Some(0.0));
    assert!((t[1000].as_f64().unwrap() - 0.02).abs() < 1e-15);
    // Starts at rest; ends near the static r(RS) = +2.873 µm (10 ms after the ramp, τ = 1 ms).
    assert_eq!(r[0].as_f64(), Some(0.0));
    let end = r[1000].as_f64().unwrap();
    assert!((end / 2.873e-6 - 1.0).abs() < 1e-3, "{end}");
    for f in ["timeseries.csv", "r_rs.svg", "r_rs.png", "r_xt.csv", "r_xt.svg", "r_xt.png"] {
        assert!(dir.join(f).is_file(), "{f} missing");
    }
    let csv = std::fs::read_to_string(dir.join("timeseries.csv")).unwrap();
    let header = csv.lines().next().unwrap();
    assert!(header.starts_with("t_s,u1_W1_Uy_m,θ2_W1_Rz_rad") && header.ends_with("r_rs_m"), "{header}");
    assert_eq!(csv.lines().count(), 1002);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn bad_transient_input_fails_with_a_clear_message() {
    for (args, needle) in [
        (vec!["--t-end", "0.01", "--dt", "0"], "--dt"),
        (vec!["--t-end", "0.01", "--dt", "-1e-5"], "--dt"),
        (vec!["--t-end", "1e-6", "--dt", "1e-5"], "--t-end"),
        (vec!["--t-end", "0.01", "--dt", "1e-5", "--hht", "0.9"], "--hht"),
        (vec!["--t-end", "0.01", "--dt", "1e-5", "--set", "rho_whisker=-1"], "density"),
    ] {
        let mut all = vec!["transient", "models/luo2021-dynamic.ron"];
        all.extend(args);
        let out = follicle(&all);
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success(), "{all:?} should fail");
        assert!(err.contains(needle) && !err.contains("panicked"), "{all:?}: {err}");
        assert!(out.stdout.is_empty(), "nothing on stdout for a failed run");
    }
    let out = follicle(&["modal", "models/luo2021.ron"]);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("mass"));
}
