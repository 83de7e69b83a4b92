//! Figures: line plots with marked depths, rendered to SVG and PNG with an embedded font.
//!
//! Text uses DejaVu Sans (shipped inside the `dejavu` crate, so no system font is needed): it is
//! registered with plotters, which lays text out, and loaded into the font database of `resvg`,
//! which rasterises the SVG into the PNG. The PNG is therefore the SVG, anti-aliased, at
//! [`PNG_SCALE`] times its size. Both files are rendered in memory and written atomically.

use std::path::Path;
use std::sync::{Arc, Once, OnceLock};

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

impl Figure for LineFigure {
    fn draw<DB: DrawingBackend>(
        &self,
        root: DrawingArea<DB, plotters::coord::Shift>,
    ) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
        root.fill(&WHITE)?;
        let (x0, x1) = range_of(self.series.iter().flat_map(|s| s.x.iter().copied()), 0.0);
        let (y0, y1) =
            range_of(self.series.iter().flat_map(|s| s.y.iter().copied()).chain(self.zero_line.then_some(0.0)), 0.08);
        let mut chart = ChartBuilder::on(&root)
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
            let color = s.color;
            let drawn = chart.draw_series(LineSeries::new(
                s.x.iter().copied().zip(s.y.iter().copied()),
                color.stroke_width(s.width),
            ))?;
            if !s.label.is_empty() {
                drawn
                    .label(s.label.clone())
                    .legend(move |(x, y)| PathElement::new([(x, y), (x + 20, y)], color.stroke_width(3)));
            }
        }
        if self.series.iter().any(|s| !s.label.is_empty()) {
            chart
                .configure_series_labels()
                .position(SeriesLabelPosition::LowerLeft)
                .background_style(WHITE.mix(0.85))
                .border_style(RGBColor(180, 180, 180))
                .label_font((FONT, 15))
                .draw()?;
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
