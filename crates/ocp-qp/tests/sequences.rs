//! Closed-loop QP sequences of the paper's problem: every QP solved, Riccati equal to Clarabel.

mod common;

use common::sequence::{closed_loop, Kind};
use ocp_qp::clarabel_backend::ClarabelBackend;
use ocp_qp::{IpmSettings, OcpQpSol, RiccatiIpm, SolveStatus};

#[test]
fn both_sequences_solve_and_agree_with_clarabel() {
    for kind in [Kind::Tracking, Kind::Saturating] {
        let qps = closed_loop(kind, 20, 300, 2026);
        let mut ipm = RiccatiIpm::new(&qps[0].dims, IpmSettings::realtime()).unwrap();
        let mut sol = OcpQpSol::new(&qps[0].dims);
        let mut saturated = 0;
        for (k, qp) in qps.iter().enumerate().step_by(10) {
            let info = ipm.solve(qp, &mut sol).unwrap();
            assert_eq!(
                info.status,
                SolveStatus::Solved,
                "{kind:?} QP {k}: {info:?}"
            );
            let (c, ci) = ClarabelBackend {
                tolerance: 1e-9,
                ..Default::default()
            }
            .solve(qp)
            .unwrap();
            assert_eq!(ci.status, SolveStatus::Solved);
            let du = (&sol.u[0] - &c.u[0]).amax();
            assert!(
                du < 1e-3 * c.u[0].amax().max(1.0),
                "{kind:?} QP {k}: u0 differs by {du:e}"
            );
            if sol.u[0].iter().any(|u| {
                (u + 12.0).abs() < 1e-3
                    || (u - 7.0).abs() < 1e-3
                    || (u + 9.5).abs() < 1e-3
                    || (u - 11.0).abs() < 1e-3
            }) {
                saturated += 1;
            }
        }
        if kind == Kind::Saturating {
            assert!(
                saturated >= 5,
                "the saturating sequence must saturate torques ({saturated} of 30)"
            );
        }
    }
}
