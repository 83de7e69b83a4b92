//! Degrees of freedom: node identifiers, DOF kinds and the global numbering.

use std::collections::{BTreeSet, HashMap};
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
#[derive(Debug, Clone, PartialEq)]
pub struct DofMap {
    dofs: Vec<Dof>,
    lookup: HashMap<Dof, usize>,
}

impl DofMap {
    /// Numbers every DOF the elements use, node by node in `NodeId` order and, within a node,
    /// kind by kind in [`DofKind`] order.
    pub fn from_elements<E: Element>(elements: &[E]) -> Self {
        let used: BTreeSet<Dof> = elements.iter().flat_map(|e| e.dofs().iter().copied()).collect();
        Self::from_vec(used.into_iter().collect())
    }

    /// Numbers the DOFs in exactly the given order (e.g. the paper's Eq. 1).
    ///
    /// The order must list every DOF the elements use, each once, and nothing else.
    pub fn try_with_order<E: Element>(order: &[Dof], elements: &[E]) -> Result<Self, CoreError> {
        let used: BTreeSet<Dof> = elements.iter().flat_map(|e| e.dofs().iter().copied()).collect();
        let mut seen = BTreeSet::new();
        for &dof in order {
            if !seen.insert(dof) {
                return Err(CoreError::DuplicateDof { dof });
            }
            if !used.contains(&dof) {
                return Err(CoreError::UnusedDof { dof });
            }
        }
        if let Some(&dof) = used.difference(&seen).next() {
            return Err(CoreError::MissingDof { dof });
        }
        Ok(Self::from_vec(order.to_vec()))
    }

    fn from_vec(dofs: Vec<Dof>) -> Self {
        let lookup = dofs.iter().enumerate().map(|(i, &d)| (d, i)).collect();
        Self { dofs, lookup }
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
        self.lookup.get(&dof).copied()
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
