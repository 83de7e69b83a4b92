//! Sparse assembly, K = Σ Lᵀ Kₑ L (the paper's Eq. 4), with the pattern built once.
//!
//! The sparsity pattern depends only on connectivity. [`Assembler::try_new`] builds it from the
//! DOF adjacency of the elements and records, for every entry of every element matrix, the
//! position in the value array it adds to. Re-assembly for new parameter values is then a
//! scatter-add with no allocation and no search.

use std::sync::{Arc, OnceLock};

use faer::sparse::SymbolicSparseColMatRef;

use crate::constraints::Fixes;
use crate::dof::Dof;
use crate::element::{Element, MatrixKind};
use crate::error::CoreError;
use crate::numbering::DofMap;
use crate::precision::DoubleDouble;

/// A square compressed-sparse-column pattern with sorted row indices and a stored diagonal.
///
/// Indices are kept as u32 (fewer than 2^32 − 1 rows and entries, checked at construction): half
/// the memory of usize, which for a large model is time too, since every fresh page costs a page
/// fault. The usize arrays that faer and sprs take are built on the first call of
/// [`SparsePattern::col_ptr`], [`SparsePattern::row_idx`] or [`SparsePattern::as_faer`] and then
/// kept.
#[derive(Clone)]
pub struct SparsePattern {
    n: usize,
    col_ptr: Vec<u32>,
    rows: Vec<u32>,
    /// `col_ptr` and `rows` widened to usize, on demand.
    wide: OnceLock<(Vec<usize>, Vec<usize>)>,
}

impl std::fmt::Debug for SparsePattern {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SparsePattern")
            .field("n", &self.n)
            .field("col_ptr", &self.col_ptr)
            .field("row_idx", &self.rows)
            .finish()
    }
}

impl PartialEq for SparsePattern {
    fn eq(&self, other: &Self) -> bool {
        (self.n, &self.col_ptr, &self.rows) == (other.n, &other.col_ptr, &other.rows)
    }
}

impl Eq for SparsePattern {}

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
            assert!(write < u32::MAX as usize, "more than 2^32 - 1 stored entries");
            col_ptr.push(write as u32);
        }
        rows.truncate(write);
        rows.shrink_to_fit();
        Self::from_sorted_columns(n, col_ptr, rows)
    }

    /// A pattern from compressed columns that are already sorted and duplicate-free, each holding
    /// its diagonal. Used to derive patterns (e.g. a reduced system) without re-sorting.
    pub(crate) fn from_sorted_columns(n: usize, col_ptr: Vec<u32>, rows: Vec<u32>) -> Self {
        debug_assert_eq!(col_ptr.len(), n + 1);
        debug_assert_eq!(col_ptr.last().map_or(0, |&p| p as usize), rows.len());
        Self { n, col_ptr, rows, wide: OnceLock::new() }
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
        self.rows.len()
    }

    fn wide(&self) -> &(Vec<usize>, Vec<usize>) {
        self.wide.get_or_init(|| {
            (self.col_ptr.iter().map(|&p| p as usize).collect(), self.rows.iter().map(|&r| r as usize).collect())
        })
    }

    /// Column pointers (length `n + 1`), as usize (built on first use, then kept).
    pub fn col_ptr(&self) -> &[usize] {
        &self.wide().0
    }

    /// Row indices, sorted within each column, as usize (built on first use, then kept).
    pub fn row_idx(&self) -> &[usize] {
        &self.wide().1
    }

    /// Position of entry (`row`, `col`) in the value array, if stored.
    pub fn position(&self, row: usize, col: usize) -> Option<usize> {
        let (start, rows) = self.column_rows_checked(col)?;
        rows.binary_search(&u32::try_from(row).ok()?).ok().map(|k| start + k)
    }

    /// The rows of column `col` with their value positions.
    pub fn column(&self, col: usize) -> impl Iterator<Item = (usize, usize)> + '_ {
        let (start, rows) = self.column_rows(col);
        rows.iter().enumerate().map(move |(k, &r)| (r as usize, start + k))
    }

    /// The value position of the first entry of column `col` and the column's rows, as a slice
    /// (for loops that index values by position without a bounds check per entry).
    pub(crate) fn column_rows(&self, col: usize) -> (usize, &[u32]) {
        let (start, end) = (self.col_ptr[col] as usize, self.col_ptr[col + 1] as usize);
        (start, &self.rows[start..end])
    }

    fn column_rows_checked(&self, col: usize) -> Option<(usize, &[u32])> {
        let (start, end) = (*self.col_ptr.get(col)? as usize, *self.col_ptr.get(col + 1)? as usize);
        Some((start, &self.rows[start..end]))
    }

    /// A zero-copy view for faer (of the usize arrays, built on first use).
    pub fn as_faer(&self) -> SymbolicSparseColMatRef<'_, usize> {
        let (col_ptr, row_idx) = self.wide();
        SymbolicSparseColMatRef::new_checked(self.n, self.n, col_ptr, None, row_idx)
    }

    /// y = A x for values `a` on this pattern.
    pub fn mul_vec_into(&self, a: &[f64], x: &[f64], y: &mut [f64]) {
        y.fill(0.0);
        for (range, &xj) in self.col_ptr.windows(2).zip(x).take(self.n) {
            let range = range[0] as usize..range[1] as usize;
            for (&i, &aij) in self.rows[range.clone()].iter().zip(&a[range]) {
                y[i as usize] += aij * xj;
            }
        }
    }

    /// The quadratic form xᵀ A x for values `a` (a column-wise dot, no product vector).
    pub fn quadratic_form(&self, a: &[f64], x: &[f64]) -> f64 {
        let mut sum = 0.0;
        for (range, &xj) in self.col_ptr.windows(2).zip(x).take(self.n) {
            let range = range[0] as usize..range[1] as usize;
            let column: f64 =
                self.rows[range.clone()].iter().zip(&a[range]).map(|(&i, &aij)| aij * x[i as usize]).sum();
            sum += column * xj;
        }
        sum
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
        let indptr = self.col_ptr.iter().map(|&p| p as usize).collect();
        let indices = self.rows.iter().map(|&r| r as usize).collect();
        sprs::CsMat::new_csc((self.n, self.n), indptr, indices, a.to_vec())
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

/// Matrix entries of the elements [`Assembler::add_element_into`] gives a small stack buffer
/// (up to four DOFs: a spring, a dashpot, a point mass).
const SMALL_ELEMENT_ENTRIES: usize = 16;

impl Assembler {
    /// Builds the pattern and scatter map for `elements` numbered by `map`.
    ///
    /// The pattern is built from DOF adjacency, column by column, as in a finite-element
    /// "node-to-element" construction: the rows of column c are the DOFs of the elements that
    /// touch c, merged through a dense row → position table. This never materialises the element
    /// entry pairs (Σ nₑ² of them: 20e6 for a 2e6-DOF beam on springs) and needs no search for
    /// the scatter map, which is written column by column while the table holds the positions of
    /// the current column.
    pub fn try_new<E: Element>(map: &DofMap, elements: &[E]) -> Result<Self, CoreError> {
        // Only this loop depends on the element type; the rest is compiled once, in this crate.
        let mut topology = Topology::with_capacity(elements.len());
        for element in elements {
            topology.push(map, element.dofs())?;
        }
        Ok(topology.into_assembler(map.len()))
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
        self.add_into(elements, kind, values)
    }

    /// Adds the element matrices to `values` (checked by the caller to fit the pattern).
    fn add_into<E: Element>(&self, elements: &[E], kind: MatrixKind, values: &mut [f64]) -> Result<(), CoreError> {
        let mut local = vec![0.0; self.max_local * self.max_local];
        for (e, element) in elements.iter().enumerate() {
            self.scatter_element(e, element, kind, &mut local, values)?;
        }
        Ok(())
    }

    /// Writes the `kind` matrix of element `e` into `buf` (at least its n_e² entries long) and
    /// adds it to `values`.
    fn scatter_element<E: Element>(
        &self,
        e: usize,
        element: &E,
        kind: MatrixKind,
        buf: &mut [f64],
        values: &mut [f64],
    ) -> Result<(), CoreError> {
        let slots = &self.scatter[self.offsets[e]..self.offsets[e + 1]];
        let buf = &mut buf[..slots.len()];
        element.matrix_into(kind, buf);
        // One test of the sums covers both a non-finite entry and an overflow of the assembled
        // value (two entries of 1e308 add to inf); no branch per entry.
        let mut finite = true;
        for (&p, &v) in slots.iter().zip(buf.iter()) {
            let sum = values[p as usize] + v;
            values[p as usize] = sum;
            finite &= sum.is_finite();
        }
        if !finite {
            return Err(CoreError::NonFiniteElement { element: e, matrix: kind });
        }
        Ok(())
    }

    /// Adds the `kind` matrix of element number `index` (in the order the assembler was built
    /// for) to `values`, without zeroing: a sweep re-adds only the elements that changed to a
    /// copy of the others' sum.
    pub fn add_element_into<E: Element>(
        &self,
        index: usize,
        element: &E,
        kind: MatrixKind,
        values: &mut [f64],
    ) -> Result<(), CoreError> {
        if index >= self.n_elements() {
            return Err(CoreError::LengthMismatch { what: "element index", got: index, expected: self.n_elements() });
        }
        if values.len() != self.pattern.nnz() {
            return Err(CoreError::LengthMismatch { what: "values", got: values.len(), expected: self.pattern.nnz() });
        }
        let entries = self.offsets[index + 1] - self.offsets[index];
        if element.dofs().len().pow(2) != entries {
            return Err(CoreError::LengthMismatch {
                what: "element DOFs squared",
                got: element.dofs().len().pow(2),
                expected: entries,
            });
        }
        // Beam and spring matrices fit on the stack; larger elements get a heap buffer. A sweep
        // re-adds its springs (4 entries) at every point: zeroing a beam-sized 1152-byte buffer
        // for them was 1–2 % of a study's time.
        if entries <= SMALL_ELEMENT_ENTRIES {
            return self.scatter_element(index, element, kind, &mut [0.0; SMALL_ELEMENT_ENTRIES], values);
        }
        let mut stack = [0.0; 144];
        let mut heap = Vec::new();
        let buf = if entries <= stack.len() {
            &mut stack[..]
        } else {
            heap.resize(entries, 0.0);
            &mut heap[..]
        };
        self.scatter_element(index, element, kind, buf, values)
    }

    /// Assembles into a fresh value array.
    pub fn assemble<E: Element>(&self, elements: &[E], kind: MatrixKind) -> Result<Vec<f64>, CoreError> {
        // `assemble_into` zeroes the fresh array once more. Not redundant in time: writing it in
        // order first makes its pages resident at a lower cost than the scattered adds would
        // (measured 0.09 s instead of 0.115 s for the 2e6-DOF beam's 112 MB).
        let mut values = self.zero_values();
        self.assemble_into(elements, kind, &mut values)?;
        Ok(values)
    }
}

impl Assembler {
    /// Assembles the stiffness of `elements` in double-double
    /// ([`Element::stiffness_extended_into`]), each sum correctly rounded to ~32 digits: the
    /// slow path for systems too ill-conditioned for f64. Same elements and errors as
    /// [`Assembler::assemble_into`].
    pub fn assemble_extended<E: Element>(&self, elements: &[E]) -> Result<Vec<DoubleDouble>, CoreError> {
        if elements.len() != self.n_elements() {
            return Err(CoreError::LengthMismatch {
                what: "elements",
                got: elements.len(),
                expected: self.n_elements(),
            });
        }
        let mut values = vec![DoubleDouble::ZERO; self.pattern.nnz()];
        let mut local = vec![DoubleDouble::ZERO; self.max_local * self.max_local];
        for (e, element) in elements.iter().enumerate() {
            let slots = &self.scatter[self.offsets[e]..self.offsets[e + 1]];
            let buf = &mut local[..slots.len()];
            element.stiffness_extended_into(buf);
            for (&p, &v) in slots.iter().zip(buf.iter()) {
                // The accurate sum: entries of neighbouring elements cancel (±6EI/L² of beams).
                let sum = values[p as usize].add_accurate(v);
                if !sum.is_finite() {
                    return Err(CoreError::NonFiniteElement { element: e, matrix: MatrixKind::Stiffness });
                }
                values[p as usize] = sum;
            }
        }
        Ok(values)
    }
}

/// The reduced system of a single solve with fixed DOFs, assembled straight into the profile
/// storage of its factor (natural order): no pattern, no scatter map and no value array on the
/// full numbering exist at any time. Used by [`crate::StaticSolver::solve_once`].
pub(crate) struct DirectSystem {
    /// Column starts of the profile: column j holds rows `j + 1 − height..=j`, diagonal last.
    pub(crate) start: Vec<u32>,
    /// The profile, holding the reduced stiffness K_ff until it is factored in place. Its sums
    /// are not checked for overflow here (the element entries are): the factorization sees
    /// every entry and checks each column as it loads it.
    pub(crate) u: Vec<f64>,
    /// The right-hand side f_f − K_fp ū (with capacity for every DOF, for the expansion).
    pub(crate) b: Vec<f64>,
    /// An upper bound on the rows stored in the longest column of the reduced pattern.
    pub(crate) longest: usize,
}

/// `len` zeros, written rather than requested zeroed from the allocator. Fresh zeroed memory
/// is mapped on first access; when that access is a read (the scattered `+=` of assembly) each
/// page faults twice, once to map the shared zero page and again to copy it on the write. A
/// write first faults once: for the 2e6-DOF beam on springs (a 56 MB profile), 17 000 faults
/// and some 12 ms fewer.
fn written_zeros<T: Copy + Default>(len: usize) -> Vec<T> {
    let mut v = Vec::with_capacity(len);
    v.resize(len, T::default());
    v
}

/// Calls `visit(element, slots)` for elements `0..count` of `element`, with the [`Fixes`] slot
/// of each of its DOFs; `None` if a DOF is not numbered by `map`.
pub(crate) fn visit_elements<E: Element>(
    map: &DofMap,
    fixes: &Fixes,
    count: usize,
    element: &impl Fn(usize) -> E,
    mut visit: impl FnMut(&E, &[u32]),
) -> Option<()> {
    let mut slots = Vec::new();
    for e in 0..count {
        let el = element(e);
        slots.clear();
        for &d in el.dofs() {
            slots.push(fixes.slot(map.index(d)?));
        }
        visit(&el, &slots);
    }
    Some(())
}

impl DirectSystem {
    /// Assembles the reduced stiffness and right-hand side of `count` elements (from `element`)
    /// for load `f` and the prescribed `values` of the fixed DOFs. `None` when this system is
    /// not for the direct path: a DOF the map does not number, a non-finite element entry, or a natural
    /// profile longer than the general solver would factor (more than four times the stored
    /// entries; then that solver reorders or uses a sparse factorization).
    pub(crate) fn try_new<E: Element>(
        map: &DofMap,
        fixes: &Fixes,
        count: usize,
        element: &impl Fn(usize) -> E,
        values: &[f64],
        f: &[f64],
    ) -> Option<Self> {
        let (start, longest) = Self::profile(map, fixes, count, element)?;
        let mut u = written_zeros(*start.last()? as usize);
        let mut b = fixes.reduce(f);
        let n = fixes.n_free();
        let mut k = Vec::new();
        let mut finite = true;
        visit_elements(map, fixes, count, element, |el, slots| {
            let m = slots.len();
            if m == 0 {
                return;
            }
            k.resize(k.len().max(m * m), 0.0);
            let k = &mut k[..m * m];
            el.stiffness_into(k);
            for (&c, column) in slots.iter().zip(k.chunks_exact(m)) {
                let c = c as usize;
                if c < n {
                    // Row r ≤ c of column c sits (c − r) before the diagonal, the column's last slot.
                    let diagonal = start[c + 1] as usize - 1;
                    for (&r, &v) in slots.iter().zip(column) {
                        finite &= v.is_finite();
                        if r as usize <= c {
                            u[diagonal - (c - r as usize)] += v;
                        }
                    }
                } else {
                    let value = values[c - n];
                    for (&r, &v) in slots.iter().zip(column) {
                        finite &= v.is_finite();
                        if (r as usize) < n {
                            b[r as usize] -= v * value;
                        }
                    }
                }
            }
        })?;
        finite.then_some(Self { start, u, b, longest })
    }

    /// For the probe `y` and the solution `x` (both on the reduced rows), the energy yᵀ K_ff y
    /// and the weight Σᵢ (K_ff)ᵢᵢ yᵢ² of the mechanism check, summed element by element, and
    /// the reactions: `reactions` (holding −f_p) plus the element forces K_e u_e at the fixed
    /// DOFs, u being x on the free DOFs and the prescribed `values` on the fixed ones.
    #[allow(clippy::too_many_arguments)] // the pass's inputs, each needed once
    pub(crate) fn check_and_reactions<E: Element>(
        map: &DofMap,
        fixes: &Fixes,
        count: usize,
        element: &impl Fn(usize) -> E,
        y: &[f64],
        x: &[f64],
        values: &[f64],
        reactions: &mut [f64],
    ) -> Option<(f64, f64)> {
        let n = fixes.n_free();
        let (mut energy, mut weight) = (0.0, 0.0);
        let mut k = Vec::new();
        visit_elements(map, fixes, count, element, |el, slots| {
            let m = slots.len();
            if m == 0 {
                return;
            }
            k.resize(k.len().max(m * m), 0.0);
            let k = &mut k[..m * m];
            el.stiffness_into(k);
            let probe = |s: u32| if (s as usize) < n { y[s as usize] } else { 0.0 };
            let displacement = |s: u32| if (s as usize) < n { x[s as usize] } else { values[s as usize - n] };
            // The element's energy and weight are summed in locals and added to the totals once:
            // one running sum over every entry is a chain of dependent additions (kept in memory,
            // as `reactions` may be written between them), which was half the pass's time.
            let (mut element_energy, mut element_weight) = (0.0, 0.0);
            for (&c, column) in slots.iter().zip(k.chunks_exact(m)) {
                let (yc, uc) = (probe(c), displacement(c));
                let mut ky = 0.0;
                for (&r, &v) in slots.iter().zip(column) {
                    if (r as usize) < n {
                        ky += v * y[r as usize];
                        if r == c {
                            element_weight += v * yc * yc;
                        }
                    } else {
                        reactions[r as usize - n] += v * uc;
                    }
                }
                element_energy += ky * yc;
            }
            energy += element_energy;
            weight += element_weight;
        })?;
        Some((energy, weight))
    }

    /// The column starts of the natural profile of the reduced system and an upper bound on its
    /// longest column, from the elements' DOFs alone (one pass, no pattern); `None` if the
    /// profile is too long (see [`DirectSystem::try_new`]).
    fn profile<E: Element>(
        map: &DofMap,
        fixes: &Fixes,
        count: usize,
        element: &impl Fn(usize) -> E,
    ) -> Option<(Vec<u32>, usize)> {
        let n = fixes.n_free();
        let mut first: Vec<u32> = (0..n as u32).collect();
        // Per row, the sum and the largest of the free DOF counts of the elements touching it:
        // bounds on its stored entries from above (with repeats) and from below.
        let mut touch: Vec<(u32, u32)> = written_zeros(n);
        visit_elements(map, fixes, count, element, |_, slots| {
            let free = slots.iter().filter(|&&s| (s as usize) < n);
            let (m, low) = free.clone().fold((0u32, u32::MAX), |(m, low), &s| (m + 1, low.min(s)));
            for &s in free {
                first[s as usize] = first[s as usize].min(low);
                let t = &mut touch[s as usize];
                *t = (t.0.saturating_add(m), t.1.max(m));
            }
        })?;
        let longest = touch.iter().map(|t| t.0).max().unwrap_or(0) as usize;
        let fewest_entries: usize = touch.iter().map(|t| t.1.max(1) as usize).sum();
        drop(touch);
        // The column starts overwrite the first rows they are computed from (no second array).
        let mut start = first;
        let mut len = 0u32;
        for (j, entry) in start.iter_mut().enumerate() {
            let height = j as u32 - *entry + 1;
            *entry = len;
            len = len.checked_add(height)?;
        }
        start.push(len);
        let len = len as usize;
        // The general solver's rule (`CholeskySolver`): a profile of at most 4 nnz + n entries.
        (len <= 4 * fewest_entries + n).then_some((start, longest))
    }
}

/// The global DOF indices of every element, in one flat array (no allocation per element).
struct Topology {
    /// `flat[starts[e]..starts[e + 1]]` are the global indices of element `e`; u32 because a
    /// [`DofMap`] numbers fewer than 2^32 - 1 DOFs.
    flat: Vec<u32>,
    starts: Vec<u32>,
    /// `offsets[e]..offsets[e + 1]` is element `e`'s range of the scatter map.
    offsets: Vec<usize>,
    max_local: usize,
}

impl Topology {
    fn with_capacity(elements: usize) -> Self {
        let (mut starts, mut offsets) = (Vec::with_capacity(elements + 1), Vec::with_capacity(elements + 1));
        starts.push(0);
        offsets.push(0);
        // Four DOFs per element is a guess; more only costs a reallocation.
        Self { flat: Vec::with_capacity(4 * elements), starts, offsets, max_local: 0 }
    }

    fn push(&mut self, map: &DofMap, dofs: &[Dof]) -> Result<(), CoreError> {
        for &d in dofs {
            self.flat.push(map.try_index(d)? as u32);
        }
        assert!(self.flat.len() < u32::MAX as usize, "more than 2^32 - 1 element DOFs");
        self.starts.push(self.flat.len() as u32);
        let total = self.offsets.last().copied().unwrap_or(0) + dofs.len() * dofs.len();
        self.offsets.push(total);
        self.max_local = self.max_local.max(dofs.len());
        Ok(())
    }

    fn globals(&self, e: usize) -> &[u32] {
        &self.flat[self.starts[e] as usize..self.starts[e + 1] as usize]
    }

    /// The pattern of `n` equations and the scatter map.
    fn into_assembler(self, n: usize) -> Assembler {
        let total = self.offsets.last().copied().unwrap_or(0);
        let (touching, adjacent) = self.adjacency(n);
        // Row indices, sized for an upper bound on the stored entries (the diagonal plus every
        // element entry): fresh zeroed memory becomes resident only where written, and the
        // truncation below returns the rest.
        let mut rows = vec![0u32; n + total];
        let mut col_ptr = Vec::with_capacity(n + 1);
        col_ptr.push(0);
        let mut scatter = vec![0u32; total];
        // One more than the value position of row r in the latest column that holds it (0: none
        // yet), so that "r is in the current column" is the single test `position[r] > start`.
        let mut position = vec![0u32; n];
        let mut len = 0;
        for (c, range) in touching.windows(2).enumerate() {
            let elements = &adjacent[range[0] as usize..range[1] as usize];
            len = self.fill_column(c, elements, len, &mut rows, &mut position, &mut scatter);
            assert!(len < u32::MAX as usize, "more than 2^32 - 1 stored entries");
            col_ptr.push(len as u32);
        }
        rows.truncate(len);
        rows.shrink_to_fit();
        let pattern = SparsePattern::from_sorted_columns(n, col_ptr, rows);
        Assembler { pattern: Arc::new(pattern), offsets: self.offsets, scatter, max_local: self.max_local }
    }

    /// The elements touching each DOF, in ascending element order (a counting sort):
    /// `adjacent[touching[d]..touching[d + 1]]` lists the elements of DOF d.
    fn adjacency(&self, n: usize) -> (Vec<u32>, Vec<u32>) {
        let mut touching = vec![0u32; n + 2];
        for &d in &self.flat {
            touching[d as usize + 2] += 1;
        }
        for d in 2..n + 2 {
            touching[d] += touching[d - 1];
        }
        let mut adjacent = vec![0u32; self.flat.len()];
        for (e, range) in self.starts.windows(2).enumerate() {
            for &d in &self.flat[range[0] as usize..range[1] as usize] {
                let slot = &mut touching[d as usize + 1];
                adjacent[*slot as usize] = e as u32;
                *slot += 1;
            }
        }
        touching.pop();
        (touching, adjacent)
    }

    /// Appends the rows of column `c` (touched by `elements`) to `rows` from `start` on, writes
    /// the column's scatter entries, and returns the new end of `rows`.
    ///
    /// Rows are appended in the order the elements list them and the scatter entries written at
    /// once. Elements numbered along a mesh list their DOFs in ascending order, so the column
    /// usually comes out sorted and is done in this one pass; otherwise it is sorted and its
    /// scatter entries rewritten.
    fn fill_column(
        &self,
        c: usize,
        elements: &[u32],
        start: usize,
        rows: &mut [u32],
        position: &mut [u32],
        scatter: &mut [u32],
    ) -> usize {
        let mut len = start;
        let mut previous = u32::MAX;
        for &e in elements {
            // An element listing a DOF twice appears twice in a row; once is enough.
            if std::mem::replace(&mut previous, e) == e {
                continue;
            }
            let g = self.globals(e as usize);
            for &r in g {
                let r = r as usize;
                if position[r] as usize <= start {
                    rows[len] = r as u32;
                    len += 1;
                    position[r] = len as u32;
                }
            }
            write_scatter(g, self.offsets[e as usize], c, position, scatter);
        }
        if position[c] as usize <= start {
            // A DOF no element touches still gets its diagonal.
            rows[len] = c as u32;
            len += 1;
            position[c] = len as u32;
        }
        if !rows[start..len].is_sorted() {
            self.sort_column(c, elements, start, &mut rows[start..len], position, scatter);
        }
        len
    }

    /// Sorts the rows of column `c` (at `start` in the row array, touched by `elements`) and
    /// rewrites its scatter entries for the sorted positions.
    fn sort_column(
        &self,
        c: usize,
        elements: &[u32],
        start: usize,
        column: &mut [u32],
        position: &mut [u32],
        scatter: &mut [u32],
    ) {
        let (lo, hi) = column.iter().fold((c, c), |(lo, hi), &r| (lo.min(r as usize), hi.max(r as usize)));
        if column.len() > 64 && hi - lo < 32 * column.len() {
            // A long column over a dense range of rows (a DOF coupled to many, such as a common
            // ground): one scan of the position table beats a comparison sort.
            let mut write = 0;
            for (r, &p) in (lo..).zip(&position[lo..=hi]) {
                if p as usize > start {
                    column[write] = r as u32;
                    write += 1;
                }
            }
        } else {
            column.sort_unstable();
        }
        for (p, &r) in (start + 1..).zip(column.iter()) {
            position[r as usize] = p as u32;
        }
        let mut previous = u32::MAX;
        for &e in elements {
            if std::mem::replace(&mut previous, e) != e {
                write_scatter(self.globals(e as usize), self.offsets[e as usize], c, position, scatter);
            }
        }
    }
}

/// Writes the scatter entries of the local column(s) of an element (global DOFs `g`, scatter
/// range from `base`) that stand for global column `c`, from the positions (+1) of its rows.
#[inline]
fn write_scatter(g: &[u32], base: usize, c: usize, position: &[u32], scatter: &mut [u32]) {
    for (local, &d) in g.iter().enumerate() {
        if d as usize == c {
            let slots = &mut scatter[base + local * g.len()..base + (local + 1) * g.len()];
            for (slot, &r) in slots.iter_mut().zip(g) {
                *slot = position[r as usize] - 1;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dof::{DofKind, NodeId};

    /// A test element: arbitrary DOFs (in any order, possibly repeated) and a matrix whose entry
    /// (r, c) encodes the element, r and c, so that every scatter slot is checked.
    struct Probe {
        dofs: Vec<Dof>,
        id: f64,
    }

    impl Element for Probe {
        fn dofs(&self) -> &[Dof] {
            &self.dofs
        }
        fn stiffness_into(&self, k: &mut [f64]) {
            let n = self.dofs.len();
            for c in 0..n {
                for r in 0..n {
                    k[c * n + r] = self.id + (r * n + c) as f64 * 1e-3;
                }
            }
        }
    }

    fn uy(node: usize) -> Dof {
        Dof::new(NodeId(node), DofKind::Uy)
    }

    fn rz(node: usize) -> Dof {
        Dof::new(NodeId(node), DofKind::Rz)
    }

    /// The pattern and values by the definition: every element entry pair, summed densely.
    fn reference(map: &DofMap, elements: &[Probe]) -> (SparsePattern, Vec<Vec<f64>>) {
        let n = map.len();
        let mut entries = Vec::new();
        let mut dense = vec![vec![0.0; n]; n];
        for e in elements {
            let g: Vec<usize> = e.dofs.iter().map(|&d| map.index(d).unwrap()).collect();
            let mut k = vec![0.0; g.len() * g.len()];
            e.stiffness_into(&mut k);
            for (lc, &c) in g.iter().enumerate() {
                for (lr, &r) in g.iter().enumerate() {
                    entries.push((r, c));
                    dense[r][c] += k[lc * g.len() + lr];
                }
            }
        }
        (SparsePattern::from_entries(n, entries), dense)
    }

    #[test]
    fn pattern_and_values_match_the_definition() {
        // A beam-like chain with DOFs listed in ascending order (the one-pass path), elements
        // listing them backwards or twice (the sorting path), a hub coupled to 100 nodes (the
        // long-column scan) and, for the subset, DOFs that no element touches.
        let hub = 100;
        let mut elements = Vec::new();
        for i in 0..99 {
            let dofs = if i % 7 == 3 {
                vec![rz(i + 1), uy(i + 1), rz(i), uy(i)]
            } else {
                vec![uy(i), rz(i), uy(i + 1), rz(i + 1)]
            };
            elements.push(Probe { dofs, id: i as f64 });
        }
        for i in 0..100 {
            elements.push(Probe { dofs: vec![uy(hub), uy(i)], id: 1000.0 + i as f64 });
        }
        elements.push(Probe { dofs: vec![uy(5), uy(40), uy(5)], id: 2000.0 });
        let map = DofMap::from_elements(&elements);
        for subset in [&elements[..], &elements[..50], &elements[99..]] {
            let asm = Assembler::try_new(&map, subset).unwrap();
            let (pattern, dense) = reference(&map, subset);
            assert_eq!(**asm.pattern(), pattern);
            let k = asm.assemble(subset, MatrixKind::Stiffness).unwrap();
            assert_eq!(pattern.to_dense(&k), dense);
        }
    }

    #[test]
    fn wide_indices_match_the_compact_ones() {
        let pattern = SparsePattern::from_entries(4, [(0, 3), (3, 0), (1, 2), (2, 1)]);
        assert_eq!(pattern.col_ptr(), [0, 2, 4, 6, 8]);
        assert_eq!(pattern.row_idx(), [0, 3, 1, 2, 1, 2, 0, 3]);
        assert_eq!(pattern.position(3, 0), Some(1));
        assert_eq!(pattern.position(2, 0), None);
        assert_eq!(pattern.position(0, 4), None);
        assert_eq!(pattern.clone(), pattern);
    }
}
