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
use crate::dof::Dof;
use crate::error::CoreError;
use crate::numbering::DofMap;
use crate::precision::{DoubleDouble, Scalar};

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

    /// [`ConstraintStrategy::reduce_matrix_into`] in double-double.
    fn reduce_matrix_extended_into(&self, k: &[DoubleDouble], a: &mut [DoubleDouble]);

    /// [`ConstraintStrategy::reduce_rhs_into`] in double-double.
    fn reduce_rhs_extended_into(&self, k: &[DoubleDouble], f: &[f64], prescribed: &[f64], b: &mut [DoubleDouble]);

    /// [`ConstraintStrategy::expand_into`] in double-double (`u` and `reactions` too), the
    /// caller rounding the results.
    fn expand_extended_into(
        &self,
        x: &[DoubleDouble],
        k: &[DoubleDouble],
        f: &[f64],
        prescribed: &[f64],
        u: &mut [DoubleDouble],
        reactions: &mut [DoubleDouble],
    );
}

/// The strategies' arithmetic, written once for f64 and double-double ([`Scalar`]).
trait Reduce {
    fn reduce_matrix<T: Scalar>(&self, k: &[T], a: &mut [T]);
    fn reduce_rhs<T: Scalar>(&self, k: &[T], f: &[f64], prescribed: &[f64], b: &mut [T]);
    fn expand<T: Scalar>(&self, x: &[T], k: &[T], f: &[f64], prescribed: &[f64], u: &mut [T], reactions: &mut [T]);
}

/// The [`ConstraintStrategy`] value methods of a [`Reduce`] type, in both precisions.
macro_rules! value_methods {
    () => {
        fn reduce_matrix_into(&self, k: &[f64], a: &mut [f64]) {
            self.reduce_matrix(k, a)
        }
        fn reduce_rhs_into(&self, k: &[f64], f: &[f64], prescribed: &[f64], b: &mut [f64]) {
            self.reduce_rhs(k, f, prescribed, b)
        }
        fn expand_into(
            &self,
            x: &[f64],
            k: &[f64],
            f: &[f64],
            prescribed: &[f64],
            u: &mut [f64],
            reactions: &mut [f64],
        ) {
            self.expand(x, k, f, prescribed, u, reactions)
        }
        fn reduce_matrix_extended_into(&self, k: &[DoubleDouble], a: &mut [DoubleDouble]) {
            self.reduce_matrix(k, a)
        }
        fn reduce_rhs_extended_into(&self, k: &[DoubleDouble], f: &[f64], prescribed: &[f64], b: &mut [DoubleDouble]) {
            self.reduce_rhs(k, f, prescribed, b)
        }
        fn expand_extended_into(
            &self,
            x: &[DoubleDouble],
            k: &[DoubleDouble],
            f: &[f64],
            prescribed: &[f64],
            u: &mut [DoubleDouble],
            reactions: &mut [DoubleDouble],
        ) {
            self.expand(x, k, f, prescribed, u, reactions)
        }
    };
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

/// The numbering of a single solve's reduced system without a table per DOF: free DOFs keep
/// their order with the fixed ones cut out, so the reduced row of free DOF i is i minus the
/// number of fixed DOFs before it (a binary search among the few fixed ones).
#[derive(Debug, Clone)]
pub(crate) struct Fixes {
    /// (equation index, constraint index) of each fixed DOF, by equation index.
    sorted: Vec<(u32, u32)>,
    n_free: usize,
}

impl Fixes {
    /// Checks that the fixed DOFs are numbered by `map` and distinct.
    pub(crate) fn try_new(map: &DofMap, fixed: &[Dof]) -> Result<Self, CoreError> {
        let mut sorted: Vec<(u32, u32)> =
            constrained_indices(map, fixed)?.iter().enumerate().map(|(c, &i)| (i as u32, c as u32)).collect();
        sorted.sort_unstable();
        Ok(Self { sorted, n_free: map.len() - fixed.len() })
    }

    /// Number of free DOFs (rows of the reduced system).
    pub(crate) fn n_free(&self) -> usize {
        self.n_free
    }

    /// The slot of equation `i`: its reduced row if free (`< n_free`), else `n_free` plus its
    /// constraint index (the encoding of [`Elimination`]'s table).
    #[inline]
    pub(crate) fn slot(&self, i: usize) -> u32 {
        // Most DOFs lie below or above every fixed one (as for a ground numbered last): one
        // comparison each, not a search. Every element visit of a single solve asks this.
        match (self.sorted.first(), self.sorted.last()) {
            (Some(&(first, _)), _) if i < first as usize => return i as u32,
            (_, Some(&(last, _))) if i > last as usize => return (i - self.sorted.len()) as u32,
            _ => {}
        }
        match self.sorted.binary_search_by_key(&(i as u32), |&(d, _)| d) {
            Ok(k) => (self.n_free + self.sorted[k].1 as usize) as u32,
            Err(k) => (i - k) as u32,
        }
    }

    /// The free entries of `v` (one per equation), in order, with capacity for all of them.
    pub(crate) fn reduce(&self, v: &[f64]) -> Vec<f64> {
        let mut reduced = Vec::with_capacity(v.len());
        let mut from = 0;
        for &(d, _) in &self.sorted {
            reduced.extend_from_slice(&v[from..d as usize]);
            from = d as usize + 1;
        }
        reduced.extend_from_slice(&v[from..]);
        reduced
    }

    /// −f at each fixed DOF, in constraint order: where the reactions K_p· u − f_p start.
    pub(crate) fn minus_fixed_loads(&self, f: &[f64]) -> Vec<f64> {
        let mut reactions = vec![0.0; self.sorted.len()];
        for &(d, c) in &self.sorted {
            reactions[c as usize] = -f[d as usize];
        }
        reactions
    }

    /// Expands reduced values `x` (length `n_free`, capacity for all DOFs) in place to all
    /// equations, the fixed DOFs set to their prescribed `values`.
    pub(crate) fn expand_in_place(&self, x: &mut Vec<f64>, values: &[f64]) {
        let n = self.n_free + self.sorted.len();
        x.resize(n, 0.0);
        // Free DOF r moves to r + (fixed DOFs before it) ≥ r: from the end on, nothing is
        // overwritten before it has moved.
        let mut end = n;
        for (k, &(d, c)) in self.sorted.iter().enumerate().rev() {
            let d = d as usize;
            x.copy_within(d - k..end - k - 1, d + 1);
            x[d] = values[c as usize];
            end = d;
        }
    }
}

/// The rows of K belonging to constrained DOFs, for reactions R = K_p· u − f_p.
#[derive(Debug, Clone)]
struct ReactionRows {
    constrained: Vec<usize>,
    /// (full position, constraint index, full column) of each entry in a constrained row; u32
    /// as the other index arrays (a pattern stores fewer than 2^32 − 1 entries): a constraint to
    /// a common ground has a term per node.
    terms: Vec<(u32, u32, u32)>,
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
                    terms.push((p as u32, c as u32, j as u32));
                }
            }
        }
        Self { constrained, terms }
    }

    fn reactions_into<T: Scalar>(&self, k: &[T], f: &[f64], u: &[T], reactions: &mut [T]) {
        for (r, &i) in reactions.iter_mut().zip(&self.constrained) {
            *r = T::from(-f[i]);
        }
        for &(p, c, j) in &self.terms {
            reactions[c as usize] += k[p as usize] * u[j as usize];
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
                what: format!(
                    "the penalty stiffness β = {beta} (must be finite and > 0)",
                    beta = crate::error::Compact(beta)
                ),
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

    value_methods!();
}

impl Reduce for Penalty {
    fn reduce_matrix<T: Scalar>(&self, k: &[T], a: &mut [T]) {
        a.copy_from_slice(k);
        for &p in &self.diagonal_positions {
            a[p] += T::from(self.beta);
        }
    }

    fn reduce_rhs<T: Scalar>(&self, _k: &[T], f: &[f64], prescribed: &[f64], b: &mut [T]) {
        b.iter_mut().zip(f).for_each(|(b, &f)| *b = T::from(f));
        for (&i, &value) in self.rows.constrained.iter().zip(prescribed) {
            // β ū in the working precision (the product of two f64 is exact in double-double).
            b[i] += T::from(self.beta) * T::from(value);
        }
    }

    fn expand<T: Scalar>(&self, x: &[T], k: &[T], f: &[f64], _prescribed: &[f64], u: &mut [T], reactions: &mut [T]) {
        u.copy_from_slice(x);
        self.rows.reactions_into(k, f, u, reactions);
    }
}

/// One table for both roles: `slot[i] < n_free` is the reduced index of free DOF i, `n_free + c`
/// marks constraint c (u32: a `DofMap` numbers fewer than 2^32 − 1 DOFs); and the free DOFs.
fn slots(n: usize, constrained: &[usize]) -> (Vec<u32>, Vec<usize>) {
    let n_free = n - constrained.len();
    let mut slot = vec![u32::MAX; n];
    for (c, &i) in constrained.iter().enumerate() {
        slot[i] = (n_free + c) as u32;
    }
    let mut free = Vec::with_capacity(n_free);
    for (i, s) in slot.iter_mut().enumerate() {
        if *s == u32::MAX {
            *s = free.len() as u32;
            free.push(i);
        }
    }
    (slot, free)
}

/// Exact elimination of the constrained DOFs.
#[derive(Debug, Clone)]
pub struct Elimination {
    reduced: Arc<SparsePattern>,
    free: Vec<usize>,
    rows: ReactionRows,
    /// The reduced values as runs of consecutive full values, (full start, length): the reduced
    /// columns are the full ones with the constrained rows cut out, so a large model has about one
    /// run per constrained entry instead of one index per value.
    runs: Vec<(u32, u32)>,
    /// (full position, free row, constraint index) of each K_fp entry.
    coupling: Vec<(u32, u32, u32)>,
}

impl Elimination {
    /// An elimination strategy for the DOFs `constrained` on the full `pattern`.
    pub fn try_new(map: &DofMap, pattern: &SparsePattern, constrained: &[Dof]) -> Result<Self, CoreError> {
        let constrained = constrained_indices(map, constrained)?;
        let n = pattern.n();
        assert!(pattern.nnz() < u32::MAX as usize, "more than 2^32 - 1 stored entries");
        let (slot, free) = slots(n, &constrained);
        let n_free = free.len() as u32;
        // The free rows of each free column, in the full pattern's (sorted) order, are already the
        // reduced column: filter instead of rebuilding. One pass also collects K_fp and the
        // reaction rows (the entries of constrained rows, in the order `ReactionRows::new` uses).
        let mut col_ptr = Vec::with_capacity(free.len() + 1);
        col_ptr.push(0);
        // An upper bound: untouched capacity never becomes resident and is returned below.
        let mut row_idx = Vec::with_capacity(pattern.nnz());
        let mut runs: Vec<(u32, u32)> = Vec::new();
        let mut coupling = Vec::new();
        let mut terms = Vec::new();
        for j in 0..n {
            let (start, rows) = pattern.column_rows(j);
            let sj = slot[j];
            for (p, &i) in (start..).zip(rows) {
                let si = slot[i as usize];
                match (si < n_free, sj < n_free) {
                    (true, true) => {
                        row_idx.push(si);
                        match runs.last_mut() {
                            Some((s, len)) if (*s + *len) as usize == p => *len += 1,
                            _ => runs.push((p as u32, 1)),
                        }
                    }
                    (true, false) => coupling.push((p as u32, si, sj - n_free)),
                    (false, _) => terms.push((p as u32, si - n_free, j as u32)),
                }
            }
            if sj < n_free {
                col_ptr.push(row_idx.len() as u32);
            }
        }
        row_idx.shrink_to_fit();
        let reduced = Arc::new(SparsePattern::from_sorted_columns(free.len(), col_ptr, row_idx));
        Ok(Self { reduced, free, rows: ReactionRows { constrained, terms }, runs, coupling })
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

    value_methods!();
}

impl Reduce for Elimination {
    fn reduce_matrix<T: Scalar>(&self, k: &[T], a: &mut [T]) {
        let mut rest = a;
        for &(start, len) in &self.runs {
            let (dst, tail) = rest.split_at_mut(len as usize);
            dst.copy_from_slice(&k[start as usize..(start + len) as usize]);
            rest = tail;
        }
    }

    fn reduce_rhs<T: Scalar>(&self, k: &[T], f: &[f64], prescribed: &[f64], b: &mut [T]) {
        for (b, &i) in b.iter_mut().zip(&self.free) {
            *b = T::from(f[i]);
        }
        for &(p, r, c) in &self.coupling {
            b[r as usize] -= k[p as usize] * T::from(prescribed[c as usize]);
        }
    }

    fn expand<T: Scalar>(&self, x: &[T], k: &[T], f: &[f64], prescribed: &[f64], u: &mut [T], reactions: &mut [T]) {
        for (&i, &xi) in self.free.iter().zip(x) {
            u[i] = xi;
        }
        for (&i, &value) in self.rows.constrained.iter().zip(prescribed) {
            u[i] = T::from(value);
        }
        self.rows.reactions_into(k, f, u, reactions);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::assembly::Assembler;
    use crate::dof::{DofKind, NodeId};
    use crate::element::{Element, MatrixKind};

    /// An element coupling its DOFs with entries that differ everywhere (not a physical stiffness:
    /// elimination is plain linear algebra on the values).
    struct Coupling(Vec<Dof>);

    impl Element for Coupling {
        fn dofs(&self) -> &[Dof] {
            &self.0
        }
        fn stiffness_into(&self, k: &mut [f64]) {
            let n = self.0.len();
            for (p, v) in k.iter_mut().enumerate() {
                let (c, r) = (p / n, p % n);
                *v = if r == c { 10.0 + r as f64 } else { 0.1 * (r + c) as f64 + 0.01 * self.0[0].node.0 as f64 };
            }
        }
    }

    #[test]
    fn elimination_reduces_and_expands_like_the_dense_formulas() {
        let uy = |i| Dof::new(NodeId(i), DofKind::Uy);
        let rz = |i| Dof::new(NodeId(i), DofKind::Rz);
        let mut elements: Vec<Coupling> = (0..6).map(|i| Coupling(vec![uy(i), rz(i), uy(i + 1), rz(i + 1)])).collect();
        elements.push(Coupling(vec![uy(0), uy(3), uy(6)]));
        let map = DofMap::from_elements(&elements);
        let asm = Assembler::try_new(&map, &elements).unwrap();
        let k = asm.assemble(&elements, MatrixKind::Stiffness).unwrap();
        let pattern = asm.pattern();
        let n = map.len();
        // Constrained: the first DOF, one in the middle and the last, not in index order.
        let constrained = [uy(3), uy(0), rz(6)];
        let elimination = Elimination::try_new(&map, pattern, &constrained).unwrap();
        let fixed: Vec<usize> = constrained.iter().map(|&d| map.index(d).unwrap()).collect();
        let free: Vec<usize> = (0..n).filter(|i| !fixed.contains(i)).collect();
        assert_eq!(elimination.system_dofs(), free);

        let dense = pattern.to_dense(&k);
        let reduced = elimination.pattern();
        let mut a = vec![0.0; reduced.nnz()];
        elimination.reduce_matrix_into(&k, &mut a);
        let mut expected = Vec::new();
        for (rj, &j) in free.iter().enumerate() {
            let rows: Vec<usize> = pattern.column(j).map(|(i, _)| i).filter(|i| !fixed.contains(i)).collect();
            let reduced_rows: Vec<usize> = reduced.column(rj).map(|(ri, _)| free[ri]).collect();
            assert_eq!(reduced_rows, rows, "column {j}");
            expected.extend(rows.iter().map(|&i| dense[i][j]));
        }
        assert_eq!(a, expected);

        let f: Vec<f64> = (0..n).map(|i| 1.0 + i as f64).collect();
        let prescribed = [0.5, -0.25, 2.0];
        let mut b = vec![0.0; free.len()];
        elimination.reduce_rhs_into(&k, &f, &prescribed, &mut b);
        for (r, &i) in free.iter().enumerate() {
            let coupling: f64 = fixed.iter().zip(&prescribed).map(|(&p, &v)| dense[i][p] * v).sum();
            assert!((b[r] - (f[i] - coupling)).abs() < 1e-12, "rhs row {i}");
        }

        let x: Vec<f64> = (0..free.len()).map(|r| 0.1 * r as f64 - 0.3).collect();
        let (mut u, mut reactions) = (vec![0.0; n], vec![0.0; 3]);
        elimination.expand_into(&x, &k, &f, &prescribed, &mut u, &mut reactions);
        for (r, &i) in free.iter().enumerate() {
            assert_eq!(u[i], x[r]);
        }
        for ((&p, &v), &reaction) in fixed.iter().zip(&prescribed).zip(&reactions) {
            assert_eq!(u[p], v);
            let expected: f64 = (0..n).map(|j| dense[p][j] * u[j]).sum::<f64>() - f[p];
            assert!((reaction - expected).abs() < 1e-12, "reaction at {p}");
        }
    }
}
