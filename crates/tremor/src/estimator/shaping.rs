//! Spectral shaping of the adaptation: each frequency's share of the adaptation (its LMS step in
//! [`super::Bmflc`], its process noise in [`super::KalmanBmflc`]) follows the power fitted at it.
//!
//! Why: with the same gain at every frequency, a correction made at time `t` reaches `t + tau`
//! through the band's kernel `sum_i cos(w_i tau)`, which for a wide band is small or negative at
//! tremor horizons (2-13 Hz: -0.22 of its peak at 40 ms), so predictions over a few tens of
//! milliseconds are worse than predicting zero. Weighting the gain by the fitted spectrum makes
//! the kernel the signal's own autocorrelation (the Wiener predictor's), and keeps the guard and
//! empty frequencies from absorbing what belongs to the tremor.
//!
//! Factor of frequency `j`: `c_j = N (p_j + floor p_max) / sum_k (p_k + floor p_max)`, with
//! `p_j` an exponential average (time constant `tau`) of `w_sin_j^2 + w_cos_j^2`; the factors
//! average 1, so the LMS stability bound `mu < 1/N` still holds. All 1 until power is fitted.

use super::Grid;
use alloc::vec;
use alloc::vec::Vec;

/// Per-frequency power averages and the current normalisation.
#[derive(Debug, Clone)]
pub(crate) struct Shaping {
    power: Vec<f64>,
    tau: f64,
    floor: f64,
    offset: f64,
    scale: f64,
}

impl Shaping {
    /// Shaping over `n` frequencies with the time constant `tau` \[s\] (0: off) and `floor`.
    pub(crate) fn new(n: usize, tau: f64, floor: f64) -> Self {
        Self {
            power: vec![0.0; n],
            tau,
            floor,
            offset: 0.0,
            scale: 0.0,
        }
    }

    /// Whether the gains are shaped.
    pub(crate) fn enabled(&self) -> bool {
        self.tau > 0.0
    }

    /// Recomputes the normalisation from the power averages (call before [`Shaping::factor`]).
    pub(crate) fn prepare(&mut self) {
        let n = self.power.len() as f64;
        let max = self.power.iter().fold(0.0, |m: f64, p| m.max(*p));
        self.offset = self.floor * max;
        let total = self.power.iter().sum::<f64>() + n * self.offset;
        self.scale = if total > 0.0 && total.is_finite() {
            n / total
        } else {
            0.0
        };
    }

    /// The factor of frequency `j` (1 while nothing is fitted).
    #[inline]
    pub(crate) fn factor(&self, j: usize) -> f64 {
        if self.scale > 0.0 {
            (self.power[j] + self.offset) * self.scale
        } else {
            1.0
        }
    }

    /// Updates the power averages from the weights `w` (layout of `grid`) after a step `dt`.
    pub(crate) fn track(&mut self, w: &[f64], grid: &Grid, dt: f64) {
        if !self.enabled() || dt.is_nan() || dt <= 0.0 {
            return;
        }
        let beta = (dt / self.tau).min(1.0);
        for (j, p) in self.power.iter_mut().enumerate() {
            let (is, ic) = grid.pair(j);
            *p += beta * (w[is] * w[is] + w[ic] * w[ic] - *p);
        }
    }

    /// Forgets the power.
    pub(crate) fn reset(&mut self) {
        self.power.fill(0.0);
        self.offset = 0.0;
        self.scale = 0.0;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::estimator::GridSpec;

    #[test]
    fn factors_follow_the_power_and_average_one() {
        let grid = GridSpec::test(2.0, 3.0, 0.5, None, None).build().unwrap();
        let mut s = Shaping::new(3, 0.1, 0.01);
        s.prepare();
        assert_eq!(s.factor(1), 1.0);
        // Weights: amplitude 2 at 2.5 Hz only; one time constant's worth of averaging.
        let w = [0.0, 2.0, 0.0, 0.0, 0.0, 0.0];
        s.track(&w, &grid, 0.1);
        s.prepare();
        let f: Vec<f64> = (0..3).map(|j| s.factor(j)).collect();
        assert!((f.iter().sum::<f64>() - 3.0).abs() < 1e-12);
        assert!((f[1] / f[0] - 101.0).abs() < 1e-9, "{f:?}");
        s.reset();
        s.prepare();
        assert_eq!(s.factor(0), 1.0);
        assert!(!Shaping::new(3, 0.0, 0.01).enabled());
    }
}
