//! The `Plant` abstraction: continuous dynamics `x' = f(x, u, h)` of a 2-DOF reduced model and
//! its exact linearisation (the paper's eq. 2-5).
//!
//! State `x = [q_1, q_2, qd_1, qd_2]` (independent coordinates \[rad\] and velocities [rad/s]),
//! device input `u` (2, N m) and human torque `h` (2, N m). The linearisation differentiates the
//! whole right-hand side with forward-mode dual numbers; unlike the paper's eq. 5a, which keeps
//! only `dM^-1/dq`, it includes the derivatives of the Coriolis, gravity and input terms with
//! respect to `q`.

use crate::error::ModelError;
use crate::scalar::Scalar;
use nalgebra::{Const, SMatrix, SVector, U1};
use num_dual::{Derivative, DualSVec64, DualVec};

/// Number of states of a plant (2 angles + 2 rates).
pub const NX: usize = 4;
/// Number of device inputs of a plant.
pub const NU: usize = 2;

/// A continuous-time linearisation `x' ~ f_r + A (x - x_r) + B (u - u_r) + E (h - h_r)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Linearization {
    /// `f(x_r, u_r, h_r)` [rad/s, rad/s^2].
    pub f: SVector<f64, NX>,
    /// `df/dx` (eq. 5a-5b, complete).
    pub a: SMatrix<f64, NX, NX>,
    /// `df/du` (eq. 5c).
    pub b: SMatrix<f64, NX, NU>,
    /// `df/dh`: how the human (tremor) torque enters.
    pub e: SMatrix<f64, NX, NU>,
}

/// The control-affine form `x' = drift(x) + g(x) u + g_h(x) h` of a mechanical plant:
/// `drift = [qd; -M_red^-1 bias]`, `g = [0; M_red^-1 B]`, `g_h = [0; M_red^-1 B_h]`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ControlAffine<T: Scalar> {
    /// Unforced dynamics [rad/s, rad/s^2].
    pub drift: SVector<T, NX>,
    /// Input map of the device torque [rad/s^2 per N m in the lower rows].
    pub g: SMatrix<T, NX, NU>,
    /// Input map of the human torque.
    pub g_h: SMatrix<T, NX, NU>,
}

impl<T: Scalar> ControlAffine<T> {
    /// `drift + g u + g_h h`.
    pub fn apply(&self, u: &SVector<T, NU>, h: &SVector<T, NU>) -> SVector<T, NX> {
        self.drift + self.g * u + self.g_h * h
    }
}

/// The wrist-space terms of a plant at one state, convention `M qdd + bias = B u + B_h h`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WristTerms {
    /// Reduced mass matrix [kg m^2].
    pub mass: SMatrix<f64, NU, NU>,
    /// Bias: gravity, damping, Coriolis/centripetal [N m].
    pub bias: SVector<f64, NU>,
    /// Device input map (N m of wrist torque per N m of input).
    pub b: SMatrix<f64, NU, NU>,
    /// Human torque map.
    pub b_h: SMatrix<f64, NU, NU>,
}

/// A 2-DOF plant driven by the device and by the human: a reduced wrist model.
///
/// Implemented by the models of `exo-models`; used by the MPC and the simulator, which do not
/// know which wrist they drive.
pub trait Plant {
    /// Short model name, e.g. `forearm`.
    fn name(&self) -> &str;

    /// Number of full coordinates (independent + dependent).
    fn full_dof(&self) -> usize;

    /// The control-affine terms at `x`, for any scalar (`f64` to simulate, dual numbers to
    /// differentiate).
    fn control_affine<T: Scalar>(&self, x: &SVector<T, NX>)
        -> Result<ControlAffine<T>, ModelError>;

    /// `x' = f(x, u, h)`.
    fn dynamics<T: Scalar>(
        &self,
        x: &SVector<T, NX>,
        u: &SVector<T, NU>,
        h: &SVector<T, NU>,
    ) -> Result<SVector<T, NX>, ModelError> {
        check_finite(u, "device torque")?;
        check_finite(h, "human torque")?;
        Ok(self.control_affine(x)?.apply(u, h))
    }

    /// The wrist-space terms at state `x` (for controllers that work in wrist torques).
    fn wrist_terms(&self, x: &SVector<f64, NX>) -> Result<WristTerms, ModelError>;

    /// Full coordinates and velocities consistent with `x`, written into `q` and `qd` (each of
    /// length [`Plant::full_dof`]).
    fn full_state(
        &self,
        x: &SVector<f64, NX>,
        q: &mut [f64],
        qd: &mut [f64],
    ) -> Result<(), ModelError>;

    /// Exact Jacobians of [`Plant::dynamics`] at `(x_r, u_r, h_r)`: one evaluation of the
    /// control-affine terms with dual numbers over the 4 states; `df/du = g` and `df/dh = g_h`
    /// come out of the same evaluation.
    fn linearize(
        &self,
        x_r: &SVector<f64, NX>,
        u_r: &SVector<f64, NU>,
        h_r: &SVector<f64, NU>,
    ) -> Result<Linearization, ModelError> {
        type D = DualSVec64<NX>;
        check_finite(u_r, "device torque")?;
        check_finite(h_r, "human torque")?;
        let x = SVector::<D, NX>::from_fn(|i, _| {
            DualVec::new(x_r[i], Derivative::derivative_generic(Const::<NX>, U1, i))
        });
        let ca = self.control_affine(&x)?;
        let fx = ca.apply(&u_r.map(D::from), &h_r.map(D::from));
        let mut a = SMatrix::<f64, NX, NX>::zeros();
        for r in 0..NX {
            let d = fx[r].eps.unwrap_generic(Const::<NX>, U1);
            a.set_row(r, &d.transpose());
        }
        Ok(Linearization {
            f: fx.map(|v| v.re),
            a,
            b: ca.g.map(|v| v.re),
            e: ca.g_h.map(|v| v.re),
        })
    }
}
/// Checks that a state or input vector is finite, naming it in the error.
pub fn check_finite<T: Scalar, const N: usize>(
    v: &SVector<T, N>,
    what: &'static str,
) -> Result<(), ModelError> {
    if v.iter().all(|x| crate::scalar::is_finite(*x)) {
        Ok(())
    } else {
        Err(ModelError::NonFinite { what })
    }
}
