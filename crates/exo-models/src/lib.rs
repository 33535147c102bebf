//! # exo-models
//!
//! The wrist models of "Model Predictive Control for Tremor Suppressing Exoskeleton":
//! the forearm-only model ([`ForearmModel`], the paper's section 4.1) built on the
//! [`multibody`] engine, with the authors' parameter sets ([`TaweParams`]) and reference-data
//! tests against their published model (`tests/`).
//!
//! Every model implements [`multibody::Plant`] with state `x = [RUD, FE, dRUD, dFE]`
//! (rad, rad/s) and torques in N m, so controllers and simulators work on any of them.

pub mod chain;
mod evaluation;
mod forearm;
mod info;
pub mod params;
pub mod wrist;

pub use chain::{FE, RUD, SP};
pub use evaluation::{Evaluation, WristModel};
pub use forearm::{ForearmModel, WristConstraint, FOREARM_FRAMES};
pub use info::{eigenvalues as info_eigenvalues, equilibrium, Equilibrium};
pub use params::{BodyParams, TaweParams};

use multibody::{ModelError, ReducedDynamics, Scalar};

/// Writes the value parts of the full coordinates and velocities of `rd` into `q`, `qd`.
fn copy_full_state<T: Scalar, const NQ: usize, const NI: usize>(
    rd: &ReducedDynamics<T, NQ, NI>,
    q: &mut [f64],
    qd: &mut [f64],
) -> Result<(), ModelError> {
    if q.len() != NQ || qd.len() != NQ {
        return Err(ModelError::InvalidModel(format!(
            "full state buffers must hold {NQ} values (got {} and {})",
            q.len(),
            qd.len()
        )));
    }
    for k in 0..NQ {
        q[k] = multibody::re(rd.q[k]);
        qd[k] = multibody::re(rd.qd[k]);
    }
    Ok(())
}
