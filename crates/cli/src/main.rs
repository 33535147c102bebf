//! `tremor-mpc`: the command-line front end of the tremor-mpc toolkit.
//!
//! The only crate that touches files, terminals and `anyhow` (DESIGN.md).

mod args;
mod draw;
mod model_cmd;
mod montecarlo_cmd;
mod out_dir;
mod paper_cmd;
mod plots;
mod qp_cmd;
mod report;
mod run_cmd;
mod soak_cmd;

use clap::{Parser, Subcommand};
use std::process::ExitCode;

/// Model predictive control of wrist exoskeletons for tremor suppression.
#[derive(Debug, Parser)]
#[command(
    name = "tremor-mpc",
    version,
    about,
    after_help = "Exit codes: 0 success; 1 an error (bad arguments, file, scenario or \
                  settings: the message on standard error); 2 a QP that `qp solve` or `qp \
                  bench` did not solve (its status is printed)."
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Inspect a wrist model: evaluate it at a state, or print a summary.
    #[command(subcommand)]
    Model(model_cmd::ModelCommand),
    /// Simulate a scenario (built-in or TOML file): passive, PD + FF and MPC controllers.
    Run(run_cmd::RunArgs),
    /// Sweep PD gains and MPC angle weights on a scenario: tremor-band reduction against effort.
    Sweep(run_cmd::SweepArgs),
    /// Run every built-in scenario and the sweep, and write report.md.
    Paper(paper_cmd::PaperArgs),
    /// Solve or time optimal-control QP files (ocp-qp-json/1).
    #[command(subcommand)]
    Qp(qp_cmd::QpCommand),
    /// Monte Carlo study of a scenario over drawn plants, tremors and sensors (`merge` joins
    /// shards).
    Montecarlo(montecarlo_cmd::MontecarloArgs),
    /// A long randomized closed-loop run with random faults: limit violations, non-finite
    /// torques, fallbacks, the worst solve time.
    Soak(soak_cmd::SoakArgs),
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Model(cmd) => model_cmd::run(cmd),
        Command::Qp(cmd) => qp_cmd::run(cmd),
        Command::Run(args) => run_cmd::run(args),
        Command::Sweep(args) => run_cmd::run_sweep(args),
        Command::Paper(args) => paper_cmd::run_paper(args),
        Command::Montecarlo(args) => montecarlo_cmd::run(args),
        Command::Soak(args) => soak_cmd::run(args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            match e.downcast_ref::<qp_cmd::Unsolved>() {
                Some(_) => ExitCode::from(qp_cmd::UNSOLVED_EXIT_CODE),
                None => ExitCode::FAILURE,
            }
        }
    }
}
