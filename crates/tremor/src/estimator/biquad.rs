//! Second-order filter sections (bilinear transform with pre-warping) for the zero-phase
//! reference band-pass of the accuracy measurement (feature `std`).

use core::f64::consts::PI;

/// Quality factors of the two sections of a 4th-order Butterworth filter:
/// `1 / (2 cos(pi/8))` and `1 / (2 cos(3 pi/8))`.
pub(crate) const BUTTERWORTH4_Q: [f64; 2] = [0.541_196_100_146_197, 1.306_562_964_876_376_7];

/// A biquad in transposed direct form II: `y = b0 x + s1`, `s1' = b1 x - a1 y + s2`,
/// `s2' = b2 x - a2 y`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Biquad {
    b: [f64; 3],
    a: [f64; 2],
    s: [f64; 2],
}

impl Biquad {
    /// A high-pass section at `fc` \[Hz\] of quality factor `q` for the step `h` \[s\]; `None`
    /// unless `0 < fc h < 0.45`.
    pub(crate) fn highpass(fc: f64, h: f64, q: f64) -> Option<Self> {
        let k = Self::warp(fc, h)?;
        let norm = 1.0 / (1.0 + k / q + k * k);
        Some(Self {
            b: [norm, -2.0 * norm, norm],
            a: [2.0 * (k * k - 1.0) * norm, (1.0 - k / q + k * k) * norm],
            s: [0.0; 2],
        })
    }

    /// A low-pass section at `fc` \[Hz\] of quality factor `q` for the step `h` \[s\] (same
    /// domain as `highpass`).
    pub(crate) fn lowpass(fc: f64, h: f64, q: f64) -> Option<Self> {
        let k = Self::warp(fc, h)?;
        let norm = 1.0 / (1.0 + k / q + k * k);
        let b0 = k * k * norm;
        Some(Self {
            b: [b0, 2.0 * b0, b0],
            a: [2.0 * (k * k - 1.0) * norm, (1.0 - k / q + k * k) * norm],
            s: [0.0; 2],
        })
    }

    fn warp(fc: f64, h: f64) -> Option<f64> {
        let x = fc * h;
        (x > 0.0 && x < 0.45).then(|| libm::tan(PI * x))
    }

    /// Filters one sample.
    #[inline]
    pub(crate) fn process(&mut self, x: f64) -> f64 {
        let y = self.b[0] * x + self.s[0];
        self.s[0] = self.b[1] * x - self.a[0] * y + self.s[1];
        self.s[1] = self.b[2] * x - self.a[1] * y;
        y
    }

    /// The gain at 0 Hz.
    pub(crate) fn dc_gain(&self) -> f64 {
        (self.b[0] + self.b[1] + self.b[2]) / (1.0 + self.a[0] + self.a[1])
    }

    /// Sets the state to the steady state for the constant input `x` (no start-up transient
    /// when the signal starts at `x`).
    pub(crate) fn settle(&mut self, x: f64) {
        let y = self.dc_gain() * x;
        self.s[1] = self.b[2] * x - self.a[1] * y;
        self.s[0] = self.b[1] * x - self.a[0] * y + self.s[1];
    }

    /// The frequency response `H(e^{j theta})` as `(re, im)`, from `(cos theta, sin theta)`.
    #[cfg(test)]
    pub(crate) fn response(&self, c: f64, s: f64) -> (f64, f64) {
        // z^-1 = (c, -s), z^-2 = (c2, -s2).
        let (c2, s2) = (2.0 * c * c - 1.0, 2.0 * s * c);
        let [b0, b1, b2] = self.b;
        let [a1, a2] = self.a;
        let (nr, ni) = (b0 + b1 * c + b2 * c2, -(b1 * s + b2 * s2));
        let (dr, di) = (1.0 + a1 * c + a2 * c2, -(a1 * s + a2 * s2));
        let d = dr * dr + di * di;
        ((nr * dr + ni * di) / d, (ni * dr - nr * di) / d)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use core::f64::consts::{FRAC_1_SQRT_2, TAU};

    /// The steady-state response to a sinusoid matches `response`; Butterworth corners.
    #[test]
    fn response_matches_filtering() {
        let h = 1.0 / 500.0;
        for mut f in [
            Biquad::highpass(1.0, h, FRAC_1_SQRT_2).unwrap(),
            Biquad::lowpass(10.0, h, BUTTERWORTH4_Q[1]).unwrap(),
        ] {
            let th = TAU * 4.3 * h;
            let (re, im) = f.response(libm::cos(th), libm::sin(th));
            let mut err: f64 = 0.0;
            for k in 0..20_000 {
                let y = f.process(libm::sin(th * k as f64));
                if k > 15_000 {
                    // H applied to sin = Im(H e^{j theta k}).
                    let want = re * libm::sin(th * k as f64) + im * libm::cos(th * k as f64);
                    err = err.max((y - want).abs());
                }
            }
            assert!(err < 1e-9, "{err}");
        }
        let hp = Biquad::highpass(1.0, h, FRAC_1_SQRT_2).unwrap();
        let thc = TAU * h;
        let (r, i) = hp.response(libm::cos(thc), libm::sin(thc));
        assert!(((r * r + i * i).sqrt() - FRAC_1_SQRT_2).abs() < 1e-9);
        assert!(hp.dc_gain().abs() < 1e-12);
        assert!(Biquad::highpass(240.0, h, 0.7).is_none());
    }

    #[test]
    fn settle_removes_the_start_transient() {
        let mut hp = Biquad::highpass(1.0, 0.002, FRAC_1_SQRT_2).unwrap();
        hp.settle(3.0);
        let mut lp = Biquad::lowpass(10.0, 0.002, 0.7).unwrap();
        lp.settle(2.0);
        for _ in 0..10 {
            assert!(hp.process(3.0).abs() < 1e-12);
            assert!((lp.process(2.0) - 2.0).abs() < 1e-12);
        }
    }
}
