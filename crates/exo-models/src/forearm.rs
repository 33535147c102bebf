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

/// The wrist SP constraint on the coordinates RUD, FE, SP of a tree (any number of frames),
/// with its coupling scaled by `coupling` ([`TaweParams::sp_coupling`]): the residual is
/// `r7(RUD, FE, SP / coupling)`, so the SP it gives is `coupling` times the nominal one.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WristConstraint {
    /// Scale of the SP coupling (dimensionless, > 0; 1 is the authors' constraint).
    pub coupling: f64,
}

impl Default for WristConstraint {
    fn default() -> Self {
        Self { coupling: 1.0 }
    }
}

impl WristConstraint {
    /// Residual and Jacobian row (over `NQ` coordinates) of the wrist constraint.
    pub fn row<T: Scalar, const NQ: usize>(&self, q: &SVector<T, NQ>) -> (T, SMatrix<T, 1, NQ>) {
        let k = 1.0 / self.coupling;
        let (r, g) = wrist::gradient([q[RUD], q[FE], q[SP] * k]);
        let mut row = SMatrix::<T, 1, NQ>::zeros();
        row[RUD] = g[0];
        row[FE] = g[1];
        row[SP] = g[2] * k;
        (r, row)
    }

    /// `dJ/dt qd` of the wrist constraint.
    pub fn velocity_term<T: Scalar, const NQ: usize>(
        &self,
        q: &SVector<T, NQ>,
        qd: &SVector<T, NQ>,
    ) -> T {
        let k = 1.0 / self.coupling;
        wrist::velocity_product([q[RUD], q[FE], q[SP] * k], [qd[RUD], qd[FE], qd[SP] * k])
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
        let (r, jacobian) = self.row(q);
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
        Vector1::new(self.velocity_term(q, qd))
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
            WristConstraint {
                coupling: params.sp_coupling,
            },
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

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector4;

    #[test]
    fn the_sp_coupling_scales_the_supination_the_constraint_gives() {
        let x = Vector4::<f64>::new(0.3, -0.6, 0.0, 0.0);
        let sp = |coupling: f64| {
            let params = TaweParams {
                sp_coupling: coupling,
                ..TaweParams::simulation()
            };
            ForearmModel::new(&params).unwrap().reduced(&x).unwrap().q[SP]
        };
        let nominal: f64 = sp(1.0);
        assert!((nominal - 0.3 * 0.6 / 4.0).abs() < 5e-3, "{nominal}");
        for c in [0.5, 1.3] {
            assert!((sp(c) - c * nominal).abs() < 1e-9, "{c}: {}", sp(c));
        }
        let bad = TaweParams {
            sp_coupling: 0.0,
            ..TaweParams::simulation()
        };
        assert!(ForearmModel::new(&bad).is_err());
    }
}
