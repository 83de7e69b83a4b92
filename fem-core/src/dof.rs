//! Degrees of freedom: node identifiers, DOF kinds and the global numbering.

use std::fmt;

use serde::{Deserialize, Serialize};

use crate::element::Element;
use crate::error::CoreError;

/// Dense index of a node, assigned when a model is built. Names never reach the numerics.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(transparent)]
pub struct NodeId(pub usize);

/// Kind of a nodal degree of freedom in a planar frame.
///
/// The derived order (`Ux < Uy < Rz`) is the order in which the kinds of one node are numbered.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
pub enum DofKind {
    /// Axial translation along x, in m.
    Ux,
    /// Transverse translation along y, in m (the paper's u).
    Uy,
    /// Rotation about z, in rad, counter-clockwise positive (the paper's θ).
    Rz,
}

impl DofKind {
    /// All kinds, in numbering order.
    pub const ALL: [DofKind; 3] = [DofKind::Ux, DofKind::Uy, DofKind::Rz];

    /// Position of this kind in [`DofKind::ALL`].
    pub const fn slot(self) -> usize {
        self as usize
    }

    /// Whether this kind is a rotation (rad) rather than a translation (m).
    pub fn is_rotation(self) -> bool {
        matches!(self, DofKind::Rz)
    }

    /// SI unit of this kind's displacement.
    pub fn unit(self) -> &'static str {
        if self.is_rotation() { "rad" } else { "m" }
    }
}

impl fmt::Display for DofKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            DofKind::Ux => "Ux",
            DofKind::Uy => "Uy",
            DofKind::Rz => "Rz",
        })
    }
}

/// One degree of freedom: a node and a kind.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
pub struct Dof {
    /// The node carrying the DOF.
    pub node: NodeId,
    /// Which displacement component.
    pub kind: DofKind,
}

impl Dof {
    /// A DOF of `kind` at `node`.
    pub const fn new(node: NodeId, kind: DofKind) -> Self {
        Self { node, kind }
    }
}

impl fmt::Display for Dof {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "node #{} {}", self.node.0, self.kind)
    }
}

/// Global DOF numbering: a one-to-one map between [`Dof`]s and equation indices `0..len`.
///
/// Lookup is a dense table indexed by node and kind (node ids are dense by construction), so it
/// costs one memory access and no hashing, and scales to millions of nodes.
#[derive(Debug, Clone, PartialEq)]
pub struct DofMap {
    dofs: Vec<Dof>,
    /// `table[node][kind.slot()]` is the equation index, or `NONE`.
    table: Vec<[u32; 3]>,
}

const NONE: u32 = u32::MAX;

/// Marks every DOF the elements use in a node × kind table.
fn used_table<E: Element>(elements: &[E]) -> Vec<[bool; 3]> {
    let nodes = elements.iter().flat_map(|e| e.dofs().iter().map(|d| d.node.0 + 1)).max().unwrap_or(0);
    let mut used = vec![[false; 3]; nodes];
    for e in elements {
        for d in e.dofs() {
            used[d.node.0][d.kind.slot()] = true;
        }
    }
    used
}

impl DofMap {
    /// Numbers every DOF the elements use, node by node in `NodeId` order and, within a node,
    /// kind by kind in [`DofKind`] order.
    pub fn from_elements<E: Element>(elements: &[E]) -> Self {
        let used = used_table(elements);
        let mut dofs = Vec::new();
        for (node, kinds) in used.iter().enumerate() {
            for kind in DofKind::ALL {
                if kinds[kind.slot()] {
                    dofs.push(Dof::new(NodeId(node), kind));
                }
            }
        }
        Self::from_vec(dofs, used.len())
    }

    /// Numbers the DOFs in exactly the given order (e.g. the paper's Eq. 1).
    ///
    /// The order must list every DOF the elements use, each once, and nothing else.
    pub fn try_with_order<E: Element>(order: &[Dof], elements: &[E]) -> Result<Self, CoreError> {
        let used = used_table(elements);
        let is_used = |d: Dof| used.get(d.node.0).is_some_and(|k| k[d.kind.slot()]);
        let mut seen = vec![[false; 3]; used.len()];
        for &dof in order {
            if !is_used(dof) {
                return Err(CoreError::UnusedDof { dof });
            }
            if std::mem::replace(&mut seen[dof.node.0][dof.kind.slot()], true) {
                return Err(CoreError::DuplicateDof { dof });
            }
        }
        for (node, kinds) in used.iter().enumerate() {
            for kind in DofKind::ALL {
                if kinds[kind.slot()] && !seen[node][kind.slot()] {
                    return Err(CoreError::MissingDof { dof: Dof::new(NodeId(node), kind) });
                }
            }
        }
        Ok(Self::from_vec(order.to_vec(), used.len()))
    }

    fn from_vec(dofs: Vec<Dof>, nodes: usize) -> Self {
        assert!(dofs.len() < NONE as usize, "more than 2^32 - 1 DOFs");
        let mut table = vec![[NONE; 3]; nodes];
        for (i, d) in dofs.iter().enumerate() {
            table[d.node.0][d.kind.slot()] = i as u32;
        }
        Self { dofs, table }
    }

    /// Number of equations.
    pub fn len(&self) -> usize {
        self.dofs.len()
    }

    /// Whether no DOF is numbered.
    pub fn is_empty(&self) -> bool {
        self.dofs.is_empty()
    }

    /// The DOFs in equation order.
    pub fn dofs(&self) -> &[Dof] {
        &self.dofs
    }

    /// The equation index of `dof`, if it is numbered.
    pub fn index(&self, dof: Dof) -> Option<usize> {
        match self.table.get(dof.node.0)?[dof.kind.slot()] {
            NONE => None,
            i => Some(i as usize),
        }
    }

    /// The equation index of `dof`, or [`CoreError::UnknownDof`].
    pub fn try_index(&self, dof: Dof) -> Result<usize, CoreError> {
        self.index(dof).ok_or(CoreError::UnknownDof { dof })
    }

    /// The DOF at equation `index`, if in range.
    pub fn dof(&self, index: usize) -> Option<Dof> {
        self.dofs.get(index).copied()
    }
}
