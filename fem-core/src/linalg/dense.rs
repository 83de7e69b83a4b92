//! A small dense Cholesky factorization, for the Schur complement of a static condensation
//! (at most [`crate::MAX_CONDENSED_DOFS`] rows, factored at every solve of a sweep: plain loops
//! beat any library call at that size).

/// In-place Cholesky A = L Lᵀ of a dense n × n column-major matrix (lower triangle used; L
/// overwrites it). On a pivot that is not positive and finite, returns `Err(column)`.
pub(crate) fn dense_cholesky(a: &mut [f64], n: usize) -> Result<(), usize> {
    // Constant sizes for one to four two-DOF springs: each is unrolled without bounds checks,
    // with the same operations in the same order as the general loop.
    match n {
        2 => cholesky_fixed::<2>(a),
        4 => cholesky_fixed::<4>(a),
        6 => cholesky_fixed::<6>(a),
        8 => cholesky_fixed::<8>(a),
        _ => cholesky_kernel(a, n),
    }
}

fn cholesky_fixed<const N: usize>(a: &mut [f64]) -> Result<(), usize> {
    cholesky_kernel(a, N)
}

#[inline(always)]
fn cholesky_kernel(a: &mut [f64], n: usize) -> Result<(), usize> {
    let a = &mut a[..n * n];
    for j in 0..n {
        let mut d = a[j * n + j];
        for k in 0..j {
            d -= a[k * n + j] * a[k * n + j];
        }
        if !(d > 0.0 && d.is_finite()) {
            return Err(j);
        }
        let d = d.sqrt();
        a[j * n + j] = d;
        let inv = 1.0 / d;
        for i in j + 1..n {
            let mut sum = a[j * n + i];
            for k in 0..j {
                sum -= a[k * n + i] * a[k * n + j];
            }
            a[j * n + i] = sum * inv;
        }
    }
    Ok(())
}

/// Solves L Lᵀ x = b in place with the factor of [`dense_cholesky`].
pub(crate) fn dense_solve(l: &[f64], n: usize, x: &mut [f64]) {
    // As in `dense_cholesky`.
    match n {
        2 => solve_fixed::<2>(l, x),
        4 => solve_fixed::<4>(l, x),
        6 => solve_fixed::<6>(l, x),
        8 => solve_fixed::<8>(l, x),
        _ => solve_kernel(l, n, x),
    }
}

fn solve_fixed<const N: usize>(l: &[f64], x: &mut [f64]) {
    solve_kernel(l, N, x)
}

#[inline(always)]
fn solve_kernel(l: &[f64], n: usize, x: &mut [f64]) {
    let (l, x) = (&l[..n * n], &mut x[..n]);
    for j in 0..n {
        let mut sum = x[j];
        for k in 0..j {
            sum -= l[k * n + j] * x[k];
        }
        x[j] = sum / l[j * n + j];
    }
    for j in (0..n).rev() {
        let xj = x[j] / l[j * n + j];
        x[j] = xj;
        for k in 0..j {
            x[k] -= l[k * n + j] * xj;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The sizes unrolled for constant n factor and solve bit for bit as the general loop: the
    /// condensed sweep's results must not depend on how many springs vary.
    #[test]
    fn constant_sizes_give_the_general_loops_bits() {
        for n in 1..=9 {
            // A diagonally dominant SPD matrix with entries of mixed magnitude.
            let entry = |i: usize, j: usize| if i == j { 10.0 + i as f64 } else { 1.0 / (1.0 + (i + 2 * j) as f64) };
            let a: Vec<f64> = (0..n * n).map(|p| entry((p % n).max(p / n), (p % n).min(p / n))).collect();
            let (mut fixed, mut general) = (a.clone(), a.clone());
            dense_cholesky(&mut fixed, n).unwrap();
            cholesky_kernel(&mut general, n).unwrap();
            assert_eq!(
                fixed.iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
                general.iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
                "n = {n}"
            );
            let b: Vec<f64> = (0..n).map(|i| 1.0 / (3.0 + i as f64)).collect();
            let (mut x_fixed, mut x_general) = (b.clone(), b);
            dense_solve(&fixed, n, &mut x_fixed);
            solve_kernel(&general, n, &mut x_general);
            assert_eq!(
                x_fixed.iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
                x_general.iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
                "n = {n}"
            );
        }
    }

    #[test]
    fn dense_cholesky_solves() {
        // [[4, 2], [2, 3]] x = [2, 1] has x = [0.5, 0].
        let mut a = vec![4.0, 2.0, 2.0, 3.0];
        dense_cholesky(&mut a, 2).unwrap();
        let mut x = vec![2.0, 1.0];
        dense_solve(&a, 2, &mut x);
        assert!((x[0] - 0.5).abs() < 1e-15 && x[1].abs() < 1e-15);
        // [[1, 2], [2, 1]] is indefinite: the second pivot is 1 − 2² = −3.
        let mut indefinite = vec![1.0, 2.0, 2.0, 1.0];
        assert_eq!(dense_cholesky(&mut indefinite, 2), Err(1));
    }
}
