//! Linear static analysis: the static solver that ties assembly, constraints and the
//! factorization of the linear-algebra layer together.

use std::sync::Arc;

use crate::assembly::{Assembler, DirectSystem, SparsePattern};
use crate::condense::Condensation;
use crate::constraints::{Constraint, ConstraintMethod, ConstraintStrategy, Elimination, Fixes, Penalty};
use crate::diagnosis::Failed;
use crate::dof::Dof;
use crate::element::{Element, MatrixKind};
use crate::error::CoreError;
use crate::linalg::mechanism::{accept_threshold_for, start_direction};
use crate::linalg::skyline::{back_substitute_pair, factor_profile, forward_step};
use crate::linalg::{CholeskySolver, FactorError};
use crate::numbering::DofMap;
use crate::precision::{DoubleDouble, Precision};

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
    /// The unconstrained pattern (for the diagnosis of a failed factorization).
    full_pattern: Arc<SparsePattern>,
    dofs: Arc<[Dof]>,
    a: Vec<f64>,
    b: Vec<f64>,
    n_constraints: usize,
    full_nnz: usize,
    /// Static condensation onto the varying rows, if [`StaticSolver::set_varying`] chose one.
    condensation: Option<Condensation>,
    /// The condensed path's solution buffer (swapped with `b`).
    x_condensed: Vec<f64>,
    /// Whether a failed factorization is diagnosed in full ([`StaticSolver::set_diagnosis`]).
    diagnose: bool,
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
            ConstraintMethod::Penalty { beta } => Arc::new(Penalty::try_new(map, pattern.clone(), constrained, beta)?),
            ConstraintMethod::Elimination => Arc::new(Elimination::try_new(map, &pattern, constrained)?),
        };
        let cholesky = CholeskySolver::try_new_shared(strategy.shared_pattern())?;
        let m = strategy.pattern();
        Ok(Self {
            a: vec![0.0; m.nnz()],
            b: vec![0.0; m.n()],
            cholesky,
            strategy,
            full_pattern: pattern,
            dofs: map.shared_dofs(),
            n_constraints: constrained.len(),
            full_nnz,
            condensation: None,
            x_condensed: Vec::new(),
            diagnose: true,
        })
    }

    /// Whether a failed solve names the DOFs of the mechanism (a dense eigen-analysis of the
    /// system, up to [`crate::DENSE_DIAGNOSIS_LIMIT`] rows) and extreme stiffness
    /// ratios; on by default. Off, the error names the kind of failure and the row where the
    /// factorization stopped only: for callers that retry on failure and want the full
    /// diagnosis of the last attempt alone.
    pub fn set_diagnosis(&mut self, on: bool) {
        self.diagnose = on;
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

    /// The input checks of both solves: lengths against the pattern and DOFs, finite loads and
    /// prescribed values (and, where the caller checked it, a finite stiffness).
    fn check_inputs(&self, k_len: usize, f: &[f64], prescribed: &[f64], k_finite: bool) -> Result<(), CoreError> {
        check_len("matrix values", k_len, self.full_nnz)?;
        check_len("load vector", f.len(), self.dofs.len())?;
        check_len("prescribed values", prescribed.len(), self.n_constraints)?;
        if !k_finite {
            return Err(CoreError::NonFinite { what: "the stiffness, loads or prescribed values".into() });
        }
        if f.iter().chain(prescribed).any(|v| !v.is_finite()) {
            return Err(CoreError::NonFinite { what: "the loads or prescribed values".into() });
        }
        Ok(())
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
        self.check_inputs(k.len(), f, prescribed, true)?;
        self.strategy.reduce_matrix_into(k, &mut self.a);
        self.strategy.reduce_rhs_into(k, f, prescribed, &mut self.b);
        if !self.solve_condensed()
            && let Err(failure) = self.cholesky.factor_and_solve_in_place(&self.a, &mut self.b)
        {
            return Err(self.failure(k, failure));
        }
        out.displacements.resize(self.dofs.len(), 0.0);
        out.reactions.resize(self.n_constraints, 0.0);
        self.strategy.expand_into(&self.b, k, f, prescribed, &mut out.displacements, &mut out.reactions);
        if out.displacements.iter().chain(&out.reactions).any(|v| !v.is_finite()) {
            return Err(self.failure(k, FactorError::NotPositiveDefinite { row: None }));
        }
        Ok(())
    }

    /// As [`StaticSolver::solve_into`] for the `elements` that `k` was assembled from by
    /// `assembler`, with the precision chosen by need: f64 first (existing models keep its speed
    /// and numbers); if f64 cannot resolve the system ([`CoreError::InaccurateFactorization`])
    /// or finds a mechanism ([`CoreError::SingularSystem`], which double-double must confirm)
    /// and the profile backend is in use, the stiffness is assembled again in double-double
    /// ([`Assembler::assemble_extended`]) and solved in that precision
    /// ([`StaticSolver::solve_extended_into`]). Returns the precision of the solution.
    pub fn solve_elements_into<E: Element>(
        &mut self,
        assembler: &Assembler,
        elements: &[E],
        k: &[f64],
        f: &[f64],
        prescribed: &[f64],
        out: &mut StaticSolution,
    ) -> Result<Precision, CoreError> {
        match self.solve_into(k, f, prescribed, out) {
            Ok(()) => Ok(Precision::F64),
            // A mechanism in f64 is confirmed in double-double too: for a non-uniform fine mesh
            // (10⁵ elements) the f64 entries' rounding alone can make the softest mode's energy
            // look like a mechanism's. Only error paths pay for this. Double-double can only
            // overturn a mechanism if every element's extended stiffness leaves its rigid
            // motions at double-double rounding: a promoted f64 frame matrix gives a true
            // mechanism (a Space frame spinning about an unsupported axis) an energy of f64
            // rounding, which double-double would take for a soft, valid structure.
            Err(e @ CoreError::SingularSystem { .. })
                if !elements.iter().all(Element::extended_stiffness_is_exact_in_rigid_motions) =>
            {
                Err(e)
            }
            Err(CoreError::InaccurateFactorization { .. } | CoreError::SingularSystem { .. })
                if self.cholesky.uses_profile_backend() =>
            {
                let extended = assembler.assemble_extended(elements)?;
                self.solve_extended_into(&extended, f, prescribed, out)?;
                Ok(Precision::DoubleDouble)
            }
            Err(e) => Err(e),
        }
    }

    /// Solves in double-double for full stiffness values `k` in that precision (from
    /// [`Assembler::assemble_extended`]): factorization, iterative refinement and the mechanism
    /// check as in f64, one precision up (~32 digits), with no condensation; displacements and
    /// reactions are rounded to f64 at the end. Some 10 to 30 times the time of an f64 solve.
    /// Errors as [`StaticSolver::solve_into`]; [`CoreError::InaccurateFactorization`] then
    /// reports [`Precision::DoubleDouble`]. On faer's sparse backend (systems without a narrow
    /// profile) there is no double-double factorization: [`CoreError::InvalidAnalysis`].
    pub fn solve_extended_into(
        &mut self,
        k: &[DoubleDouble],
        f: &[f64],
        prescribed: &[f64],
        out: &mut StaticSolution,
    ) -> Result<(), CoreError> {
        let k_finite = k.iter().all(|v| v.is_finite());
        self.check_inputs(k.len(), f, prescribed, k_finite)?;
        let m = self.strategy.pattern();
        let mut a = vec![DoubleDouble::ZERO; m.nnz()];
        let mut b = vec![DoubleDouble::ZERO; m.n()];
        self.strategy.reduce_matrix_extended_into(k, &mut a);
        self.strategy.reduce_rhs_extended_into(k, f, prescribed, &mut b);
        let Some(result) = self.cholesky.factor_and_solve_extended(&a, &mut b) else {
            return Err(CoreError::InvalidAnalysis {
                message: "no double-double factorization for this system: it has no narrow profile (only chains and \
                          other banded systems have one)"
                    .into(),
            });
        };
        let rounded: Vec<f64> = k.iter().map(|v| v.0).collect();
        if let Err(failure) = result {
            // The diagnosis names DOFs from the rounded values (the pattern is what matters).
            self.a.iter_mut().zip(&a).for_each(|(x, v)| *x = v.0);
            return Err(match self.failure(&rounded, failure) {
                CoreError::InaccurateFactorization { condition, dofs, .. } => {
                    CoreError::InaccurateFactorization { condition, dofs, precision: Precision::DoubleDouble }
                }
                other => other,
            });
        }
        let mut u = vec![DoubleDouble::ZERO; self.dofs.len()];
        let mut reactions = vec![DoubleDouble::ZERO; self.n_constraints];
        self.strategy.expand_extended_into(&b, k, f, prescribed, &mut u, &mut reactions);
        out.displacements.clear();
        out.displacements.extend(u.iter().map(|v| v.0));
        out.reactions.clear();
        out.reactions.extend(reactions.iter().map(|v| v.0));
        if out.displacements.iter().chain(&out.reactions).any(|v| !v.is_finite()) {
            return Err(self.failure(&rounded, FactorError::NotPositiveDefinite { row: None }));
        }
        Ok(())
    }

    /// Solves the reduced system by condensation, if one is set up; whether it did (the
    /// solution is then in `b`). On `false` the general path must solve.
    fn solve_condensed(&mut self) -> bool {
        let Some(c) = &mut self.condensation else { return false };
        let x = &mut self.x_condensed;
        x.resize(self.b.len(), 0.0);
        let ok = c.solve(self.strategy.pattern(), &self.cholesky, &self.a, &self.b, x).is_ok();
        if ok {
            std::mem::swap(&mut self.b, x);
        }
        ok
    }

    /// The error for a failed factorization of the reduced system (full stiffness values `k`).
    fn failure(&self, k: &[f64], failure: FactorError) -> CoreError {
        let failed = Failed {
            system: (self.strategy.pattern(), &self.a),
            stiffness: (&self.full_pattern, k),
            system_rows: self.strategy.system_dofs(),
            dofs: &self.dofs,
        };
        if self.diagnose { failed.error(failure) } else { failed.quick_error(failure) }
    }
}

/// How [`StaticSolver::solve_once`] solved.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum OncePath {
    /// Assembled straight into the profile factor of the reduced system, in f64.
    Direct,
    /// The general path (assembler, full stiffness, elimination, [`StaticSolver`]) in this
    /// precision.
    General(Precision),
}

/// Systems of at most this many free DOFs take the general path in
/// [`StaticSolver::solve_once`]: small enough for its cost not to matter, and where the profile
/// solver may reorder (reverse Cuthill–McKee), which the direct path does not.
pub const DIRECT_MIN_DOFS: usize = 4096;

impl StaticSolver {
    /// A single static solve of `count` elements (element `e` is `element(e)`, produced on
    /// demand, so that a large model need not be held in memory: it is visited three times)
    /// numbered by `map`, under load `f` (N or N·m per DOF) with the DOFs of `fixed` prescribed
    /// (m or rad), by elimination. Returns the solution (reactions in the order of `fixed`) and
    /// the path taken.
    ///
    /// The direct path assembles the reduced stiffness K_ff straight into the profile storage of
    /// its factor and K_fp ū into the right-hand side, factors in place, and takes the reactions
    /// from the element forces K_e u_e: no full stiffness, pattern or scatter map is built. It
    /// runs the mechanism check's fast path (the energies summed element by element). It is
    /// taken for more than [`DIRECT_MIN_DOFS`] free DOFs whose natural profile the general
    /// solver would factor as it is; then the displacements are those of the general path to
    /// rounding (bit for bit for zero prescribed values: the same sums in the same order), the
    /// reactions to rounding (summed per element). On any doubt (an error, a failed pivot, a
    /// factor the fast check does not accept) the general path solves from scratch, so errors,
    /// their diagnosis and the double-double fallback are exactly those of
    /// [`StaticSolver::solve_elements_into`] with [`ConstraintMethod::Elimination`].
    pub fn solve_once<E: Element>(
        map: &DofMap,
        count: usize,
        element: impl Fn(usize) -> E,
        fixed: &[Constraint],
        f: &[f64],
    ) -> Result<(StaticSolution, OncePath), CoreError> {
        let dofs: Vec<Dof> = fixed.iter().map(|c| c.dof).collect();
        let values: Vec<f64> = fixed.iter().map(|c| c.value).collect();
        let finite = f.iter().chain(&values).all(|v| v.is_finite());
        if f.len() == map.len()
            && finite
            && let Some(solution) = solve_direct(map, count, &element, &dofs, &values, f)
        {
            return Ok((solution, OncePath::Direct));
        }
        let elements: Vec<E> = (0..count).map(element).collect();
        let assembler = Assembler::try_new(map, &elements)?;
        let k = assembler.assemble(&elements, MatrixKind::Stiffness)?;
        let mut solver = Self::try_new(map, assembler.pattern().clone(), &dofs, ConstraintMethod::Elimination)?;
        let mut out = StaticSolution::default();
        let precision = solver.solve_elements_into(&assembler, &elements, &k, f, &values, &mut out)?;
        Ok((out, OncePath::General(precision)))
    }
}

/// The direct path of [`StaticSolver::solve_once`]; `None` where the general path must solve.
fn solve_direct<E: Element>(
    map: &DofMap,
    count: usize,
    element: &impl Fn(usize) -> E,
    fixed: &[Dof],
    values: &[f64],
    f: &[f64],
) -> Option<StaticSolution> {
    let fixes = Fixes::try_new(map, fixed).ok()?;
    let n = fixes.n_free();
    if n <= DIRECT_MIN_DOFS {
        return None;
    }
    let DirectSystem { start, mut u, b: mut x, longest } =
        DirectSystem::try_new(map, &fixes, count, element, values, f)?;
    // The check's probe y starts as z = D^½ w (as `CholeskySolver` forms it, from the assembled
    // diagonal) and goes with the solution x through the forward substitution one column at a
    // time as the factor finishes it: the same operations as `substitute_pair`'s forward pass,
    // without reading the whole factor once more.
    let mut y = Vec::with_capacity(n);
    let mut finite = true;
    factor_profile(
        &start,
        &mut u,
        // The assembled sums are checked here, where each column is in cache anyway (a sum that
        // is not finite once stays so: inf and NaN propagate through later additions).
        |_, column| finite &= column.iter().fold(true, |all, v| all & v.is_finite()),
        |j, column, a_jj| {
            y.push(start_direction(j) * a_jj.sqrt());
            forward_step(j, column, &mut y);
            forward_step(j, column, &mut x);
        },
    )
    .ok()?;
    if !finite {
        return None;
    }
    back_substitute_pair(&start, &u, &mut y, &mut x);
    drop((start, u));
    let norm = y.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
    if !(norm.is_finite() && norm > 0.0) {
        return None;
    }
    let inv = 1.0 / norm;
    y.iter_mut().for_each(|v| *v *= inv);
    let mut reactions = fixes.minus_fixed_loads(f);
    let (energy, weight) =
        DirectSystem::check_and_reactions(map, &fixes, count, element, &y, &x, values, &mut reactions)?;
    drop(y);
    let rho = energy / weight;
    if rho.is_nan() || rho < accept_threshold_for(longest, n) {
        return None;
    }
    fixes.expand_in_place(&mut x, values);
    let solution = StaticSolution { displacements: x, reactions };
    solution.displacements.iter().chain(&solution.reactions).all(|v| v.is_finite()).then_some(solution)
}

fn check_len(what: &'static str, got: usize, expected: usize) -> Result<(), CoreError> {
    if got == expected { Ok(()) } else { Err(CoreError::LengthMismatch { what, got, expected }) }
}
