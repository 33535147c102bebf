//! # mpc
//!
//! The successive-linearisation MPC of "Model Predictive Control for Tremor Suppressing
//! Exoskeleton", section 3: discretisation of the exact linearisation of any
//! [`multibody::Plant`] ([`StageModel`], Euler as in eq. 4 or exact zero-order hold) and
//! transcription of eq. 7-10 into an [`ocp_qp::OcpQp`] ([`transcribe_into`]). Knows nothing about
//! which wrist it controls.
//!
//! [`Mpc`] is the receding-horizon controller with its prepare/feedback split, warm start and
//! fallback. [`ActiveMpc`] (module [`active`]) is the active tremor suppression built on it:
//! an observer of the wearer's torque, tremor estimators forecasting it over the horizon, and
//! the voluntary motion let through.
//!
//! Faults (a NaN, stale or implausible measurement, a QP not solved, a linearisation failing)
//! have documented responses and counters ([`guard`], [`FaultCounts`]); the torque is always
//! finite and inside the limits.

pub mod active;
mod bmflc_paper;
mod controller;
mod discretize;
pub mod guard;
mod pd;
mod transcribe;

pub use active::{ActiveMpc, ActiveSettings, ActiveStats, EstimatorKind};
pub use bmflc_paper::{BmflcPaperSettings, MpcBmflcPaper, MAX_BMFLC_FREQUENCIES};
pub use controller::{ControlError, ControlOutput, Mpc, MpcSettings, MpcStats};
pub use discretize::{Discretization, StageModel};
pub use guard::{FaultCounts, GuardSettings, Guarded, MeasurementGuard};
pub use pd::pd_gravity_input;
pub use transcribe::{allocate, transcribe_into, Limits, Weights, WristLimits};
