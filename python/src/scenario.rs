//! `tremor_mpc.run`: a scenario's closed-loop runs, with the CLI's `summary.json` as a dict and
//! the traces as numpy arrays.

use crate::convert::{array1, array2, from_py, to_py, value_error};
use nalgebra::SVector;
use pyo3::exceptions::PyRuntimeError;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use serde_json::Value;
use sim::scenario::{ControllerKind, Override};
use sim::{RunError, Scenario, Trace};
use std::path::PathBuf;

/// A scenario from a built-in name, a TOML file path or TOML text, with `overrides` applied
/// before validation (as `tremor-mpc run --set/--seed/--duration`).
fn load(scenario: &Bound<'_, PyAny>, overrides: &[Override]) -> PyResult<Scenario> {
    if let Ok(text) = scenario.extract::<String>() {
        let is_file = std::path::Path::new(&text).is_file();
        let looks_like_toml = text.contains('\n') || text.contains('=');
        if Scenario::builtin(&text).is_none() && !is_file && looks_like_toml {
            return Scenario::from_toml_with(&text, "TOML string", overrides).map_err(value_error);
        }
        return Scenario::load_with(&text, overrides).map_err(value_error);
    }
    let path: PathBuf = scenario.extract().map_err(|_| {
        pyo3::exceptions::PyTypeError::new_err(
            "scenario: expected a built-in name, a path or TOML text",
        )
    })?;
    Scenario::load_with(&path.to_string_lossy(), overrides).map_err(value_error)
}

/// The overrides in the order they apply: `set` (`KEY=VALUE` strings), then the seed and the
/// duration (s).
fn overrides(set: &[String], seed: Option<u64>, duration: Option<f64>) -> PyResult<Vec<Override>> {
    let mut out = set
        .iter()
        .map(|s| Override::parse(s))
        .collect::<Result<Vec<_>, _>>()
        .map_err(value_error)?;
    if let Some(seed) = seed {
        out.push(Override::seed(seed).map_err(value_error)?);
    }
    out.extend(duration.map(Override::duration));
    Ok(out)
}

/// The controllers named in `names` (`passive`, `pd`, `mpc`, `mpc_active`, `mpc_bmflc_paper`).
fn controllers(names: &Bound<'_, PyAny>) -> PyResult<Vec<ControllerKind>> {
    match from_py(names, "controllers")? {
        Value::Array(items) => items
            .into_iter()
            .map(|v| {
                serde_json::from_value::<ControllerKind>(v)
                    .map_err(|e| value_error(format!("controllers: {e}")))
            })
            .collect(),
        _ => Err(value_error("controllers: expected a list of names")),
    }
}

/// Rows of fixed-size vectors as one `(T, N)` array.
fn signal<'py, const N: usize>(
    py: Python<'py>,
    v: &[SVector<f64, N>],
) -> PyResult<Bound<'py, PyAny>> {
    let flat: Vec<f64> = v.iter().flat_map(|r| r.iter().copied()).collect();
    Ok(array2(py, flat, N)?.into_any())
}

/// One run's signals: one array per signal.
fn trace_dict(py: Python<'_>, trace: Trace) -> PyResult<Bound<'_, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("x", signal(py, &trace.x)?)?;
    d.set_item("x_ref", signal(py, &trace.x_ref)?)?;
    d.set_item("u", signal(py, &trace.u)?)?;
    d.set_item("tau", signal(py, &trace.tau)?)?;
    d.set_item("h", signal(py, &trace.h)?)?;
    d.set_item("t", array1(py, trace.t))?;
    Ok(d)
}

/// Runs a scenario's controllers (in parallel, the interpreter released meanwhile) and returns
/// `{"summary": <summary.json as a dict>, "trace": {controller: {"t": (T,), "x": (T, 4),
/// "x_ref": (T, 4), "u": (T, 2), "tau": (T, 2), "h": (T, 2)}}}` (rad, rad/s, N m).
///
/// `scenario` is a built-in name, a TOML file or TOML text; `controllers`, if given, replaces
/// the scenario's list; `set` (`KEY=VALUE` strings of the file format's dotted keys), `seed`
/// and `duration` (s) override its keys as `tremor-mpc run --set/--seed/--duration` do. The
/// scenario's warnings are Python warnings; bad input raises `ValueError`.
#[pyfunction]
#[pyo3(signature = (scenario, controllers=None, *, seed=None, duration=None, set=Vec::new()))]
pub fn run<'py>(
    py: Python<'py>,
    scenario: &Bound<'py, PyAny>,
    controllers: Option<&Bound<'py, PyAny>>,
    seed: Option<u64>,
    duration: Option<f64>,
    set: Vec<String>,
) -> PyResult<Bound<'py, PyDict>> {
    let mut s = load(scenario, &overrides(&set, seed, duration)?)?;
    let warn = py.import("warnings")?;
    for w in s.warnings() {
        warn.call_method1("warn", (format!("{}: {w}", s.name),))?;
    }
    if let Some(names) = controllers {
        s.controllers = self::controllers(names)?;
        s.validate("controllers").map_err(value_error)?;
    }
    let result = py.detach(|| sim::run_scenario(&s)).map_err(|e| match e {
        RunError::Settings(_) => value_error(e),
        _ => PyRuntimeError::new_err(e.to_string()),
    })?;
    let out = PyDict::new(py);
    out.set_item("summary", to_py(py, &sim::summary(&s, &result))?)?;
    let traces = PyDict::new(py);
    for run in result.runs {
        traces.set_item(run.key, trace_dict(py, run.trace)?)?;
    }
    out.set_item("trace", traces)?;
    Ok(out)
}
