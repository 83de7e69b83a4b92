//! Figures of a follicle in a `dimension: Space` model (new with issue #11, item 6): r(x) as
//! the vector it is, its component along the follicle's `direction` ψ and the one across it.

use fem_model::Model;
use fem_model::plot::{LineFigure, PALETTE, Series};

use crate::profile::FollicleResult;

/// r(x) along and across the plane of deflection (µm against depth in mm, landmarks marked);
/// None for a Line or Plane follicle, whose r has no across component.
pub fn transverse_figure(model: &Model, f: &FollicleResult) -> Option<LineFigure> {
    let t = f.transverse.as_ref()?;
    let mm: Vec<f64> = f.profile.x.iter().map(|x| x * 1e3).collect();
    let um = |v: &[f64]| v.iter().map(|r| r * 1e6).collect::<Vec<_>>();
    let name = if f.name.is_empty() { String::new() } else { format!(" ({})", f.name) };
    Some(LineFigure {
        title: format!(
            "{}{name}: r(x) along and across ψ = {:.1}°; at the RS |r| = {:.3} µm at {:+.1}°",
            model.name,
            t.direction.to_degrees(),
            t.r_rs_magnitude * 1e6,
            t.r_rs_angle.to_degrees()
        ),
        x_label: "depth from follicle base x (mm)".into(),
        y_label: "r (µm)".into(),
        series: vec![
            Series {
                label: format!("along ψ; r(RS) = {:+.3} µm", f.r_rs * 1e6),
                x: mm.clone(),
                y: um(&f.profile.r),
                color: PALETTE[0],
                width: 3,
            },
            Series {
                label: format!("across ψ (out of the plane); r(RS) = {:+.3} µm", t.r_rs_across * 1e6),
                x: mm,
                y: um(&t.r_across),
                color: PALETTE[3],
                width: 3,
            },
        ],
        markers: f.landmarks.iter().map(|(n, x)| (n.clone(), x * 1e3)).collect(),
        zero_line: true,
    })
}
