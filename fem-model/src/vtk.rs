//! ParaView / VTK export: a model and its results as VTK XML unstructured grids (`.vtu`,
//! ASCII, Float64) and time series as ParaView collections (`.pvd`).
//!
//! Every element is a cell: a two-node element a line (VTK type 3), a one-node element
//! (a point mass) a vertex (type 1), more nodes a poly-line (type 4). Nodes are points at
//! their positions in m ([`node_position`]). Point data: `displacement_m` (3 components,
//! u_x, u_y, u_z in m), `rotation_rad` (3 components, rotations about x, y, z in rad) and
//! `node_index` (the model's node order). Cell data: `element_index` (file order, as in
//! `solution.json`'s `end_forces`), `kind` (an element-kind code, [`kind_code`]), and the end
//! forces in each element's local frame (2 components each, the `from` then the `to` end):
//! `axial_force_N`, `shear_force_N`, `moment_N_m`. A DOF the model does not number reads 0.
//! Field data `deformation_scale` is the factor the points were moved by (0 in an undeformed
//! grid; dimensionless for displacements, m per unit for peak-normalized mode shapes).

use std::fmt::Write as _;
use std::path::Path;

use fem_core::{DofKind, Modes};

use crate::elements::ElementSpec;
use crate::error::ModelError;
use crate::model::{Instance, Model};
use crate::output::{ensure_dir, write_atomic};
use crate::plugin::Variants as _;
use crate::results::end_forces_of;

/// A node's position in m, `[x, y, z]`: the one place the export reads node coordinates.
pub fn node_position(instance: &Instance, node: usize) -> [f64; 3] {
    instance.position(fem_core::NodeId(node))
}

/// A named data array: `components` values per tuple, tuples in point or cell order.
#[derive(Debug, Clone, PartialEq)]
pub struct Field {
    /// Array name (with its SI unit).
    pub name: String,
    /// Values per tuple (1 or 3, 2 for the two element ends).
    pub components: usize,
    /// The values, tuple after tuple.
    pub values: Vec<f64>,
    /// Whether the values are integers (written as Int32).
    pub integer: bool,
}

/// The code of the `kind` cell array: the position of the element's kind in the model file's
/// list of kinds ([`ElementSpec::NAMES`], in declaration order).
pub fn kind_code(model: &Model, element: usize) -> usize {
    let name = model.elements()[element].kind.kind_name();
    ElementSpec::NAMES.iter().position(|k| *k == name).unwrap_or(ElementSpec::NAMES.len())
}

/// Nodal displacements and rotations of the DOF vector `u` (m, rad).
pub fn nodal_fields(model: &Model, u: &[f64]) -> [Field; 2] {
    let n = model.node_names().len();
    let mut disp = vec![0.0; 3 * n];
    let mut rot = vec![0.0; 3 * n];
    for (i, dof) in model.dof_map().dofs().iter().enumerate() {
        let node = dof.node.0;
        match dof.kind {
            DofKind::Ux => disp[3 * node] = u[i],
            DofKind::Uy => disp[3 * node + 1] = u[i],
            DofKind::Uz => disp[3 * node + 2] = u[i],
            DofKind::Rx => rot[3 * node] = u[i],
            DofKind::Ry => rot[3 * node + 1] = u[i],
            DofKind::Rz => rot[3 * node + 2] = u[i],
        }
    }
    [
        Field { name: "displacement_m".into(), components: 3, values: disp, integer: false },
        Field { name: "rotation_rad".into(), components: 3, values: rot, integer: false },
    ]
}

/// End forces of every element at the DOF vector `u` (N, N·m, local frames).
pub fn element_fields(model: &Model, instance: &Instance, u: &[f64]) -> Vec<Field> {
    let forces: Vec<_> = (0..model.elements().len()).map(|e| end_forces_of(model, instance, u, e)).collect();
    let pick = |name: &str, f: &dyn Fn(&crate::results::EndForces) -> [f64; 2]| Field {
        name: name.into(),
        components: 2,
        values: forces.iter().flat_map(f).collect(),
        integer: false,
    };
    vec![pick("axial_force_N", &|f| f.axial), pick("shear_force_N", &|f| f.shear), pick("moment_N_m", &|f| f.moment)]
}

/// A scale that makes the largest translation in `u` about 5 % of the model's extent, rounded
/// down to 1, 2 or 5 × 10ⁿ (1 when there is nothing to see or it is visible already).
pub fn deformation_scale(model: &Model, instance: &Instance, u: &[f64]) -> f64 {
    let extent = extent(model, instance);
    let peak = translation_peak(model, u);
    if !(peak > 0.0 && extent > 0.0) || peak >= 0.05 * extent {
        return 1.0;
    }
    let raw = 0.05 * extent / peak;
    let decade = 10f64.powf(raw.log10().floor());
    let mantissa = [5.0, 2.0, 1.0].into_iter().find(|m| m * decade <= raw).unwrap_or(1.0);
    mantissa * decade
}

/// The largest side of the box around the nodes, in m.
pub fn extent(model: &Model, instance: &Instance) -> f64 {
    let n = model.node_names().len();
    let (lo, hi) = (0..n).map(|i| node_position(instance, i)).fold(([f64::MAX; 3], [f64::MIN; 3]), |(lo, hi), p| {
        (std::array::from_fn(|k| lo[k].min(p[k])), std::array::from_fn(|k| hi[k].max(p[k])))
    });
    (0..3).map(|k| hi[k] - lo[k]).fold(0.0_f64, f64::max)
}

/// What a DOF vector on a grid stands for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Shape {
    /// Displacements in m and rad: point data `displacement_m`, `rotation_rad` and the end
    /// forces as cell data.
    Displacement,
    /// A mode shape scaled to a peak translation of 1: point data `mode_translation` and
    /// `mode_rotation` (rad per unit peak translation), no forces.
    Mode,
}

/// The model as a VTK unstructured grid with the DOF vector `u` as point data (and, for
/// displacements, the end forces as cell data), its points moved by `scale` × the translations
/// (`u = None`: the undeformed model, no results). `field_data` adds named numbers.
pub fn model_grid(
    model: &Model,
    instance: &Instance,
    u: Option<(&[f64], Shape)>,
    scale: f64,
    field_data: &[(&str, f64)],
) -> String {
    let n = model.node_names().len();
    let mut points: Vec<[f64; 3]> = (0..n).map(|i| node_position(instance, i)).collect();
    let mut point_data = vec![Field {
        name: "node_index".into(),
        components: 1,
        values: (0..n).map(|i| i as f64).collect(),
        integer: true,
    }];
    let elements = model.elements().len();
    let mut cell_data = vec![
        Field {
            name: "element_index".into(),
            components: 1,
            values: (0..elements).map(|e| e as f64).collect(),
            integer: true,
        },
        Field {
            name: "kind".into(),
            components: 1,
            values: (0..elements).map(|e| kind_code(model, e) as f64).collect(),
            integer: true,
        },
    ];
    if let Some((u, shape)) = u {
        let [mut disp, mut rot] = nodal_fields(model, u);
        for (p, d) in points.iter_mut().zip(disp.values.chunks(3)) {
            for k in 0..3 {
                p[k] += scale * d[k];
            }
        }
        match shape {
            Shape::Displacement => cell_data.extend(element_fields(model, instance, u)),
            Shape::Mode => {
                disp.name = "mode_translation".into();
                rot.name = "mode_rotation".into();
            }
        }
        point_data.extend([disp, rot]);
    }
    let cells: Vec<Vec<usize>> =
        model.elements().iter().map(|e| e.compiled.nodes.iter().map(|n| n.0).collect()).collect();
    let mut fields = vec![("deformation_scale", scale)];
    fields.extend_from_slice(field_data);
    unstructured_grid(&points, &cells, &point_data, &cell_data, &fields)
}

/// A VTK XML `UnstructuredGrid` document (ASCII, shortest round-trip decimal numbers).
pub fn unstructured_grid(
    points: &[[f64; 3]],
    cells: &[Vec<usize>],
    point_data: &[Field],
    cell_data: &[Field],
    field_data: &[(&str, f64)],
) -> String {
    let mut s = String::new();
    s.push_str("<?xml version=\"1.0\"?>\n");
    s.push_str(
        "<VTKFile type=\"UnstructuredGrid\" version=\"1.0\" byte_order=\"LittleEndian\" header_type=\"UInt64\">\n",
    );
    s.push_str("<UnstructuredGrid>\n<FieldData>\n");
    for (name, value) in field_data {
        array(&mut s, "Float64", name, 1, [*value]);
    }
    s.push_str("</FieldData>\n");
    let _ = writeln!(s, "<Piece NumberOfPoints=\"{}\" NumberOfCells=\"{}\">", points.len(), cells.len());
    s.push_str("<PointData>\n");
    for f in point_data {
        array(&mut s, if f.integer { "Int32" } else { "Float64" }, &f.name, f.components, f.values.iter().copied());
    }
    s.push_str("</PointData>\n<CellData>\n");
    for f in cell_data {
        array(&mut s, if f.integer { "Int32" } else { "Float64" }, &f.name, f.components, f.values.iter().copied());
    }
    s.push_str("</CellData>\n<Points>\n");
    array(&mut s, "Float64", "Points", 3, points.iter().flatten().copied());
    s.push_str("</Points>\n<Cells>\n");
    array(&mut s, "Int64", "connectivity", 1, cells.iter().flatten().map(|&i| i as f64));
    let offsets = cells.iter().scan(0, |acc, c| {
        *acc += c.len();
        Some(*acc as f64)
    });
    array(&mut s, "Int64", "offsets", 1, offsets);
    let types = cells.iter().map(|c| match c.len() {
        1 => 1.0,
        2 => 3.0,
        _ => 4.0,
    });
    array(&mut s, "UInt8", "types", 1, types);
    s.push_str("</Cells>\n</Piece>\n</UnstructuredGrid>\n</VTKFile>\n");
    s
}

fn array(s: &mut String, ty: &str, name: &str, components: usize, values: impl IntoIterator<Item = f64>) {
    let _ = write!(s, "<DataArray type=\"{ty}\" Name=\"{name}\" NumberOfComponents=\"{components}\" format=\"ascii\">");
    for (i, v) in values.into_iter().enumerate() {
        if i > 0 {
            s.push(' ');
        }
        // Exported values are finite (the solvers refuse otherwise); 0 guards a stray one.
        let v = if v.is_finite() { v } else { 0.0 };
        if ty == "Float64" {
            let _ = write!(s, "{v:e}");
        } else {
            let _ = write!(s, "{}", v as i64);
        }
    }
    s.push_str("</DataArray>\n");
}

/// A ParaView collection (`.pvd`) of `(time in s, file relative to the .pvd)` entries.
pub fn collection(entries: &[(f64, String)]) -> String {
    let mut s = String::from("<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"0.1\">\n<Collection>\n");
    for (t, file) in entries {
        let _ = writeln!(s, "<DataSet timestep=\"{t:e}\" group=\"\" part=\"0\" file=\"{file}\"/>");
    }
    s.push_str("</Collection>\n</VTKFile>\n");
    s
}

/// Writes `model.vtu` (undeformed, with the results as point and cell data, for ParaView's
/// "Warp By Vector") and `deformed.vtu` (points moved by the deformation scale) into `dir`;
/// returns the scale.
pub fn write_static(dir: &Path, model: &Model, instance: &Instance, u: &[f64]) -> Result<f64, ModelError> {
    let scale = deformation_scale(model, instance, u);
    let shape = Some((u, Shape::Displacement));
    write_atomic(&dir.join("model.vtu"), model_grid(model, instance, shape, 0.0, &[]).as_bytes())?;
    write_atomic(&dir.join("deformed.vtu"), model_grid(model, instance, shape, scale, &[]).as_bytes())?;
    Ok(scale)
}

/// Writes `modes.pvd` and `modes/mode_NN.vtu` into `dir`: one grid per mode with the shape
/// scaled to a peak translation of 1 (dimensionless), its points moved by a tenth of the model's
/// extent per unit (`deformation_scale`, m); ParaView's time step is the mode number.
pub fn write_modes(dir: &Path, model: &Model, instance: &Instance, modes: &Modes) -> Result<(), ModelError> {
    ensure_dir(&dir.join("modes"))?;
    let mut entries = Vec::new();
    for (j, shape) in modes.shapes.iter().enumerate() {
        let peak = translation_peak(model, shape);
        let unit: Vec<f64> = shape.iter().map(|v| if peak > 0.0 { v / peak } else { *v }).collect();
        let scale = 0.1 * extent(model, instance);
        let fields = [("mode", (j + 1) as f64), ("frequency_Hz", modes.frequencies_hz[j])];
        let file = format!("modes/mode_{:02}.vtu", j + 1);
        let grid = model_grid(model, instance, Some((&unit, Shape::Mode)), scale, &fields);
        write_atomic(&dir.join(&file), grid.as_bytes())?;
        entries.push(((j + 1) as f64, file));
    }
    write_atomic(&dir.join("modes.pvd"), collection(&entries).as_bytes())
}

/// The most frames a transient export writes; longer runs are thinned evenly.
pub const MAX_FRAMES: usize = 1000;

/// Writes `timeseries.pvd` and `timeseries/step_NNNNNN.vtu` for the steps `frames` (indices
/// into `t` and `u`), points moved by one deformation scale for the whole run.
pub fn write_transient(
    dir: &Path,
    model: &Model,
    instance: &Instance,
    t: &[f64],
    u: &[Vec<f64>],
    frames: &[usize],
) -> Result<f64, ModelError> {
    ensure_dir(&dir.join("timeseries"))?;
    let peak_step = frames
        .iter()
        .copied()
        .max_by(|&a, &b| translation_peak(model, &u[a]).total_cmp(&translation_peak(model, &u[b])));
    let scale = peak_step.map_or(1.0, |k| deformation_scale(model, instance, &u[k]));
    write_atomic(&dir.join("model.vtu"), model_grid(model, instance, None, 0.0, &[]).as_bytes())?;
    let mut entries = Vec::with_capacity(frames.len());
    for &k in frames {
        let file = format!("timeseries/step_{k:06}.vtu");
        let grid = model_grid(model, instance, Some((&u[k], Shape::Displacement)), scale, &[("time_s", t[k])]);
        write_atomic(&dir.join(&file), grid.as_bytes())?;
        entries.push((t[k], file));
    }
    write_atomic(&dir.join("timeseries.pvd"), collection(&entries).as_bytes())?;
    Ok(scale)
}

fn translation_peak(model: &Model, u: &[f64]) -> f64 {
    model
        .dof_map()
        .dofs()
        .iter()
        .zip(u)
        .filter(|(d, _)| !d.kind.is_rotation())
        .fold(0.0_f64, |m, (_, v)| m.max(v.abs()))
}
