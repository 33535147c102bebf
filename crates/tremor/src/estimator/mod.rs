//! Real-time tremor estimators: one scalar channel in, the in-band (tremor) part of it out, now
//! and over a prediction horizon.
//!
//! Three estimators share the [`TremorEstimator`] interface:
//!
//! * [`Bmflc`]: the band-limited multiple Fourier linear combiner (BMFLC) with the
//!   least-mean-squares (LMS) update of Veluvolu and Ang, "Estimation of physiological tremor
//!   from accelerometers for real-time applications", *Sensors* 11 (2011) 3020-3036: sine and
//!   cosine regressors at `n` frequencies evenly over a band, `w += 2 mu x (y - w'x)`.
//! * [`Wflc`]: the weighted-frequency Fourier linear combiner (WFLC) of Riviere, Rader and
//!   Thakor, "Adaptive canceling of physiological tremor for improved precision in
//!   microsurgery", *IEEE Trans. Biomed. Eng.* 45 (1998) 839-846: one adaptive fundamental
//!   frequency with `M` harmonics.
//! * [`KalmanBmflc`]: the BMFLC's regressors with a Kalman filter (KF) in place of LMS, the
//!   weights a random walk (the Kalman form of the BMFLC of Veluvolu and co-workers).
//!
//! Two extensions, both documented where they act and both switched off by the `plain()`
//! settings: **guard bands** (the BMFLC grid continues below and above the band, down to
//! 0 Hz, as in the enhanced BMFLC; those weights are fitted but not estimated, so offsets,
//! drift, voluntary motion and fast noise do not leak into the estimate), and, for the KF,
//! **spectral shaping** of the process noise by the fitted power (without it predictions a few
//! tens of milliseconds ahead are worse than predicting zero; the `shaping` module explains
//! why).
//!
//! Which to use: for predictions, [`KalmanBmflc`] (best on synthetic and recorded tremor;
//! `O(N^2)` per sample with its time-varying gain and spectral shaping, `O(N)` with its
//! steady-state gain, [`KalmanSettings::steady`]), or [`Wflc`] (one dominant frequency, very
//! cheap). LMS-[`Bmflc`] is
//! cheap and its weights are the paper's amplitudes, but it converges slowly and predicts
//! poorly (the `accuracy` module's figures; its module docs give the reasons).
//!
//! The BMFLC regressors come from a phasor bank (rotation by the cached step rotation, one exact
//! `sincos` refresh per sample; see the `phasors` module), so an update costs one `sincos` and
//! a prediction horizon at most four. Maths use `libm`; nothing allocates after construction.
//! `accuracy` (feature `std`) measures prediction accuracy on recorded channels.
//!
//! Samples with a non-finite (or absurd: `|y| > 1e100`, `|t| > 1e9 s`) value or time, and
//! samples whose time does not increase, are skipped (the fit is left unchanged) and counted
//! ([`TremorEstimator::skipped`]); outputs are always finite.

use alloc::format;
use alloc::string::String;
use alloc::vec::Vec;
use core::fmt;

#[cfg(feature = "std")]
pub mod accuracy;
#[cfg(feature = "std")]
mod biquad;
pub mod bmflc;
mod clock;
pub mod kalman;
mod phasors;
mod regressors;
mod shaping;
mod steady;
pub mod wflc;

pub use bmflc::{Bmflc, BmflcSettings};
pub use kalman::{KalmanBmflc, KalmanSettings};
pub use wflc::{Wflc, WflcSettings};

/// A single-channel tremor estimator: it is fed samples in time order and predicts the in-band
/// part of the signal at any later time from its current fit. Object-safe (usable as
/// `Box<dyn TremorEstimator>`).
pub trait TremorEstimator {
    /// Feeds the sample `y` measured at time `t` \[s\] (`t` increasing). A sample with a
    /// non-finite `y` or `t` (or `|y| > MAX_ABS_SAMPLE`, `|t| > MAX_ABS_TIME`), or a `t` not
    /// after the last accepted sample's, is skipped: the fit is unchanged and
    /// [`TremorEstimator::skipped`] counts it.
    fn update(&mut self, t: f64, y: f64);

    /// The estimate of the in-band signal at `t_future` \[s\] (normally `>=` the last update's
    /// `t`) from the current fit; 0 before the first sample or for a `t_future` that is not
    /// finite or beyond `MAX_ABS_TIME`.
    fn predict(&self, t_future: f64) -> f64;

    /// Predictions at `t0, t0 + dt, ..., t0 + (len - 1) dt` into `out` (the default calls
    /// [`TremorEstimator::predict`]; the estimators here override it with phasor rotation, so a
    /// whole horizon costs at most four `sincos`). Zeros when `t0` or `dt` is not finite or
    /// beyond `MAX_ABS_TIME`.
    fn predict_grid(&self, t0: f64, dt: f64, out: &mut [f64]) {
        for (k, o) in out.iter_mut().enumerate() {
            *o = self.predict(t0 + k as f64 * dt);
        }
    }

    /// Forgets the fit (and the sample count), as if newly constructed.
    fn reset(&mut self);

    /// How many samples were skipped (non-finite, or time not increasing) since construction or
    /// the last [`TremorEstimator::reset`].
    fn skipped(&self) -> u64;
}

/// A setting is out of range: [`EstimatorError::setting`] names it (e.g. `bmflc.spacing_hz`)
/// and the message gives its value and the allowed range.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct EstimatorError {
    setting: &'static str,
    message: String,
}

impl EstimatorError {
    /// An error about `setting` with the full `message`.
    pub(crate) fn new(setting: &'static str, message: String) -> Self {
        Self { setting, message }
    }

    /// The setting's key, `estimator.field` (e.g. `bmflc.mu`).
    pub fn setting(&self) -> &'static str {
        self.setting
    }
}

impl fmt::Display for EstimatorError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.message)
    }
}

impl core::error::Error for EstimatorError {}

/// Checks `lo < value < hi` (`lo <= value` when `lo_closed`, `value <= hi` when `hi_closed`);
/// the error reads e.g. `bmflc.spacing_hz = 0 must be in (0, 5]`. NaN always fails.
pub(crate) fn check_range(
    setting: &'static str,
    value: f64,
    (lo, lo_closed): (f64, bool),
    (hi, hi_closed): (f64, bool),
) -> Result<(), EstimatorError> {
    let above = if lo_closed { value >= lo } else { value > lo };
    let below = if hi_closed { value <= hi } else { value < hi };
    if above && below {
        Ok(())
    } else {
        let (l, r) = (
            if lo_closed { '[' } else { '(' },
            if hi_closed { ']' } else { ')' },
        );
        Err(EstimatorError::new(
            setting,
            format!("{setting} = {value} must be in {l}{lo}, {hi}{r}"),
        ))
    }
}

/// Largest sample magnitude accepted (signal units); larger samples are skipped like
/// non-finite ones (they could only overflow the fit).
pub const MAX_ABS_SAMPLE: f64 = 1e100;

/// Largest time magnitude accepted \[s\] (31 years); samples at later times are skipped and
/// predictions there are 0.
pub const MAX_ABS_TIME: f64 = 1e9;

/// Whether `y` is a usable sample value.
#[inline]
pub(crate) fn valid_sample(y: f64) -> bool {
    y.abs() <= MAX_ABS_SAMPLE
}

/// Whether `t` is a usable time.
#[inline]
pub(crate) fn valid_time(t: f64) -> bool {
    t.abs() <= MAX_ABS_TIME
}

/// Highest frequency a band may reach \[Hz\].
pub const MAX_BAND_HZ: f64 = 200.0;

/// The `n` frequencies `f_min_hz + i spacing_hz` (`i = 0..n`) up to `f_max_hz` (included when it
/// lies on the grid, to within 1e-9 of a spacing) \[Hz\]: the BMFLC's grid.
pub fn grid_frequencies(f_min_hz: f64, f_max_hz: f64, spacing_hz: f64) -> Vec<f64> {
    let n = grid_len(f_min_hz, f_max_hz, spacing_hz);
    (0..n).map(|i| f_min_hz + i as f64 * spacing_hz).collect()
}

fn grid_len(f_min_hz: f64, f_max_hz: f64, spacing_hz: f64) -> usize {
    let span = (f_max_hz - f_min_hz) / spacing_hz;
    if span.is_finite() && span >= 0.0 {
        libm::floor(span + 1e-9) as usize + 1
    } else {
        0
    }
}

/// A BMFLC grid: the output (tremor) band and the guard bands around it, all on one spacing.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Grid {
    /// The output band's `n` frequencies (uniform), then the guard frequencies (below, then
    /// above) \[Hz\].
    pub(crate) freqs: Vec<f64>,
    /// How many of `freqs` are the output band.
    pub(crate) n_out: usize,
    /// Index into `freqs` of a 0 Hz guard frequency (its sine regressor is always 0).
    pub(crate) dc: Option<usize>,
}

impl Grid {
    /// Indices in the weight / regressor vector of frequency `j`'s sine and cosine:
    /// `[sin (band), cos (band), sin (guards), cos (guards)]`.
    pub(crate) fn pair(&self, j: usize) -> (usize, usize) {
        let (n, g) = (self.n_out, self.freqs.len() - self.n_out);
        if j < n {
            (j, n + j)
        } else {
            (2 * n + (j - n), 2 * n + g + (j - n))
        }
    }
}

/// The settings of a BMFLC grid (all \[Hz\]) and their keys, in the order `f_min_hz`,
/// `f_max_hz`, `spacing_hz`, `guard_min_hz`, `guard_max_hz`.
pub(crate) struct GridSpec {
    pub(crate) keys: [&'static str; 5],
    pub(crate) f_min_hz: f64,
    pub(crate) f_max_hz: f64,
    pub(crate) spacing_hz: f64,
    pub(crate) guard_min_hz: Option<f64>,
    pub(crate) guard_max_hz: Option<f64>,
    /// Most frequencies in all.
    pub(crate) max_n: usize,
}

impl GridSpec {
    /// Validates the settings and builds the grid.
    pub(crate) fn build(&self) -> Result<Grid, EstimatorError> {
        let [k_min, k_max, k_spacing, k_gmin, k_gmax] = self.keys;
        let (lo, hi, df) = (self.f_min_hz, self.f_max_hz, self.spacing_hz);
        check_range(k_min, lo, (0.0, false), (MAX_BAND_HZ, true))?;
        check_range(k_max, hi, (lo, true), (MAX_BAND_HZ, true))?;
        check_range(k_spacing, df, (0.0, false), (5.0, true))?;
        if let Some(g) = self.guard_min_hz {
            check_range(k_gmin, g, (0.0, true), (lo, true))?;
        }
        if let Some(g) = self.guard_max_hz {
            check_range(k_gmax, g, (hi, true), (MAX_BAND_HZ, true))?;
        }
        let out = grid_frequencies(lo, hi, df);
        let (n_out, top) = (out.len(), out[out.len() - 1]);
        // Guards: the grid continued down to guard_min (0 Hz always included when it is 0) and
        // up to guard_max.
        let eps = 1e-9 * df;
        let mut below: Vec<f64> = Vec::new();
        if let Some(g) = self.guard_min_hz {
            let steps = libm::floor((lo - g) / df + 1e-9) as usize;
            below.extend((1..=steps).rev().map(|k| (lo - k as f64 * df).max(0.0)));
            if g == 0.0 && below.first().is_none_or(|f| *f > eps) {
                below.insert(0, 0.0);
            }
            if let Some(f) = below.first_mut() {
                if *f <= eps {
                    *f = 0.0;
                }
            }
        }
        let above = self
            .guard_max_hz
            .map_or(0, |g| libm::floor((g - top) / df + 1e-9) as usize);
        let total = n_out + below.len() + above;
        if total > self.max_n {
            return Err(EstimatorError::new(
                k_spacing,
                format!(
                    "{k_spacing} = {df} gives {total} frequencies ({n_out} over {lo}-{hi} Hz, {} \
                     in the guard bands); it must give at most {}",
                    below.len() + above,
                    self.max_n
                ),
            ));
        }
        let dc = (below.first() == Some(&0.0)).then_some(n_out);
        let mut freqs = out;
        freqs.extend(below);
        freqs.extend((1..=above).map(|k| top + k as f64 * df));
        Ok(Grid { freqs, n_out, dc })
    }

    /// A spec with test keys (`k.f_min_hz`, ...), at most 1024 frequencies.
    #[cfg(test)]
    pub(crate) fn test(lo: f64, hi: f64, df: f64, gmin: Option<f64>, gmax: Option<f64>) -> Self {
        Self {
            keys: [
                "k.f_min_hz",
                "k.f_max_hz",
                "k.spacing_hz",
                "k.gmin",
                "k.gmax",
            ],
            f_min_hz: lo,
            f_max_hz: hi,
            spacing_hz: df,
            guard_min_hz: gmin,
            guard_max_hz: gmax,
            max_n: 1024,
        }
    }
}

/// `a . b` with four accumulators (vectorisable; fixed summation order).
#[inline]
pub(crate) fn dot(a: &[f64], b: &[f64]) -> f64 {
    let mut acc = [0.0; 4];
    let (ca, cb) = (a.chunks_exact(4), b.chunks_exact(4));
    let (ra, rb) = (ca.remainder(), cb.remainder());
    for (x, y) in ca.zip(cb) {
        for l in 0..4 {
            acc[l] += x[l] * y[l];
        }
    }
    let mut s = (acc[0] + acc[2]) + (acc[1] + acc[3]);
    for (x, y) in ra.iter().zip(rb) {
        s += x * y;
    }
    s
}

/// `y += a x`.
#[inline]
pub(crate) fn axpy(a: f64, x: &[f64], y: &mut [f64]) {
    for (yi, xi) in y.iter_mut().zip(x) {
        *yi += a * xi;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use alloc::string::ToString;

    #[test]
    fn grid_includes_both_ends() {
        let f = grid_frequencies(2.0, 13.0, 0.25);
        assert_eq!(f.len(), 45);
        assert_eq!(f[0], 2.0);
        assert!((f[44] - 13.0).abs() < 1e-12);
        assert_eq!(grid_frequencies(2.0, 2.0, 0.1), [2.0]);
        assert_eq!(grid_frequencies(2.0, 2.24, 0.25).len(), 1);
    }

    #[test]
    fn range_messages_name_the_setting_and_range() {
        let e = check_range("bmflc.spacing_hz", 0.0, (0.0, false), (5.0, true)).unwrap_err();
        assert_eq!(e.to_string(), "bmflc.spacing_hz = 0 must be in (0, 5]");
        assert_eq!(e.setting(), "bmflc.spacing_hz");
        assert!(check_range("x", f64::NAN, (0.0, true), (1.0, true)).is_err());
        assert!(check_range("x", 1.0, (0.0, true), (1.0, true)).is_ok());
        let spec = |lo, hi, df, gmin| GridSpec::test(lo, hi, df, gmin, Some(20.0));
        let e = spec(2.0, 13.0, 1e-3, None).build().unwrap_err();
        assert!(
            e.to_string().contains("18001 frequencies (11001 over"),
            "{e}"
        );
        assert_eq!(
            spec(2.0, 13.0, 0.25, Some(2.5))
                .build()
                .unwrap_err()
                .setting(),
            "k.gmin"
        );
        let e = GridSpec::test(2.0, 13.0, 0.25, None, Some(10.0))
            .build()
            .unwrap_err();
        assert_eq!(e.to_string(), "k.gmax = 10 must be in [13, 200]");
        let e = spec(7.0, 2.0, 0.25, None).build().unwrap_err();
        assert_eq!(e.to_string(), "k.f_max_hz = 2 must be in [7, 200]");
        let g = spec(2.0, 13.0, 0.25, Some(0.0)).build().unwrap();
        assert_eq!((g.freqs.len(), g.n_out, g.dc), (45 + 8 + 28, 45, Some(45)));
        assert_eq!(&g.freqs[44..47], &[13.0, 0.0, 0.25]);
        assert_eq!(g.freqs[52], 1.75);
        assert!((g.freqs[80] - 20.0).abs() < 1e-12);
        assert_eq!(
            (g.pair(3), g.pair(45), g.pair(80)),
            ((3, 48), (90, 126), (125, 161))
        );
        // Off the spacing: the steps down stop above 0 Hz, and 0 Hz is added.
        let g = spec(2.1, 3.0, 0.25, Some(0.0)).build().unwrap();
        assert_eq!(g.dc, Some(4));
        assert_eq!(g.freqs[4..6], [0.0, 2.1 - 8.0 * 0.25]);
        let g = GridSpec::test(2.0, 3.0, 0.5, None, None).build().unwrap();
        assert_eq!((g.freqs.len(), g.dc), (3, None));
    }

    #[test]
    fn dot_and_axpy() {
        let a: Vec<f64> = (0..11).map(|i| i as f64).collect();
        let b: Vec<f64> = (0..11).map(|i| 1.0 + i as f64).collect();
        let want: f64 = a.iter().zip(&b).map(|(x, y)| x * y).sum();
        assert_eq!(dot(&a, &b), want);
        let mut y = b.clone();
        axpy(2.0, &a, &mut y);
        assert_eq!(y[10], 11.0 + 20.0);
    }
}
