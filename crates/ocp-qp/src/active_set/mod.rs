//! `ActiveSetSolver`: a dual active-set method (Goldfarb-Idnani) on the condensed QP, reached
//! through the stage structure (a Riccati factorisation cached while the matrices stay the
//! same, rollouts), with the working set carried from solve to solve.
//!
//! Written by hand because no crate does this for OCP-QPs in Rust without allocating (DAQP and
//! qpOASES, the methods it follows, are C/C++).
//!
//! # Method
//! The states are eliminated ([`condense`]): `min 1/2 U'H U + g'U` over the inputs `U`
//! (`nv = N nu`) with rows `lo_i <= a_i'U + a0_i <= hi_i`. `prepare` (matrices only, done when
//! they change: every re-linearisation of an MPC) factors the Riccati recursion of the stage
//! matrices, `O(N (nx + nu)^3)`. A solve then
//!
//! 1. computes the unconstrained minimiser `U* = -H^-1 g` by the recursion's vector pass
//!    (`O(N nx (nx + nu))`, with the states);
//! 2. starts from the working set of the previous solve — kept in place by default, and then
//!    still factored (`O(len^2)` to restart), or shifted one stage
//!    ([`ActiveSetSettings::shift_working_set`], refactored, `O(len^3)`) — re-solving its
//!    equality system and repairing entries whose multipliers have the wrong sign, one per
//!    round (`O(len^2)`): the first to turn invalid on the straight path from the previous
//!    solution's multipliers to the re-solved ones leaves (or, a soft row, changes mode; a
//!    second change removes it, so the repair ends): a dual-feasible start, whatever the
//!    previous set was, that keeps the rows a transition does not touch;
//! 3. repeatedly adds the violated row `p` of the largest normalised violation
//!    `viol_p / sqrt(G_pp)` (its step alone raises the dual objective by `viol_p^2 / 2 G_pp`,
//!    the most of any row: Goldfarb and Idnani's choice; on the paper's saturating sequence
//!    the slowest warm solve took 28 steps with violations relative to `1 + |bound|`, 18 with
//!    this, and 20 fewer steps in all): the multipliers of the working rows move along
//!    `dmu = -K^-1 G_Wp` and `U` along `dU = -(w_p + sum_W dmu_t w_t)` (signed), with a ratio
//!    test for the first event — `p` satisfied (added), a working multiplier reaching zero
//!    (that row leaves), a soft row reaching its exact-penalty threshold `l1` (it turns elastic,
//!    or with `l2 = 0` its multiplier stays at `l1`) or leaving it. A step costs `O(len^2)` on
//!    the multipliers (the Cholesky factor of `K = S G_WW S + diag(rho)` is kept up to date by
//!    `O(len^2)` appends, removals and rank-one mode changes, [`working_set`]). The other rows
//!    the same scan found violated enter next, in the same order, each if still
//!    violated — its violation updated from the Gram entries of the working rows whose
//!    multipliers moved (`O(len)`); then `U` is recomputed from the multipliers (`O(len nv)`),
//!    the row values by a rollout, and the rows scanned again. (On the paper's saturating
//!    sequence this takes a few more iterations than a fresh scan before every entering row,
//!    but 3 % fewer instructions, and the cold first QP 20 % fewer.) A row's `w_i = H^-1 a_i`
//!    (a Riccati solve) and Gram column `G e_i = A w_i` (a rollout) are computed once per
//!    `prepare`, in `prepare` for the rows of the kept working set (for every row with
//!    [`ActiveSetSettings::gram_in_prepare`], and before a solver's first solve), else when a
//!    scan first finds the row violated.
//!
//! A row whose `a_p` lies in the span of the hard working rows (`K`'s pivot vanishes) moves the
//! multipliers only; if none can decrease the QP is primal infeasible (Goldfarb-Idnani's test).
//! Each step increases the dual objective, so the method terminates; the worst case is
//! exponential in theory (as every active-set method), and `max_iterations` bounds the time: a
//! capped solve returns status `MaxIterations` with the last iterate, which satisfies the rows of
//! its working set and violates the others by `res_inequality`.
//!
//! Soft state bounds (penalty `l1 s + 1/2 l2 s^2`) are handled in the dual: the multiplier of a
//! soft row is `mu <= l1` while the bound holds, and `viol = (mu - l1) / l2` beyond (the
//! regularised row of [`Mode::Elastic`]); with `l2 = 0` the multiplier is capped at `l1`.
//!
//! Needs a positive definite `H` (true whenever every `R_k` is positive definite and the stage
//! Hessians are positive semi-definite); otherwise the status is `NumericalError`.

mod bounds;
mod condense;
mod riccati;
mod working_set;

use crate::error::OcpError;
use crate::mem::zeros;
use crate::problem::{OcpDims, OcpQp};
use crate::simd::Kernel;
use crate::sized::Sz;
use crate::solution::{OcpQpSol, SolveInfo, SolveStatus};
use alloc::vec;
use alloc::vec::Vec;
use bounds::{for_each_outside, Bounds};
use condense::{Condensed, RowInfo, RowKind, Scratch, Vectors};
use working_set::{Mode, WorkingSet, PUSH_PIVOT};

/// Settings of [`ActiveSetSolver`]: a plain struct with documented defaults and `validate()`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ActiveSetSettings {
    /// A row counts as violated when it is off by more than this, relative to `1 + |bound|`
    /// (default 1e-10).
    pub tol_primal: f64,
    /// Iteration (ratio-test step) limit (default 10000: a cold start on a large, heavily
    /// constrained QP can take a thousand); the bounded-time mode of an embedded controller
    /// sets it low and treats `MaxIterations` as a failed solve.
    pub max_iterations: usize,
    /// Start from the working set of the previous solve (default true; always safe: the start
    /// is made dual feasible first).
    pub warm_start: bool,
    /// Also compute the costates `pi`, the stationarity residual and the objective (default
    /// true). Off, those are NaN and a solve saves two passes over the horizon: for a
    /// controller that only applies `u_0`.
    pub full_solution: bool,
    /// Whether [`shift`](ActiveSetSolver::shift) moves the kept working set one stage on
    /// (stage `k` takes stage `k + 1`'s rows, the last stage's repeated) or keeps it where it
    /// is (default false). Kept in place, the working set is still factored when the next
    /// solve starts, and a constraint pattern that stands still in the horizon — a torque held
    /// at its limit over the first stages, step after step — is right at once: on the
    /// saturating sequence of the paper's QP the median is 0 iterations in place and 9
    /// shifted. Shifting suits patterns fixed in time (a limit approaching one stage a step).
    pub shift_working_set: bool,
    /// Whether `prepare` computes the Gram column (and `w_i`, one Riccati solve) of every row
    /// with a finite bound, or only those of the rows the kept working set makes likely
    /// (default false). On, a solve never runs a Riccati solve for a row it meets: a solve
    /// just after a re-linearisation that brings many rows in takes up to a third less time
    /// (the cold first QP of the paper's saturating sequence, 76 working rows at its solution:
    /// ~118 against ~80 us), so the solve time depends less on what changed; `prepare` then costs
    /// `O(m N nx (nx + nu))` more (on the paper's QP, 120 rows: ~65 us on this project's test
    /// machine). Off suits an MPC whose constraints are seldom active (the built-in scenarios:
    /// never), where those columns would go unused. A row whose column is missing (its bounds
    /// were infinite at `prepare`) gets it when a scan first finds the row violated.
    ///
    /// Either way, a solver's `prepare`s before its first solve compute every column: that
    /// solve starts cold, with no working set to go by, and a cold start on a QP with active
    /// constraints meets most rows (the paper's saturating QP: 78 of 120 enter). This is the
    /// preparation phase's work moved out of the first feedback step, once per solver: on that
    /// QP the first solve takes ~80 us instead of ~118 us, its `prepare` ~70-90 us instead
    /// of ~20 us.
    pub gram_in_prepare: bool,
}

impl Default for ActiveSetSettings {
    fn default() -> Self {
        Self {
            tol_primal: 1e-10,
            max_iterations: 10_000,
            warm_start: true,
            full_solution: true,
            shift_working_set: false,
            gram_in_prepare: false,
        }
    }
}

impl ActiveSetSettings {
    /// Checks ranges: tolerance in (0, 1), at least one iteration.
    pub fn validate(&self) -> Result<(), OcpError> {
        if !(self.tol_primal > 0.0 && self.tol_primal < 1.0) {
            return Err(OcpError::Settings(alloc::format!(
                "tol_primal = {}: must be in (0, 1)",
                self.tol_primal
            )));
        }
        if self.max_iterations == 0 {
            return Err(OcpError::Settings("max_iterations must be >= 1".into()));
        }
        Ok(())
    }
}

/// The largest violation of a hard row, relative to `1 + |bound|`, a `Solved` answer may have
/// (the iterations enforce `tol_primal` on the rows they test; the working rows are exact up to
/// the conditioning of their system). Beyond it the status is `NumericalError`.
const SOLVED_VIOLATION: f64 = 1e-6;

/// How exactly the working rows must hold after ratio-test steps for the closing re-solve to
/// be skipped (relative to `1 + |bound|`; see `working_rows_exact`).
const EXACT_ROWS: f64 = 1e-11;

/// What a repair round of the warm start found.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Repair {
    /// Every entry valid: the start is dual feasible.
    Valid,
    /// Entries fixed; the factor is up to date.
    Changed,
    /// A factor update failed: the working set must be refactored.
    Broken,
}

/// Membership of a row in the working set.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Member {
    Out,
    Working,
    /// A soft row with `l2 = 0` whose multiplier sits at `l1` (its violation is paid for).
    Capped,
}

/// What ended a ratio-test step.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Event {
    /// The entering row is satisfied: it joins the working set.
    Full,
    /// The entering soft row's multiplier reached `l1`.
    EnteringAtL1,
    /// Working entry `t`'s multiplier reached zero: it leaves.
    Leave(usize),
    /// Working soft entry `t` reached `l1` from below.
    ToPenalty(usize),
    /// Working elastic entry `t` fell back to `l1`.
    ToHard(usize),
    /// Capped row (index into the capped list) is satisfied again.
    Uncap(usize),
}

/// What one pass over every row found (see [`ActiveSetSolver::scan`]).
#[derive(Debug, Clone, Copy, Default)]
struct Scan {
    /// The row outside the working set (violated by more than `tol_primal` relative to
    /// `1 + |bound|`) of the largest normalised violation (see [`ActiveSetSolver::scan`]),
    /// its side and violation.
    enter: Option<(usize, f64, f64)>,
    /// The largest violation of a hard row (absolute, >= 0).
    res_hard: f64,
    /// Whether every hard row holds to `SOLVED_VIOLATION` relative to `1 + |bound|`.
    hard_hold: bool,
    /// Whether every row value is a number.
    no_nan: bool,
}

/// Bounds of a row at solve time.
#[derive(Debug, Clone, Copy)]
struct RowBounds {
    lo: f64,
    hi: f64,
    /// Soft penalty (`l1 = inf` for a hard row).
    l1: f64,
    l2: f64,
}

impl RowBounds {
    fn bound(&self, side: f64) -> f64 {
        if side > 0.0 {
            self.hi
        } else {
            self.lo
        }
    }
    fn soft(&self) -> bool {
        self.l1.is_finite()
    }
    fn rho(&self, mode: Mode) -> f64 {
        match mode {
            Mode::Hard => 0.0,
            Mode::Elastic => 1.0 / self.l2,
        }
    }
}

/// The dual active-set solver for one set of dimensions (see the module docs).
#[derive(Debug, Clone)]
pub struct ActiveSetSolver {
    dims: OcpDims,
    settings: ActiveSetSettings,
    cond: Condensed,
    buf: Scratch,
    /// The vectors and the rows' bounds of the QP being solved.
    vecs: Vectors,
    bounds: Bounds,
    ws: WorkingSet,
    member: Vec<Member>,
    /// Capped rows and their sides.
    capped: Vec<(usize, f64)>,
    /// Unconstrained minimiser, its states and general rows' values; current iterate and
    /// step. (Only general rows have stored values, packed stage by stage: a box row's value
    /// is an entry of the inputs or states, [`Condensed::value`].)
    ustar: Vec<f64>,
    xstar: Vec<f64>,
    vstar: Vec<f64>,
    u: Vec<f64>,
    du: Vec<f64>,
    /// General rows' values at `u`; rates of the capped rows' violations; states at `u`.
    v: Vec<f64>,
    dv: Vec<f64>,
    x: Vec<f64>,
    /// Per working entry: Gram column of the entering row, then `dmu`.
    col: Vec<f64>,
    dmu: Vec<f64>,
    /// The working multipliers before the last [`solve_multipliers`](Self::solve_multipliers):
    /// where the repair's path starts.
    mu0: Vec<f64>,
    /// The forward-solved right-hand side `L^-1 b` of the last `solve_multipliers` at `U*`,
    /// and whether it is of this solve: its entries before `ws.stable` are still valid.
    fwd: Vec<f64>,
    fwd_valid: bool,
    /// Rows whose mode a repair of this solve changed (a second change removes them instead).
    flipped: Vec<bool>,
    /// The rows the last scan found violated (outside the working set): row, side, violation
    /// and normalised violation `viol / sqrt(G_ii)`, the first `ncand` of a buffer of `m`;
    /// the working rows at that scan and their signed multipliers `s mu` (by row), from which
    /// a candidate's violation is updated after other rows entered (see [`Self::add_more`]).
    cand: Vec<(usize, f64, f64, f64)>,
    ncand: usize,
    scan_rows: Vec<usize>,
    c_scan: Vec<f64>,
    /// Columns of the Gram matrix `G = A H^-1 A'` (m x m), computed in `prepare` or when a scan
    /// first finds the row violated after it (with its `w_i`, one Riccati solve each) and
    /// reused until the next.
    gcol: Vec<f64>,
    gvalid: Vec<bool>,
    /// Violations of the capped rows during a step sequence.
    cviol: Vec<f64>,
    /// Row multipliers (signed) and costates, for the solution.
    mult: Vec<f64>,
    pi: Vec<f64>,
    /// The working set to start the next solve from: (row, side, mode or capped), and the
    /// last-stage entries `shift` repeats.
    warm: Vec<(usize, f64, Option<Mode>)>,
    repeat: Vec<(usize, f64, Option<Mode>)>,
    /// Whether `u`, `x`, `v` come from a direct solve (no ratio-test step taken since).
    exact: bool,
    /// What the last [`scan`](Self::scan) found at the current iterate, and whether the
    /// iterate is still the point it scanned (the solution's checks then reuse it).
    scanned: Scan,
    scan_fresh: bool,
    /// Whether `ws` still holds the factored working set that `warm` lists (nothing condensed,
    /// shifted or rebuilt since the last solve): the next warm start then keeps the factor.
    ws_is_warm: bool,
    /// Rows prepared ahead (scratch of `condense`).
    likely: Vec<usize>,
    /// No solve has run yet (see [`ActiveSetSettings::gram_in_prepare`]).
    before_first_solve: bool,
}

/// Checks the dense workspace of `d` against [`ActiveSetSolver::MAX_WORKSPACE_BYTES`]
/// (saturating arithmetic: any dimensions are safe to pass).
fn workspace_fits(d: &OcpDims) -> Result<(), OcpError> {
    let ng = d.ng.iter().fold(0usize, |a, g| a.saturating_add(*g));
    let nv = d.n.saturating_mul(d.nu);
    let m = nv
        .saturating_add(d.n.saturating_mul(d.nx))
        .saturating_add(ng);
    let bytes = m.saturating_mul(m.saturating_add(nv)).saturating_mul(8);
    let max = ActiveSetSolver::MAX_WORKSPACE_BYTES;
    if bytes > max {
        return Err(OcpError::Dimension(alloc::format!(
            "the active set's dense workspace for N = {}, nx = {}, nu = {} and {ng} general \
             rows ({m} rows) would take {:.1} GB, over its {:.1} GB cap; the Riccati interior \
             point's memory grows linearly in N",
            d.n,
            d.nx,
            d.nu,
            bytes as f64 / 1e9,
            max as f64 / 1e9
        )));
    }
    Ok(())
}

impl ActiveSetSolver {
    /// The largest workspace \[bytes\] [`new`](Self::new) sizes: its dense matrices, the
    /// working set's factor (rows x rows) and the rows' `H^-1 a_i` (rows x inputs), grow with
    /// the square of the horizon, so a larger QP is an [`OcpError::Dimension`] before anything
    /// is allocated (the Riccati interior point's memory grows linearly in N).
    pub const MAX_WORKSPACE_BYTES: usize = 1 << 31;

    /// Sizes all memory for `dims`; `prepare` and `solve` allocate nothing afterwards. A QP
    /// whose dense workspace exceeds [`MAX_WORKSPACE_BYTES`](Self::MAX_WORKSPACE_BYTES) is an
    /// error.
    pub fn new(dims: &OcpDims, settings: ActiveSetSettings) -> Result<Self, OcpError> {
        dims.validate()?;
        settings.validate()?;
        workspace_fits(dims)?;
        let cond = Condensed::new(dims);
        let (m, nv, nx, n) = (cond.m(), cond.nv, dims.nx, dims.n);
        Ok(Self {
            dims: dims.clone(),
            settings,
            buf: Scratch::new(&cond),
            vecs: Vectors::new(&cond),
            bounds: Bounds::new(dims),
            ws: WorkingSet::new(m),
            member: vec![Member::Out; m],
            capped: Vec::with_capacity(m),
            ustar: zeros(nv),
            xstar: zeros((n + 1) * nx),
            vstar: zeros(cond.ng()),
            u: zeros(nv),
            du: zeros(nv),
            v: zeros(cond.ng()),
            dv: zeros(m),
            x: zeros((n + 1) * nx),
            col: zeros(m),
            dmu: zeros(m),
            mu0: zeros(m),
            fwd: zeros(m),
            fwd_valid: false,
            flipped: vec![false; m],
            cand: vec![(0, 0.0, 0.0, 0.0); m],
            ncand: 0,
            scan_rows: Vec::with_capacity(m),
            c_scan: zeros(m),
            gcol: zeros(m * m),
            gvalid: vec![false; m],
            cviol: zeros(m),
            mult: zeros(m),
            pi: zeros(n * nx),
            warm: Vec::with_capacity(2 * m),
            repeat: Vec::with_capacity(m),
            exact: false,
            scanned: Scan::default(),
            scan_fresh: false,
            ws_is_warm: false,
            likely: Vec::with_capacity(2 * m),
            before_first_solve: true,
            cond,
        })
    }

    /// The settings.
    pub fn settings(&self) -> &ActiveSetSettings {
        &self.settings
    }

    /// Replaces the settings (validated).
    pub fn set_settings(&mut self, settings: ActiveSetSettings) -> Result<(), OcpError> {
        settings.validate()?;
        self.settings = settings;
        Ok(())
    }

    /// Condenses `qp`'s matrices unless they equal those already condensed (the costly part,
    /// `O(N^2 nu (nx^2 + m))`; an MPC calls it in its prepare phase).
    pub fn prepare(&mut self, qp: &OcpQp) -> Result<(), OcpError> {
        if qp.dims != self.dims || !qp.shapes_match() {
            return Err(OcpError::DimsMismatch);
        }
        if !self.cond.matches(qp) {
            self.condense(qp);
        }
        Ok(())
    }

    fn condense(&mut self, qp: &OcpQp) {
        self.gvalid.fill(false);
        self.ws_is_warm = false;
        if !self.cond.prepare(qp) {
            return;
        }
        // The rows the next solves will most likely work with — the kept working set, as it
        // is and shifted one stage — get `w_i` and their Gram columns now, in the prepare
        // phase; any other row that enters later gets them then (once per prepare).
        self.likely.clear();
        for &(r, _, _) in &self.warm {
            self.likely.push(r);
            if let Some(p) = self.cond.rows[r].prev {
                self.likely.push(p);
            }
        }
        for t in 0..self.likely.len() {
            self.ensure_col(self.likely[t]);
        }
        if self.settings.gram_in_prepare || self.before_first_solve {
            self.bounds.gather(qp);
            for r in 0..self.cond.m() {
                let b = self.rb(qp, r);
                if b.lo.is_finite() || b.hi.is_finite() {
                    self.ensure_col(r);
                }
            }
        }
    }

    /// Makes column `j` of the Gram matrix available: `G[:, j] = A w_j`, the rows' response
    /// to `w_j` (from the Riccati solve for `w_j`, `O(N nx (nx + nu))`).
    fn ensure_col(&mut self, j: usize) {
        if !self.gvalid[j] {
            let m = self.cond.m();
            self.cond.gram_column(j, &mut self.gcol[j * m..(j + 1) * m]);
            self.gvalid[j] = true;
        }
    }

    /// `G_ij` (column `j` must be available).
    #[inline]
    fn g(&self, i: usize, j: usize) -> f64 {
        gram_col(&self.gcol, self.cond.m(), j)[i]
    }

    /// Appends row `r` to the working set (computing its Gram column first).
    fn push(&mut self, qp: &OcpQp, r: usize, side: f64, mode: Mode, mu: f64) -> bool {
        self.ensure_col(r);
        let col = gram_col(&self.gcol, self.cond.m(), r);
        let b = self.rb(qp, r);
        let ok = self
            .ws
            .push(r, side, mode, mu, b.rho(mode), b.l1, |q| col[q], None);
        if ok {
            self.member[r] = Member::Working;
        }
        ok
    }

    /// The working set kept for the next warm start, one stage on (stage k takes the rows of
    /// stage k + 1; rows of the first stage are dropped) when
    /// [`ActiveSetSettings::shift_working_set`] is set; otherwise it stays as it is. Call it
    /// between the solves of a receding horizon.
    pub fn shift(&mut self) {
        if !self.settings.shift_working_set {
            return;
        }
        self.ws_is_warm = false;
        let rows = &self.cond.rows;
        let n = self.dims.n;
        // The last stage of each kind keeps its rows too: the new last stage is likely to need
        // the same ones (the usual shift-and-repeat warm start of an MPC).
        self.repeat.clear();
        for &(r, s, mode) in &self.warm {
            let last = if rows[r].kind == RowKind::Input {
                n - 1
            } else {
                n
            };
            if rows[r].k == last && rows[r].prev.is_some() {
                self.repeat.push((r, s, mode));
            }
        }
        self.warm.retain_mut(|(r, _, _)| match rows[*r].prev {
            Some(p) => {
                *r = p;
                true
            }
            None => false,
        });
        self.warm.extend_from_slice(&self.repeat);
    }

    /// Number of rows in the working set of the last solve (capped soft rows included).
    pub fn active_rows(&self) -> usize {
        self.warm.len()
    }

    /// Solves `qp` (condensing first if its matrices changed), writing the solution into
    /// `sol`. Errors only on mismatched dimensions; everything else is a status.
    pub fn solve(&mut self, qp: &OcpQp, sol: &mut OcpQpSol) -> Result<SolveInfo, OcpError> {
        self.timed(qp, sol, false)
    }

    /// Like [`solve`](Self::solve) but trusting that `qp`'s matrices are those of the last
    /// [`prepare`](Self::prepare) and its shapes those `prepare` checked (only vector values
    /// changed): skips the comparison and the shape check. For a caller that owns the QP and
    /// re-prepares whenever it rewrites a matrix, as the MPC does.
    pub fn solve_prepared(
        &mut self,
        qp: &OcpQp,
        sol: &mut OcpQpSol,
    ) -> Result<SolveInfo, OcpError> {
        self.timed(qp, sol, true)
    }

    fn timed(
        &mut self,
        qp: &OcpQp,
        sol: &mut OcpQpSol,
        trust: bool,
    ) -> Result<SolveInfo, OcpError> {
        #[cfg(feature = "std")]
        let start = std::time::Instant::now();
        // Shapes are checked unless the caller vouches for them (`solve_prepared` after a
        // `prepare`, which checked them): the check costs a tenth of a fast solve.
        let trusted = trust && self.cond.prepared.is_some();
        if qp.dims != self.dims || !(trusted || qp.shapes_match()) {
            return Err(OcpError::DimsMismatch);
        }
        if self.cond.prepared.is_none() || !(trusted || self.cond.matches(qp)) {
            self.condense(qp);
        }
        #[allow(unused_mut)]
        let mut info = self.solve_condensed(qp, sol)?;
        #[cfg(feature = "std")]
        {
            info.solve_time_us = start.elapsed().as_secs_f64() * 1e6;
        }
        Ok(info)
    }

    fn solve_condensed(&mut self, qp: &OcpQp, sol: &mut OcpQpSol) -> Result<SolveInfo, OcpError> {
        if !sol.fits(&self.dims) {
            return Err(OcpError::DimsMismatch);
        }
        self.before_first_solve = false;
        let mut info = SolveInfo {
            status: SolveStatus::NumericalError,
            iterations: 0,
            res_stationarity: f64::NAN,
            res_dynamics: 0.0,
            res_inequality: f64::NAN,
            mu: 0.0,
            objective: f64::NAN,
            solve_time_us: 0.0,
        };
        if self.cond.prepared != Some(true) {
            self.warm.clear();
            self.ws_is_warm = false;
            return Ok(info);
        }
        self.vecs.gather(qp);
        self.bounds.gather(qp);
        self.unconstrained();
        let warm = self.settings.warm_start && !self.warm.is_empty();
        info.status = self.run(qp, sol, &mut info);
        if warm && info.status == SolveStatus::NumericalError {
            // A warm start that went wrong (see `run`) is retried once from U*; the
            // iterations of both count.
            self.warm.clear();
            self.ws_is_warm = false;
            info.status = self.run(qp, sol, &mut info);
        }
        // Keep the working set for the next start (also a capped solve's: it is dual
        // feasible, and the next solve carries on from it).
        self.warm.clear();
        self.ws_is_warm = matches!(
            info.status,
            SolveStatus::Solved | SolveStatus::MaxIterations
        );
        if matches!(
            info.status,
            SolveStatus::Solved | SolveStatus::MaxIterations
        ) {
            for t in 0..self.ws.len {
                self.warm
                    .push((self.ws.row[t], self.ws.side[t], Some(self.ws.mode[t])));
            }
            for &(r, s) in &self.capped {
                self.warm.push((r, s, None));
            }
        }
        Ok(info)
    }

    /// The iterations from the kept working set, the solution written, and the status checked:
    /// `Solved` is verified on every hard row, the working rows included — a (near)
    /// infeasible QP can drive the working multipliers towards infinity instead of meeting the
    /// dependent-row test, and its working rows are then off by the round-off of those
    /// multipliers — and any non-finite entry of `u` or `x` is a `NumericalError`.
    fn run(&mut self, qp: &OcpQp, sol: &mut OcpQpSol, info: &mut SolveInfo) -> SolveStatus {
        let status = self.iterate(qp, &mut info.iterations);
        self.write_solution(qp, sol, info);
        let unverified = status == SolveStatus::Solved && !self.scanned.hard_hold;
        if !(self.scanned.no_nan && all_finite(&self.u) && all_finite(&self.x)) || unverified {
            SolveStatus::NumericalError
        } else {
            status
        }
    }

    /// The bounds (gathered for this solve) and soft penalty (read in place from `qp`, whose
    /// shapes `prepare` or `solve` checked) of row `i`.
    #[inline(always)]
    fn rb(&self, qp: &OcpQp, i: usize) -> RowBounds {
        let RowInfo { kind, k, j, at, .. } = self.cond.rows[i];
        let b = &self.bounds;
        let (lo, hi, soft) = match kind {
            RowKind::Input => (b.lbu[at], b.ubu[at], None),
            RowKind::State => (b.lbx[at], b.ubx[at], qp.stages[k].soft[j]),
            RowKind::General => (b.lg[at], b.ug[at], None),
        };
        let (l1, l2) = soft.map_or((f64::INFINITY, 0.0), |p| (p.l1, p.l2));
        RowBounds { lo, hi, l1, l2 }
    }

    fn unconstrained(&mut self) {
        self.cond.unconstrained(
            &self.vecs,
            &mut self.ustar,
            &mut self.xstar,
            &mut self.vstar,
        );
    }

    /// The value of row `i` at the current iterate (`u`, `x`, general rows `v`).
    #[inline(always)]
    fn value(&self, i: usize) -> f64 {
        self.cond.value(i, &self.u, &self.x, &self.v)
    }

    /// Signed violation of row `i` on side `side` at the current iterate.
    #[inline(always)]
    fn viol(&self, qp: &OcpQp, i: usize, side: f64) -> f64 {
        side * (self.value(i) - self.rb(qp, i).bound(side))
    }

    /// Re-solves the equality system of the working set from `U*` (the capped rows at `l1`),
    /// setting the multipliers, `u`, `x` and `v` exactly.
    fn direct_solve(&mut self, qp: &OcpQp) {
        self.solve_multipliers(qp);
        self.primal_point(qp);
    }

    /// The working multipliers of [`direct_solve`](Self::direct_solve): the working set's
    /// equality system solved with its factor (`O(len^2)`; with capped rows, after a rollout
    /// of `U*` less their terms, which `u`, `x` and `v` then hold).
    fn solve_multipliers(&mut self, qp: &OcpQp) {
        let len = self.ws.len;
        if len > 0 {
            // The right-hand side: the working rows' violations where the multipliers are
            // zero (the capped rows at `l1`): at U* itself when nothing is capped.
            let star = self.capped.is_empty();
            if !star {
                self.u.copy_from_slice(&self.ustar);
                for &(r, s) in &self.capped {
                    let l1 = self.rb(qp, r).l1;
                    axpy(&mut self.u, -s * l1, self.cond.w_row(r));
                }
                self.cond
                    .rollout(&self.vecs, &self.u, &mut self.x, &mut self.v);
            }
            // At U* the right-hand side of an entry depends on its row and mode only: entries
            // (and factor rows) before `ws.stable` are those of the last solve, and so is
            // their part of the forward solve (a repair round changes one entry).
            let from = if star && self.fwd_valid {
                self.ws.stable.min(len)
            } else {
                0
            };
            for t in from..len {
                let (r, s) = (self.ws.row[t], self.ws.side[t]);
                let b = self.rb(qp, r);
                let rho = b.rho(self.ws.mode[t]);
                let l1 = if rho > 0.0 { b.l1 } else { 0.0 };
                let value = if star {
                    self.cond.value(r, &self.ustar, &self.xstar, &self.vstar)
                } else {
                    self.value(r)
                };
                self.fwd[t] = s * (value - b.bound(s)) + rho * l1;
            }
            self.ws.forward_from(&mut self.fwd, from);
            self.ws.stable = len;
            self.fwd_valid = star;
            self.dmu[..len].copy_from_slice(&self.fwd[..len]);
            self.ws.backward(&mut self.dmu);
            self.mu0[..len].copy_from_slice(&self.ws.mu[..len]);
            self.ws.mu[..len].copy_from_slice(&self.dmu[..len]);
        }
    }

    /// The primal point of [`direct_solve`](Self::direct_solve) from the multipliers: `u` by
    /// the stationarity condition, `x` and `v` by a rollout.
    fn primal_point(&mut self, qp: &OcpQp) {
        if self.ws.len == 0 && self.capped.is_empty() {
            self.u.copy_from_slice(&self.ustar);
            self.x.copy_from_slice(&self.xstar);
            self.v.copy_from_slice(&self.vstar);
        } else {
            self.primal(qp);
            self.eval_primal();
        }
        self.exact = true;
    }

    /// `u = U* - sum_W s_t mu_t w_t - sum_C s_c l1_c w_c` (the stationarity condition), in
    /// the copy of the kernels [`Isa`](crate::simd::Isa) picks.
    fn primal(&mut self, qp: &OcpQp) {
        let isa = self.cond.isa();
        isa.run(Primal { s: self, qp });
    }

    /// The body of [`primal`](Self::primal).
    #[inline(always)]
    fn primal_sums(&mut self, qp: &OcpQp) {
        self.u.copy_from_slice(&self.ustar);
        for &(r, s) in &self.capped {
            let l1 = self.rb(qp, r).l1;
            axpy(&mut self.u, -s * l1, self.cond.w_row(r));
        }
        for t in 0..self.ws.len {
            let (r, s, mu) = (self.ws.row[t], self.ws.side[t], self.ws.mu[t]);
            axpy(&mut self.u, -s * mu, self.cond.w_row(r));
        }
    }

    /// States and general rows' values at `u`.
    fn eval_primal(&mut self) {
        self.cond
            .rollout(&self.vecs, &self.u, &mut self.x, &mut self.v);
    }

    /// Fixes the first entry to turn invalid (multiplier of the wrong sign: out; a soft row's
    /// multiplier on the wrong side of `l1`: other mode) on the straight path from the
    /// multipliers before the last solve (`mu0`, valid: the last solution's) to the solved
    /// ones, with the multipliers moved to that point of the path. One entry at a time: fixing
    /// one moves every other multiplier, and the others' signs are often an effect of the
    /// first — on the paper's saturating sequence, fixing every invalid entry at once removed
    /// 19 of 51 rows where 5 had to go, and the iterations then spent 26 steps adding rows
    /// back (84 us where the one-at-a-time repair takes 20). Entries already invalid at the
    /// path's start (a refactored start has all multipliers at 0) come first, the most
    /// invalid of them first. Capped rows are checked against the primal point, so only when
    /// it is up to date (`fresh`).
    fn fix_invalid(&mut self, qp: &OcpQp, fresh: bool) -> Repair {
        let len = self.ws.len;
        let mu_max = self.ws.mu[..len]
            .iter()
            .fold(0.0, |m: f64, v| m.max(v.abs()));
        let tol = 1e-9 * (1.0 + mu_max);
        // The first entry to cross its threshold on the path `mu0 + tau (mu - mu0)`, by
        // (tau, -how far beyond it the solved multiplier lies), and whether it crosses zero.
        let mut first: Option<(usize, f64, f64, bool)> = None;
        for t in 0..len {
            let (mu, l1) = (self.ws.mu[t], self.ws.l1(t));
            let threshold = match self.ws.mode[t] {
                Mode::Hard if mu < -tol => 0.0,
                Mode::Hard if l1.is_finite() && mu > l1 + tol => l1,
                Mode::Elastic if mu < l1 - tol => l1,
                _ => continue,
            };
            let mu0 = self.mu0[t];
            let tau = (threshold - mu0) / (mu - mu0);
            let tau = if tau > 0.0 { tau.min(1.0) } else { 0.0 };
            let beyond = (mu - threshold).abs();
            if first.is_none_or(|(_, ft, fb, _)| tau < ft || (tau == ft && beyond > fb)) {
                first = Some((t, tau, beyond, mu < 0.0));
            }
        }
        let mut fixed = false;
        // A factor update that fails (a downdate losing definiteness) leaves the factor
        // unusable: the working set must then be refactored.
        let mut intact = true;
        if let Some((t, tau, _, to_zero)) = first {
            fixed = true;
            for (mu, mu0) in self.ws.mu[..len].iter_mut().zip(&self.mu0[..len]) {
                *mu = mu0 + tau * (*mu - mu0);
            }
            let r = self.ws.row[t];
            let b = self.rb(qp, r);
            // A mode changes once per solve: a multiplier that wants to cross `l1` back at once
            // sits at `l1` in both modes (degenerate), and the row leaves instead (the
            // iterations bring it back if it is violated) — so the repair ends.
            let again = core::mem::replace(&mut self.flipped[r], true);
            match self.ws.mode[t] {
                // Its solved multiplier is negative (an elastic one crosses `l1`, then zero),
                // or its mode changed already.
                _ if to_zero || again => {
                    self.member[r] = Member::Out;
                    intact &= self.ws.remove(t);
                }
                Mode::Hard if b.l2 > 0.0 => {
                    self.ws.mu[t] = b.l1;
                    intact &= self.ws.set_mode(t, Mode::Elastic, b.rho(Mode::Elastic));
                }
                Mode::Hard => {
                    let s = self.ws.side[t];
                    intact &= self.ws.remove(t);
                    self.member[r] = Member::Capped;
                    self.capped.push((r, s));
                }
                Mode::Elastic => {
                    self.ws.mu[t] = b.l1;
                    // A row that cannot be held hard (dependent without its rho) leaves; the
                    // iterations bring it back if it is violated.
                    if !self.ws.set_mode(t, Mode::Hard, 0.0) {
                        self.member[r] = Member::Out;
                        intact &= self.ws.remove(t);
                    }
                }
            }
        }
        for c in (0..if fresh { self.capped.len() } else { 0 }).rev() {
            let (r, s) = self.capped[c];
            if self.viol(qp, r, s) < -self.tol(qp, r, s) {
                // Satisfied strictly: its multiplier must come down from l1.
                self.capped.swap_remove(c);
                self.member[r] = Member::Out;
                self.push(qp, r, s, Mode::Hard, self.rb(qp, r).l1);
                fixed = true;
            }
        }
        match (intact, fixed) {
            (false, _) => Repair::Broken,
            (true, true) => Repair::Changed,
            (true, false) => Repair::Valid,
        }
    }

    /// The violation tolerance of row `i` on `side`.
    fn tol(&self, qp: &OcpQp, i: usize, side: f64) -> f64 {
        self.settings.tol_primal * (1.0 + self.rb(qp, i).bound(side).abs())
    }

    /// Whether the factored working set left by the last solve is still a valid start under
    /// the bounds of this one (finite bounds, the same `rho`, capped rows still capped-able);
    /// its entries take this QP's thresholds `l1` on the way (they do not enter the factor; if
    /// the start is not valid, the set is rebuilt anyway).
    fn kept_start_fits(&mut self, qp: &OcpQp) -> bool {
        (0..self.ws.len).all(|t| {
            let b = self.rb(qp, self.ws.row[t]);
            self.ws.set_l1(t, b.l1);
            b.bound(self.ws.side[t]).is_finite() && b.rho(self.ws.mode[t]) == self.ws.rho(t)
        }) && self.capped.iter().all(|&(r, s)| {
            let b = self.rb(qp, r);
            b.bound(s).is_finite() && b.soft() && b.l2 == 0.0
        })
    }

    /// Starts from the kept working set (warm starts on), else from `U*`; see
    /// [`Self::start_from_warm`].
    fn warm_start(&mut self, qp: &OcpQp) {
        self.flipped.fill(false);
        self.fwd_valid = false;
        if !self.settings.warm_start {
            self.warm.clear();
            self.ws_is_warm = false;
        }
        self.start_from_warm(qp);
    }

    /// Starts from the working set listed in `warm`, made dual feasible (else from `U*`).
    /// When it is the working set of the last solve and still factored (the matrices are the
    /// same and it was not shifted), the factor is kept: the start costs one solve with it,
    /// not a refactorisation.
    fn start_from_warm(&mut self, qp: &OcpQp) {
        if self.ws_is_warm && self.kept_start_fits(qp) {
            self.member.fill(Member::Out);
            for t in 0..self.ws.len {
                self.member[self.ws.row[t]] = Member::Working;
            }
            for &(r, _) in &self.capped {
                self.member[r] = Member::Capped;
            }
        } else {
            self.refactored_start(qp);
        }
        let rounds = 2 * self.warm.len() + 2;
        for _ in 0..rounds {
            // Dual feasibility is a matter of the multipliers alone, unless capped rows must
            // be checked at the primal point: a repair round then costs a solve with the
            // factor, not a rollout too.
            let fresh = !self.capped.is_empty();
            self.solve_multipliers(qp);
            if fresh {
                self.primal_point(qp);
            }
            match self.fix_invalid(qp, fresh) {
                Repair::Valid => {
                    if !fresh {
                        self.primal_point(qp);
                    }
                    return;
                }
                Repair::Changed => {}
                Repair::Broken => {
                    self.remember_working_set();
                    self.refactored_start(qp);
                }
            }
        }
        // Could not make the start dual feasible: start cold.
        self.ws.clear();
        self.capped.clear();
        self.member.fill(Member::Out);
        self.direct_solve(qp);
    }

    /// Builds the working set anew from the kept list `warm` (the rows whose bounds are still
    /// finite; modes the bounds no longer allow fall back to `Hard`).
    fn refactored_start(&mut self, qp: &OcpQp) {
        self.ws.clear();
        self.capped.clear();
        self.member.fill(Member::Out);
        for e in 0..self.warm.len() {
            let (r, s, mode) = self.warm[e];
            let b = self.rb(qp, r);
            if !b.bound(s).is_finite() || self.member[r] != Member::Out {
                continue;
            }
            match mode {
                None if b.soft() && b.l2 == 0.0 => {
                    self.ensure_col(r);
                    self.member[r] = Member::Capped;
                    self.capped.push((r, s));
                }
                _ => {
                    let mode = match mode {
                        Some(Mode::Elastic) if b.soft() && b.l2 > 0.0 => Mode::Elastic,
                        _ => Mode::Hard,
                    };
                    self.push(qp, r, s, mode, 0.0);
                }
            }
        }
    }

    /// Refactors the current working set from scratch (dependent rows dropped) and makes it
    /// dual feasible again.
    fn rebuild(&mut self, qp: &OcpQp) {
        self.remember_working_set();
        self.start_from_warm(qp);
    }

    /// Lists the current working set (and capped rows) in `warm`, to be refactored.
    fn remember_working_set(&mut self) {
        self.ws_is_warm = false;
        self.warm.clear();
        for t in 0..self.ws.len {
            self.warm
                .push((self.ws.row[t], self.ws.side[t], Some(self.ws.mode[t])));
        }
        for &(r, s) in &self.capped {
            self.warm.push((r, s, None));
        }
    }

    /// One pass over the row values against the bounds (gathered for this solve): the
    /// violated rows outside the working set ranked by their normalised violations
    /// `viol / sqrt(G_ii)` (the first to enter is the largest), and the hard rows' residual.
    /// Without working rows, every row is first tested in one branch-free pass
    /// ([`Bounds::hold`]); only when one is out (or NaN), or with working rows, does a pass
    /// visit the rows out ([`for_each_outside`]), each in the slow branch.
    fn scan(&mut self, qp: &OcpQp) {
        self.ncand = 0;
        self.scanned = Scan {
            enter: None,
            res_hard: 0.0,
            hard_hold: true,
            no_nan: true,
        };
        // (With working rows, some sit on their bounds up to round-off and the test fails:
        // the second pass alone is cheaper then.)
        if self.ws.len == 0 && self.capped.is_empty() && self.bounds.hold(&self.u, &self.x, &self.v)
        {
            return;
        }
        let mut out = self.scanned;
        let tol = self.settings.tol_primal;
        let (cand, member) = (&mut self.cand, &self.member);
        let mut ncand = 0;
        // A row outside its bounds (or NaN).
        let mut slow = |i: usize, v: f64, lo: f64, hi: f64, hard: bool| {
            if v.is_nan() {
                out.no_nan = false;
                return;
            }
            let (side, bound) = if v > hi { (1.0, hi) } else { (-1.0, lo) };
            let viol = side * (v - bound);
            let scale = 1.0 + bound.abs();
            if hard {
                out.res_hard = out.res_hard.max(viol);
                out.hard_hold &= viol <= SOLVED_VIOLATION * scale;
            }
            if member[i] == Member::Out && viol > tol * scale {
                cand[ncand] = (i, side, viol, 0.0);
                ncand += 1;
            }
        };
        let (b, c, nx) = (&self.bounds, &self.cond, self.dims.nx);
        let (u, x, v) = (&self.u, &self.x, &self.v);
        for_each_outside(u, &b.lbu, &b.ubu, |at| {
            slow(c.urow[at], u[at], b.lbu[at], b.ubu[at], true);
        });
        // States from stage 1 on (x_0 is given: it has no rows).
        let (lbx, ubx) = (&b.lbx[nx..], &b.ubx[nx..]);
        for_each_outside(&x[nx..], lbx, ubx, |t| {
            let i = c.xrow[nx + t];
            let RowInfo { k, j, .. } = c.rows[i];
            let hard = qp.stages[k].soft[j].is_none();
            slow(i, x[nx + t], lbx[t], ubx[t], hard);
        });
        for_each_outside(v, &b.lg, &b.ug, |g| {
            slow(c.grow[g], v[g], b.lg[g], b.ug[g], true);
        });
        // Each candidate's violation over its row's norm in the metric of `H^-1`,
        // `sqrt(G_ii) = |a_i|_{H^-1}` (its Gram column is computed now if it is missing: it
        // is needed when the row enters): a row's step alone raises the dual objective by
        // `viol^2 / (2 G_ii)`, so the largest normalised violation is the greatest gain —
        // Goldfarb and Idnani's normalised choice. (A row with `G_ii = 0`, which no input
        // moves, comes first: it is infeasible or capped at once.)
        for c in 0..ncand {
            let (i, _, viol, _) = self.cand[c];
            self.ensure_col(i);
            let g = self.g(i, i);
            self.cand[c].3 = if g > 0.0 {
                viol / libm::sqrt(g)
            } else {
                f64::INFINITY
            };
        }
        // The largest normalised violation enters first.
        out.enter = self.cand[..ncand]
            .iter()
            .fold(None, |b: Option<(usize, f64, f64, f64)>, &c| match b {
                Some(best) if best.3 >= c.3 => b,
                _ => Some(c),
            })
            .map(|(i, side, viol, _)| (i, side, viol));
        self.ncand = ncand;
        self.scanned = out;
    }

    /// Whether the steps since the last direct solve left the working set as exact as one
    /// would: no capped rows, and every working row's equation (`a'u = bound`, an elastic
    /// row's `a'u - bound = rho (mu - l1)`) holding to `EXACT_ROWS` relative to `1 + |bound|`.
    /// The ratio test keeps the multipliers' signs, so a re-solve would then change nothing
    /// beyond round-off and is skipped (on the paper's saturating sequence: 5 % fewer
    /// instructions per solve).
    fn working_rows_exact(&self, qp: &OcpQp) -> bool {
        self.capped.is_empty()
            && (0..self.ws.len).all(|t| {
                let (r, s, mode) = (self.ws.row[t], self.ws.side[t], self.ws.mode[t]);
                let b = self.rb(qp, r);
                let bound = b.bound(s);
                let rho = b.rho(mode);
                let target = if rho > 0.0 {
                    rho * (self.ws.mu[t] - b.l1)
                } else {
                    0.0
                };
                (s * (self.value(r) - bound) - target).abs() <= EXACT_ROWS * (1.0 + bound.abs())
            })
    }

    /// The dual active-set iterations; returns the final status.
    fn iterate(&mut self, qp: &OcpQp, iters: &mut usize) -> SolveStatus {
        self.warm_start(qp);
        let mut polished = false;
        let mut rebuilds = 0;
        loop {
            self.scan(qp);
            let Some((p, side, viol)) = self.scanned.enter else {
                if polished || self.exact || self.working_rows_exact(qp) {
                    // `v` is the point just scanned: the solution's checks reuse the scan.
                    self.scan_fresh = true;
                    return SolveStatus::Solved;
                }
                // Clear the drift of the steps (re-solve the multipliers, repair their signs)
                // and look once more.
                self.direct_solve(qp);
                polished = true;
                match self.fix_invalid(qp, true) {
                    Repair::Valid => {}
                    Repair::Changed => {
                        polished = false;
                        self.direct_solve(qp);
                    }
                    Repair::Broken => {
                        polished = false;
                        self.rebuild(qp);
                    }
                }
                continue;
            };
            polished = false;
            let more = self.capped.is_empty() && self.ncand > 1;
            if more {
                self.snapshot_scan();
            }
            let mut added = self.add(qp, p, side, viol, iters);
            if added.is_ok() && more && self.capped.is_empty() {
                added = self.add_more(qp, iters);
            }
            self.primal(qp);
            self.eval_primal();
            match added {
                Err(SolveStatus::NumericalError) if rebuilds < 3 => {
                    // A factor update met a (numerically) dependent row: refactor the working
                    // set from scratch, skipping dependent rows, and restart dual feasible.
                    rebuilds += 1;
                    self.rebuild(qp);
                }
                Err(status) => return status,
                Ok(()) => {}
            }
        }
    }

    /// Records the working rows and their signed multipliers `s mu` at the point just scanned
    /// (for [`add_more`](Self::add_more)).
    fn snapshot_scan(&mut self) {
        for &r in &self.scan_rows {
            self.c_scan[r] = 0.0;
        }
        self.scan_rows.clear();
        for t in 0..self.ws.len {
            let r = self.ws.row[t];
            self.c_scan[r] = self.ws.side[t] * self.ws.mu[t];
            self.scan_rows.push(r);
        }
    }

    /// After the first row entered, the other rows the last scan found violated enter in
    /// the order of their normalised violations, each if still violated: its violation
    /// now is the scanned one less the change of the multipliers since the scan times its
    /// Gram entries (`O(len)` per row), so a run of entering rows costs no primal point,
    /// rollout or scan in between. Any violated row may enter next (each increases the dual
    /// objective); the order is only the usual choice. Stops when a row turns capped
    /// (capped rows' violations need the primal point).
    fn add_more(&mut self, qp: &OcpQp, iters: &mut usize) -> Result<(), SolveStatus> {
        self.cand[..self.ncand].sort_unstable_by(|a, b| b.3.total_cmp(&a.3));
        for c in 0..self.ncand {
            if !self.capped.is_empty() {
                break;
            }
            let (q, sq, viol_scan, _) = self.cand[c];
            if self.member[q] != Member::Out {
                continue;
            }
            // v_q = v*_q - sum_r s_r mu_r G[r, q] (G is symmetric: column q, whose entries
            // lie together): the change since the scan.
            debug_assert!(self.gvalid[q], "the scan computed every candidate's column");
            let gq = gram_col(&self.gcol, self.cond.m(), q);
            let len = self.ws.len;
            let mut dv = 0.0;
            for ((&r, s), mu) in self.ws.row[..len]
                .iter()
                .zip(&self.ws.side[..len])
                .zip(&self.ws.mu[..len])
            {
                dv -= (s * mu - self.c_scan[r]) * gq[r];
            }
            for &r in &self.scan_rows {
                if self.member[r] != Member::Working {
                    dv += self.c_scan[r] * gq[r];
                }
            }
            let viol = viol_scan + sq * dv;
            if viol > self.tol(qp, q, sq) {
                self.add(qp, q, sq, viol, iters)?;
            }
        }
        Ok(())
    }

    /// Moves the multipliers until row `p` (violated on side `sp` by `viol_p` at the current
    /// multipliers) holds; see the module docs.
    /// Works on multipliers and Gram entries only (`O(len^2)` per step); the caller recomputes
    /// `u` from the multipliers afterwards.
    fn add(
        &mut self,
        qp: &OcpQp,
        p: usize,
        sp: f64,
        mut viol_p: f64,
        iters: &mut usize,
    ) -> Result<(), SolveStatus> {
        let bp = self.rb(qp, p);
        let mut mode_p = Mode::Hard;
        let mut mu_p = 0.0;
        for (c, &(r, s)) in self.capped.iter().enumerate() {
            self.cviol[c] = self.viol(qp, r, s);
        }
        self.ensure_col(p);
        self.exact = false;
        let gpp = self.g(p, p);
        // The direction (`col`, `dmu`, `z_hard`) depends on the working set only: after a step
        // that changed just `p`'s own mode (`EnteringAtL1`) it is still valid.
        let (mut z_hard, mut direction) = (0.0, false);
        loop {
            if *iters >= self.settings.max_iterations {
                return Err(SolveStatus::MaxIterations);
            }
            *iters += 1;
            let len = self.ws.len;
            if !direction {
                let gp = gram_col(&self.gcol, self.cond.m(), p);
                for ((c, &r), s) in self.col[..len]
                    .iter_mut()
                    .zip(&self.ws.row[..len])
                    .zip(&self.ws.side[..len])
                {
                    *c = sp * s * gp[r];
                }
                self.ws.forward(&mut self.col);
                z_hard = gpp - condense::dot(&self.col[..len], &self.col[..len]);
                self.dmu[..len].copy_from_slice(&self.col[..len]);
                self.ws.backward(&mut self.dmu);
                for d in &mut self.dmu[..len] {
                    *d = -*d;
                }
            }
            let rho_p = bp.rho(mode_p);
            let z = z_hard + rho_p;
            // Ratio test. Per unit increase of mu_p, viol_p falls by z_hard and the working
            // multipliers move by dmu.
            let r_p = viol_p
                - if rho_p > 0.0 {
                    rho_p * (mu_p - bp.l1)
                } else {
                    0.0
                };
            let dependent = (z_hard.is_nan() || z_hard <= PUSH_PIVOT * gpp) && rho_p == 0.0;
            let mut step = if dependent {
                f64::INFINITY
            } else {
                r_p.max(0.0) / z
            };
            let mut event = Event::Full;
            if bp.soft() && mode_p == Mode::Hard && bp.l1 - mu_p < step {
                step = (bp.l1 - mu_p).max(0.0);
                event = Event::EnteringAtL1;
            }
            if let Some((t, st)) = self.ws.first_to_block(&self.dmu[..len], step) {
                step = st;
                event = match (self.ws.mode[t], self.dmu[t] < 0.0) {
                    (Mode::Hard, true) => Event::Leave(t),
                    (Mode::Hard, false) => Event::ToPenalty(t),
                    (Mode::Elastic, _) => Event::ToHard(t),
                };
            }
            for c in 0..self.capped.len() {
                // The capped row's violation changes by s_c a_c'dU.
                let (r, s) = self.capped[c];
                let mut rate = -sp * self.g(r, p);
                for t in 0..len {
                    rate -= self.ws.side[t] * self.dmu[t] * self.g(r, self.ws.row[t]);
                }
                rate *= s;
                self.dv[c] = rate;
                if rate < 0.0 {
                    let st = (self.cviol[c] / -rate).max(0.0);
                    if st < step {
                        step = st;
                        event = Event::Uncap(c);
                    }
                }
            }
            if !step.is_finite() {
                return Err(SolveStatus::PrimalInfeasible);
            }
            // Take the step.
            for (mu, dm) in self.ws.mu[..len].iter_mut().zip(&self.dmu[..len]) {
                *mu += step * dm;
            }
            mu_p += step;
            viol_p -= step * z_hard;
            for c in 0..self.capped.len() {
                self.cviol[c] += step * self.dv[c];
            }
            let ok = match event {
                Event::Full => {
                    // The new row of the factor is the forward-solved `col` of this step.
                    let gram = gram_col(&self.gcol, self.cond.m(), p);
                    let rho = bp.rho(mode_p);
                    let lrow = &self.col[..len];
                    if !self
                        .ws
                        .push(p, sp, mode_p, mu_p, rho, bp.l1, |q| gram[q], Some(lrow))
                    {
                        return Err(SolveStatus::NumericalError);
                    }
                    self.member[p] = Member::Working;
                    return Ok(());
                }
                Event::EnteringAtL1 => {
                    mu_p = bp.l1;
                    if bp.l2 > 0.0 {
                        mode_p = Mode::Elastic;
                        true
                    } else {
                        self.member[p] = Member::Capped;
                        self.capped.push((p, sp));
                        return Ok(());
                    }
                }
                Event::Leave(t) => {
                    self.member[self.ws.row[t]] = Member::Out;
                    self.ws.remove(t)
                }
                Event::ToPenalty(t) => {
                    let r = self.ws.row[t];
                    let b = self.rb(qp, r);
                    self.ws.mu[t] = b.l1;
                    if b.l2 > 0.0 {
                        self.ws.set_mode(t, Mode::Elastic, b.rho(Mode::Elastic))
                    } else {
                        let s = self.ws.side[t];
                        // Its violation is zero now: it joins the capped rows.
                        self.cviol[self.capped.len()] = 0.0;
                        self.member[r] = Member::Capped;
                        self.capped.push((r, s));
                        self.ws.remove(t)
                    }
                }
                Event::ToHard(t) => {
                    self.ws.mu[t] = self.rb(qp, self.ws.row[t]).l1;
                    self.ws.set_mode(t, Mode::Hard, 0.0)
                }
                Event::Uncap(c) => {
                    let (r, s) = self.capped.swap_remove(c);
                    self.cviol.swap(c, self.capped.len());
                    self.member[r] = Member::Out;
                    self.push(qp, r, s, Mode::Hard, self.rb(qp, r).l1)
                }
            };
            if !ok {
                return Err(SolveStatus::NumericalError);
            }
            direction = event == Event::EnteringAtL1;
        }
    }

    /// Writes `x`, `u`, the costates and the statistics.
    fn write_solution(&mut self, qp: &OcpQp, sol: &mut OcpQpSol, info: &mut SolveInfo) {
        let (n, nx, nu) = (self.dims.n, self.dims.nx, self.dims.nu);
        // `x` and `v` are those of `u` at every return of `iterate` (a direct solve, or a
        // rollout after each added row); the row pass is redone unless it is of this point.
        if !self.scan_fresh {
            self.scan(qp);
        }
        self.scan_fresh = false;
        info.res_inequality = self.scanned.res_hard;
        match (nx, nu) {
            (4, 2) => copy_out::<4, 2>(&self.x, &self.u, sol),
            _ => copy_out::<0, 0>(&self.x, &self.u, sol),
        }
        if !self.settings.full_solution {
            for pi in sol.pi.iter_mut() {
                pi.as_mut_slice().fill(f64::NAN);
            }
            return;
        }
        self.mult.fill(0.0);
        for t in 0..self.ws.len {
            self.mult[self.ws.row[t]] = self.ws.side[t] * self.ws.mu[t];
        }
        for &(r, s) in &self.capped {
            self.mult[r] = s * self.rb(qp, r).l1;
        }
        self.cond.adjoint(
            &self.vecs,
            &self.mult,
            &self.x,
            &self.u,
            &mut self.du,
            &mut self.pi,
            &mut self.buf.lam,
        );
        info.res_stationarity = self.du.iter().fold(0.0, |m, g| m.max(g.abs()));
        for k in 0..n {
            sol.pi[k]
                .as_mut_slice()
                .copy_from_slice(&self.pi[k * nx..(k + 1) * nx]);
        }
        info.objective = qp.objective(&sol.x, &sol.u);
    }
}

/// [`ActiveSetSolver::primal`] as a [`Kernel`].
struct Primal<'a> {
    s: &'a mut ActiveSetSolver,
    qp: &'a OcpQp,
}

impl Kernel for Primal<'_> {
    type Out = ();
    #[inline(always)]
    fn run(self) {
        self.s.primal_sums(self.qp);
    }
}

/// Column `j` of the Gram matrix kept in `gcol` (`m` entries per column; `j` computed).
#[inline]
fn gram_col(gcol: &[f64], m: usize, j: usize) -> &[f64] {
    &gcol[j * m..(j + 1) * m]
}

/// Copies the flat trajectory into `sol` (compile-time lengths when `NX, NU > 0`).
fn copy_out<const NX: usize, const NU: usize>(x: &[f64], u: &[f64], sol: &mut OcpQpSol) {
    let (nx, nu) = Sz::<NX, NU>::new(sol.x[0].len(), sol.u[0].len()).dims();
    for (k, xk) in sol.x.iter_mut().enumerate() {
        xk.as_mut_slice()[..nx].copy_from_slice(&x[k * nx..(k + 1) * nx]);
    }
    for (k, uk) in sol.u.iter_mut().enumerate() {
        uk.as_mut_slice()[..nu].copy_from_slice(&u[k * nu..(k + 1) * nu]);
    }
}

/// Whether every entry of `xs` is finite: `e * 0` is 0 exactly for finite `e` (NaN for
/// infinities and NaNs), summed in four independent lanes (no branch per entry, no serial
/// chain of additions).
fn all_finite(xs: &[f64]) -> bool {
    let mut acc = [0.0; 4];
    let chunks = xs.chunks_exact(4);
    let rest: f64 = chunks.remainder().iter().map(|e| e * 0.0).sum();
    for c in chunks {
        for l in 0..4 {
            acc[l] += c[l] * 0.0;
        }
    }
    (acc[0] + acc[1]) + (acc[2] + acc[3]) + rest == 0.0
}

/// `y += a x` (four lanes at a time: packed arithmetic).
#[inline(always)]
fn axpy(y: &mut [f64], a: f64, x: &[f64]) {
    let n = y.len().min(x.len());
    let (y, x) = (&mut y[..n], &x[..n]);
    let mut yc = y.chunks_exact_mut(4);
    let mut xc = x.chunks_exact(4);
    for (yb, xb) in (&mut yc).zip(&mut xc) {
        for l in 0..4 {
            yb[l] += a * xb[l];
        }
    }
    for (yi, xi) in yc.into_remainder().iter_mut().zip(xc.remainder()) {
        *yi += a * xi;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{DMatrix, DVector};

    /// A double integrator (N = 4) with bounded inputs and states; `scale` changes its
    /// dynamics (a re-linearisation).
    fn qp(scale: f64) -> OcpQp {
        let dims = OcpDims::new(4, 2, 1).unwrap();
        let mut qp = OcpQp::new(dims).unwrap();
        qp.x0 = DVector::from_vec(vec![1.0, 0.0]);
        for (k, st) in qp.stages.iter_mut().enumerate() {
            st.q_mat = DMatrix::identity(2, 2);
            if k < 4 {
                st.a = DMatrix::from_row_slice(2, 2, &[1.0, 0.1 * scale, 0.0, 1.0]);
                st.b = DMatrix::from_row_slice(2, 1, &[0.0, 0.1]);
                st.r_mat = DMatrix::identity(1, 1);
                st.lbu.fill(-1.0);
                st.ubu.fill(1.0);
            }
            st.lbx.fill(-5.0);
            st.ubx.fill(5.0);
        }
        qp
    }

    /// The prepares before a solver's first solve compute every row's Gram column; later
    /// ones only those of the likely rows (none here: nothing is active).
    #[test]
    fn only_the_first_solve_has_every_gram_column_prepared() {
        let mut s = ActiveSetSolver::new(&qp(1.0).dims, ActiveSetSettings::default()).unwrap();
        let mut sol = OcpQpSol::new(&qp(1.0).dims);
        s.prepare(&qp(1.0)).unwrap();
        assert!(s.gvalid.iter().all(|&v| v), "before the first solve");
        let info = s.solve(&qp(1.0), &mut sol).unwrap();
        assert_eq!((info.status, s.active_rows()), (SolveStatus::Solved, 0));
        s.prepare(&qp(1.01)).unwrap();
        assert!(s.gvalid.iter().all(|&v| !v), "after it");
        let eager = ActiveSetSettings {
            gram_in_prepare: true,
            ..ActiveSetSettings::default()
        };
        s.set_settings(eager).unwrap();
        s.prepare(&qp(1.02)).unwrap();
        assert!(s.gvalid.iter().all(|&v| v), "with gram_in_prepare");
    }

    /// The AVX copy of the kernels gives bit-identical solutions to the baseline copy (the
    /// same operations in the same order, four lanes at a time instead of two), on the
    /// paper's saturating sequence (the compile-time-sized kernels, many active rows) and on
    /// random 4-state QPs with general rows and soft bounds. On a CPU without AVX both
    /// solvers run the baseline copy and the test says so.
    #[test]
    fn avx_and_baseline_copies_give_identical_solutions() {
        use crate::test_fixtures::assert_copies_agree;
        use crate::OcpSolver;
        let new = |d: &OcpDims| ActiveSetSolver::new(d, ActiveSetSettings::default()).unwrap();
        crate::simd::Isa::note_if_baseline_only();
        let pair = |d: &OcpDims| -> (Box<dyn OcpSolver>, Box<dyn OcpSolver>) {
            let mut base = new(d);
            base.cond.use_baseline();
            (Box::new(new(d)), Box::new(base))
        };
        assert_copies_agree(pair, false, 4, 700..740);
    }

    /// A horizon whose dense workspace would not fit is refused at construction, before any
    /// allocation; the estimate counts every row the condensing creates.
    #[test]
    fn a_workspace_beyond_the_cap_is_an_error_before_allocation() {
        let huge = OcpDims::new(20_000, 4, 2).unwrap();
        let e = ActiveSetSolver::new(&huge, ActiveSetSettings::default()).unwrap_err();
        assert!(
            matches!(&e, OcpError::Dimension(m) if m.contains("N = 20000") && m.contains("GB")),
            "{e}"
        );
        let mut dims = OcpDims::new(20, 4, 2).unwrap();
        dims.ng[3] = 2;
        let solver = ActiveSetSolver::new(&dims, ActiveSetSettings::default()).unwrap();
        assert_eq!(solver.cond.m(), 20 * 2 + 20 * 4 + 2);
    }
}
