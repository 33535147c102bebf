//! The forearm-only (wrist) model of the paper's section 4.1 (tawe-model.md §11).
//!
//! Coordinates `q = [RUD, FE, SP]` \[rad\], independent `[RUD, FE]`, SP dependent through the
//! wrist constraint; one body (the hand) with gravity `g_hand`, wrist damping `b_h` on all three
//! coordinates, and torques about the RUD and FE axes. The device torque `u` and the human
//! (tremor or voluntary) torque `h` act at the same joints, so `B = B_h`.

use crate::chain::{add_forearm, FE, HUMAN_INPUTS, RUD, SP};
use crate::params::TaweParams;
use crate::reduced_wrist::{ReducedWrist, WristKind};
use crate::wrist;
use multibody::{ConstraintEval, Constraints, Kinematics, ModelError, Scalar, Tree, TreeBuilder};
use nalgebra::{SMatrix, SVector, Vector1};

/// Number of frames of the forearm tree (WORLD, 8 chain frames, 4 tetrahedron corners).
pub const FOREARM_FRAMES: usize = 13;

/// The wrist SP constraint on the coordinates RUD, FE, SP of a tree (any number of frames).
#[derive(Debug, Clone, Copy, Default)]
pub struct WristConstraint;

impl WristConstraint {
    /// Residual and Jacobian row (over `NQ` coordinates) of the wrist constraint.
    pub fn row<T: Scalar, const NQ: usize>(q: &SVector<T, NQ>) -> (T, SMatrix<T, 1, NQ>) {
        let (r, g) = wrist::gradient([q[RUD], q[FE], q[SP]]);
        let mut row = SMatrix::<T, 1, NQ>::zeros();
        row[RUD] = g[0];
        row[FE] = g[1];
        row[SP] = g[2];
        (r, row)
    }

    /// `dJ/dt qd` of the wrist constraint.
    pub fn velocity_term<T: Scalar, const NQ: usize>(q: &SVector<T, NQ>, qd: &SVector<T, NQ>) -> T {
        wrist::velocity_product([q[RUD], q[FE], q[SP]], [qd[RUD], qd[FE], qd[SP]])
    }
}

impl<const NF: usize> Constraints<3, NF, 1> for WristConstraint {
    const NEEDS_KINEMATICS: bool = false;

    fn evaluate<T: Scalar>(
        &self,
        _tree: &Tree<3, NF>,
        _kin: &Kinematics<T, NF>,
        q: &SVector<T, 3>,
    ) -> ConstraintEval<T, 3, 1> {
        let (r, jacobian) = Self::row(q);
        ConstraintEval {
            residual: Vector1::new(r),
            jacobian,
        }
    }

    fn velocity_product<T: Scalar>(
        &self,
        _tree: &Tree<3, NF>,
        _kin: &Kinematics<T, NF>,
        q: &SVector<T, 3>,
        qd: &SVector<T, 3>,
    ) -> SVector<T, 1> {
        Vector1::new(Self::velocity_term(q, qd))
    }
}

/// The reduced forearm model: state `x = [RUD, FE, dRUD, dFE]`.
pub type ForearmModel = ReducedWrist<WristConstraint, 3, FOREARM_FRAMES, 1>;

impl ReducedWrist<WristConstraint, 3, FOREARM_FRAMES, 1> {
    /// Builds the forearm model from a parameter set. The hand must have mass (the controller
    /// set `ppValCtrlNoWKI` has a massless hand and so has no forearm-only model).
    pub fn new(params: &TaweParams) -> Result<Self, ModelError> {
        params.validate()?;
        if params.hand.mass <= 0.0 {
            return Err(ModelError::InvalidParameter {
                name: "hand.mass",
                value: params.hand.mass,
                allowed:
                    "> 0 kg for the forearm-only model (the controller set has a massless hand)",
            });
        }
        let mut b = TreeBuilder::new();
        add_forearm(&mut b, params)?;
        Self::assemble(
            b.build()?,
            WristConstraint,
            HUMAN_INPUTS,
            params,
            WristKind {
                name: "forearm",
                coordinates: &["RUD", "FE", "SP"],
                inputs: ["u_RUD", "u_FE"],
            },
        )
    }
}
