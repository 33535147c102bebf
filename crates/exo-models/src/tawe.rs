//! The forearm + TAWE exoskeleton model (tawe-model.md §4-§10; the paper's section 4.2).
//!
//! Coordinates `q = [RUD, FE, SP, w1..w6]` \[rad\]: the wrist and the six joints of the TAWE
//! (tremor-alleviating wrist exoskeleton) linkage, which runs from the forearm to the back of
//! the hand and closes a kinematic loop. Seven constraints: the hand attachment (position, rows
//! 1-3 \[m\]; orientation, rows 4-6, quaternion vector part) and the wrist SP constraint (row 7).
//! Independent `[RUD, FE]`; dependent `[SP, w1..w6]`. The TAWE motors act at w1 (`u21`, on the
//! pan, reaction on the forearm) and w2 (`u22`, on link 1, reaction on the pan); the human torque
//! acts at the wrist. Gravity on all bodies, damping `b_h` on the wrist and `b_e` on the TAWE
//! joints.

use crate::chain::add_forearm;
use crate::forearm::WristConstraint;
use crate::params::TaweParams;
use crate::reduced_wrist::{ReducedWrist, WristKind};
use multibody::quaternion::{from_rotation, pure, qconj, qmul, vec_part, Quat};
use multibody::{
    cst, ypr, Axis, ConstraintEval, Constraints, Joint, Kinematics, ModelError, Scalar,
    TorqueInput, Tree, TreeBuilder,
};
use nalgebra::{Matrix3, SMatrix, SVector, Vector3};

/// Number of frames of the forearm + TAWE tree (the forearm's 13 and the exoskeleton's 15).
pub const TAWE_FRAMES: usize = 28;

/// Indices of the TAWE device inputs `u21` (motor at w1) and `u22` (motor at w2).
pub const DEVICE_INPUTS: [usize; 2] = [2, 3];

/// The seven constraints of the forearm + TAWE model.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TaweConstraints {
    /// ArmIMU2Frame (A: the hand side of the attachment).
    hand: usize,
    /// ExoIMU2Frame (B: the exoskeleton end).
    exo: usize,
    /// `R_2^T`: the transpose of the world rotation of ArmIMU1Frame (the forearm axes in which
    /// the position error is expressed).
    forearm_t: Matrix3<f64>,
    /// The wrist SP constraint (row 7).
    wrist: WristConstraint,
}

impl TaweConstraints {
    fn orientation_error<T: Scalar>(&self, kin: &Kinematics<T, TAWE_FRAMES>) -> Quat<T> {
        let mu_a = from_rotation(&kin.frame(self.hand).rotation);
        let mu_b = from_rotation(&kin.frame(self.exo).rotation);
        qmul(&mu_b, &qconj(&mu_a))
    }

    /// `1/2 (w_B (x) e - e (x) w_A)` for angular (velocity or acceleration) vectors.
    fn transport<T: Scalar>(e: &Quat<T>, w_b: &Vector3<T>, w_a: &Vector3<T>) -> Quat<T> {
        let l = qmul(&pure(w_b), e);
        let r = qmul(e, &pure(w_a));
        let half = cst::<T>(0.5);
        [
            (l[0] - r[0]) * half,
            (l[1] - r[1]) * half,
            (l[2] - r[2]) * half,
            (l[3] - r[3]) * half,
        ]
    }
}

impl Constraints<9, TAWE_FRAMES, 7> for TaweConstraints {
    fn evaluate<T: Scalar>(
        &self,
        tree: &Tree<9, TAWE_FRAMES>,
        kin: &Kinematics<T, TAWE_FRAMES>,
        q: &SVector<T, 9>,
    ) -> ConstraintEval<T, 9, 7> {
        let rt: Matrix3<T> = self.forearm_t.map(cst);
        let (jv_a, jw_a) = tree.frame_jacobians(kin, self.hand);
        let (jv_b, jw_b) = tree.frame_jacobians(kin, self.exo);
        let mut residual = SVector::<T, 7>::zeros();
        let mut jacobian = SMatrix::<T, 7, 9>::zeros();
        let dp = rt * (kin.frame(self.exo).origin - kin.frame(self.hand).origin);
        residual.fixed_rows_mut::<3>(0).copy_from(&dp);
        jacobian
            .fixed_rows_mut::<3>(0)
            .copy_from(&(rt * (jv_b - jv_a)));
        let e = self.orientation_error(kin);
        residual.fixed_rows_mut::<3>(3).copy_from(&vec_part(&e));
        for c in 0..9 {
            let w_b = jw_b.column(c).into_owned();
            let w_a = jw_a.column(c).into_owned();
            jacobian
                .fixed_view_mut::<3, 1>(3, c)
                .copy_from(&vec_part(&Self::transport(&e, &w_b, &w_a)));
        }
        let (r7, row7) = self.wrist.row(q);
        residual[6] = r7;
        jacobian.fixed_rows_mut::<1>(6).copy_from(&row7);
        ConstraintEval { residual, jacobian }
    }

    fn velocity_product<T: Scalar>(
        &self,
        _tree: &Tree<9, TAWE_FRAMES>,
        kin: &Kinematics<T, TAWE_FRAMES>,
        q: &SVector<T, 9>,
        qd: &SVector<T, 9>,
    ) -> SVector<T, 7> {
        let rt: Matrix3<T> = self.forearm_t.map(cst);
        let (a, b) = (kin.frame(self.hand), kin.frame(self.exo));
        let mut out = SVector::<T, 7>::zeros();
        out.fixed_rows_mut::<3>(0)
            .copy_from(&(rt * (b.acc_bias - a.acc_bias)));
        let e = self.orientation_error(kin);
        let e_dot = Self::transport(&e, &b.omega, &a.omega);
        let x = Self::transport(&e, &b.alpha_bias, &a.alpha_bias);
        let y = Self::transport(&e_dot, &b.omega, &a.omega);
        out.fixed_rows_mut::<3>(3)
            .copy_from(&(vec_part(&x) + vec_part(&y)));
        out[6] = self.wrist.velocity_term(q, qd);
        out
    }
}

/// The reduced forearm + TAWE model: state `x = [RUD, FE, dRUD, dFE]`, device inputs
/// `[u21, u22]` (TAWE motor torques, N m), human torques at RUD and FE.
pub type TaweModel = ReducedWrist<TaweConstraints, 9, TAWE_FRAMES, 7>;

impl ReducedWrist<TaweConstraints, 9, TAWE_FRAMES, 7> {
    /// Builds the forearm + TAWE model from a parameter set (both `ppValSim` and the
    /// controller's `ppValCtrlNoWKI` are valid: the exoskeleton bodies carry the inertia).
    pub fn new(params: &TaweParams) -> Result<Self, ModelError> {
        params.validate()?;
        let mut b = TreeBuilder::new();
        let arm = add_forearm(&mut b, params)?;
        let id = Matrix3::identity();
        let [l1, l2, l3, l4, l5] = params.links;
        let joint = |axis, k: usize| Some(Joint::new(axis, 3 + k, params.theta0[k]));
        let imu1 = b.frame("ExoIMU1Frame", arm.imu1, [0.0; 3], id, None)?;
        let med = b.frame("ExoMedFrame", imu1, params.l2xyz, ypr(params.rho_med), None)?;
        let pan = b.frame("ExoPanFrame", med, [0.0; 3], id, joint(Axis::Z, 0))?;
        let l12 = b.frame("ExoLink12Frame", pan, [0.0; 3], id, joint(Axis::X, 1))?;
        let l23 = b.frame("ExoLink23Frame", l12, [0.0, l1, 0.0], id, joint(Axis::X, 2))?;
        let l34 = b.frame("ExoLink34Frame", l23, [0.0, l2, 0.0], id, joint(Axis::X, 3))?;
        let l45 = b.frame("ExoLink45Frame", l34, [0.0, l3, 0.0], id, joint(Axis::Y, 4))?;
        let attach = b.frame("ExoAttachFrame", l45, [l4, 0.0, l5], id, joint(Axis::Z, 5))?;
        let exo = b.frame(
            "ExoIMU2Frame",
            attach,
            params.l13,
            ypr(params.rho_imu2).transpose(),
            None,
        )?;
        let parents = [pan, l12, l23, l34, l45, attach];
        let names = [
            "ExoPanCOM",
            "ExoLink1COM",
            "ExoLink2COM",
            "ExoLink3COM",
            "ExoLink4COM",
            "ExoLinkJointCOM",
        ];
        let bodies = ["pan", "link 1", "link 2", "link 3", "link 4", "link joint"];
        let mut com = [0; 6];
        for k in 0..6 {
            let body = &params.exo[k];
            com[k] = b.frame(names[k], parents[k], body.com, id, None)?;
            b.body(bodies[k], com[k], body.mass, body.inertia(), params.g)?;
            b.damping(3 + k, params.b_e);
        }
        b.torque(TorqueInput {
            name: "u21".into(),
            axis_frame: pan,
            axis: Axis::Z,
            on_frame: com[0],
            reaction_frame: None,
        })?;
        b.torque(TorqueInput {
            name: "u22".into(),
            axis_frame: l12,
            axis: Axis::X,
            on_frame: com[1],
            reaction_frame: Some(com[0]),
        })?;
        let tree = b.build()?;
        let forearm_t = tree.frames()[arm.imu1].rotation.transpose();
        let constraints = TaweConstraints {
            hand: arm.imu2,
            exo,
            forearm_t,
            wrist: WristConstraint {
                coupling: params.sp_coupling,
            },
        };
        Self::assemble(
            tree,
            constraints,
            DEVICE_INPUTS,
            params,
            WristKind {
                name: "tawe",
                coordinates: &["RUD", "FE", "SP", "w1", "w2", "w3", "w4", "w5", "w6"],
                inputs: ["u21", "u22"],
            },
        )
    }
}
