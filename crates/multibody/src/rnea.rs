//! Recursive Newton-Euler inverse dynamics, in world coordinates.
//!
//! Forward pass: full angular and linear accelerations of every frame origin
//! (`alpha_C = alpha_P + z qdd + w_P x (z qd)`, `a_C = a_P + alpha_P x r + w_P x (w_P x r)`).
//! Backward pass: each body's wrench (force and moment about the world origin) is summed into
//! its subtree, and joint `i` at frame j takes `tau_i = z_j . (n_j - p_j x f_j)`.
//! It shares nothing with [`Tree::dynamics_terms`](crate::Tree::dynamics_terms) beyond
//! positions and velocities, which makes it the cross-check of the mass matrix and bias forces.

use crate::kinematics::Kinematics;
use crate::scalar::{cst, Scalar};
use crate::tree::Tree;
use nalgebra::{SVector, Vector3};

impl<const NQ: usize, const NF: usize> Tree<NQ, NF> {
    /// Generalized force needed for accelerations `qdd` at `(q, qd)`:
    /// `tau = M qdd - Q_I - Q_gravity - Q_damping` [N m].
    pub fn inverse_dynamics<T: Scalar>(
        &self,
        q: &SVector<T, NQ>,
        qd: &SVector<T, NQ>,
        qdd: &SVector<T, NQ>,
    ) -> SVector<T, NQ> {
        let kin: Kinematics<T, NF> = self.kinematics(q, qd);
        let n = self.frames.len();
        let zero = Vector3::<T>::zeros();
        let mut alpha = [zero; NF];
        let mut acc = [zero; NF];
        for (k, f) in self.frames.iter().enumerate().skip(1) {
            let p = f.parent;
            let fp = kin.frame(p);
            let r = kin.frame(k).offset;
            acc[k] = acc[p] + alpha[p].cross(&r) + fp.omega.cross(&fp.omega.cross(&r));
            alpha[k] = alpha[p];
            if let Some(j) = f.joint {
                let z = kin.frame(k).axis;
                alpha[k] += z * qdd[j.coordinate] + fp.omega.cross(&(z * qd[j.coordinate]));
            }
        }
        // Wrenches about the world origin, accumulated from the leaves to the root.
        let mut force = [zero; NF];
        let mut moment = [zero; NF];
        for (b, body) in self.bodies.iter().enumerate() {
            let k = body.frame;
            let fs = kin.frame(k);
            let m: T = cst(body.mass);
            let g = Vector3::new(T::zero(), T::zero(), -cst::<T>(body.gravity));
            let iw = self.world_inertia(&kin, b);
            let f = (acc[k] - g) * m;
            let n_com = iw * alpha[k] + fs.omega.cross(&(iw * fs.omega));
            force[k] += f;
            moment[k] += n_com + fs.origin.cross(&f);
        }
        let mut tau = SVector::<T, NQ>::zeros();
        for k in (1..n).rev() {
            let f = &self.frames[k];
            if let Some(j) = f.joint {
                let fs = kin.frame(k);
                let about_joint = moment[k] - fs.origin.cross(&force[k]);
                tau[j.coordinate] = fs.axis.dot(&about_joint);
            }
            let (fk, mk) = (force[k], moment[k]);
            force[f.parent] += fk;
            moment[f.parent] += mk;
        }
        for i in 0..NQ {
            tau[i] += qd[i] * cst::<T>(self.damping[i]);
        }
        tau
    }
}
