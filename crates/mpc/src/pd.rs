//! PD + gravity feed-forward in wrist space, the paper's baseline and the MPC's last-resort
//! fallback: `tau = bias(q_ref, 0) + Kp (q_ref - q) + Kd (qd_ref - qd)`, applied through the
//! device map as `u = B(q)^-1 tau` (with zero gains: the passive posture hold).

use multibody::{ModelError, Plant};
use nalgebra::{Vector2, Vector4};

/// The device input of PD + gravity feed-forward at state `x` towards `x_ref`, with gains `kp`
/// (N m/rad) and `kd` (N m s/rad) per axis; not clamped.
pub fn pd_gravity_input<P: Plant>(
    plant: &P,
    x: &Vector4<f64>,
    x_ref: &Vector4<f64>,
    kp: [f64; 2],
    kd: [f64; 2],
) -> Result<Vector2<f64>, ModelError> {
    let rest = Vector4::new(x_ref[0], x_ref[1], 0.0, 0.0);
    let mut tau = plant.wrist_terms(&rest)?.bias;
    for a in 0..2 {
        tau[a] += kp[a] * (x_ref[a] - x[a]) + kd[a] * (x_ref[2 + a] - x[2 + a]);
    }
    plant
        .wrist_terms(x)?
        .b
        .lu()
        .solve(&tau)
        .ok_or(ModelError::SingularInputMap)
}
