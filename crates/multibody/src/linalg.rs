//! LU factorisation with partial pivoting for small square matrices of any const size.
//!
//! nalgebra's own `lu()` needs type-level dimension bounds (`DimMin`) that a generic
//! `const N: usize` cannot satisfy, so the reduced model uses this short, allocation-free
//! Gaussian elimination instead. Pivots are chosen on the value part of the scalar, so dual
//! numbers factor exactly like their values.

use crate::scalar::{re, Scalar};
use nalgebra::SMatrix;

/// `P A = L U` of an `N x N` matrix, stored compactly.
#[derive(Debug, Clone, Copy)]
pub struct SmallLu<T: Scalar, const N: usize> {
    lu: SMatrix<T, N, N>,
    perm: [usize; N],
}

impl<T: Scalar, const N: usize> SmallLu<T, N> {
    /// Factors `a`; `None` when a pivot is below `1e-13` times the largest entry (singular).
    pub fn new(a: &SMatrix<T, N, N>) -> Option<Self> {
        let mut lu = *a;
        let mut perm = [0usize; N];
        let scale = a.iter().map(|v| re(*v).abs()).fold(0.0, f64::max);
        if !(scale.is_finite() && scale > 0.0) {
            return None;
        }
        for (k, p) in perm.iter_mut().enumerate() {
            let (piv, mag) = (k..N)
                .map(|r| (r, re(lu[(r, k)]).abs()))
                .fold((k, -1.0), |best, c| if c.1 > best.1 { c } else { best });
            if mag <= 1e-13 * scale {
                return None;
            }
            *p = piv;
            if piv != k {
                lu.swap_rows(k, piv);
            }
            let d = lu[(k, k)];
            for r in k + 1..N {
                let l = lu[(r, k)] / d;
                lu[(r, k)] = l;
                for c in k + 1..N {
                    let u = lu[(k, c)];
                    lu[(r, c)] -= l * u;
                }
            }
        }
        Some(Self { lu, perm })
    }

    /// Solves `A X = B` for `K` right-hand sides.
    pub fn solve<const K: usize>(&self, b: &SMatrix<T, N, K>) -> SMatrix<T, N, K> {
        let mut x = *b;
        for (k, &p) in self.perm.iter().enumerate() {
            if p != k {
                x.swap_rows(k, p);
            }
        }
        for c in 0..K {
            for r in 0..N {
                let mut s = x[(r, c)];
                for k in 0..r {
                    s -= self.lu[(r, k)] * x[(k, c)];
                }
                x[(r, c)] = s;
            }
            for r in (0..N).rev() {
                let mut s = x[(r, c)];
                for k in r + 1..N {
                    s -= self.lu[(r, k)] * x[(k, c)];
                }
                x[(r, c)] = s / self.lu[(r, r)];
            }
        }
        x
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use nalgebra::{Matrix3, Matrix3x2};
    use proptest::prelude::*;

    #[test]
    fn singular_matrix_is_rejected() {
        let a = Matrix3::new(1.0, 2.0, 3.0, 2.0, 4.0, 6.0, 0.0, 1.0, 1.0);
        assert!(SmallLu::new(&a).is_none());
        assert!(SmallLu::new(&Matrix3::<f64>::zeros()).is_none());
    }

    proptest! {
        #![proptest_config(ProptestConfig { cases: 64, rng_seed: proptest::test_runner::RngSeed::Fixed(7), failure_persistence: None, ..Default::default() })]

        #[test]
        fn solves_well_conditioned_systems(v in proptest::collection::vec(-1.0f64..1.0, 15)) {
            let a = Matrix3::from_iterator(v[..9].iter().copied()) + Matrix3::identity() * 4.0;
            let b = Matrix3x2::from_iterator(v[9..].iter().copied());
            let x = SmallLu::new(&a).unwrap().solve(&b);
            assert_relative_eq!(a * x, b, epsilon = 1e-12);
        }
    }
}
