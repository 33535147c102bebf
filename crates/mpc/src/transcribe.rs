//! Transcription of the paper's MPC problem (eq. 7-10) into an optimal-control QP:
//!
//! ```text
//! min |x_N - x_N^des|_P^2 + sum_k ( |x_k - x_k^des|_Q^2 + |u_k|_R^2 )
//! s.t. x_{k+1} = A_k x_k + B_k u_k + E_k h_k + c_k,  X_l <= x_k <= X_u,  U_l <= u_k <= U_u
//! ```
//!
//! The paper's weights have no 1/2; the QP format's do: `Q_qp = 2 Q`, `q = -2 Q x^des`,
//! `R_qp = 2 R`. The predicted human torque `h_k` (zero, or a tremor estimate) enters the
//! affine term. An optional input reference `u_k^ref` turns the input cost into
//! `|u_k - u_k^ref|_R^2` (`r = -2 R u^ref`): the active controller's feed-forward (gravity hold
//! plus the forecast tremor's cancellation) then costs nothing, only departures from it do. State bounds may be soft (exact penalty): with Euler the angles at k = 1 do not
//! depend on `u_0`, so hard angle bounds make the QP infeasible whenever the wrist is pushed past
//! a limit.

use crate::discretize::StageModel;
use multibody::{NU, NX};
use nalgebra::{Matrix2, SVector, Vector2, Vector4};
use ocp_qp::{OcpDims, OcpError, OcpQp, SoftPenalty};

/// Cost weights in the paper's convention (`|e|_Q^2 = e' Q e`, no 1/2), diagonal.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Weights {
    /// Stage state weights `[RUD, FE, dRUD, dFE]`.
    pub q: [f64; NX],
    /// Terminal state weights.
    pub p: [f64; NX],
    /// Input weights.
    pub r: [f64; NU],
}

impl Weights {
    /// The paper's weights: `Q = P = diag(200, 1000, 0.1, 0.1)`, `R = 0.4 I`.
    pub fn paper() -> Self {
        Self {
            q: [200.0, 1000.0, 0.1, 0.1],
            p: [200.0, 1000.0, 0.1, 0.1],
            r: [0.4, 0.4],
        }
    }
}

/// Wrist-space torque limits (N m): `min <= B(q) u <= max` with `B` the device-to-wrist map.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WristLimits {
    /// Lower ends `[RUD, FE]`.
    pub min: [f64; NU],
    /// Upper ends.
    pub max: [f64; NU],
}

/// Limits of the MPC (rad, rad/s, N m) and the penalty that makes state limits soft.
///
/// The box `u_min..u_max` applies to the device inputs `u` (the wrist torques for the forearm
/// model, the motor torques `u21`, `u22` for TAWE) and is also the final clamp of every torque
/// sent out. `wrist`, when set, adds the general constraints `min <= B(q) u <= max` with `B` taken
/// at the linearisation point (the paper's limits are wrist torques).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Limits {
    /// State lower / upper bounds `[RUD, FE, dRUD, dFE]`.
    pub x_min: [f64; NX],
    /// State upper bounds.
    pub x_max: [f64; NX],
    /// Input lower bounds.
    pub u_min: [f64; NU],
    /// Input upper bounds.
    pub u_max: [f64; NU],
    /// `Some`: state bounds are soft with this penalty; `None`: hard.
    pub soft: Option<SoftPenalty>,
    /// Wrist-space torque limits (general constraints), if any.
    pub wrist: Option<WristLimits>,
}

impl Limits {
    /// The paper's limits: FE in [-1.31, 1.31], RUD in [-0.79, 0.44] rad, rates in
    /// [-3 pi/2, 3 pi/2] rad/s, torques RUD [-9.5, 11] and FE [-12, 7] N m (+RUD radial,
    /// +FE extension) both as wrist-space limits and, for want of motor data, as the device box;
    /// soft state bounds (l1 = 1e3, l2 = 1e2).
    pub fn paper() -> Self {
        let v = 1.5 * core::f64::consts::PI;
        Self {
            x_min: [-0.79, -1.31, -v, -v],
            x_max: [0.44, 1.31, v, v],
            u_min: [-9.5, -12.0],
            u_max: [11.0, 7.0],
            soft: Some(SoftPenalty { l1: 1e3, l2: 1e2 }),
            wrist: Some(WristLimits {
                min: [-9.5, -12.0],
                max: [11.0, 7.0],
            }),
        }
    }
}

impl Limits {
    /// `u` moved into the device box (a NaN entry becomes the box value nearest zero): the last
    /// line of defence before a torque is sent out.
    pub fn clamp_input(&self, u: &Vector2<f64>) -> Vector2<f64> {
        Vector2::from_fn(|i, _| {
            let v = if u[i].is_nan() { 0.0 } else { u[i] };
            v.clamp(self.u_min[i], self.u_max[i])
        })
    }
}

/// A QP of horizon `n` shaped for [`transcribe_into`] with `limits` (two general rows per input
/// stage when wrist limits are set). Allocates: build it once at setup.
pub fn allocate(n: usize, limits: &Limits) -> Result<OcpQp, OcpError> {
    let mut dims = OcpDims::new(n, NX, NU)?;
    if limits.wrist.is_some() {
        for k in 0..n {
            dims = dims.with_general(k, NU)?;
        }
    }
    OcpQp::new(dims)
}

/// Writes the MPC problem into `qp` (from [`allocate`] with the same limits) in place, without
/// allocating: initial state `x0`, stage models, the device-to-wrist torque map `wrist_map`
/// (used by wrist limits), references `x_ref[0..=N]`, input references `u_ref[0..N]` (`None`:
/// zero, the paper's `|u|_R^2`) and predicted human torques `h[0..N]`.
#[allow(clippy::too_many_arguments)]
pub fn transcribe_into(
    qp: &mut OcpQp,
    x0: &Vector4<f64>,
    stages: &[StageModel],
    wrist_map: &Matrix2<f64>,
    x_ref: &[Vector4<f64>],
    u_ref: Option<&[Vector2<f64>]>,
    h: &[Vector2<f64>],
    weights: &Weights,
    limits: &Limits,
) -> Result<(), OcpError> {
    let n = qp.dims.n;
    if qp.dims.nx != NX
        || qp.dims.nu != NU
        || stages.len() != n
        || x_ref.len() != n + 1
        || h.len() != n
        || u_ref.is_some_and(|u| u.len() != n)
    {
        return Err(OcpError::Dimension(format!(
            "transcription needs N = {n} stages, human torques and input references (if any) and N + 1 references (got {}, {}, {}, {})",
            stages.len(),
            h.len(),
            u_ref.map_or(n, <[_]>::len),
            x_ref.len()
        )));
    }
    for i in 0..NX {
        qp.x0[i] = x0[i];
    }
    for (k, st) in qp.stages.iter_mut().enumerate() {
        let w = if k == n { &weights.p } else { &weights.q };
        for i in 0..NX {
            for j in 0..NX {
                st.q_mat[(i, j)] = if i == j { 2.0 * w[i] } else { 0.0 };
            }
            st.q[i] = -2.0 * w[i] * x_ref[k][i];
            if k > 0 {
                st.lbx[i] = limits.x_min[i];
                st.ubx[i] = limits.x_max[i];
                st.soft[i] = limits.soft;
            }
        }
        if k < n {
            let m = &stages[k];
            let c: SVector<f64, NX> = m.c + m.e * h[k];
            for i in 0..NX {
                for j in 0..NX {
                    st.a[(i, j)] = m.a[(i, j)];
                }
                for j in 0..NU {
                    st.b[(i, j)] = m.b[(i, j)];
                }
                st.c[i] = c[i];
            }
            for i in 0..NU {
                for j in 0..NU {
                    st.r_mat[(i, j)] = if i == j { 2.0 * weights.r[i] } else { 0.0 };
                }
                st.r[i] = u_ref.map_or(0.0, |u| -2.0 * weights.r[i] * u[k][i]);
                st.lbu[i] = limits.u_min[i];
                st.ubu[i] = limits.u_max[i];
            }
            if let Some(w) = &limits.wrist {
                for i in 0..NU {
                    for j in 0..NU {
                        st.dg[(i, j)] = wrist_map[(i, j)];
                    }
                    for j in 0..NX {
                        st.cg[(i, j)] = 0.0;
                    }
                    st.lg[i] = w.min[i];
                    st.ug[i] = w.max[i];
                }
            }
        }
    }
    Ok(())
}
