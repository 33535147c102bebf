//! # tremor-mpc-py
//!
//! The Python module `tremor_mpc` (PyO3): the library crates of tremor-mpc from Python, with
//! numpy arrays in and out. No logic of its own:
//!
//! * [`scenario::run`]: a scenario's closed-loop runs (crate `sim`), `summary.json` as a dict
//!   and the traces as arrays;
//! * [`model::Model`]: a wrist model (crate `exo-models`) evaluated, linearised, summarised;
//! * [`mpc::Mpc`]: the receding-horizon controller (crate `mpc`), prepare/feedback;
//! * [`qp::solve_qp`]: an `ocp-qp-json/1` QP (crate `ocp-qp`) solved as `tremor-mpc qp solve`.
//!
//! Bad input raises `ValueError` with the Rust message; nothing panics across the boundary.

mod convert;
pub mod model;
pub mod mpc;
pub mod qp;
pub mod scenario;

use pyo3::prelude::*;

/// The extension module, imported by the package `tremor_mpc` as `tremor_mpc._native`.
#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(scenario::run, m)?)?;
    m.add_function(wrap_pyfunction!(qp::solve_qp, m)?)?;
    m.add_class::<model::Model>()?;
    m.add_class::<mpc::Mpc>()?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
