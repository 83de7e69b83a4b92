//! r(x, t) of a follicle in a transient run: the probe the generic `transient` command calls.

use fem_core::{Dof, DofKind};
use fem_model::cli::transient::thin;
use fem_model::dynamics::TransientResult;
use fem_model::heatmap::HeatMap;
use fem_model::output::csv_bytes;
use fem_model::plot::{LineFigure, PALETTE, Series};
use fem_model::plugin::{Probe, ProbeReport};
use fem_model::{Instance, Model, ModelError};

use crate::profile::Chain;

/// Evaluates r(x) = u(x) − f(x) of a follicle model for any displacement vector, by the same
/// cubic Hermite interpolation as [`crate::profile::FollicleResult`].
#[derive(Debug, Clone, PartialEq)]
pub struct FollicleProbe {
    whisker: ChainDofs,
    wall: ChainDofs,
    /// Depth of the ring sinus, in m.
    pub x_rs: f64,
    /// Landmarks (name, depth in m).
    pub landmarks: Vec<(String, f64)>,
}

/// A beam chain's node positions (m) and the equation indices of its Uy and Rz DOFs; in a
/// Space model also of Uz and Ry, with (sin ψ, cos ψ) of the follicle's `direction`.
#[derive(Debug, Clone, PartialEq)]
struct ChainDofs {
    x: Vec<f64>,
    uy: Vec<usize>,
    rz: Vec<usize>,
    space: Option<(Vec<usize>, Vec<usize>, f64, f64)>,
}

impl ChainDofs {
    fn deflection(&self, u: &[f64], x: f64) -> Option<f64> {
        let (deflection, slope) = match &self.space {
            None => (self.uy.iter().map(|&i| u[i]).collect(), self.rz.iter().map(|&i| u[i]).collect()),
            // As the static result: the component along (0, cos ψ, sin ψ).
            Some((uz, ry, s, c)) => (
                self.uy.iter().zip(uz).map(|(&i, &j)| u[i] * c + u[j] * s).collect(),
                self.rz.iter().zip(ry).map(|(&i, &j)| u[i] * c - u[j] * s).collect(),
            ),
        };
        Chain { x: self.x.clone(), u: deflection, theta: slope }.deflection(x)
    }
}

impl FollicleProbe {
    /// The probe of `model` at `instance` (needs a `follicle` section).
    pub fn try_new(model: &Model, instance: &Instance) -> Result<Self, ModelError> {
        let def = crate::sections::follicle(model).ok_or_else(|| ModelError::Invalid {
            path: model.path().into(),
            location: "follicle".into(),
            message: "the model has no `follicle` section, so r(x, t) is not defined; add one naming the whisker \
                      and wall nodes"
                .into(),
        })?;
        let map = model.dof_map();
        let chain = |nodes: &[fem_core::NodeId], what: &str| -> Result<ChainDofs, ModelError> {
            let index = |n: fem_core::NodeId, kind| {
                map.index(Dof::new(n, kind)).ok_or_else(|| ModelError::Invalid {
                    path: model.path().into(),
                    location: format!("follicle field {what}"),
                    message: format!(
                        "node \"{}\" has no {kind} DOF (no beam connects it); list only nodes of a beam chain",
                        model.node_names()[n.0]
                    ),
                })
            };
            let x: Vec<f64> = nodes.iter().map(|n| instance.node_x[n.0]).collect();
            if x.windows(2).any(|w| w[1] <= w[0]) {
                return Err(ModelError::Invalid {
                    path: model.path().into(),
                    location: format!("follicle field {what}"),
                    message: "the nodes must be listed base first, with strictly increasing x".into(),
                });
            }
            let indices = |kind| nodes.iter().map(|&n| index(n, kind)).collect::<Result<Vec<_>, _>>();
            let space = match crate::profile::follicle_direction(model, 0, &instance.parameters) {
                Some(psi) => Some((indices(DofKind::Uz)?, indices(DofKind::Ry)?, psi.sin(), psi.cos())),
                None => None,
            };
            Ok(ChainDofs { x, uy: indices(DofKind::Uy)?, rz: indices(DofKind::Rz)?, space })
        };
        let (x_rs, landmarks) =
            crate::sections::follicle_depths(model, 0, &instance.parameters).expect("follicle present");
        Ok(Self { whisker: chain(&def.whisker, "whisker")?, wall: chain(&def.wall, "wall")?, x_rs, landmarks })
    }

    /// Depth range [base, entrance] of the whisker chain, in m.
    pub fn span(&self) -> (f64, f64) {
        (self.whisker.x[0], *self.whisker.x.last().expect("two nodes"))
    }

    /// r(x) in m for displacements `u` (full numbering); `None` outside both chains.
    pub fn r(&self, u: &[f64], x: f64) -> Option<f64> {
        Some(self.whisker.deflection(u, x)? - self.wall.deflection(u, x)?)
    }
}

fn r_rs_figure(model: &Model, result: &TransientResult, r: &[f64], r_static: Option<f64>, x_rs: f64) -> LineFigure {
    // At most ~2000 points: more only makes a thick line jagged in the PNG.
    let picked = thin(result.t.len(), 2000);
    let t_ms: Vec<f64> = picked.iter().map(|&k| result.t[k] * 1e3).collect();
    let mut series = vec![Series {
        label: format!("r(RS, t), x = {:.2} mm", x_rs * 1e3),
        x: t_ms.clone(),
        y: picked.iter().map(|&k| r[k] * 1e6).collect(),
        color: PALETTE[0],
        width: 2,
    }];
    if let Some(s) = r_static {
        series.push(Series {
            label: format!("static solution ({:+.3} µm)", s * 1e6),
            x: vec![t_ms[0], *t_ms.last().expect("non-empty")],
            y: vec![s * 1e6; 2],
            color: PALETTE[3],
            width: 1,
        });
    }
    LineFigure {
        title: format!("{}: relative displacement at the ring sinus", model.name),
        x_label: "time t (ms)".into(),
        y_label: "r at RS (µm)".into(),
        series,
        markers: vec![],
        zero_line: true,
    }
}

fn r_xt(model: &Model, result: &TransientResult, probe: &FollicleProbe) -> (HeatMap, Vec<u8>) {
    let (x0, x1) = probe.span();
    let depths: Vec<f64> =
        (0..HEATMAP_DEPTHS).map(|j| x0 + (x1 - x0) * j as f64 / (HEATMAP_DEPTHS - 1) as f64).collect();
    let picked = frames(result.t.len());
    let z: Vec<Vec<f64>> = picked
        .iter()
        .map(|&k| depths.iter().map(|&x| probe.r(&result.u[k], x).unwrap_or(f64::NAN)).collect())
        .collect();
    let csv = csv_bytes(
        &["t_s", "x_m", "r_m"],
        picked.iter().zip(&z).flat_map(|(&k, col)| depths.iter().zip(col).map(move |(&x, &r)| vec![result.t[k], x, r])),
    );
    let map = HeatMap {
        title: format!("{}: r(x, t) = u − f", model.name),
        x_label: "time t (ms)".into(),
        y_label: "depth from follicle base x (mm)".into(),
        z_label: "r (µm)".into(),
        x: picked.iter().map(|&k| result.t[k] * 1e3).collect(),
        y: depths.iter().map(|x| x * 1e3).collect(),
        z: z.iter().map(|c| c.iter().map(|v| v * 1e6).collect()).collect(),
        feasible: Vec::new(),
        log_x: false,
        log_y: false,
    };
    (map, csv)
}

/// Frames of the r(x, t) animation (at most), its size in pixels and the delay per frame
/// (hundredths of a second: 40 frames in 6 s).
const GIF_FRAMES: usize = 40;
const GIF_SIZE: (u32, u32) = (640, 400);
const GIF_DELAY_CS: u16 = 15;

/// r(x) at about [`GIF_FRAMES`] evenly spaced times, on one r axis for the whole run, as an
/// animated GIF (`r_xt.gif`).
fn r_xt_gif(model: &Model, result: &TransientResult, probe: &FollicleProbe) -> Result<Vec<u8>, String> {
    let (x0, x1) = probe.span();
    let depths: Vec<f64> =
        (0..HEATMAP_DEPTHS).map(|j| x0 + (x1 - x0) * j as f64 / (HEATMAP_DEPTHS - 1) as f64).collect();
    let picked = thin(result.t.len(), GIF_FRAMES);
    let curves: Vec<Vec<f64>> = picked
        .iter()
        .map(|&k| depths.iter().map(|&x| probe.r(&result.u[k], x).unwrap_or(0.0) * 1e6).collect())
        .collect();
    let (lo, hi) = curves.iter().flatten().fold((0.0_f64, 0.0_f64), |(a, b), &v| (a.min(v), b.max(v)));
    let xs: Vec<f64> = depths.iter().map(|x| x * 1e3).collect();
    let frames: Vec<LineFigure> = picked
        .iter()
        .zip(&curves)
        .map(|(&k, r)| LineFigure {
            title: format!("{}: r(x) at t = {:.3} ms", model.name, result.t[k] * 1e3),
            x_label: "depth from follicle base x (mm)".into(),
            y_label: "r (µm)".into(),
            series: vec![
                Series { label: String::new(), x: xs.clone(), y: r.clone(), color: PALETTE[0], width: 3 },
                // Zero-width, unlabelled: holds the r axis at the run's range in every frame.
                Series { label: String::new(), x: vec![xs[0], xs[0]], y: vec![lo, hi], color: PALETTE[0], width: 0 },
            ],
            markers: probe.landmarks.iter().map(|(n, x)| (n.clone(), x * 1e3)).collect(),
            zero_line: true,
        })
        .collect();
    fem_model::plot::animated_gif(&frames, GIF_SIZE, GIF_DELAY_CS)
}

/// Frames of the r(x, t) heat map (at most), and depths per frame.
const HEATMAP_FRAMES: usize = 400;
const HEATMAP_DEPTHS: usize = 101;

/// Evenly spaced frame indices, at most `HEATMAP_FRAMES`, always including the last.
/// Evenly spaced frames when a stride divides the run into at least a quarter of the allowed
/// frames (so that `r_xt.csv` has one Δt throughout); otherwise `thin` (even but for the last).
fn frames(n: usize) -> Vec<usize> {
    let steps = n.saturating_sub(1);
    let even = (1..=steps).find(|&d| steps.is_multiple_of(d) && steps / d < HEATMAP_FRAMES);
    match even {
        Some(d) if steps / d + 1 >= HEATMAP_FRAMES / 4 => (0..=steps).step_by(d).collect(),
        _ => thin(n, HEATMAP_FRAMES),
    }
}

impl Probe for FollicleProbe {
    fn name(&self) -> &str {
        "r_rs"
    }

    fn unit(&self) -> &str {
        "m"
    }

    fn value(&self, u: &[f64]) -> f64 {
        self.r(u, self.x_rs).unwrap_or(f64::NAN)
    }

    fn report(&self, model: &Model, result: &TransientResult, r: &[f64], r_static: f64) -> ProbeReport {
        use std::fmt::Write as _;
        let (k_peak, peak) =
            r.iter().enumerate().fold((0, 0.0_f64), |m, (k, v)| if v.abs() > m.1.abs() { (k, *v) } else { m });
        let mut text = String::new();
        let _ = writeln!(
            text,
            "\nr at the RS (µm): final {:+.4}, peak {:+.4} at t = {:.3} ms",
            r[r.len() - 1] * 1e6,
            peak * 1e6,
            result.t[k_peak] * 1e3
        );
        let _ = writeln!(text, "static solution (follicle solve, held values): r = {:+.4} µm", r_static * 1e6);
        let (map, csv) = r_xt(model, result, self);
        let mut files = vec![("r_xt.csv".into(), csv)];
        match r_xt_gif(model, result, self) {
            Ok(gif) => files.push(("r_xt.gif".into(), gif)),
            Err(e) => {
                let _ = writeln!(text, "r_xt.gif not drawn: {e}");
            }
        }
        ProbeReport {
            text,
            files,
            lines: vec![("r_rs".into(), r_rs_figure(model, result, r, Some(r_static), self.x_rs))],
            maps: vec![("r_xt".into(), map)],
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn heat_map_frames_are_evenly_spaced_when_possible() {
        // 5000 steps: stride 20 gives 251 frames, one Δt throughout (once 386 frames with Δt
        // 0.08 to 0.13 ms).
        let f = frames(5001);
        assert_eq!((f.len(), f[0], *f.last().unwrap()), (251, 0, 5000));
        assert!(f.windows(2).all(|w| w[1] - w[0] == 20));
        // A prime step count has no even stride with enough frames: thin, last frame kept.
        // (4999 is prime.)
        let g = frames(5000);
        assert!(g.len() > 100 && g.len() <= HEATMAP_FRAMES + 1 && *g.last().unwrap() == 4999);
        assert_eq!(frames(11), (0..11).collect::<Vec<_>>());
    }
}
