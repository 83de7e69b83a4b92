//! Compensated (twice-the-working-precision) residuals and Rayleigh quotients.
//!
//! An ill-conditioned system is solved accurately by iterative refinement only if its residual
//! r = b − A x is computed more accurately than A x itself: for a finely meshed beam, the terms of
//! (A x)ᵢ are N³ times larger than their sum, so a residual in f64 is rounding noise. The same
//! holds for the energy yᵀA y of a soft mode. Both are computed here with the error-free
//! transformations TwoSum (Knuth) and TwoProduct (Dekker): each product
//! and each partial sum carries its exact rounding error, and the errors are summed alongside
//! (Ogita, Rump & Oishi, *Accurate sum and dot product*, SIAM J. Sci. Comput. 26, 2005,
//! algorithm Dot2; Dekker, *A floating-point technique for extending the available precision*,
//! Numer. Math. 18, 1971, for TwoProduct). The result is as accurate as if computed in twice the precision, then
//! rounded. These run only on the slow path of the mechanism check, never in a sweep's loop.

use crate::assembly::SparsePattern;

/// s + e = a + b exactly, s = fl(a + b) (Knuth's TwoSum, no branch).
#[inline]
fn two_sum(a: f64, b: f64) -> (f64, f64) {
    let s = a + b;
    let bb = s - a;
    (s, (a - (s - bb)) + (b - bb))
}

/// p + e = a · b exactly, p = fl(a · b): Dekker's TwoProduct with Veltkamp's splitting, which
/// needs no fused multiply-add (without the `fma` target feature, `f64::mul_add` is a library
/// call some ten times slower). The split overflows for |a| or |b| above ~1e300; those
/// products, and any that under- or overflow, fall back to `mul_add`, which is exact always.
#[inline]
fn two_prod(a: f64, b: f64) -> (f64, f64) {
    /// 2^27 + 1: splits a 53-bit significand into two halves of at most 26 bits.
    const SPLIT: f64 = 134_217_729.0;
    let p = a * b;
    let (ca, cb) = (SPLIT * a, SPLIT * b);
    let (ah, bh) = (ca - (ca - a), cb - (cb - b));
    let (al, bl) = (a - ah, b - bh);
    // The halves' products stay normal (no underflow) for |p| above ~1e-270.
    let safe = ca.abs() < 1e300 && cb.abs() < 1e300 && (p == 0.0 || p.abs() > 1e-270);
    if safe { (p, ((ah * bh - p) + ah * bl + al * bh) + al * bl) } else { (p, a.mul_add(b, -p)) }
}

/// r = b − A x for the symmetric matrix with values `a` on `pattern` (all entries stored), in
/// compensated arithmetic. `low` is scratch of length n (the running rounding errors per row).
pub(crate) fn residual_into(pattern: &SparsePattern, a: &[f64], x: &[f64], b: &[f64], r: &mut [f64], low: &mut [f64]) {
    r.copy_from_slice(b);
    low.fill(0.0);
    for (j, &xj) in x.iter().enumerate() {
        let (start, rows) = pattern.column_rows(j);
        for (&aij, &i) in a[start..start + rows.len()].iter().zip(rows) {
            let i = i as usize;
            let (p, pe) = two_prod(aij, xj);
            let (s, se) = two_sum(r[i], -p);
            r[i] = s;
            low[i] += se - pe;
        }
    }
    r.iter_mut().zip(low.iter()).for_each(|(ri, &li)| *ri += li);
}

/// The scaled Rayleigh quotient of a probe vector and the rounding noise it is compared with.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Rayleigh {
    /// ρ = yᵀA y / yᵀD y (D the diagonal of A), computed in compensated arithmetic.
    pub(crate) rho: f64,
    /// ν = ε √(Σᵢⱼ (aᵢⱼ yᵢ yⱼ)²) / yᵀD y: the spread of yᵀA y / yᵀD y when every stored entry
    /// carries an independent relative rounding error of up to ε, as assembly leaves it (the
    /// root-sum-square is the random-walk rule for independent roundings, Higham, *Accuracy and
    /// Stability of Numerical Algorithms*, 2nd ed., 2002, §2.8).
    pub(crate) noise: f64,
    /// The row of the largest entry of y.
    pub(crate) peak_row: usize,
}

/// ρ and ν of `y` (scaled in place to a largest entry of 1, which keeps the sums far from
/// overflow). ρ is NaN for a zero or non-finite y.
pub(crate) fn rayleigh(pattern: &SparsePattern, a: &[f64], y: &mut [f64]) -> Rayleigh {
    let peak_row = y.iter().enumerate().fold(0, |m, (i, v)| if v.abs() > y[m].abs() { i } else { m });
    let norm = y.get(peak_row).map_or(0.0, |v| v.abs());
    if !(norm.is_finite() && norm > 0.0) {
        return Rayleigh { rho: f64::NAN, noise: 0.0, peak_row };
    }
    y.iter_mut().for_each(|v| *v /= norm);
    let (mut hi, mut low, mut squares, mut weight) = (0.0_f64, 0.0_f64, 0.0_f64, 0.0_f64);
    for (j, &yj) in y.iter().enumerate() {
        let (start, rows) = pattern.column_rows(j);
        for (&aij, &i) in a[start..start + rows.len()].iter().zip(rows) {
            let yi = y[i as usize];
            let (t, te) = two_prod(aij, yj);
            let (p, pe) = two_prod(t, yi);
            let (s, se) = two_sum(hi, p);
            hi = s;
            low += se + pe + te * yi;
            squares += p * p;
            if i as usize == j {
                weight += p;
            }
        }
    }
    Rayleigh { rho: (hi + low) / weight, noise: f64::EPSILON * squares.sqrt() / weight, peak_row }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A chain of springs of stiffness `s` on n DOFs: 2s on the diagonal (s at the free ends when
    /// `free_ends`, else the ends are held by springs to ground) and −s beside it.
    fn chain(n: usize, s: f64, free_ends: bool) -> (SparsePattern, Vec<f64>) {
        let pattern = SparsePattern::from_entries(n, (1..n).flat_map(|i| [(i - 1, i), (i, i - 1)]));
        let mut a = vec![0.0; pattern.nnz()];
        for j in 0..n {
            for (i, p) in pattern.column(j) {
                let end = free_ends && (i == 0 || i == n - 1);
                a[p] = if i != j {
                    -s
                } else if end {
                    s
                } else {
                    2.0 * s
                };
            }
        }
        (pattern, a)
    }

    #[test]
    fn the_residual_is_exact_where_f64_cancels() {
        // x_i = (i+1)² is a parabola: (A x)_i = −s (x_{i−1} − 2x_i + x_{i+1}) = −2s inside,
        // exactly for the stored s = fl(0.1) (2s is an exact doubling), although each term is
        // ~1e7 times larger: in f64 the products alone would err by ~1e-9 relative. The
        // compensated sum is the correctly rounded exact value, 2s.
        let (n, s) = (3000, 0.1);
        let (pattern, a) = chain(n, s, false);
        let x: Vec<f64> = (0..n).map(|i| ((i + 1) * (i + 1)) as f64).collect();
        let (mut r, mut low) = (vec![0.0; n], vec![0.0; n]);
        residual_into(&pattern, &a, &x, &vec![0.0; n], &mut r, &mut low);
        for (i, &ri) in r.iter().enumerate().skip(1).take(n - 2) {
            assert_eq!(ri, 2.0 * s, "row {i}");
        }
    }

    #[test]
    fn the_rayleigh_quotient_resolves_energies_below_f64_rounding() {
        // A free chain and a linear field y_i = 1 + i·d, d = 2^-30 (exact dyadics): the energy
        // is Σ s (y_{i+1} − y_i)² ≈ (n − 1) s d² ≈ 9e-15 while the terms sum to ~4e4 in
        // magnitude, so an f64 sum of them is off by ~ε√n·0.2 ≈ 1e-14: all of it. The
        // compensated sum errs by ~ε² × 4e4, and yᵀDy (positive terms) by ~ε√n: 1e-9
        // relative is a loose bound that f64 misses by orders of magnitude.
        let (n, s, d) = (100_000, 0.1, 2f64.powi(-30));
        let (pattern, a) = chain(n, s, true);
        let y0: Vec<f64> = (0..n).map(|i| 1.0 + i as f64 * d).collect();
        let mut y = y0.clone();
        let r = rayleigh(&pattern, &a, &mut y);
        let peak = y0[n - 1];
        let scaled: Vec<f64> = y0.iter().map(|v| v / peak).collect();
        assert_eq!(y, scaled, "y is scaled to a largest entry of 1");
        assert_eq!(r.peak_row, n - 1);
        let weight: f64 = (0..n).map(|i| a[pattern.position(i, i).unwrap()] * scaled[i] * scaled[i]).sum();
        // Σ s (y_{i+1} − y_i)², the springs' energy: the differences of neighbours are exact
        // (Sterbenz), and the sum of positive terms errs by ~ε√n relative.
        let energy: f64 = scaled.windows(2).map(|w| s * (w[1] - w[0]).powi(2)).sum();
        assert!((r.rho / (energy / weight) - 1.0).abs() < 1e-9, "ρ = {} vs {}", r.rho, energy / weight);
        // ν by its definition.
        let mut squares = 0.0;
        for j in 0..n {
            for (i, p) in pattern.column(j) {
                squares += (a[p] * scaled[i] * scaled[j]).powi(2);
            }
        }
        let noise = f64::EPSILON * squares.sqrt() / weight;
        assert!((r.noise / noise - 1.0).abs() < 1e-9, "ν = {} vs {noise}", r.noise);
    }
}
