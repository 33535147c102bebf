//! The unconstrained minimiser `U* = -H^-1 g` by a cached Riccati recursion: the matrix part
//! (`P_k`, the gains `K_k`, `R_bar_k^-1`, `S_bar_k`) is factored once per `prepare`, and each
//! solve runs only the vector pass — `O(N (nx^2 + nx nu + nu^2))` in two sweeps, about half
//! the work of the condensed route (adjoint gradient, two dense triangular solves, rollout),
//! and it yields the states along with the inputs.
//!
//! ```text
//! matrix (prepare):  R_bar = R + B'P+B,  S_bar = S + B'P+A,  K = -R_bar^-1 S_bar,
//!                    P = Q + A'P+A + S_bar'K,            P_N = Q_N
//! vector (solve):    h = P+ c + p+,  k = -R_bar^-1 (r + B'h),
//!                    p = q + K'r + (A + B K)'h,          p_N = q_N
//! forward:           u = K x + k,  x+ = (A + B K) x + e,    e = B k + c
//! ```
//! (`p = q + A'h + S_bar'k` with `S_bar' = -K'R_bar`: `S_bar'k = K'(r + B'h)`.) The vector
//! pass reads the products it needs ready-made — `P+`, `R_bar^-1`, `R_bar^-1 B'`, `K'`,
//! `(A + B K)'`, `B` backward, `K`, `A + B K` forward — each stored by columns in one block
//! per stage, so every product is a sum of contiguous columns kept in vector registers
//! (packed arithmetic, no horizontal sums, one stream of loads; the serial chain through the
//! stages is one matrix-vector product long in both sweeps). With dots of rows backward a
//! stage took 340 instructions, with this layout and two-lane registers 250, and with the
//! four-lane AVX copy ([`Isa`], chosen at run time) about 150.

use super::condense::{add_columns, Vectors};
use crate::mem::zeros;
use crate::simd::{Isa, Kernel};
use crate::sized::Sz;
use alloc::vec::Vec;

/// The Riccati factorisation of an LQ problem with fixed matrices.
#[derive(Debug, Clone)]
pub(crate) struct Riccati {
    n: usize,
    nx: usize,
    nu: usize,
    /// Which copy of the vector pass runs.
    pub isa: Isa,
    /// Per stage, one block of [`Block::len`] entries: every matrix the vector pass reads,
    /// column by column (see [`Block`]).
    blocks: Vec<f64>,
    /// The gain `K_k` and the closed loop `A_k + B_k K_k` of the stage being factored
    /// (scratch, row-major).
    k: Vec<f64>,
    acl: Vec<f64>,
    /// `R_bar_k^-1` of the stage being factored (scratch, row-major).
    r_inv: Vec<f64>,
    /// Feed-forward terms `k_k` of the vector pass (N nu) and their effect on the next state,
    /// `e_k = B_k k_k + c_k` (N nx).
    kk: Vec<f64>,
    e: Vec<f64>,
    /// Scratch (2 nu).
    tmp: Vec<f64>,
    /// The vectors the vector pass carries from stage to stage (`p`, `h` backward, the state
    /// forward; 2 nx) when the stage sizes are known only at run time (see `solve_sized`).
    carry: Vec<f64>,
}

/// Where the matrices of one stage sit in its block of [`Riccati::blocks`], each stored by
/// columns: a product `M v` is then a sum of contiguous columns `v_j M e_j`, packed arithmetic
/// over the rows with no horizontal sums, and one block per stage is one stream of loads.
#[derive(Debug, Clone, Copy)]
struct Block {
    nx: usize,
    nu: usize,
}

impl Block {
    /// Entries per stage: `3 nx^2 + nu^2 + 4 nx nu`.
    #[inline(always)]
    fn len(self) -> usize {
        3 * self.nx * self.nx + self.nu * self.nu + 4 * self.nx * self.nu
    }

    /// The block's matrices: `P_{k+1}`, `R_bar^-1`, `R_bar^-1 B'`, `K'`, `(A + B K)'`, `B`
    /// (the backward sweep's) and `K`, `A + B K` (the forward sweep's), each by columns.
    #[inline(always)]
    fn split(self, blk: &[f64]) -> [&[f64]; 8] {
        let (nx, nu) = (self.nx, self.nu);
        let (p, rest) = blk.split_at(nx * nx);
        let (ri, rest) = rest.split_at(nu * nu);
        let (rbt, rest) = rest.split_at(nu * nx);
        let (kt, rest) = rest.split_at(nx * nu);
        let (aclt, rest) = rest.split_at(nx * nx);
        let (b, rest) = rest.split_at(nx * nu);
        let (k, acl) = rest.split_at(nu * nx);
        [p, ri, rbt, kt, aclt, b, k, &acl[..nx * nx]]
    }
}

/// The stage matrices the recursion reads (copies of the QP's, kept by the condensing):
/// `A_k`, `B_k` (N stages; by columns, as the QP stores them), `Q_k` (N + 1), `S_k`, `R_k`
/// (N; row-major).
#[derive(Debug, Clone)]
pub(crate) struct StageMatrices {
    pub a: Vec<f64>,
    pub b: Vec<f64>,
    pub q: Vec<f64>,
    pub s: Vec<f64>,
    pub r: Vec<f64>,
}

impl Riccati {
    /// Sized for `n` stages of `nx` states and `nu` inputs.
    pub fn new(n: usize, nx: usize, nu: usize) -> Self {
        Self {
            n,
            nx,
            nu,
            isa: Isa::detect(),
            blocks: zeros(n * Block { nx, nu }.len()),
            k: zeros(nu * nx),
            acl: zeros(nx * nx),
            r_inv: zeros(nu * nu),
            kk: zeros(n * nu),
            e: zeros(n * nx),
            tmp: zeros(2 * nu),
            carry: zeros(2 * nx),
        }
    }

    /// Factors the matrix recursion; `false` if some `R_bar_k` is not positive definite (then
    /// `H` is not either). `scratch` holds `2 nx^2 + 3 nx nu + 2 nu^2`.
    pub fn factor(&mut self, m: &StageMatrices, scratch: &mut [f64]) -> bool {
        let (n, nx, nu) = (self.n, self.nx, self.nu);
        let (p, rest) = scratch.split_at_mut(nx * nx);
        let (bp, rest) = rest.split_at_mut(nu * nx);
        let (rb, rest) = rest.split_at_mut(nu * nu);
        let (chol, rest) = rest.split_at_mut(nu * nu);
        let (pa, rest) = rest.split_at_mut(nx * nx);
        let (sb, _) = rest.split_at_mut(nu * nx);
        p.copy_from_slice(&m.q[n * nx * nx..(n + 1) * nx * nx]);
        for k in (0..n).rev() {
            let a = &m.a[k * nx * nx..(k + 1) * nx * nx];
            let b = &m.b[k * nx * nu..(k + 1) * nx * nu];
            // bp = B'P (nu x nx), pa = P A (nx x nx).
            for i in 0..nu {
                for j in 0..nx {
                    bp[i * nx + j] = (0..nx).map(|l| b[l + i * nx] * p[l * nx + j]).sum();
                }
            }
            for i in 0..nx {
                for j in 0..nx {
                    pa[i * nx + j] = (0..nx).map(|l| p[i * nx + l] * a[l + j * nx]).sum();
                }
            }
            for i in 0..nu {
                for j in 0..nu {
                    rb[i * nu + j] = m.r[k * nu * nu + i * nu + j]
                        + (0..nx).map(|l| bp[i * nx + l] * b[l + j * nx]).sum::<f64>();
                }
                for j in 0..nx {
                    sb[i * nx + j] = m.s[k * nu * nx + i * nx + j]
                        + (0..nx).map(|l| bp[i * nx + l] * a[l + j * nx]).sum::<f64>();
                }
            }
            // R_bar^-1 through its Cholesky factor, column by column.
            if !small_cholesky(rb, chol, nu) {
                return false;
            }
            let ri = &mut self.r_inv[..];
            for c in 0..nu {
                let col = &mut self.tmp[..nu];
                col.fill(0.0);
                col[c] = 1.0;
                small_chol_solve(chol, nu, col);
                for i in 0..nu {
                    ri[i * nu + c] = col[i];
                }
            }
            // K = -R_bar^-1 S_bar.
            let kg = &mut self.k[..];
            for i in 0..nu {
                for j in 0..nx {
                    kg[i * nx + j] = -(0..nu)
                        .map(|l| ri[i * nu + l] * sb[l * nx + j])
                        .sum::<f64>();
                }
            }
            let acl = &mut self.acl[..];
            for i in 0..nx {
                for j in 0..nx {
                    acl[i * nx + j] = a[i + j * nx]
                        + (0..nu).map(|l| b[i + l * nx] * kg[l * nx + j]).sum::<f64>();
                }
            }
            // The vector pass's matrices, by columns (`P` still holds `P_{k+1}`).
            let lay = Block { nx, nu };
            let blk = &mut self.blocks[k * lay.len()..(k + 1) * lay.len()];
            let mut at = 0;
            let mut put = |rows: usize, cols: usize, entry: &dyn Fn(usize, usize) -> f64| {
                for j in 0..cols {
                    for i in 0..rows {
                        blk[at + i + j * rows] = entry(i, j);
                    }
                }
                at += rows * cols;
            };
            put(nx, nx, &|i, j| p[i * nx + j]);
            put(nu, nu, &|i, j| ri[i * nu + j]);
            // R_bar^-1 B' (nu x nx).
            put(nu, nx, &|i, j| {
                (0..nu).map(|l| ri[i * nu + l] * b[j + l * nx]).sum()
            });
            put(nx, nu, &|i, j| kg[j * nx + i]);
            put(nx, nx, &|i, j| acl[j * nx + i]);
            put(nx, nu, &|i, j| b[i + j * nx]);
            put(nu, nx, &|i, j| kg[i * nx + j]);
            put(nx, nx, &|i, j| acl[i * nx + j]);
            // P = Q + A'P A + S_bar'K (symmetrised).
            let q = &m.q[k * nx * nx..(k + 1) * nx * nx];
            for i in 0..nx {
                for j in 0..nx {
                    let apa: f64 = (0..nx).map(|l| a[l + i * nx] * pa[l * nx + j]).sum();
                    let sk: f64 = (0..nu).map(|l| sb[l * nx + i] * kg[l * nx + j]).sum();
                    p[i * nx + j] = q[i * nx + j] + apa + sk;
                }
            }
            for i in 0..nx {
                for j in 0..i {
                    let v = 0.5 * (p[i * nx + j] + p[j * nx + i]);
                    p[i * nx + j] = v;
                    p[j * nx + i] = v;
                }
            }
        }
        true
    }

    /// The unconstrained minimiser: inputs `u` (N nu) and states `x` ((N+1) nx) for the
    /// vectors `v`.
    pub fn solve(&mut self, v: &Vectors, u: &mut [f64], x: &mut [f64]) {
        self.solve_from(v, self.n, u, x);
    }

    /// [`solve`](Self::solve) for vectors that vanish after stage `last` (`q_k`, `r_k` zero for
    /// `k > last`, every `c_k` zero): the costates are zero there, so the backward pass starts
    /// at stage `last` (a row's `w_i = H^-1 a_i`, whose terms sit at the row's stage: half the
    /// backward pass on average).
    pub fn solve_from(&mut self, v: &Vectors, last: usize, u: &mut [f64], x: &mut [f64]) {
        let isa = self.isa;
        isa.run(VectorPass {
            r: self,
            v,
            last,
            u,
            x,
        });
    }

    /// `solve` with compile-time loop lengths when `NX, NU > 0` (0: read at run time).
    #[inline(always)]
    fn solve_sized<const NX: usize, const NU: usize>(
        &mut self,
        v: &Vectors,
        last: usize,
        u: &mut [f64],
        x: &mut [f64],
    ) {
        let n = self.n;
        let (nx, nu) = Sz::<NX, NU>::new(self.nx, self.nu).dims();
        // Stages after `last` (at most n - 1 of them): zero feedforward and defect.
        let first_zero = (last + 1).min(n);
        self.kk[first_zero * nu..].fill(0.0);
        self.e[first_zero * nx..].fill(0.0);
        // Each stage's matrices are one block, by columns: every product is a sum of columns
        // (packed arithmetic, no horizontal sums).
        let lay = Block { nx, nu };
        // The vectors carried from stage to stage are local arrays when the sizes are
        // compile-time constants: the compiler keeps them in registers, where a vector written
        // to memory and read back lane by lane at the next stage put a store-to-load
        // forwarding delay on the serial chain of every stage (the pass took half of a
        // tawe-tremor solve's time; with the locals the solve went 1.26 -> 1.14 us).
        // Otherwise they live in `carry`.
        let (mut a_loc, mut b_loc) = ([0.0; NX], [0.0; NX]);
        let (p, h): (&mut [f64], &mut [f64]) = if NX > 0 {
            (&mut a_loc, &mut b_loc)
        } else {
            self.carry.split_at_mut(nx)
        };
        if last >= n {
            p.copy_from_slice(&v.q[n * nx..(n + 1) * nx]);
        } else {
            p.fill(0.0);
        }
        let backward = self
            .blocks
            .chunks_exact(lay.len())
            .zip(
                self.kk
                    .chunks_exact_mut(nu)
                    .zip(self.e.chunks_exact_mut(nx)),
            )
            .zip(v.c.chunks_exact(nx).zip(v.q.chunks_exact(nx)))
            .zip(v.r.chunks_exact(nu))
            .take(first_zero)
            .rev();
        for (((blk, (kk, e)), (c, q)), r) in backward {
            let [pn, ri, rbt, kt, aclt, b, _, _] = lay.split(blk);
            // h = P+ c + p+ (the product first: it does not wait for p+).
            h.fill(0.0);
            add_columns(h, pn, c);
            for (hi, pi) in h.iter_mut().zip(p.iter()) {
                *hi += pi;
            }
            // k = -R_bar^-1 (r + B'h) = -(R_bar^-1 r + (R_bar^-1 B') h).
            kk.fill(0.0);
            add_columns(kk, ri, r);
            add_columns(kk, rbt, h);
            for v in kk.iter_mut() {
                *v = -*v;
            }
            // p = q + K'r + (A + B K)'h.
            p.copy_from_slice(q);
            add_columns(p, kt, r);
            add_columns(p, aclt, h);
            // e = B k + c.
            e.copy_from_slice(c);
            add_columns(e, b, kk);
        }
        // u = K x + k, x+ = (A + B K) x + e: the chain is one product per stage (the state
        // carried in `cur`, written out to `x`).
        let (cur, next) = (p, h);
        cur.copy_from_slice(&v.x0);
        x[..nx].copy_from_slice(cur);
        let forward = self
            .blocks
            .chunks_exact(lay.len())
            .zip(self.kk.chunks_exact(nu).zip(self.e.chunks_exact(nx)))
            .zip(u.chunks_exact_mut(nu).zip(x[nx..].chunks_exact_mut(nx)))
            .take(n);
        for ((blk, (kk, e)), (uk, xk)) in forward {
            let [.., kg, acl] = lay.split(blk);
            uk.copy_from_slice(kk);
            next.copy_from_slice(e);
            add_columns(uk, kg, cur);
            add_columns(next, acl, cur);
            xk.copy_from_slice(next);
            cur.copy_from_slice(next);
        }
    }
}

/// The vector pass of [`Riccati::solve_from`] as a [`Kernel`] (its stage sizes dispatched
/// inside, so that each copy has both).
struct VectorPass<'a> {
    r: &'a mut Riccati,
    v: &'a Vectors,
    last: usize,
    u: &'a mut [f64],
    x: &'a mut [f64],
}

impl Kernel for VectorPass<'_> {
    type Out = ();
    #[inline(always)]
    fn run(self) {
        let Self { r, v, last, u, x } = self;
        match (r.nx, r.nu) {
            (4, 2) => r.solve_sized::<4, 2>(v, last, u, x),
            _ => r.solve_sized::<0, 0>(v, last, u, x),
        }
    }
}

/// Cholesky of a small SPD matrix; `false` if not positive definite.
fn small_cholesky(a: &[f64], l: &mut [f64], n: usize) -> bool {
    let scale = (0..n).map(|i| a[i * n + i].abs()).fold(0.0, f64::max);
    for i in 0..n {
        for j in 0..=i {
            let s = a[i * n + j] - (0..j).map(|t| l[i * n + t] * l[j * n + t]).sum::<f64>();
            if i == j {
                if s.is_nan() || s <= 1e-13 * scale {
                    return false;
                }
                l[i * n + i] = libm::sqrt(s);
            } else {
                l[i * n + j] = s / l[j * n + j];
            }
        }
    }
    true
}

/// `L L' x = b` in place for the small factor `l`.
fn small_chol_solve(l: &[f64], n: usize, b: &mut [f64]) {
    for i in 0..n {
        b[i] = (b[i] - (0..i).map(|t| l[i * n + t] * b[t]).sum::<f64>()) / l[i * n + i];
    }
    for i in (0..n).rev() {
        b[i] = (b[i] - (i + 1..n).map(|t| l[t * n + i] * b[t]).sum::<f64>()) / l[i * n + i];
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A small LQ problem (n = 5, nx = 3, nu = 2) with deterministic, well-conditioned data.
    fn problem() -> (StageMatrices, usize, usize, usize) {
        let (n, nx, nu) = (5, 3, 2);
        let f = |i: usize| ((i * 37 + 11) % 17) as f64 / 17.0 - 0.5;
        let mut m = StageMatrices {
            a: (0..n * nx * nx).map(|i| 0.3 * f(i)).collect(),
            b: (0..n * nx * nu).map(|i| f(i + 100)).collect(),
            q: vec![0.0; (n + 1) * nx * nx],
            s: vec![0.0; n * nu * nx],
            r: vec![0.0; n * nu * nu],
        };
        for k in 0..n {
            for i in 0..nx {
                m.a[k * nx * nx + i * nx + i] += 1.0;
            }
        }
        for k in 0..=n {
            for i in 0..nx {
                m.q[k * nx * nx + i * nx + i] = 1.0 + 0.1 * i as f64;
            }
        }
        for k in 0..n {
            for i in 0..nu {
                m.r[k * nu * nu + i * nu + i] = 0.5;
            }
        }
        (m, n, nx, nu)
    }

    #[test]
    fn a_solve_for_vectors_vanishing_after_a_stage_equals_the_full_solve() {
        let (m, n, nx, nu) = problem();
        let mut ric = Riccati::new(n, nx, nu);
        let mut scratch = vec![0.0; 2 * nx * nx + 3 * nx * nu + 2 * nu * nu];
        assert!(ric.factor(&m, &mut scratch));
        for last in 0..=n {
            let mut v = Vectors {
                x0: vec![0.0; nx],
                c: vec![0.0; n * nx],
                q: vec![0.0; (n + 1) * nx],
                r: vec![0.0; n * nu],
            };
            // Terms at stage `last` only (a row's functional), after a full solve of other
            // vectors has left its feedforward terms behind.
            let mut other = v.clone();
            other
                .q
                .iter_mut()
                .chain(other.c.iter_mut())
                .for_each(|q| *q = 0.7);
            let (mut u0, mut x0) = (vec![0.0; n * nu], vec![0.0; (n + 1) * nx]);
            ric.solve(&other, &mut u0, &mut x0);
            v.q[last * nx + 1] = -1.0;
            if last < n {
                v.r[last * nu] = 0.5;
            }
            let (mut u1, mut x1) = (vec![0.0; n * nu], vec![0.0; (n + 1) * nx]);
            ric.solve_from(&v, last, &mut u1, &mut x1);
            let (mut u2, mut x2) = (vec![0.0; n * nu], vec![0.0; (n + 1) * nx]);
            ric.solve(&v, &mut u2, &mut x2);
            for (a, b) in u1.iter().chain(&x1).zip(u2.iter().chain(&x2)) {
                assert!((a - b).abs() < 1e-14, "last {last}: {a} vs {b}");
            }
            assert!(u2.iter().any(|u| u.abs() > 1e-3), "the test must move u");
        }
    }
}
