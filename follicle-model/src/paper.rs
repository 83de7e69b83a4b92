//! The paper's Results as reference values, and our value for each (`follicle reproduce`).
//!
//! Every number in the Results section of Luo et al. (2021) that the model computes is one
//! [`Row`]: the two Fig 5 band widths and the r(RS) values and ratios of Figs 7E, 7F and 8.
//! The paper's numbers are targets: the model computes ours from the shipped study files.

use std::path::{Path, PathBuf};

use serde::Serialize;

use fem_model::ModelError;

use crate::{Study, StudyResults};

/// The study files `follicle reproduce` runs, in `models/studies/`.
/// `fig9a.ron` (Fig 9A, the relaxed bound) gives qualitative claims ([`crate::relaxed::claims`]), no rows.
pub const STUDY_FILES: [&str; 6] = ["fig5.ron", "fig6.ron", "fig7e.ron", "fig7f.ron", "fig8.ron", "fig9a.ron"];

/// The repository's `models/` folder, found at run time: the first `models` folder holding
/// `studies/fig5.ron` in the current directory or one of its parents, or beside one of the
/// running program's parent folders (`target/release/follicle` in a clone).
pub fn find_models_dir() -> Option<PathBuf> {
    let holds = |d: &Path| d.join("studies").join(STUDY_FILES[0]).is_file();
    let mut starts = Vec::new();
    if let Ok(cwd) = std::env::current_dir() {
        starts.push(cwd);
    }
    if let Ok(exe) = std::env::current_exe() {
        starts.push(exe);
    }
    starts.iter().flat_map(|s| s.ancestors()).map(|a| a.join("models")).find(|d| holds(d))
}

/// One paper-vs-ours comparison.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Row {
    /// Stable identifier, e.g. "fig7e.r_rs_end".
    pub id: String,
    /// What is compared.
    pub quantity: String,
    /// The paper's value exactly as printed, with its unit (e.g. "123.10 %").
    pub paper: String,
    /// The paper's value as a number, in `unit`.
    pub paper_value: f64,
    /// Our value, in `unit`.
    pub ours: f64,
    /// |ours − paper| / |paper|.
    pub rel_diff: f64,
    /// "µm" or "%".
    pub unit: &'static str,
}

impl Row {
    /// `paper` is the number as the paper prints it (e.g. "123.10"), in `unit`.
    fn new(id: &str, quantity: String, paper: &str, ours: f64, unit: &'static str) -> Self {
        let value: f64 = paper.parse().expect("a literal number");
        Row {
            id: id.into(),
            quantity,
            paper: format!("{paper} {unit}"),
            paper_value: value,
            ours,
            rel_diff: (ours - value).abs() / value.abs(),
            unit,
        }
    }
}

/// Loads the paper's studies from `dir`.
pub fn load_studies(dir: &Path) -> Result<Vec<Study>, ModelError> {
    STUDY_FILES.iter().map(|f| Study::from_file(dir.join(f))).collect()
}

fn find<'a, 'r>(all: &'a [StudyResults<'r>], name: &str) -> Result<&'a StudyResults<'r>, ModelError> {
    all.iter().find(|r| r.study.name == name).ok_or_else(|| ModelError::Invalid {
        path: name.into(),
        location: "reproduce".into(),
        message: format!("the study `{name}` is missing; keep the shipped models/studies/{name}.ron"),
    })
}

fn col(r: &StudyResults<'_>, name: &str) -> Result<Vec<f64>, ModelError> {
    r.column(name).ok_or_else(|| ModelError::Invalid {
        path: r.study.path.clone(),
        location: "outputs".into(),
        message: format!("`reproduce` needs the output or variable `{name}`; restore it in the study"),
    })
}

/// Band widths of Fig 5: for each (k2, k3) pair, max − min over k1 of r at the RS and at the CS
/// (m). Returns (k2, k3, width at RS, width at CS) per pair, in grid order.
pub fn fig5_band_widths(r: &StudyResults<'_>) -> Result<Vec<(f64, f64, f64, f64)>, ModelError> {
    let (k2, k3, rs, cs) = (col(r, "k2")?, col(r, "k3")?, col(r, "r_rs")?, col(r, "r_cs")?);
    let mut out: Vec<(f64, f64, f64, f64)> = Vec::new();
    for i in 0..k2.len() {
        let pair = (k2[i], k3[i]);
        if out.iter().any(|o| (o.0, o.1) == pair) {
            continue;
        }
        let members: Vec<usize> = (0..k2.len()).filter(|&j| (k2[j], k3[j]) == pair).collect();
        let width = |v: &[f64]| {
            let (lo, hi) =
                members.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &j| (a.min(v[j]), b.max(v[j])));
            hi - lo
        };
        out.push((pair.0, pair.1, width(&rs), width(&cs)));
    }
    Ok(out)
}

/// The comparison table from the results of the paper's studies.
pub fn rows(all: &[StudyResults<'_>]) -> Result<Vec<Row>, ModelError> {
    let um = 1e6;
    let mut rows = Vec::new();

    let f5 = find(all, "fig5")?;
    let widths = fig5_band_widths(f5)?;
    let mean_rs = widths.iter().map(|w| w.2).sum::<f64>() / widths.len() as f64;
    let k2_min = widths.iter().map(|w| w.0).fold(f64::INFINITY, f64::min);
    let max_cs = widths.iter().filter(|w| w.0 == k2_min).map(|w| w.3).fold(0.0, f64::max);
    rows.push(Row::new(
        "fig5.rs_band_width_mean",
        format!("Fig 5: band width (over k1) at the RS, mean of {} (k2, k3) pairs", widths.len()),
        "0.286",
        mean_rs * um,
        "µm",
    ));
    rows.push(Row::new(
        "fig5.cs_band_width_max",
        "Fig 5: largest band width at the CS, smallest k2".into(),
        "13.0",
        max_cs * um,
        "µm",
    ));

    let f7e = find(all, "fig7e")?;
    let rs = col(f7e, "r_rs")?;
    let (a, b) = (rs[0], rs[rs.len() - 1]);
    rows.push(Row::new("fig7e.r_rs_start", "Fig 7E: r(RS) at k5 + k6 = 1e4 N/m, k5 = k6".into(), "2.97", a * um, "µm"));
    rows.push(Row::new("fig7e.r_rs_end", "Fig 7E: r(RS) at k5 + k6 = 1e5 N/m, k5 = k6".into(), "3.66", b * um, "µm"));
    rows.push(Row::new("fig7e.ratio", "Fig 7E: r(RS) at 1e5 relative to 1e4 N/m".into(), "123.10", 100.0 * b / a, "%"));

    let f7f = find(all, "fig7f")?;
    let (ratio, rs) = (col(f7f, "k5/k6")?, col(f7f, "r_rs")?);
    let balanced =
        (0..ratio.len()).min_by(|&i, &j| ratio[i].ln().abs().total_cmp(&ratio[j].ln().abs())).expect("non-empty grid");
    let (lo, hi) = (0, ratio.len() - 1);
    let r0 = rs[balanced];
    rows.push(Row::new(
        "fig7f.r_rs_balanced",
        "Fig 7F: r(RS) at k5/k6 = 1 (k5 + k6 = 1e4 N/m)".into(),
        "2.97",
        r0 * um,
        "µm",
    ));
    for (id, i, label) in [("fig7f.r_rs_1_20", lo, "1/20"), ("fig7f.r_rs_20", hi, "20")] {
        rows.push(Row::new(id, format!("Fig 7F: r(RS) at k5/k6 = {label}"), "1.57", rs[i] * um, "µm"));
    }
    for (id, i, label) in [("fig7f.ratio_1_20", lo, "1/20"), ("fig7f.ratio_20", hi, "20")] {
        rows.push(Row::new(
            id,
            format!("Fig 7F: r(RS) at k5/k6 = {label} relative to balanced"),
            "52.94",
            100.0 * rs[i] / r0,
            "%",
        ));
    }

    let f8 = find(all, "fig8")?;
    let rs = col(f8, "r_rs")?;
    let (a, b) = (rs[0], rs[rs.len() - 1]);
    rows.push(Row::new("fig8.r_rs_start", "Fig 8A: r(RS) at k3 = 1e5 N/m".into(), "2.86", a * um, "µm"));
    rows.push(Row::new("fig8.r_rs_end", "Fig 8A: r(RS) at k3 = 1e6 N/m".into(), "0.32", b * um, "µm"));
    rows.push(Row::new("fig8.ratio", "Fig 8A: r(RS) at 1e6 relative to 1e5 N/m".into(), "11.17", 100.0 * b / a, "%"));
    Ok(rows)
}

/// The table as printed by `follicle reproduce`.
pub fn table(rows: &[Row]) -> String {
    use std::fmt::Write as _;
    let w = rows.iter().map(|r| r.quantity.chars().count()).max().unwrap_or(8);
    let mut s = String::new();
    let _ = writeln!(s, "{:<w$}  {:>12}  {:>12}  {:>9}", "quantity", "paper", "ours", "rel diff");
    for r in rows {
        let _ = writeln!(
            s,
            "{:<w$}  {:>12}  {:>12}  {:>8.2}%",
            r.quantity,
            r.paper.clone(),
            format!("{:.3} {}", r.ours, r.unit),
            100.0 * r.rel_diff
        );
    }
    s
}
