//! The receding-horizon controller (the paper's section 3) with a prepare/feedback split:
//!
//! * [`Mpc::prepare`] (before the measurement): every `linearize_every` steps re-linearise the
//!   plant at the predicted state and the last applied input, discretise, and write the QP for
//!   the coming horizon (references, predicted human torque);
//! * [`Mpc::feedback`] (when the measurement arrives): set `x_0`, solve (warm-started), apply
//!   `u_0` clamped to the torque limits.
//!
//! A control step starts with [`Mpc::guard`] on the sample (see [`crate::guard`]: a NaN,
//! stale or implausible sample is replaced by the stage model's prediction for a few steps,
//! then [`Mpc::hold`] applies the safe hold). Faults and their responses, each counted in
//! [`MpcStats::faults`]:
//!
//! * the QP not solved (its iteration cap reached, infeasible, a numerical error, a non-finite
//!   solution, a solver error): the previous plan shifted by one step (while it lasts), else a
//!   saturated PD + gravity feed-forward towards the reference;
//! * a linearisation failing (the predicted state outside the model's range, a projection not
//!   converged): the last stage model is kept and the linearisation retried at the next step;
//!   with none yet, the PD fallback as above;
//! * a non-finite state given to `feedback` directly: the safe hold.
//!
//! Every torque is clamped to the limits: the torque returned is always finite and inside
//! them. `guard`, `hold` and `feedback` allocate nothing.

use crate::discretize::{Discretization, StageModel};
use crate::guard::{safe_hold, FaultCounts, GuardSettings, Guarded, MeasurementGuard};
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
    /// The measurement guard (default [`GuardSettings::default`]).
    pub guard: GuardSettings,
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
            guard: GuardSettings::default(),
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
        self.guard.validate().map_err(ControlError::Settings)?;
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

/// Sets the iteration cap of `solver` (built with `s`) to `cap`, or back to its setting.
pub(crate) fn cap_iterations(
    solver: &mut Backend,
    s: &MpcSettings,
    cap: Option<usize>,
) -> Result<(), ControlError> {
    let err = |e: OcpError| ControlError::Settings(format!("iteration cap: {e}"));
    match solver {
        Backend::ActiveSet(a) => a
            .set_settings(ActiveSetSettings {
                max_iterations: cap.unwrap_or(s.active_set.max_iterations),
                ..s.active_set
            })
            .map_err(err),
        Backend::Riccati(r) => r
            .set_settings(IpmSettings {
                max_iterations: cap.unwrap_or(s.ipm.max_iterations),
                ..s.ipm
            })
            .map_err(err),
        Backend::Clarabel(c) => {
            let cap = cap.unwrap_or(s.ipm.max_iterations);
            if cap == 0 {
                return Err(ControlError::Settings("iteration cap must be >= 1".into()));
            }
            c.max_iterations = u32::try_from(cap).unwrap_or(u32::MAX);
            Ok(())
        }
    }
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
    /// QP status of this step (`None`: no QP solved, the safe hold or no model yet, or a
    /// solver error).
    pub status: Option<SolveStatus>,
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
    /// Faults by kind, and the steps of the degraded responses.
    pub faults: FaultCounts,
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
    /// A linearisation has succeeded (the stage models are the plant's).
    have_model: bool,
    /// The last linearisation failed: retry at the next prepare.
    relinearize: bool,
    /// The predicted human torque of the first stage at the last prepare.
    h_last: Vector2<f64>,
    guard: MeasurementGuard,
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
            have_model: false,
            relinearize: false,
            h_last: Vector2::zeros(),
            guard: MeasurementGuard::new(settings.guard, &settings.limits),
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
        self.h_last = h_pred[0];
        if self.relinearize
            || self.step.is_multiple_of(self.settings.linearize_every)
            || self.stats.linearizations == 0
        {
            match self.relinearize_at(x_pred, h_pred) {
                Ok(()) => (self.have_model, self.relinearize) = (true, false),
                Err(_) => {
                    self.stats.faults.linearization_failed += 1;
                    self.relinearize = true;
                }
            }
        }
        if !self.have_model {
            // Nothing to transcribe with: `feedback` applies the fallback.
            return Ok(());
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

    /// Re-linearises at `x_pred` (or along the last plan) and refreshes the wrist map; on an
    /// error the stage models not yet rewritten are kept.
    fn relinearize_at(
        &mut self,
        x_pred: &Vector4<f64>,
        h_pred: &[Vector2<f64>],
    ) -> Result<(), ControlError> {
        let (dt, method) = (self.settings.dt, self.settings.discretization);
        let wrist_map = self
            .plant
            .wrist_terms(x_pred)
            .map_err(ControlError::Model)?
            .b;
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
            let stage = linearize_at(&self.plant, x_pred, &self.u_last, &h_pred[0], dt, method)?;
            self.stages.fill(stage);
        }
        self.wrist_map = wrist_map;
        if !along {
            self.stats.linearizations += 1;
        }
        Ok(())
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

    /// The first call of a control step: judges the sample `x` (`fresh = false`: none arrived)
    /// against the stage model's one-step prediction from the last state used and the torque
    /// applied (see [`crate::guard`]). Prepare and feed back with the state it returns, or call
    /// [`Mpc::hold`] on [`Guarded::Hold`].
    pub fn guard(&mut self, x: &Vector4<f64>, fresh: bool) -> Guarded {
        let (stage, u, h) = (self.stages[0], self.u_last, self.h_last);
        let model = self.have_model;
        self.guard.check(&mut self.stats.faults, x, fresh, |t| {
            model.then(|| stage.step(t, &u, &h))
        })
    }

    /// The safe hold towards the reference `x_ref` for a step without a trusted state: the
    /// passive gravity hold ([`safe_hold`]), no QP solved; counted as a fallback.
    pub fn hold(&mut self, x_ref: &Vector4<f64>) -> ControlOutput {
        let u = safe_hold(
            &self.plant,
            self.guard.trusted().as_ref(),
            x_ref,
            &self.u_last,
            &self.settings.limits,
        );
        self.fallback_output(u)
    }

    /// Counts a step whose torque `u` (inside the limits) is not the QP's.
    fn fallback_output(&mut self, u: Vector2<f64>) -> ControlOutput {
        self.step += 1;
        self.stats.steps += 1;
        self.stats.fallbacks += 1;
        self.plan_age += 1;
        self.u_last = u;
        ControlOutput {
            u,
            status: None,
            fallback: true,
            iterations: 0,
            solve_time_us: 0.0,
        }
    }

    /// Caps the QP solver's iterations from the next solve on (`None`: the configured cap), a
    /// bounded-time mode for steps whose deadline is near; a solve stopped by the cap counts as
    /// `qp_iteration_limit` and the QP fallback applies. Allocates nothing.
    pub fn set_iteration_cap(&mut self, cap: Option<usize>) -> Result<(), ControlError> {
        cap_iterations(&mut self.solver, &self.settings, cap)
    }

    /// Solves for the state `x` (measured, or the guard's prediction) and returns the torque to
    /// apply: always finite and inside the limits (see the module docs for the fallbacks).
    pub fn feedback(&mut self, x: &Vector4<f64>) -> Result<ControlOutput, ControlError> {
        if x.iter().any(|v| !v.is_finite()) {
            self.stats.faults.non_finite += 1;
            self.stats.faults.hold_steps += 1;
            let x_ref = self.x_ref0;
            return Ok(self.hold(&x_ref));
        }
        if !self.have_model {
            let u = self.settings.limits.clamp_input(&self.pd_fallback(x));
            return Ok(self.fallback_output(u));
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
        let info = self.solver.solve_prepared(&self.qp, &mut self.sol).ok();
        let status = info.map(|i| i.status);
        let solved =
            status == Some(SolveStatus::Solved) && self.sol.u[0].iter().all(|v| v.is_finite());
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
            self.stats.faults.qp_not_solved(status);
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
            status,
            fallback,
            iterations: info.map_or(0, |i| i.iterations),
            solve_time_us: info.map_or(0.0, |i| i.solve_time_us),
        })
    }
}
