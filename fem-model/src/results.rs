//! Generic results of a solved model: DOF values, spring forces, reactions and element end
//! forces, SI units.
//!
//! Sign conventions (one everywhere: `solve`, `--json`, studies):
//! - a spring's force is k·(u_to − u_from): **tension positive**, i.e. positive when the
//!   spring is stretched (its `to` node moved further along the DOF than its `from` node);
//! - a reaction is the force (N) or moment (N·m) the constraint applies to the model;
//! - element end forces are the forces and moments the nodes apply to the element, in the
//!   element's local frame, K_l·u_l minus the consistent nodal loads of the element's
//!   distributed load, i.e. including its fixed-end forces (for the straight x-axis beams of a `Line` model: shear
//!   along y, moment about z; for `Plane` and `Space` frames: axial along the member's local x,
//!   shear along local y, moment about local z, and in Space torsion about local x and the
//!   second pair, shear along local z and moment about local y).

use fem_core::{Dof, DofKind, Element};
use serde::Serialize;

use crate::error::ModelError;
use crate::model::{AnyElement, Instance, Model, Solution};

/// The force in one spring.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SpringForce {
    /// Element name.
    pub name: String,
    /// Stiffness, in N/m.
    pub stiffness: f64,
    /// Elongation u_to − u_from, in m.
    pub elongation: f64,
    /// Force k·(u_to − u_from), in N, tension positive.
    pub force: f64,
}

/// The reaction at one constrained DOF.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Reaction {
    /// The DOF, as "node kind".
    pub dof: String,
    /// Prescribed value, in m or rad.
    pub prescribed: f64,
    /// Reaction force (N) or moment (N·m) applied by the constraint.
    pub value: f64,
    /// "N" or "N m".
    pub unit: &'static str,
}

/// The end forces of one element, in its local frame (see the module doc for signs).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct EndForces {
    /// Element name.
    pub name: String,
    /// Axial force at the `from` and `to` ends, in N (0 for elements without an axial DOF).
    pub axial: [f64; 2],
    /// Shear force at the two ends, in N.
    pub shear: [f64; 2],
    /// Moment at the two ends, in N·m.
    pub moment: [f64; 2],
    /// Space frames only: torsion about local x at the two ends, in N·m.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub torsion: Option<[f64; 2]>,
    /// Space frames only: shear along local z at the two ends, in N.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub shear_z: Option<[f64; 2]>,
    /// Space frames only: moment about local y at the two ends, in N·m.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub moment_y: Option<[f64; 2]>,
}

/// Which end of an element.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Deserialize, Serialize)]
pub enum End {
    /// The `from` node (or the single node).
    From,
    /// The `to` node.
    To,
}

/// A component of an element's end forces.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Deserialize, Serialize)]
pub enum Component {
    /// Axial force, N.
    Axial,
    /// Shear force, N.
    Shear,
    /// Moment, N·m.
    Moment,
}

impl Component {
    /// The SI unit.
    pub fn unit(self) -> &'static str {
        match self {
            Component::Axial | Component::Shear => "N",
            Component::Moment => "N m",
        }
    }
}

impl EndForces {
    /// One component at one end.
    pub fn get(&self, end: End, component: Component) -> f64 {
        let i = match end {
            End::From => 0,
            End::To => 1,
        };
        match component {
            Component::Axial => self.axial[i],
            Component::Shear => self.shear[i],
            Component::Moment => self.moment[i],
        }
    }
}

/// Spring forces of a solved instance, in element order.
pub fn spring_forces(model: &Model, solution: &Solution) -> Vec<SpringForce> {
    (0..model.elements().len()).filter_map(|e| spring_force(model, solution, e)).collect()
}

/// The force in element `e` if it is a spring (tension positive), else None.
pub fn spring_force(model: &Model, solution: &Solution, e: usize) -> Option<SpringForce> {
    if let AnyElement::Link(l) = &solution.instance.elements[e] {
        if l.kind != fem_elements::LinkKind::Spring {
            return None;
        }
        let u = element_values(model, solution, l.dofs());
        let elongation = l.elongation(&u);
        return Some(SpringForce {
            name: model.elements()[e].name.clone(),
            stiffness: l.value,
            elongation,
            force: l.value * elongation,
        });
    }
    let AnyElement::Spring(s) = &solution.instance.elements[e] else { return None };
    let dofs = s.dofs();
    let u = |dof| dof_value(model, solution, dof).expect("a spring's DOFs are numbered");
    let (ua, ub) = (u(dofs[0]), u(dofs[1]));
    Some(SpringForce {
        name: model.elements()[e].name.clone(),
        stiffness: s.stiffness,
        elongation: ub - ua,
        force: s.force(ua, ub),
    })
}

/// Reactions of a solved instance, in constraint order.
pub fn reactions(model: &Model, solution: &Solution) -> Vec<Reaction> {
    model
        .constraints()
        .iter()
        .zip(&solution.solution.reactions)
        .zip(&solution.instance.prescribed)
        .map(|((c, &value), &prescribed)| Reaction {
            dof: model.dof_name(c.dof),
            prescribed,
            value,
            unit: if c.dof.kind.is_rotation() { "N m" } else { "N" },
        })
        .collect()
}

/// The value of `dof` in a solution (m or rad), if the model numbers it.
pub fn dof_value(model: &Model, solution: &Solution, dof: Dof) -> Option<f64> {
    model.dof_map().index(dof).map(|i| solution.solution.displacements[i])
}

/// The reaction at `dof` (N or N·m): the sum over the constraints on it; None if unconstrained.
pub fn reaction_at(model: &Model, solution: &Solution, dof: Dof) -> Option<f64> {
    let mut found = None;
    for (c, r) in model.constraints().iter().zip(&solution.solution.reactions) {
        if c.dof == dof {
            *found.get_or_insert(0.0) += r;
        }
    }
    found
}

/// The values (m, rad) of `dofs` in a solution, 0 for a DOF the model does not number.
fn element_values(model: &Model, solution: &Solution, dofs: &[Dof]) -> Vec<f64> {
    let (map, d) = (model.dof_map(), &solution.solution.displacements);
    dofs.iter().map(|&dof| map.index(dof).map_or(0.0, |i| d[i])).collect()
}

/// End forces of an oriented element (frame member or axial link) in its local frame.
fn oriented_end_forces(
    name: String,
    element: &AnyElement,
    u: &[f64],
    load: Option<&fem_elements::MemberLoad>,
) -> Option<EndForces> {
    let mut out = EndForces {
        name,
        axial: [0.0; 2],
        shear: [0.0; 2],
        moment: [0.0; 2],
        torsion: None,
        shear_z: None,
        moment_y: None,
    };
    match element {
        AnyElement::Frame(f) => {
            let q = f.local_end_forces_loaded(u, load);
            let h = q.len() / 2;
            let pair = |k: usize| [q[k], q[h + k]];
            out.axial = pair(0);
            out.shear = pair(1);
            if h == 3 {
                out.moment = pair(2);
            } else {
                out.shear_z = Some(pair(2));
                out.torsion = Some(pair(3));
                out.moment_y = Some(pair(4));
                out.moment = pair(5);
            }
        }
        // The force s·n·(u_b − u_a) pulls node b back and node a forward: −N at a, N at b
        // along the link (for a dashpot the static force is 0).
        AnyElement::Link(l) if l.kind != fem_elements::LinkKind::Dashpot => {
            let n = l.value * l.elongation(u);
            out.axial = [-n, n];
        }
        AnyElement::Link(_) => {}
        _ => return None,
    }
    Some(out)
}

/// End forces of element `index` (K_e·u_e, local frame; see the module doc).
pub fn end_forces(model: &Model, solution: &Solution, index: usize) -> EndForces {
    end_forces_of(model, &solution.instance, &solution.solution.displacements, index)
}

/// End forces of element `index` of `instance` at the DOF vector `d` (m, rad; e.g. one step of
/// a transient run).
pub fn end_forces_of(model: &Model, instance: &Instance, d: &[f64], index: usize) -> EndForces {
    let element = &instance.elements[index];
    let dofs = element.dofs();
    let n = dofs.len();
    let map = model.dof_map();
    let u: Vec<f64> = dofs.iter().map(|&dof| map.index(dof).map_or(0.0, |i| d[i])).collect();
    let load = instance.member_load(index);
    if let Some(f) = oriented_end_forces(model.elements()[index].name.clone(), element, &u, load) {
        return f;
    }
    let mut k = vec![0.0; n * n];
    element.stiffness_into(&mut k);
    let f: Vec<f64> = (0..n).map(|i| (0..n).map(|j| k[i * n + j] * u[j]).sum()).collect();
    let mut out = EndForces {
        name: model.elements()[index].name.clone(),
        axial: [0.0; 2],
        shear: [0.0; 2],
        moment: [0.0; 2],
        torsion: None,
        shear_z: None,
        moment_y: None,
    };
    // The first half of an element's DOFs belongs to its first node (all two-node elements
    // list their DOFs node by node); a one-node element has only a `from` end.
    let first = dofs.first().map(|d| d.node);
    for (dof, value) in dofs.iter().zip(f) {
        let end = usize::from(Some(dof.node) != first);
        match dof.kind {
            DofKind::Ux => out.axial[end] += value,
            DofKind::Uy => out.shear[end] += value,
            DofKind::Rz => out.moment[end] += value,
            // Only oriented elements (handled above) use the other kinds.
            DofKind::Uz | DofKind::Rx | DofKind::Ry => {}
        }
    }
    out
}

/// End forces of every element, in element order.
pub fn all_end_forces(model: &Model, solution: &Solution) -> Vec<EndForces> {
    (0..model.elements().len()).map(|i| end_forces(model, solution, i)).collect()
}

/// The error for a DOF a model does not number.
pub fn no_such_dof(model: &Model, dof: Dof, location: &str) -> ModelError {
    model.invalid(
        location.to_string(),
        format!("{} has no such DOF: no element uses it; name a DOF an element connects", model.dof_name(dof)),
    )
}

/// Internal forces and the displacement along one frame member, sampled at equally spaced
/// stations from its `from` node (SI; signs as [`fem_elements::SectionForces`]: axial tension
/// positive, `moment` = EI_z v'' about local z, `shear` = −d`moment`/ds along local y; in Space
/// `moment_y` = −EI_y w'' about local y, `shear_z` = d`moment_y`/ds, `torsion` about local x).
/// Exact for the member's loading: the values follow from the equilibrium of the part before
/// each station, so with a linearly varying load the moment is cubic along the member.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct MemberForces {
    /// Element name.
    pub name: String,
    /// Member length, in m.
    pub length: f64,
    /// Distance of each station from the `from` node, in m.
    pub s: Vec<f64>,
    /// Undeformed global position (x, y, z) of each station, in m.
    pub position: Vec<[f64; 3]>,
    /// Global displacement (ux, uy, uz) of each station, in m: the shape functions plus the
    /// particular solution of the member's load (exact for a uniform member).
    pub displacement: Vec<[f64; 3]>,
    /// Axial force N, in N (tension positive).
    pub axial: Vec<f64>,
    /// Shear along local y, in N.
    pub shear: Vec<f64>,
    /// Moment about local z, in N·m.
    pub moment: Vec<f64>,
    /// Space only: torsion about local x, in N·m.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub torsion: Option<Vec<f64>>,
    /// Space only: shear along local z, in N.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub shear_z: Option<Vec<f64>>,
    /// Space only: moment about local y, in N·m.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub moment_y: Option<Vec<f64>>,
}

/// Stations per member in `solve --json` and `member_forces.csv`: tenths of the length.
pub const REPORT_STATIONS: usize = 11;

/// The internal forces of element `index` at `stations` (≥ 2) equally spaced points, if it is
/// a frame member (a beam of a `Plane` or `Space` model).
pub fn member_forces(model: &Model, solution: &Solution, index: usize, stations: usize) -> Option<MemberForces> {
    let instance = &solution.instance;
    let AnyElement::Frame(f) = &instance.elements[index] else { return None };
    let u = element_values(model, solution, f.dofs());
    let load = instance.member_load(index);
    let (a, b) = f.nodes();
    let (pa, pb) = (instance.position(a), instance.position(b));
    let space = f.dim() == fem_elements::FrameDim::Space;
    let n = stations.max(2);
    let xis: Vec<f64> = (0..n).map(|k| k as f64 / (n - 1) as f64).collect();
    let sections: Vec<_> = xis.iter().map(|&xi| f.section_forces(&u, load, xi)).collect();
    let pick = |g: &dyn Fn(&fem_elements::SectionForces) -> f64| sections.iter().map(g).collect::<Vec<f64>>();
    let l = f.axes.length;
    Some(MemberForces {
        name: model.elements()[index].name.clone(),
        length: l,
        s: xis.iter().map(|xi| xi * l).collect(),
        position: xis.iter().map(|&xi| std::array::from_fn(|k| pa[k] + xi * (pb[k] - pa[k]))).collect(),
        displacement: xis.iter().map(|&xi| f.displacement(&u, load, xi)).collect(),
        axial: pick(&|s| s.axial),
        shear: pick(&|s| s.shear_y),
        moment: pick(&|s| s.moment_z),
        torsion: space.then(|| pick(&|s| s.torsion)),
        shear_z: space.then(|| pick(&|s| s.shear_z)),
        moment_y: space.then(|| pick(&|s| s.moment_y)),
    })
}

/// [`member_forces`] of every frame member, in element order.
pub fn all_member_forces(model: &Model, solution: &Solution, stations: usize) -> Vec<MemberForces> {
    (0..model.elements().len()).filter_map(|i| member_forces(model, solution, i, stations)).collect()
}

/// `member_forces.csv`: one row per station of every member, SI units in the column names.
pub fn member_forces_csv(members: &[MemberForces]) -> Vec<u8> {
    let space = members.iter().any(|m| m.torsion.is_some());
    let mut header = vec!["element", "s_m", "x_m", "y_m", "z_m", "ux_m", "uy_m", "uz_m", "N_N", "V_N", "M_N_m"];
    if space {
        header.extend(["T_N_m", "Vz_N", "My_N_m"]);
    }
    let mut w = csv::Writer::from_writer(Vec::new());
    w.write_record(&header).expect("in-memory write");
    for m in members {
        for k in 0..m.s.len() {
            let mut row = vec![m.name.clone()];
            let mut nums = vec![m.s[k]];
            nums.extend(m.position[k]);
            nums.extend(m.displacement[k]);
            nums.extend([m.axial[k], m.shear[k], m.moment[k]]);
            for v in [&m.torsion, &m.shear_z, &m.moment_y].into_iter().flatten() {
                nums.push(v[k]);
            }
            row.extend(nums.iter().map(|v| format!("{v:e}")));
            w.write_record(&row).expect("in-memory write");
        }
    }
    w.into_inner().expect("in-memory flush")
}
