//! One signal split into its tremor and its slow (voluntary) part: a tremor estimator fits the
//! signal minus its slow part, and a low-pass of the signal minus the tremor fit is the slow
//! part. Each feeds the other; the fit is of the present (no lag), the slow part lags by the
//! low-pass only, and a constant offset (a pose, gravity) never reaches the estimator.

use super::filter::Biquad;
use tremor::estimator::TremorEstimator;

/// A tremor estimator the controller owns.
pub(crate) type Estimator = Box<dyn TremorEstimator + Send>;

/// A signal's tremor fit and slow part; see the module docs.
pub(crate) struct Split {
    tremor: Estimator,
    slow: Biquad,
    started: bool,
}

impl Split {
    /// Splits with `tremor` and a low-pass `slow` for the slow part.
    pub(crate) fn new(tremor: Estimator, slow: Biquad) -> Self {
        Self {
            tremor,
            slow,
            started: false,
        }
    }

    /// Feeds the sample `y` at time `t` \[s\] (a non-finite one is skipped by both parts).
    pub(crate) fn update(&mut self, t: f64, y: f64) {
        if !y.is_finite() {
            return;
        }
        if !self.started {
            self.slow.settle(y);
            self.started = true;
        }
        self.tremor.update(t, y - self.slow.output());
        self.slow.step(y - self.tremor.predict(t));
    }

    /// The tremor fit.
    pub(crate) fn tremor(&self) -> &dyn TremorEstimator {
        self.tremor.as_ref()
    }

    /// The slow part at the last sample.
    pub(crate) fn slow(&self) -> f64 {
        self.slow.output()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use tremor::estimator::{KalmanBmflc, KalmanSettings};

    /// An offset plus a slow sinusoid plus a tremor: the fit takes the tremor, the slow part the
    /// rest, from the first sample (no start-up transient from the offset).
    #[test]
    fn separates_offset_slow_motion_and_tremor() {
        let dt = 0.002;
        // The active controller's default estimator.
        let est = KalmanBmflc::new(
            KalmanSettings {
                f_min_hz: 2.5,
                spacing_hz: 0.5,
                ..KalmanSettings::default()
            }
            .for_rate(1.0 / dt),
        )
        .unwrap();
        let mut split = Split::new(Box::new(est), Biquad::lowpass(1.0, dt));
        let tau = core::f64::consts::TAU;
        let (mut err_t, mut err_s, mut power) = (0.0f64, 0.0f64, 0.0);
        for k in 0..5000 {
            let t = k as f64 * dt;
            let slow = -0.3 + 0.05 * (tau * 0.3 * t).sin();
            let tremor = 0.02 * (tau * 4.5 * t).sin() + 0.01 * (tau * 5.5 * t + 1.0).cos();
            split.update(t, slow + tremor);
            if k == 1 {
                assert!(split.tremor().predict(t).abs() < 0.01);
            }
            if t > 6.0 {
                err_t = err_t.max((split.tremor().predict(t) - tremor).abs());
                err_s = err_s.max((split.slow() - slow).abs());
                power += tremor * tremor;
            }
        }
        assert!(power > 0.0);
        println!("tremor fit error {err_t}, slow part error {err_s}");
        assert!(err_t < 0.1 * 0.03, "tremor fit error {err_t}");
        // The slow part lags by the low-pass (0.3 Hz through a 1 Hz corner: ~25 degrees).
        assert!(err_s < 0.5 * 0.05, "slow part error {err_s}");
    }
}
