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
        let entries: Vec<(usize, usize)> = entries.into_iter().collect();
        Self::from_entry_fn(n, |emit| entries.iter().for_each(|&(r, c)| emit(r, c)))
    }

    /// Builds a pattern from a generator that calls `emit(row, col)` for every entry (it is called
    /// twice: once to count, once to fill), adding the full diagonal and merging duplicates.
    ///
    /// This is the counting-sort construction of compressed columns (as in CSparse's `cs_compress`).
    /// It replaces `sprs::TriMat::to_csc`, which was measured at 5.5 s and 270 MB of triplets for a
    /// 2e6-DOF beam (16e6 entries); this takes a fraction of that and stores only row indices.
    pub fn from_entry_fn(n: usize, entries: impl Fn(&mut dyn FnMut(usize, usize))) -> Self {
        let mut count = vec![1usize; n]; // the diagonal
        entries(&mut |r, c| {
            assert!(r < n && c < n, "entry ({r}, {c}) outside a {n}×{n} pattern");
            count[c] += 1;
        });
        let mut start = Vec::with_capacity(n + 1);
        start.push(0);
        for c in 0..n {
            start.push(start[c] + count[c]);
        }
        assert!(n < u32::MAX as usize, "more than 2^32 - 1 rows");
        let mut fill = start[..n].to_vec();
        // u32 while duplicates are still in: this buffer is the construction's peak memory.
        let mut rows = vec![0u32; start[n]];
        for (c, slot) in fill.iter_mut().enumerate() {
            rows[*slot] = c as u32;
            *slot += 1;
        }
        entries(&mut |r, c| {
            rows[fill[c]] = r as u32;
            fill[c] += 1;
        });
        // Sort and deduplicate each column, compacting in place.
        let mut col_ptr = Vec::with_capacity(n + 1);
        col_ptr.push(0);
        let mut write = 0;
        for c in 0..n {
            let column = &mut rows[start[c]..start[c + 1]];
            column.sort_unstable();
            let mut last = u32::MAX;
            for k in start[c]..start[c + 1] {
                let r = rows[k];
                if r != last {
                    rows[write] = r;
                    write += 1;
                    last = r;
                }
            }
            col_ptr.push(write);
        }
        let row_idx = rows[..write].iter().map(|&r| r as usize).collect();
        Self { n, col_ptr, row_idx }
    }

    /// A pattern from compressed columns that are already sorted and duplicate-free, each holding
    /// its diagonal. Used to derive patterns (e.g. a reduced system) without re-sorting.
    pub(crate) fn from_sorted_columns(n: usize, col_ptr: Vec<usize>, row_idx: Vec<usize>) -> Self {
        debug_assert_eq!(col_ptr.len(), n + 1);
        Self { n, col_ptr, row_idx }
    }

    /// Checks that each named value array fits this pattern and holds finite numbers.
    pub fn check_values(&self, arrays: &[(&str, &[f64])]) -> Result<(), CoreError> {
        for &(what, values) in arrays {
            if values.len() != self.nnz() {
                return Err(CoreError::LengthMismatch {
                    what: "matrix values",
                    got: values.len(),
                    expected: self.nnz(),
                });
            }
            if values.iter().any(|v| !v.is_finite()) {
                return Err(CoreError::NonFinite { what: format!("the {what} matrix") });
            }
        }
        Ok(())
    }

    /// Positions of the diagonal entries in the value array, column by column.
    pub fn diagonal_positions(&self) -> Vec<usize> {
        (0..self.n).map(|j| self.position(j, j).expect("the pattern stores the diagonal")).collect()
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
    /// Value positions, u32 to halve the largest array of a big model (checked at construction).
    scatter: Vec<u32>,
    max_local: usize,
}

impl Assembler {
    /// Builds the pattern and scatter map for `elements` numbered by `map`.
    pub fn try_new<E: Element>(map: &DofMap, elements: &[E]) -> Result<Self, CoreError> {
        // All elements' global indices in one flat array (no allocation per element).
        let mut starts = Vec::with_capacity(elements.len() + 1);
        let mut flat = Vec::with_capacity(elements.len() * 4);
        starts.push(0);
        for element in elements {
            for &d in element.dofs() {
                flat.push(map.try_index(d)?);
            }
            starts.push(flat.len());
        }
        let globals = |e: usize| &flat[starts[e]..starts[e + 1]];
        let pattern = SparsePattern::from_entry_fn(map.len(), |emit| {
            for e in 0..elements.len() {
                let g = globals(e);
                for &c in g {
                    for &r in g {
                        emit(r, c);
                    }
                }
            }
        });
        let mut offsets = Vec::with_capacity(elements.len() + 1);
        let total: usize = (0..elements.len()).map(|e| globals(e).len().pow(2)).sum();
        assert!(pattern.nnz() < u32::MAX as usize, "more than 2^32 - 1 stored entries");
        let mut scatter = Vec::with_capacity(total);
        offsets.push(0);
        let mut max_local = 0;
        for e in 0..elements.len() {
            let g = globals(e);
            max_local = max_local.max(g.len());
            for &c in g {
                for &r in g {
                    scatter.push(pattern.position(r, c).expect("entry inserted above") as u32);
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
                values[p as usize] += v;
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
