//! Benchmark `scenario_qps`: the QPs the MPC solves on the built-in `tawe-tremor` and
//! `tawe-tracking` scenarios (full length, recorded in order), replayed through every solver
//! side by side, and the MPC's own prepare and feedback times in the closed loop.
//!
//! Printed per scenario: median / p99 / max solve time (each solver's own timer; the fastest of
//! [`ROUNDS`] replays, and the same of each QP's fastest solve over the replays) and
//! iterations (of the first replay, which starts cold as the MPC does) for the active set
//! (warm-started from the last working set, as in the MPC), the Riccati interior point
//! (shifted warm start) and Clarabel; then the MPC's feedback step (measurement in, torque
//! out, QP included) and prepare step (linearisation every 5th step, transcription,
//! condensing) as measured in the simulation loop.
#![allow(missing_docs)] // criterion_group! generates an undocumented function

use criterion::{criterion_group, criterion_main, Criterion};
use ocp_qp::clarabel_backend::ClarabelBackend;
use ocp_qp::{
    replay, ActiveSetSettings, ActiveSetSolver, IpmSettings, OcpQp, OcpQpSol, OcpSolver, RiccatiIpm,
};
use sim::scenario::ControllerKind;
use sim::{run_scenario, Percentiles, Scenario};
use std::time::{Duration, Instant};

/// The scenario's MPC run: its QPs and the closed-loop prepare / feedback times.
fn record(name: &str) -> (Vec<OcpQp>, Percentiles, Percentiles) {
    let mut s = Scenario::builtin(name).unwrap();
    s.record_qps = true;
    s.controllers.retain(|c| *c == ControllerKind::Mpc);
    let r = run_scenario(&s).unwrap();
    let run = &r.runs[0];
    let m = &run.metrics;
    (
        run.qps.iter().map(|(_, q)| q.clone()).collect(),
        m.prepare_time_us.unwrap(),
        m.feedback_time_us.unwrap(),
    )
}

/// Replays of each sequence per solver; the round with the lowest median is reported (one
/// pass alone moved the medians by half between runs on a shared 2-core VM).
const ROUNDS: usize = 5;

/// Per-solve times of the sequence replayed as the MPC runs it, from the fastest of
/// [`ROUNDS`] replays; the same statistics of each QP's fastest solve over the rounds (the
/// algorithm's own spread without the machine's interruptions: on a shared VM the plain max
/// is often one preempted solve); and the iterations of the first replay (the solver carries
/// its state from one round into the next, so only the first round starts cold, as the MPC
/// does).
fn stats(
    solver: &mut dyn OcpSolver,
    qps: &[OcpQp],
    shift: bool,
) -> (Percentiles, Percentiles, Percentiles) {
    let rounds: Vec<Vec<ocp_qp::SolveInfo>> = (0..ROUNDS)
        .map(|_| replay(solver, qps, shift).unwrap())
        .collect();
    let times: Vec<Vec<f64>> = rounds
        .iter()
        .map(|infos| infos.iter().map(|i| i.solve_time_us).collect())
        .collect();
    let t = times
        .iter()
        .map(|t| Percentiles::of(t).unwrap())
        .min_by(|a, b| a.median.total_cmp(&b.median))
        .unwrap();
    let fastest: Vec<f64> = (0..qps.len())
        .map(|i| times.iter().map(|t| t[i]).fold(f64::INFINITY, f64::min))
        .collect();
    let it: Vec<f64> = rounds[0].iter().map(|i| i.iterations as f64).collect();
    (
        t,
        Percentiles::of(&fastest).unwrap(),
        Percentiles::of(&it).unwrap(),
    )
}

fn scenarios(c: &mut Criterion) {
    for name in ["tawe-tremor", "tawe-tracking"] {
        let (qps, prepare, feedback) = record(name);
        let dims = &qps[0].dims;
        // As the MPC runs it: no costates (it applies u_0 only).
        let settings = ActiveSetSettings {
            full_solution: false,
            ..ActiveSetSettings::default()
        };
        let mut aset = ActiveSetSolver::new(dims, settings).unwrap();
        let mut ipm = RiccatiIpm::new(
            dims,
            IpmSettings {
                warm_start: true,
                ..IpmSettings::realtime()
            },
        )
        .unwrap();
        let mut clarabel = ClarabelBackend {
            tolerance: 1e-6,
            ..Default::default()
        };
        let solvers: [(&str, &mut dyn OcpSolver, bool); 3] = [
            ("active-set", &mut aset, true),
            ("riccati-ipm", &mut ipm, true),
            ("clarabel", &mut clarabel, false),
        ];
        let mut medians = Vec::new();
        for (label, solver, shift) in solvers {
            let (t, f, it) = stats(solver, &qps, shift);
            eprintln!(
                "{name} ({} QPs): {label:<12} median {:>8.2} p99 {:>8.2} max {:>8.2} us (each QP's fastest over the rounds: median {:>8.2} p99 {:>8.2} max {:>8.2}) | iterations median {} max {}",
                qps.len(), t.median, t.p99, t.max, f.median, f.p99, f.max, it.median, it.max
            );
            medians.push(t.median);
        }
        eprintln!(
            "{name}: ratio of medians clarabel / active-set {:.0}x, riccati / active-set {:.0}x",
            medians[2] / medians[0],
            medians[1] / medians[0]
        );
        eprintln!(
            "{name}: MPC in the loop: feedback median {:.2} p99 {:.2} max {:.2} us | prepare median {:.2} p99 {:.2} max {:.2} us",
            feedback.median, feedback.p99, feedback.max, prepare.median, prepare.p99, prepare.max
        );
        let mut hot = qps[0].clone();
        let mut sol = OcpQpSol::new(dims);
        // The solve (prepare untimed, as the MPC's feedback step), and the prepare on its own
        // (condensing on every 5th QP, where the linearisation changed; amortised).
        let mut timed = |b: &mut criterion::Bencher, time_prepare: bool| {
            b.iter_custom(|iters| {
                let mut total = Duration::ZERO;
                for i in 0..iters as usize {
                    hot.copy_from(&qps[i % qps.len()]).unwrap();
                    aset.shift();
                    let start = Instant::now();
                    aset.prepare(&hot).unwrap();
                    let prepared = Instant::now();
                    aset.solve_prepared(&hot, &mut sol).unwrap();
                    total += if time_prepare {
                        prepared - start
                    } else {
                        prepared.elapsed()
                    };
                }
                total
            })
        };
        c.bench_function(&format!("scenario_qps/{name}/active-set/solve"), |b| {
            timed(b, false)
        });
        c.bench_function(&format!("scenario_qps/{name}/active-set/prepare"), |b| {
            timed(b, true)
        });
    }
}

criterion_group!(benches, scenarios);
criterion_main!(benches);
