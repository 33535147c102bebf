//! Band-limited noise: a sum of many sinusoids at random frequencies uniformly inside the band
//! and random phases, scaled to a target RMS per axis. Exactly band-limited, deterministic from
//! its seed, and evaluable at any time (no filter state), so it can drive a variable-step
//! integrator.

use crate::harmonics::{Harmonic, HarmonicSum};
use alloc::vec::Vec;
use core::f64::consts::TAU;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Band-limited noise over `[lo, hi]` Hz with the given RMS per axis, from `components`
/// sinusoids (at least 1).
pub fn band_limited(lo: f64, hi: f64, rms: [f64; 2], components: usize, seed: u64) -> HarmonicSum {
    let n = components.max(1);
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    // Each component has amplitude a, power a^2 / 2; n of them give rms^2 = n a^2 / 2.
    let amp = [
        rms[0] * libm::sqrt(2.0 / n as f64),
        rms[1] * libm::sqrt(2.0 / n as f64),
    ];
    let harmonics: Vec<Harmonic> = (0..n)
        .map(|_| {
            let freq = if hi > lo { rng.gen_range(lo..hi) } else { lo };
            let (p0, p1): (f64, f64) = (rng.gen_range(0.0..TAU), rng.gen_range(0.0..TAU));
            Harmonic {
                freq,
                sin: [amp[0] * libm::cos(p0), amp[1] * libm::cos(p1)],
                cos: [amp[0] * libm::sin(p0), amp[1] * libm::sin(p1)],
            }
        })
        .collect();
    HarmonicSum { harmonics }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn has_the_requested_rms() {
        let s = band_limited(3.0, 6.0, [0.2, 0.05], 64, 5);
        let rms = s.rms();
        assert_relative_eq!(rms[0], 0.2, max_relative = 1e-12);
        assert_relative_eq!(rms[1], 0.05, max_relative = 1e-12);
        assert!(s.harmonics.iter().all(|h| (3.0..6.0).contains(&h.freq)));
    }
}
