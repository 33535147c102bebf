//! `tremor_mpc.solve_qp`: one QP of the `ocp-qp-json/1` format solved as `tremor-mpc qp solve`
//! does, with the solution in the format's layout.

use crate::convert::{from_py, to_py, value_error};
use ocp_qp::{json, ActiveSetSettings, Backend, IpmSettings, OcpQpSol, OcpSolver, SolverKind};
use pyo3::prelude::*;
use std::path::PathBuf;

/// The QP's JSON text from a dict, JSON text or a path.
fn qp_text(qp: &Bound<'_, PyAny>) -> PyResult<String> {
    if let Ok(text) = qp.extract::<String>() {
        return Ok(text);
    }
    if qp.is_instance_of::<pyo3::types::PyDict>() {
        return Ok(from_py(qp, "qp")?.to_string());
    }
    let path: PathBuf = qp.extract().map_err(|_| {
        pyo3::exceptions::PyTypeError::new_err("qp: expected a dict, JSON text or a path")
    })?;
    std::fs::read_to_string(&path).map_err(|e| value_error(format!("{}: {e}", path.display())))
}

/// Solves an optimal-control QP given as a dict in the `ocp-qp-json/1` layout, its JSON text or
/// a file path, with `solver` (`active-set`, `riccati` or `clarabel`) to `tolerance`; `polish`
/// makes the interior point's solution exact. Returns the format's solution dict (`status`,
/// `iterations`, `objective`, `x`, `u`, `solve_time_us`, `solver`, ...). Bad input raises
/// `ValueError`; a QP not solved is a status, not an error.
#[pyfunction]
#[pyo3(signature = (qp, solver="active-set", tolerance=1e-8, polish=false))]
pub fn solve_qp<'py>(
    py: Python<'py>,
    qp: &Bound<'py, PyAny>,
    solver: &str,
    tolerance: f64,
    polish: bool,
) -> PyResult<Bound<'py, PyAny>> {
    let kind = SolverKind::parse(solver).map_err(value_error)?;
    let qp = json::from_str(&qp_text(qp)?).map_err(value_error)?;
    let ipm = IpmSettings {
        tol_stationarity: tolerance,
        tol_feasibility: tolerance,
        tol_complementarity: tolerance,
        polish,
        ..IpmSettings::default()
    };
    ipm.validate()
        .map_err(|e| value_error(format!("tolerance: {e}")))?;
    let mut sol = OcpQpSol::new(&qp.dims);
    let info = py
        .detach(|| {
            Backend::new(kind, &qp.dims, ipm, ActiveSetSettings::default())?.solve(&qp, &mut sol)
        })
        .map_err(value_error)?;
    to_py(py, &json::solution_value(&sol, &info, kind.name()))
}
