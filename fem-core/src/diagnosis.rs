//! From a failed factorization to a [`CoreError`] that names DOFs: the analyses' side of the
//! mechanism check (the linear-algebra layer knows rows, not DOFs).

use crate::assembly::SparsePattern;
use crate::dof::Dof;
use crate::error::CoreError;
use crate::linalg::mechanism::extreme_stiffness_ratios;
use crate::linalg::{DENSE_DIAGNOSIS_LIMIT, FactorError, mechanism_rows};
use crate::precision::Precision;

/// A factored system and where it came from.
pub(crate) struct Failed<'a> {
    /// Pattern and values of the matrix that was factored.
    pub(crate) system: (&'a SparsePattern, &'a [f64]),
    /// Pattern and values of the unconstrained stiffness matrix it was made from (for the
    /// stiffness ratios: a penalty β is not a stiffness of the model).
    pub(crate) stiffness: (&'a SparsePattern, &'a [f64]),
    /// For each system row, its row in `stiffness`.
    pub(crate) system_rows: &'a [usize],
    /// The DOF of each row of `stiffness`.
    pub(crate) dofs: &'a [Dof],
}

impl Failed<'_> {
    /// The error for `failure`, in this order: a non-finite entry of the factored matrix (an
    /// overflow, e.g. of k + β), extreme stiffness ratios next to the DOFs of the softest mode
    /// ([`CoreError::IllConditioned`]), then a mechanism ([`CoreError::SingularSystem`]) or a
    /// factorization too inaccurate to tell ([`CoreError::InaccurateFactorization`]).
    pub(crate) fn error(&self, failure: FactorError) -> CoreError {
        if let Some(e) = self.non_finite() {
            return e;
        }
        let (pattern, a) = self.system;
        let dof = |row: usize| self.dofs[self.system_rows[row]];
        let mut rows = if pattern.n() <= DENSE_DIAGNOSIS_LIMIT { mechanism_rows(pattern, a) } else { Vec::new() };
        if rows.is_empty() {
            rows.extend(failure.row());
        }
        let stiffness_rows: Vec<usize> = rows.iter().map(|&r| self.system_rows[r]).collect();
        let same_kind = |i: usize, j: usize| self.dofs[i].kind == self.dofs[j].kind;
        let (pattern, k) = self.stiffness;
        if let Some((ratio, flagged)) = extreme_stiffness_ratios(pattern, k, &stiffness_rows, same_kind) {
            let dofs = flagged.into_iter().map(|r| self.dofs[r]).collect();
            return CoreError::IllConditioned { stiffness_ratio: ratio, dofs };
        }
        Self::by_kind(failure, rows.into_iter().map(dof).collect())
    }

    /// The error for `failure` without the analysis of [`Failed::error`]: a non-finite entry, or
    /// the failure's kind at the row where the factorization stopped. For callers that retry
    /// on failure (a nonlinear solver cutting its step), where the dense eigen-analysis of
    /// every failed attempt would dominate the run.
    pub(crate) fn quick_error(&self, failure: FactorError) -> CoreError {
        if let Some(e) = self.non_finite() {
            return e;
        }
        Self::by_kind(failure, failure.row().into_iter().map(|r| self.dofs[self.system_rows[r]]).collect())
    }

    /// A non-finite entry of the factored matrix (an overflow, e.g. of k + β), by DOF.
    fn non_finite(&self) -> Option<CoreError> {
        let (pattern, a) = self.system;
        let row = (0..pattern.n()).find(|&j| pattern.column(j).any(|(_, p)| !a[p].is_finite()))?;
        let what = format!(
            "the factored matrix (stiffness with the constraints imposed) at {}",
            self.dofs[self.system_rows[row]]
        );
        Some(CoreError::NonFinite { what })
    }

    fn by_kind(failure: FactorError, dofs: Vec<Dof>) -> CoreError {
        match failure {
            FactorError::NotPositiveDefinite { .. } => CoreError::SingularSystem { dofs },
            FactorError::Inaccurate { condition, .. } => {
                CoreError::InaccurateFactorization { condition, dofs, precision: Precision::F64 }
            }
        }
    }
}
