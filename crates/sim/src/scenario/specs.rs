//! The controllers' sections of a scenario: `[pd]`, `[mpc]` (also the weights and limits of
//! `mpc_active`) and `[active]`.

use super::{range, ScenarioError};
use mpc::{ActiveSettings, EstimatorKind, Limits, Weights, WristLimits};
use serde::{Deserialize, Serialize};

/// PD gains.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct PdSpec {
    /// Proportional gains (N m/rad).
    pub kp: [f64; 2],
    /// Derivative gains (N m s/rad).
    pub kd: [f64; 2],
}

impl Default for PdSpec {
    fn default() -> Self {
        Self {
            kp: [10.0; 2],
            kd: [0.1; 2],
        }
    }
}

/// MPC options.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct MpcSpec {
    /// Horizon (1..=200).
    pub horizon: usize,
    /// Re-linearise every this many steps (>= 1).
    pub linearize_every: usize,
    /// `euler` or `zoh`.
    pub discretization: DiscretizationSpec,
    /// Re-linearise along the predicted trajectory (default false).
    pub along_prediction: bool,
    /// The QP solver (default `active-set`).
    pub solver: SolverSpec,
    /// The QP solver's iteration cap, 1..=100000 (default: the solver's own). A capped solve
    /// is a failed one: the MPC applies its documented fallback and counts it.
    pub max_iterations: Option<usize>,
    /// The active set computes every row's Gram column in the MPC's prepare phase instead of
    /// when a row is first met (default false; see `ocp_qp::ActiveSetSettings::gram_in_prepare`):
    /// a costlier prepare for a feedback step that never runs a Riccati solve for a row.
    pub gram_in_prepare: bool,
    /// Stage state weights `Q` `[RUD, FE, dRUD, dFE]` in the paper's convention (no 1/2),
    /// each in [0, 1e8] (default the paper's 200, 1000, 0.1, 0.1; also `mpc_active`'s).
    pub q: [f64; 4],
    /// Terminal state weights `P`, each in [0, 1e8] (default = the paper's `Q`).
    pub p: [f64; 4],
    /// Input weights `R`, each in [1e-9, 1e6] (default the paper's 0.4).
    pub r: [f64; 2],
    /// State lower bounds `[RUD, FE, dRUD, dFE]` (rad, rad/s), soft in the MPC (default the
    /// paper's -0.79, -1.31, -3 pi/2, -3 pi/2).
    pub x_min: [f64; 4],
    /// State upper bounds (default 0.44, 1.31, 3 pi/2, 3 pi/2).
    pub x_max: [f64; 4],
    /// Device torque lower bounds (N m), in [-100, 0), also the wrist-torque limits and the
    /// final clamp of every controller (default the paper's -9.5, -12).
    pub u_min: [f64; 2],
    /// Device torque upper bounds (N m), in (0, 100] (default 11, 7).
    pub u_max: [f64; 2],
}

impl Default for MpcSpec {
    fn default() -> Self {
        let (weights, limits) = (Weights::paper(), Limits::paper());
        Self {
            horizon: 20,
            linearize_every: 5,
            discretization: DiscretizationSpec::Euler,
            along_prediction: false,
            solver: SolverSpec::ActiveSet,
            max_iterations: None,
            gram_in_prepare: false,
            q: weights.q,
            p: weights.p,
            r: weights.r,
            x_min: limits.x_min,
            x_max: limits.x_max,
            u_min: limits.u_min,
            u_max: limits.u_max,
        }
    }
}

impl MpcSpec {
    /// The MPC's weights.
    pub fn weights(&self) -> Weights {
        Weights {
            q: self.q,
            p: self.p,
            r: self.r,
        }
    }

    /// The limits of every controller: the paper's, with the bounds of this section (the
    /// torque bounds are both the device box and the wrist-torque limits).
    pub fn limits(&self) -> Limits {
        let paper = Limits::paper();
        Limits {
            x_min: self.x_min,
            x_max: self.x_max,
            u_min: self.u_min,
            u_max: self.u_max,
            wrist: paper.wrist.map(|_| WristLimits {
                min: self.u_min,
                max: self.u_max,
            }),
            ..paper
        }
    }

    /// Checks ranges; errors name `source` and the key.
    pub fn validate(&self, source: &str) -> Result<(), ScenarioError> {
        range(source, "mpc.horizon", self.horizon as f64, 1.0, 200.0)?;
        if let Some(it) = self.max_iterations {
            range(source, "mpc.max_iterations", it as f64, 1.0, 1e5)?;
        }
        range(
            source,
            "mpc.linearize_every",
            self.linearize_every as f64,
            1.0,
            1000.0,
        )?;
        for i in 0..4 {
            range(source, &format!("mpc.q[{i}]"), self.q[i], 0.0, 1e8)?;
            range(source, &format!("mpc.p[{i}]"), self.p[i], 0.0, 1e8)?;
            range(
                source,
                &format!("mpc.x_min[{i}]"),
                self.x_min[i],
                -100.0,
                100.0,
            )?;
            range(
                source,
                &format!("mpc.x_max[{i}]"),
                self.x_max[i],
                self.x_min[i] + 1e-6,
                100.0,
            )?;
        }
        for i in 0..2 {
            range(source, &format!("mpc.r[{i}]"), self.r[i], 1e-9, 1e6)?;
            range(
                source,
                &format!("mpc.u_min[{i}]"),
                self.u_min[i],
                -100.0,
                -1e-6,
            )?;
            range(
                source,
                &format!("mpc.u_max[{i}]"),
                self.u_max[i],
                1e-6,
                100.0,
            )?;
        }
        Ok(())
    }
}

/// QP solver names of a scenario.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum SolverSpec {
    /// The dual active-set solver.
    ActiveSet,
    /// The Riccati interior-point solver.
    Riccati,
    /// Clarabel (for validation: allocates every step).
    Clarabel,
}

impl SolverSpec {
    /// The solver it names.
    pub fn kind(&self) -> ocp_qp::SolverKind {
        match self {
            SolverSpec::ActiveSet => ocp_qp::SolverKind::ActiveSet,
            SolverSpec::Riccati => ocp_qp::SolverKind::Riccati,
            SolverSpec::Clarabel => ocp_qp::SolverKind::Clarabel,
        }
    }
}

/// Discretisation names.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum DiscretizationSpec {
    /// Forward Euler (the paper's eq. 4).
    Euler,
    /// Exact zero-order hold.
    Zoh,
}

/// Estimator names of `[active]`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum EstimatorSpec {
    /// BMFLC with an LMS update.
    Bmflc,
    /// WFLC.
    Wflc,
    /// BMFLC with a Kalman-filter update, steady-state gain.
    Kalman,
    /// BMFLC with a Kalman-filter update, time-varying gain and shaped process noise.
    #[serde(rename = "kalman-shaped")]
    KalmanShaped,
}

/// The `[active]` section: the settings of `mpc_active` beyond the `[mpc]` ones (every key
/// optional; defaults and meaning in `mpc::ActiveSettings`).
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct ActiveSpec {
    /// `kalman` (default), `bmflc` or `wflc`.
    pub estimator: EstimatorSpec,
    /// Estimator band \[Hz\] (default 2.5-13).
    pub band: [f64; 2],
    /// BMFLC frequency spacing \[Hz\] (default 0.5).
    pub spacing: f64,
    /// Adaptation gain per sample (default 0.004).
    pub mu: f64,
    /// Voluntary low-pass corner \[Hz\] (default 1).
    pub voluntary_hz: f64,
    /// Pull towards the scenario's reference, 0..=1 (default: 1, hold it, except for a `free`
    /// reference: 0, follow the wearer).
    pub hold: Option<f64>,
    /// Bound of the forecast torque \[N m\] (default 5).
    pub max_torque: f64,
}

impl Default for ActiveSpec {
    fn default() -> Self {
        let d = ActiveSettings::default();
        Self {
            estimator: match d.estimator {
                EstimatorKind::Bmflc => EstimatorSpec::Bmflc,
                EstimatorKind::Wflc => EstimatorSpec::Wflc,
                EstimatorKind::Kalman => EstimatorSpec::Kalman,
                EstimatorKind::KalmanShaped => EstimatorSpec::KalmanShaped,
            },
            band: d.band_hz,
            spacing: d.spacing_hz,
            mu: d.mu,
            voluntary_hz: d.voluntary_hz,
            hold: None,
            max_torque: d.max_torque,
        }
    }
}

impl ActiveSpec {
    /// The controller settings it names (`hold` unset: the default's).
    pub fn settings(&self) -> ActiveSettings {
        let d = ActiveSettings::default();
        ActiveSettings {
            estimator: match self.estimator {
                EstimatorSpec::Bmflc => EstimatorKind::Bmflc,
                EstimatorSpec::Wflc => EstimatorKind::Wflc,
                EstimatorSpec::Kalman => EstimatorKind::Kalman,
                EstimatorSpec::KalmanShaped => EstimatorKind::KalmanShaped,
            },
            band_hz: self.band,
            spacing_hz: self.spacing,
            mu: self.mu,
            voluntary_hz: self.voluntary_hz,
            hold: self.hold.unwrap_or(d.hold),
            max_torque: self.max_torque,
        }
    }

    /// Checks ranges for the control period `dt`; errors name `source` and the key.
    pub fn validate(&self, source: &str, dt: f64) -> Result<(), ScenarioError> {
        self.settings()
            .validate(dt)
            .map_err(|e| ScenarioError(format!("{source}: {e}")))
    }
}
