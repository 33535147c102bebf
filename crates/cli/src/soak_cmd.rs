//! `tremor-mpc soak --steps N --seed S [--json]`: a long randomized closed-loop run with
//! random faults (`sim::soak`). Exits non-zero if a torque left the limits, a torque was not
//! finite, or a controller stopped with an error.

use anyhow::{bail, Result};
use clap::Args;
use std::io::IsTerminal;
use std::time::Instant;

/// Arguments of `soak`.
#[derive(Debug, Args)]
pub struct SoakArgs {
    /// Control steps to run at least (all runs and controllers together).
    #[arg(long, default_value_t = 200_000)]
    steps: usize,
    /// Seed of the drawn settings and faults.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// End with one JSON line: steps, faults_injected, fallbacks, torque_limit_violations,
    /// non_finite_outputs, worst_solve_time_us.
    #[arg(long)]
    json: bool,
}

/// Runs `soak`.
pub fn run(a: SoakArgs) -> Result<()> {
    let start = Instant::now();
    let report = if std::io::stderr().is_terminal() {
        let bar = indicatif::ProgressBar::new(a.steps as u64);
        let r = sim::soak::soak(a.steps, a.seed, &|n| bar.set_position(n as u64));
        bar.finish_and_clear();
        r
    } else {
        sim::soak::soak(a.steps, a.seed, &|_| {})
    };
    let wall = start.elapsed().as_secs_f64();
    println!("soak: seed {}, {:.1} s wall time", a.seed, wall);
    println!(
        "steps run                {} ({} runs)",
        report.steps, report.runs
    );
    println!(
        "faults injected          {} (seen by the controllers: {})",
        report.faults_injected, report.faults_seen
    );
    println!("fallbacks                {}", report.fallbacks);
    println!(
        "torque limit violations  {}",
        report.torque_limit_violations
    );
    println!(
        "state limit violations   {} steps (runs whose plant left its model's range: {})",
        report.state_limit_violations, report.ended_early
    );
    println!("non-finite outputs       {}", report.non_finite_outputs);
    println!("controller errors        {}", report.errors);
    println!(
        "worst solve time         {:.1} us",
        report.worst_solve_time_us
    );
    if let Some((case, message)) = &report.first_error {
        eprintln!("first error: {message}\nits scenario:\n{case}");
    }
    if a.json {
        println!("{}", report.json());
    }
    if !report.passed() {
        bail!(
            "soak failed: {} torque limit violations, {} non-finite outputs, {} controller errors",
            report.torque_limit_violations,
            report.non_finite_outputs,
            report.errors
        );
    }
    Ok(())
}
