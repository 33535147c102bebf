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

/// The shifted warm start as an MPC runs it (`ocp_qp::replay`): the same solutions as cold
/// solves, and on the tracking sequence (no limit active) one iteration per QP; the cold
/// start takes four there.
#[test]
fn warm_started_ipm_agrees_with_cold_and_tracks_in_one_iteration() {
    use ocp_qp::replay;
    for kind in [Kind::Tracking, Kind::Saturating] {
        let qps = closed_loop(kind, 20, 300, 2026);
        let warm_settings = IpmSettings {
            warm_start: true,
            ..IpmSettings::realtime()
        };
        let mut warm = RiccatiIpm::new(&qps[0].dims, warm_settings).unwrap();
        let mut cold = RiccatiIpm::new(&qps[0].dims, IpmSettings::realtime()).unwrap();
        let warm_infos = replay(&mut warm, &qps, true).unwrap();
        let cold_infos = replay(&mut cold, &qps, false).unwrap();
        for (k, (w, c)) in warm_infos.iter().zip(&cold_infos).enumerate() {
            assert_eq!(w.status, SolveStatus::Solved, "{kind:?} QP {k}: {w:?}");
            assert_eq!(c.status, SolveStatus::Solved, "{kind:?} QP {k}: {c:?}");
            let gap = (w.objective - c.objective).abs() / c.objective.abs().max(1.0);
            assert!(
                gap < 1e-5,
                "{kind:?} QP {k}: objectives {} vs {}",
                w.objective,
                c.objective
            );
        }
        let mut its: Vec<usize> = warm_infos.iter().map(|i| i.iterations).collect();
        its.sort_unstable();
        let cold_total: usize = cold_infos.iter().map(|i| i.iterations).sum();
        assert!(
            its.iter().sum::<usize>() < cold_total,
            "{kind:?}: the warm start must save iterations"
        );
        // A warm start that stalls (or starts less centred than a cold one) goes on
        // recentred, then cold: it never costs much more than a cold start (without either,
        // saturating QPs 203-213 took 25-42 iterations, the cold solves at most 18).
        let cold_max = cold_infos.iter().map(|i| i.iterations).max().unwrap();
        assert!(
            its[its.len() - 1] <= cold_max + 7,
            "{kind:?}: warm start iterations up to {}, cold {cold_max}",
            its[its.len() - 1]
        );
        // ... and the abandoned ones are few and cheap: the p99 of the warm iterations below
        // the cold starts' (saturating, these 300 QPs: warm median 6, p99 12; cold median 10,
        // p99 14; with a cold restart in place of the recentred start the warm p99 is 17).
        let p99 = |v: &mut Vec<usize>| {
            v.sort_unstable();
            v[v.len() * 99 / 100]
        };
        let mut cold_its: Vec<usize> = cold_infos.iter().map(|i| i.iterations).collect();
        let (warm_p99, cold_p99) = (p99(&mut its), p99(&mut cold_its));
        assert!(
            warm_p99 < cold_p99,
            "{kind:?}: warm iterations p99 {warm_p99}, cold {cold_p99}"
        );
        if kind == Kind::Saturating {
            // Soft rows near their bounds start with both multipliers off zero
            // (`Floors::WARM`'s `near_share`): without, the median was 7 (p99 14).
            let warm_median = its[its.len() / 2];
            assert!(warm_median <= 6, "saturating, warm: median {warm_median}");
            // The cold start splits the slope of soft rows near or past their bounds between
            // `lam` and `lam_s` (`Floors::COLD`): with `lam = 1` for every soft row the median
            // was 13.
            let cold_median = cold_its[cold_its.len() / 2];
            assert!(cold_median <= 10, "saturating, cold: median {cold_median}");
        }
        if kind == Kind::Tracking {
            assert_eq!(its[its.len() / 2], 1, "tracking: median iterations {its:?}");
            assert!(
                cold_infos.iter().all(|i| i.iterations <= 4),
                "tracking, cold: {:?}",
                cold_infos.iter().map(|i| i.iterations).collect::<Vec<_>>()
            );
        }
    }
}

/// A cold start on QP 21 of the saturating sequence of seed 5 alternated between blocked
/// predictor steps and centring steps at `mu` ~5e-6 until the iteration limit, before the
/// corrector weighted Mehrotra's second-order term by the squared predictor step where that
/// step is short (`SHORT_AFFINE`).
#[test]
fn a_cold_start_does_not_stall_on_a_short_predictor_step() {
    let qps = closed_loop(Kind::Saturating, 20, 22, 5);
    let mut cold = RiccatiIpm::new(&qps[0].dims, IpmSettings::realtime()).unwrap();
    let mut sol = OcpQpSol::new(&qps[0].dims);
    for (k, qp) in qps.iter().enumerate() {
        let info = cold.solve(qp, &mut sol).unwrap();
        assert_eq!(info.status, SolveStatus::Solved, "QP {k}: {info:?}");
        assert!(info.iterations <= 16, "QP {k}: {info:?}");
    }
}

#[test]
fn active_set_follows_both_sequences_exactly_and_its_capped_mode_never_lies() {
    use ocp_qp::{ActiveSetSettings, ActiveSetSolver};
    for kind in [Kind::Tracking, Kind::Saturating] {
        let qps = closed_loop(kind, 20, 300, 2026);
        let mut aset = ActiveSetSolver::new(&qps[0].dims, ActiveSetSettings::default()).unwrap();
        let capped_settings = ActiveSetSettings {
            max_iterations: 3,
            ..ActiveSetSettings::default()
        };
        let mut capped = ActiveSetSolver::new(&qps[0].dims, capped_settings).unwrap();
        let shifting_settings = ActiveSetSettings {
            shift_working_set: true,
            ..ActiveSetSettings::default()
        };
        let mut shifting = ActiveSetSolver::new(&qps[0].dims, shifting_settings).unwrap();
        let mut ssol = OcpQpSol::new(&qps[0].dims);
        let mut ipm = RiccatiIpm::new(&qps[0].dims, IpmSettings::accurate()).unwrap();
        let (mut sol, mut csol, mut rsol) = (
            OcpQpSol::new(&qps[0].dims),
            OcpQpSol::new(&qps[0].dims),
            OcpQpSol::new(&qps[0].dims),
        );
        let (mut worst, mut capped_hits, mut its) = (0, 0, Vec::new());
        for (k, qp) in qps.iter().enumerate() {
            aset.shift();
            let info = aset.solve(qp, &mut sol).unwrap();
            assert_eq!(
                info.status,
                SolveStatus::Solved,
                "{kind:?} QP {k}: {info:?}"
            );
            worst = worst.max(info.iterations);
            its.push(info.iterations);
            shifting.shift();
            let si = shifting.solve(qp, &mut ssol).unwrap();
            assert_eq!(
                si.status,
                SolveStatus::Solved,
                "{kind:?} QP {k}: shifted {si:?}"
            );
            let ds = (&ssol.u[0] - &sol.u[0]).amax();
            assert!(
                ds < 1e-9,
                "{kind:?} QP {k}: shifted warm start differs by {ds:e}"
            );
            capped.shift();
            let ci = capped.solve(qp, &mut csol).unwrap();
            if k % 10 == 0 {
                let ri = ipm.solve(qp, &mut rsol).unwrap();
                assert_eq!(ri.status, SolveStatus::Solved);
                let du = (&sol.u[0] - &rsol.u[0]).amax();
                // Where the interior point stopped short of the optimum (degenerate rows), the
                // exact solution has the lower objective.
                let lower = info.objective <= ri.objective + 1e-12 * ri.objective.abs();
                assert!(
                    du < 1e-6 || (du < 1e-4 && lower),
                    "{kind:?} QP {k}: u0 differs from riccati by {du:e} (objectives {} vs {})",
                    info.objective,
                    ri.objective
                );
            }
            match ci.status {
                SolveStatus::Solved => {
                    let du = (&csol.u[0] - &sol.u[0]).amax();
                    assert!(
                        du < 1e-9,
                        "{kind:?} QP {k}: capped 'solved' differs by {du:e}"
                    );
                }
                SolveStatus::MaxIterations => {
                    assert!(ci.iterations == 3);
                    capped_hits += 1;
                }
                other => panic!("{kind:?} QP {k}: capped solve {other:?}"),
            }
        }
        eprintln!("{kind:?}: worst-case iterations {worst}, capped at 3: {capped_hits} of 300 hit the cap");
        // The working set kept in place (the default) is right at once for most QPs.
        its.sort_unstable();
        assert_eq!(its[its.len() / 2], 0, "{kind:?}: median iterations {its:?}");
        if kind == Kind::Saturating {
            assert!(capped_hits > 0, "the cap must be exercised");
        }
    }
}

/// The warm start repairs a start that is no longer dual feasible one entry at a time (the
/// first to turn invalid on the path from the last multipliers), and rows enter by their
/// normalised violations: on the saturating sequence the transitions then cost few
/// iterations. Fixing every invalid entry at once (the earlier repair) took 999 iterations
/// after the first QP, 34 at most; the path repair 798, 28 at most with violations relative to
/// `1 + |bound|`; with normalised violations 778, 18 at most.
#[test]
fn active_set_repairs_its_warm_start_without_losing_the_working_set() {
    use ocp_qp::{replay, ActiveSetSettings, ActiveSetSolver};
    let qps = closed_loop(Kind::Saturating, 20, 1000, 2026);
    let mut aset = ActiveSetSolver::new(&qps[0].dims, ActiveSetSettings::default()).unwrap();
    let infos = replay(&mut aset, &qps, true).unwrap();
    assert!(infos.iter().all(|i| i.status == SolveStatus::Solved));
    let its: Vec<usize> = infos[1..].iter().map(|i| i.iterations).collect();
    let (sum, max) = (its.iter().sum::<usize>(), *its.iter().max().unwrap());
    eprintln!("saturating, after the first QP: {sum} iterations in all, {max} at most");
    assert!(sum <= 820 && max <= 22, "{sum} iterations, {max} at most");
}

#[test]
fn replay_solves_a_sequence_in_order_with_the_warm_start_shifted() {
    use ocp_qp::{replay, ActiveSetSettings, ActiveSetSolver};
    let qps = closed_loop(Kind::Saturating, 20, 60, 3);
    let mut cold = ActiveSetSolver::new(
        &qps[0].dims,
        ActiveSetSettings {
            warm_start: false,
            ..ActiveSetSettings::default()
        },
    )
    .unwrap();
    let mut warm = ActiveSetSolver::new(&qps[0].dims, ActiveSetSettings::default()).unwrap();
    let (c, w) = (
        replay(&mut cold, &qps, false).unwrap(),
        replay(&mut warm, &qps, true).unwrap(),
    );
    assert_eq!((c.len(), w.len()), (60, 60));
    for (a, b) in c.iter().zip(&w) {
        assert_eq!(
            (a.status, b.status),
            (SolveStatus::Solved, SolveStatus::Solved)
        );
        assert!((a.objective - b.objective).abs() < 1e-9 * a.objective.abs().max(1.0));
    }
    let (ci, wi): (usize, usize) = (
        c.iter().map(|i| i.iterations).sum(),
        w.iter().map(|i| i.iterations).sum(),
    );
    assert!(
        wi < ci,
        "the shifted warm start must save iterations ({wi} vs {ci})"
    );
    assert!(replay(&mut warm, &[], true).unwrap().is_empty());
}

/// The Gram columns computed in `prepare` (`gram_in_prepare`) and those computed when a row
/// first enters (the default) are the same numbers: with the matrices changed every fifth QP (as an MPC
/// re-linearises), both solvers take the same iterations to the same solutions, bit for bit.
#[test]
fn gram_columns_in_prepare_change_no_solution() {
    use ocp_qp::{ActiveSetSettings, ActiveSetSolver};
    let mut qps = closed_loop(Kind::Saturating, 20, 200, 2026);
    for (k, qp) in qps.iter_mut().enumerate() {
        let scale = 1.0 + 1e-3 * (k / 5) as f64;
        for st in &mut qp.stages {
            st.a *= scale;
        }
    }
    let eager_settings = ActiveSetSettings {
        gram_in_prepare: true,
        ..ActiveSetSettings::default()
    };
    let mut eager = ActiveSetSolver::new(&qps[0].dims, eager_settings).unwrap();
    let mut lazy = ActiveSetSolver::new(&qps[0].dims, ActiveSetSettings::default()).unwrap();
    let (mut se, mut sl) = (OcpQpSol::new(&qps[0].dims), OcpQpSol::new(&qps[0].dims));
    for (k, qp) in qps.iter().enumerate() {
        let (ie, il) = (
            eager.solve(qp, &mut se).unwrap(),
            lazy.solve(qp, &mut sl).unwrap(),
        );
        assert_eq!(ie.status, SolveStatus::Solved, "QP {k}: {ie:?}");
        assert_eq!(
            (ie.status, ie.iterations),
            (il.status, il.iterations),
            "QP {k}"
        );
        assert_eq!(se.u, sl.u, "QP {k}");
    }
}

/// The kept working set's thresholds are the new QP's: with every soft bound's `l1` changed
/// between two solves (its `l2`, hence the factor, kept), the warm solve equals a cold one.
#[test]
fn a_changed_exact_penalty_reaches_the_kept_working_set() {
    use ocp_qp::{ActiveSetSettings, ActiveSetSolver};
    let qps = closed_loop(Kind::Saturating, 20, 40, 2026);
    let mut warm = ActiveSetSolver::new(&qps[0].dims, ActiveSetSettings::default()).unwrap();
    let cold_settings = ActiveSetSettings {
        warm_start: false,
        ..ActiveSetSettings::default()
    };
    let mut cold = ActiveSetSolver::new(&qps[0].dims, cold_settings).unwrap();
    let (mut sw, mut sc) = (OcpQpSol::new(&qps[0].dims), OcpQpSol::new(&qps[0].dims));
    let mut elastic_seen = false;
    for (k, qp) in qps.iter().enumerate() {
        warm.solve(qp, &mut sw).unwrap();
        let mut changed = qp.clone();
        for st in &mut changed.stages {
            for p in st.soft.iter_mut().flatten() {
                p.l1 *= if k % 2 == 0 { 0.05 } else { 20.0 };
            }
        }
        let (iw, ic) = (
            warm.solve(&changed, &mut sw).unwrap(),
            cold.solve(&changed, &mut sc).unwrap(),
        );
        assert_eq!(
            (iw.status, ic.status),
            (SolveStatus::Solved, SolveStatus::Solved)
        );
        let du = (&sw.u[0] - &sc.u[0]).amax();
        assert!(du < 1e-9, "QP {k}: warm differs from cold by {du:e}");
        elastic_seen |= sc.x.iter().flatten().any(|v| v.abs() > 1.6);
    }
    assert!(elastic_seen, "some soft bound must be violated");
}
