//! Sparse assembly, K = Σ Lᵀ Kₑ L (the paper's Eq. 4), with the pattern built once.
//!
//! The sparsity pattern depends only on connectivity. [`Assembler::try_new`] builds it (through
//! `sprs`, which sums duplicate triplets into compressed sparse columns) and records, for every
//! entry of every element matrix, the position in the value array it adds to. Re-assembly for new
//! parameter values is then a scatter-add with no allocation and no search.

use std::sync::Arc;

use faer::sparse::SymbolicSparseColMatRef;

use crate::dof::DofMap;
use crate::element::{Element, MatrixKind};
use crate::error::CoreError;

/// A square compressed-sparse-column pattern with sorted row indices and a stored diagonal.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SparsePattern {
    n: usize,
    col_ptr: Vec<usize>,
    row_idx: Vec<usize>,
}

impl SparsePattern {
    /// Builds a pattern from (row, column) pairs, adding the full diagonal. Duplicates are merged.
    ///
    /// Panics if an index is `>= n`: callers derive indices from a [`DofMap`].
    pub fn from_entries(n: usize, entries: impl IntoIterator<Item = (usize, usize)>) -> Self {
        let mut tri = sprs::TriMat::<u8>::new((n, n));
        for i in 0..n {
            tri.add_triplet(i, i, 1);
        }
        for (i, j) in entries {
            tri.add_triplet(i, j, 1);
        }
        // `to_csc` sums duplicates and sorts each column's row indices.
        let csc: sprs::CsMat<u8> = tri.to_csc();
        let (indptr, indices, _) = csc.into_raw_storage();
        Self { n, col_ptr: indptr, row_idx: indices }
    }

    /// Number of rows (= columns).
    pub fn n(&self) -> usize {
        self.n
    }

    /// Number of stored entries.
    pub fn nnz(&self) -> usize {
        self.row_idx.len()
    }

    /// Column pointers (length `n + 1`).
    pub fn col_ptr(&self) -> &[usize] {
        &self.col_ptr
    }

    /// Row indices, sorted within each column.
    pub fn row_idx(&self) -> &[usize] {
        &self.row_idx
    }

    /// Position of entry (`row`, `col`) in the value array, if stored.
    pub fn position(&self, row: usize, col: usize) -> Option<usize> {
        let start = *self.col_ptr.get(col)?;
        let end = self.col_ptr[col + 1];
        self.row_idx[start..end].binary_search(&row).ok().map(|k| start + k)
    }

    /// The rows of column `col` with their value positions.
    pub fn column(&self, col: usize) -> impl Iterator<Item = (usize, usize)> + '_ {
        let range = self.col_ptr[col]..self.col_ptr[col + 1];
        range.map(move |p| (self.row_idx[p], p))
    }

    /// A zero-copy view for faer.
    pub fn as_faer(&self) -> SymbolicSparseColMatRef<'_, usize> {
        SymbolicSparseColMatRef::new_checked(self.n, self.n, &self.col_ptr, None, &self.row_idx)
    }

    /// y = A x for values `a` on this pattern.
    pub fn mul_vec_into(&self, a: &[f64], x: &[f64], y: &mut [f64]) {
        y.fill(0.0);
        for (j, &xj) in x.iter().enumerate().take(self.n) {
            for (i, p) in self.column(j) {
                y[i] += a[p] * xj;
            }
        }
    }

    /// The dense matrix (row-major rows of length `n`) for values `a`. For small systems only.
    #[allow(clippy::needless_range_loop)] // `j` is the column index of the sparse pattern too
    pub fn to_dense(&self, a: &[f64]) -> Vec<Vec<f64>> {
        let mut dense = vec![vec![0.0; self.n]; self.n];
        for j in 0..self.n {
            for (i, p) in self.column(j) {
                dense[i][j] = a[p];
            }
        }
        dense
    }

    /// Whether values `a` on this pattern form an exactly symmetric matrix.
    pub fn is_symmetric(&self, a: &[f64]) -> bool {
        sprs::is_symmetric(&self.to_sprs(a))
    }

    /// The matrix as a `sprs` CSC matrix (for Matrix Market output and symmetry checks).
    pub fn to_sprs(&self, a: &[f64]) -> sprs::CsMat<f64> {
        sprs::CsMat::new_csc((self.n, self.n), self.col_ptr.clone(), self.row_idx.clone(), a.to_vec())
    }
}

/// Assembles global matrices from element matrices on a fixed pattern.
#[derive(Debug, Clone)]
pub struct Assembler {
    pattern: Arc<SparsePattern>,
    /// `offsets[e]..offsets[e + 1]` indexes `scatter` for element `e` (its `n_e²` entries,
    /// column-major).
    offsets: Vec<usize>,
    scatter: Vec<usize>,
    max_local: usize,
}

impl Assembler {
    /// Builds the pattern and scatter map for `elements` numbered by `map`.
    pub fn try_new<E: Element>(map: &DofMap, elements: &[E]) -> Result<Self, CoreError> {
        let mut globals: Vec<Vec<usize>> = Vec::with_capacity(elements.len());
        for element in elements {
            let idx = element.dofs().iter().map(|&d| map.try_index(d)).collect::<Result<Vec<_>, _>>()?;
            globals.push(idx);
        }
        let pattern = SparsePattern::from_entries(
            map.len(),
            globals.iter().flat_map(|g| g.iter().flat_map(move |&c| g.iter().map(move |&r| (r, c)))),
        );
        let mut offsets = Vec::with_capacity(elements.len() + 1);
        let mut scatter = Vec::new();
        offsets.push(0);
        let mut max_local = 0;
        for g in &globals {
            max_local = max_local.max(g.len());
            for &c in g {
                for &r in g {
                    scatter.push(pattern.position(r, c).expect("entry inserted above"));
                }
            }
            offsets.push(scatter.len());
        }
        Ok(Self { pattern: Arc::new(pattern), offsets, scatter, max_local })
    }

    /// The global pattern.
    pub fn pattern(&self) -> &Arc<SparsePattern> {
        &self.pattern
    }

    /// Number of elements the assembler was built for.
    pub fn n_elements(&self) -> usize {
        self.offsets.len() - 1
    }

    /// A zeroed value array for this pattern.
    pub fn zero_values(&self) -> Vec<f64> {
        vec![0.0; self.pattern.nnz()]
    }

    /// Assembles the `kind` matrix of `elements` into `values` (overwritten), which must have
    /// length `pattern().nnz()`. The elements must be the ones the assembler was built for, in
    /// the same order (only their parameter values may differ).
    pub fn assemble_into<E: Element>(
        &self,
        elements: &[E],
        kind: MatrixKind,
        values: &mut [f64],
    ) -> Result<(), CoreError> {
        if elements.len() != self.n_elements() {
            return Err(CoreError::LengthMismatch {
                what: "elements",
                got: elements.len(),
                expected: self.n_elements(),
            });
        }
        if values.len() != self.pattern.nnz() {
            return Err(CoreError::LengthMismatch { what: "values", got: values.len(), expected: self.pattern.nnz() });
        }
        values.fill(0.0);
        let mut local = vec![0.0; self.max_local * self.max_local];
        for (e, element) in elements.iter().enumerate() {
            let slots = &self.scatter[self.offsets[e]..self.offsets[e + 1]];
            let buf = &mut local[..slots.len()];
            element.matrix_into(kind, buf);
            if buf.iter().any(|v| !v.is_finite()) {
                return Err(CoreError::NonFinite { what: format!("the matrix of element #{e}") });
            }
            for (&p, &v) in slots.iter().zip(buf.iter()) {
                values[p] += v;
            }
        }
        Ok(())
    }

    /// Assembles into a fresh value array.
    pub fn assemble<E: Element>(&self, elements: &[E], kind: MatrixKind) -> Result<Vec<f64>, CoreError> {
        let mut values = self.zero_values();
        self.assemble_into(elements, kind, &mut values)?;
        Ok(values)
    }
}
