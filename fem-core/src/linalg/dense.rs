//! A small dense Cholesky factorization, for the Schur complement of a static condensation
//! (at most [`crate::MAX_CONDENSED_DOFS`] rows, factored at every solve of a sweep: plain loops
//! beat any library call at that size).

/// In-place Cholesky A = L Lᵀ of a dense n × n column-major matrix (lower triangle used; L
/// overwrites it). On a pivot that is not positive and finite, returns `Err(column)`.
pub(crate) fn dense_cholesky(a: &mut [f64], n: usize) -> Result<(), usize> {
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
