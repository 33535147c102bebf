//! The forearm-only (wrist) model of the paper's section 4.1 (tawe-model.md §11).
//!
//! Coordinates `q = [RUD, FE, SP]` [rad], independent `[RUD, FE]`, SP dependent through the
//! wrist constraint; one body (the hand) with gravity `g_hand`, wrist damping `b_h` on all three
//! coordinates, and torques about the RUD and FE axes. The device torque `u` and the human
//! (tremor or voluntary) torque `h` act at the same joints, so `B = B_h`.

use crate::chain::{add_forearm, check_wrist_range, ForearmFrames, FE, HUMAN_INPUTS, RUD, SP};
use crate::evaluation::{Evaluation, WristModel};
use crate::params::TaweParams;
use crate::wrist;
use multibody::{
    check_finite, ConstraintEval, Constraints, ControlAffine, Kinematics, ModelError, Plant,
    ProjectionSettings, ReducedDynamics, ReducedModel, Scalar, Tree, TreeBuilder, NU, NX,
};
use nalgebra::{SMatrix, SVector, Vector1, Vector2};

/// Number of frames of the forearm tree (WORLD, 8 chain frames, 4 tetrahedron corners).
pub const FOREARM_FRAMES: usize = 13;

/// The wrist SP constraint as the single constraint of the forearm model.
#[derive(Debug, Clone, Copy, Default)]
pub struct WristConstraint;

impl Constraints<3, FOREARM_FRAMES, 1> for WristConstraint {
    const NEEDS_KINEMATICS: bool = false;

    fn evaluate<T: Scalar>(
        &self,
        _tree: &Tree<3, FOREARM_FRAMES>,
        _kin: &Kinematics<T, FOREARM_FRAMES>,
        q: &SVector<T, 3>,
    ) -> ConstraintEval<T, 3, 1> {
        let (r, g) = wrist::gradient([q[RUD], q[FE], q[SP]]);
        let mut jacobian = SMatrix::<T, 1, 3>::zeros();
        jacobian[RUD] = g[0];
        jacobian[FE] = g[1];
        jacobian[SP] = g[2];
        ConstraintEval {
            residual: Vector1::new(r),
            jacobian,
        }
    }

    fn velocity_product<T: Scalar>(
        &self,
        _tree: &Tree<3, FOREARM_FRAMES>,
        _kin: &Kinematics<T, FOREARM_FRAMES>,
        q: &SVector<T, 3>,
        qd: &SVector<T, 3>,
    ) -> SVector<T, 1> {
        Vector1::new(wrist::velocity_product(
            [q[RUD], q[FE], q[SP]],
            [qd[RUD], qd[FE], qd[SP]],
        ))
    }
}

/// The reduced forearm model: state `x = [RUD, FE, dRUD, dFE]`.
#[derive(Debug, Clone)]
pub struct ForearmModel {
    reduced: ReducedModel<WristConstraint, 3, FOREARM_FRAMES, 2, 1>,
    frames: ForearmFrames,
    params: TaweParams,
}

impl ForearmModel {
    /// Builds the model from a parameter set. The hand must have mass (the controller set
    /// `ppValCtrlNoWKI` has a massless hand and so has no forearm-only model).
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
        let frames = add_forearm(&mut b, params)?;
        let tree = b.build::<3, FOREARM_FRAMES>()?;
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
    pub fn constrained(&self) -> &ReducedModel<WristConstraint, 3, FOREARM_FRAMES, 2, 1> {
        &self.reduced
    }

    /// Reduced quantities (`M_red`, `bias`, `B`, `B_h`, full `q`, `qd`) at state `x`.
    pub fn reduced<T: Scalar>(
        &self,
        x: &SVector<T, NX>,
    ) -> Result<ReducedDynamics<T, 3, 2>, ModelError> {
        check_finite(x, "state")?;
        check_wrist_range(x[0], x[1])?;
        self.reduced
            .reduced(&Vector2::new(x[0], x[1]), &Vector2::new(x[2], x[3]))
    }
}

impl Plant for ForearmModel {
    fn name(&self) -> &str {
        "forearm"
    }

    fn full_dof(&self) -> usize {
        3
    }

    fn control_affine<T: Scalar>(
        &self,
        x: &SVector<T, NX>,
    ) -> Result<ControlAffine<T>, ModelError> {
        self.reduced(x)?.control_affine()
    }

    fn full_state(
        &self,
        x: &SVector<f64, NX>,
        q: &mut [f64],
        qd: &mut [f64],
    ) -> Result<(), ModelError> {
        crate::copy_full_state(&self.reduced(x)?, q, qd)
    }
}

impl WristModel for ForearmModel {
    fn coordinate_names(&self) -> &'static [&'static str] {
        &["RUD", "FE", "SP"]
    }

    fn input_names(&self) -> [&'static str; 2] {
        ["u_RUD", "u_FE"]
    }

    fn evaluate(
        &self,
        x: &SVector<f64, NX>,
        u: &SVector<f64, NU>,
        h: &SVector<f64, NU>,
    ) -> Result<Evaluation, ModelError> {
        check_finite(u, "device torque")?;
        check_finite(h, "human torque")?;
        Evaluation::new(&self.reduced(x)?, u, h)
    }
}
