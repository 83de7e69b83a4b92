//! Dirichlet constraints and the strategies that impose them on an assembled system.
//!
//! Assembly never touches boundary conditions. A [`ConstraintStrategy`] turns the assembled
//! K u = f plus prescribed values ū into the system that is actually factored, and maps its
//! solution back to full displacements and constraint reactions:
//! - [`Penalty`] (the paper's Eqs. 5–6) adds β to the diagonal of each constrained DOF and β ū to
//!   the right-hand side.
//! - [`Elimination`] keeps the free DOFs only, with right-hand side f_f − K_fp ū_p, then sets
//!   u_p = ū.
//!
//! Both recover the reactions as K_p· u − f_p from the unmodified K. For the penalty method this
//! equals β (ū − u) in exact arithmetic but avoids the cancellation in ū − u, which would lose
//! about log10(β/K) digits.

use std::fmt::Debug;
use std::sync::Arc;

use crate::assembly::SparsePattern;
use crate::dof::{Dof, DofMap};
use crate::error::CoreError;

/// A prescribed value for one DOF, in m or rad.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Constraint {
    /// The constrained DOF.
    pub dof: Dof,
    /// Its prescribed displacement, in m (translation) or rad (rotation).
    pub value: f64,
}

/// Which strategy imposes the constraints.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ConstraintMethod {
    /// Penalty method with the given β, in the units of the stiffness it is added to.
    Penalty {
        /// The penalty stiffness β.
        beta: f64,
    },
    /// Exact elimination of the constrained DOFs.
    Elimination,
}

/// Turns an assembled system into the one factored, and back.
///
/// Value arrays live on the full pattern given at construction; `a` lives on
/// [`ConstraintStrategy::pattern`]. Vectors on the full system have the DOF map's length;
/// `prescribed` and `reactions` have one entry per constrained DOF, in construction order.
pub trait ConstraintStrategy: Debug + Send + Sync {
    /// Pattern of the system that is factored.
    fn pattern(&self) -> &SparsePattern;

    /// The same pattern, shared (so that a solver need not copy it).
    fn shared_pattern(&self) -> Arc<SparsePattern>;

    /// For each row of the factored system, the full equation index it stands for.
    fn system_dofs(&self) -> &[usize];

    /// Writes the factored matrix values for full matrix values `k`.
    fn reduce_matrix_into(&self, k: &[f64], a: &mut [f64]);

    /// Writes the factored right-hand side for full matrix `k`, load `f` and prescribed values.
    fn reduce_rhs_into(&self, k: &[f64], f: &[f64], prescribed: &[f64], b: &mut [f64]);

    /// Writes full displacements `u` and constraint reactions from the factored solution `x`.
    fn expand_into(&self, x: &[f64], k: &[f64], f: &[f64], prescribed: &[f64], u: &mut [f64], reactions: &mut [f64]);
}

/// Checks that the constrained DOFs are numbered and distinct; returns their equation indices.
fn constrained_indices(map: &DofMap, dofs: &[Dof]) -> Result<Vec<usize>, CoreError> {
    let mut seen = vec![false; map.len()];
    dofs.iter()
        .map(|&dof| {
            let i = map.try_index(dof)?;
            if std::mem::replace(&mut seen[i], true) {
                return Err(CoreError::DuplicateConstraint { dof });
            }
            Ok(i)
        })
        .collect()
}

/// The rows of K belonging to constrained DOFs, for reactions R = K_p· u − f_p.
#[derive(Debug, Clone)]
struct ReactionRows {
    constrained: Vec<usize>,
    /// (full position, constraint index, full column) of each entry in a constrained row.
    terms: Vec<(usize, usize, usize)>,
}

impl ReactionRows {
    fn new(pattern: &SparsePattern, constrained: Vec<usize>) -> Self {
        let mut constraint_of = vec![None; pattern.n()];
        for (c, &i) in constrained.iter().enumerate() {
            constraint_of[i] = Some(c);
        }
        let mut terms = Vec::new();
        for j in 0..pattern.n() {
            for (i, p) in pattern.column(j) {
                if let Some(c) = constraint_of[i] {
                    terms.push((p, c, j));
                }
            }
        }
        Self { constrained, terms }
    }

    fn reactions_into(&self, k: &[f64], f: &[f64], u: &[f64], reactions: &mut [f64]) {
        for (r, &i) in reactions.iter_mut().zip(&self.constrained) {
            *r = -f[i];
        }
        for &(p, c, j) in &self.terms {
            reactions[c] += k[p] * u[j];
        }
    }
}

/// The penalty method: K + β Σ eᵢeᵢᵀ, f + β ū (the paper's Eqs. 5–6).
#[derive(Debug, Clone)]
pub struct Penalty {
    pattern: Arc<SparsePattern>,
    identity: Vec<usize>,
    rows: ReactionRows,
    diagonal_positions: Vec<usize>,
    beta: f64,
}

impl Penalty {
    /// A penalty strategy with stiffness `beta` for the DOFs `constrained`.
    pub fn try_new(
        map: &DofMap,
        pattern: Arc<SparsePattern>,
        constrained: &[Dof],
        beta: f64,
    ) -> Result<Self, CoreError> {
        if !(beta.is_finite() && beta > 0.0) {
            return Err(CoreError::NonFinite {
                what: format!("the penalty stiffness β = {beta} (must be finite and > 0)"),
            });
        }
        let constrained = constrained_indices(map, constrained)?;
        let diagonal_positions =
            constrained.iter().map(|&i| pattern.position(i, i).expect("the pattern stores the diagonal")).collect();
        let rows = ReactionRows::new(&pattern, constrained);
        Ok(Self { identity: (0..pattern.n()).collect(), pattern, rows, diagonal_positions, beta })
    }

    /// The penalty stiffness β.
    pub fn beta(&self) -> f64 {
        self.beta
    }
}

impl ConstraintStrategy for Penalty {
    fn pattern(&self) -> &SparsePattern {
        &self.pattern
    }

    fn shared_pattern(&self) -> Arc<SparsePattern> {
        self.pattern.clone()
    }

    fn system_dofs(&self) -> &[usize] {
        &self.identity
    }

    fn reduce_matrix_into(&self, k: &[f64], a: &mut [f64]) {
        a.copy_from_slice(k);
        for &p in &self.diagonal_positions {
            a[p] += self.beta;
        }
    }

    fn reduce_rhs_into(&self, _k: &[f64], f: &[f64], prescribed: &[f64], b: &mut [f64]) {
        b.copy_from_slice(f);
        for (&i, &value) in self.rows.constrained.iter().zip(prescribed) {
            b[i] += self.beta * value;
        }
    }

    fn expand_into(&self, x: &[f64], k: &[f64], f: &[f64], _prescribed: &[f64], u: &mut [f64], reactions: &mut [f64]) {
        u.copy_from_slice(x);
        self.rows.reactions_into(k, f, u, reactions);
    }
}

/// Exact elimination of the constrained DOFs.
#[derive(Debug, Clone)]
pub struct Elimination {
    reduced: Arc<SparsePattern>,
    free: Vec<usize>,
    rows: ReactionRows,
    /// Full value position of each reduced value.
    gather: Vec<u32>,
    /// (full position, free row, constraint index) of each K_fp entry.
    coupling: Vec<(usize, usize, usize)>,
}

impl Elimination {
    /// An elimination strategy for the DOFs `constrained` on the full `pattern`.
    pub fn try_new(map: &DofMap, pattern: &SparsePattern, constrained: &[Dof]) -> Result<Self, CoreError> {
        let constrained = constrained_indices(map, constrained)?;
        let n = pattern.n();
        assert!(pattern.nnz() < u32::MAX as usize, "more than 2^32 - 1 stored entries");
        let mut constraint_of = vec![None; n];
        for (c, &i) in constrained.iter().enumerate() {
            constraint_of[i] = Some(c);
        }
        let free: Vec<usize> = (0..n).filter(|&i| constraint_of[i].is_none()).collect();
        let mut free_of = vec![None; n];
        for (r, &i) in free.iter().enumerate() {
            free_of[i] = Some(r);
        }
        // The free rows of each free column, in the full pattern's (sorted) order, are already the
        // reduced column: filter instead of rebuilding.
        let mut col_ptr = Vec::with_capacity(free.len() + 1);
        col_ptr.push(0);
        let mut row_idx = Vec::new();
        let mut gather = Vec::new();
        let mut coupling = Vec::new();
        for j in 0..n {
            for (i, p) in pattern.column(j) {
                match (free_of[i], free_of[j], constraint_of[j]) {
                    (Some(ri), Some(_), _) => {
                        row_idx.push(ri);
                        gather.push(p as u32);
                    }
                    (Some(ri), None, Some(c)) => coupling.push((p, ri, c)),
                    _ => {}
                }
            }
            if free_of[j].is_some() {
                col_ptr.push(row_idx.len());
            }
        }
        let reduced = Arc::new(SparsePattern::from_sorted_columns(free.len(), col_ptr, row_idx));
        Ok(Self { reduced, free, rows: ReactionRows::new(pattern, constrained), gather, coupling })
    }
}

impl ConstraintStrategy for Elimination {
    fn pattern(&self) -> &SparsePattern {
        &self.reduced
    }

    fn shared_pattern(&self) -> Arc<SparsePattern> {
        self.reduced.clone()
    }

    fn system_dofs(&self) -> &[usize] {
        &self.free
    }

    fn reduce_matrix_into(&self, k: &[f64], a: &mut [f64]) {
        for (a, &p) in a.iter_mut().zip(&self.gather) {
            *a = k[p as usize];
        }
    }

    fn reduce_rhs_into(&self, k: &[f64], f: &[f64], prescribed: &[f64], b: &mut [f64]) {
        for (b, &i) in b.iter_mut().zip(&self.free) {
            *b = f[i];
        }
        for &(p, r, c) in &self.coupling {
            b[r] -= k[p] * prescribed[c];
        }
    }

    fn expand_into(&self, x: &[f64], k: &[f64], f: &[f64], prescribed: &[f64], u: &mut [f64], reactions: &mut [f64]) {
        for (&i, &xi) in self.free.iter().zip(x) {
            u[i] = xi;
        }
        for (&i, &value) in self.rows.constrained.iter().zip(prescribed) {
            u[i] = value;
        }
        self.rows.reactions_into(k, f, u, reactions);
    }
}
