//! The generic study figures: outputs against a grid variable ([`FigureSpec::Curve`]) and one
//! output over two grid variables ([`FigureSpec::HeatMap`]). Values are shown with SI prefixes
//! chosen from the data; files are `<file>.svg` and `<file>.png` in the output folder.

use std::path::{Path, PathBuf};

use super::spec::{CurveFigure, FigureSpec, HeatMapFigure};
use super::{Study, StudyResults};
use crate::error::ModelError;
use crate::heatmap::HeatMap;
use crate::plot::{Figure, LineFigure, PALETTE, Series};
use crate::plugin::{Plugin, StudyExtension as _};
use crate::units::scale_for_all;

/// Checks a figure's references against the study; the message says what to change.
/// Most cells a HeatMap draws (500 × 500): one SVG rectangle each, and far more than a figure
/// can show.
pub const MAX_HEATMAP_CELLS: usize = 250_000;

pub fn validate<P: Plugin>(study: &Study<P>, figure: &FigureSpec) -> Result<(), String> {
    let variable = |name: &str| {
        study.variable(name).map(|_| ()).ok_or_else(|| {
            let known: Vec<&str> = study.variables.iter().map(|v| v.name.as_str()).collect();
            format!("`{name}` is not a grid variable; the study varies: {}", known.join(", "))
        })
    };
    let output = |name: &str| {
        study.output(name).map(|_| ()).ok_or_else(|| {
            let known: Vec<&str> = study.outputs.iter().map(|o| o.name.as_str()).collect();
            format!("`{name}` is not an output; the study records: {}", known.join(", "))
        })
    };
    match figure {
        FigureSpec::Curve(c) => {
            variable(&c.x)?;
            if c.y.is_empty() {
                return Err("`y` is empty; list at least one output".into());
            }
            c.y.iter().try_for_each(|y| output(y))
        }
        FigureSpec::HeatMap(h) => {
            variable(&h.x)?;
            variable(&h.y)?;
            if h.x == h.y {
                return Err("`x` and `y` are the same variable; use two different ones".into());
            }
            output(&h.value)?;
            // One cell per distinct (x, y): scattered points would make a cell each.
            let distinct = |name: &str| study.variable(name).and_then(|v| study.points.distinct_values(v));
            let (Some(nx), Some(ny)) = (distinct(&h.x), distinct(&h.y)) else {
                return Err("a HeatMap needs x and y on a grid, and a sampled design scatters its points; use a \
                            Grid design for the map, or a Curve"
                    .into());
            };
            if nx.saturating_mul(ny) > MAX_HEATMAP_CELLS {
                return Err(format!(
                    "{nx} × {ny} cells, more than a HeatMap draws ({MAX_HEATMAP_CELLS}); use fewer values of `{}` or `{}`",
                    h.x, h.y
                ));
            }
            Ok(())
        }
    }
}

/// Draws every generic figure of `results` into `dir`; returns the files written.
pub fn draw_all<P: Plugin>(results: &StudyResults<'_, P>, dir: &Path) -> Result<Vec<PathBuf>, ModelError> {
    let mut files = Vec::new();
    for f in &results.study.figures {
        let stem = dir.join(f.file());
        match f {
            FigureSpec::Curve(c) => curve(results, c).write(&stem, (900, 600))?,
            FigureSpec::HeatMap(h) => heat_map(results, h).write(&stem, (900, 700))?,
        }
        files.push(stem.with_extension("svg"));
        files.push(stem.with_extension("png"));
    }
    Ok(files)
}

/// Axis text of variable or output `name` in `unit`, with its display scale applied.
fn axis(name: &str, unit: &str, values: &[f64], log: bool) -> (f64, String) {
    if log {
        let u = if unit.is_empty() || unit == "-" { String::new() } else { format!(" / {unit}") };
        return (1.0, format!("log10({name}{u})"));
    }
    let (factor, shown) = scale_for_all(values.iter().copied(), unit);
    let u = if shown.is_empty() || shown == "-" { String::new() } else { format!(" ({shown})") };
    (factor, format!("{name}{u}"))
}

fn shown(v: f64, factor: f64, log: bool) -> f64 {
    if log { v.log10() } else { v / factor }
}

fn curve<P: Plugin>(results: &StudyResults<'_, P>, c: &CurveFigure) -> LineFigure {
    let s = results.study;
    let xi = s.variable(&c.x).expect("validated");
    let xs: Vec<f64> = results.points.iter().map(|p| p.vars[xi]).collect();
    let (xf, x_label) = axis(&c.x, &s.variables[xi].unit, &xs, c.log_x);
    let ys: Vec<usize> = c.y.iter().map(|y| s.output(y).expect("validated")).collect();
    let all_y: Vec<f64> = ys.iter().flat_map(|&j| results.points.iter().map(move |p| p.outputs[j])).collect();
    let unit = &s.outputs[ys[0]].unit;
    let names: Vec<&str> = c.y.iter().map(String::as_str).collect();
    let (yf, y_label) = axis(&names.join(", "), unit, &all_y, c.log_y);
    // Points that share every other variable form one curve (a multi-axis grid is several).
    let mut groups: Vec<(Vec<f64>, Vec<usize>)> = Vec::new();
    for (k, p) in results.points.iter().enumerate() {
        let key: Vec<f64> = p.vars.iter().enumerate().filter(|(i, _)| *i != xi).map(|(_, v)| *v).collect();
        match groups.iter_mut().find(|(g, _)| *g == key) {
            Some((_, members)) => members.push(k),
            None => groups.push((key, vec![k])),
        }
    }
    let others: Vec<&str> =
        s.variables.iter().enumerate().filter(|(i, _)| *i != xi).map(|(_, v)| v.name.as_str()).collect();
    if let Some(w) = crate::plot::too_many_curves(&c.file, &c.x, &others, groups.len() * ys.len()) {
        eprintln!("{w}");
    }
    let mut series = Vec::new();
    for (g, (key, members)) in groups.iter().enumerate() {
        for (n, &j) in ys.iter().enumerate() {
            let mut pts: Vec<(f64, f64)> = members
                .iter()
                .map(|&k| (shown(xs[k], xf, c.log_x), shown(results.points[k].outputs[j], yf, c.log_y)))
                .collect();
            pts.sort_by(|a, b| a.0.total_cmp(&b.0));
            let others: Vec<String> = s
                .variables
                .iter()
                .enumerate()
                .filter(|(i, _)| *i != xi)
                .zip(key)
                .map(|((_, v), x)| {
                    // Four significant digits with an SI prefix: "E = 92.13 GPa".
                    let (f, unit) = crate::units::scale_for(*x, &v.unit);
                    let shown = format!("{:.3e}", x / f).parse::<f64>().unwrap_or(x / f);
                    let unit = if unit == "-" { String::new() } else { format!(" {unit}") };
                    format!("{} = {}{unit}", v.name, crate::plot::tick_label(&shown))
                })
                .collect();
            let label = match (others.is_empty(), ys.len() > 1) {
                (true, _) => c.y[n].clone(),
                (false, true) => format!("{}, {}", c.y[n], others.join(", ")),
                (false, false) => others.join(", "),
            };
            series.push(Series {
                label,
                x: pts.iter().map(|p| p.0).collect(),
                y: pts.iter().map(|p| p.1).collect(),
                color: PALETTE[(g * ys.len() + n) % PALETTE.len()],
                width: 2,
            });
        }
    }
    let title = if c.title.is_empty() { s.description.clone() } else { c.title.clone() };
    LineFigure { title, x_label, y_label, series, markers: Vec::new(), zero_line: false }
}

fn heat_map<P: Plugin>(results: &StudyResults<'_, P>, h: &HeatMapFigure) -> HeatMap {
    let s = results.study;
    let (xi, yi, vi) = (s.variable(&h.x).expect("ok"), s.variable(&h.y).expect("ok"), s.output(&h.value).expect("ok"));
    let mut xs: Vec<f64> = results.points.iter().map(|p| p.vars[xi]).collect();
    let mut ys: Vec<f64> = results.points.iter().map(|p| p.vars[yi]).collect();
    for v in [&mut xs, &mut ys] {
        v.sort_by(f64::total_cmp);
        v.dedup();
    }
    // Cells of points that share (x, y) (a grid with more variables) show their mean.
    let mut sum = vec![vec![(0.0, 0usize); ys.len()]; xs.len()];
    // A cell is feasible when every point in it is.
    let mut feasible = vec![vec![true; ys.len()]; xs.len()];
    for p in &results.points {
        let i = xs.partition_point(|&x| x < p.vars[xi]);
        let j = ys.partition_point(|&y| y < p.vars[yi]);
        sum[i][j].0 += p.outputs[vi];
        sum[i][j].1 += 1;
        feasible[i][j] &= p.feasible;
    }
    let has_rules = !s.bounds.is_empty() || s.ext().has_rules();
    let values: Vec<f64> = results.points.iter().map(|p| p.outputs[vi]).collect();
    let (zf, z_label) = axis(&h.value, &s.outputs[vi].unit, &values, false);
    // Each axis follows the spacing of its values (log for a `Log` grid, e.g. of E); lengths
    // are always linear, in mm or µm.
    let scale = |v: &[f64], unit: &str| unit != "m" && crate::plot::log_spaced(v);
    let (lx, ly) = (scale(&xs, &s.variables[xi].unit), scale(&ys, &s.variables[yi].unit));
    let (xf, x_label) = axis(&h.x, &s.variables[xi].unit, &xs, false);
    let (yf, y_label) = axis(&h.y, &s.variables[yi].unit, &ys, false);
    let title = if h.title.is_empty() { s.description.clone() } else { h.title.clone() };
    HeatMap {
        title: if has_rules { format!("{title} (feasible region outlined)") } else { title },
        x_label,
        y_label,
        z_label,
        x: xs.iter().map(|&x| x / xf).collect(),
        y: ys.iter().map(|&y| y / yf).collect(),
        z: sum
            .iter()
            .map(|row| row.iter().map(|&(t, n)| if n == 0 { f64::NAN } else { t / n as f64 / zf }).collect())
            .collect(),
        feasible: if has_rules { feasible } else { Vec::new() },
        log_x: lx,
        log_y: ly,
    }
}
