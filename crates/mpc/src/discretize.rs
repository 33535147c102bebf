//! Discretisation of a linearisation (the paper's eq. 3-4): from
//! `x' ~ f_r + A_c (x - x_r) + B_c (u - u_r) + E_c (h - h_r)` to a stage model
//! `x+ = A x + B u + E h + c` over one control period `dt` with inputs held (zero-order hold).

use multibody::{Linearization, NU, NX};
use nalgebra::{SMatrix, SVector};

/// How to discretise.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Discretization {
    /// Forward Euler, the paper's eq. 4: `A = I + A_c dt`, `B = B_c dt`,
    /// `c = (f_r - A_c x_r - B_c u_r - E_c h_r) dt`.
    #[default]
    Euler,
    /// Exact for the linearised ODE with inputs held over the step: the exponential of the
    /// augmented matrix `[[A_c, B_c, E_c, f~], [0, 0, 0, 0]] dt`.
    ZeroOrderHold,
}

/// One stage of the prediction model: `x+ = A x + B u + E h + c` (x in rad, rad/s; u, h in N m).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StageModel {
    /// State transition.
    pub a: SMatrix<f64, NX, NX>,
    /// Device input map.
    pub b: SMatrix<f64, NX, NU>,
    /// Human (tremor) torque map.
    pub e: SMatrix<f64, NX, NU>,
    /// Affine term.
    pub c: SVector<f64, NX>,
}

impl StageModel {
    /// Discretises `lin` (taken at `x_r`, `u_r`, `h_r`) over `dt` \[s\].
    pub fn new(
        lin: &Linearization,
        x_r: &SVector<f64, NX>,
        u_r: &SVector<f64, NU>,
        h_r: &SVector<f64, NU>,
        dt: f64,
        method: Discretization,
    ) -> Self {
        let offset = lin.f - lin.a * x_r - lin.b * u_r - lin.e * h_r;
        match method {
            Discretization::Euler => Self {
                a: SMatrix::identity() + lin.a * dt,
                b: lin.b * dt,
                e: lin.e * dt,
                c: offset * dt,
            },
            Discretization::ZeroOrderHold => {
                // z = [x; u; h; 1], z' = M z with M = [[A_c, B_c, E_c, f~]; 0].
                let mut m = SMatrix::<f64, 9, 9>::zeros();
                m.fixed_view_mut::<NX, NX>(0, 0).copy_from(&(lin.a * dt));
                m.fixed_view_mut::<NX, NU>(0, NX).copy_from(&(lin.b * dt));
                m.fixed_view_mut::<NX, NU>(0, NX + NU)
                    .copy_from(&(lin.e * dt));
                m.fixed_view_mut::<NX, 1>(0, NX + 2 * NU)
                    .copy_from(&(offset * dt));
                let phi = m.exp();
                Self {
                    a: phi.fixed_view::<NX, NX>(0, 0).into_owned(),
                    b: phi.fixed_view::<NX, NU>(0, NX).into_owned(),
                    e: phi.fixed_view::<NX, NU>(0, NX + NU).into_owned(),
                    c: phi.fixed_view::<NX, 1>(0, NX + 2 * NU).into_owned(),
                }
            }
        }
    }

    /// `A x + B u + E h + c`.
    pub fn step(
        &self,
        x: &SVector<f64, NX>,
        u: &SVector<f64, NU>,
        h: &SVector<f64, NU>,
    ) -> SVector<f64, NX> {
        self.a * x + self.b * u + self.e * h + self.c
    }
}
