//! The forearm-only (wrist) model of the paper's section 4.1 (tawe-model.md §11).
//!
//! Coordinates `q = [RUD, FE, SP]` [rad], independent `[RUD, FE]`, SP dependent through the
//! wrist constraint; one body (the hand) with gravity `g_hand`, wrist damping `b_h` on all three
//! coordinates, and torques about the RUD and FE axes. The device torque `u` and the human
//! (tremor or voluntary) torque `h` act at the same joints, so `B = B_h`.

use crate::chain::{add_forearm, ForearmFrames, FE, HUMAN_INPUTS, RUD, SP};
use crate::params::TaweParams;
use crate::wrist;
use multibody::{
    check_finite, ConstraintEval, Constraints, Kinematics, ModelError, Plant, ProjectionSettings,
    ReducedDynamics, ReducedModel, Scalar, Tree, TreeBuilder, NU, NX,
};
use nalgebra::{SMatrix, SVector, Vector1, Vector2};

/// The wrist SP constraint as the single constraint of the forearm model.
#[derive(Debug, Clone, Copy, Default)]
pub struct WristConstraint;

impl Constraints<3, 1> for WristConstraint {
    fn evaluate<T: Scalar>(
        &self,
        _tree: &Tree<3>,
        _kin: &Kinematics<T>,
        q: &SVector<T, 3>,
        qd: Option<&SVector<T, 3>>,
    ) -> ConstraintEval<T, 3, 1> {
        let (r, g, jdot) = wrist::evaluate([q[RUD], q[FE], q[SP]], qd.map(|v| [v[RUD], v[FE], v[SP]]));
        let mut jacobian = SMatrix::<T, 1, 3>::zeros();
        jacobian[RUD] = g[0];
        jacobian[FE] = g[1];
        jacobian[SP] = g[2];
        ConstraintEval {
            residual: Vector1::new(r),
            jacobian,
            jdot_qd: Vector1::new(jdot),
        }
    }
}

/// The reduced forearm model: state `x = [RUD, FE, dRUD, dFE]`.
#[derive(Debug, Clone)]
pub struct ForearmModel {
    reduced: ReducedModel<WristConstraint, 3, 2, 1>,
    frames: ForearmFrames,
    params: TaweParams,
}

impl ForearmModel {
    /// Builds the model from a parameter set. The hand must have mass (the controller set
    /// `ppValCtrlNoWKI` has a massless hand and so has no forearm-only model).
    pub fn new(params: &TaweParams) -> Result<Self, ModelError> {
        params.validate()?;
        if !(params.hand.mass > 0.0) {
            return Err(ModelError::InvalidParameter {
                name: "hand.mass",
                value: params.hand.mass,
                allowed: "> 0 kg for the forearm-only model (the controller set has a massless hand)",
            });
        }
        let mut b = TreeBuilder::new();
        let frames = add_forearm(&mut b, params)?;
        let tree = b.build::<3>()?;
        let reduced = ReducedModel::new(
            tree,
            WristConstraint,
            HUMAN_INPUTS,
            HUMAN_INPUTS,
            Vector1::zeros(),
            ProjectionSettings::default(),
        )?;
        Ok(Self {
            reduced,
            frames,
            params: *params,
        })
    }

    /// The parameters the model was built from.
    pub fn params(&self) -> &TaweParams {
        &self.params
    }

    /// Frame indices of the chain.
    pub fn frames(&self) -> &ForearmFrames {
        &self.frames
    }

    /// The underlying constrained model (tree, constraint, projection).
    pub fn constrained(&self) -> &ReducedModel<WristConstraint, 3, 2, 1> {
        &self.reduced
    }

    /// Reduced quantities (`M_red`, `bias`, `B`, `B_h`, full `q`, `qd`) at state `x`.
    pub fn reduced<T: Scalar>(&self, x: &SVector<T, NX>) -> Result<ReducedDynamics<T, 3, 2>, ModelError> {
        check_finite(x, "state")?;
        self.reduced.reduced(&Vector2::new(x[0], x[1]), &Vector2::new(x[2], x[3]))
    }
}

impl Plant for ForearmModel {
    fn name(&self) -> &str {
        "forearm"
    }

    fn full_dof(&self) -> usize {
        3
    }

    fn dynamics<T: Scalar>(
        &self,
        x: &SVector<T, NX>,
        u: &SVector<T, NU>,
        h: &SVector<T, NU>,
    ) -> Result<SVector<T, NX>, ModelError> {
        check_finite(u, "device torque")?;
        check_finite(h, "human torque")?;
        let rd = self.reduced(x)?;
        let qdd = rd.acceleration(u, h)?;
        Ok(SVector::<T, NX>::new(x[2], x[3], qdd[0], qdd[1]))
    }

    fn full_state(&self, x: &SVector<f64, NX>, q: &mut [f64], qd: &mut [f64]) -> Result<(), ModelError> {
        crate::copy_full_state(&self.reduced(x)?, q, qd)
    }
}
