//! The measurement model: additive Gaussian noise, quantisation of the angles (an encoder's
//! resolution) and a delay of whole control periods. Ideal by default. Deterministic from its
//! seed. Injected sensor faults ([`SensorFault`]) corrupt the delivered sample over given steps.

use crate::controllers::Measurement;
use core::ops::Range;
use nalgebra::Vector4;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::collections::VecDeque;

/// Settings of the measurement model.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SensorSettings {
    /// Standard deviation of additive noise per state `[RUD, FE, dRUD, dFE]` (rad, rad/s).
    pub noise_std: [f64; 4],
    /// Angle quantisation step (rad; 0: none), applied to RUD and FE.
    pub quantization: f64,
    /// Delay in control periods.
    pub delay_steps: usize,
}

/// A fault of the delivered sample.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum SensorFault {
    /// State entry `0..4` reads NaN.
    Nan(usize),
    /// State entry `0..4` reads +infinity.
    Infinite(usize),
    /// No new sample: the last delivered one is repeated, marked not fresh.
    Dropout,
    /// This is added to the sample (rad, rad/s).
    Spike([f64; 4]),
}

/// A sensor with state (noise generator, delay line, injected faults).
#[derive(Debug, Clone)]
pub struct Sensor {
    settings: SensorSettings,
    rng: ChaCha8Rng,
    line: VecDeque<Vector4<f64>>,
    /// Injected faults and the control steps they cover.
    faults: Vec<(Range<usize>, SensorFault)>,
    /// The last sample delivered (what a dropout repeats).
    last: Option<Vector4<f64>>,
}

impl Sensor {
    /// A sensor seeded with `seed` (the delay line is sized here).
    pub fn new(settings: SensorSettings, seed: u64) -> Self {
        Self {
            settings,
            rng: ChaCha8Rng::seed_from_u64(seed ^ 0x5e45_0b5e),
            line: VecDeque::with_capacity(settings.delay_steps + 1),
            faults: Vec::new(),
            last: None,
        }
    }

    /// The same sensor with `faults` injected over their control steps.
    pub fn with_faults(mut self, faults: Vec<(Range<usize>, SensorFault)>) -> Self {
        self.faults = faults;
        self
    }

    /// The sample delivered at control step `k` for the true state `x`: [`Sensor::measure`]
    /// with the faults covering `k` applied (entries out of range are ignored).
    pub fn read(&mut self, k: usize, x: &Vector4<f64>) -> Measurement {
        let mut m = self.measure(x);
        let mut fresh = true;
        for (steps, fault) in &self.faults {
            if !steps.contains(&k) {
                continue;
            }
            match *fault {
                SensorFault::Nan(i) if i < 4 => m[i] = f64::NAN,
                SensorFault::Infinite(i) if i < 4 => m[i] = f64::INFINITY,
                SensorFault::Spike(d) => m += Vector4::from(d),
                SensorFault::Dropout => fresh = false,
                _ => {}
            }
        }
        if !fresh {
            m = self.last.unwrap_or(m);
        }
        self.last = Some(m);
        Measurement { x: m, fresh }
    }

    /// A standard normal sample (Box-Muller).
    fn normal(&mut self) -> f64 {
        let u1: f64 = self.rng.gen_range(f64::MIN_POSITIVE..1.0);
        let u2: f64 = self.rng.gen_range(0.0..1.0);
        (-2.0 * u1.ln()).sqrt() * (core::f64::consts::TAU * u2).cos()
    }

    /// The measurement of the true state `x` (delayed by the configured steps; the first
    /// measurements repeat the initial state).
    pub fn measure(&mut self, x: &Vector4<f64>) -> Vector4<f64> {
        let mut m = *x;
        for i in 0..4 {
            if self.settings.noise_std[i] > 0.0 {
                m[i] += self.settings.noise_std[i] * self.normal();
            }
        }
        let q = self.settings.quantization;
        if q > 0.0 {
            for i in 0..2 {
                m[i] = (m[i] / q).round() * q;
            }
        }
        if self.line.is_empty() {
            for _ in 0..self.settings.delay_steps {
                self.line.push_back(m);
            }
        }
        self.line.push_back(m);
        self.line.pop_front().unwrap_or(m)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ideal_noisy_quantised_and_delayed() {
        let x = Vector4::new(0.1234, -0.5678, 1.0, -2.0);
        let mut ideal = Sensor::new(SensorSettings::default(), 1);
        assert_eq!(ideal.measure(&x), x);
        let mut q = Sensor::new(
            SensorSettings {
                quantization: 0.01,
                ..SensorSettings::default()
            },
            1,
        );
        let m = q.measure(&x);
        assert!((m[0] - 0.12).abs() < 1e-12 && (m[1] + 0.57).abs() < 1e-12 && m[2] == 1.0);
        let mut d = Sensor::new(
            SensorSettings {
                delay_steps: 2,
                ..SensorSettings::default()
            },
            1,
        );
        let xs: Vec<Vector4<f64>> = (0..5)
            .map(|k| Vector4::new(k as f64, 0.0, 0.0, 0.0))
            .collect();
        let out: Vec<f64> = xs.iter().map(|x| d.measure(x)[0]).collect();
        assert_eq!(out, vec![0.0, 0.0, 0.0, 1.0, 2.0]);
        let mut n = Sensor::new(
            SensorSettings {
                noise_std: [0.01, 0.0, 0.0, 0.0],
                ..SensorSettings::default()
            },
            7,
        );
        let samples: Vec<f64> = (0..20_000)
            .map(|_| n.measure(&Vector4::zeros())[0])
            .collect();
        let std = (samples.iter().map(|v| v * v).sum::<f64>() / samples.len() as f64).sqrt();
        assert!((std - 0.01).abs() < 5e-4, "{std}");
        let mut n2 = Sensor::new(
            SensorSettings {
                noise_std: [0.01, 0.0, 0.0, 0.0],
                ..SensorSettings::default()
            },
            7,
        );
        assert_eq!(
            n2.measure(&Vector4::zeros())[0],
            samples[0],
            "same seed, same noise"
        );
    }

    #[test]
    fn injected_faults_corrupt_only_their_steps() {
        let mut s = Sensor::new(SensorSettings::default(), 1).with_faults(vec![
            (1..2, SensorFault::Nan(1)),
            (2..3, SensorFault::Infinite(3)),
            (3..5, SensorFault::Dropout),
            (5..6, SensorFault::Spike([0.0, 0.5, 0.0, 0.0])),
        ]);
        let x = |k: usize| Vector4::new(0.0, 0.01 * k as f64, 0.0, 0.0);
        let out: Vec<Measurement> = (0..7).map(|k| s.read(k, &x(k))).collect();
        assert_eq!(
            out[0],
            Measurement {
                x: x(0),
                fresh: true
            }
        );
        assert!(out[1].x[1].is_nan() && out[1].x[0] == 0.0 && out[1].fresh);
        assert_eq!(out[2].x[3], f64::INFINITY);
        // The dropout repeats the last delivered sample, marked stale.
        assert!(!out[3].fresh && !out[4].fresh && out[4].x[3] == f64::INFINITY);
        assert!((out[5].x[1] - 0.55).abs() < 1e-12 && out[5].fresh);
        assert_eq!(
            out[6],
            Measurement {
                x: x(6),
                fresh: true
            }
        );
    }
}
