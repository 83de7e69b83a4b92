//! Degrees of freedom: node identifiers and DOF kinds (the global numbering is
//! [`DofMap`](crate::DofMap), in `numbering`).

use std::fmt;

use serde::{Deserialize, Serialize};

/// Dense index of a node, assigned when a model is built. Names never reach the numerics.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(transparent)]
pub struct NodeId(pub usize);

/// Kind of a nodal degree of freedom: three translations and three rotations.
///
/// The derived order (`Ux < Uy < Uz < Rx < Ry < Rz`) is the order in which the kinds of one node
/// are numbered. A line model uses Uy and Rz, a plane frame Ux, Uy and Rz, a space frame all six.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
pub enum DofKind {
    /// Axial translation along x, in m.
    Ux,
    /// Transverse translation along y, in m (the paper's u).
    Uy,
    /// Translation along z, in m.
    Uz,
    /// Rotation about x, in rad, right-handed.
    Rx,
    /// Rotation about y, in rad, right-handed.
    Ry,
    /// Rotation about z, in rad, counter-clockwise positive (the paper's θ).
    Rz,
}

impl DofKind {
    /// All kinds, in numbering order.
    pub const ALL: [DofKind; 6] = [DofKind::Ux, DofKind::Uy, DofKind::Uz, DofKind::Rx, DofKind::Ry, DofKind::Rz];

    /// Number of kinds.
    pub const COUNT: usize = 6;

    /// The translation along global axis `axis` (0: x, 1: y, 2: z).
    pub const fn translation(axis: usize) -> DofKind {
        [DofKind::Ux, DofKind::Uy, DofKind::Uz][axis % 3]
    }

    /// The rotation about global axis `axis` (0: x, 1: y, 2: z).
    pub const fn rotation(axis: usize) -> DofKind {
        [DofKind::Rx, DofKind::Ry, DofKind::Rz][axis % 3]
    }

    /// Position of this kind in [`DofKind::ALL`].
    pub const fn slot(self) -> usize {
        self as usize
    }

    /// Whether this kind is a rotation (rad) rather than a translation (m).
    pub fn is_rotation(self) -> bool {
        matches!(self, DofKind::Rx | DofKind::Ry | DofKind::Rz)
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
            DofKind::Uz => "Uz",
            DofKind::Rx => "Rx",
            DofKind::Ry => "Ry",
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
