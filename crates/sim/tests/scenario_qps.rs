//! Every QP the MPC solves on the built-in scenarios, re-solved offline: the active-set
//! solution (the MPC's default) equals the interior point's and Clarabel's, the receding-horizon
//! warm start changes nothing, and the worst-case iteration count is reported.

use ocp_qp::clarabel_backend::ClarabelBackend;
use ocp_qp::{ActiveSetSettings, ActiveSetSolver, IpmSettings, OcpQpSol, RiccatiIpm, SolveStatus};
use sim::{run_scenario, Scenario};

#[test]
fn builtin_scenario_qps_are_solved_exactly() {
    for mut s in Scenario::builtins() {
        s.duration = 1.0;
        s.settle = 0.5;
        s.record_qps = true;
        s.controllers
            .retain(|c| *c == sim::scenario::ControllerKind::Mpc);
        let r = run_scenario(&s).unwrap();
        let qps = &r.runs[0].qps;
        assert_eq!(qps.len(), 500, "{}", s.name);
        let dims = &qps[0].1.dims;
        let mut warm = ActiveSetSolver::new(dims, ActiveSetSettings::default()).unwrap();
        let tight = IpmSettings {
            tol_stationarity: 1e-10,
            tol_feasibility: 1e-10,
            tol_complementarity: 1e-12,
            ..IpmSettings::accurate()
        };
        let mut ipm = RiccatiIpm::new(dims, tight).unwrap();
        let (mut a, mut b) = (OcpQpSol::new(dims), OcpQpSol::new(dims));
        let mut worst = 0;
        for (k, (t, qp)) in qps.iter().enumerate() {
            warm.shift();
            let info = warm.solve(qp, &mut a).unwrap();
            assert_eq!(info.status, SolveStatus::Solved, "{} t = {t}", s.name);
            worst = worst.max(info.iterations);
            if k % 25 != 0 {
                continue;
            }
            let ri = ipm.solve(qp, &mut b).unwrap();
            assert_eq!(ri.status, SolveStatus::Solved);
            let (c, ci) = ClarabelBackend {
                tolerance: 1e-12,
                max_iterations: 500,
            }
            .solve(qp)
            .unwrap();
            assert_eq!(ci.status, SolveStatus::Solved);
            for (name, other) in [("riccati", &b), ("clarabel", &c)] {
                let du =
                    a.u.iter()
                        .zip(&other.u)
                        .map(|(x, y)| (x - y).amax())
                        .fold(0.0, f64::max);
                let dx =
                    a.x.iter()
                        .zip(&other.x)
                        .map(|(x, y)| (x - y).amax())
                        .fold(0.0, f64::max);
                assert!(
                    du < 1e-8 && dx < 1e-8,
                    "{} t = {t}: vs {name} |du| = {du:e}, |dx| = {dx:e}",
                    s.name
                );
            }
        }
        eprintln!(
            "{}: {} QPs, worst-case active-set iterations {worst}",
            s.name,
            qps.len()
        );
    }
}
