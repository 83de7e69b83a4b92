//! Degrees of freedom: node identifiers and DOF kinds (the global numbering is
//! [`DofMap`](crate::DofMap), in `numbering`).

use std::fmt;

use serde::{Deserialize, Serialize};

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
