//! A bank of unit phasors `(cos w_i t, sin w_i t)` (the band's frequencies, uniform:
//! `w_i = w_0 + i dw`, then the guard frequencies), advanced sample by sample without `sincos`:
//!
//! * a uniform step `dt = h + delta` multiplies each phasor by its cached rotation
//!   `e^{j w_i h}` (exact `sincos`, recomputed when the step changes), corrected to second order
//!   for the tiny `delta` of rounded time stamps;
//! * one phasor per sample is recomputed exactly with `sincos` (round robin), so each is at most
//!   `N` rotations from an exact value: no renormalisation is needed and the bank stays within
//!   1e-12 of `libm` while `w t` is moderate (13 Hz, t < 10 s; later both differ by the
//!   rounding of the argument `w t` itself, a few ulp);
//! * a gap or a new step recomputes all phasors exactly;
//! * a rotation of the band by an arbitrary `tau` (predictions) is
//!   `e^{j w_0 tau} (e^{j dw tau})^i`: two `sincos` for the whole band (none for `tau = h`).

use super::clock::Step;
use super::valid_time;
use alloc::vec;
use alloc::vec::Vec;
use core::f64::consts::TAU;
use core::ops::Range;

/// The phasors at time `t` and the rotations of one step `h`.
#[derive(Debug, Clone)]
pub(crate) struct PhasorBank {
    omega: Vec<f64>,
    omega_max: f64,
    omega0: f64,
    d_omega: f64,
    cos: Vec<f64>,
    sin: Vec<f64>,
    rot_c: Vec<f64>,
    rot_s: Vec<f64>,
    h: f64,
    t: f64,
    next: usize,
    valid: bool,
}

/// Frequencies per prediction block (stack arrays of this length; runtime-length loops over
/// them vectorise, and the lanes are independent recurrences).
const LANES: usize = 32;

/// Rotations `e^{j w_i tau}` for `i = start, start + 1, ...`, produced in order.
enum Rotations<'a> {
    Identity,
    /// The cached step rotation times the second-order rotation by `w_i delta`.
    Cached {
        bank: &'a PhasorBank,
        delta: f64,
    },
    /// `r_i = r_start d^(i - start)`, as four interleaved chains `r_{i+4} = r_i d^4` (short
    /// dependency chains; ~1e-16 rounding per step either way).
    Recurrence {
        r: [(f64, f64); 4],
        d4: (f64, f64),
    },
}

#[inline]
fn cmul(a: (f64, f64), b: (f64, f64)) -> (f64, f64) {
    (a.0 * b.0 - a.1 * b.1, a.1 * b.0 + a.0 * b.1)
}

impl Rotations<'_> {
    /// The rotations of the frequencies `i0..i0 + len` (`len <= LANES`, called in order) into
    /// `c` and `s`.
    #[inline(always)]
    fn fill(&mut self, i0: usize, len: usize, c: &mut [f64; LANES], s: &mut [f64; LANES]) {
        match self {
            Rotations::Identity => {
                c.fill(1.0);
                s.fill(0.0);
            }
            Rotations::Cached { bank, delta } => {
                let (rc, rs) = (&bank.rot_c[i0..i0 + len], &bank.rot_s[i0..i0 + len]);
                let om = &bank.omega[i0..i0 + len];
                for l in 0..len {
                    let e = om[l] * *delta;
                    let (ec, es) = (1.0 - 0.5 * e * e, e);
                    c[l] = rc[l] * ec - rs[l] * es;
                    s[l] = rs[l] * ec + rc[l] * es;
                }
            }
            Rotations::Recurrence { r, d4 } => {
                // Blocks hold multiples of 4 frequencies (but the last), so lane l continues
                // chain l % 4.
                for l in 0..len {
                    let q = &mut r[l % 4];
                    (c[l], s[l]) = *q;
                    *q = cmul(*q, *d4);
                }
            }
        }
    }
}

impl PhasorBank {
    /// A bank for `freqs_hz` \[Hz\], whose first `n_uniform` (at least one) are uniform,
    /// `f_i = f_0 + i df`: predictions cover those.
    pub(crate) fn new(freqs_hz: &[f64], n_uniform: usize) -> Self {
        let n = freqs_hz.len();
        let omega: Vec<f64> = freqs_hz.iter().map(|f| TAU * f).collect();
        let omega0 = omega[0];
        let d_omega = if n_uniform > 1 {
            (omega[n_uniform - 1] - omega0) / (n_uniform - 1) as f64
        } else {
            0.0
        };
        let omega_max = omega.iter().fold(0.0, |m: f64, w| m.max(*w));
        Self {
            omega,
            omega_max,
            omega0,
            d_omega,
            cos: vec![1.0; n],
            sin: vec![0.0; n],
            rot_c: vec![1.0; n],
            rot_s: vec![0.0; n],
            h: 0.0,
            t: 0.0,
            next: 0,
            valid: false,
        }
    }

    /// The fastest angular frequency \[rad/s\].
    pub(crate) fn omega_max(&self) -> f64 {
        self.omega_max
    }

    /// `cos w_i t` at the current time.
    pub(crate) fn cos(&self) -> &[f64] {
        &self.cos
    }

    /// `sin w_i t` at the current time.
    pub(crate) fn sin(&self) -> &[f64] {
        &self.sin
    }

    /// Moves the phasors to `t`, reached by `step` (from the [`super::clock::SampleClock`]).
    pub(crate) fn advance(&mut self, t: f64, step: Step) {
        match step {
            Step::Uniform { delta } if self.valid => {
                self.rotate_by_step(delta);
                self.t = t;
                let i = self.next;
                let (s, c) = libm::sincos(self.omega[i] * t);
                self.cos[i] = c;
                self.sin[i] = s;
                self.next = if i + 1 == self.omega.len() { 0 } else { i + 1 };
            }
            Step::Changed { dt } => {
                self.exact_at(t);
                self.set_step(dt);
            }
            _ => self.exact_at(t),
        }
    }

    fn rotate_by_step(&mut self, delta: f64) {
        let rot = self.rot_c.iter().zip(&self.rot_s);
        let phasors = self.cos.iter_mut().zip(self.sin.iter_mut());
        if delta == 0.0 {
            for ((c, s), (rc, rs)) in phasors.zip(rot) {
                (*c, *s) = (*c * rc - *s * rs, *s * rc + *c * rs);
            }
        } else {
            for (((c, s), (rc, rs)), om) in phasors.zip(rot).zip(&self.omega) {
                // The step's rotation times the rotation by w delta, to second order.
                let e = om * delta;
                let ec = 1.0 - 0.5 * e * e;
                let (qc, qs) = (rc * ec - rs * e, rs * ec + rc * e);
                (*c, *s) = (*c * qc - *s * qs, *s * qc + *c * qs);
            }
        }
    }

    /// Exact phasors at `t` (`n` sincos).
    pub(crate) fn exact_at(&mut self, t: f64) {
        for i in 0..self.omega.len() {
            let (s, c) = libm::sincos(self.omega[i] * t);
            self.cos[i] = c;
            self.sin[i] = s;
        }
        self.t = t;
        self.valid = true;
    }

    /// Caches the rotations of the step `h` \[s\] (`n` sincos).
    pub(crate) fn set_step(&mut self, h: f64) {
        for i in 0..self.omega.len() {
            let (s, c) = libm::sincos(self.omega[i] * h);
            self.rot_c[i] = c;
            self.rot_s[i] = s;
        }
        self.h = h;
    }

    /// Forgets the time (phasors invalid until the next `advance`).
    pub(crate) fn reset(&mut self) {
        self.valid = false;
        self.h = 0.0;
        self.next = 0;
    }

    /// Rotations by `tau` for the frequencies `start, start + 1, ...`.
    fn rotations(&self, tau: f64, start: usize) -> Rotations<'_> {
        if tau == 0.0 {
            Rotations::Identity
        } else if self.h > 0.0
            && (tau - self.h).abs() <= 1e-3 * self.h
            && self.omega_max() * (tau - self.h).abs() <= 1e-4
        {
            Rotations::Cached {
                bank: self,
                delta: tau - self.h,
            }
        } else {
            let (s0, c0) = libm::sincos((self.omega0 + start as f64 * self.d_omega) * tau);
            let (sd, cd) = libm::sincos(self.d_omega * tau);
            let d = (cd, sd);
            let r0 = (c0, s0);
            let r1 = cmul(r0, d);
            let r2 = cmul(r1, d);
            let r3 = cmul(r2, d);
            let d2 = cmul(d, d);
            Rotations::Recurrence {
                r: [r0, r1, r2, r3],
                d4: cmul(d2, d2),
            }
        }
    }

    /// `sum_i ws_i sin(w_i t) + wc_i cos(w_i t)` over the frequencies `range` (0 before the
    /// first sample).
    pub(crate) fn predict(&self, ws: &[f64], wc: &[f64], range: Range<usize>, t: f64) -> f64 {
        if !self.valid || !valid_time(t) {
            return 0.0;
        }
        let mut rot = self.rotations(t - self.t, range.start);
        let (mut rc, mut rs) = ([0.0; LANES], [0.0; LANES]);
        let mut acc = [0.0; 4];
        let mut i = range.start;
        while i < range.end {
            let len = LANES.min(range.end - i);
            rot.fill(i, len, &mut rc, &mut rs);
            for l in 0..len {
                let j = i + l;
                let (c, s) = (self.cos[j], self.sin[j]);
                acc[l % 4] += ws[j] * (s * rc[l] + c * rs[l]) + wc[j] * (c * rc[l] - s * rs[l]);
            }
            i += len;
        }
        (acc[0] + acc[2]) + (acc[1] + acc[3])
    }

    /// `predict` at `t0 + k dt`, `k = 0..out.len()`: per frequency, the values at `t0` and
    /// `t0 + dt` from rotated phasors, then `v_{k+1} = 2 cos(w_i dt) v_k - v_{k-1}` (two flops
    /// per point and frequency, no sincos beyond the two of each non-cached rotation), 32
    /// frequencies at a time.
    pub(crate) fn predict_grid(
        &self,
        ws: &[f64],
        wc: &[f64],
        range: Range<usize>,
        (t0, dt): (f64, f64),
        out: &mut [f64],
    ) {
        out.fill(0.0);
        if !self.valid || !valid_time(t0) || !valid_time(dt) || out.is_empty() {
            return;
        }
        let mut shift = self.rotations(t0 - self.t, range.start);
        let mut step = self.rotations(dt, range.start);
        // Per block: v0 (value at t0 + k dt), v1 (at t0 + (k+1) dt), c2 = 2 cos(w dt); the
        // rotations are computed into the same arrays.
        let (mut v0, mut v1, mut c2, mut zs) =
            ([0.0; LANES], [0.0; LANES], [0.0; LANES], [0.0; LANES]);
        let mut i = range.start;
        while i < range.end {
            let len = LANES.min(range.end - i);
            shift.fill(i, len, &mut v0, &mut v1);
            step.fill(i, len, &mut c2, &mut zs);
            let (v0, v1, c2) = (&mut v0[..len], &mut v1[..len], &mut c2[..len]);
            let (cos, sin) = (&self.cos[i..i + len], &self.sin[i..i + len]);
            let (ws, wc, zs) = (&ws[i..i + len], &wc[i..i + len], &zs[..len]);
            for l in 0..len {
                let (rc, rs, zc) = (v0[l], v1[l], c2[l]);
                let (c0, s0) = (cos[l] * rc - sin[l] * rs, sin[l] * rc + cos[l] * rs);
                let (c1, s1) = (c0 * zc - s0 * zs[l], s0 * zc + c0 * zs[l]);
                v0[l] = ws[l] * s0 + wc[l] * c0;
                v1[l] = ws[l] * s1 + wc[l] * c1;
                c2[l] = 2.0 * zc;
            }
            out[0] += lane_sum(v0);
            if let Some(o) = out.get_mut(1) {
                *o += lane_sum(v1);
            }
            // Two points per pass, in place: v0 <- c2 v1 - v0 (the next point), then
            // v1 <- c2 v0 - v1 (the one after).
            let first = 2.min(out.len());
            let mut pairs = out[first..].chunks_exact_mut(2);
            for o in &mut pairs {
                for ((a, b), c) in v0.iter_mut().zip(v1.iter_mut()).zip(c2.iter()) {
                    let next = c * *b - *a;
                    *a = next;
                    *b = c * next - *b;
                }
                o[0] += lane_sum(v0);
                o[1] += lane_sum(v1);
            }
            if let [o] = pairs.into_remainder() {
                for ((a, b), c) in v0.iter_mut().zip(v1.iter()).zip(c2.iter()) {
                    *a = c * b - *a;
                }
                *o += lane_sum(v0);
            }
            i += len;
        }
    }
}

/// The sum of `v` with four accumulators (vectorisable, fixed order).
#[inline(always)]
fn lane_sum(v: &[f64]) -> f64 {
    let mut acc = [0.0; 4];
    let chunks = v.chunks_exact(4);
    let rest = chunks.remainder();
    for c in chunks {
        for l in 0..4 {
            acc[l] += c[l];
        }
    }
    let mut s = (acc[0] + acc[2]) + (acc[1] + acc[3]);
    for x in rest {
        s += x;
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::estimator::clock::SampleClock;
    use crate::estimator::grid_frequencies;

    /// After many uniform steps (with rounded time stamps), the phasors equal libm's to 1e-12
    /// while `w t` is small; later both differ by the rounding of the argument `w t` itself.
    #[test]
    fn recurrence_stays_exact() {
        let f = grid_frequencies(2.0, 13.0, 0.25);
        let mut bank = PhasorBank::new(&f, f.len());
        let mut clock = SampleClock::default();
        let (mut early, mut late): (f64, f64) = (0.0, 0.0);
        for k in 0..50_000 {
            let t = 0.3 + k as f64 / 500.0;
            let step = clock.advance(t, bank.omega_max()).unwrap();
            bank.advance(t, step);
            if k % 997 == 0 || k > 49_950 {
                for i in 0..f.len() {
                    let (s, c) = libm::sincos(TAU * f[i] * t);
                    let d = (bank.sin()[i] - s).abs().max((bank.cos()[i] - c).abs());
                    if t < 10.0 {
                        early = early.max(d);
                    } else {
                        // A few ulp of w t (~8400 rad at 100 s: ulp 1.8e-12).
                        late = late.max(d / (TAU * f[i] * t * f64::EPSILON));
                    }
                }
            }
        }
        assert!(early < 1e-12, "{early}");
        assert!(late < 8.0, "{late}");
    }

    /// Grid predictions equal pointwise ones, which equal the direct formula.
    #[test]
    fn grid_matches_pointwise() {
        let f = grid_frequencies(2.0, 7.0, 0.25);
        let n = f.len();
        let mut bank = PhasorBank::new(&f, f.len());
        let mut clock = SampleClock::default();
        for k in 0..37 {
            let t = k as f64 * 0.002;
            let step = clock.advance(t, bank.omega_max()).unwrap();
            bank.advance(t, step);
        }
        let t_last = 36.0 * 0.002;
        let ws: Vec<f64> = (0..n).map(|i| libm::sin(i as f64)).collect();
        let wc: Vec<f64> = (0..n).map(|i| libm::cos(1.5 * i as f64)).collect();
        for (t0, dt) in [
            (t_last, 0.002),
            (t_last + 0.002, 0.002),
            (t_last + 0.0137, 0.01),
        ] {
            let mut out = [0.0; 25];
            bank.predict_grid(&ws, &wc, 3..n, (t0, dt), &mut out);
            for (k, o) in out.iter().enumerate() {
                let t = t0 + k as f64 * dt;
                let direct: f64 = (3..n)
                    .map(|i| {
                        let (s, c) = libm::sincos(TAU * f[i] * t);
                        ws[i] * s + wc[i] * c
                    })
                    .sum();
                assert!((bank.predict(&ws, &wc, 3..n, t) - direct).abs() < 1e-11);
                assert!((o - direct).abs() < 1e-10, "k {k}: {o} vs {direct}");
            }
        }
    }
}
