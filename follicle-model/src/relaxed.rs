//! Fig 9A: the Fig 6 grid with the bound on |r(RS)| relaxed from 4.8 µm to 12 µm, the paper's
//! qualitative claims about it as [`Claim`]s (computed from the study results, never typed in),
//! and a search of the geometry the paper leaves unstated (x_hb, x_cs; k1, k4) for settings that
//! satisfy Figs 5, 7, 8 and 9A together ([`geometry_search`]).
//!
//! The paper (Discussion, Fig 9 caption): "some of the C-shape profiles (dark gray) would be
//! possible if constraints based on experimental data were relaxed", the bound on r at the RS
//! being raised to 12 µm ("the norm of the maximal tissue displacement recorded in the same
//! experiment"), and "with more flexibility available near the RS, the deformation profiles
//! approach C-shapes".

use std::path::{Path, PathBuf};

use serde::Serialize;

use fem_model::model::{parse_ron, read_file};
use fem_model::plot::{LineFigure, PALETTE, Series};
use fem_model::study::StudySpec;
use fem_model::{BcMethod, ModelError};

use crate::paper::{Row, rows};
use crate::profile::{FollicleResult, Shape};
use crate::study_spec::{FigureSpec, OutputSpec, RuleSpec};
use crate::{Study, StudyResults};

/// The paper's bound on |r(RS)| in Figs 6B and 5–8: Whiteley et al.'s mean total tissue
/// displacement at the RS, 4.8 µm (in m).
pub const BOUND_MEAN: f64 = 4.8e-6;
/// The relaxed bound of Fig 9A: the maximal tissue displacement of the same experiment, 12 µm
/// (in m).
pub const BOUND_MAX: f64 = 12e-6;
/// The paper's r(RS) at the Fig 8 base state (k3 = 1e5 N/m), 2.86 µm (in m): the target of the
/// k2 fit at each searched geometry.
pub const R_RS_BASE: f64 = 2.86e-6;

/// A qualitative claim of the paper next to what our model gives.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Claim {
    /// Stable identifier, e.g. "fig9a.c_feasible".
    pub id: String,
    /// What is claimed.
    pub claim: String,
    /// The paper's statement.
    pub paper: String,
    /// Ours, with the computed numbers.
    pub ours: String,
    /// Whether ours agrees with the paper.
    pub agrees: bool,
}

fn find<'a, 'r>(all: &'a [StudyResults<'r>], name: &str) -> Result<&'a StudyResults<'r>, ModelError> {
    all.iter().find(|r| r.study.name == name).ok_or_else(|| ModelError::Invalid {
        path: name.into(),
        location: "reproduce".into(),
        message: format!("the study `{name}` is missing; keep the shipped models/studies/{name}.ron"),
    })
}

/// Depths (m) where a sampled profile changes sign, linearly interpolated between samples,
/// on [x0, x0 + 0.95 (x1 − x0)) like the shape class.
pub fn zero_crossings(x: &[f64], r: &[f64]) -> Vec<f64> {
    let (x0, x1) = (x[0], x[x.len() - 1]);
    let end = x0 + crate::profile::SHAPE_WINDOW * (x1 - x0);
    let mut out = Vec::new();
    for i in 0..x.len().saturating_sub(1) {
        if x[i] >= end {
            break;
        }
        if r[i] != 0.0 && r[i + 1] != 0.0 && (r[i] > 0.0) != (r[i + 1] > 0.0) {
            out.push(x[i] + (x[i + 1] - x[i]) * r[i] / (r[i] - r[i + 1]));
        }
    }
    out
}

/// The C point with the smallest |r(RS)| (the C shape nearest to feasibility): (index, |r(RS)| in m).
pub fn nearest_c(results: &StudyResults<'_>) -> Option<(usize, f64)> {
    results
        .points
        .iter()
        .enumerate()
        .filter(|(_, p)| p.ext.shape == Shape::C)
        .map(|(i, p)| (i, p.ext.r_rs.abs()))
        .min_by(|a, b| a.1.total_cmp(&b.1))
}

/// The most C-like feasible S1 profile: the one whose zero crossing lies deepest (nearest the
/// base): (index, crossing depth in m, most negative r in m). Needs kept profiles.
pub fn most_c_like_s1(results: &StudyResults<'_>) -> Option<(usize, f64, f64)> {
    results
        .points
        .iter()
        .enumerate()
        .filter(|(_, p)| p.feasible && p.ext.shape == Shape::S1 && !p.ext.x.is_empty())
        .filter_map(|(i, p)| {
            let z = *zero_crossings(&p.ext.x, &p.ext.r).first()?;
            Some((i, z, p.ext.r.iter().copied().fold(f64::INFINITY, f64::min)))
        })
        .min_by(|a, b| a.1.total_cmp(&b.1))
}

fn count(results: &StudyResults<'_>, f: impl Fn(&crate::PointResult) -> bool) -> usize {
    results.points.iter().filter(|p| f(p)).count()
}

fn at(results: &StudyResults<'_>, i: usize) -> String {
    let s = results.study;
    s.variables
        .iter()
        .zip(&results.points[i].vars)
        .map(|(v, x)| format!("{} = {:.3e} {}", v.name, x, v.unit))
        .collect::<Vec<_>>()
        .join(", ")
}

/// The paper's qualitative claims on Figs 6B and 9A, from the results of `fig6` and `fig9a`.
pub fn claims(all: &[StudyResults<'_>]) -> Result<Vec<Claim>, ModelError> {
    let (f6, f9) = (find(all, "fig6")?, find(all, "fig9a")?);
    let um = 1e6;
    let mut out = Vec::new();
    let c6 = count(f6, |p| p.feasible && p.ext.shape == Shape::C);
    out.push(Claim {
        id: "fig6.no_c_feasible".into(),
        claim: "Fig 6B: feasible C shapes with |r(RS)| < 4.8 µm".into(),
        paper: "none (\"the C-shape is excluded\")".into(),
        ours: format!("{c6} of {} grid points", f6.points.len()),
        agrees: c6 == 0,
    });
    let c9 = count(f9, |p| p.feasible && p.ext.shape == Shape::C);
    let nearest = match nearest_c(f9) {
        Some((i, r)) => format!("nearest C at |r(RS)| = {:.1} µm ({})", r * um, at(f9, i)),
        None => "no C shape on the grid".into(),
    };
    out.push(Claim {
        id: "fig9a.c_feasible".into(),
        claim: "Fig 9A: feasible C shapes with |r(RS)| < 12 µm".into(),
        paper: "some (dark gray)".into(),
        ours: format!("{c9} of {} grid points; {nearest}", f9.points.len()),
        agrees: c9 > 0,
    });
    let (s6, s9) = (most_c_like_s1(f6), most_c_like_s1(f9));
    let describe = |r: &StudyResults<'_>, s: Option<(usize, f64, f64)>| match s {
        Some((i, z, min)) => format!("crossing at x = {:.3} mm, min r = {:.2} µm ({})", z * 1e3, min * um, at(r, i)),
        None => "no feasible S1".into(),
    };
    out.push(Claim {
        id: "fig9a.approach_c".into(),
        claim: "Fig 9A: relaxing the bound, feasible profiles approach C shapes (most C-like feasible S1: deepest \
                zero crossing)"
            .into(),
        paper: "\"the deformation profiles approach C-shapes\"".into(),
        ours: format!("4.8 µm: {}; 12 µm: {}", describe(f6, s6), describe(f9, s9)),
        agrees: matches!((s6, s9), (Some(a), Some(b)) if b.1 < a.1),
    });
    Ok(out)
}

/// The claims as printed by `follicle reproduce`.
pub fn claims_table(claims: &[Claim]) -> String {
    use std::fmt::Write as _;
    let mut s = String::from("\nqualitative claims (paper vs ours)\n");
    for c in claims {
        let _ = writeln!(s, "- {} [{}]", c.claim, if c.agrees { "agrees" } else { "DISAGREES" });
        let _ = writeln!(s, "    paper: {}", c.paper);
        let _ = writeln!(s, "    ours:  {}", c.ours);
    }
    s
}

/// The tolerance of each paper row (the same as the reproduction test's, for the same reasons):
/// 3 % for single r(RS) values and 4 % for ratios of two (semi-quantitative results printed to
/// three figures; a ratio compounds two deviations), 10 % for the Fig 5 CS width (a large
/// quantity), 30 % for the Fig 5 RS width (a small difference of two nearly equal values).
pub fn tolerance(id: &str) -> f64 {
    match id {
        "fig5.rs_band_width_mean" => 0.30,
        "fig5.cs_band_width_max" => 0.10,
        i if i.ends_with("ratio") || i.contains("ratio_") => 0.04,
        _ => 0.03,
    }
}

/// One searched geometry and how it fares against Figs 5–8 and 9A.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct GeometryPoint {
    /// The geometry: (parameter name, SI value) of every grid variable other than k2 and k3.
    pub geometry: Vec<(String, f64)>,
    /// The unit of each geometry value.
    pub units: Vec<String>,
    /// Feasible C shapes with |r(RS)| < 12 µm (Fig 9A wants some).
    pub c_feasible_12: usize,
    /// Feasible C shapes with |r(RS)| < 4.8 µm (Fig 6B wants none).
    pub c_feasible_48: usize,
    /// Feasible S shapes with |r(RS)| < 4.8 µm (Fig 6B wants some).
    pub s_feasible_48: usize,
    /// The smallest |r(RS)| of a C shape on the (k2, k3) grid, in m.
    pub nearest_c: Option<f64>,
    /// k2 (N/m) giving r(RS) = 2.86 µm at the Fig 8 base state (None: none in [1e3, 1e6] N/m).
    pub k2_fit: Option<f64>,
    /// The largest |ours − paper| / paper / tolerance over the paper's rows of Figs 5, 7 and 8
    /// at `k2_fit` (≤ 1: every row within its tolerance).
    pub worst_row: f64,
    /// The row with the largest deviation.
    pub worst_row_id: String,
}

impl GeometryPoint {
    /// Fig 9A and Fig 6B hold: some C feasible at 12 µm, none at 4.8 µm, some S at 4.8 µm.
    pub fn satisfies_fig9a(&self) -> bool {
        self.c_feasible_12 > 0 && self.c_feasible_48 == 0 && self.s_feasible_48 > 0
    }
    /// Every paper row of Figs 5, 7 and 8 within its tolerance.
    pub fn satisfies_rows(&self) -> bool {
        self.worst_row <= 1.0
    }
}

/// The parameters passed to the row studies at each geometry, evaluated from the search model
/// (which may define them from others, e.g. x_cs = x_hb + cs_above_hb): the depths and springs
/// the paper leaves unstated or bounds only.
pub const GEOMETRY_PARAMS: [&str; 4] = ["x_hb", "x_cs", "k1", "k4"];

/// The studies whose rows are checked at every geometry, in `models/studies/`.
pub const ROW_STUDIES: [&str; 4] = ["fig5.ron", "fig7e.ron", "fig7f.ron", "fig8.ron"];

/// Searches the geometries of a study that varies k2, k3 and geometry parameters (e.g.
/// `models/studies/fig9-geometry.ron`, with the 12 µm rules): for each geometry, Fig 9A and 6B
/// from its (k2, k3) grid, then k2 fitted to the Fig 8 base value and the paper's rows of Figs 5,
/// 7 and 8 from the shipped studies in `studies_dir` run at that geometry and k2.
pub fn geometry_search(search: &StudyResults<'_>, studies_dir: &Path) -> Result<Vec<GeometryPoint>, ModelError> {
    let study = search.study;
    check_geometry_study(study)?;
    let invalid = |m: String| ModelError::Invalid { path: study.path.clone(), location: "vary".into(), message: m };
    let (j2, j3) = match (study.variable("k2"), study.variable("k3")) {
        (Some(a), Some(b)) => (a, b),
        _ => return Err(invalid("a geometry search varies k2 and k3 (and the geometry)".into())),
    };
    let geo_vars: Vec<usize> = (0..study.variables.len()).filter(|&j| j != j2 && j != j3).collect();
    let key = |p: &crate::PointResult| geo_vars.iter().map(|&j| p.vars[j]).collect::<Vec<f64>>();
    let mut groups: Vec<(Vec<f64>, Vec<usize>)> = Vec::new();
    for (i, p) in search.points.iter().enumerate() {
        let k = key(p);
        match groups.iter_mut().find(|g| g.0 == k) {
            Some(g) => g.1.push(i),
            None => groups.push((k, vec![i])),
        }
    }
    let row_specs = load_row_specs(studies_dir)?;
    let mut out = Vec::new();
    for (values, members) in groups {
        let geometry: Vec<(String, f64)> =
            geo_vars.iter().zip(&values).map(|(&j, &v)| (study.variables[j].name.clone(), v)).collect();
        let pts: Vec<&crate::PointResult> = members.iter().map(|&i| &search.points[i]).collect();
        let c = |p: &&crate::PointResult| p.ext.shape == Shape::C;
        let c_feasible_12 = pts.iter().filter(|p| p.feasible && c(p)).count();
        let c_feasible_48 = pts.iter().filter(|p| p.feasible && c(p) && p.ext.r_rs.abs() < BOUND_MEAN).count();
        let s_feasible_48 = pts.iter().filter(|p| p.feasible && !c(p) && p.ext.r_rs.abs() < BOUND_MEAN).count();
        let nearest_c = pts.iter().filter(|p| c(p)).map(|p| p.ext.r_rs.abs()).min_by(f64::total_cmp);
        let k2_fit = fit_k2(study, &geometry)?;
        let (mut worst_row, mut worst_row_id) = (f64::INFINITY, "no k2 fits the Fig 8 base value".to_string());
        if let Some(k2) = k2_fit {
            let values = study.model.evaluate(&study.model.overrides(&geometry)?)?;
            let params = study.model.parameters();
            let mut fixed: Vec<(String, f64)> =
                GEOMETRY_PARAMS.iter().filter_map(|&n| params.index(n).map(|i| (n.to_string(), values[i]))).collect();
            fixed.push(("k2".into(), k2));
            let rows = rows_at(&row_specs, studies_dir, &fixed)?;
            (worst_row, worst_row_id) = rows
                .iter()
                .map(|r| (r.rel_diff / tolerance(&r.id), r.id.clone()))
                .max_by(|a, b| a.0.total_cmp(&b.0))
                .expect("rows");
        }
        out.push(GeometryPoint {
            geometry,
            units: geo_vars.iter().map(|&j| study.variables[j].unit.clone()).collect(),
            c_feasible_12,
            c_feasible_48,
            s_feasible_48,
            nearest_c,
            k2_fit,
            worst_row,
            worst_row_id,
        });
    }
    Ok(out)
}

/// A parsed study file and its label (the path, for messages).
pub type LabelledSpec = (StudySpec<OutputSpec, RuleSpec, FigureSpec>, String);

/// The specs of [`ROW_STUDIES`] in `studies_dir`, with their labels.
pub fn load_row_specs(studies_dir: &Path) -> Result<Vec<LabelledSpec>, ModelError> {
    ROW_STUDIES
        .iter()
        .map(|f| {
            let path = studies_dir.join(f);
            let label = path.display().to_string();
            parse_ron::<StudySpec<OutputSpec, RuleSpec, FigureSpec>>(&read_file(&path)?, &label, "Study")
                .map(|s| (s, label))
        })
        .collect()
}

/// Refuses row studies whose kept results would exceed `follicle study`'s limits (before any
/// geometry is run).
pub fn rows_at_check(specs: &[LabelledSpec], dir: &Path) -> Result<(), ModelError> {
    for s in row_studies(specs, dir, &[])? {
        check_row_study(&s)?;
    }
    Ok(())
}

fn check_row_study(s: &Study) -> Result<(), ModelError> {
    fem_model::cli::study::check_kept(
        s,
        s.points.len(),
        "vary",
        "`follicle geometry` runs this study at every geometry and keeps its points: use fewer points on its `vary` \
         axes",
    )
}

fn row_studies(specs: &[LabelledSpec], dir: &Path, fixed: &[(String, f64)]) -> Result<Vec<Study>, ModelError> {
    specs
        .iter()
        .map(|(spec, label)| {
            let mut spec = spec.clone();
            spec.fixed.extend(fixed.iter().cloned());
            // Figures are not drawn here; dropping them also skips their validation.
            spec.figures.clear();
            Study::try_from_spec(spec, label, dir)
        })
        .collect()
}

/// The paper's rows of Figs 5, 7, 8 with the row studies run at `fixed` (name, SI value).
pub fn rows_at(specs: &[LabelledSpec], dir: &Path, fixed: &[(String, f64)]) -> Result<Vec<Row>, ModelError> {
    let studies = row_studies(specs, dir, fixed)?;
    for s in &studies {
        check_row_study(s)?;
    }
    let results = studies.iter().map(|s| s.run(Some(1), false)).collect::<Result<Vec<_>, _>>()?;
    rows(&results)
}

/// k2 (N/m) at which r(RS) of the search study's model, at `geometry`, is the paper's Fig 8 base
/// value 2.86 µm: bracketed on 31 log-spaced values over [1e3, 1e6] N/m (the paper's k2 range),
/// then bisected in log k2 to 1e-6 relative.
pub fn fit_k2(study: &Study, geometry: &[(String, f64)]) -> Result<Option<f64>, ModelError> {
    let model = &study.model;
    let mut pairs: Vec<(String, f64)> = study
        .points
        .first()
        .map(|p| p.overrides.iter().map(|&(i, v)| (model.parameters().names()[i].clone(), v)).collect())
        .unwrap_or_default();
    pairs.retain(|(n, _)| n != "k2" && n != "k3");
    pairs.extend(geometry.iter().cloned());
    let mut solver = model.solver(BcMethod::Penalty)?;
    let mut excess = |k2: f64| -> Result<f64, ModelError> {
        let mut p = pairs.clone();
        p.push(("k2".into(), k2));
        let values = model.evaluate(&model.overrides(&p)?)?;
        let s = solver.solve(&values)?;
        Ok(FollicleResult::try_new(model, &s)?.r_rs - R_RS_BASE)
    };
    let n = 31;
    let ks: Vec<f64> = (0..n).map(|i| 10f64.powf(3.0 + 3.0 * i as f64 / (n - 1) as f64)).collect();
    let mut prev = (ks[0], excess(ks[0])?);
    for &k in &ks[1..] {
        let e = excess(k)?;
        if (e > 0.0) != (prev.1 > 0.0) {
            let (mut a, mut b, fa) = (prev.0, k, prev.1);
            while b / a > 1.0 + 1e-6 {
                let m = (a * b).sqrt();
                if (excess(m)? > 0.0) == (fa > 0.0) {
                    a = m;
                } else {
                    b = m;
                }
            }
            return Ok(Some((a * b).sqrt()));
        }
        prev = (k, e);
    }
    Ok(None)
}

/// A geometry search counts feasible C shapes at 12 µm (Fig 9A) and, among them, those below
/// 4.8 µm (Fig 6B): it needs the Fig 9A rules (the 12 µm bound on |r(RS)| and the sign rule near
/// the RS) and the shape class. Without them every point would count as feasible.
pub fn check_geometry_study(study: &Study) -> Result<(), ModelError> {
    let ext = study.ext();
    // The bound must be read where r(RS) is: at a parameter equal to the follicle's RS depth.
    let base = study.model.evaluate(&[])?;
    let x_rs = crate::sections::follicle(&study.model).map(|f| f.rs.eval(&base));
    let bound = ext.rules.iter().any(|r| {
        matches!(*r, crate::study::Rule::MaxAbsR { at: crate::study::Depth::Param(i), below }
            if Some(base[i]) == x_rs && (below - BOUND_MAX).abs() <= 1e-9 * BOUND_MAX)
    });
    let sign = ext.rules.iter().any(|r| matches!(r, crate::study::Rule::OneSign { .. }));
    let mut missing = Vec::new();
    if !bound {
        missing.push("MaxAbsR(at: Param(\"x_rs\"), below: 12e-6) (the Fig 9A bound on |r(RS)|)");
    }
    if !sign {
        missing.push(
            "a OneSign rule (e.g. OneSign(from: Metres(0.55e-3), to: Metres(0.65e-3), side: OppositeToDeflection))",
        );
    }
    if !ext.record_shape {
        missing.push("the `Shape` output");
    }
    if missing.is_empty() {
        return Ok(());
    }
    Err(ModelError::Invalid {
        path: study.path.clone(),
        location: if bound && sign { "outputs".into() } else { "feasible".into() },
        message: format!(
            "a geometry search needs the Fig 9A rules in `feasible` and the `Shape` output; missing: {}; see \
             models/studies/fig9-geometry.ron (without them every point would count as feasible)",
            missing.join("; ")
        ),
    })
}

/// Lines of the search report.
pub fn geometry_table(points: &[GeometryPoint]) -> String {
    use std::fmt::Write as _;
    let mut s = String::new();
    let head: Vec<String> = points.first().map_or(Vec::new(), |p| p.geometry.iter().map(|g| g.0.clone()).collect());
    let _ = writeln!(
        s,
        "{}  C<12µm  C<4.8µm  S<4.8µm  nearest C |r(RS)| (µm)  k2 fit (N/m)  worst row/tol  9A  5,7,8",
        head.iter().map(|h| format!("{h:>12}")).collect::<String>()
    );
    for p in points {
        let _ = writeln!(
            s,
            "{}  {:>6}  {:>7}  {:>7}  {:>23}  {:>12}  {:>13}  {:>2}  {:>5}",
            p.geometry.iter().map(|g| format!("{:>12.3e}", g.1)).collect::<String>(),
            p.c_feasible_12,
            p.c_feasible_48,
            p.s_feasible_48,
            p.nearest_c.map_or("-".into(), |r| format!("{:.2}", r * 1e6)),
            p.k2_fit.map_or("-".into(), |k| format!("{k:.3e}")),
            if p.worst_row.is_finite() { format!("{:.2} ({})", p.worst_row, p.worst_row_id) } else { "-".into() },
            if p.satisfies_fig9a() { "y" } else { "n" },
            if p.satisfies_rows() { "y" } else { "n" },
        );
    }
    let both: Vec<&GeometryPoint> = points.iter().filter(|p| p.satisfies_fig9a() && p.satisfies_rows()).collect();
    let _ = writeln!(s, "\n{} of {} geometries satisfy Figs 5, 7, 8 and 9A together", both.len(), points.len());
    s
}

/// Figures of the search: nearest-C |r(RS)| and the worst paper row against the first geometry
/// variable, one curve per value of the second, at the first value of the others.
pub fn geometry_figures(points: &[GeometryPoint]) -> Vec<(String, LineFigure)> {
    let Some(first) = points.first() else { return Vec::new() };
    let names: Vec<&str> = first.geometry.iter().map(|g| g.0.as_str()).collect();
    let scale = |k: usize| match first.units[k].as_str() {
        "m" => (1e3, "mm".to_string()),
        u => (1.0, u.to_string()),
    };
    let base: Vec<f64> = first.geometry.iter().map(|g| g.1).collect();
    let mut seconds: Vec<f64> = Vec::new();
    for p in points {
        let v = p.geometry.get(1).map_or(0.0, |g| g.1);
        if !seconds.contains(&v) {
            seconds.push(v);
        }
    }
    let curve = |f: &dyn Fn(&GeometryPoint) -> f64| -> Vec<Series> {
        seconds
            .iter()
            .enumerate()
            .map(|(k, &v)| {
                let members: Vec<&GeometryPoint> = points
                    .iter()
                    .filter(|p| {
                        p.geometry.get(1).is_none_or(|g| g.1 == v)
                            && p.geometry.iter().skip(2).zip(base.iter().skip(2)).all(|(g, b)| g.1 == *b)
                    })
                    .collect();
                let (sx, _) = scale(0);
                let label = match names.get(1) {
                    Some(n) => {
                        let (s, u) = scale(1);
                        format!("{n} = {:.3} {u}", v * s)
                    }
                    None => String::new(),
                };
                Series {
                    label,
                    x: members.iter().map(|p| p.geometry[0].1 * sx).collect(),
                    y: members.iter().map(|p| f(p)).collect(),
                    color: PALETTE[k % PALETTE.len()],
                    width: 2,
                }
            })
            .collect()
    };
    let (sx, ux) = scale(0);
    let x_span = (
        points.iter().map(|p| p.geometry[0].1 * sx).fold(f64::INFINITY, f64::min),
        points.iter().map(|p| p.geometry[0].1 * sx).fold(f64::NEG_INFINITY, f64::max),
    );
    let hline = |label: &str, y: f64, color| Series {
        label: label.into(),
        x: vec![x_span.0, x_span.1],
        y: vec![y; 2],
        color,
        width: 1,
    };
    let others = names.iter().zip(&base).skip(2).map(|(n, b)| format!("{n} = {b:.0e}")).collect::<Vec<_>>().join(", ");
    let mut near = curve(&|p| p.nearest_c.map_or(f64::NAN, |r| r * 1e6));
    near.push(hline("12 µm (Fig 9A bound)", 12.0, PALETTE[6]));
    near.push(hline("4.8 µm (Fig 6B bound)", 4.8, PALETTE[4]));
    let mut worst = curve(&|p| p.worst_row.min(10.0));
    worst.push(hline("every row within tolerance below this line", 1.0, PALETTE[6]));
    vec![
        (
            "geometry_nearest_c".into(),
            LineFigure {
                title: format!("smallest |r(RS)| of a C shape on the (k2, k3) grid ({others})"),
                x_label: format!("{} ({ux})", names[0]),
                y_label: "nearest C: |r(RS)| (µm)".into(),
                series: near,
                markers: vec![],
                zero_line: false,
            },
        ),
        (
            "geometry_paper_rows".into(),
            LineFigure {
                title: format!("Figs 5, 7, 8 at k2 fitted to r(RS) = 2.86 µm ({others})"),
                x_label: format!("{} ({ux})", names[0]),
                y_label: "worst |ours − paper| / paper / tolerance (-, capped at 10)".into(),
                series: worst,
                markers: vec![],
                zero_line: false,
            },
        ),
    ]
}

/// Arguments of `follicle geometry`.
#[derive(Debug, Clone, clap::Args)]
pub struct GeometryArgs {
    /// The search study (default: `<models>/studies/fig9-geometry.ron`).
    #[arg(long, value_name = "FILE")]
    pub study: Option<PathBuf>,
    /// The models folder (default: the repository's `models/`).
    #[arg(long, value_name = "DIR")]
    pub models: Option<PathBuf>,
    /// Output folder for `geometry.csv` and the figures.
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Print the points as JSON (SI) instead of the table.
    #[arg(long)]
    pub json: bool,
}

/// `geometry.csv`: one row per geometry, SI units in the header.
pub fn geometry_csv(points: &[GeometryPoint]) -> Vec<u8> {
    use std::io::Write as _;
    let mut out = Vec::new();
    if let Some(p) = points.first() {
        for ((n, _), u) in p.geometry.iter().zip(&p.units) {
            let _ = write!(out, "{}{},", n, fem_model::study::run::unit_suffix(u));
        }
    }
    let _ = writeln!(
        out,
        "c_feasible_12um,c_feasible_4p8um,s_feasible_4p8um,nearest_c_r_rs_m,k2_fit_N_per_m,worst_row_over_tolerance,worst_row,satisfies_fig9a,satisfies_rows"
    );
    for p in points {
        for (_, v) in &p.geometry {
            let _ = write!(out, "{v:e},");
        }
        let _ = writeln!(
            out,
            "{},{},{},{},{},{},{},{},{}",
            p.c_feasible_12,
            p.c_feasible_48,
            p.s_feasible_48,
            p.nearest_c.map_or("".into(), |r| format!("{r:e}")),
            p.k2_fit.map_or("".into(), |k| format!("{k:e}")),
            p.worst_row,
            p.worst_row_id,
            p.satisfies_fig9a(),
            p.satisfies_rows()
        );
    }
    out
}

/// Runs `follicle geometry`.
pub fn run(args: &GeometryArgs) -> Result<(), ModelError> {
    let models = match &args.models {
        Some(m) => m.clone(),
        None => crate::paper::find_models_dir().ok_or_else(|| ModelError::Invalid {
            path: "follicle geometry".into(),
            location: "option --models".into(),
            message: "cannot find the repository's models/ folder; pass --models DIR".into(),
        })?,
    };
    let path = args.study.clone().unwrap_or_else(|| models.join("studies").join("fig9-geometry.ron"));
    let study = Study::from_file(&path)?;
    check_geometry_study(&study)?;
    // The search keeps every point's results: the limits of `follicle study`, before it runs.
    fem_model::cli::study::check_kept(
        &study,
        study.points.len(),
        "vary",
        "`follicle geometry` keeps every point of the search: use fewer values on the `vary` axes",
    )?;
    // So do the row studies at each geometry (as `rows_at` runs them).
    let studies_dir = models.join("studies");
    rows_at_check(&load_row_specs(&studies_dir)?, &studies_dir)?;
    let results = study.run(None, false)?;
    let points = geometry_search(&results, &models.join("studies"))?;
    if let Some(dir) = &args.out {
        fem_model::output::ensure_dir(dir)?;
        fem_model::output::write_atomic(&dir.join("geometry.csv"), &geometry_csv(&points))?;
        for (stem, fig) in geometry_figures(&points) {
            use fem_model::plot::Figure as _;
            fig.write(&dir.join(stem), (960, 600))?;
        }
    }
    if args.json {
        fem_model::cli::print(&format!("{}\n", serde_json::to_string(&points).expect("serializable")))
    } else {
        fem_model::cli::print(&geometry_table(&points))
    }
}
