//! Holonomic constraints `r(q) = 0` of a closed chain.

use crate::kinematics::Kinematics;
use crate::scalar::Scalar;
use crate::tree::Tree;
use nalgebra::{SMatrix, SVector};

/// Constraint residual and derivatives at one state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ConstraintEval<T: Scalar, const NQ: usize, const NC: usize> {
    /// Residual `r(q)` (units of each row: m for positions, 1 for quaternion parts).
    pub residual: SVector<T, NC>,
    /// Jacobian `J = dr/dq` (NC x NQ).
    pub jacobian: SMatrix<T, NC, NQ>,
    /// Velocity-product term `dJ/dt qd`, so that `r'' = J qdd + dJ/dt qd` (zero when the
    /// constraints were evaluated without velocities).
    pub jdot_qd: SVector<T, NC>,
}

/// A set of `NC` holonomic constraints on the `NQ` coordinates of a [`Tree`].
///
/// Implementations use the tree's kinematics (for loop closures) or the coordinates directly
/// (for joint couplings such as the wrist's SP constraint) and must return the exact `J` and
/// `dJ/dt qd` for any scalar type (automatic differentiation is the usual way to get them).
pub trait Constraints<const NQ: usize, const NC: usize> {
    /// Evaluates `r`, `J` and, if `qd` is given, `dJ/dt qd`. `kin` is the kinematics of `tree`
    /// at `q` (with velocities at `qd` when given).
    fn evaluate<T: Scalar>(
        &self,
        tree: &Tree<NQ>,
        kin: &Kinematics<T>,
        q: &SVector<T, NQ>,
        qd: Option<&SVector<T, NQ>>,
    ) -> ConstraintEval<T, NQ, NC>;
}
