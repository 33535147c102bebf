//! # ocp-qp
//!
//! Optimal-control quadratic programs (the paper's eq. 7-10 in general form): problem types
//! ([`OcpDims`], [`OcpQp`], [`OcpQpSol`]), the dual active-set [`ActiveSetSolver`] (fastest
//! on small, warm-started MPC problems), the structure-exploiting [`RiccatiIpm`] (robust,
//! linear in the horizon), one [`OcpSolver`] interface with a run-time [`Backend`] choice, a
//! [`ClarabelBackend`](crate::clarabel_backend::ClarabelBackend) for validation (feature
//! `clarabel`), and the `ocp-qp-json/1` file format (feature `json`). Knows nothing about wrists.
//!
//! With default features off the crate is `#![no_std]` + `alloc` (+ `libm`).

#![cfg_attr(not(feature = "std"), no_std)]

extern crate alloc;
// The shared test fixtures (`tests/common`) name the crate by its name.
#[cfg(test)]
extern crate self as ocp_qp;

mod active_set;
#[cfg(feature = "clarabel")]
pub mod clarabel_backend;
mod error;
mod ipm;
#[cfg(feature = "json")]
pub mod json;
mod mem;
mod problem;
mod settings;
mod simd;
mod sized;
mod solution;
mod solver;
// The integration tests' QP fixtures, for the unit tests that reach private state.
#[cfg(test)]
#[path = "../tests/common/mod.rs"]
mod test_fixtures;

pub use active_set::{ActiveSetSettings, ActiveSetSolver};
pub use error::OcpError;
pub use ipm::RiccatiIpm;
pub use problem::{OcpDims, OcpQp, SoftPenalty, Stage};
pub use settings::IpmSettings;
pub use solution::{OcpQpSol, SolveInfo, SolveStatus};
pub use solver::{replay, Backend, OcpSolver, SolverKind};
