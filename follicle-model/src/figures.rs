//! Study figures (SVG and PNG): r in µm against depth in mm with the follicle landmarks marked,
//! legends, and log colour scales where the paper uses them.
//!
//! - [`FigureSpec::Bands`]: shaded bands of r(x), one panel per value (Fig 5);
//! - [`FigureSpec::Profiles`]: all profiles, coloured by a variable or by shape (Figs 6A, 6B,
//!   7E, 7F, 8A);
//! - [`FigureSpec::ShapeMap`]: the (x, y) grid on log axes marked by shape (Fig 6C);
//! - [`FigureSpec::Response`]: r and the relative change of a spring force on two y-axes (Fig 8B).

use std::path::Path;

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::RGBColor;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use fem_model::ModelError;
use fem_model::plot::{FONT, Figure, GRID, PALETTE, tick_label};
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
        | FigureSpec::Response { file, .. } => file,
    }
}

/// A number as "10⁴" or "4.6×10⁴" (for log-scale ticks and legends).
pub fn sci(v: f64) -> String {
    if v == 0.0 || !v.is_finite() {
        return format!("{v}");
    }
    let e = v.abs().log10().floor() as i32;
    let m = v / 10f64.powi(e);
    let sup: String = e
        .to_string()
        .chars()
        .map(|c| match c {
            '-' => '⁻',
            '0' => '⁰',
            '1' => '¹',
            '2' => '²',
            '3' => '³',
            '4' => '⁴',
            '5' => '⁵',
            '6' => '⁶',
            '7' => '⁷',
            '8' => '⁸',
            _ => '⁹',
        })
        .collect();
    if (-2..2).contains(&e) {
        // Plain decimals for 0.01 … 99.9: three significant figures, trailing zeros dropped.
        let decimals = (2 - e).max(0) as usize;
        let t = format!("{v:.decimals$}");
        return if t.contains('.') { t.trim_end_matches('0').trim_end_matches('.').to_string() } else { t };
    }
    let m1 = (m * 10.0).round() / 10.0;
    if (m1 - 1.0).abs() < 1e-9 {
        format!("10{sup}")
    } else if (m1 - m1.round()).abs() < 1e-9 {
        format!("{}×10{sup}", m1.round())
    } else {
        format!("{m1:.1}×10{sup}")
    }
}

/// Orange (low) to blue (high), like the paper's Figs 5, 7 and 8; `t` in [0, 1].
pub fn ramp(t: f64) -> RGBColor {
    let t = t.clamp(0.0, 1.0);
    // Through a dark purple so that the middle of the ramp stays distinct from both ends.
    let stops = [(230.0, 159.0, 0.0), (150.0, 60.0, 120.0), (0.0, 114.0, 178.0)];
    let (a, b, s) = if t < 0.5 { (stops[0], stops[1], t * 2.0) } else { (stops[1], stops[2], t * 2.0 - 1.0) };
    let mix = |x: f64, y: f64| (x + (y - x) * s).round() as u8;
    RGBColor(mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
}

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

struct Frame<'a> {
    landmarks: &'a [(String, f64)],
    x_range: (f64, f64),
}

fn draw_profile_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    panel: &ProfilePanel,
    frame: &Frame<'_>,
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
    for (i, (label, x)) in frame.landmarks.iter().enumerate() {
        chart.draw_series(DashedLineSeries::new(
            [(*x, y0), (*x, y1)],
            6,
            5,
            RGBColor(120, 120, 120).stroke_width(1),
        ))?;
        // Labels just right of the line, alternating heights so that close landmarks never collide;
        // the entrance label sits left of its line (it is at the right edge).
        let last = i + 1 == frame.landmarks.len() && (x1 - x) < 0.08 * (x1 - x0);
        let y_text = y1 - (y1 - y0) * (0.03 + 0.08 * (i % 2) as f64);
        let style = (FONT, font - 2).into_font().color(&LABEL_GRAY);
        let style = if last { style.pos(Pos::new(HPos::Right, VPos::Top)) } else { style };
        let dx = (x1 - x0) * 0.008;
        chart.draw_series(std::iter::once(Text::new(
            label.clone(),
            (if last { *x - dx } else { *x + dx }, y_text),
            style,
        )))?;
    }
    for b in &panel.bands {
        let mut poly: Vec<(f64, f64)> = b.x.iter().copied().zip(b.upper.iter().copied()).collect();
        poly.extend(b.x.iter().copied().zip(b.lower.iter().copied()).rev());
        chart.draw_series(std::iter::once(Polygon::new(poly, b.color.mix(0.35).filled())))?;
        for edge in [&b.lower, &b.upper] {
            chart
                .draw_series(LineSeries::new(b.x.iter().copied().zip(edge.iter().copied()), b.color.stroke_width(2)))?;
        }
    }
    for c in &panel.curves {
        chart.draw_series(LineSeries::new(c.points.iter().copied(), c.color.mix(c.alpha).stroke_width(c.width)))?;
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

/// Draws legend items (colour swatch and text) in rows across the top of `area`, outside the
/// plot so that they never cover data.
fn draw_legend_rows<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    items: &[(String, RGBColor)],
    font: u32,
) -> DrawResult<DB> {
    let width = area.dim_in_pixel().0;
    for ((label, color), (x, row)) in items.iter().zip(legend_layout(items, width, font)) {
        let y = (row * (font + 12) + 6) as i32;
        let (x, h) = (x as i32, font as i32);
        area.draw(&Rectangle::new([(x, y + h / 4), (x + 30, y + 3 * h / 4)], color.filled()))?;
        area.draw(&Text::new(label.clone(), (x + 38, y), (FONT, font).into_font()))?;
    }
    Ok(())
}

/// How a legend item shows its series: a filled bar (bands, groups), a line, a dashed line, or
/// the marker the plot uses (so that no entry shows a bar and a glyph for one thing).
#[derive(Clone, Copy, Debug, PartialEq)]
enum Swatch {
    Bar,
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

/// Draws legend items with their swatches in rows across the top of `area` (see
/// [`draw_legend_rows`]).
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
            Swatch::Bar => area.draw(&Rectangle::new([(x, y + h / 4), (x + 30, y + 3 * h / 4)], color.filled()))?,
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

/// The reader's name of an `R` output: `r(RS)` for the depth parameter `x_rs`, otherwise
/// `r at <depth>`; the internal output name only when nothing better is known.
fn r_label(study: &Study, name: &str) -> String {
    use crate::study::Depth;
    let Some(depth) = study.ext().r_outputs.iter().find(|(_, n, _)| n == name).map(|o| o.2) else {
        return name.to_string();
    };
    match depth {
        Depth::Param(i) => {
            let p = study.model.parameters().names().get(i).cloned().unwrap_or_default();
            match p.strip_prefix("x_") {
                Some(site) => format!("r({})", site.to_uppercase()),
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
    frame: &Frame<'_>,
    colorbar: Option<(String, (f64, f64))>,
) -> DrawResult<DB> {
    let font = 18;
    let (w, _) = root.dim_in_pixel();
    let (head, body) = root.split_vertically(40 + legend_height(&panel.legend, w, font - 1));
    head.draw(&Text::new(panel.title.clone(), (20, 10), (FONT, font + 4).into_font()))?;
    let (_, legend) = head.split_vertically(40);
    draw_legend_rows(&legend, &panel.legend, font - 1)?;
    let untitled = ProfilePanel { title: String::new(), legend: Vec::new(), ..panel.clone() };
    if let Some((label, range)) = colorbar {
        let (main, bar) = body.split_horizontally(w - 140);
        draw_profile_panel(&main, &untitled, frame, font)?;
        draw_colorbar(&bar, &label, range, font)
    } else {
        draw_profile_panel(&body, &untitled, frame, font)
    }
}

/// Whether `v` is 1, 2 or 5 × 10ⁿ.
fn is_1_2_5(v: f64) -> bool {
    let m = v / 10f64.powi(v.log10().floor() as i32);
    [1.0, 2.0, 5.0, 10.0].iter().any(|t| (m - t).abs() < 1e-6)
}

/// "Nice" ticks on a log scale within [lo, hi]: 1, 2, 5 × 10ⁿ, or every 1..9 × 10ⁿ when that
/// gives fewer than three.
pub fn log_ticks(lo: f64, hi: f64) -> Vec<f64> {
    let pick = |mantissas: &[f64]| -> Vec<f64> {
        let (e0, e1) = (lo.log10().floor() as i32, hi.log10().ceil() as i32);
        let mut out = Vec::new();
        for e in e0..=e1 {
            for &m in mantissas {
                let v = m * 10f64.powi(e);
                if v >= lo * (1.0 - 1e-9) && v <= hi * (1.0 + 1e-9) {
                    out.push(v);
                }
            }
        }
        out
    };
    let ticks = pick(&[1.0, 2.0, 5.0]);
    if ticks.len() >= 3 { ticks } else { pick(&[1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0]) }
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
        }
    }
}

impl Figure for Drawing<'_, '_> {
    fn draw<DB: DrawingBackend>(&self, root: DrawingArea<DB, Shift>) -> DrawResult<DB> {
        root.fill(&WHITE)?;
        let r = self.results;
        let study = r.study;
        let frame = Frame {
            landmarks: &study.ext().landmarks.iter().map(|(n, x)| (n.clone(), x * 1e3)).collect::<Vec<_>>(),
            x_range: padded(
                min_max(r.points.iter().flat_map(|p| [p.ext.x[0] * 1e3, p.ext.x[p.ext.x.len() - 1] * 1e3])),
                0.0,
            ),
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
                let (clo, chi) = min_max(colors.iter().copied());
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
                // The colour legend in its own row, so that it never covers a band.
                let mut x = 24;
                for &cv in &colors {
                    let color = ramp(log_t(cv, clo, chi));
                    head.draw(&Rectangle::new([(x, 52), (x + 26, 66)], color.mix(0.6).filled()))?;
                    head.draw(&Rectangle::new([(x, 52), (x + 26, 66)], color.stroke_width(2)))?;
                    let text = format!("{} = {} {}", study.variables[vc].name, sci(cv), study.variables[vc].unit);
                    head.draw(&Text::new(text, (x + 34, 50), (FONT, 17).into_font()))?;
                    x += 230;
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
                            color: ramp(log_t(cv, clo, chi)),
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
                        title: format!("{} = {} {}", study.variables[vp].name, sci(*pv), study.variables[vp].unit),
                        bands,
                        curves: Vec::new(),
                        legend: Vec::new(),
                        y_range,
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
                            curves.push(Curve {
                                points: curve_points(p, stride),
                                color: ramp(log_t(p.vars[j], lo, hi)),
                                width: 2,
                                alpha: 1.0,
                            });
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
                            curves.push(Curve {
                                points: curve_points(p, stride),
                                color: ramp(log_t(imbalance(p), 1.0, hi)),
                                width: 2,
                                alpha: 1.0,
                            });
                        }
                        let name = &study.variables[j].name;
                        let inverse = name.split_once('/').map_or(format!("1/({name})"), |(a, b)| format!("{b}/{a}"));
                        colorbar = Some((format!("imbalance max({name}, {inverse})"), (1.0, hi)));
                    }
                    ColoringSpec::ShapeExamples => {
                        for p in &r.points {
                            curves.push(Curve { points: curve_points(p, stride), color: GRAY, width: 1, alpha: 0.5 });
                        }
                        legend.push((format!("all {} profiles", r.points.len()), GRAY));
                        for (shape, i) in typical_points(r) {
                            let p = &r.points[i];
                            curves.push(Curve {
                                points: curve_points(p, 5),
                                color: shape_color(shape),
                                width: 3,
                                alpha: 1.0,
                            });
                            let at: Vec<String> = study
                                .variables
                                .iter()
                                .zip(&p.vars)
                                .map(|(v, x)| format!("{} = {} {}", v.name, sci(*x), v.unit))
                                .collect();
                            legend.push((format!("typical {shape} ({})", at.join(", ")), shape_color(shape)));
                        }
                    }
                    ColoringSpec::FeasibleByShape | ColoringSpec::RelaxedByShape => {
                        let relaxed = matches!(coloring, ColoringSpec::RelaxedByShape);
                        let infeasible = r.points.iter().filter(|p| !p.feasible).count();
                        for p in r.points.iter().filter(|p| !p.feasible) {
                            curves.push(Curve { points: curve_points(p, stride), color: GRAY, width: 1, alpha: 0.5 });
                        }
                        legend.push((format!("infeasible ({infeasible})"), GRAY));
                        let any_c = r.points.iter().any(|p| p.feasible && p.ext.shape == Shape::C);
                        if relaxed
                            && !any_c
                            && let Some((i, rs)) = crate::relaxed::nearest_c(r)
                        {
                            curves.push(Curve {
                                points: curve_points(&r.points[i], 1),
                                color: DARK_GRAY,
                                width: 3,
                                alpha: 1.0,
                            });
                            legend.push((format!("nearest C, infeasible (|r(RS)| = {:.1} µm)", rs * 1e6), DARK_GRAY));
                        }
                        for (shape, color) in SHAPE_COLORS {
                            let color = if relaxed && shape == Shape::C { DARK_GRAY } else { color };
                            let members: Vec<_> =
                                r.points.iter().filter(|p| p.feasible && p.ext.shape == shape).collect();
                            for p in &members {
                                curves.push(Curve { points: curve_points(p, stride), color, width: 1, alpha: 0.9 });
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
                let (xl, xh) = min_max(r.points.iter().map(|p| p.vars[jx]));
                let (yl, yh) = min_max(r.points.iter().map(|p| p.vars[jy]));
                let f = 1.25;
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
                    .build_cartesian_2d((xl / f..xh * f).log_scale(), (yl / f..yh * f).log_scale())?;
                chart
                    .configure_mesh()
                    .x_desc(var_label(study, jx))
                    .y_desc(var_label(study, jy))
                    .x_label_formatter(&|v| sci(*v))
                    .y_label_formatter(&|v| sci(*v))
                    .axis_desc_style((FONT, 18))
                    .label_style((FONT, 16))
                    .bold_line_style(GRID)
                    .light_line_style(TRANSPARENT)
                    .draw()?;
                chart.draw_series(
                    r.points
                        .iter()
                        .filter(|p| !p.feasible)
                        .map(|p| Cross::new((p.vars[jx], p.vars[jy]), 4, GRAY.stroke_width(1))),
                )?;
                for (shape, color) in SHAPE_COLORS {
                    chart.draw_series(
                        r.points
                            .iter()
                            .filter(|p| p.feasible && p.ext.shape == shape)
                            .map(|p| Circle::new((p.vars[jx], p.vars[jy]), 4, color.filled())),
                    )?;
                }
            }
            FigureSpec::Response { x, r: rname, force, .. } => {
                let jx = study.variable(x).expect("validated");
                let jr = study.output(rname).expect("validated");
                let jf = study.output(force).expect("validated");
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
                let mut lines = Vec::new();
                for (k, (key, members)) in groups.iter_mut().enumerate() {
                    members.sort_by(|a, b| a.vars[jx].total_cmp(&b.vars[jx]));
                    let xs: Vec<f64> = members.iter().map(|p| p.vars[jx]).collect();
                    let rs: Vec<f64> = members.iter().map(|p| p.outputs[jr] * 1e6).collect();
                    let f0 = members[0].outputs[jf];
                    let fs: Vec<f64> = members.iter().map(|p| 100.0 * p.outputs[jf] / f0).collect();
                    let label: Vec<String> = others
                        .iter()
                        .zip(key.iter())
                        .map(|(&j, v)| format!("{} = {} {}", study.variables[j].name, sci(*v), study.variables[j].unit))
                        .collect();
                    let color = if multi { PALETTE[k % PALETTE.len()] } else { PALETTE[0] };
                    lines.push((xs, rs, fs, label.join(", "), color));
                }
                let (xl, xh) = min_max(lines.iter().flat_map(|l| l.0.iter().copied()));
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
                    legend.extend(lines.iter().map(|l| (l.3.clone(), l.4, Swatch::Bar)));
                }
                let body = titled(&root, format!("{}: {rl} and the force {fl}·r", study.description), &legend)?;
                let mut chart = ChartBuilder::on(&body)
                    .margin(16)
                    .x_label_area_size(56)
                    .y_label_area_size(80)
                    .right_y_label_area_size(90)
                    .build_cartesian_2d((xl..xh).log_scale(), yr.0..yr.1)?
                    .set_secondary_coord((xl..xh).log_scale(), yf.0..yf.1);
                chart
                    .configure_mesh()
                    .x_desc(var_label(study, jx))
                    .y_desc(format!("{rl} (µm), solid"))
                    // Label only 1, 2 and 5 × 10ⁿ: every minor tick of a log axis would collide.
                    .x_label_formatter(&|v| if is_1_2_5(*v) { sci(*v) } else { String::new() })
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
