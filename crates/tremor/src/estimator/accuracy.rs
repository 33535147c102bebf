//! Prediction accuracy of a tremor estimator on a recorded (or synthetic) channel (feature
//! `std`).
//!
//! The estimator runs causally over the raw samples (`t_k = k / rate_hz`). After the update
//! with sample `k` it predicts sample `k + m`, where `m = round(ahead_s rate_hz)` and
//! **`ahead_s = 0` means one step ahead, `m = 1`** (the prediction of the next sample from the
//! fit after the current one, i.e. the a-priori estimate); `ahead_s = 0.04` at 100 Hz is
//! `m = 4`. Predictions made before `skip_s` (the convergence window), and predictions of the
//! last period of the reference's low corner (0.5 s for 2 Hz; the zero-phase filter's end
//! effects), are not scored.
//!
//! Recordings contain offsets, drift and voluntary motion, so the prediction is compared with
//! the **tremor reference**: the recording band-passed zero-phase (forward and backward through
//! 4th-order Butterworth high-pass and low-pass filters at `band_hz`: -6 dB at the corners, flat
//! to 1 % from 1.8 times the low corner to 0.56 times the high one, i.e. 3.6-7.3 Hz for the
//! default band 2-13 Hz (the estimators' default band), no phase shift; the record is extended
//! by odd reflection at both ends first, as `filtfilt` does). The accuracy is `1 - RMS(reference - prediction) / RMS(reference)` over the scored samples
//! (1: perfect; 0: no better than predicting zero), the measure of Veluvolu and Ang (2011).

use super::biquad::{Biquad, BUTTERWORTH4_Q};
use super::{check_range, EstimatorError, TremorEstimator};

/// What [`prediction_accuracy`] measures.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AccuracySettings {
    /// Sampling rate of the channel \[Hz\], in `(0, 1e6]`.
    pub rate_hz: f64,
    /// Prediction horizon \[s\], `>= 0`; 0 means one step (`1 / rate_hz`). Default 0.
    pub ahead_s: f64,
    /// Convergence window \[s\], `>= 0`: predictions made before it are not scored. Default 5.
    pub skip_s: f64,
    /// Band of the tremor reference `(low, high)` \[Hz\], `0 < low < high < 0.45 rate_hz`.
    /// Default (2, 13).
    pub band_hz: (f64, f64),
}

impl AccuracySettings {
    /// One-step-ahead accuracy at `rate_hz`, skipping 5 s, reference band 2-13 Hz.
    pub fn new(rate_hz: f64) -> Self {
        Self {
            rate_hz,
            ahead_s: 0.0,
            skip_s: 5.0,
            band_hz: (2.0, 13.0),
        }
    }

    /// The same with the horizon `ahead_s` \[s\].
    pub fn ahead(self, ahead_s: f64) -> Self {
        Self { ahead_s, ..self }
    }
}

/// The result of [`prediction_accuracy`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Accuracy {
    /// `1 - rms_error / rms_reference`.
    pub accuracy: f64,
    /// RMS of `reference - prediction` (signal units).
    pub rms_error: f64,
    /// RMS of the reference over the scored samples (signal units).
    pub rms_reference: f64,
    /// Number of scored predictions.
    pub scored: usize,
    /// The fit's accuracy: `1 - RMS(ref_k - predict(t_k)) / RMS(ref_k)` with `predict(t_k)`
    /// right after `update(t_k, y_k)`, over the same window. Not a prediction (the sample is
    /// already known), but the figure most BMFLC papers report as their accuracy.
    pub posterior: f64,
    /// The horizon in samples (`m`).
    pub ahead_samples: usize,
}

/// The tremor reference: `samples` band-passed zero-phase over `band_hz` (see the module docs).
pub fn tremor_reference(
    samples: &[f64],
    rate_hz: f64,
    band_hz: (f64, f64),
) -> Result<Vec<f64>, EstimatorError> {
    check_range("accuracy.rate_hz", rate_hz, (0.0, false), (1e6, true))?;
    let h = 1.0 / rate_hz;
    check_range(
        "accuracy.band_hz.0",
        band_hz.0,
        (0.0, false),
        (band_hz.1, false),
    )?;
    check_range(
        "accuracy.band_hz.1",
        band_hz.1,
        (band_hz.0, false),
        (0.45 * rate_hz, false),
    )?;
    if samples.is_empty() {
        return Ok(Vec::new());
    }
    if let Some(i) = samples.iter().position(|x| !x.is_finite()) {
        return Err(EstimatorError::new(
            "accuracy.samples",
            format!("accuracy.samples[{i}] = {} must be finite", samples[i]),
        ));
    }
    // 4th-order Butterworth high- and low-pass: two sections each. The band was checked
    // against the rate, so all designs exist.
    let qs = BUTTERWORTH4_Q;
    let mut sections = Vec::with_capacity(4);
    for q in qs {
        sections.extend(Biquad::highpass(band_hz.0, h, q));
    }
    for q in qs {
        sections.extend(Biquad::lowpass(band_hz.1, h, q));
    }
    let pass = |x: &mut Vec<f64>| {
        let mut sections = sections.clone();
        let mut x0 = x.first().copied().unwrap_or(0.0);
        for sec in sections.iter_mut() {
            // Start in the steady state of the first value (no start-up transient).
            sec.settle(x0);
            x0 *= sec.dc_gain();
        }
        for v in x.iter_mut() {
            *v = sections.iter_mut().fold(*v, |acc, sec| sec.process(acc));
        }
    };
    // Odd reflection about both ends (as `filtfilt` does), three periods of the low corner
    // long, so neither pass starts with a transient inside the record.
    let n = samples.len();
    let pad = ((3.0 * rate_hz / band_hz.0) as usize).min(n.saturating_sub(1));
    let mut y = Vec::with_capacity(n + 2 * pad);
    y.extend((1..=pad).rev().map(|k| 2.0 * samples[0] - samples[k]));
    y.extend_from_slice(samples);
    y.extend((1..=pad).map(|k| 2.0 * samples[n - 1] - samples[n - 1 - k]));
    pass(&mut y);
    y.reverse();
    pass(&mut y);
    y.reverse();
    let y = y[pad..pad + n].to_vec();
    Ok(y)
}

/// Resets `est`, runs it causally over `samples` and scores its predictions against the tremor
/// reference (see the module docs).
pub fn prediction_accuracy(
    est: &mut dyn TremorEstimator,
    samples: &[f64],
    settings: &AccuracySettings,
) -> Result<Accuracy, EstimatorError> {
    let [a] = prediction_accuracies(est, samples, settings, [settings.ahead_s])?;
    Ok(a)
}

/// [`prediction_accuracy`] for several horizons `ahead_s` \[s\] (`settings.ahead_s` ignored)
/// in one pass over the samples.
pub fn prediction_accuracies<const H: usize>(
    est: &mut dyn TremorEstimator,
    samples: &[f64],
    settings: &AccuracySettings,
    ahead_s: [f64; H],
) -> Result<[Accuracy; H], EstimatorError> {
    let s = settings;
    for a in ahead_s {
        check_range("accuracy.ahead_s", a, (0.0, true), (1e3, true))?;
    }
    check_range("accuracy.skip_s", s.skip_s, (0.0, true), (1e9, true))?;
    let reference = tremor_reference(samples, s.rate_hz, s.band_hz)?;
    let m = ahead_s.map(|a| {
        if a == 0.0 {
            1
        } else {
            (libm::round(a * s.rate_hz) as usize).max(1)
        }
    });
    // The zero-phase reference is unreliable within a period of its low corner of the end.
    let end = samples
        .len()
        .saturating_sub(libm::ceil(s.rate_hz / s.band_hz.0) as usize);
    est.reset();
    let (mut e2, mut r2, mut scored) = ([0.0; H], [0.0; H], [0usize; H]);
    let (mut p2, mut q2) = ([0.0; H], [0.0; H]);
    for (k, &y) in samples.iter().enumerate() {
        let t = k as f64 / s.rate_hz;
        est.update(t, y);
        if t < s.skip_s {
            continue;
        }
        let fit = est.predict(t);
        for h in 0..H {
            if k + m[h] >= end {
                continue;
            }
            let ep = reference[k] - fit;
            p2[h] += ep * ep;
            q2[h] += reference[k] * reference[k];
            let target = reference[k + m[h]];
            let e = target - est.predict((k + m[h]) as f64 / s.rate_hz);
            e2[h] += e * e;
            r2[h] += target * target;
            scored[h] += 1;
        }
    }
    let mut out = [Accuracy {
        accuracy: 0.0,
        rms_error: 0.0,
        rms_reference: 0.0,
        scored: 0,
        posterior: 0.0,
        ahead_samples: 0,
    }; H];
    for h in 0..H {
        if scored[h] == 0 || r2[h] <= 0.0 {
            return Err(EstimatorError::new(
                "accuracy.skip_s",
                format!(
                    "accuracy.skip_s = {} leaves no scored sample with a non-zero reference \
                     ({} samples at {} Hz, horizon {} samples)",
                    s.skip_s,
                    samples.len(),
                    s.rate_hz,
                    m[h]
                ),
            ));
        }
        let n = scored[h] as f64;
        let (rms_error, rms_reference) = ((e2[h] / n).sqrt(), (r2[h] / n).sqrt());
        out[h] = Accuracy {
            accuracy: 1.0 - rms_error / rms_reference,
            rms_error,
            rms_reference,
            scored: scored[h],
            posterior: if q2[h] > 0.0 {
                1.0 - (p2[h] / q2[h]).sqrt()
            } else {
                0.0
            },
            ahead_samples: m[h],
        };
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use core::f64::consts::TAU;

    #[test]
    fn reference_keeps_the_band_without_phase() {
        let rate = 100.0;
        let x: Vec<f64> = (0..3000)
            .map(|k| {
                let t = k as f64 / rate;
                50.0 + 20.0 * t + 3.0 * (TAU * 0.2 * t).sin() + (TAU * 5.0 * t).sin()
            })
            .collect();
        let r = tremor_reference(&x, rate, (2.0, 13.0)).unwrap();
        // Mid-record: the 5 Hz sine, unshifted (within the filters' passband ripple).
        let worst = (1000..2000)
            .map(|k| (r[k] - (TAU * 5.0 * k as f64 / rate).sin()).abs())
            .fold(0.0, f64::max);
        assert!(worst < 0.01, "{worst}");
        assert!(tremor_reference(&x, rate, (2.0, 60.0)).is_err());
        assert_eq!(
            tremor_reference(&[1.0, f64::NAN], rate, (2.0, 13.0))
                .unwrap_err()
                .setting(),
            "accuracy.samples"
        );
    }
}
