//! # sim
//!
//! Closed-loop simulation of wrist-exoskeleton controllers on any [`multibody::Plant`]: RK4
//! plant integration with a zero-order hold of the device torque and a continuous human
//! (tremor) torque, controllers behind one [`Controller`] trait ([`PdGravity`] (also `passive`),
//! [`MpcController`], [`MpcActiveController`]), a [`Trace`] recorder and [`metrics`].
//!
//! [`Scenario`]s (TOML or built-in) are run by [`run_scenario`].
//!
//! Measurements can carry noise, quantisation and delay ([`SensorSettings`]).

mod active_controller;
mod bmflc_paper_controller;
mod controllers;
pub mod faults;
mod metrics;
pub mod montecarlo;
mod recorded;
mod reference;
mod run;
mod runner;
pub mod scenario;
mod sensor;
pub mod soak;
mod summary;
pub mod sweep;

pub use active_controller::MpcActiveController;
pub use bmflc_paper_controller::MpcBmflcPaperController;
pub use controllers::{Controller, Measurement, MpcController, PdGravity, QpStats};
pub use metrics::{metrics, MetricSettings, Metrics, Percentiles};
pub use recorded::*;
pub use reference::{Hold, Quasiperiodic, Reference};
pub use run::{simulate, simulate_with_faults, RunError, RunSettings, Trace};
pub use runner::{
    mpc_settings, run_configs, run_configs_with_progress, run_scenario, run_scenario_with_progress,
    ControllerConfig, ControllerRun, ScenarioResult,
};
pub use scenario::{Scenario, ScenarioError};
pub use sensor::{Sensor, SensorFault, SensorSettings};
pub use summary::summary;
