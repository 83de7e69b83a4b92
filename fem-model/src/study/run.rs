//! Running a study in memory: every grid point solved in parallel (rayon), results in grid
//! order; and the `results.csv` layout shared with the streaming run ([`super::stream`]).

use std::io::IsTerminal;

use rayon::prelude::*;

use super::{GridPoint, OutputKind, Study, numfmt};
use crate::error::ModelError;
use crate::model::{BcMethod, Model, Solution};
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

/// One thread's buffers: the solver, the current point and everything a point refills, so that
/// a point allocates nothing once they have grown to size.
#[derive(Debug, Clone)]
pub(crate) struct Worker<'m, W> {
    solver: crate::model::ModelSolver<'m>,
    values: Vec<f64>,
    /// Which parameters change from point to point (evaluated again at each).
    incremental: crate::params::Incremental,
    solution: Solution,
    ext: W,
    /// The point being solved.
    pub(crate) point: GridPoint,
    /// Its outputs, in [`Study::outputs`] order (SI).
    pub(crate) outputs: Vec<f64>,
    /// Its values of [`Study::varied_params`].
    pub(crate) params: Vec<f64>,
    /// Input values recently written to `results.csv`, formatted.
    pub(crate) formatted: numfmt::ValueCache,
}

/// A worker of study `P`.
pub(crate) type StudyWorker<'m, P> = Worker<'m, <<P as Plugin>::Study as StudyExtension<P>>::Worker>;

/// What the plugin records at a point of study `P`.
pub(crate) type PluginPoint<P> = <<P as Plugin>::Study as StudyExtension<P>>::Point;

/// Most points a worker solves between progress-bar updates: the bar takes a lock, which at a
/// point per microsecond on several threads would serialize them. Small studies update every
/// 1/200 of their points, so that the bar still moves.
const PROGRESS_BATCH: u64 = 1024;

impl<P: Plugin> Study<P> {
    /// A fresh worker: the sweep solver for the varied parameters and empty buffers.
    pub(crate) fn worker(&self) -> Result<StudyWorker<'_, P>, ModelError> {
        Ok(Worker {
            solver: self.model.sweep_solver(BcMethod::Penalty, &self.varied_params)?,
            values: Vec::new(),
            incremental: Default::default(),
            solution: Solution::default(),
            ext: self.ext().worker(),
            point: GridPoint { vars: Vec::new(), overrides: Vec::new() },
            outputs: Vec::new(),
            params: Vec::new(),
            formatted: numfmt::ValueCache::default(),
        })
    }

    /// Solves point `i` into the worker's buffers; returns the plugin's record and whether
    /// every feasibility rule holds.
    pub(crate) fn solve_index(
        &self,
        w: &mut StudyWorker<'_, P>,
        i: usize,
    ) -> Result<(PluginPoint<P>, bool), ModelError> {
        self.points.fill(i, &mut w.point);
        self.solve_current(w).map_err(|e| self.at_point(&w.point, e))
    }

    /// Solves the model at `point` (its overrides; its variables are not recorded) and returns
    /// the outputs, in [`Study::outputs`] order (SI). An error is the model's own: the caller
    /// (a calibration, which has no grid) names the point.
    pub(crate) fn solve_at<'w>(
        &self,
        w: &'w mut StudyWorker<'_, P>,
        point: GridPoint,
    ) -> Result<&'w [f64], ModelError> {
        w.point = point;
        self.solve_current(w)?;
        Ok(&w.outputs)
    }

    fn solve_current(&self, w: &mut StudyWorker<'_, P>) -> Result<(PluginPoint<P>, bool), ModelError> {
        let model = &self.model;
        model.evaluate_incremental(&w.point.overrides, &mut w.incremental, &mut w.values)?;
        if self.nonlinear || model.analysis().is_some() {
            let overrides = crate::nonlinear::NonlinearOverrides::default();
            w.solution = crate::nonlinear::solve(model, &w.values, overrides, &mut |_, _| ())?.0;
        } else {
            w.solver.solve_into(&w.values, &mut w.solution)?;
        }
        let (values, solution) = (&w.values, &w.solution);
        w.outputs.clear();
        w.outputs.extend(self.outputs.iter().map(|o| output_value(model, solution, values, &o.kind)));
        let (ext, plugin_feasible) = self.ext().evaluate(&mut w.ext, self, values, solution, &mut w.outputs)?;
        let feasible = plugin_feasible && self.bounds.iter().all(|b| (b.min..=b.max).contains(&w.outputs[b.output]));
        w.params.clear();
        w.params.extend(self.varied_params.iter().map(|&i| values[i]));
        Ok((ext, feasible))
    }

    /// Runs every grid point, on `threads` threads (None: rayon's default), with a progress bar on
    /// stderr when `progress` is set and stderr is a terminal. The results are in grid order and
    /// identical for any thread count: each point is solved independently. Every point's
    /// results are held in memory; [`Study::run_streaming`] writes them as they are finished.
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

    /// A progress bar over `len` points on stderr (hidden unless `progress` and a terminal).
    pub(crate) fn progress_bar(&self, len: usize, progress: bool) -> indicatif::ProgressBar {
        if !(progress && std::io::stderr().is_terminal()) {
            return indicatif::ProgressBar::hidden();
        }
        let bar = indicatif::ProgressBar::new(len as u64);
        if let Ok(style) = indicatif::ProgressStyle::with_template("{prefix} [{bar:40}] {pos}/{len} points {eta}") {
            bar.set_style(style.progress_chars("=> "));
        }
        bar.set_prefix(self.name.clone());
        bar
    }

    /// Runs `work` on a pool of `threads` threads (None: rayon's global pool).
    pub(crate) fn in_pool<T: Send>(
        &self,
        threads: Option<usize>,
        work: impl FnOnce() -> Result<T, ModelError> + Send,
    ) -> Result<T, ModelError> {
        match threads {
            None => work(),
            Some(n) => rayon::ThreadPoolBuilder::new()
                .num_threads(n)
                .build()
                .map_err(|e| ModelError::Invalid {
                    path: self.path.clone(),
                    location: "--threads".into(),
                    message: format!("cannot start {n} threads: {e}"),
                })?
                .install(work),
        }
    }

    /// As [`Study::run`] for the grid points in `range` only.
    pub fn run_range(
        &self,
        range: std::ops::Range<usize>,
        threads: Option<usize>,
        progress: bool,
    ) -> Result<StudyResults<'_, P>, ModelError> {
        let range = range.start.min(self.points.len())..range.end.min(self.points.len());
        let bar = self.progress_bar(range.len(), progress);
        let template = self.worker()?;
        let batch = (range.len() as u64 / 200).clamp(1, PROGRESS_BATCH);
        let points = self.in_pool(threads, || {
            range
                .clone()
                .into_par_iter()
                // One solver (pattern, symbolic factorization, buffers) per rayon work split.
                .map_init(
                    || (template.clone(), 0u64),
                    |(worker, unreported), i| {
                        let (ext, feasible) = self.solve_index(worker, i)?;
                        *unreported += 1;
                        if *unreported == batch {
                            bar.inc(batch);
                            *unreported = 0;
                        }
                        Ok(PointResult {
                            vars: worker.point.vars.clone(),
                            params: worker.params.clone(),
                            outputs: worker.outputs.clone(),
                            feasible,
                            ext,
                        })
                    },
                )
                .collect::<Result<Vec<_>, ModelError>>()
        })?;
        bar.finish_and_clear();
        Ok(StudyResults { study: self, points })
    }

    /// `e` at point `p`, naming its variables.
    pub(crate) fn at_point(&self, p: &GridPoint, e: ModelError) -> ModelError {
        let at: Vec<String> = self.variables.iter().zip(&p.vars).map(|(v, x)| format!("{} = {x:e}", v.name)).collect();
        ModelError::Invalid {
            path: self.path.clone(),
            location: format!("grid point {}", at.join(", ")),
            message: format!("{e}; change the grid to avoid this point"),
        }
    }

    /// The columns of this study's `results.csv`.
    pub fn csv_layout(&self) -> CsvLayout {
        let params = self.model.parameters().list();
        // `point` (0-based, in grid order) joins a row to the `point` of `profiles.csv` and
        // survives sharding: a shard's rows carry their global indices.
        let mut header: Vec<String> = vec!["point".into()];
        header.extend(self.variables.iter().map(|v| format!("{}{}", name_stem(&v.name), unit_suffix(&v.unit))));
        // Parameters set by a coupled axis are not grid variables themselves; record them too.
        let extra: Vec<usize> = (0..self.varied_params.len())
            .filter(|&k| !self.variables.iter().any(|v| v.name == params[self.varied_params[k]].name))
            .collect();
        header.extend(extra.iter().map(|&k| {
            let p = &params[self.varied_params[k]];
            format!("{}{}", p.name, unit_suffix(&p.unit))
        }));
        let inputs = header.len() - 1;
        header.extend(self.outputs.iter().map(|o| format!("{}{}", o.name, unit_suffix(&o.unit))));
        let numbers = header.len() - 1;
        let ext = self.ext();
        header.extend(ext.csv_header());
        let has_rules = !self.bounds.is_empty() || ext.has_rules();
        if has_rules {
            header.push("feasible".into());
        }
        CsvLayout { header, extra, has_rules, numbers, inputs }
    }
}

/// The columns of a study's `results.csv`: grid variables, the parameters a coupled axis sets,
/// outputs, the plugin's columns and feasibility, with SI units in the header.
#[derive(Debug, Clone, PartialEq)]
pub struct CsvLayout {
    /// Column names.
    pub header: Vec<String>,
    /// Indices into [`Study::varied_params`] of the parameters recorded besides the variables.
    extra: Vec<usize>,
    /// Whether there is a `feasible` column.
    has_rules: bool,
    /// Numeric columns after `point`.
    numbers: usize,
    /// Of them, the inputs (variables and coupled parameters), before the outputs.
    inputs: usize,
}

impl CsvLayout {
    /// The header line, newline included.
    pub fn header_line(&self) -> Vec<u8> {
        let mut w = csv::Writer::from_writer(Vec::new());
        w.write_record(&self.header).expect("in-memory write");
        w.into_inner().expect("in-memory flush")
    }

    /// Appends the row of point `index`. Numbers, shape names and booleans never need CSV
    /// quoting, so rows are written straight into the buffer, as the csv writer would write them.
    #[allow(clippy::too_many_arguments)] // a row's parts, its destination and the value cache
    pub fn push_row<P: Plugin>(
        &self,
        ext: &P::Study,
        index: usize,
        (vars, params, outputs): (&[f64], &[f64], &[f64]),
        point: &PluginPoint<P>,
        feasible: bool,
        formatted: &mut numfmt::ValueCache,
        out: &mut Vec<u8>,
    ) {
        numfmt::push_usize(out, index);
        // Inputs repeat from row to row (a grid's slow axes); outputs seldom do.
        for (column, &v) in self.inputs(vars, params).enumerate() {
            out.push(b',');
            formatted.push_f64(column, out, v);
        }
        for &v in outputs {
            out.push(b',');
            numfmt::push_f64(out, v);
        }
        ext.csv_fields(point, out);
        if self.has_rules {
            out.extend_from_slice(if feasible { b",true" } else { b",false" });
        }
        out.push(b'\n');
    }
}

impl CsvLayout {
    /// The numeric columns of a row after `point`, in header order: variables, the parameters a
    /// coupled axis sets, outputs (SI).
    pub fn numbers<'a>(
        &'a self,
        vars: &'a [f64],
        params: &'a [f64],
        outputs: &'a [f64],
    ) -> impl Iterator<Item = &'a f64> {
        self.inputs(vars, params).chain(outputs)
    }

    /// The input columns of a row after `point`, in header order: variables and the parameters
    /// a coupled axis sets (SI).
    pub fn inputs<'a>(&'a self, vars: &'a [f64], params: &'a [f64]) -> impl Iterator<Item = &'a f64> {
        vars.iter().chain(self.extra.iter().map(|&k| &params[k]))
    }

    /// Whether a coupled axis sets parameters that are recorded besides the variables.
    pub fn has_coupled(&self) -> bool {
        !self.extra.is_empty()
    }

    /// Numeric columns after `point` (variables, coupled parameters, outputs).
    pub fn number_columns(&self) -> usize {
        self.numbers
    }

    /// The input columns' names (variables, coupled parameters), after `point`.
    pub fn input_names(&self) -> &[String] {
        &self.header[1..1 + self.inputs]
    }

    /// Whether rows end in a `feasible` column.
    pub fn has_rules(&self) -> bool {
        self.has_rules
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
    /// outputs, shape and feasibility, with SI units in the header. The same bytes as
    /// [`Study::run_streaming`] writes.
    pub fn csv(&self) -> Vec<u8> {
        let s = self.study;
        let layout = s.csv_layout();
        let ext = s.ext();
        let mut out = layout.header_line();
        // Rows are formatted in parallel chunks and joined in grid order: the bytes are those
        // of a serial writer.
        let chunks: Vec<Vec<u8>> = self
            .points
            .par_chunks(4096)
            .enumerate()
            .map(|(c, chunk)| {
                let chunk = chunk.iter().enumerate().map(move |(i, p)| (c * 4096 + i, p));
                let mut out = Vec::with_capacity(chunk.len() * 88);
                let mut formatted = numfmt::ValueCache::default();
                for (i, p) in chunk {
                    let row = (&p.vars[..], &p.params[..], &p.outputs[..]);
                    layout.push_row::<P>(ext, i, row, &p.ext, p.feasible, &mut formatted, &mut out);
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

/// A generic study output at a solved point (SI; NaN where the model has no such quantity,
/// which fails any bound on it; 0 for a plugin output, which the plugin fills in).
pub fn output_value(model: &Model, solution: &Solution, values: &[f64], kind: &OutputKind) -> f64 {
    match *kind {
        OutputKind::Dof(d) => results::dof_value(model, solution, d).unwrap_or(f64::NAN),
        OutputKind::Reaction(d) => results::reaction_at(model, solution, d).unwrap_or(f64::NAN),
        OutputKind::SpringForce(e) => results::spring_force(model, solution, e).map_or(f64::NAN, |f| f.force),
        OutputKind::EndForce(e, end, c) => results::end_forces(model, solution, e).get(end, c),
        OutputKind::Parameter(i) => values[i],
        OutputKind::Plugin => 0.0,
    }
}
