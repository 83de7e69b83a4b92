//! Sparse symmetric positive-definite factorization on a fixed pattern, with the mechanism check
//! and, for ill-conditioned systems, iterative refinement.

use std::sync::Arc;

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::cholesky::llt::factor::LltRegularization;
use faer::sparse::linalg::cholesky::{
    CholeskySymbolicParams, LltRef, SymbolicCholesky, SymbolicCholeskyRaw, SymmetricOrdering,
    factorize_symbolic_cholesky,
};
use faer::sparse::{SparseColMatRef, SymbolicSparseColMatRef};
use faer::{Conj, MatMut, Par, Side};

use crate::assembly::SparsePattern;
use crate::error::CoreError;
use crate::linalg::mechanism::{
    FactorError, MAX_REFINEMENT_STEPS, REFINED_TOLERANCE, accept_threshold, scaled_rayleigh_quotient, start_direction,
    verdict,
};
use crate::linalg::skyline::Skyline;
use crate::linalg::{compensated, extended};
use crate::precision::DoubleDouble;

/// A Cholesky-type factorization of a symmetric positive-definite matrix on a fixed pattern
/// (LDLᵀ in the profile backend, LLᵀ in the sparse one).
///
/// All structural work is done once in [`CholeskySolver::try_new`]; [`CholeskySolver::factor`]
/// redoes only the numeric work, with no allocation. Two backends, chosen from the pattern:
/// - a profile ([`Skyline`]) factorization when the profile, in the pattern's own order or in
///   reverse Cuthill–McKee order, stores at most four times the matrix's entries: banded
///   beam-and-spring systems of any size;
/// - faer's sparse Cholesky with an AMD ordering otherwise (2D and 3D meshes).
///
/// After each factorization the mechanism check runs (see the crate documentation, "The
/// mechanism check"): a well-conditioned factor is accepted at once; an ill-conditioned one is
/// refined and then accepted, reported as a mechanism ([`FactorError::NotPositiveDefinite`]) or
/// reported as too inaccurate ([`FactorError::Inaccurate`]).
#[derive(Debug, Clone)]
pub struct CholeskySolver {
    pattern: Arc<SparsePattern>,
    diagonal: Vec<usize>,
    backend: Backend,
    /// Fixed start direction w of the inverse-iteration check (entries in [-1, 1)).
    start: Vec<f64>,
    /// The inverse-iteration vector y of the check.
    probe: Vec<f64>,
    /// ρ (f64) from which the factor is accepted without refinement.
    threshold: f64,
    /// Scratch of the slow path, sized on its first use (large systems rarely need it).
    slow: Slow,
    factored: bool,
    /// Whether the last factorization was accepted on the fast path.
    well_conditioned: bool,
}

/// Buffers of the refinement: the right-hand side kept for it, the probe's start vector z, the
/// residuals of probe and solution, and the compensated sums' low parts.
#[derive(Debug, Clone, Default)]
struct Slow {
    rhs: Vec<f64>,
    z: Vec<f64>,
    ry: Vec<f64>,
    rx: Vec<f64>,
    low: Vec<f64>,
}

#[derive(Debug, Clone)]
enum Backend {
    Skyline(Skyline),
    Sparse {
        symbolic: Arc<SymbolicCholesky<usize>>,
        l_values: Vec<f64>,
        factor_mem: MemBufferCell,
        solve_mem: MemBufferCell,
    },
}

/// A `MemBuffer` that clones as a fresh buffer of the same size (it only holds scratch space).
struct MemBufferCell {
    req: faer::dyn_stack::StackReq,
    buf: MemBuffer,
}

impl Clone for MemBufferCell {
    fn clone(&self) -> Self {
        Self { req: self.req, buf: MemBuffer::new(self.req) }
    }
}

impl std::fmt::Debug for MemBufferCell {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("MemBufferCell").field("bytes", &self.req.size_bytes()).finish()
    }
}

impl MemBufferCell {
    fn try_new(req: faer::dyn_stack::StackReq) -> Result<Self, CoreError> {
        let buf = MemBuffer::try_new(req).map_err(|_| CoreError::Backend("out of memory for scratch space".into()))?;
        Ok(Self { req, buf })
    }
}

impl Backend {
    fn try_new(pattern: &SparsePattern) -> Result<Self, CoreError> {
        if let Some(skyline) = Skyline::try_new(pattern, 4 * pattern.nnz() + pattern.n()) {
            return Ok(Backend::Skyline(skyline));
        }
        let symbolic = factorize_symbolic_cholesky(
            pattern.as_faer(),
            Side::Lower,
            SymmetricOrdering::Amd,
            CholeskySymbolicParams::default(),
        )
        .map_err(|e| CoreError::Backend(format!("{e:?}")))?;
        Ok(Backend::Sparse {
            factor_mem: MemBufferCell::try_new(
                symbolic.factorize_numeric_llt_scratch::<f64>(Par::Seq, Default::default()),
            )?,
            solve_mem: MemBufferCell::try_new(symbolic.solve_in_place_scratch::<f64>(1, Par::Seq))?,
            l_values: vec![0.0; symbolic.len_val()],
            symbolic: Arc::new(symbolic),
        })
    }

    /// The numeric factorization; on a pivot that is not positive, the original row if known.
    fn factor(&mut self, pattern: &SparsePattern, a: &[f64]) -> Result<(), Option<usize>> {
        let n = pattern.n();
        match self {
            Backend::Skyline(s) => s.factor(a).map_err(Some),
            Backend::Sparse { symbolic, l_values, factor_mem, .. } => {
                let sym = SymbolicSparseColMatRef::new_checked(n, n, pattern.col_ptr(), None, pattern.row_idx());
                let result = symbolic.factorize_numeric_llt::<f64>(
                    l_values,
                    SparseColMatRef::new(sym, a),
                    Side::Lower,
                    LltRegularization::default(),
                    Par::Seq,
                    MemStack::new(&mut factor_mem.buf),
                    Default::default(),
                );
                let Err(faer::linalg::cholesky::llt::factor::LltError::NonPositivePivot { index }) = result else {
                    return Ok(());
                };
                // faer 0.24 counts the failing pivot from 1 in its simplicial factorization and
                // from 0 in its supernodal one, in its permuted order; map it back.
                let simplicial = matches!(symbolic.raw(), SymbolicCholeskyRaw::Simplicial(_));
                let index = if simplicial { index.wrapping_sub(1) } else { index };
                Err(match symbolic.perm() {
                    Some(p) => p.arrays().0.get(index).copied(),
                    None => (index < n).then_some(index),
                })
            }
        }
    }

    fn solve_in_place(&mut self, b: &mut [f64]) {
        match self {
            Backend::Skyline(s) => s.solve_in_place(b),
            Backend::Sparse { symbolic, l_values, solve_mem, .. } => {
                let llt = LltRef::<usize, f64>::new(symbolic, l_values);
                let rhs = MatMut::from_column_major_slice_mut(b, b.len(), 1);
                llt.solve_in_place_with_conj(Conj::No, rhs, Par::Seq, MemStack::new(&mut solve_mem.buf));
            }
        }
    }

    /// Two solves; fused into one pass over the factor in the profile backend.
    fn solve_pair_in_place(&mut self, b1: &mut [f64], b2: &mut [f64]) {
        match self {
            Backend::Skyline(s) => s.solve_pair_in_place(b1, b2),
            Backend::Sparse { .. } => {
                self.solve_in_place(b1);
                self.solve_in_place(b2);
            }
        }
    }
}

impl CholeskySolver {
    /// Structural analysis of `pattern` (symmetric, diagonal stored).
    pub fn try_new(pattern: &SparsePattern) -> Result<Self, CoreError> {
        Self::try_new_shared(Arc::new(pattern.clone()))
    }

    /// As [`CholeskySolver::try_new`], sharing the caller's pattern instead of copying it.
    pub fn try_new_shared(pattern: Arc<SparsePattern>) -> Result<Self, CoreError> {
        let n = pattern.n();
        Ok(Self {
            backend: Backend::try_new(&pattern)?,
            diagonal: pattern.diagonal_positions(),
            start: (0..n).map(start_direction).collect(),
            probe: vec![0.0; n],
            threshold: accept_threshold(&pattern),
            slow: Slow::default(),
            pattern,
            factored: false,
            well_conditioned: false,
        })
    }

    /// Matrix size.
    pub fn n(&self) -> usize {
        self.pattern.n()
    }

    /// Value positions of the diagonal entries, by row.
    pub(crate) fn diagonal_positions(&self) -> &[usize] {
        &self.diagonal
    }

    /// The f64 scaled Rayleigh quotient from which a factor on this pattern is accepted without
    /// refinement (the fast path of the check).
    pub(crate) fn accept_threshold(&self) -> f64 {
        self.threshold
    }

    /// Whether the last factorization was accepted on the fast path, i.e. is well-conditioned
    /// enough to be used without iterative refinement.
    pub fn is_well_conditioned(&self) -> bool {
        self.factored && self.well_conditioned
    }

    /// Whether the profile (skyline) backend is in use.
    pub fn uses_profile_backend(&self) -> bool {
        matches!(self.backend, Backend::Skyline(_))
    }

    /// Numeric factorization of the matrix with values `a` on the pattern, then the mechanism
    /// check (which, for an ill-conditioned matrix, refines the check's probe).
    pub fn factor(&mut self, a: &[f64]) -> Result<(), FactorError> {
        self.factor_unchecked(a)?;
        let mut y = std::mem::take(&mut self.probe);
        self.start_vector(a, &mut y);
        self.backend.solve_in_place(&mut y);
        self.probe = y;
        self.check(a, None)
    }

    /// As [`CholeskySolver::factor`], then solves A x = b in place (`b` becomes x). The
    /// mechanism check's solve runs fused with this one, so a factor-and-solve costs little more
    /// than one solve; this is the path a parameter sweep takes at every point. For an
    /// ill-conditioned matrix that passes the check, x is refined with compensated residuals.
    pub fn factor_and_solve_in_place(&mut self, a: &[f64], b: &mut [f64]) -> Result<(), FactorError> {
        self.factor_unchecked(a)?;
        self.slow.rhs.clear();
        self.slow.rhs.extend_from_slice(b);
        let mut y = std::mem::take(&mut self.probe);
        self.start_vector(a, &mut y);
        self.backend.solve_pair_in_place(&mut y, b);
        self.probe = y;
        self.check(a, Some(b))
    }

    /// The numeric factorization alone; the factor counts as usable until the check says otherwise.
    fn factor_unchecked(&mut self, a: &[f64]) -> Result<(), FactorError> {
        self.factored = false;
        self.well_conditioned = false;
        for (j, &p) in self.diagonal.iter().enumerate() {
            let d = a[p];
            if !(d > 0.0 && d.is_finite()) {
                return Err(FactorError::NotPositiveDefinite { row: Some(j) });
            }
        }
        self.backend.factor(&self.pattern, a).map_err(|row| FactorError::NotPositiveDefinite { row })?;
        self.factored = true;
        Ok(())
    }

    /// The inverse-iteration start z = D^1/2 w · `scale`, with w the fixed scaled start vector.
    fn start_vector_scaled(&self, a: &[f64], scale: f64, z: &mut [f64]) {
        for ((zi, &w), &p) in z.iter_mut().zip(&self.start).zip(&self.diagonal) {
            *zi = w * a[p].sqrt() * scale;
        }
    }

    fn start_vector(&self, a: &[f64], z: &mut [f64]) {
        self.start_vector_scaled(a, 1.0, z);
    }

    /// The mechanism check on the probe y = A⁻¹ z (in `probe`); `x`, if given, is the solution
    /// of A x = `slow.rhs`, refined in place on the slow path.
    fn check(&mut self, a: &[f64], x: Option<&mut [f64]>) -> Result<(), FactorError> {
        if self.pattern.n() == 0 {
            self.well_conditioned = true;
            return Ok(()); // nothing free: nothing can move
        }
        let (rho, _, scale) = scaled_rayleigh_quotient(&self.pattern, &self.diagonal, a, &mut self.probe);
        if rho >= self.threshold {
            self.well_conditioned = true;
            return Ok(());
        }
        let converged = self.refine(a, scale, x);
        let result = verdict(compensated::rayleigh(&self.pattern, a, &mut self.probe), converged);
        self.factored = result.is_ok();
        result
    }

    /// Iterative refinement with compensated residuals of the probe (against its start vector,
    /// scaled by `scale` as the probe was) and of `x`. Returns whether it converged: the last
    /// correction is below [`REFINED_TOLERANCE`] relative to the vector it corrects.
    fn refine(&mut self, a: &[f64], scale: f64, mut x: Option<&mut [f64]>) -> bool {
        let n = self.n();
        let mut s = std::mem::take(&mut self.slow);
        for v in [&mut s.z, &mut s.ry, &mut s.rx, &mut s.low] {
            v.resize(n, 0.0);
        }
        self.start_vector_scaled(a, scale, &mut s.z);
        let (mut previous, mut converged) = (f64::INFINITY, false);
        for _ in 0..MAX_REFINEMENT_STEPS {
            compensated::residual_into(&self.pattern, a, &self.probe, &s.z, &mut s.ry, &mut s.low);
            let mut change = match x.as_deref_mut() {
                Some(x) => {
                    compensated::residual_into(&self.pattern, a, x, &s.rhs, &mut s.rx, &mut s.low);
                    self.backend.solve_pair_in_place(&mut s.ry, &mut s.rx);
                    correct(x, &s.rx)
                }
                None => {
                    self.backend.solve_in_place(&mut s.ry);
                    0.0
                }
            };
            change = worst(change, correct(&mut self.probe, &s.ry));
            let halved = change <= 0.5 * previous; // false for NaN
            if !halved || change <= 4.0 * f64::EPSILON {
                // Converged to rounding, stagnating, or not converging (NaN included).
                converged = change <= REFINED_TOLERANCE;
                break;
            }
            previous = change;
        }
        self.slow = s;
        converged
    }

    /// Factors, checks and solves the double-double matrix `a` on this solver's pattern
    /// ([`crate::linalg::extended`]), `b` becoming the refined x. `None` on faer's sparse
    /// backend, which has no double-double counterpart here (2-D and 3-D meshes).
    pub(crate) fn factor_and_solve_extended(
        &self,
        a: &[DoubleDouble],
        b: &mut [DoubleDouble],
    ) -> Option<Result<(), FactorError>> {
        match &self.backend {
            Backend::Skyline(skyline) => Some(extended::factor_and_solve(skyline, &self.pattern, a, b)),
            Backend::Sparse { .. } => None,
        }
    }

    /// Solves A x = b in place (`b` becomes x). Requires a successful [`CholeskySolver::factor`];
    /// no refinement (an ill-conditioned factor that passed the check is accurate to about its
    /// condition number times ε here).
    pub fn solve_in_place(&mut self, b: &mut [f64]) {
        assert!(self.factored, "solve_in_place called without a successful factorization");
        self.backend.solve_in_place(b);
    }
}

/// The larger of two relative corrections, NaN if either is (`f64::max` would drop a NaN).
fn worst(a: f64, b: f64) -> f64 {
    if a.is_nan() || b.is_nan() { f64::NAN } else { a.max(b) }
}

/// Adds the correction `d` to `v`; returns ‖d‖∞ / ‖v‖∞ (0 for a zero correction, NaN or ∞ if
/// either is not finite).
fn correct(v: &mut [f64], d: &[f64]) -> f64 {
    let (mut dn, mut vn) = (0.0_f64, 0.0_f64);
    for (vi, &di) in v.iter_mut().zip(d) {
        *vi += di;
        dn = dn.max(di.abs());
        vn = vn.max(vi.abs());
    }
    if dn == 0.0 {
        0.0
    } else if dn.is_finite() {
        dn / vn
    } else {
        f64::NAN
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A 30 × 30 grid of unit springs between neighbours, each node also held by a spring
    /// `ground` (N/m) to a fixed point: too wide a profile for the skyline, so faer's backend.
    fn grid(ground: f64) -> (SparsePattern, Vec<f64>) {
        let side = 30;
        let node = |i: usize, j: usize| i * side + j;
        let mut links = Vec::new();
        for i in 0..side {
            for j in 0..side {
                if i + 1 < side {
                    links.push((node(i, j), node(i + 1, j)));
                }
                if j + 1 < side {
                    links.push((node(i, j), node(i, j + 1)));
                }
            }
        }
        let n = side * side;
        let pattern = SparsePattern::from_entries(n, links.iter().flat_map(|&(a, b)| [(a, b), (b, a)]));
        let mut a = vec![0.0; pattern.nnz()];
        for i in 0..n {
            a[pattern.position(i, i).unwrap()] = ground;
        }
        for &(p, q) in &links {
            for (r, c, v) in [(p, p, 1.0), (q, q, 1.0), (p, q, -1.0), (q, p, -1.0)] {
                a[pattern.position(r, c).unwrap()] += v;
            }
        }
        (pattern, a)
    }

    #[test]
    fn the_sparse_backend_solves_and_reports_a_floating_grid() {
        let (pattern, a) = grid(0.1);
        let mut solver = CholeskySolver::try_new(&pattern).unwrap();
        assert!(!solver.uses_profile_backend());
        // b = A x for a chosen x; the solve must return x. The grounded grid's condition number
        // is below (0.1 + 8) / 0.1 ≈ 81, so 1e-12 is ~ 1e4 ε with room for a few ulps per entry.
        let x: Vec<f64> = (0..pattern.n()).map(|i| (i as f64 * 0.37).sin()).collect();
        let mut b = vec![0.0; pattern.n()];
        pattern.mul_vec_into(&a, &x, &mut b);
        solver.factor_and_solve_in_place(&a, &mut b).unwrap();
        assert!(solver.is_well_conditioned());
        assert!(b.iter().zip(&x).all(|(p, q)| (p - q).abs() < 1e-12), "the solution is x");
        // Without the ground springs the grid floats: a rigid translation costs nothing.
        let (pattern, a) = grid(0.0);
        let mut solver = CholeskySolver::try_new(&pattern).unwrap();
        let result = solver.factor(&a);
        assert!(matches!(result, Err(FactorError::NotPositiveDefinite { row: Some(_) })), "{result:?}");
    }
}
