//! Sparse symmetric positive-definite solves with a cached symbolic factorization, and the static
//! solver that ties assembly, constraints and factorization together.

use std::sync::Arc;

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::cholesky::llt::factor::LltRegularization;
use faer::sparse::linalg::SupernodalThreshold;
use faer::sparse::linalg::cholesky::{
    CholeskySymbolicParams, LltRef, SymbolicCholesky, SymbolicCholeskyRaw, SymmetricOrdering,
    factorize_symbolic_cholesky,
};
use faer::sparse::{SparseColMatRef, SymbolicSparseColMatRef};
use faer::{Conj, MatMut, Par, Side};

use crate::assembly::SparsePattern;
use crate::constraints::{ConstraintMethod, ConstraintStrategy, Elimination, Penalty};
use crate::dof::{Dof, DofMap};
use crate::error::CoreError;

/// Smallest pivot accepted in the Jacobi-scaled factorization (unit diagonal). A smaller one
/// means the matrix is singular to within about twelve digits, which would leave fewer digits than
/// any result here is reported with: it is reported as a mechanism rather than solved.
pub const MIN_SCALED_PIVOT: f64 = 1e-12;

/// Largest system whose mechanism is found by a dense eigen-decomposition (O(n³)); above it, the
/// error names the DOF at which the factorization broke down.
pub const DENSE_DIAGNOSIS_LIMIT: usize = 2000;

/// A sparse LLᵀ factorization of a symmetric positive-definite matrix on a fixed pattern.
///
/// The symbolic analysis (fill-reducing ordering and factor structure) is done once in
/// [`CholeskySolver::try_new`]; [`CholeskySolver::factor`] redoes only the numeric work, with no
/// allocation. Each pivot is tested against its own diagonal entry (L_kk² / A_kk, the pivot of the
/// Jacobi-scaled matrix), so the test is scale-free; Cholesky itself is invariant to diagonal
/// scaling, so the values are factored as given.
#[derive(Debug, Clone)]
pub struct CholeskySolver {
    pattern: Arc<SparsePattern>,
    diagonal: Vec<usize>,
    symbolic: Arc<SymbolicCholesky<usize>>,
    l_values: Vec<f64>,
    factor_mem: MemBufferCell,
    solve_mem: MemBufferCell,
    factored: bool,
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

/// Why a factorization failed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum FactorError {
    /// A pivot was not positive or below [`MIN_SCALED_PIVOT`]; `row` is the system row (in the
    /// caller's numbering) at which that happened, if known.
    NotPositiveDefinite {
        /// The row of the failing pivot.
        row: Option<usize>,
    },
}

impl CholeskySolver {
    /// Symbolic analysis of `pattern` (only its lower triangle is read).
    pub fn try_new(pattern: &SparsePattern) -> Result<Self, CoreError> {
        Self::try_new_shared(Arc::new(pattern.clone()))
    }

    /// As [`CholeskySolver::try_new`], sharing the caller's pattern instead of copying it.
    pub fn try_new_shared(pattern: Arc<SparsePattern>) -> Result<Self, CoreError> {
        let params = CholeskySymbolicParams {
            // The simplicial factor stores each column's diagonal first, which the pivot check
            // reads; for the banded systems of beam-and-spring models it is as fast as supernodal.
            supernodal_flop_ratio_threshold: SupernodalThreshold::FORCE_SIMPLICIAL,
            ..Default::default()
        };
        // The natural order is passed as an explicit identity permutation rather than
        // `SymmetricOrdering::Identity`: faer then stores the factor exactly as with AMD (each
        // column's diagonal first), which the pivot check relies on.
        let identity: Vec<usize> = (0..pattern.n()).collect();
        let ordering = if natural_order_is_banded(&pattern) {
            SymmetricOrdering::Custom(faer::perm::PermRef::new_checked(&identity, &identity, pattern.n()))
        } else {
            SymmetricOrdering::Amd
        };
        let symbolic = factorize_symbolic_cholesky(pattern.as_faer(), Side::Lower, ordering, params)
            .map_err(|e| CoreError::Backend(format!("{e:?}")))?;
        let factor_mem =
            MemBufferCell::try_new(symbolic.factorize_numeric_llt_scratch::<f64>(Par::Seq, Default::default()))?;
        let solve_mem = MemBufferCell::try_new(symbolic.solve_in_place_scratch::<f64>(1, Par::Seq))?;
        Ok(Self {
            l_values: vec![0.0; symbolic.len_val()],
            diagonal: pattern.diagonal_positions(),
            pattern,
            symbolic: Arc::new(symbolic),
            factor_mem,
            solve_mem,
            factored: false,
        })
    }

    /// Matrix size.
    pub fn n(&self) -> usize {
        self.pattern.n()
    }

    /// Numeric factorization of the matrix with values `a` on the pattern.
    pub fn factor(&mut self, a: &[f64]) -> Result<(), FactorError> {
        self.factored = false;
        let n = self.pattern.n();
        for (j, &p) in self.diagonal.iter().enumerate() {
            let d = a[p];
            if !(d > 0.0 && d.is_finite()) {
                return Err(FactorError::NotPositiveDefinite { row: Some(j) });
            }
        }
        let sym = SymbolicSparseColMatRef::new_checked(n, n, self.pattern.col_ptr(), None, self.pattern.row_idx());
        let mat = SparseColMatRef::new(sym, a);
        let stack = MemStack::new(&mut self.factor_mem.buf);
        let result = self.symbolic.factorize_numeric_llt::<f64>(
            &mut self.l_values,
            mat,
            Side::Lower,
            LltRegularization::default(),
            Par::Seq,
            stack,
            Default::default(),
        );
        // faer reports the pivot in its permuted order; map it back (it may be out of range).
        let perm_fwd = |k: usize| match self.symbolic.perm() {
            Some(p) => p.arrays().0.get(k).copied(),
            None => (k < n).then_some(k),
        };
        if let Err(e) = result {
            let faer::linalg::cholesky::llt::factor::LltError::NonPositivePivot { index } = e;
            let row = perm_fwd(index);
            return Err(FactorError::NotPositiveDefinite { row });
        }
        if let SymbolicCholeskyRaw::Simplicial(s) = self.symbolic.raw() {
            // Each simplicial column starts with its diagonal entry.
            for (k, &start) in s.col_ptr()[..n].iter().enumerate() {
                let l_kk = self.l_values[start];
                let Some(row) = perm_fwd(k) else { continue };
                let pivot_ok = l_kk * l_kk >= MIN_SCALED_PIVOT * a[self.diagonal[row]]; // false for NaN too
                if !pivot_ok {
                    return Err(FactorError::NotPositiveDefinite { row: perm_fwd(k) });
                }
            }
        }
        self.factored = true;
        Ok(())
    }

    /// Solves A x = b in place (`b` becomes x). Requires a successful [`CholeskySolver::factor`].
    pub fn solve_in_place(&mut self, b: &mut [f64]) {
        assert!(self.factored, "solve_in_place called without a successful factorization");
        let n = self.pattern.n();
        let llt = LltRef::<usize, f64>::new(&self.symbolic, &self.l_values);
        let rhs = MatMut::from_column_major_slice_mut(b, n, 1);
        llt.solve_in_place_with_conj(Conj::No, rhs, Par::Seq, MemStack::new(&mut self.solve_mem.buf));
    }
}

/// Whether the matrix's own numbering keeps the Cholesky factor small: its envelope (the fill
/// bound for an unpermuted factorization) is at most four times the stored entries. Beam chains
/// numbered along their length are like that; a fill-reducing ordering would only cost time
/// (measured: AMD took 3 s of symbolic analysis on a 2e6-DOF beam that needs none).
fn natural_order_is_banded(pattern: &SparsePattern) -> bool {
    let envelope: usize = (0..pattern.n())
        .map(|j| {
            let first = pattern.row_idx()[pattern.col_ptr()[j]];
            j.saturating_sub(first)
        })
        .sum();
    envelope <= 4 * pattern.nnz()
}

/// The result of a static solve, on the full DOF numbering.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct StaticSolution {
    /// Displacement of every DOF in equation order, in m or rad.
    pub displacements: Vec<f64>,
    /// Reaction at each constrained DOF (the force or moment the constraint applies to the
    /// structure), in N or N·m, in the order the constraints were given.
    pub reactions: Vec<f64>,
}

/// Linear static analysis K u = f under Dirichlet constraints, with pattern and symbolic
/// factorization built once and reused for every new set of values.
///
/// Clone it to give each thread of a parameter sweep its own scratch space; the symbolic
/// factorization is shared.
#[derive(Debug, Clone)]
pub struct StaticSolver {
    strategy: Arc<dyn ConstraintStrategy>,
    cholesky: CholeskySolver,
    dofs: Vec<Dof>,
    a: Vec<f64>,
    b: Vec<f64>,
    n_constraints: usize,
    full_nnz: usize,
}

impl StaticSolver {
    /// Prepares a solver for the full `pattern` (from an [`crate::Assembler`]) with the DOFs in
    /// `constrained` prescribed by `method`.
    pub fn try_new(
        map: &DofMap,
        pattern: Arc<SparsePattern>,
        constrained: &[Dof],
        method: ConstraintMethod,
    ) -> Result<Self, CoreError> {
        let full_nnz = pattern.nnz();
        let strategy: Arc<dyn ConstraintStrategy> = match method {
            ConstraintMethod::Penalty { beta } => Arc::new(Penalty::try_new(map, pattern, constrained, beta)?),
            ConstraintMethod::Elimination => Arc::new(Elimination::try_new(map, &pattern, constrained)?),
        };
        let cholesky = CholeskySolver::try_new_shared(strategy.shared_pattern())?;
        let m = strategy.pattern();
        Ok(Self {
            a: vec![0.0; m.nnz()],
            b: vec![0.0; m.n()],
            cholesky,
            strategy,
            dofs: map.dofs().to_vec(),
            n_constraints: constrained.len(),
            full_nnz,
        })
    }

    /// The strategy in use.
    pub fn strategy(&self) -> &dyn ConstraintStrategy {
        &*self.strategy
    }

    /// Solves for full matrix values `k`, load `f` (N or N·m per DOF) and prescribed values.
    pub fn solve(&mut self, k: &[f64], f: &[f64], prescribed: &[f64]) -> Result<StaticSolution, CoreError> {
        let mut out = StaticSolution::default();
        self.solve_into(k, f, prescribed, &mut out)?;
        Ok(out)
    }

    /// As [`StaticSolver::solve`], writing into `out` (resized as needed, no allocation after the
    /// first call).
    pub fn solve_into(
        &mut self,
        k: &[f64],
        f: &[f64],
        prescribed: &[f64],
        out: &mut StaticSolution,
    ) -> Result<(), CoreError> {
        check_len("matrix values", k.len(), self.full_nnz)?;
        check_len("load vector", f.len(), self.dofs.len())?;
        check_len("prescribed values", prescribed.len(), self.n_constraints)?;
        if f.iter().chain(prescribed).any(|v| !v.is_finite()) {
            return Err(CoreError::NonFinite { what: "the loads or prescribed values".into() });
        }
        self.strategy.reduce_matrix_into(k, &mut self.a);
        self.strategy.reduce_rhs_into(k, f, prescribed, &mut self.b);
        if let Err(FactorError::NotPositiveDefinite { row }) = self.cholesky.factor(&self.a) {
            return Err(self.mechanism_error(row));
        }
        self.cholesky.solve_in_place(&mut self.b);
        out.displacements.resize(self.dofs.len(), 0.0);
        out.reactions.resize(self.n_constraints, 0.0);
        self.strategy.expand_into(&self.b, k, f, prescribed, &mut out.displacements, &mut out.reactions);
        if out.displacements.iter().chain(&out.reactions).any(|v| !v.is_finite()) {
            return Err(self.mechanism_error(None));
        }
        Ok(())
    }

    fn mechanism_error(&self, row: Option<usize>) -> CoreError {
        let pattern = self.strategy.pattern();
        let system_dofs = self.strategy.system_dofs();
        let rows = if pattern.n() <= DENSE_DIAGNOSIS_LIMIT {
            mechanism_rows(pattern, &self.a)
        } else {
            row.into_iter().collect()
        };
        CoreError::SingularSystem { dofs: rows.into_iter().map(|r| self.dofs[system_dofs[r]]).collect() }
    }
}

fn check_len(what: &'static str, got: usize, expected: usize) -> Result<(), CoreError> {
    if got == expected { Ok(()) } else { Err(CoreError::LengthMismatch { what, got, expected }) }
}

/// The rows that take part in the softest mode of the symmetric matrix `a`, largest first.
///
/// The matrix is Jacobi-scaled (rows with a zero or negative diagonal are returned directly), so
/// the mode is the one with the least energy relative to each DOF's own stiffness; participation
/// is then measured on the unscaled mode, in which a rigid translation moves every DOF equally.
pub fn mechanism_rows(pattern: &SparsePattern, a: &[f64]) -> Vec<usize> {
    let n = pattern.n();
    let diag: Vec<f64> = (0..n).map(|j| a[pattern.position(j, j).expect("diagonal stored")]).collect();
    let bad: Vec<usize> = (0..n).filter(|&j| !(diag[j] > 0.0 && diag[j].is_finite())).collect();
    if !bad.is_empty() {
        return bad;
    }
    let dense = pattern.to_dense(a);
    let scaled = faer::Mat::<f64>::from_fn(n, n, |i, j| dense[i][j] / (diag[i] * diag[j]).sqrt());
    let Ok(eig) = scaled.self_adjoint_eigen(Side::Lower) else {
        return Vec::new();
    };
    // Back to physical coordinates (v = D^-1/2 y), where a rigid translation has equal entries.
    let scaled_mode = eig.U().col(0);
    let mode: Vec<f64> = (0..n).map(|i| scaled_mode[i] / diag[i].sqrt()).collect();
    let peak = mode.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
    let mut rows: Vec<usize> = (0..n).filter(|&i| mode[i].abs() >= 0.1 * peak).collect();
    rows.sort_by(|&x, &y| mode[y].abs().total_cmp(&mode[x].abs()));
    rows
}
