//! The scenario reader on arbitrary input: never a panic, and every error names its source and
//! the problem (a TOML position or a key); a valid result writes itself back as the same
//! scenario; overrides are read as safely.

use proptest::prelude::*;
use sim::scenario::{Override, BUILTINS};
use sim::Scenario;

/// An error names the source and either a TOML position or a key in backticks.
fn names_the_problem(source: &str, e: &str) -> bool {
    e.starts_with(source) && (e.contains('`') || e.contains("line") || e.contains("TOML"))
}

/// TOML value literals, well and badly typed.
fn literal() -> impl Strategy<Value = String> {
    prop_oneof![
        any::<i64>().prop_map(|v| v.to_string()),
        any::<f64>().prop_map(|v| format!("{v:?}")),
        Just("nan".to_string()),
        Just("-inf".to_string()),
        Just("1e308".to_string()),
        Just("[]".to_string()),
        Just("[1.0, 2.0]".to_string()),
        Just("[1.0, 2.0, 3.0, 4.0]".to_string()),
        Just("\"../x\"".to_string()),
        Just("\"riccati\"".to_string()),
        Just("true".to_string()),
        Just("{ a = 1 }".to_string()),
        "\"[a-z]{0,6}\"",
    ]
}

/// Keys of the format (sections included) and others.
fn key() -> impl Strategy<Value = String> {
    prop_oneof![
        prop::sample::select(vec![
            "name",
            "model",
            "params",
            "duration",
            "dt",
            "substeps",
            "settle",
            "seed",
            "controllers",
            "reference.kind",
            "reference.pose",
            "tremor.kind",
            "tremor.amplitude",
            "tremor.file",
            "voluntary.amplitude",
            "voluntary.band",
            "voluntary.harmonics",
            "plant.mass_scale",
            "pd.kp",
            "pd.kd",
            "mpc.horizon",
            "mpc.linearize_every",
            "mpc.solver",
            "mpc.max_iterations",
            "mpc.q",
            "mpc.r",
            "mpc.x_min",
            "mpc.u_max",
            "active.band",
            "active.mu",
            "active.hold",
            "measurement.noise_std",
            "measurement.delay_steps",
        ])
        .prop_map(str::to_string),
        "[a-z_]{1,8}(\\.[a-z_]{1,8})?",
    ]
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, ..ProptestConfig::default() })]

    #[test]
    fn arbitrary_bytes_are_an_error_never_a_panic(bytes in prop::collection::vec(any::<u8>(), 0..400)) {
        let text = String::from_utf8_lossy(&bytes);
        if let Err(e) = Scenario::from_toml(&text, "bytes.toml") {
            prop_assert!(names_the_problem("bytes.toml", &e.0), "{}", e.0);
        }
    }

    /// A built-in with one line replaced by `key = literal` (or dropped) reads, or fails
    /// naming the problem; what reads writes itself back as the same scenario.
    #[test]
    fn edited_built_ins_read_or_name_the_problem(
        which in 0..BUILTINS.len(),
        line in 0usize..20,
        key in key(),
        value in literal(),
        drop in any::<bool>(),
    ) {
        let mut lines: Vec<String> = BUILTINS[which].1.lines().map(str::to_string).collect();
        let at = line % lines.len();
        let leaf = key.rsplit('.').next().unwrap_or_default().to_string();
        if drop {
            lines.remove(at);
        } else {
            lines[at] = format!("{leaf} = {value}");
        }
        match Scenario::from_toml(&lines.join("\n"), "edited.toml") {
            Ok(s) => {
                let back = Scenario::from_toml(&s.to_toml().unwrap(), "resolved").unwrap();
                prop_assert_eq!(back, s);
            }
            Err(e) => prop_assert!(names_the_problem("edited.toml", &e.0), "{}", e.0),
        }
    }

    /// `--set KEY=VALUE` on a built-in: applied and valid, or an error naming the problem.
    #[test]
    fn arbitrary_overrides_apply_or_name_the_problem(
        which in 0..BUILTINS.len(),
        key in key(),
        value in literal(),
    ) {
        let o = Override::parse(&format!("{key}={value}")).unwrap();
        match Scenario::from_toml_with(BUILTINS[which].1, "built-in", &[o]) {
            Ok(s) => s.validate("again").unwrap(),
            Err(e) => prop_assert!(
                e.0.contains(&key) || names_the_problem("built-in", &e.0),
                "{}",
                e.0
            ),
        }
    }
}
