//! A model-independent snapshot of a reduced model at one state (for reports and the CLI).

use multibody::{ModelError, Plant, ReducedDynamics, NU, NX};
use nalgebra::{Matrix2, SVector, Vector2};

/// Reduced quantities at one state, convention `M qdd + bias = B u + B_h h`.
#[derive(Debug, Clone, PartialEq)]
pub struct Evaluation {
    /// Full coordinates \[rad\], in the model's coordinate order.
    pub q: Vec<f64>,
    /// Full velocities [rad/s].
    pub qd: Vec<f64>,
    /// Reduced mass matrix [kg m^2].
    pub mass: Matrix2<f64>,
    /// Reduced bias (gravity, damping, Coriolis/centripetal, loop terms) [N m].
    pub bias: Vector2<f64>,
    /// Device input map (N m per N m).
    pub b: Matrix2<f64>,
    /// Human torque map (N m per N m).
    pub b_h: Matrix2<f64>,
    /// Independent accelerations [rad/s^2] under the given inputs.
    pub qdd: Vector2<f64>,
    /// Max-norm of the constraint residual at `q`.
    pub constraint_residual: f64,
}

impl Evaluation {
    /// Builds the snapshot from reduced dynamics and inputs.
    pub fn new<const NQ: usize>(
        rd: &ReducedDynamics<f64, NQ, 2>,
        u: &SVector<f64, NU>,
        h: &SVector<f64, NU>,
    ) -> Result<Self, ModelError> {
        Ok(Self {
            q: rd.q.iter().copied().collect(),
            qd: rd.qd.iter().copied().collect(),
            mass: rd.mass,
            bias: rd.bias,
            b: rd.b,
            b_h: rd.b_h,
            qdd: rd.acceleration(u, h)?,
            constraint_residual: rd.residual,
        })
    }
}

/// A reduced wrist model: a [`Plant`] that can also report its full-coordinate quantities.
pub trait WristModel: Plant {
    /// Names of the full coordinates, in order (e.g. `["RUD", "FE", "SP"]`).
    fn coordinate_names(&self) -> &'static [&'static str];

    /// Names of the two device inputs (e.g. `["u_RUD", "u_FE"]`).
    fn input_names(&self) -> [&'static str; 2];

    /// Reduced quantities at state `x` with device torque `u` and human torque `h` [N m].
    fn evaluate(
        &self,
        x: &SVector<f64, NX>,
        u: &SVector<f64, NU>,
        h: &SVector<f64, NU>,
    ) -> Result<Evaluation, ModelError>;
}
