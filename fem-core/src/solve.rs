//! Linear static analysis: the static solver that ties assembly, constraints and the
//! factorization of the linear-algebra layer together.

use std::sync::Arc;

use crate::assembly::{Assembler, SparsePattern};
use crate::condense::Condensation;
use crate::constraints::{ConstraintMethod, ConstraintStrategy, Elimination, Penalty};
use crate::diagnosis::Failed;
use crate::dof::Dof;
use crate::element::Element;
use crate::error::CoreError;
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
            // look like a mechanism's. Only error paths pay for this.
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
        failed.error(failure)
    }
}

fn check_len(what: &'static str, got: usize, expected: usize) -> Result<(), CoreError> {
    if got == expected { Ok(()) } else { Err(CoreError::LengthMismatch { what, got, expected }) }
}
