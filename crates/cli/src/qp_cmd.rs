//! `tremor-mpc qp solve|bench`: solve QP files of the `ocp-qp-json/1` format offline. A QP
//! not solved is an [`Unsolved`] error: exit code [`UNSOLVED_EXIT_CODE`].

use anyhow::{Context, Result};
use clap::{Args, Subcommand, ValueEnum};
use ocp_qp::{
    json, ActiveSetSettings, Backend, IpmSettings, OcpQp, OcpQpSol, OcpSolver, SolveInfo,
    SolveStatus, SolverKind,
};
use sim::Percentiles;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// The exit code of a `qp` command that left a QP unsolved (1 is every other error).
pub const UNSOLVED_EXIT_CODE: u8 = 2;

/// Some QP was not solved: what, and with which statuses.
#[derive(Debug)]
pub struct Unsolved(String);

impl std::fmt::Display for Unsolved {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for Unsolved {}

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
    /// solve_time_us, solver). Exit code 0 if solved, 2 for any other status (the JSON is
    /// printed all the same), 1 for a file that cannot be read.
    Solve(SolveArgs),
    /// Time repeated solves of QP files in-process: median / p90 / p99 / max microseconds and
    /// iterations per solver over the solved solves, and how many ended with each other
    /// status (not timed). Exit code 2 if any solve failed.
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
            if info.status != SolveStatus::Solved {
                return Err(Unsolved(format!(
                    "{}: not solved by {}: status `{}`",
                    a.file.display(),
                    a.solver.kind().name(),
                    info.status.as_str()
                ))
                .into());
            }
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
                "{:<12} {:>8} {:>8} {:>10} {:>10} {:>10} {:>10} {:>6}  not solved",
                "solver", "solves", "solved", "median_us", "p90_us", "p99_us", "max_us", "iters"
            );
            let mut failed = Vec::new();
            for solver in solvers {
                let mut times = Vec::new();
                let mut iters = Vec::new();
                let mut others: BTreeMap<&str, usize> = BTreeMap::new();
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
                        if info.status == SolveStatus::Solved {
                            times.push(info.solve_time_us);
                            iters.push(info.iterations as f64);
                        } else {
                            *others.entry(info.status.as_str()).or_default() += 1;
                        }
                    }
                }
                let cell = |p: Option<Percentiles>, f: fn(&Percentiles) -> f64, prec| {
                    p.map_or("-".to_string(), |p| format!("{:.prec$}", f(&p)))
                };
                let (t, it) = (Percentiles::of(&times), Percentiles::of(&iters));
                let not_solved: Vec<String> =
                    others.iter().map(|(s, n)| format!("{s} {n}")).collect();
                let name = solver.kind().name();
                println!(
                    "{:<12} {:>8} {:>8} {:>10} {:>10} {:>10} {:>10} {:>6}  {}",
                    name,
                    qps.len() * a.repeat,
                    times.len(),
                    cell(t, |p| p.median, 1),
                    cell(t, |p| p.p90, 1),
                    cell(t, |p| p.p99, 1),
                    cell(t, |p| p.max, 1),
                    cell(it, |p| p.median, 0),
                    if not_solved.is_empty() {
                        "-".to_string()
                    } else {
                        not_solved.join(", ")
                    }
                );
                if !others.is_empty() {
                    failed.push(format!("{name}: {}", not_solved.join(", ")));
                }
            }
            if !failed.is_empty() {
                return Err(Unsolved(format!(
                    "solves that failed (not timed): {}",
                    failed.join("; ")
                ))
                .into());
            }
        }
    }
    Ok(())
}
