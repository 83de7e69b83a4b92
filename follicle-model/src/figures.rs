//! Study figures (SVG and PNG): r in µm against depth in mm with the follicle landmarks marked,
//! legends outside the plot (one swatch per entry), and log colour scales where the paper uses
//! them. A landmark that the study moves is drawn at each curve's (or panel's) own depth.
//!
//! - [`FigureSpec::Bands`]: shaded bands of r(x), one panel per value (Fig 5);
//! - [`FigureSpec::Profiles`]: all profiles, coloured by a variable or by shape (Figs 6A, 6B,
//!   7E, 7F, 8A);
//! - [`FigureSpec::ShapeMap`]: the (x, y) grid marked by shape (Fig 6C), each axis log or linear
//!   as its values are spaced, lengths in mm or µm;
//! - [`FigureSpec::Response`]: r and the relative change of a spring force on two y-axes (Fig 8B);
//! - [`FigureSpec::PushResponse`]: r against an object's push with the linear prediction
//!   ([`crate::push_figure`]).

use std::path::Path;

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::RGBColor;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use fem_model::ModelError;
use fem_model::plot::{FONT, Figure, GRID, PALETTE, ValueAxis, tick_label};
use fem_model::study::OutputKind;

use crate::profile::Shape;
use crate::study::FollicleStudy;
use crate::study_spec::{ColoringSpec, FigureSpec};
use crate::{Study, StudyResults};

type PointResult = fem_model::study::PointResult<crate::Follicle>;

const GRAY: RGBColor = RGBColor(175, 175, 175);
const LABEL_GRAY: RGBColor = RGBColor(80, 80, 80);
/// The paper's Fig 9A colour of C shapes made feasible by the relaxed bound.
const DARK_GRAY: RGBColor = RGBColor(90, 90, 90);
/// The paper's colours: C black, S1 orange, S2 blue.
const SHAPE_COLORS: [(Shape, RGBColor); 3] = [(Shape::C, PALETTE[6]), (Shape::S1, PALETTE[1]), (Shape::S2, PALETTE[0])];

fn shape_color(s: Shape) -> RGBColor {
    SHAPE_COLORS.iter().find(|(t, _)| *t == s).map_or(PALETTE[4], |(_, c)| *c)
}

/// Checks a figure's references against the study; the message says how to fix it.
pub fn validate(study: &Study, ext: &FollicleStudy, fig: &FigureSpec) -> Result<(), String> {
    let var = |name: &str| -> Result<(), String> {
        study.variable(name).map(|_| ()).ok_or_else(|| {
            let known: Vec<_> = study.variables.iter().map(|v| v.name.as_str()).collect();
            format!("`{name}` is not a grid variable; the study varies: {}", known.join(", "))
        })
    };
    match fig {
        FigureSpec::Bands { band_over, panel_by, color_by, .. } => {
            var(band_over)?;
            var(panel_by)?;
            var(color_by)
        }
        FigureSpec::Profiles { coloring: ColoringSpec::LogScale(v) | ColoringSpec::Balance(v), .. } => {
            var(v)?;
            if study.points.iter().any(|p| p.vars[study.variable(v).expect("checked")] <= 0.0) {
                return Err(format!("`{v}` takes non-positive values, which a log colour scale cannot show"));
            }
            Ok(())
        }
        FigureSpec::Profiles { coloring: ColoringSpec::ShapeExamples, .. } => Ok(()),
        FigureSpec::Profiles { coloring: ColoringSpec::FeasibleByShape | ColoringSpec::RelaxedByShape, .. } => {
            if ext.rules.is_empty() && study.bounds.is_empty() {
                Err("colouring by feasibility needs `feasible` rules in the study".into())
            } else {
                Ok(())
            }
        }
        FigureSpec::ShapeMap { x, y, .. } => {
            var(x)?;
            var(y)
        }
        FigureSpec::PushResponse { .. } => crate::push_figure::validate(study, ext, fig),
        FigureSpec::Response { x, r, force, .. } => {
            var(x)?;
            if ext.r_output(r).is_none() {
                return Err(format!("`{r}` is not an `R` output of the study"));
            }
            match study.output(force).map(|j| &study.outputs[j].kind) {
                Some(OutputKind::SpringForce(_)) => Ok(()),
                _ => Err(format!("`{force}` is not a `SpringForce` output of the study")),
            }
        }
    }
}

/// The file stem of a figure.
pub fn file_stem(fig: &FigureSpec) -> &str {
    match fig {
        FigureSpec::Bands { file, .. }
        | FigureSpec::Profiles { file, .. }
        | FigureSpec::ShapeMap { file, .. }
        | FigureSpec::Response { file, .. }
        | FigureSpec::PushResponse { file, .. } => file,
    }
}

pub use fem_model::plot::{log_ticks, sci};

/// Orange (low) to blue (high), like the paper's Figs 5, 7 and 8; `t` in [0, 1].
pub fn ramp(t: f64) -> RGBColor {
    let t = t.clamp(0.0, 1.0);
    // Through a dark purple so that the middle of the ramp stays distinct from both ends.
    let stops = [(230.0, 159.0, 0.0), (150.0, 60.0, 120.0), (0.0, 114.0, 178.0)];
    let (a, b, s) = if t < 0.5 { (stops[0], stops[1], t * 2.0) } else { (stops[1], stops[2], t * 2.0 - 1.0) };
    let mix = |x: f64, y: f64| (x + (y - x) * s).round() as u8;
    RGBColor(mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
}

/// Band colours for up to four values (Okabe–Ito orange, reddish purple, bluish green, blue):
/// distinct hues, every pair at least 53 apart in CIELAB (ΔE76), where the former ramp put two
/// of four bands 29 apart. More values fall back to the ordered [`ramp`].
pub const BAND_COLORS: [RGBColor; 4] = [PALETTE[1], PALETTE[4], PALETTE[2], PALETTE[0]];

/// Dash pattern (dash, gap in px; 0: solid) of the edges of band `k`, so that overlapping bands
/// are told apart by their outlines as well as their colours.
const BAND_DASHES: [(u32, u32); 4] = [(0, 0), (10, 5), (3, 4), (16, 5)];

/// The colour of band value `k` of `n` (ascending), see [`BAND_COLORS`].
fn band_color(k: usize, n: usize) -> RGBColor {
    if n <= BAND_COLORS.len() { BAND_COLORS[k] } else { ramp(k as f64 / (n - 1) as f64) }
}

/// Fill opacity of the bands: low, so that where two overlap both stay visible.
const BAND_ALPHA: f64 = 0.18;

fn log_t(v: f64, lo: f64, hi: f64) -> f64 {
    if hi > lo { (v.log10() - lo.log10()) / (hi.log10() - lo.log10()) } else { 0.5 }
}

fn min_max(v: impl Iterator<Item = f64>) -> (f64, f64) {
    v.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| (a.min(x), b.max(x)))
}

fn padded((lo, hi): (f64, f64), pad: f64) -> (f64, f64) {
    let span = if hi > lo { hi - lo } else { hi.abs().max(1.0) };
    (lo - pad * span, hi + pad * span)
}

/// Distinct values of a variable, in first-seen order.
fn distinct(results: &StudyResults<'_>, var: usize) -> Vec<f64> {
    let mut out: Vec<f64> = Vec::new();
    for p in &results.points {
        if !out.contains(&p.vars[var]) {
            out.push(p.vars[var]);
        }
    }
    out
}

type DrawResult<DB> = Result<(), DrawingAreaErrorKind<<DB as DrawingBackend>::ErrorType>>;

/// A curve in display units (mm, µm).
#[derive(Clone)]
struct Curve {
    points: Vec<(f64, f64)>,
    /// Depths (mm) of the landmarks that move over the study, at this curve's point: marked on
    /// the curve, since no one dashed line is right for every curve.
    marks: Vec<f64>,
    color: RGBColor,
    width: u32,
    alpha: f64,
}

/// A shaded band in display units: (x, lower, upper).
#[derive(Clone)]
struct Band {
    x: Vec<f64>,
    lower: Vec<f64>,
    upper: Vec<f64>,
    color: RGBColor,
    /// Edge dash pattern (dash, gap) in px; (0, 0) solid.
    dash: (u32, u32),
}

/// One r(x) panel.
#[derive(Clone)]
struct ProfilePanel {
    title: String,
    bands: Vec<Band>,
    curves: Vec<Curve>,
    legend: Vec<(String, RGBColor)>,
    y_range: (f64, f64),
}

/// A landmark as drawn on a panel: its name and the distinct depths (mm, ascending) it takes at
/// the panel's points (one unless the study moves it).
#[derive(Clone, Debug, PartialEq)]
struct Landmark {
    name: String,
    at: Vec<f64>,
}

struct Frame {
    landmarks: Vec<Landmark>,
    x_range: (f64, f64),
    /// Whether the panel's curves mark moving landmarks themselves (○ at each curve's depth).
    per_curve: bool,
}

/// The landmarks (name, depth in mm) at point `p`: the model's landmark expressions evaluated
/// with the point's parameter values, so that a study that moves one (x_cs, x_hb, …) gets its
/// depth at that point; the base model's depths if the evaluation fails.
fn landmarks_at(study: &Study, p: &PointResult) -> Vec<(String, f64)> {
    let overrides: Vec<(usize, f64)> = study.varied_params.iter().copied().zip(p.params.iter().copied()).collect();
    let at = study
        .model
        .evaluate(&overrides)
        .ok()
        .and_then(|values| crate::sections::follicle_depths(&study.model, 0, &values).map(|d| d.1));
    at.unwrap_or_else(|| study.ext().landmarks.clone()).into_iter().map(|(n, x)| (n, x * 1e3)).collect()
}

/// The landmarks over `points`, each with the distinct depths it takes there (equal to 1e-9 mm:
/// one depth).
fn landmarks_over<'p>(study: &Study, points: impl IntoIterator<Item = &'p PointResult>) -> Vec<Landmark> {
    let mut out: Vec<Landmark> = Vec::new();
    for p in points {
        for (k, (name, x)) in landmarks_at(study, p).into_iter().enumerate() {
            if out.len() <= k {
                out.push(Landmark { name, at: Vec::new() });
            }
            let at = &mut out[k].at;
            if !at.iter().any(|a| (a - x).abs() < 1e-9) {
                at.push(x);
            }
        }
    }
    for l in &mut out {
        l.at.sort_by(f64::total_cmp);
    }
    out
}

/// The depths (mm) of the landmarks that move over `frame`, at point `p`.
fn moving_marks(study: &Study, frame: &Frame, p: &PointResult) -> Vec<f64> {
    let moving: Vec<&str> = frame.landmarks.iter().filter(|l| l.at.len() > 1).map(|l| l.name.as_str()).collect();
    if moving.is_empty() {
        return Vec::new();
    }
    landmarks_at(study, p).into_iter().filter(|(n, _)| moving.contains(&n.as_str())).map(|(_, x)| x).collect()
}

/// r at depth `x` on a sampled curve (linear between samples).
fn r_on(points: &[(f64, f64)], x: f64) -> Option<f64> {
    let k = points.windows(2).position(|w| w[0].0 <= x && x <= w[1].0)?;
    let (a, b) = (points[k], points[k + 1]);
    Some(if b.0 > a.0 { a.1 + (b.1 - a.1) * (x - a.0) / (b.0 - a.0) } else { a.1 })
}

/// The label of a landmark: its name, or for one that moves its name, its range and how the
/// depth at each curve is shown.
fn landmark_label(l: &Landmark, per_curve: bool) -> String {
    match l.at.as_slice() {
        [_] => l.name.clone(),
        at => {
            let (a, b) = (tick_label(&at[0]), tick_label(&at[at.len() - 1]));
            let how = if per_curve { ", ○ on each curve" } else { ", shaded" };
            format!("{}: {a}–{b} mm{how}", l.name)
        }
    }
}

fn draw_profile_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    panel: &ProfilePanel,
    frame: &Frame,
    font: u32,
) -> DrawResult<DB> {
    let (x0, x1) = frame.x_range;
    let (y0, y1) = panel.y_range;
    let mut builder = ChartBuilder::on(area);
    if !panel.title.is_empty() {
        builder.caption(&panel.title, (FONT, font + 3));
    }
    let mut chart = builder
        .margin(10)
        .margin_right(24)
        .x_label_area_size(font * 3)
        .y_label_area_size(font * 4 + 10)
        .build_cartesian_2d(x0..x1, y0..y1)?;
    chart
        .configure_mesh()
        .x_desc("depth from follicle base x (mm)")
        .y_desc("r (µm)")
        .axis_desc_style((FONT, font))
        .label_style((FONT, font - 2))
        .x_label_formatter(&tick_label)
        .y_label_formatter(&tick_label)
        .bold_line_style(GRID)
        .light_line_style(TRANSPARENT)
        .draw()?;
    chart.draw_series(LineSeries::new([(x0, 0.0), (x1, 0.0)], BLACK.mix(0.6).stroke_width(1)))?;
    let dash = RGBColor(120, 120, 120).stroke_width(1);
    for (i, l) in frame.landmarks.iter().enumerate() {
        let (first, last_x) = (l.at[0], l.at[l.at.len() - 1]);
        if l.at.len() > 1 {
            // A moving landmark: the span it covers, shaded, between dashed lines at its ends.
            chart.draw_series(std::iter::once(Rectangle::new(
                [(first, y0), (last_x, y1)],
                RGBColor(120, 120, 120).mix(0.12).filled(),
            )))?;
        }
        for x in [first, last_x].into_iter().take(if l.at.len() > 1 { 2 } else { 1 }) {
            chart.draw_series(DashedLineSeries::new([(x, y0), (x, y1)], 6, 5, dash))?;
        }
        // Labels just right of the line, alternating heights so that close landmarks never collide;
        // the entrance label sits left of its line (it is at the right edge).
        let last = i + 1 == frame.landmarks.len() && (x1 - first) < 0.08 * (x1 - x0);
        let y_text = y1 - (y1 - y0) * (0.03 + 0.08 * (i % 2) as f64);
        let style = (FONT, font - 2).into_font().color(&LABEL_GRAY);
        let style = if last { style.pos(Pos::new(HPos::Right, VPos::Top)) } else { style };
        let dx = (x1 - x0) * 0.008;
        chart.draw_series(std::iter::once(Text::new(
            landmark_label(l, frame.per_curve),
            (if last { first - dx } else { last_x + dx }, y_text),
            style,
        )))?;
    }
    for b in &panel.bands {
        let mut poly: Vec<(f64, f64)> = b.x.iter().copied().zip(b.upper.iter().copied()).collect();
        poly.extend(b.x.iter().copied().zip(b.lower.iter().copied()).rev());
        chart.draw_series(std::iter::once(Polygon::new(poly, b.color.mix(BAND_ALPHA).filled())))?;
        for edge in [&b.lower, &b.upper] {
            let line = b.x.iter().copied().zip(edge.iter().copied());
            let style = b.color.stroke_width(2);
            match b.dash {
                (0, _) => chart.draw_series(LineSeries::new(line, style))?,
                (d, g) => chart.draw_series(DashedLineSeries::new(line, d, g, style))?,
            };
        }
    }
    for c in &panel.curves {
        chart.draw_series(LineSeries::new(c.points.iter().copied(), c.color.mix(c.alpha).stroke_width(c.width)))?;
    }
    // Each curve's own depth of every moving landmark, as a hollow circle on the curve.
    for c in &panel.curves {
        let at = c.marks.iter().filter_map(|&x| r_on(&c.points, x).map(|r| (x, r)));
        chart.draw_series(at.map(|p| Circle::new(p, 4, c.color.stroke_width(2))))?;
    }
    Ok(())
}

/// Height in pixels of a legend row block for `items` in an area `width` wide.
fn legend_height(items: &[(String, RGBColor)], width: u32, font: u32) -> u32 {
    if items.is_empty() {
        return 0;
    }
    let rows = legend_layout(items, width, font).iter().map(|p| p.1).max().unwrap_or(0) + 1;
    rows * (font + 12) + 8
}

/// (x, row) of each legend item, flowing left to right and wrapping. Text width is estimated at
/// 0.6 em per character (DejaVu Sans averages about 0.55 em).
fn legend_layout(items: &[(String, RGBColor)], width: u32, font: u32) -> Vec<(u32, u32)> {
    let (mut x, mut row) = (20u32, 0u32);
    let mut out = Vec::new();
    for (label, _) in items {
        let w = 40 + (label.chars().count() as f64 * 0.6 * font as f64) as u32 + 24;
        if x + w > width && x > 20 {
            x = 20;
            row += 1;
        }
        out.push((x, row));
        x += w;
    }
    out
}

/// How a legend item shows its series: a line, a dashed line, or the marker the plot uses (so
/// that no entry shows a bar and a glyph for one thing).
#[derive(Clone, Copy, Debug, PartialEq)]
enum Swatch {
    Line,
    Dashed,
    Cross,
    Dot,
}

/// [`legend_height`] for items with swatches.
fn legend_height_of(items: &[(String, RGBColor, Swatch)], width: u32, font: u32) -> u32 {
    let plain: Vec<(String, RGBColor)> = items.iter().map(|i| (i.0.clone(), i.1)).collect();
    legend_height(&plain, width, font)
}

/// Draws `title` and the legend above the plot (as tall as the legend's rows, so that the
/// legend covers no data) and returns the area left for the plot.
fn titled<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    title: String,
    legend: &[(String, RGBColor, Swatch)],
) -> Result<DrawingArea<DB, Shift>, DrawingAreaErrorKind<DB::ErrorType>> {
    let (w, _) = root.dim_in_pixel();
    let (head, body) = root.split_vertically(44 + legend_height_of(legend, w, 17));
    head.draw(&Text::new(title, (20, 10), (FONT, 21).into_font()))?;
    let (_, legend_area) = head.split_vertically(40);
    draw_legend(&legend_area, legend, 17)?;
    Ok(body)
}

/// Draws legend items, each with its one swatch, in rows across the top of `area`, outside
/// the plot so that they never cover data.
fn draw_legend<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    items: &[(String, RGBColor, Swatch)],
    font: u32,
) -> DrawResult<DB> {
    let width = area.dim_in_pixel().0;
    let plain: Vec<(String, RGBColor)> = items.iter().map(|i| (i.0.clone(), i.1)).collect();
    for ((label, color, swatch), (x, row)) in items.iter().zip(legend_layout(&plain, width, font)) {
        let y = (row * (font + 12) + 6) as i32;
        let (x, h) = (x as i32, font as i32);
        let mid = y + h / 2;
        match swatch {
            Swatch::Line => area.draw(&PathElement::new([(x, mid), (x + 30, mid)], color.stroke_width(3)))?,
            Swatch::Dashed => {
                for k in [0, 12, 24] {
                    area.draw(&PathElement::new([(x + k, mid), (x + k + 7, mid)], color.stroke_width(3)))?;
                }
            }
            Swatch::Cross => area.draw(&Cross::new((x + 15, mid), 4, color.stroke_width(1)))?,
            Swatch::Dot => area.draw(&Circle::new((x + 15, mid), 4, color.filled()))?,
        }
        area.draw(&Text::new(label.clone(), (x + 38, y), (FONT, font).into_font()))?;
    }
    Ok(())
}

/// The reader's name of an `R` output: `r at the RS` for the depth parameter `x_rs`, otherwise
/// `r at <depth>`; the internal output name only when nothing better is known.
pub(crate) fn r_label(study: &Study, name: &str) -> String {
    use crate::study::Depth;
    let Some(depth) = study.ext().r_outputs.iter().find(|(_, n, _)| n == name).map(|o| o.2) else {
        return name.to_string();
    };
    match depth {
        Depth::Param(i) => {
            let p = study.model.parameters().names().get(i).cloned().unwrap_or_default();
            match p.strip_prefix("x_") {
                Some(site) => format!("r at the {}", site.to_uppercase()),
                None => format!("r at {p}"),
            }
        }
        Depth::Metres(x) => format!("r at x = {} mm", tick_label(&(x * 1e3))),
        Depth::Fraction(f) => format!("r at {} of the whisker", tick_label(&f)),
    }
}

/// A title row, a legend block and the panel (and a colour bar on the right, if any).
fn draw_single_panel<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    panel: &ProfilePanel,
    frame: &Frame,
    colorbar: Option<(String, (f64, f64))>,
) -> DrawResult<DB> {
    let font = 18;
    let (w, _) = root.dim_in_pixel();
    let (head, body) = root.split_vertically(40 + legend_height(&panel.legend, w, font - 1));
    head.draw(&Text::new(panel.title.clone(), (20, 10), (FONT, font + 4).into_font()))?;
    let (_, legend) = head.split_vertically(40);
    let items: Vec<(String, RGBColor, Swatch)> =
        panel.legend.iter().map(|(l, c)| (l.clone(), *c, Swatch::Line)).collect();
    draw_legend(&legend, &items, font - 1)?;
    let untitled = ProfilePanel { title: String::new(), legend: Vec::new(), ..panel.clone() };
    if let Some((label, range)) = colorbar {
        let (main, bar) = body.split_horizontally(w - 140);
        draw_profile_panel(&main, &untitled, frame, font)?;
        draw_colorbar(&bar, &label, range, font)
    } else {
        draw_profile_panel(&body, &untitled, frame, font)
    }
}

/// A vertical log colour bar for `label` over [lo, hi].
fn draw_colorbar<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    label: &str,
    (lo, hi): (f64, f64),
    font: u32,
) -> DrawResult<DB> {
    // Drawn in log10 space, with ticks placed by hand: a one-decade log axis would otherwise
    // carry labels at its two ends only.
    let (a, b) = (lo.log10(), hi.log10());
    let ticks = log_ticks(lo, hi);
    let mut chart = ChartBuilder::on(area)
        .margin_top(20)
        .margin_bottom(70)
        .margin_right(10)
        .y_label_area_size(font * 2)
        // x < 0 holds the tick labels, the bar is 0 ≤ x ≤ 1.
        .build_cartesian_2d(-2.2f64..1f64, a..b)?;
    chart
        .configure_mesh()
        .disable_x_axis()
        .disable_y_axis()
        .disable_mesh()
        .y_desc(label)
        .y_labels(0)
        .axis_desc_style((FONT, font))
        .draw()?;
    let n = 100;
    chart.draw_series((0..n).map(|k| {
        let y0 = a + (b - a) * k as f64 / n as f64;
        let y1 = a + (b - a) * (k + 1) as f64 / n as f64;
        Rectangle::new([(0.0, y0), (1.0, y1)], ramp((k as f64 + 0.5) / n as f64).filled())
    }))?;
    let style = (FONT, font - 2).into_font().color(&BLACK).pos(Pos::new(HPos::Right, VPos::Center));
    for t in ticks {
        let y = t.log10();
        chart.draw_series(std::iter::once(PathElement::new([(-0.2, y), (0.0, y)], BLACK.stroke_width(1))))?;
        chart.draw_series(std::iter::once(Text::new(sci(t), (-0.3, y), style.clone())))?;
    }
    Ok(())
}

/// Profiles for plotting, thinned to every `stride`-th sample (r(x) is a smooth cubic between
/// nodes, so 101 samples draw it faithfully and keep large figures fast).
fn curve_points(p: &PointResult, stride: usize) -> Vec<(f64, f64)> {
    let n = p.ext.x.len();
    let mut idx: Vec<usize> = (0..n).step_by(stride).collect();
    if idx.last() != Some(&(n - 1)) {
        idx.push(n - 1);
    }
    idx.into_iter().map(|i| (p.ext.x[i] * 1e3, p.ext.r[i] * 1e6)).collect()
}

fn force_label(study: &Study, output: usize) -> String {
    match &study.outputs[output].kind {
        OutputKind::SpringForce(element) => study.model.elements()[*element].name.clone(),
        _ => study.outputs[output].name.clone(),
    }
}

/// The axis of grid variable `var` over the study's points: (axis, display factor, label).
/// The scale follows the spacing of the values ([`fem_model::plot::log_spaced`]); lengths are
/// linear and shown in mm or µm, other units as they are (stiffnesses in N/m).
fn var_axis(study: &Study, var: usize, r: &StudyResults<'_>, pad: f64) -> (ValueAxis, f64, String) {
    let v = &study.variables[var];
    let values: Vec<f64> = r.points.iter().map(|p| p.vars[var]).collect();
    let length = v.unit == "m";
    let (factor, unit) =
        if length { fem_model::units::scale_for_all(values.iter().copied(), "m") } else { (1.0, v.unit.clone()) };
    let shown: Vec<f64> = values.iter().map(|x| x / factor).collect();
    let axis = ValueAxis::over(&shown, length, pad);
    let label = if unit == "-" || unit.is_empty() { v.name.clone() } else { format!("{} ({unit})", v.name) };
    (axis, factor, label)
}

/// "name = value unit" for a legend or panel title: lengths in mm ("x_cs = 0.2 mm"), other
/// values as "10⁴ N/m".
fn var_value(study: &Study, var: usize, value: f64) -> String {
    let v = &study.variables[var];
    match v.unit.as_str() {
        "m" => format!("{} = {} mm", v.name, tick_label(&(value * 1e3))),
        "-" | "" => format!("{} = {}", v.name, sci(value)),
        unit => format!("{} = {} {unit}", v.name, sci(value)),
    }
}

fn var_label(study: &Study, var: usize) -> String {
    let v = &study.variables[var];
    if v.unit == "-" || v.unit.is_empty() { v.name.clone() } else { format!("{} ({})", v.name, v.unit) }
}

/// The typical point of each shape class: the one whose r(RS) is nearest the class median.
pub fn typical_points(results: &StudyResults<'_>) -> Vec<(Shape, usize)> {
    let mut out = Vec::new();
    for (shape, _) in SHAPE_COLORS {
        let mut idx: Vec<usize> = (0..results.points.len()).filter(|&i| results.points[i].ext.shape == shape).collect();
        if idx.is_empty() {
            continue;
        }
        idx.sort_by(|&a, &b| results.points[a].ext.r_rs.total_cmp(&results.points[b].ext.r_rs));
        out.push((shape, idx[idx.len() / 2]));
    }
    out
}

struct Drawing<'a, 'r> {
    results: &'a StudyResults<'r>,
    fig: &'a FigureSpec,
}

impl Drawing<'_, '_> {
    fn size(&self) -> (u32, u32) {
        match self.fig {
            FigureSpec::Bands { panel_by, .. } => {
                let n = distinct(self.results, self.results.study.variable(panel_by).expect("validated")).len();
                (1100, 120 + 330 * n as u32)
            }
            FigureSpec::Profiles { .. } => (1100, 680),
            FigureSpec::ShapeMap { .. } => (860, 760),
            FigureSpec::Response { .. } => (1000, 640),
            FigureSpec::PushResponse { .. } => (1000, 640),
        }
    }
}

impl Figure for Drawing<'_, '_> {
    fn draw<DB: DrawingBackend>(&self, root: DrawingArea<DB, Shift>) -> DrawResult<DB> {
        if let FigureSpec::PushResponse { .. } = self.fig {
            return crate::push_figure::figure(self.results, self.fig).draw(root);
        }
        root.fill(&WHITE)?;
        let r = self.results;
        let study = r.study;
        let frame = Frame {
            landmarks: landmarks_over(study, &r.points),
            x_range: padded(
                min_max(r.points.iter().flat_map(|p| [p.ext.x[0] * 1e3, p.ext.x[p.ext.x.len() - 1] * 1e3])),
                0.0,
            ),
            per_curve: true,
        };
        // A profile of point `p` as drawn: every `stride`-th sample, with its moving landmarks.
        let curve = |p: &PointResult, stride: usize, color: RGBColor, width: u32, alpha: f64| Curve {
            points: curve_points(p, stride),
            marks: moving_marks(study, &frame, p),
            color,
            width,
            alpha,
        };
        let title =
            |t: &str| if t.is_empty() { study.description.clone() } else { format!("{}: {t}", study.description) };
        match self.fig {
            FigureSpec::Bands { band_over, panel_by, color_by, .. } => {
                let (vb, vp, vc) = (
                    study.variable(band_over).expect("validated"),
                    study.variable(panel_by).expect("validated"),
                    study.variable(color_by).expect("validated"),
                );
                let panels = distinct(r, vp);
                let colors = distinct(r, vc);
                let (head, body) = root.split_vertically(84);
                let (blo, bhi) = min_max(distinct(r, vb).into_iter());
                head.draw(&Text::new(
                    format!(
                        "{}: each band spans {} = {} … {} {}",
                        study.description,
                        study.variables[vb].name,
                        sci(blo),
                        sci(bhi),
                        study.variables[vb].unit
                    ),
                    (20, 14),
                    (FONT, 22).into_font(),
                ))?;
                // The colour legend in its own row, so that it never covers a band: each swatch
                // is the band as drawn (its fill and its dashed edges).
                let mut sorted = colors.clone();
                sorted.sort_by(f64::total_cmp);
                let style_of = |cv: f64| {
                    let k = sorted.iter().position(|v| *v == cv).unwrap_or(0);
                    (band_color(k, sorted.len()), BAND_DASHES[k % BAND_DASHES.len()])
                };
                let mut x = 24;
                for &cv in &sorted {
                    let (color, (dash, gap)) = style_of(cv);
                    head.draw(&Rectangle::new([(x, 52), (x + 36, 66)], color.mix(BAND_ALPHA).filled()))?;
                    for y in [52, 66] {
                        let (d, g) = if dash == 0 { (36, 0) } else { (dash as i32, gap as i32) };
                        let mut a = x;
                        while a < x + 36 {
                            head.draw(&PathElement::new([(a, y), ((a + d).min(x + 36), y)], color.stroke_width(2)))?;
                            a += d + g;
                        }
                    }
                    let text = var_value(study, vc, cv);
                    head.draw(&Text::new(text, (x + 44, 50), (FONT, 17).into_font()))?;
                    x += 240;
                }
                let areas = body.split_evenly((panels.len(), 1));
                let mut built = Vec::new();
                for &pv in &panels {
                    let mut bands = Vec::new();
                    for &cv in &colors {
                        let members: Vec<_> =
                            r.points.iter().filter(|p| p.vars[vp] == pv && p.vars[vc] == cv).collect();
                        let Some(first) = members.first() else { continue };
                        let n = first.ext.x.len();
                        let x: Vec<f64> = (0..n).step_by(5).map(|i| first.ext.x[i] * 1e3).collect();
                        let fold = |i: usize| min_max(members.iter().map(|p| p.ext.r[i] * 1e6));
                        let ext: Vec<(f64, f64)> = (0..n).step_by(5).map(fold).collect();
                        bands.push(Band {
                            x,
                            lower: ext.iter().map(|e| e.0).collect(),
                            upper: ext.iter().map(|e| e.1).collect(),
                            color: style_of(cv).0,
                            dash: style_of(cv).1,
                        });
                    }
                    built.push(bands);
                }
                // One y-range for all panels, so that their band widths compare at a glance.
                let y_range = padded(
                    min_max(built.iter().flatten().flat_map(|b| b.lower.iter().chain(&b.upper).copied()).chain([0.0])),
                    0.1,
                );
                for (k, (bands, pv)) in built.into_iter().zip(&panels).enumerate() {
                    let panel = ProfilePanel {
                        title: var_value(study, vp, *pv),
                        bands,
                        curves: Vec::new(),
                        legend: Vec::new(),
                        y_range,
                    };
                    // The landmarks at this panel's points: a landmark moved by the panel variable
                    // gets its own depth in each panel, one moved within a panel its span.
                    let frame = Frame {
                        landmarks: landmarks_over(study, r.points.iter().filter(|p| p.vars[vp] == *pv)),
                        per_curve: false,
                        ..frame
                    };
                    draw_profile_panel(&areas[k], &panel, &frame, 17)?;
                }
            }
            FigureSpec::Profiles { coloring, title: t, .. } => {
                let stride = if r.points.len() > 50 { 5 } else { 1 };
                let mut curves = Vec::new();
                let mut legend = Vec::new();
                let mut colorbar = None;
                match coloring {
                    ColoringSpec::LogScale(v) => {
                        let j = study.variable(v).expect("validated");
                        let (lo, hi) = min_max(r.points.iter().map(|p| p.vars[j]));
                        for p in &r.points {
                            curves.push(curve(p, stride, ramp(log_t(p.vars[j], lo, hi)), 2, 1.0));
                        }
                        colorbar = Some((var_label(study, j), (lo, hi)));
                    }
                    ColoringSpec::Balance(v) => {
                        let j = study.variable(v).expect("validated");
                        // Imbalance max(ρ, 1/ρ) ≥ 1: ρ and 1/ρ get one colour, like the paper's Fig 7F.
                        let imbalance = |p: &PointResult| p.vars[j].max(1.0 / p.vars[j]);
                        let hi = r.points.iter().map(imbalance).fold(1.0, f64::max);
                        let mut order: Vec<&PointResult> = r.points.iter().collect();
                        // Most unbalanced first, so that the balanced profiles stay on top.
                        order.sort_by(|a, b| imbalance(b).total_cmp(&imbalance(a)));
                        for p in order {
                            curves.push(curve(p, stride, ramp(log_t(imbalance(p), 1.0, hi)), 2, 1.0));
                        }
                        let name = &study.variables[j].name;
                        let inverse = name.split_once('/').map_or(format!("1/({name})"), |(a, b)| format!("{b}/{a}"));
                        colorbar = Some((format!("imbalance max({name}, {inverse})"), (1.0, hi)));
                    }
                    ColoringSpec::ShapeExamples => {
                        for p in &r.points {
                            curves.push(curve(p, stride, GRAY, 1, 0.5));
                        }
                        legend.push((format!("all {} profiles", r.points.len()), GRAY));
                        for (shape, i) in typical_points(r) {
                            let p = &r.points[i];
                            curves.push(curve(p, 5, shape_color(shape), 3, 1.0));
                            let at: Vec<String> =
                                p.vars.iter().enumerate().map(|(j, x)| var_value(study, j, *x)).collect();
                            legend.push((format!("typical {shape} ({})", at.join(", ")), shape_color(shape)));
                        }
                    }
                    ColoringSpec::FeasibleByShape | ColoringSpec::RelaxedByShape => {
                        let relaxed = matches!(coloring, ColoringSpec::RelaxedByShape);
                        let infeasible = r.points.iter().filter(|p| !p.feasible).count();
                        for p in r.points.iter().filter(|p| !p.feasible) {
                            curves.push(curve(p, stride, GRAY, 1, 0.5));
                        }
                        legend.push((format!("infeasible ({infeasible})"), GRAY));
                        let any_c = r.points.iter().any(|p| p.feasible && p.ext.shape == Shape::C);
                        if relaxed
                            && !any_c
                            && let Some((i, rs)) = crate::relaxed::nearest_c(r)
                        {
                            curves.push(curve(&r.points[i], 1, DARK_GRAY, 3, 1.0));
                            legend.push((format!("nearest C, infeasible (|r(RS)| = {:.1} µm)", rs * 1e6), DARK_GRAY));
                        }
                        for (shape, color) in SHAPE_COLORS {
                            let color = if relaxed && shape == Shape::C { DARK_GRAY } else { color };
                            let members: Vec<_> =
                                r.points.iter().filter(|p| p.feasible && p.ext.shape == shape).collect();
                            for p in &members {
                                curves.push(curve(p, stride, color, 1, 0.9));
                            }
                            legend.push((format!("feasible {shape} ({})", members.len()), color));
                        }
                    }
                }
                let y_range =
                    padded(min_max(curves.iter().flat_map(|c| c.points.iter().map(|p| p.1)).chain([0.0])), 0.12);
                let panel = ProfilePanel { title: title(t), bands: Vec::new(), curves, legend, y_range };
                draw_single_panel(&root, &panel, &frame, colorbar)?;
            }
            FigureSpec::ShapeMap { x, y, .. } => {
                let (jx, jy) = (study.variable(x).expect("validated"), study.variable(y).expect("validated"));
                let (ax, fx, lx) = var_axis(study, jx, r, 0.04);
                let (ay, fy, ly) = var_axis(study, jy, r, 0.04);
                let count = |feasible: bool, shape: Option<Shape>| {
                    r.points.iter().filter(|p| p.feasible == feasible && shape.is_none_or(|s| p.ext.shape == s)).count()
                };
                let mut legend = vec![(format!("infeasible ({})", count(false, None)), GRAY, Swatch::Cross)];
                for (shape, color) in SHAPE_COLORS {
                    legend.push((format!("feasible {shape} ({})", count(true, Some(shape))), color, Swatch::Dot));
                }
                // Title and legend above the plot, so that the legend covers no grid point.
                let body = titled(&root, format!("{}: the ({x}, {y}) grid", study.description), &legend)?;
                let mut chart = ChartBuilder::on(&body)
                    .margin(16)
                    .margin_right(30)
                    .x_label_area_size(56)
                    .y_label_area_size(80)
                    .build_cartesian_2d(ax, ay)?;
                chart
                    .configure_mesh()
                    .x_desc(lx)
                    .y_desc(ly)
                    .x_label_formatter(&|v| ax.label(*v))
                    .y_label_formatter(&|v| ay.label(*v))
                    .axis_desc_style((FONT, 18))
                    .label_style((FONT, 16))
                    .bold_line_style(GRID)
                    .light_line_style(TRANSPARENT)
                    .draw()?;
                chart.draw_series(
                    r.points
                        .iter()
                        .filter(|p| !p.feasible)
                        .map(|p| Cross::new((p.vars[jx] / fx, p.vars[jy] / fy), 4, GRAY.stroke_width(1))),
                )?;
                for (shape, color) in SHAPE_COLORS {
                    chart.draw_series(
                        r.points
                            .iter()
                            .filter(|p| p.feasible && p.ext.shape == shape)
                            .map(|p| Circle::new((p.vars[jx] / fx, p.vars[jy] / fy), 4, color.filled())),
                    )?;
                }
            }
            FigureSpec::Response { x, r: rname, force, .. } => {
                let jx = study.variable(x).expect("validated");
                let jr = study.output(rname).expect("validated");
                let jf = study.output(force).expect("validated");
                let (ax, fx, x_desc) = var_axis(study, jx, r, 0.0);
                // One curve per combination of the other grid variables, each sorted along x: a
                // single polyline through a multi-axis grid would zig-zag between the curves.
                let others: Vec<usize> = (0..study.variables.len()).filter(|&j| j != jx).collect();
                let mut groups: Vec<(Vec<f64>, Vec<&PointResult>)> = Vec::new();
                for p in &r.points {
                    let key: Vec<f64> = others.iter().map(|&j| p.vars[j]).collect();
                    match groups.iter_mut().find(|g| g.0 == key) {
                        Some(g) => g.1.push(p),
                        None => groups.push((key, vec![p])),
                    }
                }
                let multi = groups.len() > 1;
                let names: Vec<&str> = others.iter().map(|&j| study.variables[j].name.as_str()).collect();
                if let Some(w) = fem_model::plot::too_many_curves(file_stem(self.fig), x, &names, groups.len()) {
                    eprintln!("{w}");
                }
                let mut lines = Vec::new();
                for (k, (key, members)) in groups.iter_mut().enumerate() {
                    members.sort_by(|a, b| a.vars[jx].total_cmp(&b.vars[jx]));
                    let xs: Vec<f64> = members.iter().map(|p| p.vars[jx] / fx).collect();
                    let rs: Vec<f64> = members.iter().map(|p| p.outputs[jr] * 1e6).collect();
                    let f0 = members[0].outputs[jf];
                    let fs: Vec<f64> = members.iter().map(|p| 100.0 * p.outputs[jf] / f0).collect();
                    let label: Vec<String> =
                        others.iter().zip(key.iter()).map(|(&j, v)| var_value(study, j, *v)).collect();
                    let color = if multi { PALETTE[k % PALETTE.len()] } else { PALETTE[0] };
                    lines.push((xs, rs, fs, label.join(", "), color));
                }
                let yr = padded(min_max(lines.iter().flat_map(|l| l.1.iter().copied()).chain([0.0])), 0.08);
                let yf = padded(min_max(lines.iter().flat_map(|l| l.2.iter().copied())), 0.15);
                let fl = force_label(study, jf);
                let rl = r_label(study, rname);
                let mut legend: Vec<(String, RGBColor, Swatch)> = vec![
                    (format!("{rl}, left axis, solid"), if multi { BLACK } else { PALETTE[0] }, Swatch::Line),
                    (
                        format!("force {fl}·r relative to the first point, right axis, dashed"),
                        if multi { BLACK } else { PALETTE[3] },
                        Swatch::Dashed,
                    ),
                ];
                if multi {
                    legend.extend(lines.iter().map(|l| (l.3.clone(), l.4, Swatch::Line)));
                }
                let body = titled(&root, format!("{}: {rl} and the force {fl}·r", study.description), &legend)?;
                let mut chart = ChartBuilder::on(&body)
                    .margin(16)
                    .x_label_area_size(56)
                    .y_label_area_size(80)
                    .right_y_label_area_size(90)
                    .build_cartesian_2d(ax, yr.0..yr.1)?
                    .set_secondary_coord(ax, yf.0..yf.1);
                chart
                    .configure_mesh()
                    .x_desc(x_desc)
                    .y_desc(format!("{rl} (µm), solid"))
                    .x_label_formatter(&|v| ax.label(*v))
                    .y_label_formatter(&tick_label)
                    .axis_desc_style((FONT, 18))
                    .label_style((FONT, 16))
                    .bold_line_style(GRID)
                    .light_line_style(TRANSPARENT)
                    .draw()?;
                chart
                    .configure_secondary_axes()
                    .y_label_formatter(&tick_label)
                    .y_desc(format!("force {fl}·r (% of the first point), dashed"))
                    .axis_desc_style((FONT, 18))
                    .label_style((FONT, 16))
                    .draw()?;
                for (xs, rs, fs, _, color) in &lines {
                    let c1 = if multi { *color } else { PALETTE[3] };
                    chart.draw_series(LineSeries::new(
                        xs.iter().copied().zip(rs.iter().copied()),
                        color.stroke_width(3),
                    ))?;
                    chart.draw_secondary_series(DashedLineSeries::new(
                        xs.iter().copied().zip(fs.iter().copied()),
                        10,
                        6,
                        c1.stroke_width(3),
                    ))?;
                }
            }
            FigureSpec::PushResponse { .. } => unreachable!("drawn above"),
        }
        root.present()?;
        Ok(())
    }
}

/// Renders one figure of a study and writes `<dir>/<file>.svg` and `.png` atomically.
pub fn write(results: &StudyResults<'_>, fig: &FigureSpec, dir: &Path) -> Result<(), ModelError> {
    let d = Drawing { results, fig };
    d.write(&dir.join(file_stem(fig)), d.size())
}

/// Renders every follicle figure of a study into `dir`; returns the files written.
pub fn write_all(
    results: &StudyResults<'_>,
    ext: &FollicleStudy,
    dir: &Path,
) -> Result<Vec<std::path::PathBuf>, ModelError> {
    let mut files = Vec::new();
    for fig in &ext.figures {
        write(results, fig, dir)?;
        let stem = dir.join(file_stem(fig));
        files.push(stem.with_extension("svg"));
        files.push(stem.with_extension("png"));
    }
    Ok(files)
}
