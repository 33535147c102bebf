//! The reduced 2-DOF wrist model shared by the forearm and forearm + TAWE models: a
//! constrained tree reduced onto `[RUD, FE]`, exposed as a [`Plant`] and a [`WristModel`].

use crate::chain::{check_wrist_range, HUMAN_INPUTS};
use crate::evaluation::{Evaluation, WristModel};
use crate::limits::{WristTorqueConstraint, WristTorqueLimits};
use crate::params::TaweParams;
use multibody::{
    check_finite, Constraints, ControlAffine, ModelError, Plant, ProjectionSettings,
    ReducedDynamics, ReducedModel, Scalar, Tree, WristTerms, NU, NX,
};
use nalgebra::{SVector, Vector2};

/// The names that tell one wrist model from another.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct WristKind {
    /// Short name, e.g. `forearm`.
    pub name: &'static str,
    /// Names of the full coordinates, in order.
    pub coordinates: &'static [&'static str],
    /// Names of the two device inputs.
    pub inputs: [&'static str; 2],
}

/// A wrist model with `NQ` full coordinates, `NF` frames and `NC` constraints, reduced onto its
/// independent coordinates `[RUD, FE]`. State `x = [RUD, FE, dRUD, dFE]` [rad, rad/s].
#[derive(Debug, Clone)]
pub struct ReducedWrist<C, const NQ: usize, const NF: usize, const NC: usize> {
    pub(crate) reduced: ReducedModel<C, NQ, NF, 2, NC>,
    pub(crate) params: TaweParams,
    pub(crate) kind: WristKind,
}

impl<C, const NQ: usize, const NF: usize, const NC: usize> ReducedWrist<C, NQ, NF, NC>
where
    C: Constraints<NQ, NF, NC>,
{
    /// Reduces `tree` with `constraints` onto `[RUD, FE]`; the human torque acts through the
    /// tree's inputs 0 and 1 (u_RUD, u_FE), the device through `device_inputs`. Newton starts
    /// from zero dependent coordinates.
    pub(crate) fn assemble(
        tree: Tree<NQ, NF>,
        constraints: C,
        device_inputs: [usize; 2],
        params: &TaweParams,
        kind: WristKind,
    ) -> Result<Self, ModelError> {
        let reduced = ReducedModel::new(
            tree,
            constraints,
            device_inputs,
            HUMAN_INPUTS,
            SVector::zeros(),
            ProjectionSettings::default(),
        )?;
        Ok(Self {
            reduced,
            params: *params,
            kind,
        })
    }

    /// The parameters the model was built from.
    pub fn params(&self) -> &TaweParams {
        &self.params
    }

    /// The underlying constrained model (tree, constraints, projection).
    pub fn constrained(&self) -> &ReducedModel<C, NQ, NF, 2, NC> {
        &self.reduced
    }

    /// The kinematic tree.
    pub fn tree(&self) -> &Tree<NQ, NF> {
        self.reduced.tree()
    }

    /// Reduced quantities (`M_red`, `bias`, `B`, `B_h`, full `q`, `qd`) at state `x`, with the
    /// dependent coordinates projected onto the constraints.
    pub fn reduced<T: Scalar>(
        &self,
        x: &SVector<T, NX>,
    ) -> Result<ReducedDynamics<T, NQ, 2>, ModelError> {
        check_finite(x, "state")?;
        check_wrist_range(x[0], x[1])?;
        self.reduced
            .reduced(&Vector2::new(x[0], x[1]), &Vector2::new(x[2], x[3]))
    }

    /// Reduced quantities at a given full configuration `q` (used as given, consistent or not)
    /// and independent velocities `qd_i` [rad/s]: for comparing with data whose dependent
    /// coordinates drifted off the constraints.
    pub fn reduced_at(
        &self,
        q: &SVector<f64, NQ>,
        qd_i: &Vector2<f64>,
    ) -> Result<ReducedDynamics<f64, NQ, 2>, ModelError> {
        check_finite(q, "full coordinates")?;
        check_finite(qd_i, "independent velocities")?;
        check_wrist_range(q[0], q[1])?;
        self.reduced.reduced_at(q, qd_i)
    }

    /// The wrist torque `B u` [N m] (RUD, FE) that device input `u` produces at state `x`.
    pub fn wrist_torque(
        &self,
        x: &SVector<f64, NX>,
        u: &SVector<f64, NU>,
    ) -> Result<Vector2<f64>, ModelError> {
        check_finite(u, "device torque")?;
        Ok(self.reduced(x)?.b * u)
    }

    /// The device input `u = B^-1 tau` that produces wrist torque `tau` [N m] at state `x`.
    pub fn input_for_wrist_torque(
        &self,
        x: &SVector<f64, NX>,
        tau: &Vector2<f64>,
    ) -> Result<Vector2<f64>, ModelError> {
        check_finite(tau, "wrist torque")?;
        let b = self.reduced(x)?.b;
        b.lu().solve(tau).ok_or(ModelError::SingularInputMap)
    }

    /// Wrist torque limits as linear constraints on the device inputs at state `x`:
    /// `limits.lower <= B(q) u <= limits.upper`.
    pub fn wrist_torque_constraint(
        &self,
        x: &SVector<f64, NX>,
        limits: &WristTorqueLimits,
    ) -> Result<WristTorqueConstraint, ModelError> {
        limits.validate()?;
        let (lower, upper) = limits.vectors();
        Ok(WristTorqueConstraint {
            c: self.reduced(x)?.b,
            lower,
            upper,
        })
    }
}

impl<C, const NQ: usize, const NF: usize, const NC: usize> Plant for ReducedWrist<C, NQ, NF, NC>
where
    C: Constraints<NQ, NF, NC>,
{
    fn name(&self) -> &str {
        self.kind.name
    }

    fn full_dof(&self) -> usize {
        NQ
    }

    fn control_affine<T: Scalar>(
        &self,
        x: &SVector<T, NX>,
    ) -> Result<ControlAffine<T>, ModelError> {
        self.reduced(x)?.control_affine()
    }

    fn wrist_terms(&self, x: &SVector<f64, NX>) -> Result<WristTerms, ModelError> {
        let rd = self.reduced(x)?;
        Ok(WristTerms {
            mass: rd.mass,
            bias: rd.bias,
            b: rd.b,
            b_h: rd.b_h,
        })
    }

    fn full_state(
        &self,
        x: &SVector<f64, NX>,
        q: &mut [f64],
        qd: &mut [f64],
    ) -> Result<(), ModelError> {
        let rd = self.reduced(x)?;
        if q.len() != NQ || qd.len() != NQ {
            return Err(ModelError::InvalidModel(format!(
                "full state buffers must hold {NQ} values (got {} and {})",
                q.len(),
                qd.len()
            )));
        }
        q.copy_from_slice(rd.q.as_slice());
        qd.copy_from_slice(rd.qd.as_slice());
        Ok(())
    }
}

impl<C, const NQ: usize, const NF: usize, const NC: usize> WristModel
    for ReducedWrist<C, NQ, NF, NC>
where
    C: Constraints<NQ, NF, NC>,
{
    fn coordinate_names(&self) -> &'static [&'static str] {
        self.kind.coordinates
    }

    fn input_names(&self) -> [&'static str; 2] {
        self.kind.inputs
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
