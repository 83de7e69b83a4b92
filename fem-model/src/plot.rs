//! Figures: line plots with marked depths, rendered to SVG and PNG with an embedded font.
//!
//! Text uses DejaVu Sans (shipped inside the `dejavu` crate, so no system font is needed): it is
//! registered with plotters, which lays text out, and loaded into the font database of `resvg`,
//! which rasterises the SVG into the PNG. The PNG is therefore the SVG, anti-aliased, at
//! [`PNG_SCALE`] times its size. Both files are rendered in memory and written atomically.

use std::path::Path;
use std::sync::{Arc, Once, OnceLock};

use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;
use plotters::style::{FontStyle, RGBColor, register_font};

use crate::error::ModelError;
use crate::output::write_atomic;

/// Font family name registered for all figures.
pub const FONT: &str = "sans-serif";

/// A qualitative palette (Okabe–Ito, colour-blind safe).
pub const PALETTE: [RGBColor; 7] = [
    RGBColor(0, 114, 178),
    RGBColor(230, 159, 0),
    RGBColor(0, 158, 115),
    RGBColor(213, 94, 0),
    RGBColor(204, 121, 167),
    RGBColor(86, 180, 233),
    RGBColor(0, 0, 0),
];

/// PNG pixels per SVG pixel: 2× gives about 200 dpi for a figure printed at the SVG's size in
/// points at 100 dpi, enough for a journal column, and puts 1 px lines on whole device pixels.
pub const PNG_SCALE: f32 = 2.0;

/// The house style of every axis grid: major grid lines only (a minor grid under dense
/// curves is noise), light grey so that data stays in front.
pub const GRID: RGBColor = RGBColor(228, 228, 228);

/// A tick label: the shortest decimal that shows the tick (ticks are 1, 2 or 5 × 10ⁿ steps, so
/// six decimals after rounding to 1e-9 of the value's scale are plenty), trailing zeros
/// dropped, a true minus sign, and never "-0".
pub fn tick_label(v: &f64) -> String {
    let v = *v;
    if !v.is_finite() {
        return String::new();
    }
    let a = v.abs();
    // Below 1e-12 of a display unit is rounding in the tick placement (a tick at 0 computed as
    // −1e-17), not a value.
    if a < 1e-12 {
        return "0".into();
    }
    if !(1e-4..1e7).contains(&a) {
        let t = format!("{v:.3e}");
        let (m, e) = t.split_once('e').unwrap_or((&t, "0"));
        let m = if m.contains('.') { m.trim_end_matches('0').trim_end_matches('.') } else { m };
        return format!("{m}e{e}").replace('-', "\u{2212}");
    }
    let t = format!("{v:.6}");
    let t = t.trim_end_matches('0').trim_end_matches('.');
    if t == "-0" || t == "0" || t.is_empty() { "0".into() } else { t.replace('-', "\u{2212}") }
}

/// Whether an axis over `values` should be logarithmic: positive values whose logarithms are
/// more evenly spaced than the values themselves (a `Log` grid), or two values a decade or more
/// apart. Linearly spaced values, values with zero or negative ones, and a single value get a
/// linear axis: the scale follows the spacing the study chose.
pub fn log_spaced(values: &[f64]) -> bool {
    let mut v: Vec<f64> = values.iter().copied().filter(|x| x.is_finite()).collect();
    v.sort_by(f64::total_cmp);
    // Values equal to 1e-9 of their size are one grid value (parsed or computed twice).
    v.dedup_by(|a, b| (*a - *b).abs() <= 1e-9 * a.abs().max(b.abs()));
    if v.len() < 2 || v[0] <= 0.0 {
        return false;
    }
    if v.len() == 2 {
        return v[1] / v[0] >= 10.0;
    }
    // Spread of the steps relative to their mean: 0 for an even grid.
    let spread = |w: &[f64]| {
        let d: Vec<f64> = w.windows(2).map(|p| p[1] - p[0]).collect();
        let (lo, hi) = d.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| (a.min(*x), b.max(*x)));
        (hi - lo) / (d.iter().sum::<f64>() / d.len() as f64)
    };
    let logs: Vec<f64> = v.iter().map(|x| x.ln()).collect();
    spread(&logs) < spread(&v)
}

/// A number as "10⁴" or "4.6×10⁴" (log-scale ticks and legends); plain decimals with three
/// significant figures for 0.01 … 99.9.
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

/// A plotters coordinate over [lo, hi] in display units, linear or logarithmic as chosen at run
/// time (so that one chart type serves both; see [`log_spaced`]). Log ticks are 1, 2, 5 × 10ⁿ.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ValueAxis {
    /// Lower end, in display units (> 0 on a log axis).
    pub lo: f64,
    /// Upper end, in display units.
    pub hi: f64,
    /// Whether the axis is logarithmic.
    pub log: bool,
}

impl ValueAxis {
    /// An axis over `values` (display units) with the scale chosen by [`log_spaced`] unless
    /// `linear` forces it, padded by `pad` of the span (a log axis: of the decades) at each end.
    pub fn over(values: &[f64], linear: bool, pad: f64) -> Self {
        let log = !linear && log_spaced(values);
        let f = |v: f64| if log { v.ln() } else { v };
        let (lo, hi) = values
            .iter()
            .filter(|v| v.is_finite())
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| (a.min(f(*v)), b.max(f(*v))));
        let (lo, hi) = if lo.is_finite() { (lo, hi) } else { (0.0, 1.0) };
        let span = if hi > lo { hi - lo } else { hi.abs().max(1.0) * 0.1 };
        let (lo, hi) = (lo - pad * span, hi + pad * span);
        if log { Self { lo: lo.exp(), hi: hi.exp(), log } } else { Self { lo, hi, log } }
    }

    /// The position of `v` along the axis, 0 at `lo` and 1 at `hi`.
    pub fn fraction(&self, v: f64) -> f64 {
        if self.log {
            (v.ln() - self.lo.ln()) / (self.hi.ln() - self.lo.ln())
        } else {
            (v - self.lo) / (self.hi - self.lo)
        }
    }

    /// A tick label: "10³"-style on a log axis spanning two decades or more or reaching 10⁴,
    /// else [`tick_label`] ("70", "200").
    pub fn label(&self, v: f64) -> String {
        let wide = self.hi / self.lo >= 100.0 || self.hi >= 1e4 || self.lo < 1e-3;
        if self.log && wide { sci(v) } else { tick_label(&v) }
    }
}

impl plotters::coord::ranged1d::Ranged for ValueAxis {
    type FormatOption = plotters::coord::ranged1d::DefaultFormatting;
    type ValueType = f64;

    fn map(&self, value: &f64, limit: (i32, i32)) -> i32 {
        let t = self.fraction(*value);
        let t = if t.is_finite() { t } else { 0.0 };
        limit.0 + (t * f64::from(limit.1 - limit.0)).round() as i32
    }

    fn key_points<Hint: plotters::coord::ranged1d::KeyPointHint>(&self, hint: Hint) -> Vec<f64> {
        if !self.log {
            return plotters::coord::types::RangedCoordf64::from(self.lo..self.hi).key_points(hint);
        }
        let ticks = log_ticks(self.lo, self.hi);
        let n = hint.max_num_points().max(1);
        // Thinned evenly if the hint allows fewer.
        let step = ticks.len().div_ceil(n).max(1);
        ticks.into_iter().step_by(step).collect()
    }

    fn range(&self) -> std::ops::Range<f64> {
        self.lo..self.hi
    }
}

/// The warning for a figure of curves against `x` grouped by the other grid variables
/// `others` into `groups` curves, when there are more than the palette's colours tell apart
/// (`None` otherwise): it names the figure and the axes and says what to change.
pub fn too_many_curves(file: &str, x: &str, others: &[&str], groups: usize) -> Option<String> {
    (groups > PALETTE.len()).then(|| {
        format!(
            "warning: figure `{file}`: {groups} curves against `{x}`, one per combination of {}; colours repeat \
             after {}, so curves cannot be told apart: vary fewer values of {} or plot a heat map",
            others.iter().map(|o| format!("`{o}`")).collect::<Vec<_>>().join(", "),
            PALETTE.len(),
            others.join(", ")
        )
    })
}

/// The font database of the PNG renderer: only the embedded DejaVu Sans (regular and bold),
/// which also answers the generic `sans-serif` family that plotters writes into the SVG.
fn font_db() -> Arc<resvg::usvg::fontdb::Database> {
    static DB: OnceLock<Arc<resvg::usvg::fontdb::Database>> = OnceLock::new();
    DB.get_or_init(|| {
        let mut db = resvg::usvg::fontdb::Database::new();
        db.load_font_data(dejavu::sans::regular().to_vec());
        db.load_font_data(dejavu::sans::bold().to_vec());
        db.set_sans_serif_family("DejaVu Sans");
        Arc::new(db)
    })
    .clone()
}

/// Rewrites plotters' element `opacity` as paint opacity. Every element plotters writes has a
/// single paint (a stroke or a fill, or a text fill), for which the two are the same picture; but
/// element opacity makes a renderer composite a full-canvas layer per element, which made a
/// figure of 1000 translucent profiles take seconds instead of milliseconds.
fn paint_opacity(svg: &str) -> String {
    let mut out = String::with_capacity(svg.len() + svg.len() / 8);
    let mut rest = svg;
    while let Some(i) = rest.find(" opacity=\"") {
        let value_start = i + " opacity=\"".len();
        let Some(len) = rest[value_start..].find('"') else { break };
        let value = &rest[value_start..value_start + len];
        out.push_str(&rest[..i]);
        out.push_str(&format!(" fill-opacity=\"{value}\" stroke-opacity=\"{value}\""));
        rest = &rest[value_start + len + 1..];
    }
    out.push_str(rest);
    out
}

/// Rasterises an SVG document to an anti-aliased PNG `scale` times its size, on white.
pub fn svg_to_png(svg: &str, scale: f32) -> Result<Vec<u8>, String> {
    render(svg, scale, resvg::usvg::ShapeRendering::GeometricPrecision)
}

/// [`svg_to_png`] with the default shape rendering given (tests compare anti-aliased and crisp).
fn render(svg: &str, scale: f32, shapes: resvg::usvg::ShapeRendering) -> Result<Vec<u8>, String> {
    pixmap(svg, scale, shapes)?.encode_png().map_err(|e| format!("PNG encoding failed: {e}"))
}

/// Rasterises an SVG document, anti-aliased, on white: (width, height, RGBA bytes).
pub fn svg_to_rgba(svg: &str, scale: f32) -> Result<(u32, u32, Vec<u8>), String> {
    let p = pixmap(svg, scale, resvg::usvg::ShapeRendering::GeometricPrecision)?;
    // Opaque on white, so premultiplied and straight alpha are the same bytes.
    Ok((p.width(), p.height(), p.take()))
}

fn pixmap(svg: &str, scale: f32, shapes: resvg::usvg::ShapeRendering) -> Result<resvg::tiny_skia::Pixmap, String> {
    let options = resvg::usvg::Options { fontdb: font_db(), shape_rendering: shapes, ..Default::default() };
    let tree = resvg::usvg::Tree::from_str(svg, &options).map_err(|e| format!("SVG not readable: {e}"))?;
    let size = tree.size().to_int_size().scale_by(scale).ok_or("empty figure")?;
    let mut pixmap = resvg::tiny_skia::Pixmap::new(size.width(), size.height()).ok_or("figure too large")?;
    pixmap.fill(resvg::tiny_skia::Color::WHITE);
    resvg::render(&tree, resvg::tiny_skia::Transform::from_scale(scale, scale), &mut pixmap.as_mut());
    Ok(pixmap)
}

/// An animated GIF (looping) of `frames`, each drawn `size` pixels large and shown for
/// `delay_cs` hundredths of a second; colours quantized per frame.
pub fn animated_gif<F: Figure>(frames: &[F], size: (u32, u32), delay_cs: u16) -> Result<Vec<u8>, String> {
    let (w, h) = (u16::try_from(size.0).map_err(|_| "too wide")?, u16::try_from(size.1).map_err(|_| "too tall")?);
    let mut out = Vec::new();
    {
        let mut encoder = gif::Encoder::new(&mut out, w, h, &[]).map_err(|e| e.to_string())?;
        encoder.set_repeat(gif::Repeat::Infinite).map_err(|e| e.to_string())?;
        for f in frames {
            let (fw, fh, mut rgba) = svg_to_rgba(&f.svg(size)?, 1.0)?;
            if (fw, fh) != size {
                return Err(format!("frame rendered at {fw}×{fh}, expected {}×{}", size.0, size.1));
            }
            // Speed 10 of 1..30: NeuQuant's usual trade of palette quality for time.
            let mut frame = gif::Frame::from_rgba_speed(w, h, &mut rgba, 10);
            frame.delay = delay_cs;
            encoder.write_frame(&frame).map_err(|e| e.to_string())?;
        }
    }
    Ok(out)
}

/// Registers the embedded font once per process.
pub fn init_fonts() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        // The bytes are a valid TTF shipped by the crate; failure would be a packaging bug.
        assert!(register_font(FONT, FontStyle::Normal, dejavu::sans::regular()).is_ok(), "embedded DejaVu Sans");
        assert!(register_font(FONT, FontStyle::Bold, dejavu::sans::bold()).is_ok(), "embedded DejaVu Sans Bold");
    });
}

/// One curve of a line figure.
#[derive(Debug, Clone)]
pub struct Series {
    /// Legend text (empty: no legend entry).
    pub label: String,
    /// x values, in display units.
    pub x: Vec<f64>,
    /// y values, in display units.
    pub y: Vec<f64>,
    /// Line colour.
    pub color: RGBColor,
    /// Line width in pixels.
    pub width: u32,
}

/// A line figure with optional vertical markers (e.g. anatomical landmarks).
#[derive(Debug, Clone)]
pub struct LineFigure {
    /// Title above the plot.
    pub title: String,
    /// x-axis label with unit.
    pub x_label: String,
    /// y-axis label with unit.
    pub y_label: String,
    /// Curves.
    pub series: Vec<Series>,
    /// Vertical dashed markers: (label, x in display units).
    pub markers: Vec<(String, f64)>,
    /// Whether to draw the y = 0 line.
    pub zero_line: bool,
}

fn range_of(values: impl Iterator<Item = f64>, pad: f64) -> (f64, f64) {
    let (lo, hi) =
        values.filter(|v| v.is_finite()).fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| (a.min(v), b.max(v)));
    if !lo.is_finite() {
        return (0.0, 1.0);
    }
    let span = if hi > lo { hi - lo } else { hi.abs().max(1.0) };
    (lo - pad * span, hi + pad * span)
}

/// A figure that can draw itself on any plotters backend; [`Figure::write`] renders it to SVG
/// and PNG in memory and writes both atomically.
pub trait Figure {
    /// Draws the figure on `root`.
    fn draw<DB: DrawingBackend>(
        &self,
        root: DrawingArea<DB, plotters::coord::Shift>,
    ) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>>;

    /// The figure as an SVG document `size` pixels large.
    fn svg(&self, size: (u32, u32)) -> Result<String, String> {
        init_fonts();
        let mut svg = String::new();
        self.draw(SVGBackend::with_string(&mut svg, size).into_drawing_area()).map_err(|e| format!("{e:?}"))?;
        Ok(paint_opacity(&svg))
    }

    /// Writes `<stem>.svg` (size in pixels) and `<stem>.png` (the same drawing, anti-aliased, at
    /// [`PNG_SCALE`] times the size); nothing is written if either fails.
    fn write(&self, stem: &Path, size: (u32, u32)) -> Result<(), ModelError> {
        let svg_path = stem.with_extension("svg");
        let svg = self.svg(size).map_err(draw_err(&svg_path))?;
        let png_path = stem.with_extension("png");
        let png = svg_to_png(&svg, PNG_SCALE).map_err(draw_err(&png_path))?;
        write_atomic(&svg_path, svg.as_bytes())?;
        write_atomic(&png_path, &png)
    }
}

/// Maps a plotters error to a located I/O error.
pub fn draw_err<E: std::fmt::Debug>(path: &Path) -> impl FnOnce(E) -> ModelError + '_ {
    move |e| ModelError::Io {
        path: path.to_path_buf(),
        source: std::io::Error::other(format!("drawing failed: {e:?}")),
    }
}

/// The legend box's border colour (tests find the box by it).
pub const LEGEND_BORDER: RGBColor = RGBColor(180, 180, 180);
const LEGEND_FONT: u32 = 15;
const LEGEND_ROW: i32 = 22;

type LineChart<'a, DB> = ChartContext<'a, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

impl LineFigure {
    /// The data range: x tight, y padded by 8 % (and including 0 with the zero line).
    fn ranges(&self) -> ((f64, f64), (f64, f64)) {
        let x = range_of(self.series.iter().flat_map(|s| s.x.iter().copied()), 0.0);
        let y =
            range_of(self.series.iter().flat_map(|s| s.y.iter().copied()).chain(self.zero_line.then_some(0.0)), 0.08);
        (x, y)
    }

    /// The chart with its axes drawn, on `area`.
    fn chart_on<'a, DB: DrawingBackend>(
        &self,
        area: &'a DrawingArea<DB, plotters::coord::Shift>,
    ) -> Result<LineChart<'a, DB>, DrawingAreaErrorKind<DB::ErrorType>> {
        let ((x0, x1), (y0, y1)) = self.ranges();
        let mut chart = ChartBuilder::on(area)
            .caption(&self.title, (FONT, 22))
            .margin(16)
            .x_label_area_size(48)
            .y_label_area_size(72)
            .build_cartesian_2d(x0..x1, y0..y1)?;
        chart
            .configure_mesh()
            .x_desc(&self.x_label)
            .y_desc(&self.y_label)
            .axis_desc_style((FONT, 18))
            .label_style((FONT, 15))
            .x_label_formatter(&tick_label)
            .y_label_formatter(&tick_label)
            .bold_line_style(GRID)
            .light_line_style(TRANSPARENT)
            .draw()?;
        Ok(chart)
    }

    /// Each labelled series' (label, colour, line width in px): a swatch is drawn as its line.
    fn legend_entries(&self) -> Vec<(&str, RGBColor, u32)> {
        self.series.iter().filter(|s| !s.label.is_empty()).map(|s| (s.label.as_str(), s.color, s.width)).collect()
    }

    /// The legend box's size in pixels, text measured with the embedded font.
    fn legend_size<DB: DrawingBackend>(&self, area: &DrawingArea<DB, plotters::coord::Shift>) -> (i32, i32) {
        let font = (FONT, LEGEND_FONT).into_font().color(&BLACK);
        let entries = self.legend_entries();
        let text = entries
            .iter()
            .map(|(l, _, _)| area.estimate_text_size(l, &font).map_or(l.chars().count() as u32 * 9, |s| s.0))
            .max()
            .unwrap_or(0);
        (text as i32 + 48, entries.len() as i32 * LEGEND_ROW + 10)
    }

    /// Where the legend goes: the top-left pixel of the plot corner (inset 8 px) whose box holds
    /// the fewest data points, the series sampled every 2 px along each segment; `None` when
    /// every corner holds some (the legend then goes beside the plot).
    fn legend_corner<DB: DrawingBackend>(&self, chart: &LineChart<'_, DB>, size: (i32, i32)) -> Option<(i32, i32)> {
        let (px, py) = chart.plotting_area().get_pixel_range();
        let (w, h) = size;
        if w + 16 > px.end - px.start || h + 16 > py.end - py.start {
            return None;
        }
        let (l, r, t, b) = (px.start + 8, px.end - 8 - w, py.start + 8, py.end - 8 - h);
        // Upper right first (plotters' default), then the other corners, then the edges' middles.
        let (cx, cy) = ((l + r) / 2, (t + b) / 2);
        let corners = [(r, t), (l, t), (r, b), (l, b), (cx, t), (cx, b), (l, cy), (r, cy)];
        let pixels = sampled_pixels(chart, &self.series);
        let inside = |&(x, y): &(i32, i32)| {
            // Two pixels of clearance: a 3 px line must not touch the box.
            pixels.iter().filter(|p| p.0 >= x - 2 && p.0 <= x + w + 2 && p.1 >= y - 2 && p.1 <= y + h + 2).count()
        };
        let best = corners.iter().min_by_key(|c| inside(c))?;
        (inside(best) == 0).then_some(*best)
    }
}

/// The pixels of every series' polyline, sampled every 2 px along each segment.
fn sampled_pixels<DB: DrawingBackend>(chart: &LineChart<'_, DB>, series: &[Series]) -> Vec<(i32, i32)> {
    let mut out = Vec::new();
    for s in series {
        let pts: Vec<(i32, i32)> =
            s.x.iter()
                .zip(&s.y)
                .filter(|(x, y)| x.is_finite() && y.is_finite())
                .map(|(x, y)| chart.backend_coord(&(*x, *y)))
                .collect();
        out.extend(pts.first().copied());
        for w in pts.windows(2) {
            let (a, b) = (w[0], w[1]);
            let n = ((b.0 - a.0).abs().max((b.1 - a.1).abs()) / 2).max(1);
            out.extend((1..=n).map(|k| (a.0 + (b.0 - a.0) * k / n, a.1 + (b.1 - a.1) * k / n)));
        }
    }
    out
}

/// Draws a legend box of `size` with its top-left at `at` on `area`: a line swatch in each
/// series' colour and line width, and its label.
fn draw_line_legend<DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    at: (i32, i32),
    size: (i32, i32),
    entries: &[(&str, RGBColor, u32)],
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    let (x, y) = at;
    area.draw(&Rectangle::new([(x, y), (x + size.0, y + size.1)], WHITE.mix(0.85).filled()))?;
    area.draw(&Rectangle::new([(x, y), (x + size.0, y + size.1)], LEGEND_BORDER.stroke_width(1)))?;
    for (k, (label, color, width)) in entries.iter().enumerate() {
        let row = y + 5 + k as i32 * LEGEND_ROW;
        let mid = row + LEGEND_ROW / 2;
        area.draw(&PathElement::new([(x + 8, mid), (x + 30, mid)], color.stroke_width(*width)))?;
        let style = (FONT, LEGEND_FONT).into_font().color(&BLACK).pos(plotters::style::text_anchor::Pos::new(
            plotters::style::text_anchor::HPos::Left,
            plotters::style::text_anchor::VPos::Center,
        ));
        area.draw(&Text::new(label.to_string(), (x + 38, mid), style))?;
    }
    Ok(())
}

impl Figure for LineFigure {
    fn draw<DB: DrawingBackend>(
        &self,
        root: DrawingArea<DB, plotters::coord::Shift>,
    ) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
        root.fill(&WHITE)?;
        let entries = self.legend_entries();
        // The legend's place is chosen from the data: a chart laid out on a scratch SVG of the
        // same size gives the pixels of every curve; a corner that holds none takes the legend,
        // otherwise the plot narrows and the legend goes to its right.
        let (w, h) = root.dim_in_pixel();
        let size = self.legend_size(&root);
        let corner = if entries.is_empty() {
            None
        } else {
            let mut scratch = String::new();
            let probe = SVGBackend::with_string(&mut scratch, (w, h)).into_drawing_area();
            self.chart_on(&probe).ok().and_then(|c| self.legend_corner(&c, size))
        };
        let beside = !entries.is_empty() && corner.is_none();
        let (plot_area, legend_area) = if beside {
            let (a, b) = root.split_horizontally(w.saturating_sub(size.0 as u32 + 24));
            (a, Some(b))
        } else {
            (root.clone(), None)
        };
        let mut chart = self.chart_on(&plot_area)?;
        let ((x0, x1), (y0, y1)) = self.ranges();
        if self.zero_line {
            chart.draw_series(LineSeries::new([(x0, 0.0), (x1, 0.0)], BLACK.mix(0.6).stroke_width(1)))?;
        }
        for (i, (label, x)) in self.markers.iter().enumerate() {
            let style = RGBColor(120, 120, 120).stroke_width(1);
            let steps = 40;
            // A dashed line drawn as short segments (plotters 0.3 has no dash style for lines).
            for k in (0..steps).step_by(2) {
                let a = y0 + (y1 - y0) * k as f64 / steps as f64;
                let b = y0 + (y1 - y0) * (k + 1) as f64 / steps as f64;
                chart.draw_series(LineSeries::new([(*x, a), (*x, b)], style))?;
            }
            // Alternate label heights so that close markers do not overlap.
            let y_text = y1 - (y1 - y0) * (0.02 + 0.06 * (i % 2) as f64);
            // Labels near the right edge go to the left of their line, so they are not clipped.
            let right_edge = *x > x0 + 0.85 * (x1 - x0);
            let (dx, anchor) = if right_edge {
                (-0.006, plotters::style::text_anchor::HPos::Right)
            } else {
                (0.006, plotters::style::text_anchor::HPos::Left)
            };
            let style = (FONT, 15)
                .into_font()
                .color(&RGBColor(80, 80, 80))
                .pos(plotters::style::text_anchor::Pos::new(anchor, plotters::style::text_anchor::VPos::Top));
            chart.draw_series(std::iter::once(Text::new(label.clone(), (*x + (x1 - x0) * dx, y_text), style)))?;
        }
        for s in &self.series {
            chart.draw_series(LineSeries::new(
                s.x.iter().copied().zip(s.y.iter().copied()),
                s.color.stroke_width(s.width),
            ))?;
        }
        match (corner, legend_area) {
            (Some(at), _) => draw_line_legend(&root, at, size, &entries)?,
            (None, Some(area)) => {
                let top = chart.plotting_area().get_pixel_range().1.start;
                draw_line_legend(&area, (0, top), size, &entries)?;
            }
            (None, None) => {}
        }
        root.present()?;
        Ok(())
    }
}

/// The deflected shape of a `Line` model: the transverse displacement along x of every beam
/// (cubic Hermite between its nodes, exact without distributed load) and the nodes of the other
/// elements, over the undeformed axis. Lengths with SI prefixes chosen from the values. A
/// `Plane` or `Space` model is drawn by [`crate::diagrams::frame_deflected_shape`] instead.
pub fn deflected_shape(model: &crate::Model, solution: &crate::Solution) -> LineFigure {
    use fem_core::{Dof, DofKind};
    let map = model.dof_map();
    let d = &solution.solution.displacements;
    let xs = &solution.instance.node_x;
    let value = |n: fem_core::NodeId, k: DofKind| map.index(Dof::new(n, k)).map_or(0.0, |i| d[i]);
    let mut pieces: Vec<Vec<(f64, f64)>> = Vec::new();
    for e in &solution.instance.elements {
        let dofs = fem_core::Element::dofs(e);
        let nodes: Vec<_> = dofs.iter().map(|d| d.node).collect();
        let beam =
            matches!(e, crate::AnyElement::Beam(_) | crate::AnyElement::Rigid(_) | crate::AnyElement::Tapered(_));
        if beam && nodes.len() == 4 {
            let (a, b) = (nodes[0], nodes[2]);
            let l = xs[b.0] - xs[a.0];
            let nodal = [value(a, DofKind::Uy), value(a, DofKind::Rz), value(b, DofKind::Uy), value(b, DofKind::Rz)];
            pieces.push(
                (0..=20)
                    .map(|k| {
                        let xi = k as f64 / 20.0;
                        (xs[a.0] + xi * l, fem_elements::hermite_deflection(xi, l, nodal))
                    })
                    .collect(),
            );
        }
    }
    let (xf, x_unit) = crate::units::scale_for_all(xs.iter().copied(), "m");
    let (yf, y_unit) = crate::units::scale_for_all(pieces.iter().flatten().map(|p| p.1).chain(d.iter().copied()), "m");
    let mut series: Vec<Series> = pieces
        .iter()
        .enumerate()
        .map(|(i, p)| Series {
            label: if i == 0 { "deflected (beams)".into() } else { String::new() },
            x: p.iter().map(|q| q.0 / xf).collect(),
            y: p.iter().map(|q| q.1 / yf).collect(),
            color: PALETTE[0],
            width: 3,
        })
        .collect();
    // Nodes with a transverse DOF, as short horizontal ticks at their displacement.
    let marks: Vec<(f64, f64)> = (0..model.node_names().len())
        .filter_map(|n| map.index(Dof::new(fem_core::NodeId(n), DofKind::Uy)).map(|i| (xs[n] / xf, d[i] / yf)))
        .collect();
    let span = xs.iter().fold(0.0_f64, |m, x| m.max(x.abs())) / xf * 0.01;
    for (i, (x, y)) in marks.iter().enumerate() {
        series.push(Series {
            label: if i == 0 { "nodes (Uy)".into() } else { String::new() },
            x: vec![x - span.max(1e-9), x + span.max(1e-9)],
            y: vec![*y, *y],
            color: PALETTE[3],
            width: 4,
        });
    }
    LineFigure {
        title: format!("{}: deflected shape", model.name),
        x_label: format!("x ({x_unit})"),
        y_label: format!("transverse displacement Uy ({y_unit})"),
        series,
        markers: Vec::new(),
        zero_line: true,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn axis_scale_follows_the_spacing_of_the_values() {
        // A Log grid, a List of decades, two values a decade apart: log.
        assert!(log_spaced(&[1e3, 1e4, 1e5, 1e6]));
        assert!(log_spaced(&[70e9, 92.1e9, 121.2e9, 159.6e9, 210e9]));
        assert!(log_spaced(&[1e3, 1e5]));
        // Linear grids, zero or negative values, one value, close pairs: linear.
        assert!(!log_spaced(&[0.1e-3, 0.2e-3, 0.3e-3]));
        assert!(!log_spaced(&[0.5, 1.0, 1.5, 2.0]));
        assert!(!log_spaced(&[0.0, 1.0, 10.0]));
        assert!(!log_spaced(&[5.0, 5.0]));
        assert!(!log_spaced(&[1.0, 2.0]));
        // A log axis maps equal ratios to equal distances; a linear one equal differences.
        let log = ValueAxis { lo: 1e3, hi: 1e6, log: true };
        assert!((log.fraction(1e4) - 1.0 / 3.0).abs() < 1e-12 && (log.fraction(1e5) - 2.0 / 3.0).abs() < 1e-12);
        let lin = ValueAxis::over(&[100.0, 200.0, 300.0], false, 0.0);
        assert!(!lin.log && (lin.fraction(200.0) - 0.5).abs() < 1e-12);
        use plotters::coord::ranged1d::Ranged as _;
        assert_eq!(log.key_points(10), vec![1e3, 2e3, 5e3, 1e4, 2e4, 5e4, 1e5, 2e5, 5e5, 1e6]);
        assert_eq!(log.label(1e4), "10⁴");
        assert_eq!(ValueAxis { lo: 60.0, hi: 240.0, log: true }.label(70.0), "70");
    }

    #[test]
    fn too_many_curves_warns_naming_figure_and_axes() {
        assert_eq!(too_many_curves("resp", "k3", &["k2"], PALETTE.len()), None);
        let w = too_many_curves("resp", "k3", &["k2", "k1"], PALETTE.len() + 1).expect("a warning");
        assert!(w.contains("`resp`") && w.contains("`k3`") && w.contains("`k2`, `k1`"), "{w}");
    }

    /// The legend box of a line figure, found in the SVG by its border colour: (x0, y0, x1, y1).
    fn legend_box(svg: &str) -> (f64, f64, f64, f64) {
        let i = svg.find("stroke=\"#B4B4B4\"").expect("a legend box");
        let head = &svg[svg[..i].rfind("<rect").unwrap()..i];
        let num = |k: &str| -> f64 {
            let a = head.find(&format!(" {k}=\"")).unwrap() + k.len() + 3;
            head[a..a + head[a..].find('"').unwrap()].parse().unwrap()
        };
        (num("x"), num("y"), num("x") + num("width"), num("y") + num("height"))
    }

    #[test]
    fn the_legend_goes_where_there_is_no_data() {
        let series =
            |label: &str, x: Vec<f64>, y: Vec<f64>| Series { label: label.into(), x, y, color: PALETTE[0], width: 2 };
        // A rising line fills the lower-left and upper-right corners: the legend takes the
        // upper left (plotters' fixed lower-left put it on the line).
        let fig = LineFigure {
            title: "rising".into(),
            x_label: "x".into(),
            y_label: "y".into(),
            series: vec![series("rising", vec![0.0, 1.0], vec![0.0, 1.0])],
            markers: Vec::new(),
            zero_line: false,
        };
        let svg = fig.svg((600, 400)).unwrap();
        let (x0, y0, x1, y1) = legend_box(&svg);
        assert!(x1 < 300.0 && y1 < 200.0, "legend in the upper left: {x0} {y0} {x1} {y1}");
        // Five level lines a quarter of the height apart: every place in the plot is crossed by
        // one (the box of five entries is taller than a quarter), so the legend goes beside the
        // plot, right of every curve.
        let mut fig = fig;
        fig.series = (0..5).map(|k| series(&format!("level {k}"), vec![0.0, 1.0], vec![k as f64 / 4.0; 2])).collect();
        let svg = fig.svg((600, 400)).unwrap();
        let (x0, ..) = legend_box(&svg);
        // The curves: the 2 px polylines longer than a legend swatch (22 px, drawn as its line).
        let right = svg
            .split("<polyline")
            .skip(1)
            .filter(|p| p.contains("stroke-width=\"2\""))
            .map(|p| {
                let a = p.find("points=\"").unwrap() + 8;
                p[a..a + p[a..].find('"').unwrap()]
                    .split_whitespace()
                    .map(|q| q.split_once(',').unwrap().0.parse::<f64>().unwrap())
                    .collect::<Vec<_>>()
            })
            .filter(|x| {
                x.iter().fold(0.0, |m: f64, v| m.max(*v)) - x.iter().fold(f64::INFINITY, |m: f64, v| m.min(*v)) > 30.0
            })
            .flatten()
            .fold(0.0, f64::max);
        assert!(x0 > right, "legend at x = {x0} beside the curves (up to {right})");
    }

    #[test]
    fn tick_labels_are_short_and_never_negative_zero() {
        assert_eq!(tick_label(&10.0), "10");
        assert_eq!(tick_label(&-4.0), "\u{2212}4");
        assert_eq!(tick_label(&-0.0), "0");
        assert_eq!(tick_label(&-1e-17), "0");
        assert_eq!(tick_label(&0.30000000000000004), "0.3");
        assert_eq!(tick_label(&2.5e-6), "2.5e\u{2212}6");
    }

    /// A line figure renders with its labels, no NaN, and an anti-aliased PNG: a 3 px diagonal
    /// line leaves pixels that are neither white nor the line colour. Without anti-aliasing
    /// (the former bitmap backend) every pixel was one of the two.
    #[test]
    fn line_figure_is_anti_aliased_and_labelled() {
        let fig = LineFigure {
            title: "test figure".into(),
            x_label: "depth x (mm)".into(),
            y_label: "r (µm)".into(),
            series: vec![Series {
                label: "diagonal".into(),
                x: vec![0.0, 1.0],
                y: vec![0.0, 10.0],
                color: RGBColor(255, 0, 0),
                width: 3,
            }],
            markers: vec![("RS".into(), 0.5)],
            zero_line: true,
        };
        let svg = fig.svg((300, 200)).expect("svg");
        assert!(!svg.contains("NaN"), "no NaN in the SVG");
        for text in ["test figure", "depth x (mm)", "r (µm)", "diagonal", "RS", "\n10\n"] {
            assert!(svg.contains(text), "{text:?} in the SVG");
        }
        assert!(!svg.contains("\n10.0\n") && !svg.contains(" opacity=\""), "short ticks, paint opacity");
        let png = svg_to_png(&svg, PNG_SCALE).expect("png");
        let pixmap = resvg::tiny_skia::Pixmap::decode_png(&png).expect("decodes");
        assert_eq!((pixmap.width(), pixmap.height()), (600, 400), "2x the SVG size");
        // Mixes of the red line and the white background (r = 255, g = b strictly between):
        // anti-aliased edges cover pixels partly, so they show many distinct mix levels; the
        // grey grid, markers and text are neutral and do not count, and a translucent legend
        // box over the line adds only one level. Rendered crisp (no anti-aliasing) the same
        // figure shows at most a few levels, which the second check confirms.
        let levels = |png: &[u8]| {
            let pixmap = resvg::tiny_skia::Pixmap::decode_png(png).expect("decodes");
            let mut seen = [false; 256];
            for p in pixmap.pixels() {
                if p.red() == 255 && p.green() == p.blue() && (30..225).contains(&p.green()) {
                    seen[usize::from(p.green())] = true;
                }
            }
            seen.iter().filter(|s| **s).count()
        };
        let smooth = levels(&png);
        assert!(smooth > 15, "anti-aliased edges: {smooth} mix levels");
        let crisp = render(&svg, PNG_SCALE, resvg::usvg::ShapeRendering::CrispEdges).unwrap();
        assert!(levels(&crisp) < 5, "without anti-aliasing: {} mix levels", levels(&crisp));
        // Text is drawn (the font is found): dark pixels in the title's row band.
        // The title spans SVG rows 21–39, PNG rows 42–78; the plot starts below it.
        let dark_in_title = (600 * 40..600 * 80).filter(|&i| pixmap.pixels()[i].red() < 100).count();
        assert!(dark_in_title > 50, "title text rendered: {dark_in_title} dark pixels");
    }
}
