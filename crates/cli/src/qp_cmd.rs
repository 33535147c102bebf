//! `tremor-mpc qp solve|bench`: solve QP files of the `ocp-qp-json/1` format offline.

use anyhow::{Context, Result};
use clap::{Args, Subcommand, ValueEnum};
use ocp_qp::{
    json, ActiveSetSettings, Backend, IpmSettings, OcpQp, OcpQpSol, OcpSolver, SolveInfo,
    SolverKind,
};
use sim::Percentiles;
use std::path::{Path, PathBuf};

/// Which QP solver.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Solver {
    /// The dual active-set method on the condensed QP (exact; the MPC's default).
    ActiveSet,
    /// The structure-exploiting Riccati interior-point method.
    Riccati,
    /// The clarabel crate on the sparse transcription.
    Clarabel,
}

impl Solver {
    fn kind(self) -> SolverKind {
        match self {
            Solver::ActiveSet => SolverKind::ActiveSet,
            Solver::Riccati => SolverKind::Riccati,
            Solver::Clarabel => SolverKind::Clarabel,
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
    #[arg(long, value_enum, default_value = "active-set")]
    solver: Solver,
    /// Convergence tolerance.
    #[arg(long, default_value_t = 1e-8)]
    tolerance: f64,
    /// Polish the interior point's solution (`--solver riccati`): the rows keep the roles the
    /// iterate gives them and the equality QP is solved exactly, so the solution is exact where
    /// an interior point stops short (weakly active rows). The other solvers ignore it.
    #[arg(long)]
    polish: bool,
}

/// Arguments of `qp bench`.
#[derive(Debug, Args)]
pub struct BenchArgs {
    /// QP files (ocp-qp-json/1).
    #[arg(required = true)]
    files: Vec<PathBuf>,
    /// Solvers to time (default: all). Files are solved in the order given, each `--repeat`
    /// times, by one solver object: the active set carries its working set from solve to
    /// solve (a dumped run's files in order are its warm-started sequence). Times are the
    /// solvers' own (Clarabel: setup excluded).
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

fn settings(tolerance: f64, polish: bool) -> Result<IpmSettings> {
    let s = IpmSettings {
        tol_stationarity: tolerance,
        tol_feasibility: tolerance,
        tol_complementarity: tolerance,
        polish,
        ..IpmSettings::default()
    };
    s.validate().context("--tolerance")?;
    Ok(s)
}

fn backend(qp: &OcpQp, solver: Solver, tolerance: f64, polish: bool) -> Result<Backend> {
    Ok(Backend::new(
        solver.kind(),
        &qp.dims,
        settings(tolerance, polish)?,
        ActiveSetSettings::default(),
    )?)
}

fn solve(qp: &OcpQp, a: &SolveArgs) -> Result<(OcpQpSol, SolveInfo)> {
    let mut sol = OcpQpSol::new(&qp.dims);
    let info = backend(qp, a.solver, a.tolerance, a.polish)?.solve(qp, &mut sol)?;
    Ok((sol, info))
}

/// Runs a `qp` subcommand.
pub fn run(cmd: QpCommand) -> Result<()> {
    match cmd {
        QpCommand::Solve(a) => {
            let qp = read(&a.file)?;
            let (sol, info) = solve(&qp, &a)?;
            println!(
                "{}",
                serde_json::to_string_pretty(&json::solution_value(
                    &sol,
                    &info,
                    a.solver.kind().name()
                ))?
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
                vec![Solver::ActiveSet, Solver::Riccati, Solver::Clarabel]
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
                let mut solver_obj = backend(&qps[0], solver, a.tolerance, false)?;
                let mut dims = &qps[0].dims;
                for qp in &qps {
                    if qp.dims != *dims {
                        solver_obj = backend(qp, solver, a.tolerance, false)?;
                        dims = &qp.dims;
                    }
                    let mut sol = OcpQpSol::new(&qp.dims);
                    for _ in 0..a.repeat {
                        let info = solver_obj.solve(qp, &mut sol)?;
                        times.push(info.solve_time_us);
                        iters.push(info.iterations as f64);
                    }
                }
                let (t, it) = match (Percentiles::of(&times), Percentiles::of(&iters)) {
                    (Some(t), Some(it)) => (t, it),
                    _ => continue,
                };
                println!(
                    "{:<12} {:>8} {:>10.1} {:>10.1} {:>10.1} {:>10.1} {:>6}",
                    solver.kind().name(),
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
