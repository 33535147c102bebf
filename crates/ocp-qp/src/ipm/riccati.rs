//! The stage-structured linear algebra of the interior point: `H y + g` and the dynamics
//! residuals, the Riccati factorisation of the Newton system and its vector passes,
//!
//! ```text
//! backward:  [R_bar S_bar; S_bar' Q_bar] = H_k + W_k + [B A]' P+ [B A],
//!            R_bar = L11 D1 L11',  W = L11^-1 S_bar,
//!            K = -R_bar^-1 S_bar = -L11^-T D1^-1 W,   P = Q_bar - W' D1^-1 W,
//!            Acl = A + B K,
//!            pe = p+ + P+ e,  p = g_x + K' g_u + Acl' pe,  k = -R_bar^-1 (g_u + B' pe)
//! forward:   dx+ = Acl dx + (B k + e),  du = K dx + k,  pi = P+ dx+ + p+
//! ```
//!
//! (`W_k`: the rows' weights.) The vector passes use the closed-loop dynamics `Acl` (formed
//! in the factorisation): `p = g_x + A' pe + K' r_bar` with `r_bar = g_u + B' pe` is the
//! same `p`, but its chain from stage to stage ran through `pe`, `r_bar` and two products;
//! in closed-loop form it is one `nx x nx` product per stage each way, and the rest (`k`,
//! `du`, `pi`) hangs off the chain. On the paper's saturating QP (the same binary switching
//! between the two) a vector pass took 0.69-0.84 us before and 0.41-0.52 us after, with
//! the same iterations over 1000 warm solves.
//!
//! Only `R_bar` is factored (`L D L'`, no square roots): the
//! recursion is a chain from stage to stage whose slow links are the factorisation's
//! divisions, `nu` per stage this way instead of `nu + nx` for the whole block. (An earlier
//! version factored the whole block to get `P` as `L22 L22'`, positive semi-definite by
//! construction; the property tests and the random-QP sweeps find no case where the direct
//! Schur complement loses to it, and it is 12 % faster per solve.) The stacked vectors have
//! one block `[u_k; x_k]` of `nu + nx` entries per stage, the terminal one too (its `u` part
//! is padding). All data is flat, column-major, sized once; `A` and `B` are read in place
//! from the [`OcpQp`], `[B A]'` and the full stage Hessians `[R S; S' Q]` are formed once per
//! QP ([`Riccati::prepare`]). Every kernel takes its loop lengths from [`Sz`], so the common
//! sizes run with compile-time lengths (unrolled, no bounds checks) and all others on the
//! same code with run-time lengths.

use super::rows::Rows;
use crate::mem::zeros;
use crate::problem::{OcpQp, Stage};
use crate::sized::Sz;
use alloc::vec::Vec;

#[inline(always)]
fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// `out += A x + B u` (`A`, `B` column-major with `out.len()` rows).
#[inline(always)]
pub(super) fn add_dynamics(a: &[f64], b: &[f64], x: &[f64], u: &[f64], out: &mut [f64]) {
    let nx = out.len();
    for r0 in (0..nx).step_by(CHUNK) {
        let len = CHUNK.min(nx - r0);
        let acc = combine(a, nx, x, r0, len, Some(&out[r0..]));
        let acc = combine(b, nx, u, r0, len, Some(&acc[..len]));
        out[r0..r0 + len].copy_from_slice(&acc[..len]);
    }
}

/// Rows the column kernels ([`combine`]) accumulate at once: two AVX registers.
const CHUNK: usize = 8;

/// Rows `r0..r0 + len` (`len <= CHUNK`) of `init + sum_l coef[l] M[:, l]` for the
/// column-major `M` in `cols` (leading dimension `ld`), summed in the order of `l` (`init`
/// zero if `None`), in a local array: with the loop lengths known at compile time it stays
/// in registers, and each step is one vector multiply-add. The small products of the
/// factorisation, of `H y + g` and of the dynamics are built on it. Summed in the output slice itself they ran scalar with
/// every partial sum stored, as the compiler cannot tell that the output does not alias
/// the matrix; in a local array indexed by a run-time length they ran vectorised but
/// through the stack. On the paper's saturating QP (the same binary switching between the
/// versions) the factorisation took 4.1-4.4 us with the first, 2.8-2.9 with the second and
/// 1.4 with this one, all bit-identical.
#[inline(always)]
fn combine(
    cols: &[f64],
    ld: usize,
    coef: &[f64],
    r0: usize,
    len: usize,
    init: Option<&[f64]>,
) -> [f64; CHUNK] {
    let mut acc = [0.0f64; CHUNK];
    if let Some(init) = init {
        acc[..len].copy_from_slice(&init[..len]);
    }
    for (l, &c) in coef.iter().enumerate() {
        let col = &cols[l * ld + r0..l * ld + r0 + len];
        for i in 0..len {
            acc[i] += col[i] * c;
        }
    }
    acc
}

/// `out = P M` for a square `P` (`nx x nx`) and `M` with `nx` rows and `out.len() / nx`
/// columns, all column-major: each column of `out` a combination of the columns of `P`.
#[inline(always)]
fn mul_into(p: &[f64], m: &[f64], nx: usize, out: &mut [f64]) {
    for (oj, mj) in out.chunks_exact_mut(nx).zip(m.chunks_exact(nx)) {
        for r0 in (0..nx).step_by(CHUNK) {
            let len = CHUNK.min(nx - r0);
            let acc = combine(p, nx, mj, r0, len, None);
            oj[r0..r0 + len].copy_from_slice(&acc[..len]);
        }
    }
}

/// `out = H y + g` of one stage block `[u; x]`, from the stage's full Hessian `h` (`ny x ny`,
/// column-major) and gradient `g` of [`Riccati::stage_cost`]: one sum of scaled columns.
/// (Summed from `R`, `S` and `Q` in place, with `S' u` as dot products, the paper's saturating
/// solves took longer: see [`Riccati::prepare`].) The terminal stage's `u` part is padding:
/// its rows and columns of `h` and entries of `g` are zero.
#[inline(always)]
pub(super) fn hessian_times<const NX: usize, const NU: usize>(
    sz: Sz<NX, NU>,
    h: &[f64],
    g: &[f64],
    y: &[f64],
    out: &mut [f64],
) {
    let ny = sz.ny();
    let (h, y) = (&h[..ny * ny], &y[..ny]);
    for r0 in (0..ny).step_by(CHUNK) {
        let len = CHUNK.min(ny - r0);
        let acc = combine(h, ny, y, r0, len, Some(&g[r0..]));
        out[r0..r0 + len].copy_from_slice(&acc[..len]);
    }
}

/// Adds the dynamics terms of stage `k` to the stationarity residual (`[B A]' pi` to stage
/// `k`, from the stage's `mt` = `[B A]'` of [`Riccati::dynamics_transposed`] as one sum of
/// scaled columns, and `-pi` to the next state) and writes the defect
/// `e = A x + B u + c - x+`; returns `max |e|`. `y_k`, `res_k` start at stage `k` and run into
/// stage `k + 1`. (With `B' pi` and `A' pi` as dot products of the columns of `B` and `A`, the
/// solves of the paper's saturating sequence took 2.5-5 % longer: the same binary switching
/// between the two, per-QP floor medians, three runs.)
#[inline(always)]
pub(super) fn dynamics_residual<const NX: usize, const NU: usize>(
    sz: Sz<NX, NU>,
    st: &Stage,
    mt: &[f64],
    pi: &[f64],
    y_k: &[f64],
    res_k: &mut [f64],
    e: &mut [f64],
) -> f64 {
    let (nx, nu, ny) = (sz.nx(), sz.nu(), sz.ny());
    let a = &st.a.as_slice()[..nx * nx];
    let b = &st.b.as_slice()[..nx * nu];
    let pi = &pi[..nx];
    let mt = &mt[..ny * nx];
    for r0 in (0..ny).step_by(CHUNK) {
        let len = CHUNK.min(ny - r0);
        let acc = combine(mt, ny, pi, r0, len, Some(&res_k[r0..]));
        res_k[r0..r0 + len].copy_from_slice(&acc[..len]);
    }
    for i in 0..nx {
        res_k[ny + nu + i] -= pi[i];
    }
    let (u, x, xn) = (&y_k[..nu], &y_k[nu..ny], &y_k[ny + nu..ny + nu + nx]);
    let e = &mut e[..nx];
    e.copy_from_slice(&st.c.as_slice()[..nx]);
    add_dynamics(a, b, x, u, e);
    let mut re: f64 = 0.0;
    for i in 0..nx {
        e[i] -= xn[i];
        re = re.max(e[i].abs());
    }
    re
}

/// In-place `L D L'` factorisation of the `n x n` matrix in `a` (column-major, leading
/// dimension `ld`; the strictly lower triangle becomes the unit lower `L`), `reg` added to the
/// diagonal; `d` and `inv_d` receive `D` and `1 / D`, `v` is scratch (`n`). No square roots,
/// one division per column. A pivot that cancels to (almost) zero — below `1e-15` of its
/// diagonal entry, as happens to an interior-point system near the solution — is replaced by
/// that threshold (static pivot regularisation); a clearly negative or non-finite pivot
/// returns `false`.
#[inline(always)]
fn ldlt(
    a: &mut [f64],
    n: usize,
    ld: usize,
    reg: f64,
    d: &mut [f64],
    inv_d: &mut [f64],
    v: &mut [f64],
) -> bool {
    for j in 0..n {
        // v_k = L_jk D_k.
        for k in 0..j {
            v[k] = a[j + k * ld] * d[k];
        }
        let diag = a[j + j * ld] + reg;
        let mut dj = diag;
        for k in 0..j {
            dj -= a[j + k * ld] * v[k];
        }
        if !dj.is_finite() || dj < -1e-8 * diag.abs().max(1.0) {
            return false;
        }
        let dj = dj.max(1e-15 * diag.abs().max(1e-300));
        let inv = 1.0 / dj;
        d[j] = dj;
        inv_d[j] = inv;
        for i in j + 1..n {
            let mut s = a[i + j * ld];
            for k in 0..j {
                s -= a[i + k * ld] * v[k];
            }
            a[i + j * ld] = s * inv;
        }
    }
    true
}

/// The Riccati factorisation and the vector work of the Newton systems.
#[derive(Debug, Clone)]
pub(super) struct Riccati {
    /// `R_bar = L11 D1 L11'` per stage: the unit lower `L11` (nu x nu, column-major; its
    /// strictly lower part is read) and `1 / D1`.
    l11: Vec<f64>,
    inv_d1: Vec<f64>,
    /// Feedback gains `K` per stage (nu x nx).
    kmat: Vec<f64>,
    /// The closed-loop dynamics `Acl = A + B K` per stage (nx x nx) and its transpose: the
    /// vector passes' chains from stage to stage are one product with each.
    acl: Vec<f64>,
    aclt: Vec<f64>,
    /// Cost-to-go Hessians `P_0..P_N` (nx x nx, full).
    pmat: Vec<f64>,
    /// Cost-to-go gradients `p_0..p_N`.
    pvec: Vec<f64>,
    /// Feed-forward steps `k` per stage.
    kff: Vec<f64>,
    /// `M' = [B A]'` per stage (ny x nx, column by column), formed once per QP
    /// ([`prepare`](Self::prepare)): every factorisation reads it.
    mt: Vec<f64>,
    /// The full stage Hessians `H_k = [R S; S' Q]` (ny x ny, column-major, both triangles;
    /// the terminal one `[0 0; 0 Q_N]`) and gradients `[r; q]` (terminal `[0; q_N]`), formed
    /// once per QP ([`prepare`](Self::prepare)): the residuals' `H y + g` and the
    /// factorisations read them.
    hfull: Vec<f64>,
    gfull: Vec<f64>,
    /// Scratch: the stage block, `D1` and the factorisation's column, `L11^-1 S_bar`
    /// (nu x nx), `P+ M` (nx x ny), `pe`, `r_bar`.
    blk: Vec<f64>,
    d1: Vec<f64>,
    col: Vec<f64>,
    w: Vec<f64>,
    xm: Vec<f64>,
    pe: Vec<f64>,
    rbar: Vec<f64>,
}

impl Riccati {
    /// Memory for `n` stages of `nx` states and `nu` inputs.
    pub fn new(n: usize, nx: usize, nu: usize) -> Self {
        let ny = nx + nu;
        Self {
            l11: zeros(n * nu * nu),
            inv_d1: zeros(n * nu),
            kmat: zeros(n * nu * nx),
            acl: zeros(n * nx * nx),
            aclt: zeros(n * nx * nx),
            pmat: zeros((n + 1) * nx * nx),
            pvec: zeros((n + 1) * nx),
            kff: zeros(n * nu),
            blk: zeros(ny * ny),
            d1: zeros(nu),
            col: zeros(nu),
            w: zeros(nu * nx),
            mt: zeros(n * ny * nx),
            hfull: zeros((n + 1) * ny * ny),
            gfull: zeros((n + 1) * ny),
            xm: zeros(nx * ny),
            pe: zeros(nx),
            rbar: zeros(nu),
        }
    }

    /// Stage `k`'s `M' = [B A]'` (ny x nx, column-major), as formed by
    /// [`prepare`](Self::prepare).
    #[inline(always)]
    pub fn dynamics_transposed(&self, k: usize, ny: usize, nx: usize) -> &[f64] {
        &self.mt[k * ny * nx..(k + 1) * ny * nx]
    }

    /// Stage `k`'s full Hessian `H_k` (ny x ny, column-major) and gradient `[r; q]`, as
    /// formed by [`prepare`](Self::prepare).
    #[inline(always)]
    pub fn stage_cost(&self, k: usize, ny: usize) -> (&[f64], &[f64]) {
        (
            &self.hfull[k * ny * ny..(k + 1) * ny * ny],
            &self.gfull[k * ny..(k + 1) * ny],
        )
    }

    /// The stage gradients `[r; q]` of every stage, as `y` is laid out (see `gfull`).
    pub fn gradients(&self) -> &[f64] {
        &self.gfull
    }

    /// Forms, once per QP, what every factorisation and residual of its interior-point
    /// iterations and of its polish reads: `M' = [B A]'` of every stage, and the full stage
    /// Hessians and gradients (see `hfull`). With the stage blocks assembled from `R`, `S`
    /// and `Q` in every factorisation (the lower triangle, element by element, and only it
    /// updated by `M' P+ M`) and `H y + g` summed from them in place, the solves of the
    /// paper's saturating sequence took 4 % longer (the same binary switching between the
    /// two: per-QP floor medians 30.5 and 31.3 us against 29.2 and 30.0, two runs).
    pub fn prepare<const NX: usize, const NU: usize>(&mut self, sz: Sz<NX, NU>, qp: &OcpQp) {
        let (nx, nu, ny) = (sz.nx(), sz.nu(), sz.ny());
        let n = qp.dims.n;
        for (st, mt) in qp.stages[..n].iter().zip(self.mt.chunks_exact_mut(ny * nx)) {
            let (a, b) = (st.a.as_slice(), st.b.as_slice());
            for l in 0..nx {
                for i in 0..nu {
                    mt[i + l * ny] = b[l + i * nx];
                }
                for i in 0..nx {
                    mt[nu + i + l * ny] = a[l + i * nx];
                }
            }
        }
        let blocks = self.hfull.chunks_exact_mut(ny * ny);
        let grads = self.gfull.chunks_exact_mut(ny);
        for (k, ((st, h), g)) in qp.stages[..=n].iter().zip(blocks).zip(grads).enumerate() {
            h.fill(0.0);
            g.fill(0.0);
            let qm = &st.q_mat.as_slice()[..nx * nx];
            for j in 0..nx {
                let col = nu + (nu + j) * ny;
                h[col..col + nx].copy_from_slice(&qm[j * nx..(j + 1) * nx]);
            }
            g[nu..].copy_from_slice(&st.q.as_slice()[..nx]);
            if k == n {
                continue;
            }
            let rm = &st.r_mat.as_slice()[..nu * nu];
            let sm = &st.s_mat.as_slice()[..nu * nx];
            for j in 0..nu {
                h[j * ny..j * ny + nu].copy_from_slice(&rm[j * nu..(j + 1) * nu]);
                for i in 0..nx {
                    // S' below R, S right of it.
                    h[nu + i + j * ny] = sm[j + i * nu];
                    h[j + (nu + i) * ny] = sm[j + i * nu];
                }
            }
            g[..nu].copy_from_slice(&st.r.as_slice()[..nu]);
        }
    }

    /// Factors the Newton system of the current weights: `hdiag` is the diagonal the box rows
    /// add to the Hessian of `y`, the general rows add theirs from `rows`. `false` if a stage
    /// block is not positive definite or the recursion breaks down numerically.
    #[inline(always)]
    pub fn factorize<const NX: usize, const NU: usize>(
        &mut self,
        sz: Sz<NX, NU>,
        qp: &OcpQp,
        hdiag: &[f64],
        rows: &Rows,
        reg: f64,
    ) -> bool {
        let (nx, nu, ny) = (sz.nx(), sz.nu(), sz.ny());
        let n = qp.dims.n;
        // Terminal cost-to-go: P_N = Q_N + W_N.
        {
            let st = &qp.stages[n];
            let blk = &mut self.blk[..nx * nx];
            blk.copy_from_slice(&st.q_mat.as_slice()[..nx * nx]);
            for i in 0..nx {
                blk[i + i * nx] += hdiag[n * ny + nu + i];
            }
            rows.add_general_hessian(n, blk, nx);
            let p = &mut self.pmat[n * nx * nx..(n + 1) * nx * nx];
            for j in 0..nx {
                for i in j..nx {
                    p[i + j * nx] = blk[i + j * nx];
                    p[j + i * nx] = blk[i + j * nx];
                }
            }
        }
        for k in (0..n).rev() {
            let st = &qp.stages[k];
            let a = &st.a.as_slice()[..nx * nx];
            let b = &st.b.as_slice()[..nx * nu];
            let (pcur, pnext) = self.pmat[k * nx * nx..(k + 2) * nx * nx].split_at_mut(nx * nx);
            let blk = &mut self.blk[..ny * ny];
            let hd = &hdiag[k * ny..(k + 1) * ny];
            // H_k + M' P+ M + W_k for M = [B A] (nx x ny): X = P+ M, and each column of
            // H_k + M' X as a sum of scaled columns ([`combine`]) starting from H_k's (`mt` =
            // M' column by column, so that every inner loop runs down a contiguous column
            // and vectorises; the dot products of rows this replaced made the paper's
            // saturating solves ~5 % slower), then the box rows' weights on the diagonal and
            // the general rows' in the lower triangle, the only one the factorisation reads.
            // Whole columns are formed: fewer instructions than picking out the triangle.
            let h = &self.hfull[k * ny * ny..(k + 1) * ny * ny];
            let mt = &self.mt[k * ny * nx..(k + 1) * ny * nx];
            let xm = &mut self.xm[..nx * ny];
            mul_into(pnext, b, nx, &mut xm[..nx * nu]);
            mul_into(pnext, a, nx, &mut xm[nx * nu..]);
            for j in 0..ny {
                let xj = &xm[j * nx..(j + 1) * nx];
                let col = &mut blk[j * ny..(j + 1) * ny];
                for r0 in (0..ny).step_by(CHUNK) {
                    let len = CHUNK.min(ny - r0);
                    let acc = combine(mt, ny, xj, r0, len, Some(&h[j * ny + r0..]));
                    col[r0..r0 + len].copy_from_slice(&acc[..len]);
                }
                col[j] += hd[j];
            }
            rows.add_general_hessian(k, blk, ny);
            // R_bar = L11 D1 L11'. Only this block is factored: the Schur complement P comes
            // out directly, so the recursion's chain of dependent divisions per stage is nu
            // long, not nu + nx.
            let inv_d1 = &mut self.inv_d1[k * nu..(k + 1) * nu];
            if !ldlt(
                blk,
                nu,
                ny,
                reg,
                &mut self.d1[..nu],
                inv_d1,
                &mut self.col[..nu],
            ) {
                return false;
            }
            let l11 = &mut self.l11[k * nu * nu..(k + 1) * nu * nu];
            for j in 0..nu {
                for i in 0..nu {
                    l11[i + j * nu] = blk[i + j * ny];
                }
            }
            // w_c = L11^-1 s_c for the columns s_c of S_bar (row c of the block's lower-left
            // part), and L21 = W' D1^-1.
            let w = &mut self.w[..nu * nx];
            for c in 0..nx {
                for i in 0..nu {
                    let mut v = blk[nu + c + i * ny];
                    for m in 0..i {
                        v -= l11[i + m * nu] * w[m + c * nu];
                    }
                    w[i + c * nu] = v;
                }
            }
            // K = -R_bar^-1 S_bar = -L11^-T D1^-1 W: column c solves L11' z = D1^-1 w_c.
            let kg = &mut self.kmat[k * nu * nx..(k + 1) * nu * nx];
            for c in 0..nx {
                for i in (0..nu).rev() {
                    let mut v = w[i + c * nu] * inv_d1[i];
                    for m in i + 1..nu {
                        v -= l11[m + i * nu] * kg[m + c * nu];
                    }
                    kg[i + c * nu] = v;
                }
            }
            for v in kg.iter_mut() {
                *v = -*v;
            }
            // Acl = A + B K, column j = A[:, j] + B K[:, j]; and Acl'.
            let acl = &mut self.acl[k * nx * nx..(k + 1) * nx * nx];
            for j in 0..nx {
                for r0 in (0..nx).step_by(CHUNK) {
                    let len = CHUNK.min(nx - r0);
                    let c = combine(
                        b,
                        nx,
                        &kg[j * nu..(j + 1) * nu],
                        r0,
                        len,
                        Some(&a[j * nx + r0..]),
                    );
                    acl[j * nx + r0..j * nx + r0 + len].copy_from_slice(&c[..len]);
                }
            }
            let aclt = &mut self.aclt[k * nx * nx..(k + 1) * nx * nx];
            for j in 0..nx {
                for i in 0..nx {
                    aclt[j + i * nx] = acl[i + j * nx];
                }
            }
            // P = Q_bar - S_bar' R_bar^-1 S_bar = Q_bar - W' D1^-1 W.
            let mut finite = true;
            for b in 0..nx {
                for a in b..nx {
                    let mut v = blk[nu + a + (nu + b) * ny];
                    for j in 0..nu {
                        v -= w[j + a * nu] * inv_d1[j] * w[j + b * nu];
                    }
                    pcur[a + b * nx] = v;
                    pcur[b + a * nx] = v;
                    finite &= v.is_finite();
                }
            }
            if !finite {
                return false;
            }
        }
        true
    }

    /// Solves the factored Newton system for the right-hand side `grad` (stage blocks of `y`)
    /// and the dynamics defects `e`: the primal step into `dy` (its `x_0` part zero) and the
    /// new dynamics multipliers into `pi_new`.
    #[inline(always)]
    pub fn solve<const NX: usize, const NU: usize>(
        &mut self,
        sz: Sz<NX, NU>,
        qp: &OcpQp,
        grad: &[f64],
        e: &[f64],
        dy: &mut [f64],
        pi_new: &mut [f64],
    ) {
        let (nx, nu, ny) = (sz.nx(), sz.nu(), sz.ny());
        let n = qp.dims.n;
        self.pvec[n * nx..(n + 1) * nx].copy_from_slice(&grad[n * ny + nu..(n + 1) * ny]);
        for k in (0..n).rev() {
            let st = &qp.stages[k];
            let b = &st.b.as_slice()[..nx * nu];
            let pnext = &self.pmat[(k + 1) * nx * nx..(k + 2) * nx * nx];
            let (pv, pvnext) = self.pvec[k * nx..(k + 2) * nx].split_at_mut(nx);
            let ek = &e[k * nx..(k + 1) * nx];
            // pe = p+ + P+ e (P+ symmetric: its columns are its rows).
            let pe = &mut self.pe[..nx];
            for r0 in (0..nx).step_by(CHUNK) {
                let len = CHUNK.min(nx - r0);
                let c = combine(pnext, nx, ek, r0, len, Some(&pvnext[r0..]));
                pe[r0..r0 + len].copy_from_slice(&c[..len]);
            }
            let (gu, gx) = grad[k * ny..(k + 1) * ny].split_at(nu);
            let kg = &self.kmat[k * nu * nx..(k + 1) * nu * nx];
            // p = g_x + K' g_u + Acl' pe.
            let aclt = &self.aclt[k * nx * nx..(k + 1) * nx * nx];
            for r0 in (0..nx).step_by(CHUNK) {
                let len = CHUNK.min(nx - r0);
                let mut init = [0.0f64; CHUNK];
                for i in 0..len {
                    init[i] = gx[r0 + i] + dot(&kg[(r0 + i) * nu..(r0 + i + 1) * nu], gu);
                }
                let c = combine(aclt, nx, pe, r0, len, Some(&init[..len]));
                pv[r0..r0 + len].copy_from_slice(&c[..len]);
            }
            // k = -(L11 D1 L11')^-1 (g_u + B' pe).
            let rbar = &mut self.rbar[..nu];
            for i in 0..nu {
                rbar[i] = gu[i] + dot(&b[i * nx..(i + 1) * nx], pe);
            }
            let l11 = &self.l11[k * nu * nu..(k + 1) * nu * nu];
            let inv_d1 = &self.inv_d1[k * nu..(k + 1) * nu];
            let kff = &mut self.kff[k * nu..(k + 1) * nu];
            for i in 0..nu {
                let mut s = rbar[i];
                for m in 0..i {
                    s -= l11[i + m * nu] * kff[m];
                }
                kff[i] = s;
            }
            for i in 0..nu {
                kff[i] *= inv_d1[i];
            }
            for i in (0..nu).rev() {
                let mut s = kff[i];
                for m in i + 1..nu {
                    s -= l11[m + i * nu] * kff[m];
                }
                kff[i] = s;
            }
            for v in kff.iter_mut() {
                *v = -*v;
            }
        }
        dy[nu..ny].fill(0.0);
        for k in 0..n {
            let st = &qp.stages[k];
            let b = &st.b.as_slice()[..nx * nu];
            let (cur, next) = dy[k * ny..(k + 2) * ny].split_at_mut(ny);
            let (du, dx) = cur.split_at_mut(nu);
            let kg = &self.kmat[k * nu * nx..(k + 1) * nu * nx];
            let kff = &self.kff[k * nu..(k + 1) * nu];
            let acl = &self.acl[k * nx * nx..(k + 1) * nx * nx];
            // dx+ = Acl dx + (B k + e); du = K dx + k.
            let dxn = &mut next[nu..nu + nx];
            for r0 in (0..nx).step_by(CHUNK) {
                let len = CHUNK.min(nx - r0);
                let c = combine(b, nx, kff, r0, len, Some(&e[k * nx + r0..]));
                let c = combine(acl, nx, dx, r0, len, Some(&c[..len]));
                dxn[r0..r0 + len].copy_from_slice(&c[..len]);
            }
            for r0 in (0..nu).step_by(CHUNK) {
                let len = CHUNK.min(nu - r0);
                let c = combine(kg, nu, dx, r0, len, Some(&kff[r0..]));
                du[r0..r0 + len].copy_from_slice(&c[..len]);
            }
            let pnext = &self.pmat[(k + 1) * nx * nx..(k + 2) * nx * nx];
            let pvnext = &self.pvec[(k + 1) * nx..(k + 2) * nx];
            let pn = &mut pi_new[k * nx..(k + 1) * nx];
            for r0 in (0..nx).step_by(CHUNK) {
                let len = CHUNK.min(nx - r0);
                let c = combine(pnext, nx, dxn, r0, len, Some(&pvnext[r0..]));
                pn[r0..r0 + len].copy_from_slice(&c[..len]);
            }
        }
    }
}
