//! `tremor-mpc run SCENARIO`: simulate a scenario's controllers and write `trace.csv`,
//! `summary.json` and a printed table.

use anyhow::{bail, Context, Result};
use clap::Args;
use serde_json::{json, Map, Value};
use sim::{run_scenario, Scenario, ScenarioResult};
use std::fmt::Write as _;
use std::io::Write as _;
use std::path::{Path, PathBuf};

/// Arguments of `run`.
#[derive(Debug, Args)]
pub struct RunArgs {
    /// A built-in scenario name (see --list) or a TOML file.
    #[arg(required_unless_present = "list")]
    scenario: Option<String>,
    /// Output folder (default results/NAME).
    #[arg(long)]
    out: Option<PathBuf>,
    /// List the built-in scenarios.
    #[arg(long)]
    list: bool,
}

fn load(arg: &str) -> Result<Scenario> {
    if let Some(s) = Scenario::builtin(arg) {
        return Ok(s);
    }
    let path = Path::new(arg);
    if !path.exists() {
        let names: Vec<String> = Scenario::builtins().into_iter().map(|s| s.name).collect();
        bail!(
            "`{arg}` is neither a built-in scenario ({}) nor a file",
            names.join(", ")
        );
    }
    let text =
        std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    Ok(Scenario::from_toml(&text, &path.display().to_string())?)
}

fn pair(v: [f64; 2]) -> Value {
    json!([v[0], v[1]])
}

/// The `summary.json` of a result.
pub fn summary(result: &ScenarioResult) -> Value {
    let mut controllers = Map::new();
    for run in &result.runs {
        let m = &run.metrics;
        let solve = m.solve_time_us.map_or(
            Value::Null,
            |p| json!({"median": p.median, "p99": p.p99, "max": p.max}),
        );
        controllers.insert(
            run.key.to_string(),
            json!({
                "rms_error_rad": pair(m.rms_error),
                "max_error_rad": pair(m.max_error),
                "tremor_band_power_rad2": m.band_power.map_or(Value::Null, pair),
                "tremor_band_power_reduction": result.band_reduction(run.key).map_or(Value::Null, pair),
                "rms_torque_nm": pair(m.rms_torque),
                "max_abs_torque_nm": pair(m.max_abs_torque),
                "torque_limit_violations": m.torque_limit_violations,
                "state_limit_violations": m.state_limit_violations,
                "worst_state_violation": m.worst_state_violation,
                "qp_failures": m.qp_failures,
                "solve_time_us": solve,
                "realtime_factor": run.realtime_factor,
            }),
        );
    }
    json!({"scenario": result.name, "controllers": controllers})
}

fn write_trace(path: &Path, result: &ScenarioResult) -> Result<()> {
    let file =
        std::fs::File::create(path).with_context(|| format!("creating {}", path.display()))?;
    let mut w = std::io::BufWriter::new(file);
    writeln!(w, "controller,t,rud,fe,drud,dfe,rud_ref,fe_ref,drud_ref,dfe_ref,u1,u2,tau_rud,tau_fe,h_rud,h_fe")?;
    for run in &result.runs {
        let tr = &run.trace;
        for k in 0..tr.t.len() {
            let (x, r, u, tau, h) = (&tr.x[k], &tr.x_ref[k], &tr.u[k], &tr.tau[k], &tr.h[k]);
            writeln!(
                w,
                "{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}",
                run.key,
                tr.t[k],
                x[0],
                x[1],
                x[2],
                x[3],
                r[0],
                r[1],
                r[2],
                r[3],
                u[0],
                u[1],
                tau[0],
                tau[1],
                h[0],
                h[1]
            )?;
        }
    }
    Ok(w.flush()?)
}

fn table(result: &ScenarioResult) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "scenario {}", result.name);
    let _ = writeln!(
        s,
        "{:<8} {:>17} {:>17} {:>17} {:>15} {:>12} {:>8}",
        "ctrl",
        "rms err RUD/FE",
        "max err RUD/FE",
        "band red. RUD/FE",
        "max |u| (N m)",
        "solve med us",
        "RT x"
    );
    for run in &result.runs {
        let m = &run.metrics;
        let red = result.band_reduction(run.key).map_or("-".to_string(), |r| {
            format!("{:.1}%/{:.1}%", 100.0 * r[0], 100.0 * r[1])
        });
        let solve = m
            .solve_time_us
            .map_or("-".to_string(), |p| format!("{:.1}", p.median));
        let _ = writeln!(
            s,
            "{:<8} {:>17} {:>17} {:>17} {:>15} {:>12} {:>8.1}",
            run.key,
            format!("{:.4}/{:.4}", m.rms_error[0], m.rms_error[1]),
            format!("{:.4}/{:.4}", m.max_error[0], m.max_error[1]),
            red,
            format!("{:.2}/{:.2}", m.max_abs_torque[0], m.max_abs_torque[1]),
            solve,
            run.realtime_factor
        );
    }
    s
}

/// Runs `run`.
pub fn run(a: RunArgs) -> Result<()> {
    if a.list {
        for s in Scenario::builtins() {
            println!(
                "{:<18} model {:?}, {} s, controllers {:?}",
                s.name, s.model, s.duration, s.controllers
            );
        }
        return Ok(());
    }
    let scenario = load(a.scenario.as_deref().unwrap_or_default())?;
    let out = a
        .out
        .unwrap_or_else(|| PathBuf::from("results").join(&scenario.name));
    std::fs::create_dir_all(&out).with_context(|| format!("creating {}", out.display()))?;
    eprintln!(
        "running `{}` ({} controllers, {} s simulated each)...",
        scenario.name,
        scenario.controllers.len(),
        scenario.duration
    );
    let result =
        run_scenario(&scenario).with_context(|| format!("running scenario `{}`", scenario.name))?;
    write_trace(&out.join("trace.csv"), &result)?;
    let summary_path = out.join("summary.json");
    std::fs::write(
        &summary_path,
        serde_json::to_string_pretty(&summary(&result))?,
    )
    .with_context(|| format!("writing {}", summary_path.display()))?;
    let figures = crate::plots::write_all(&out, &result, scenario.tremor_band())?;
    print!("{}", table(&result));
    eprintln!(
        "wrote {}: trace.csv, summary.json and {} (PNG + SVG)",
        out.display(),
        figures.join(", ")
    );
    Ok(())
}
