//! Benchmark `ocp_qp`: RiccatiIpm and the clarabel crate on two closed-loop sequences of the
//! paper's QP (tracking, saturating; 1000 QPs each, fixed seed), at 1e-6 accuracy, and the
//! growth of the Riccati solve time with the horizon.
//!
//! Besides criterion's statistics it prints, per solver and sequence, the median / p90 / p99 /
//! max of the individual solve times (Riccati: wall clock around `solve`; Clarabel: its
//! internal timer, setup excluded) and the median iteration count.
#![allow(missing_docs)] // criterion_group! generates an undocumented function

#[path = "../tests/common/paper.rs"]
mod paper;
#[path = "../tests/common/sequence.rs"]
mod sequence;

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use ocp_qp::clarabel_backend::ClarabelBackend;
use ocp_qp::{
    ActiveSetSettings, ActiveSetSolver, IpmSettings, OcpQp, OcpQpSol, RiccatiIpm, SolveStatus,
};
use sequence::{closed_loop, Kind};
use std::time::Instant;

fn percentiles(mut v: Vec<f64>) -> [f64; 4] {
    v.sort_by(f64::total_cmp);
    let at = |p: f64| v[((v.len() - 1) as f64 * p).round() as usize];
    [at(0.5), at(0.9), at(0.99), v[v.len() - 1]]
}

/// Solves every QP once with each solver and prints the per-solve statistics.
fn report(name: &str, qps: &[OcpQp]) {
    let mut ipm = RiccatiIpm::new(&qps[0].dims, IpmSettings::realtime()).unwrap();
    let mut sol = OcpQpSol::new(&qps[0].dims);
    let (mut t_r, mut it_r, mut t_c, mut it_c) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    let clarabel = ClarabelBackend {
        tolerance: 1e-6,
        ..Default::default()
    };
    for qp in qps {
        let start = Instant::now();
        let info = ipm.solve(qp, &mut sol).unwrap();
        t_r.push(start.elapsed().as_secs_f64() * 1e6);
        it_r.push(info.iterations as f64);
        assert_eq!(info.status, SolveStatus::Solved, "{name}: {info:?}");
        let (_, ci) = clarabel.solve(qp).unwrap();
        t_c.push(ci.solve_time_us);
        it_c.push(ci.iterations as f64);
    }
    // Warm-started from the previous QP's solution and multipliers (the primal is not shifted).
    let mut warm = RiccatiIpm::new(
        &qps[0].dims,
        IpmSettings {
            warm_start: true,
            ..IpmSettings::realtime()
        },
    )
    .unwrap();
    let mut wsol = OcpQpSol::new(&qps[0].dims);
    let (mut t_w, mut it_w) = (Vec::new(), Vec::new());
    for qp in qps {
        let start = Instant::now();
        let info = warm.solve(qp, &mut wsol).unwrap();
        t_w.push(start.elapsed().as_secs_f64() * 1e6);
        it_w.push(info.iterations as f64);
        assert_eq!(info.status, SolveStatus::Solved, "{name} (warm): {info:?}");
    }
    let w = percentiles(t_w);
    eprintln!(
        "{name}: riccati warm-started median {:.1} p90 {:.1} p99 {:.1} max {:.1} us ({} it)",
        w[0],
        w[1],
        w[2],
        w[3],
        percentiles(it_w)[0]
    );
    // The active-set solver as an MPC runs it: the working set shifted one stage between
    // solves (the matrices never change here, so it condenses once, before the first solve).
    let mut aset = ActiveSetSolver::new(&qps[0].dims, ActiveSetSettings::default()).unwrap();
    let start = Instant::now();
    aset.prepare(&qps[0]).unwrap();
    let t_prep = start.elapsed().as_secs_f64() * 1e6;
    let mut asol = OcpQpSol::new(&qps[0].dims);
    let (mut t_a, mut it_a, mut act) = (Vec::new(), Vec::new(), Vec::new());
    for qp in qps {
        aset.shift();
        let start = Instant::now();
        let info = aset.solve(qp, &mut asol).unwrap();
        t_a.push(start.elapsed().as_secs_f64() * 1e6);
        it_a.push(info.iterations as f64);
        act.push(aset.active_rows() as f64);
        assert_eq!(
            info.status,
            SolveStatus::Solved,
            "{name} (active set): {info:?}"
        );
    }
    let a = percentiles(t_a);
    let ia = percentiles(it_a);
    eprintln!(
        "{name}: active-set median {:.2} p90 {:.2} p99 {:.2} max {:.2} us (iterations median {} p99 {} max {}; active rows median {} max {}) | prepare {:.1} us",
        a[0], a[1], a[2], a[3], ia[0], ia[2], ia[3], percentiles(act.clone())[0], percentiles(act)[3], t_prep
    );
    let (r, c) = (percentiles(t_r), percentiles(t_c));
    eprintln!(
        "{name}: ratio of medians clarabel / active-set {:.0}x, riccati / active-set {:.0}x",
        c[0] / a[0],
        r[0] / a[0]
    );
    eprintln!(
        "{name}: riccati median {:.1} p90 {:.1} p99 {:.1} max {:.1} us ({} it) | clarabel median {:.1} p90 {:.1} p99 {:.1} max {:.1} us ({} it) | ratio of medians {:.1}x",
        r[0], r[1], r[2], r[3], percentiles(it_r)[0], c[0], c[1], c[2], c[3], percentiles(it_c)[0], c[0] / r[0]
    );
}

fn sequences(c: &mut Criterion) {
    let mut group = c.benchmark_group("ocp_qp");
    for (name, kind) in [
        ("tracking", Kind::Tracking),
        ("saturating", Kind::Saturating),
    ] {
        let qps = closed_loop(kind, 20, 1000, 2026);
        report(name, &qps);
        let mut ipm = RiccatiIpm::new(&qps[0].dims, IpmSettings::realtime()).unwrap();
        let mut sol = OcpQpSol::new(&qps[0].dims);
        let mut k = 0;
        group.bench_function(BenchmarkId::new("riccati", name), |b| {
            b.iter(|| {
                k = (k + 1) % qps.len();
                ipm.solve(&qps[k], &mut sol).unwrap()
            })
        });
        let clarabel = ClarabelBackend {
            tolerance: 1e-6,
            ..Default::default()
        };
        group.sample_size(20);
        group.bench_function(BenchmarkId::new("clarabel", name), |b| {
            b.iter(|| {
                k = (k + 1) % qps.len();
                clarabel.solve(&qps[k]).unwrap()
            })
        });
        group.sample_size(100);
    }
    group.finish();
}

fn horizon(c: &mut Criterion) {
    let mut group = c.benchmark_group("ocp_qp_horizon");
    for n in [10, 20, 40, 80, 160] {
        let qps = closed_loop(Kind::Tracking, n, 50, 7);
        let mut ipm = RiccatiIpm::new(&qps[0].dims, IpmSettings::realtime()).unwrap();
        let mut sol = OcpQpSol::new(&qps[0].dims);
        let mut k = 0;
        group.bench_function(BenchmarkId::new("riccati", n), |b| {
            b.iter(|| {
                k = (k + 1) % qps.len();
                ipm.solve(&qps[k], &mut sol).unwrap()
            })
        });
    }
    group.finish();
}

criterion_group!(benches, sequences, horizon);
criterion_main!(benches);
