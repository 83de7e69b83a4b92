//! The mechanism check: whether a Cholesky-type factor can be trusted, and if not, why.
//!
//! After each factorization one step of inverse iteration is taken from a fixed pseudo-random
//! start, y = A⁻¹ D^½ w (D the diagonal of A), and the Jacobi-scaled Rayleigh quotient
//! ρ = yᵀA y / yᵀD y is formed with the *given* matrix. ρ is never below the smallest eigenvalue
//! of D^-½ A D^-½; for a singular A the factor's near-zero pivot amplifies the null direction
//! over every real mode, so y is that direction and ρ falls to the level of rounding.
//!
//! # The rule
//!
//! An absolute bound on ρ cannot work: ρ of a well-posed clamped Hermite-beam cantilever of N
//! elements is ≈ 0.5 N⁻⁴ (5e-13 at N = 1000, 5e-17 at 1e4), while the rounding that leaves a true
//! mechanism with a spurious energy is set by the matrix entries. So ρ is compared with the
//! rounding noise of that same energy,
//!
//! ```text
//! ν = ε √(Σᵢⱼ (aᵢⱼ yᵢ yⱼ)²) / yᵀD y,      ε = 2.2e-16,
//! ```
//!
//! the spread that independent relative roundings of up to ε in the stored entries give ρ (the
//! root-sum-square, not the sum, by the random-walk rule for independent roundings). It scales
//! with the problem: ~ε/√n for a chain of n DOFs, and not at all with the matrix's units.
//! Measured on chains of beams and springs (n = 10 … 2e5, random stiffnesses), a mechanism whose
//! energy is only rounding has ρ/ν below 0.6, and the cantilever has ρ/ν ≈ 12 at N = 1e4.
//!
//! 1. ρ in f64 at least [`MIN_SCALED_EIGENVALUE`] (and above the f64 evaluation noise of ρ): the
//!    factor is accepted as it is, at no extra cost. The sweeps are here (the shipped 20-DOF
//!    beam-and-spring model has ρ ≈ 2e-6).
//! 2. Otherwise the solve (and y) are improved by iterative refinement with compensated
//!    residuals, and ρ and ν are recomputed in compensated arithmetic. Then:
//!    - ρ ≤ ν: the softest mode's energy is within rounding of zero: a mechanism
//!      ([`FactorError::NotPositiveDefinite`]);
//!    - ρ > [`ROUNDING_MARGIN`]·ν and the refinement converged: accepted, refined solution;
//!    - otherwise the factorization cannot resolve the softest mode: [`FactorError::Inaccurate`].
//!
//! A refined solution is exact for the *stored* matrix; how well that matrix represents the
//! model is another matter: rounding of its entries alone moves the softest mode's response by
//! a relative ~ν/ρ (measured: 2e-6 for a non-uniform 1000-element cantilever, 3e-2 at 1e4).
//!
//! # Limits
//!
//! From about 1.5·10⁴ Hermite elements in a chain (n ≈ 3·10⁴ DOFs), a beam's factor is so
//! inaccurate (at 3·10⁴ its forward error is O(1)) that refinement no longer converges and one
//! inverse-iteration step no longer resolves the softest mode; from ~10⁵ the ρ of a fine
//! cantilever (5e-21) lies below ν, among the energies that rounding gives a mechanism, so no
//! test on the assembled f64 matrix can tell the two apart. Such systems are refused, as
//! [`FactorError::Inaccurate`] or, for some meshes, as a mechanism; they need the stiffness
//! matrix itself in more than f64 precision (for a non-uniform mesh of 10⁴ elements the rounding
//! of the assembled entries alone already moves the tip deflection by 3e-2). The double-double
//! path ([`crate::linalg::extended`]) is that: the same check one precision up, which the static
//! solver takes on [`FactorError::Inaccurate`] and, to confirm it, on a mechanism (not on
//! extreme stiffness ratios, which stay refused as they are).

use faer::Side;

use crate::assembly::SparsePattern;
use crate::linalg::compensated::Rayleigh;

/// Scaled Rayleigh quotient (computed in f64) from which a factorization is accepted at once,
/// without refinement. 1e-12 is 4500 ε: far above the rounding noise ν of any pattern with fewer
/// than ~1000 entries per column, and above the f64 evaluation noise of ρ up to millions of
/// DOFs (for larger systems the bound rises as 16·m·√n·ε, m the longest column). Below it, the
/// slow path of the module documentation decides.
pub const MIN_SCALED_EIGENVALUE: f64 = 1e-12;

/// How many times ρ must exceed the rounding noise ν for a refined factorization to be
/// accepted. The energy rounding gives a mechanism stayed below 0.6 ν in all measured cases
/// (before refinement, which only lowers it); 4 leaves a margin for the tail of that spread,
/// and a clamped 10⁴-element cantilever (ρ/ν ≈ 12) clears it.
pub const ROUNDING_MARGIN: f64 = 4.0;

/// Largest system whose mechanism is found by a dense eigen-decomposition (O(n³)); above it, the
/// error names the DOF at which the factorization broke down or that moves most in the probe.
pub const DENSE_DIAGNOSIS_LIMIT: usize = 2000;

/// Coupled DOFs of the same kind whose diagonal stiffnesses differ by more than the reciprocal
/// of this are reported as an extreme stiffness ratio when a factorization fails next to them:
/// an element joining them has a share of about this ratio in the stiff diagonal, and below ~ε
/// that share is lost in its rounding. 512 ε (1.1e-13) allows for several elements per entry
/// and for partial loss.
pub const STIFFNESS_RATIO_LIMIT: f64 = 512.0 * f64::EPSILON;

/// Most refinement steps on the slow path. Refinement stops earlier when the correction no
/// longer halves (stagnation at rounding level, or no convergence).
pub(crate) const MAX_REFINEMENT_STEPS: usize = 30;

/// Relative size (∞-norm) of the last correction below which a refinement has converged:
/// iterative refinement with compensated residuals stagnates at a few ε; 1e-10 accepts that
/// and refuses a refinement that is still moving the solution at the 1e-10 level.
pub(crate) const REFINED_TOLERANCE: f64 = 1e-10;

/// Why a factorization was not accepted.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum FactorError {
    /// A pivot was not positive, or the energy of the softest mode found is within rounding of
    /// zero (ρ ≤ ν, see the module documentation): a mechanism. `row` is the system row (in the
    /// caller's numbering) at which the pivot failed, or that moves most in the softest mode,
    /// if known.
    NotPositiveDefinite {
        /// The row of the failing pivot or of the probe's largest entry.
        row: Option<usize>,
    },
    /// The factorization completed, but it is too inaccurate to resolve the softest mode:
    /// iterative refinement does not converge, or ρ is within [`ROUNDING_MARGIN`] of the
    /// rounding noise. The system is singular or too ill-conditioned for f64.
    Inaccurate {
        /// The row that moves most in the probe.
        row: Option<usize>,
        /// The estimated condition number 1/ρ of the Jacobi-scaled matrix (a lower bound).
        condition: f64,
    },
}

impl FactorError {
    /// The row the error names, if any.
    pub fn row(&self) -> Option<usize> {
        match *self {
            FactorError::NotPositiveDefinite { row } | FactorError::Inaccurate { row, .. } => row,
        }
    }
}

/// Entry `i` of the fixed start direction of the inverse-iteration check, in [-1, 1): a
/// pseudo-random sequence with no structure a mode could be orthogonal to.
pub(crate) fn start_direction(i: usize) -> f64 {
    ((i as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15) >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
}

/// The Rayleigh quotient ρ = yᵀAy / yᵀDy in f64 (the fast path) of the matrix with values `a`
/// on `pattern` (D its diagonal, at value positions `diagonal`), with the row of y's largest
/// entry and the factor y was scaled by (to a largest entry of 1, which keeps yᵀAy far from
/// overflow and underflow). ρ is NaN for a zero or non-finite y.
pub(crate) fn scaled_rayleigh_quotient(
    pattern: &SparsePattern,
    diagonal: &[usize],
    a: &[f64],
    y: &mut [f64],
) -> (f64, usize, f64) {
    let (mut norm, mut peak_row) = (0.0_f64, 0);
    for (i, v) in y.iter().enumerate() {
        if v.abs() > norm {
            (norm, peak_row) = (v.abs(), i);
        }
    }
    if !(norm.is_finite() && norm > 0.0) {
        return (f64::NAN, 0, 1.0);
    }
    let inv = 1.0 / norm;
    y.iter_mut().for_each(|v| *v *= inv);
    let energy = pattern.quadratic_form(a, y);
    let weight: f64 = y.iter().zip(diagonal).map(|(v, &p)| a[p] * v * v).sum();
    (energy / weight, peak_row, inv)
}

/// The f64 Rayleigh quotient above which a factorization on `pattern` is accepted at once:
/// [`MIN_SCALED_EIGENVALUE`], or 16·m·√n·ε if larger (m the longest column): ν ≤ m ε, and the
/// f64 evaluation of ρ errs by ~m √n ε, so above this bound ρ exceeds both many times.
pub(crate) fn accept_threshold(pattern: &SparsePattern) -> f64 {
    let n = pattern.n();
    let longest = (0..n).map(|j| pattern.column_rows(j).1.len()).max().unwrap_or(0);
    accept_threshold_for(longest, n)
}

/// [`accept_threshold`] for a pattern of `n` rows whose longest column stores at most `longest`
/// rows (an upper bound gives a higher threshold: safe, refining more often).
pub(crate) fn accept_threshold_for(longest: usize, n: usize) -> f64 {
    MIN_SCALED_EIGENVALUE.max(16.0 * longest as f64 * (n as f64).sqrt() * f64::EPSILON)
}

/// The slow path's decision from the compensated ρ and ν of the (refined) probe and whether
/// the refinement converged.
pub(crate) fn verdict(r: Rayleigh, converged: bool) -> Result<(), FactorError> {
    let row = Some(r.peak_row);
    if r.rho.is_nan() || r.rho <= r.noise {
        // Negative, or within rounding of zero.
        Err(FactorError::NotPositiveDefinite { row })
    } else if r.rho > ROUNDING_MARGIN * r.noise && converged {
        Ok(())
    } else {
        Err(FactorError::Inaccurate { row, condition: 1.0 / r.rho })
    }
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

/// Stiffness ratios too extreme for f64 at or next to `rows` of the matrix with values `a` on
/// `pattern`: pairs of DOFs that are coupled (a nonzero entry) and `comparable` (e.g. of the
/// same kind, so that their diagonals have the same unit) whose diagonals differ by more than
/// 1/[`STIFFNESS_RATIO_LIMIT`]. An element joining two such DOFs puts about the same stiffness
/// on both diagonals, so at the stiff one its share is below the limit: lost in rounding.
/// Diagonals are sums of positive contributions, so unlike couplings (which can cancel to
/// rounding residue) they do not mislead. Returns the smallest ratio (soft over stiff
/// diagonal) and the stiff DOFs, the most extreme first; `None` if there is none.
pub(crate) fn extreme_stiffness_ratios(
    pattern: &SparsePattern,
    a: &[f64],
    rows: &[usize],
    comparable: impl Fn(usize, usize) -> bool,
) -> Option<(f64, Vec<usize>)> {
    let n = pattern.n();
    let diag: Vec<f64> = (0..n).map(|j| a[pattern.position(j, j).expect("diagonal stored")]).collect();
    let mut near = vec![false; n];
    for &r in rows {
        pattern.column(r).for_each(|(i, _)| near[i] = true);
    }
    let mut found: Vec<(f64, usize)> = Vec::new();
    for j in (0..n).filter(|&j| near[j]) {
        for (i, _) in pattern.column(j).filter(|&(i, p)| i != j && a[p] != 0.0 && comparable(i, j)) {
            let (soft, stiff) = if diag[i] <= diag[j] { (i, j) } else { (j, i) };
            let ratio = diag[soft] / diag[stiff];
            if ratio > 0.0 && ratio < STIFFNESS_RATIO_LIMIT {
                found.push((ratio, stiff));
            }
        }
    }
    found.sort_by(|x, y| x.0.total_cmp(&y.0));
    let smallest = found.first()?.0;
    let mut listed = vec![false; n];
    let stiff = found.iter().map(|&(_, r)| r).filter(|&r| !std::mem::replace(&mut listed[r], true));
    Some((smallest, stiff.collect()))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Springs ground–k₁–0–k₂–1–k₃–2 (ground eliminated): diagonals k₁ + k₂, k₂ + k₃, k₃.
    fn chain(k: [f64; 3]) -> (SparsePattern, Vec<f64>) {
        let pattern = SparsePattern::from_entries(3, [(0, 1), (1, 0), (1, 2), (2, 1)]);
        let mut a = vec![0.0; pattern.nnz()];
        let entries = [(0, 0, k[0] + k[1]), (1, 1, k[1] + k[2]), (2, 2, k[2]), (0, 1, -k[1]), (1, 2, -k[2])];
        for (i, j, v) in entries {
            a[pattern.position(i, j).unwrap()] = v;
            a[pattern.position(j, i).unwrap()] = v;
        }
        (pattern, a)
    }

    #[test]
    fn extreme_stiffness_ratios_name_the_stiff_dof() {
        // k₁ = 1e35 on DOF 0 absorbs k₂ = 1e5: DOF 0's diagonal is fl(1e35 + 1e5) = 1e35, its
        // neighbour's 1e5 + 3e5, so the ratio is 4e5 / 1e35 (both exact in f64 to a few ulps).
        let (pattern, a) = chain([1e35, 1e5, 3e5]);
        let (ratio, stiff) = extreme_stiffness_ratios(&pattern, &a, &[2], |_, _| true).unwrap();
        assert_eq!(stiff, [0]);
        assert!((ratio / (4e5 / 1e35) - 1.0).abs() < 1e-15, "{ratio}");
        // Not comparable (as DOFs of different kinds would be): nothing to report.
        assert_eq!(extreme_stiffness_ratios(&pattern, &a, &[2], |_, _| false), None);
        // Stiffnesses 1e12 apart are within what f64 resolves.
        let (pattern, a) = chain([1e17, 1e5, 3e5]);
        assert_eq!(extreme_stiffness_ratios(&pattern, &a, &[0, 1, 2], |_, _| true), None);
        // A spring of zero stiffness couples nothing.
        let (pattern, a) = chain([1e35, 0.0, 3e5]);
        assert_eq!(extreme_stiffness_ratios(&pattern, &a, &[0, 1, 2], |_, _| true), None);
    }

    #[test]
    fn the_verdict_follows_the_documented_zones() {
        let r = |rho: f64| Rayleigh { rho, noise: 1e-18, peak_row: 7 };
        let mechanism = Err(FactorError::NotPositiveDefinite { row: Some(7) });
        for rho in [f64::NAN, -1e-17, 0.0, 1e-18] {
            assert_eq!(verdict(r(rho), true), mechanism, "ρ = {rho}");
        }
        // Between ν and 4ν, or not converged: too inaccurate to tell.
        let inaccurate = |rho: f64| Err(FactorError::Inaccurate { row: Some(7), condition: 1.0 / rho });
        assert_eq!(verdict(r(3e-18), true), inaccurate(3e-18));
        assert_eq!(verdict(r(1e-10), false), inaccurate(1e-10));
        assert_eq!(verdict(r(4.1e-18), true), Ok(()));
    }
}
