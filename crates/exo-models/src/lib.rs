//! # exo-models
//!
//! The wrist models of "Model Predictive Control for Tremor Suppressing Exoskeleton":
//! the forearm-only model ([`ForearmModel`], the paper's section 4.1) and the forearm + TAWE
//! exoskeleton model ([`TaweModel`], section 4.2), built on the
//! [`multibody`] engine, with the authors' parameter sets ([`TaweParams`]) and reference-data
//! tests against their published model (`tests/`).
//!
//! Every model implements [`multibody::Plant`] with state `x = [RUD, FE, dRUD, dFE]`
//! (rad, rad/s) and torques in N m, so controllers and simulators work on any of them.

pub mod chain;
mod evaluation;
mod forearm;
mod info;
pub mod limits;
pub mod params;
mod pose;
mod reduced_wrist;
mod tawe;
pub mod workspace;
pub mod wrist;

pub use chain::{FE, RUD, SP};
pub use evaluation::{Evaluation, WristModel};
pub use forearm::{ForearmModel, WristConstraint, FOREARM_FRAMES};
pub use info::{eigenvalues as info_eigenvalues, equilibrium, Equilibrium, ModelInfo};
pub use limits::{
    ActuatorLimits, Bounds, WristStateLimits, WristTorqueConstraint, WristTorqueLimits,
};
pub use params::{BodyParams, TaweParams};
pub use pose::PoseFrame;
pub use reduced_wrist::{ReducedWrist, WristKind};
pub use tawe::{TaweConstraints, TaweModel, DEVICE_INPUTS, TAWE_FRAMES};
