//! `tremor-mpc paper`: every built-in scenario, the sweep on `tawe-tremor`, and `report.md`.

use crate::run_cmd::{sweep_table, write_result, write_sweep};
use anyhow::{Context, Result};
use clap::Args;
use sim::{run_scenario, Scenario};
use std::fmt::Write as _;
use std::path::PathBuf;

/// Arguments of `paper`.
#[derive(Debug, Args)]
pub struct PaperArgs {
    /// Output folder (default results/paper).
    #[arg(long, default_value = "results/paper")]
    out: PathBuf,
}

/// Runs `paper`: every built-in, the sweep on `tawe-tremor`, and `report.md`.
pub fn run_paper(a: PaperArgs) -> Result<()> {
    let mut report = String::from("# tremor-mpc: the paper's experiments\n\n");
    let mut tracking: Vec<(String, sim::Trace)> = Vec::new();
    report.push_str("Paper: \"Model Predictive Control for Tremor Suppressing Exoskeleton\". Claims checked here: the MPC's tracking error stays within 0.07 rad; the MPC's error oscillation is much smaller than PD's under tremor.\n\n");
    for scenario in Scenario::builtins() {
        eprintln!("running `{}`...", scenario.name);
        let result = run_scenario(&scenario)
            .with_context(|| format!("running scenario `{}`", scenario.name))?;
        let figures = write_result(&a.out.join(&scenario.name), &scenario, &result)?;
        if scenario.name.ends_with("-tracking") {
            if let Some(run) = result.runs.iter().find(|r| r.key == "mpc") {
                tracking.push((scenario.name.clone(), run.trace.clone()));
            }
        }
        let _ = writeln!(report, "## {}\n", scenario.name);
        let _ = writeln!(report, "| controller | RMS error RUD / FE (rad) | max error RUD / FE (rad) | tremor-band reduction RUD / FE | max abs torque (N m) | QP solve median / p99 (us) | within 0.07 rad |");
        let _ = writeln!(report, "|---|---|---|---|---|---|---|");
        for run in &result.runs {
            let m = &run.metrics;
            let red = result
                .band_reduction(&run.key)
                .map_or("-".to_string(), |r| {
                    format!("{:.1} % / {:.1} %", 100.0 * r[0], 100.0 * r[1])
                });
            let solve = m.solve_time_us.map_or("-".to_string(), |p| {
                format!("{:.1} / {:.1}", p.median, p.p99)
            });
            let within = m.max_error.iter().all(|e| *e <= 0.07);
            let _ = writeln!(
                report,
                "| {} | {:.4} / {:.4} | {:.4} / {:.4} | {} | {:.2} / {:.2} | {} | {} |",
                run.key,
                m.rms_error[0],
                m.rms_error[1],
                m.max_error[0],
                m.max_error[1],
                red,
                m.max_abs_torque[0],
                m.max_abs_torque[1],
                solve,
                if within { "yes" } else { "no" }
            );
        }
        let _ = writeln!(
            report,
            "\nFigures: {}.\n",
            figures
                .iter()
                .map(|f| format!("[{f}]({}/{f}.png)", scenario.name))
                .collect::<Vec<_>>()
                .join(", ")
        );
    }
    if tracking.len() > 1 {
        let runs: Vec<(&str, &sim::Trace)> =
            tracking.iter().map(|(n, t)| (n.as_str(), t)).collect();
        crate::plots::write_comparison(
            &a.out,
            "tracking",
            "MPC tracking: forearm + TAWE and forearm-only models",
            &runs,
        )?;
        report.push_str("## Tracking on both models\n\nThe MPC's wrist angles on both tracking built-ins against the same reference: [tracking](tracking.png).\n\n");
    }
    let tremor = Scenario::builtin("tawe-tremor").context("the built-in tawe-tremor")?;
    eprintln!("sweeping PD gains and MPC weights on `tawe-tremor`...");
    let points = write_sweep(&a.out.join("sweep"), &tremor)?;
    let _ = writeln!(
        report,
        "## PD gains and MPC weights at equal effort (tawe-tremor)\n"
    );
    report.push_str("Each point: tremor-band error power relative to passive (dB) against the AC-RMS wrist torque spent. Figure: [sweep](sweep/sweep.png).\n\n```\n");
    report.push_str(&sweep_table(&points));
    report.push_str("```\n");
    std::fs::write(a.out.join("report.md"), &report)
        .with_context(|| format!("writing {}", a.out.join("report.md").display()))?;
    eprintln!("wrote {}", a.out.join("report.md").display());
    Ok(())
}
