//! The inequality rows of the interior point: every finite side of a bound, as one-sided rows
//! `a'y <= b` of the stacked stage vector `y = [u_0; x_0; u_1; x_1; ...; x_N]`, with their
//! slacks, multipliers, Newton steps and elimination data (every stage block of `y` is
//! `nu + nx` long, the terminal one too: its `u` part is padding).
//!
//! A row is either a box row (`a = +-e_j`: one entry of `y`, read by index) or a general row
//! (`+-[D C]` of its stage, stored row-major). A soft row `a'y - s <= b` has a violation
//! `s >= 0` with multiplier `lam_s` and the cost `l1 s + 1/2 l2 s^2`. All rows live in one
//! array in stage order (box rows first within a stage), so every pass is one linear sweep.

use crate::problem::{OcpQp, SoftPenalty};
use alloc::vec;
use alloc::vec::Vec;

/// The fixed description of one row.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Row {
    /// Box row: the index of its entry in `y`. General row: the offset of its `[D C]` in `g`.
    col: usize,
    /// General rows: the offset of the stage in `y` and the stage's length `nu + nx`.
    stage_off: usize,
    len: usize,
    general: bool,
    /// `+1` for an upper side, `-1` for a lower side (`-a'y <= -lo`).
    sign: f64,
    bound: f64,
    soft: Option<SoftPenalty>,
}

/// The iterate and Newton data of one row.
#[derive(Debug, Clone, Copy, Default)]
pub(super) struct RowVars {
    /// Slack `t >= 0` and multiplier `lam >= 0`.
    t: f64,
    lam: f64,
    /// Soft rows: the violation `s >= 0` and its multiplier `lam_s >= 0` (0 for hard rows).
    s: f64,
    lam_s: f64,
    /// Newton steps.
    dt: f64,
    dlam: f64,
    ds: f64,
    dlam_s: f64,
    /// Steps of the predictor.
    dt_aff: f64,
    dlam_aff: f64,
    ds_aff: f64,
    dlam_s_aff: f64,
    /// Primal residual `a'y - s + t - b` and soft stationarity residual `l1 + l2 s - lam -
    /// lam_s`.
    rp: f64,
    rs: f64,
    /// Complementarity targets of the Newton step (`lam t`, `lam_s s` minus the centring).
    rc: f64,
    rc_s: f64,
    /// Elimination data: `1/t`, `1/s`, `lam/t`, the soft-row `D = l2 + lam/t + lam_s/s`, its
    /// inverse, the soft right-hand side `nu`, and the row's weight in the Hessian.
    inv_t: f64,
    inv_s: f64,
    w_raw: f64,
    inv_d: f64,
    nu_soft: f64,
    eff: f64,
}

/// All rows of a QP, with their iterate.
#[derive(Debug, Clone)]
pub(super) struct Rows {
    rows: Vec<Row>,
    vars: Vec<RowVars>,
    /// Rows of stage `k`: `start[k]..start[k + 1]`.
    start: Vec<usize>,
    /// Row counts per stage at the previous solve (its multipliers are reused only if equal).
    prev_len: Vec<usize>,
    /// The general rows' `[D C]`, row-major, stage after stage.
    g: Vec<f64>,
}

/// Pushes the finite sides of `lo <= a'y <= hi`.
fn push_sides(rows: &mut Vec<Row>, proto: Row, lo: f64, hi: f64) {
    for (sign, bound) in [(-1.0, -lo), (1.0, hi)] {
        if bound.is_finite() {
            rows.push(Row {
                sign,
                bound,
                ..proto
            });
        }
    }
}

impl Rows {
    /// Capacity for every side of every bound and general row (`ng[k]` rows at stage `k`).
    pub fn new(n: usize, nx: usize, nu: usize, ng: &[usize]) -> Self {
        let ny = nx + nu;
        let cap: usize = (0..=n).map(|k| 2 * (ny + ng[k])).sum();
        let glen: usize = (0..=n).map(|k| ng[k] * if k < n { ny } else { nx }).sum();
        Self {
            rows: Vec::with_capacity(cap),
            vars: vec![RowVars::default(); cap],
            start: vec![0; n + 2],
            prev_len: vec![0; n + 1],
            g: vec![0.0; glen],
        }
    }

    /// Rebuilds the rows from the bounds of `qp` (`ny` = `nu + nx`; stage `k`'s block `[u; x]`
    /// starts at `k ny` in `y`). The iterate stays where it is, row by row.
    pub fn build(&mut self, qp: &OcpQp, ny: usize) {
        let (n, nx, nu) = (qp.dims.n, qp.dims.nx, qp.dims.nu);
        for k in 0..=n {
            self.prev_len[k] = self.start[k + 1] - self.start[k];
        }
        self.rows.clear();
        let mut goff = 0;
        for (k, st) in qp.stages.iter().enumerate() {
            self.start[k] = self.rows.len();
            let off = k * ny;
            let nu_k = if k < n { nu } else { 0 };
            // General rows of the terminal stage see its x only.
            let gen_off = if k < n { off } else { off + nu };
            let proto = |col, general, len| Row {
                col,
                stage_off: gen_off,
                len,
                general,
                sign: 0.0,
                bound: 0.0,
                soft: None,
            };
            for j in 0..nu_k {
                push_sides(
                    &mut self.rows,
                    proto(off + j, false, 1),
                    st.lbu[j],
                    st.ubu[j],
                );
            }
            if k > 0 {
                for j in 0..nx {
                    let row = Row {
                        soft: st.soft[j],
                        ..proto(off + nu + j, false, 1)
                    };
                    push_sides(&mut self.rows, row, st.lbx[j], st.ubx[j]);
                }
            }
            let len = nu_k + nx;
            for i in 0..st.lg.len() {
                let g = &mut self.g[goff..goff + len];
                for j in 0..nu_k {
                    g[j] = st.dg[(i, j)];
                }
                for j in 0..nx {
                    g[nu_k + j] = st.cg[(i, j)];
                }
                push_sides(&mut self.rows, proto(goff, true, len), st.lg[i], st.ug[i]);
                goff += len;
            }
        }
        self.start[n + 1] = self.rows.len();
    }

    /// `a'v` of row `r` for the stacked vector `v`.
    #[inline]
    fn dot(&self, r: &Row, v: &[f64]) -> f64 {
        if r.general {
            let g = &self.g[r.col..r.col + r.len];
            let vs = &v[r.stage_off..r.stage_off + r.len];
            r.sign * g.iter().zip(vs).map(|(a, b)| a * b).sum::<f64>()
        } else {
            r.sign * v[r.col]
        }
    }

    /// `out += scale a` of row `r`.
    #[inline]
    fn add(&self, r: &Row, scale: f64, out: &mut [f64]) {
        if r.general {
            let g = &self.g[r.col..r.col + r.len];
            let os = &mut out[r.stage_off..r.stage_off + r.len];
            for (o, a) in os.iter_mut().zip(g) {
                *o += scale * r.sign * a;
            }
        } else {
            out[r.col] += scale * r.sign;
        }
    }

    /// Slacks and multipliers at the start point `y`: slacks at least `floor` from zero,
    /// multipliers 1, or (with `reuse`) the previous solve's, where a stage kept its rows.
    pub fn start_point(&mut self, y: &[f64], floor: f64, reuse: bool) {
        for k in 0..self.prev_len.len() {
            let (a, b) = (self.start[k], self.start[k + 1]);
            let keep = reuse && self.prev_len[k] == b - a;
            for i in a..b {
                let row = self.rows[i];
                let ay = self.dot(&row, y);
                let rv = &mut self.vars[i];
                match row.soft {
                    None => {
                        rv.t = (row.bound - ay).max(floor);
                        rv.s = 0.0;
                        rv.lam_s = 0.0;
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
    }

    /// Shifts the iterate one stage forward (stage `k` takes stage `k + 1`'s, where both have
    /// the same number of rows) for a receding-horizon warm start.
    pub fn shift(&mut self) {
        let n = self.prev_len.len() - 1;
        for k in 0..n.saturating_sub(1) {
            let (a, b, c) = (self.start[k], self.start[k + 1], self.start[k + 2]);
            if b - a == c - b {
                self.vars.copy_within(b..c, a);
            }
        }
    }

    /// Row residuals at `y`; adds `G' lam` to `glam`. Returns (the largest violation
    /// `a'y - s - b`, the largest soft stationarity residual, the summed complementarity, the
    /// number of complementarity pairs).
    pub fn residuals(&mut self, y: &[f64], glam: &mut [f64]) -> (f64, f64, f64, usize) {
        let (mut ri, mut rs, mut comp, mut m) = (0.0f64, 0.0f64, 0.0, 0);
        for i in 0..self.rows.len() {
            let row = self.rows[i];
            let ay = self.dot(&row, y);
            let lam = self.vars[i].lam;
            self.add(&row, lam, glam);
            let rv = &mut self.vars[i];
            rv.rp = ay - rv.s + rv.t - row.bound;
            ri = ri.max(ay - rv.s - row.bound);
            comp += rv.lam * rv.t;
            m += 1;
            if let Some(p) = row.soft {
                rv.rs = p.l1 + p.l2 * rv.s - rv.lam - rv.lam_s;
                rs = rs.max(rv.rs.abs());
                comp += rv.lam_s * rv.s;
                m += 1;
            }
        }
        (ri.max(0.0), rs, comp, m)
    }

    /// The rows' Hessian weights of this iterate (`lam / t`; soft rows eliminate `s`). Box
    /// rows add theirs to `hdiag` (the diagonal of the Hessian of `y`), general rows keep
    /// theirs for [`Rows::add_general_hessian`].
    pub fn weights(&mut self, hdiag: &mut [f64]) {
        hdiag.fill(0.0);
        for (row, rv) in self.rows.iter().zip(self.vars.iter_mut()) {
            rv.inv_t = 1.0 / rv.t;
            let wt = rv.lam * rv.inv_t;
            rv.w_raw = wt;
            rv.eff = match row.soft {
                None => wt,
                Some(p) => {
                    rv.inv_s = 1.0 / rv.s;
                    let ws = rv.lam_s * rv.inv_s;
                    rv.inv_d = 1.0 / (p.l2 + wt + ws);
                    wt * (p.l2 + ws) * rv.inv_d
                }
            };
            if !row.general {
                hdiag[row.col] += rv.eff;
            }
        }
    }

    /// Adds `sum eff a a'` of the general rows of stage `k` to the stage block `blk`
    /// (column-major, leading dimension `ld`, lower triangle).
    pub fn add_general_hessian(&self, k: usize, blk: &mut [f64], ld: usize) {
        for i in self.start[k]..self.start[k + 1] {
            let row = &self.rows[i];
            if !row.general {
                continue;
            }
            let g = &self.g[row.col..row.col + row.len];
            let eff = self.vars[i].eff;
            for (b, &gb) in g.iter().enumerate() {
                let gbe = gb * eff;
                if gbe != 0.0 {
                    for a in b..row.len {
                        blk[a + b * ld] += g[a] * gbe;
                    }
                }
            }
        }
    }

    /// Adds the rows' part of the Newton right-hand side to `grad`.
    pub fn add_gradient(&mut self, grad: &mut [f64]) {
        for i in 0..self.rows.len() {
            let row = self.rows[i];
            let rv = &mut self.vars[i];
            let mut v = (rv.lam * rv.rp - rv.rc) * rv.inv_t;
            if row.soft.is_some() {
                rv.nu_soft = v - rv.rc_s * rv.inv_s - rv.rs;
                v -= rv.w_raw * rv.nu_soft * rv.inv_d;
            }
            self.add(&row, v, grad);
        }
    }

    /// Recovers the slack and multiplier steps from the primal step `dy`.
    pub fn recover(&mut self, dy: &[f64]) {
        for i in 0..self.rows.len() {
            let row = self.rows[i];
            let ady = self.dot(&row, dy);
            let rv = &mut self.vars[i];
            let wt = rv.w_raw;
            let vh = (rv.lam * rv.rp - rv.rc) * rv.inv_t;
            let ds = if row.soft.is_some() {
                (wt * ady + rv.nu_soft) * rv.inv_d
            } else {
                0.0
            };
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

    /// The largest step keeping slacks and multipliers non-negative (may exceed 1). Divides
    /// only where a component limits the step found so far.
    pub fn step_length(&self) -> f64 {
        let mut a = f64::INFINITY;
        let limit = |a: f64, v: f64, dv: f64| if dv * a < -v { -v / dv } else { a };
        for (row, rv) in self.rows.iter().zip(&self.vars) {
            a = limit(limit(a, rv.t, rv.dt), rv.lam, rv.dlam);
            if row.soft.is_some() {
                a = limit(limit(a, rv.s, rv.ds), rv.lam_s, rv.dlam_s);
            }
        }
        a
    }

    /// Predictor targets: the complementarity products themselves.
    pub fn set_affine_targets(&mut self) {
        for rv in self.vars.iter_mut().take(self.rows.len()) {
            rv.rc = rv.lam * rv.t;
            rv.rc_s = rv.lam_s * rv.s;
        }
    }

    /// Keeps the predictor's steps and returns the complementarity sum after a step `alpha`
    /// along them (hard rows have `s = lam_s = 0`, so their soft terms vanish).
    pub fn affine_complementarity(&mut self, alpha: f64) -> f64 {
        let mut comp = 0.0;
        for rv in self.vars.iter_mut().take(self.rows.len()) {
            comp += (rv.lam + alpha * rv.dlam) * (rv.t + alpha * rv.dt);
            comp += (rv.lam_s + alpha * rv.dlam_s) * (rv.s + alpha * rv.ds);
            rv.dt_aff = rv.dt;
            rv.dlam_aff = rv.dlam;
            rv.ds_aff = rv.ds;
            rv.dlam_s_aff = rv.dlam_s;
        }
        comp
    }

    /// Mehrotra's corrector targets with the centring `target`.
    pub fn set_corrector_targets(&mut self, target: f64) {
        for rv in self.vars.iter_mut().take(self.rows.len()) {
            rv.rc = rv.lam * rv.t + rv.dlam_aff * rv.dt_aff - target;
            rv.rc_s = rv.lam_s * rv.s + rv.dlam_s_aff * rv.ds_aff - target;
        }
    }

    /// Takes the step `alpha`.
    pub fn update(&mut self, alpha: f64) {
        for (row, rv) in self.rows.iter().zip(self.vars.iter_mut()) {
            rv.t += alpha * rv.dt;
            rv.lam += alpha * rv.dlam;
            if row.soft.is_some() {
                rv.s += alpha * rv.ds;
                rv.lam_s += alpha * rv.dlam_s;
            }
        }
    }

    /// The largest multiplier of a hard row.
    pub fn max_hard_multiplier(&self) -> f64 {
        self.rows
            .iter()
            .zip(&self.vars)
            .filter(|(row, _)| row.soft.is_none())
            .fold(0.0, |m, (_, rv)| m.max(rv.lam))
    }

    /// `sum b lam` over the hard rows, with the fixed `x_0` part of the stage-0 rows moved to
    /// their bounds (`y` holds `x_0` after stage 0's `nu` inputs).
    pub fn bound_dot_multipliers(&self, y: &[f64], nu: usize) -> f64 {
        let mut value = 0.0;
        for (i, (row, rv)) in self.rows.iter().zip(&self.vars).enumerate() {
            if row.soft.is_some() {
                continue;
            }
            let mut b = row.bound;
            if i < self.start[1] && row.general {
                let g = &self.g[row.col + nu..row.col + row.len];
                let x0 = &y[nu..row.len];
                b -= row.sign * g.iter().zip(x0).map(|(a, x)| a * x).sum::<f64>();
            }
            value += b * rv.lam;
        }
        value
    }
}
