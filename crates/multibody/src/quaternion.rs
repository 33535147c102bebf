//! Unit quaternions, scalar first `[w, x, y, z]`, Hamilton product (tawe-model.md §1):
//! `a (x) b` corresponds to `R(a) R(b)`.

use crate::scalar::{re, Scalar};
use nalgebra::{ComplexField, Matrix3, Vector3};

/// A quaternion `[w, x, y, z]`.
pub type Quat<T> = [T; 4];

/// Hamilton product `a (x) b`.
pub fn qmul<T: Scalar>(a: &Quat<T>, b: &Quat<T>) -> Quat<T> {
    [
        a[0] * b[0] - a[1] * b[1] - a[2] * b[2] - a[3] * b[3],
        a[0] * b[1] + a[1] * b[0] + a[2] * b[3] - a[3] * b[2],
        a[0] * b[2] - a[1] * b[3] + a[2] * b[0] + a[3] * b[1],
        a[0] * b[3] + a[1] * b[2] - a[2] * b[1] + a[3] * b[0],
    ]
}

/// Conjugate `[w, -x, -y, -z]`.
pub fn qconj<T: Scalar>(a: &Quat<T>) -> Quat<T> {
    [a[0], -a[1], -a[2], -a[3]]
}

/// The pure quaternion `[0, v]`.
pub fn pure<T: Scalar>(v: &Vector3<T>) -> Quat<T> {
    [T::zero(), v.x, v.y, v.z]
}

/// Vector part `(x, y, z)`.
pub fn vec_part<T: Scalar>(a: &Quat<T>) -> Vector3<T> {
    Vector3::new(a[1], a[2], a[3])
}

/// The unit quaternion of a rotation matrix (Shepperd's method, branching on the value part),
/// with `w >= 0`.
pub fn from_rotation<T: Scalar>(r: &Matrix3<T>) -> Quat<T> {
    let quarter = |s: T| s * nalgebra::convert::<f64, T>(0.25);
    let two = nalgebra::convert::<f64, T>(2.0);
    let one = T::one();
    let trace = r[(0, 0)] + r[(1, 1)] + r[(2, 2)];
    let q = if re(trace) > 0.0 {
        let s = ComplexField::sqrt(trace + one) * two;
        [
            quarter(s),
            (r[(2, 1)] - r[(1, 2)]) / s,
            (r[(0, 2)] - r[(2, 0)]) / s,
            (r[(1, 0)] - r[(0, 1)]) / s,
        ]
    } else if re(r[(0, 0)]) > re(r[(1, 1)]) && re(r[(0, 0)]) > re(r[(2, 2)]) {
        let s = ComplexField::sqrt(one + r[(0, 0)] - r[(1, 1)] - r[(2, 2)]) * two;
        [
            (r[(2, 1)] - r[(1, 2)]) / s,
            quarter(s),
            (r[(0, 1)] + r[(1, 0)]) / s,
            (r[(0, 2)] + r[(2, 0)]) / s,
        ]
    } else if re(r[(1, 1)]) > re(r[(2, 2)]) {
        let s = ComplexField::sqrt(one + r[(1, 1)] - r[(0, 0)] - r[(2, 2)]) * two;
        [
            (r[(0, 2)] - r[(2, 0)]) / s,
            (r[(0, 1)] + r[(1, 0)]) / s,
            quarter(s),
            (r[(1, 2)] + r[(2, 1)]) / s,
        ]
    } else {
        let s = ComplexField::sqrt(one + r[(2, 2)] - r[(0, 0)] - r[(1, 1)]) * two;
        [
            (r[(1, 0)] - r[(0, 1)]) / s,
            (r[(0, 2)] + r[(2, 0)]) / s,
            (r[(1, 2)] + r[(2, 1)]) / s,
            quarter(s),
        ]
    };
    if re(q[0]) < 0.0 {
        [-q[0], -q[1], -q[2], -q[3]]
    } else {
        q
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rotation::{elementary, ypr, Axis};
    use approx::assert_relative_eq;

    fn to_rotation(q: &Quat<f64>) -> Matrix3<f64> {
        let [w, x, y, z] = *q;
        Matrix3::new(
            1.0 - 2.0 * (y * y + z * z),
            2.0 * (x * y - w * z),
            2.0 * (x * z + w * y),
            2.0 * (x * y + w * z),
            1.0 - 2.0 * (x * x + z * z),
            2.0 * (y * z - w * x),
            2.0 * (x * z - w * y),
            2.0 * (y * z + w * x),
            1.0 - 2.0 * (x * x + y * y),
        )
    }

    #[test]
    fn round_trips_through_every_branch() {
        // Rotations near identity and by large angles about each axis exercise all branches.
        for r in [
            ypr([0.1, -0.2, 0.3]),
            elementary(Axis::X, 3.0),
            elementary(Axis::Y, 3.0),
            elementary(Axis::Z, 3.0),
            ypr([2.5, 0.4, -2.9]),
        ] {
            let q = from_rotation(&r);
            assert!(q[0] >= 0.0);
            assert_relative_eq!(to_rotation(&q), r, epsilon = 1e-14);
        }
    }

    #[test]
    fn product_composes_rotations() {
        let (a, b) = (ypr([0.3, 0.2, -0.1]), ypr([-1.0, 0.5, 0.7]));
        let q = qmul(&from_rotation(&a), &from_rotation(&b));
        assert_relative_eq!(to_rotation(&q), a * b, epsilon = 1e-14);
        let e = qmul(&from_rotation(&a), &qconj(&from_rotation(&a)));
        assert_relative_eq!(e[0], 1.0, epsilon = 1e-15);
        assert_relative_eq!(vec_part(&e), Vector3::zeros(), epsilon = 1e-15);
        assert_eq!(pure(&Vector3::new(1.0, 2.0, 3.0)), [0.0, 1.0, 2.0, 3.0]);
    }
}
