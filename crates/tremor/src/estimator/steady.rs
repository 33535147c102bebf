//! The steady-state gain of the KF-BMFLC ([`super::KalmanBmflc`] with `steady_rate_hz`).
//!
//! In phasor coordinates the KF-BMFLC is time-invariant. Write frequency `j`'s weights as
//! `a_j = w_cos_j - i w_sin_j` and its phasor `z_j = a_j e^{i w_j t}`: the sample is
//! `y = sum_j Re z_j + e`, a step `h` rotates every `z_j` by `e^{i w_j h}`, and the random walk
//! of the weights (the same variance `q` for a sine and its cosine) is a random walk of `z_j`
//! with the same covariance, since a rotation leaves `q I` unchanged. A time-invariant filter
//! sampled at a fixed rate has a steady-state Kalman gain `K` (the limit of the Riccati
//! recursion, computed here once), and the weight update at the sample time `t` is that gain
//! rotated back by the phasor `e^{-i w_j t}`:
//!
//! ```text
//! w_cos_j += e (K_re_j cos w_j t + K_im_j sin w_j t)
//! w_sin_j += e (K_re_j sin w_j t - K_im_j cos w_j t),    e = y - w'x
//! ```
//!
//! `O(N)` per sample instead of `O(N^2)`. The recursion in phasor coordinates is the
//! time-varying filter's recursion rotated, so once that filter has converged both give the
//! same weights (a test checks it); before that the steady gain adapts at its tracking rate
//! rather than the large start-up gains. A 0 Hz guard's sine weight is unobservable and not
//! driven (its regressor is always 0): its gain is 0.
//!
//! Layout: the gain and covariance use the weight vector's indices, `K_re_j` at frequency
//! `j`'s cosine index and `K_im_j` at its sine index.

use super::{axpy, check_range, EstimatorError, Grid};
use alloc::vec;
use alloc::vec::Vec;
use core::f64::consts::TAU;

/// Most Riccati iterations before the gain is declared not converged (a slow random walk,
/// `q / r` tiny, converges slowly).
const MAX_ITERATIONS: usize = 200_000;

/// Relative change of the gain between iterations below which it has converged.
const TOLERANCE: f64 = 1e-12;

/// The steady-state gain and the a-priori covariance it comes from (phasor coordinates).
#[derive(Debug, Clone)]
pub(crate) struct SteadyGain {
    /// `K` in the weight layout; see the module docs.
    pub(crate) gain: Vec<f64>,
    /// The steady a-priori covariance, `m x m` row-major.
    pub(crate) covariance: Vec<f64>,
}

impl SteadyGain {
    /// Iterates the Riccati recursion from `p0 I` for samples `1 / rate_hz` apart, process
    /// noise `q[j]` per weight of frequency `j` and sample, measurement noise `r`, until the
    /// gain converges.
    pub(crate) fn solve(
        grid: &Grid,
        rate_hz: f64,
        (q, r, p0): (&[f64], f64, f64),
    ) -> Result<Self, EstimatorError> {
        let f_top = grid.freqs.iter().fold(0.0, |m: f64, f| m.max(*f));
        check_range(
            "kalman.steady_rate_hz",
            rate_hz,
            (2.0 * f_top, false),
            (1e6, true),
        )?;
        if !q.iter().all(|q| *q > 0.0) {
            return Err(EstimatorError::new(
                "kalman.q",
                alloc::format!(
                    "kalman.q = {} must be > 0 for a steady gain (kalman.steady_rate_hz)",
                    q[0]
                ),
            ));
        }
        let m = 2 * grid.freqs.len();
        let pairs: Vec<(usize, usize)> = (0..grid.freqs.len()).map(|j| grid.pair(j)).collect();
        let rot: Vec<(f64, f64)> = grid
            .freqs
            .iter()
            .map(|f| libm::sincos(TAU * f / rate_hz))
            .map(|(s, c)| (c, s))
            .collect();
        let mut p = vec![0.0; m * m];
        for i in 0..m {
            p[i * m + i] = p0;
        }
        if let Some(j) = grid.dc {
            // The unobservable, undriven 0 Hz sine: keep it out of the recursion.
            p[pairs[j].0 * (m + 1)] = 0.0;
        }
        let (mut u, mut gain) = (vec![0.0; m], vec![0.0; m]);
        for _ in 0..MAX_ITERATIONS {
            // u = P H' (H picks the real parts, at the cosine indices).
            for (i, ui) in u.iter_mut().enumerate() {
                let row = &p[i * m..(i + 1) * m];
                *ui = pairs.iter().map(|&(_, ic)| row[ic]).sum();
            }
            let s = pairs.iter().map(|&(_, ic)| u[ic]).sum::<f64>() + r;
            let mut change = 0.0f64;
            let mut size = 0.0f64;
            for (g, ui) in gain.iter_mut().zip(&u) {
                let k = ui / s;
                change = change.max((k - *g).abs());
                size = size.max(k.abs());
                *g = k;
            }
            if change <= TOLERANCE * size {
                return Ok(Self {
                    gain,
                    covariance: p,
                });
            }
            // P -= u u' / s (as v v' with v = u / sqrt(s): exactly symmetric).
            let scale = 1.0 / libm::sqrt(s);
            for ui in u.iter_mut() {
                *ui *= scale;
            }
            for i in 0..m {
                axpy(-u[i], &u, &mut p[i * m..(i + 1) * m]);
            }
            rotate(&mut p, m, &pairs, &rot);
            for (j, &(is, ic)) in pairs.iter().enumerate() {
                if grid.dc != Some(j) {
                    p[is * m + is] += q[j];
                }
                p[ic * m + ic] += q[j];
            }
        }
        Err(EstimatorError::new(
            "kalman.q",
            alloc::format!(
                "the steady gain did not converge in {MAX_ITERATIONS} steps with kalman.q = \
                 {}, kalman.r = {r}: raise q / r",
                q[0]
            ),
        ))
    }

    /// Applies the gain for the innovation `e` at the sample whose regressors are `x`
    /// (`x[is] = sin w_j t`, `x[ic] = cos w_j t`) to the weights `w`.
    #[inline]
    pub(crate) fn apply(&self, grid: &Grid, e: f64, x: &[f64], w: &mut [f64]) {
        let (n, total) = (grid.n_out, grid.freqs.len());
        // The band's sines, then its cosines; then the guards' (see `Grid::pair`).
        for (lo, len) in [(0, n), (2 * n, total - n)] {
            let (is, ic) = (lo..lo + len, lo + len..lo + 2 * len);
            let (ws, wc) = w[lo..lo + 2 * len].split_at_mut(len);
            let (ks, kc) = (&self.gain[is.clone()], &self.gain[ic.clone()]);
            let (xs, xc) = (&x[is], &x[ic]);
            for j in 0..len {
                wc[j] += e * (kc[j] * xc[j] + ks[j] * xs[j]);
                ws[j] += e * (kc[j] * xs[j] - ks[j] * xc[j]);
            }
        }
    }
}

/// `P <- A P A'` with `A` the rotation of each phasor `(Re, Im) = (ic, is)` by `(cos, sin)`.
fn rotate(p: &mut [f64], m: usize, pairs: &[(usize, usize)], rot: &[(f64, f64)]) {
    let turn = |re: f64, im: f64, (c, s): (f64, f64)| (c * re - s * im, s * re + c * im);
    // Rows: A P.
    for (&(is, ic), &cs) in pairs.iter().zip(rot) {
        for k in 0..m {
            let (re, im) = turn(p[ic * m + k], p[is * m + k], cs);
            p[ic * m + k] = re;
            p[is * m + k] = im;
        }
    }
    // Columns: (A P) A'.
    for row in p.chunks_exact_mut(m) {
        for (&(is, ic), &cs) in pairs.iter().zip(rot) {
            let (re, im) = turn(row[ic], row[is], cs);
            row[ic] = re;
            row[is] = im;
        }
    }
}
