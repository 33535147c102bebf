//! Sums of harmonics with seeded random sine/cosine coefficients, as the authors generate tremor
//! torques and quasi-periodic references:
//! `y_a(t) = sum_i ( s_ai sin(2 pi f_i t) + c_ai cos(2 pi f_i t) )` for each axis `a` (RUD, FE).

use alloc::vec::Vec;
use core::f64::consts::TAU;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Tremor presets (frequency bands).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TremorPreset {
    /// Parkinsonian tremor: 7 frequencies evenly over 3-6 Hz.
    Parkinsonian,
    /// Essential tremor: 7 frequencies evenly over 4-12 Hz.
    Essential,
}

impl TremorPreset {
    /// The band `[f_min, f_max]` \[Hz\].
    pub fn band(self) -> (f64, f64) {
        match self {
            TremorPreset::Parkinsonian => (3.0, 6.0),
            TremorPreset::Essential => (4.0, 12.0),
        }
    }
}

/// One harmonic: frequency \[Hz\] and its sine/cosine coefficients per axis `[RUD, FE]`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Harmonic {
    /// Frequency \[Hz\].
    pub freq: f64,
    /// Sine coefficient per axis (units of the signal: N m or rad).
    pub sin: [f64; 2],
    /// Cosine coefficient per axis.
    pub cos: [f64; 2],
}

/// A two-axis sum of harmonics.
#[derive(Debug, Clone, PartialEq)]
pub struct HarmonicSum {
    /// The harmonics.
    pub harmonics: Vec<Harmonic>,
}

/// `n` frequencies evenly spaced over `[lo, hi]` (both ends included; one frequency: `lo`).
fn even(lo: f64, hi: f64, n: usize) -> impl Iterator<Item = f64> {
    (0..n).map(move |i| {
        if n > 1 {
            lo + (hi - lo) * i as f64 / (n - 1) as f64
        } else {
            lo
        }
    })
}

impl HarmonicSum {
    /// `n` harmonics evenly over `[lo, hi]` Hz with coefficients uniform in
    /// `[-amplitude_a, amplitude_a]` per axis, drawn from `seed`.
    pub fn random(lo: f64, hi: f64, n: usize, amplitude: [f64; 2], seed: u64) -> Self {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut draw = |a: f64| if a > 0.0 { rng.gen_range(-a..=a) } else { 0.0 };
        let harmonics = even(lo, hi, n)
            .map(|freq| Harmonic {
                freq,
                sin: [draw(amplitude[0]), draw(amplitude[1])],
                cos: [draw(amplitude[0]), draw(amplitude[1])],
            })
            .collect();
        Self { harmonics }
    }

    /// A tremor torque [N m]: 7 harmonics over the preset's band, coefficients uniform in
    /// `+-amplitude` per axis (the authors use 0.1 N m).
    pub fn tremor(preset: TremorPreset, amplitude: f64, seed: u64) -> Self {
        let (lo, hi) = preset.band();
        Self::random(lo, hi, 7, [amplitude; 2], seed)
    }

    /// The authors' quasi-periodic reference \[rad\]: 10 harmonics over 0.2-0.4 Hz, coefficients
    /// uniform in +-0.2 rad, the RUD axis scaled by 0.5.
    pub fn reference(seed: u64) -> Self {
        Self::random(0.2, 0.4, 10, [0.1, 0.2], seed)
    }

    /// The signal at time `t` \[s\], per axis.
    pub fn value(&self, t: f64) -> [f64; 2] {
        let mut y = [0.0; 2];
        for h in &self.harmonics {
            let (s, c) = libm::sincos(TAU * h.freq * t);
            for a in 0..2 {
                y[a] += h.sin[a] * s + h.cos[a] * c;
            }
        }
        y
    }

    /// Its time derivative at `t` (units per second).
    pub fn derivative(&self, t: f64) -> [f64; 2] {
        let mut y = [0.0; 2];
        for h in &self.harmonics {
            let w = TAU * h.freq;
            let (s, c) = libm::sincos(w * t);
            for a in 0..2 {
                y[a] += w * (h.sin[a] * c - h.cos[a] * s);
            }
        }
        y
    }

    /// Root-mean-square value per axis over a long time (`sqrt(sum (s^2 + c^2) / 2)`).
    pub fn rms(&self) -> [f64; 2] {
        let mut p = [0.0; 2];
        for h in &self.harmonics {
            for a in 0..2 {
                p[a] += 0.5 * (h.sin[a] * h.sin[a] + h.cos[a] * h.cos[a]);
            }
        }
        [libm::sqrt(p[0]), libm::sqrt(p[1])]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn presets_follow_the_authors_generator() {
        let t = HarmonicSum::tremor(TremorPreset::Parkinsonian, 0.1, 42);
        assert_eq!(t.harmonics.len(), 7);
        assert_relative_eq!(t.harmonics[0].freq, 3.0);
        assert_relative_eq!(t.harmonics[6].freq, 6.0);
        assert_relative_eq!(t.harmonics[1].freq, 3.5);
        assert!(t
            .harmonics
            .iter()
            .all(|h| h.sin.iter().chain(&h.cos).all(|c| c.abs() <= 0.1)));
        let r = HarmonicSum::reference(42);
        assert_eq!(r.harmonics.len(), 10);
        assert!(r.harmonics.iter().all(|h| h.sin[0].abs() <= 0.1
            && h.sin[1].abs() <= 0.2
            && (0.2..=0.4).contains(&h.freq)));
        // Same seed, same signal; another seed, another signal.
        assert_eq!(
            HarmonicSum::tremor(TremorPreset::Essential, 0.1, 7),
            HarmonicSum::tremor(TremorPreset::Essential, 0.1, 7)
        );
        assert_ne!(
            HarmonicSum::tremor(TremorPreset::Essential, 0.1, 7),
            HarmonicSum::tremor(TremorPreset::Essential, 0.1, 8)
        );
    }

    #[test]
    fn derivative_matches_central_differences() {
        let s = HarmonicSum::tremor(TremorPreset::Essential, 0.1, 3);
        let (t, h) = (0.731, 1e-6);
        let d = s.derivative(t);
        let (p, m) = (s.value(t + h), s.value(t - h));
        for a in 0..2 {
            assert_relative_eq!(d[a], (p[a] - m[a]) / (2.0 * h), epsilon = 1e-6);
        }
    }

    #[test]
    fn rms_matches_a_long_average() {
        let s = HarmonicSum::tremor(TremorPreset::Parkinsonian, 0.1, 11);
        let n = 200_000;
        let mut acc = [0.0; 2];
        for k in 0..n {
            let y = s.value(k as f64 * 1e-3);
            for a in 0..2 {
                acc[a] += y[a] * y[a];
            }
        }
        let rms = s.rms();
        for a in 0..2 {
            assert_relative_eq!((acc[a] / n as f64).sqrt(), rms[a], max_relative = 1e-2);
        }
    }
}
