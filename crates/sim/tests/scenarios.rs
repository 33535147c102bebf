//! Scenario files: built-ins parse, errors name the source and key, and a short run of each
//! built-in produces sane metrics.

use sim::scenario::BUILTINS;
use sim::{run_scenario, Scenario};

#[test]
fn builtins_parse_and_bad_files_name_the_key() {
    assert_eq!(Scenario::builtins().len(), BUILTINS.len());
    assert!(Scenario::builtin("tawe-tremor").is_some());
    let base = BUILTINS[0].1;
    let cases = [
        (
            base.replace("duration = 5.0", "duration = -1.0"),
            "`duration`",
        ),
        (
            base.replace("model = \"tawe\"", "model = \"elbow\""),
            "unknown variant `elbow`",
        ),
        (format!("{base}\nbogus = 1\n"), "unknown field `bogus`"),
        (
            format!("{base}\n[mpc]\nmax_iterations = 0\n"),
            "`mpc.max_iterations`",
        ),
        (
            format!("{base}\n[mpc]\nsolver = \"osqp\"\n"),
            "unknown variant `osqp`, expected one of `active-set`, `riccati`, `clarabel`",
        ),
        (
            base.replace("amplitude = 0.1", "amplitude = \"big\""),
            "invalid type",
        ),
        (
            base.replace("pose = [-0.1, 0.3]", "pose = [-0.1, 1.5]"),
            "`reference FE`",
        ),
        (
            base.replace(
                "controllers = [\"passive\", \"pd\", \"mpc\"]",
                "controllers = []",
            ),
            "`controllers`",
        ),
    ];
    for (text, needle) in cases {
        let e = Scenario::from_toml(&text, "my.toml").unwrap_err();
        assert!(
            e.0.contains("my.toml") && e.0.contains(needle),
            "`{}` lacks `{needle}`",
            e.0
        );
    }
}

#[test]
fn every_builtin_runs() {
    for mut s in Scenario::builtins() {
        s.duration = 2.5;
        let r = run_scenario(&s).unwrap();
        assert_eq!(r.runs.len(), s.controllers.len());
        for run in &r.runs {
            assert_eq!(
                run.metrics.torque_limit_violations, 0,
                "{} {}",
                s.name, run.key
            );
            assert!(
                run.metrics
                    .rms_error
                    .iter()
                    .all(|e| e.is_finite() && *e < 0.2),
                "{} {}: {:?}",
                s.name,
                run.key,
                run.metrics.rms_error
            );
            assert!(run.realtime_factor > 0.0);
        }
        if s.name == "tawe-tremor" {
            let red = r.band_reduction("mpc").unwrap();
            assert!(red.iter().all(|f| *f > 0.5), "{red:?}");
        }
    }
}

#[test]
fn the_same_seed_gives_identical_traces_and_metrics() {
    let mut s = Scenario::builtin("tawe-tremor").unwrap();
    s.duration = 2.5;
    let (a, b) = (run_scenario(&s).unwrap(), run_scenario(&s).unwrap());
    for (ra, rb) in a.runs.iter().zip(&b.runs) {
        assert_eq!(ra.key, rb.key);
        assert!(ra.trace == rb.trace, "{}: traces differ", ra.key);
        assert_eq!(ra.metrics.rms_error, rb.metrics.rms_error);
        assert_eq!(ra.metrics.band_power, rb.metrics.band_power);
    }
    s.seed += 1;
    let c = run_scenario(&s).unwrap();
    assert!(
        c.runs[0].trace != a.runs[0].trace,
        "another seed, another tremor"
    );
}

#[test]
fn the_sweep_compares_pd_and_mpc_at_equal_effort() {
    let mut s = Scenario::builtin("tawe-tremor").unwrap();
    s.duration = 3.0;
    let points = sim::sweep::sweep(&s).unwrap();
    assert_eq!(
        points.len(),
        sim::sweep::PD_KP.len() * sim::sweep::PD_KD.len() + 2 * sim::sweep::MPC_SCALES.len()
    );
    let find = |family: &str, label: &str| {
        points
            .iter()
            .find(|p| p.family == family && p.label == label)
            .unwrap()
    };
    let (pd_default, mpc_paper) = (find("pd", "kp=10 kd=0.1"), find("mpc", "q x1"));
    // MPC with the paper's weights beats the default PD on both axes ...
    assert!(
        mpc_paper.reduction_db[0] < pd_default.reduction_db[0]
            && mpc_paper.reduction_db[1] < pd_default.reduction_db[1]
    );
    // ... and suppresses FE much more than RUD (weights 1000 against 200).
    assert!(mpc_paper.reduction_db[1] < mpc_paper.reduction_db[0] - 3.0);
    assert!(points
        .iter()
        .all(|p| p.ac_rms_torque.iter().all(|t| t.is_finite() && *t > 0.0)));
    // The front: the best active point lies at least 10 dB below the best PD point that
    // spends no more torque, on both axes.
    for a in 0..2 {
        let best = points
            .iter()
            .filter(|p| p.family == "mpc_active")
            .min_by(|x, y| x.reduction_db[a].total_cmp(&y.reduction_db[a]))
            .unwrap();
        let pd = sim::sweep::best_within(&points, "pd", a, best.ac_rms_torque[a]).unwrap_or(0.0);
        assert!(
            best.reduction_db[a] <= pd - 10.0,
            "axis {a}: mpc_active {} dB at {} N m, best PD within it {pd} dB",
            best.reduction_db[a],
            best.ac_rms_torque[a]
        );
    }
}

#[test]
fn noisy_quantised_delayed_measurements_keep_the_limits() {
    let text = format!(
        "{}\n[measurement]\nnoise_std = [0.001, 0.001, 0.02, 0.02]\nquantization = 0.0005\ndelay_steps = 2\n",
        BUILTINS[0].1.replace("duration = 5.0", "duration = 2.5")
    );
    let s = Scenario::from_toml(&text, "noisy.toml").unwrap();
    assert_eq!(s.measurement.delay_steps, 2);
    let r = run_scenario(&s).unwrap();
    for run in &r.runs {
        assert_eq!(run.metrics.torque_limit_violations, 0, "{}", run.key);
        assert!(
            run.metrics.max_error.iter().all(|e| *e < 0.3),
            "{}: {:?}",
            run.key,
            run.metrics.max_error
        );
    }
    let ideal = run_scenario(
        &Scenario::from_toml(
            &BUILTINS[0].1.replace("duration = 5.0", "duration = 2.5"),
            "ideal",
        )
        .unwrap(),
    )
    .unwrap();
    assert!(
        ideal.runs[2].trace != r.runs[2].trace,
        "the sensor model must change the run"
    );
    let bad = text.replace("delay_steps = 2", "delay_steps = 500");
    assert!(Scenario::from_toml(&bad, "noisy.toml")
        .unwrap_err()
        .0
        .contains("measurement.delay_steps"));
}

#[test]
fn mpc_keeps_the_wrist_torque_limits_on_tawe_under_strong_tremor() {
    // A 1.5 N m (coefficients; peaks near 7 N m) tremor against the paper's wrist limits (RUD [-9.5, 11], FE [-12, 7] N m): the
    // MPC's wrist torques B(q) u stay inside them (to the linearisation error of B over 5 steps).
    let text = BUILTINS[0]
        .1
        .replace("duration = 5.0", "duration = 2.0")
        .replace("amplitude = 0.1", "amplitude = 1.5")
        .replace(
            "controllers = [\"passive\", \"pd\", \"mpc\"]",
            "controllers = [\"mpc\"]",
        );
    let r = run_scenario(&Scenario::from_toml(&text, "strong.toml").unwrap()).unwrap();
    let run = &r.runs[0];
    let (lo, hi) = ([-9.5, -12.0], [11.0, 7.0]);
    let worst = run
        .trace
        .tau
        .iter()
        .map(|t| {
            (0..2)
                .map(|a| (lo[a] - t[a]).max(t[a] - hi[a]))
                .fold(f64::NEG_INFINITY, f64::max)
        })
        .fold(f64::NEG_INFINITY, f64::max);
    let peak = run.trace.tau.iter().map(|t| t.amax()).fold(0.0, f64::max);
    println!("strong tremor: peak wrist torque {peak:.2} N m, worst excess over the limits {worst:.3} N m");
    assert!(peak > 3.0, "the tremor must load the limits");
    assert!(worst < 0.1, "wrist torque exceeds the limits by {worst}");
    assert_eq!(run.metrics.torque_limit_violations, 0);
}

#[test]
fn tracking_stays_far_inside_the_papers_bound() {
    // The paper claims a tracking error of at most 0.07 rad; with the paper's weights the MPC
    // here stays within a third of it on both tracking built-ins (FE within 2 mrad).
    for name in ["forearm-tracking", "tawe-tracking"] {
        let r = run_scenario(&Scenario::builtin(name).unwrap()).unwrap();
        let mpc = r.runs.iter().find(|r| r.key == "mpc").unwrap();
        println!("{name}: MPC max error {:?} rad", mpc.metrics.max_error);
        assert!(
            mpc.metrics.max_error.iter().all(|e| *e < 0.07 / 3.0),
            "{name}: {:?}",
            mpc.metrics.max_error
        );
        assert!(mpc.metrics.max_error[1] < 0.002);
    }
}

#[test]
fn solver_choice_and_bounded_time_mode_from_a_scenario() {
    let base = Scenario::builtin("tawe-tremor").unwrap();
    let mut runs = Vec::new();
    for (solver, cap) in [
        ("active-set", None),
        ("riccati", None),
        ("riccati", Some(1)),
    ] {
        let mut text = BUILTINS[0].1.replace("duration = 5.0", "duration = 1.5");
        text.push_str(&format!("\n[mpc]\nsolver = \"{solver}\"\n"));
        if let Some(c) = cap {
            text.push_str(&format!("max_iterations = {c}\n"));
        }
        let mut s = Scenario::from_toml(&text, "solver.toml").unwrap();
        s.controllers = vec![sim::scenario::ControllerKind::Mpc];
        assert_eq!(s.name, base.name);
        let r = run_scenario(&s).unwrap();
        let m = r.runs[0].metrics.clone();
        assert_eq!(m.torque_limit_violations, 0, "{solver} {cap:?}");
        runs.push(m);
    }
    // The two solvers give the same closed loop; one interior-point iteration never converges:
    // every step falls back (counted), inside the limits.
    let d = (runs[0].rms_error[1] - runs[1].rms_error[1]).abs();
    assert!(
        d < 1e-6,
        "active set vs riccati rms FE error differ by {d:e}"
    );
    assert_eq!(runs[0].fallbacks, 0);
    assert!(runs[2].fallbacks > 0 && runs[2].fallbacks == runs[2].qp_failures);
}

/// `gram_in_prepare` reaches the MPC's active set and changes where the work is done, not the
/// closed loop: the same trace, sample for sample.
#[test]
fn gram_columns_in_the_prepare_phase_from_a_scenario() {
    let text = BUILTINS[0]
        .1
        .replace("duration = 5.0", "duration = 1.0\nsettle = 0.5");
    let mut runs = Vec::new();
    for eager in [false, true] {
        let mut s = Scenario::from_toml(
            &format!("{text}\n[mpc]\ngram_in_prepare = {eager}\n"),
            "gram.toml",
        )
        .unwrap();
        s.controllers = vec![sim::scenario::ControllerKind::Mpc];
        assert_eq!(sim::mpc_settings(&s).active_set.gram_in_prepare, eager);
        runs.push(run_scenario(&s).unwrap());
    }
    let (lazy, eager) = (&runs[0].runs[0], &runs[1].runs[0]);
    assert!(lazy.trace.u.len() > 100);
    assert_eq!(lazy.trace.u, eager.trace.u);
    assert_eq!(lazy.trace.x, eager.trace.x);
    assert_eq!(lazy.metrics.fallbacks, 0);
}
