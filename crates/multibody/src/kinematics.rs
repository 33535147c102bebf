//! Forward kinematics: world poses, angular velocities and velocity-product accelerations of
//! every frame, and frame Jacobians (tawe-model.md §1).
//!
//! For child C of P with `r = R_P t` and world joint axis `z = R_P R0 e_axis`:
//! `w_C = w_P + z qd`, `alpha_b,C = alpha_b,P + w_P x (z qd)`,
//! `a_b,C = a_b,P + alpha_b,P x r + w_P x (w_P x r)`, where `a_b = dJv/dt qd` and
//! `alpha_b = dJw/dt qd` are the velocity-product accelerations [m/s^2, rad/s^2].

use crate::rotation::Axis;
use crate::scalar::{cst, Scalar};
use crate::tree::Tree;
use nalgebra::ComplexField;
use nalgebra::{Matrix3, SMatrix, SVector, Vector3};

/// World-frame kinematic quantities of one frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FrameState<T: Scalar> {
    /// Rotation of the frame in world coordinates (`v_world = R v_frame`).
    pub rotation: Matrix3<T>,
    /// World position of the origin \[m\].
    pub origin: Vector3<T>,
    /// `R_P t`: the offset of the origin from the parent's origin, in world coordinates \[m\].
    pub offset: Vector3<T>,
    /// World direction of the joint axis (zero for a fixed frame).
    pub axis: Vector3<T>,
    /// Angular velocity [rad/s].
    pub omega: Vector3<T>,
    /// Velocity-product linear acceleration `dJv/dt qd` of the origin [m/s^2].
    pub acc_bias: Vector3<T>,
    /// Velocity-product angular acceleration `dJw/dt qd` [rad/s^2].
    pub alpha_bias: Vector3<T>,
}

impl<T: Scalar> FrameState<T> {
    fn rest() -> Self {
        Self {
            rotation: Matrix3::identity(),
            origin: Vector3::zeros(),
            offset: Vector3::zeros(),
            axis: Vector3::zeros(),
            omega: Vector3::zeros(),
            acc_bias: Vector3::zeros(),
            alpha_bias: Vector3::zeros(),
        }
    }
}

/// Scratch of the kinematics of a tree at one state (the "Data" of the Model/Data split).
/// Fixed-size: computing it allocates nothing.
#[derive(Debug, Clone, Copy)]
pub struct Kinematics<T: Scalar, const NF: usize> {
    frames: [FrameState<T>; NF],
}

impl<T: Scalar, const NF: usize> Kinematics<T, NF> {
    /// All frames at rest at the world origin: the placeholder handed to constraints that
    /// declare they do not read kinematics.
    pub fn at_rest() -> Self {
        Self {
            frames: [FrameState::rest(); NF],
        }
    }

    /// The state of frame `index`.
    ///
    /// # Panics
    /// If `index` is not a frame of the tree this was computed for.
    pub fn frame(&self, index: usize) -> &FrameState<T> {
        &self.frames[index]
    }

    /// Number of frames.
    pub fn len(&self) -> usize {
        NF
    }

    /// `true` for a tree with no frame (never: WORLD always exists).
    pub fn is_empty(&self) -> bool {
        NF == 0
    }
}

impl<const NQ: usize, const NF: usize> Tree<NQ, NF> {
    /// Positions and rotations at `q` \[rad\]; velocities zero.
    pub fn positions<T: Scalar>(&self, q: &SVector<T, NQ>) -> Kinematics<T, NF> {
        let mut kin = Kinematics::at_rest();
        self.update_positions(&mut kin, q);
        kin
    }

    /// Overwrites the positions and rotations of `kin` with those at `q` \[rad\] (velocities
    /// are left as they were: call [`Tree::velocities`] next).
    pub fn update_positions<T: Scalar>(&self, kin: &mut Kinematics<T, NF>, q: &SVector<T, NQ>) {
        for (k, f) in self.frames.iter().enumerate().skip(1) {
            let (rp, op) = (kin.frames[f.parent].rotation, kin.frames[f.parent].origin);
            let (plain_rotation, plain_translation) = self.plain[k];
            let base = if plain_rotation {
                rp
            } else {
                mul_const(&rp, &f.rotation)
            };
            let offset = if plain_translation {
                Vector3::zeros()
            } else {
                Vector3::from_fn(|i, _| {
                    rp[(i, 0)] * f.translation.x
                        + rp[(i, 1)] * f.translation.y
                        + rp[(i, 2)] * f.translation.z
                })
            };
            let state = &mut kin.frames[k];
            state.offset = offset;
            state.origin = op + offset;
            match f.joint {
                Some(j) => {
                    let angle = q[j.coordinate] + cst::<T>(j.offset);
                    state.axis = base.column(j.axis.index()).into_owned();
                    state.rotation = rotate_about(&base, j.axis, angle);
                }
                None => state.rotation = base,
            }
        }
    }

    /// Adds angular velocities and velocity-product accelerations for `qd` [rad/s] to
    /// kinematics computed by [`Tree::positions`]. Marker frames keep zero velocities.
    pub fn velocities<T: Scalar>(&self, kin: &mut Kinematics<T, NF>, qd: &SVector<T, NQ>) {
        for (k, f) in self.frames.iter().enumerate().skip(1) {
            if f.marker {
                continue;
            }
            let p = &kin.frames[f.parent];
            let (w_p, a_p, al_p) = (p.omega, p.acc_bias, p.alpha_bias);
            let state = &mut kin.frames[k];
            state.acc_bias = if self.plain[k].1 {
                a_p
            } else {
                let r = state.offset;
                a_p + al_p.cross(&r) + w_p.cross(&w_p.cross(&r))
            };
            match f.joint {
                Some(j) => {
                    let spin = state.axis * qd[j.coordinate];
                    state.omega = w_p + spin;
                    state.alpha_bias = al_p + w_p.cross(&spin);
                }
                None => {
                    state.omega = w_p;
                    state.alpha_bias = al_p;
                }
            }
        }
    }

    /// Full kinematics at `(q, qd)`.
    pub fn kinematics<T: Scalar>(
        &self,
        q: &SVector<T, NQ>,
        qd: &SVector<T, NQ>,
    ) -> Kinematics<T, NF> {
        let mut kin = self.positions(q);
        self.velocities(&mut kin, qd);
        kin
    }

    /// Angular Jacobian of `frame` (`w = Jw qd`), 3 x NQ, in world coordinates.
    pub fn angular_jacobian<T: Scalar>(
        &self,
        kin: &Kinematics<T, NF>,
        frame: usize,
    ) -> SMatrix<T, 3, NQ> {
        let mut jw = SMatrix::<T, 3, NQ>::zeros();
        let mut mask = self.ancestors[frame];
        while mask != 0 {
            let j = mask.trailing_zeros() as usize;
            mask &= mask - 1;
            if let Some(joint) = self.frames[j].joint {
                jw.fixed_view_mut::<3, 1>(0, joint.coordinate)
                    .copy_from(&kin.frame(j).axis);
            }
        }
        jw
    }

    /// Linear Jacobian of the origin of `frame` (`v = Jv qd`) and its angular Jacobian
    /// (`w = Jw qd`), both 3 x NQ, in world coordinates.
    pub fn frame_jacobians<T: Scalar>(
        &self,
        kin: &Kinematics<T, NF>,
        frame: usize,
    ) -> (SMatrix<T, 3, NQ>, SMatrix<T, 3, NQ>) {
        let mut jv = SMatrix::<T, 3, NQ>::zeros();
        let mut jw = SMatrix::<T, 3, NQ>::zeros();
        let point = kin.frame(frame).origin;
        let mut mask = self.ancestors[frame];
        while mask != 0 {
            let j = mask.trailing_zeros() as usize;
            mask &= mask - 1;
            if let Some(joint) = self.frames[j].joint {
                let js = kin.frame(j);
                let c = joint.coordinate;
                let z = js.axis;
                jw.fixed_view_mut::<3, 1>(0, c).copy_from(&z);
                jv.fixed_view_mut::<3, 1>(0, c)
                    .copy_from(&z.cross(&(point - js.origin)));
            }
        }
        (jv, jw)
    }
}

/// `a b` for a constant `b`: scalar-times-`f64` products, cheaper than promoting `b` to `T`.
fn mul_const<T: Scalar>(a: &Matrix3<T>, b: &Matrix3<f64>) -> Matrix3<T> {
    Matrix3::from_fn(|i, j| a[(i, 0)] * b[(0, j)] + a[(i, 1)] * b[(1, j)] + a[(i, 2)] * b[(2, j)])
}

/// `base Rj(angle)`: an elementary rotation about the frame's own axis mixes two columns of
/// `base` (6 products instead of a full 3 x 3 product).
fn rotate_about<T: Scalar>(base: &Matrix3<T>, axis: Axis, angle: T) -> Matrix3<T> {
    let (c, s) = (ComplexField::cos(angle), ComplexField::sin(angle));
    // Columns (i, j) mixed as col_i' = col_i c + col_j s, col_j' = col_j c - col_i s.
    let (i, j) = match axis {
        Axis::X => (1, 2),
        Axis::Y => (2, 0),
        Axis::Z => (0, 1),
    };
    let mut r = *base;
    for row in 0..3 {
        let (bi, bj) = (base[(row, i)], base[(row, j)]);
        r[(row, i)] = bi * c + bj * s;
        r[(row, j)] = bj * c - bi * s;
    }
    r
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rotation::elementary;
    use crate::tree::{Joint, TreeBuilder, WORLD};
    use approx::assert_relative_eq;

    /// A spatial two-joint chain (z, then y with an offset and a tilted fixed rotation) with a
    /// tool point.
    fn two_joint_chain() -> Tree<2, 4> {
        let mut b = TreeBuilder::new();
        let z = Some(Joint::new(Axis::Z, 0, 0.2));
        let y = Some(Joint::new(Axis::Y, 1, -0.4));
        let tilt = crate::rotation::ypr([0.3, 0.0, -0.5]);
        let l1 = b.frame("l1", WORLD, [0.1, 0.0, 0.0], tilt, z).unwrap();
        let l2 = b
            .frame("l2", l1, [0.0, 1.0, 0.2], Matrix3::identity(), y)
            .unwrap();
        b.frame("tool", l2, [0.3, 0.5, 0.0], Matrix3::identity(), None)
            .unwrap();
        b.build().unwrap()
    }

    #[test]
    fn jacobians_match_finite_differences_of_positions() {
        let tree = two_joint_chain();
        let q = SVector::<f64, 2>::new(0.3, -0.8);
        let kin = tree.positions(&q);
        let (jv, _) = tree.frame_jacobians(&kin, 3);
        let h = 1e-6;
        for c in 0..2 {
            let mut dq = SVector::<f64, 2>::zeros();
            dq[c] = h;
            let p1 = tree.positions(&(q + dq)).frame(3).origin;
            let p0 = tree.positions(&(q - dq)).frame(3).origin;
            assert_relative_eq!(
                jv.column(c).into_owned(),
                (p1 - p0) / (2.0 * h),
                epsilon = 1e-9
            );
        }
    }

    #[test]
    fn column_rotation_equals_the_matrix_product() {
        let base = crate::rotation::ypr([0.3, -0.2, 0.9]);
        for axis in [Axis::X, Axis::Y, Axis::Z] {
            let expected = base * elementary(axis, 0.7);
            assert_relative_eq!(rotate_about(&base, axis, 0.7), expected, epsilon = 1e-15);
        }
        let c = crate::rotation::ypr([1.0, 0.5, -0.4]);
        assert_relative_eq!(mul_const(&base, &c), base * c, epsilon = 1e-15);
    }

    #[test]
    fn velocity_product_acceleration_is_the_derivative_of_jacobian_times_qd() {
        let tree = two_joint_chain();
        let q = SVector::<f64, 2>::new(0.3, -0.8);
        let qd = SVector::<f64, 2>::new(1.1, -0.4);
        let kin = tree.kinematics(&q, &qd);
        let h = 1e-6;
        let jv_at = |q: SVector<f64, 2>| tree.frame_jacobians(&tree.positions(&q), 3).0 * qd;
        let fd = (jv_at(q + qd * h) - jv_at(q - qd * h)) / (2.0 * h);
        assert_relative_eq!(kin.frame(3).acc_bias, fd, epsilon = 1e-8);
    }
}
