//! Reference trajectories `x_ref(t) = [RUD, FE, dRUD, dFE]` (rad, rad/s).

use nalgebra::Vector4;
use tremor::HarmonicSum;

/// A reference the controllers track.
pub trait Reference {
    /// The reference state at time `t` \[s\].
    fn state(&self, t: f64) -> Vector4<f64>;
}

/// Writes the reference at `t, t + dt, ...` into `refs` (one per stage of a horizon).
pub(crate) fn fill_horizon(refs: &mut [Vector4<f64>], reference: &dyn Reference, t: f64, dt: f64) {
    for (k, r) in refs.iter_mut().enumerate() {
        *r = reference.state(t + k as f64 * dt);
    }
}

/// Hold a constant pose `[RUD, FE]` \[rad\].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Hold(pub [f64; 2]);

impl Reference for Hold {
    fn state(&self, _t: f64) -> Vector4<f64> {
        Vector4::new(self.0[0], self.0[1], 0.0, 0.0)
    }
}

/// A quasi-periodic reference: `offset + signal(t)` with its exact derivative (the authors'
/// reference generator is [`HarmonicSum::reference`]).
#[derive(Debug, Clone, PartialEq)]
pub struct Quasiperiodic {
    /// Mean pose `[RUD, FE]` \[rad\].
    pub offset: [f64; 2],
    /// The harmonic part \[rad\].
    pub signal: HarmonicSum,
}

impl Reference for Quasiperiodic {
    fn state(&self, t: f64) -> Vector4<f64> {
        let (y, dy) = (self.signal.value(t), self.signal.derivative(t));
        Vector4::new(self.offset[0] + y[0], self.offset[1] + y[1], dy[0], dy[1])
    }
}
