//! The double-double solve: factorization, refinement and mechanism check in ~32 digits, for
//! systems whose softest mode f64 cannot resolve.
//!
//! The same steps as the f64 slow path (see [`crate::linalg::mechanism`]), one precision up:
//! a profile UᵀDU factor in double-double ([`Skyline::factor_extended`]), one inverse-iteration
//! step y = A⁻¹ D^½ w from the fixed start w, iterative refinement of y and of the solution x
//! with double-double residuals, then ρ = yᵀAy / yᵀDy against the rounding noise and the
//! [`verdict`] of the f64 path. The noise now has two parts, because ρ is evaluated in the same
//! precision as the entries (the f64 path evaluates in twice its precision):
//!
//! ```text
//! ν = ε₂ (√(Σᵢⱼ tᵢⱼ²) + 4 (Σ |tᵢⱼ| + Σ |s|)) / yᵀDy,   tᵢⱼ = aᵢⱼ yᵢ yⱼ,  ε₂ = ε² = 4.9e-32,
//! ```
//!
//! the entries' rounding (the f64 rule's term, with ε₂ for ε) plus a first-order bound on the
//! evaluation error of the sum (each product and each addition to the running sum s errs by at
//! most a few ε₂ of its operands: Joldes, Muller & Popescu, *Tight and rigorous error bounds for
//! basic building blocks of double-word arithmetic*, ACM TOMS 44, 2017). A mechanism's ρ is
//! rounding of both kinds, so it stays below ν; a clamped cantilever of 10⁵ Hermite elements
//! has ρ = 5.3e-21 against ν = 7.9e-31 (measured).
//!
//! Refinement with double-double residuals stagnates at about the forward error (3e-15 for that
//! cantilever, 3e-11 at 10⁶ elements, growing like N⁴): the [`REFINED_TOLERANCE`] of 1e-10 then
//! refuses chains from about 2·10⁶ elements as too inaccurate, rather than returning a solution
//! whose error is not known to be small.

use crate::assembly::SparsePattern;
use crate::linalg::compensated::Rayleigh;
use crate::linalg::mechanism::{FactorError, MAX_REFINEMENT_STEPS, REFINED_TOLERANCE, start_direction, verdict};
use crate::linalg::skyline::Skyline;
use crate::precision::{DoubleDouble, EXTENDED_EPSILON};

/// Factors the double-double matrix `a` on `pattern` with the profile of `skyline`, checks it
/// and solves A x = b in place (`b` becomes x, refined). Errors as the f64 path's: a pivot that
/// is not positive or ρ ≤ ν is a mechanism; ρ within [`crate::ROUNDING_MARGIN`] of ν, or a
/// refinement that does not converge, is too inaccurate even in double-double.
pub(crate) fn factor_and_solve(
    skyline: &Skyline,
    pattern: &SparsePattern,
    a: &[DoubleDouble],
    b: &mut [DoubleDouble],
) -> Result<(), FactorError> {
    let n = pattern.n();
    if n == 0 {
        return Ok(());
    }
    let diagonal = pattern.diagonal_positions();
    if let Some(row) = diagonal.iter().position(|&p| !(a[p].0 > 0.0 && a[p].is_finite())) {
        return Err(FactorError::NotPositiveDefinite { row: Some(row) });
    }
    let mut u = Vec::new();
    skyline.factor_extended(a, &mut u).map_err(|row| FactorError::NotPositiveDefinite { row: Some(row) })?;
    let z: Vec<DoubleDouble> =
        diagonal.iter().enumerate().map(|(i, &p)| DoubleDouble::from(start_direction(i) * a[p].0.sqrt())).collect();
    let rhs = b.to_vec();
    let mut y = z.clone();
    skyline.solve_extended(&u, &mut y);
    skyline.solve_extended(&u, b);
    let (mut previous, mut converged) = (f64::INFINITY, false);
    let mut r = vec![DoubleDouble::ZERO; n];
    for _ in 0..MAX_REFINEMENT_STEPS {
        let mut change = 0.0_f64;
        for (v, target) in [(&mut y[..], &z[..]), (&mut *b, &rhs[..])] {
            residual_into(pattern, a, v, target, &mut r);
            skyline.solve_extended(&u, &mut r);
            let c = correct(v, &r);
            change = if c.is_nan() || change.is_nan() { f64::NAN } else { change.max(c) };
        }
        // Refinement with working-precision residuals stagnates at about the forward error
        // cond·ε₂; it has converged when that is below the f64 path's tolerance.
        let halved = change <= 0.5 * previous; // false for NaN
        if !halved || change <= 4.0 * EXTENDED_EPSILON {
            converged = change <= REFINED_TOLERANCE;
            break;
        }
        previous = change;
    }
    verdict(rayleigh(pattern, a, &mut y), converged)
}

/// r = b − A x in double-double, A symmetric with all entries stored on `pattern`.
fn residual_into(
    pattern: &SparsePattern,
    a: &[DoubleDouble],
    x: &[DoubleDouble],
    b: &[DoubleDouble],
    r: &mut [DoubleDouble],
) {
    r.copy_from_slice(b);
    for (j, &xj) in x.iter().enumerate() {
        let (start, rows) = pattern.column_rows(j);
        for (&aij, &i) in a[start..start + rows.len()].iter().zip(rows) {
            r[i as usize] -= aij * xj;
        }
    }
}

/// Adds the correction `d` to `v`; returns ‖d‖∞ / ‖v‖∞ (leading parts; 0 for a zero
/// correction, NaN if either is not finite).
fn correct(v: &mut [DoubleDouble], d: &[DoubleDouble]) -> f64 {
    let (mut dn, mut vn) = (0.0_f64, 0.0_f64);
    for (vi, &di) in v.iter_mut().zip(d) {
        *vi += di;
        dn = dn.max(di.0.abs());
        vn = vn.max(vi.0.abs());
    }
    if dn == 0.0 {
        0.0
    } else if dn.is_finite() && vn.is_finite() {
        dn / vn
    } else {
        f64::NAN
    }
}

/// ρ and ν (module documentation) of `y`, scaled in place to a largest entry of 1.
fn rayleigh(pattern: &SparsePattern, a: &[DoubleDouble], y: &mut [DoubleDouble]) -> Rayleigh {
    let peak_row = y.iter().enumerate().fold(0, |m, (i, v)| if v.0.abs() > y[m].0.abs() { i } else { m });
    let norm = y[peak_row].0.abs();
    if !(norm.is_finite() && norm > 0.0) {
        return Rayleigh { rho: f64::NAN, noise: 0.0, peak_row };
    }
    let inv = DoubleDouble::from(norm).recip();
    y.iter_mut().for_each(|v| *v *= inv);
    let (mut energy, mut weight) = (DoubleDouble::ZERO, DoubleDouble::ZERO);
    let (mut squares, mut magnitudes) = (0.0_f64, 0.0_f64);
    for (j, &yj) in y.iter().enumerate() {
        let (start, rows) = pattern.column_rows(j);
        for (&aij, &i) in a[start..start + rows.len()].iter().zip(rows) {
            let t = aij * yj * y[i as usize];
            energy += t;
            squares += t.0 * t.0;
            magnitudes += t.0.abs() + energy.0.abs();
            if i as usize == j {
                weight += t;
            }
        }
    }
    let rho = (energy / weight).0;
    let noise = EXTENDED_EPSILON * (squares.sqrt() + 4.0 * magnitudes) / weight.0;
    Rayleigh { rho, noise, peak_row }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A chain of n springs of stiffness `s` between n + 1 DOFs, DOF 0 held by a spring `ground`
    /// (0: the chain floats), in double-double.
    fn chain(n: usize, s: f64, ground: f64) -> (SparsePattern, Vec<DoubleDouble>) {
        let m = n + 1;
        let pattern = SparsePattern::from_entries(m, (1..m).flat_map(|i| [(i - 1, i), (i, i - 1)]));
        let mut a = vec![DoubleDouble::ZERO; pattern.nnz()];
        for i in 0..n {
            for (r, c, v) in [(i, i, s), (i + 1, i + 1, s), (i, i + 1, -s), (i + 1, i, -s)] {
                let p = pattern.position(r, c).unwrap();
                a[p] = a[p].add_accurate(DoubleDouble::from(v));
            }
        }
        let p = pattern.position(0, 0).unwrap();
        a[p] = a[p].add_accurate(DoubleDouble::from(ground));
        (pattern, a)
    }

    #[test]
    fn a_grounded_chain_is_solved_to_double_double_accuracy_and_a_floating_one_is_a_mechanism() {
        // A unit load at the free end of n springs s in series on a ground spring g: the end
        // moves 1/g + n/s. With g = 1e-12 s the scaled condition number is ~1e12 n² = 1e18,
        // beyond what f64 refinement resolves (~1e16), and the n/s part is 1e-9 of the total.
        // The forward error of double-double is ~cond × ε₂ normwise, much less in practice
        // (measured 4e-14 at g = 1e-20 s, cond ~1e26, so ~4e-22 here): 1e-19 leaves a margin
        // of 250 and is 1000 times below what an f64 result can even represent.
        let (n, s) = (1000, 0.1);
        let g = 1e-12 * s;
        let (pattern, a) = chain(n, s, g);
        let skyline = Skyline::try_new(&pattern, usize::MAX).unwrap();
        let mut b = vec![DoubleDouble::ZERO; n + 1];
        b[n] = DoubleDouble::from(1.0);
        factor_and_solve(&skyline, &pattern, &a, &mut b).unwrap();
        let exact = DoubleDouble::from(g).recip() + DoubleDouble::from(n as f64) / DoubleDouble::from(s);
        let error = ((b[n] - exact) / exact).0.abs();
        assert!(error < 1e-19, "relative error {error:e}");
        let (pattern, a) = chain(n, s, 0.0);
        let result = factor_and_solve(&skyline, &pattern, &a, &mut b);
        assert!(matches!(result, Err(FactorError::NotPositiveDefinite { .. })), "{result:?}");
    }
}
