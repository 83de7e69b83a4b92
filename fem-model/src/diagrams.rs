//! Figures of frame models (`dimension: Plane` or `Space`): the deflected shape over the
//! undeformed one, drawn with each member's shape functions plus the particular solution of its
//! load (so it is exact between the nodes for a uniform member), and for Plane models the
//! internal-force diagrams N, V, M drawn across every member. Space models are shown in an
//! isometric projection (y up). Drawing uses the house style of [`crate::plot`]; lengths get SI
//! prefixes chosen from the values, and both axes have the same scale.

use plotters::prelude::*;
use plotters::style::RGBColor;

use crate::model::{AnyElement, Model, Solution};
use crate::plot::{FONT, Figure, GRID, PALETTE, tick_label};
use crate::results::{MemberForces, all_member_forces};
use crate::spec::Dimension;
use crate::units::{format_si, scale_for_all};

/// Stations per member in the figures (the diagrams are polynomials of degree ≤ 4: 41 points
/// draw them smoothly).
const FIGURE_STATIONS: usize = 41;

/// Stations per member in the deflected shape.
const SHAPE_STATIONS: usize = 17;

/// Grey of the undeformed structure.
pub(crate) const UNDEFORMED: RGBColor = RGBColor(150, 150, 150);

/// One polyline of a panel, in display units.
#[derive(Debug, Clone)]
pub struct Polyline {
    /// Legend text (empty: none).
    pub label: String,
    /// Points (horizontal, vertical), in display units.
    pub points: Vec<(f64, f64)>,
    /// Colour.
    pub color: RGBColor,
    /// Width in pixels.
    pub width: u32,
}

/// One plot of a [`FrameFigure`]: polylines on equally scaled axes.
#[derive(Debug, Clone)]
pub struct Panel {
    /// Caption above the panel.
    pub title: String,
    /// Horizontal axis label with unit.
    pub x_label: String,
    /// Vertical axis label with unit.
    pub y_label: String,
    /// The lines.
    pub lines: Vec<Polyline>,
    /// Text labels at points (display units).
    pub notes: Vec<(String, (f64, f64))>,
}

/// A figure of one or more [`Panel`]s stacked vertically, each with equal axis scales.
#[derive(Debug, Clone)]
pub struct FrameFigure {
    /// The panels, top to bottom.
    pub panels: Vec<Panel>,
}

impl FrameFigure {
    /// A good size in pixels: 960 wide, 600 high per panel for one, 420 per panel for more.
    pub fn size(&self) -> (u32, u32) {
        match self.panels.len() {
            0 | 1 => (960, 600),
            n => (960, 420 * n as u32),
        }
    }
}

/// Ranges with 8 % padding around the points, widened so that a unit has the same length on
/// both axes in a plot of `w` × `h` pixels.
fn equal_ranges(points: impl Iterator<Item = (f64, f64)>, w: f64, h: f64) -> ((f64, f64), (f64, f64)) {
    let (mut x0, mut x1, mut y0, mut y1) = (f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY);
    for (x, y) in points.filter(|p| p.0.is_finite() && p.1.is_finite()) {
        (x0, x1, y0, y1) = (x0.min(x), x1.max(x), y0.min(y), y1.max(y));
    }
    if !x0.is_finite() {
        return ((0.0, 1.0), (0.0, 1.0));
    }
    let span = (x1 - x0).max(y1 - y0).max(1e-300);
    let pad = 0.08 * span;
    let (mut dx, mut dy) = (x1 - x0 + 2.0 * pad, y1 - y0 + 2.0 * pad);
    let (cx, cy) = ((x0 + x1) / 2.0, (y0 + y1) / 2.0);
    // Units per pixel equal on both axes.
    if dx / w > dy / h {
        dy = dx / w * h;
    } else {
        dx = dy / h * w;
    }
    ((cx - dx / 2.0, cx + dx / 2.0), (cy - dy / 2.0, cy + dy / 2.0))
}

impl Figure for FrameFigure {
    fn draw<DB: DrawingBackend>(
        &self,
        root: DrawingArea<DB, plotters::coord::Shift>,
    ) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
        root.fill(&WHITE)?;
        let areas = root.split_evenly((self.panels.len().max(1), 1));
        for (panel, area) in self.panels.iter().zip(&areas) {
            let (w, h) = area.dim_in_pixel();
            // Caption (~34 px), margins (2 × 12), label areas (44 below, 72 left).
            let (pw, ph) = ((f64::from(w) - 24.0 - 72.0).max(10.0), (f64::from(h) - 24.0 - 44.0 - 34.0).max(10.0));
            let points = panel.lines.iter().flat_map(|l| l.points.iter().copied());
            let ((x0, x1), (y0, y1)) = equal_ranges(points, pw, ph);
            let mut chart = ChartBuilder::on(area)
                .caption(&panel.title, (FONT, 20))
                .margin(12)
                .x_label_area_size(44)
                .y_label_area_size(72)
                .build_cartesian_2d(x0..x1, y0..y1)?;
            chart
                .configure_mesh()
                .x_desc(&panel.x_label)
                .y_desc(&panel.y_label)
                .axis_desc_style((FONT, 16))
                .label_style((FONT, 14))
                .x_label_formatter(&tick_label)
                .y_label_formatter(&tick_label)
                .bold_line_style(GRID)
                .light_line_style(TRANSPARENT)
                .draw()?;
            for line in &panel.lines {
                let color = line.color;
                let drawn =
                    chart.draw_series(LineSeries::new(line.points.iter().copied(), color.stroke_width(line.width)))?;
                if !line.label.is_empty() {
                    drawn
                        .label(line.label.clone())
                        .legend(move |(x, y)| PathElement::new([(x, y), (x + 20, y)], color.stroke_width(3)));
                }
            }
            let style = (FONT, 14).into_font().color(&RGBColor(40, 40, 40));
            for (text, at) in &panel.notes {
                chart.draw_series(std::iter::once(Text::new(text.clone(), *at, style.clone())))?;
            }
            if panel.lines.iter().any(|l| !l.label.is_empty()) {
                chart
                    .configure_series_labels()
                    .position(SeriesLabelPosition::UpperRight)
                    .background_style(WHITE.mix(0.85))
                    .border_style(RGBColor(180, 180, 180))
                    .label_font((FONT, 14))
                    .draw()?;
            }
        }
        root.present()?;
        Ok(())
    }
}

/// The view of a model's dimension: Plane shows (x, y); Space an isometric projection with y
/// up (azimuth 45° about y, elevation 30°), so x points right and down, z left and down.
fn project(dimension: Dimension, p: [f64; 3]) -> (f64, f64) {
    match dimension {
        Dimension::Space => {
            let (s, c) = (std::f64::consts::FRAC_1_SQRT_2, 0.5);
            let el = 3f64.sqrt() / 2.0;
            (s * (p[0] - p[2]), el * p[1] - c * s * (p[0] + p[2]))
        }
        _ => (p[0], p[1]),
    }
}

/// 1, 2 or 5 × 10ⁿ, the largest not above `v` (> 0).
fn nice_below(v: f64) -> f64 {
    let p = 10f64.powf(v.log10().floor());
    [5.0, 2.0, 1.0].into_iter().map(|m| m * p).find(|&c| c <= v).unwrap_or(p)
}

/// The straight segments of the elements that are not frame members but join two nodes at
/// different places (bars, axial springs and dashpots): (from, to) node positions and their
/// displacements, in m.
fn links(model: &Model, solution: &Solution) -> Vec<[[f64; 3]; 4]> {
    let map = model.dof_map();
    let d = &solution.solution.displacements;
    let inst = &solution.instance;
    let disp = |n: fem_core::NodeId| -> [f64; 3] {
        let kinds = [fem_core::DofKind::Ux, fem_core::DofKind::Uy, fem_core::DofKind::Uz];
        kinds.map(|k| map.index(fem_core::Dof::new(n, k)).map_or(0.0, |i| d[i]))
    };
    inst.elements
        .iter()
        .filter_map(|e| match e {
            AnyElement::Link(_) => {
                let dofs = fem_core::Element::dofs(e);
                let (a, b) = (dofs[0].node, dofs[dofs.len() / 2].node);
                let (pa, pb) = (inst.position(a), inst.position(b));
                (pa != pb).then(|| [pa, pb, disp(a), disp(b)])
            }
            _ => None,
        })
        .collect()
}

/// The deflected shape of a Plane or Space model over its undeformed shape, displacements
/// magnified by a round factor so that the largest is about a tenth of the model's size.
pub fn frame_deflected_shape(model: &Model, solution: &Solution) -> FrameFigure {
    let dim = model.dimension();
    // Fewer stations than the diagrams: the SVG's whole-pixel coordinates make a nearly straight
    // line drawn through many close points look jagged.
    let members = all_member_forces(model, solution, SHAPE_STATIONS);
    let links = links(model, solution);
    let positions =
        members.iter().flat_map(|m| m.position.iter().copied()).chain(links.iter().flat_map(|l| [l[0], l[1]]));
    let (mut lo, mut hi) = ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]);
    for p in positions {
        for k in 0..3 {
            (lo[k], hi[k]) = (lo[k].min(p[k]), hi[k].max(p[k]));
        }
    }
    let size = (0..3).map(|k| hi[k] - lo[k]).filter(|v| v.is_finite()).fold(0.0, f64::max);
    let largest = members
        .iter()
        .flat_map(|m| m.displacement.iter())
        .chain(links.iter().flat_map(|l| [&l[2], &l[3]]))
        .map(|u| u.iter().map(|c| c * c).sum::<f64>().sqrt())
        .fold(0.0, f64::max);
    let factor = if largest > 0.0 && size > 0.0 { nice_below(0.1 * size / largest) } else { 1.0 };
    // A pole touches the deflected shape only at true scale.
    let factor = if model.contacts().is_empty() { factor } else { 1.0 };
    let (lf, unit) = scale_for_all([size], "m");
    let view = |p: [f64; 3], u: [f64; 3]| {
        let (x, y) = project(dim, std::array::from_fn(|k| p[k] + factor * u[k]));
        (x / lf, y / lf)
    };
    let mut lines = Vec::new();
    let zero = [0.0; 3];
    for m in &members {
        let undeformed = m.position.iter().map(|&p| view(p, zero)).collect();
        let deformed = m.position.iter().zip(&m.displacement).map(|(&p, &u)| view(p, u)).collect();
        lines.push(Polyline { label: String::new(), points: undeformed, color: UNDEFORMED, width: 1 });
        lines.push(Polyline { label: String::new(), points: deformed, color: PALETTE[0], width: 3 });
    }
    for l in &links {
        lines.push(Polyline {
            label: String::new(),
            points: vec![view(l[0], zero), view(l[1], zero)],
            color: UNDEFORMED,
            width: 1,
        });
        lines.push(Polyline {
            label: String::new(),
            points: vec![view(l[0], l[2]), view(l[1], l[3])],
            color: PALETTE[2],
            width: 2,
        });
    }
    for (k, (centre, radius)) in crate::contacts::poles(model, solution).into_iter().enumerate() {
        let points = crate::contacts::circle(centre, radius.max(0.005 * size)).map(|p| view(p, zero)).collect();
        let label = if k == 0 { "pole (deflected position)".into() } else { String::new() };
        lines.push(Polyline { label, points, color: PALETTE[1], width: 2 });
    }
    if let Some(first) = lines.iter_mut().find(|l| l.color == UNDEFORMED) {
        first.label = "undeformed".into();
    }
    if let Some(first) = lines.iter_mut().find(|l| l.color == PALETTE[0]) {
        first.label = "deflected (beams)".into();
    }
    if let Some(first) = lines.iter_mut().find(|l| l.color == PALETTE[2]) {
        first.label = "deflected (bars, springs)".into();
    }
    let notes = if dim == Dimension::Space { triad(&mut lines, 0.1 * size / lf) } else { Vec::new() };
    let (x_label, y_label) = match dim {
        Dimension::Space => (
            format!("isometric view (y up, azimuth 45°, elevation 30°), projected length ({unit})"),
            format!("projected length ({unit})"),
        ),
        _ => (format!("x ({unit})"), format!("y ({unit})")),
    };
    FrameFigure {
        panels: vec![Panel {
            title: format!(
                "{}: deflected shape, displacements × {} (largest {})",
                model.name,
                tick_label(&factor),
                format_si(largest, "m", 3)
            ),
            x_label,
            y_label,
            lines,
            notes,
        }],
    }
}

/// Adds an isometric axis triad of arms `length` (display units) above the top left of `lines`;
/// returns the labels of its arms.
fn triad(lines: &mut Vec<Polyline>, length: f64) -> Vec<(String, (f64, f64))> {
    let (x0, y1) = lines
        .iter()
        .flat_map(|l| l.points.iter())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |a, p| (a.0.min(p.0), a.1.max(p.1)));
    let origin = (x0, y1 + 0.5 * length);
    let mut notes = Vec::new();
    for (k, name) in ["x", "y", "z"].iter().enumerate() {
        let mut e = [0.0; 3];
        e[k] = length;
        let (dx, dy) = project(Dimension::Space, e);
        let tip = (origin.0 + dx, origin.1 + dy);
        lines.push(Polyline { label: String::new(), points: vec![origin, tip], color: PALETTE[6], width: 2 });
        notes.push((name.to_string(), tip));
    }
    notes
}

/// One diagram of [`internal_force_diagrams`]: its name, unit and the values of a member.
type Quantity = (&'static str, &'static str, fn(&MemberForces) -> &Vec<f64>, RGBColor);

/// The N, V and M diagrams of a Plane model: each value drawn across its member, on the local
/// +y side when positive (local y is the member's axis turned 90° counter-clockwise), scaled so
/// that the largest is a sixth of the model's size; the extreme values are written at their
/// stations. None for Line and Space models, or a Plane model without frame members.
pub fn internal_force_diagrams(model: &Model, solution: &Solution) -> Option<FrameFigure> {
    internal_force_diagrams_of(model, &figure_member_forces(model, solution))
}

/// The section forces [`internal_force_diagrams`] draws (at its stations), for a caller that
/// adjusts them first (after a nonlinear solve: [`crate::nonlinear::chord_member_forces_into`]).
pub fn figure_member_forces(model: &Model, solution: &Solution) -> Vec<MemberForces> {
    if model.dimension() != Dimension::Plane {
        return Vec::new();
    }
    all_member_forces(model, solution, FIGURE_STATIONS)
}

/// [`internal_force_diagrams`] of the section forces `members` (from [`figure_member_forces`]).
pub fn internal_force_diagrams_of(model: &Model, members: &[MemberForces]) -> Option<FrameFigure> {
    if model.dimension() != Dimension::Plane || members.is_empty() {
        return None;
    }
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    for p in members.iter().flat_map(|m| m.position.iter()) {
        for k in 0..2 {
            (lo[k], hi[k]) = (lo[k].min(p[k]), hi[k].max(p[k]));
        }
    }
    let size = (hi[0] - lo[0]).max(hi[1] - lo[1]);
    let (lf, unit) = scale_for_all([size], "m");
    let quantities: [Quantity; 3] = [
        ("axial force N", "N", |m| &m.axial, PALETTE[2]),
        ("shear force V", "N", |m| &m.shear, PALETTE[1]),
        ("bending moment M", "N m", |m| &m.moment, PALETTE[3]),
    ];
    let panels = quantities.iter().map(|q| diagram_panel(&model.name, members, *q, size, (lf, &unit))).collect();
    Some(FrameFigure { panels })
}

/// One panel of [`internal_force_diagrams`]: `quantity` drawn across every member of a frame of
/// `size` (m), lengths shown divided by `lf` in `unit`.
fn diagram_panel(
    model: &str,
    members: &[MemberForces],
    (name, q_unit, get, color): Quantity,
    size: f64,
    (lf, unit): (f64, &str),
) -> Panel {
    let largest = members.iter().flat_map(|m| get(m).iter()).fold(0.0_f64, |a, v| a.max(v.abs()));
    let scale = if largest > 0.0 { size / 6.0 / largest } else { 0.0 };
    let mut lines = Vec::new();
    let mut notes = Vec::new();
    for m in members {
        let (pa, pb) = (m.position[0], m.position[m.position.len() - 1]);
        // Local y in the plane: the member's direction turned +90°.
        let (dx, dy) = ((pb[0] - pa[0]) / m.length, (pb[1] - pa[1]) / m.length);
        let normal = (-dy, dx);
        let values = get(m);
        let at = |k: usize| {
            let p = m.position[k];
            let v = values[k] * scale;
            ((p[0] + v * normal.0) / lf, (p[1] + v * normal.1) / lf)
        };
        let base: Vec<_> = m.position.iter().map(|p| (p[0] / lf, p[1] / lf)).collect();
        lines.push(Polyline { label: String::new(), points: base.clone(), color: UNDEFORMED, width: 2 });
        let mut outline = vec![base[0]];
        outline.extend((0..values.len()).map(at));
        outline.push(base[base.len() - 1]);
        // Hatching every fourth station, as on hand-drawn diagrams.
        for k in (0..values.len()).step_by(4) {
            let points = vec![base[k], at(k)];
            lines.push(Polyline { label: String::new(), points, color: lighter(color), width: 1 });
        }
        lines.push(Polyline { label: String::new(), points: outline, color, width: 2 });
        let (k, _) =
            values.iter().enumerate().fold((0, 0.0_f64), |b, (k, v)| if v.abs() > b.1 { (k, v.abs()) } else { b });
        if largest > 0.0 && values[k].abs() >= 0.05 * largest {
            notes.push((format_si(values[k], q_unit, 3), at(k)));
        }
    }
    Panel {
        title: format!(
            "{model}: {name} ({q_unit}), largest |{}| = {}, positive on the member's local +y side",
            name.chars().last().unwrap_or(' '),
            format_si(largest, q_unit, 3).trim_start_matches('+')
        ),
        x_label: format!("x ({unit})"),
        y_label: format!("y ({unit})"),
        lines,
        notes,
    }
}

/// `c` halfway to white (the hatching of a diagram).
fn lighter(c: RGBColor) -> RGBColor {
    let mix = |v: u8| ((u16::from(v) + 255) / 2) as u8;
    RGBColor(mix(c.0), mix(c.1), mix(c.2))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ranges_have_equal_scales_and_factors_are_round() {
        let ((x0, x1), (y0, y1)) = equal_ranges([(0.0, 0.0), (6.0, 4.0)].into_iter(), 800.0, 400.0);
        assert!(((x1 - x0) / 800.0 - (y1 - y0) / 400.0).abs() < 1e-12);
        assert!(x0 < 0.0 && x1 > 6.0 && y0 < 0.0 && y1 > 4.0);
        assert_eq!(nice_below(370.0), 200.0);
        assert_eq!(nice_below(0.06), 0.05);
        assert_eq!(nice_below(1.0), 1.0);
    }

    /// A loaded Plane cantilever draws both figures with their titles and no NaN; a Space model
    /// has no N/V/M figure (not asked for) but its projected shape.
    #[test]
    fn frame_figures_render() {
        let text = |dim: &str, extra: &str| {
            format!(
                "Model(schema_version: 1, name: \"c\", dimension: {dim},
                 nodes: [Node(name: \"a\", x: 0), Node(name: \"b\", x: 1, y: 0.5)],
                 elements: [Beam(name: \"b\", from: \"a\", to: \"b\", youngs_modulus: 2e11{extra},
                            section: General(area: 1e-3, second_moment_of_area: 1e-6{}))],
                 constraints: [{}], loads: [Distributed(element: \"b\", from: (0, -1e3, 0))])",
                if dim == "Space" { ", torsion_constant: 2e-6" } else { "" },
                ["Ux", "Uy", "Uz", "Rx", "Ry", "Rz"]
                    .iter()
                    .take(if dim == "Space" { 6 } else { 2 })
                    .chain(if dim == "Space" { [].iter() } else { ["Rz"].iter() })
                    .map(|k| format!("Fix(node: \"a\", dof: {k}),"))
                    .collect::<String>()
            )
        };
        let model = Model::from_ron(&text("Plane", ""), "c.ron").unwrap();
        let sol = model.solve(&[], crate::BcMethod::Elimination).unwrap();
        let shape = frame_deflected_shape(&model, &sol).svg((960, 600)).unwrap();
        assert!(shape.contains("deflected shape, displacements ×") && !shape.contains("NaN"));
        let diagrams = internal_force_diagrams(&model, &sol).unwrap();
        assert_eq!(diagrams.panels.len(), 3);
        let svg = diagrams.svg(diagrams.size()).unwrap();
        for t in ["axial force N", "shear force V", "bending moment M"] {
            assert!(svg.contains(t), "{t}");
        }
        assert!(!svg.contains("NaN"));
        let model = Model::from_ron(&text("Space", ", poissons_ratio: 0.3"), "c.ron").unwrap();
        let sol = model.solve(&[], crate::BcMethod::Elimination).unwrap();
        assert!(internal_force_diagrams(&model, &sol).is_none());
        let shape = frame_deflected_shape(&model, &sol).svg((960, 600)).unwrap();
        assert!(shape.contains("isometric view") && !shape.contains("NaN"));
    }
}
