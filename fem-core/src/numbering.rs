//! The global DOF numbering: which equation index each DOF the elements use gets.

use std::sync::Arc;

use crate::dof::{Dof, DofKind, NodeId};
use crate::element::Element;
use crate::error::CoreError;

/// Global DOF numbering: a one-to-one map between [`Dof`]s and equation indices `0..len`.
///
/// Lookup is a dense table indexed by node and kind (node ids are dense by construction), so it
/// costs one memory access and no hashing, and scales to millions of nodes.
#[derive(Debug, Clone, PartialEq)]
pub struct DofMap {
    /// Shared (not copied) with the solvers built on this numbering, which name DOFs in their
    /// errors: for a large model the list is one of the bigger arrays.
    dofs: Arc<[Dof]>,
    /// `table[node][kind.slot()]` is the equation index, or `NONE`.
    table: Vec<[u32; DofKind::COUNT]>,
}

const NONE: u32 = u32::MAX;

/// The mark of a used DOF in the table of [`used_table`], before it is numbered (any value but
/// `NONE`).
const USED: u32 = 0;

/// Marks every DOF the elements use in a node × kind table (`USED`, else `NONE`), in one pass
/// over the elements, and counts the marks. The table grows to the largest node seen and
/// becomes the map's own index table when the marks are numbered: no second table is built.
fn used_table<E: Element>(elements: impl IntoIterator<Item = E>) -> (Vec<[u32; DofKind::COUNT]>, usize) {
    let mut table: Vec<[u32; DofKind::COUNT]> = Vec::new();
    let mut count = 0;
    for e in elements {
        for d in e.dofs() {
            if d.node.0 >= table.len() {
                // `resize` grows the capacity amortised (doubling) and writes only up to the new
                // length: capacity beyond the largest node never becomes resident.
                table.resize(d.node.0 + 1, [NONE; DofKind::COUNT]);
            }
            let mark = &mut table[d.node.0][d.kind.slot()];
            count += usize::from(*mark == NONE);
            *mark = USED;
        }
    }
    (table, count)
}

impl DofMap {
    /// Numbers every DOF the elements use, node by node in `NodeId` order and, within a node,
    /// kind by kind in [`DofKind`] order.
    pub fn from_elements<E: Element>(elements: &[E]) -> Self {
        Self::numbering(used_table(elements))
    }

    /// As [`DofMap::from_elements`] for elements `0..count`, element `e` being `element(e)`
    /// (produced on demand, as for [`crate::StaticSolver::solve_once`]).
    pub fn from_element_fn<E: Element>(count: usize, element: impl Fn(usize) -> E) -> Self {
        Self::numbering(used_table((0..count).map(element)))
    }

    /// Numbers the DOFs marked in `table` (`count` of them) node by node, kind by kind, in place.
    fn numbering((mut table, count): (Vec<[u32; DofKind::COUNT]>, usize)) -> Self {
        assert!(count < NONE as usize, "more than 2^32 - 1 DOFs");
        // A node's slots are in `DofKind::ALL` order: this numbers node by node, kind by kind.
        for (next, index) in table.iter_mut().flatten().filter(|i| **i != NONE).enumerate() {
            *index = next as u32;
        }
        let mut used = table.iter().enumerate().flat_map(|(node, kinds)| {
            DofKind::ALL.into_iter().filter(|k| kinds[k.slot()] != NONE).map(move |k| Dof::new(NodeId(node), k))
        });
        // Collected through a `0..count` range, whose exact length lets `Arc<[Dof]>` be written
        // in place; a `Vec` converted into one is a copy, as large as the list itself.
        let dofs: Arc<[Dof]> = (0..count).map(|_| used.next().expect("one DOF per mark")).collect();
        Self { dofs, table }
    }

    /// Numbers the DOFs in exactly the given order (e.g. the paper's Eq. 1).
    ///
    /// The order must list every DOF the elements use, each once, and nothing else.
    pub fn try_with_order<E: Element>(order: &[Dof], elements: &[E]) -> Result<Self, CoreError> {
        let (used, _) = used_table(elements);
        let is_used = |d: Dof| used.get(d.node.0).is_some_and(|k| k[d.kind.slot()] != NONE);
        let mut seen = vec![[false; DofKind::COUNT]; used.len()];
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
                if kinds[kind.slot()] != NONE && !seen[node][kind.slot()] {
                    return Err(CoreError::MissingDof { dof: Dof::new(NodeId(node), kind) });
                }
            }
        }
        assert!(order.len() < NONE as usize, "more than 2^32 - 1 DOFs");
        // Every mark is in the order (checked above), so numbering in place leaves none behind.
        let mut table = used;
        for (i, d) in order.iter().enumerate() {
            table[d.node.0][d.kind.slot()] = i as u32;
        }
        Ok(Self { dofs: order.into(), table })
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
        // A match, not `ok_or`: `ok_or` built and dropped the error (an out-of-line drop of the
        // whole error enum) at every successful lookup, 1.4 % of a million-element model's run.
        match self.index(dof) {
            Some(i) => Ok(i),
            None => Err(CoreError::UnknownDof { dof }),
        }
    }

    /// The DOFs in equation order, as a shared handle (no copy).
    pub(crate) fn shared_dofs(&self) -> Arc<[Dof]> {
        self.dofs.clone()
    }

    /// The DOF at equation `index`, if in range.
    pub fn dof(&self, index: usize) -> Option<Dof> {
        self.dofs.get(index).copied()
    }
}
