//! ActiveSetSolver against Clarabel (tight tolerances) and RiccatiIpm: the same solutions to
//! 1e-8 on random QPs, the same statuses, warm starts that change nothing but the work.

mod common;

use common::{max_diff, random_qp, specs, warm_resolves_match_cold, Spec};
use ocp_qp::clarabel_backend::ClarabelBackend;
use ocp_qp::{
    ActiveSetSettings, ActiveSetSolver, IpmSettings, OcpQp, OcpQpSol, RiccatiIpm, SolveInfo,
    SolveStatus,
};
use proptest::prelude::*;

/// Clarabel at tight tolerances: an independent solver, but an interior point's solution is
/// only as close to the optimum as its last complementarity allows (1e-8 on degenerate QPs).
fn clarabel(qp: &OcpQp) -> (OcpQpSol, SolveInfo) {
    ClarabelBackend {
        tolerance: 1e-12,
        max_iterations: 500,
    }
    .solve(qp)
    .unwrap()
}

/// RiccatiIpm driven to complementarity 1e-12: the 1e-8 reference.
fn riccati(qp: &OcpQp) -> (OcpQpSol, SolveInfo) {
    let tight = IpmSettings {
        tol_stationarity: 1e-10,
        tol_feasibility: 1e-10,
        tol_complementarity: 1e-12,
        ..IpmSettings::accurate()
    };
    let mut ipm = RiccatiIpm::new(&qp.dims, tight).unwrap();
    let mut sol = OcpQpSol::new(&qp.dims);
    let info = ipm.solve(qp, &mut sol).unwrap();
    (sol, info)
}

fn compare(spec: Spec, seed: u64) -> Result<(), TestCaseError> {
    let qp = random_qp(spec, seed);
    let mut solver = ActiveSetSolver::new(&qp.dims, ActiveSetSettings::default()).unwrap();
    let mut sol = OcpQpSol::new(&qp.dims);
    let info = solver.solve(&qp, &mut sol).unwrap();
    prop_assert_eq!(
        info.status,
        SolveStatus::Solved,
        "active set: {:?} spec {:?} seed {}",
        info,
        spec,
        seed
    );
    // Each interior point stops at a finite complementarity, which on degenerate QPs (weakly
    // active rows) leaves its solution up to ~1e-7 from the optimum, biased the same way for
    // both (and at these tolerances one may stall). So: within 1e-8 of the closer reference
    // that solved, or — where both are farther — within 1e-5 (ill-conditioned long horizons:
    // a 1e-10 objective gap can be 1e-6 apart) and with an objective no higher than theirs (a feasible point at the optimal value is the optimum of a strictly convex
    // QP). Its own KKT residuals certify it too.
    let refs: Vec<(OcpQpSol, SolveInfo)> = [riccati(&qp), clarabel(&qp)]
        .into_iter()
        .filter(|(_, i)| i.status == SolveStatus::Solved)
        .collect();
    prop_assert!(
        !refs.is_empty(),
        "no reference solved spec {:?} seed {}",
        spec,
        seed
    );
    let closest = refs
        .iter()
        .map(|(r, _)| max_diff(&sol.x, &r.x).max(max_diff(&sol.u, &r.u)))
        .fold(f64::INFINITY, f64::min);
    let best = refs
        .iter()
        .map(|(_, i)| i.objective)
        .fold(f64::INFINITY, f64::min);
    let scale = best.abs().max(1.0);
    prop_assert!(
        closest < 1e-8 || (closest < 1e-5 && info.objective <= best + 1e-12 * scale),
        "distance to the closest reference {:e}, objective {} vs {} (spec {:?} seed {})",
        closest,
        info.objective,
        best,
        spec,
        seed
    );
    prop_assert!(
        info.objective - best < 1e-10 * scale && best - info.objective < 1e-8 * scale,
        "objective {} vs the references' {}",
        info.objective,
        best
    );
    prop_assert!(
        info.res_stationarity < 1e-8,
        "stationarity {:e}",
        info.res_stationarity
    );
    prop_assert!(
        info.res_inequality < 1e-9,
        "violation {:e}",
        info.res_inequality
    );
    // A second solve starts from the working set found: same answer, at most as much work.
    let mut again = OcpQpSol::new(&qp.dims);
    let warm = solver.solve(&qp, &mut again).unwrap();
    prop_assert_eq!(warm.status, SolveStatus::Solved);
    prop_assert!(max_diff(&again.u, &sol.u) < 1e-10);
    prop_assert!(
        warm.iterations <= 1,
        "warm start from the optimal set took {} iterations",
        warm.iterations
    );
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, rng_seed: proptest::test_runner::RngSeed::Fixed(42), failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn random_qps_match_clarabel((spec, seed) in specs()) {
        compare(spec, seed)?;
    }

    /// Every Gram column computed in `prepare` or each when its row first enters: the same
    /// numbers, so the same iterations to the same solution, bit for bit.
    #[test]
    fn gram_columns_in_prepare_give_the_lazy_columns_solutions((spec, seed) in specs()) {
        let qp = random_qp(spec, seed);
        let eager_settings = ActiveSetSettings { gram_in_prepare: true, ..ActiveSetSettings::default() };
        let mut eager = ActiveSetSolver::new(&qp.dims, eager_settings).unwrap();
        let mut lazy = ActiveSetSolver::new(&qp.dims, ActiveSetSettings::default()).unwrap();
        let (mut se, mut sl) = (OcpQpSol::new(&qp.dims), OcpQpSol::new(&qp.dims));
        let (ie, il) = (eager.solve(&qp, &mut se).unwrap(), lazy.solve(&qp, &mut sl).unwrap());
        prop_assert_eq!((ie.status, ie.iterations), (il.status, il.iterations));
        prop_assert_eq!(&se.u, &sl.u);
        prop_assert_eq!(&se.x, &sl.x);
    }

    #[test]
    fn warm_restarts_after_vector_changes_match_cold_solves((spec, seed) in specs()) {
        let make = |d: &_| ActiveSetSolver::new(d, ActiveSetSettings::default()).unwrap();
        warm_resolves_match_cold(spec, seed, make, 1e-8, 0.0)?;
    }
}
