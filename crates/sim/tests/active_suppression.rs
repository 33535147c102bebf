//! The active controller's targets where a test can hold them: the built-in active-suppression
//! scenarios, a heavier and a lighter hand, and a family of hold poses, tremors and sensors it
//! was not tuned on.

use sim::scenario::{ControllerKind, MeasurementSpec, ReferenceSpec, TremorSpec};
use sim::{run_scenario, Scenario, ScenarioResult};

fn run(mut s: Scenario, controllers: &[ControllerKind]) -> ScenarioResult {
    s.controllers = controllers.to_vec();
    run_scenario(&s).unwrap_or_else(|e| panic!("{}: {e}", s.name))
}

fn reduction(r: &ScenarioResult, key: &str) -> [f64; 2] {
    r.band_reduction(key)
        .unwrap_or_else(|| panic!("{}: no band reduction for {key}", r.name))
}

use ControllerKind::{Mpc, MpcActive, Passive, Pd};

#[test]
fn tawe_tremor_active_cuts_99_percent_more_than_mpc_within_the_limits() {
    let s = Scenario::builtin("tawe-tremor-active").unwrap();
    let r = run(s, &[Passive, Mpc, MpcActive]);
    let (active, mpc) = (reduction(&r, "mpc_active"), reduction(&r, "mpc"));
    println!("mpc_active {active:?}, mpc {mpc:?}");
    for a in 0..2 {
        assert!(active[a] >= 0.99, "axis {a}: {active:?}");
        assert!(active[a] > mpc[a], "axis {a}: {active:?} vs mpc {mpc:?}");
    }
    let m = &r
        .runs
        .iter()
        .find(|r| r.key == "mpc_active")
        .unwrap()
        .metrics;
    assert_eq!(m.state_limit_violations, 0);
    assert_eq!(m.qp_failures, 0);
}

/// The plant's hand 30 % lighter or heavier than the controller's model. The passive hold,
/// built on the nominal model too, cannot hold the lighter hand (it rises out of the model's
/// range within about a second), so the reduction is taken against the nominal passive run.
#[test]
fn a_heavier_or_lighter_hand_still_loses_95_percent() {
    let nominal = run(Scenario::builtin("tawe-tremor-active").unwrap(), &[Passive]);
    let passive = nominal.runs[0].metrics.band_power.unwrap();
    for scale in [0.7, 1.3] {
        let mut s = Scenario::builtin("tawe-tremor-active").unwrap();
        s.plant.mass_scale = scale;
        let r = run(s, &[MpcActive]);
        let m = &r.runs[0].metrics;
        assert!(r.runs[0].trace.ended_early.is_none());
        let band = m.band_power.unwrap();
        let cut = [0, 1].map(|a| 1.0 - band[a] / passive[a]);
        println!("mass x{scale}: {cut:?}");
        assert!(cut.iter().all(|f| *f >= 0.95), "mass x{scale}: {cut:?}");
        assert_eq!(m.state_limit_violations, 0, "mass x{scale}");
    }
}

#[test]
fn voluntary_motion_passes_while_the_tremor_is_cut() {
    let s = Scenario::builtin("tawe-voluntary-tremor").unwrap();
    let r = run(s, &[Passive, Pd, MpcActive]);
    let (cut, ratio) = (
        reduction(&r, "mpc_active"),
        r.voluntary_ratio("mpc_active").unwrap(),
    );
    let pd = r.voluntary_ratio("pd").unwrap();
    println!("mpc_active: cut {cut:?}, voluntary ratio {ratio:?}; pd ratio {pd:?}");
    for a in 0..2 {
        assert!(cut[a] >= 0.95, "axis {a}: cut {cut:?}");
        assert!((0.9..=1.1).contains(&ratio[a]), "axis {a}: ratio {ratio:?}");
        // Holding the pose, PD suppresses the voluntary motion too.
        assert!(pd[a] < 0.5, "axis {a}: pd ratio {pd:?}");
    }
}

/// Other wearers: the voluntary movement and the tremor of other seeds (the built-in's is
/// 2026), with no retuning.
#[test]
fn voluntary_motion_passes_for_other_wearers() {
    for seed in [1, 2, 3] {
        let mut s = Scenario::builtin("tawe-voluntary-tremor").unwrap();
        s.seed = seed;
        let r = run(s, &[Passive, MpcActive]);
        let (cut, ratio) = (
            reduction(&r, "mpc_active"),
            r.voluntary_ratio("mpc_active").unwrap(),
        );
        println!("seed {seed}: cut {cut:?}, voluntary ratio {ratio:?}");
        for a in 0..2 {
            assert!(cut[a] >= 0.95, "seed {seed} axis {a}: cut {cut:?}");
            assert!(
                (0.9..=1.1).contains(&ratio[a]),
                "seed {seed} axis {a}: ratio {ratio:?}"
            );
        }
    }
}

#[test]
fn recorded_tremor_is_cut_by_90_percent() {
    let s = Scenario::builtin("tawe-tremor-recorded").unwrap();
    let r = run(s, &[Passive, MpcActive]);
    let cut = reduction(&r, "mpc_active");
    println!("recorded: {cut:?}");
    assert!(cut.iter().all(|f| *f >= 0.9), "{cut:?}");
}

/// Hold poses across the workspace, Parkinsonian and essential tremor of 0.05-0.15 N m and
/// 0.5 mrad sensor noise, with the default settings: at least 95 % cut, and more than PD.
#[test]
fn the_defaults_generalise_across_poses_tremors_and_noise() {
    let cases = [
        (
            [-0.3, -0.6],
            TremorSpec::Parkinsonian {
                amplitude: 0.05,
                band: None,
            },
            11,
        ),
        (
            [0.2, 0.0],
            TremorSpec::Essential {
                amplitude: 0.1,
                band: None,
            },
            12,
        ),
        (
            [-0.5, 0.3],
            TremorSpec::Parkinsonian {
                amplitude: 0.15,
                band: None,
            },
            13,
        ),
        (
            [0.0, -0.3],
            TremorSpec::Essential {
                amplitude: 0.15,
                band: None,
            },
            14,
        ),
    ];
    for (pose, tremor, seed) in cases {
        let mut s = Scenario::builtin("tawe-tremor-active").unwrap();
        s.reference = ReferenceSpec::Hold { pose };
        s.tremor = tremor.clone();
        s.seed = seed;
        s.measurement = MeasurementSpec {
            noise_std: [5e-4, 5e-4, 0.0, 0.0],
            ..MeasurementSpec::default()
        };
        let r = run(s, &[Passive, Pd, MpcActive]);
        let (active, pd) = (reduction(&r, "mpc_active"), reduction(&r, "pd"));
        println!("{pose:?} {tremor:?}: mpc_active {active:?}, pd {pd:?}");
        for a in 0..2 {
            assert!(
                active[a] >= 0.95,
                "{pose:?} {tremor:?} axis {a}: {active:?}"
            );
            assert!(
                active[a] > pd[a],
                "{pose:?} {tremor:?} axis {a}: {active:?} vs {pd:?}"
            );
        }
    }
}
