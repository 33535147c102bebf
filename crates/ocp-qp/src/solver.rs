//! One interface over the solvers ([`OcpSolver`]) and a runtime choice among them
//! ([`SolverKind`], [`Backend`]): how an MPC or the CLI selects a backend by name.

use crate::active_set::{ActiveSetSettings, ActiveSetSolver};
use crate::error::OcpError;
use crate::ipm::RiccatiIpm;
use crate::problem::{OcpDims, OcpQp};
use crate::settings::IpmSettings;
use crate::solution::{OcpQpSol, SolveInfo};

/// A solver of optimal-control QPs of fixed dimensions.
pub trait OcpSolver {
    /// The solver's name, as in the ocp-qp-json solution's `solver` key.
    fn name(&self) -> &'static str;

    /// Work that depends only on the QP's matrices, done ahead of the solve (the prepare
    /// phase of an MPC step). Default: nothing.
    fn prepare(&mut self, qp: &OcpQp) -> Result<(), OcpError> {
        let _ = qp;
        Ok(())
    }

    /// Solves `qp` into `sol`. Errors only on misuse (dimensions); non-convergence is a status.
    fn solve(&mut self, qp: &OcpQp, sol: &mut OcpQpSol) -> Result<SolveInfo, OcpError>;

    /// Solves `qp`, whose matrices the caller guarantees are those of the last `prepare`
    /// (only vectors changed). Default: `solve`.
    fn solve_prepared(&mut self, qp: &OcpQp, sol: &mut OcpQpSol) -> Result<SolveInfo, OcpError> {
        self.solve(qp, sol)
    }

    /// Prepares the warm start of the next solve of a receding horizon: shifts the warm-start
    /// data one stage — the solver's own, and `sol` where the next solve starts from it — or
    /// keeps it where the solver finds that the better start (the active set's working set,
    /// see `ActiveSetSettings::shift_working_set`). Default: nothing (no warm start).
    fn shift(&mut self, sol: &mut OcpQpSol) {
        let _ = sol;
    }
}

impl OcpSolver for RiccatiIpm {
    fn name(&self) -> &'static str {
        SolverKind::Riccati.name()
    }
    fn solve(&mut self, qp: &OcpQp, sol: &mut OcpQpSol) -> Result<SolveInfo, OcpError> {
        RiccatiIpm::solve(self, qp, sol)
    }
    /// The multipliers and the primal iterate (the interior point starts from `sol`).
    fn shift(&mut self, sol: &mut OcpQpSol) {
        RiccatiIpm::shift(self);
        sol.shift();
    }
}

impl OcpSolver for ActiveSetSolver {
    fn name(&self) -> &'static str {
        SolverKind::ActiveSet.name()
    }
    fn prepare(&mut self, qp: &OcpQp) -> Result<(), OcpError> {
        ActiveSetSolver::prepare(self, qp)
    }
    fn solve(&mut self, qp: &OcpQp, sol: &mut OcpQpSol) -> Result<SolveInfo, OcpError> {
        ActiveSetSolver::solve(self, qp, sol)
    }
    fn solve_prepared(&mut self, qp: &OcpQp, sol: &mut OcpQpSol) -> Result<SolveInfo, OcpError> {
        ActiveSetSolver::solve_prepared(self, qp, sol)
    }
    /// The working set only, and only with `shift_working_set` (the solve never reads `sol`).
    fn shift(&mut self, _sol: &mut OcpQpSol) {
        ActiveSetSolver::shift(self)
    }
}

#[cfg(feature = "clarabel")]
impl OcpSolver for crate::clarabel_backend::ClarabelBackend {
    fn name(&self) -> &'static str {
        SolverKind::Clarabel.name()
    }
    /// Allocates (Clarabel builds its problem every call): for validation, not a control loop.
    fn solve(&mut self, qp: &OcpQp, sol: &mut OcpQpSol) -> Result<SolveInfo, OcpError> {
        let (s, info) = crate::clarabel_backend::ClarabelBackend::solve(self, qp)?;
        *sol = s;
        Ok(info)
    }
}

/// Solves a sequence of QPs of equal dimensions in order, as a receding-horizon controller
/// does: each QP is copied into one working QP first (so its data are in cache, as on the
/// device), the solver's `prepare` runs, and with `shift` the solver's [`OcpSolver::shift`]
/// runs between solves. Returns every solve's statistics (times from the solver's own timer). For
/// benchmarks and offline comparisons: it allocates the working QP and solution.
pub fn replay(
    solver: &mut dyn OcpSolver,
    qps: &[OcpQp],
    shift: bool,
) -> Result<alloc::vec::Vec<SolveInfo>, OcpError> {
    let Some(first) = qps.first() else {
        return Ok(alloc::vec::Vec::new());
    };
    let mut hot = first.clone();
    let mut sol = OcpQpSol::new(&first.dims);
    let mut infos = alloc::vec::Vec::with_capacity(qps.len());
    for qp in qps {
        hot.copy_from(qp)?;
        if shift {
            solver.shift(&mut sol);
        }
        solver.prepare(&hot)?;
        infos.push(solver.solve_prepared(&hot, &mut sol)?);
    }
    Ok(infos)
}

/// The solvers by name.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum SolverKind {
    /// [`ActiveSetSolver`] (`active-set`).
    ActiveSet,
    /// [`RiccatiIpm`] (`riccati`, printed `riccati-ipm`).
    Riccati,
    /// The `clarabel` crate (`clarabel`; feature `clarabel`).
    #[cfg(feature = "clarabel")]
    Clarabel,
}

impl SolverKind {
    /// Every solver built in.
    pub const ALL: &'static [SolverKind] = &[
        SolverKind::ActiveSet,
        SolverKind::Riccati,
        #[cfg(feature = "clarabel")]
        SolverKind::Clarabel,
    ];

    /// The name in solution files.
    pub fn name(&self) -> &'static str {
        match self {
            SolverKind::ActiveSet => "active-set",
            SolverKind::Riccati => "riccati-ipm",
            #[cfg(feature = "clarabel")]
            SolverKind::Clarabel => "clarabel",
        }
    }

    /// Parses `active-set`, `riccati` (or `riccati-ipm`) and `clarabel`.
    pub fn parse(s: &str) -> Result<Self, OcpError> {
        match s {
            "active-set" => Ok(SolverKind::ActiveSet),
            "riccati" | "riccati-ipm" => Ok(SolverKind::Riccati),
            #[cfg(feature = "clarabel")]
            "clarabel" => Ok(SolverKind::Clarabel),
            other => Err(OcpError::Settings(alloc::format!(
                "unknown solver '{other}' (allowed: active-set, riccati, clarabel)"
            ))),
        }
    }
}

/// One solver chosen at run time.
#[derive(Debug, Clone)]
pub enum Backend {
    /// The dual active-set solver (boxed, as the next: their workspace headers are large).
    ActiveSet(alloc::boxed::Box<ActiveSetSolver>),
    /// The Riccati interior-point solver.
    Riccati(alloc::boxed::Box<RiccatiIpm>),
    /// Clarabel.
    #[cfg(feature = "clarabel")]
    Clarabel(crate::clarabel_backend::ClarabelBackend),
}

impl Backend {
    /// Builds solver `kind` for `dims` with the settings of the one chosen (Clarabel: tolerance
    /// `ipm.tol_feasibility`, iteration limit `ipm.max_iterations`).
    pub fn new(
        kind: SolverKind,
        dims: &OcpDims,
        ipm: IpmSettings,
        active_set: ActiveSetSettings,
    ) -> Result<Self, OcpError> {
        Ok(match kind {
            SolverKind::ActiveSet => Backend::ActiveSet(alloc::boxed::Box::new(
                ActiveSetSolver::new(dims, active_set)?,
            )),
            SolverKind::Riccati => {
                Backend::Riccati(alloc::boxed::Box::new(RiccatiIpm::new(dims, ipm)?))
            }
            #[cfg(feature = "clarabel")]
            SolverKind::Clarabel => {
                ipm.validate()?;
                Backend::Clarabel(crate::clarabel_backend::ClarabelBackend {
                    tolerance: ipm.tol_feasibility,
                    max_iterations: ipm.max_iterations as u32,
                })
            }
        })
    }

    fn inner(&mut self) -> &mut dyn OcpSolver {
        match self {
            Backend::ActiveSet(s) => s.as_mut(),
            Backend::Riccati(s) => s.as_mut(),
            #[cfg(feature = "clarabel")]
            Backend::Clarabel(s) => s,
        }
    }
}

impl OcpSolver for Backend {
    fn name(&self) -> &'static str {
        match self {
            Backend::ActiveSet(_) => SolverKind::ActiveSet.name(),
            Backend::Riccati(_) => SolverKind::Riccati.name(),
            #[cfg(feature = "clarabel")]
            Backend::Clarabel(_) => SolverKind::Clarabel.name(),
        }
    }
    fn prepare(&mut self, qp: &OcpQp) -> Result<(), OcpError> {
        self.inner().prepare(qp)
    }
    fn solve(&mut self, qp: &OcpQp, sol: &mut OcpQpSol) -> Result<SolveInfo, OcpError> {
        self.inner().solve(qp, sol)
    }
    fn solve_prepared(&mut self, qp: &OcpQp, sol: &mut OcpQpSol) -> Result<SolveInfo, OcpError> {
        self.inner().solve_prepared(qp, sol)
    }
    fn shift(&mut self, sol: &mut OcpQpSol) {
        self.inner().shift(sol)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip_and_unknown_names_are_errors() {
        for k in SolverKind::ALL {
            assert_eq!(SolverKind::parse(k.name()).unwrap(), *k);
        }
        assert_eq!(SolverKind::parse("riccati").unwrap(), SolverKind::Riccati);
        let e = SolverKind::parse("osqp").unwrap_err();
        assert!(e.to_string().contains("osqp") && e.to_string().contains("active-set"));
    }
}
