//! Allocation-free dense kernels on column-major matrices: Cholesky factorisation and solves.
//! (nalgebra's `cholesky()` consumes and returns new matrices; the solver needs in-place
//! kernels on preallocated storage.)

use nalgebra::{DMatrix, DVector};

/// In-place Cholesky `A = L L^T` of the leading `n x n` block; the lower triangle holds `L`.
/// `reg` is added to the diagonal. A pivot that cancels to (almost) zero — below `1e-15` of
/// its diagonal entry, as happens to an interior-point system near the solution — is replaced
/// by that threshold (static pivot regularisation); a clearly negative pivot (the matrix is not
/// positive semi-definite) or a non-finite one returns `false`.
pub fn cholesky(a: &mut DMatrix<f64>, n: usize, reg: f64) -> bool {
    for j in 0..n {
        let diag = a[(j, j)] + reg;
        let mut d = diag;
        for k in 0..j {
            d -= a[(j, k)] * a[(j, k)];
        }
        let floor = 1e-15 * diag.abs().max(1e-300);
        if !d.is_finite() || d < -1e-8 * diag.abs().max(1.0) {
            return false;
        }
        if d < floor {
            d = floor;
        }
        let l = libm::sqrt(d);
        a[(j, j)] = l;
        for i in j + 1..n {
            let mut s = a[(i, j)];
            for k in 0..j {
                s -= a[(i, k)] * a[(j, k)];
            }
            a[(i, j)] = s / l;
        }
    }
    true
}

/// Solves `L L^T x = b` in place for a vector (first `n` entries).
pub fn chol_solve_vec(l: &DMatrix<f64>, n: usize, b: &mut DVector<f64>) {
    for i in 0..n {
        let mut s = b[i];
        for k in 0..i {
            s -= l[(i, k)] * b[k];
        }
        b[i] = s / l[(i, i)];
    }
    for i in (0..n).rev() {
        let mut s = b[i];
        for k in i + 1..n {
            s -= l[(k, i)] * b[k];
        }
        b[i] = s / l[(i, i)];
    }
}

/// `y += A x` on slices (`A` column-major, `y.len()` rows, `x.len()` columns). Hand-written:
/// at these sizes nalgebra's view and dispatch overhead dominates the arithmetic.
#[inline]
pub fn gemv_acc(y: &mut [f64], a: &DMatrix<f64>, x: &[f64]) {
    let m = y.len();
    let data = a.as_slice();
    for (j, &xj) in x.iter().enumerate() {
        let col = &data[j * m..(j + 1) * m];
        for (yi, &aij) in y.iter_mut().zip(col) {
            *yi += aij * xj;
        }
    }
}

/// `y += A^T x` on slices (`A` has `x.len()` rows and `y.len()` columns, column-major).
#[inline]
pub fn gemv_t_acc(y: &mut [f64], a: &DMatrix<f64>, x: &[f64]) {
    let m = x.len();
    let data = a.as_slice();
    for (j, yj) in y.iter_mut().enumerate() {
        let col = &data[j * m..(j + 1) * m];
        *yj += col.iter().zip(x).map(|(a, b)| a * b).sum::<f64>();
    }
}

/// `c = a b` (nalgebra's own `gemm` packs through a heap buffer for `f64`).
pub fn mul_into(c: &mut DMatrix<f64>, a: &DMatrix<f64>, b: &DMatrix<f64>) {
    let m = a.nrows();
    let (ad, bd) = (a.as_slice(), b.as_slice());
    let kdim = a.ncols();
    for (cj, bj) in c
        .as_mut_slice()
        .chunks_exact_mut(m)
        .zip(bd.chunks_exact(kdim))
    {
        cj.fill(0.0);
        for (ak, &bkj) in ad.chunks_exact(m).zip(bj) {
            for (ci, &aik) in cj.iter_mut().zip(ak) {
                *ci += aik * bkj;
            }
        }
    }
}

/// `c[r0 + i, c0 + j] += (a^T b)[i, j]`.
pub fn add_atb(c: &mut DMatrix<f64>, r0: usize, c0: usize, a: &DMatrix<f64>, b: &DMatrix<f64>) {
    let k = a.nrows();
    let ldc = c.nrows();
    let cd = c.as_mut_slice();
    for (j, bj) in b.as_slice().chunks_exact(k).enumerate() {
        let col = &mut cd[(c0 + j) * ldc + r0..];
        for (ci, ai) in col.iter_mut().zip(a.as_slice().chunks_exact(k)) {
            *ci += ai.iter().zip(bj).map(|(x, y)| x * y).sum::<f64>();
        }
    }
}

/// Solves `L^T X = B` in place (back substitution), `B` is `n x m`.
pub fn lt_solve_mat(l: &DMatrix<f64>, n: usize, b: &mut DMatrix<f64>) {
    for c in 0..b.ncols() {
        for i in (0..n).rev() {
            let mut s = b[(i, c)];
            for k in i + 1..n {
                s -= l[(k, i)] * b[(k, c)];
            }
            b[(i, c)] = s / l[(i, i)];
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn factor_and_solve() {
        let a = DMatrix::from_row_slice(3, 3, &[4.0, 1.0, 0.5, 1.0, 3.0, 0.2, 0.5, 0.2, 2.0]);
        let mut l = a.clone();
        assert!(cholesky(&mut l, 3, 0.0));
        let mut b = DVector::from_vec(alloc::vec![1.0, -2.0, 0.5]);
        let rhs = b.clone();
        chol_solve_vec(&l, 3, &mut b);
        assert!((&a * &b - rhs).amax() < 1e-14);
        // L^T X = M by back substitution.
        let mut m = DMatrix::from_row_slice(3, 2, &[1.0, 0.0, 0.0, 1.0, 2.0, 3.0]);
        let m0 = m.clone();
        lt_solve_mat(&l, 3, &mut m);
        assert!((l.lower_triangle().transpose() * &m - m0).amax() < 1e-14);
        let (x, y) = (
            DMatrix::from_fn(3, 2, |i, j| (i + 2 * j) as f64),
            DMatrix::from_fn(2, 4, |i, j| (i * j) as f64 - 1.0),
        );
        let mut c = DMatrix::zeros(3, 4);
        mul_into(&mut c, &x, &y);
        assert!((&c - &x * &y).amax() < 1e-14);
        let mut d = DMatrix::from_element(5, 6, 1.0);
        add_atb(&mut d, 1, 2, &x, &x);
        assert!((d.view((1, 2), (2, 2)) - (x.transpose() * &x).add_scalar(1.0)).amax() < 1e-14);
        let mut bad = DMatrix::from_row_slice(2, 2, &[1.0, 2.0, 2.0, 1.0]);
        assert!(!cholesky(&mut bad, 2, 0.0));
        // A singular PSD matrix is factored with a regularised pivot.
        let mut singular = DMatrix::from_row_slice(2, 2, &[1.0, 1.0, 1.0, 1.0]);
        assert!(cholesky(&mut singular, 2, 0.0));
        assert!(singular[(1, 1)] > 0.0);
    }
}
