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
//! quotient with the true A against the same threshold. Most solves of a sweep skip that probe:
//! a [`Certificate`], formed once per condensation, bounds the smallest eigenvalue of the
//! scaled system from below by the blocks (see there); only when the bound does not clear the
//! threshold is the probe run. Whenever the condensed path fails (a
//! pivot, the check, an A_SS that is singular or only passes the slow path) the caller solves
//! the point by the general path, which then refines or gives the diagnosis.

use crate::assembly::SparsePattern;
use crate::linalg::CholeskySolver;
use crate::linalg::dense::{dense_cholesky, dense_solve};
use crate::linalg::mechanism::{scaled_rayleigh_quotient, start_direction};

/// The largest varying set that is condensed: S is dense, and factored at every solve.
pub const MAX_CONDENSED_DOFS: usize = 48;

/// Varying sets up to this size get a small stack scratch in [`Certificate::lower_bound`].
const SMALL_CONDENSED_DOFS: usize = 8;

/// The largest static block for which a [`Certificate`] is formed (its inverse is formed, one
/// solve per row); larger ones are checked by the probe at every solve.
const MAX_CERTIFIED_STATIC: usize = 64;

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
    ss_pattern: SparsePattern,
    ss: CholeskySolver,
    /// B = A_SS⁻¹ A_SV (n_S × n_V, column-major) and C = A_VS B (n_V × n_V, column-major).
    b: Vec<f64>,
    c: Vec<f64>,
    /// Right-hand-side cache: b_S, y_S = A_SS⁻¹ b_S and d = A_VS y_S.
    rhs_s: Vec<f64>,
    y_s: Vec<f64>,
    d: Vec<f64>,
    rhs_valid: bool,
    /// The bound that lets a solve skip the probe, once formed (at the second solve of a
    /// condensation: a sweep whose static part changes at every point would pay for it each
    /// time), and whether it is still to be formed.
    certificate: Option<Certificate>,
    certificate_due: bool,
    /// Scratch: the dense Schur complement and its factor (column-major), V-vectors, a full probe.
    schur: Vec<f64>,
    start: Vec<f64>,
    probe_v: Vec<f64>,
    x_v: Vec<f64>,
    /// An S-vector: x_S of the back-substitution, or the probe's S part.
    x_s: Vec<f64>,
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
            ss_pattern,
            ss,
            b: vec![0.0; ns * nv],
            c: vec![0.0; nv * nv],
            rhs_s: vec![0.0; ns],
            y_s: vec![0.0; ns],
            d: vec![0.0; nv],
            rhs_valid: false,
            certificate: None,
            certificate_due: false,
            schur: vec![0.0; nv * nv],
            start,
            probe_v: vec![0.0; nv],
            x_v: vec![0.0; nv],
            x_s: vec![0.0; ns],
            probe: vec![0.0; n],
            v,
            s,
        })
    }

    /// Number of varying rows.
    pub(crate) fn n_varying(&self) -> usize {
        self.v.len()
    }

    /// The entries of A_SS as last condensed: (row in S, column in S, value).
    fn ss_pattern_entries(&self) -> impl Iterator<Item = (usize, usize, f64)> + '_ {
        (0..self.ss_pattern.n())
            .flat_map(move |j| self.ss_pattern.column(j).map(move |(i, p)| (i, j, self.ss_values[p])))
    }

    /// Factors A_SS and forms B and C for the static entries of `a`.
    fn condense(&mut self, a: &[f64]) -> Result<(), Declined> {
        self.snapshot.copy_from_slice(a);
        self.valid = false;
        self.rhs_valid = false;
        self.certificate = None;
        self.certificate_due = false;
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
        self.certificate_due = self.s.len() <= MAX_CERTIFIED_STATIC;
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
        } else if self.certificate_due {
            self.certificate_due = false;
            self.certificate = Certificate::try_new(self, general.diagonal_positions(), a);
        }
        self.update_rhs(a, rhs);
        // S = A_VV − C, factored in place (lower triangle, column-major).
        let nv = self.v.len();
        self.schur.iter_mut().zip(&self.c).for_each(|(s, c)| *s = -c);
        for &(p, vi, vj) in &self.vv {
            self.schur[vj as usize * nv + vi as usize] += a[p as usize];
        }
        dense_cholesky(&mut self.schur, nv).map_err(|_| Declined)?;
        let certified = self.certificate.as_ref().is_some_and(|c| {
            c.lower_bound(self, general.diagonal_positions(), a) >= CERTIFY_MARGIN * general.accept_threshold()
        });
        if !certified {
            self.check(pattern, general, a)?;
        }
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
        self.x_s.fill(0.0);
        subtract_columns(&mut self.x_s, &self.b, &self.probe_v, ns);
        for (&i, &y) in self.s.iter().zip(&self.x_s) {
            self.probe[i] = y;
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
        self.x_s.copy_from_slice(&self.y_s);
        subtract_columns(&mut self.x_s, &self.b, &self.x_v, ns);
        for (&i, &xs) in self.s.iter().zip(&self.x_s) {
            x[i] = xs;
        }
        for (&i, &xv) in self.v.iter().zip(&self.x_v) {
            x[i] = xv;
        }
    }
}

/// t −= B y for B of `ns` rows, column-major: column by column, so that the loop over the rows
/// vectorizes, while each entry still subtracts its terms in column order (the same sums, bit
/// for bit, as a row-by-row loop).
fn subtract_columns(t: &mut [f64], b: &[f64], y: &[f64], ns: usize) {
    if ns == 0 {
        return;
    }
    for (column, &yj) in b.chunks_exact(ns).zip(y) {
        for (t, &bij) in t.iter_mut().zip(column) {
            *t -= bij * yj;
        }
    }
}

/// How far above the probe's threshold the certified bound must lie: the probe's own quotient
/// carries rounding, and the bound is only as good as its inputs.
const CERTIFY_MARGIN: f64 = 4.0;

/// A lower bound on the smallest eigenvalue of the scaled system Â = D^-½ A D^-½ (D the
/// diagonal of A), the quantity the probe's Rayleigh quotient estimates from above. With
/// B̂ = Â_SS⁻¹ Â_SV and Ŝ = Â_VV − Â_VS B̂, Â = M diag(Â_SS, Ŝ) Mᵀ for M = [I 0; B̂ᵀ I], so
///
/// ```text
/// λ_min(Â) ≥ min(λ_min(Â_SS), λ_min(Ŝ)) / (1 + ‖B̂‖)²      (‖M⁻¹‖ ≤ 1 + ‖B̂‖).
/// ```
///
/// λ_min(Â_SS) ≥ 1/‖Â_SS⁻¹‖_F is formed once; at each solve λ_min(Ŝ) ≥ 1/‖L̂⁻¹‖_F² (L̂ the
/// scaled factor of the computed S) less a bound on the rounding of the computed S, and ‖B̂‖_F,
/// take O(n_V²) operations given the static sums kept here. A cancelling S (a mechanism whose
/// energy is rounding) has λ_min(Ŝ) at rounding level: the bound is then below the threshold,
/// and the probe decides as before.
#[derive(Debug, Clone)]
struct Certificate {
    /// Half of 1/‖Â_SS⁻¹‖_F (half: for the rounding of the computed inverse).
    lambda_ss: f64,
    /// ‖Â_SS‖_F ‖Â_SS⁻¹‖_F, at least the condition number of Â_SS.
    kappa_ss: f64,
    /// Per column k of V: Σ_i d_i B_ik², so that ‖B̂‖_F² = Σ_k (this)_k / d_k.
    b_weight: Vec<f64>,
    /// Per row k of V: Σ_i A_ki² / d_i, so that ‖Â_VS‖_F² = Σ_k (this)_k / d_k.
    vs_weight: Vec<f64>,
    /// (|A_VS| |B|)_kl, column-major n_V × n_V: bounds the rounding of C = A_VS B.
    c_abs: Vec<f64>,
}

impl Certificate {
    /// The static part for the condensation `c` of system values `a` (diagonal positions
    /// `diagonal`); None when a diagonal entry is not positive or the bound is not finite.
    fn try_new(c: &Condensation, diagonal: &[usize], a: &[f64]) -> Option<Self> {
        let (nv, ns) = (c.v.len(), c.s.len());
        let d_s: Vec<f64> = c.s.iter().map(|&i| a[diagonal[i]]).collect();
        if d_s.iter().any(|&d| !(d > 0.0 && d.is_finite())) {
            return None;
        }
        // ‖Â_SS⁻¹‖_F² = Σ_ij d_i d_j (A_SS⁻¹)_ij², column by column.
        let (mut inverse, mut column) = (0.0, vec![0.0; ns]);
        let mut ss = c.ss.clone();
        for j in 0..ns {
            column.fill(0.0);
            column[j] = 1.0;
            ss.solve_in_place(&mut column);
            inverse += d_s[j] * column.iter().zip(&d_s).map(|(x, d)| d * x * x).sum::<f64>();
        }
        let forward: f64 = c.ss_pattern_entries().map(|(i, j, v)| v * v / (d_s[i] * d_s[j])).sum();
        let (inverse, forward) = (inverse.sqrt(), forward.sqrt());
        let mut b_weight = vec![0.0; nv];
        for (k, w) in b_weight.iter_mut().enumerate() {
            *w = c.b[k * ns..(k + 1) * ns].iter().zip(&d_s).map(|(b, d)| d * b * b).sum();
        }
        let (mut vs_weight, mut c_abs) = (vec![0.0; nv], vec![0.0; nv * nv]);
        for &(p, vi, si) in &c.vs {
            let (vi, si, avs) = (vi as usize, si as usize, a[p as usize]);
            vs_weight[vi] += avs * avs / d_s[si];
            for l in 0..nv {
                c_abs[l * nv + vi] += (avs * c.b[l * ns + si]).abs();
            }
        }
        let lambda_ss = 0.5 / inverse;
        (lambda_ss.is_finite() && lambda_ss > 0.0).then_some(Self {
            lambda_ss,
            kappa_ss: forward * inverse,
            b_weight,
            vs_weight,
            c_abs,
        })
    }

    /// The lower bound on λ_min(Â) for system values `a`, with the Schur complement of `c`
    /// factored (a bound of 0 or NaN certifies nothing).
    fn lower_bound(&self, c: &Condensation, diagonal: &[usize], a: &[f64]) -> f64 {
        // Scratch of three V-vectors on the stack, sized for the common few varying rows: zeroing
        // the largest size at every solve was measurable in a sweep of two springs.
        // The sizes of one to four two-DOF springs get a constant n_V (unrolled, fewer bounds
        // checks; the same operations).
        let nv = c.v.len();
        match nv {
            2 => self.lower_bound_fixed::<2>(c, diagonal, a),
            4 => self.lower_bound_fixed::<4>(c, diagonal, a),
            6 => self.lower_bound_fixed::<6>(c, diagonal, a),
            8 => self.lower_bound_fixed::<8>(c, diagonal, a),
            _ if nv <= SMALL_CONDENSED_DOFS => {
                self.lower_bound_with(c, nv, diagonal, a, &mut [0.0; 3 * SMALL_CONDENSED_DOFS])
            }
            _ => self.lower_bound_with(c, nv, diagonal, a, &mut [0.0; 3 * MAX_CONDENSED_DOFS]),
        }
    }

    /// [`Certificate::lower_bound`] for n_V = `N` (at most [`SMALL_CONDENSED_DOFS`]).
    fn lower_bound_fixed<const N: usize>(&self, c: &Condensation, diagonal: &[usize], a: &[f64]) -> f64 {
        self.lower_bound_with(c, N, diagonal, a, &mut [0.0; 3 * SMALL_CONDENSED_DOFS])
    }

    /// [`Certificate::lower_bound`] for `nv` = n_V, with `scratch` of at least 3 n_V entries.
    #[inline(always)]
    fn lower_bound_with(&self, c: &Condensation, nv: usize, diagonal: &[usize], a: &[f64], scratch: &mut [f64]) -> f64 {
        let ns = c.s.len();
        let (scale, rest) = scratch.split_at_mut(nv);
        let (pivot_inverse, rest) = rest.split_at_mut(nv);
        let work = &mut rest[..nv];
        // 1/√d of the V rows (these diagonal entries vary).
        for (s, &i) in scale.iter_mut().zip(&c.v[..nv]) {
            *s = 1.0 / a[diagonal[i]].sqrt();
        }
        let scale = &*scale;
        let b_hat = scale.iter().zip(&self.b_weight).map(|(s, w)| w * s * s).sum::<f64>().sqrt();
        let vs_hat = scale.iter().zip(&self.vs_weight).map(|(s, w)| w * s * s).sum::<f64>().sqrt();
        let vv_hat =
            c.vv.iter().map(|&(p, i, j)| (a[p as usize] * scale[i as usize] * scale[j as usize]).powi(2)).sum::<f64>();
        let mut c_hat = 0.0;
        for (column, &scale_l) in self.c_abs[..nv * nv].chunks_exact(nv).zip(scale) {
            for (&c_kl, &scale_k) in column.iter().zip(scale) {
                c_hat += (c_kl * scale_k * scale_l).powi(2);
            }
        }
        let (l_hat, l_inv_hat) = scaled_factor_norms(&c.schur, nv, scale, (pivot_inverse, work));
        // Rounding of the computed S = A_VV − A_VS B (B solved to κ(Â_SS) ε) and of its factor.
        let n = (ns + nv + 2) as f64;
        let rounding = 4.0
            * f64::EPSILON
            * (n * (1.0 + self.kappa_ss) * (c_hat.sqrt() + vs_hat * b_hat + vv_hat.sqrt()) + (nv + 1) as f64 * l_hat);
        let lambda_s = 0.5 / l_inv_hat - rounding;
        self.lambda_ss.min(lambda_s) / ((1.0 + b_hat) * (1.0 + b_hat))
    }
}

/// ‖L̂‖_F² and ‖L̂⁻¹‖_F² for L̂ = diag(scale) L, L the lower factor of [`dense_cholesky`]
/// (column-major, n × n), with two n-vectors of scratch (their contents are not read).
#[inline(always)]
fn scaled_factor_norms(l: &[f64], n: usize, scale: &[f64], (pivot_inverse, x): (&mut [f64], &mut [f64])) -> (f64, f64) {
    let (l, scale, pivot_inverse, x) = (&l[..n * n], &scale[..n], &mut pivot_inverse[..n], &mut x[..n]);
    let mut forward = 0.0;
    for j in 0..n {
        for i in j..n {
            forward += (l[j * n + i] * scale[i]).powi(2);
        }
    }
    // L⁻¹ column by column (forward substitution of the unit vectors); (L̂⁻¹)_ij = (L⁻¹)_ij / scale_j.
    // With the pivots' reciprocals: n divisions instead of n(n+1)/2 (a bound, not a solution:
    // its rounding is far inside the margins `lower_bound` adds).
    for (r, p) in pivot_inverse[..n].iter_mut().enumerate() {
        *p = 1.0 / l[r * n + r];
    }
    let mut inverse = 0.0;
    for (j, &scale_j) in scale.iter().enumerate().take(n) {
        let mut column = 0.0;
        for r in j..n {
            let mut sum = if r == j { 1.0 } else { 0.0 };
            for k in j..r {
                sum -= l[k * n + r] * x[k];
            }
            x[r] = sum * pivot_inverse[r];
            column += x[r] * x[r];
        }
        inverse += column / (scale_j * scale_j);
    }
    (forward, inverse)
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

    /// A chain of n springs of stiffness `k[i]` between DOFs i and i + 1 and `ground` from the
    /// last DOF to ground, its pattern and values.
    fn grounded_chain(k: &[f64], ground: f64) -> (SparsePattern, Vec<f64>) {
        let n = k.len() + 1;
        let pattern = SparsePattern::from_entries(
            n,
            (0..n).flat_map(|i| [(i, i), (i, (i + 1).min(n - 1)), ((i + 1).min(n - 1), i)]),
        );
        let mut a = vec![0.0; pattern.nnz()];
        for (i, &ki) in k.iter().enumerate() {
            for (r, c, v) in [(i, i, ki), (i + 1, i + 1, ki), (i, i + 1, -ki), (i + 1, i, -ki)] {
                a[pattern.position(r, c).unwrap()] += v;
            }
        }
        a[pattern.position(n - 1, n - 1).unwrap()] += ground;
        (pattern, a)
    }

    /// The smallest eigenvalue of D^-½ A D^-½, by faer's dense eigen-decomposition.
    fn scaled_lambda_min(pattern: &SparsePattern, a: &[f64]) -> f64 {
        let n = pattern.n();
        let dense = pattern.to_dense(a);
        let m = faer::Mat::<f64>::from_fn(n, n, |i, j| dense[i][j] / (dense[i][i] * dense[j][j]).sqrt());
        let eig = m.self_adjoint_eigen(faer::Side::Lower).unwrap();
        (0..n).map(|i| eig.S()[i]).fold(f64::INFINITY, f64::min)
    }

    /// The certificate's bound, after two solves (the first condenses, the second forms it).
    fn certified_bound(pattern: &SparsePattern, a: &[f64], varying: &[usize]) -> Option<f64> {
        let mut c = Condensation::try_new(pattern, varying).unwrap();
        let general = CholeskySolver::try_new(pattern).unwrap();
        let (rhs, mut x) = (vec![1.0; pattern.n()], vec![0.0; pattern.n()]);
        c.solve(pattern, &general, a, &rhs, &mut x).ok()?;
        c.solve(pattern, &general, a, &rhs, &mut x).ok()?;
        let certificate = c.certificate.clone()?;
        Some(certificate.lower_bound(&c, general.diagonal_positions(), a))
    }

    /// The bound is a lower bound: for chains from well grounded to nearly floating (ground
    /// springs down to 1e-20 of the chain's), with stiffnesses over six decades and any varying
    /// DOFs, it never exceeds the true smallest scaled eigenvalue; and a well-grounded chain is
    /// certified (so that the probe is skipped at all).
    #[test]
    fn the_certificate_bounds_the_smallest_scaled_eigenvalue() {
        let mut certified = 0;
        for trial in 0..300u64 {
            let mix = |m: u64| {
                ((trial.wrapping_mul(6364136223846793005).wrapping_add(m.wrapping_mul(1442695040888963407))) >> 33)
                    as f64
                    / (1u64 << 31) as f64
            };
            let n = 3 + (trial % 9) as usize;
            let k: Vec<f64> = (0..n - 1).map(|i| 10f64.powf(6.0 * mix(i as u64 + 1))).collect();
            let ground = 10f64.powf(-20.0 + 21.0 * mix(99)) * k[0];
            let (pattern, a) = grounded_chain(&k, ground);
            let varying: Vec<usize> = (0..n).filter(|&i| mix(200 + i as u64) < 0.3).collect();
            if varying.is_empty() || 2 * varying.len() > n {
                continue;
            }
            let Some(bound) = certified_bound(&pattern, &a, &varying) else { continue };
            let exact = scaled_lambda_min(&pattern, &a);
            assert!(bound.is_nan() || bound <= exact, "trial {trial}: bound {bound:e} above λ_min {exact:e}");
            certified += usize::from(bound >= CERTIFY_MARGIN * 1e-12);
        }
        assert!(certified > 20, "only {certified} systems certified");
        // A floating chain (no ground) is never certified.
        let (pattern, a) = grounded_chain(&[1e3, 2e3, 5e3, 1e4], 0.0);
        if let Some(bound) = certified_bound(&pattern, &a, &[4]) {
            assert!(bound.is_nan() || bound < CERTIFY_MARGIN * 1e-12, "a mechanism certified: {bound:e}");
        }
    }
}
