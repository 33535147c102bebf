//! `tremor-mpc qp solve|bench`: solve QP files of the `ocp-qp-json/1` format offline.

use anyhow::{Context, Result};
use clap::{Args, Subcommand, ValueEnum};
use ocp_qp::clarabel_backend::ClarabelBackend;
use ocp_qp::{json, IpmSettings, OcpQp, OcpQpSol, RiccatiIpm, SolveInfo};
use sim::Percentiles;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Which QP solver.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Solver {
    /// The structure-exploiting Riccati interior-point method.
    Riccati,
    /// The clarabel crate on the sparse transcription.
    Clarabel,
}

impl Solver {
    fn name(self) -> &'static str {
        match self {
            Solver::Riccati => "riccati-ipm",
            Solver::Clarabel => "clarabel",
        }
    }
}

/// `tremor-mpc qp ...` subcommands.
#[derive(Debug, Subcommand)]
pub enum QpCommand {
    /// Solve one QP file and print the solution JSON (status, iterations, objective, x, u,
    /// solve_time_us, solver).
    Solve(SolveArgs),
    /// Time repeated solves of QP files in-process: median / p90 / p99 / max microseconds and
    /// iterations per solver.
    Bench(BenchArgs),
}

/// Arguments of `qp solve`.
#[derive(Debug, Args)]
pub struct SolveArgs {
    /// The QP file (ocp-qp-json/1).
    file: PathBuf,
    /// The solver.
    #[arg(long, value_enum, default_value = "riccati")]
    solver: Solver,
    /// Convergence tolerance.
    #[arg(long, default_value_t = 1e-8)]
    tolerance: f64,
}

/// Arguments of `qp bench`.
#[derive(Debug, Args)]
pub struct BenchArgs {
    /// QP files (ocp-qp-json/1).
    #[arg(required = true)]
    files: Vec<PathBuf>,
    /// Solvers to time (default: both).
    #[arg(long, value_enum)]
    solver: Vec<Solver>,
    /// Solves per file.
    #[arg(long, default_value_t = 100)]
    repeat: usize,
    /// Convergence tolerance.
    #[arg(long, default_value_t = 1e-6)]
    tolerance: f64,
}

fn read(path: &Path) -> Result<OcpQp> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    json::from_str(&text).with_context(|| format!("{}", path.display()))
}

fn settings(tolerance: f64) -> Result<IpmSettings> {
    let s = IpmSettings {
        tol_stationarity: tolerance,
        tol_feasibility: tolerance,
        tol_complementarity: tolerance,
        ..IpmSettings::default()
    };
    s.validate().context("--tolerance")?;
    Ok(s)
}

fn solve(qp: &OcpQp, solver: Solver, tolerance: f64) -> Result<(OcpQpSol, SolveInfo)> {
    match solver {
        Solver::Riccati => {
            let mut ipm = RiccatiIpm::new(&qp.dims, settings(tolerance)?)?;
            let mut sol = OcpQpSol::new(&qp.dims);
            let info = ipm.solve(qp, &mut sol)?;
            Ok((sol, info))
        }
        Solver::Clarabel => Ok(ClarabelBackend {
            tolerance,
            ..Default::default()
        }
        .solve(qp)?),
    }
}

/// Runs a `qp` subcommand.
pub fn run(cmd: QpCommand) -> Result<()> {
    match cmd {
        QpCommand::Solve(a) => {
            let qp = read(&a.file)?;
            let (sol, info) = solve(&qp, a.solver, a.tolerance)?;
            println!(
                "{}",
                serde_json::to_string_pretty(&json::solution_value(&sol, &info, a.solver.name()))?
            );
        }
        QpCommand::Bench(a) => {
            anyhow::ensure!(a.repeat >= 1, "--repeat must be >= 1");
            let qps = a
                .files
                .iter()
                .map(|f| read(f))
                .collect::<Result<Vec<_>>>()?;
            let solvers = if a.solver.is_empty() {
                vec![Solver::Riccati, Solver::Clarabel]
            } else {
                a.solver.clone()
            };
            println!(
                "{:<12} {:>8} {:>10} {:>10} {:>10} {:>10} {:>6}",
                "solver", "solves", "median_us", "p90_us", "p99_us", "max_us", "iters"
            );
            for solver in solvers {
                let mut times = Vec::new();
                let mut iters = Vec::new();
                for qp in &qps {
                    let mut ipm = RiccatiIpm::new(&qp.dims, settings(a.tolerance)?)?;
                    let mut sol = OcpQpSol::new(&qp.dims);
                    let clarabel = ClarabelBackend {
                        tolerance: a.tolerance,
                        ..Default::default()
                    };
                    for _ in 0..a.repeat {
                        let (us, it) = match solver {
                            Solver::Riccati => {
                                let start = Instant::now();
                                let info = ipm.solve(qp, &mut sol)?;
                                (start.elapsed().as_secs_f64() * 1e6, info.iterations)
                            }
                            // Clarabel's own timer (its setup of the sparse problem excluded).
                            Solver::Clarabel => {
                                let (_, info) = clarabel.solve(qp)?;
                                (info.solve_time_us, info.iterations)
                            }
                        };
                        times.push(us);
                        iters.push(it as f64);
                    }
                }
                let (t, it) = match (Percentiles::of(&times), Percentiles::of(&iters)) {
                    (Some(t), Some(it)) => (t, it),
                    _ => continue,
                };
                println!(
                    "{:<12} {:>8} {:>10.1} {:>10.1} {:>10.1} {:>10.1} {:>6}",
                    solver.name(),
                    times.len(),
                    t.median,
                    t.p90,
                    t.p99,
                    t.max,
                    it.median
                );
            }
        }
    }
    Ok(())
}
