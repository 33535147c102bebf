//! The closed loop: RK4 plant integration at the control rate (optional sub-steps) with the
//! device torque held over each control period (zero-order hold) and the human torque
//! evaluated continuously; measurements through a [`Sensor`] (ideal by default).

use crate::controllers::Controller;
use crate::faults::FaultSchedule;
use crate::reference::Reference;
use crate::sensor::{Sensor, SensorSettings};
use mpc::{ControlError, FaultCounts};
use multibody::{ModelError, Plant};
use nalgebra::{Vector2, Vector4};
use tremor::Signal;

/// Settings of a run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RunSettings {
    /// Duration \[s\].
    pub duration: f64,
    /// Control period \[s\] (default 0.002).
    pub dt: f64,
    /// RK4 sub-steps per control period (default 1).
    pub substeps: usize,
    /// Initial state; `None` starts on the reference.
    pub x0: Option<Vector4<f64>>,
    /// The measurement model (ideal by default).
    pub sensor: SensorSettings,
    /// Seed of the measurement noise.
    pub seed: u64,
}

impl Default for RunSettings {
    fn default() -> Self {
        Self {
            duration: 5.0,
            dt: 0.002,
            substeps: 1,
            x0: None,
            sensor: SensorSettings::default(),
            seed: 0,
        }
    }
}

/// What can stop a run.
#[derive(Debug, Clone, PartialEq)]
pub enum RunError {
    /// Settings out of range.
    Settings(String),
    /// The controller failed (bad measurement, model error).
    Control(ControlError),
    /// The plant could not be integrated (state left the model's range, ...).
    Plant(ModelError),
}

impl core::fmt::Display for RunError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            RunError::Settings(s) => write!(f, "invalid run settings: {s}"),
            RunError::Control(e) => write!(f, "controller: {e}"),
            RunError::Plant(e) => write!(f, "plant: {e}"),
        }
    }
}

impl std::error::Error for RunError {}

/// The recorded signals of a run, one entry per control step.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Trace {
    /// Time \[s\].
    pub t: Vec<f64>,
    /// State [rad, rad/s].
    pub x: Vec<Vector4<f64>>,
    /// Reference.
    pub x_ref: Vec<Vector4<f64>>,
    /// Device torque \[N m\].
    pub u: Vec<Vector2<f64>>,
    /// Wrist torque `B u` \[N m\].
    pub tau: Vec<Vector2<f64>>,
    /// Human (tremor) torque \[N m\].
    pub h: Vec<Vector2<f64>>,
    /// Set when the plant left the model's range (or could not be integrated) before the end:
    /// the time \[s\] and why. The trace then holds the steps up to that time.
    pub ended_early: Option<(f64, String)>,
    /// The controller's fault counters at the end of the run.
    pub faults: FaultCounts,
    /// The injected faults: start time \[s\] and kind (see [`crate::faults`]).
    pub injected: Vec<(f64, &'static str)>,
}

fn rk4<P: Plant, S: Signal + ?Sized>(
    plant: &P,
    x: &Vector4<f64>,
    u: &Vector2<f64>,
    human: &S,
    t: f64,
    dt: f64,
) -> Result<Vector4<f64>, ModelError> {
    let h_at = |t: f64| Vector2::from(human.value(t));
    let f = |z: &Vector4<f64>, t: f64| plant.dynamics(z, u, &h_at(t));
    let k1 = f(x, t)?;
    let k2 = f(&(x + k1 * (dt / 2.0)), t + dt / 2.0)?;
    let k3 = f(&(x + k2 * (dt / 2.0)), t + dt / 2.0)?;
    let k4 = f(&(x + k3 * dt), t + dt)?;
    Ok(x + (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (dt / 6.0))
}

/// Simulates `plant` under `controller` tracking `reference` with the human torque `human`.
///
/// A plant that leaves its model's range ends the run without an error: the trace keeps the
/// steps before and says when and why in [`Trace::ended_early`] (one controller's runaway
/// must not lose the others' results). Bad settings and controller errors are errors.
pub fn simulate<P: Plant, S: Signal + ?Sized>(
    plant: &P,
    controller: &mut dyn Controller,
    reference: &dyn Reference,
    human: &S,
    settings: &RunSettings,
) -> Result<Trace, RunError> {
    let mut none = FaultSchedule::default();
    simulate_with_faults(plant, controller, reference, human, settings, &mut none)
}

/// [`simulate`] with the faults of `faults` injected (the sensor's and the controller's).
pub fn simulate_with_faults<P: Plant, S: Signal + ?Sized>(
    plant: &P,
    controller: &mut dyn Controller,
    reference: &dyn Reference,
    human: &S,
    settings: &RunSettings,
    faults: &mut FaultSchedule,
) -> Result<Trace, RunError> {
    if !(settings.duration.is_finite()
        && settings.duration > 0.0
        && settings.dt.is_finite()
        && settings.dt > 0.0)
        || settings.substeps == 0
    {
        return Err(RunError::Settings(
            "duration and dt must be finite and > 0, substeps >= 1".into(),
        ));
    }
    let steps = (settings.duration / settings.dt).round() as usize;
    let mut trace = Trace {
        t: Vec::with_capacity(steps),
        x: Vec::with_capacity(steps),
        x_ref: Vec::with_capacity(steps),
        u: Vec::with_capacity(steps),
        tau: Vec::with_capacity(steps),
        h: Vec::with_capacity(steps),
        ..Trace::default()
    };
    let mut x = settings.x0.unwrap_or_else(|| reference.state(0.0));
    let mut sensor =
        Sensor::new(settings.sensor, settings.seed).with_faults(faults.sensor_faults());
    let sub = settings.dt / settings.substeps as f64;
    'steps: for k in 0..steps {
        let t = k as f64 * settings.dt;
        let measured = sensor.read(k, &x);
        faults.apply(k, controller).map_err(RunError::Control)?;
        trace
            .injected
            .extend(faults.starting(k).map(|name| (t, name)));
        let u = controller
            .step(t, &measured, reference)
            .map_err(RunError::Control)?;
        let terms = match plant.wrist_terms(&x) {
            Ok(terms) => terms,
            Err(e) => {
                trace.ended_early = Some((t, format!("plant: {e}")));
                break;
            }
        };
        trace.t.push(t);
        trace.x.push(x);
        trace.x_ref.push(reference.state(t));
        trace.u.push(u);
        trace.tau.push(terms.b * u);
        trace.h.push(Vector2::from(human.value(t)));
        for s in 0..settings.substeps {
            match rk4(plant, &x, &u, human, t + s as f64 * sub, sub) {
                Ok(next) => x = next,
                Err(e) => {
                    trace.ended_early = Some((t + settings.dt, format!("plant: {e}")));
                    break 'steps;
                }
            }
        }
    }
    trace.faults = controller.faults();
    Ok(trace)
}
