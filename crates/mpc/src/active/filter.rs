//! Second-order Butterworth sections (biquads) with their exact frequency responses: the
//! active controller's voluntary low-passes.

use core::f64::consts::PI;
use nalgebra::Complex;

/// A biquad `y = (b0 + b1 z^-1 + b2 z^-2) / (1 + a1 z^-1 + a2 z^-2) x` (transposed direct form
/// II), designed as a Butterworth section by the bilinear transform with a pre-warped corner.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Biquad {
    b: [f64; 3],
    a: [f64; 2],
    state: [f64; 2],
    last: f64,
}

impl Biquad {
    fn butterworth(corner_hz: f64, dt: f64, high: bool) -> Self {
        let k = (PI * corner_hz * dt).tan();
        let q = core::f64::consts::FRAC_1_SQRT_2;
        let norm = 1.0 / (1.0 + k / q + k * k);
        let b = if high {
            [norm, -2.0 * norm, norm]
        } else {
            let b0 = k * k * norm;
            [b0, 2.0 * b0, b0]
        };
        Self {
            b,
            a: [2.0 * (k * k - 1.0) * norm, (1.0 - k / q + k * k) * norm],
            state: [0.0; 2],
            last: 0.0,
        }
    }

    /// A second-order Butterworth low-pass with its corner at `corner_hz` (below the Nyquist
    /// frequency `1 / (2 dt)`) for samples `dt` seconds apart.
    pub fn lowpass(corner_hz: f64, dt: f64) -> Self {
        Self::butterworth(corner_hz, dt, false)
    }

    /// A second-order Butterworth high-pass with its corner at `corner_hz`.
    pub fn highpass(corner_hz: f64, dt: f64) -> Self {
        Self::butterworth(corner_hz, dt, true)
    }

    /// Filters one sample.
    pub fn step(&mut self, x: f64) -> f64 {
        let y = self.b[0] * x + self.state[0];
        self.state[0] = self.b[1] * x - self.a[0] * y + self.state[1];
        self.state[1] = self.b[2] * x - self.a[1] * y;
        self.last = y;
        y
    }

    /// The last output (0 before the first sample).
    pub fn output(&self) -> f64 {
        self.last
    }

    /// Sets the state to the steady state of a constant input `x` (no start-up transient).
    pub fn settle(&mut self, x: f64) {
        let dc = (self.b[0] + self.b[1] + self.b[2]) / (1.0 + self.a[0] + self.a[1]);
        let y = dc * x;
        self.state[1] = self.b[2] * x - self.a[1] * y;
        self.state[0] = y - self.b[0] * x;
        self.last = y;
    }

    /// The complex response at `f_hz` for samples `dt` seconds apart.
    pub fn response(&self, f_hz: f64, dt: f64) -> Complex<f64> {
        let z1 = Complex::from_polar(1.0, -2.0 * PI * f_hz * dt);
        let z2 = z1 * z1;
        (z1 * self.b[1] + z2 * self.b[2] + self.b[0]) / (z1 * self.a[0] + z2 * self.a[1] + 1.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The filtered steady-state sinusoid equals the input scaled and shifted by `response`.
    #[test]
    fn response_predicts_the_steady_state_output() {
        let dt = 0.002;
        for (mut filter, f) in [
            (Biquad::highpass(1.0, dt), 4.3),
            (Biquad::lowpass(1.0, dt), 0.4),
            (Biquad::lowpass(15.0, dt), 11.0),
        ] {
            let h = filter.response(f, dt);
            let w = 2.0 * PI * f;
            let mut worst: f64 = 0.0;
            for k in 0..20_000 {
                let t = k as f64 * dt;
                let y = filter.step((w * t).sin());
                if t > 30.0 {
                    let expected = h.norm() * (w * t + h.arg()).sin();
                    worst = worst.max((y - expected).abs());
                }
            }
            assert!(worst < 1e-6, "{f} Hz: worst {worst:e}");
        }
    }

    #[test]
    fn corners_are_at_half_power_and_settle_has_no_transient() {
        let dt = 0.002;
        let lp = Biquad::lowpass(1.0, dt);
        let hp = Biquad::highpass(1.0, dt);
        for f in [lp.response(1.0, dt), hp.response(1.0, dt)] {
            assert!((f.norm() - core::f64::consts::FRAC_1_SQRT_2).abs() < 1e-9);
        }
        assert!((lp.response(0.0, dt).norm() - 1.0).abs() < 1e-12);
        assert!(hp.response(0.0, dt).norm() < 1e-12);
        let mut lp = lp;
        lp.settle(0.7);
        assert!((lp.step(0.7) - 0.7).abs() < 1e-12);
    }
}
