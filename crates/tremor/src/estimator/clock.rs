//! Sample-time bookkeeping: is the new sample one uniform step after the last, a few steps (the
//! samples between were skipped), or a new step? The phasor recurrences and the pre-filter's
//! coefficients depend on the answer.

/// How a new sample's time relates to the previous accepted sample's.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum Step {
    /// The first sample.
    First,
    /// `dt = h + delta` for the known step `h` (`|delta|` tiny: see [`SampleClock::advance`]).
    Uniform {
        /// `dt - h` \[s\].
        delta: f64,
    },
    /// `dt ~ m h`, `2 <= m <= MAX_GAP`: `m - 1` samples were missed.
    Gap {
        /// Steps since the last accepted sample.
        m: u32,
    },
    /// Any other step (also the second sample): `dt` becomes the new step `h`.
    Changed {
        /// The new step \[s\].
        dt: f64,
    },
}

/// Longest gap (in steps) bridged without changing the step.
pub(crate) const MAX_GAP: u32 = 16;

/// Largest phase error `omega_max |dt - h|` \[rad\] accepted as a uniform step (corrected to
/// second order, so the error left is below `1e-4^3 / 6`, ~2e-13 rad per step).
const MAX_PHASE_MISMATCH: f64 = 1e-4;

/// The last accepted time and the current step.
#[derive(Debug, Clone, Default)]
pub(crate) struct SampleClock {
    last: Option<f64>,
    h: f64,
}

impl SampleClock {
    /// The last accepted sample's time \[s\].
    pub(crate) fn last(&self) -> Option<f64> {
        self.last
    }

    /// The current step \[s\] (0 until two samples were seen).
    pub(crate) fn step(&self) -> f64 {
        self.h
    }

    /// Accepts `t` (returns its [`Step`]) or rejects it (`None`: non-finite or beyond
    /// `MAX_ABS_TIME`, or not after the last time). A step is uniform when `|dt - h| <= 1e-3 h` and `omega_max |dt - h| <= 1e-4`
    /// (`omega_max` \[rad/s\] the fastest regressor).
    pub(crate) fn advance(&mut self, t: f64, omega_max: f64) -> Option<Step> {
        if !super::valid_time(t) {
            return None;
        }
        let Some(last) = self.last else {
            self.last = Some(t);
            return Some(Step::First);
        };
        let dt = t - last;
        if dt <= 0.0 {
            return None;
        }
        self.last = Some(t);
        let h = self.h;
        let close = |d: f64, scale: f64| {
            d.abs() <= 1e-3 * h * scale && omega_max * d.abs() <= MAX_PHASE_MISMATCH
        };
        if h > 0.0 {
            if close(dt - h, 1.0) {
                return Some(Step::Uniform { delta: dt - h });
            }
            let m = libm::round(dt / h);
            if m >= 2.0 && m <= f64::from(MAX_GAP) && close(dt - m * h, m) {
                return Some(Step::Gap { m: m as u32 });
            }
        }
        self.h = dt;
        Some(Step::Changed { dt })
    }

    /// Forgets the times.
    pub(crate) fn reset(&mut self) {
        *self = Self::default();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn classifies_steps() {
        let mut c = SampleClock::default();
        let w = 100.0;
        assert_eq!(c.advance(f64::NAN, w), None);
        assert_eq!(c.advance(1.0, w), Some(Step::First));
        assert_eq!(c.advance(1.0, w), None);
        assert_eq!(c.advance(0.5, w), None);
        assert_eq!(c.advance(1.002, w), Some(Step::Changed { dt: 1.002 - 1.0 }));
        assert!(
            matches!(c.advance(1.004, w), Some(Step::Uniform { delta }) if delta.abs() < 1e-15)
        );
        assert_eq!(c.advance(1.010, w), Some(Step::Gap { m: 3 }));
        // 0.5 % off the step: a new step.
        assert!(matches!(c.advance(1.01201, w), Some(Step::Changed { .. })));
        assert_eq!(c.last(), Some(1.01201));
        assert!((c.step() - 0.00201).abs() < 1e-12);
        c.reset();
        assert_eq!(c.last(), None);
    }
}
