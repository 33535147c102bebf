//! Unconstrained tree dynamics in Jacobian form (tawe-model.md §6-§7):
//!
//! * `M(q) = sum_b [ m_b Jv^T Jv + Jw^T I_w Jw ]` [kg m^2],
//! * `Q_I(q, qd) = -sum_b [ m_b Jv^T a_b + Jw^T (I_w alpha_b + w x (I_w w)) ]` = `-C(q, qd) qd`,
//! * `Q_F` = gravity `sum_b Jv^T (0, 0, -g_b m_b)` minus damping `b_i qd_i` [N m],
//! * input columns `(Jw(on) - Jw(reaction))^T axis`.
//!
//! With the few bodies and coordinates of a wrist model (1-7 bodies, 3-9 coordinates) the
//! Jacobian form is as fast as the composite-rigid-body algorithm and maps one to one onto the
//! specification; [`Tree::inverse_dynamics`](crate::Tree::inverse_dynamics) (recursive
//! Newton-Euler) is the independent cross-check.

use crate::kinematics::Kinematics;
use crate::scalar::{cst, Scalar};
use crate::tree::Tree;
use nalgebra::{Matrix3, SMatrix, SVector, Vector3};

/// The terms of `M qdd = Q_I + Q_gravity + Q_damping + J_u u` at one state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DynamicsTerms<T: Scalar, const NQ: usize> {
    /// Mass matrix `M(q)` [kg m^2].
    pub mass: SMatrix<T, NQ, NQ>,
    /// Generalized inertial (Coriolis/centripetal) force `Q_I = -C qd` [N m].
    pub inertial: SVector<T, NQ>,
    /// Generalized gravity force [N m].
    pub gravity: SVector<T, NQ>,
    /// Generalized damping force `-b_i qd_i` [N m].
    pub damping: SVector<T, NQ>,
}

impl<T: Scalar, const NQ: usize> DynamicsTerms<T, NQ> {
    /// All non-input forces: `Q_I + Q_gravity + Q_damping` [N m].
    pub fn applied(&self) -> SVector<T, NQ> {
        self.inertial + self.gravity + self.damping
    }
}

/// `c m` for a constant 3 x 3 matrix `c` (scalar-times-`f64` products).
fn const_times<T: Scalar, const K: usize>(
    c: &Matrix3<f64>,
    m: &SMatrix<T, 3, K>,
) -> SMatrix<T, 3, K> {
    SMatrix::from_fn(|i, j| m[(0, j)] * c[(i, 0)] + m[(1, j)] * c[(i, 1)] + m[(2, j)] * c[(i, 2)])
}

impl<const NQ: usize, const NF: usize> Tree<NQ, NF> {
    /// World-frame inertia tensor of body `b` [kg m^2].
    pub(crate) fn world_inertia<T: Scalar>(&self, kin: &Kinematics<T, NF>, b: usize) -> Matrix3<T> {
        let body = &self.bodies[b];
        let r = kin.frame(body.frame).rotation;
        r * body.inertia.map(cst::<T>) * r.transpose()
    }

    /// Mass matrix, inertial, gravity and damping forces at the kinematic state `kin`
    /// (computed with [`Tree::kinematics`] at `(q, qd)`): the full-coordinate form of
    /// [`Tree::projected_dynamics`] (identity map), with gravity and damping split out.
    pub fn dynamics_terms<T: Scalar>(
        &self,
        kin: &Kinematics<T, NF>,
        qd: &SVector<T, NQ>,
    ) -> DynamicsTerms<T, NQ> {
        let identity = SMatrix::<T, NQ, NQ>::identity();
        let (mass, bias) = self.projected_dynamics(kin, &identity, &SVector::zeros(), qd);
        let mut gravity = SVector::<T, NQ>::zeros();
        for body in &self.bodies {
            let weight = Vector3::new(T::zero(), T::zero(), -cst::<T>(body.mass * body.gravity));
            gravity += self.frame_jacobians(kin, body.frame).0.transpose() * weight;
        }
        let damping = SVector::<T, NQ>::from_fn(|i, _| -qd[i] * cst::<T>(self.damping[i]));
        DynamicsTerms {
            mass,
            // bias = -(Q_I + Q_gravity + Q_damping) at zero loop acceleration.
            inertial: -bias - gravity - damping,
            gravity,
            damping,
        }
    }

    /// The reduced mass matrix `T^T M T` and bias `T^T (M dT/dt qd_i - Q_I - Q_F)` [N m] for a
    /// velocity map `t_map` (NQ x NI), without forming the NQ x NQ mass matrix: each body's
    /// Jacobians are projected onto the independent coordinates first (`Jv T`, `Jw T`), which
    /// costs O(NQ NI) per body instead of O(NQ^2).
    pub fn projected_dynamics<T: Scalar, const NI: usize>(
        &self,
        kin: &Kinematics<T, NF>,
        t_map: &SMatrix<T, NQ, NI>,
        tdot_qd: &SVector<T, NQ>,
        qd: &SVector<T, NQ>,
    ) -> (SMatrix<T, NI, NI>, SVector<T, NI>) {
        let mut mass = SMatrix::<T, NI, NI>::zeros();
        let damping = SVector::<T, NQ>::from_fn(|i, _| qd[i] * cst::<T>(self.damping[i]));
        let mut bias = t_map.transpose() * damping;
        for body in &self.bodies {
            if body.mass == 0.0 && body.inertia.amax() == 0.0 {
                continue;
            }
            let m: T = cst(body.mass);
            let fs = kin.frame(body.frame);
            let (jv, jw) = self.frame_jacobians(kin, body.frame);
            let rt = fs.rotation.transpose();
            let jv_t = jv * t_map;
            let jw_t = rt * (jw * t_map);
            let up = Vector3::new(T::zero(), T::zero(), cst::<T>(body.gravity));
            let acc = jv * tdot_qd + fs.acc_bias + up;
            let (w_b, alpha_b) = (rt * fs.omega, rt * (jw * tdot_qd + fs.alpha_bias));
            let inertia = &body.inertia;
            mass += jv_t.transpose() * jv_t * m + jw_t.transpose() * const_times(inertia, &jw_t);
            let moment = const_times(inertia, &alpha_b) + w_b.cross(&const_times(inertia, &w_b));
            bias += jv_t.transpose() * (acc * m) + jw_t.transpose() * moment;
        }
        (mass, bias)
    }

    /// Generalized-force column of torque input `index` (a column of `J_u`).
    ///
    /// # Panics
    /// If `index` is not an input of this tree.
    pub fn input_column<T: Scalar>(&self, kin: &Kinematics<T, NF>, index: usize) -> SVector<T, NQ> {
        let input = &self.inputs[index];
        let axis = kin.frame(input.axis_frame).rotation * input.axis.unit::<T>();
        let mut jw = self.angular_jacobian(kin, input.on_frame);
        if let Some(r) = input.reaction_frame {
            jw -= self.angular_jacobian(kin, r);
        }
        jw.transpose() * axis
    }
}
