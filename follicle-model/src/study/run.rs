//! Running a study: every grid point solved in parallel (rayon), results in grid order.

use std::io::IsTerminal;

use fem_core::{Dof, DofKind};
use rayon::prelude::*;

use super::spec::{FigureSpec, SideSpec};
use super::{Depth, GridPoint, Output, Rule, Study};
use crate::error::ModelError;
use crate::model::{BcMethod, Model, Solution};
use crate::profile::{Chain, FollicleResult, PROFILE_POINTS, Shape, spring_forces};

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

fn whisker_and_wall(model: &Model, solution: &Solution) -> (Chain, Chain) {
    let def = model.follicle().expect("validated: follicle model");
    let map = model.dof_map();
    let d = &solution.solution.displacements;
    // FollicleResult::try_new has already checked that every node has Uy and Rz DOFs.
    let get = |n, k| d[map.index(Dof::new(n, k)).expect("checked by FollicleResult")];
    let chain = |nodes: &[fem_core::NodeId]| Chain {
        x: nodes.iter().map(|n| solution.instance.node_x[n.0]).collect(),
        u: nodes.iter().map(|&n| get(n, DofKind::Uy)).collect(),
        theta: nodes.iter().map(|&n| get(n, DofKind::Rz)).collect(),
    };
    (chain(&def.whisker), chain(&def.wall))
}

impl Study {
    fn depth(&self, d: Depth, values: &[f64], x: &[f64]) -> f64 {
        let (x0, x1) = (x[0], x[x.len() - 1]);
        match d {
            Depth::Param(i) => values[i],
            Depth::Metres(m) => m,
            Depth::Fraction(f) => x0 + f * (x1 - x0),
        }
    }

    fn solve_point(
        &self,
        solver: &mut crate::model::ModelSolver<'_>,
        p: &GridPoint,
    ) -> Result<PointResult, ModelError> {
        let model = &self.model;
        let values = model.evaluate(&p.overrides)?;
        let solution = solver.solve(&values)?;
        let f = FollicleResult::try_new(model, &solution)?;
        let (whisker, wall) = whisker_and_wall(model, &solution);
        let x = f.profile.x;
        let r_at = |depth: f64| -> Result<f64, ModelError> {
            match (whisker.deflection(depth), wall.deflection(depth)) {
                (Some(u), Some(w)) => Ok(u - w),
                _ => Err(ModelError::Invalid {
                    path: self.path.clone(),
                    location: "depth".into(),
                    message: format!(
                        "depth {depth} m lies outside the whisker chain [{} m, {} m]; give a depth inside the follicle",
                        x[0],
                        x[x.len() - 1]
                    ),
                }),
            }
        };
        let mut outputs = Vec::with_capacity(self.outputs.len());
        let forces = if self.outputs.iter().any(|o| matches!(o, Output::SpringForce { .. })) {
            spring_forces(model, &solution)
        } else {
            Vec::new()
        };
        for o in &self.outputs {
            outputs.push(match o {
                Output::R { at, .. } => r_at(self.depth(*at, &values, &x))?,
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
                Rule::MaxAbsR { at, below } => r_at(self.depth(at, &values, &x))?.abs() < below,
                Rule::OneSign { from, to, side } => {
                    let (a, b) = (self.depth(from, &values, &x), self.depth(to, &values, &x));
                    let (a, b) = (a.min(b), a.max(b));
                    let ok = |r: f64| match side {
                        SideSpec::OppositeToDeflection => r > 0.0,
                        SideSpec::WithDeflection => r < 0.0,
                    };
                    ok(r_at(a)?)
                        && ok(r_at(b)?)
                        && x.iter().zip(&f.profile.r).filter(|(x, _)| (a..=b).contains(*x)).all(|(_, r)| ok(*r))
                }
            };
        }
        // A profile per point is kept only for what draws or writes profiles: a 1e6-point map
        // would otherwise hold 8 GB of them.
        let (x, r) = if self.keeps_profiles() { (x, f.profile.r) } else { (Vec::new(), Vec::new()) };
        Ok(PointResult {
            vars: p.vars.clone(),
            params: self.varied_params.iter().map(|&i| values[i]).collect(),
            outputs,
            r_rs: f.r_rs,
            shape: f.shape,
            sign_changes: f.sign_changes,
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
        let template = self.model.solver(BcMethod::Penalty)?;
        let work = || -> Result<Vec<PointResult>, ModelError> {
            self.points[range.clone()]
                .par_iter()
                // One solver (pattern, symbolic factorization, buffers) per rayon work split.
                .map_init(
                    || template.clone(),
                    |solver, p| {
                        let r = self.solve_point(solver, p).map_err(|e| self.at_point(p, e));
                        bar.inc(1);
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
                let mut w = csv::Writer::from_writer(Vec::new());
                for p in chunk {
                    let mut row: Vec<String> = p.vars.iter().map(|v| format!("{v:e}")).collect();
                    row.extend(extra.iter().map(|&k| format!("{:e}", p.params[k])));
                    row.extend(p.outputs.iter().map(|v| format!("{v:e}")));
                    if s.record_shape {
                        row.extend([p.shape.to_string(), p.sign_changes.to_string()]);
                    }
                    if !s.rules.is_empty() {
                        row.push(p.feasible.to_string());
                    }
                    w.write_record(&row).expect("in-memory write");
                }
                w.into_inner().expect("in-memory flush")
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
