//! Variance-based global sensitivity: Sobol first-order and total indices from a Saltelli
//! design, with bootstrap confidence intervals.
//!
//! With N base points, matrices A and B (N × k, independent draws of the k inputs) and AB_i
//! (A with column i taken from B), the estimators are Saltelli et al. (2010), Table 2:
//!
//! - first order (Saltelli 2010):  S_i  = mean(f(B) · (f(AB_i) − f(A))) / V
//! - total (Jansen 1999):          S_Ti = mean((f(A) − f(AB_i))²) / (2 V)
//!
//! where V is the variance of f over A and B together. Bootstrap: the N base points are
//! resampled with replacement and the indices recomputed; the interval is the 2.5 and 97.5
//! percentiles.

use std::path::{Path, PathBuf};

use plotters::prelude::*;

use super::design::mix64;
use super::run::{name_stem, unit_suffix};
use super::spec::DesignSpec;
use super::{Study, StudyResults, numfmt};
use crate::error::ModelError;
use crate::output::write_atomic;
use crate::plot::{FONT, Figure, PALETTE};
use crate::plugin::{Plugin, StudyExtension};

/// Sobol indices of one output, per input, with 95 % bootstrap intervals.
#[derive(Debug, Clone, PartialEq)]
pub struct Indices {
    /// First-order indices S_i.
    pub first: Vec<f64>,
    /// Total indices S_Ti.
    pub total: Vec<f64>,
    /// 95 % intervals of S_i: (low, high).
    pub first_ci: Vec<(f64, f64)>,
    /// 95 % intervals of S_Ti.
    pub total_ci: Vec<(f64, f64)>,
}

/// The evaluations of a Saltelli design: f(A), f(B) and f(AB_i) for each input i (N each).
#[derive(Debug, Clone, Copy)]
pub struct Evaluations<'a> {
    /// f at the rows of A.
    pub a: &'a [f64],
    /// f at the rows of B.
    pub b: &'a [f64],
    /// f at the rows of AB_i, one slice per input.
    pub ab: &'a [Vec<f64>],
}

fn point_estimates(e: Evaluations<'_>, rows: &[usize]) -> (Vec<f64>, Vec<f64>) {
    let n = rows.len() as f64;
    let (mut sum, mut sq) = (0.0, 0.0);
    for &j in rows {
        for v in [e.a[j], e.b[j]] {
            sum += v;
            sq += v * v;
        }
    }
    let mean = sum / (2.0 * n);
    let var = (sq / (2.0 * n) - mean * mean).max(0.0);
    let mut first = Vec::with_capacity(e.ab.len());
    let mut total = Vec::with_capacity(e.ab.len());
    for ab in e.ab {
        let (mut s, mut t) = (0.0, 0.0);
        for &j in rows {
            s += e.b[j] * (ab[j] - e.a[j]);
            t += (e.a[j] - ab[j]).powi(2);
        }
        // A constant output has no variance to apportion: its indices are 0.
        let (si, ti) = if var > 0.0 { (s / n / var, t / (2.0 * n) / var) } else { (0.0, 0.0) };
        first.push(si);
        total.push(ti);
    }
    (first, total)
}

/// The Sobol indices from the evaluations, with `resamples` bootstrap resamples (seeded; at
/// least 1, or the intervals are NaN).
pub fn sobol_indices(e: Evaluations<'_>, resamples: usize, seed: u64) -> Indices {
    let n = e.a.len();
    assert!(e.b.len() == n && e.ab.iter().all(|v| v.len() == n), "f(A), f(B), f(AB_i) of the same N points");
    let all: Vec<usize> = (0..n).collect();
    let (first, total) = point_estimates(e, &all);
    let k = e.ab.len();
    let mut boot_first = vec![Vec::with_capacity(resamples); k];
    let mut boot_total = vec![Vec::with_capacity(resamples); k];
    let mut rows = vec![0; n];
    for r in 0..resamples {
        for (j, row) in rows.iter_mut().enumerate() {
            *row = (mix64(mix64(seed ^ r as u64) ^ j as u64) % n.max(1) as u64) as usize;
        }
        let (f, t) = point_estimates(e, &rows);
        for (b, v) in boot_first.iter_mut().zip(f) {
            b.push(v);
        }
        for (b, v) in boot_total.iter_mut().zip(t) {
            b.push(v);
        }
    }
    let interval = |v: &mut Vec<f64>| -> (f64, f64) {
        if v.is_empty() {
            return (f64::NAN, f64::NAN);
        }
        v.sort_by(f64::total_cmp);
        let at = |q: f64| v[((q * (v.len() - 1) as f64).round() as usize).min(v.len() - 1)];
        (at(0.025), at(0.975))
    };
    Indices {
        first_ci: boot_first.iter_mut().map(interval).collect(),
        total_ci: boot_total.iter_mut().map(interval).collect(),
        first,
        total,
    }
}

/// The indices of every output (and of feasibility, as 0/1, when the study has rules) of a
/// study run on a `Saltelli` design, with respect to its variables; None for other designs.
pub fn study_indices<P: Plugin>(results: &StudyResults<'_, P>) -> Option<Vec<(String, Indices)>> {
    let study = results.study;
    let DesignSpec::Saltelli { seed, resamples, .. } = study.design else { return None };
    let k = study.variables.len();
    let block = k + 2;
    let n = results.points.len() / block;
    let mut columns: Vec<(String, Vec<f64>)> = study
        .outputs
        .iter()
        .enumerate()
        .map(|(j, o)| {
            (format!("{}{}", o.name, unit_suffix(&o.unit)), results.points.iter().map(|p| p.outputs[j]).collect())
        })
        .collect();
    if !study.bounds.is_empty() || study.ext().has_rules() {
        columns.push(("feasible".into(), results.points.iter().map(|p| f64::from(u8::from(p.feasible))).collect()));
    }
    let out = columns
        .into_iter()
        .map(|(name, v)| {
            let role = |r: usize| -> Vec<f64> { (0..n).map(|j| v[j * block + r]).collect() };
            let (a, b) = (role(0), role(1));
            let ab: Vec<Vec<f64>> = (0..k).map(|i| role(2 + i)).collect();
            (name, sobol_indices(Evaluations { a: &a, b: &b, ab: &ab }, resamples, seed ^ 0x5eed))
        })
        .collect();
    Some(out)
}

/// The `sensitivity.csv` table: one row per (output, input).
pub fn table_csv<P: Plugin>(study: &Study<P>, indices: &[(String, Indices)]) -> Vec<u8> {
    let mut out = b"output,input,S1,S1_low,S1_high,ST,ST_low,ST_high\n".to_vec();
    for (name, ind) in indices {
        for (i, v) in study.variables.iter().enumerate() {
            out.extend_from_slice(name.as_bytes());
            out.push(b',');
            out.extend_from_slice(name_stem(&v.name).as_bytes());
            for x in
                [ind.first[i], ind.first_ci[i].0, ind.first_ci[i].1, ind.total[i], ind.total_ci[i].0, ind.total_ci[i].1]
            {
                out.push(b',');
                numfmt::push_f64(&mut out, x);
            }
            out.push(b'\n');
        }
    }
    out
}

/// A bar chart of one output's indices: S1 and S_T per input, with their 95 % intervals.
#[derive(Debug, Clone)]
pub struct IndexChart {
    /// Title.
    pub title: String,
    /// Input names.
    pub inputs: Vec<String>,
    /// The indices.
    pub indices: Indices,
}

impl Figure for IndexChart {
    fn draw<DB: DrawingBackend>(
        &self,
        root: DrawingArea<DB, plotters::coord::Shift>,
    ) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
        root.fill(&WHITE)?;
        let k = self.inputs.len();
        let top = self
            .indices
            .first_ci
            .iter()
            .chain(&self.indices.total_ci)
            .map(|c| c.1)
            .chain(self.indices.total.iter().copied())
            .filter(|v| v.is_finite())
            .fold(1.0f64, f64::max)
            * 1.05;
        let bottom = self.indices.first_ci.iter().map(|c| c.0).filter(|v| v.is_finite()).fold(0.0f64, f64::min);
        let inputs = self.inputs.clone();
        let mut chart = ChartBuilder::on(&root)
            .caption(&self.title, (FONT, 20))
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(60)
            .build_cartesian_2d(-0.5f64..k as f64 - 0.5, bottom.min(0.0)..top)?;
        chart
            .configure_mesh()
            .disable_x_mesh()
            .x_labels(k.max(1))
            .x_label_formatter(&|x| {
                let i = x.round();
                if (x - i).abs() < 1e-9 && i >= 0.0 {
                    inputs.get(i as usize).cloned().unwrap_or_default()
                } else {
                    String::new()
                }
            })
            .y_desc("Sobol index (-)")
            .label_style((FONT, 14))
            .draw()?;
        let bars = [
            (&self.indices.first, &self.indices.first_ci, PALETTE[0], "first order S1", -0.2),
            (&self.indices.total, &self.indices.total_ci, PALETTE[1], "total ST", 0.2),
        ];
        for (values, ci, color, label, offset) in bars {
            chart
                .draw_series(values.iter().enumerate().map(|(i, &v)| {
                    let x = i as f64 + offset;
                    Rectangle::new([(x - 0.18, 0.0), (x + 0.18, v)], color.filled())
                }))?
                .label(label)
                .legend(move |(x, y)| Rectangle::new([(x, y - 5), (x + 12, y + 5)], color.filled()));
            // Error bars as paths: plotters' ErrorBar needs a feature this workspace leaves off.
            chart.draw_series(ci.iter().enumerate().flat_map(|(i, &(lo, hi))| {
                let x = i as f64 + offset;
                let (a, b) = (x - 0.06, x + 0.06);
                [vec![(x, lo), (x, hi)], vec![(a, lo), (b, lo)], vec![(a, hi), (b, hi)]]
                    .into_iter()
                    .map(|p| PathElement::new(p, BLACK.stroke_width(1)))
            }))?;
        }
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .label_font((FONT, 14))
            .draw()?;
        root.present()
    }
}

/// Writes `sensitivity.csv` and one chart per output (`sensitivity_<output>.svg/png`) into
/// `dir`, for a study on a `Saltelli` design; returns the figure files.
pub fn write<P: Plugin>(results: &StudyResults<'_, P>, dir: &Path) -> Result<Vec<PathBuf>, ModelError> {
    let Some(indices) = study_indices(results) else { return Ok(Vec::new()) };
    let study = results.study;
    write_atomic(&dir.join("sensitivity.csv"), &table_csv(study, &indices))?;
    let mut files = Vec::new();
    for (name, ind) in indices {
        let stem = dir.join(format!("sensitivity_{name}"));
        let chart = IndexChart {
            title: format!("{}: Sobol indices of {name}, 95 % bootstrap intervals", study.name),
            inputs: study.variables.iter().map(|v| v.name.clone()).collect(),
            indices: ind,
        };
        chart.write(&stem, (900, 600))?;
        files.push(stem.with_extension("svg"));
        files.push(stem.with_extension("png"));
    }
    Ok(files)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The Ishigami function (a = 7, b = 0.1) on [−π, π]³.
    fn ishigami(x: [f64; 3]) -> f64 {
        x[0].sin() + 7.0 * x[1].sin().powi(2) + 0.1 * x[2].powi(4) * x[0].sin()
    }

    #[test]
    fn ishigami_indices_match_the_analytic_values() {
        // Analytic (Ishigami & Homma 1990; Saltelli et al. 2008, §4.4): V = 13.8446,
        // S = (0.3139, 0.4424, 0), S_T = (0.5576, 0.4424, 0.2437).
        let (s, st) = ([0.3139, 0.4424, 0.0], [0.5576, 0.4424, 0.2437]);
        let n = 1 << 15;
        let u = |j: usize, d: u64| (mix64(mix64(42 ^ j as u64) ^ d) >> 11) as f64 / (1u64 << 53) as f64;
        let x = |j: usize, d: u64| std::f64::consts::PI * (2.0 * u(j, d) - 1.0);
        let a: Vec<[f64; 3]> = (0..n).map(|j| [x(j, 0), x(j, 1), x(j, 2)]).collect();
        let b: Vec<[f64; 3]> = (0..n).map(|j| [x(j, 3), x(j, 4), x(j, 5)]).collect();
        let fa: Vec<f64> = a.iter().map(|&p| ishigami(p)).collect();
        let fb: Vec<f64> = b.iter().map(|&p| ishigami(p)).collect();
        let fab: Vec<Vec<f64>> = (0..3)
            .map(|i| {
                (0..n)
                    .map(|j| {
                        let mut p = a[j];
                        p[i] = b[j][i];
                        ishigami(p)
                    })
                    .collect()
            })
            .collect();
        let ind = sobol_indices(Evaluations { a: &fa, b: &fb, ab: &fab }, 200, 7);
        for (i, (&s, &st)) in s.iter().zip(&st).enumerate() {
            // With N = 32768 the estimators' standard errors are about 0.005–0.01 here
            // (Saltelli et al. 2010, Fig. 2): 0.03 is three of them.
            assert!((ind.first[i] - s).abs() < 0.03, "S{} = {} (analytic {s})", i + 1, ind.first[i]);
            assert!((ind.total[i] - st).abs() < 0.03, "ST{} = {} (analytic {st})", i + 1, ind.total[i]);
            // The 95 % intervals are a few standard errors wide and hold the analytic value
            // within one more standard error.
            let (lo, hi) = ind.first_ci[i];
            assert!(lo - 0.01 <= s && s <= hi + 0.01, "S{}: [{lo}, {hi}]", i + 1);
            let (lo, hi) = ind.total_ci[i];
            assert!(lo - 0.01 <= st && st <= hi + 0.01, "ST{}: [{lo}, {hi}]", i + 1);
        }
    }
}
