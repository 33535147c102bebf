//! Passive, PD + gravity feed-forward and MPC on the forearm and TAWE models under a
//! Parkinsonian tremor torque (the paper's section 4.2 setting, stationary exoskeleton).

use exo_models::{ForearmModel, TaweModel, TaweParams};
use mpc::{Limits, MpcSettings};
use multibody::Plant;
use sim::{
    metrics, simulate, Controller, Hold, MetricSettings, Metrics, MpcController, PdGravity,
    RunSettings,
};
use tremor::{HarmonicSum, TremorPreset};

fn evaluate<P: Plant + Clone>(
    plant: &P,
    controller: &mut dyn Controller,
    run: &RunSettings,
) -> Metrics {
    let tremor = HarmonicSum::tremor(TremorPreset::Parkinsonian, 0.1, 2026);
    let reference = Hold([-0.1, 0.3]);
    let trace = simulate(plant, controller, &reference, &tremor, run).unwrap();
    metrics(
        &trace,
        controller.qp_stats(),
        &Limits::paper(),
        &MetricSettings::default(),
    )
}

fn compare<P: Plant + Clone>(plant: P) -> [Metrics; 3] {
    let run = RunSettings {
        duration: 3.0,
        ..RunSettings::default()
    };
    let steps = (run.duration / run.dt) as usize;
    let passive = evaluate(
        &plant,
        &mut PdGravity::passive(plant.clone(), Limits::paper()),
        &run,
    );
    let pd = evaluate(
        &plant,
        &mut PdGravity::new(plant.clone(), Limits::paper()),
        &run,
    );
    let mpc = evaluate(
        &plant,
        &mut MpcController::new(plant.clone(), MpcSettings::default(), steps).unwrap(),
        &run,
    );
    for (name, m) in [("passive", &passive), ("pd", &pd), ("mpc", &mpc)] {
        println!(
            "{}/{name}: rms error {:.4?} rad, band power {:?}, max torque {:.2?} N m, qp failures {}, solve {:?}",
            plant.name(),
            m.rms_error,
            m.band_power.unwrap(),
            m.max_abs_torque,
            m.qp_failures,
            m.solve_time_us
        );
        assert_eq!(m.torque_limit_violations, 0, "{name}");
    }
    [passive, pd, mpc]
}

/// `fraction`: the largest tremor-band error power the MPC may leave, relative to passive.
fn check(results: &[Metrics; 3], fraction: f64) {
    let [passive, pd, mpc] = results;
    for a in 0..2 {
        let (p, d, m) = (
            passive.band_power.unwrap()[a],
            pd.band_power.unwrap()[a],
            mpc.band_power.unwrap()[a],
        );
        // Tremor-band power of the error: MPC removes most of it, and more than PD does.
        assert!(
            m < fraction * p,
            "axis {a}: MPC band power {m:e} vs passive {p:e}"
        );
        assert!(m < d, "axis {a}: MPC {m:e} not below PD {d:e}");
        assert!(mpc.rms_error[a] < 0.02 && mpc.rms_error[a] < pd.rms_error[a]);
    }
    assert_eq!(mpc.qp_failures, 0);
    assert!(mpc.solve_time_us.is_some());
}

#[test]
fn forearm_mpc_suppresses_tremor_better_than_pd() {
    check(
        &compare(ForearmModel::new(&TaweParams::simulation()).unwrap()),
        0.1,
    );
}

#[test]
fn tawe_mpc_suppresses_tremor_better_than_pd() {
    // On TAWE the RUD axis (weight 200, coupled through the linkage) keeps ~30 %.
    check(
        &compare(TaweModel::new(&TaweParams::simulation()).unwrap()),
        0.4,
    );
}
