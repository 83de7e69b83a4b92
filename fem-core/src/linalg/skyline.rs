//! A skyline (profile) factorization A = UᵀDU, the square-root-free Cholesky, for banded
//! symmetric positive-definite systems.
//!
//! Beam-and-spring models numbered along their length have a narrow profile: every column reaches
//! only a few rows above the diagonal. For them a profile factorization stores the factor in one
//! contiguous array, needs no fill-reducing ordering and no supernodes, and has no per-call
//! overhead, which makes it several times faster than a general sparse Cholesky on both ends of
//! the scale: 20-DOF systems solved millions of times in a sweep, and million-DOF beams solved
//! once. No maintained Rust crate offers a profile solver, so it is written here (the algorithm
//! is the classical active-column one: Bathe, *Finite Element Procedures*, 1996, §8.2.3, the
//! LDLᵀ form of his COLSOL).

use crate::assembly::SparsePattern;
use crate::precision::DoubleDouble;

/// A profile factorization A = UᵀDU (U unit upper triangular, D diagonal) on a fixed pattern and
/// DOF order.
///
/// Column j of U (in the factor's order) holds rows `first_j..=j`, diagonal last; column heights
/// follow from `start` alone, so no first-row array is stored. The diagonal slot holds 1/d_j (the
/// unit diagonal of U needs no storage): factorization and substitutions multiply instead of
/// divide, and take no square roots, whose latency would otherwise sit on the chain from one
/// column to the next.
#[derive(Debug, Clone)]
pub struct Skyline {
    /// New position → original row (the ordering); `None` for the pattern's own order, which
    /// then needs no permuted copy of the right-hand side.
    order: Option<Vec<usize>>,
    /// Start of column j in `u` (length n + 1); column j holds rows `j + 1 − height..=j`. u32:
    /// the solve of a large system is bound by memory traffic, and this array is read by every
    /// pass.
    start: Vec<u32>,
    /// Where the factor's entries come from in the matrix values.
    source: Source,
    /// U column by column, each ending with 1/d_j.
    u: Vec<f64>,
    /// Permuted right-hand sides (room for two, for [`Skyline::solve_pair_in_place`]); empty in
    /// the natural order.
    work: Vec<f64>,
}

/// Where [`Skyline::factor`] reads the values of the profile.
#[derive(Debug, Clone)]
enum Source {
    /// The value position of the first entry of each column: in the pattern's own order, a
    /// column's entries on and above the diagonal are a prefix of its sorted rows and, when they
    /// have no holes (as in a banded finite-element matrix), are the factor column exactly.
    Columns(Vec<u32>),
    /// The value position of every profile entry, or `u32::MAX` for a fill entry.
    Entries(Vec<u32>),
}

/// For each column j of the permuted matrix (`position[old] = new`), its first stored row.
fn first_rows(pattern: &SparsePattern, position: &[usize]) -> Vec<usize> {
    let n = pattern.n();
    let mut first: Vec<usize> = (0..n).collect();
    for c in 0..n {
        let j = position[c];
        for &r in pattern.column_rows(c).1 {
            let i = position[r as usize];
            if i < j {
                first[j] = first[j].min(i);
            }
        }
    }
    first
}

/// The first stored row of column j in the pattern's own order: rows are sorted, so it is the
/// column's first row unless that lies below the diagonal. O(n), not O(nnz).
fn natural_first_row(pattern: &SparsePattern, j: usize) -> usize {
    pattern.column_rows(j).1.first().map_or(j, |&r| (r as usize).min(j))
}

/// A profile in reverse Cuthill–McKee order: the ordering (new → old) and its inverse, the
/// first row of each column and the number of entries.
struct RcmProfile {
    order: Vec<usize>,
    position: Vec<usize>,
    first: Vec<usize>,
    len: usize,
}

/// The reverse Cuthill–McKee profile of `pattern`, if it stores less than `natural_len`.
/// RCM (through sprs) narrows the band of models not numbered along their length, e.g. an
/// order that lists one chain of nodes, then a second chain beside it.
fn rcm_profile(pattern: &SparsePattern, natural_len: usize) -> Option<RcmProfile> {
    let order = sprs::linalg::reverse_cuthill_mckee(pattern.to_sprs(&vec![1.0; pattern.nnz()]).view()).perm.vec();
    let mut position = vec![0; pattern.n()];
    for (k, &old) in order.iter().enumerate() {
        position[old] = k;
    }
    let first = first_rows(pattern, &position);
    let len: usize = first.iter().enumerate().map(|(j, &f)| j - f + 1).sum();
    (len < natural_len).then_some(RcmProfile { order, position, first, len })
}

impl RcmProfile {
    /// Column starts and the value position of every profile entry (fill: `u32::MAX`).
    fn source(&self, pattern: &SparsePattern) -> (Vec<u32>, Source) {
        let n = pattern.n();
        let mut start = Vec::with_capacity(n + 1);
        start.push(0);
        for j in 0..n {
            start.push(start[j] + (j - self.first[j] + 1) as u32);
        }
        let mut source = vec![u32::MAX; self.len];
        for c in 0..n {
            let j = self.position[c];
            let (s, rows) = pattern.column_rows(c);
            for (p, &r) in (s..).zip(rows) {
                let i = self.position[r as usize];
                if i <= j {
                    source[start[j] as usize + (i - self.first[j])] = p as u32;
                }
            }
        }
        (start, Source::Entries(source))
    }
}

/// Column starts and sources of the profile of `len` entries in the pattern's own order: whole
/// columns when none has a hole, else the position of every entry.
fn natural_source(pattern: &SparsePattern, len: usize) -> (Vec<u32>, Source) {
    let n = pattern.n();
    let mut start = Vec::with_capacity(n + 1);
    start.push(0);
    let mut dense = true;
    for j in 0..n {
        let height = j - natural_first_row(pattern, j) + 1;
        // Rows are sorted and distinct: the column has no holes iff it has `height` rows on
        // and above the diagonal.
        dense &= pattern.column_rows(j).1.partition_point(|&i| i as usize <= j) == height;
        start.push(start[j] + height as u32);
    }
    if dense {
        return (start, Source::Columns((0..n).map(|j| pattern.column_rows(j).0 as u32).collect()));
    }
    let mut source = vec![u32::MAX; len];
    for (j, &base) in start[..n].iter().enumerate() {
        let (s, rows) = pattern.column_rows(j);
        let first = natural_first_row(pattern, j);
        for (p, &i) in (s..).zip(rows).take_while(|&(_, &i)| i as usize <= j) {
            source[base as usize + (i as usize - first)] = p as u32;
        }
    }
    (start, Source::Entries(source))
}

/// `acc − Σ xₖ yₖ`, subtracting in order (the rounding of the textbook loop).
#[inline(always)]
fn sub_dot(acc: f64, x: &[f64], y: &[f64]) -> f64 {
    x.iter().zip(y).fold(acc, |s, (&a, &b)| s - a * b)
}

/// Active-column LDLᵀ (Bathe's COLSOL) of the profile `u` with column starts `start` (column j
/// holds rows `j + 1 − height..=j`, diagonal last), in place, each diagonal slot becoming 1/d_j.
/// `load(j, column)` fills column j first (a no-op when `u` already holds the matrix);
/// `factored(j, off, a_jj)` is called with column j of U above the diagonal once it is final,
/// and the matrix's diagonal entry (a no-op, or a step of the forward substitution, done while
/// the column is in cache). On a pivot that is not positive returns `Err(j)`, in the factor's
/// order.
///
/// Column j: g_ij = A_ij − Σₖ U_ki g_kj for its rows i (k ∈ max(first_i, first_j)..i), then
/// U_ij = g_ij / d_i and d_j = A_jj − Σᵢ U_ij g_ij. For a narrow band the time is the chain from
/// d_{j−1} to d_j; without a square root it is two products, a difference and a reciprocal.
/// Slices instead of indices keep bounds checks out of the inner loops.
#[inline(always)]
pub(crate) fn factor_profile(
    start: &[u32],
    u: &mut [f64],
    mut load: impl FnMut(usize, &mut [f64]),
    mut factored: impl FnMut(usize, &[f64], f64),
) -> Result<(), usize> {
    for (j, range) in start.windows(2).enumerate() {
        let (done, rest) = u.split_at_mut(range[0] as usize);
        let column = &mut rest[..(range[1] - range[0]) as usize];
        load(j, column);
        let (diag, off) = column.split_last_mut().expect("a column holds its diagonal");
        let fj = j - off.len();
        for t in 1..off.len() {
            let i = fj + t;
            let ci = &done[start[i] as usize..start[i + 1] as usize - 1];
            let fi = i - ci.len();
            let (above, rest) = off.split_at_mut(t);
            // Rows k ∈ max(fi, fj)..i are stored in both columns.
            rest[0] = if fi >= fj {
                sub_dot(rest[0], ci, &above[fi - fj..])
            } else {
                sub_dot(rest[0], &ci[fj - fi..], above)
            };
        }
        let a_jj = *diag;
        let mut d = a_jj;
        for (g, &end) in off.iter_mut().zip(&start[fj + 1..]) {
            let uij = *g * done[end as usize - 1];
            d -= uij * *g;
            *g = uij;
        }
        if !(d > 0.0 && d.is_finite()) {
            return Err(j);
        }
        *diag = 1.0 / d;
        factored(j, off, a_jj);
    }
    Ok(())
}

/// Row j of the forward substitution with the unit Uᵀ: x_j −= Σₖ U_kj x_k over the rows k of
/// `column` (column j of U above its diagonal), the operations of [`substitute`] in its order.
#[inline(always)]
pub(crate) fn forward_step(j: usize, column: &[f64], x: &mut [f64]) {
    let (done, rest) = x.split_at_mut(j);
    rest[0] = sub_dot(rest[0], column, &done[j - column.len()..]);
}

impl Skyline {
    /// Builds the profile for `pattern`, in its own order or in reverse Cuthill–McKee order,
    /// whichever stores less. Returns `None` when even the better profile exceeds `max_entries`
    /// (then a general sparse factorization is the better choice).
    pub fn try_new(pattern: &SparsePattern, max_entries: usize) -> Option<Self> {
        let n = pattern.n();
        let natural_len: usize = (0..n).map(|j| j - natural_first_row(pattern, j) + 1).sum();
        let rcm = if natural_len > max_entries || n <= 4096 { rcm_profile(pattern, natural_len) } else { None };
        let len = rcm.as_ref().map_or(natural_len, |r| r.len);
        if len > max_entries || len >= u32::MAX as usize {
            return None;
        }
        let (order, start, source) = match rcm {
            None => {
                let (start, source) = natural_source(pattern, len);
                (None, start, source)
            }
            Some(rcm) => {
                let (start, source) = rcm.source(pattern);
                (Some(rcm.order), start, source)
            }
        };
        let work = if order.is_some() { vec![0.0; 2 * n] } else { Vec::new() };
        Some(Self { order, start, source, u: vec![0.0; len], work })
    }

    /// Number of stored entries of the factor.
    pub fn len(&self) -> usize {
        self.u.len()
    }

    /// Whether the factor is empty (a 0 × 0 system).
    pub fn is_empty(&self) -> bool {
        self.u.is_empty()
    }

    /// Factors the matrix with values `a` (on the pattern given at construction). On a pivot that
    /// is not positive returns `Err(row)` with the original row.
    pub fn factor(&mut self, a: &[f64]) -> Result<(), usize> {
        let Self { order, start, source, u, .. } = self;
        let result = match source {
            Source::Entries(source) => {
                for (u, &s) in u.iter_mut().zip(source.iter()) {
                    *u = if s == u32::MAX { 0.0 } else { a[s as usize] };
                }
                factor_profile(start, u, |_, _| {}, |_, _, _| {})
            }
            // Copied column by column rather than in a pass of its own: the column is needed
            // right now.
            Source::Columns(positions) => factor_profile(
                start,
                u,
                |j, column| {
                    let p = positions[j] as usize;
                    column.copy_from_slice(&a[p..p + column.len()]);
                },
                |_, _, _| {},
            ),
        };
        result.map_err(|j| order.as_ref().map_or(j, |o| o[j]))
    }

    /// Solves A x = b in place after a successful [`Skyline::factor`].
    pub fn solve_in_place(&mut self, b: &mut [f64]) {
        let Some(order) = &self.order else {
            substitute(&self.start, &self.u, b);
            return;
        };
        let work = &mut self.work[..order.len()];
        for (w, &old) in work.iter_mut().zip(order) {
            *w = b[old];
        }
        substitute(&self.start, &self.u, work);
        for (w, &old) in work.iter().zip(order) {
            b[old] = *w;
        }
    }

    /// Solves A x₁ = b₁ and A x₂ = b₂ in place after a successful [`Skyline::factor`], in one
    /// forward and one backward pass: each column of U is loaded once for both right-hand sides,
    /// which for a small, narrow system costs little more than one solve. The results equal two
    /// calls of [`Skyline::solve_in_place`] exactly (the same operations in the same order).
    pub fn solve_pair_in_place(&mut self, b1: &mut [f64], b2: &mut [f64]) {
        let Some(order) = &self.order else {
            substitute_pair(&self.start, &self.u, b1, b2);
            return;
        };
        let n = order.len();
        let (w1, w2) = self.work[..2 * n].split_at_mut(n);
        for ((p, q), &old) in w1.iter_mut().zip(w2.iter_mut()).zip(order) {
            (*p, *q) = (b1[old], b2[old]);
        }
        substitute_pair(&self.start, &self.u, w1, w2);
        for ((p, q), &old) in w1.iter().zip(w2.iter()).zip(order) {
            (b1[old], b2[old]) = (*p, *q);
        }
    }
}

/// The double-double counterpart of [`Skyline`]'s factor (same profile and order), for systems
/// too ill-conditioned for f64. Plain indexed loops: this runs once per solve that needs it,
/// never in a sweep's loop.
impl Skyline {
    /// Factors the double-double matrix with values `a` (on the pattern given at construction)
    /// into `u` (resized to the profile; 1/d_j in each diagonal slot, as [`Skyline::factor`]).
    /// On a pivot that is not positive returns `Err(row)` with the original row.
    pub(crate) fn factor_extended(&self, a: &[DoubleDouble], u: &mut Vec<DoubleDouble>) -> Result<(), usize> {
        let start = |j: usize| self.start[j] as usize;
        u.clear();
        u.resize(self.u.len(), DoubleDouble::ZERO);
        match &self.source {
            Source::Entries(source) => {
                for (u, &s) in u.iter_mut().zip(source) {
                    *u = if s == u32::MAX { DoubleDouble::ZERO } else { a[s as usize] };
                }
            }
            Source::Columns(positions) => {
                for (j, &p) in positions.iter().enumerate() {
                    let len = start(j + 1) - start(j);
                    u[start(j)..start(j + 1)].copy_from_slice(&a[p as usize..p as usize + len]);
                }
            }
        }
        let n = self.start.len() - 1;
        // The same recurrences as `factor` (column j of the profile holds rows first_j..=j).
        for j in 0..n {
            let (cj, fj) = (start(j), j + 1 - (start(j + 1) - start(j)));
            for i in fj + 1..j {
                let (ci, fi) = (start(i), i + 1 - (start(i + 1) - start(i)));
                let mut g = u[cj + i - fj];
                for k in fi.max(fj)..i {
                    g -= u[ci + k - fi] * u[cj + k - fj];
                }
                u[cj + i - fj] = g;
            }
            let mut d = u[start(j + 1) - 1];
            for i in fj..j {
                let g = u[cj + i - fj];
                let uij = g * u[start(i + 1) - 1];
                d -= uij * g;
                u[cj + i - fj] = uij;
            }
            if !(d.0 > 0.0 && d.is_finite()) {
                return Err(self.order.as_ref().map_or(j, |o| o[j]));
            }
            u[start(j + 1) - 1] = d.recip();
        }
        Ok(())
    }

    /// Solves A x = b in place after a successful [`Skyline::factor_extended`] into `u`.
    pub(crate) fn solve_extended(&self, u: &[DoubleDouble], b: &mut [DoubleDouble]) {
        let start = |j: usize| self.start[j] as usize;
        let mut x: Vec<DoubleDouble> = match &self.order {
            Some(order) => order.iter().map(|&old| b[old]).collect(),
            None => b.to_vec(),
        };
        let n = x.len();
        let column = |j: usize| (&u[start(j)..start(j + 1) - 1], j + 1 - (start(j + 1) - start(j)));
        for j in 0..n {
            let (col, fj) = column(j);
            let (done, rest) = x.split_at_mut(j);
            for (&ukj, &xk) in col.iter().zip(&done[fj..]) {
                rest[0] -= ukj * xk;
            }
        }
        for (j, xj) in x.iter_mut().enumerate() {
            *xj *= u[start(j + 1) - 1];
        }
        for j in (0..n).rev() {
            let (col, fj) = column(j);
            let (above, rest) = x.split_at_mut(j);
            for (xk, &ukj) in above[fj..].iter_mut().zip(col) {
                *xk -= ukj * rest[0];
            }
        }
        match &self.order {
            Some(order) => order.iter().zip(&x).for_each(|(&old, &v)| b[old] = v),
            None => b.copy_from_slice(&x),
        }
    }
}

/// Solves UᵀDU x = b in place of `x`, in the factor's order: forward with the unit Uᵀ, then
/// back with the unit U, scaling each entry by 1/d just before the back pass first touches it.
/// (Scaling in a pass of its own would read all of U a third time, which is what a large system's
/// solve costs: it is bound by memory bandwidth.)
fn substitute(start: &[u32], u: &[f64], x: &mut [f64]) {
    let n = x.len();
    assert_eq!(n + 1, start.len(), "right-hand side of the wrong length");
    for (j, range) in start.windows(2).enumerate() {
        let col = &u[range[0] as usize..range[1] as usize - 1];
        let (done, rest) = x.split_at_mut(j);
        rest[0] = sub_dot(rest[0], col, &done[j - col.len()..]);
    }
    // x[scaled..] holds D⁻¹ y (minus the back pass's updates so far).
    let mut scaled = n;
    for (j, range) in start.windows(2).enumerate().rev() {
        let col = &u[range[0] as usize..range[1] as usize - 1];
        let first = j - col.len();
        if first < scaled {
            for (xk, &end) in x[first..scaled].iter_mut().zip(&start[first + 1..]) {
                *xk *= u[end as usize - 1];
            }
            scaled = first;
        }
        let (above, rest) = x.split_at_mut(j);
        let xj = rest[0];
        for (xk, &ukj) in above[first..].iter_mut().zip(col) {
            *xk -= ukj * xj;
        }
    }
}

/// [`substitute`] for two right-hand sides at once, with the same operations on each.
pub(crate) fn substitute_pair(start: &[u32], u: &[f64], x1: &mut [f64], x2: &mut [f64]) {
    let n = x1.len();
    assert!(n + 1 == start.len() && x2.len() == n, "right-hand sides of the wrong length");
    for (j, range) in start.windows(2).enumerate() {
        let col = &u[range[0] as usize..range[1] as usize - 1];
        let first = j - col.len();
        let (done1, rest1) = x1.split_at_mut(j);
        let (done2, rest2) = x2.split_at_mut(j);
        let (mut s1, mut s2) = (rest1[0], rest2[0]);
        for ((&ukj, &p), &q) in col.iter().zip(&done1[first..]).zip(&done2[first..]) {
            s1 -= ukj * p;
            s2 -= ukj * q;
        }
        (rest1[0], rest2[0]) = (s1, s2);
    }
    back_substitute_pair(start, u, x1, x2);
}

/// The second half of [`substitute_pair`]: the scaling by D⁻¹ and the back substitution with
/// the unit U, for right-hand sides already through the forward substitution.
pub(crate) fn back_substitute_pair(start: &[u32], u: &[f64], x1: &mut [f64], x2: &mut [f64]) {
    let n = x1.len();
    assert!(n + 1 == start.len() && x2.len() == n, "right-hand sides of the wrong length");
    let mut scaled = n;
    for (j, range) in start.windows(2).enumerate().rev() {
        let col = &u[range[0] as usize..range[1] as usize - 1];
        let first = j - col.len();
        if first < scaled {
            let ends = &start[first + 1..];
            for ((p, q), &end) in x1[first..scaled].iter_mut().zip(x2[first..scaled].iter_mut()).zip(ends) {
                let inv = u[end as usize - 1];
                (*p, *q) = (*p * inv, *q * inv);
            }
            scaled = first;
        }
        let (above1, rest1) = x1.split_at_mut(j);
        let (above2, rest2) = x2.split_at_mut(j);
        let (y1, y2) = (rest1[0], rest2[0]);
        for ((p, q), &ukj) in above1[first..].iter_mut().zip(above2[first..].iter_mut()).zip(col) {
            *p -= ukj * y1;
            *q -= ukj * y2;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Diagonally dominant symmetric values on `pattern` (so SPD).
    fn spd_values(pattern: &SparsePattern) -> Vec<f64> {
        let mut a = vec![0.0; pattern.nnz()];
        for j in 0..pattern.n() {
            for (i, p) in pattern.column(j) {
                a[p] = if i == j { 10.0 + i as f64 } else { -1.0 / (1.0 + (i + j) as f64) };
            }
        }
        a
    }

    fn pattern_where(n: usize, coupled: impl Fn(usize, usize) -> bool) -> SparsePattern {
        let entries = (0..n).flat_map(|i| (0..n).map(move |j| (i, j)));
        SparsePattern::from_entries(n, entries.filter(|&(i, j)| coupled(i, j) || coupled(j, i)))
    }

    /// Factors SPD values on `pattern`, checks the residual of a solve against the matrix, and
    /// checks that the fused pair solve gives exactly the two single solves.
    fn check_solves(pattern: &SparsePattern) -> Skyline {
        let n = pattern.n();
        let a = spd_values(pattern);
        let mut sky = Skyline::try_new(pattern, usize::MAX).unwrap();
        sky.factor(&a).unwrap();
        let b: Vec<f64> = (0..n).map(|i| (i as f64).sin() + 1.0).collect();
        let c: Vec<f64> = (0..n).map(|i| (i as f64 * 0.7).cos() - 0.3).collect();
        let mut x = b.clone();
        sky.solve_in_place(&mut x);
        let mut ax = vec![0.0; n];
        pattern.mul_vec_into(&a, &x, &mut ax);
        for (p, q) in ax.iter().zip(&b) {
            // Entries of A are at most 10 + n, x is O(1): a few ulps of that per row.
            assert!((p - q).abs() < 1e-14 * (10.0 + n as f64), "{p} vs {q}");
        }
        let mut y = c.clone();
        sky.solve_in_place(&mut y);
        let (mut x2, mut y2) = (b, c);
        sky.solve_pair_in_place(&mut x2, &mut y2);
        assert_eq!((x2, y2), (x, y), "the pair solve does the single solves' operations");
        sky
    }

    #[test]
    fn solves_in_the_natural_order() {
        // A band plus a last row and column coupled to all: no holes, so columns are copied whole.
        let n = 9;
        let sky = check_solves(&pattern_where(n, |i, j| i.abs_diff(j) <= 1 || j == n - 1));
        assert!(sky.order.is_none());
        assert!(matches!(sky.source, Source::Columns(_)));
    }

    #[test]
    fn solves_in_the_natural_order_with_holes() {
        // Column j reaches row j − 2 but skips row j − 1 for even j: the profile has fill.
        let sky = check_solves(&pattern_where(8, |i, j| j == i + 2 || (j == i + 1 && i % 2 == 0)));
        assert!(sky.order.is_none());
        assert!(matches!(sky.source, Source::Entries(_)));
    }

    #[test]
    fn solves_in_reverse_cuthill_mckee_order() {
        // A hub numbered first reaches into every column; RCM numbers it last.
        let n = 12;
        let sky = check_solves(&pattern_where(n, |i, j| i == 0 || j == i + 1));
        assert!(sky.order.is_some());
        assert!(sky.len() < n * (n + 1) / 2);
    }

    #[test]
    fn a_non_positive_pivot_names_its_row() {
        let pattern = SparsePattern::from_entries(2, [(0, 1), (1, 0)]);
        // [[1, 2], [2, 1]] is indefinite: the second pivot is 1 − 2·2/1 = −3.
        let mut a = vec![0.0; pattern.nnz()];
        for j in 0..2 {
            for (i, p) in pattern.column(j) {
                a[p] = if i == j { 1.0 } else { 2.0 };
            }
        }
        let mut sky = Skyline::try_new(&pattern, usize::MAX).unwrap();
        assert_eq!(sky.factor(&a), Err(1));
    }
}
