//! The condensed view of an OCP-QP for the active-set solver: the states eliminated through
//! the dynamics leave the inputs `U = (u_0, .., u_{N-1})` (`nv = N nu` unknowns) and
//!
//! ```text
//! minimise 1/2 U'H U + g'U   subject to   lo_i <= a_i'U + a0_i <= hi_i   (one row i per bound)
//! ```
//!
//! Neither `H` nor the rows `a_i` are ever formed. What the dual method needs is reached through
//! the stage structure: `U* = -H^-1 g` and `w_i = H^-1 a_i` are Riccati solves with the
//! factorisation cached by [`Condensed::prepare`] (matrices only, [`riccati`](super::riccati));
//! row values `a_i'U + a0_i` and Gram columns `A w_j` are rollouts of the dynamics
//! ([`Condensed::rollout`], [`Condensed::gram_column`]); costates and the stationarity residual come from the adjoint
//! recursion. Each is `O(N nx (nx + nu))`; `w_i` is computed once per `prepare`, for the rows
//! that become active.

use super::riccati::{Riccati, StageMatrices};
use crate::mem::zeros;
use crate::problem::{OcpDims, OcpQp};
use crate::simd::{Isa, Kernel};
use crate::sized::Sz;
use alloc::vec;
use alloc::vec::Vec;

/// Where a constraint row comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum RowKind {
    /// Input bound `lbu_k[j] <= u_k[j] <= ubu_k[j]`.
    Input,
    /// State bound `lbx_k[j] <= x_k[j] <= ubx_k[j]` (`k >= 1`, possibly soft).
    State,
    /// General row `lg_k[j] <= (C_k x_k + D_k u_k)[j] <= ug_k[j]`.
    General,
}

/// One constraint row of the condensed QP.
#[derive(Debug, Clone, Copy)]
pub(crate) struct RowInfo {
    /// The kind of bound.
    pub kind: RowKind,
    /// Stage.
    pub k: usize,
    /// Index within its stage and kind.
    pub j: usize,
    /// Index of its value and bounds in the arrays of its kind: `k nu + j` in the inputs `u`,
    /// `k nx + j` in the states `x`, `goff_k + j` in the packed general rows (see
    /// [`Bounds`](super::bounds::Bounds)).
    pub at: usize,
    /// The same row one stage earlier, for the receding-horizon shift.
    pub prev: Option<usize>,
}

/// The condensed QP's matrix part and the rollout/adjoint kernels (all storage row-major).
#[derive(Debug, Clone)]
pub(crate) struct Condensed {
    pub n: usize,
    pub nx: usize,
    pub nu: usize,
    /// Unknowns `N nu`.
    pub nv: usize,
    pub rows: Vec<RowInfo>,
    /// First row of stage k (length N + 2).
    pub row_off: Vec<usize>,
    /// First general row of stage k in `cg`/`dg` (length N + 2): stage k's `C_k` and `D_k`
    /// are stored by columns at `cg[goff_k nx..]`, `dg[goff_k nu..]`.
    goff: Vec<usize>,
    /// The row of each general row (in `cg`/`dg` order, by [`RowInfo::at`]).
    pub grow: Vec<usize>,
    /// The number of general rows of every input stage if it is the same for all and the
    /// terminal stage has as many or none, else 0 (see [`OcpDims::uniform_ng`]).
    pub uniform_ng: usize,
    /// Whether some `C_k`, some `D_k` of the prepared QP has a non-zero entry (rows on the
    /// inputs alone, as the wrist MPC's torque limits, skip the states' products).
    general_x: bool,
    general_u: bool,
    /// The row of each input (N nu) and of each state ((N + 1) nx; stage 0's, which have
    /// no rows, `usize::MAX`), by [`RowInfo::at`].
    pub urow: Vec<usize>,
    pub xrow: Vec<usize>,
    /// Stage matrices `A, B` (by columns) and `Q, S, R` (row-major).
    st: StageMatrices,
    cg: Vec<f64>,
    dg: Vec<f64>,
    /// Every matrix entry of the prepared QP in nalgebra's order (for `matches`).
    fingerprint: Vec<f64>,
    /// `w_i = H^-1 a_i` (m x nv), row `i` valid where `w_valid[i]`.
    w: Vec<f64>,
    w_valid: Vec<bool>,
    /// Scratch of `solve_row`: the (zero) vectors of a unit row functional, and states.
    unit: Vectors,
    xtmp: Vec<f64>,
    /// The Riccati factorisation of the same matrices (for the unconstrained minimiser).
    riccati: Riccati,
    riccati_scratch: Vec<f64>,
    /// `Some(convex)` once prepared: whether H was positive definite.
    pub prepared: Option<bool>,
}

impl Condensed {
    /// Sizes everything for `dims`.
    pub fn new(dims: &OcpDims) -> Self {
        let (n, nx, nu) = (dims.n, dims.nx, dims.nu);
        let nv = n * nu;
        let mut rows = Vec::new();
        let mut row_off = Vec::with_capacity(n + 2);
        let mut goff = vec![0];
        for k in 0..=n {
            row_off.push(rows.len());
            let push = |rows: &mut Vec<RowInfo>, kind, count, first| {
                for j in 0..count {
                    rows.push(RowInfo {
                        kind,
                        k,
                        j,
                        at: first + j,
                        prev: None,
                    });
                }
            };
            push(&mut rows, RowKind::Input, dims.nu_at(k), k * nu);
            if k > 0 {
                push(&mut rows, RowKind::State, nx, k * nx);
            }
            push(&mut rows, RowKind::General, dims.ng[k], goff[k]);
            goff.push(goff[k] + dims.ng[k]);
        }
        row_off.push(rows.len());
        let find = |rows: &[RowInfo], kind, k: usize, j| {
            rows.iter()
                .position(|r| r.kind == kind && r.k == k && r.j == j)
        };
        for i in 0..rows.len() {
            let r = rows[i];
            if r.k > 0 {
                rows[i].prev = find(&rows, r.kind, r.k - 1, r.j);
            }
        }
        let m = rows.len();
        let gtot = goff[n + 1];
        let grow = (0..m)
            .filter(|&i| rows[i].kind == RowKind::General)
            .collect();
        let (mut urow, mut xrow) = (vec![usize::MAX; n * nu], vec![usize::MAX; (n + 1) * nx]);
        for (i, r) in rows.iter().enumerate() {
            match r.kind {
                RowKind::Input => urow[r.at] = i,
                RowKind::State => xrow[r.at] = i,
                RowKind::General => {}
            }
        }
        let fingerprint_len =
            n * (2 * nx * nx + 2 * nx * nu + nu * nu) + nx * nx + gtot * nx + goff[n] * nu;
        Self {
            n,
            nx,
            nu,
            nv,
            rows,
            row_off,
            goff,
            grow,
            uniform_ng: dims.uniform_ng(),
            general_x: true,
            general_u: true,
            urow,
            xrow,
            st: StageMatrices {
                a: zeros(n * nx * nx),
                b: zeros(n * nx * nu),
                q: zeros((n + 1) * nx * nx),
                s: zeros(n * nu * nx),
                r: zeros(n * nu * nu),
            },
            cg: zeros(gtot * nx),
            dg: zeros(gtot * nu),
            fingerprint: Vec::with_capacity(fingerprint_len),
            w: zeros(m * nv),
            w_valid: vec![false; m],
            unit: Vectors {
                x0: zeros(nx),
                c: zeros(n * nx),
                q: zeros((n + 1) * nx),
                r: zeros(n * nu),
            },
            xtmp: zeros((n + 1) * nx),
            riccati: Riccati::new(n, nx, nu),
            riccati_scratch: zeros(2 * nx * nx + 3 * nx * nu + 2 * nu * nu),
            prepared: None,
        }
    }

    /// Number of rows.
    pub fn m(&self) -> usize {
        self.rows.len()
    }

    /// The matrices of `qp` in the order `matches` compares them.
    fn matrices(qp: &OcpQp) -> impl Iterator<Item = &[f64]> {
        qp.stages.iter().flat_map(|st| {
            [
                &st.a, &st.b, &st.q_mat, &st.s_mat, &st.r_mat, &st.cg, &st.dg,
            ]
            .map(|m| m.as_slice())
        })
    }

    /// Whether `qp`'s matrices are those of the last `prepare` (a comparison of contiguous
    /// slices, `O(N (nx + nu)^2)`).
    pub fn matches(&self, qp: &OcpQp) -> bool {
        if self.prepared.is_none() {
            return false;
        }
        let mut at = 0;
        for m in Self::matrices(qp) {
            if self.fingerprint.get(at..at + m.len()) != Some(m) {
                return false;
            }
            at += m.len();
        }
        at == self.fingerprint.len()
    }

    /// Copies `qp`'s matrices into the row-major kernel storage and the fingerprint.
    fn copy_matrices(&mut self, qp: &OcpQp) {
        let (n, nx, nu) = (self.n, self.nx, self.nu);
        fn copy(dst: &mut [f64], m: &nalgebra::DMatrix<f64>) {
            let cols = m.ncols();
            for i in 0..m.nrows() {
                for j in 0..cols {
                    dst[i * cols + j] = m[(i, j)];
                }
            }
        }
        for (k, st) in qp.stages.iter().enumerate() {
            copy(&mut self.st.q[k * nx * nx..(k + 1) * nx * nx], &st.q_mat);
            if k < n {
                self.st.a[k * nx * nx..(k + 1) * nx * nx].copy_from_slice(st.a.as_slice());
                self.st.b[k * nx * nu..(k + 1) * nx * nu].copy_from_slice(st.b.as_slice());
                copy(&mut self.st.s[k * nu * nx..(k + 1) * nu * nx], &st.s_mat);
                copy(&mut self.st.r[k * nu * nu..(k + 1) * nu * nu], &st.r_mat);
                self.dg[self.goff[k] * nu..self.goff[k + 1] * nu].copy_from_slice(st.dg.as_slice());
            }
            self.cg[self.goff[k] * nx..self.goff[k + 1] * nx].copy_from_slice(st.cg.as_slice());
        }
        self.general_x = self.cg.iter().any(|&c| c != 0.0);
        self.general_u = self.dg.iter().any(|&d| d != 0.0);
        self.fingerprint.clear();
        for m in Self::matrices(qp) {
            self.fingerprint.extend_from_slice(m);
        }
    }

    /// Condenses `qp`'s matrices; returns whether `H` is positive definite.
    pub fn prepare(&mut self, qp: &OcpQp) -> bool {
        self.copy_matrices(qp);
        let convex = self.riccati.factor(&self.st, &mut self.riccati_scratch);
        self.w_valid.fill(false);
        self.prepared = Some(convex);
        convex
    }

    /// The unconstrained minimiser `U* = -H^-1 g` (inputs `u`, states `x`) and its general
    /// rows' values, by the cached Riccati recursion.
    pub fn unconstrained(&mut self, v: &Vectors, u: &mut [f64], x: &mut [f64], vals: &mut [f64]) {
        self.riccati.solve(v, u, x);
        self.row_pass(None, u, x, vals);
    }

    /// The value of row `i` at the inputs `u`, states `x` and general rows' values `vals`
    /// (packed, stage by stage): a box row's is an entry of `u` or `x` (which is why only
    /// general rows are stored).
    #[inline(always)]
    pub fn value(&self, i: usize, u: &[f64], x: &[f64], vals: &[f64]) -> f64 {
        let RowInfo { kind, at, .. } = self.rows[i];
        match kind {
            RowKind::Input => u[at],
            RowKind::State => x[at],
            RowKind::General => vals[at],
        }
    }

    /// Number of general rows.
    pub fn ng(&self) -> usize {
        self.goff[self.n + 1]
    }

    /// `w_i = H^-1 a_i` (computed by [`solve_row`](Self::solve_row) first).
    #[inline]
    pub fn w_row(&self, i: usize) -> &[f64] {
        debug_assert!(self.w_valid[i]);
        &self.w[i * self.nv..(i + 1) * self.nv]
    }

    /// Column `j` of the Gram matrix, `G[:, j] = A w_j` (every row's response to `w_j`), into
    /// `out`, with `w_j` itself: the states of the Riccati solve for `w_j` are the rollout the
    /// column needs. Once per row and `prepare` (the caller keeps the column), after a
    /// `prepare` that found `H` positive definite.
    pub fn gram_column(&mut self, j: usize, out: &mut [f64]) {
        debug_assert!(self.prepared == Some(true));
        self.solve_row(j);
        self.row_values(&self.w[j * self.nv..(j + 1) * self.nv], &self.xtmp, out);
    }

    /// Computes `w_r = H^-1 a_r` (its states into `xtmp`): the minimiser of
    /// `1/2 U'H U - a_r'U`, the cached Riccati recursion with the row's functional as the only
    /// linear cost term (an input row: `r_k = -e_j`; a state row: `q_k = -e_j`; a general row:
    /// `q_k = -C_j'`, `r_k = -D_j'`), `O(N (nx^2 + nx nu))`. A row is solved when it is first
    /// met after a `prepare`: most rows of an MPC problem never become active.
    fn solve_row(&mut self, r: usize) {
        let (n, nx, nu, nv) = (self.n, self.nx, self.nu, self.nv);
        let RowInfo { kind, k, j, .. } = self.rows[r];
        let unit = &mut self.unit;
        match kind {
            RowKind::Input => unit.r[k * nu + j] = -1.0,
            RowKind::State => unit.q[k * nx + j] = -1.0,
            RowKind::General => {
                // Row j of the stage's C and D, stored by columns of `ng` entries.
                let (g0, ng) = (self.goff[k], self.goff[k + 1] - self.goff[k]);
                for l in 0..nx {
                    unit.q[k * nx + l] = -self.cg[g0 * nx + l * ng + j];
                }
                if k < n {
                    for l in 0..nu {
                        unit.r[k * nu + l] = -self.dg[g0 * nu + l * ng + j];
                    }
                }
            }
        }
        // The row's terms sit at its stage k (`unit` is zero elsewhere, its `c` too).
        self.riccati.solve_from(
            &self.unit,
            k,
            &mut self.w[r * nv..(r + 1) * nv],
            &mut self.xtmp,
        );
        self.unit.q[k * nx..(k + 1) * nx].fill(0.0);
        if k < n {
            self.unit.r[k * nu..(k + 1) * nu].fill(0.0);
        }
        self.w_valid[r] = true;
    }

    /// The state trajectory `x` for inputs `u` (the affine map of the QP's vectors) and the
    /// general rows' values in `vals` (packed: see [`value`](Self::value)).
    pub fn rollout(&self, qp: &Vectors, u: &[f64], x: &mut [f64], vals: &mut [f64]) {
        self.row_pass(Some(qp), u, x, vals);
    }

    /// With `qp`, the states of a rollout; then the general rows' values (packed): the
    /// [`RowPass`] kernel in the copy [`Isa`] picks.
    fn row_pass(&self, qp: Option<&Vectors>, u: &[f64], x: &mut [f64], vals: &mut [f64]) {
        self.riccati.isa.run(RowPass {
            c: self,
            qp,
            u,
            x,
            vals,
        });
    }

    /// The copy of the kernels that runs (see [`Isa`]).
    pub fn isa(&self) -> Isa {
        self.riccati.isa
    }

    /// Runs the baseline copy of every kernel, whatever the CPU (to compare the copies).
    #[cfg(test)]
    pub fn use_baseline(&mut self) {
        self.riccati.isa = Isa::baseline();
    }

    /// The states of `rollout`, with the loop lengths known at compile time when `NX, NU > 0`
    /// (the wrist MPC's 4 and 2: unrolled kernels), read from `self` when 0.
    #[inline(always)]
    fn states_sized<const NX: usize, const NU: usize>(
        &self,
        qp: &Vectors,
        u: &[f64],
        x: &mut [f64],
    ) {
        let n = self.n;
        let (nx, nu) = Sz::<NX, NU>::new(self.nx, self.nu).dims();
        x[..nx].copy_from_slice(&qp.x0);
        // x+ = c + B u + A x, each product a sum of columns (see `add_columns`).
        let stages = self
            .st
            .a
            .chunks_exact(nx * nx)
            .zip(self.st.b.chunks_exact(nx * nu))
            .zip(qp.c.chunks_exact(nx).zip(u.chunks_exact(nu)))
            .take(n);
        let mut rest = &mut x[..];
        for ((a, b), (c, uk)) in stages {
            let (cur, tail) = core::mem::take(&mut rest).split_at_mut(nx);
            let next = &mut tail[..nx];
            // `B u` first: it does not wait for the state, and the additions of `A x`, which
            // do, then end the stage (the chain through the stages is one product long).
            next.copy_from_slice(c);
            add_columns(next, b, uk);
            add_columns(next, a, cur);
            rest = tail;
        }
    }

    /// The general rows' values for inputs `u` and states `x`, at their row indices (for a
    /// Gram column; the solves' packed values come from [`RowPass`]).
    fn general_values_by_row(&self, u: &[f64], x: &[f64], vals: &mut [f64]) {
        if self.ng() == 0 {
            return;
        }
        match (self.nx, self.nu) {
            (4, 2) => self.general_values_sized::<4, 2, 0, true>(u, x, vals),
            _ => self.general_values_sized::<0, 0, 0, true>(u, x, vals),
        }
    }

    /// The general rows' values, packed or (`BY_ROW`) at their row indices, with
    /// compile-time lengths (see `states_sized`): per stage, `C_k x_k + D_k u_k` as sums of
    /// the columns of `C_k` and `D_k` (see `add_columns`). With `G > 0` every stage has `G`
    /// general rows ([`uniform_ng`](Self::uniform_ng)), and each stage's sums run in a local
    /// array of that length (registers), written out once.
    #[inline(always)]
    fn general_values_sized<
        const NX: usize,
        const NU: usize,
        const G: usize,
        const BY_ROW: bool,
    >(
        &self,
        u: &[f64],
        x: &[f64],
        vals: &mut [f64],
    ) {
        let n = self.n;
        let (nx, nu) = Sz::<NX, NU>::new(self.nx, self.nu).dims();
        for (k, g) in self.goff.windows(2).enumerate() {
            // (With `G > 0` the terminal stage has `G` general rows or none.)
            let (g0, g1) = (g[0], if G > 0 && g[1] > g[0] { g[0] + G } else { g[1] });
            if g0 == g1 {
                continue;
            }
            // A stage's general rows are contiguous both packed and by row index.
            let at = if BY_ROW { self.grow[g0] } else { g0 };
            let out = &mut vals[at..at + g1 - g0];
            let mut acc = [0.0; G];
            let sum: &mut [f64] = if G > 0 {
                &mut acc
            } else {
                out.fill(0.0);
                out
            };
            if self.general_x {
                add_columns(sum, &self.cg[g0 * nx..g1 * nx], &x[k * nx..(k + 1) * nx]);
            }
            if k < n && self.general_u {
                add_columns(sum, &self.dg[g0 * nu..g1 * nu], &u[k * nu..(k + 1) * nu]);
            }
            if G > 0 {
                vals[at..at + G].copy_from_slice(&acc);
            }
        }
    }

    /// Every row's value for inputs `u` and states `x`.
    pub fn row_values(&self, u: &[f64], x: &[f64], vals: &mut [f64]) {
        match (self.nx, self.nu) {
            (4, 2) => self.row_values_sized::<4, 2>(u, x, vals),
            _ => self.row_values_sized::<0, 0>(u, x, vals),
        }
    }

    /// `row_values` with compile-time lengths (see `states_sized`).
    fn row_values_sized<const NX: usize, const NU: usize>(
        &self,
        u: &[f64],
        x: &[f64],
        vals: &mut [f64],
    ) {
        let n = self.n;
        let (nx, nu) = Sz::<NX, NU>::new(self.nx, self.nu).dims();
        for k in 0..=n {
            let mut i = self.row_off[k];
            let xk = &x[k * nx..(k + 1) * nx];
            // The box rows' values are copies; the general rows follow.
            if k < n {
                vals[i..i + nu].copy_from_slice(&u[k * nu..(k + 1) * nu]);
                i += nu;
            }
            if k > 0 {
                vals[i..i + nx].copy_from_slice(xk);
            }
        }
        self.general_values_by_row(u, x, vals);
    }

    /// The adjoint (costate) recursion at the trajectory `(x, u)` with row multipliers `mult`:
    /// writes the stationarity residual `grad = dJ/dU + sum_i mult_i a_i` (nv) and the costates
    /// `pi_k = dJ/dx_{k+1}` (N nx). `scratch` holds 2 nx. (For the full solution only, off the
    /// fast path.)
    #[allow(clippy::too_many_arguments)]
    pub fn adjoint(
        &self,
        v: &Vectors,
        mult: &[f64],
        x: &[f64],
        u: &[f64],
        grad: &mut [f64],
        pi: &mut [f64],
        scratch: &mut [f64],
    ) {
        let (n, nx, nu) = (self.n, self.nx, self.nu);
        let (lam, nxt) = scratch.split_at_mut(nx);
        // dJ/dx_k + row terms, without the propagated costate (added by the caller).
        let local_x = |k: usize, out: &mut [f64]| {
            let xk = &x[k * nx..(k + 1) * nx];
            let q = &self.st.q[k * nx * nx..(k + 1) * nx * nx];
            for i in 0..nx {
                out[i] = dot(&q[i * nx..(i + 1) * nx], xk);
            }
            if k < n {
                let s = &self.st.s[k * nu * nx..(k + 1) * nu * nx];
                for (j, uj) in u[k * nu..(k + 1) * nu].iter().enumerate() {
                    for i in 0..nx {
                        out[i] += s[j * nx + i] * uj;
                    }
                }
            }
            for (o, q) in out.iter_mut().zip(&v.q[k * nx..(k + 1) * nx]) {
                *o += q;
            }
            let mut r = self.row_off[k] + if k < n { nu } else { 0 };
            if k > 0 {
                for i in 0..nx {
                    out[i] += mult[r + i];
                }
                r += nx;
            }
            // + C_k' m_k: column l of C_k dotted with the stage's general multipliers.
            let (g0, ng) = (self.goff[k], self.goff[k + 1] - self.goff[k]);
            if ng > 0 {
                let cgk = &self.cg[g0 * nx..(g0 + ng) * nx];
                for (o, col) in out.iter_mut().zip(cgk.chunks_exact(ng)) {
                    *o += dot(col, &mult[r..r + ng]);
                }
            }
        };
        local_x(n, lam);
        for k in (0..n).rev() {
            pi[k * nx..(k + 1) * nx].copy_from_slice(&lam[..nx]);
            let (xk, uk) = (&x[k * nx..(k + 1) * nx], &u[k * nu..(k + 1) * nu]);
            let (r, s, b) = (
                &self.st.r[k * nu * nu..(k + 1) * nu * nu],
                &self.st.s[k * nu * nx..(k + 1) * nu * nx],
                &self.st.b[k * nx * nu..(k + 1) * nx * nu],
            );
            let gk = &mut grad[k * nu..(k + 1) * nu];
            for i in 0..nu {
                let mut v = dot(&r[i * nu..(i + 1) * nu], uk) + dot(&s[i * nx..(i + 1) * nx], xk);
                v += dot(&b[i * nx..(i + 1) * nx], &lam[..nx]);
                gk[i] = v;
            }
            for (gi, ri) in gk.iter_mut().zip(&v.r[k * nu..(k + 1) * nu]) {
                *gi += ri;
            }
            let r0 = self.row_off[k];
            for i in 0..nu {
                gk[i] += mult[r0 + i];
            }
            let r = r0 + nu + if k > 0 { nx } else { 0 };
            let (g0, ng) = (self.goff[k], self.goff[k + 1] - self.goff[k]);
            if ng > 0 {
                let dgk = &self.dg[g0 * nu..(g0 + ng) * nu];
                for (gi, col) in gk.iter_mut().zip(dgk.chunks_exact(ng)) {
                    *gi += dot(col, &mult[r..r + ng]);
                }
            }
            if k > 0 {
                local_x(k, &mut nxt[..nx]);
                let a = &self.st.a[k * nx * nx..(k + 1) * nx * nx];
                for (i, v) in nxt[..nx].iter_mut().enumerate() {
                    // (A' lam)_i: column i of A (stored by columns) dotted with lam.
                    *v += dot(&a[i * nx..(i + 1) * nx], &lam[..nx]);
                }
                lam[..nx].copy_from_slice(&nxt[..nx]);
            }
        }
    }
}

/// [`Condensed::row_pass`] as a [`Kernel`] (its stage sizes dispatched inside, so that each
/// copy has both).
struct RowPass<'a> {
    c: &'a Condensed,
    qp: Option<&'a Vectors>,
    u: &'a [f64],
    x: &'a mut [f64],
    vals: &'a mut [f64],
}

impl Kernel for RowPass<'_> {
    type Out = ();
    #[inline(always)]
    fn run(self) {
        match (self.c.nx, self.c.nu) {
            (4, 2) => self.sized::<4, 2>(),
            _ => self.sized::<0, 0>(),
        }
    }
}

impl RowPass<'_> {
    /// The pass with compile-time stage sizes when `NX, NU > 0`.
    #[inline(always)]
    fn sized<const NX: usize, const NU: usize>(self) {
        if let Some(qp) = self.qp {
            self.c.states_sized::<NX, NU>(qp, self.u, self.x);
        }
        let (c, u, x, vals) = (self.c, self.u, &*self.x, self.vals);
        match (c.ng(), c.uniform_ng) {
            (0, _) => {}
            (_, 2) => c.general_values_sized::<NX, NU, 2, false>(u, x, vals),
            _ => c.general_values_sized::<NX, NU, 0, false>(u, x, vals),
        }
    }
}

/// The vectors of a QP that enter the rollout and the adjoint (`x0`, `c`, `q`, `r`), gathered
/// into contiguous storage once per solve.
#[derive(Debug, Clone)]
pub(crate) struct Vectors {
    /// Initial state (nx).
    pub x0: Vec<f64>,
    /// Dynamics offsets (N nx).
    pub c: Vec<f64>,
    /// State gradients ((N+1) nx).
    pub q: Vec<f64>,
    /// Input gradients (N nu).
    pub r: Vec<f64>,
}

impl Vectors {
    /// Sized for `c`.
    pub fn new(c: &Condensed) -> Self {
        Self {
            x0: zeros(c.nx),
            c: zeros(c.n * c.nx),
            q: zeros((c.n + 1) * c.nx),
            r: zeros(c.n * c.nu),
        }
    }

    /// Copies `qp`'s vectors.
    pub fn gather(&mut self, qp: &OcpQp) {
        match (self.x0.len(), self.r.len() / qp.dims.n) {
            (4, 2) => self.gather_sized::<4, 2>(qp),
            _ => self.gather_sized::<0, 0>(qp),
        }
    }

    /// `gather` with copy lengths known at compile time when `NX, NU > 0` (moves instead of
    /// `memmove` calls for the wrist MPC's 4- and 2-vectors).
    fn gather_sized<const NX: usize, const NU: usize>(&mut self, qp: &OcpQp) {
        let (nx, nu) = Sz::<NX, NU>::new(self.x0.len(), self.r.len() / qp.dims.n).dims();
        self.x0[..nx].copy_from_slice(&qp.x0.as_slice()[..nx]);
        let (stages, last) = qp.stages.split_at(qp.dims.n);
        let dst = self.q.chunks_exact_mut(nx).zip(self.c.chunks_exact_mut(nx));
        for (st, ((q, c), r)) in stages.iter().zip(dst.zip(self.r.chunks_exact_mut(nu))) {
            q.copy_from_slice(&st.q.as_slice()[..nx]);
            c.copy_from_slice(&st.c.as_slice()[..nx]);
            r.copy_from_slice(&st.r.as_slice()[..nu]);
        }
        let at = qp.dims.n * nx;
        self.q[at..at + nx].copy_from_slice(&last[0].q.as_slice()[..nx]);
    }
}

/// Scratch vectors of a solve (sized in `new`).
#[derive(Debug, Clone)]
pub(crate) struct Scratch {
    /// Two costates (2 nx).
    pub lam: Vec<f64>,
}

impl Scratch {
    /// Sized for `c`.
    pub fn new(c: &Condensed) -> Self {
        Self {
            lam: zeros(2 * c.nx),
        }
    }
}

/// `y += M x` for `M` stored by columns (`x.len()` columns of `y.len()` entries): a sum of
/// columns `x_j M e_j` into an accumulator array that stays in registers across the columns.
/// Written as plain arithmetic on arrays of the stage sizes 4 and 2 (the wrist MPC's `nx`,
/// `nu`, known at compile time where the stage sizes are): the compiler packs each column's
/// products into vector registers, two lanes with SSE2 or four with AVX, with no horizontal
/// sums (10 % fewer instructions per solve than explicit two-lane vectors, which also stay
/// two lanes wide under AVX). Other lengths take a plain loop.
#[inline(always)]
pub(crate) fn add_columns(y: &mut [f64], m: &[f64], x: &[f64]) {
    match y.len() {
        4 => add_columns_n::<4>(y, m, x),
        2 => add_columns_n::<2>(y, m, x),
        rows => {
            for (col, &xj) in m[..rows * x.len()].chunks_exact(rows).zip(x) {
                for (yi, &c) in y.iter_mut().zip(col) {
                    *yi += xj * c;
                }
            }
        }
    }
}

/// `add_columns` for `y.len() == R` (no-op otherwise). (Adding the columns' products in
/// pairs, which halves the additions on the solves' serial chains, measured slower.)
#[inline(always)]
fn add_columns_n<const R: usize>(y: &mut [f64], m: &[f64], x: &[f64]) {
    let Ok(y) = <&mut [f64; R]>::try_from(y) else {
        return;
    };
    let mut acc = *y;
    for (col, &xj) in m[..R * x.len()].chunks_exact(R).zip(x) {
        for (a, &c) in acc.iter_mut().zip(col) {
            *a += xj * c;
        }
    }
    *y = acc;
}

/// `a' b` of two equally long slices, with four partial sums (a plain `sum()` is one serial
/// chain of dependent additions; four chains run in parallel and vectorise).
#[inline]
pub(crate) fn dot(a: &[f64], b: &[f64]) -> f64 {
    let n = a.len().min(b.len());
    let (a, b) = (&a[..n], &b[..n]);
    if n < 16 {
        return a.iter().zip(b).map(|(x, y)| x * y).sum();
    }
    let mut acc = [0.0; 4];
    let (ca, cb) = (a.chunks_exact(4), b.chunks_exact(4));
    let (ra, rb) = (ca.remainder(), cb.remainder());
    for (x, y) in ca.zip(cb) {
        for l in 0..4 {
            acc[l] += x[l] * y[l];
        }
    }
    let mut s = (acc[0] + acc[1]) + (acc[2] + acc[3]);
    for (x, y) in ra.iter().zip(rb) {
        s += x * y;
    }
    s
}
