//! The human torque seen by the controller: a one-step torque-balance observer on the MPC's own
//! stage model.
//!
//! Over one control period the stage model says `x_k = A x_{k-1} + B u_{k-1} + E h + c`, with
//! `u_{k-1}` the torque the device applied (known exactly) and `h` the wearer's torque (RUD, FE
//! in N m). The rate rows of the residual `x_k - (A x_{k-1} + B u_{k-1} + c)` give `h` by a
//! 2 x 2 solve. This works while the tremor is being cancelled: the motion no longer shows the
//! tremor, but the commanded torque that cancels it enters the balance and the residual still
//! holds `h`. It is unbiased and has no lag beyond the period it averages over (it belongs to
//! the middle of the last period); its noise (the measured rates differenced, divided by
//! `E ~ dt M^-1`) is broadband and lies mostly above the tremor band, where the estimators'
//! band-pass removes it.
//!
//! Chosen over an augmented-state Kalman filter (states + a random-walk torque): such a filter
//! smooths the torque estimate with a lag that depends on its noise model and on the
//! linearisation, which would have to be undone per frequency; this observer's only lag is the
//! known half period, and a fixed, known filter does the smoothing (see `filter`).

use crate::discretize::StageModel;
use nalgebra::{Matrix2, Vector2, Vector4};

/// The torque-balance observer: remembers the last measurement and applied torque.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct TorqueObserver {
    last: Option<(Vector4<f64>, Vector2<f64>)>,
}

impl TorqueObserver {
    /// A new observer (no estimate until two measurements are in).
    pub fn new() -> Self {
        Self::default()
    }

    /// Records the state `x` measured at a step and the torque `u` applied from it (both
    /// finite; a non-finite pair is not recorded and the next estimate is skipped).
    pub fn applied(&mut self, x: &Vector4<f64>, u: &Vector2<f64>) {
        self.last = (x.iter().chain(u.iter()).all(|v| v.is_finite())).then_some((*x, *u));
    }

    /// The human torque over the period that ended with the measurement `x`, from the stage
    /// model `stage` of that period; `None` before two measurements, after a non-finite one, or
    /// where the model's torque map is singular.
    pub fn estimate(&self, x: &Vector4<f64>, stage: &StageModel) -> Option<Vector2<f64>> {
        let (x_prev, u_prev) = self.last?;
        if x.iter().any(|v| !v.is_finite()) {
            return None;
        }
        let residual = x - (stage.a * x_prev + stage.b * u_prev + stage.c);
        let e = Matrix2::new(
            stage.e[(2, 0)],
            stage.e[(2, 1)],
            stage.e[(3, 0)],
            stage.e[(3, 1)],
        );
        let h = e.try_inverse()? * Vector2::new(residual[2], residual[3]);
        h.iter().all(|v| v.is_finite()).then_some(h)
    }

    /// Forgets the last measurement.
    pub fn reset(&mut self) {
        self.last = None;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Matrix4, Matrix4x2};

    fn stage() -> StageModel {
        StageModel {
            a: Matrix4::identity() + Matrix4::from_fn(|i, j| 0.002 * (i as f64 - 2.0 * j as f64)),
            b: Matrix4x2::from_fn(|i, j| {
                if i >= 2 {
                    0.4 + 0.1 * (i + j) as f64
                } else {
                    0.0
                }
            }),
            e: Matrix4x2::from_fn(|i, j| {
                if i >= 2 {
                    0.3 * (1 + i - 2 * j) as f64
                } else {
                    0.0
                }
            }),
            c: Vector4::new(0.0, 0.0, -0.01, 0.02),
        }
    }

    /// The torque that moved the model from one state to the next is recovered exactly, whatever
    /// the applied torque (cancelling it included).
    #[test]
    fn recovers_the_torque_of_the_balance() {
        let s = stage();
        let x0 = Vector4::new(0.1, -0.2, 0.5, -1.0);
        let h = Vector2::new(0.07, -0.11);
        let mut obs = TorqueObserver::new();
        assert!(obs.estimate(&x0, &s).is_none());
        for u in [Vector2::new(0.3, -0.2), Vector2::new(-0.07, 0.11)] {
            obs.applied(&x0, &u);
            let x1 = s.a * x0 + s.b * u + s.e * h + s.c;
            let est = obs.estimate(&x1, &s).unwrap();
            assert!((est - h).amax() < 1e-12, "{est} vs {h}");
        }
    }

    #[test]
    fn non_finite_input_gives_no_estimate() {
        let s = stage();
        let mut obs = TorqueObserver::new();
        obs.applied(&Vector4::repeat(f64::NAN), &Vector2::zeros());
        assert!(obs.estimate(&Vector4::zeros(), &s).is_none());
        obs.applied(&Vector4::zeros(), &Vector2::zeros());
        assert!(obs.estimate(&Vector4::repeat(f64::INFINITY), &s).is_none());
        let singular = StageModel {
            e: Matrix4x2::zeros(),
            ..s
        };
        assert!(obs.estimate(&Vector4::zeros(), &singular).is_none());
    }
}
