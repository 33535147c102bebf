//! The receding-horizon controller (the paper's section 3) with a prepare/feedback split:
//!
//! * [`Mpc::prepare`] (before the measurement): every `linearize_every` steps re-linearise the
//!   plant at the predicted state and the last applied input, discretise, and write the QP for
//!   the coming horizon (references, predicted human torque);
//! * [`Mpc::feedback`] (when the measurement arrives): set `x_0`, solve (warm-started), apply
//!   `u_0` clamped to the torque limits.
//!
//! If the QP is not solved, a documented fallback is applied and counted: the previous plan
//! shifted by one step (while it lasts), else a saturated PD + gravity feed-forward towards the
//! reference; either is clamped to the limits. The torque returned is always inside the limits. `feedback` allocates nothing.

use crate::discretize::{Discretization, StageModel};
use crate::pd::pd_gravity_input;
use crate::transcribe::{allocate, transcribe_into, Limits, Weights};
use multibody::{ModelError, Plant, NU, NX};
use nalgebra::{Vector2, Vector4};
use ocp_qp::{
    ActiveSetSettings, Backend, IpmSettings, OcpError, OcpQp, OcpQpSol, OcpSolver, SolveStatus,
    SolverKind,
};

/// Settings of the MPC (documented defaults: the paper's).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MpcSettings {
    /// Horizon N (default 20).
    pub horizon: usize,
    /// Control period \[s\] (default 0.002: 500 Hz).
    pub dt: f64,
    /// Re-linearise every this many control steps (default 5: 100 Hz).
    pub linearize_every: usize,
    /// Discretisation (default Euler, eq. 4).
    pub discretization: Discretization,
    /// Cost weights (default the paper's).
    pub weights: Weights,
    /// Limits (default the paper's, soft state bounds).
    pub limits: Limits,
    /// The QP solver (default the dual active-set solver: on this problem the fastest, and
    /// exact; `riccati` for the interior point, `clarabel` for validation).
    pub qp_solver: SolverKind,
    /// Settings of the interior-point solver (default 1e-6 tolerances, warm start on).
    pub ipm: IpmSettings,
    /// Settings of the active-set solver (default: warm start, no costates).
    pub active_set: ActiveSetSettings,
    /// Re-linearise along the predicted trajectory (one linearisation per stage, at the last
    /// plan's states and inputs) instead of once at the predicted state (default false).
    pub along_prediction: bool,
    /// Gains `[Kp, Kd]` (N m/rad, N m s/rad) of the saturated PD + gravity feed-forward fallback
    /// used when no solved plan is left (default 10, 0.1).
    pub fallback_pd: [f64; 2],
}

impl Default for MpcSettings {
    fn default() -> Self {
        Self {
            horizon: 20,
            dt: 0.002,
            linearize_every: 5,
            discretization: Discretization::Euler,
            weights: Weights::paper(),
            limits: Limits::paper(),
            qp_solver: SolverKind::ActiveSet,
            ipm: IpmSettings {
                warm_start: true,
                ..IpmSettings::realtime()
            },
            active_set: ActiveSetSettings {
                full_solution: false,
                ..ActiveSetSettings::default()
            },
            along_prediction: false,
            fallback_pd: [10.0, 0.1],
        }
    }
}

impl MpcSettings {
    /// Checks ranges.
    pub fn validate(&self) -> Result<(), ControlError> {
        let bad = |what: &str| Err(ControlError::Settings(what.to_string()));
        if self.horizon == 0 {
            return bad("horizon must be >= 1");
        }
        if !(self.dt.is_finite() && self.dt > 0.0) {
            return bad("dt must be finite and > 0 s");
        }
        if self.linearize_every == 0 {
            return bad("linearize_every must be >= 1");
        }
        let w = &self.weights;
        if w.q
            .iter()
            .chain(&w.p)
            .chain(&w.r)
            .any(|v| !(v.is_finite() && *v >= 0.0))
            || w.r.iter().any(|r| *r <= 0.0)
        {
            return bad("weights must be finite and >= 0, input weights > 0");
        }
        let l = &self.limits;
        if (0..NX).any(|i| l.x_min[i].partial_cmp(&l.x_max[i]) != Some(core::cmp::Ordering::Less))
            || (0..NU)
                .any(|i| l.u_min[i].partial_cmp(&l.u_max[i]) != Some(core::cmp::Ordering::Less))
        {
            return bad("limits must satisfy min < max");
        }
        if l.u_min.iter().chain(&l.u_max).any(|v| !v.is_finite()) {
            return bad("torque limits must be finite");
        }
        if self
            .fallback_pd
            .iter()
            .any(|g| !(g.is_finite() && *g >= 0.0))
        {
            return bad("fallback PD gains must be finite and >= 0");
        }
        self.ipm
            .validate()
            .and_then(|_| self.active_set.validate())
            .map_err(|e| ControlError::Settings(e.to_string()))
    }
}

/// Checks the inputs of a prepare step over a horizon of `n`: lengths, and finite values.
pub(crate) fn check_prepare(
    n: usize,
    x_pred: &Vector4<f64>,
    x_ref: &[Vector4<f64>],
    h_pred: &[Vector2<f64>],
) -> Result<(), ControlError> {
    if x_ref.len() != n + 1 || h_pred.len() != n {
        return Err(ControlError::Dimension(format!(
            "prepare needs {} references and {n} predicted torques (got {} and {})",
            n + 1,
            x_ref.len(),
            h_pred.len()
        )));
    }
    if x_pred.iter().any(|v| !v.is_finite()) {
        return Err(ControlError::NonFinite("predicted state"));
    }
    if x_ref
        .iter()
        .flat_map(|r| r.iter())
        .chain(h_pred.iter().flat_map(|h| h.iter()))
        .any(|v| !v.is_finite())
    {
        return Err(ControlError::NonFinite("reference or predicted torque"));
    }
    Ok(())
}

/// The stage model of `plant` linearised at `(x, u, h)` and discretised over `dt`.
pub(crate) fn linearize_at<P: Plant>(
    plant: &P,
    x: &Vector4<f64>,
    u: &Vector2<f64>,
    h: &Vector2<f64>,
    dt: f64,
    method: Discretization,
) -> Result<StageModel, ControlError> {
    let lin = plant.linearize(x, u, h).map_err(ControlError::Model)?;
    Ok(StageModel::new(&lin, x, u, h, dt, method))
}

/// Misuse and bad input of the controller.
#[derive(Debug, Clone, PartialEq)]
pub enum ControlError {
    /// Settings out of range.
    Settings(String),
    /// A measurement, reference or predicted torque is NaN or infinite.
    NonFinite(&'static str),
    /// References or predicted torques of the wrong length.
    Dimension(String),
    /// The plant could not be linearised at the predicted state.
    Model(ModelError),
    /// The QP could not be built.
    Qp(OcpError),
}

impl core::fmt::Display for ControlError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            ControlError::Settings(s) => write!(f, "invalid MPC settings: {s}"),
            ControlError::NonFinite(w) => write!(f, "non-finite {w}"),
            ControlError::Dimension(s) => write!(f, "{s}"),
            ControlError::Model(e) => write!(f, "model: {e}"),
            ControlError::Qp(e) => write!(f, "QP: {e}"),
        }
    }
}

impl std::error::Error for ControlError {}

/// What `feedback` did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ControlOutput {
    /// Device torque to apply [N m], inside the limits.
    pub u: Vector2<f64>,
    /// QP status of this step.
    pub status: SolveStatus,
    /// `true` if the fallback torque was applied instead of the QP's.
    pub fallback: bool,
    /// QP iterations.
    pub iterations: usize,
    /// QP solve time \[us\].
    pub solve_time_us: f64,
}

/// Counters over the controller's life.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct MpcStats {
    /// Feedback steps.
    pub steps: usize,
    /// QPs not solved.
    pub qp_failures: usize,
    /// Fallback torques applied.
    pub fallbacks: usize,
    /// Linearisations.
    pub linearizations: usize,
}

/// The successive-linearisation MPC for a plant `P`.
#[derive(Debug)]
pub struct Mpc<P: Plant> {
    plant: P,
    settings: MpcSettings,
    qp: OcpQp,
    solver: Backend,
    sol: OcpQpSol,
    stages: Vec<StageModel>,
    /// Device-to-wrist torque map `B` at the linearisation point.
    wrist_map: nalgebra::Matrix2<f64>,
    step: usize,
    u_last: Vector2<f64>,
    /// The reference at the current step (for the PD fallback).
    x_ref0: Vector4<f64>,
    /// The inputs of the last solved plan, and the steps since it was solved.
    plan: Vec<Vector2<f64>>,
    plan_age: usize,
    have_plan: bool,
    stats: MpcStats,
}

impl<P: Plant> Mpc<P> {
    /// Builds the controller; all memory is allocated here.
    pub fn new(plant: P, settings: MpcSettings) -> Result<Self, ControlError> {
        settings.validate()?;
        let qp = allocate(settings.horizon, &settings.limits).map_err(ControlError::Qp)?;
        let solver = Backend::new(
            settings.qp_solver,
            &qp.dims,
            settings.ipm,
            settings.active_set,
        )
        .map_err(ControlError::Qp)?;
        let sol = OcpQpSol::new(&qp.dims);
        let zero = StageModel {
            a: nalgebra::Matrix4::identity(),
            b: nalgebra::Matrix4x2::zeros(),
            e: nalgebra::Matrix4x2::zeros(),
            c: Vector4::zeros(),
        };
        Ok(Self {
            plant,
            stages: vec![zero; settings.horizon],
            plan: vec![Vector2::zeros(); settings.horizon],
            wrist_map: nalgebra::Matrix2::identity(),
            settings,
            qp,
            solver,
            sol,
            step: 0,
            u_last: Vector2::zeros(),
            x_ref0: Vector4::zeros(),
            plan_age: 0,
            have_plan: false,
            stats: MpcStats::default(),
        })
    }

    /// The settings.
    pub fn settings(&self) -> &MpcSettings {
        &self.settings
    }

    /// The counters.
    pub fn stats(&self) -> &MpcStats {
        &self.stats
    }

    /// The QP of the current step (for dumping to a file).
    pub fn qp(&self) -> &OcpQp {
        &self.qp
    }

    /// The plant.
    pub fn plant(&self) -> &P {
        &self.plant
    }

    /// The stage model of the first stage (the latest linearisation), e.g. for an observer.
    pub fn stage(&self) -> &StageModel {
        &self.stages[0]
    }

    /// The device-to-wrist torque map `B` at the latest linearisation point.
    pub fn wrist_map(&self) -> &nalgebra::Matrix2<f64> {
        &self.wrist_map
    }

    /// Prepares the next step at the predicted state `x_pred` with references `x_ref[0..=N]`
    /// and predicted human torques `h_pred[0..N]`: re-linearises when due and writes the QP.
    pub fn prepare(
        &mut self,
        x_pred: &Vector4<f64>,
        x_ref: &[Vector4<f64>],
        h_pred: &[Vector2<f64>],
    ) -> Result<(), ControlError> {
        self.prepare_tracking(x_pred, x_ref, None, h_pred)
    }

    /// [`Mpc::prepare`] with input references `u_ref[0..N]` (device torques, N m): the input
    /// cost becomes `|u_k - u_ref_k|_R^2` (see [`transcribe_into`]).
    pub fn prepare_tracking(
        &mut self,
        x_pred: &Vector4<f64>,
        x_ref: &[Vector4<f64>],
        u_ref: Option<&[Vector2<f64>]>,
        h_pred: &[Vector2<f64>],
    ) -> Result<(), ControlError> {
        let n = self.settings.horizon;
        if u_ref.is_some_and(|u| u.len() != n) {
            return Err(ControlError::Dimension(format!(
                "prepare needs {n} input references (got {})",
                u_ref.map_or(0, <[_]>::len)
            )));
        }
        if u_ref.is_some_and(|u| u.iter().flat_map(|v| v.iter()).any(|v| !v.is_finite())) {
            return Err(ControlError::NonFinite("input reference"));
        }
        check_prepare(n, x_pred, x_ref, h_pred)?;
        self.x_ref0 = x_ref[0];
        if self.step.is_multiple_of(self.settings.linearize_every) || self.stats.linearizations == 0
        {
            let (dt, method) = (self.settings.dt, self.settings.discretization);
            // Along the prediction only right after a solved plan (`sol` then holds it).
            let along = self.settings.along_prediction && self.have_plan && self.plan_age == 0;
            if along {
                // One linearisation per stage, at the last plan's predicted state and input
                // (shifted one step to the new horizon); falls back to x_pred where the plan's
                // state leaves the model's range.
                let n = self.settings.horizon;
                for k in 0..n {
                    let j = (k + 1).min(n);
                    let xk = if k == 0 {
                        *x_pred
                    } else {
                        Vector4::from_fn(|i, _| self.sol.x[j][i])
                    };
                    let uk = self.plan[(k + 1).min(n - 1)];
                    let lin = match self.plant.linearize(&xk, &uk, &h_pred[k]) {
                        Ok(lin) => lin,
                        Err(_) => self
                            .plant
                            .linearize(x_pred, &self.u_last, &h_pred[k])
                            .map_err(ControlError::Model)?,
                    };
                    self.stages[k] = StageModel::new(&lin, &xk, &uk, &h_pred[k], dt, method);
                    self.stats.linearizations += 1;
                }
            } else {
                let stage =
                    linearize_at(&self.plant, x_pred, &self.u_last, &h_pred[0], dt, method)?;
                self.stages.fill(stage);
            }
            self.wrist_map = self
                .plant
                .wrist_terms(x_pred)
                .map_err(ControlError::Model)?
                .b;
            if !along {
                self.stats.linearizations += 1;
            }
        }
        transcribe_into(
            &mut self.qp,
            x_pred,
            &self.stages,
            &self.wrist_map,
            x_ref,
            u_ref,
            h_pred,
            &self.settings.weights,
            &self.settings.limits,
        )
        .map_err(ControlError::Qp)?;
        // The solver's matrix-only work (the active set's condensing, when the matrices
        // changed); `feedback` then trusts that only x0 differs.
        self.solver.prepare(&self.qp).map_err(ControlError::Qp)
    }

    /// The QP solver's name.
    pub fn solver_name(&self) -> &'static str {
        self.solver.name()
    }

    /// The saturated PD + gravity feed-forward torque at `x` towards the current reference,
    /// `B(q)^-1 (bias(q_ref, 0) + Kp e + Kd e')`; the last applied torque if the model cannot be
    /// evaluated.
    fn pd_fallback(&self, x: &Vector4<f64>) -> Vector2<f64> {
        let [kp, kd] = self.settings.fallback_pd;
        pd_gravity_input(&self.plant, x, &self.x_ref0, [kp; 2], [kd; 2]).unwrap_or(self.u_last)
    }

    /// Solves for the measured state `x` and returns the torque to apply (always inside the
    /// limits; see the module docs for the fallback).
    pub fn feedback(&mut self, x: &Vector4<f64>) -> Result<ControlOutput, ControlError> {
        if x.iter().any(|v| !v.is_finite()) {
            return Err(ControlError::NonFinite("measured state"));
        }
        for i in 0..NX {
            self.qp.x0[i] = x[i];
        }
        self.step += 1;
        self.stats.steps += 1;
        let limits = self.settings.limits;
        if self.have_plan && self.plan_age == 0 {
            // Receding-horizon warm start: the previous plan and multipliers, one stage on.
            self.solver.shift(&mut self.sol);
        }
        let info = self
            .solver
            .solve_prepared(&self.qp, &mut self.sol)
            .map_err(ControlError::Qp)?;
        let solved =
            info.status == SolveStatus::Solved && self.sol.u[0].iter().all(|v| v.is_finite());
        let (u, fallback) = if solved {
            for (p, u) in self.plan.iter_mut().zip(&self.sol.u) {
                *p = Vector2::new(u[0], u[1]);
            }
            self.have_plan = true;
            self.plan_age = 0;
            (limits.clamp_input(&self.plan[0]), false)
        } else {
            self.stats.qp_failures += 1;
            self.stats.fallbacks += 1;
            self.plan_age += 1;
            let shifted = if self.have_plan && self.plan_age < self.settings.horizon {
                self.plan[self.plan_age]
            } else {
                self.pd_fallback(x)
            };
            (limits.clamp_input(&shifted), true)
        };
        self.u_last = u;
        Ok(ControlOutput {
            u,
            status: info.status,
            fallback,
            iterations: info.iterations,
            solve_time_us: info.solve_time_us,
        })
    }
}
