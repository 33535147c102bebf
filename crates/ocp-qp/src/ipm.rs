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
//! `W = lam / t` (soft rows: `W (l2 + W_s) / (l2 + W + W_s)`), solved by
//!
//! ```text
//! backward:  R_bar = R~ + B'P B,  S_bar = S~ + B'P A,  K = -R_bar^-1 S_bar,
//!            P = Q~ + A'P A + S_bar' K,        p = q_bar + K' r_bar
//! forward:   du = K dx + k,  dx+ = A dx + B du + e,  pi = P+ dx+ + p+
//! ```
//!
//! The factorisation (matrix pass) is done once per iteration; the predictor and the corrector
//! only repeat the vector pass. Primal infeasibility is detected by a Farkas certificate test
//! on the normalised multipliers; unboundedness by diverging iterates.

use crate::dense::{
    add_atb, chol_solve_vec, cholesky, gemv_acc, gemv_t_acc, lt_solve_mat, mul_into,
};
use crate::error::OcpError;
use crate::problem::{OcpDims, OcpQp, SoftPenalty};
use crate::settings::IpmSettings;
use crate::solution::{OcpQpSol, SolveInfo, SolveStatus};
use alloc::vec;
use alloc::vec::Vec;
use nalgebra::{DMatrix, DVector};

#[derive(Debug, Clone, Copy, PartialEq)]
enum RowKind {
    /// Entry `j` of `y = [u; x]`.
    Var(usize),
    /// General constraint row `i` (of `[D C] y`).
    General(usize),
}

/// One one-sided inequality `sign * (a'y) <= bound` (`- s` for a soft row).
#[derive(Debug, Clone, Copy, PartialEq)]
struct Row {
    kind: RowKind,
    sign: f64,
    bound: f64,
    soft: Option<SoftPenalty>,
}

/// The iterate and Newton data of one inequality row (array of structs: one bounds check per
/// row instead of one per quantity).
#[derive(Debug, Clone, Copy, Default)]
struct RowVars {
    /// Slack `t >= 0` and multiplier `lam >= 0` of the row.
    t: f64,
    lam: f64,
    /// Soft rows: the violation `s >= 0` and its multiplier.
    s: f64,
    lam_s: f64,
    /// Newton steps, and those of the predictor.
    dt: f64,
    dlam: f64,
    ds: f64,
    dlam_s: f64,
    dt_aff: f64,
    dlam_aff: f64,
    ds_aff: f64,
    dlam_s_aff: f64,
    /// Primal residual `a'y - s + t - b`, soft stationarity residual, complementarity targets.
    rp: f64,
    rs: f64,
    rc: f64,
    rc_s: f64,
    /// Soft-row elimination data `nu` and `D`, reciprocals and the plain weight `lam / t`.
    nu_soft: f64,
    d_soft: f64,
    inv_t: f64,
    inv_s: f64,
    inv_d: f64,
    w_raw: f64,
}

/// Per-stage scratch, sized in `new`.
#[derive(Debug, Clone)]
struct StageWork {
    nu: usize,
    nx: usize,
    rows: Vec<Row>,
    /// `[D C]` (ng x ny).
    g: DMatrix<f64>,
    /// Per-row slacks, multipliers, steps and their factorisation data.
    vars: Vec<RowVars>,
    /// Number of rows at the previous solve (multipliers are reused only if unchanged).
    prev_rows: usize,
    hess: DMatrix<f64>,
    grad: DVector<f64>,
    /// `H y + g` and `G' lam` (stationarity parts).
    hyg: DVector<f64>,
    glam: DVector<f64>,
    res: DVector<f64>,
    y: DVector<f64>,
    dy: DVector<f64>,
    pi: DVector<f64>,
    pi_new: DVector<f64>,
    e: DVector<f64>,
    rchol: DMatrix<f64>,
    kmat: DMatrix<f64>,
    kff: DVector<f64>,
    pmat: DMatrix<f64>,
    pvec: DVector<f64>,
    pb: DMatrix<f64>,
    pa: DMatrix<f64>,
    blk: DMatrix<f64>,
    pe: DVector<f64>,
    rbar: DVector<f64>,
}

impl StageWork {
    fn new(nx: usize, nu: usize, ng: usize, terminal: bool) -> Self {
        let ny = nx + nu;
        let cap = 2 * ny + 2 * ng;
        let dyn_nx = if terminal { 0 } else { nx };
        Self {
            nu,
            nx,
            rows: Vec::with_capacity(cap),
            g: DMatrix::zeros(ng, ny),
            vars: vec![RowVars::default(); cap],
            prev_rows: 0,
            hess: DMatrix::zeros(ny, ny),
            grad: DVector::zeros(ny),
            hyg: DVector::zeros(ny),
            glam: DVector::zeros(ny),
            res: DVector::zeros(ny),
            y: DVector::zeros(ny),
            dy: DVector::zeros(ny),
            pi: DVector::zeros(dyn_nx),
            pi_new: DVector::zeros(dyn_nx),
            e: DVector::zeros(dyn_nx),
            rchol: DMatrix::zeros(nu, nu),
            kmat: DMatrix::zeros(nu, nx),
            kff: DVector::zeros(nu),
            pmat: DMatrix::zeros(nx, nx),
            pvec: DVector::zeros(nx),
            pb: DMatrix::zeros(nx, nu),
            pa: DMatrix::zeros(nx, nx),
            blk: DMatrix::zeros(ny, ny),
            pe: DVector::zeros(nx),
            rbar: DVector::zeros(nu),
        }
    }
}

/// Pushes the finite sides of `lo <= a'y <= hi` as one-sided rows (`-a'y <= -lo`, `a'y <= hi`).
fn push_sides(rows: &mut Vec<Row>, kind: RowKind, lo: f64, hi: f64, soft: Option<SoftPenalty>) {
    for (sign, bound) in [(-1.0, -lo), (1.0, hi)] {
        if bound.is_finite() {
            rows.push(Row {
                kind,
                sign,
                bound,
                soft,
            });
        }
    }
}

/// `a'v` of row `r` for a stage vector `v = [u; x]` (`g` = the stage's `[D C]`).
fn row_dot(g: &DMatrix<f64>, r: &Row, v: &DVector<f64>) -> f64 {
    match r.kind {
        RowKind::Var(j) => r.sign * v[j],
        RowKind::General(i) => r.sign * (0..v.len()).map(|j| g[(i, j)] * v[j]).sum::<f64>(),
    }
}

/// `out += scale * a` of row `r`.
fn add_row(g: &DMatrix<f64>, r: &Row, scale: f64, out: &mut DVector<f64>) {
    match r.kind {
        RowKind::Var(j) => out[j] += scale * r.sign,
        RowKind::General(i) => {
            for j in 0..out.len() {
                out[j] += scale * r.sign * g[(i, j)];
            }
        }
    }
}

/// The fixed `x_0` part `a_x . x_0` of a stage-0 row.
fn fixed_x0_part(w: &StageWork, row: &Row) -> f64 {
    let (nu, nx) = (w.nu, w.nx);
    match row.kind {
        RowKind::Var(j) if j >= nu => row.sign * w.y[j],
        RowKind::Var(_) => 0.0,
        RowKind::General(i) => {
            row.sign * (0..nx).map(|j| w.g[(i, nu + j)] * w.y[nu + j]).sum::<f64>()
        }
    }
}

/// The Riccati interior-point solver for one set of dimensions.
#[derive(Debug, Clone)]
pub struct RiccatiIpm {
    dims: OcpDims,
    settings: IpmSettings,
    work: Vec<StageWork>,
    /// Whether the workspace holds the multipliers of a previous solve.
    solved_once: bool,
}

/// Distance from zero a warm start keeps slacks and multipliers at.
const WARM_FLOOR: f64 = 1e-3;

impl RiccatiIpm {
    /// Sizes all memory for `dims`; `solve` allocates nothing afterwards.
    pub fn new(dims: &OcpDims, settings: IpmSettings) -> Result<Self, OcpError> {
        dims.validate()?;
        settings.validate()?;
        let work = (0..=dims.n)
            .map(|k| StageWork::new(dims.nx, dims.nu_at(k), dims.ng[k], k == dims.n))
            .collect();
        Ok(Self {
            dims: dims.clone(),
            settings,
            work,
            solved_once: false,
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

    /// Shifts the kept multipliers and slacks one stage forward (stage k takes stage k+1's,
    /// the last input stage keeps its own) for a receding-horizon warm start; pair it with
    /// [`OcpQpSol::shift`]. Rows must have the same structure at every input stage (as in an
    /// MPC); where a stage's row count differs, that stage is left as it is.
    pub fn shift(&mut self) {
        let n = self.dims.n;
        for k in 0..n.saturating_sub(1) {
            let (lo, hi) = self.work.split_at_mut(k + 1);
            let (cur, next) = (&mut lo[k], &hi[0]);
            if cur.rows.len() == next.rows.len() {
                let m = cur.rows.len();
                cur.vars[..m].copy_from_slice(&next.vars[..m]);
            }
            cur.pi.copy_from(&next.pi);
        }
    }

    /// Solves `qp`, writing the solution into `sol` (whose primal part is the start point when
    /// `warm_start` is set). Errors only on mismatched dimensions; everything else is a status.
    pub fn solve(&mut self, qp: &OcpQp, sol: &mut OcpQpSol) -> Result<SolveInfo, OcpError> {
        #[cfg(feature = "std")]
        let start = std::time::Instant::now();
        if qp.dims != self.dims
            || sol.x.len() != self.dims.n + 1
            || sol.u.len() != self.dims.n
            || sol.pi.len() != self.dims.n
        {
            return Err(OcpError::DimsMismatch);
        }
        if sol.x.iter().any(|v| v.len() != self.dims.nx)
            || sol.u.iter().any(|v| v.len() != self.dims.nu)
        {
            return Err(OcpError::DimsMismatch);
        }
        let warm = self.settings.warm_start;
        self.setup(qp, sol, warm);
        let mut info = self.iterate(qp);
        if warm
            && matches!(
                info.status,
                SolveStatus::MaxIterations | SolveStatus::NumericalError
            )
        {
            // A warm start can leave the iterate badly centred; fall back to a cold start
            // (documented on `IpmSettings::warm_start`). Iterations add up.
            let first = info.iterations;
            self.setup(qp, sol, false);
            info = self.iterate(qp);
            info.iterations += first;
        }
        self.write_solution(sol);
        info.objective = self.objective(qp);
        #[cfg(feature = "std")]
        {
            info.solve_time_us = start.elapsed().as_secs_f64() * 1e6;
        }
        Ok(info)
    }

    /// Builds the rows, the start point and the multipliers.
    fn setup(&mut self, qp: &OcpQp, sol: &OcpQpSol, warm: bool) {
        let n = self.dims.n;
        for k in 0..=n {
            let st = &qp.stages[k];
            let w = &mut self.work[k];
            let (nu, nx) = (w.nu, w.nx);
            w.prev_rows = w.rows.len();
            w.rows.clear();
            for j in 0..nu {
                push_sides(&mut w.rows, RowKind::Var(j), st.lbu[j], st.ubu[j], None);
            }
            if k > 0 {
                for j in 0..nx {
                    push_sides(
                        &mut w.rows,
                        RowKind::Var(nu + j),
                        st.lbx[j],
                        st.ubx[j],
                        st.soft[j],
                    );
                }
            }
            let ng = w.g.nrows();
            for i in 0..ng {
                for j in 0..nu {
                    w.g[(i, j)] = st.dg[(i, j)];
                }
                for j in 0..nx {
                    w.g[(i, nu + j)] = st.cg[(i, j)];
                }
                push_sides(&mut w.rows, RowKind::General(i), st.lg[i], st.ug[i], None);
            }
            if k == 0 {
                for j in 0..nx {
                    w.y[nu + j] = qp.x0[j];
                }
            }
        }
        // Primal start: the warm start, or zero inputs rolled out through the dynamics.
        for k in 0..n {
            let (lo, hi) = self.work.split_at_mut(k + 1);
            let (cur, next) = (&mut lo[k], &mut hi[0]);
            let nu = cur.nu;
            if warm {
                for j in 0..nu {
                    cur.y[j] = sol.u[k][j];
                }
                for j in 0..cur.nx {
                    next.y[next.nu + j] = sol.x[k + 1][j];
                }
                cur.pi.copy_from(&sol.pi[k]);
            } else {
                for j in 0..nu {
                    cur.y[j] = 0.0;
                }
                let st = &qp.stages[k];
                let x = &cur.y.as_slice()[nu..];
                let xn = &mut next.y.as_mut_slice()[next.nu..];
                xn.copy_from_slice(st.c.as_slice());
                gemv_acc(xn, &st.a, x);
                cur.pi.fill(0.0);
            }
        }
        // A warm start keeps the previous solve's multipliers (when the rows are the same) and
        // moves slacks and multipliers a little away from zero.
        let floor = if warm { WARM_FLOOR } else { 1.0 };
        let reuse = warm && self.solved_once;
        for w in self.work.iter_mut() {
            let keep = reuse && w.prev_rows == w.rows.len();
            for r in 0..w.rows.len() {
                let row = w.rows[r];
                let rv = &mut w.vars[r];
                let ay = row_dot(&w.g, &row, &w.y);
                match row.soft {
                    None => {
                        rv.t = (row.bound - ay).max(floor);
                        rv.s = 0.0;
                    }
                    Some(_) => {
                        rv.s = (ay - row.bound).max(0.0) + floor;
                        rv.t = (row.bound - ay + rv.s).max(floor);
                        rv.lam_s = if keep { rv.lam_s.max(floor) } else { 1.0 };
                    }
                }
                rv.lam = if keep { rv.lam.max(floor) } else { 1.0 };
            }
        }
        self.solved_once = true;
    }

    /// Residuals at the current iterate; returns (stationarity, dynamics, inequality, mu,
    /// stationarity scale). The scale is `1 +` the largest term the stationarity residual is
    /// summed from (`H y + g`, `G' lam`, the dynamics multipliers): round-off in the residual is
    /// relative to it.
    fn residuals(&mut self, qp: &OcpQp) -> (f64, f64, f64, f64, f64) {
        let n = self.dims.n;
        let (mut rs, mut re, mut ri, mut comp, mut m) = (0.0f64, 0.0f64, 0.0f64, 0.0f64, 0usize);
        for k in 0..=n {
            let st = &qp.stages[k];
            let w = &mut self.work[k];
            let nu = w.nu;
            // H y + g with H = [R S; S' Q], y = [u; x].
            {
                let (u, x) = w.y.as_slice().split_at(nu);
                let (hu, hx) = w.hyg.as_mut_slice().split_at_mut(nu);
                hu.copy_from_slice(st.r.as_slice());
                gemv_acc(hu, &st.r_mat, u);
                gemv_acc(hu, &st.s_mat, x);
                hx.copy_from_slice(st.q.as_slice());
                gemv_acc(hx, &st.q_mat, x);
                gemv_t_acc(hx, &st.s_mat, u);
            }
            w.glam.fill(0.0);
            for r in 0..w.rows.len() {
                let row = w.rows[r];
                let rv = &mut w.vars[r];
                let ay = row_dot(&w.g, &row, &w.y);
                add_row(&w.g, &row, rv.lam, &mut w.glam);
                rv.rp = ay - rv.s + rv.t - row.bound;
                ri = ri.max((ay - rv.s - row.bound).max(0.0));
                comp += rv.lam * rv.t;
                m += 1;
                if let Some(p) = row.soft {
                    rv.rs = p.l1 + p.l2 * rv.s - rv.lam - rv.lam_s;
                    rs = rs.max(rv.rs.abs());
                    comp += rv.lam_s * rv.s;
                    m += 1;
                }
            }
            w.res.copy_from(&w.hyg);
            w.res += &w.glam;
        }
        // Dynamics terms of the stationarity residual and the dynamics defect.
        for k in 0..n {
            let (lo, hi) = self.work.split_at_mut(k + 1);
            let (cur, next) = (&mut lo[k], &mut hi[0]);
            let st = &qp.stages[k];
            let nu = cur.nu;
            {
                let pi = cur.pi.as_slice();
                let (ru, rx) = cur.res.as_mut_slice().split_at_mut(nu);
                gemv_t_acc(ru, &st.b, pi);
                gemv_t_acc(rx, &st.a, pi);
                for (r, p) in next.res.as_mut_slice()[next.nu..].iter_mut().zip(pi) {
                    *r -= p;
                }
            }
            let (u, x) = cur.y.as_slice().split_at(nu);
            let e = cur.e.as_mut_slice();
            e.copy_from_slice(st.c.as_slice());
            gemv_acc(e, &st.a, x);
            gemv_acc(e, &st.b, u);
            for (ei, xn) in e.iter_mut().zip(&next.y.as_slice()[next.nu..]) {
                *ei -= xn;
                re = re.max(ei.abs());
            }
        }
        let mut scale: f64 = 1.0;
        for (k, w) in self.work.iter().enumerate() {
            let len = if k == 0 { w.nu } else { w.res.len() };
            for j in 0..len {
                rs = rs.max(w.res[j].abs());
                let dyn_part = w.res[j] - w.hyg[j] - w.glam[j];
                scale = scale.max(1.0 + w.hyg[j].abs().max(w.glam[j].abs()).max(dyn_part.abs()));
            }
        }
        let mu = if m > 0 { comp / m as f64 } else { 0.0 };
        (rs, re, ri, mu, scale)
    }

    /// The Farkas test: normalised multipliers with `G'lam + E'pi ~ 0` and `h'lam + f'pi < 0`.
    fn infeasibility_certificate(&self, qp: &OcpQp) -> bool {
        let mut scale: f64 = 0.0;
        for w in &self.work {
            for (row, rv) in w.rows.iter().zip(&w.vars) {
                if row.soft.is_none() {
                    scale = scale.max(rv.lam);
                }
            }
            scale = scale.max(w.pi.amax());
        }
        if scale.is_nan() || scale <= 1.0 {
            return false;
        }
        let tol = self.settings.tol_infeasibility * scale;
        let mut value = 0.0;
        for (k, w) in self.work.iter().enumerate() {
            let len = if k == 0 { w.nu } else { w.res.len() };
            for j in 0..len {
                // res - (H y + g) = G'lam + E'pi.
                if (w.res[j] - w.hyg[j]).abs() > tol || w.hyg[j].abs() > tol {
                    return false;
                }
            }
            for (row, rv) in w.rows.iter().zip(&w.vars) {
                if row.soft.is_some() {
                    continue;
                }
                let mut b = row.bound;
                if k == 0 {
                    // The fixed x_0 part of the row moves to the bound.
                    b -= fixed_x0_part(w, row);
                }
                value += b * rv.lam;
            }
        }
        for k in 0..self.dims.n {
            let st = &qp.stages[k];
            let pi = &self.work[k].pi;
            value -= pi.dot(&st.c);
            if k == 0 {
                for i in 0..st.a.nrows() {
                    let mut ax = 0.0;
                    for j in 0..st.a.ncols() {
                        ax += st.a[(i, j)] * qp.x0[j];
                    }
                    value -= pi[i] * ax;
                }
            }
        }
        value < -tol
    }

    /// Effective row weights, the stage Hessians and the Riccati factorisation.
    fn factorize(&mut self, qp: &OcpQp) -> bool {
        let n = self.dims.n;
        let reg = self.settings.regularization;
        for k in 0..=n {
            let st = &qp.stages[k];
            let w = &mut self.work[k];
            let (nu, nx) = (w.nu, w.nx);
            w.hess.view_mut((0, 0), (nu, nu)).copy_from(&st.r_mat);
            w.hess.view_mut((0, nu), (nu, nx)).copy_from(&st.s_mat);
            w.hess.view_mut((nu, 0), (nx, nu)).tr_copy_from(&st.s_mat);
            w.hess.view_mut((nu, nu), (nx, nx)).copy_from(&st.q_mat);
            for r in 0..w.rows.len() {
                let row = w.rows[r];
                let rv = &mut w.vars[r];
                rv.inv_t = 1.0 / rv.t;
                let wt = rv.lam * rv.inv_t;
                rv.w_raw = wt;
                let eff = match row.soft {
                    None => wt,
                    Some(p) => {
                        rv.inv_s = 1.0 / rv.s;
                        let ws = rv.lam_s * rv.inv_s;
                        rv.d_soft = p.l2 + wt + ws;
                        rv.inv_d = 1.0 / rv.d_soft;
                        wt * (p.l2 + ws) * rv.inv_d
                    }
                };
                match row.kind {
                    RowKind::Var(j) => w.hess[(j, j)] += eff,
                    RowKind::General(i) => {
                        let ny = nu + nx;
                        for a in 0..ny {
                            let ga = w.g[(i, a)] * eff;
                            if ga != 0.0 {
                                for b in 0..ny {
                                    w.hess[(a, b)] += ga * w.g[(i, b)];
                                }
                            }
                        }
                    }
                }
            }
        }
        // Terminal cost-to-go.
        {
            let w = &mut self.work[n];
            let nx = w.nx;
            let hess = &w.hess;
            w.pmat.copy_from(&hess.view((0, 0), (nx, nx)));
        }
        for k in (0..n).rev() {
            let (lo, hi) = self.work.split_at_mut(k + 1);
            let (cur, next) = (&mut lo[k], &hi[0]);
            let st = &qp.stages[k];
            let (nu, nx) = (cur.nu, cur.nx);
            // The stage block [R_bar S_bar; S_bar' Q_bar] = hess + [B A]' P+ [B A], factored
            // whole: its Schur complement P = Q_bar - S_bar' R_bar^-1 S_bar comes out as
            // L22 L22' and stays positive semi-definite even when the weights are huge.
            mul_into(&mut cur.pb, &next.pmat, &st.b);
            mul_into(&mut cur.pa, &next.pmat, &st.a);
            cur.blk.copy_from(&cur.hess);
            add_atb(&mut cur.blk, 0, 0, &st.b, &cur.pb);
            // The factorisation reads the lower triangle: S_bar' = S' + A' P+ B.
            add_atb(&mut cur.blk, nu, 0, &st.a, &cur.pb);
            add_atb(&mut cur.blk, nu, nu, &st.a, &cur.pa);
            if !cholesky(&mut cur.blk, nu + nx, reg) {
                return false;
            }
            cur.rchol.copy_from(&cur.blk.view((0, 0), (nu, nu)));
            // K = -R_bar^-1 S_bar = -L11^-T L21^T.
            cur.kmat.tr_copy_from(&cur.blk.view((nu, 0), (nx, nu)));
            lt_solve_mat(&cur.rchol, nu, &mut cur.kmat);
            cur.kmat.neg_mut();
            // P = L22 L22^T.
            let l22 = cur.blk.view((nu, nu), (nx, nx));
            for a in 0..nx {
                for b in 0..=a {
                    let mut v = 0.0;
                    for c in 0..=b {
                        v += l22[(a, c)] * l22[(b, c)];
                    }
                    cur.pmat[(a, b)] = v;
                    cur.pmat[(b, a)] = v;
                }
            }
            if cur.pmat.iter().any(|v| !v.is_finite()) {
                return false;
            }
        }
        true
    }

    /// Newton direction for complementarity targets `rc`, `rc_s` (already in the work arrays).
    fn direction(&mut self, qp: &OcpQp) {
        let n = self.dims.n;
        for w in self.work.iter_mut() {
            w.grad.copy_from(&w.hyg);
            w.grad += &w.glam;
            for r in 0..w.rows.len() {
                let row = w.rows[r];
                let rv = &mut w.vars[r];
                let mut v = (rv.lam * rv.rp - rv.rc) * rv.inv_t;
                if row.soft.is_some() {
                    let vs = -rv.rc_s * rv.inv_s;
                    rv.nu_soft = v + vs - rv.rs;
                    v -= rv.w_raw * rv.nu_soft * rv.inv_d;
                }
                add_row(&w.g, &row, v, &mut w.grad);
            }
        }
        // Backward vector pass.
        {
            let w = &mut self.work[n];
            let nx = w.nx;
            let grad = &w.grad;
            w.pvec.copy_from(&grad.rows(0, nx));
        }
        for k in (0..n).rev() {
            let (lo, hi) = self.work.split_at_mut(k + 1);
            let (cur, next) = (&mut lo[k], &hi[0]);
            let st = &qp.stages[k];
            let nu = cur.nu;
            let pe = cur.pe.as_mut_slice();
            pe.copy_from_slice(next.pvec.as_slice());
            gemv_acc(pe, &next.pmat, cur.e.as_slice());
            let (gu, gx) = cur.grad.as_slice().split_at(nu);
            let rbar = cur.rbar.as_mut_slice();
            rbar.copy_from_slice(gu);
            gemv_t_acc(rbar, &st.b, pe);
            let pvec = cur.pvec.as_mut_slice();
            pvec.copy_from_slice(gx);
            gemv_t_acc(pvec, &st.a, pe);
            gemv_t_acc(pvec, &cur.kmat, rbar);
            cur.kff.copy_from(&cur.rbar);
            chol_solve_vec(&cur.rchol, nu, &mut cur.kff);
            cur.kff.neg_mut();
        }
        // Forward pass.
        {
            let w = &mut self.work[0];
            let nu = w.nu;
            w.dy.as_mut_slice()[nu..].fill(0.0);
        }
        for k in 0..n {
            let (lo, hi) = self.work.split_at_mut(k + 1);
            let (cur, next) = (&mut lo[k], &mut hi[0]);
            let st = &qp.stages[k];
            let nu = cur.nu;
            let (du, dx) = cur.dy.as_mut_slice().split_at_mut(nu);
            du.copy_from_slice(cur.kff.as_slice());
            gemv_acc(du, &cur.kmat, dx);
            let dxn = &mut next.dy.as_mut_slice()[next.nu..];
            dxn.copy_from_slice(cur.e.as_slice());
            gemv_acc(dxn, &st.a, dx);
            gemv_acc(dxn, &st.b, du);
            let pi_new = cur.pi_new.as_mut_slice();
            pi_new.copy_from_slice(next.pvec.as_slice());
            gemv_acc(pi_new, &next.pmat, dxn);
        }
        // Recover slacks and multipliers.
        for w in self.work.iter_mut() {
            for r in 0..w.rows.len() {
                let row = w.rows[r];
                let rv = &mut w.vars[r];
                let ady = row_dot(&w.g, &row, &w.dy);
                let wt = rv.w_raw;
                let ds = match row.soft {
                    None => 0.0,
                    Some(_) => (wt * ady + rv.nu_soft) * rv.inv_d,
                };
                let vh = (rv.lam * rv.rp - rv.rc) * rv.inv_t;
                rv.ds = ds;
                rv.dlam = wt * (ady - ds) + vh;
                rv.dt = -(ady - ds + rv.rp);
                rv.dlam_s = if row.soft.is_some() {
                    -(rv.lam_s * ds + rv.rc_s) * rv.inv_s
                } else {
                    0.0
                };
            }
        }
    }

    /// The largest step keeping slacks and multipliers non-negative (may exceed 1).
    fn step_length(&self) -> f64 {
        let mut a = f64::INFINITY;
        let limit = |a: f64, v: f64, dv: f64| if dv < 0.0 { a.min(-v / dv) } else { a };
        for w in &self.work {
            for (row, rv) in w.rows.iter().zip(&w.vars) {
                a = limit(limit(a, rv.t, rv.dt), rv.lam, rv.dlam);
                if row.soft.is_some() {
                    a = limit(limit(a, rv.s, rv.ds), rv.lam_s, rv.dlam_s);
                }
            }
        }
        a
    }

    fn iterate(&mut self, qp: &OcpQp) -> SolveInfo {
        let s = self.settings;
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
        for it in 0..=s.max_iterations {
            let (rs, re, ri, mu, scale) = self.residuals(qp);
            info.res_stationarity = rs;
            info.res_dynamics = re;
            info.res_inequality = ri;
            info.mu = mu;
            info.iterations = it;
            if !(rs.is_finite() && re.is_finite() && ri.is_finite() && mu.is_finite()) {
                info.status = SolveStatus::NumericalError;
                return info;
            }
            if rs <= s.tol_stationarity * scale
                && re <= s.tol_feasibility
                && ri <= s.tol_feasibility
                && mu <= s.tol_complementarity
            {
                info.status = SolveStatus::Solved;
                return info;
            }
            if self.infeasibility_certificate(qp) {
                info.status = SolveStatus::PrimalInfeasible;
                return info;
            }
            if self.work.iter().any(|w| w.y.amax() > 1e12) {
                info.status = SolveStatus::DualInfeasible;
                return info;
            }
            if it == s.max_iterations {
                break;
            }
            if !self.factorize(qp) {
                info.status = SolveStatus::NumericalError;
                return info;
            }
            // Predictor (affine scaling).
            for w in self.work.iter_mut() {
                for r in 0..w.rows.len() {
                    let rv = &mut w.vars[r];
                    rv.rc = rv.lam * rv.t;
                    rv.rc_s = rv.lam_s * rv.s;
                }
            }
            self.direction(qp);
            let alpha_aff = self.step_length().min(1.0);
            let mut comp = 0.0;
            let mut m = 0usize;
            for w in self.work.iter_mut() {
                for r in 0..w.rows.len() {
                    let rv = &mut w.vars[r];
                    comp += (rv.lam + alpha_aff * rv.dlam) * (rv.t + alpha_aff * rv.dt);
                    m += 1;
                    if w.rows[r].soft.is_some() {
                        comp += (rv.lam_s + alpha_aff * rv.dlam_s) * (rv.s + alpha_aff * rv.ds);
                        m += 1;
                    }
                    rv.dt_aff = rv.dt;
                    rv.dlam_aff = rv.dlam;
                    rv.ds_aff = rv.ds;
                    rv.dlam_s_aff = rv.dlam_s;
                }
            }
            let sigma = if m > 0 && mu > 0.0 {
                let ratio = (comp / m as f64) / mu;
                (ratio * ratio * ratio).clamp(0.0, 1.0)
            } else {
                0.0
            };
            // Corrector. The centring target never drops below a tenth of the complementarity
            // tolerance: pushing mu further only ill-conditions the Newton systems.
            let target = (sigma * mu).max(0.1 * s.tol_complementarity);
            for w in self.work.iter_mut() {
                for r in 0..w.rows.len() {
                    let rv = &mut w.vars[r];
                    rv.rc = rv.lam * rv.t + rv.dlam_aff * rv.dt_aff - target;
                    rv.rc_s = rv.lam_s * rv.s + rv.dlam_s_aff * rv.ds_aff - target;
                }
            }
            self.direction(qp);
            let alpha = (s.step_fraction * self.step_length()).min(1.0);
            if alpha.is_nan() || alpha <= 0.0 {
                info.status = SolveStatus::NumericalError;
                return info;
            }
            for w in self.work.iter_mut() {
                w.y.axpy(alpha, &w.dy, 1.0);
                let (pi_new, pi) = (&w.pi_new, &mut w.pi);
                for j in 0..pi.len() {
                    pi[j] += alpha * (pi_new[j] - pi[j]);
                }
                for r in 0..w.rows.len() {
                    let rv = &mut w.vars[r];
                    rv.t += alpha * rv.dt;
                    rv.lam += alpha * rv.dlam;
                    if w.rows[r].soft.is_some() {
                        rv.s += alpha * rv.ds;
                        rv.lam_s += alpha * rv.dlam_s;
                    }
                }
            }
        }
        info
    }

    fn write_solution(&self, sol: &mut OcpQpSol) {
        for (k, w) in self.work.iter().enumerate() {
            sol.x[k].copy_from(&w.y.rows(w.nu, w.nx));
            if k < self.dims.n {
                sol.u[k].copy_from(&w.y.rows(0, w.nu));
                sol.pi[k].copy_from(&w.pi);
            }
        }
    }

    /// Objective at the iterate (allocation-free; soft penalties included).
    fn objective(&self, qp: &OcpQp) -> f64 {
        let mut j = 0.0;
        for (k, w) in self.work.iter().enumerate() {
            let st = &qp.stages[k];
            let (nu, nx) = (w.nu, w.nx);
            let y = &w.y;
            for a in 0..nx {
                let xa = y[nu + a];
                j += st.q[a] * xa;
                for b in 0..nx {
                    j += 0.5 * xa * st.q_mat[(a, b)] * y[nu + b];
                }
            }
            for a in 0..nu {
                j += st.r[a] * y[a];
                for b in 0..nu {
                    j += 0.5 * y[a] * st.r_mat[(a, b)] * y[b];
                }
                for b in 0..nx {
                    j += y[a] * st.s_mat[(a, b)] * y[nu + b];
                }
            }
            for r in 0..w.rows.len() {
                if let Some(p) = w.rows[r].soft {
                    let viol = (row_dot(&w.g, &w.rows[r], y) - w.rows[r].bound).max(0.0);
                    j += p.l1 * viol + 0.5 * p.l2 * viol * viol;
                }
            }
        }
        j
    }
}
