//! Running a study: every grid point solved in parallel (rayon), results in grid order.

use std::io::IsTerminal;

use std::io::Write as _;

use rayon::prelude::*;

use super::spec::{FigureSpec, SideSpec};
use super::{Depth, GridPoint, Output, Rule, Study};
use crate::error::ModelError;
use crate::model::{BcMethod, Solution};
use crate::profile::{
    Chain, PROFILE_POINTS, Relative, Shape, follicle_chains_into, profile_depths_into, r_scale, shape_sign_changes,
    spring_forces,
};

/// The results at one grid point (SI).
#[derive(Debug, Clone, PartialEq)]
pub struct PointResult {
    /// The grid variables' values.
    pub vars: Vec<f64>,
    /// The values of [`Study::varied_params`].
    pub params: Vec<f64>,
    /// The outputs, in [`Study::outputs`] order (m or N).
    pub outputs: Vec<f64>,
    /// r at the model's RS depth, in m.
    pub r_rs: f64,
    /// Shape class.
    pub shape: Shape,
    /// Sign changes of r on [0, 0.95 L).
    pub sign_changes: usize,
    /// Whether every feasibility rule holds (true when there are none).
    pub feasible: bool,
    /// Profile depths, in m ([`PROFILE_POINTS`] samples).
    pub x: Vec<f64>,
    /// r(x), in m.
    pub r: Vec<f64>,
}

/// All results of a study, in grid order.
#[derive(Debug, Clone)]
pub struct StudyResults<'s> {
    /// The study.
    pub study: &'s Study,
    /// One entry per grid point.
    pub points: Vec<PointResult>,
    /// Landmarks of the base model (name, depth in m), for figures.
    pub landmarks: Vec<(String, f64)>,
}

/// One thread's buffers: the solver and everything a point refills, so that a point allocates
/// only its own results.
#[derive(Debug, Clone)]
struct Worker<'m> {
    solver: crate::model::ModelSolver<'m>,
    values: Vec<f64>,
    solution: Solution,
    whisker: Chain,
    wall: Chain,
    /// Profile sample depths, recomputed only when the chain's ends move.
    xs: Vec<f64>,
    /// Points solved since the progress bar last heard of it.
    unreported: u64,
}

/// Most points a worker solves between progress-bar updates: the bar takes a lock, which at a
/// point per microsecond on several threads would serialize them. Small studies update every
/// 1/200 of their points, so that the bar still moves.
const PROGRESS_BATCH: u64 = 1024;

impl Study {
    fn depth(&self, d: Depth, values: &[f64], x: &[f64]) -> f64 {
        let (x0, x1) = (x[0], x[x.len() - 1]);
        match d {
            Depth::Param(i) => values[i],
            Depth::Metres(m) => m,
            Depth::Fraction(f) => x0 + f * (x1 - x0),
        }
    }

    fn solve_point(&self, w: &mut Worker<'_>, p: &GridPoint) -> Result<PointResult, ModelError> {
        let model = &self.model;
        model.evaluate_into(&p.overrides, &mut w.values)?;
        w.solver.solve_into(&w.values, &mut w.solution)?;
        follicle_chains_into(model, &w.solution, 0, &mut w.whisker, &mut w.wall)?;
        let (x0, x1) = (w.whisker.x[0], w.whisker.x[w.whisker.x.len() - 1]);
        if w.xs.first() != Some(&x0) || w.xs.last() != Some(&x1) {
            profile_depths_into(x0, x1, &mut w.xs);
        }
        let (values, solution, whisker, wall, xs) = (&w.values, &w.solution, &w.whisker, &w.wall, &w.xs);
        let relative = Relative { whisker, wall };
        let x_ends = [x0, x1];
        let r_at = |depth: f64| -> Result<f64, ModelError> {
            match (whisker.deflection(depth), wall.deflection(depth)) {
                (Some(u), Some(w)) => Ok(u - w),
                _ => Err(ModelError::Invalid {
                    path: self.path.clone(),
                    location: "depth".into(),
                    message: format!(
                        "depth {depth} m lies outside the whisker chain [{x0} m, {x1} m]; give a depth inside the follicle"
                    ),
                }),
            }
        };
        let x_rs = model.follicle_rs_depth(values).expect("validated: follicle model");
        let r_rs = r_at(x_rs).map_err(|_| ModelError::Invalid {
            path: model.path().into(),
            location: "follicle field rs".into(),
            message: format!("the RS depth {x_rs} m lies outside the whisker chain [{x0} m, {x1} m]"),
        })?;
        let scale = r_scale(whisker, wall);
        let n_changes = shape_sign_changes(whisker, wall, xs, scale);
        let mut outputs = Vec::with_capacity(self.outputs.len());
        let forces = if self.outputs.iter().any(|o| matches!(o, Output::SpringForce { .. })) {
            spring_forces(model, solution)
        } else {
            Vec::new()
        };
        for o in &self.outputs {
            outputs.push(match o {
                Output::R { at, .. } => r_at(self.depth(*at, values, &x_ends))?,
                Output::SpringForce { element, .. } => {
                    let name = &model.elements()[*element].name;
                    // spring_forces lists springs only, in element order; find ours by name.
                    let s = forces.iter().find(|s| &s.name == name).expect("validated spring");
                    // Tension k·(u_to − u_from) is positive when the spring is stretched; for a spring
                    // from the whisker to the wall, −tension = k·r.
                    -s.force
                }
            });
        }
        let mut feasible = true;
        for rule in &self.rules {
            feasible &= match *rule {
                Rule::MaxAbsR { at, below } => r_at(self.depth(at, values, &x_ends))?.abs() < below,
                Rule::OneSign { from, to, side } => {
                    let (a, b) = (self.depth(from, values, &x_ends), self.depth(to, values, &x_ends));
                    let (a, b) = (a.min(b), a.max(b));
                    // Depths outside the chain are an error, as for outputs.
                    r_at(a)?;
                    r_at(b)?;
                    relative.one_sign(a, b, xs, matches!(side, SideSpec::OppositeToDeflection), scale)
                }
            };
        }
        // A profile per point is kept only for what draws or writes profiles: a 1e6-point map
        // would otherwise hold 8 GB of them.
        let (x, r) = if self.keeps_profiles() {
            let x = xs.clone();
            let r = whisker.sample(&x).iter().zip(wall.sample(&x)).map(|(u, f)| u - f).collect();
            (x, r)
        } else {
            (Vec::new(), Vec::new())
        };
        Ok(PointResult {
            vars: p.vars.clone(),
            params: self.varied_params.iter().map(|&i| values[i]).collect(),
            outputs,
            r_rs,
            shape: Shape::from_sign_changes(n_changes),
            sign_changes: n_changes,
            feasible,
            x,
            r,
        })
    }

    /// Whether the study needs each point's r(x): for `Profiles` and `Bands` figures or
    /// `profiles.csv`.
    pub fn keeps_profiles(&self) -> bool {
        self.profile_samples.is_some()
            || self.figures.iter().any(|f| matches!(f, FigureSpec::Profiles { .. } | FigureSpec::Bands { .. }))
    }

    /// Runs every grid point, on `threads` threads (None: rayon's default), with a progress bar on
    /// stderr when `progress` is set and stderr is a terminal. The results are in grid order and
    /// identical for any thread count: each point is solved independently.
    pub fn run(&self, threads: Option<usize>, progress: bool) -> Result<StudyResults<'_>, ModelError> {
        self.run_range(0..self.points.len(), threads, progress)
    }

    /// The points of shard `index` (1-based) of `count`: a contiguous block, so that shards
    /// concatenated in order are the whole grid in grid order.
    pub fn shard_range(&self, index: usize, count: usize) -> std::ops::Range<usize> {
        let n = self.points.len();
        (index - 1) * n / count..index * n / count
    }

    /// As [`Study::run`] for the grid points in `range` only.
    pub fn run_range(
        &self,
        range: std::ops::Range<usize>,
        threads: Option<usize>,
        progress: bool,
    ) -> Result<StudyResults<'_>, ModelError> {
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
            whisker: Chain::default(),
            wall: Chain::default(),
            xs: Vec::new(),
            unreported: 0,
        };
        let batch = (range.len() as u64 / 200).clamp(1, PROGRESS_BATCH);
        let work = || -> Result<Vec<PointResult>, ModelError> {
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
        let base = self.model.evaluate(&[])?;
        let landmarks = self.model.follicle_depths(&base).map(|(_, l)| l).unwrap_or_default();
        Ok(StudyResults { study: self, points, landmarks })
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

impl StudyResults<'_> {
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
        header.extend(s.outputs.iter().map(|o| format!("{}_{}", o.name(), o.unit())));
        if s.record_shape {
            header.extend(["shape".into(), "sign_changes".into()]);
        }
        if !s.rules.is_empty() {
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
                    if s.record_shape {
                        write!(out, ",{},{}", p.shape, p.sign_changes).expect("in-memory write");
                    }
                    if !s.rules.is_empty() {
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

    /// The `profiles.csv` table (long form: point, x_m, r_m), if the study asks for profiles.
    pub fn profiles_csv(&self) -> Option<Vec<u8>> {
        let samples = self.study.profile_samples?;
        let stride = (PROFILE_POINTS - 1) / (samples - 1);
        let mut w = csv::Writer::from_writer(Vec::new());
        w.write_record(["point", "x_m", "r_m"]).expect("in-memory write");
        for (k, p) in self.points.iter().enumerate() {
            for i in (0..PROFILE_POINTS).step_by(stride) {
                w.write_record([k.to_string(), format!("{:e}", p.x[i]), format!("{:e}", p.r[i])])
                    .expect("in-memory write");
            }
        }
        Some(w.into_inner().expect("in-memory flush"))
    }
}
