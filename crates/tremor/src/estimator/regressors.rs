//! The BMFLC regressors shared by [`super::Bmflc`] and [`super::KalmanBmflc`]: sample-time
//! checks, the phasor bank, and the optional high-pass pre-filter with its exact compensation
//! (filtered-reference form).
//!
//! With the pre-filter `H`, the fit is `H y ~ sum_i w_i (H x_i)`. For a regressor pair at `w_i`
//! the filtered regressors are, in steady state, the pair rotated and scaled by
//! `H(e^{j w_i h}) = a_i + j b_i`: `H sin = a_i sin + b_i cos`, `H cos = a_i cos - b_i sin`
//! (four flops per frequency, no filter state per regressor). The weights then describe the
//! unfiltered signal, and the estimate `w'x` has no filter lag, while whatever `H` removes
//! (offset, drift, slow voluntary motion) never reaches the fit.

use super::clock::SampleClock;
use super::phasors::PhasorBank;
use super::Grid;
use alloc::vec;
use alloc::vec::Vec;

/// Regressors at the last accepted sample, ready for a weight update.
#[derive(Debug, Clone)]
pub(crate) struct Regressors {
    pub(crate) bank: PhasorBank,
    n_out: usize,
    clock: SampleClock,
    /// `[sin (output band), cos (output band), sin (guards), cos (guards)]`.
    x: Vec<f64>,
    skipped: u64,
}

impl Regressors {
    /// Regressors on `grid`.
    pub(crate) fn new(grid: &Grid) -> Self {
        Self {
            bank: PhasorBank::new(&grid.freqs, grid.n_out),
            n_out: grid.n_out,
            clock: SampleClock::default(),
            x: vec![0.0; 2 * grid.freqs.len()],
            skipped: 0,
        }
    }

    /// The last accepted sample's time \[s\].
    pub(crate) fn last_time(&self) -> Option<f64> {
        self.clock.last()
    }

    /// Samples skipped so far.
    pub(crate) fn skipped(&self) -> u64 {
        self.skipped
    }

    /// Forgets everything (the skip count too).
    pub(crate) fn reset(&mut self) {
        self.bank.reset();
        self.clock.reset();
        self.skipped = 0;
    }

    /// Accepts the sample and returns `true` with [`Regressors::x`] at `t`, or skips and counts
    /// it (`false`: `y` or `t` non-finite or out of range, or `t` not after the last accepted
    /// time).
    pub(crate) fn update(&mut self, t: f64, y: f64) -> bool {
        if !super::valid_sample(y) {
            self.skipped += 1;
            return false;
        }
        let Some(step) = self.clock.advance(t, self.bank.omega_max()) else {
            self.skipped += 1;
            return false;
        };
        self.bank.advance(t, step);
        let (s, c) = (self.bank.sin(), self.bank.cos());
        let (n, m) = (self.n_out, s.len());
        let (out, guard) = self.x.split_at_mut(2 * n);
        out[..n].copy_from_slice(&s[..n]);
        out[n..].copy_from_slice(&c[..n]);
        guard[..m - n].copy_from_slice(&s[n..]);
        guard[m - n..].copy_from_slice(&c[n..]);
        true
    }

    /// The regressors: `[sin (output band), cos (output band), sin (guards), cos (guards)]`.
    pub(crate) fn x(&self) -> &[f64] {
        &self.x
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::estimator::GridSpec;
    use core::f64::consts::TAU;

    #[test]
    fn layout_and_skips() {
        let grid = GridSpec::test(2.0, 4.0, 0.5, Some(1.0), Some(4.5))
            .build()
            .unwrap();
        assert_eq!(grid.freqs, [2.0, 2.5, 3.0, 3.5, 4.0, 1.0, 1.5, 4.5]);
        let mut r = Regressors::new(&grid);
        assert!(r.update(0.25, 1.0));
        let x = r.x();
        for (j, f) in grid.freqs.iter().enumerate() {
            let (is, ic) = grid.pair(j);
            let (s, c) = libm::sincos(TAU * f * 0.25);
            assert!((x[is] - s).abs() < 1e-15 && (x[ic] - c).abs() < 1e-15);
        }
        assert_eq!(r.skipped(), 0);
        assert!(!r.update(f64::NAN, 1.0));
        assert!(!r.update(0.3, f64::INFINITY));
        assert!(!r.update(0.2, 1.0));
        assert_eq!(r.skipped(), 3);
        assert_eq!(r.last_time(), Some(0.25));
        r.reset();
        assert_eq!((r.skipped(), r.last_time()), (0, None));
    }
}
