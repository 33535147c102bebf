//! Settings of the active controller, with documented defaults and range checks that name the
//! scenario key (`active.*`).

use crate::controller::ControlError;

/// Which tremor estimator fits the torque and the motion.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum EstimatorKind {
    /// Band-limited multiple Fourier linear combiner with an LMS update (cheapest).
    Bmflc,
    /// Weighted-frequency Fourier linear combiner (one adaptive fundamental and harmonics).
    Wflc,
    /// BMFLC with a Kalman-filter update of its weights, the steady-state gain (default: O(n)
    /// per sample, and its multi-step forecasts are far more accurate than LMS's).
    #[default]
    Kalman,
    /// The Kalman-filter BMFLC with its time-varying gain and the process noise shaped by the
    /// fitted spectrum: a little more accurate when holding a pose, but O(n^2) per sample.
    KalmanShaped,
}

/// Settings of [`super::ActiveMpc`] beyond the MPC's own.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ActiveSettings {
    /// The estimators (default the Kalman-filter BMFLC with its steady-state gain).
    pub estimator: EstimatorKind,
    /// Band of the estimators' frequencies \[Hz\] (default 2.5-13: Parkinsonian 3-6 Hz and
    /// essential 4-12 Hz tremor both inside, with a margin; the voluntary band below 1 Hz out).
    pub band_hz: [f64; 2],
    /// Spacing of the BMFLC frequencies \[Hz\] (default 0.5: for the Kalman BMFLC it cut more
    /// than 0.25 Hz, at a quarter of the cost, and at 0.25 Hz the fit let the voluntary motion
    /// drift; docs/performance.md).
    pub spacing_hz: f64,
    /// Adaptation gain of the estimators: the LMS step `mu` of BMFLC and of WFLC's amplitudes,
    /// per sample (default 0.004, for 500 Hz).
    pub mu: f64,
    /// Corner of the low-pass that extracts the voluntary torque and velocity \[Hz\]
    /// (default 1).
    pub voluntary_hz: f64,
    /// Pull of the MPC's reference from the voluntary motion towards the given reference, in
    /// [0, 1] (default 1: track the given reference, as `mpc` does, with the forecast tremor
    /// cancelled; 0: follow the wearer, the low-frequency torque that of the gravity hold, for
    /// when the wearer's intended motion is not known).
    pub hold: f64,
    /// Bound of the forecast human torque per axis \[N m\] (default 5).
    pub max_torque: f64,
}

impl Default for ActiveSettings {
    fn default() -> Self {
        Self {
            estimator: EstimatorKind::Kalman,
            band_hz: [2.5, 13.0],
            spacing_hz: 0.5,
            mu: 0.004,
            voluntary_hz: 1.0,
            hold: 1.0,
            max_torque: 5.0,
        }
    }
}

fn check(key: &str, v: f64, lo: f64, hi: f64) -> Result<(), ControlError> {
    if v.is_finite() && v >= lo && v <= hi {
        Ok(())
    } else {
        Err(ControlError::Settings(format!(
            "`active.{key}` = {v} is outside the allowed range [{lo}, {hi}]"
        )))
    }
}

impl ActiveSettings {
    /// Checks every key against its range for a control period `dt` \[s\] (the frequencies must
    /// stay below the Nyquist frequency `1 / (2 dt)`).
    pub fn validate(&self, dt: f64) -> Result<(), ControlError> {
        let nyquist = 0.5 / dt;
        check("band[0]", self.band_hz[0], 0.1, 0.45 * nyquist)?;
        check("band[1]", self.band_hz[1], self.band_hz[0], 0.45 * nyquist)?;
        check("spacing", self.spacing_hz, 0.01, 5.0)?;
        if (self.band_hz[1] - self.band_hz[0]) / self.spacing_hz > 400.0 {
            return Err(ControlError::Settings(format!(
                "`active.band` / `active.spacing` give {:.0} frequencies; at most 400 are allowed",
                (self.band_hz[1] - self.band_hz[0]) / self.spacing_hz + 1.0
            )));
        }
        check("mu", self.mu, 1e-7, 0.1)?;
        check("voluntary_hz", self.voluntary_hz, 0.05, self.band_hz[0])?;
        check("hold", self.hold, 0.0, 1.0)?;
        check("max_torque", self.max_torque, 0.0, 100.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_valid_and_errors_name_the_key() {
        ActiveSettings::default().validate(0.002).unwrap();
        let bad = |s: ActiveSettings, key: &str| {
            let e = s.validate(0.002).unwrap_err().to_string();
            assert!(e.contains(key), "{e}");
        };
        let d = ActiveSettings::default();
        bad(ActiveSettings { mu: 0.0, ..d }, "active.mu");
        bad(ActiveSettings { hold: 1.5, ..d }, "active.hold");
        bad(
            ActiveSettings {
                band_hz: [5.0, 4.0],
                ..d
            },
            "active.band[1]",
        );
        bad(
            ActiveSettings {
                spacing_hz: f64::NAN,
                ..d
            },
            "active.spacing",
        );
        bad(
            ActiveSettings {
                band_hz: [2.5, 13.0],
                spacing_hz: 0.01,
                ..d
            },
            "frequencies",
        );
        // 13 Hz is out of reach of a 20 Hz control rate.
        assert!(d.validate(0.05).is_err());
    }
}
