//! `tremor_mpc.Mpc`: the receding-horizon controller of crate `mpc`, stepped from Python with
//! the same two phases (prepare before the measurement, feedback when it arrives).

use crate::convert::{array1, from_py, to_py, value_error, vector};
use crate::model::{Model, Wrist};
use exo_models::{ForearmModel, TaweModel};
use mpc::{ControlError, ControlOutput, MpcSettings};
use nalgebra::{SVector, Vector2, Vector4};
use numpy::{AllowTypeChange, PyArray1, PyArrayLikeDyn};
use pyo3::exceptions::PyTypeError;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use serde_json::{json, Map, Value};
use sim::scenario::MpcSpec;
use sim::{Percentiles, Scenario};
use std::sync::Mutex;
use std::time::Instant;

/// The MPC settings from keyword arguments: the keys of a scenario's `[mpc]` section
/// (`horizon`, `linearize_every`, `discretization`, `solver`, `max_iterations`, `q`, `p`, `r`,
/// `x_min`, `x_max`, `u_min`, `u_max`, ...) and `dt` (s), checked and mapped to the controller's
/// settings exactly as a scenario file's (by [`sim::mpc_settings`], on a built-in scenario that
/// only carries them).
fn settings(kwargs: Option<&Bound<'_, PyDict>>) -> PyResult<MpcSettings> {
    let mut map = match kwargs
        .map(|d| from_py(d.as_any(), "settings"))
        .transpose()?
    {
        Some(Value::Object(map)) => map,
        _ => Map::new(),
    };
    let dt = map.remove("dt");
    let spec: MpcSpec = serde_json::from_value(Value::Object(map))
        .map_err(|e| value_error(format!("Mpc settings: {e}")))?;
    spec.validate("Mpc settings").map_err(value_error)?;
    let mut carrier = Scenario::builtins()
        .into_iter()
        .next()
        .ok_or_else(|| value_error("no built-in scenario to carry the settings"))?;
    if let Some(dt) = dt {
        let (lo, hi) = (1e-4, 0.1);
        carrier.dt = dt
            .as_f64()
            .filter(|dt| (lo..=hi).contains(dt))
            .ok_or_else(|| {
                value_error(format!(
                    "Mpc settings: `dt` = {dt} is outside the allowed range [{lo}, {hi}] s"
                ))
            })?;
    }
    carrier.mpc = spec;
    Ok(sim::mpc_settings(&carrier))
}

/// The controller for one of the two models.
// One per Python object: the variants' sizes do not matter.
#[allow(clippy::large_enum_variant)]
enum Controller {
    Forearm(mpc::Mpc<ForearmModel>),
    Tawe(mpc::Mpc<TaweModel>),
}

/// Runs `$body` with `$c` bound to the concrete controller.
macro_rules! with_mpc {
    ($ctrl:expr, $c:ident => $body:expr) => {
        match $ctrl {
            Controller::Forearm($c) => $body,
            Controller::Tawe($c) => $body,
        }
    };
}

/// Per-step timings and iterations, as the simulator's statistics.
#[derive(Default)]
struct Record {
    prepare_us: Vec<f64>,
    feedback_us: Vec<f64>,
    solve_us: Vec<f64>,
    iterations: Vec<f64>,
}

fn percentiles(v: &[f64]) -> Value {
    Percentiles::of(v).map_or(
        Value::Null,
        |p| json!({"median": p.median, "p99": p.p99, "max": p.max}),
    )
}

fn control_error(e: ControlError) -> PyErr {
    value_error(e)
}

/// Writes `obj` into `buf`: one row `(K,)` repeated, or `(len(buf), K)` rows.
fn fill<const K: usize>(
    obj: &Bound<'_, PyAny>,
    buf: &mut [SVector<f64, K>],
    what: &str,
) -> PyResult<()> {
    let arr: PyArrayLikeDyn<'_, f64, AllowTypeChange> = obj
        .extract()
        .map_err(|_| PyTypeError::new_err(format!("{what}: expected an array of numbers")))?;
    let view = arr.as_array();
    match view.shape() {
        [k] if *k == K => {
            let row = SVector::<f64, K>::from_iterator(view.iter().copied());
            buf.fill(row);
        }
        [n, k] if *n == buf.len() && *k == K => {
            for (slot, row) in buf.iter_mut().zip(view.outer_iter()) {
                *slot = SVector::<f64, K>::from_iterator(row.iter().copied());
            }
        }
        shape => {
            return Err(value_error(format!(
                "{what}: expected shape ({K},) or ({}, {K}), got {shape:?}",
                buf.len()
            )))
        }
    }
    Ok(())
}

/// The paper's MPC for a wrist model: `Mpc(model="forearm", **settings)`.
///
/// `model` is `"forearm"`, `"tawe"` or a `Model`; `settings` are the keys of a scenario's
/// `[mpc]` section and `dt` (default the paper's: horizon 20, dt 0.002 s, re-linearised every 5
/// steps, the dual active-set QP solver). Each control step calls `prepare(x_pred, x_ref,
/// h_pred)` before the measurement and `feedback(x)` when it arrives.
#[pyclass(module = "tremor_mpc")]
pub struct Mpc {
    controller: Mutex<Controller>,
    x_ref: Vec<Vector4<f64>>,
    h_pred: Vec<Vector2<f64>>,
    record: Record,
    last: Option<ControlOutput>,
}

impl Mpc {
    /// The controller for `wrist` with the settings of the keyword arguments.
    fn with(wrist: Wrist, settings: Option<&Bound<'_, PyDict>>) -> PyResult<Self> {
        let s = self::settings(settings)?;
        let controller = match wrist {
            Wrist::Forearm(m) => Controller::Forearm(mpc::Mpc::new(m, s).map_err(control_error)?),
            Wrist::Tawe(m) => Controller::Tawe(mpc::Mpc::new(m, s).map_err(control_error)?),
        };
        Ok(Self {
            controller: Mutex::new(controller),
            x_ref: vec![Vector4::zeros(); s.horizon + 1],
            h_pred: vec![Vector2::zeros(); s.horizon],
            record: Record::default(),
            last: None,
        })
    }
}

#[pymethods]
impl Mpc {
    #[new]
    #[pyo3(signature = (model=None, **settings))]
    fn new(
        model: Option<&Bound<'_, PyAny>>,
        settings: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<Self> {
        let Some(model) = model else {
            return Self::with(Wrist::build("forearm", "simulation")?, settings);
        };
        let wrist = if let Ok(m) = model.cast::<Model>() {
            m.borrow().wrist()
        } else if let Ok(name) = model.extract::<String>() {
            Wrist::build(&name, "simulation")?
        } else {
            return Err(PyTypeError::new_err(
                "model: expected \"forearm\", \"tawe\" or a Model",
            ));
        };
        Self::with(wrist, settings)
    }

    /// Horizon N (stages).
    #[getter]
    fn horizon(&self) -> usize {
        self.h_pred.len()
    }

    /// Control period (s).
    #[getter]
    fn dt(&mut self) -> f64 {
        let c = self.controller.get_mut().unwrap_or_else(|p| p.into_inner());
        with_mpc!(c, m => m.settings().dt)
    }

    /// Prepares the next step at the predicted state `x_pred` (4,) with the references `x_ref`
    /// ((N+1, 4), or one (4,) state held over the horizon) and the predicted human torques
    /// `h_pred` ((N, 2), one (2,) torque, or None for zero): re-linearises when due and writes
    /// the QP.
    #[pyo3(signature = (x_pred, x_ref, h_pred=None))]
    fn prepare(
        &mut self,
        x_pred: &Bound<'_, PyAny>,
        x_ref: &Bound<'_, PyAny>,
        h_pred: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<()> {
        let x = Vector4::from(vector::<4>(x_pred, "x_pred")?);
        fill(x_ref, &mut self.x_ref, "x_ref")?;
        match h_pred {
            Some(h) => fill(h, &mut self.h_pred, "h_pred")?,
            None => self.h_pred.fill(Vector2::zeros()),
        }
        let c = self.controller.get_mut().unwrap_or_else(|p| p.into_inner());
        let start = Instant::now();
        with_mpc!(c, m => m.prepare(&x, &self.x_ref, &self.h_pred)).map_err(control_error)?;
        self.record
            .prepare_us
            .push(start.elapsed().as_secs_f64() * 1e6);
        Ok(())
    }

    /// Solves for the measured state `x` (4,) and returns the device torque (2,) [N m], always
    /// inside the limits (a QP not solved applies the documented fallback and is counted).
    fn feedback<'py>(
        &mut self,
        py: Python<'py>,
        x: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let x = Vector4::from(vector::<4>(x, "x")?);
        let c = self.controller.get_mut().unwrap_or_else(|p| p.into_inner());
        let start = Instant::now();
        let out = with_mpc!(c, m => m.feedback(&x)).map_err(control_error)?;
        let r = &mut self.record;
        r.feedback_us.push(start.elapsed().as_secs_f64() * 1e6);
        r.solve_us.push(out.solve_time_us);
        r.iterations.push(out.iterations as f64);
        self.last = Some(out);
        Ok(PyArray1::from_slice(py, out.u.as_slice()))
    }

    /// The last feedback step: `{"u", "status", "fallback", "iterations", "solve_time_us"}`, or
    /// None before the first.
    fn last_step<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let v = self.last.map_or(Value::Null, |o| {
            json!({"u": [o.u[0], o.u[1]], "status": o.status.map(|s| s.as_str()), "fallback": o.fallback,
                   "iterations": o.iterations, "solve_time_us": o.solve_time_us})
        });
        to_py(py, &v)
    }

    /// Counters and timings over the controller's life: `steps`, `qp_failures`, `fallbacks`,
    /// `linearizations`, `solver`, `solve_time_us` / `prepare_time_us` / `feedback_time_us`
    /// (median, p99, max; the feedback time is the Rust step alone), `qp_iterations` (median,
    /// max) and `solve_times_us` (one per step, an array).
    fn stats<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let c = self.controller.get_mut().unwrap_or_else(|p| p.into_inner());
        let (counters, solver) = with_mpc!(c, m => (*m.stats(), m.solver_name()));
        let r = &self.record;
        let it = Percentiles::of(&r.iterations);
        let v = json!({
            "steps": counters.steps,
            "qp_failures": counters.qp_failures,
            "fallbacks": counters.fallbacks,
            "linearizations": counters.linearizations,
            "solver": solver,
            "solve_time_us": percentiles(&r.solve_us),
            "prepare_time_us": percentiles(&r.prepare_us),
            "feedback_time_us": percentiles(&r.feedback_us),
            "qp_iterations": it.map_or(Value::Null, |p| json!({"median": p.median, "max": p.max})),
        });
        let d = to_py(py, &v)?;
        d.set_item("solve_times_us", array1(py, r.solve_us.clone()))?;
        Ok(d)
    }
}
