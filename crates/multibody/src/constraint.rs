//! Holonomic constraints `r(q) = 0` of a closed chain.

use crate::kinematics::Kinematics;
use crate::scalar::Scalar;
use crate::tree::Tree;
use nalgebra::{SMatrix, SVector};

/// Constraint residual and Jacobian at one configuration.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ConstraintEval<T: Scalar, const NQ: usize, const NC: usize> {
    /// Residual `r(q)` (units of each row: m for positions, 1 for quaternion parts).
    pub residual: SVector<T, NC>,
    /// Jacobian `J = dr/dq` (NC x NQ).
    pub jacobian: SMatrix<T, NC, NQ>,
}

/// A set of `NC` holonomic constraints on the `NQ` coordinates of a [`Tree`] with `NF` frames.
///
/// Implementations use the tree's kinematics (for loop closures) or the coordinates directly
/// (for joint couplings such as the wrist's SP constraint) and must return the exact `J` and
/// `dJ/dt qd` for any scalar type (automatic differentiation is the usual way to get them).
pub trait Constraints<const NQ: usize, const NF: usize, const NC: usize> {
    /// `false` if the constraints depend on `q` only and never read the kinematics (the
    /// partitioning then skips forward kinematics inside the Newton projection).
    const NEEDS_KINEMATICS: bool = true;

    /// Residual `r` and Jacobian `J` at `q`; `kin` is the kinematics of `tree` at `q`.
    fn evaluate<T: Scalar>(
        &self,
        tree: &Tree<NQ, NF>,
        kin: &Kinematics<T, NF>,
        q: &SVector<T, NQ>,
    ) -> ConstraintEval<T, NQ, NC>;

    /// Velocity-product term `dJ/dt qd`, so that `r'' = J qdd + dJ/dt qd`; `kin` holds
    /// positions and velocities at `(q, qd)`.
    fn velocity_product<T: Scalar>(
        &self,
        tree: &Tree<NQ, NF>,
        kin: &Kinematics<T, NF>,
        q: &SVector<T, NQ>,
        qd: &SVector<T, NQ>,
    ) -> SVector<T, NC>;
}
