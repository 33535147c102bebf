//! Settings of the interior-point solver: a plain struct with documented defaults, presets and
//! `validate()`.

use crate::error::OcpError;

/// Settings of [`RiccatiIpm`](crate::RiccatiIpm).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IpmSettings {
    /// Max-norm tolerance on the stationarity residual, relative to `1 +` the largest term it
    /// is summed from (default 1e-8).
    pub tol_stationarity: f64,
    /// Max-norm tolerance on the dynamics and inequality residuals (default 1e-8).
    pub tol_feasibility: f64,
    /// Tolerance on the mean complementarity `mu` (default 1e-8).
    pub tol_complementarity: f64,
    /// Iteration limit of a solve, the iterations of every attempt of a warm start together
    /// (default 50).
    pub max_iterations: usize,
    /// Fraction of the distance to the boundary a step may take (default 0.995); a warm
    /// start's steps go five times closer (`1 - (1 - f) / 5`: 0.999 at the default).
    pub step_fraction: f64,
    /// Start from the primal solution already in the solution struct and from the
    /// multipliers of the previous solve kept in the workspace (default false). If the warm
    /// start does not converge, stalls (a step under 1 %) or starts less centred than a cold
    /// start would, the solve goes on from its iterate with every slack and multiplier lifted
    /// to at least 1, and if that stalls too or has not converged within 16 iterations,
    /// restarts cold (the iterations of all attempts count against `max_iterations`). The first solve (no multipliers
    /// kept) starts from the given primal point, centred like a cold start.
    pub warm_start: bool,
    /// Diagonal regularisation added to the Riccati input Hessians (default 1e-12).
    pub regularization: f64,
    /// Threshold of the primal-infeasibility certificate test (default 1e-7).
    pub tol_infeasibility: f64,
    /// Polish a solved iterate (default false; on in [`accurate`](Self::accurate)): one more
    /// Riccati factorisation (one per role change, at most three) and a few solves with it (up
    /// to 30 where the active rows are nearly dependent), for the QP whose rows keep the roles
    /// the iterate gives them (active rows as equations, violated soft rows with their
    /// penalties), accepted
    /// only if the polished point is primal and dual feasible and meets every tolerance
    /// again. An interior point stops at a distance `O(sqrt(mu))` from the optimum where a
    /// row is weakly active (multiplier and slack both near zero): on random QPs solved to
    /// `mu` 1e-11, up to 2e-5 in `x`; polished, the solution is exact to round-off.
    pub polish: bool,
}

impl Default for IpmSettings {
    fn default() -> Self {
        Self {
            tol_stationarity: 1e-8,
            tol_feasibility: 1e-8,
            tol_complementarity: 1e-8,
            max_iterations: 50,
            step_fraction: 0.995,
            warm_start: false,
            regularization: 1e-12,
            tol_infeasibility: 1e-7,
            polish: false,
        }
    }
}

impl IpmSettings {
    /// All tolerances 1e-6: the accuracy of the real-time MPC benchmarks.
    pub fn realtime() -> Self {
        Self {
            tol_stationarity: 1e-6,
            tol_feasibility: 1e-6,
            tol_complementarity: 1e-6,
            max_iterations: 30,
            ..Self::default()
        }
    }

    /// All tolerances 1e-9, 100 iterations, the solution polished: for reference solutions.
    pub fn accurate() -> Self {
        Self {
            tol_stationarity: 1e-9,
            tol_feasibility: 1e-9,
            tol_complementarity: 1e-9,
            max_iterations: 100,
            polish: true,
            ..Self::default()
        }
    }

    /// Checks ranges: tolerances in (0, 1), at least one iteration, step fraction in (0, 1).
    pub fn validate(&self) -> Result<(), OcpError> {
        let tols = [
            ("tol_stationarity", self.tol_stationarity),
            ("tol_feasibility", self.tol_feasibility),
            ("tol_complementarity", self.tol_complementarity),
            ("tol_infeasibility", self.tol_infeasibility),
        ];
        for (name, v) in tols {
            if !(v > 0.0 && v < 1.0) {
                return Err(OcpError::Settings(alloc::format!(
                    "{name} = {v}: must be in (0, 1)"
                )));
            }
        }
        if self.max_iterations == 0 {
            return Err(OcpError::Settings("max_iterations must be >= 1".into()));
        }
        if !(self.step_fraction > 0.0 && self.step_fraction < 1.0) {
            return Err(OcpError::Settings(alloc::format!(
                "step_fraction = {}: must be in (0, 1)",
                self.step_fraction
            )));
        }
        if !(self.regularization >= 0.0 && self.regularization < 1.0) {
            return Err(OcpError::Settings(alloc::format!(
                "regularization = {}: must be in [0, 1)",
                self.regularization
            )));
        }
        Ok(())
    }
}
