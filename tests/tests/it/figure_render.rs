//! Render tests of the study and analysis figures (issue #16 item 1): each figure is drawn to
//! SVG and checked for what a reader would see, read back from the SVG's elements (plotters
//! writes one element per line segment, circle, rectangle or text, with integer pixel
//! coordinates).
//!
//! - Fig 5: the band colours are pairwise distinct (CIELAB ΔE76 ≥ 40);
//! - a study that moves the CS (x_cs): the CS is drawn at each curve's own depth, per panel in
//!   a banded figure, and x_cs gets a linear axis in µm next to a log k3 axis;
//! - the cantilever heat map: log-spaced E on a log axis (equal cells), linear L on a linear one;
//! - legends: one swatch per entry, in its series' colour; the mode-shape legend covers no data;
//! - a `Response` over two axes: one monotone curve per value of the second axis;
//! - labels: no internal names, frequencies to four digits, r_xt.csv evenly sampled.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use clap::Parser;
use fem_model::cli::{Cli, run};
use follicle_model::{Follicle, Study};
use integration_tests::{default_studies_dir, model_path};

/// A temporary folder, removed on drop.
struct TempDir(PathBuf);

impl TempDir {
    fn new(tag: &str) -> Self {
        let dir = std::env::temp_dir().join(format!("follicle-figrender-{tag}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        Self(dir)
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// One SVG element: its tag, attributes and text content.
#[derive(Debug, Clone)]
struct El {
    tag: String,
    attrs: BTreeMap<String, String>,
    text: String,
}

impl El {
    fn num(&self, key: &str) -> f64 {
        self.attrs.get(key).and_then(|v| v.parse().ok()).unwrap_or(f64::NAN)
    }

    /// Its points: a polyline's or polygon's vertices, a line's ends, a circle's centre, a
    /// rectangle's corners, a text's anchor.
    fn points(&self) -> Vec<(f64, f64)> {
        match self.tag.as_str() {
            "polyline" | "polygon" => self.attrs["points"]
                .split_whitespace()
                .filter_map(|p| p.split_once(','))
                .map(|(x, y)| (x.parse().unwrap(), y.parse().unwrap()))
                .collect(),
            "line" => vec![(self.num("x1"), self.num("y1")), (self.num("x2"), self.num("y2"))],
            "circle" => vec![(self.num("cx"), self.num("cy"))],
            "rect" => {
                let (x, y) = (self.num("x"), self.num("y"));
                vec![(x, y), (x + self.num("width"), y + self.num("height"))]
            }
            _ => vec![(self.num("x"), self.num("y"))],
        }
    }

    /// The paint that shows it: stroke for lines and outlines, fill otherwise.
    fn colour(&self) -> String {
        let stroke = self.attrs.get("stroke").filter(|s| *s != "none");
        let fill = self.attrs.get("fill").filter(|s| *s != "none");
        match self.tag.as_str() {
            "polyline" | "line" => stroke.or(fill),
            _ => fill.or(stroke),
        }
        .cloned()
        .unwrap_or_default()
    }
}

/// The elements of an SVG written by plotters.
fn elements(svg: &str) -> Vec<El> {
    let mut out = Vec::new();
    let mut rest = svg;
    while let Some(i) = rest.find('<') {
        rest = &rest[i + 1..];
        let end = rest.find('>').unwrap();
        let head = &rest[..end];
        rest = &rest[end + 1..];
        if head.starts_with('/') || head.starts_with('?') || head.starts_with('!') {
            continue;
        }
        let tag: String = head.chars().take_while(|c| c.is_ascii_alphanumeric()).collect();
        let mut attrs = BTreeMap::new();
        let mut a = &head[tag.len()..];
        while let Some(eq) = a.find("=\"") {
            let key = a[..eq].trim().to_string();
            let v = &a[eq + 2..];
            let close = v.find('"').unwrap();
            attrs.insert(key, v[..close].to_string());
            a = &v[close + 1..];
        }
        let text = if tag == "text" { rest[..rest.find('<').unwrap_or(0)].trim().to_string() } else { String::new() };
        out.push(El { tag, attrs, text });
    }
    out
}

/// A colour "#RRGGBB" in CIELAB (D65).
fn lab(hex: &str) -> [f64; 3] {
    let c = |i: usize| {
        let u = f64::from(u8::from_str_radix(&hex[1 + 2 * i..3 + 2 * i], 16).unwrap()) / 255.0;
        if u <= 0.04045 { u / 12.92 } else { ((u + 0.055) / 1.055).powf(2.4) }
    };
    let (r, g, b) = (c(0), c(1), c(2));
    let x = (0.4124 * r + 0.3576 * g + 0.1805 * b) / 0.95047;
    let y = 0.2126 * r + 0.7152 * g + 0.0722 * b;
    let z = (0.0193 * r + 0.1192 * g + 0.9505 * b) / 1.08883;
    let f = |t: f64| if t > 0.008856 { t.cbrt() } else { 7.787 * t + 16.0 / 116.0 };
    [116.0 * f(y) - 16.0, 500.0 * (f(x) - f(y)), 200.0 * (f(y) - f(z))]
}

fn delta_e(a: &str, b: &str) -> f64 {
    let (p, q) = (lab(a), lab(b));
    ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2) + (p[2] - q[2]).powi(2)).sqrt()
}

/// Runs a follicle study and writes its figures into `dir`; returns each figure's SVG by file.
fn follicle_figures(study: &Path, dir: &Path) -> BTreeMap<String, String> {
    let study = Study::from_file(study).unwrap();
    let results = study.run(Some(2), false).unwrap();
    let mut out = BTreeMap::new();
    for fig in &study.ext().figures {
        follicle_model::figures::write(&results, fig, dir).unwrap();
        let stem = follicle_model::figures::file_stem(fig);
        let svg = std::fs::read_to_string(dir.join(format!("{stem}.svg"))).unwrap();
        assert!(!svg.contains("NaN"), "{stem}: NaN in the SVG");
        assert!(dir.join(format!("{stem}.png")).exists(), "{stem}.png");
        out.insert(stem.to_string(), svg);
    }
    out
}

/// The study that moves a landmark: the CS depth x_cs over 0.1, 0.2, 0.3 mm (linear) and k3
/// over 10⁴, 10⁵, 10⁶ N/m (log), on the baseline model.
fn moving_cs_study(dir: &Path) -> PathBuf {
    let model = model_path("luo2021.ron").canonicalize().unwrap();
    let text = format!(
        r#"Study(
    schema_version: 1,
    name: "moving-cs",
    description: "CS depth and k3",
    model: "{}",
    vary: [
        Param(name: "x_cs", values: Linear(from: 0.1e-3, to: 0.3e-3, points: 3)),
        Param(name: "k3", values: Log(from: 1e4, to: 1e6, points: 3)),
    ],
    outputs: [R(name: "r_rs", at: Param("x_rs")), SpringForce(name: "force_k3", spring: "k3"), Shape],
    feasible: [MaxAbsR(at: Param("x_rs"), below: 4.8e-6)],
    figures: [
        Profiles(file: "profiles", coloring: LogScale("k3"), title: "r(x)"),
        Bands(file: "bands", band_over: "k3", panel_by: "x_cs", color_by: "x_cs"),
        ShapeMap(file: "map", x: "x_cs", y: "k3"),
        Response(file: "response", x: "k3", r: "r_rs", force: "force_k3"),
    ],
)"#,
        model.display()
    );
    let path = dir.join("moving-cs.ron");
    std::fs::write(&path, text).unwrap();
    path
}

/// Distinct values, sorted, merged within `tol`.
fn distinct(mut v: Vec<f64>, tol: f64) -> Vec<f64> {
    v.sort_by(f64::total_cmp);
    v.dedup_by(|a, b| (*a - *b).abs() <= tol);
    v
}

/// Whether the steps between sorted values are equal within `tol` px (rounding to whole pixels
/// moves each position by at most 0.5 px, a step by at most 1).
fn evenly_spaced(v: &[f64], tol: f64) -> bool {
    let d: Vec<f64> = v.windows(2).map(|w| w[1] - w[0]).collect();
    d.iter().all(|s| (s - d[0]).abs() <= tol)
}

/// The texts whose content is exactly `s`.
fn texts<'a>(els: &'a [El], s: &str) -> Vec<&'a El> {
    els.iter().filter(|e| e.tag == "text" && e.text == s).collect()
}

/// Every legend entry whose label starts with one of `labels` shows exactly one swatch (the
/// elements in the 40 px left of its text, on its row, are of one kind and one colour), and that
/// colour paints some element of the plot below the legend.
fn one_swatch_per_entry(els: &[El], labels: &[&str], figure: &str) {
    let entries: Vec<&El> =
        els.iter().filter(|e| e.tag == "text" && labels.iter().any(|l| e.text.starts_with(l))).collect();
    assert_eq!(entries.len(), labels.len(), "{figure}: legend entries {labels:?}");
    // The slot of an entry: 40 px left of its text, on its row (text anchored at its top or,
    // in line figures, its middle; rows are 22 px or more apart).
    let in_slot = |e: &El, t: &El| {
        let (x, y) = (t.num("x"), t.num("y"));
        e.tag != "text"
            && e.points().iter().all(|p| p.0 >= x - 42.0 && p.0 < x - 2.0 && p.1 >= y - 12.0 && p.1 <= y + 20.0)
    };
    for t in &entries {
        let slot: Vec<&El> = els.iter().filter(|e| in_slot(e, t)).collect();
        assert!(!slot.is_empty(), "{figure}: entry {:?} has no swatch", t.text);
        let kinds: Vec<(String, String)> = distinct_kinds(&slot);
        assert_eq!(kinds.len(), 1, "{figure}: entry {:?} shows {kinds:?}, not one swatch", t.text);
        let colour = &kinds[0].1;
        assert!(
            els.iter().any(|e| e.tag == kinds[0].0 && e.colour() == *colour && !entries.iter().any(|t| in_slot(e, t))),
            "{figure}: entry {:?}: no series drawn as its swatch ({}) in its colour {colour}",
            t.text,
            kinds[0].0
        );
    }
}

fn distinct_kinds(slot: &[&El]) -> Vec<(String, String)> {
    let mut k: Vec<(String, String)> = slot.iter().map(|e| (e.tag.clone(), e.colour())).collect();
    k.sort();
    k.dedup();
    k
}

#[test]
fn fig5_band_colours_are_pairwise_distinct() {
    let dir = TempDir::new("fig5");
    let svgs = follicle_figures(&default_studies_dir().join("fig5.ron"), &dir.0);
    let els = elements(&svgs["fig5_bands"]);
    let bands: Vec<&El> = els.iter().filter(|e| e.tag == "polygon").collect();
    assert_eq!(bands.len(), 16, "four bands in each of four panels");
    let mut colours: Vec<String> = bands.iter().map(|e| e.colour()).collect();
    colours.sort();
    colours.dedup();
    assert_eq!(colours.len(), 4, "one colour per k3 value: {colours:?}");
    // ΔE76 ≥ 40: far beyond a just-noticeable difference (about 2.3), and failed by the former
    // orange–purple–blue ramp, which put the k3 = 2.2×10⁵ and 10⁶ bands 29 apart.
    for (i, a) in colours.iter().enumerate() {
        for b in &colours[i + 1..] {
            assert!(delta_e(a, b) >= 40.0, "bands {a} and {b}: ΔE {:.1}", delta_e(a, b));
        }
    }
    // Translucent enough that an overlapped band shows through, and outlined in its own colour.
    for b in &bands {
        assert!(b.num("fill-opacity") <= 0.25, "band fill opacity {}", b.num("fill-opacity"));
    }
    for c in &colours {
        let outlines = els.iter().filter(|e| e.tag == "polyline" && e.colour() == *c).count();
        assert!(outlines >= 8, "band {c}: {outlines} outline segments");
    }
    let labels = ["k3 = 10⁴ N/m", "k3 = 4.6×10⁴ N/m", "k3 = 2.2×10⁵ N/m", "k3 = 10⁶ N/m"];
    for l in labels {
        assert_eq!(texts(&els, l).len(), 1, "legend entry {l}");
    }
}

#[test]
fn a_moving_landmark_is_drawn_where_each_curve_has_it_and_lengths_get_linear_axes() {
    let dir = TempDir::new("moving");
    let svgs = follicle_figures(&moving_cs_study(&dir.0), &dir.0);

    // Profiles: the CS span is named with its range, and each of the 9 curves marks its own CS
    // with a hollow circle at x = x_cs: three columns of circles, at the x ticks 0.1, 0.2, 0.3.
    let els = elements(&svgs["profiles"]);
    assert_eq!(texts(&els, "CS: 0.1–0.3 mm, ○ on each curve").len(), 1, "the moving CS is labelled");
    assert!(texts(&els, "CS").is_empty(), "no CS line at the base depth alone");
    let rings: Vec<&El> =
        els.iter().filter(|e| e.tag == "circle" && e.attrs.get("fill").is_some_and(|f| f == "none")).collect();
    assert_eq!(rings.len(), 9, "one CS mark per curve");
    let columns = distinct(rings.iter().map(|e| e.num("cx")).collect(), 1.0);
    assert_eq!(columns.len(), 3, "three CS depths: {columns:?}");
    for (c, tick) in columns.iter().zip(["0.1", "0.2", "0.3"]) {
        let t = texts(&els, tick);
        assert!(t.iter().any(|t| (t.num("x") - c).abs() <= 1.0), "CS marks at x = {c} px, tick {tick} elsewhere");
    }

    // Bands, one panel per x_cs: each panel's CS line at that panel's x_cs (a plain "CS" label
    // just right of its line, 0.1 mm further right from panel to panel).
    let els = elements(&svgs["bands"]);
    let mut cs: Vec<&El> = texts(&els, "CS");
    assert_eq!(cs.len(), 3, "one CS per panel");
    cs.sort_by(|a, b| a.num("y").total_cmp(&b.num("y")));
    let tick = |s: &str| texts(&els, s).iter().map(|t| t.num("x")).fold(f64::NAN, f64::max);
    let step = tick("0.2") - tick("0.1");
    for (k, t) in cs.iter().enumerate() {
        let expected = tick("0.1") + step * k as f64;
        assert!(t.num("x") > expected && t.num("x") < expected + 0.2 * step, "panel {k}: CS label at {}", t.num("x"));
    }

    // ShapeMap: x_cs linear in µm (equal steps for equal values), k3 log (equal steps for a
    // log grid), no metres in scientific notation.
    let els = elements(&svgs["map"]);
    assert_eq!(texts(&els, "x_cs (µm)").len(), 1, "the length axis in µm");
    for t in ["100", "200", "300"] {
        assert!(!texts(&els, t).is_empty(), "x tick {t} µm");
    }
    assert!(!els.iter().any(|e| e.tag == "text" && e.text.contains("10⁻")), "no 10⁻ⁿ ticks");
    // The grid points below the legend: dots (feasible) and the centres of crosses (two grey
    // lines each, infeasible).
    let legend_bottom = els
        .iter()
        .filter(|e| e.tag == "text" && e.text.starts_with("feasible S2"))
        .map(|e| e.num("y"))
        .fold(0.0, f64::max)
        + 30.0;
    let mut points: Vec<(f64, f64)> = els
        .iter()
        .filter(|e| e.tag == "circle" || (e.tag == "line" && e.colour() == "#AFAFAF"))
        .map(|e| {
            let p = e.points();
            let n = p.len() as f64;
            (p.iter().map(|q| q.0).sum::<f64>() / n, p.iter().map(|q| q.1).sum::<f64>() / n)
        })
        .filter(|p| p.1 > legend_bottom)
        .collect();
    points.dedup();
    let xs = distinct(points.iter().map(|p| p.0).collect(), 1.0);
    let ys = distinct(points.iter().map(|p| p.1).collect(), 1.0);
    assert!(xs.len() == 3 && evenly_spaced(&xs, 1.0), "x_cs columns evenly spaced (linear): {xs:?}");
    assert!(ys.len() == 3 && evenly_spaced(&ys, 1.0), "k3 rows evenly spaced (log): {ys:?}");
    one_swatch_per_entry(&els, &["infeasible (", "feasible S1 ("], "map");

    // Response over (x_cs, k3): one curve per x_cs, each with increasing x (no saw-tooth), and a
    // legend entry with one line swatch per x_cs.
    let els = elements(&svgs["response"]);
    let solid: Vec<&El> =
        els.iter().filter(|e| e.tag == "polyline" && e.attrs.get("stroke-width").is_some_and(|w| w == "3")).collect();
    // The r curves span the plot (10⁴ … 10⁶ N/m); the dashes of the force curves are short.
    let span = |e: &El| e.points().last().unwrap().0 - e.points()[0].0;
    let long: Vec<&&El> = solid.iter().filter(|e| span(e) > 500.0).collect();
    assert_eq!(long.len(), 3, "three r curves of three points each");
    for e in &long {
        let x: Vec<f64> = e.points().iter().map(|p| p.0).collect();
        assert!(x.windows(2).all(|w| w[1] > w[0]), "a curve runs left to right: {x:?}");
    }
    one_swatch_per_entry(
        &els,
        &["r at the RS, left axis", "force k3·r relative", "x_cs = 0.1 mm", "x_cs = 0.2 mm", "x_cs = 0.3 mm"],
        "response",
    );
}

#[test]
fn shipped_figures_have_one_swatch_per_legend_entry_and_readable_labels() {
    let dir = TempDir::new("fig8");
    let svgs = follicle_figures(&default_studies_dir().join("fig8.ron"), &dir.0);
    let els = elements(&svgs["fig8b_response"]);
    one_swatch_per_entry(&els, &["r at the RS, left axis", "force k3·r relative"], "fig8b");
    assert_eq!(texts(&els, "r at the RS (µm), solid").len(), 1, "axis label with unit");
    for (stem, svg) in &svgs {
        assert!(!svg.contains("r_rs") && !svg.contains("force_k3"), "{stem}: internal names in the figure");
    }
}

#[test]
fn heat_map_axes_follow_the_spacing_of_the_values() {
    let dir = TempDir::new("cantilever");
    let study = model_path("studies/cantilever.ron");
    let argv = ["fem", "study", study.to_str().unwrap(), "--out", dir.0.to_str().unwrap()];
    run::<fem_model::NoPlugin>(Cli::try_parse_from(argv).unwrap().command).unwrap();
    let els = elements(&std::fs::read_to_string(dir.0.join("tip_map.svg")).unwrap());
    // The cells: 5 E values (log-spaced, 70–210 GPa) × 4 lengths (linear, 0.5–2 m). On axes that
    // follow the spacing every cell is as wide and as tall as the others (±1 px rounding); E
    // drawn linear made the cells' widths grow with E (ratio 3^(1/4) ≈ 1.32 from one to the next).
    let cells: Vec<&El> = els
        .iter()
        .filter(|e| e.tag == "rect" && e.attrs.get("stroke").is_some_and(|s| s == "none") && e.num("width") > 40.0)
        .filter(|e| e.num("width") < 400.0 && e.num("height") > 40.0)
        .collect();
    assert_eq!(cells.len(), 20, "one cell per grid point");
    let w: Vec<f64> = cells.iter().map(|e| e.num("width")).collect();
    let h: Vec<f64> = cells.iter().map(|e| e.num("height")).collect();
    let spread =
        |v: &[f64]| v.iter().fold(f64::NEG_INFINITY, |m, x| m.max(*x)) - v.iter().fold(f64::INFINITY, |m, x| m.min(*x));
    assert!(spread(&w) <= 2.0, "cell widths {w:?}");
    assert!(spread(&h) <= 2.0, "cell heights {h:?}");
    assert_eq!(texts(&els, "E (GPa)").len(), 1);
    assert_eq!(texts(&els, "length (m)").len(), 1);
}

#[test]
fn mode_shape_legend_covers_no_data_and_frequencies_have_four_digits() {
    let dir = TempDir::new("modes");
    let model = model_path("luo2021-dynamic.ron");
    let argv = ["follicle", "modal", model.to_str().unwrap(), "--out", dir.0.to_str().unwrap()];
    run::<Follicle>(Cli::try_parse_from(argv).unwrap().command).unwrap();
    let els = elements(&std::fs::read_to_string(dir.0.join("mode_shapes.svg")).unwrap());
    let border = els
        .iter()
        .find(|e| e.tag == "rect" && e.attrs.get("stroke").is_some_and(|s| s == "#B4B4B4"))
        .expect("a legend box");
    let [(x0, y0), (x1, y1)] = border.points()[..] else { unreachable!() };
    // The data: every curve of more than two vertices (the swatches are two-point lines inside
    // the box). Their segments, sampled every pixel, stay out of the box.
    let curves: Vec<&El> = els.iter().filter(|e| e.tag == "polyline" && e.points().len() > 2).collect();
    assert!(curves.len() >= 6, "{} mode curves", curves.len());
    for c in &curves {
        for w in c.points().windows(2) {
            let ((ax, ay), (bx, by)) = (w[0], w[1]);
            let n = (bx - ax).abs().max((by - ay).abs()).ceil().max(1.0) as usize;
            for k in 0..=n {
                let t = k as f64 / n as f64;
                let (x, y) = (ax + (bx - ax) * t, ay + (by - ay) * t);
                assert!(!(x > x0 && x < x1 && y > y0 && y < y1), "a mode curve at ({x}, {y}) inside the legend box");
            }
        }
    }
    // The whole model: the axis reaches the whisker's free end at 1.5 mm, past the entrance.
    assert!(!texts(&els, "1.4").is_empty(), "x axis past the entrance (1 mm)");
    // Frequencies with four significant digits and a prefix: "mode 1: 81.74 kHz".
    let modes: Vec<&El> = els.iter().filter(|e| e.tag == "text" && e.text.starts_with("mode ")).collect();
    assert!(modes.len() >= 6, "{} mode entries", modes.len());
    for m in modes {
        let value = m.text.split(": ").nth(1).unwrap().split(' ').next().unwrap();
        let digits = value.chars().filter(|c| c.is_ascii_digit()).collect::<String>();
        assert_eq!(digits.trim_start_matches('0').len(), 4, "{:?}: four significant digits", m.text);
    }
    one_swatch_per_entry(&els, &["mode 1:", "mode 2:", "mode 6:"], "mode_shapes");
}

#[test]
fn r_xt_csv_is_evenly_sampled_in_time() {
    let dir = TempDir::new("rxt");
    let model = model_path("luo2021-dynamic.ron");
    let argv = [
        "follicle",
        "transient",
        model.to_str().unwrap(),
        "--t-end",
        "5e-3",
        "--dt",
        "1e-5",
        "--out",
        dir.0.to_str().unwrap(),
    ];
    run::<Follicle>(Cli::try_parse_from(argv).unwrap().command).unwrap();
    let csv = std::fs::read_to_string(dir.0.join("r_xt.csv")).unwrap();
    let mut lines = csv.lines();
    assert_eq!(lines.next(), Some("t_s,x_m,r_m"));
    let t = distinct(lines.map(|l| l.split(',').next().unwrap().parse::<f64>().unwrap()).collect(), 1e-12);
    // 500 steps: every second one, 251 frames, one Δt = 20 µs throughout (to rounding of t).
    assert_eq!(t.len(), 251, "{} frames", t.len());
    assert!(t.windows(2).all(|w| ((w[1] - w[0]) - 2e-5).abs() < 1e-9), "uneven Δt in r_xt.csv");
}

#[test]
fn every_gallery_command_parses_and_names_existing_files() {
    let readme = std::fs::read_to_string(model_path("../README.md")).unwrap();
    let start = readme.find("| figure | files | command |").expect("the gallery table");
    let rows: Vec<&str> = readme[start..].lines().skip(2).take_while(|l| l.starts_with('|')).collect();
    assert!(rows.len() >= 18, "{} gallery rows", rows.len());
    for row in rows {
        let command = row.trim_end_matches(" |").rsplit(" | ").next().unwrap().trim_matches('`');
        let argv: Vec<&str> = command.split_whitespace().collect();
        assert!(["fem", "follicle"].contains(&argv[0]), "{command}: runs fem or follicle");
        if argv[..2] == ["follicle", "reproduce"] {
            use clap::Args as _;
            let reproduce = follicle_model::reproduce::ReproduceArgs::augment_args(clap::Command::new("reproduce"));
            reproduce.try_get_matches_from(&argv[1..]).unwrap_or_else(|e| panic!("{command}: {e}"));
        } else {
            Cli::try_parse_from(&argv).unwrap_or_else(|e| panic!("{command}: {e}"));
        }
        for arg in argv.iter().filter(|a| a.ends_with(".ron")) {
            assert!(model_path(&format!("../{arg}")).exists(), "{command}: {arg} does not exist");
        }
        assert!(command.contains("--out out/"), "{command}: writes under out/");
    }
}
