//! Fault injection: the `[faults]` section of a scenario (no faults by default) and the
//! schedule a run follows.
//!
//! ```toml
//! [faults]
//! start = [-0.1, 1.4, 0.0, 0.0]   # initial state, may lie outside the state limits
//! [[faults.events]]
//! kind = "nan"                    # nan | infinite | dropout | spike | qp-iteration-cap |
//! t = 1.0                         #   linearization-failure
//! steps = 3                       # control steps affected (default 1)
//! state = 1                       # nan, infinite: the entry [RUD, FE, dRUD, dFE] (default 1)
//! ```
//!
//! Sample faults (`nan`, `infinite`, `dropout`, `spike`) corrupt what the [`Sensor`] delivers;
//! `qp-iteration-cap` caps the QP solver's iterations ([`Controller::set_iteration_cap`]);
//! `linearization-failure` makes the controllers' model refuse to linearise
//! ([`FaultyModel`]), the error a linearisation outside the model's range gives. Controllers
//! without QPs or linearisations are unaffected by the last two.
//!
//! [`Sensor`]: crate::Sensor

use crate::controllers::Controller;
use crate::scenario::Scenario;
use crate::sensor::SensorFault;
use mpc::{ControlError, GuardSettings};
use multibody::{ControlAffine, Linearization, ModelError, Plant, Scalar, WristTerms, NU, NX};
use nalgebra::SVector;
use serde::{Deserialize, Serialize};
use std::ops::Range;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

/// The measurement guard of a scenario's controllers: the defaults, with each `max_jump`
/// raised to at least ten noise standard deviations plus a quantisation step, so that sensor
/// noise is never taken for a spike.
pub fn guard_settings(s: &Scenario) -> GuardSettings {
    let d = GuardSettings::default();
    let m = &s.measurement;
    GuardSettings {
        max_jump: core::array::from_fn(|i| {
            let q = if i < 2 { m.quantization } else { 0.0 };
            d.max_jump[i].max(10.0 * m.noise_std[i] + q)
        }),
        ..d
    }
}

/// The `[faults]` section (every key optional: no faults).
#[derive(Debug, Clone, PartialEq, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct FaultSpec {
    /// Initial state `[RUD, FE, dRUD, dFE]` (rad, rad/s) instead of the reference pose at rest
    /// (default none); it may lie outside the state limits. Angles in [-1.4, 1.4] rad (inside
    /// the models' range), rates in [-10, 10] rad/s.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub start: Option<[f64; 4]>,
    /// Fault events, in any order (default none).
    pub events: Vec<FaultEvent>,
}

fn one() -> usize {
    1
}

/// One injected fault from time `t` (s, in [0, 600]; one at or after the run's end does not
/// happen) over `steps` control steps (1..=100000, default 1).
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, Serialize)]
#[serde(tag = "kind", rename_all = "kebab-case", deny_unknown_fields)]
pub enum FaultEvent {
    /// The sample's entry `state` (0..=3: RUD, FE, dRUD, dFE; default 1) reads NaN.
    Nan {
        /// Start \[s\].
        t: f64,
        /// Control steps.
        #[serde(default = "one")]
        steps: usize,
        /// State entry.
        #[serde(default = "one")]
        state: usize,
    },
    /// The sample's entry `state` reads +infinity.
    Infinite {
        /// Start \[s\].
        t: f64,
        /// Control steps.
        #[serde(default = "one")]
        steps: usize,
        /// State entry.
        #[serde(default = "one")]
        state: usize,
    },
    /// No new sample (the last one repeated, marked stale).
    Dropout {
        /// Start \[s\].
        t: f64,
        /// Control steps.
        #[serde(default = "one")]
        steps: usize,
    },
    /// `size` (rad, rad/s, each in [-10, 10]) is added to the sample.
    Spike {
        /// Start \[s\].
        t: f64,
        /// Control steps.
        #[serde(default = "one")]
        steps: usize,
        /// The jump per entry.
        size: [f64; 4],
    },
    /// The QP solver's iteration cap is `cap` (1..=1000, default 1).
    QpIterationCap {
        /// Start \[s\].
        t: f64,
        /// Control steps.
        #[serde(default = "one")]
        steps: usize,
        /// The cap.
        #[serde(default = "one")]
        cap: usize,
    },
    /// Every linearisation of the controllers' model fails.
    LinearizationFailure {
        /// Start \[s\].
        t: f64,
        /// Control steps.
        #[serde(default = "one")]
        steps: usize,
    },
}

impl FaultEvent {
    /// The kind's name (as in the file).
    pub fn name(&self) -> &'static str {
        match self {
            FaultEvent::Nan { .. } => "nan",
            FaultEvent::Infinite { .. } => "infinite",
            FaultEvent::Dropout { .. } => "dropout",
            FaultEvent::Spike { .. } => "spike",
            FaultEvent::QpIterationCap { .. } => "qp-iteration-cap",
            FaultEvent::LinearizationFailure { .. } => "linearization-failure",
        }
    }

    /// Start time \[s\] and control steps.
    pub fn window(&self) -> (f64, usize) {
        match *self {
            FaultEvent::Nan { t, steps, .. }
            | FaultEvent::Infinite { t, steps, .. }
            | FaultEvent::Dropout { t, steps }
            | FaultEvent::Spike { t, steps, .. }
            | FaultEvent::QpIterationCap { t, steps, .. }
            | FaultEvent::LinearizationFailure { t, steps } => (t, steps),
        }
    }

    /// The same event starting at `t` \[s\] instead.
    pub fn with_start(mut self, t: f64) -> Self {
        match &mut self {
            FaultEvent::Nan { t: s, .. }
            | FaultEvent::Infinite { t: s, .. }
            | FaultEvent::Dropout { t: s, .. }
            | FaultEvent::Spike { t: s, .. }
            | FaultEvent::QpIterationCap { t: s, .. }
            | FaultEvent::LinearizationFailure { t: s, .. } => *s = t,
        }
        self
    }

    /// The control steps it covers with period `dt`.
    fn steps(&self, dt: f64) -> Range<usize> {
        let (t, n) = self.window();
        let k = (t / dt).round() as usize;
        k..k.saturating_add(n)
    }
}

impl FaultSpec {
    /// Checks ranges; errors name `source` and the key.
    pub fn validate(&self, source: &str) -> Result<(), crate::ScenarioError> {
        use crate::scenario::range;
        if let Some(x0) = self.start {
            for (i, v) in x0.iter().enumerate() {
                let b = if i < 2 { 1.4 } else { 10.0 };
                range(source, &format!("faults.start[{i}]"), *v, -b, b)?;
            }
        }
        for (i, e) in self.events.iter().enumerate() {
            let key = |k: &str| format!("faults.events[{i}].{k}");
            let (t, steps) = e.window();
            range(source, &key("t"), t, 0.0, 600.0)?;
            range(source, &key("steps"), steps as f64, 1.0, 1e5)?;
            match *e {
                FaultEvent::Nan { state, .. } | FaultEvent::Infinite { state, .. } => {
                    range(source, &key("state"), state as f64, 0.0, 3.0)?
                }
                FaultEvent::Spike { size, .. } => {
                    for v in size {
                        range(source, &key("size"), v, -10.0, 10.0)?;
                    }
                }
                FaultEvent::QpIterationCap { cap, .. } => {
                    range(source, &key("cap"), cap as f64, 1.0, 1000.0)?
                }
                FaultEvent::Dropout { .. } | FaultEvent::LinearizationFailure { .. } => {}
            }
        }
        Ok(())
    }
}

/// The faults of one run, by control step: what the sensor delivers wrong, and the switches
/// of the controller-side faults.
#[derive(Debug, Clone, Default)]
pub struct FaultSchedule {
    events: Vec<(Range<usize>, FaultEvent)>,
    linearization: Arc<AtomicBool>,
    cap: Option<usize>,
}

impl FaultSchedule {
    /// The schedule of `spec`'s events for control period `dt` \[s\].
    pub fn new(spec: &FaultSpec, dt: f64) -> Self {
        Self {
            events: spec.events.iter().map(|e| (e.steps(dt), *e)).collect(),
            ..Self::default()
        }
    }

    /// The sensor faults, for [`crate::Sensor::with_faults`].
    pub fn sensor_faults(&self) -> Vec<(Range<usize>, SensorFault)> {
        self.events
            .iter()
            .filter_map(|(r, e)| {
                let f = match *e {
                    FaultEvent::Nan { state, .. } => SensorFault::Nan(state),
                    FaultEvent::Infinite { state, .. } => SensorFault::Infinite(state),
                    FaultEvent::Dropout { .. } => SensorFault::Dropout,
                    FaultEvent::Spike { size, .. } => SensorFault::Spike(size),
                    _ => return None,
                };
                Some((r.clone(), f))
            })
            .collect()
    }

    /// The switch a [`FaultyModel`] reads.
    pub fn linearization_switch(&self) -> Arc<AtomicBool> {
        self.linearization.clone()
    }

    /// The names of the events that start at control step `k`.
    pub fn starting(&self, k: usize) -> impl Iterator<Item = &'static str> + '_ {
        self.events
            .iter()
            .filter(move |(r, _)| r.start == k)
            .map(|(_, e)| e.name())
    }

    /// Sets the controller-side faults of step `k`: the QP iteration cap (the lowest of the
    /// events covering `k`) and the linearisation switch.
    pub fn apply(&mut self, k: usize, controller: &mut dyn Controller) -> Result<(), ControlError> {
        let mut cap = None;
        let mut fail = false;
        for (r, e) in &self.events {
            if r.contains(&k) {
                match *e {
                    FaultEvent::QpIterationCap { cap: c, .. } => {
                        cap = Some(cap.map_or(c, |old: usize| old.min(c)))
                    }
                    FaultEvent::LinearizationFailure { .. } => fail = true,
                    _ => {}
                }
            }
        }
        self.linearization.store(fail, Ordering::Relaxed);
        if cap != self.cap {
            controller.set_iteration_cap(cap)?;
            self.cap = cap;
        }
        Ok(())
    }
}

/// The `faults` object of `summary.json` for a run: the count per kind, the steps of the
/// degraded responses, and the events injected (`{"t", "kind"}`).
pub(crate) fn summary_json(trace: &crate::Trace) -> serde_json::Value {
    let c = &trace.faults;
    serde_json::json!({
        "non_finite": c.non_finite,
        "stale": c.stale,
        "spikes": c.spikes,
        "outside_limits": c.outside_limits,
        "qp_iteration_limit": c.qp_iteration_limit,
        "qp_failed": c.qp_failed,
        "linearization_failed": c.linearization_failed,
        "total": c.total(),
        "predicted_steps": c.predicted_steps,
        "hold_steps": c.hold_steps,
        "injected": trace
            .injected
            .iter()
            .map(|(t, kind)| serde_json::json!({"t": t, "kind": kind}))
            .collect::<Vec<_>>(),
    })
}

/// One line on a run's faults for the printed table (`None` without faults or injections):
/// the injected events, the faults by kind and the degraded steps.
pub fn describe(trace: &crate::Trace) -> Option<String> {
    let c = &trace.faults;
    if c.total() == 0 && trace.injected.is_empty() && c.hold_steps == 0 {
        return None;
    }
    let kinds = [
        (c.non_finite, "non-finite"),
        (c.stale, "stale"),
        (c.spikes, "spike"),
        (c.outside_limits, "outside limits"),
        (c.qp_iteration_limit, "QP at cap"),
        (c.qp_failed, "QP failed"),
        (c.linearization_failed, "linearisation failed"),
    ];
    let found: Vec<String> = kinds
        .iter()
        .filter(|(n, _)| *n > 0)
        .map(|(n, what)| format!("{n} {what}"))
        .collect();
    Some(format!(
        "faults: {} injected; seen {}; {} steps on the prediction, {} held",
        trace.injected.len(),
        if found.is_empty() {
            "none".to_string()
        } else {
            found.join(", ")
        },
        c.predicted_steps,
        c.hold_steps
    ))
}

/// A controller's model whose linearisation fails while its switch is on (fault injection);
/// otherwise the model `P` itself.
#[derive(Debug, Clone)]
pub struct FaultyModel<P> {
    inner: P,
    fail: Arc<AtomicBool>,
}

impl<P> FaultyModel<P> {
    /// `inner`, failing to linearise while `fail` is set.
    pub fn new(inner: P, fail: Arc<AtomicBool>) -> Self {
        Self { inner, fail }
    }
}

impl<P: Plant> Plant for FaultyModel<P> {
    fn name(&self) -> &str {
        self.inner.name()
    }

    fn full_dof(&self) -> usize {
        self.inner.full_dof()
    }

    fn control_affine<T: Scalar>(
        &self,
        x: &SVector<T, NX>,
    ) -> Result<ControlAffine<T>, ModelError> {
        self.inner.control_affine(x)
    }

    fn wrist_terms(&self, x: &SVector<f64, NX>) -> Result<WristTerms, ModelError> {
        self.inner.wrist_terms(x)
    }

    fn full_state(
        &self,
        x: &SVector<f64, NX>,
        q: &mut [f64],
        qd: &mut [f64],
    ) -> Result<(), ModelError> {
        self.inner.full_state(x, q, qd)
    }

    fn linearize(
        &self,
        x_r: &SVector<f64, NX>,
        u_r: &SVector<f64, NU>,
        h_r: &SVector<f64, NU>,
    ) -> Result<Linearization, ModelError> {
        if self.fail.load(Ordering::Relaxed) {
            return Err(ModelError::NotConverged {
                what: "linearisation (injected fault)",
                iterations: 0,
            });
        }
        self.inner.linearize(x_r, u_r, h_r)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spec(text: &str) -> Result<FaultSpec, String> {
        let s: FaultSpec = toml::from_str(text).map_err(|e| e.to_string())?;
        s.validate("test").map_err(|e| e.0)?;
        Ok(s)
    }

    #[test]
    fn events_parse_with_defaults_and_bad_values_name_their_key() {
        let s = spec(
            "start = [0.0, 1.4, 0.0, 0.0]\n[[events]]\nkind = \"nan\"\nt = 1.0\n\
             [[events]]\nkind = \"qp-iteration-cap\"\nt = 2.0\nsteps = 5\n",
        )
        .unwrap();
        assert_eq!(
            s.events[0],
            FaultEvent::Nan {
                t: 1.0,
                steps: 1,
                state: 1
            }
        );
        assert_eq!(s.events[1].window(), (2.0, 5));
        let e = spec("[[events]]\nkind = \"nan\"\nt = 1.0\nstate = 4\n").unwrap_err();
        assert!(
            e.contains("faults.events[0].state") && e.contains("[0, 3]"),
            "{e}"
        );
        let e = spec("[[events]]\nkind = \"dropout\"\nt = -1.0\n").unwrap_err();
        assert!(
            e.contains("faults.events[0].t") && e.contains("[0, 600]"),
            "{e}"
        );
        let e = spec("start = [0.0, 2.0, 0.0, 0.0]").unwrap_err();
        assert!(e.contains("faults.start[1]"), "{e}");
        assert!(spec("[[events]]\nkind = \"brownout\"\nt = 1.0\n").is_err());
        assert!(spec("[[events]]\nkind = \"dropout\"\nt = 1.0\nsize = 2\n").is_err());
        assert_eq!(spec("").unwrap(), FaultSpec::default());
        assert!(Scenario::builtins()
            .iter()
            .all(|s| s.name == "faults" || s.faults == FaultSpec::default()));
    }

    #[test]
    fn the_schedule_switches_the_model_and_maps_times_to_steps() {
        let s = spec(
            "[[events]]\nkind = \"linearization-failure\"\nt = 0.01\nsteps = 2\n\
             [[events]]\nkind = \"spike\"\nt = 0.004\nsize = [0.0, 0.5, 0.0, 0.0]\n",
        )
        .unwrap();
        let mut sched = FaultSchedule::new(&s, 0.002);
        assert_eq!(
            sched.sensor_faults(),
            vec![(2..3, SensorFault::Spike([0.0, 0.5, 0.0, 0.0]))]
        );
        assert_eq!(
            sched.starting(5).collect::<Vec<_>>(),
            ["linearization-failure"]
        );
        let model = FaultyModel::new(
            exo_models::ForearmModel::new(&exo_models::TaweParams::simulation()).unwrap(),
            sched.linearization_switch(),
        );
        let mut pd = crate::PdGravity::new(model.clone(), mpc::Limits::paper());
        let z = (SVector::zeros(), SVector::zeros(), SVector::zeros());
        for k in 0..8 {
            sched.apply(k, &mut pd).unwrap();
            assert_eq!(
                model.linearize(&z.0, &z.1, &z.2).is_err(),
                (5..7).contains(&k)
            );
        }
    }
}
