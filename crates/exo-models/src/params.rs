//! Parameter sets of the forearm + TAWE model (tawe-model.md §3 and §12), in SI units.
//!
//! Source: the authors' `TAWE_Parameters.m` of the MATLAB repository `VibRoLab-Group/IORAC_Exo`
//! (J. Wang and O. R. Barry, RA-L 2021), as transcribed in `shared/reference/tawe-model.md` §12.
//! Two sets exist: `ppValSim` (the authors' simulator, [`TaweParams::simulation`], the default)
//! and `ppValCtrlNoWKI` (their controller, [`TaweParams::controller`]: massless hand, no gravity
//! on the hand, no damping).

use multibody::ModelError;
use nalgebra::Matrix3;

/// Mass, centre of mass and inertia of one body.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BodyParams {
    /// Mass \[kg\].
    pub mass: f64,
    /// COM in the parent frame of the body's COM frame \[m\].
    pub com: [f64; 3],
    /// Inertia tensor about the COM per unit mass, `(xx, xy, xz, yy, yz, zz)` [m^2]; the
    /// stored off-diagonal values are the tensor entries (no sign flip, §3).
    pub inertia_per_mass: [f64; 6],
}

impl BodyParams {
    /// Inertia tensor about the COM [kg m^2] (`mass` times the per-unit-mass tensor).
    pub fn inertia(&self) -> Matrix3<f64> {
        let [xx, xy, xz, yy, yz, zz] = self.inertia_per_mass;
        Matrix3::new(xx, xy, xz, xy, yy, yz, xz, yz, zz) * self.mass
    }
}

/// The authors' parameter vector, by meaning (tawe-model.md §3).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TaweParams {
    /// Gravity on the exoskeleton bodies [m/s^2] (P_Sys 1).
    pub g: f64,
    /// Gravity on the hand [m/s^2] (P_Sys 2).
    pub g_hand: f64,
    /// The authors' soft-constraint factor (P_Sys 3). Unused by the exact reduced model,
    /// kept for reference.
    pub soft_constraint: f64,
    /// Viscous damping on RUD, FE and SP [N m s/rad] (P_Sys 4).
    pub b_h: f64,
    /// Viscous damping on w1..w6 [N m s/rad] (P_Sys 5).
    pub b_e: f64,
    /// Scale of the wrist SP constraint's coupling (dimensionless, > 0; 1 in both of the
    /// authors' sets): the supination-pronation the constraint gives at `(RUD, FE)` is this
    /// times the nominal one (to second order `SP ~ -sp_coupling RUD FE / 4`).
    pub sp_coupling: f64,
    /// Size of the virtual load tetrahedron on the hand \[m\] (P_Sys 6).
    pub r_t: f64,
    /// Origin of ArmBaseDevFrame in ArmIMU1Frame \[m\].
    pub l11: [f64; 3],
    /// Origin of ArmIMU2Frame in ArmDevFlexFrame \[m\].
    pub l12: [f64; 3],
    /// Origin of ExoIMU2Frame in ExoAttachFrame \[m\].
    pub l13: [f64; 3],
    /// Origin of ExoMedFrame in ExoIMU1Frame \[m\].
    pub l2xyz: [f64; 3],
    /// TAWE link lengths L1..L5 \[m\].
    pub links: [f64; 5],
    /// YPR triple of ArmIMU1Frame w.r.t. WORLD \[rad\].
    pub rho_imu1: [f64; 3],
    /// YPR triple of ArmBaseDevFrame w.r.t. ArmIMU1Frame (the wrist joint's orientation) \[rad\].
    pub rho_dev: [f64; 3],
    /// YPR triple of ArmIMU2AdjustFrame w.r.t. ArmIMU2Frame \[rad\].
    pub rho_imu2: [f64; 3],
    /// YPR triple of ExoMedFrame w.r.t. ExoIMU1Frame \[rad\].
    pub rho_med: [f64; 3],
    /// Constant joint offsets of w1..w6 \[rad\].
    pub theta0: [f64; 6],
    /// The hand (COM in ArmIMU2AdjustFrame).
    pub hand: BodyParams,
    /// TAWE bodies: pan, link 1, link 2, link 3, link 4, link joint.
    pub exo: [BodyParams; 6],
}

fn body(mass: f64, com: [f64; 3], inertia_per_mass: [f64; 6]) -> BodyParams {
    BodyParams {
        mass,
        com,
        inertia_per_mass,
    }
}

impl TaweParams {
    /// `ppValSim`: the authors' simulation set (tawe-model.md §12).
    pub fn simulation() -> Self {
        Self {
            g: 9.8067,
            g_hand: 9.8067,
            soft_constraint: 100.0,
            b_h: 0.1,
            b_e: 0.05,
            sp_coupling: 1.0,
            r_t: 0.2 * 6f64.sqrt() / 3.0,
            l11: [-0.00628, 0.070, -0.041],
            l12: [-0.0010113746008375165, 0.061987350495216205, 0.02798],
            l13: [-0.005, -0.030, 0.001],
            l2xyz: [-0.0686, 0.012, 0.0215],
            links: [0.120, 0.120, 0.030, 0.010, -0.025],
            rho_imu1: [0.0; 3],
            rho_dev: [
                -0.17453292519943295,
                0.2617993877991494,
                0.08726646259971647,
            ],
            rho_imu2: [0.0, 0.0, -0.17453292519943295],
            rho_med: [0.0; 3],
            theta0: [-0.3699, 0.7732, -1.8355, 0.7874, 0.1527, 0.3268],
            hand: body(
                0.656,
                [-0.01538, 0.01649, -0.02805],
                [2.259e-3, -5.823e-4, 1.027e-4, 1.430e-3, 2.206e-4, 3.354e-3],
            ),
            exo: [
                body(
                    0.092,
                    [-0.00308, -0.01054, -0.00187],
                    [
                        2.267e-4, -1.115e-5, -3.116e-6, 1.831e-4, -9.881e-6, 2.478e-4,
                    ],
                ),
                body(
                    0.028,
                    [0.02042, 0.04805, 0.0],
                    [
                        1.490e-3, -1.936e-4, -2.869e-4, 1.114e-3, -6.778e-4, 5.672e-4,
                    ],
                ),
                body(
                    0.032,
                    [0.03456, 0.060, 0.0],
                    [2.169e-3, -1.516e-4, 3.318e-4, 1.860e-3, 8.138e-4, 4.813e-4],
                ),
                body(
                    0.012,
                    [0.00906, 0.00828, 0.0],
                    [5.682e-5, 2.011e-5, 9.749e-9, 1.630e-4, -2.356e-9, 1.776e-4],
                ),
                body(
                    0.018,
                    [0.00172, -0.00449, -0.01065],
                    [1.602e-4, 4.302e-7, -4.109e-5, 1.493e-4, -2.381e-5, 1.656e-4],
                ),
                body(
                    0.030,
                    [-0.00132, -0.01835, -0.00232],
                    [
                        2.260e-4, 1.539e-5, 1.650e-12, 3.106e-4, -6.426e-12, 5.167e-4,
                    ],
                ),
            ],
        }
    }

    /// `ppValCtrlNoWKI`: the authors' controller set (known kinematics): no gravity on the
    /// hand, a massless hand and no damping (tawe-model.md §12).
    pub fn controller() -> Self {
        let mut p = Self::simulation();
        p.g_hand = 0.0;
        p.b_h = 0.0;
        p.b_e = 0.0;
        p.hand.mass = 0.0;
        p.hand.inertia_per_mass = [0.0; 6];
        p
    }

    /// Checks ranges: finite values, non-negative gravity, damping and masses, a positive SP
    /// coupling.
    pub fn validate(&self) -> Result<(), ModelError> {
        if !(self.sp_coupling.is_finite() && self.sp_coupling > 0.0) {
            return Err(ModelError::InvalidParameter {
                name: "sp_coupling",
                value: self.sp_coupling,
                allowed: "finite and > 0",
            });
        }
        let scalars: [(&'static str, f64); 6] = [
            ("g", self.g),
            ("g_hand", self.g_hand),
            ("soft_constraint", self.soft_constraint),
            ("b_h", self.b_h),
            ("b_e", self.b_e),
            ("r_t", self.r_t),
        ];
        for (name, value) in scalars {
            if !(value.is_finite() && value >= 0.0) {
                return Err(ModelError::InvalidParameter {
                    name,
                    value,
                    allowed: "finite and >= 0",
                });
            }
        }
        for b in core::iter::once(&self.hand).chain(&self.exo) {
            if !(b.mass.is_finite() && b.mass >= 0.0) {
                return Err(ModelError::InvalidParameter {
                    name: "mass",
                    value: b.mass,
                    allowed: "finite and >= 0 kg",
                });
            }
        }
        let geometry = self
            .l11
            .iter()
            .chain(&self.l12)
            .chain(&self.l13)
            .chain(&self.l2xyz);
        let angles = self
            .rho_imu1
            .iter()
            .chain(&self.rho_dev)
            .chain(&self.rho_imu2);
        let more = self.rho_med.iter().chain(&self.theta0).chain(&self.links);
        let coms = core::iter::once(&self.hand)
            .chain(&self.exo)
            .flat_map(|b| b.com.iter().chain(&b.inertia_per_mass));
        if let Some(&value) = geometry
            .chain(angles)
            .chain(more)
            .chain(coms)
            .find(|v| !v.is_finite())
        {
            return Err(ModelError::InvalidParameter {
                name: "geometry",
                value,
                allowed: "finite lengths [m], angles [rad] and inertias",
            });
        }
        Ok(())
    }
}

impl Default for TaweParams {
    fn default() -> Self {
        Self::simulation()
    }
}
