//! Controllers behind one trait: `passive` (hold the reference pose against gravity), `pd` (the
//! paper's baseline: PD + gravity feed-forward in wrist space) and `mpc` (the paper's MPC).
//! Every torque returned is clamped to the device input limits, and every controller checks its
//! measurements with a [`mpc::MeasurementGuard`] (NaN, stale and implausible samples; see
//! `mpc::guard`), so a bad sample never gives a non-finite torque.

use crate::reference::Reference;
use mpc::guard::safe_hold;
use mpc::{
    pd_gravity_input, ControlError, ControlOutput, FaultCounts, GuardSettings, Limits,
    MeasurementGuard, Mpc, MpcSettings, MpcStats,
};
use multibody::Plant;
use nalgebra::{Vector2, Vector4};
use std::time::Instant;

/// What a controller sees at a control step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Measurement {
    /// Measured state `[RUD, FE, dRUD, dFE]` (rad, rad/s).
    pub x: Vector4<f64>,
    /// `false` when the sensor delivered no new sample this period (`x` is then the last one
    /// it delivered, as a device register holds it).
    pub fresh: bool,
}

/// QP statistics of controllers that solve QPs.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct QpStats {
    /// Solve times \[us\], one per step.
    pub solve_times_us: Vec<f64>,
    /// Wall time of the controller's prepare phase (linearisation, transcription, the
    /// solver's matrix work) \[us\], one per step.
    pub prepare_times_us: Vec<f64>,
    /// Wall time of the feedback phase (measurement in, torque out, QP included) \[us\].
    pub feedback_times_us: Vec<f64>,
    /// Iterations, one per step.
    pub iterations: Vec<usize>,
    /// QPs not solved.
    pub failures: usize,
    /// Fallback torques applied.
    pub fallbacks: usize,
    /// Every QP solved, with its time \[s\], when recording was asked for (`--dump-qp`).
    pub qps: Vec<(f64, ocp_qp::OcpQp)>,
}

impl QpStats {
    /// Empty statistics with room for `steps` steps.
    pub fn with_capacity(steps: usize) -> Self {
        Self {
            solve_times_us: Vec::with_capacity(steps),
            prepare_times_us: Vec::with_capacity(steps),
            feedback_times_us: Vec::with_capacity(steps),
            iterations: Vec::with_capacity(steps),
            ..Self::default()
        }
    }

    /// Records one step: its output, the instants its prepare phase started, its feedback
    /// phase started and it ended, and the MPC's counters after it.
    pub fn record(&mut self, out: &ControlOutput, phases: [Instant; 3], mpc: &MpcStats) {
        let us = |a: Instant, b: Instant| (b - a).as_secs_f64() * 1e6;
        self.prepare_times_us.push(us(phases[0], phases[1]));
        self.feedback_times_us.push(us(phases[1], phases[2]));
        self.solve_times_us.push(out.solve_time_us);
        self.iterations.push(out.iterations);
        self.failures = mpc.qp_failures;
        self.fallbacks = mpc.fallbacks;
    }
}

/// A controller: device torque from a measurement.
pub trait Controller {
    /// Short name (`passive`, `pd`, `mpc`).
    fn name(&self) -> &str;
    /// Device torque \[N m\] at time `t`, inside the limits.
    fn step(
        &mut self,
        t: f64,
        m: &Measurement,
        reference: &dyn Reference,
    ) -> Result<Vector2<f64>, ControlError>;
    /// QP statistics, for controllers that solve QPs.
    fn qp_stats(&self) -> Option<&QpStats> {
        None
    }
    /// The faults seen so far, by kind (see [`FaultCounts`]).
    fn faults(&self) -> FaultCounts;
    /// Caps the QP iterations from the next step on (`None`: the configured cap), for fault
    /// injection; controllers without QPs ignore it.
    fn set_iteration_cap(&mut self, _cap: Option<usize>) -> Result<(), ControlError> {
        Ok(())
    }
}

/// The paper's baseline: `tau = bias(q_ref, 0) + Kp e + Kd e'` in wrist space (e = reference -
/// measurement), applied through `B(q)^-1`. Gains in N m/rad and N m s/rad per axis.
///
/// With zero gains ([`PdGravity::passive`]) it is the `passive` controller: the exoskeleton only
/// holds the reference posture against gravity.
#[derive(Debug, Clone)]
pub struct PdGravity<P: Plant> {
    model: P,
    limits: Limits,
    name: &'static str,
    guard: MeasurementGuard,
    faults: FaultCounts,
    /// The time \[s\] and torque of the last step (for the guard's prediction).
    last: Option<(f64, Vector2<f64>)>,
    /// Proportional gains `[RUD, FE]` [N m/rad] (default 10).
    pub kp: [f64; 2],
    /// Derivative gains [N m s/rad] (default 0.1).
    pub kd: [f64; 2],
}

impl<P: Plant> PdGravity<P> {
    /// A PD + gravity feed-forward controller (`pd`) with the default gains (the paper gives
    /// none), using `model` (its own parameters) and the device limits.
    pub fn new(model: P, limits: Limits) -> Self {
        Self {
            model,
            guard: MeasurementGuard::new(GuardSettings::default(), &limits),
            limits,
            name: "pd",
            faults: FaultCounts::default(),
            last: None,
            kp: [10.0; 2],
            kd: [0.1; 2],
        }
    }

    /// The same with the measurement guard's `settings` (prediction: one Euler step of the
    /// model under the last torque, no human torque).
    pub fn with_guard(mut self, settings: GuardSettings) -> Self {
        self.guard = MeasurementGuard::new(settings, &self.limits);
        self
    }

    /// The `passive` controller: gravity feed-forward only, `tau = bias(q_ref, 0)`.
    pub fn passive(model: P, limits: Limits) -> Self {
        Self {
            name: "passive",
            kp: [0.0; 2],
            kd: [0.0; 2],
            ..Self::new(model, limits)
        }
    }
}

impl<P: Plant> Controller for PdGravity<P> {
    fn name(&self) -> &str {
        self.name
    }

    fn step(
        &mut self,
        t: f64,
        m: &Measurement,
        reference: &dyn Reference,
    ) -> Result<Vector2<f64>, ControlError> {
        let x_ref = reference.state(t);
        let (model, last) = (&self.model, self.last);
        let g = self.guard.check(&mut self.faults, &m.x, m.fresh, |x| {
            let (t0, u) = last?;
            let f = model.dynamics(x, &u, &Vector2::zeros()).ok()?;
            Some(x + f * (t - t0))
        });
        let u_last = last.map_or(Vector2::zeros(), |l| l.1);
        let u = match g.state() {
            Some(x) => match pd_gravity_input(&self.model, &x, &x_ref, self.kp, self.kd) {
                Ok(u) => self.limits.clamp_input(&u),
                Err(_) => {
                    // The model cannot be evaluated here: the hold's last resort, `u_last`.
                    self.faults.linearization_failed += 1;
                    safe_hold(&self.model, Some(&x), &x_ref, &u_last, &self.limits)
                }
            },
            None => safe_hold(
                &self.model,
                self.guard.trusted().as_ref(),
                &x_ref,
                &u_last,
                &self.limits,
            ),
        };
        self.last = Some((t, u));
        Ok(u)
    }

    fn faults(&self) -> FaultCounts {
        self.faults
    }
}

/// The MPC (crate `mpc`) behind the controller trait: prepares with the reference over the
/// horizon and no tremor prediction, then feeds back the measurement.
#[derive(Debug)]
pub struct MpcController<P: Plant> {
    mpc: Mpc<P>,
    refs: Vec<Vector4<f64>>,
    h_pred: Vec<Vector2<f64>>,
    stats: QpStats,
    record_qps: bool,
}

impl<P: Plant> MpcController<P> {
    /// Keeps a copy of every QP (for dumping them to files afterwards; allocates per step).
    pub fn record_qps(mut self, on: bool) -> Self {
        self.record_qps = on;
        self
    }

    /// Wraps an MPC for `model` with `settings`; `steps` sizes the statistics buffers.
    pub fn new(model: P, settings: MpcSettings, steps: usize) -> Result<Self, ControlError> {
        let n = settings.horizon;
        Ok(Self {
            mpc: Mpc::new(model, settings)?,
            refs: vec![Vector4::zeros(); n + 1],
            h_pred: vec![Vector2::zeros(); n],
            stats: QpStats::with_capacity(steps),
            record_qps: false,
        })
    }
}

impl<P: Plant> Controller for MpcController<P> {
    fn name(&self) -> &str {
        "mpc"
    }

    fn step(
        &mut self,
        t: f64,
        m: &Measurement,
        reference: &dyn Reference,
    ) -> Result<Vector2<f64>, ControlError> {
        let dt = self.mpc.settings().dt;
        crate::reference::fill_horizon(&mut self.refs, reference, t, dt);
        let start = Instant::now();
        let (out, prepared) = match self.mpc.guard(&m.x, m.fresh).state() {
            Some(x) => {
                self.mpc.prepare(&x, &self.refs, &self.h_pred)?;
                let prepared = Instant::now();
                (self.mpc.feedback(&x)?, prepared)
            }
            None => (self.mpc.hold(&self.refs[0]), Instant::now()),
        };
        let done = Instant::now();
        self.stats
            .record(&out, [start, prepared, done], self.mpc.stats());
        if self.record_qps {
            self.stats.qps.push((t, self.mpc.qp().clone()));
        }
        Ok(out.u)
    }

    fn qp_stats(&self) -> Option<&QpStats> {
        Some(&self.stats)
    }

    fn faults(&self) -> FaultCounts {
        self.mpc.stats().faults
    }

    fn set_iteration_cap(&mut self, cap: Option<usize>) -> Result<(), ControlError> {
        self.mpc.set_iteration_cap(cap)
    }
}
