//! Typed errors of model construction and evaluation.

use thiserror::Error;

/// What went wrong while building or evaluating a multibody model.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum ModelError {
    /// The model description is inconsistent (bad parent index, too many frames, ...).
    #[error("invalid model: {0}")]
    InvalidModel(String),
    /// A physical parameter is outside its allowed range.
    #[error("invalid parameter `{name}` = {value}: {allowed}")]
    InvalidParameter {
        /// Parameter name.
        name: &'static str,
        /// Offending value.
        value: f64,
        /// Allowed range, in words.
        allowed: &'static str,
    },
    /// An input (state, torque) is NaN or infinite.
    #[error("non-finite value in {what}")]
    NonFinite {
        /// Which input.
        what: &'static str,
    },
    /// A coordinate is outside the range over which the model is defined.
    #[error("{coordinate} = {value} rad is outside the model's range [-{limit}, {limit}] rad")]
    OutsideWorkspace {
        /// Coordinate name.
        coordinate: &'static str,
        /// Offending value \[rad\].
        value: f64,
        /// Largest allowed magnitude \[rad\].
        limit: f64,
    },
    /// An iterative search (for example for an equilibrium) did not converge.
    #[error("{what} did not converge after {iterations} iterations")]
    NotConverged {
        /// What was searched for.
        what: &'static str,
        /// Iterations performed.
        iterations: usize,
    },
    /// Newton projection of the dependent coordinates did not converge.
    #[error(
        "projection of the dependent coordinates did not converge after {iterations} iterations \
         (constraint residual {residual:.3e}); the independent coordinates are probably outside \
         the workspace"
    )]
    ProjectionDiverged {
        /// Newton iterations performed.
        iterations: usize,
        /// Max-norm of the constraint residual at the last iterate.
        residual: f64,
    },
    /// The constraint Jacobian block of the dependent coordinates is singular (a singular
    /// configuration of the closed chain).
    #[error("the dependent-coordinate constraint Jacobian is singular (singular configuration)")]
    SingularConstraintJacobian,
    /// The input map `B` is singular: the device cannot produce every wrist torque here.
    #[error("the device input map B is singular at this state")]
    SingularInputMap,
    /// The reduced mass matrix is not positive definite.
    #[error("the reduced mass matrix is not positive definite")]
    SingularMassMatrix,
}
