//! `tremor-mpc run SCENARIO`: simulate a scenario's controllers and write `trace.csv`,
//! `summary.json` and a printed table.

use crate::out_dir::{distinct, OutDir};
use anyhow::{Context, Result};
use clap::Args;
use serde_json::json;
use sim::scenario::Override;
use sim::sweep::{sweep, SweepPoint};
use sim::{run_scenario_with_progress, Scenario, ScenarioResult};
use std::fmt::Write as _;
use std::io::Write as _;
use std::path::{Path, PathBuf};

/// Arguments of `run`.
#[derive(Debug, Args)]
pub struct RunArgs {
    /// A built-in scenario name (see --list) or a TOML file.
    #[arg(required_unless_present = "list")]
    scenario: Option<String>,
    /// Output folder (default results/NAME). An existing folder is refused unless --force.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Replace existing output folders (--out, --dump-qp) whole: they are removed and written
    /// anew, and only if they hold nothing but tremor-mpc's outputs (.csv, .json, .png, .svg,
    /// .md files). Without it an existing folder is an error, found before simulating.
    #[arg(long)]
    force: bool,
    /// List the built-in scenarios.
    #[arg(long)]
    list: bool,
    /// Write every QP the MPC solves to this folder (ocp-qp-json/1, `step_NNNNNN.json`, the
    /// time in `meta`), to re-solve offline with `tremor-mpc qp solve`.
    #[arg(long)]
    dump_qp: Option<PathBuf>,
    #[command(flatten)]
    overrides: OverrideArgs,
    /// Print the scenario as TOML with every default filled in and the overrides applied
    /// (what would run), and exit.
    #[arg(long)]
    show: bool,
}

/// Overrides of a scenario's keys, checked as the file's are.
#[derive(Debug, Args)]
pub struct OverrideArgs {
    /// Override a scenario key: a dotted path of the file format and a TOML value, e.g.
    /// `--set tremor.amplitude=0.2 --set mpc.solver=riccati --set mpc.q=[1,2,3,4]` (a bare
    /// word is a string). Repeatable; applied in order, before --seed and --duration.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    set: Vec<String>,
    /// Override the scenario's seed (`seed`), 0..=2^63-1.
    #[arg(long)]
    seed: Option<u64>,
    /// Override the simulated duration (`duration`, s).
    #[arg(long, allow_hyphen_values = true)]
    duration: Option<f64>,
}

impl OverrideArgs {
    /// The overrides in the order they apply.
    fn list(&self) -> Result<Vec<Override>> {
        let mut out = self
            .set
            .iter()
            .map(|s| Override::parse(s))
            .collect::<Result<Vec<_>, _>>()?;
        if let Some(seed) = self.seed {
            out.push(Override::seed(seed)?);
        }
        out.extend(self.duration.map(Override::duration));
        Ok(out)
    }
}

fn load(arg: &str, overrides: &OverrideArgs) -> Result<Scenario> {
    let scenario = Scenario::load_with(arg, &overrides.list()?)?;
    for w in scenario.warnings() {
        eprintln!("warning: `{arg}`: {w}");
    }
    Ok(scenario)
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
        "{:<15} {:>17} {:>17} {:>17} {:>15} {:>12} {:>13} {:>8}",
        "ctrl",
        "rms err RUD/FE",
        "max err RUD/FE",
        "band red. RUD/FE",
        "max |u| (N m)",
        "solve med us",
        "QP fail/fallb",
        "RT x"
    );
    for run in &result.runs {
        if let Some((t, why)) = &run.trace.ended_early {
            let _ = writeln!(s, "{:<15} ended at t = {t:.3} s: {why}", run.key);
        }
        let m = &run.metrics;
        let red = result
            .band_reduction(&run.key)
            .map_or("-".to_string(), |r| {
                format!("{:.1}%/{:.1}%", 100.0 * r[0], 100.0 * r[1])
            });
        let solve = m
            .solve_time_us
            .map_or("-".to_string(), |p| format!("{:.1}", p.median));
        let failures = m.solve_time_us.map_or("-".to_string(), |_| {
            format!("{}/{}", m.qp_failures, m.fallbacks)
        });
        let _ = writeln!(
            s,
            "{:<15} {:>17} {:>17} {:>17} {:>15} {:>12} {:>13} {:>8.1}",
            run.key,
            format!("{:.4}/{:.4}", m.rms_error[0], m.rms_error[1]),
            format!("{:.4}/{:.4}", m.max_error[0], m.max_error[1]),
            red,
            format!("{:.2}/{:.2}", m.max_abs_torque[0], m.max_abs_torque[1]),
            solve,
            failures,
            run.realtime_factor
        );
        if m.fallbacks > 0 {
            let _ = writeln!(
                s,
                "{:<15} {} of {} QPs failed; the fallback torque ran {} steps",
                "",
                m.qp_failures,
                run.solve_times_us.len(),
                m.fallbacks
            );
        }
        if let Some(line) = sim::faults::describe(&run.trace) {
            let _ = writeln!(s, "{:<15} {line}", "");
        }
    }
    s
}

/// Writes `trace.csv`, `summary.json` and the figures of `result` into `out`; returns the
/// figure names.
pub(crate) fn write_result(
    out: &Path,
    scenario: &Scenario,
    result: &ScenarioResult,
) -> Result<Vec<String>> {
    std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
    write_trace(&out.join("trace.csv"), result)?;
    let summary_path = out.join("summary.json");
    std::fs::write(
        &summary_path,
        serde_json::to_string_pretty(&sim::summary(scenario, result))?,
    )
    .with_context(|| format!("writing {}", summary_path.display()))?;
    crate::plots::write_all(out, result, scenario.tremor_band())
}

fn dump_qps(dir: &OutDir, scenario: &Scenario, result: &ScenarioResult) -> Result<()> {
    let dir = dir.create()?;
    let mut n = 0;
    for run in &result.runs {
        for (k, (t, qp)) in run.qps.iter().enumerate() {
            let meta = json!({"t": t, "step": k, "scenario": scenario.name, "controller": run.key});
            let path = dir.join(format!("step_{k:06}.json"));
            std::fs::write(&path, ocp_qp::json::to_value(qp, Some(meta)).to_string())
                .with_context(|| format!("writing {}", path.display()))?;
            n += 1;
        }
    }
    eprintln!("wrote {n} QPs to {}", dir.display());
    Ok(())
}

/// Runs `f` with a progress bar of `len` steps on a terminal (nothing otherwise); `f` gets the
/// callback to report each finished step.
fn with_progress<T>(len: u64, f: impl FnOnce(&(dyn Fn(&str) + Sync)) -> T) -> T {
    use std::io::IsTerminal;
    if std::io::stderr().is_terminal() {
        let bar = indicatif::ProgressBar::new(len);
        let tick = |key: &str| {
            bar.set_message(key.to_string());
            bar.inc(1);
        };
        let out = f(&tick);
        bar.finish_and_clear();
        out
    } else {
        f(&|_| {})
    }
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
    let mut scenario = load(a.scenario.as_deref().unwrap_or_default(), &a.overrides)?;
    if a.show {
        print!("{}", scenario.to_toml()?);
        return Ok(());
    }
    scenario.record_qps = a.dump_qp.is_some();
    let out = a
        .out
        .unwrap_or_else(|| PathBuf::from("results").join(&scenario.name));
    let out = OutDir::check(&out, a.force, "--out")?;
    let dump = match &a.dump_qp {
        Some(d) => {
            let dump = OutDir::check(d, a.force, "--dump-qp")?;
            distinct(&out, &dump, ("--out", "--dump-qp"))?;
            Some(dump)
        }
        None => None,
    };
    eprintln!(
        "running `{}` ({} controllers, {} s simulated each)...",
        scenario.name,
        scenario.controllers.len(),
        scenario.duration
    );
    let result = with_progress(scenario.controllers.len() as u64, |done| {
        run_scenario_with_progress(&scenario, done)
    })
    .with_context(|| format!("running scenario `{}`", scenario.name))?;
    let figures = write_result(out.create()?, &scenario, &result)?;
    if let Some(dir) = &dump {
        dump_qps(dir, &scenario, &result)?;
    }
    print!("{}", table(&result));
    eprintln!(
        "wrote {}: trace.csv, summary.json and {} (PNG + SVG)",
        out.path().display(),
        figures.join(", ")
    );
    Ok(())
}

/// Arguments of `sweep`.
#[derive(Debug, Args)]
pub struct SweepArgs {
    /// A built-in scenario name or a TOML file (its tremor and reference are used).
    #[arg(default_value = "tawe-tremor")]
    scenario: String,
    /// Output folder (default results/NAME-sweep). An existing folder is refused unless
    /// --force.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Replace an existing output folder whole (only if it holds nothing but tremor-mpc's
    /// outputs: .csv, .json, .png, .svg, .md files).
    #[arg(long)]
    force: bool,
    #[command(flatten)]
    overrides: OverrideArgs,
}

pub(crate) fn write_sweep(out: &Path, scenario: &Scenario) -> Result<Vec<SweepPoint>> {
    std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
    let points = sweep(scenario).with_context(|| format!("sweeping `{}`", scenario.name))?;
    let mut csv = String::from(
        "family,label,ac_rms_torque_rud_nm,ac_rms_torque_fe_nm,reduction_rud_db,reduction_fe_db\n",
    );
    for p in &points {
        let _ = writeln!(
            csv,
            "{},{},{},{},{},{}",
            p.family,
            p.label,
            p.ac_rms_torque[0],
            p.ac_rms_torque[1],
            p.reduction_db[0],
            p.reduction_db[1]
        );
    }
    std::fs::write(out.join("sweep.csv"), csv)
        .with_context(|| format!("writing {}", out.join("sweep.csv").display()))?;
    crate::plots::write_sweep(out, &scenario.name, &points)?;
    Ok(points)
}

pub(crate) fn sweep_table(points: &[SweepPoint]) -> String {
    let mut s = format!(
        "{:<10} {:<16} {:>18} {:>20}\n",
        "family", "parameters", "AC-RMS tau RUD/FE", "band dB RUD/FE"
    );
    for p in points {
        let _ = writeln!(
            s,
            "{:<10} {:<16} {:>18} {:>20}",
            p.family,
            p.label,
            format!("{:.3}/{:.3}", p.ac_rms_torque[0], p.ac_rms_torque[1]),
            format!("{:.1}/{:.1}", p.reduction_db[0], p.reduction_db[1])
        );
    }
    s
}

/// Runs `sweep`.
pub fn run_sweep(a: SweepArgs) -> Result<()> {
    let scenario = load(&a.scenario, &a.overrides)?;
    let out = a
        .out
        .unwrap_or_else(|| PathBuf::from("results").join(format!("{}-sweep", scenario.name)));
    let out = OutDir::check(&out, a.force, "--out")?;
    let points = write_sweep(out.create()?, &scenario)?;
    print!("{}", sweep_table(&points));
    eprintln!(
        "wrote {}: sweep.csv, sweep.png, sweep.svg",
        out.path().display()
    );
    Ok(())
}
