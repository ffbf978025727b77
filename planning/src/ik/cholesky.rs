//! In-place Cholesky solve for the small dense normal equations of the IK (no allocation).

/// Solves `A x = b` for a symmetric positive definite `n x n` matrix `a` (row-major, overwritten by its
/// Cholesky factor). `b` is overwritten by `x`. Returns false if `a` is not positive definite.
pub(crate) fn cholesky_solve_in_place(a: &mut [f64], b: &mut [f64], n: usize) -> bool {
    for j in 0..n {
        let mut d = a[j * n + j];
        for k in 0..j {
            d -= a[j * n + k] * a[j * n + k];
        }
        if d.is_nan() || d <= 0.0 || !d.is_finite() {
            return false;
        }
        let d = d.sqrt();
        a[j * n + j] = d;
        for i in j + 1..n {
            let mut s = a[i * n + j];
            for k in 0..j {
                s -= a[i * n + k] * a[j * n + k];
            }
            a[i * n + j] = s / d;
        }
    }
    // L y = b
    for i in 0..n {
        let mut s = b[i];
        for k in 0..i {
            s -= a[i * n + k] * b[k];
        }
        b[i] = s / a[i * n + i];
    }
    // Lᵀ x = y
    for i in (0..n).rev() {
        let mut s = b[i];
        for k in i + 1..n {
            s -= a[k * n + i] * b[k];
        }
        b[i] = s / a[i * n + i];
    }
    true
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn solves_spd_and_rejects_indefinite() {
        let mut a = vec![4.0, 2.0, 0.6, 2.0, 5.0, 1.0, 0.6, 1.0, 3.0];
        let orig = a.clone();
        let mut b = vec![1.0, -2.0, 0.5];
        let rhs = b.clone();
        assert!(cholesky_solve_in_place(&mut a, &mut b, 3));
        for i in 0..3 {
            let r: f64 = (0..3).map(|k| orig[i * 3 + k] * b[k]).sum();
            assert!((r - rhs[i]).abs() < 1e-12);
        }
        let mut a = vec![1.0, 2.0, 2.0, 1.0];
        assert!(!cholesky_solve_in_place(&mut a, &mut [1.0, 1.0], 2));
    }
}
