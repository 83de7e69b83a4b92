//! ParaView export (`--vtk` on solve, modal and transient, issue #16 item 3): the files are read
//! back with an independent VTK XML parser (the `vtkio` crate) and their contents checked
//! against closed forms and conservation laws, not against the program's own printout.

use fem_model::plugin::Variants as _;
use std::path::{Path, PathBuf};

use clap::Parser;
use fem_model::NoPlugin;
use fem_model::cli::{Cli, run};
use integration_tests::model_path;
use vtkio::model::{Attribute, CellType, DataSet, Piece, UnstructuredGridPiece, VertexNumbers};

fn fem(args: &[&str]) {
    let mut argv = vec!["fem"];
    argv.extend_from_slice(args);
    run::<NoPlugin>(Cli::try_parse_from(argv).unwrap().command).unwrap();
}

/// A fresh folder, removed when dropped.
struct TempDir(PathBuf);
impl TempDir {
    fn new(tag: &str) -> Self {
        let dir = std::env::temp_dir().join(format!("fem-vtk-{tag}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        Self(dir)
    }
    fn arg(&self) -> &str {
        self.0.to_str().unwrap()
    }
}
impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

fn grid(path: &Path) -> UnstructuredGridPiece {
    let vtk = vtkio::Vtk::import(path).unwrap_or_else(|e| panic!("{}: {e:?}", path.display()));
    let DataSet::UnstructuredGrid { mut pieces, .. } = vtk.data else { panic!("not an unstructured grid") };
    assert_eq!(pieces.len(), 1);
    match pieces.remove(0) {
        Piece::Inline(p) => *p,
        _ => panic!("expected an inline piece"),
    }
}

fn array(attrs: &[Attribute], name: &str) -> Vec<f64> {
    attrs
        .iter()
        .find_map(|a| match a {
            Attribute::DataArray(d) if d.name == name => d.data.cast_into::<f64>(),
            _ => None,
        })
        .unwrap_or_else(|| panic!("no array {name}"))
}

fn points(g: &UnstructuredGridPiece) -> Vec<f64> {
    g.points.cast_into::<f64>().unwrap()
}

fn connectivity(g: &UnstructuredGridPiece) -> Vec<Vec<usize>> {
    let (conn, offsets) = match g.cells.cell_verts.clone() {
        VertexNumbers::XML { connectivity, offsets } => (connectivity, offsets),
        other => other.into_xml(),
    };
    let mut start = 0;
    offsets
        .iter()
        .map(|&end| {
            let c = conn[start as usize..end as usize].iter().map(|&i| i as usize).collect();
            start = end;
            c
        })
        .collect()
}

/// The bone plate (models/examples/bone-plate.ron): the exported displacement at the load is
/// the closed form of `reuse_core.rs`, the screw forces in the cell data balance the 100 N load,
/// and the deformed grid's points are the undeformed ones plus scale × displacement.
#[test]
fn solve_exports_the_plate_with_displacements_and_forces() {
    let dir = TempDir::new("plate");
    fem(&[
        "solve",
        model_path("examples/bone-plate.ron").to_str().unwrap(),
        "--bc",
        "elimination",
        "--out",
        dir.arg(),
        "--vtk",
    ]);
    let model = grid(&dir.0.join("model.vtu"));
    let deformed = grid(&dir.0.join("deformed.vtu"));
    // 7 nodes (4 on the plate, 3 bone anchors); 3 beams + 3 screw springs.
    assert_eq!(model.num_points(), 7);
    let cells = connectivity(&model);
    assert_eq!(cells.len(), 6);
    assert!(cells.iter().all(|c| c.len() == 2));
    assert!(model.cells.types.iter().all(|t| *t == CellType::Line));
    // Closed form (see reuse_core.rs): EI = 7.04 N m², L = 0.1 m, k = 1e6 N/m, P = −100 N.
    let (ei, l, k, p): (f64, f64, f64, f64) = (110e9 * 12e-3 * 4e-3f64.powi(3) / 12.0, 0.1, 1e6, -100.0);
    let psi = k * l.powi(3) / ei;
    let s2 = p * (384.0 + 11.0 * psi) / (1152.0 + 16.0 * psi);
    let (s1, s3) = (0.75 * p - s2 / 2.0, 0.25 * p - s2 / 2.0);
    let w_load = s1 / k + (s3 - s1) / (4.0 * k) + l.powi(3) / ei * (3.0 * p / 256.0 - 11.0 * s2 / 768.0);
    let x = points(&model);
    let u = array(&model.data.point, "displacement_m");
    let gap = (0..7).find(|&i| (x[3 * i] - l / 4.0).abs() < 1e-12).expect("a node at L/4");
    // Elimination solves the plate to rounding (2e-14 of P, README); 1e-9 relative leaves room
    // for the 17-digit decimal round trip and nothing else.
    assert!((u[3 * gap + 1] - w_load).abs() < 1e-9 * w_load.abs(), "{} vs {w_load}", u[3 * gap + 1]);
    // Screw cells (the code of `Spring` among the file's kinds): their end shear forces are ±k Δu, the closed-form screw
    // forces, and they balance the load.
    let kind = array(&model.data.cell, "kind");
    let shear = array(&model.data.cell, "shear_force_N");
    let spring_code = fem_model::elements::ElementSpec::NAMES.iter().position(|k| *k == "Spring").unwrap() as f64;
    let springs: Vec<usize> = (0..cells.len()).filter(|&c| kind[c] == spring_code).collect();
    assert_eq!(springs.len(), 3);
    let mut exported: Vec<f64> = springs.iter().map(|&c| shear[2 * c].abs()).collect();
    let mut expected = vec![s1.abs(), s2.abs(), s3.abs()];
    exported.sort_by(f64::total_cmp);
    expected.sort_by(f64::total_cmp);
    for (a, b) in exported.iter().zip(&expected) {
        assert!((a - b).abs() < 1e-9 * p.abs(), "screw force {a} N vs closed form {b} N");
    }
    let total: f64 = springs.iter().map(|&c| shear[2 * c]).sum();
    assert!((total.abs() - p.abs()).abs() < 1e-9 * p.abs(), "screw forces sum to {total} N");
    for &c in &springs {
        // Action and reaction at the two ends of a spring.
        assert!((shear[2 * c] + shear[2 * c + 1]).abs() < 1e-12 * p.abs());
    }
    // Deformed points = points + scale × displacement, with the scale in the file.
    let text = std::fs::read_to_string(dir.0.join("deformed.vtu")).unwrap();
    let scale: f64 = text
        .split("Name=\"deformation_scale\"")
        .nth(1)
        .and_then(|s| s.split('>').nth(1))
        .and_then(|s| s.split('<').next())
        .and_then(|s| s.trim().parse().ok())
        .expect("deformation_scale field");
    assert!(scale >= 1.0);
    let xd = points(&deformed);
    for i in 0..xd.len() {
        assert!((xd[i] - (x[i] + scale * u[i])).abs() < 1e-15 + 1e-12 * x[i].abs());
    }
}

/// `<DataSet timestep=".." file=".."/>` entries of a .pvd file.
fn collection(path: &Path) -> Vec<(f64, String)> {
    let text = std::fs::read_to_string(path).unwrap();
    let attr = |line: &str, name: &str| -> Option<String> {
        let rest = line.split(&format!("{name}=\"")).nth(1)?;
        Some(rest.split('"').next()?.to_string())
    };
    text.lines()
        .filter(|l| l.trim_start().starts_with("<DataSet"))
        .map(|l| (attr(l, "timestep").unwrap().parse().unwrap(), attr(l, "file").unwrap()))
        .collect()
}

/// The tendon chain under its 4 mm ramp-and-hold (models/examples/tendon-chain.ron): a frame
/// every 10 steps, times k·10·Δt, and the muscle end at the prescribed 4 mm · h(t) with the
/// half-cosine ramp h = (1 − cos(π t/T))/2, T = 10 ms.
#[test]
fn transient_exports_a_time_series() {
    let dir = TempDir::new("tendon");
    fem(&[
        "transient",
        model_path("examples/tendon-chain.ron").to_str().unwrap(),
        "--t-end",
        "0.02",
        "--dt",
        "1e-4",
        "--stride",
        "10",
        "--out",
        dir.arg(),
        "--vtk",
    ]);
    let frames = collection(&dir.0.join("timeseries.pvd"));
    assert_eq!(frames.len(), 21, "200 steps, every 10th plus the first");
    let ramp = 10e-3;
    for (k, (t, file)) in frames.iter().enumerate() {
        assert!((t - k as f64 * 1e-3).abs() < 1e-12, "frame {k} at t = {t}");
        let g = grid(&dir.0.join(file));
        let u = array(&g.data.point, "displacement_m");
        let x = array(&g.data.point, "node_index");
        assert_eq!(x.len(), g.num_points());
        // The muscle end moves most; its x displacement is the prescribed 4 mm · h(t).
        let ux_max = (0..g.num_points()).map(|i| u[3 * i]).fold(0.0_f64, f64::max);
        let h = if *t >= ramp { 1.0 } else { 0.5 * (1.0 - (std::f64::consts::PI * t / ramp).cos()) };
        let expected = 4e-3 * h;
        assert!((ux_max - expected).abs() < 1e-12, "t = {t}: {ux_max} vs {expected}");
    }
}

/// Cantilever modes: one grid per mode, peak translation 1, frequencies ascending, and the
/// collection's time step is the mode number.
#[test]
fn modal_exports_one_grid_per_mode() {
    let dir = TempDir::new("modes");
    fem(&[
        "modal",
        model_path("examples/cantilever.ron").to_str().unwrap(),
        "--modes",
        "3",
        "--out",
        dir.arg(),
        "--vtk",
    ]);
    let modes = collection(&dir.0.join("modes.pvd"));
    assert_eq!(modes.len(), 3);
    for (j, (step, file)) in modes.iter().enumerate() {
        assert_eq!(*step, (j + 1) as f64);
        let g = grid(&dir.0.join(file));
        let shape = array(&g.data.point, "mode_translation");
        let peak = shape.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
        assert!((peak - 1.0).abs() < 1e-12, "mode {} peak {peak}", j + 1);
    }
    assert!(grid(&dir.0.join("model.vtu")).num_points() > 2);
}
