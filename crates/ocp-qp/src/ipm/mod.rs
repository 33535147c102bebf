//! `RiccatiIpm`: a primal-dual interior-point method with Mehrotra's predictor-corrector whose
//! Newton systems are solved by a Riccati recursion over the stages (the approach of HPIPM).
//!
//! Written by hand because no crate solves OCP-structured QPs: general sparse solvers (Clarabel,
//! OSQP, qpSWIFT) factor the whole KKT matrix, while the recursion costs
//! O(N (nx + nu)^3) per iteration and runs on preallocated memory.
//!
//! Each inequality row `a'y <= b` (y = [u; x] of one stage) has a slack `t >= 0` and a
//! multiplier `lam >= 0`; a soft row is `a'y - s <= b` with `s >= 0` (multiplier `lam_s`) and
//! the cost `l1 s + 1/2 l2 s^2`. Eliminating `t`, `lam`, `s`, `lam_s` from the Newton system
//! leaves an equality-constrained LQ problem in `(du, dx)` with per-row weights
//! `W = lam / t` (soft rows: `W (l2 + W_s) / (l2 + W + W_s)`), solved by the Riccati recursion
//! of [`riccati`]. The factorisation (matrix pass) is done once per iteration; the predictor
//! and the corrector only repeat the vector pass. Primal infeasibility is detected by a Farkas
//! certificate test on the normalised multipliers; unboundedness by diverging iterates.
//!
//! Optionally ([`IpmSettings::polish`]) a solved iterate is polished: the rows keep the roles
//! the iterate gives them (active rows as equations, by the method of multipliers with the
//! same Riccati recursion; violated soft rows with their penalties), a role the polished point
//! contradicts is changed and the polish repeated (at most [`POLISH_ATTEMPTS`] times), and the
//! polished point is kept only if it is primal and dual feasible and meets every tolerance.
//! This removes the `O(sqrt(mu))` distance at which an interior point stops when a row is
//! weakly active.
//!
//! No Gondzio centrality correctors: at `nx = 4, nu = 2` a corrector (a Riccati vector pass
//! and two row sweeps) costs half an iteration. One in every iteration whose step fell
//! short of 1 cut the mean iterations of the paper's saturating sequence by 11 % (5.56 ->
//! 4.93) and added about 40 % to the solve time (in-process A/B); correctors only after
//! steps under 0.2 or 0.5 left the iterations as they were.
//!
//! Layout: the iterate is one flat vector `y = [u_0; x_0; u_1; x_1; ...; u_N; x_N]` of equal
//! stage blocks (the terminal `u_N` is padding), the rows in blocks of four ([`rows`],
//! [`lanes`]); the stage matrices are read in place from the QP. The whole iteration is
//! compiled for two kinds of sizes: with the loop lengths of `nx = 4, nu = 2` (the wrist
//! models) as constants, and for any other size with run-time lengths — one source, no
//! size-specific copies; and each of those twice, as built and with AVX ([`Isa`], chosen at
//! run time; bit-identical results, a test checks it).

mod lanes;
mod riccati;
mod rows;

use crate::error::OcpError;
use crate::mem::zeros;
use crate::problem::{OcpDims, OcpQp};
use crate::settings::IpmSettings;
use crate::simd::{Isa, Kernel};
use crate::sized::Sz;
use crate::solution::{OcpQpSol, SolveInfo, SolveStatus};
use alloc::vec::Vec;
use riccati::{add_dynamics, dynamics_residual, hessian_times, Riccati};
use rows::{Floors, Rows};

/// The Riccati interior-point solver for one set of dimensions.
#[derive(Debug, Clone)]
pub struct RiccatiIpm {
    dims: OcpDims,
    settings: IpmSettings,
    rows: Rows,
    kkt: Riccati,
    /// The primal iterate `y` (stage blocks `[u_k; x_k]`) and its Newton step.
    y: Vec<f64>,
    dy: Vec<f64>,
    /// `H y + g`, `G' lam`, the stationarity residual, the Newton right-hand side and the box
    /// rows' Hessian diagonal, all laid out as `y`.
    hyg: Vec<f64>,
    glam: Vec<f64>,
    res: Vec<f64>,
    grad: Vec<f64>,
    /// The rows' parts of the Newton right-hand sides (see `Rows::residuals`): the
    /// predictor's, and the corrector's less its centring term and that term's coefficient.
    grad_p: Vec<f64>,
    grad_c0: Vec<f64>,
    grad_c1: Vec<f64>,
    hdiag: Vec<f64>,
    /// Dynamics multipliers `pi_k` (N nx), their Newton value and the dynamics defects.
    pi: Vec<f64>,
    pi_new: Vec<f64>,
    e: Vec<f64>,
    /// Whether the workspace holds the multipliers of a previous solve.
    solved_once: bool,
    /// The interior point's solution while a polish is checked (`y`, `pi`, the rows'
    /// slacks and multipliers).
    y_keep: Vec<f64>,
    pi_keep: Vec<f64>,
    rows_keep: Vec<f64>,
    /// Which copy of the iteration runs (AVX where the CPU has it).
    isa: Isa,
}

/// A warm start that stalls — a step shorter than `STALL_STEP` — is abandoned, and so is one
/// whose mean complementarity exceeds `STALL_MU` (what a cold start gives a hard row:
/// multiplier 1, slack at least 1) before its first iteration. A warm start that meets a
/// changed active set blocks on rows whose slacks or multipliers it kept near zero, or starts
/// from the multipliers of rows the new QP moves far from their bounds: on the paper's saturating
/// sequence such solves took 20-42 iterations (steps of 1e-3 and below for ten iterations at
/// a time) where a cold start took 11-13 (the cold start has improved since: see
/// `Floors::COLD`). An abandoned warm start goes on from its own iterate, recentred
/// ([`Attempt::Recentred`]), and only if that fails too restarts cold. A larger `STALL_STEP`
/// abandons warm starts that would have recovered: on the saturating sequence (seed 2026)
/// about half of the warm starts whose first step is under 0.3 are abandoned, the others
/// converge in 8-10 iterations, and thresholds of 0.03, 0.06, 0.1 and 0.15 give p99
/// iterations 12, 14, 17 and 16 against 12.
const STALL_STEP: f64 = 0.01;
const STALL_MU: f64 = 1.0;

/// Iterations a warm start may take before it goes on recentred: the p99 of the warm solves
/// on the paper's saturating sequences is 7-12 iterations (thirteen seeds), so a warm start
/// that has not converged by then is meeting a changed active set with little room. Without the
/// budget (and with the warm steps of `WARM_STEP_CLOSER`), one QP in 1000 on two of twelve
/// seeds crawled on for 35-36 iterations at steps just over `STALL_STEP`; 10 and 8 gain
/// nothing over 12.
const WARM_BUDGET: usize = 12;

/// How many times closer to the boundary than [`IpmSettings::step_fraction`] a warm start's
/// steps go (at the default 0.995: 0.999). A warm start is near the optimum, and where its
/// steps get stuck at the boundary its fallbacks (`STALL_STEP`, `WARM_BUDGET`) catch it.
/// On the paper's saturating sequences (1000 QPs, thirteen seeds) warm iterations mean -1.3
/// to -3.7 %, median 5 on every seed (6 on two before), p99 within one of before; 0.999 for
/// every start also saves cold starts 1-1.5 % there, but then some cold solves of random QPs
/// (the Clarabel comparisons) fail to converge.
const WARM_STEP_CLOSER: f64 = 5.0;

/// Iterations a recentred warm start may take before the solve restarts cold: a cold start
/// takes 5-17 on the paper's saturating sequences (median 9-10), so a recentred start that
/// has not converged by then is no better than one.
const RECENTRE_BUDGET: usize = 16;

/// A predictor step shorter than this makes the corrector weight Mehrotra's second-order
/// term `dlam dt` (the complementarity the full predictor step would leave) by the squared
/// predictor step: at a step of a few per cent that term is the error of a step the iterate
/// cannot take, and it can make iterations alternate between a centring step and a blocked
/// predictor for good. On the paper's saturating sequences (cold starts, twelve seeds, 12000
/// QPs) one QP stalled so at `mu` ~5e-6 and ended at the iteration limit; with this none,
/// and the mean iterations fall by 0.7-1.8 % (dropping the term instead does the same; 0.2
/// instead of 0.1 the same). Warm starts go without: their short steps are what marks a
/// stalled warm start (`STALL_STEP`); with the weighting such starts crawl on (warm
/// iterations max 16-17 -> 24-25 on each of the three seeds tried).
const SHORT_AFFINE: f64 = 0.1;

/// Which start an interior-point run begins from; it decides the run's [`Rules`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Attempt {
    /// The cold start: up to `max_iterations`, never abandoned.
    Cold,
    /// The warm start: abandoned if it starts less centred than a cold start (`STALL_MU`),
    /// stalls (`STALL_STEP`) or has not converged within `WARM_BUDGET` iterations; its steps
    /// go closer to the boundary (`WARM_STEP_CLOSER`).
    Warm,
    /// An abandoned warm start's iterate with every slack, soft violation and multiplier
    /// lifted to at least 1 ([`Floors::RECENTRE`]): it keeps the warm start's primal point
    /// and the signs of its multipliers but is as well centred as a cold start. Abandoned if
    /// it stalls or takes more than `RECENTRE_BUDGET` iterations. On the paper's saturating
    /// sequence (1000 QPs, seed 2026; four other seeds alike) the warm iterations were median
    /// 7, p99 18, max 21 with a cold restart in its place, and are median 7, p99 14, max 20
    /// with it (p99 14-15, max 19-31 over the seeds): of the ~11 % of warm starts abandoned,
    /// seven in eight converge recentred in 5-12 iterations. (With the warm start's floors
    /// of now, `Floors::WARM`, and `WARM_STEP_CLOSER`: median 5, p99 12, max 14; a cold
    /// restart in its place p99 17 on the first 300 QPs, against 12.)
    ///
    /// Such a run starts at a mean complementarity of ~400 (the soft rows' multipliers are
    /// near their penalty `l1`) and needs 9-10 iterations, about what a cold start needs:
    /// that, not the warm attempt's 1-3 iterations before it, is why the saturating
    /// sequence's p99 is over twice its median (see ARCHITECTURE.md). Tried and not kept
    /// (saturating sequences, seeds 2026, 1, 3, 4, 5, 6): lifting every pair's product `lam t`
    /// to at least a quarter of the recentred mean (or to at least 100): p99 one lower on
    /// three seeds (12 -> 11), the maximum up to four higher on two.
    Recentred,
}

/// How an interior-point run goes, by its [`Attempt`]: every difference between the starts
/// is here.
#[derive(Debug, Clone, Copy)]
struct Rules {
    /// Iteration cap.
    cap: usize,
    /// Whether a step under `STALL_STEP` abandons the run.
    stall_check: bool,
    /// Whether a start less centred than `STALL_MU` abandons the run.
    centring_check: bool,
    /// Fraction of the distance to the boundary a step takes.
    fraction: f64,
    /// Whether a predictor step under `SHORT_AFFINE` weights the second-order term down.
    short_affine_guard: bool,
}

impl Attempt {
    /// The run's rules under the settings `s`.
    fn rules(self, s: &IpmSettings) -> Rules {
        let closer = 1.0 - (1.0 - s.step_fraction) / WARM_STEP_CLOSER;
        match self {
            Attempt::Cold => Rules {
                cap: s.max_iterations,
                stall_check: false,
                centring_check: false,
                fraction: s.step_fraction,
                short_affine_guard: true,
            },
            Attempt::Warm => Rules {
                cap: s.max_iterations.min(WARM_BUDGET),
                stall_check: true,
                centring_check: true,
                fraction: closer,
                short_affine_guard: false,
            },
            Attempt::Recentred => Rules {
                cap: s.max_iterations.min(RECENTRE_BUDGET),
                stall_check: true,
                centring_check: false,
                fraction: s.step_fraction,
                short_affine_guard: true,
            },
        }
    }
}

/// The polish's equation weight, relative to `1 +` the largest diagonal entry of the QP's
/// Hessians: large enough that each round of the method of multipliers shrinks the
/// equations' residuals about a thousandfold, small enough that the multipliers
/// `vh + rho (a'y - b)` carry no more than `rho` times the round-off of `a'y`.
const POLISH_WEIGHT: f64 = 1e3;

/// Rounds of the polish's method of multipliers (each one Riccati solve with the same
/// factorisation), and the equation residual (relative to `1 + |b|`) that ends them early.
/// Where the equations are well conditioned a round shrinks the residual about a thousandfold
/// and two or three rounds do; where the active rows are nearly dependent it shrinks only by
/// 0.4-0.6 per round (a random QP of the property tests, N 18, nx 6: 1e-8 to 1e-14 in 18 and
/// 28 rounds). With 6 rounds that polish ended at residuals of 2e-10, above the tight
/// tolerances, and was dropped, leaving the interior point's solution 2.6e-8 from the exact
/// one (1e-13 polished).
const POLISH_ROUNDS: usize = 30;
const POLISH_EXACT: f64 = 1e-14;

/// Role changes the polish tries before it keeps the interior point's solution.
const POLISH_ATTEMPTS: usize = 3;

/// Residuals of an iterate.
#[derive(Debug, Clone, Copy)]
struct Residuals {
    stationarity: f64,
    dynamics: f64,
    inequality: f64,
    mu: f64,
    /// The largest multiplier of a hard row.
    max_hard_multiplier: f64,
    /// `1 +` the largest term the stationarity residual is summed from (`H y + g`, `G' lam`,
    /// the dynamics multipliers): round-off in the residual is relative to it.
    scale: f64,
}

impl Residuals {
    /// Whether every residual meets its tolerance in `s` (the interior point's stopping test).
    fn converged(&self, s: &IpmSettings) -> bool {
        self.stationarity <= s.tol_stationarity * self.scale
            && self.dynamics <= s.tol_feasibility
            && self.inequality <= s.tol_feasibility
            && self.mu <= s.tol_complementarity
    }
}

impl RiccatiIpm {
    /// Sizes all memory for `dims`; `solve` allocates nothing afterwards.
    pub fn new(dims: &OcpDims, settings: IpmSettings) -> Result<Self, OcpError> {
        dims.validate()?;
        settings.validate()?;
        let (n, nx, nu) = (dims.n, dims.nx, dims.nu);
        let ylen = (n + 1) * (nx + nu);
        let rows = Rows::new(n, nx, nu, &dims.ng);
        let rows_keep = Vec::with_capacity(rows.saved_len());
        Ok(Self {
            dims: dims.clone(),
            settings,
            rows,
            kkt: Riccati::new(n, nx, nu),
            y: zeros(ylen),
            dy: zeros(ylen),
            hyg: zeros(ylen),
            glam: zeros(ylen),
            res: zeros(ylen),
            grad: zeros(ylen),
            grad_p: zeros(ylen),
            grad_c0: zeros(ylen),
            grad_c1: zeros(ylen),
            hdiag: zeros(ylen),
            pi: zeros(n * nx),
            pi_new: zeros(n * nx),
            e: zeros(n * nx),
            solved_once: false,
            y_keep: zeros(ylen),
            pi_keep: zeros(n * nx),
            rows_keep,
            isa: Isa::detect(),
        })
    }

    /// The settings.
    pub fn settings(&self) -> &IpmSettings {
        &self.settings
    }

    /// Replaces the settings (validated).
    pub fn set_settings(&mut self, settings: IpmSettings) -> Result<(), OcpError> {
        settings.validate()?;
        self.settings = settings;
        Ok(())
    }

    /// Shifts the kept row multipliers one stage forward (stage k takes stage k+1's, the
    /// last input stage keeps its own) for a receding-horizon warm start; pair it with
    /// [`OcpQpSol::shift`] (the primal start and the dynamics multipliers come from the
    /// solution). Rows must have the same structure at every input stage (as in an MPC);
    /// where a stage's row count differs, that stage is left as it is.
    pub fn shift(&mut self) {
        self.rows.shift();
    }

    /// Solves `qp`, writing the solution into `sol` (whose primal part is the start point when
    /// `warm_start` is set). Errors only on mismatched dimensions; everything else is a status.
    pub fn solve(&mut self, qp: &OcpQp, sol: &mut OcpQpSol) -> Result<SolveInfo, OcpError> {
        #[cfg(feature = "std")]
        let start = std::time::Instant::now();
        let d = &self.dims;
        if qp.dims != *d || !qp.shapes_match() || !sol.fits(d) {
            return Err(OcpError::DimsMismatch);
        }
        let mut info = match (d.nx, d.nu) {
            (4, 2) => self.solve_sized(Sz::<4, 2>::new(4, 2), qp, sol),
            (nx, nu) => self.solve_sized(Sz::<0, 0>::new(nx, nu), qp, sol),
        };
        info.objective = self.objective();
        #[cfg(feature = "std")]
        {
            info.solve_time_us = start.elapsed().as_secs_f64() * 1e6;
        }
        Ok(info)
    }

    /// The solve with the stage sizes `sz`: its result in `sol`, its objective left to the
    /// caller.
    fn solve_sized<const NX: usize, const NU: usize>(
        &mut self,
        sz: Sz<NX, NU>,
        qp: &OcpQp,
        sol: &mut OcpQpSol,
    ) -> SolveInfo {
        let warm = self.settings.warm_start;
        self.setup(sz, qp, sol, warm);
        let first = if warm { Attempt::Warm } else { Attempt::Cold };
        self.kkt.prepare(sz, qp);
        let cap = self.settings.max_iterations;
        let mut info = self.iterate(sz, qp, first, cap);
        // A warm start can leave the iterate badly centred (it stalls, or does not converge):
        // go on from its iterate recentred, then fall back to a cold start (documented on
        // `IpmSettings::warm_start`). Iterations add up, and all of them together stay within
        // `max_iterations`: an attempt gets what the earlier ones left.
        for next in [Attempt::Recentred, Attempt::Cold] {
            let abandoned = matches!(
                info.status,
                SolveStatus::MaxIterations | SolveStatus::NumericalError
            );
            let spent = info.iterations;
            if !warm || !abandoned || spent >= cap {
                break;
            }
            if next == Attempt::Recentred {
                if !self.y.iter().chain(&self.pi).all(|v| v.is_finite()) {
                    continue;
                }
                self.rows.start_point(&self.y, Floors::RECENTRE, true);
            } else {
                self.setup(sz, qp, sol, false);
            }
            info = self.iterate(sz, qp, next, cap - spent);
            info.iterations += spent;
        }
        if self.settings.polish && info.status == SolveStatus::Solved {
            self.polish(sz, qp, &mut info);
        }
        self.write_solution(sz, sol);
        info
    }

    /// The method of multipliers on the polish's equations (each round one Riccati solve with
    /// one factorisation, linearised at the iterate `y`: the QP is quadratic, so exact); the
    /// polished point in `dy`, its dynamics multipliers in `pi_new`; `false` if the
    /// factorisation fails.
    fn polish_rounds<const NX: usize, const NU: usize>(
        &mut self,
        sz: Sz<NX, NU>,
        qp: &OcpQp,
        rho: f64,
    ) -> bool {
        for round in 0..POLISH_ROUNDS {
            self.grad.copy_from_slice(&self.hyg);
            self.rows
                .polish_system(&self.y, rho, &mut self.hdiag, &mut self.grad);
            if round == 0
                && !self.kkt.factorize(
                    sz,
                    qp,
                    &self.hdiag,
                    &self.rows,
                    self.settings.regularization,
                )
            {
                return false;
            }
            self.kkt
                .solve(sz, qp, &self.grad, &self.e, &mut self.dy, &mut self.pi_new);
            // The subproblem's solution in `dy` (free once the step is known).
            for (d, y) in self.dy.iter_mut().zip(&self.y) {
                *d += y;
            }
            if self.rows.polish_update(&self.dy, rho) <= POLISH_EXACT {
                break;
            }
        }
        true
    }

    /// Polishes the solved iterate (see [`IpmSettings::polish`]): the Newton system of
    /// [`Rows::polish_system`] at `y` (whose `H y + g` and dynamics defects the last
    /// residuals left in `hyg` and `e`), solved with the Riccati recursion; the polished point
    /// replaces the iterate if its rows keep their roles and its residuals meet every
    /// tolerance, otherwise the iterate stays as it was.
    fn polish<const NX: usize, const NU: usize>(
        &mut self,
        sz: Sz<NX, NU>,
        qp: &OcpQp,
        info: &mut SolveInfo,
    ) {
        let s = self.settings;
        let (nx, nu) = (sz.nx(), sz.nu());
        let hmax = qp.stages.iter().fold(0.0f64, |m, st| {
            let q = (0..nx).fold(m, |m, i| m.max(st.q_mat[(i, i)].abs()));
            (0..st.r_mat.nrows().min(nu)).fold(q, |m, i| m.max(st.r_mat[(i, i)].abs()))
        });
        let rho = POLISH_WEIGHT * (1.0 + hmax);
        self.rows.polish_begin(rho);
        let (tol_p, tol_d) = (s.tol_feasibility, s.tol_stationarity);
        for attempt in 0..POLISH_ATTEMPTS {
            let finite = self.polish_rounds(sz, qp, rho)
                && self.dy.iter().chain(&self.pi_new).all(|v| v.is_finite());
            if finite && self.rows.polish_accepts(&self.dy, tol_p, tol_d) {
                break;
            }
            // A weakly active row the iterate misjudged: change the roles the polished point
            // contradicts and polish again (a step of an active-set method).
            if !finite
                || attempt + 1 == POLISH_ATTEMPTS
                || !self.rows.polish_flip(&self.dy, rho, tol_p, tol_d)
            {
                return;
            }
        }
        self.y_keep.copy_from_slice(&self.y);
        self.pi_keep.copy_from_slice(&self.pi);
        self.rows.save(&mut self.rows_keep);
        self.y.copy_from_slice(&self.dy);
        self.pi.copy_from_slice(&self.pi_new);
        self.rows.polish_commit(&self.y);
        let r = self.residuals(sz, qp);
        if r.converged(&s) {
            info.res_stationarity = r.stationarity;
            info.res_dynamics = r.dynamics;
            info.res_inequality = r.inequality;
            info.mu = r.mu;
        } else {
            self.y.copy_from_slice(&self.y_keep);
            self.pi.copy_from_slice(&self.pi_keep);
            self.rows.restore(&self.rows_keep);
            // `hyg` again at the iterate (the objective reads it).
            self.residuals(sz, qp);
        }
    }

    /// Builds the rows, the start point and the multipliers.
    fn setup<const NX: usize, const NU: usize>(
        &mut self,
        sz: Sz<NX, NU>,
        qp: &OcpQp,
        sol: &OcpQpSol,
        warm: bool,
    ) {
        let (n, nx, nu, ny) = (self.dims.n, sz.nx(), sz.nu(), sz.ny());
        self.rows.build(qp, ny);
        self.y[nu..ny].copy_from_slice(qp.x0.as_slice());
        // Primal start: the warm start, or zero inputs rolled out through the dynamics. (The
        // warm inputs rolled out from the new `x0` instead, a start without dynamics defects,
        // cost the saturating sequence iterations: median 5 -> 7, or 6 rolling out only the
        // first one to six stages, though p99 12 -> 10-11.)
        for k in 0..n {
            let (cur, next) = self.y[k * ny..(k + 2) * ny].split_at_mut(ny);
            let pi = &mut self.pi[k * nx..(k + 1) * nx];
            if warm {
                cur[..nu].copy_from_slice(&sol.u[k].as_slice()[..nu]);
                next[nu..ny].copy_from_slice(&sol.x[k + 1].as_slice()[..nx]);
                pi.copy_from_slice(&sol.pi[k].as_slice()[..nx]);
            } else {
                cur[..nu].fill(0.0);
                let st = &qp.stages[k];
                let xn = &mut next[nu..];
                xn.copy_from_slice(st.c.as_slice());
                add_dynamics(st.a.as_slice(), st.b.as_slice(), &cur[nu..], &cur[..nu], xn);
                pi.fill(0.0);
            }
        }
        // A warm start keeps the previous solve's multipliers (when the rows are the same) and
        // moves slacks and multipliers a little away from zero.
        // Without multipliers to reuse (the first solve) the start is centred like a cold one.
        let reuse = warm && self.solved_once;
        let floors = if reuse { Floors::WARM } else { Floors::COLD };
        self.rows.start_point(&self.y, floors, reuse);
        self.solved_once = true;
    }

    /// Residuals at the current iterate (fills `hyg`, `glam`, `res`, `e` and the rows'
    /// residuals).
    #[inline(always)]
    fn residuals<const NX: usize, const NU: usize>(
        &mut self,
        sz: Sz<NX, NU>,
        qp: &OcpQp,
    ) -> Residuals {
        let (n, nx, ny) = (self.dims.n, sz.nx(), sz.ny());
        for k in 0..=n {
            let blk = k * ny..(k + 1) * ny;
            let (h, g) = self.kkt.stage_cost(k, ny);
            hessian_times(sz, h, g, &self.y[blk.clone()], &mut self.hyg[blk]);
        }
        self.glam.fill(0.0);
        let rr = self.rows.residuals(
            &self.y,
            &mut self.glam,
            &mut self.hdiag,
            &mut self.grad_p,
            &mut self.grad_c1,
        );
        for ((r, h), g) in self.res.iter_mut().zip(&self.hyg).zip(&self.glam) {
            *r = h + g;
        }
        let mut dynamics: f64 = 0.0;
        for k in 0..n {
            let re = dynamics_residual(
                sz,
                &qp.stages[k],
                self.kkt.dynamics_transposed(k, ny, nx),
                &self.pi[k * nx..(k + 1) * nx],
                &self.y[k * ny..(k + 2) * ny],
                &mut self.res[k * ny..(k + 2) * ny],
                &mut self.e[k * nx..(k + 1) * nx],
            );
            dynamics = dynamics.max(re);
        }
        let free = free_parts(n, nx, sz.nu());
        let (stationarity, scale) = stationarity_and_scale(&self.res, &self.hyg, &self.glam, free);
        let stationarity = stationarity.max(rr.soft_stationarity);
        Residuals {
            stationarity,
            dynamics,
            inequality: rr.inequality,
            mu: if rr.pairs > 0 {
                rr.comp / rr.pairs as f64
            } else {
                0.0
            },
            max_hard_multiplier: rr.max_hard_multiplier,
            scale,
        }
    }

    /// The Farkas test: normalised multipliers with `G'lam + E'pi ~ 0` and `h'lam + f'pi < 0`;
    /// `max_hard_multiplier` the largest hard row's multiplier (from the residuals).
    fn infeasibility_certificate(&self, qp: &OcpQp, max_hard_multiplier: f64) -> bool {
        let scale = self
            .pi
            .iter()
            .fold(max_hard_multiplier, |m, v| m.max(v.abs()));
        if scale.is_nan() || scale <= 1.0 {
            return false;
        }
        let tol = self.settings.tol_infeasibility * scale;
        let d = &self.dims;
        for j in free_parts(d.n, d.nx, d.nu).into_iter().flatten() {
            // res - (H y + g) = G'lam + E'pi.
            if (self.res[j] - self.hyg[j]).abs() > tol || self.hyg[j].abs() > tol {
                return false;
            }
        }
        let nx = self.dims.nx;
        let mut value = self.rows.bound_dot_multipliers(&self.y, self.dims.nu);
        for (k, st) in qp.stages[..self.dims.n].iter().enumerate() {
            let pi = &self.pi[k * nx..(k + 1) * nx];
            value -= pi.iter().zip(st.c.iter()).map(|(p, c)| p * c).sum::<f64>();
            if k == 0 {
                for (i, p) in pi.iter().enumerate() {
                    let ax: f64 = (0..nx).map(|j| st.a[(i, j)] * qp.x0[j]).sum();
                    value -= p * ax;
                }
            }
        }
        value < -tol
    }

    /// The primal Newton step into `dy` and `pi_new`: the predictor's (`centring` `None`) or
    /// the corrector's with the centring target.
    #[inline(always)]
    fn newton_step<const NX: usize, const NU: usize>(
        &mut self,
        sz: Sz<NX, NU>,
        qp: &OcpQp,
        centring: Option<f64>,
    ) {
        let hg = self.hyg.iter().zip(&self.glam);
        match centring {
            None => {
                for ((g, (h, l)), p) in self.grad.iter_mut().zip(hg).zip(&self.grad_p) {
                    *g = h + l + p;
                }
            }
            Some(target) => {
                let c = self.grad_c0.iter().zip(&self.grad_c1);
                for ((g, (h, l)), (c0, c1)) in self.grad.iter_mut().zip(hg).zip(c) {
                    *g = h + l + (c0 + target * c1);
                }
            }
        }
        self.kkt
            .solve(sz, qp, &self.grad, &self.e, &mut self.dy, &mut self.pi_new);
    }

    /// One interior-point run from the current iterate, of at most `budget` iterations, in
    /// the copy of the kernels [`Isa`] picks.
    fn iterate<const NX: usize, const NU: usize>(
        &mut self,
        sz: Sz<NX, NU>,
        qp: &OcpQp,
        attempt: Attempt,
        budget: usize,
    ) -> SolveInfo {
        let isa = self.isa;
        isa.run(Iterate {
            ipm: self,
            sz,
            qp,
            attempt,
            budget,
        })
    }

    /// The body of [`iterate`](Self::iterate).
    #[inline(always)]
    fn iterate_body<const NX: usize, const NU: usize>(
        &mut self,
        sz: Sz<NX, NU>,
        qp: &OcpQp,
        attempt: Attempt,
        budget: usize,
    ) -> SolveInfo {
        let s = self.settings;
        let mut rules = attempt.rules(&s);
        rules.cap = rules.cap.min(budget);
        let mut info = SolveInfo {
            status: SolveStatus::MaxIterations,
            iterations: 0,
            res_stationarity: f64::INFINITY,
            res_dynamics: f64::INFINITY,
            res_inequality: f64::INFINITY,
            mu: f64::INFINITY,
            objective: f64::NAN,
            solve_time_us: 0.0,
        };
        for it in 0..=rules.cap {
            let r = self.residuals(sz, qp);
            info.res_stationarity = r.stationarity;
            info.res_dynamics = r.dynamics;
            info.res_inequality = r.inequality;
            info.mu = r.mu;
            info.iterations = it;
            if ![r.stationarity, r.dynamics, r.inequality, r.mu]
                .iter()
                .all(|v| v.is_finite())
            {
                info.status = SolveStatus::NumericalError;
                return info;
            }
            if r.converged(&s) {
                info.status = SolveStatus::Solved;
                return info;
            }
            if rules.centring_check && it == 0 && r.mu > STALL_MU {
                // A warm start less centred than a cold one: abandoned.
                return info;
            }
            if self.infeasibility_certificate(qp, r.max_hard_multiplier) {
                info.status = SolveStatus::PrimalInfeasible;
                return info;
            }
            if self.y.iter().any(|v| v.abs() > 1e12) {
                info.status = SolveStatus::DualInfeasible;
                return info;
            }
            if it == rules.cap {
                break;
            }
            if !self
                .kkt
                .factorize(sz, qp, &self.hdiag, &self.rows, s.regularization)
            {
                info.status = SolveStatus::NumericalError;
                return info;
            }
            // Predictor (affine scaling).
            self.newton_step(sz, qp, None);
            let (alpha_aff, mu_aff) = self.rows.predictor_step(&self.dy, &mut self.grad_c0, 1.0);
            if rules.short_affine_guard && alpha_aff < SHORT_AFFINE {
                // Mehrotra's second-order term at the step the predictor can take.
                self.rows.restore_predictor();
                self.rows
                    .predictor_step(&self.dy, &mut self.grad_c0, alpha_aff * alpha_aff);
            }
            let sigma = if r.mu > 0.0 {
                let ratio = mu_aff / r.mu;
                (ratio * ratio * ratio).clamp(0.0, 1.0)
            } else {
                0.0
            };
            // Corrector. The centring target never drops below a tenth of the complementarity
            // tolerance: pushing mu further only ill-conditions the Newton systems.
            let target = (sigma * r.mu).max(0.1 * s.tol_complementarity);
            self.newton_step(sz, qp, Some(target));
            let alpha = (rules.fraction * self.rows.corrector_step(&self.dy, target)).min(1.0);
            if alpha.is_nan() || alpha <= 0.0 {
                info.status = SolveStatus::NumericalError;
                return info;
            }
            if rules.stall_check && alpha < STALL_STEP {
                // A stalled warm start ends like a capped one: the caller starts again.
                info.iterations = it + 1;
                return info;
            }
            for (y, dy) in self.y.iter_mut().zip(&self.dy) {
                *y += alpha * dy;
            }
            for (p, pn) in self.pi.iter_mut().zip(&self.pi_new) {
                *p += alpha * (pn - *p);
            }
            self.rows.update(alpha);
        }
        info
    }

    /// The objective at the iterate, from `H y + g` of the last residuals (always evaluated at
    /// the iterate returned): `1/2 y'H y + g'y = 1/2 y'(H y + g) + 1/2 g'y` (the terminal
    /// stage's padding adds zeros), plus the soft rows' penalties.
    fn objective(&self) -> f64 {
        let g = self.kkt.gradients();
        let quad: f64 = (self.y.iter().zip(&self.hyg).zip(g))
            .map(|((y, h), g)| y * (h + g))
            .sum();
        0.5 * quad + self.rows.soft_penalty(&self.y)
    }

    /// Copies the iterate into `sol` (with the loop lengths of `sz`).
    fn write_solution<const NX: usize, const NU: usize>(&self, sz: Sz<NX, NU>, sol: &mut OcpQpSol) {
        let (n, nx, nu, ny) = (self.dims.n, sz.nx(), sz.nu(), sz.ny());
        for (k, x) in sol.x.iter_mut().enumerate() {
            x.as_mut_slice()[..nx].copy_from_slice(&self.y[k * ny + nu..(k + 1) * ny]);
        }
        for k in 0..n {
            sol.u[k].as_mut_slice()[..nu].copy_from_slice(&self.y[k * ny..k * ny + nu]);
            sol.pi[k].as_mut_slice()[..nx].copy_from_slice(&self.pi[k * nx..(k + 1) * nx]);
        }
    }
}

/// The entries of the stacked `y` that are variables, in order: stage 0's `u` (`x_0` is
/// fixed), stages 1..N-1 whole, the terminal `x` (its `u` part is padding).
#[inline(always)]
fn free_parts(n: usize, nx: usize, nu: usize) -> [core::ops::Range<usize>; 3] {
    let ny = nx + nu;
    [0..nu, ny..n * ny, n * ny + nu..(n + 1) * ny]
}

/// The largest `|r_j|` and the largest `1 + max(|h_j|, |g_j|, |r_j - h_j - g_j|)` (at least
/// 0 and 1) over the entries `j` in `parts` of the stationarity residual `r`, `h = H y + g`
/// and `g = G' lam`; four lane maxima at a time (the loop vectorises; `max` is independent of
/// the order, so the result is that of one running maximum).
#[inline(always)]
fn stationarity_and_scale(
    r: &[f64],
    h: &[f64],
    g: &[f64],
    parts: [core::ops::Range<usize>; 3],
) -> (f64, f64) {
    let term = |r: f64, h: f64, g: f64| 1.0 + h.abs().max(g.abs()).max((r - h - g).abs());
    let (mut st, mut sc) = ([0.0f64; 4], [1.0f64; 4]);
    for part in parts {
        let (r, h, g) = (&r[part.clone()], &h[part.clone()], &g[part]);
        let (mut rc, mut hc, mut gc) = (r.chunks_exact(4), h.chunks_exact(4), g.chunks_exact(4));
        for ((r, h), g) in (&mut rc).zip(&mut hc).zip(&mut gc) {
            for l in 0..4 {
                st[l] = st[l].max(r[l].abs());
                sc[l] = sc[l].max(term(r[l], h[l], g[l]));
            }
        }
        let rest = rc
            .remainder()
            .iter()
            .zip(hc.remainder())
            .zip(gc.remainder());
        for ((&r, &h), &g) in rest {
            st[0] = st[0].max(r.abs());
            sc[0] = sc[0].max(term(r, h, g));
        }
    }
    let fold = |v: [f64; 4]| v.iter().fold(v[0], |m, x| m.max(*x));
    (fold(st), fold(sc))
}

/// [`RiccatiIpm::iterate`] as a [`Kernel`].
struct Iterate<'a, const NX: usize, const NU: usize> {
    ipm: &'a mut RiccatiIpm,
    sz: Sz<NX, NU>,
    qp: &'a OcpQp,
    attempt: Attempt,
    budget: usize,
}

impl<const NX: usize, const NU: usize> Kernel for Iterate<'_, NX, NU> {
    type Out = SolveInfo;
    #[inline(always)]
    fn run(self) -> SolveInfo {
        self.ipm
            .iterate_body(self.sz, self.qp, self.attempt, self.budget)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The AVX copy of the iteration gives bit-identical solutions to the baseline copy (the
    /// same operations in the same order, four lanes at a time instead of two), on the
    /// paper's saturating sequence (warm-started, the compile-time-sized kernels, many
    /// active rows) and on random 3-state QPs with general rows and soft bounds (run-time
    /// sizes). On a CPU without AVX both solvers run the baseline copy and the test says so.
    #[test]
    fn avx_and_baseline_copies_give_identical_solutions() {
        use crate::test_fixtures::assert_copies_agree;
        use crate::OcpSolver;
        let settings = IpmSettings {
            warm_start: true,
            ..IpmSettings::realtime()
        };
        let new = |d: &OcpDims| RiccatiIpm::new(d, settings).unwrap();
        Isa::note_if_baseline_only();
        let pair = |d: &OcpDims| -> (Box<dyn OcpSolver>, Box<dyn OcpSolver>) {
            let mut base = new(d);
            base.isa = Isa::baseline();
            (Box::new(new(d)), Box::new(base))
        };
        assert_copies_agree(pair, true, 3, 700..720);
    }
}
