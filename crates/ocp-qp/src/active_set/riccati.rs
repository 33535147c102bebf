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
//! pass reads the products it needs ready-made and transposed — `(A + B K)'`, `K'` and
//! `R_bar^-1 B'` — so every backward product is a dot of contiguous rows, and every forward
//! one a sum of contiguous columns (the rows of the same transposes), and `p` does not wait
//! for `k`: the serial chain through the stages is one matrix-vector product long, in both
//! sweeps (measured: tracking solves 1.03 -> 0.93 us with dots in both, 0.83-0.86 with columns
//! forward; columns backward put more of `p`'s update on the chain: 0.94).

use super::condense::{dot, Vectors};
use crate::mem::zeros;
use crate::sized::Sz;
use alloc::vec::Vec;

/// The Riccati factorisation of an LQ problem with fixed matrices (row-major storage).
#[derive(Debug, Clone)]
pub(crate) struct Riccati {
    n: usize,
    nx: usize,
    nu: usize,
    /// `P_{k+1}` for k = 0..N-1 (N nx^2).
    p_next: Vec<f64>,
    /// The gain `K_k` and the closed loop `A_k + B_k K_k` of the stage being factored
    /// (scratch: the solves read their transposes).
    k: Vec<f64>,
    acl: Vec<f64>,
    /// `(A_k + B_k K_k)'` (N nx^2).
    acl_t: Vec<f64>,
    /// `K_k'` (N nx nu).
    k_t: Vec<f64>,
    /// `R_bar_k^-1 B_k'` (N nu nx).
    rinv_bt: Vec<f64>,
    /// `R_bar_k^-1` (N nu^2).
    r_inv: Vec<f64>,
    /// Feed-forward terms `k_k` of the vector pass (N nu) and their effect on the next state,
    /// `e_k = B_k k_k + c_k` (N nx).
    kk: Vec<f64>,
    e: Vec<f64>,
    /// Scratch (2 nu).
    tmp: Vec<f64>,
}

/// The stage matrices the recursion reads (row-major copies of the QP's, kept by the
/// condensing): `A_k`, `B_k` (N stages), `Q_k` (N + 1), `S_k`, `R_k` (N).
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
            p_next: zeros(n * nx * nx),
            k: zeros(nu * nx),
            acl: zeros(nx * nx),
            acl_t: zeros(n * nx * nx),
            k_t: zeros(n * nx * nu),
            rinv_bt: zeros(n * nu * nx),
            r_inv: zeros(n * nu * nu),
            kk: zeros(n * nu),
            e: zeros(n * nx),
            tmp: zeros(2 * nu),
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
            self.p_next[k * nx * nx..(k + 1) * nx * nx].copy_from_slice(p);
            // bp = B'P (nu x nx), pa = P A (nx x nx).
            for i in 0..nu {
                for j in 0..nx {
                    bp[i * nx + j] = (0..nx).map(|l| b[l * nu + i] * p[l * nx + j]).sum();
                }
            }
            for i in 0..nx {
                for j in 0..nx {
                    pa[i * nx + j] = (0..nx).map(|l| p[i * nx + l] * a[l * nx + j]).sum();
                }
            }
            for i in 0..nu {
                for j in 0..nu {
                    rb[i * nu + j] = m.r[k * nu * nu + i * nu + j]
                        + (0..nx).map(|l| bp[i * nx + l] * b[l * nu + j]).sum::<f64>();
                }
                for j in 0..nx {
                    sb[i * nx + j] = m.s[k * nu * nx + i * nx + j]
                        + (0..nx).map(|l| bp[i * nx + l] * a[l * nx + j]).sum::<f64>();
                }
            }
            // R_bar^-1 through its Cholesky factor, column by column.
            if !small_cholesky(rb, chol, nu) {
                return false;
            }
            let ri = &mut self.r_inv[k * nu * nu..(k + 1) * nu * nu];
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
            // The vector pass's products: (A + B K)', K', R_bar^-1 B'.
            let acl = &mut self.acl[..];
            let acl_t = &mut self.acl_t[k * nx * nx..(k + 1) * nx * nx];
            let k_t = &mut self.k_t[k * nx * nu..(k + 1) * nx * nu];
            let rinv_bt = &mut self.rinv_bt[k * nu * nx..(k + 1) * nu * nx];
            for i in 0..nx {
                for j in 0..nx {
                    acl[i * nx + j] = a[i * nx + j]
                        + (0..nu).map(|l| b[i * nu + l] * kg[l * nx + j]).sum::<f64>();
                }
                for l in 0..nu {
                    k_t[i * nu + l] = kg[l * nx + i];
                }
            }
            for i in 0..nx {
                for j in 0..nx {
                    acl_t[i * nx + j] = acl[j * nx + i];
                }
            }
            for i in 0..nu {
                for j in 0..nx {
                    rinv_bt[i * nx + j] = (0..nu).map(|l| ri[i * nu + l] * b[j * nu + l]).sum();
                }
            }
            // P = Q + A'P A + S_bar'K (symmetrised).
            let q = &m.q[k * nx * nx..(k + 1) * nx * nx];
            for i in 0..nx {
                for j in 0..nx {
                    let apa: f64 = (0..nx).map(|l| a[l * nx + i] * pa[l * nx + j]).sum();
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
    pub fn solve(&mut self, m: &StageMatrices, v: &Vectors, u: &mut [f64], x: &mut [f64]) {
        self.solve_from(m, v, self.n, u, x);
    }

    /// [`solve`](Self::solve) for vectors that vanish after stage `last` (`q_k`, `r_k` zero for
    /// `k > last`, every `c_k` zero): the costates are zero there, so the backward pass starts
    /// at stage `last` (a row's `w_i = H^-1 a_i`, whose terms sit at the row's stage: half the
    /// backward pass on average).
    pub fn solve_from(
        &mut self,
        m: &StageMatrices,
        v: &Vectors,
        last: usize,
        u: &mut [f64],
        x: &mut [f64],
    ) {
        match (self.nx, self.nu) {
            (4, 2) => self.solve_sized::<4, 2>(m, v, last, u, x),
            _ => self.solve_sized::<0, 0>(m, v, last, u, x),
        }
    }

    /// `solve` with compile-time loop lengths when `NX, NU > 0` (0: read at run time).
    fn solve_sized<const NX: usize, const NU: usize>(
        &mut self,
        m: &StageMatrices,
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
        // The costate p lives in x[N] (the last state is written only by the forward sweep)
        // and h in x[0] (written last, from x0). Stages are walked by zipped chunk iterators:
        // with the sizes known at compile time no index is checked inside a stage.
        let (head, tail) = x.split_at_mut(n * nx);
        let p = &mut tail[..nx];
        let h = &mut head[..nx];
        if last >= n {
            p.copy_from_slice(&v.q[n * nx..(n + 1) * nx]);
        } else {
            p.fill(0.0);
        }
        let backward = self
            .p_next
            .chunks_exact(nx * nx)
            .zip(self.acl_t.chunks_exact(nx * nx))
            .zip(self.k_t.chunks_exact(nx * nu))
            .zip(self.rinv_bt.chunks_exact(nu * nx))
            .zip(self.r_inv.chunks_exact(nu * nu))
            .zip(self.kk.chunks_exact_mut(nu))
            .zip(self.e.chunks_exact_mut(nx))
            .zip(m.b.chunks_exact(nx * nu))
            .zip(v.c.chunks_exact(nx))
            .zip(v.q.chunks_exact(nx))
            .zip(v.r.chunks_exact(nu))
            .take(first_zero)
            .rev();
        for ((((((((((pn, acl_t), k_t), rinv_bt), ri), kk), e), b), c), q), r) in backward {
            for i in 0..nx {
                h[i] = dot(&pn[i * nx..(i + 1) * nx], c) + p[i];
            }
            for i in 0..nu {
                kk[i] = -dot(&ri[i * nu..(i + 1) * nu], r) - dot(&rinv_bt[i * nx..(i + 1) * nx], h);
            }
            for i in 0..nx {
                p[i] = q[i]
                    + dot(&k_t[i * nu..(i + 1) * nu], r)
                    + dot(&acl_t[i * nx..(i + 1) * nx], h);
            }
            for i in 0..nx {
                e[i] = dot(&b[i * nu..(i + 1) * nu], kk) + c[i];
            }
        }
        x[..nx].copy_from_slice(&v.x0);
        // x+ = A x + B (K x + k) + c = (A + B K) x + e: the chain is one product per stage,
        // each a sum of columns (`M x = sum_j x_j M e_j`, the columns the rows of the stored
        // transposes; see the module docs).
        let forward = self
            .k_t
            .chunks_exact(nx * nu)
            .zip(self.kk.chunks_exact(nu))
            .zip(self.acl_t.chunks_exact(nx * nx))
            .zip(self.e.chunks_exact(nx))
            .zip(u.chunks_exact_mut(nu))
            .take(n);
        let mut rest = &mut x[..];
        for ((((k_t, kk), acl_t), e), uk) in forward {
            let (cur, tail) = core::mem::take(&mut rest).split_at_mut(nx);
            let next = &mut tail[..nx];
            uk.copy_from_slice(kk);
            next.copy_from_slice(e);
            for (j, &xj) in cur.iter().enumerate() {
                axpy_small(uk, xj, &k_t[j * nu..(j + 1) * nu]);
                axpy_small(next, xj, &acl_t[j * nx..(j + 1) * nx]);
            }
            rest = tail;
        }
    }
}

/// `y += a x` over a stage's few entries (equal lengths, known at compile time where the
/// stage sizes are, so the loop unrolls).
#[inline(always)]
fn axpy_small(y: &mut [f64], a: f64, x: &[f64]) {
    for (yi, xi) in y.iter_mut().zip(x) {
        *yi += a * xi;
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
            ric.solve(&m, &other, &mut u0, &mut x0);
            v.q[last * nx + 1] = -1.0;
            if last < n {
                v.r[last * nu] = 0.5;
            }
            let (mut u1, mut x1) = (vec![0.0; n * nu], vec![0.0; (n + 1) * nx]);
            ric.solve_from(&m, &v, last, &mut u1, &mut x1);
            let (mut u2, mut x2) = (vec![0.0; n * nu], vec![0.0; (n + 1) * nx]);
            ric.solve(&m, &v, &mut u2, &mut x2);
            for (a, b) in u1.iter().chain(&x1).zip(u2.iter().chain(&x2)) {
                assert!((a - b).abs() < 1e-14, "last {last}: {a} vs {b}");
            }
            assert!(u2.iter().any(|u| u.abs() > 1e-3), "the test must move u");
        }
    }
}
