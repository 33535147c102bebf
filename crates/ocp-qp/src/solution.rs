//! Solutions, solve status and solve statistics.

use crate::problem::OcpDims;
use alloc::vec::Vec;
use nalgebra::DVector;

/// How a solve ended. Non-convergence is a status, never an error and never `Solved`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SolveStatus {
    /// Converged to the tolerances.
    Solved,
    /// The iteration limit was reached first; the iterate is returned but not optimal.
    MaxIterations,
    /// The constraints cannot be satisfied (an infeasibility certificate was found).
    PrimalInfeasible,
    /// The objective is unbounded below.
    DualInfeasible,
    /// A factorisation failed or the iterates became non-finite.
    NumericalError,
}

impl SolveStatus {
    /// The status word of the ocp-qp-json solution format.
    pub fn as_str(&self) -> &'static str {
        match self {
            SolveStatus::Solved => "solved",
            SolveStatus::MaxIterations => "max_iterations",
            SolveStatus::PrimalInfeasible => "primal_infeasible",
            SolveStatus::DualInfeasible => "dual_infeasible",
            SolveStatus::NumericalError => "numerical_error",
        }
    }
}

/// Statistics of a solve.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SolveInfo {
    /// Final status.
    pub status: SolveStatus,
    /// Iterations performed.
    pub iterations: usize,
    /// Max-norm of the stationarity residual.
    pub res_stationarity: f64,
    /// Max-norm of the dynamics residual.
    pub res_dynamics: f64,
    /// Max-norm of the inequality residual (violation).
    pub res_inequality: f64,
    /// Mean complementarity.
    pub mu: f64,
    /// Objective value at the returned iterate.
    pub objective: f64,
    /// Wall-clock solve time \[us\] (0 without the `std` feature).
    pub solve_time_us: f64,
}

/// A primal-dual solution: trajectory and dynamics multipliers.
#[derive(Debug, Clone, PartialEq)]
pub struct OcpQpSol {
    /// States `x_0 .. x_N`.
    pub x: Vec<DVector<f64>>,
    /// Inputs `u_0 .. u_{N-1}`.
    pub u: Vec<DVector<f64>>,
    /// Dynamics multipliers `pi_0 .. pi_{N-1}` (of `x_{k+1} = A x_k + B u_k + c_k`).
    pub pi: Vec<DVector<f64>>,
}

impl OcpQpSol {
    /// Shifts the trajectory one stage forward for a receding-horizon warm start: `x_k <-
    /// x_{k+1}`, `u_k <- u_{k+1}`, `pi_k <- pi_{k+1}`, the last entries kept.
    pub fn shift(&mut self) {
        for k in 0..self.x.len().saturating_sub(1) {
            let (a, b) = self.x.split_at_mut(k + 1);
            a[k].copy_from(&b[0]);
        }
        for k in 0..self.u.len().saturating_sub(1) {
            let (a, b) = self.u.split_at_mut(k + 1);
            a[k].copy_from(&b[0]);
            let (a, b) = self.pi.split_at_mut(k + 1);
            a[k].copy_from(&b[0]);
        }
    }

    /// Whether this solution has the shape of `dims` (N + 1 states, N inputs and costates).
    pub(crate) fn fits(&self, dims: &OcpDims) -> bool {
        self.x.len() == dims.n + 1
            && self.u.len() == dims.n
            && self.pi.len() == dims.n
            && lengths_are(&self.x, dims.nx)
            && lengths_are(&self.pi, dims.nx)
            && lengths_are(&self.u, dims.nu)
    }

    /// A zero solution of the given dimensions.
    pub fn new(dims: &OcpDims) -> Self {
        Self {
            x: (0..=dims.n).map(|_| DVector::zeros(dims.nx)).collect(),
            u: (0..dims.n).map(|_| DVector::zeros(dims.nu)).collect(),
            pi: (0..dims.n).map(|_| DVector::zeros(dims.nx)).collect(),
        }
    }
}

/// Whether every vector of `vs` has length `len` (no branch per vector: this runs each solve).
fn lengths_are(vs: &[DVector<f64>], len: usize) -> bool {
    vs.iter().fold(true, |ok, v| ok & (v.len() == len))
}
