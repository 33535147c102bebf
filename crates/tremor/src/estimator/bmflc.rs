//! BMFLC: the band-limited multiple Fourier linear combiner with the LMS update (Veluvolu and
//! Ang, "Estimation of physiological tremor from accelerometers for real-time applications",
//! *Sensors* 11 (2011) 3020-3036).
//!
//! The model (the paper's eq. 13) is
//! `y(t) ~ sum_i w_i sin(2 pi f_i t) + w_{i+n} cos(2 pi f_i t)` with `f_i = f_min + i df`,
//! `i = 0..n`, and each sample updates `w += 2 mu x (y - w'x)` (LMS).
//!
//! One extension, on by default and off in [`BmflcSettings::plain`]: **guard bands** (as in the
//! enhanced BMFLC of Veluvolu et al., which fits voluntary and tremor bands together): the grid
//! continues below and above the band (default 0-2 Hz and 13-20 Hz; the 0 Hz cosine is the
//! offset). Those weights are fitted like the others but left out of the estimate, so offsets,
//! drift, voluntary motion and fast noise are modelled instead of leaking into it.
//!
//! With `N` frequencies in all, `x'x = N`, so LMS is stable for `0 < mu < 1/N`.
//!
//! LMS-BMFLC is a weak *predictor*: on the recorded tremor its one-step-ahead prediction is worse
//! than repeating the last sample, and at 40 ms worse than predicting zero (figures in
//! docs/performance.md): a correction at `t` reaches `t + tau` through the kernel
//! `sum_i cos(w_i tau)` of the band, negative at 40 ms for 2-13 Hz. Its a-posteriori fit (`predict(t)` right after
//! `update(t, y)`) is good, which is what the literature's 90-98 % figures measure. Prefer
//! [`super::KalmanBmflc`] or [`super::Wflc`] for predictions; shaping the LMS steps by the
//! fitted spectrum (as the KF does with its process noise) was tried and makes the LMS weights
//! wander.
//!
//! # Frequency response of the plain LMS-BMFLC
//!
//! For uniform sampling the plain LMS loop is a linear time-invariant filter (Glover 1977): each
//! frequency is an undamped resonator `G_i(z) = 2 mu (z cos th_i - 1) / (z^2 - 2 z cos th_i + 1)`
//! (`th_i = 2 pi f_i h`), and the one-step prediction is `G / (1 + G) y`, `G = sum_i G_i`. On the
//! unit circle `G = -N mu + j mu sum_i sin th / (cos th - cos th_i)`, so:
//!
//! * on a grid frequency the steady-state error vanishes (but slowly: with 45 frequencies,
//!   `mu = 0.008` at 500 Hz, it is still 10 % after 6 s and ~1 % after a minute); between two,
//!   the residual is about `1 / (K |cot(pi x)|)` with `x` the fractional offset and
//!   `K = mu f_s / (2 df)`; a stationary sinusoid midway between grid frequencies is **not**
//!   tracked at all (the neighbours' responses cancel);
//! * outside the band the resonators' tails add up: a larger `mu` tracks better and leaks more
//!   (an offset leaks as `-N mu / (1 - N mu)` without the 0 Hz guard).
//!
//! `mu` acts per sample: the behaviour depends on `mu f_s`. The default is tuned for 500 Hz;
//! [`BmflcSettings::for_rate`] rescales it.
//!
//! # Cost
//!
//! Per sample about `14 N` flops (`N` frequencies with the guards) and one
//! `sincos` (the round-robin refresh of the phasor bank, see the `phasors` module); a prediction
//! horizon of `L` points costs about `3 n L` flops (`n` in the band) and at most 4 `sincos`.

use super::regressors::Regressors;
use super::{axpy, dot, EstimatorError, Grid, GridSpec, TremorEstimator};
use alloc::format;
use alloc::vec;
use alloc::vec::Vec;

/// Most frequencies (band and guards) a [`Bmflc`] may have.
pub const BMFLC_MAX_FREQUENCIES: usize = 1024;

/// BMFLC settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BmflcSettings {
    /// Lowest frequency of the band \[Hz\], in `(0, 200]`. Default 2 Hz.
    pub f_min_hz: f64,
    /// Highest frequency \[Hz\], in `[f_min_hz, 200]`. Default 13 Hz: the band covers
    /// Parkinsonian (3-6 Hz) and essential (4-12 Hz) tremor.
    pub f_max_hz: f64,
    /// Frequency spacing `df` \[Hz\], in `(0, 5]`; the band's grid is `f_min + i df` up to
    /// `f_max` (with the guards at most 1024 frequencies). Default 0.25 Hz (45 in 2-13 Hz).
    pub spacing_hz: f64,
    /// Lower guard band \[Hz\], in `[0, f_min_hz]`, or `None` for none: the grid continues
    /// down from `f_min_hz` in steps of `spacing_hz` to this frequency, those weights fitted but
    /// not part of the estimate; with 0, a 0 Hz regressor (the offset) is always included.
    /// Default `Some(0.0)`.
    pub guard_min_hz: Option<f64>,
    /// Upper guard band \[Hz\], in `[f_max_hz, 200]` (below half the sampling rate), or `None`.
    /// Default `Some(20.0)`.
    pub guard_max_hz: Option<f64>,
    /// LMS gain per sample, in `(0, 1/N)` (`N` frequencies with the guards). Default 0.002,
    /// tuned for 500 Hz (scale it with `500 / f_s`: [`BmflcSettings::for_rate`]).
    pub mu: f64,
}

impl Default for BmflcSettings {
    fn default() -> Self {
        Self {
            f_min_hz: 2.0,
            f_max_hz: 13.0,
            spacing_hz: 0.25,
            guard_min_hz: Some(0.0),
            guard_max_hz: Some(20.0),
            mu: 0.002,
        }
    }
}

impl BmflcSettings {
    /// The plain BMFLC of the paper: the default band and `mu`, no guard bands.
    pub fn plain() -> Self {
        Self {
            guard_min_hz: None,
            guard_max_hz: None,
            ..Self::default()
        }
    }

    /// These settings with `mu` scaled from 500 Hz to `rate_hz` (the same behaviour in
    /// seconds), capped at `0.5 / N` (half the stability limit: beyond it the loop no longer
    /// behaves like its per-second equivalent and the fit degrades).
    pub fn for_rate(self, rate_hz: f64) -> Self {
        let n = self.grid().build().map_or(1, |g| g.freqs.len()) as f64;
        Self {
            mu: (self.mu * 500.0 / rate_hz).min(0.5 / n),
            ..self
        }
    }

    fn grid(&self) -> GridSpec {
        GridSpec {
            keys: [
                "bmflc.f_min_hz",
                "bmflc.f_max_hz",
                "bmflc.spacing_hz",
                "bmflc.guard_min_hz",
                "bmflc.guard_max_hz",
            ],
            f_min_hz: self.f_min_hz,
            f_max_hz: self.f_max_hz,
            spacing_hz: self.spacing_hz,
            guard_min_hz: self.guard_min_hz,
            guard_max_hz: self.guard_max_hz,
            max_n: BMFLC_MAX_FREQUENCIES,
        }
    }
}

/// The BMFLC (LMS) tremor estimator; see the module docs.
#[derive(Debug, Clone)]
pub struct Bmflc {
    settings: BmflcSettings,
    grid: Grid,
    /// `[w_sin, w_cos]` of the band, then of the guards.
    w: Vec<f64>,
    regs: Regressors,
}

impl Bmflc {
    /// A BMFLC with validated settings (errors name the setting, e.g. `bmflc.mu`).
    pub fn new(settings: BmflcSettings) -> Result<Self, EstimatorError> {
        let s = &settings;
        let grid = s.grid().build()?;
        let n = grid.freqs.len();
        if !(s.mu > 0.0 && s.mu < 1.0 / n as f64) {
            return Err(EstimatorError::new(
                "bmflc.mu",
                format!(
                    "bmflc.mu = {} must be in (0, 1/N) = (0, {:.4e}) for N = {n} frequencies \
                     (band and guards; LMS stability)",
                    s.mu,
                    1.0 / n as f64
                ),
            ));
        }
        Ok(Self {
            settings,
            regs: Regressors::new(&grid),
            w: vec![0.0; 2 * n],
            grid,
        })
    }

    /// The settings.
    pub fn settings(&self) -> &BmflcSettings {
        &self.settings
    }

    /// The band's frequencies `f_i` \[Hz\] (`n` of them; the guards excluded).
    pub fn frequencies(&self) -> &[f64] {
        &self.grid.freqs[..self.grid.n_out]
    }

    /// The band's weights, `2 n` of them as in the paper's eq. 13: `w[i]` multiplies
    /// `sin(2 pi f_i t)` and `w[i + n]` `cos(2 pi f_i t)`, `t` the update times (signal units).
    /// The estimate is exactly `sum_i w[i] sin(2 pi f_i t) + w[i + n] cos(2 pi f_i t)`.
    pub fn weights(&self) -> &[f64] {
        &self.w[..2 * self.grid.n_out]
    }

    /// The guard frequencies \[Hz\] (below the band ascending, then above).
    pub fn guard_frequencies(&self) -> &[f64] {
        &self.grid.freqs[self.grid.n_out..]
    }

    /// The guards' weights: `g` sines, then `g` cosines (`g` guard frequencies).
    pub fn guard_weights(&self) -> &[f64] {
        &self.w[2 * self.grid.n_out..]
    }

    /// The amplitude `sqrt(w_i^2 + w_{i+n}^2)` of band frequency `i` (signal units).
    pub fn amplitude(&self, i: usize) -> f64 {
        let n = self.grid.n_out;
        libm::hypot(self.w[i], self.w[i + n])
    }
}

impl TremorEstimator for Bmflc {
    fn update(&mut self, t: f64, y: f64) {
        if !self.regs.update(t, y) {
            return;
        }
        let x = self.regs.x();
        let e = y - dot(&self.w, x);
        axpy(2.0 * self.settings.mu * e, x, &mut self.w);
    }

    fn predict(&self, t_future: f64) -> f64 {
        let n = self.grid.n_out;
        let (ws, wc) = (&self.w[..n], &self.w[n..2 * n]);
        self.regs.bank.predict(ws, wc, 0..n, t_future)
    }

    fn predict_grid(&self, t0: f64, dt: f64, out: &mut [f64]) {
        let n = self.grid.n_out;
        let (ws, wc) = (&self.w[..n], &self.w[n..2 * n]);
        self.regs.bank.predict_grid(ws, wc, 0..n, (t0, dt), out);
    }

    fn reset(&mut self) {
        self.w.fill(0.0);
        self.regs.reset();
    }

    fn skipped(&self) -> u64 {
        self.regs.skipped()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use alloc::string::ToString;
    use core::f64::consts::TAU;

    /// The estimate is eq. 13 with the exposed weights and frequencies; the guards hold the
    /// offset.
    #[test]
    fn weights_follow_eq_13() {
        let mut b = Bmflc::new(BmflcSettings::default()).unwrap();
        for k in 0..2500 {
            let t = k as f64 / 500.0;
            b.update(t, 0.1 * libm::sin(TAU * 4.25 * t) + 0.5);
        }
        let (f, w, n) = (b.frequencies(), b.weights(), b.frequencies().len());
        assert_eq!((n, w.len(), b.guard_frequencies().len()), (45, 90, 36));
        let t = 2499.0 / 500.0 + 0.04;
        let eq13: f64 = (0..n)
            .map(|i| w[i] * libm::sin(TAU * f[i] * t) + w[i + n] * libm::cos(TAU * f[i] * t))
            .sum();
        assert!((b.predict(t) - eq13).abs() < 1e-12);
        // 4.25 Hz is band frequency 9: the largest amplitude (LMS spreads some over the
        // neighbours); the 0 Hz guard cosine (the first guard) holds the offset.
        let peak = (0..n).max_by(|&i, &j| b.amplitude(i).total_cmp(&b.amplitude(j)));
        assert_eq!(peak, Some(9));
        let g = b.guard_frequencies().len();
        assert_eq!(b.guard_frequencies()[0], 0.0);
        assert!(
            (b.guard_weights()[g] - 0.5).abs() < 0.05,
            "{}",
            b.guard_weights()[g]
        );
    }

    #[test]
    fn rejects_bad_settings() {
        let bad = |s: BmflcSettings| Bmflc::new(s).unwrap_err();
        let d = BmflcSettings::default();
        let e = bad(BmflcSettings {
            spacing_hz: 0.0,
            ..d
        });
        assert_eq!(e.to_string(), "bmflc.spacing_hz = 0 must be in (0, 5]");
        let e = bad(BmflcSettings { mu: 0.5, ..d });
        assert!(
            e.to_string()
                .starts_with("bmflc.mu = 0.5 must be in (0, 1/N)"),
            "{e}"
        );
        assert_eq!(
            bad(BmflcSettings { mu: f64::NAN, ..d }).setting(),
            "bmflc.mu"
        );
        assert_eq!(
            bad(BmflcSettings {
                f_min_hz: -1.0,
                ..d
            })
            .setting(),
            "bmflc.f_min_hz"
        );
        let e = bad(BmflcSettings {
            guard_min_hz: Some(3.0),
            ..d
        });
        assert_eq!(e.setting(), "bmflc.guard_min_hz");
        assert!(d.for_rate(100.0).mu > d.mu);
        assert!(Bmflc::new(d.for_rate(10.0)).is_ok());
        assert!(Bmflc::new(BmflcSettings::plain().for_rate(10.0)).is_ok());
    }
}
