//! Fault injection end to end: the built-in `faults` scenario (every fault in one run) is
//! survived by every controller, each fault is counted and reported in summary.json, and a
//! bad sample never stops a scenario (it used to abort the whole run).

use sim::{run_scenario, Scenario};

#[test]
fn the_faults_builtin_is_survived_and_every_fault_counted() {
    let s = Scenario::builtin("faults").unwrap();
    let r = run_scenario(&s).unwrap();
    let lim = s.mpc.limits();
    for run in &r.runs {
        let (tr, m) = (&run.trace, &run.metrics);
        assert_eq!(tr.ended_early, None, "{}", run.key);
        assert_eq!(m.torque_limit_violations, 0, "{}", run.key);
        assert!(tr.u.iter().all(|u| u.iter().all(|v| v.is_finite())));
        let f = tr.faults;
        println!("{}: {f:?}", run.key);
        assert_eq!(tr.injected.len(), 6, "{}", run.key);
        // 5 NaN and 3 infinite samples, the 25-step dropout (10 on the prediction, 15 held),
        // the 2-step spike, the start past the rate limit.
        assert_eq!((f.non_finite, f.stale, f.spikes), (8, 25, 2), "{}", run.key);
        assert_eq!((f.predicted_steps, f.hold_steps), (20, 15), "{}", run.key);
        assert!(f.outside_limits >= 1, "{}", run.key);
        let mpc = run.key.starts_with("mpc");
        assert_eq!(f.linearization_failed > 0, mpc, "{}", run.key);
        assert_eq!(f.qp_iteration_limit > 0, mpc, "{}", run.key);
        assert_eq!(m.qp_failures, f.qp_iteration_limit + f.qp_failed);
        if run.key != "passive" {
            // Recovered: inside the limits and near the pose over the last second.
            let tail = tr.t.iter().position(|t| *t >= 4.0).unwrap();
            for x in &tr.x[tail..] {
                assert!((0..4).all(|i| x[i] >= lim.x_min[i] && x[i] <= lim.x_max[i]));
                assert!(
                    (x[0] + 0.1).abs() < 0.1 && (x[1] - 0.3).abs() < 0.1,
                    "{x:?}"
                );
            }
        }
    }
    let summary = sim::summary(&s, &r);
    let f = &summary["controllers"]["mpc"]["faults"];
    assert_eq!(f["non_finite"], 8);
    assert_eq!(f["hold_steps"], 15);
    assert_eq!(f["injected"].as_array().unwrap().len(), 6);
    assert_eq!(f["injected"][0]["kind"], "qp-iteration-cap");
}

#[test]
fn a_nan_sample_no_longer_aborts_a_scenario() {
    let text = sim::scenario::BUILTINS[0]
        .1
        .replace("duration = 5.0", "duration = 1.5")
        + "[[faults.events]]\nkind = \"nan\"\nt = 0.5\nsteps = 3\nstate = 0\n";
    let s = Scenario::from_toml(&text, "test").unwrap();
    let r = run_scenario(&s).unwrap();
    for run in &r.runs {
        assert_eq!(run.trace.faults.non_finite, 3, "{}", run.key);
        assert_eq!(run.trace.t.len(), 750);
        assert_eq!(run.metrics.torque_limit_violations, 0);
    }
}
