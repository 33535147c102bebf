//! The common interface of two-axis time signals (tremor torques, references).

use crate::harmonics::HarmonicSum;

/// A two-axis signal `[RUD, FE]` that can be evaluated at any time \[s\].
pub trait Signal {
    /// The value at `t`.
    fn value(&self, t: f64) -> [f64; 2];
}

impl Signal for HarmonicSum {
    fn value(&self, t: f64) -> [f64; 2] {
        HarmonicSum::value(self, t)
    }
}

/// The zero signal (no tremor).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Zero;

impl Signal for Zero {
    fn value(&self, _t: f64) -> [f64; 2] {
        [0.0; 2]
    }
}

/// A signal multiplied by per-axis gains.
#[derive(Debug, Clone, PartialEq)]
pub struct Scaled<S> {
    /// The signal.
    pub signal: S,
    /// Gain per axis.
    pub gain: [f64; 2],
}

impl<S: Signal> Signal for Scaled<S> {
    fn value(&self, t: f64) -> [f64; 2] {
        let v = self.signal.value(t);
        [v[0] * self.gain[0], v[1] * self.gain[1]]
    }
}
