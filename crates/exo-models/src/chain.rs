//! The forearm/hand kinematic chain shared by both models (tawe-model.md §4.1, §5, §7).

use crate::params::TaweParams;
use multibody::{ypr, Axis, Joint, ModelError, TorqueInput, TreeBuilder, WORLD};
use nalgebra::Matrix3;

/// Coordinate index of radial-ulnar deviation (RUD) \[rad\], the 1st wrist rotation, about z of
/// ArmBaseDevFrame.
pub const RUD: usize = 0;
/// Coordinate index of flexion-extension (FE) \[rad\], the 3rd wrist rotation, about the hand-side
/// x axis; positive lifts the hand, gravity drives it negative.
pub const FE: usize = 1;
/// Coordinate index of supination-pronation (SP) \[rad\], the 2nd wrist rotation (about y after
/// RUD); dependent through the wrist constraint.
pub const SP: usize = 2;

/// Largest |RUD|, |FE| and |SP| \[rad\] at which the wrist models are evaluated. The wrist
/// constraint's half-rotation is defined up to a wrist rotation of pi, and the anatomical range
/// (the paper's limits FE in [-1.31, 1.31], RUD in [-0.79, 0.44] rad) lies well inside.
pub const WRIST_RANGE: f64 = core::f64::consts::FRAC_PI_2;

/// Checks that the independent wrist angles `[RUD, FE]` \[rad\] are inside [`WRIST_RANGE`].
pub fn check_wrist_range<T: multibody::Scalar>(rud: T, fe: T) -> Result<(), ModelError> {
    for (coordinate, v) in [("RUD", rud), ("FE", fe)] {
        let value = multibody::re(v);
        if value.abs() > WRIST_RANGE {
            return Err(ModelError::OutsideWorkspace {
                coordinate,
                value,
                limit: WRIST_RANGE,
            });
        }
    }
    Ok(())
}

/// Indices of the frames of the forearm chain.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ForearmFrames {
    /// ArmIMU1Frame: the forearm, fixed to the world.
    pub imu1: usize,
    /// ArmBaseDevFrame: the fixed base of the wrist joint.
    pub base_dev: usize,
    /// ArmDevFlexFrame: the hand side of the wrist joint.
    pub dev_flex: usize,
    /// ArmIMU2Frame: where the exoskeleton attaches to the hand.
    pub imu2: usize,
    /// ArmIMU2AdjustFrame: the hand's inertia axes.
    pub imu2_adjust: usize,
    /// ArmHandCOM.
    pub hand_com: usize,
    /// Handmpt1..4Frame: corners of the virtual load tetrahedron (massless).
    pub tetrahedron: [usize; 4],
}

/// Indices of the two human (and, on the forearm-only model, device) torque inputs.
pub const HUMAN_INPUTS: [usize; 2] = [0, 1];

/// Adds the forearm and hand to `b`: frames, the hand body, wrist damping and the torque
/// inputs u_RUD (input 0) and u_FE (input 1) about the wrist axes.
pub fn add_forearm(b: &mut TreeBuilder, p: &TaweParams) -> Result<ForearmFrames, ModelError> {
    let joint = |axis, coordinate| Some(Joint::new(axis, coordinate, 0.0));
    let id = Matrix3::identity();
    let imu1 = b.frame("ArmIMU1Frame", WORLD, [0.0; 3], ypr(p.rho_imu1), None)?;
    let base_dev = b.frame("ArmBaseDevFrame", imu1, p.l11, ypr(p.rho_dev), None)?;
    let rud = b.frame("Wrist_RUD", base_dev, [0.0; 3], id, joint(Axis::Z, RUD))?;
    let sp = b.frame("Wrist_SP", rud, [0.0; 3], id, joint(Axis::Y, SP))?;
    let dev_flex = b.frame("ArmDevFlexFrame", sp, [0.0; 3], id, joint(Axis::X, FE))?;
    let imu2 = b.frame("ArmIMU2Frame", dev_flex, p.l12, id, None)?;
    let imu2_adjust = b.frame("ArmIMU2AdjustFrame", imu2, [0.0; 3], ypr(p.rho_imu2), None)?;
    let hand_com = b.frame("ArmHandCOM", imu2_adjust, p.hand.com, id, None)?;
    let (s6, s3) = (6f64.sqrt(), 3f64.sqrt());
    let corners = [
        [-1.0, -s6 / 6.0, -s3 / 3.0],
        [1.0, -s6 / 6.0, -s3 / 3.0],
        [0.0, -s6 / 6.0, 2.0 * s3 / 3.0],
        [0.0, s6 / 2.0, 0.0],
    ];
    let mut tetrahedron = [0; 4];
    for (k, c) in corners.iter().enumerate() {
        let t = [c[0] * p.r_t, c[1] * p.r_t, c[2] * p.r_t];
        tetrahedron[k] = b.marker(&format!("Handmpt{}Frame", k + 1), imu2_adjust, t)?;
    }
    b.body("hand", hand_com, p.hand.mass, p.hand.inertia(), p.g_hand)?;
    for c in [RUD, FE, SP] {
        b.damping(c, p.b_h);
    }
    let torque = |name: &str, axis_frame, axis| TorqueInput {
        name: name.into(),
        axis_frame,
        axis,
        on_frame: hand_com,
        reaction_frame: None,
    };
    b.torque(torque("u_RUD", base_dev, Axis::Z))?;
    b.torque(torque("u_FE", dev_flex, Axis::X))?;
    Ok(ForearmFrames {
        imu1,
        base_dev,
        dev_flex,
        imu2,
        imu2_adjust,
        hand_com,
        tetrahedron,
    })
}
