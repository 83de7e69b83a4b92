//! Running a study: every grid point solved in parallel (rayon), results in grid order.

use std::io::IsTerminal;

use std::io::Write as _;

use rayon::prelude::*;

use super::{GridPoint, OutputKind, Study};
use crate::error::ModelError;
use crate::model::{BcMethod, Solution};
use crate::plugin::{Plugin, StudyExtension};
use crate::results;

/// The results at one grid point (SI).
#[derive(Debug, Clone)]
pub struct PointResult<P: Plugin> {
    /// The grid variables' values.
    pub vars: Vec<f64>,
    /// The values of [`Study::varied_params`].
    pub params: Vec<f64>,
    /// The outputs, in [`Study::outputs`] order (SI).
    pub outputs: Vec<f64>,
    /// Whether every feasibility rule holds (true when there are none).
    pub feasible: bool,
    /// What the plugin records at the point.
    pub ext: <P::Study as StudyExtension<P>>::Point,
}

impl<P: Plugin> PartialEq for PointResult<P> {
    fn eq(&self, other: &Self) -> bool {
        (&self.vars, &self.params, &self.outputs, self.feasible, &self.ext)
            == (&other.vars, &other.params, &other.outputs, other.feasible, &other.ext)
    }
}

/// All results of a study, in grid order.
#[derive(Debug, Clone)]
pub struct StudyResults<'s, P: Plugin> {
    /// The study.
    pub study: &'s Study<P>,
    /// One entry per grid point.
    pub points: Vec<PointResult<P>>,
}

/// One thread's buffers: the solver and everything a point refills, so that a point allocates
/// only its own results.
#[derive(Debug, Clone)]
struct Worker<'m, W> {
    solver: crate::model::ModelSolver<'m>,
    values: Vec<f64>,
    solution: Solution,
    ext: W,
    /// Points solved since the progress bar last heard of it.
    unreported: u64,
}

/// Most points a worker solves between progress-bar updates: the bar takes a lock, which at a
/// point per microsecond on several threads would serialize them. Small studies update every
/// 1/200 of their points, so that the bar still moves.
const PROGRESS_BATCH: u64 = 1024;

impl<P: Plugin> Study<P> {
    fn solve_point(
        &self,
        w: &mut Worker<'_, <P::Study as StudyExtension<P>>::Worker>,
        p: &GridPoint,
    ) -> Result<PointResult<P>, ModelError> {
        let model = &self.model;
        model.evaluate_into(&p.overrides, &mut w.values)?;
        w.solver.solve_into(&w.values, &mut w.solution)?;
        let (values, solution) = (&w.values, &w.solution);
        let mut outputs = vec![0.0; self.outputs.len()];
        for (o, out) in self.outputs.iter().zip(outputs.iter_mut()) {
            *out = match o.kind {
                OutputKind::Dof(d) => results::dof_value(model, solution, d).unwrap_or(f64::NAN),
                OutputKind::Reaction(d) => results::reaction_at(model, solution, d).unwrap_or(f64::NAN),
                OutputKind::SpringForce(e) => results::spring_force(model, solution, e).map_or(f64::NAN, |f| f.force),
                OutputKind::EndForce(e, end, c) => results::end_forces(model, solution, e).get(end, c),
                OutputKind::Parameter(i) => values[i],
                OutputKind::Plugin => 0.0,
            };
        }
        let (ext, plugin_feasible) = self.ext().evaluate(&mut w.ext, self, values, solution, &mut outputs)?;
        let feasible = plugin_feasible && self.bounds.iter().all(|b| (b.min..=b.max).contains(&outputs[b.output]));
        Ok(PointResult {
            vars: p.vars.clone(),
            params: self.varied_params.iter().map(|&i| values[i]).collect(),
            outputs,
            feasible,
            ext,
        })
    }

    /// Runs every grid point, on `threads` threads (None: rayon's default), with a progress bar on
    /// stderr when `progress` is set and stderr is a terminal. The results are in grid order and
    /// identical for any thread count: each point is solved independently.
    pub fn run(&self, threads: Option<usize>, progress: bool) -> Result<StudyResults<'_, P>, ModelError> {
        self.run_range(0..self.points.len(), threads, progress)
    }

    /// The points of shard `index` (1-based) of `count`: a contiguous block, so that shards
    /// concatenated in order are the whole grid in grid order.
    pub fn shard_range(&self, index: usize, count: usize) -> std::ops::Range<usize> {
        // In u128: (index − 1)·n overflows usize for a large `count`.
        let (n, i, c) = (self.points.len() as u128, index as u128, count.max(1) as u128);
        ((i - 1) * n / c) as usize..(i * n / c) as usize
    }

    /// As [`Study::run`] for the grid points in `range` only.
    pub fn run_range(
        &self,
        range: std::ops::Range<usize>,
        threads: Option<usize>,
        progress: bool,
    ) -> Result<StudyResults<'_, P>, ModelError> {
        let bar = if progress && std::io::stderr().is_terminal() {
            let bar = indicatif::ProgressBar::new(range.len() as u64);
            if let Ok(style) = indicatif::ProgressStyle::with_template("{prefix} [{bar:40}] {pos}/{len} points {eta}") {
                bar.set_style(style.progress_chars("=> "));
            }
            bar.set_prefix(self.name.clone());
            bar
        } else {
            indicatif::ProgressBar::hidden()
        };
        let template = Worker {
            solver: self.model.sweep_solver(BcMethod::Penalty, &self.varied_params)?,
            values: Vec::new(),
            solution: Solution::default(),
            ext: self.ext().worker(),
            unreported: 0,
        };
        let batch = (range.len() as u64 / 200).clamp(1, PROGRESS_BATCH);
        let work = || -> Result<Vec<PointResult<P>>, ModelError> {
            self.points[range.clone()]
                .par_iter()
                // One solver (pattern, symbolic factorization, buffers) per rayon work split.
                .map_init(
                    || template.clone(),
                    |worker, p| {
                        let r = self.solve_point(worker, p).map_err(|e| self.at_point(p, e));
                        worker.unreported += 1;
                        if worker.unreported == batch {
                            bar.inc(batch);
                            worker.unreported = 0;
                        }
                        r
                    },
                )
                .collect()
        };
        let points = match threads {
            None => work()?,
            Some(n) => rayon::ThreadPoolBuilder::new()
                .num_threads(n)
                .build()
                .map_err(|e| ModelError::Invalid {
                    path: self.path.clone(),
                    location: "--threads".into(),
                    message: format!("cannot start {n} threads: {e}"),
                })?
                .install(work)?,
        };
        bar.finish_and_clear();
        Ok(StudyResults { study: self, points })
    }

    fn at_point(&self, p: &GridPoint, e: ModelError) -> ModelError {
        let at: Vec<String> = self.variables.iter().zip(&p.vars).map(|(v, x)| format!("{} = {x:e}", v.name)).collect();
        ModelError::Invalid {
            path: self.path.clone(),
            location: format!("grid point {}", at.join(", ")),
            message: format!("{e}; change the grid to avoid this point"),
        }
    }
}

/// A unit as a CSV-header suffix: "N/m" → "N_per_m", "-" → "" (dimensionless).
pub fn unit_suffix(unit: &str) -> String {
    let u = unit.trim();
    if u.is_empty() || u == "-" || u == "1" {
        return String::new();
    }
    let u = u.replace('/', "_per_").replace(['·', '*', ' '], "_");
    format!("_{u}")
}

/// A variable name as a CSV-header stem: "k5+k6" → "k5_plus_k6", "k5/k6" → "k5_over_k6".
pub fn name_stem(name: &str) -> String {
    name.replace('+', "_plus_").replace('/', "_over_")
}

impl<P: Plugin> StudyResults<'_, P> {
    /// The values of an output (by name) or a grid variable, in grid order (SI).
    pub fn column(&self, name: &str) -> Option<Vec<f64>> {
        if let Some(j) = self.study.output(name) {
            return Some(self.points.iter().map(|p| p.outputs[j]).collect());
        }
        let j = self.study.variable(name)?;
        Some(self.points.iter().map(|p| p.vars[j]).collect())
    }

    /// The `results.csv` table: one row per point; grid variables, the parameters they set,
    /// outputs, shape and feasibility, with SI units in the header.
    pub fn csv(&self) -> Vec<u8> {
        let s = self.study;
        let params = s.model.parameters().list();
        let mut header: Vec<String> =
            s.variables.iter().map(|v| format!("{}{}", name_stem(&v.name), unit_suffix(&v.unit))).collect();
        // Parameters set by a coupled axis are not grid variables themselves; record them too.
        let extra: Vec<usize> = (0..s.varied_params.len())
            .filter(|&k| !s.variables.iter().any(|v| v.name == params[s.varied_params[k]].name))
            .collect();
        header.extend(extra.iter().map(|&k| {
            let p = &params[s.varied_params[k]];
            format!("{}{}", p.name, unit_suffix(&p.unit))
        }));
        header.extend(s.outputs.iter().map(|o| format!("{}{}", o.name, unit_suffix(&o.unit))));
        let ext = s.ext();
        header.extend(ext.csv_header());
        let has_rules = !s.bounds.is_empty() || ext.has_rules();
        if has_rules {
            header.push("feasible".into());
        }
        let mut w = csv::Writer::from_writer(Vec::new());
        w.write_record(&header).expect("in-memory write");
        let mut out = w.into_inner().expect("in-memory flush");
        // Rows are formatted in parallel chunks (formatting 1e6 rows is seconds of serial work)
        // and joined in grid order: the bytes are those of a serial writer.
        let chunks: Vec<Vec<u8>> = self
            .points
            .par_chunks(4096)
            .map(|chunk| {
                // Numbers, shape names and booleans never need CSV quoting, so rows are written
                // straight into the buffer, as the csv writer would write them.
                let mut out = Vec::with_capacity(chunk.len() * 80);
                for p in chunk {
                    let numbers = p.vars.iter().chain(extra.iter().map(|&k| &p.params[k])).chain(&p.outputs);
                    for (i, v) in numbers.enumerate() {
                        if i > 0 {
                            out.push(b',');
                        }
                        write!(out, "{v:e}").expect("in-memory write");
                    }
                    ext.csv_fields(&p.ext, &mut out);
                    if has_rules {
                        write!(out, ",{}", p.feasible).expect("in-memory write");
                    }
                    out.push(b'\n');
                }
                out
            })
            .collect();
        for c in chunks {
            out.extend_from_slice(&c);
        }
        out
    }
}
