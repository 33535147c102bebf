//! Elementary rotations and the authors' yaw-pitch-roll convention.
//!
//! Rotation matrices map child coordinates to parent coordinates, `v_parent = R v_child`
//! (tawe-model.md §1). Angles in rad.

use crate::scalar::Scalar;
use nalgebra::{ComplexField, Matrix3, Vector3};

/// A coordinate axis of a frame: the axis of a revolute joint, or of a torque.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Axis {
    /// The frame's x axis.
    X,
    /// The frame's y axis.
    Y,
    /// The frame's z axis.
    Z,
}

impl Axis {
    /// The unit vector of this axis in the frame's own coordinates.
    pub fn unit<T: Scalar>(self) -> Vector3<T> {
        match self {
            Axis::X => Vector3::x(),
            Axis::Y => Vector3::y(),
            Axis::Z => Vector3::z(),
        }
    }

    /// Index of the axis (x = 0, y = 1, z = 2).
    pub fn index(self) -> usize {
        match self {
            Axis::X => 0,
            Axis::Y => 1,
            Axis::Z => 2,
        }
    }
}

/// Right-handed elementary rotation by `angle` \[rad\] about `axis`.
pub fn elementary<T: Scalar>(axis: Axis, angle: T) -> Matrix3<T> {
    let c = ComplexField::cos(angle);
    let s = ComplexField::sin(angle);
    let (o, z) = (T::one(), T::zero());
    match axis {
        Axis::X => Matrix3::new(o, z, z, z, c, -s, z, s, c),
        Axis::Y => Matrix3::new(c, z, s, z, o, z, -s, z, c),
        Axis::Z => Matrix3::new(c, -s, z, s, c, z, z, z, o),
    }
}

/// The authors' "YPR triple" `(roll, pitch, yaw)` = (x-, y-, z-angle) \[rad\] as a rotation
/// matrix: `E(a, b, g) = Rz(g) Ry(b) Rx(a)` (tawe-model.md §1).
pub fn ypr(triple: [f64; 3]) -> Matrix3<f64> {
    elementary(Axis::Z, triple[2]) * elementary(Axis::Y, triple[1]) * elementary(Axis::X, triple[0])
}

/// The skew-symmetric cross-product matrix `[v]x`, with `[v]x w = v x w`.
pub fn skew<T: Scalar>(v: &Vector3<T>) -> Matrix3<T> {
    let z = T::zero();
    Matrix3::new(z, -v.z, v.y, v.z, z, -v.x, -v.y, v.x, z)
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn elementary_rotations_are_right_handed() {
        let q = core::f64::consts::FRAC_PI_2;
        // Rz(90 deg) maps x to y, Rx maps y to z, Ry maps z to x.
        assert_relative_eq!(
            elementary(Axis::Z, q) * Vector3::x(),
            Vector3::y(),
            epsilon = 1e-15
        );
        assert_relative_eq!(
            elementary(Axis::X, q) * Vector3::y(),
            Vector3::z(),
            epsilon = 1e-15
        );
        assert_relative_eq!(
            elementary(Axis::Y, q) * Vector3::z(),
            Vector3::x(),
            epsilon = 1e-15
        );
    }

    #[test]
    fn ypr_matches_the_specified_numeric_rotation() {
        // E(rho_Dev) of tawe-model.md §4.2, to the 6 digits printed there.
        let r = ypr([-10f64.to_radians(), 15f64.to_radians(), 5f64.to_radians()]);
        let expected = Matrix3::new(
            0.962250, -0.130604, 0.238783, 0.084186, 0.977143, 0.195202, -0.258819, -0.167731,
            0.951251,
        );
        assert_relative_eq!(r, expected, epsilon = 1e-6);
    }

    #[test]
    fn skew_is_the_cross_product() {
        let a = Vector3::new(0.3, -1.2, 2.0);
        let b = Vector3::new(-0.7, 0.1, 0.4);
        assert_relative_eq!(skew(&a) * b, a.cross(&b), epsilon = 1e-15);
    }
}
