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
