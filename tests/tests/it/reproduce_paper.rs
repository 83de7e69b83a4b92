//! Luo, Bresee, Rudnicki & Hartmann (2021), PLOS Comput Biol, Results (Figs 5–8): every number
//! of the Results section that the model computes, as printed by `follicle reproduce`.
//!
//! Parameters: the shipped studies models/studies/fig5.ron ... fig8.ron on the baseline
//! models/luo2021.ron.
//!
//! Each row is checked against the paper's value as printed in its text (listed below, not
//! taken from the program) within a tolerance with its reason:
//! - Figs 7–8: 3 % for single r(RS) values and 4 % for ratios of two of them (semi-quantitative
//!   results printed to three figures; the baseline was fitted to the profiles, not to these
//!   numbers; a ratio compounds two deviations);
//! - Fig 5 CS width: 10 % (semi-quantitative, a large quantity);
//! - Fig 5 RS width: 30 % (a small difference of two nearly equal r(RS) values amplifies a 2–3 %
//!   level error about tenfold).
//!
//! Also checks the `--json` document and that every figure is written as SVG and PNG.

use std::path::PathBuf;

use follicle_model::reproduce::{json, reproduce};
use integration_tests::default_studies_dir;

/// (id, the paper's text, tolerance).
const PAPER: [(&str, &str, f64); 13] = [
    ("fig5.rs_band_width_mean", "0.286 µm", 0.30),
    ("fig5.cs_band_width_max", "13.0 µm", 0.10),
    ("fig7e.r_rs_start", "2.97 µm", 0.03),
    ("fig7e.r_rs_end", "3.66 µm", 0.03),
    ("fig7e.ratio", "123.10 %", 0.04),
    ("fig7f.r_rs_balanced", "2.97 µm", 0.03),
    ("fig7f.r_rs_1_20", "1.57 µm", 0.03),
    ("fig7f.r_rs_20", "1.57 µm", 0.03),
    ("fig7f.ratio_1_20", "52.94 %", 0.04),
    ("fig7f.ratio_20", "52.94 %", 0.04),
    ("fig8.r_rs_start", "2.86 µm", 0.03),
    ("fig8.r_rs_end", "0.32 µm", 0.03),
    ("fig8.ratio", "11.17 %", 0.04),
];

const FIGURES: [&str; 8] = [
    "fig5/fig5_bands",
    "fig6/fig6a_profiles",
    "fig6/fig6b_feasible",
    "fig6/fig6c_map",
    "fig7e/fig7e_profiles",
    "fig7f/fig7f_profiles",
    "fig8/fig8a_profiles",
    "fig8/fig8b_response",
];

fn out_dir() -> PathBuf {
    let dir = std::env::temp_dir().join(format!("follicle-reproduce-test-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

#[test]
fn reproduce_every_row_within_its_tolerance_and_writes_all_figures() {
    let out = out_dir();
    let rows = reproduce(&default_studies_dir(), &out).unwrap();
    let doc: serde_json::Value = serde_json::from_str(&json(&rows)).unwrap();
    let rows = doc["rows"].as_array().unwrap();
    assert_eq!(rows.len(), PAPER.len(), "one row per number of the Results section");
    for (id, paper, tol) in PAPER {
        let row = rows.iter().find(|r| r["id"] == id).unwrap_or_else(|| panic!("row {id} missing"));
        assert_eq!(row["paper"], paper, "{id}: the paper's value as printed");
        assert!(row["quantity"].as_str().is_some_and(|q| !q.is_empty()));
        let (value, unit) = paper.split_once(' ').unwrap();
        let value: f64 = value.parse().unwrap();
        let ours = row["ours"].as_f64().unwrap();
        let rel = (ours - value).abs() / value;
        assert!((row["rel_diff"].as_f64().unwrap() - rel).abs() < 1e-12, "{id}: rel_diff is |ours − paper| / paper");
        assert_eq!(row["unit"], unit);
        assert!(rel < tol, "{id}: ours {ours} {unit}, paper {paper}, rel diff {rel:.4} > {tol}");
    }
    for stem in FIGURES {
        let png = std::fs::read(out.join(format!("{stem}.png"))).unwrap_or_else(|_| panic!("{stem}.png"));
        assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n", "{stem}.png is a PNG");
        let svg = std::fs::read_to_string(out.join(format!("{stem}.svg"))).unwrap();
        assert!(svg.contains("<svg") && svg.contains("r (µm)") || stem.ends_with("map") || stem.ends_with("response"));
    }
    for study in ["fig5", "fig6", "fig7e", "fig7f", "fig8"] {
        let csv = std::fs::read_to_string(out.join(study).join("results.csv")).unwrap();
        let header = csv.lines().next().unwrap();
        assert!(header.contains("r_rs_m"), "{study}: {header}");
        assert!(header.contains("_N_per_m"), "{study}: stiffness columns carry their unit: {header}");
    }
    let _ = std::fs::remove_dir_all(&out);
}
