//! The measurement guard and the fault counters: what the controllers do when a sample is bad,
//! missing or implausible, and how every fault is counted.
//!
//! Each control step starts with [`MeasurementGuard::check`] on the sample the device read
//! (`fresh = false`: the sensor delivered no new sample). The guard compares it with the
//! controller's own one-step prediction from the last state it trusted (the MPC's stage model
//! `A x + B u + E h + c`; PD's plant model, one Euler step) and answers:
//!
//! * [`Guarded::Measured`]: the sample is used as it is;
//! * [`Guarded::Predicted`]: the sample is stale, has a NaN or infinite entry, lies beyond the
//!   plausible range `max_abs`, or departs from the prediction by more than `max_jump` (a
//!   spike: a jump no wrist makes in one control period); the prediction is used in its place,
//!   for at most `max_predicted_steps` steps in a row;
//! * [`Guarded::Hold`]: no trusted state for longer than that (or none yet): the controller
//!   applies the safe hold, the passive gravity hold of the reference pose ([`safe_hold`]),
//!   until a sample is accepted again. After `max_predicted_steps` substituted steps the
//!   prediction is no longer a fair judge, so the next finite, plausible sample is accepted
//!   whatever its jump (a real jump then re-synchronises the controller instead of locking it
//!   out).
//!
//! A trusted state outside the state limits (a start outside them, or a push past them) is
//! counted once per excursion; the MPC's soft state bounds bring it back (with hard bounds the
//! QP is infeasible and the QP fallback applies). The QP and linearisation faults are counted
//! by the controllers in the same [`FaultCounts`].

use crate::pd::pd_gravity_input;
use crate::transcribe::Limits;
use multibody::{Plant, NX};
use nalgebra::{Vector2, Vector4};
use ocp_qp::SolveStatus;

/// Settings of the measurement guard (documented defaults).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GuardSettings {
    /// Largest plausible departure of a sample from the one-step prediction per state
    /// `[RUD, FE, dRUD, dFE]` (rad, rad/s); a larger one is a spike (default 0.1 rad, 0.1 rad,
    /// 10 rad/s, 10 rad/s: several times what the tremor and the model error move the wrist
    /// in one 2 ms period).
    pub max_jump: [f64; NX],
    /// Plausible range `|x_i| <= max_abs_i` of a sample (rad, rad/s); beyond it a sample is a
    /// spike even with no prediction to compare with (default pi, pi, 50, 50).
    pub max_abs: [f64; NX],
    /// Steps in a row the controller may run on its prediction before the safe hold (default
    /// 10: 20 ms at 500 Hz).
    pub max_predicted_steps: usize,
}

impl Default for GuardSettings {
    fn default() -> Self {
        let pi = core::f64::consts::PI;
        Self {
            max_jump: [0.1, 0.1, 10.0, 10.0],
            max_abs: [pi, pi, 50.0, 50.0],
            max_predicted_steps: 10,
        }
    }
}

impl GuardSettings {
    /// Checks ranges: `max_jump` and `max_abs` finite and > 0, `max_predicted_steps` <= 10000.
    pub fn validate(&self) -> Result<(), String> {
        if self
            .max_jump
            .iter()
            .chain(&self.max_abs)
            .any(|v| !(v.is_finite() && *v > 0.0))
        {
            return Err("guard max_jump and max_abs must be finite and > 0".into());
        }
        if self.max_predicted_steps > 10_000 {
            return Err(format!(
                "guard max_predicted_steps = {} is outside the allowed range [0, 10000]",
                self.max_predicted_steps
            ));
        }
        Ok(())
    }
}

/// Faults seen by a controller, by kind, and the steps of each degraded response.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct FaultCounts {
    /// Samples with a NaN or infinite entry.
    pub non_finite: usize,
    /// Steps without a new sample (stale or dropped out).
    pub stale: usize,
    /// Samples rejected as implausible: beyond `max_abs`, or a jump beyond `max_jump`.
    pub spikes: usize,
    /// Excursions of the trusted state outside the state limits (a start outside included),
    /// counted when it leaves them.
    pub outside_limits: usize,
    /// QPs stopped at their iteration cap.
    pub qp_iteration_limit: usize,
    /// QPs not solved otherwise: infeasible, a numerical error, a non-finite solution, a
    /// solver error.
    pub qp_failed: usize,
    /// Linearisations (PD: model evaluations) that failed; the MPC keeps its last stage model.
    pub linearization_failed: usize,
    /// Steps run on the model's prediction in place of a sample.
    pub predicted_steps: usize,
    /// Steps of the safe hold.
    pub hold_steps: usize,
}

impl FaultCounts {
    /// The faults, all kinds together (the degraded steps they caused not included).
    pub fn total(&self) -> usize {
        self.non_finite
            + self.stale
            + self.spikes
            + self.outside_limits
            + self.qp_iteration_limit
            + self.qp_failed
            + self.linearization_failed
    }

    /// Counts a QP that ended with `status` (or with a solver error, `None`) as not solved.
    pub fn qp_not_solved(&mut self, status: Option<SolveStatus>) {
        match status {
            Some(SolveStatus::MaxIterations) => self.qp_iteration_limit += 1,
            _ => self.qp_failed += 1,
        }
    }
}

/// What the guard made of a sample.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Guarded {
    /// Use the sample.
    Measured(Vector4<f64>),
    /// Use the model's one-step prediction in its place.
    Predicted(Vector4<f64>),
    /// No state to trust: apply the safe hold.
    Hold,
}

impl Guarded {
    /// The state to control from, if any.
    pub fn state(&self) -> Option<Vector4<f64>> {
        match self {
            Guarded::Measured(x) | Guarded::Predicted(x) => Some(*x),
            Guarded::Hold => None,
        }
    }
}

/// The measurement guard of one controller (see the module docs). Allocates nothing.
#[derive(Debug, Clone, PartialEq)]
pub struct MeasurementGuard {
    settings: GuardSettings,
    x_min: [f64; NX],
    x_max: [f64; NX],
    /// The last state the controller used (measured or predicted).
    trusted: Option<Vector4<f64>>,
    /// Steps in a row without an accepted sample.
    missed: usize,
    outside: bool,
}

impl MeasurementGuard {
    /// A guard with `settings` for a controller with the state limits of `limits`.
    pub fn new(settings: GuardSettings, limits: &Limits) -> Self {
        Self {
            settings,
            x_min: limits.x_min,
            x_max: limits.x_max,
            trusted: None,
            missed: 0,
            outside: false,
        }
    }

    /// The last state the controller used, if any.
    pub fn trusted(&self) -> Option<Vector4<f64>> {
        self.trusted
    }

    /// Judges the sample `x` (`fresh = false`: no new sample) against `predict(trusted)`, the
    /// controller's one-step prediction from the last trusted state (`None` where its model
    /// cannot predict), counting what it finds in `c`.
    pub fn check(
        &mut self,
        c: &mut FaultCounts,
        x: &Vector4<f64>,
        fresh: bool,
        predict: impl FnOnce(&Vector4<f64>) -> Option<Vector4<f64>>,
    ) -> Guarded {
        let s = self.settings;
        let prediction = self
            .trusted
            .and_then(|t| predict(&t))
            .filter(|p| p.iter().all(|v| v.is_finite()));
        // After a long substitution the prediction no longer judges jumps.
        let judge = prediction.filter(|_| self.missed < s.max_predicted_steps);
        let bad = if !fresh {
            c.stale += 1;
            true
        } else if x.iter().any(|v| !v.is_finite()) {
            c.non_finite += 1;
            true
        } else if (0..NX).any(|i| x[i].abs() > s.max_abs[i])
            || judge.is_some_and(|p| (0..NX).any(|i| (x[i] - p[i]).abs() > s.max_jump[i]))
        {
            c.spikes += 1;
            true
        } else {
            false
        };
        let out = match (bad, judge) {
            (false, _) => {
                self.missed = 0;
                Guarded::Measured(*x)
            }
            (true, Some(p)) => {
                self.missed += 1;
                c.predicted_steps += 1;
                Guarded::Predicted(p)
            }
            (true, None) => {
                self.missed = self.missed.saturating_add(1);
                c.hold_steps += 1;
                return Guarded::Hold;
            }
        };
        if let Some(x) = out.state() {
            self.trusted = Some(x);
            let outside = (0..NX).any(|i| x[i] < self.x_min[i] || x[i] > self.x_max[i]);
            if outside && !self.outside {
                c.outside_limits += 1;
            }
            self.outside = outside;
        }
        out
    }
}

/// The safe hold: the passive gravity hold of the reference pose `x_ref` (what the `passive`
/// controller applies, `B(q)^-1 bias(q_ref, 0)`) at the last trusted state, or at the reference
/// pose if there is none; `u_last` if the model cannot be evaluated; clamped to the limits.
pub fn safe_hold<P: Plant>(
    plant: &P,
    trusted: Option<&Vector4<f64>>,
    x_ref: &Vector4<f64>,
    u_last: &Vector2<f64>,
    limits: &Limits,
) -> Vector2<f64> {
    let rest = Vector4::new(x_ref[0], x_ref[1], 0.0, 0.0);
    let at = trusted.unwrap_or(&rest);
    let u = pd_gravity_input(plant, at, &rest, [0.0; 2], [0.0; 2]).unwrap_or(*u_last);
    limits.clamp_input(&u)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn guard() -> (MeasurementGuard, FaultCounts) {
        (
            MeasurementGuard::new(GuardSettings::default(), &Limits::paper()),
            FaultCounts::default(),
        )
    }

    /// A prediction that holds the state still.
    fn still(x: &Vector4<f64>) -> Option<Vector4<f64>> {
        Some(*x)
    }

    #[test]
    fn bad_samples_are_replaced_by_the_prediction_then_held() {
        let (mut g, mut c) = guard();
        let x = Vector4::new(0.1, 0.2, 0.0, 0.0);
        assert_eq!(g.check(&mut c, &x, true, still), Guarded::Measured(x));
        let nan = Vector4::new(f64::NAN, 0.2, 0.0, 0.0);
        assert_eq!(g.check(&mut c, &nan, true, still), Guarded::Predicted(x));
        assert_eq!(g.check(&mut c, &x, false, still), Guarded::Predicted(x));
        let spike = Vector4::new(0.1, 0.2 + 0.5, 0.0, 0.0);
        assert_eq!(g.check(&mut c, &spike, true, still), Guarded::Predicted(x));
        assert_eq!((c.non_finite, c.stale, c.spikes), (1, 1, 1));
        assert_eq!((c.predicted_steps, c.hold_steps), (3, 0));
        // Ten substituted steps in a row, then the hold.
        for _ in 3..10 {
            assert!(matches!(
                g.check(&mut c, &nan, true, still),
                Guarded::Predicted(_)
            ));
        }
        assert_eq!(g.check(&mut c, &nan, true, still), Guarded::Hold);
        assert_eq!(c.hold_steps, 1);
        // The next plausible sample is accepted even far from the prediction.
        assert_eq!(
            g.check(&mut c, &spike, true, still),
            Guarded::Measured(spike)
        );
    }

    #[test]
    fn no_prediction_means_hold_and_implausible_values_are_spikes() {
        let (mut g, mut c) = guard();
        assert_eq!(
            g.check(&mut c, &Vector4::zeros(), false, still),
            Guarded::Hold
        );
        let huge = Vector4::new(0.0, 1e300, 0.0, 0.0);
        assert_eq!(g.check(&mut c, &huge, true, still), Guarded::Hold);
        assert_eq!(c.spikes, 1);
        assert_eq!(g.trusted(), None);
    }

    #[test]
    fn excursions_outside_the_limits_are_counted_once_each() {
        let (mut g, mut c) = guard();
        let outside = Vector4::new(0.0, 1.4, 0.0, 0.0);
        let inside = Vector4::new(0.0, 1.3, 0.0, 0.0);
        for x in [outside, outside, inside, outside] {
            assert_eq!(g.check(&mut c, &x, true, still), Guarded::Measured(x));
        }
        assert_eq!(c.outside_limits, 2);
        assert_eq!(c.total(), 2);
    }

    #[test]
    fn qp_failures_are_counted_by_kind() {
        let mut c = FaultCounts::default();
        c.qp_not_solved(Some(SolveStatus::MaxIterations));
        c.qp_not_solved(Some(SolveStatus::PrimalInfeasible));
        c.qp_not_solved(None);
        assert_eq!((c.qp_iteration_limit, c.qp_failed), (1, 2));
    }

    #[test]
    fn settings_out_of_range_are_errors() {
        assert!(GuardSettings::default().validate().is_ok());
        let bad = GuardSettings {
            max_jump: [0.1, f64::NAN, 1.0, 1.0],
            ..GuardSettings::default()
        };
        assert!(bad.validate().is_err());
    }
}
