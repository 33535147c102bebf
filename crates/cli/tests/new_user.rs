//! What a new user runs into (issue 23's list): settings that would make the metrics
//! meaningless, output folders, bad QP files and arguments. Each is an error naming the thing
//! (or a warning where legitimate), never a silent success; plus the reproducibility options
//! `run --seed/--duration/--set/--show` and what summary.json records.

mod common;

use common::{cli, fail, succeed, temp_path};
use serde_json::{json, Value};
use std::path::PathBuf;

/// `tawe-tremor` with the TOML lines `top` before its tables and `tail` after them, in a
/// file `name`.
fn scenario(name: &str, top: &str, tail: &str) -> PathBuf {
    let text = sim::scenario::BUILTINS[0]
        .1
        .replace("seed = 2026\n", &format!("seed = 2026\n{top}\n"));
    let p = temp_path(name);
    std::fs::write(&p, format!("{text}\n{tail}\n")).unwrap();
    p
}

/// Runs the command, asserts exit code `code` without a panic, returns (stdout, stderr).
fn exit(cmd: &mut assert_cmd::Command, code: i32) -> (String, String) {
    let out = cmd.output().unwrap();
    let (o, e) = (
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    );
    assert_eq!(out.status.code(), Some(code), "stdout {o}\nstderr {e}");
    assert!(!e.contains("panicked"), "{e}");
    (o, e)
}

#[test]
fn meaningless_timing_is_an_error_naming_the_keys_and_odd_timing_a_warning() {
    let f = scenario("short.toml", "", "")
        .to_string_lossy()
        .into_owned();
    let e = fail(cli().args(["run", &f, "--duration", "1.0"]));
    assert!(e.contains("`duration`") && e.contains("`settle`"), "{e}");
    let e = fail(cli().args(["run", &f, "--set", "dt=1e-4"]));
    assert!(
        e.contains("`mpc.horizon`") && e.contains("`dt`") && e.contains("time constant"),
        "{e}"
    );
    // Legitimate but odd: a metric window under one Welch segment.
    let out = temp_path("odd-out");
    let (_, e) = exit(
        cli()
            .args([
                "run",
                &f,
                "--duration",
                "1.5",
                "--set",
                "controllers=[\"passive\"]",
            ])
            .arg("--out")
            .arg(&out),
        0,
    );
    assert!(e.contains("warning:") && e.contains("Welch"), "{e}");
}

#[test]
fn capped_solves_show_their_failures_and_count_every_iteration() {
    let f = scenario(
        "capped.toml",
        "settle = 0.5",
        "[mpc]\nsolver = \"riccati\"\nmax_iterations = 1",
    );
    let out = temp_path("capped-out");
    let (table, _) = exit(
        cli()
            .arg("run")
            .arg(&f)
            .args([
                "--duration",
                "0.7",
                "--set",
                "controllers=[\"mpc\"]",
                "--out",
            ])
            .arg(&out),
        0,
    );
    let s: Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    let mpc = &s["controllers"]["mpc"];
    let (failures, fallbacks) = (mpc["qp_failures"].as_u64(), mpc["fallbacks"].as_u64());
    let failures = failures
        .filter(|f| *f > 0 && Some(*f) == fallbacks)
        .unwrap();
    assert!(
        table.contains("QP fail/fallb") && table.contains(&format!("{failures}/{failures}")),
        "{table}"
    );
    assert!(
        table.contains(&format!("{failures} of 350 QPs failed")),
        "{table}"
    );
    // The cap holds for the whole solve, a warm start's retries included.
    assert_eq!(mpc["qp_iterations"]["max"], 1, "{mpc}");
}

#[test]
fn names_and_output_folders_never_mix_or_escape() {
    let f = scenario("escape.toml", "", "");
    let text = std::fs::read_to_string(&f).unwrap();
    std::fs::write(&f, text.replace("\"tawe-tremor\"", "\"../../escaped\"")).unwrap();
    let e = fail(cli().arg("run").arg(&f));
    assert!(e.contains("`name`") && e.contains("plain file name"), "{e}");

    let f = scenario("fast.toml", "settle = 0.0", "");
    let out = temp_path("rerun-out");
    let fast = ["--duration", "0.05", "--set", "controllers=[\"passive\"]"];
    succeed(cli().arg("run").arg(&f).args(fast).arg("--out").arg(&out));
    std::fs::write(out.join("stale.png"), "old").unwrap();
    let e = fail(cli().arg("run").arg(&f).args(fast).arg("--out").arg(&out));
    assert!(e.contains("--force") && !e.contains("running"), "{e}");
    succeed(
        cli()
            .arg("run")
            .arg(&f)
            .args(fast)
            .arg("--out")
            .arg(&out)
            .arg("--force"),
    );
    assert!(!out.join("stale.png").exists() && out.join("summary.json").exists());
    // A folder holding other files is not replaced even with --force.
    std::fs::write(out.join("notes.txt"), "mine").unwrap();
    let e = fail(
        cli()
            .arg("run")
            .arg(&f)
            .args(fast)
            .arg("--out")
            .arg(&out)
            .arg("--force"),
    );
    assert!(e.contains("notes.txt"), "{e}");
    // --out naming a file, and an existing --dump-qp, are found before simulating.
    let e = fail(cli().arg("run").arg(&f).args(fast).arg("--out").arg(&f));
    assert!(e.contains("is a file") && !e.contains("running"), "{e}");
    let dump = temp_path("rerun-dump");
    std::fs::create_dir_all(&dump).unwrap();
    let e = fail(
        cli()
            .arg("run")
            .arg(&f)
            .args(fast)
            .arg("--out")
            .arg(temp_path("rerun-out2"))
            .arg("--dump-qp")
            .arg(&dump),
    );
    assert!(e.contains("--dump-qp") && e.contains("exists"), "{e}");
    // `sweep` and `paper` share the rule (and fail at once).
    for cmd in ["sweep", "paper"] {
        let e = fail(cli().arg(cmd).arg("--out").arg(&out));
        assert!(e.contains("exists") && e.contains("--force"), "{cmd}: {e}");
    }
}

/// The tremor-band metrics resolve the band at any control rate (Welch segments of 1 s, not
/// of a fixed number of samples): at 10 kHz PD still reduces the band's power.
#[test]
fn band_metrics_hold_at_a_fast_control_rate() {
    let out = temp_path("fast-rate-out");
    succeed(
        cli()
            .args([
                "run",
                "tawe-tremor",
                "--duration",
                "1.3",
                "--set",
                "dt=1e-4",
                "--set",
                "settle=0.2",
            ])
            .args(["--set", "controllers=[\"passive\", \"pd\"]", "--out"])
            .arg(&out),
    );
    let v: Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    let c = &v["controllers"];
    for axis in 0..2 {
        let passive = c["passive"]["tremor_band_power_rad2"][axis]
            .as_f64()
            .unwrap();
        let red = c["pd"]["tremor_band_power_reduction"][axis]
            .as_f64()
            .unwrap();
        assert!(passive > 0.0 && red > 0.1, "axis {axis}: {passive} {red}");
    }
}

#[test]
fn a_recording_shorter_than_the_run_is_an_error() {
    let csv = temp_path("one-second.csv");
    let rows: Vec<String> = (0..=100)
        .map(|k| format!("{}", (k as f64 * 0.3).sin()))
        .collect();
    std::fs::write(&csv, rows.join("\n")).unwrap();
    let f = scenario("short-recording.toml", "", "");
    let text = std::fs::read_to_string(&f).unwrap().replace(
        "[tremor]\nkind = \"parkinsonian\"\namplitude = 0.1",
        &format!(
            "[tremor]\nkind = \"recorded\"\nfile = \"{}\"\nrate_hz = 100.0\nfe_channel = 0\ngain = 0.01",
            csv.display()
        ),
    );
    std::fs::write(&f, text).unwrap();
    let e = fail(cli().arg("run").arg(&f).args(["--duration", "2.0"]));
    assert!(
        e.contains("`tremor.file`") && e.contains("`duration`") && e.contains("1 s"),
        "{e}"
    );
}

#[test]
fn overrides_resolve_show_and_land_in_the_summary() {
    let (shown, _) = exit(
        cli().args([
            "run",
            "tawe-tremor",
            "--show",
            "--seed",
            "7",
            "--set",
            "tremor.amplitude=0.2",
            "--set",
            "mpc.solver=riccati",
        ]),
        0,
    );
    let s = sim::Scenario::from_toml(&shown, "shown").unwrap();
    assert_eq!((s.seed, s.settle, s.mpc.horizon), (7, 1.0, 20));
    assert!(matches!(
        s.tremor,
        sim::scenario::TremorSpec::Parkinsonian { amplitude, .. } if amplitude == 0.2
    ));
    assert!(shown.contains("solver = \"riccati\""), "{shown}");
    // The shown TOML is itself a scenario that shows the same.
    let file = temp_path("shown.toml");
    std::fs::write(&file, &shown).unwrap();
    let (again, _) = exit(cli().arg("run").arg(&file).arg("--show"), 0);
    assert_eq!(again, shown);
    for (set, needle) in [
        ("mpc.horizn=3", "horizn"),
        ("tremor.amplitude=9.0", "tremor.amplitude"),
        ("seed", "KEY=VALUE"),
    ] {
        let e = fail(cli().args(["run", "tawe-tremor", "--show", "--set", set]));
        assert!(e.contains(needle), "{set}: {e}");
    }
    let out = temp_path("summary-out");
    succeed(
        cli()
            .args([
                "run",
                "tawe-tremor",
                "--seed",
                "5",
                "--duration",
                "1.2",
                "--set",
            ])
            .args(["controllers=[\"passive\"]", "--out"])
            .arg(&out),
    );
    let v: Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(v["seed"], 5);
    assert_eq!(v["settle_s"], 1.0);
    assert_eq!(v["version"], env!("CARGO_PKG_VERSION"));
    assert_eq!(v["resolved_scenario"]["duration"], 1.2);
    assert_eq!(v["resolved_scenario"]["controllers"], json!(["passive"]));
}

/// A QP file: one stage, `q_n` the terminal state weight (negative: indefinite).
fn tiny_qp(q_n: f64, extra: Option<(&str, Value)>) -> Value {
    let mut stage = json!({"A": [[1.0]], "B": [[1.0]], "Q": [[1.0]], "R": [[1.0]]});
    if let Some((k, v)) = extra {
        stage[k] = v;
    }
    json!({
        "format": "ocp-qp-json/1", "N": 1, "nx": 1, "nu": 1, "x0": [1.0],
        "stages": [stage], "terminal": {"Q": [[q_n]]}
    })
}

fn qp_file(name: &str, v: &Value) -> PathBuf {
    let p = temp_path(name);
    std::fs::write(&p, v.to_string()).unwrap();
    p
}

#[test]
fn qp_files_too_large_unknown_keys_and_unsolved_qps_are_errors() {
    // Declared sizes beyond the caps fail before any allocation.
    let mut huge = tiny_qp(1.0, None);
    huge["N"] = json!(20_000);
    let e = fail(
        cli()
            .arg("qp")
            .arg("solve")
            .arg(qp_file("huge.json", &huge)),
    );
    assert!(e.contains("`N`") && e.contains("cap"), "{e}");
    // Within the reader's caps, the active set's dense workspace is checked before it is sized.
    let stage = json!({"A": [[1.0]], "B": [[1.0]], "Q": [[1.0]], "R": [[1.0]]});
    let long = json!({
        "format": "ocp-qp-json/1", "N": 10_000, "nx": 1, "nu": 1, "x0": [1.0],
        "stages": vec![stage; 10_000]
    });
    let long = qp_file("long.json", &long);
    let e = fail(cli().arg("qp").arg("solve").arg(&long));
    assert!(e.contains("GB") && e.contains("N = 10000"), "{e}");
    let e = fail(cli().arg("qp").arg("solve").arg(qp_file(
        "unknown.json",
        &tiny_qp(1.0, Some(("ubxx", json!([1.0])))),
    )));
    assert!(
        e.contains("`stages[0].ubxx`") && e.contains("unknown key"),
        "{e}"
    );
    // An indefinite QP: the status is printed and the exit code says it was not solved.
    let bad = qp_file("indefinite.json", &tiny_qp(-5.0, None));
    let (o, e) = exit(cli().arg("qp").arg("solve").arg(&bad), 2);
    let v: Value = serde_json::from_str(&o).unwrap();
    assert_ne!(v["status"], "solved");
    assert!(e.contains("not solved"), "{e}");
    // bench: failed solves are counted apart, not timed, and make the exit code 2.
    let good = qp_file("tiny.json", &tiny_qp(1.0, None));
    let (o, _) = exit(
        cli()
            .args(["qp", "bench", "--repeat", "3", "--solver", "active-set"])
            .arg(&good)
            .arg(&bad),
        2,
    );
    let row = o.lines().find(|l| l.starts_with("active-set")).unwrap();
    let cells: Vec<&str> = row.split_whitespace().collect();
    assert_eq!(&cells[1..3], ["6", "3"], "{o}");
    assert!(
        row.contains(v["status"].as_str().unwrap()) && row.contains(" 3"),
        "{o}"
    );
    let (o, _) = exit(cli().args(["qp", "bench", "--repeat", "2"]).arg(&good), 0);
    assert!(o.contains("not solved"), "{o}");
}

#[test]
fn model_eval_never_prints_non_finite_numbers() {
    let e = fail(cli().args(["model", "eval", "--state", "0,0,1e300,1e300"]));
    assert!(
        e.contains("--state 0,0,1e300,1e300") && e.contains("not finite"),
        "{e}"
    );
    let e = fail(cli().args([
        "model",
        "eval",
        "--state",
        "0,0,0,0",
        "--input",
        "1e308,1e308",
    ]));
    assert!(e.contains("--input"), "{e}");
    let (help, _) = exit(cli().arg("--help"), 0);
    assert!(help.contains("Exit codes"), "{help}");
}
