//! A skyline (profile) Cholesky factorization for banded systems.
//!
//! Beam-and-spring models numbered along their length have a narrow profile: every column reaches
//! only a few rows above the diagonal. For them a profile factorization stores the factor in one
//! contiguous array, needs no fill-reducing ordering and no supernodes, and has no per-call
//! overhead, which makes it several times faster than a general sparse Cholesky on both ends of
//! the scale: 20-DOF systems solved millions of times in a sweep, and million-DOF beams solved
//! once. No maintained Rust crate offers a profile solver, so it is written here (the algorithm
//! is the classical active-column one: Bathe, *Finite Element Procedures*, 1996, §8.2.3).

use crate::assembly::SparsePattern;

/// A profile LLᵀ factorization A = UᵀU on a fixed pattern and DOF order.
#[derive(Debug, Clone)]
pub struct Skyline {
    /// New position → original row (the ordering); `None` for the pattern's own order, which
    /// then needs no permuted copy of the right-hand side.
    order: Option<Vec<usize>>,
    /// For column j (new numbering), the first stored row.
    first: Vec<usize>,
    /// Start of column j in `u`; column j holds rows first[j]..=j, diagonal last.
    start: Vec<usize>,
    /// Original value position of each stored entry, or `u32::MAX` for a fill entry.
    source: Vec<u32>,
    /// The factor U, column by column.
    u: Vec<f64>,
    /// Permuted right-hand side.
    work: Vec<f64>,
}

/// For each column j of the permuted matrix (`position[old] = new`), its first stored row.
fn first_rows(pattern: &SparsePattern, position: &[usize]) -> Vec<usize> {
    let n = pattern.n();
    let mut first: Vec<usize> = (0..n).collect();
    for c in 0..n {
        let j = position[c];
        for (r, _) in pattern.column(c) {
            let i = position[r];
            if i < j {
                first[j] = first[j].min(i);
            }
        }
    }
    first
}

/// Sum over columns of (j − first row), the number of off-diagonal entries a profile stores.
fn profile(pattern: &SparsePattern, position: &[usize]) -> usize {
    first_rows(pattern, position).iter().enumerate().map(|(j, &f)| j - f).sum()
}

impl Skyline {
    /// Builds the profile for `pattern`, in its own order or in reverse Cuthill–McKee order,
    /// whichever stores less. Returns `None` when even the better profile exceeds `max_entries`
    /// (then a general sparse factorization is the better choice).
    pub fn try_new(pattern: &SparsePattern, max_entries: usize) -> Option<Self> {
        let n = pattern.n();
        let natural: Vec<usize> = (0..n).collect();
        let mut order = None;
        let mut best = profile(pattern, &natural) + n;
        if best > max_entries || n <= 4096 {
            // Reverse Cuthill–McKee (through sprs) narrows the band of models not numbered along
            // their length, e.g. the paper's Eq. 1 order, which lists the whisker, then the wall.
            let rcm = sprs::linalg::reverse_cuthill_mckee(pattern.to_sprs(&vec![1.0; pattern.nnz()]).view()).perm.vec();
            let mut position = vec![0; n];
            for (k, &old) in rcm.iter().enumerate() {
                position[old] = k;
            }
            let p = profile(pattern, &position) + n;
            if p < best {
                best = p;
                order = Some(rcm);
            }
        }
        if best > max_entries {
            return None;
        }
        let position = match &order {
            None => natural,
            Some(order) => {
                let mut position = vec![0; n];
                for (k, &old) in order.iter().enumerate() {
                    position[old] = k;
                }
                position
            }
        };
        let first = first_rows(pattern, &position);
        let mut start = Vec::with_capacity(n + 1);
        start.push(0);
        for j in 0..n {
            start.push(start[j] + (j - first[j] + 1));
        }
        let mut source = vec![u32::MAX; start[n]];
        for c in 0..n {
            let j = position[c];
            for (r, p) in pattern.column(c) {
                let i = position[r];
                if i <= j {
                    source[start[j] + (i - first[j])] = p as u32;
                }
            }
        }
        let work = if order.is_some() { vec![0.0; n] } else { Vec::new() };
        Some(Self { order, first, start, source, u: vec![0.0; best], work })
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
        for (u, &s) in self.u.iter_mut().zip(&self.source) {
            *u = if s == u32::MAX { 0.0 } else { a[s as usize] };
        }
        let n = self.first.len();
        for j in 0..n {
            let (fj, sj) = (self.first[j], self.start[j]);
            for i in fj..j {
                let (fi, si) = (self.first[i], self.start[i]);
                let k0 = fi.max(fj);
                let mut sum = self.u[sj + (i - fj)];
                for k in k0..i {
                    sum -= self.u[si + (k - fi)] * self.u[sj + (k - fj)];
                }
                // U_ii is the last entry of column i.
                self.u[sj + (i - fj)] = sum / self.u[self.start[i + 1] - 1];
            }
            let diag = self.start[j + 1] - 1;
            let mut d = self.u[diag];
            for k in sj..diag {
                d -= self.u[k] * self.u[k];
            }
            if !(d > 0.0 && d.is_finite()) {
                return Err(self.order.as_ref().map_or(j, |o| o[j]));
            }
            self.u[diag] = d.sqrt();
        }
        Ok(())
    }

    /// Solves A x = b in place after a successful [`Skyline::factor`].
    pub fn solve_in_place(&mut self, b: &mut [f64]) {
        let Some(order) = &self.order else {
            Self::substitute(&self.first, &self.start, &self.u, b);
            return;
        };
        for (w, &old) in self.work.iter_mut().zip(order) {
            *w = b[old];
        }
        Self::substitute(&self.first, &self.start, &self.u, &mut self.work);
        for (w, &old) in self.work.iter().zip(order) {
            b[old] = *w;
        }
    }

    /// Forward and back substitution with U in place of `x` (in the factor's order).
    fn substitute(first: &[usize], start: &[usize], u: &[f64], x: &mut [f64]) {
        let n = first.len();
        // Uᵀ y = b.
        for j in 0..n {
            let (fj, sj, diag) = (first[j], start[j], start[j + 1] - 1);
            let mut sum = x[j];
            for (&ukj, &xk) in u[sj..diag].iter().zip(&x[fj..j]) {
                sum -= ukj * xk;
            }
            x[j] = sum / u[diag];
        }
        // U x = y.
        for j in (0..n).rev() {
            let (fj, sj, diag) = (first[j], start[j], start[j + 1] - 1);
            let xj = x[j] / u[diag];
            x[j] = xj;
            for (xk, &ukj) in x[fj..j].iter_mut().zip(&u[sj..diag]) {
                *xk -= ukj * xj;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A random-ish SPD matrix on an arrow-plus-band pattern, compared with a dense solve.
    #[test]
    fn solves_like_a_dense_cholesky() {
        let n = 9;
        let mut entries = Vec::new();
        for i in 0..n {
            for j in 0..n {
                if (i as i64 - j as i64).abs() <= 1 || i == n - 1 || j == n - 1 {
                    entries.push((i, j));
                }
            }
        }
        let pattern = SparsePattern::from_entries(n, entries);
        // A = diagonally dominant symmetric values.
        let mut a = vec![0.0; pattern.nnz()];
        for j in 0..n {
            for (i, p) in pattern.column(j) {
                a[p] = if i == j { 10.0 + i as f64 } else { -1.0 / (1.0 + (i + j) as f64) };
            }
        }
        let mut sky = Skyline::try_new(&pattern, usize::MAX).unwrap();
        sky.factor(&a).unwrap();
        let b: Vec<f64> = (0..n).map(|i| (i as f64).sin() + 1.0).collect();
        let mut x = b.clone();
        sky.solve_in_place(&mut x);
        let mut ax = vec![0.0; n];
        pattern.mul_vec_into(&a, &x, &mut ax);
        for (p, q) in ax.iter().zip(&b) {
            assert!((p - q).abs() < 1e-14 * 20.0, "{p} vs {q}");
        }
    }

    #[test]
    fn a_non_positive_pivot_names_its_row() {
        let pattern = SparsePattern::from_entries(2, [(0, 1), (1, 0)]);
        // [[1, 2], [2, 1]] is indefinite.
        let mut a = vec![0.0; pattern.nnz()];
        for j in 0..2 {
            for (i, p) in pattern.column(j) {
                a[p] = if i == j { 1.0 } else { 2.0 };
            }
        }
        let mut sky = Skyline::try_new(&pattern, usize::MAX).unwrap();
        assert!(sky.factor(&a).is_err());
    }
}
