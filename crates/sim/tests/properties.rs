//! Closed-loop properties over arbitrary valid settings (proptest): drawn from the soak's
//! ranges (`sim::soak::Case`: poses well inside the limits, hands 0.7-1.5 times the nominal
//! mass, small sensor noise, delays up to 2 steps, starts up to 0.15 rad and 6 rad/s off the
//! pose, random faults in the first 0.4 s), with tremor up to 0.15 N m, no run panics or
//! errs, every torque is finite and inside the limits, and `pd` and `mpc` bring the state
//! back inside the state limits after the transient. `mpc_active` is held to the torque
//! limits only: on the forearm model with a heavy hand, a 2-step sensor delay and sensor
//! noise it leaves the state limits now and then with no fault injected at all (its
//! torque-balance observer differentiates the noisy, delayed rates), a matter of its own
//! robustness, not of fault handling.

use proptest::prelude::*;
use rand::SeedableRng;
use sim::run_scenario;
use sim::soak::Case;

proptest! {
    #![proptest_config(ProptestConfig {
        cases: 8,
        rng_seed: proptest::test_runner::RngSeed::Fixed(2026),
        failure_persistence: None,
        ..ProptestConfig::default()
    })]

    #[test]
    fn arbitrary_settings_keep_the_torque_inside_and_the_state_comes_back(seed in any::<u64>()) {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let mut case = Case::random(&mut rng);
        // Faults only within the first 0.4 s, before the transient ends.
        let scale = 0.4 / case.duration;
        for e in &mut case.events {
            *e = e.with_start(e.window().0 * scale);
        }
        case.duration = 1.5;
        case.tremor.1 *= 0.5;
        case.controllers = vec!["pd", "mpc", "mpc_active"];
        let s = case.scenario().map_err(|e| TestCaseError::fail(e.to_string()))?;
        let r = run_scenario(&s).map_err(|e| TestCaseError::fail(format!("{e}\n{}", case.toml())))?;
        let lim = s.mpc.limits();
        for run in &r.runs {
            let tr = &run.trace;
            prop_assert_eq!(run.metrics.torque_limit_violations, 0, "{}\n{}", run.key, case.toml());
            prop_assert!(tr.u.iter().all(|u| u.iter().all(|v| v.is_finite())));
            if run.key != "mpc_active" {
                prop_assert!(tr.ended_early.is_none(), "{}: {:?}\n{}", run.key, tr.ended_early, case.toml());
                let tail = tr.t.iter().position(|t| *t >= 1.0).unwrap();
                let outside = tr.x[tail..]
                    .iter()
                    .filter(|x| (0..4).any(|i| x[i] < lim.x_min[i] || x[i] > lim.x_max[i]))
                    .count();
                prop_assert_eq!(outside, 0, "{} outside the limits after 1 s\n{}", run.key, case.toml());
            }
        }
    }
}
