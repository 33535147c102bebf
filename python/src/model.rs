//! `tremor_mpc.Model`: a wrist model evaluated, linearised and summarised as `tremor-mpc model
//! eval` / `model info` report it.

use crate::convert::{array1, column, matrix, value_error, vector};
use exo_models::{ForearmModel, ModelInfo, TaweModel, TaweParams, WristModel};
use multibody::{ModelError, Plant};
use nalgebra::{Complex, Vector2, Vector4};
use numpy::{IntoPyArray, PyArray1};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use sim::scenario::{ModelKind, ParamSet};
use std::sync::Mutex;

/// One of the two wrist models.
// One per Python object: the variants' sizes do not matter.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone)]
pub enum Wrist {
    /// Forearm and hand only.
    Forearm(ForearmModel),
    /// Forearm, hand and the TAWE exoskeleton.
    Tawe(TaweModel),
}

/// Runs `$body` with `$m` bound to the concrete model inside `$wrist`.
macro_rules! with_wrist {
    ($wrist:expr, $m:ident => $body:expr) => {
        match $wrist {
            $crate::model::Wrist::Forearm($m) => $body,
            $crate::model::Wrist::Tawe($m) => $body,
        }
    };
}

impl Wrist {
    /// Builds `name` (`forearm` | `tawe`) with the parameter set `params` (`simulation` |
    /// `controller`).
    pub fn build(name: &str, params: &str) -> PyResult<Self> {
        let kind: ModelKind =
            serde_json::from_value(name.into()).map_err(|e| value_error(format!("model: {e}")))?;
        let set: ParamSet = serde_json::from_value(params.into())
            .map_err(|e| value_error(format!("params: {e}")))?;
        let p = match set {
            ParamSet::Simulation => TaweParams::simulation(),
            ParamSet::Controller => TaweParams::controller(),
        };
        let built = match kind {
            ModelKind::Forearm => ForearmModel::new(&p).map(Wrist::Forearm),
            ModelKind::Tawe => TaweModel::new(&p).map(Wrist::Tawe),
        };
        built.map_err(|e| value_error(format!("building the {name} model: {e}")))
    }
}

/// A state, device torque and human torque from Python arguments (`None`: zero torques).
fn point(
    state: &Bound<'_, PyAny>,
    input: Option<&Bound<'_, PyAny>>,
    human: Option<&Bound<'_, PyAny>>,
) -> PyResult<(Vector4<f64>, Vector2<f64>, Vector2<f64>)> {
    let two = |v: Option<&Bound<'_, PyAny>>, what| {
        v.map_or(Ok([0.0; 2]), |v| vector::<2>(v, what))
            .map(Vector2::from)
    };
    Ok((
        Vector4::from(vector::<4>(state, "state")?),
        two(input, "input")?,
        two(human, "human")?,
    ))
}

/// An evaluation as the dict of `tremor-mpc model eval` (vectors and matrices as arrays).
fn eval_dict<'py>(
    py: Python<'py>,
    name: &str,
    coordinates: &[&str],
    ev: &exo_models::Evaluation,
) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("model", name)?;
    d.set_item("coordinates", coordinates.to_vec())?;
    d.set_item("q", array1(py, ev.q.clone()))?;
    d.set_item("qd", array1(py, ev.qd.clone()))?;
    d.set_item("M", matrix(py, &ev.mass))?;
    d.set_item("bias", column(py, &ev.bias))?;
    d.set_item("B", matrix(py, &ev.b))?;
    d.set_item("B_h", matrix(py, &ev.b_h))?;
    d.set_item("qdd", column(py, &ev.qdd))?;
    d.set_item("constraint_residual", ev.constraint_residual)?;
    Ok(d)
}

fn complex<'py>(py: Python<'py>, ev: &[Complex<f64>]) -> Bound<'py, PyArray1<numpy::Complex64>> {
    ev.iter()
        .map(|c| numpy::Complex64::new(c.re, c.im))
        .collect::<Vec<_>>()
        .into_pyarray(py)
}

/// A model summary as a dict (the numbers `tremor-mpc model info` prints).
fn info_dict<'py>(py: Python<'py>, info: &ModelInfo) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("model", &info.name)?;
    d.set_item("coordinates", info.coordinates.to_vec())?;
    d.set_item("inputs", info.inputs.to_vec())?;
    d.set_item("constraints", info.constraints)?;
    let p = &info.params;
    let params = PyDict::new(py);
    params.set_item("g", p.g)?;
    params.set_item("g_hand", p.g_hand)?;
    params.set_item("b_h", p.b_h)?;
    params.set_item("b_e", p.b_e)?;
    params.set_item("hand_mass", p.hand.mass)?;
    params.set_item("total_mass", info.total_mass)?;
    d.set_item("params", params)?;
    let origin = eval_dict(py, &info.name, info.coordinates, &info.origin)?;
    origin.set_item("eigenvalues", complex(py, &info.origin_eigenvalues))?;
    d.set_item("origin", origin)?;
    match &info.equilibrium {
        Ok((eq, at)) => {
            let e = eval_dict(py, &info.name, info.coordinates, at)?;
            e.set_item("eigenvalues", complex(py, &eq.eigenvalues))?;
            d.set_item("equilibrium", e)?;
        }
        Err(e) => d.set_item("equilibrium", format!("not found: {e}"))?,
    }
    let (s, t) = (&info.state_limits, &info.torque_limits);
    let limits = PyDict::new(py);
    limits.set_item("rud", [s.rud.min, s.rud.max])?;
    limits.set_item("fe", [s.fe.min, s.fe.max])?;
    limits.set_item("rate", [s.rate.min, s.rate.max])?;
    limits.set_item("torque_rud", [t.rud.min, t.rud.max])?;
    limits.set_item("torque_fe", [t.fe.min, t.fe.max])?;
    d.set_item("limits", limits)?;
    d.set_item("hold_input", column(py, &info.hold_input))?;
    Ok(d)
}

/// A wrist model: `Model("forearm" | "tawe", params="simulation" | "controller")`.
///
/// State `x = [RUD, FE, dRUD, dFE]` (rad, rad/s); device torques `u` and human torques `h` at
/// RUD, FE (N m); convention `M qdd + bias = B u + B_h h`.
#[pyclass(module = "tremor_mpc")]
pub struct Model {
    /// The model (its projection keeps a Newton warm start, hence the lock).
    pub(crate) wrist: Mutex<Wrist>,
    name: String,
    params: String,
}

impl Model {
    /// A copy of the model.
    pub fn wrist(&self) -> Wrist {
        self.wrist.lock().unwrap_or_else(|p| p.into_inner()).clone()
    }
}

fn model_error(e: ModelError) -> PyErr {
    value_error(e)
}

#[pymethods]
impl Model {
    #[new]
    #[pyo3(signature = (name="forearm", params="simulation"))]
    fn new(name: &str, params: &str) -> PyResult<Self> {
        Ok(Self {
            wrist: Mutex::new(Wrist::build(name, params)?),
            name: name.to_string(),
            params: params.to_string(),
        })
    }

    /// The model's name (`forearm` or `tawe`).
    #[getter]
    fn name(&self) -> &str {
        &self.name
    }

    fn __repr__(&self) -> String {
        format!("Model({:?}, params={:?})", self.name, self.params)
    }

    /// The reduced model at `state` with device torque `input` and human torque `human`
    /// (default zero): the dict of `tremor-mpc model eval` (`model`, `coordinates`, `q`, `qd`,
    /// `M`, `bias`, `B`, `B_h`, `qdd`, `constraint_residual`).
    #[pyo3(signature = (state, input=None, human=None))]
    fn eval<'py>(
        &self,
        py: Python<'py>,
        state: &Bound<'py, PyAny>,
        input: Option<&Bound<'py, PyAny>>,
        human: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let (x, u, h) = point(state, input, human)?;
        let wrist = self.wrist.lock().unwrap_or_else(|p| p.into_inner());
        with_wrist!(&*wrist, m => {
            let ev = WristModel::evaluate(m, &x, &u, &h).map_err(model_error)?;
            eval_dict(py, Plant::name(m), m.coordinate_names(), &ev)
        })
    }

    /// The exact linearisation `x' ~ f + A dx + B du + E dh` at `(state, input, human)`:
    /// `{"f": (4,), "A": (4, 4), "B": (4, 2), "E": (4, 2)}`.
    #[pyo3(signature = (state, input=None, human=None))]
    fn linearize<'py>(
        &self,
        py: Python<'py>,
        state: &Bound<'py, PyAny>,
        input: Option<&Bound<'py, PyAny>>,
        human: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let (x, u, h) = point(state, input, human)?;
        let wrist = self.wrist.lock().unwrap_or_else(|p| p.into_inner());
        let lin = with_wrist!(&*wrist, m => m.linearize(&x, &u, &h)).map_err(model_error)?;
        let d = PyDict::new(py);
        d.set_item("f", column(py, &lin.f))?;
        d.set_item("A", matrix(py, &lin.a))?;
        d.set_item("B", matrix(py, &lin.b))?;
        d.set_item("E", matrix(py, &lin.e))?;
        Ok(d)
    }

    /// The summary `tremor-mpc model info` prints, as a dict: `params`, `origin` and
    /// `equilibrium` (eval dicts with `eigenvalues`; `equilibrium` is a message if the search
    /// failed), `limits`, `hold_input`.
    fn info<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let wrist = self.wrist.lock().unwrap_or_else(|p| p.into_inner());
        let info = with_wrist!(&*wrist, m => m.info()).map_err(model_error)?;
        info_dict(py, &info)
    }
}
