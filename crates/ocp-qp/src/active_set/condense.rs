//! Condensing for the active-set solver: the states are eliminated through the dynamics, leaving
//! the inputs `U = (u_0, .., u_{N-1})` (`nv = N nu` unknowns) and
//!
//! ```text
//! minimise 1/2 U'H U + g'U   subject to   lo_i <= a_i'U + a0_i <= hi_i   (one row i per bound)
//! ```
//!
//! What depends only on the matrices (`A, B, Q, S, R, C, D`) is built in [`Condensed::prepare`]:
//! the Hessian `H` and its Cholesky factor `L`, the condensed rows `a_i` and `w_i = H^-1 a_i`.
//! What depends on the vectors (`x0, c, q, r` and the bounds) is never condensed densely: the
//! row offsets `a0` come from a rollout of the dynamics, the gradient `g` from the adjoint
//! (costate) recursion, both `O(N nx (nx + nu))` per solve.

use super::riccati::{Riccati, StageMatrices};
use crate::problem::{OcpDims, OcpQp};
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
    /// First general row of stage k in `cg`/`dg` (length N + 2).
    goff: Vec<usize>,
    a: Vec<f64>,
    b: Vec<f64>,
    qm: Vec<f64>,
    sm: Vec<f64>,
    rm: Vec<f64>,
    cg: Vec<f64>,
    dg: Vec<f64>,
    /// Every matrix entry of the prepared QP in nalgebra's order (for `matches`).
    fingerprint: Vec<f64>,
    /// Cholesky factor of H (lower, nv x nv, row-major).
    l: Vec<f64>,
    /// `w_i = H^-1 a_i` (m x nv), row `i` valid where `w_valid[i]`.
    w: Vec<f64>,
    w_valid: Vec<bool>,
    /// The condensed rows as columns, `A'` (nv x m).
    wt: Vec<f64>,
    /// Scratch of `solve_rows`: the rows picked, a mark per row, the gathered columns.
    pick: Vec<usize>,
    picked: Vec<bool>,
    rhs: Vec<f64>,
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
            let push = |rows: &mut Vec<RowInfo>, kind, count| {
                for j in 0..count {
                    rows.push(RowInfo {
                        kind,
                        k,
                        j,
                        prev: None,
                    });
                }
            };
            push(&mut rows, RowKind::Input, dims.nu_at(k));
            if k > 0 {
                push(&mut rows, RowKind::State, nx);
            }
            push(&mut rows, RowKind::General, dims.ng[k]);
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
            a: vec![0.0; n * nx * nx],
            b: vec![0.0; n * nx * nu],
            qm: vec![0.0; (n + 1) * nx * nx],
            sm: vec![0.0; n * nu * nx],
            rm: vec![0.0; n * nu * nu],
            cg: vec![0.0; gtot * nx],
            dg: vec![0.0; gtot * nu],
            fingerprint: Vec::with_capacity(fingerprint_len),
            l: vec![0.0; nv * nv],
            w: vec![0.0; m * nv],
            w_valid: vec![false; m],
            wt: vec![0.0; nv * m],
            pick: vec![0; m],
            picked: vec![false; m],
            rhs: vec![0.0; nv * m],
            riccati: Riccati::new(n, nx, nu),
            riccati_scratch: vec![0.0; 2 * nx * nx + 2 * nx * nu + 2 * nu * nu],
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
            copy(&mut self.qm[k * nx * nx..(k + 1) * nx * nx], &st.q_mat);
            if k < n {
                copy(&mut self.a[k * nx * nx..(k + 1) * nx * nx], &st.a);
                copy(&mut self.b[k * nx * nu..(k + 1) * nx * nu], &st.b);
                copy(&mut self.sm[k * nu * nx..(k + 1) * nu * nx], &st.s_mat);
                copy(&mut self.rm[k * nu * nu..(k + 1) * nu * nu], &st.r_mat);
                copy(
                    &mut self.dg[self.goff[k] * nu..self.goff[k + 1] * nu],
                    &st.dg,
                );
            }
            copy(
                &mut self.cg[self.goff[k] * nx..self.goff[k + 1] * nx],
                &st.cg,
            );
        }
        self.fingerprint.clear();
        for m in Self::matrices(qp) {
            self.fingerprint.extend_from_slice(m);
        }
    }

    /// Condenses `qp`'s matrices; returns whether `H` is positive definite.
    pub fn prepare(&mut self, qp: &OcpQp, buf: &mut Scratch) -> bool {
        self.copy_matrices(qp);
        let nv = self.nv;
        let mut h = core::mem::take(&mut self.l);
        let mut wt = core::mem::take(&mut self.wt);
        self.hessian_and_rows(&mut h, &mut wt, buf);
        let mut convex = cholesky(&mut h, nv);
        let mats = StageMatrices {
            a: &self.a,
            b: &self.b,
            q: &self.qm,
            s: &self.sm,
            r: &self.rm,
        };
        convex &= self.riccati.factor(&mats, &mut self.riccati_scratch);
        self.l = h;
        self.w_valid.fill(false);
        self.wt = wt;
        self.prepared = Some(convex);
        convex
    }

    /// `H` (nv x nv) and the rows as columns `A'` (nv x m), for all unit inputs at once: the
    /// state sensitivities `X_k = dx_k/dU` (nx x nv each) by one forward sweep and the
    /// costates `Lambda_k` by one backward sweep, every update an axpy over a contiguous row
    /// of nv entries.
    fn hessian_and_rows(&self, h: &mut [f64], wt: &mut [f64], buf: &mut Scratch) {
        let (n, nx, nu, nv, m) = (self.n, self.nx, self.nu, self.nv, self.m());
        let xs = &mut buf.sens;
        xs[..nx * nv].fill(0.0);
        for k in 0..n {
            let (done, next) = xs.split_at_mut((k + 1) * nx * nv);
            let cur = &done[k * nx * nv..];
            let next = &mut next[..nx * nv];
            let (a, b) = (
                &self.a[k * nx * nx..(k + 1) * nx * nx],
                &self.b[k * nx * nu..(k + 1) * nx * nu],
            );
            for i in 0..nx {
                let row = &mut next[i * nv..(i + 1) * nv];
                row.fill(0.0);
                for l in 0..nx {
                    axpy(row, a[i * nx + l], &cur[l * nv..(l + 1) * nv]);
                }
                for j in 0..nu {
                    row[k * nu + j] += b[i * nu + j];
                }
            }
        }
        // Row values of every unit input (column c of A'): inputs, states, general rows.
        for c in 0..nv {
            let col = &mut wt[c * m..(c + 1) * m];
            for k in 0..=n {
                let mut i = self.row_off[k];
                let xk = &xs[k * nx * nv..(k + 1) * nx * nv];
                if k < n {
                    for j in 0..nu {
                        col[i + j] = if c == k * nu + j { 1.0 } else { 0.0 };
                    }
                    i += nu;
                }
                if k > 0 {
                    for j in 0..nx {
                        col[i + j] = xk[j * nv + c];
                    }
                    i += nx;
                }
                for g in self.goff[k]..self.goff[k + 1] {
                    let mut v: f64 = (0..nx).map(|l| self.cg[g * nx + l] * xk[l * nv + c]).sum();
                    if k < n && c / nu == k {
                        v += self.dg[g * nu + c % nu];
                    }
                    col[i] = v;
                    i += 1;
                }
            }
        }
        // Backward: Lambda_N = Q_N X_N; H rows of stage k = R E_k + S X_k + B' Lambda_{k+1};
        // Lambda_k = Q X_k + S' E_k + A' Lambda_{k+1}.
        let (lam, nxt) = buf.lam_mat.split_at_mut(nx * nv);
        let qn = &self.qm[n * nx * nx..(n + 1) * nx * nx];
        let xn = &xs[n * nx * nv..(n + 1) * nx * nv];
        for i in 0..nx {
            let row = &mut lam[i * nv..(i + 1) * nv];
            row.fill(0.0);
            for l in 0..nx {
                axpy(row, qn[i * nx + l], &xn[l * nv..(l + 1) * nv]);
            }
        }
        for k in (0..n).rev() {
            let xk = &xs[k * nx * nv..(k + 1) * nx * nv];
            let (a, b, q, sm, r) = (
                &self.a[k * nx * nx..(k + 1) * nx * nx],
                &self.b[k * nx * nu..(k + 1) * nx * nu],
                &self.qm[k * nx * nx..(k + 1) * nx * nx],
                &self.sm[k * nu * nx..(k + 1) * nu * nx],
                &self.rm[k * nu * nu..(k + 1) * nu * nu],
            );
            for i in 0..nu {
                let row = &mut h[(k * nu + i) * nv..(k * nu + i + 1) * nv];
                row.fill(0.0);
                for j in 0..nu {
                    row[k * nu + j] += r[i * nu + j];
                }
                for l in 0..nx {
                    axpy(row, sm[i * nx + l], &xk[l * nv..(l + 1) * nv]);
                    axpy(row, b[l * nu + i], &lam[l * nv..(l + 1) * nv]);
                }
            }
            if k > 0 {
                for i in 0..nx {
                    let row = &mut nxt[i * nv..(i + 1) * nv];
                    row.fill(0.0);
                    for l in 0..nx {
                        axpy(row, q[i * nx + l], &xk[l * nv..(l + 1) * nv]);
                        axpy(row, a[l * nx + i], &lam[l * nv..(l + 1) * nv]);
                    }
                    for j in 0..nu {
                        row[k * nu + j] += sm[j * nx + i];
                    }
                }
                lam.copy_from_slice(nxt);
            }
        }
    }

    /// The unconstrained minimiser `U* = -H^-1 g` (inputs `u`, states `x`) and its row values,
    /// by the cached Riccati recursion.
    pub fn unconstrained(&mut self, v: &Vectors, u: &mut [f64], x: &mut [f64], vals: &mut [f64]) {
        let mats = StageMatrices {
            a: &self.a,
            b: &self.b,
            q: &self.qm,
            s: &self.sm,
            r: &self.rm,
        };
        self.riccati.solve(&mats, v, u, x);
        self.row_values(u, x, vals);
    }

    /// `w_i = H^-1 a_i` (computed by [`solve_rows`](Self::solve_rows) first).
    #[inline]
    pub fn w_row(&self, i: usize) -> &[f64] {
        debug_assert!(self.w_valid[i]);
        &self.w[i * self.nv..(i + 1) * self.nv]
    }

    /// Computes `w_i = H^-1 a_i` for the rows of `rows` that lack it, all at once: `L L'` is
    /// solved for the gathered columns of `A'`, each update an axpy over a contiguous row of
    /// `rows.len()` entries. A row is solved at most once per `prepare`: the method works on
    /// the rows it meets, and most rows of an MPC problem never become active.
    pub fn solve_rows(&mut self, rows: impl Iterator<Item = usize> + Clone) {
        if self.prepared != Some(true) {
            return;
        }
        let (nv, m) = (self.nv, self.m());
        let mut s = 0;
        for r in rows.clone() {
            if !self.w_valid[r] && !self.picked[r] {
                self.picked[r] = true;
                self.pick[s] = r;
                s += 1;
            }
        }
        if s == 0 {
            return;
        }
        let buf = &mut self.rhs[..nv * s];
        for i in 0..nv {
            for (t, &r) in self.pick[..s].iter().enumerate() {
                buf[i * s + t] = self.wt[i * m + r];
            }
        }
        let l = &self.l;
        for i in 0..nv {
            let (done, rest) = buf.split_at_mut(i * s);
            let row = &mut rest[..s];
            for k in 0..i {
                axpy(row, -l[i * nv + k], &done[k * s..(k + 1) * s]);
            }
            let inv = 1.0 / l[i * nv + i];
            row.iter_mut().for_each(|r| *r *= inv);
        }
        for i in (0..nv).rev() {
            let (head, done) = buf.split_at_mut((i + 1) * s);
            let row = &mut head[i * s..];
            for k in i + 1..nv {
                let off = (k - i - 1) * s;
                axpy(row, -l[k * nv + i], &done[off..off + s]);
            }
            let inv = 1.0 / l[i * nv + i];
            row.iter_mut().for_each(|r| *r *= inv);
        }
        for (t, &r) in self.pick[..s].iter().enumerate() {
            for i in 0..nv {
                self.w[r * nv + i] = buf[i * s + t];
            }
            self.w_valid[r] = true;
            self.picked[r] = false;
        }
    }

    /// The state trajectory `x` ((N+1) nx) and every row's value `vals` (m) for inputs `u`:
    /// with `qp` the affine map (from `x0`, with `c`), without it the linear part.
    pub fn eval(&self, qp: Option<&Vectors>, u: &[f64], x: &mut [f64], vals: &mut [f64]) {
        match (self.nx, self.nu) {
            (4, 2) => self.eval_sized::<4, 2>(qp, u, x, vals),
            _ => self.eval_sized::<0, 0>(qp, u, x, vals),
        }
    }

    /// `eval` with the loop lengths known at compile time when `NX, NU > 0` (the wrist MPC's
    /// 4 and 2: unrolled kernels), read from `self` when 0.
    fn eval_sized<const NX: usize, const NU: usize>(
        &self,
        qp: Option<&Vectors>,
        u: &[f64],
        x: &mut [f64],
        vals: &mut [f64],
    ) {
        let n = self.n;
        let nx = if NX > 0 { NX } else { self.nx };
        let nu = if NU > 0 { NU } else { self.nu };
        match qp {
            Some(qp) => x[..nx].copy_from_slice(&qp.x0),
            None => x[..nx].fill(0.0),
        }
        for k in 0..n {
            let (cur, next) = x[k * nx..(k + 2) * nx].split_at_mut(nx);
            let uk = &u[k * nu..(k + 1) * nu];
            let a = &self.a[k * nx * nx..(k + 1) * nx * nx];
            let b = &self.b[k * nx * nu..(k + 1) * nx * nu];
            for i in 0..nx {
                next[i] = dot(&a[i * nx..(i + 1) * nx], cur) + dot(&b[i * nu..(i + 1) * nu], uk);
            }
            if let Some(qp) = qp {
                for (xi, ci) in next.iter_mut().zip(&qp.c[k * nx..(k + 1) * nx]) {
                    *xi += ci;
                }
            }
        }
        self.row_values(u, x, vals);
    }

    /// Every row's value for inputs `u` and states `x`.
    pub fn row_values(&self, u: &[f64], x: &[f64], vals: &mut [f64]) {
        let (n, nx, nu) = (self.n, self.nx, self.nu);
        for k in 0..=n {
            let mut i = self.row_off[k];
            let xk = &x[k * nx..(k + 1) * nx];
            if k < n {
                vals[i..i + nu].copy_from_slice(&u[k * nu..(k + 1) * nu]);
                i += nu;
            }
            if k > 0 {
                vals[i..i + nx].copy_from_slice(xk);
                i += nx;
            }
            for g in self.goff[k]..self.goff[k + 1] {
                let mut v = dot(&self.cg[g * nx..(g + 1) * nx], xk);
                if k < n {
                    v += dot(&self.dg[g * nu..(g + 1) * nu], &u[k * nu..(k + 1) * nu]);
                }
                vals[i] = v;
                i += 1;
            }
        }
    }

    /// The adjoint (costate) recursion at the trajectory `(x, u)`: writes `grad = dJ/dU`
    /// (nv), plus `sum_i mult_i da_i/dU` when row multipliers `mult` are given (then `grad` is
    /// the stationarity residual), and the costates `pi_k = dJ/dx_{k+1}` ((N) nx) when asked.
    /// Without `qp` only the quadratic terms count (a column of `H`). `scratch` holds 2 nx.
    #[allow(clippy::too_many_arguments)]
    pub fn adjoint(
        &self,
        qp: Option<&Vectors>,
        mult: Option<&[f64]>,
        x: &[f64],
        u: &[f64],
        grad: &mut [f64],
        pi: Option<&mut [f64]>,
        scratch: &mut [f64],
    ) {
        match (self.nx, self.nu) {
            (4, 2) => self.adjoint_sized::<4, 2>(qp, mult, x, u, grad, pi, scratch),
            _ => self.adjoint_sized::<0, 0>(qp, mult, x, u, grad, pi, scratch),
        }
    }

    /// `adjoint` with compile-time loop lengths (see `eval_sized`).
    #[allow(clippy::too_many_arguments)]
    fn adjoint_sized<const NX: usize, const NU: usize>(
        &self,
        qp: Option<&Vectors>,
        mult: Option<&[f64]>,
        x: &[f64],
        u: &[f64],
        grad: &mut [f64],
        mut pi: Option<&mut [f64]>,
        scratch: &mut [f64],
    ) {
        let n = self.n;
        let nx = if NX > 0 { NX } else { self.nx };
        let nu = if NU > 0 { NU } else { self.nu };
        let (lam, nxt) = scratch.split_at_mut(nx);
        // dJ/dx_k + row terms, without the propagated costate (added by the caller).
        let local_x = |k: usize, out: &mut [f64]| {
            let xk = &x[k * nx..(k + 1) * nx];
            let q = &self.qm[k * nx * nx..(k + 1) * nx * nx];
            for i in 0..nx {
                out[i] = dot(&q[i * nx..(i + 1) * nx], xk);
            }
            if k < n {
                let s = &self.sm[k * nu * nx..(k + 1) * nu * nx];
                for (j, uj) in u[k * nu..(k + 1) * nu].iter().enumerate() {
                    for i in 0..nx {
                        out[i] += s[j * nx + i] * uj;
                    }
                }
            }
            if let Some(qp) = qp {
                for (o, q) in out.iter_mut().zip(&qp.q[k * nx..(k + 1) * nx]) {
                    *o += q;
                }
            }
            if let Some(mult) = mult {
                let mut r = self.row_off[k] + if k < n { nu } else { 0 };
                if k > 0 {
                    for i in 0..nx {
                        out[i] += mult[r + i];
                    }
                    r += nx;
                }
                for g in self.goff[k]..self.goff[k + 1] {
                    let mg = mult[r];
                    if mg != 0.0 {
                        for (o, c) in out.iter_mut().zip(&self.cg[g * nx..(g + 1) * nx]) {
                            *o += mg * c;
                        }
                    }
                    r += 1;
                }
            }
        };
        local_x(n, lam);
        for k in (0..n).rev() {
            if let Some(pi) = pi.as_deref_mut() {
                pi[k * nx..(k + 1) * nx].copy_from_slice(&lam[..nx]);
            }
            let (xk, uk) = (&x[k * nx..(k + 1) * nx], &u[k * nu..(k + 1) * nu]);
            let (r, s, b) = (
                &self.rm[k * nu * nu..(k + 1) * nu * nu],
                &self.sm[k * nu * nx..(k + 1) * nu * nx],
                &self.b[k * nx * nu..(k + 1) * nx * nu],
            );
            let gk = &mut grad[k * nu..(k + 1) * nu];
            for i in 0..nu {
                let mut v = dot(&r[i * nu..(i + 1) * nu], uk) + dot(&s[i * nx..(i + 1) * nx], xk);
                for l in 0..nx {
                    v += b[l * nu + i] * lam[l];
                }
                gk[i] = v;
            }
            if let Some(qp) = qp {
                for (gi, ri) in gk.iter_mut().zip(&qp.r[k * nu..(k + 1) * nu]) {
                    *gi += ri;
                }
            }
            if let Some(mult) = mult {
                let r0 = self.row_off[k];
                for i in 0..nu {
                    gk[i] += mult[r0 + i];
                }
                let r = r0 + nu + if k > 0 { nx } else { 0 };
                for (&mg, g) in mult[r..].iter().zip(self.goff[k]..self.goff[k + 1]) {
                    if mg != 0.0 {
                        for (gi, d) in gk.iter_mut().zip(&self.dg[g * nu..(g + 1) * nu]) {
                            *gi += mg * d;
                        }
                    }
                }
            }
            if k > 0 {
                local_x(k, &mut nxt[..nx]);
                let a = &self.a[k * nx * nx..(k + 1) * nx * nx];
                for l in 0..nx {
                    let ll = lam[l];
                    for i in 0..nx {
                        nxt[i] += a[l * nx + i] * ll;
                    }
                }
                lam[..nx].copy_from_slice(&nxt[..nx]);
            }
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
            x0: vec![0.0; c.nx],
            c: vec![0.0; c.n * c.nx],
            q: vec![0.0; (c.n + 1) * c.nx],
            r: vec![0.0; c.n * c.nu],
        }
    }

    /// Copies `qp`'s vectors.
    pub fn gather(&mut self, qp: &OcpQp) {
        let (nx, nu) = (self.x0.len(), self.r.len() / qp.dims.n);
        self.x0.copy_from_slice(qp.x0.as_slice());
        for (k, st) in qp.stages.iter().enumerate() {
            self.q[k * nx..(k + 1) * nx].copy_from_slice(st.q.as_slice());
            if k < qp.dims.n {
                self.c[k * nx..(k + 1) * nx].copy_from_slice(st.c.as_slice());
                self.r[k * nu..(k + 1) * nu].copy_from_slice(st.r.as_slice());
            }
        }
    }
}

/// Scratch vectors of a solve (sized in `new`).
#[derive(Debug, Clone)]
pub(crate) struct Scratch {
    /// Two costates (2 nx).
    pub lam: Vec<f64>,
    /// State sensitivities to every input ((N+1) nx nv).
    pub sens: Vec<f64>,
    /// Two costate matrices (2 nx nv).
    pub lam_mat: Vec<f64>,
}

impl Scratch {
    /// Sized for `c`.
    pub fn new(c: &Condensed) -> Self {
        Self {
            lam: vec![0.0; 2 * c.nx],
            sens: vec![0.0; (c.n + 1) * c.nx * c.nv],
            lam_mat: vec![0.0; 2 * c.nx * c.nv],
        }
    }
}

/// `y += a x`.
#[inline]
fn axpy(y: &mut [f64], a: f64, x: &[f64]) {
    if a != 0.0 {
        for (yi, xi) in y.iter_mut().zip(x) {
            *yi += a * xi;
        }
    }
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

/// In-place Cholesky of the row-major `n x n` matrix `h` (lower triangle); `false` if a pivot
/// is not clearly positive (below `1e-13` of the largest diagonal entry): `H` is then treated
/// as not positive definite.
fn cholesky(h: &mut [f64], n: usize) -> bool {
    let scale = (0..n).map(|i| h[i * n + i].abs()).fold(0.0, f64::max);
    for i in 0..n {
        for j in 0..=i {
            let s = h[i * n + j] - dot(&h[i * n..i * n + j], &h[j * n..j * n + j]);
            if i == j {
                if s.is_nan() || s <= 1e-13 * scale {
                    return false;
                }
                h[i * n + i] = libm::sqrt(s);
            } else {
                h[i * n + j] = s / h[j * n + j];
            }
        }
    }
    true
}
