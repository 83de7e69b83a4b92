//! The follicle's part of a study: r at depths, the shape class, sampled profiles, the rules on
//! r and the paper's figures, evaluated at every point by the generic study engine.

use std::io::Write as _;

use fem_model::plugin::StudyExtension;
use fem_model::study::{ColumnType, Field, OutputKind, Study, StudyResults, numfmt};
use fem_model::{ModelError, Solution};

use crate::Follicle;
use crate::profile::{
    Chain, ChainIndices, DepthReader, PROFILE_POINTS, Pieces, Relative, Shape, follicle_chains_indexed_into,
    follicle_chains_into, profile_depths_into, shape_sign_changes_in,
};
use crate::sections::{follicle, follicle_depths};
use crate::study_spec::{DepthSpec, EntranceComponent, FigureSpec, OutputSpec, RComponent, RuleSpec, SideSpec};

/// A depth, resolved against the model.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Depth {
    /// The value of parameter #i, in m.
    Param(usize),
    /// A depth in m.
    Metres(f64),
    /// A fraction of the whisker chain from the base.
    Fraction(f64),
}

/// A follicle feasibility rule, resolved.
#[derive(Debug, Clone, PartialEq)]
pub enum Rule {
    /// |r(at)| < below (m).
    MaxAbsR {
        /// Where.
        at: Depth,
        /// Bound, in m.
        below: f64,
    },
    /// r stays strictly on `side` over [from, to].
    OneSign {
        /// Window start.
        from: Depth,
        /// Window end.
        to: Depth,
        /// Required side.
        side: SideSpec,
    },
}

/// The follicle's study state.
#[derive(Debug, Clone)]
pub struct FollicleStudy {
    /// Whether the model has a follicle (otherwise the plugin records nothing).
    pub active: bool,
    /// r outputs: (column index among all outputs, name, depth).
    pub r_outputs: Vec<(usize, String, Depth)>,
    /// The component each of `r_outputs` records (`Along` but in Space studies that ask).
    pub r_components: Vec<RComponent>,
    /// The `Entrance` outputs: (output index, component).
    pub entrance_outputs: Vec<(usize, EntranceComponent)>,
    /// Whether the shape class is recorded.
    pub record_shape: bool,
    /// Samples per profile in `profiles.csv` (None: not written).
    pub profile_samples: Option<usize>,
    /// Rules on r.
    pub rules: Vec<Rule>,
    /// The paper's figures.
    pub figures: Vec<FigureSpec>,
    /// Landmarks of the base model (name, depth in m), for figures.
    pub landmarks: Vec<(String, f64)>,
}

/// What the follicle records at a point.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct FolliclePoint {
    /// r at the model's RS depth, in m.
    pub r_rs: f64,
    /// Shape class.
    pub shape: Shape,
    /// Sign changes of r on [0, 0.95 L).
    pub sign_changes: usize,
    /// Profile depths, in m ([`PROFILE_POINTS`] samples; empty unless profiles are kept).
    pub x: Vec<f64>,
    /// r(x), in m.
    pub r: Vec<f64>,
    /// Bit k set: rule k holds at this point (the first 64 rules).
    pub rules_held: u64,
}

/// One thread's buffers.
#[derive(Debug, Clone, Default)]
pub struct FollicleWorker {
    whisker: Chain,
    wall: Chain,
    /// The components across the follicle's direction (Space, for `R` outputs that need them).
    across: (Chain, Chain),
    /// Profile sample depths, recomputed only when the chain's ends move.
    xs: Vec<f64>,
    /// The pieces of r, formed once per point for the scale and the shape scan.
    pieces: Pieces,
    /// Where the chains read a solution, once found (None inside: a Space model, read by the
    /// general path).
    indices: Option<Option<ChainIndices>>,
    /// The whisker's and the wall's deflection at the depth last asked for.
    readers: (DepthReader, DepthReader),
}

/// The follicle results of a study (its points' [`FolliclePoint`]s with the generic ones).
pub type Results<'s> = StudyResults<'s, Follicle>;

impl FollicleStudy {
    /// Resolves the follicle items of `study`.
    pub fn try_new(
        study: &Study<Follicle>,
        outputs: Vec<(usize, OutputSpec)>,
        rules: Vec<RuleSpec>,
        figures: Vec<FigureSpec>,
    ) -> Result<Self, ModelError> {
        let invalid =
            |location: String, message: String| ModelError::Invalid { path: study.path.clone(), location, message };
        let model = &study.model;
        let active = follicle(model).is_some();
        let uses_follicle = !outputs.is_empty() || !rules.is_empty() || !figures.is_empty();
        if uses_follicle && !active {
            return Err(invalid(
                "outputs".into(),
                format!(
                    "{} has no `follicle` section, so r(x) and its shape are undefined; use the generic outputs \
                     (Dof, Reaction, SpringForce, EndForce, Parameter) or a follicle model",
                    model.path()
                ),
            ));
        }
        let params = model.parameters();
        let depth = |d: &DepthSpec, location: String| -> Result<Depth, ModelError> {
            match *d {
                DepthSpec::Param(ref name) => params.index(name).map(Depth::Param).ok_or_else(|| {
                    invalid(
                        location,
                        format!("unknown parameter `{name}`; the model defines: {}", params.names().join(", ")),
                    )
                }),
                DepthSpec::Metres(x) if x.is_finite() => Ok(Depth::Metres(x)),
                DepthSpec::Fraction(f) if (0.0..=1.0).contains(&f) => Ok(Depth::Fraction(f)),
                DepthSpec::Metres(x) => Err(invalid(location, format!("depth {x} m is not finite"))),
                DepthSpec::Fraction(f) => {
                    Err(invalid(location, format!("fraction {f} is outside [0, 1] (0 = follicle base, 1 = entrance)")))
                }
            }
        };
        let mut s = FollicleStudy {
            active,
            r_outputs: Vec::new(),
            r_components: Vec::new(),
            entrance_outputs: Vec::new(),
            record_shape: false,
            profile_samples: None,
            rules: Vec::new(),
            figures: Vec::new(),
            landmarks: Vec::new(),
        };
        for (index, o) in outputs {
            let loc = format!("outputs[{index}]");
            match o {
                OutputSpec::R { name, at, component } => {
                    let at = depth(&at, format!("{loc} field at"))?;
                    if component != RComponent::Along
                        && active
                        && follicle(model).is_some_and(|f| f.direction.is_none())
                    {
                        return Err(invalid(
                            format!("{loc} field component"),
                            format!(
                                "{component:?} needs a follicle in a `dimension: Space` model (here r is along y only); \
                                 remove `component` or use a Space model"
                            ),
                        ));
                    }
                    s.r_outputs.push((index, name, at));
                    s.r_components.push(component);
                }
                OutputSpec::Entrance { component, .. } => s.entrance_outputs.push((index, component)),
                OutputSpec::Shape => s.record_shape = true,
                OutputSpec::Profiles { samples } => {
                    let n = PROFILE_POINTS - 1;
                    if samples < 2 || !n.is_multiple_of(samples - 1) {
                        return Err(invalid(
                            format!("{loc} field samples"),
                            format!(
                                "{samples} samples do not subdivide the {n} profile intervals; use 51, 101, 126, 251 or 501"
                            ),
                        ));
                    }
                    s.profile_samples = Some(samples);
                }
            }
        }
        for (k, r) in rules.into_iter().enumerate() {
            let loc = format!("feasible[{k}]");
            s.rules.push(match r {
                RuleSpec::MaxAbsR { at, below } => {
                    if !(below > 0.0 && below.is_finite()) {
                        return Err(invalid(
                            format!("{loc} field below"),
                            format!("{below} m must be positive and finite"),
                        ));
                    }
                    Rule::MaxAbsR { at: depth(&at, format!("{loc} field at"))?, below }
                }
                RuleSpec::OneSign { from, to, side } => {
                    let (a, b) = (depth(&from, format!("{loc} field from"))?, depth(&to, format!("{loc} field to"))?);
                    check_window(a, b).map_err(|m| invalid(loc.clone(), m))?;
                    Rule::OneSign { from: a, to: b, side }
                }
            });
        }
        if active {
            let base = model.evaluate(&[])?;
            s.landmarks = follicle_depths(model, 0, &base).map(|(_, l)| l).unwrap_or_default();
        }
        for (k, f) in figures.iter().enumerate() {
            let stem = crate::figures::file_stem(f);
            fem_model::study::check_file_name(stem)
                .and_then(|()| study.check_figure_file(stem, figures[..k].iter().map(crate::figures::file_stem)))
                .map_err(|m| invalid(format!("figures[{k}] field file"), m))?;
            crate::figures::validate(study, &s, f).map_err(|m| invalid(format!("figures[{k}]"), m))?;
        }
        s.figures = figures;
        Ok(s)
    }

    /// Whether the study needs each point's r(x): for `Profiles` and `Bands` figures or
    /// `profiles.csv`.
    pub fn keeps_profiles(&self) -> bool {
        self.profile_samples.is_some()
            || self.figures.iter().any(|f| matches!(f, FigureSpec::Profiles { .. } | FigureSpec::Bands { .. }))
    }

    /// The `profiles.csv` table (long form: point, x_m, r_m), if the study asks for profiles.
    pub fn profiles_csv(&self, results: &Results<'_>) -> Option<Vec<u8>> {
        let samples = self.profile_samples?;
        let stride = (PROFILE_POINTS - 1) / (samples - 1);
        let mut out = b"point,x_m,r_m\n".to_vec();
        for (k, p) in results.points.iter().enumerate() {
            for i in (0..PROFILE_POINTS).step_by(stride) {
                writeln!(out, "{k},{:e},{:e}", p.ext.x[i], p.ext.r[i]).expect("in-memory write");
            }
        }
        Some(out)
    }

    /// Index into the study outputs of the r output called `name`.
    pub fn r_output(&self, name: &str) -> Option<usize> {
        self.r_outputs.iter().find(|(_, n, _)| n == name).map(|(i, _, _)| *i)
    }
}

/// Constant depths of a `OneSign` window must be in order (depths from parameters are ordered
/// at each point instead, since they can move).
fn check_window(a: Depth, b: Depth) -> Result<(), String> {
    let ordered = match (a, b) {
        (Depth::Metres(x), Depth::Metres(y)) | (Depth::Fraction(x), Depth::Fraction(y)) => x <= y,
        _ => true,
    };
    if ordered { Ok(()) } else { Err("`from` lies deeper than `to`; give the window base first (from ≤ to)".into()) }
}

fn depth_at(d: Depth, values: &[f64], x0: f64, x1: f64) -> f64 {
    match d {
        Depth::Param(i) => values[i],
        Depth::Metres(m) => m,
        Depth::Fraction(f) => x0 + f * (x1 - x0),
    }
}

impl StudyExtension<Follicle> for FollicleStudy {
    type Point = FolliclePoint;
    type Worker = FollicleWorker;

    fn worker(&self) -> FollicleWorker {
        FollicleWorker::default()
    }

    fn evaluate(
        &self,
        w: &mut FollicleWorker,
        study: &Study<Follicle>,
        values: &[f64],
        solution: &Solution,
        outputs: &mut [f64],
    ) -> Result<(FolliclePoint, bool), ModelError> {
        if !self.active {
            return Ok((FolliclePoint::default(), true));
        }
        let model = &study.model;
        match w.indices.get_or_insert_with(|| ChainIndices::try_new(model, 0)) {
            Some(indices) => follicle_chains_indexed_into(model, solution, indices, &mut w.whisker, &mut w.wall)?,
            None => follicle_chains_into(model, solution, 0, &mut w.whisker, &mut w.wall)?,
        }
        let (x0, x1) = (w.whisker.x[0], w.whisker.x[w.whisker.x.len() - 1]);
        if w.xs.first() != Some(&x0) || w.xs.last() != Some(&x1) {
            profile_depths_into(x0, x1, &mut w.xs);
        }
        let (whisker, wall, xs) = (&w.whisker, &w.wall, &w.xs);
        let readers = std::cell::RefCell::new(&mut w.readers);
        let relative = Relative { whisker, wall };
        let outside = |depth: f64, what: &dyn Fn() -> String| ModelError::Invalid {
            path: study.path.clone(),
            location: what(),
            message: format!(
                "depth {depth} m lies outside the whisker chain [{x0} m, {x1} m]; give a depth inside the follicle"
            ),
        };
        // r at the RS, the r outputs and the |r| rules are mostly asked at one depth: the last
        // one is remembered. `what` names the item in the error only: no string is built at a
        // point that succeeds.
        let last = std::cell::Cell::new((f64::NAN, f64::NAN));
        let r_at = |depth: f64, what: &dyn Fn() -> String| -> Result<f64, ModelError> {
            let (at, r) = last.get();
            if at.to_bits() == depth.to_bits() {
                return Ok(r);
            }
            let (u, f) = &mut **readers.borrow_mut();
            match (u.deflection(whisker, depth), f.deflection(wall, depth)) {
                (Some(u), Some(f)) => {
                    last.set((depth, u - f));
                    Ok(u - f)
                }
                _ => Err(outside(depth, what)),
            }
        };
        let x_rs = follicle(model).expect("active").rs.eval(values);
        let r_rs = r_at(x_rs, &|| "follicle field rs".to_string())?;
        let wants_across = self.r_components.iter().any(|&c| c != RComponent::Along);
        if wants_across {
            crate::profile::follicle_cross_chains_into(model, solution, 0, &mut w.across.0, &mut w.across.1)?;
        }
        // Only across components need ψ (Space models).
        let psi = if wants_across { crate::profile::follicle_direction(model, 0, values).unwrap_or(0.0) } else { 0.0 };
        for ((index, name, at), component) in self.r_outputs.iter().zip(&self.r_components) {
            let depth = depth_at(*at, values, x0, x1);
            let along = r_at(depth, &|| format!("output {name}"))?;
            outputs[*index] = match component {
                RComponent::Along => along,
                _ => {
                    let (u, f) = (&w.across.0, &w.across.1);
                    let across = u.deflection(depth).unwrap_or(f64::NAN) - f.deflection(depth).unwrap_or(f64::NAN);
                    let t = crate::profile::Transverse::new(psi, along, across, Vec::new());
                    match component {
                        RComponent::Across => across,
                        RComponent::Magnitude => t.r_rs_magnitude,
                        _ => t.r_rs_angle,
                    }
                }
            };
        }
        if !self.entrance_outputs.is_empty() {
            let e = crate::entrance::entrance(model, solution).ok_or_else(|| ModelError::Invalid {
                path: study.path.clone(),
                location: "outputs (Entrance)".into(),
                message: "the model has no shaft outside the follicle (a Plane beam from the entrance node); \
                          remove the Entrance outputs or use a model with a shaft"
                    .into(),
            })?;
            for &(index, component) in &self.entrance_outputs {
                outputs[index] = match component {
                    EntranceComponent::Fx => e.force[0],
                    EntranceComponent::Fy => e.force[1],
                    EntranceComponent::Moment => e.moment,
                };
            }
        }
        // Only what the study asks for: the shape class (a scan of the profile) for `Shape`,
        // profiles and figures; the scale of r for them and for `OneSign` rules.
        let wants_shape = self.record_shape || self.keeps_profiles() || !self.figures.is_empty();
        let wants_scale = wants_shape || self.rules.iter().any(|r| matches!(r, Rule::OneSign { .. }));
        if wants_scale {
            relative.pieces_into(&mut w.pieces);
        }
        let scale = if wants_scale { relative.scale(&w.pieces) } else { 0.0 };
        let n_changes = if wants_shape { shape_sign_changes_in(&relative, &w.pieces, xs, scale) } else { 0 };
        // Both chains hold [x0, x1] (the wall spans the whisker): a depth there has an r.
        let inside = |depth: f64| !(depth < x0 || depth > x1) && whisker.x.len() >= 2;
        let mut feasible = true;
        let mut rules_held = 0u64;
        for (k, rule) in self.rules.iter().enumerate() {
            let holds = match *rule {
                Rule::MaxAbsR { at, below } => {
                    r_at(depth_at(at, values, x0, x1), &|| "feasible".to_string())?.abs() < below
                }
                Rule::OneSign { from, to, side } => {
                    let (a, b) = (depth_at(from, values, x0, x1), depth_at(to, values, x0, x1));
                    let (a, b) = (a.min(b), a.max(b));
                    if let Some(d) = [a, b].into_iter().find(|&d| !inside(d)) {
                        return Err(outside(d, &|| "feasible".to_string()));
                    }
                    // (`wants_scale` holds: the pieces are formed.)
                    let positive = matches!(side, SideSpec::OppositeToDeflection);
                    relative.one_sign_in(&w.pieces, a, b, xs, positive, scale)
                }
            };
            feasible &= holds;
            if holds && k < 64 {
                rules_held |= 1 << k;
            }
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
        let point = FolliclePoint {
            r_rs,
            shape: Shape::from_sign_changes(n_changes),
            sign_changes: n_changes,
            x,
            r,
            rules_held,
        };
        Ok((point, feasible))
    }

    fn csv_header(&self) -> Vec<String> {
        if self.record_shape { vec!["shape".into(), "sign_changes".into()] } else { Vec::new() }
    }

    fn csv_fields(&self, p: &FolliclePoint, out: &mut Vec<u8>) {
        if self.record_shape {
            // As `write!(",{},{}", shape, sign_changes)`, without the formatting machinery.
            out.extend_from_slice(b",S");
            match p.shape {
                Shape::C => *out.last_mut().expect("just pushed") = b'C',
                Shape::S1 => out.push(b'1'),
                Shape::S2 => out.push(b'2'),
                Shape::Other(n) => numfmt::push_usize(out, n),
            }
            out.push(b',');
            numfmt::push_usize(out, p.sign_changes);
        }
    }

    fn column_types(&self) -> Vec<ColumnType> {
        if self.record_shape { vec![ColumnType::Text, ColumnType::Int] } else { Vec::new() }
    }

    fn fields(&self, p: &FolliclePoint, out: &mut Vec<Field>) {
        if self.record_shape {
            out.push(Field::Text(match p.shape {
                Shape::C => "C".into(),
                Shape::S1 => "S1".into(),
                Shape::S2 => "S2".into(),
                Shape::Other(_) => p.shape.to_string().into(),
            }));
            out.push(Field::Int(p.sign_changes as i64));
        }
    }

    fn needs_results(&self) -> bool {
        self.keeps_profiles() || !self.figures.is_empty()
    }

    fn kept_bytes_per_point(&self) -> usize {
        // x and r of every profile sample, as `evaluate` keeps them.
        if self.keeps_profiles() { 2 * PROFILE_POINTS * std::mem::size_of::<f64>() } else { 0 }
    }

    fn files(&self, results: &Results<'_>) -> Vec<(String, Vec<u8>)> {
        self.profiles_csv(results).map(|p| ("profiles.csv".to_string(), p)).into_iter().collect()
    }

    fn draw(&self, results: &Results<'_>, dir: &std::path::Path) -> Result<Vec<std::path::PathBuf>, ModelError> {
        crate::figures::write_all(results, self, dir)
    }

    fn has_rules(&self) -> bool {
        !self.rules.is_empty()
    }

    fn rule_verdicts(&self, study: &Study<Follicle>, p: &FolliclePoint) -> Vec<(String, bool)> {
        let names = study.model.parameters().names();
        let depth = |d: Depth| match d {
            Depth::Param(i) => names[i].clone(),
            Depth::Metres(m) => format!("{} mm", m * 1e3),
            Depth::Fraction(f) => format!("{f} of the whisker chain"),
        };
        self.rules
            .iter()
            .take(64)
            .enumerate()
            .map(|(k, rule)| {
                let text = match *rule {
                    Rule::MaxAbsR { at, below } => format!("|r({})| < {} µm", depth(at), below * 1e6),
                    Rule::OneSign { from, to, side } => {
                        let side = match side {
                            SideSpec::OppositeToDeflection => "r > 0 (opposite to the deflection)",
                            SideSpec::WithDeflection => "r < 0 (with the deflection)",
                        };
                        format!("{side} from {} to {}", depth(from), depth(to))
                    }
                };
                (text, p.rules_held & (1 << k) != 0)
            })
            .collect()
    }
}

/// Whether output `index` of the study is one of the follicle's r outputs.
pub fn is_r_output(study: &Study<Follicle>, index: usize) -> bool {
    study.outputs.get(index).is_some_and(|o| o.kind == OutputKind::Plugin && o.unit == "m")
}
