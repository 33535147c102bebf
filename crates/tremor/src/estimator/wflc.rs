//! WFLC: the weighted-frequency Fourier linear combiner (Riviere, Rader and Thakor, "Adaptive
//! canceling of physiological tremor for improved precision in microsurgery", *IEEE Trans.
//! Biomed. Eng.* 45 (1998) 839-846).
//!
//! One adaptive fundamental `w0` with `M` harmonics: with the phase `phi_k = sum_j w0_j dt_j`,
//! `x_r = sin(r phi)`, `x_{M+r} = cos(r phi)` (`r = 1..M`), and the error
//! `e = y - w'x - w_b`, each sample updates (LMS)
//!
//! ```text
//! w0  += 2 mu0 e sum_r r (w_r x_{M+r} - w_{M+r} x_r) / P     (clamped to [f_min, f_max])
//! w   += 2 mu1 e x
//! w_b += 2 mu_b e                                             (bias weight, optional)
//! ```
//!
//! Deviations from the paper, to make the gains independent of the signal's units: `w0` is in
//! rad/s (the paper: rad/sample), and the frequency step is divided by `P`, an exponential
//! average (1 s) of `y^2`. The estimate is the harmonics without the bias. A constant offset
//! leaks into the estimate as about `M mu1 / (1 - M mu1)` without the bias weight (2 % with the
//! defaults), not at all with it.
//!
//! A single adaptive oscillator: it follows one dominant tremor frequency closely (and quickly
//! after a frequency change), but a sum of several in-band components is not represented, and
//! below the band the clamped `w0` sits at `f_min` and passes what lies near it. Choose `M` for
//! the signal: an unmodelled harmonic biases `w0` (4.5 Hz with a 9 Hz harmonic and `M = 1`:
//! 4.6 Hz), and more harmonics than the signal has can lock onto a sub-harmonic.
//!
//! Per sample: one `sincos` (the phase step) and `O(M)` flops; a prediction horizon costs two
//! `sincos` and `3 M L` flops.

use super::clock::{SampleClock, Step};
use super::{check_range, valid_time, EstimatorError, TremorEstimator, MAX_BAND_HZ};
use alloc::vec;
use alloc::vec::Vec;
use core::f64::consts::TAU;

/// Most harmonics a [`Wflc`] may have.
pub const WFLC_MAX_HARMONICS: usize = 16;

/// WFLC settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WflcSettings {
    /// Number of harmonics `M`, in `[1, 16]`. Default 1.
    pub harmonics: usize,
    /// Amplitude LMS gain per sample, in `(0, 1/M)`. Default 0.02 (tuned for 500 Hz).
    pub mu1: f64,
    /// Frequency gain \[rad/s per sample\], in `[0, 10]` (0: a fixed-frequency FLC). Default
    /// 0.03 (500 Hz; 0.1 tracks frequency steps faster but its jitter biases the estimate).
    pub mu0: f64,
    /// Bias-weight gain per sample, in `[0, 1)`; 0 (default) leaves the bias out.
    pub mu_b: f64,
    /// Initial fundamental frequency \[Hz\], in `[f_min_hz, f_max_hz]`. Default 5 Hz.
    pub f_init_hz: f64,
    /// Lowest fundamental frequency \[Hz\] (the clamp), in `(0, 200]`. Default 2 Hz.
    pub f_min_hz: f64,
    /// Highest fundamental frequency \[Hz\], in `[f_min_hz, 200]`; `M f_max` must stay below
    /// half the sampling rate. Default 13 Hz.
    pub f_max_hz: f64,
}

impl Default for WflcSettings {
    fn default() -> Self {
        Self {
            harmonics: 1,
            mu1: 0.02,
            mu0: 0.03,
            mu_b: 0.0,
            f_init_hz: 5.0,
            f_min_hz: 2.0,
            f_max_hz: 13.0,
        }
    }
}

impl WflcSettings {
    /// These settings with the gains scaled from 500 Hz to `rate_hz` (the same behaviour in
    /// seconds; `mu1` and `mu_b` capped at 90 % of their stability limits).
    pub fn for_rate(self, rate_hz: f64) -> Self {
        let scale = 500.0 / rate_hz;
        Self {
            mu1: (self.mu1 * scale).min(0.9 / self.harmonics.max(1) as f64),
            mu0: self.mu0 * scale,
            mu_b: (self.mu_b * scale).min(0.9),
            ..self
        }
    }
}

/// The WFLC tremor estimator; see the module docs.
#[derive(Debug, Clone)]
pub struct Wflc {
    settings: WflcSettings,
    /// `[w_sin (M), w_cos (M)]`.
    w: Vec<f64>,
    bias: f64,
    /// Fundamental \[rad/s\].
    omega0: f64,
    /// `e^{j phi}` at the last sample.
    phase: (f64, f64),
    clock: SampleClock,
    power: f64,
    xs: Vec<f64>,
    xc: Vec<f64>,
    skipped: u64,
}

impl Wflc {
    /// A WFLC with validated settings (errors name the setting, e.g. `wflc.mu0`).
    pub fn new(settings: WflcSettings) -> Result<Self, EstimatorError> {
        let s = &settings;
        if !(1..=WFLC_MAX_HARMONICS).contains(&s.harmonics) {
            return Err(EstimatorError::new(
                "wflc.harmonics",
                alloc::format!(
                    "wflc.harmonics = {} must be in [1, {WFLC_MAX_HARMONICS}]",
                    s.harmonics
                ),
            ));
        }
        check_range(
            "wflc.mu1",
            s.mu1,
            (0.0, false),
            (1.0 / s.harmonics as f64, false),
        )?;
        check_range("wflc.mu0", s.mu0, (0.0, true), (10.0, true))?;
        check_range("wflc.mu_b", s.mu_b, (0.0, true), (1.0, false))?;
        check_range(
            "wflc.f_min_hz",
            s.f_min_hz,
            (0.0, false),
            (MAX_BAND_HZ, true),
        )?;
        check_range(
            "wflc.f_max_hz",
            s.f_max_hz,
            (s.f_min_hz, true),
            (MAX_BAND_HZ, true),
        )?;
        check_range(
            "wflc.f_init_hz",
            s.f_init_hz,
            (s.f_min_hz, true),
            (s.f_max_hz, true),
        )?;
        Ok(Self::fresh(settings))
    }

    fn fresh(settings: WflcSettings) -> Self {
        let m = settings.harmonics;
        Self {
            settings,
            w: vec![0.0; 2 * m],
            bias: 0.0,
            omega0: TAU * settings.f_init_hz,
            phase: (1.0, 0.0),
            clock: SampleClock::default(),
            power: 0.0,
            xs: vec![0.0; m],
            xc: vec![0.0; m],
            skipped: 0,
        }
    }

    /// The settings.
    pub fn settings(&self) -> &WflcSettings {
        &self.settings
    }

    /// The current estimate of the fundamental (tremor) frequency \[Hz\].
    pub fn frequency_hz(&self) -> f64 {
        self.omega0 / TAU
    }

    /// The amplitude weights (signal units): `w[r-1]` multiplies `sin(r phi)`, `w[M+r-1]`
    /// `cos(r phi)`, `phi` the phase at the last sample.
    pub fn weights(&self) -> &[f64] {
        &self.w
    }

    /// The bias weight (signal units; not part of the estimate).
    pub fn bias(&self) -> f64 {
        self.bias
    }

    /// The LMS updates of the frequency, the weights and the bias against `y`.
    fn fit(&mut self, y: f64, first: bool) {
        let f = self.settings;
        let m = f.harmonics;
        // Regressors: the harmonics of the phase.
        let (mut c, mut s) = (1.0, 0.0);
        for r in 0..m {
            (c, s) = (
                c * self.phase.0 - s * self.phase.1,
                s * self.phase.0 + c * self.phase.1,
            );
            self.xs[r] = s;
            self.xc[r] = c;
        }
        let (ws, wc) = self.w.split_at_mut(m);
        let (mut est, mut z) = (0.0, 0.0);
        for r in 0..m {
            est += ws[r] * self.xs[r] + wc[r] * self.xc[r];
            // Frequency gradient, with the weights before their update (as in the paper).
            z += (r + 1) as f64 * (ws[r] * self.xc[r] - wc[r] * self.xs[r]);
        }
        let e = y - est - self.bias;
        let h = self.clock.step();
        let alpha = if first { 1.0 } else { h.min(1.0) };
        self.power += alpha * (y * y - self.power);
        if !first && self.power > f64::MIN_POSITIVE {
            let w0 = self.omega0 + 2.0 * f.mu0 * e * z / self.power;
            self.omega0 = w0.clamp(TAU * f.f_min_hz, TAU * f.f_max_hz);
        }
        let g = 2.0 * f.mu1 * e;
        for r in 0..m {
            ws[r] += g * self.xs[r];
            wc[r] += g * self.xc[r];
        }
        self.bias += 2.0 * f.mu_b * e;
    }

    /// The phase rotated by `(c, s)`.
    fn rotated(&self, (c, s): (f64, f64)) -> (f64, f64) {
        let p = self.phase;
        (p.0 * c - p.1 * s, p.1 * c + p.0 * s)
    }
}

impl TremorEstimator for Wflc {
    fn update(&mut self, t: f64, y: f64) {
        if !super::valid_sample(y) {
            self.skipped += 1;
            return;
        }
        let omega_max = TAU * self.settings.f_max_hz * self.settings.harmonics as f64;
        let prev = self.clock.last();
        let Some(step) = self.clock.advance(t, omega_max) else {
            self.skipped += 1;
            return;
        };
        let first = match (step, prev) {
            (Step::First, _) | (_, None) => {
                let (s, c) = libm::sincos(self.omega0 * t);
                self.phase = (c, s);
                true
            }
            (_, Some(prev)) => {
                // Advance the phase by w0 dt, renormalising to first order.
                let (s, c) = libm::sincos(self.omega0 * (t - prev));
                let (pc, ps) = self.rotated((c, s));
                let k = 1.5 - 0.5 * (pc * pc + ps * ps);
                self.phase = (pc * k, ps * k);
                false
            }
        };
        self.fit(y, first);
    }

    fn predict(&self, t_future: f64) -> f64 {
        let Some(last) = self.clock.last() else {
            return 0.0;
        };
        if !valid_time(t_future) {
            return 0.0;
        }
        let (s, c) = libm::sincos(self.omega0 * (t_future - last));
        let p = self.rotated((c, s));
        let m = self.settings.harmonics;
        let (mut c, mut s, mut acc) = (1.0, 0.0, 0.0);
        for r in 0..m {
            (c, s) = (c * p.0 - s * p.1, s * p.0 + c * p.1);
            acc += self.w[r] * s + self.w[m + r] * c;
        }
        acc
    }

    /// Per harmonic: the values at `t0` and `t0 + dt`, then the recurrence
    /// `v_{k+1} = 2 cos(r w0 dt) v_k - v_{k-1}`.
    fn predict_grid(&self, t0: f64, dt: f64, out: &mut [f64]) {
        out.fill(0.0);
        let Some(last) = self.clock.last() else {
            return;
        };
        if !valid_time(t0) || !valid_time(dt) || out.is_empty() {
            return;
        }
        let (s0, c0) = libm::sincos(self.omega0 * (t0 - last));
        let (sd, cd) = libm::sincos(self.omega0 * dt);
        let p0 = self.rotated((c0, s0));
        let m = self.settings.harmonics;
        let ((mut pc, mut ps), (mut zc, mut zs)) = ((1.0, 0.0), (1.0, 0.0));
        for r in 0..m {
            (pc, ps) = (pc * p0.0 - ps * p0.1, ps * p0.0 + pc * p0.1);
            (zc, zs) = (zc * cd - zs * sd, zs * cd + zc * sd);
            let (c1, s1) = (pc * zc - ps * zs, ps * zc + pc * zs);
            let (ws, wc) = (self.w[r], self.w[m + r]);
            let (mut v0, mut v1) = (ws * ps + wc * pc, ws * s1 + wc * c1);
            out[0] += v0;
            if let Some(o) = out.get_mut(1) {
                *o += v1;
            }
            for o in out.iter_mut().skip(2) {
                let v2 = 2.0 * zc * v1 - v0;
                *o += v2;
                (v0, v1) = (v1, v2);
            }
        }
    }

    fn reset(&mut self) {
        *self = Self::fresh(self.settings);
    }

    fn skipped(&self) -> u64 {
        self.skipped
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The frequency estimate converges onto a clean sinusoid's and respects the clamp.
    #[test]
    fn frequency_converges_and_is_clamped() {
        let mut w = Wflc::new(WflcSettings::default()).unwrap();
        for k in 0..2500 {
            let t = k as f64 / 500.0;
            w.update(t, 3.0 * libm::sin(TAU * 6.1 * t));
        }
        assert!(
            (w.frequency_hz() - 6.1).abs() < 0.01,
            "{}",
            w.frequency_hz()
        );
        let a = libm::hypot(w.weights()[0], w.weights()[1]);
        assert!((a - 3.0).abs() < 0.05, "{a}");
        let mut w = Wflc::new(WflcSettings {
            harmonics: 2,
            ..Default::default()
        })
        .unwrap();
        for k in 0..5000 {
            let t = k as f64 / 500.0;
            w.update(t, libm::sin(TAU * 30.0 * t));
        }
        assert!(
            (w.frequency_hz() - 13.0).abs() < 1e-9,
            "{}",
            w.frequency_hz()
        );
    }

    #[test]
    fn rejects_bad_settings() {
        let d = WflcSettings::default();
        let bad = |s: WflcSettings| Wflc::new(s).unwrap_err().setting();
        assert_eq!(bad(WflcSettings { harmonics: 0, ..d }), "wflc.harmonics");
        assert_eq!(bad(WflcSettings { mu1: 1.0, ..d }), "wflc.mu1");
        assert_eq!(bad(WflcSettings { mu0: -0.1, ..d }), "wflc.mu0");
        assert_eq!(bad(WflcSettings { mu_b: 1.0, ..d }), "wflc.mu_b");
        assert_eq!(
            bad(WflcSettings {
                f_init_hz: 1.0,
                ..d
            }),
            "wflc.f_init_hz"
        );
        assert_eq!(bad(WflcSettings { f_max_hz: 1.0, ..d }), "wflc.f_max_hz");
        assert!(d.for_rate(100.0).mu1 > d.mu1);
    }
}
