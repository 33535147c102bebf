//! End-to-end tests of `tremor-mpc run`.

mod common;

use common::{cli, fail, succeed, temp_path};
use serde_json::Value;

#[test]
fn run_writes_trace_and_summary() {
    let out = temp_path("run-tawe-tremor");
    let res = succeed(cli().args(["run", "tawe-tremor", "--out"]).arg(&out));
    let table = String::from_utf8_lossy(&res.stdout);
    assert!(
        table.contains("mpc") && table.contains("passive"),
        "{table}"
    );
    let summary: Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["scenario"], "tawe-tremor");
    for key in ["passive", "pd", "mpc"] {
        let c = &summary["controllers"][key];
        for field in [
            "rms_error_rad",
            "max_error_rad",
            "tremor_band_power_reduction",
            "max_abs_torque_nm",
            "torque_limit_violations",
            "state_limit_violations",
            "qp_failures",
            "solve_time_us",
            "realtime_factor",
        ] {
            assert!(c.get(field).is_some(), "{key}.{field}");
        }
        assert_eq!(c["torque_limit_violations"], 0);
    }
    assert!(
        summary["controllers"]["mpc"]["solve_time_us"]["median"]
            .as_f64()
            .unwrap()
            > 0.0
    );
    let red = summary["controllers"]["mpc"]["tremor_band_power_reduction"][1]
        .as_f64()
        .unwrap();
    assert!(red > 0.9, "FE tremor-band reduction {red}");
    for fig in ["angles", "errors", "torques", "error_psd", "solve_times"] {
        for ext in ["png", "svg"] {
            let p = out.join(format!("{fig}.{ext}"));
            let len = std::fs::metadata(&p).map(|m| m.len()).unwrap_or(0);
            assert!(len > 1000, "{} missing or empty", p.display());
        }
    }
    let svg = std::fs::read_to_string(out.join("error_psd.svg")).unwrap();
    assert!(svg.contains("tremor band 3-6 Hz"));
    let trace = std::fs::read_to_string(out.join("trace.csv")).unwrap();
    assert!(trace.starts_with("controller,t,rud,fe"));
    assert_eq!(trace.lines().count(), 1 + 3 * 2500);
}

#[test]
fn scenario_files_and_bad_names() {
    let file = temp_path("short.toml");
    std::fs::write(
        &file,
        sim::scenario::BUILTINS[2]
            .1
            .replace("duration = 10.0", "duration = 2.0"),
    )
    .unwrap();
    let out = temp_path("run-short");
    succeed(cli().arg("run").arg(&file).arg("--out").arg(&out));
    assert!(out.join("summary.json").exists());
    assert!(fail(cli().args(["run", "no-such-scenario"])).contains("neither a built-in"));
    std::fs::write(&file, "name = \"x\"\nmodel = \"tawe\"\nduration = 2.0\nseed = 1\ncontrollers = [\"pd\"]\nspeed = 3\n").unwrap();
    let err = fail(cli().arg("run").arg(&file));
    assert!(err.contains("short.toml") && err.contains("speed"), "{err}");
}

#[test]
fn dumped_qps_can_be_solved_offline() {
    let file = temp_path("dump.toml");
    std::fs::write(
        &file,
        sim::scenario::BUILTINS[0]
            .1
            .replace("duration = 5.0", "duration = 0.1\nsettle = 0.0"),
    )
    .unwrap();
    let (out, dump) = (temp_path("dump-run"), temp_path("dump-qps"));
    succeed(
        cli()
            .arg("run")
            .arg(&file)
            .arg("--out")
            .arg(&out)
            .arg("--dump-qp")
            .arg(&dump),
    );
    let qp = dump.join("step_000010.json");
    let v = common::json_output([
        std::ffi::OsStr::new("qp"),
        std::ffi::OsStr::new("solve"),
        qp.as_os_str(),
    ]);
    assert_eq!(v["status"], "solved");
    let text = std::fs::read_to_string(&qp).unwrap();
    assert!(text.contains("\"meta\"") && text.contains("\"t\""));
    assert_eq!(std::fs::read_dir(&dump).unwrap().count(), 50);
}

#[test]
fn a_recorded_tremor_drives_a_scenario() {
    let data = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../tremor/tests/data/chfig7.csv");
    let toml = format!(
        "name = \"recorded\"\nmodel = \"forearm\"\nduration = 3.0\nseed = 1\ncontrollers = [\"passive\", \"mpc\"]\n[reference]\nkind = \"hold\"\npose = [0.0, 0.2]\n[tremor]\nkind = \"recorded\"\nfile = \"{}\"\nhas_time = true\nrate_hz = 100.0\nfe_channel = 0\ngain = 0.002\n",
        data.display()
    );
    let file = temp_path("recorded.toml");
    std::fs::write(&file, toml).unwrap();
    let out = temp_path("run-recorded");
    succeed(cli().arg("run").arg(&file).arg("--out").arg(&out));
    let trace = std::fs::read_to_string(out.join("trace.csv")).unwrap();
    let h_fe: Vec<f64> = trace
        .lines()
        .skip(1)
        .take(500)
        .map(|l| l.rsplit(',').next().unwrap().parse().unwrap())
        .collect();
    assert!(
        h_fe.iter().any(|h| h.abs() > 0.01),
        "the recording must drive FE"
    );
    std::fs::write(
        &file,
        std::fs::read_to_string(&file)
            .unwrap()
            .replace(&data.display().to_string(), "missing.csv"),
    )
    .unwrap();
    assert!(fail(cli().arg("run").arg(&file)).contains("tremor.file"));
}
