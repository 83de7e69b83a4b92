//! [`FigureSpec::PushResponse`]: r at a depth against the push of an object on the whisker, one
//! curve per value of a grid variable (e.g. the pole's distance), each with the linear model's
//! prediction beside it.
//!
//! The linear prediction is the tangent of the response at zero push, r_lin = (r₁/p₁) p, taken
//! from each curve's smallest non-zero push p₁: linear statics is exactly the derivative of the
//! displacement-driven response at p = 0, so with p₁ small (1 % of the largest push in the
//! shipped study) the tangent is the linear model to O(p₁) relative.

use fem_model::plot::{LineFigure, PALETTE, Series};

use crate::StudyResults;
use crate::study_spec::FigureSpec;

/// Checks the figure's names: `push` an output (m), `group` a grid variable, `r` an `R` output.
pub fn validate(study: &crate::Study, ext: &crate::study::FollicleStudy, fig: &FigureSpec) -> Result<(), String> {
    let FigureSpec::PushResponse { push, group, r, .. } = fig else { return Ok(()) };
    if study.output(push).is_none() && study.variable(push).is_none() {
        return Err(format!("`{push}` is neither an output nor a grid variable of the study"));
    }
    if study.variable(group).is_none() {
        return Err(format!("`{group}` is not a grid variable of the study"));
    }
    if ext.r_output(r).is_none() {
        return Err(format!("`{r}` is not an `R` output of the study"));
    }
    Ok(())
}

/// A study name as a reader's words: `pole_push` → `pole push`.
fn reader(name: &str) -> String {
    name.replace('_', " ")
}

/// The figure: r (µm) against the push (mm), nonlinear (thick) and linear (thin) per group.
pub fn figure(results: &StudyResults<'_>, fig: &FigureSpec) -> LineFigure {
    let FigureSpec::PushResponse { push, group, r, title, .. } = fig else { unreachable!("a PushResponse figure") };
    let study = results.study;
    let jr = study.output(r).expect("validated");
    let jg = study.variable(group).expect("validated");
    let push_of = |p: &crate::PointResult| match study.output(push) {
        Some(j) => p.outputs[j],
        None => p.vars[study.variable(push).expect("validated")],
    };
    let mut groups: Vec<(f64, Vec<(f64, f64)>)> = Vec::new();
    for p in &results.points {
        let point = (push_of(p), p.outputs[jr]);
        match groups.iter_mut().find(|g| g.0 == p.vars[jg]) {
            Some(g) => g.1.push(point),
            None => groups.push((p.vars[jg], vec![point])),
        }
    }
    let unit = &study.variables[jg].unit;
    let mut series = Vec::new();
    for (k, (value, mut points)) in groups.into_iter().enumerate() {
        points.sort_by(|a, b| a.0.total_cmp(&b.0));
        let color = PALETTE[k % PALETTE.len()];
        let name = if unit == "m" {
            format!("{} = {} mm", reader(group), value * 1e3)
        } else {
            format!("{} = {value} {unit}", reader(group))
        };
        let (x, y): (Vec<f64>, Vec<f64>) = points.iter().map(|&(p, r)| (p * 1e3, r * 1e6)).unzip();
        series.push(Series { label: format!("{name}, nonlinear"), x: x.clone(), y, color, width: 3 });
        if let Some(&(p1, r1)) = points.iter().find(|(p, _)| *p != 0.0) {
            let y = points.iter().map(|&(p, _)| r1 / p1 * p * 1e6).collect();
            series.push(Series { label: format!("{name}, linear (tangent at zero push)"), x, y, color, width: 1 });
        }
    }
    let title = if title.is_empty() { study.description.clone() } else { format!("{}: {title}", study.description) };
    LineFigure {
        title,
        x_label: format!("{} (mm)", reader(push)),
        y_label: format!("{} (µm)", crate::figures::r_label(study, r)),
        series,
        markers: Vec::new(),
        zero_line: true,
    }
}
