//! The paper's MPC QP (eq. 7-10) on a fixed linear wrist model, for tests and benchmarks.
//!
//! Model: the forearm model's linearisation at the origin from the published magnitudes of
//! tawe-model.md §13 (M_f, gravity stiffness K, damping 0.1 I, acceleration at rest), Euler at
//! dt = 2 ms: x = [RUD, FE, dRUD, dFE], u = wrist torques [N m].
#![allow(dead_code)]

use nalgebra::{DMatrix, DVector, Matrix2};
use ocp_qp::{OcpDims, OcpQp, SoftPenalty};

/// Control period \[s\].
pub const DT: f64 = 0.002;

/// (A, B, c) of x+ = A x + B u + c.
pub fn wrist_model() -> (DMatrix<f64>, DMatrix<f64>, DVector<f64>) {
    let m = Matrix2::new(6.609e-3, 9.09e-5, 9.09e-5, 5.628e-3);
    let k = Matrix2::new(0.06516, -0.02025, -0.02025, 0.08772);
    let d = Matrix2::identity() * 0.1;
    let minv = m.try_inverse().unwrap();
    let (mk, md) = (minv * k, minv * d);
    let mut a = DMatrix::identity(4, 4);
    let mut b = DMatrix::zeros(4, 2);
    for i in 0..2 {
        a[(i, 2 + i)] += DT;
        for j in 0..2 {
            a[(2 + i, j)] -= DT * mk[(i, j)];
            a[(2 + i, 2 + j)] -= DT * md[(i, j)];
            b[(2 + i, j)] = DT * minv[(i, j)];
        }
    }
    let c = DVector::from_vec(vec![0.0, 0.0, DT * -21.346, DT * -87.606]);
    (a, b, c)
}

/// The paper's QP for horizon `n` from `x0` tracking the references `x_ref[k]` (k = 0..=n).
/// Paper convention `|x - x_des|_Q^2 + |u|_R^2` with Q = P = diag(200, 1000, 0.1, 0.1) and
/// R = 0.4 I, i.e. this format's Q = 2 Q_paper, R = 2 R_paper, q = -2 Q_paper x_des.
pub fn paper_qp(n: usize, x0: &DVector<f64>, x_ref: &[DVector<f64>]) -> OcpQp {
    let (a, b, c) = wrist_model();
    let mut qp = OcpQp::new(OcpDims::new(n, 4, 2).unwrap()).unwrap();
    qp.x0 = x0.clone();
    let qw = DMatrix::from_diagonal(&DVector::from_vec(vec![200.0, 1000.0, 0.1, 0.1]));
    let vmax = 1.5 * std::f64::consts::PI;
    for k in 0..=n {
        let st = &mut qp.stages[k];
        st.q_mat = &qw * 2.0;
        st.q = -(&qw * &x_ref[k]) * 2.0;
        if k > 0 {
            // x_0 is fixed: its bounds are ignored by the format and the solvers.
            st.lbx = DVector::from_vec(vec![-0.79, -1.31, -vmax, -vmax]);
            st.ubx = DVector::from_vec(vec![0.44, 1.31, vmax, vmax]);
        }
        if k < n {
            st.a = a.clone();
            st.b = b.clone();
            st.c = c.clone();
            st.r_mat = DMatrix::identity(2, 2) * 0.8;
            st.lbu = DVector::from_vec(vec![-9.5, -12.0]);
            st.ubu = DVector::from_vec(vec![11.0, 7.0]);
        }
    }
    qp.validate().unwrap();
    qp
}

/// The paper's QP with exact-penalty soft state bounds (l1 = 1e3, l2 = 1e2 per violation): with
/// Euler the angles at k = 1 do not depend on u_0, so hard angle bounds make the QP infeasible
/// whenever the wrist is pushed past a limit.
pub fn paper_qp_soft(n: usize, x0: &DVector<f64>, x_ref: &[DVector<f64>]) -> OcpQp {
    let mut qp = paper_qp(n, x0, x_ref);
    for st in qp.stages.iter_mut().skip(1) {
        st.soft = vec![Some(SoftPenalty { l1: 1e3, l2: 1e2 }); 4];
    }
    qp
}
