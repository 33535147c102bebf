//! KF-BMFLC: the BMFLC's regressors with a Kalman filter (KF) estimating the weights, the
//! weights a random walk (the Kalman form of the BMFLC of Veluvolu and Ang; see also Veluvolu,
//! Tatinati, Hong and Ang, "Multistep prediction of physiological tremor for surgical robotics
//! applications", *IEEE Trans. Biomed. Eng.* 60 (2013) 3074-3082).
//!
//! Model: `w_{k+1} = w_k + v_k` (`2 N` weights: band and guard frequencies, the same regressors
//! and code as [`super::Bmflc`]), `cov v_k = diag(q_j)`, and `y_k = x_k' w_k + e_k`,
//! `var e_k = r`. Each sample: `P += diag(q_j)`; `u = P x`; `s = x'u + r`;
//! `w += u (y - x'w) / s`; `P -= u u' / s` (kept exactly symmetric).
//!
//! `q_j = q c_j` with the spectral-shaping factors `c_j` (see the `shaping` module; they average
//! 1), or `q_j = q` for every weight with `adapt_time_s = 0` (the plain random walk,
//! [`KalmanSettings::plain`] also without guard bands). The KF decorrelates neighbouring
//! frequencies through `P`, so unlike LMS it converges fast and tracks frequencies between grid
//! points. Only the ratios `q / r` (tracking speed) and `p0 / r` (start-up) matter, not the
//! signal's units: the gains do not depend on the data. `q` acts per sample: scale it with
//! `500 / f_s` ([`KalmanSettings::for_rate`]).
//!
//! # Cost, and the steady gain
//!
//! `O(N^2)` per sample: the product `P x` and the rank-one downdate of the `2N x 2N` covariance,
//! about `4 (2N)^2` flops (defaults, `N = 81`: ~105 k flops, tens of microseconds), and
//! `(2N)^2` doubles of memory (205 kB). Predictions cost as for the BMFLC. Without the guard
//! bands (`N = 45`) the update is ~3 times cheaper.
//!
//! Without shaping (`adapt_time_s = 0`) and for samples at a fixed rate the filter has a
//! steady-state gain: `steady_rate_hz = Some(f_s)` computes it once at construction (the
//! `steady` module derives it) and each sample then costs `O(N)` (about `10 N` flops). Gaps in
//! the samples are bridged exactly (the gain is rotated by the phasors of each sample's time);
//! only the optimality of the gain assumes the rate.

use super::regressors::Regressors;
use super::shaping::Shaping;
use super::steady::SteadyGain;
use super::{axpy, check_range, dot, EstimatorError, Grid, GridSpec, TremorEstimator};
use alloc::vec;
use alloc::vec::Vec;

/// Most frequencies (band and guards) a [`KalmanBmflc`] may have (the covariance has
/// `(2N)^2` entries).
pub const KALMAN_MAX_FREQUENCIES: usize = 128;

/// KF-BMFLC settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct KalmanSettings {
    /// Lowest frequency of the band \[Hz\], in `(0, 200]`. Default 2 Hz.
    pub f_min_hz: f64,
    /// Highest frequency \[Hz\], in `[f_min_hz, 200]`. Default 13 Hz.
    pub f_max_hz: f64,
    /// Frequency spacing \[Hz\], in `(0, 5]`, at most 128 frequencies with the guards. Default
    /// 0.25 Hz.
    pub spacing_hz: f64,
    /// Lower guard band \[Hz\], in `[0, f_min_hz]`, or `None` (see
    /// [`super::BmflcSettings::guard_min_hz`]). Default `Some(0.0)`.
    pub guard_min_hz: Option<f64>,
    /// Upper guard band \[Hz\], in `[f_max_hz, 200]`, or `None`. Default `Some(20.0)`.
    pub guard_max_hz: Option<f64>,
    /// Mean random-walk variance of a weight per sample (signal units squared), in
    /// `[0, 1e6 r]`. Default 1e-3 (with `r = 1`), tuned for 500 Hz.
    pub q: f64,
    /// Measurement noise variance (signal units squared), in `(0, 1e12]`. Default 1.
    pub r: f64,
    /// Initial variance of each weight, in `(0, 1e12 r]`. Default 0.1 (with `r = 1`).
    pub p0: f64,
    /// Time constant \[s\] of the power averages that shape the process noise, `>= 0`
    /// (0: `q` for every weight). Default 0.3 s.
    pub adapt_time_s: f64,
    /// Floor of the shaping factors relative to the strongest frequency's, in `[0, 1]`.
    /// Default 1e-3.
    pub adapt_floor: f64,
    /// Process-noise multiplier of the frequencies at or below `slow_max_hz` (guards in the
    /// voluntary band adapt faster and so take slow content the band would otherwise absorb),
    /// in `[1, 1e4]`. Default 1.
    pub slow_q_scale: f64,
    /// Highest frequency \[Hz\] `slow_q_scale` applies to, in `[0, f_min_hz)`. Default 0.
    pub slow_max_hz: f64,
    /// `Some(f_s)`: use the steady-state gain for samples at `f_s` \[Hz\] (`O(N)` per sample;
    /// needs `adapt_time_s = 0` and `q > 0`; `f_s` above twice the highest frequency). `None`
    /// (default): the time-varying gain.
    pub steady_rate_hz: Option<f64>,
}

impl Default for KalmanSettings {
    fn default() -> Self {
        Self {
            f_min_hz: 2.0,
            f_max_hz: 13.0,
            spacing_hz: 0.25,
            guard_min_hz: Some(0.0),
            guard_max_hz: Some(20.0),
            q: 1e-3,
            r: 1.0,
            p0: 0.1,
            adapt_time_s: 0.3,
            adapt_floor: 1e-3,
            slow_q_scale: 1.0,
            slow_max_hz: 0.0,
            steady_rate_hz: None,
        }
    }
}

impl KalmanSettings {
    /// The plain KF-BMFLC: the default band, `q`, `r` and `p0`, no guard bands, no shaping.
    pub fn plain() -> Self {
        Self {
            guard_min_hz: None,
            guard_max_hz: None,
            adapt_time_s: 0.0,
            ..Self::default()
        }
    }

    /// These settings with `q` scaled from 500 Hz to `rate_hz` (the same behaviour in seconds).
    pub fn for_rate(self, rate_hz: f64) -> Self {
        Self {
            q: self.q * 500.0 / rate_hz,
            ..self
        }
    }

    /// These settings for samples at `rate_hz` with the steady-state gain: `q` scaled as by
    /// [`KalmanSettings::for_rate`], no shaping, `steady_rate_hz = Some(rate_hz)`.
    pub fn steady(self, rate_hz: f64) -> Self {
        Self {
            adapt_time_s: 0.0,
            steady_rate_hz: Some(rate_hz),
            ..self.for_rate(rate_hz)
        }
    }
}

/// The KF-BMFLC tremor estimator; see the module docs.
#[derive(Debug, Clone)]
pub struct KalmanBmflc {
    settings: KalmanSettings,
    grid: Grid,
    /// `[w_sin, w_cos]` of the band, then of the guards.
    w: Vec<f64>,
    /// Covariance, `2N x 2N`, row-major (empty with the steady gain).
    p: Vec<f64>,
    u: Vec<f64>,
    shaping: Shaping,
    regs: Regressors,
    /// Random-walk variance per frequency and sample (`q`, times `slow_q_scale` where it
    /// applies).
    q: Vec<f64>,
    steady: Option<SteadyGain>,
}

impl KalmanBmflc {
    /// A KF-BMFLC with validated settings (errors name the setting, e.g. `kalman.q`).
    pub fn new(settings: KalmanSettings) -> Result<Self, EstimatorError> {
        let s = &settings;
        let grid = GridSpec {
            keys: [
                "kalman.f_min_hz",
                "kalman.f_max_hz",
                "kalman.spacing_hz",
                "kalman.guard_min_hz",
                "kalman.guard_max_hz",
            ],
            f_min_hz: s.f_min_hz,
            f_max_hz: s.f_max_hz,
            spacing_hz: s.spacing_hz,
            guard_min_hz: s.guard_min_hz,
            guard_max_hz: s.guard_max_hz,
            max_n: KALMAN_MAX_FREQUENCIES,
        }
        .build()?;
        check_range("kalman.r", s.r, (0.0, false), (1e12, true))?;
        check_range("kalman.q", s.q, (0.0, true), (1e6 * s.r, true))?;
        check_range("kalman.p0", s.p0, (0.0, false), (1e12 * s.r, true))?;
        check_range(
            "kalman.adapt_time_s",
            s.adapt_time_s,
            (0.0, true),
            (1e6, true),
        )?;
        check_range(
            "kalman.adapt_floor",
            s.adapt_floor,
            (0.0, true),
            (1.0, true),
        )?;
        check_range(
            "kalman.slow_q_scale",
            s.slow_q_scale,
            (1.0, true),
            (1e4, true),
        )?;
        check_range(
            "kalman.slow_max_hz",
            s.slow_max_hz,
            (0.0, true),
            (s.f_min_hz, false),
        )?;
        let q: Vec<f64> = grid
            .freqs
            .iter()
            .map(|f| {
                s.q * if *f <= s.slow_max_hz {
                    s.slow_q_scale
                } else {
                    1.0
                }
            })
            .collect();
        let steady = match s.steady_rate_hz {
            Some(_) if s.adapt_time_s != 0.0 => {
                return Err(EstimatorError::new(
                    "kalman.steady_rate_hz",
                    alloc::format!(
                        "kalman.steady_rate_hz needs kalman.adapt_time_s = 0 (it is {}): the \
                         shaped process noise changes the gain",
                        s.adapt_time_s
                    ),
                ))
            }
            Some(rate) => Some(SteadyGain::solve(&grid, rate, (&q, s.r, s.p0))?),
            None => None,
        };
        let nf = grid.freqs.len();
        let m = if steady.is_some() { 0 } else { 2 * nf };
        let mut est = Self {
            settings,
            regs: Regressors::new(&grid),
            w: vec![0.0; 2 * nf],
            p: vec![0.0; m * m],
            u: vec![0.0; m],
            shaping: Shaping::new(nf, s.adapt_time_s, s.adapt_floor),
            q,
            steady,
            grid,
        };
        est.reset_covariance();
        Ok(est)
    }

    fn reset_covariance(&mut self) {
        let m = self.u.len();
        self.p.fill(0.0);
        for i in 0..m {
            self.p[i * m + i] = self.settings.p0;
        }
    }

    /// The settings.
    pub fn settings(&self) -> &KalmanSettings {
        &self.settings
    }

    /// The band's frequencies \[Hz\] (`n`; the guards excluded).
    pub fn frequencies(&self) -> &[f64] {
        &self.grid.freqs[..self.grid.n_out]
    }

    /// The band's weights in the BMFLC layout (eq. 13): `w[i]` for `sin(2 pi f_i t)`,
    /// `w[i + n]` for the cosine.
    pub fn weights(&self) -> &[f64] {
        &self.w[..2 * self.grid.n_out]
    }

    /// The guard frequencies \[Hz\] (below the band ascending, then above).
    pub fn guard_frequencies(&self) -> &[f64] {
        &self.grid.freqs[self.grid.n_out..]
    }

    /// The guards' weights: `g` sines, then `g` cosines.
    pub fn guard_weights(&self) -> &[f64] {
        &self.w[2 * self.grid.n_out..]
    }

    /// The covariance of all `2N` weights (band sines, band cosines, guard sines, guard
    /// cosines), row-major; with the steady gain, the steady a-priori covariance in phasor
    /// coordinates (the `steady` module's; real parts at the cosine indices).
    pub fn covariance(&self) -> &[f64] {
        self.steady.as_ref().map_or(&self.p, |g| &g.covariance)
    }

    /// `P += diag(q_j)`; the 0 Hz sine weight (its regressor is always 0) is left alone.
    fn add_process_noise(&mut self) {
        let m = self.w.len();
        self.shaping.prepare();
        for j in 0..self.grid.freqs.len() {
            let qj = self.q[j] * self.shaping.factor(j);
            let (is, ic) = self.grid.pair(j);
            if self.grid.dc != Some(j) {
                self.p[is * m + is] += qj;
            }
            self.p[ic * m + ic] += qj;
        }
    }
}

impl TremorEstimator for KalmanBmflc {
    fn update(&mut self, t: f64, y: f64) {
        let prev = self.regs.last_time();
        if !self.regs.update(t, y) {
            return;
        }
        if let Some(gain) = &self.steady {
            let x = self.regs.x();
            gain.apply(&self.grid, y - dot(&self.w, x), x, &mut self.w);
            return;
        }
        let m = self.w.len();
        self.add_process_noise();
        let x = &self.regs.x()[..m];
        let u = &mut self.u[..m];
        for (i, ui) in u.iter_mut().enumerate() {
            *ui = dot(&self.p[i * m..(i + 1) * m], x);
        }
        let s = dot(x, u) + self.settings.r;
        if !(s.is_finite() && s > 0.0) {
            // Lost positive definiteness (not seen in practice): restart the covariance.
            self.reset_covariance();
            return;
        }
        let g = (y - dot(&self.w, x)) / s;
        axpy(g, u, &mut self.w);
        // P -= v v' with v = u / sqrt(s): v_i v_j == v_j v_i exactly, so P stays symmetric.
        let scale = 1.0 / libm::sqrt(s);
        for ui in u.iter_mut() {
            *ui *= scale;
        }
        for i in 0..m {
            axpy(-u[i], u, &mut self.p[i * m..(i + 1) * m]);
        }
        self.shaping
            .track(&self.w, &self.grid, prev.map_or(0.0, |p| t - p));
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
        self.shaping.reset();
        self.reset_covariance();
        self.regs.reset();
    }

    fn skipped(&self) -> u64 {
        self.regs.skipped()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use core::f64::consts::TAU;

    /// The covariance stays exactly symmetric with a positive diagonal over a long noisy run.
    #[test]
    fn covariance_stays_symmetric_positive() {
        let s = KalmanSettings {
            f_max_hz: 6.0,
            guard_max_hz: Some(8.0),
            ..Default::default()
        };
        let mut k = KalmanBmflc::new(s).unwrap();
        let mut seed = 1u64;
        for i in 0..20_000 {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            let noise = (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5;
            let t = i as f64 / 500.0;
            k.update(t, libm::sin(TAU * 4.0 * t) + noise);
        }
        let m = 2 * (k.frequencies().len() + k.guard_frequencies().len());
        let p = k.covariance();
        assert_eq!(p.len(), m * m);
        for i in 0..m {
            assert!(p[i * m + i] > 0.0);
            for j in 0..m {
                assert_eq!(p[i * m + j], p[j * m + i]);
            }
        }
    }

    /// The steady gain is the limit of the time-varying one: once the time-varying filter has
    /// converged both hold the same weights, on a noisy two-tone signal with a gap.
    #[test]
    fn steady_gain_is_the_converged_filter() {
        let base = KalmanSettings {
            f_min_hz: 2.5,
            spacing_hz: 0.5,
            adapt_time_s: 0.0,
            ..Default::default()
        };
        let mut tv = KalmanBmflc::new(base.for_rate(500.0)).unwrap();
        let mut st = KalmanBmflc::new(base.steady(500.0)).unwrap();
        let mut seed = 7u64;
        let mut worst = 0.0f64;
        for i in 0..15_000 {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            let noise = 0.1 * ((seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5);
            if (5000..5003).contains(&i) {
                continue;
            }
            let t = i as f64 / 500.0;
            let y = libm::sin(TAU * 4.2 * t) + 0.5 * libm::cos(TAU * 6.0 * t + 1.0) + noise;
            tv.update(t, y);
            st.update(t, y);
            if i >= 12_000 {
                for (a, b) in tv.w.iter().zip(&st.w) {
                    worst = worst.max((a - b).abs());
                }
            }
        }
        assert!(worst < 1e-6, "weights differ by {worst}");
        // The steady filter's weights move: it is not a frozen fit.
        assert!(st.weights().iter().any(|w| w.abs() > 0.1));
        assert!(st.covariance().len() == tv.covariance().len());
    }

    #[test]
    fn rejects_bad_settings() {
        let d = KalmanSettings::default();
        let bad = |s: KalmanSettings| KalmanBmflc::new(s).unwrap_err().setting();
        assert_eq!(bad(KalmanSettings { q: -1.0, ..d }), "kalman.q");
        assert_eq!(bad(KalmanSettings { r: 0.0, ..d }), "kalman.r");
        assert_eq!(
            bad(KalmanSettings {
                p0: f64::INFINITY,
                ..d
            }),
            "kalman.p0"
        );
        assert_eq!(
            bad(KalmanSettings {
                spacing_hz: 0.1,
                ..d
            }),
            "kalman.spacing_hz"
        );
        assert_eq!(
            bad(KalmanSettings {
                adapt_time_s: -1.0,
                ..d
            }),
            "kalman.adapt_time_s"
        );
        assert!(d.for_rate(100.0).q > d.q);
        assert_eq!(
            bad(KalmanSettings {
                steady_rate_hz: Some(500.0),
                ..d
            }),
            "kalman.steady_rate_hz"
        );
        assert_eq!(bad(d.steady(30.0)), "kalman.steady_rate_hz");
        assert_eq!(
            bad(KalmanSettings { q: 0.0, ..d }.steady(500.0)),
            "kalman.q"
        );
        assert!(KalmanBmflc::new(KalmanSettings::plain()).is_ok());
    }
}
