//! Forward kinematics: world poses, angular velocities and velocity-product accelerations of
//! every frame, and frame Jacobians (tawe-model.md §1).
//!
//! For child C of P with `r = R_P t` and world joint axis `z = R_P R0 e_axis`:
//! `w_C = w_P + z qd`, `alpha_b,C = alpha_b,P + w_P x (z qd)`,
//! `a_b,C = a_b,P + alpha_b,P x r + w_P x (w_P x r)`, where `a_b = dJv/dt qd` and
//! `alpha_b = dJw/dt qd` are the velocity-product accelerations [m/s^2, rad/s^2].

use crate::scalar::{cst, Scalar};
use crate::tree::{Tree, MAX_FRAMES};
use crate::rotation::elementary;
use nalgebra::{Matrix3, SMatrix, SVector, Vector3};

/// World-frame kinematic quantities of one frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FrameState<T: Scalar> {
    /// Rotation of the frame in world coordinates (`v_world = R v_frame`).
    pub rotation: Matrix3<T>,
    /// World position of the origin [m].
    pub origin: Vector3<T>,
    /// `R_P t`: the offset of the origin from the parent's origin, in world coordinates [m].
    pub offset: Vector3<T>,
    /// World direction of the joint axis (zero for a fixed frame).
    pub axis: Vector3<T>,
    /// Angular velocity [rad/s].
    pub omega: Vector3<T>,
    /// Velocity of the origin [m/s].
    pub velocity: Vector3<T>,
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
            velocity: Vector3::zeros(),
            acc_bias: Vector3::zeros(),
            alpha_bias: Vector3::zeros(),
        }
    }
}

/// Scratch of the kinematics of a tree at one state (the "Data" of the Model/Data split).
/// Fixed-size: computing it allocates nothing.
#[derive(Debug, Clone, Copy)]
pub struct Kinematics<T: Scalar> {
    frames: [FrameState<T>; MAX_FRAMES],
    len: usize,
}

impl<T: Scalar> Kinematics<T> {
    /// The state of frame `index`.
    ///
    /// # Panics
    /// If `index` is not a frame of the tree this was computed for.
    pub fn frame(&self, index: usize) -> &FrameState<T> {
        &self.frames[..self.len][index]
    }

    /// Number of frames.
    pub fn len(&self) -> usize {
        self.len
    }

    /// `true` for a tree with no frame (never: WORLD always exists).
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }
}

impl<const NQ: usize> Tree<NQ> {
    /// Positions and rotations at `q` [rad]; velocities zero.
    pub fn positions<T: Scalar>(&self, q: &SVector<T, NQ>) -> Kinematics<T> {
        let mut kin = Kinematics {
            frames: [FrameState::rest(); MAX_FRAMES],
            len: self.frames.len(),
        };
        for (k, f) in self.frames.iter().enumerate().skip(1) {
            let parent = kin.frames[f.parent];
            let r0: Matrix3<T> = f.rotation.map(cst);
            let base = parent.rotation * r0;
            let t: Vector3<T> = f.translation.map(cst);
            let offset = parent.rotation * t;
            let state = &mut kin.frames[k];
            state.offset = offset;
            state.origin = parent.origin + offset;
            match f.joint {
                Some(j) => {
                    let angle = q[j.coordinate] + cst::<T>(j.offset);
                    state.rotation = base * elementary(j.axis, angle);
                    state.axis = base * j.axis.unit::<T>();
                }
                None => state.rotation = base,
            }
        }
        kin
    }

    /// Adds angular/linear velocities and velocity-product accelerations for `qd` [rad/s] to
    /// kinematics computed by [`Tree::positions`].
    pub fn velocities<T: Scalar>(&self, kin: &mut Kinematics<T>, qd: &SVector<T, NQ>) {
        for (k, f) in self.frames.iter().enumerate().skip(1) {
            let parent = kin.frames[f.parent];
            let state = &mut kin.frames[k];
            let r = state.offset;
            let w_p = parent.omega;
            state.velocity = parent.velocity + w_p.cross(&r);
            state.acc_bias = parent.acc_bias + parent.alpha_bias.cross(&r) + w_p.cross(&w_p.cross(&r));
            match f.joint {
                Some(j) => {
                    let spin = state.axis * qd[j.coordinate];
                    state.omega = w_p + spin;
                    state.alpha_bias = parent.alpha_bias + w_p.cross(&spin);
                }
                None => {
                    state.omega = w_p;
                    state.alpha_bias = parent.alpha_bias;
                }
            }
        }
    }

    /// Full kinematics at `(q, qd)`.
    pub fn kinematics<T: Scalar>(&self, q: &SVector<T, NQ>, qd: &SVector<T, NQ>) -> Kinematics<T> {
        let mut kin = self.positions(q);
        self.velocities(&mut kin, qd);
        kin
    }

    /// Linear Jacobian of the origin of `frame` (`v = Jv qd`) and its angular Jacobian
    /// (`w = Jw qd`), both 3 x NQ, in world coordinates.
    pub fn frame_jacobians<T: Scalar>(
        &self,
        kin: &Kinematics<T>,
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
                jv.fixed_view_mut::<3, 1>(0, c).copy_from(&z.cross(&(point - js.origin)));
            }
        }
        (jv, jw)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rotation::Axis;
    use crate::tree::{Joint, TreeBuilder, WORLD};
    use approx::assert_relative_eq;

    /// A planar double pendulum in the y-z plane (joints about x), link lengths 1 and 0.5 m.
    fn double_pendulum() -> Tree<2> {
        let mut b = TreeBuilder::new();
        let j = |c| Some(Joint { axis: Axis::X, coordinate: c, offset: 0.0 });
        let l1 = b.frame("l1", WORLD, [0.0; 3], Matrix3::identity(), j(0)).unwrap();
        let _ = b.frame("l2", l1, [0.0, 1.0, 0.0], Matrix3::identity(), j(1)).unwrap();
        b.build().unwrap()
    }

    #[test]
    fn jacobians_match_finite_differences_of_positions() {
        let tree = double_pendulum();
        let q = SVector::<f64, 2>::new(0.3, -0.8);
        let kin = tree.positions(&q);
        let (jv, jw) = tree.frame_jacobians(&kin, 2);
        let h = 1e-6;
        for c in 0..2 {
            let mut dq = SVector::<f64, 2>::zeros();
            dq[c] = h;
            let p1 = tree.positions(&(q + dq)).frame(2).origin;
            let p0 = tree.positions(&(q - dq)).frame(2).origin;
            assert_relative_eq!(jv.column(c).into_owned(), (p1 - p0) / (2.0 * h), epsilon = 1e-9);
        }
        assert_relative_eq!(jw.row(0).into_owned(), nalgebra::RowVector2::new(1.0, 1.0));
    }

    #[test]
    fn velocity_product_acceleration_is_the_derivative_of_jacobian_times_qd() {
        let tree = double_pendulum();
        let q = SVector::<f64, 2>::new(0.3, -0.8);
        let qd = SVector::<f64, 2>::new(1.1, -0.4);
        let kin = tree.kinematics(&q, &qd);
        let h = 1e-6;
        let jv_at = |q: SVector<f64, 2>| tree.frame_jacobians(&tree.positions(&q), 2).0 * qd;
        let fd = (jv_at(q + qd * h) - jv_at(q - qd * h)) / (2.0 * h);
        assert_relative_eq!(kin.frame(2).acc_bias, fd, epsilon = 1e-8);
        assert_relative_eq!(kin.frame(2).velocity, jv_at(q), epsilon = 1e-14);
    }
}
