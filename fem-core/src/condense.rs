//! Static condensation for parameter sweeps.
//!
//! In a sweep over a few spring constants only the rows of the DOFs those springs connect change
//! from one solve to the next. Splitting the factored system into those varying DOFs V and the
//! static rest S,
//!
//! ```text
//! [A_SS  A_SV] [x_S]   [b_S]          S = A_VV − A_VS A_SS⁻¹ A_SV   (Schur complement)
//! [A_VS  A_VV] [x_V] = [b_V]   gives   S x_V = b_V − A_VS A_SS⁻¹ b_S,   x_S = A_SS⁻¹ b_S − A_SS⁻¹ A_SV x_V,
//! ```
//!
//! so A_SS is factored once, B = A_SS⁻¹ A_SV and C = A_VS B are kept, and each solve factors
//! only the small dense S = A_VV − C. The cache is keyed on the static entries themselves: a
//! solve whose entries outside V×V differ (bit for bit) from the cached ones condenses afresh, so
//! a wrong choice of V costs time, never correctness.
//!
//! The mechanism check is the fast path of [`crate::CholeskySolver`]'s, on the whole system: one
//! step of inverse iteration, y = A⁻¹ [0; z_V] = [−B S⁻¹ z_V; S⁻¹ z_V], then the Rayleigh
//! quotient with the true A against the same threshold. Whenever the condensed path fails (a
//! pivot, the check, an A_SS that is singular or only passes the slow path) the caller solves
//! the point by the general path, which then refines or gives the diagnosis.

use crate::assembly::SparsePattern;
use crate::linalg::CholeskySolver;
use crate::linalg::dense::{dense_cholesky, dense_solve};
use crate::linalg::mechanism::{scaled_rayleigh_quotient, start_direction};

/// The largest varying set that is condensed: S is dense, and factored at every solve.
pub const MAX_CONDENSED_DOFS: usize = 48;

/// Cached condensation of a system onto its varying rows.
#[derive(Debug, Clone)]
pub(crate) struct Condensation {
    /// System rows in V and in S, ascending.
    v: Vec<usize>,
    s: Vec<usize>,
    /// All system values when last condensed, with the V×V entries overwritten by each solve's
    /// own, so that "static part unchanged" is one comparison of whole arrays.
    snapshot: Vec<f64>,
    /// Whether the cache holds a condensation of `static_values`.
    valid: bool,
    /// Whether A_SS was not positive definite for `static_values` (then every solve takes the
    /// general path until the static entries change).
    static_failed: bool,
    /// (value position, row in V, column in V) of the stored V×V entries.
    vv: Vec<(u32, u32, u32)>,
    /// (value position, row in V, row in S) of the stored A_VS entries.
    vs: Vec<(u32, u32, u32)>,
    /// A_SS on its own pattern: value positions in the system, values, factorization.
    ss_gather: Vec<u32>,
    ss_values: Vec<f64>,
    ss: CholeskySolver,
    /// B = A_SS⁻¹ A_SV (n_S × n_V, column-major) and C = A_VS B (n_V × n_V, column-major).
    b: Vec<f64>,
    c: Vec<f64>,
    /// Right-hand-side cache: b_S, y_S = A_SS⁻¹ b_S and d = A_VS y_S.
    rhs_s: Vec<f64>,
    y_s: Vec<f64>,
    d: Vec<f64>,
    rhs_valid: bool,
    /// Scratch: the dense Schur complement and its factor (column-major), V-vectors, a full probe.
    schur: Vec<f64>,
    start: Vec<f64>,
    probe_v: Vec<f64>,
    x_v: Vec<f64>,
    probe: Vec<f64>,
}

/// The system's entries by block: V×V and V×S positions with their block indices, and A_SS
/// on its own pattern with the system position of each of its entries.
struct Split {
    vv: Vec<(u32, u32, u32)>,
    vs: Vec<(u32, u32, u32)>,
    ss_pattern: SparsePattern,
    ss_gather: Vec<u32>,
}

impl Split {
    /// `in_v[i]`: the index of row i in V, if varying; `in_s[i]`: its index in S otherwise.
    fn new(pattern: &SparsePattern, in_v: &[Option<u32>], in_s: &[u32]) -> Self {
        let (mut vv, mut vs, mut ss_entries, mut ss_gather_by_entry) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
        for j in 0..pattern.n() {
            for (i, p) in pattern.column(j) {
                let p32 = p as u32;
                match (in_v[i], in_v[j]) {
                    (Some(vi), Some(vj)) => vv.push((p32, vi, vj)),
                    (Some(vi), None) => vs.push((p32, vi, in_s[j])),
                    (None, None) => {
                        ss_entries.push((in_s[i] as usize, in_s[j] as usize));
                        ss_gather_by_entry.push(((in_s[i], in_s[j]), p32));
                    }
                    (None, Some(_)) => {} // A_SV: the transpose of A_VS, read through it
                }
            }
        }
        let ns = in_s.iter().filter(|&&k| k != u32::MAX).count();
        let ss_pattern = SparsePattern::from_entries(ns, ss_entries);
        let mut ss_gather = vec![0; ss_pattern.nnz()];
        for ((i, j), p) in ss_gather_by_entry {
            ss_gather[ss_pattern.position(i as usize, j as usize).expect("entry listed")] = p;
        }
        Self { vv, vs, ss_pattern, ss_gather }
    }
}

/// Why a condensed solve did not happen; the caller then takes the general path.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct Declined;

impl Condensation {
    /// Prepares a condensation of systems on `pattern` onto rows `varying` (any order, no
    /// duplicates). `None` when condensing would not pay: V empty, larger than
    /// [`MAX_CONDENSED_DOFS`] or than half the system.
    pub(crate) fn try_new(pattern: &SparsePattern, varying: &[usize]) -> Option<Self> {
        let n = pattern.n();
        let mut in_v = vec![None; n];
        let mut v: Vec<usize> = varying.iter().copied().filter(|&i| i < n).collect();
        v.sort_unstable();
        v.dedup();
        if v.is_empty() || v.len() > MAX_CONDENSED_DOFS || 2 * v.len() > n {
            return None;
        }
        for (k, &i) in v.iter().enumerate() {
            in_v[i] = Some(k as u32);
        }
        let s: Vec<usize> = (0..n).filter(|&i| in_v[i].is_none()).collect();
        let mut in_s = vec![u32::MAX; n];
        for (k, &i) in s.iter().enumerate() {
            in_s[i] = k as u32;
        }
        let Split { vv, vs, ss_pattern, ss_gather } = Split::new(pattern, &in_v, &in_s);
        let ss = CholeskySolver::try_new(&ss_pattern).ok()?;
        let (nv, ns) = (v.len(), s.len());
        let start = v.iter().map(|&i| start_direction(i)).collect();
        Some(Self {
            snapshot: vec![0.0; pattern.nnz()],
            valid: false,
            static_failed: false,
            vv,
            vs,
            ss_values: vec![0.0; ss_gather.len()],
            ss_gather,
            ss,
            b: vec![0.0; ns * nv],
            c: vec![0.0; nv * nv],
            rhs_s: vec![0.0; ns],
            y_s: vec![0.0; ns],
            d: vec![0.0; nv],
            rhs_valid: false,
            schur: vec![0.0; nv * nv],
            start,
            probe_v: vec![0.0; nv],
            x_v: vec![0.0; nv],
            probe: vec![0.0; n],
            v,
            s,
        })
    }

    /// Number of varying rows.
    pub(crate) fn n_varying(&self) -> usize {
        self.v.len()
    }

    /// Factors A_SS and forms B and C for the static entries of `a`.
    fn condense(&mut self, a: &[f64]) -> Result<(), Declined> {
        self.snapshot.copy_from_slice(a);
        self.valid = false;
        self.rhs_valid = false;
        for (value, &p) in self.ss_values.iter_mut().zip(&self.ss_gather) {
            *value = a[p as usize];
        }
        // An A_SS accepted only after refinement would make B inaccurate: decline it too.
        if self.ss.factor(&self.ss_values).is_err() || !self.ss.is_well_conditioned() {
            self.static_failed = true;
            return Err(Declined);
        }
        self.static_failed = false;
        let (nv, ns) = (self.v.len(), self.s.len());
        // B column by column: A_SS⁻¹ times column k of A_SV (= row k of A_VS).
        self.b.fill(0.0);
        for &(p, vi, si) in &self.vs {
            self.b[vi as usize * ns + si as usize] = a[p as usize];
        }
        for col in self.b.chunks_exact_mut(ns.max(1)).take(nv) {
            self.ss.solve_in_place(col);
        }
        self.c.fill(0.0);
        for &(p, vi, si) in &self.vs {
            let avs = a[p as usize];
            for j in 0..nv {
                self.c[j * nv + vi as usize] += avs * self.b[j * ns + si as usize];
            }
        }
        self.valid = true;
        Ok(())
    }

    /// Solves A x = rhs for system values `a` (pattern and diagonal positions those of `general`,
    /// the caller's factorization of the whole system), writing x. Declines when the system is
    /// not clearly positive definite: its scaled Rayleigh quotient is below the threshold of
    /// `general`'s fast path.
    pub(crate) fn solve(
        &mut self,
        pattern: &SparsePattern,
        general: &CholeskySolver,
        a: &[f64],
        rhs: &[f64],
        x: &mut [f64],
    ) -> Result<(), Declined> {
        for &(p, _, _) in &self.vv {
            self.snapshot[p as usize] = a[p as usize];
        }
        // No early exit: the whole comparison vectorizes.
        let same_static = !a.iter().zip(&self.snapshot).fold(false, |d, (x, y)| d | (x != y));
        if !same_static || !(self.valid || self.static_failed) {
            self.condense(a)?;
        } else if self.static_failed {
            return Err(Declined);
        }
        self.update_rhs(a, rhs);
        // S = A_VV − C, factored in place (lower triangle, column-major).
        let nv = self.v.len();
        self.schur.iter_mut().zip(&self.c).for_each(|(s, c)| *s = -c);
        for &(p, vi, vj) in &self.vv {
            self.schur[vj as usize * nv + vi as usize] += a[p as usize];
        }
        dense_cholesky(&mut self.schur, nv).map_err(|_| Declined)?;
        self.check(pattern, general, a)?;
        self.back_substitute(rhs, x);
        Ok(())
    }

    /// Refreshes the right-hand-side cache (b_S, y_S = A_SS⁻¹ b_S, d = A_VS y_S) if b_S changed.
    fn update_rhs(&mut self, a: &[f64], rhs: &[f64]) {
        if self.rhs_valid && self.s.iter().zip(&self.rhs_s).all(|(&i, &b)| rhs[i] == b) {
            return;
        }
        for ((b, y), &i) in self.rhs_s.iter_mut().zip(self.y_s.iter_mut()).zip(&self.s) {
            *b = rhs[i];
            *y = rhs[i];
        }
        self.ss.solve_in_place(&mut self.y_s);
        self.d.fill(0.0);
        for &(p, vi, si) in &self.vs {
            self.d[vi as usize] += a[p as usize] * self.y_s[si as usize];
        }
        self.rhs_valid = true;
    }

    /// The mechanism check on the whole system, with the factored Schur complement: the probe
    /// y = A⁻¹ [0; z_V] and its scaled Rayleigh quotient against `general`'s fast threshold.
    fn check(&mut self, pattern: &SparsePattern, general: &CholeskySolver, a: &[f64]) -> Result<(), Declined> {
        let (nv, ns) = (self.v.len(), self.s.len());
        let diagonal = general.diagonal_positions();
        for ((z, &w), &i) in self.probe_v.iter_mut().zip(&self.start).zip(&self.v) {
            *z = w * a[diagonal[i]].sqrt();
        }
        dense_solve(&self.schur, nv, &mut self.probe_v);
        for (k, &i) in self.s.iter().enumerate() {
            let mut sum = 0.0;
            for (j, &yj) in self.probe_v.iter().enumerate() {
                sum -= self.b[j * ns + k] * yj;
            }
            self.probe[i] = sum;
        }
        for (&i, &y) in self.v.iter().zip(&self.probe_v) {
            self.probe[i] = y;
        }
        let (rho, _, _) = scaled_rayleigh_quotient(pattern, diagonal, a, &mut self.probe);
        // `>=` is false for NaN too.
        if rho >= general.accept_threshold() { Ok(()) } else { Err(Declined) }
    }

    /// x_V = S⁻¹ (b_V − d), x_S = y_S − B x_V, with the factored S and the cached right-hand side.
    fn back_substitute(&mut self, rhs: &[f64], x: &mut [f64]) {
        let (nv, ns) = (self.v.len(), self.s.len());
        for ((xv, &i), &d) in self.x_v.iter_mut().zip(&self.v).zip(&self.d) {
            *xv = rhs[i] - d;
        }
        dense_solve(&self.schur, nv, &mut self.x_v);
        for (k, &i) in self.s.iter().enumerate() {
            let mut sum = self.y_s[k];
            for (j, &xj) in self.x_v.iter().enumerate() {
                sum -= self.b[j * ns + k] * xj;
            }
            x[i] = sum;
        }
        for (&i, &xv) in self.v.iter().zip(&self.x_v) {
            x[i] = xv;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A free chain of springs (a rigid translation): its Schur complement on the last DOF is
    /// zero up to rounding, which a pivot test alone can pass as a tiny positive number; the
    /// Rayleigh check with the whole matrix must still decline every one of these.
    #[test]
    fn a_floating_chain_is_declined() {
        let n = 6;
        let pattern = SparsePattern::from_entries(n, (0..n).flat_map(|i| [(i, i), (i, (i + 1) % n), ((i + 1) % n, i)]));
        let mut positives = 0;
        for trial in 0..200 {
            let k: Vec<f64> = (0..n - 1).map(|i| 1e3 * (1.0 + ((trial * 7 + i * 13) % 17) as f64 / 3.0)).collect();
            let mut a = vec![0.0; pattern.nnz()];
            for (i, &ki) in k.iter().enumerate() {
                for (r, c, v) in [(i, i, ki), (i + 1, i + 1, ki), (i, i + 1, -ki), (i + 1, i, -ki)] {
                    a[pattern.position(r, c).unwrap()] += v;
                }
            }
            let mut c = Condensation::try_new(&pattern, &[n - 1]).unwrap();
            let general = CholeskySolver::try_new(&pattern).unwrap();
            let diagonal = pattern.diagonal_positions();
            let mut x = vec![0.0; n];
            let rhs = vec![1.0; n];
            // The Schur complement's pivot, as the solve computes it.
            c.condense(&a).unwrap();
            let pivot = a[diagonal[n - 1]] - c.c[0];
            positives += usize::from(pivot > 0.0);
            assert_eq!(c.solve(&pattern, &general, &a, &rhs, &mut x), Err(Declined), "trial {trial}");
        }
        assert!(positives > 0, "some pivots come out positive, so the pivot test alone would not do");
    }
}
