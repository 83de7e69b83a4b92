//! Sparse symmetric positive-definite solves with a cached symbolic factorization, and the static
//! solver that ties assembly, constraints and factorization together.

use std::sync::Arc;

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::cholesky::llt::factor::LltRegularization;
use faer::sparse::linalg::cholesky::{
    CholeskySymbolicParams, LltRef, SymbolicCholesky, SymmetricOrdering, factorize_symbolic_cholesky,
};
use faer::sparse::{SparseColMatRef, SymbolicSparseColMatRef};
use faer::{Conj, MatMut, Par, Side};

use crate::assembly::SparsePattern;
use crate::condense::Condensation;
use crate::constraints::{ConstraintMethod, ConstraintStrategy, Elimination, Penalty};
use crate::dof::{Dof, DofMap};
use crate::error::CoreError;
use crate::skyline::Skyline;

/// Smallest accepted eigenvalue of the Jacobi-scaled matrix D^-1/2 A D^-1/2 (unit diagonal),
/// estimated after each factorization by a step of inverse iteration. An exactly singular matrix gives about
/// machine epsilon here (its factorization only has rounding noise where a zero pivot should be,
/// which can be as large as 1e-10 relative when stiffnesses differ by 1e6, so pivots alone cannot
/// tell); a well-posed but ill-conditioned model such as a finely meshed beam on a soft foundation
/// stays orders of magnitude above it. Below it, the system is reported as a mechanism.
pub const MIN_SCALED_EIGENVALUE: f64 = 1e-12;

/// Largest system whose mechanism is found by a dense eigen-decomposition (O(n³)); above it, the
/// error names the DOF at which the factorization broke down.
pub const DENSE_DIAGNOSIS_LIMIT: usize = 2000;

/// Entry `i` of the fixed start direction of the inverse-iteration check, in [-1, 1): a
/// pseudo-random sequence with no structure a mode could be orthogonal to.
pub(crate) fn start_direction(i: usize) -> f64 {
    ((i as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15) >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
}

/// The Rayleigh quotient ρ = yᵀAy / yᵀDy of the matrix with values `a` on `pattern` (D its
/// diagonal, at value positions `diagonal`), with the row of y's largest entry; y is scaled to a
/// largest entry of 1 first, which keeps yᵀAy far from overflow and underflow. NaN for a zero or
/// non-finite y.
pub(crate) fn scaled_rayleigh_quotient(
    pattern: &SparsePattern,
    diagonal: &[usize],
    a: &[f64],
    y: &mut [f64],
) -> (f64, usize) {
    let (mut norm, mut peak_row) = (0.0_f64, 0);
    for (i, v) in y.iter().enumerate() {
        if v.abs() > norm {
            (norm, peak_row) = (v.abs(), i);
        }
    }
    if !(norm.is_finite() && norm > 0.0) {
        return (f64::NAN, 0);
    }
    let inv = 1.0 / norm;
    y.iter_mut().for_each(|v| *v *= inv);
    let energy = pattern.quadratic_form(a, y);
    let weight: f64 = y.iter().zip(diagonal).map(|(v, &p)| a[p] * v * v).sum();
    (energy / weight, peak_row)
}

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
/// After each factorization the smallest eigenvalue of the Jacobi-scaled matrix is estimated by
/// inverse iteration and compared with [`MIN_SCALED_EIGENVALUE`], so that a mechanism is reported
/// instead of a solution dominated by rounding noise.
#[derive(Debug, Clone)]
pub struct CholeskySolver {
    pattern: Arc<SparsePattern>,
    diagonal: Vec<usize>,
    backend: Backend,
    /// Fixed start direction w of the inverse-iteration check (entries in [-1, 1)).
    start: Vec<f64>,
    /// Scratch vector of the inverse-iteration check.
    probe: Vec<f64>,
    factored: bool,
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

/// Why a factorization failed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum FactorError {
    /// A pivot was not positive, or the smallest scaled eigenvalue is below
    /// [`MIN_SCALED_EIGENVALUE`]; `row` is the system row (in the caller's numbering) at which that
    /// happened, or that moves most in the softest mode, if known.
    NotPositiveDefinite {
        /// The row of the failing pivot.
        row: Option<usize>,
    },
}

impl CholeskySolver {
    /// Structural analysis of `pattern` (symmetric, diagonal stored).
    pub fn try_new(pattern: &SparsePattern) -> Result<Self, CoreError> {
        Self::try_new_shared(Arc::new(pattern.clone()))
    }

    /// As [`CholeskySolver::try_new`], sharing the caller's pattern instead of copying it.
    pub fn try_new_shared(pattern: Arc<SparsePattern>) -> Result<Self, CoreError> {
        let n = pattern.n();
        let backend = match Skyline::try_new(&pattern, 4 * pattern.nnz() + n) {
            Some(skyline) => Backend::Skyline(skyline),
            None => {
                let symbolic = factorize_symbolic_cholesky(
                    pattern.as_faer(),
                    Side::Lower,
                    SymmetricOrdering::Amd,
                    CholeskySymbolicParams::default(),
                )
                .map_err(|e| CoreError::Backend(format!("{e:?}")))?;
                Backend::Sparse {
                    factor_mem: MemBufferCell::try_new(
                        symbolic.factorize_numeric_llt_scratch::<f64>(Par::Seq, Default::default()),
                    )?,
                    solve_mem: MemBufferCell::try_new(symbolic.solve_in_place_scratch::<f64>(1, Par::Seq))?,
                    l_values: vec![0.0; symbolic.len_val()],
                    symbolic: Arc::new(symbolic),
                }
            }
        };
        Ok(Self {
            diagonal: pattern.diagonal_positions(),
            start: (0..n).map(start_direction).collect(),
            probe: vec![0.0; n],
            backend,
            pattern,
            factored: false,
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

    /// Whether the profile (skyline) backend is in use.
    pub fn uses_profile_backend(&self) -> bool {
        matches!(self.backend, Backend::Skyline(_))
    }

    /// Numeric factorization of the matrix with values `a` on the pattern, then the mechanism check.
    pub fn factor(&mut self, a: &[f64]) -> Result<(), FactorError> {
        self.factor_unchecked(a)?;
        let mut y = std::mem::take(&mut self.probe);
        self.start_vector(a, &mut y);
        self.solve_in_place(&mut y);
        self.probe = y;
        self.check(a)
    }

    /// As [`CholeskySolver::factor`], then solves A x = b in place (`b` becomes x). The
    /// mechanism check's solve runs fused with this one, so a factor-and-solve costs little more
    /// than one solve; this is the path a parameter sweep takes at every point.
    pub fn factor_and_solve_in_place(&mut self, a: &[f64], b: &mut [f64]) -> Result<(), FactorError> {
        self.factor_unchecked(a)?;
        let mut y = std::mem::take(&mut self.probe);
        self.start_vector(a, &mut y);
        match &mut self.backend {
            Backend::Skyline(s) => s.solve_pair_in_place(&mut y, b),
            Backend::Sparse { .. } => {
                self.solve_in_place(&mut y);
                self.solve_in_place(b);
            }
        }
        self.probe = y;
        self.check(a)
    }

    /// The numeric factorization alone; the factor counts as usable until the check says otherwise.
    fn factor_unchecked(&mut self, a: &[f64]) -> Result<(), FactorError> {
        self.factored = false;
        let n = self.pattern.n();
        for (j, &p) in self.diagonal.iter().enumerate() {
            let d = a[p];
            if !(d > 0.0 && d.is_finite()) {
                return Err(FactorError::NotPositiveDefinite { row: Some(j) });
            }
        }
        match &mut self.backend {
            Backend::Skyline(s) => s.factor(a).map_err(|row| FactorError::NotPositiveDefinite { row: Some(row) })?,
            Backend::Sparse { symbolic, l_values, factor_mem, .. } => {
                let sym =
                    SymbolicSparseColMatRef::new_checked(n, n, self.pattern.col_ptr(), None, self.pattern.row_idx());
                let result = symbolic.factorize_numeric_llt::<f64>(
                    l_values,
                    SparseColMatRef::new(sym, a),
                    Side::Lower,
                    LltRegularization::default(),
                    Par::Seq,
                    MemStack::new(&mut factor_mem.buf),
                    Default::default(),
                );
                if let Err(faer::linalg::cholesky::llt::factor::LltError::NonPositivePivot { index }) = result {
                    // faer reports the pivot in its permuted order; map it back.
                    let row = match symbolic.perm() {
                        Some(p) => p.arrays().0.get(index).copied(),
                        None => (index < n).then_some(index),
                    };
                    return Err(FactorError::NotPositiveDefinite { row });
                }
            }
        }
        self.factored = true;
        Ok(())
    }

    /// The inverse-iteration start z = D^1/2 w, with w the fixed scaled start vector.
    fn start_vector(&self, a: &[f64], z: &mut [f64]) {
        for ((zi, &w), &p) in z.iter_mut().zip(&self.start).zip(&self.diagonal) {
            *zi = w * a[p].sqrt();
        }
    }

    /// Accepts the factor if the Rayleigh quotient of the inverse-iteration vector in `probe`
    /// (A⁻¹ z) is at least [`MIN_SCALED_EIGENVALUE`].
    fn check(&mut self, a: &[f64]) -> Result<(), FactorError> {
        let (rho, peak_row) = self.smallest_scaled_eigenvalue(a);
        let definite = rho >= MIN_SCALED_EIGENVALUE; // false for NaN too
        if !definite {
            self.factored = false;
            return Err(FactorError::NotPositiveDefinite { row: Some(peak_row) });
        }
        Ok(())
    }

    /// One step of inverse iteration from a fixed pseudo-random start (`probe` holds y = A⁻¹ z on
    /// entry), then the Rayleigh quotient ρ = yᵀAy / yᵀDy with the *given* matrix (not the
    /// factor). ρ is never below the smallest eigenvalue of the Jacobi-scaled matrix, so a
    /// well-posed system is never flagged; for a singular one the factor's near-zero pivot
    /// amplifies the null direction by 1/noise (≥ 1e9) over every real mode, so y is that
    /// direction and ρ falls to rounding level. Returns ρ with the row of the largest entry of y
    /// (the DOF that moves most in the softest mode).
    fn smallest_scaled_eigenvalue(&mut self, a: &[f64]) -> (f64, usize) {
        let n = self.pattern.n();
        if n == 0 {
            return (f64::INFINITY, 0); // nothing free: nothing can move
        }
        scaled_rayleigh_quotient(&self.pattern, &self.diagonal, a, &mut self.probe)
    }

    /// Solves A x = b in place (`b` becomes x). Requires a successful [`CholeskySolver::factor`].
    pub fn solve_in_place(&mut self, b: &mut [f64]) {
        assert!(self.factored, "solve_in_place called without a successful factorization");
        let n = self.pattern.n();
        match &mut self.backend {
            Backend::Skyline(s) => s.solve_in_place(b),
            Backend::Sparse { symbolic, l_values, solve_mem, .. } => {
                let llt = LltRef::<usize, f64>::new(symbolic, l_values);
                let rhs = MatMut::from_column_major_slice_mut(b, n, 1);
                llt.solve_in_place_with_conj(Conj::No, rhs, Par::Seq, MemStack::new(&mut solve_mem.buf));
            }
        }
    }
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
    /// Static condensation onto the varying rows, if [`StaticSolver::set_varying`] chose one.
    condensation: Option<Condensation>,
    /// The condensed path's solution buffer (swapped with `b`).
    x_condensed: Vec<f64>,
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
            condensation: None,
            x_condensed: Vec::new(),
        })
    }

    /// Declares the DOFs (equation indices) whose matrix rows change between solves, e.g. those
    /// a swept spring connects. When they are few, each solve then factors only their Schur
    /// complement, with the rest factored once and reused for as long as its entries stay the
    /// same (checked at every solve, so a wrong declaration costs time, not correctness).
    /// Solutions agree with the general path to rounding. Returns whether condensation is used;
    /// an empty list turns it off.
    pub fn set_varying(&mut self, dofs: &[usize]) -> bool {
        let mut row_of = vec![None; self.dofs.len()];
        for (r, &i) in self.strategy.system_dofs().iter().enumerate() {
            row_of[i] = Some(r);
        }
        let rows: Vec<usize> = dofs.iter().filter_map(|&i| row_of.get(i).copied().flatten()).collect();
        self.condensation = Condensation::try_new(self.strategy.pattern(), &rows);
        self.condensation.is_some()
    }

    /// Number of system rows condensed onto (0 when condensation is off).
    pub fn n_condensed(&self) -> usize {
        self.condensation.as_ref().map_or(0, Condensation::n_varying)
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
        let condensed = match &mut self.condensation {
            Some(c) => {
                let x = &mut self.x_condensed;
                x.resize(self.b.len(), 0.0);
                let diagonal = self.cholesky.diagonal_positions();
                let ok = c.solve(self.strategy.pattern(), diagonal, &self.a, &self.b, x).is_ok();
                if ok {
                    std::mem::swap(&mut self.b, x);
                }
                ok
            }
            None => false,
        };
        if !condensed
            && let Err(FactorError::NotPositiveDefinite { row }) =
                self.cholesky.factor_and_solve_in_place(&self.a, &mut self.b)
        {
            return Err(self.mechanism_error(row));
        }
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
    if n == 0 {
        return Vec::new();
    }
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
