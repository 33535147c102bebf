//! The working set of the dual active-set method and the Cholesky factor of its (signed,
//! regularised) Gram matrix `K = S G_WW S + diag(rho)`, kept up to date row by row: appending
//! a row costs `O(len^2)`, removing row `p` or changing its `rho` refactors rows `p..` only.

use super::condense::dot;
use crate::mem::zeros;
use alloc::vec;
use alloc::vec::Vec;

/// A row whose squared pivot is below this fraction of its diagonal is treated as dependent
/// on the rows before it (and not pushed): far above rounding, so that removing rows later
/// never meets a pivot that cancels.
pub(crate) const PUSH_PIVOT: f64 = 1e-10;

/// How a working row holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Mode {
    /// Held with equality (`viol = 0`); a soft row while its multiplier is below `l1`.
    Hard,
    /// A soft row with `l2 > 0` past its exact-penalty threshold: `viol = (mu - l1) / l2`.
    Elastic,
}

/// Working rows with sides, modes, multipliers and the factor of `K`.
#[derive(Debug, Clone)]
pub(crate) struct WorkingSet {
    cap: usize,
    /// Number of working rows.
    pub len: usize,
    /// Entries before this one (and their rows of the factor) are unchanged since the caller
    /// last set it: every change lowers it to the first entry changed.
    pub stable: usize,
    /// Row index of each entry.
    pub row: Vec<usize>,
    /// Side of each entry: `+1` upper bound, `-1` lower bound.
    pub side: Vec<f64>,
    /// Mode of each entry.
    pub mode: Vec<Mode>,
    /// Multiplier magnitude `mu >= 0` of each entry.
    pub mu: Vec<f64>,
    /// Diagonal term `rho` (`1 / l2` for elastic entries, else 0).
    rho: Vec<f64>,
    /// The range each entry's multiplier may move in before it blocks a step: `[0, l1]` held
    /// hard, `[l1, inf)` elastic, with `l1` the exact-penalty threshold of the entry's row
    /// (infinite for a hard row). The ratio test reads the two bounds; `l1` is the one the
    /// mode names.
    lo: Vec<f64>,
    hi: Vec<f64>,
    /// `K` (lower triangle, row-major with stride `cap`).
    k: Vec<f64>,
    /// Its Cholesky factor.
    l: Vec<f64>,
    /// The reciprocals of the factor's diagonal (the triangular solves multiply by them: no
    /// division waits in their serial chains).
    inv_diag: Vec<f64>,
    /// The inverses of the factor's complete 4 x 4 diagonal blocks (rows `4q..4q + 4`, 16
    /// entries each, row-major, lower triangle): a block of a triangular solve is then one
    /// small matrix-vector product, whose four results do not wait for each other (the
    /// substitution chain through a block was the solves' critical path).
    binv: Vec<f64>,
    /// Scratch of the rank-one update (cap).
    w: Vec<f64>,
    /// The update's rotations `(cos, sin, 1 / cos)`, one per factor row (cap).
    rot: Vec<(f64, f64, f64)>,
}

impl WorkingSet {
    /// Room for `cap` entries.
    pub fn new(cap: usize) -> Self {
        Self {
            cap,
            len: 0,
            stable: 0,
            row: vec![0; cap],
            side: zeros(cap),
            mode: vec![Mode::Hard; cap],
            mu: zeros(cap),
            rho: zeros(cap),
            lo: zeros(cap),
            hi: zeros(cap),
            k: zeros(cap * cap),
            l: zeros(cap * cap),
            inv_diag: zeros(cap),
            binv: zeros(16 * (cap / 4 + 1)),
            w: zeros(cap),
            rot: vec![(1.0, 0.0, 1.0); cap],
        }
    }

    /// The diagonal term `rho` of entry `t`.
    pub fn rho(&self, t: usize) -> f64 {
        self.rho[t]
    }

    /// The threshold `l1` of entry `t`'s row (infinite for a hard row).
    pub fn l1(&self, t: usize) -> f64 {
        match self.mode[t] {
            Mode::Hard => self.hi[t],
            Mode::Elastic => self.lo[t],
        }
    }

    /// Sets entry `t`'s threshold (a new QP's; it does not enter the factor).
    pub fn set_l1(&mut self, t: usize, l1: f64) {
        self.set_range(t, l1);
    }

    /// Entry `t`'s range of [`first_to_block`](Self::first_to_block) from its mode and `l1`.
    fn set_range(&mut self, t: usize, l1: f64) {
        (self.lo[t], self.hi[t]) = match self.mode[t] {
            Mode::Hard => (0.0, l1),
            Mode::Elastic => (l1, f64::INFINITY),
        };
    }

    /// Empties the set.
    pub fn clear(&mut self) {
        self.len = 0;
        self.stable = 0;
    }

    /// Appends an entry (its row's threshold `l1`: infinite for a hard row); `gram(row_t)`
    /// gives `G(row_t, row)` for the rows already in and for `row` itself. Its row of the
    /// factor is solved for, or taken as `lrow` when the caller knows it already (`lrow = L^-1 k` for the entry's column `k` of `K`: the dual step of
    /// the row about to enter; `O(len)` instead of a forward solve with a division per entry).
    /// Returns `false` (and leaves the set unchanged) if the row is linearly dependent on the
    /// hard entries (its pivot vanishes), `lrow` has the wrong length, or there is no room.
    #[allow(clippy::too_many_arguments)]
    pub fn push(
        &mut self,
        row: usize,
        side: f64,
        mode: Mode,
        mu: f64,
        rho: f64,
        l1: f64,
        gram: impl Fn(usize) -> f64,
        lrow: Option<&[f64]>,
    ) -> bool {
        let p = self.len;
        if p == self.cap || lrow.is_some_and(|l| l.len() != p) {
            return false;
        }
        self.stable = self.stable.min(p);
        let c = self.cap;
        for t in 0..p {
            self.k[p * c + t] = side * self.side[t] * gram(self.row[t]);
        }
        self.k[p * c + p] = gram(row) + rho;
        self.row[p] = row;
        self.side[p] = side;
        self.mode[p] = mode;
        self.mu[p] = mu;
        self.rho[p] = rho;
        self.set_range(p, l1);
        self.len += 1;
        let ok = match lrow {
            Some(l) => {
                self.l[p * c..p * c + p].copy_from_slice(l);
                let ok = self.set_pivot(p, PUSH_PIVOT);
                if ok {
                    self.refresh_blocks(p);
                }
                ok
            }
            None => self.factor_from(p, PUSH_PIVOT),
        };
        if !ok {
            self.len -= 1;
        }
        ok
    }

    /// Removes entry `p` (later entries move up one place). The factor is updated in
    /// `O(len^2)`: with `L = [L11; l21' l22; L31 l32 L33]`, the new trailing factor is the
    /// rank-one update `L33 L33' + l32 l32'` (Givens-like, always positive).
    pub fn remove(&mut self, p: usize) -> bool {
        self.stable = self.stable.min(p);
        let c = self.cap;
        let m = self.len - 1;
        // Rows after `p` move up one place without their column `p`, kept in `w` for the
        // update.
        for i in p..m {
            let src = (i + 1) * c;
            self.w[i] = self.l[src + p];
            for a in [&mut self.k, &mut self.l] {
                a.copy_within(src..src + p, i * c);
                a.copy_within(src + p + 1..src + i + 2, i * c + p);
            }
        }
        self.row.copy_within(p + 1..=m, p);
        self.mode.copy_within(p + 1..=m, p);
        for a in [
            &mut self.side,
            &mut self.mu,
            &mut self.rho,
            &mut self.lo,
            &mut self.hi,
            &mut self.inv_diag,
        ] {
            a.copy_within(p + 1..=m, p);
        }
        self.len = m;
        self.fold_in(p, m, 1.0, false);
        (p..m).all(|k| self.l[k * c + k] > 0.0 && self.l[k * c + k].is_finite())
    }

    /// Changes the mode (and so `rho`) of entry `p`: `K + (rho' - rho) e_p e_p'`, a rank-one
    /// update (or downdate) of the factor from row `p` on, `O(len^2)`. A downdate that would
    /// lose positive definiteness (the row is dependent without its `rho`) fails and leaves
    /// the set as it was (its factor rows from `p` on refactored, `O((len - p) len^2)`).
    pub fn set_mode(&mut self, p: usize, mode: Mode, rho: f64) -> bool {
        self.stable = self.stable.min(p);
        let (old_mode, old_rho) = (self.mode[p], self.rho[p]);
        if self.update_mode(p, mode, rho) {
            return true;
        }
        let c = self.cap;
        self.k[p * c + p] += old_rho - self.rho[p];
        self.rho[p] = old_rho;
        let l1 = self.l1(p);
        self.mode[p] = old_mode;
        self.set_range(p, l1);
        let restored = self.factor_from(p, 0.0);
        debug_assert!(restored);
        false
    }

    /// `set_mode`'s rank-one update; on failure the factor rows from `p` on are left partly
    /// updated.
    fn update_mode(&mut self, p: usize, mode: Mode, rho: f64) -> bool {
        let c = self.cap;
        let delta = rho - self.rho[p];
        self.k[p * c + p] += delta;
        self.rho[p] = rho;
        let l1 = self.l1(p);
        self.mode[p] = mode;
        self.set_range(p, l1);
        let sign = if delta >= 0.0 { 1.0 } else { -1.0 };
        self.w[..self.len].fill(0.0);
        self.w[p] = libm::sqrt(delta.abs());
        self.fold_in(p, self.len, sign, true)
    }

    /// Folds `sign w w'` (`w` zero before `p`) into the factor rows `p..end` by rotations,
    /// row by row: row `i` applies the rotations of the rows before it, then makes its own
    /// from its diagonal and what the rotations left of `w_i` — every access along a row
    /// (the column-by-column order walks down the columns of a row-major factor). With
    /// `check`, `false` if a pivot's square falls to `PUSH_PIVOT` of its diagonal in `K` (or
    /// is NaN): the rows from that one on are then left partly updated.
    fn fold_in(&mut self, p: usize, end: usize, sign: f64, check: bool) -> bool {
        let c = self.cap;
        for i in p..end {
            let row = &mut self.l[i * c..i * c + i + 1];
            let (done, own) = self.rot.split_at_mut(i);
            let mut wi = self.w[i];
            for (lik, &(cs, sn, inv_cs)) in row[p..i].iter_mut().zip(&done[p..]) {
                let l = (*lik + sign * sn * wi) * inv_cs;
                *lik = l;
                wi = cs * wi - sn * l;
            }
            let (lii, inv_lii) = (row[i], self.inv_diag[i]);
            let r = if check {
                let r2 = lii * lii + sign * wi * wi;
                if r2.is_nan() || r2 <= PUSH_PIVOT * self.k[i * c + i].abs() {
                    return false;
                }
                libm::sqrt(r2)
            } else {
                libm::hypot(lii, wi)
            };
            let inv_r = 1.0 / r;
            own[0] = (r * inv_lii, wi * inv_lii, lii * inv_r);
            row[i] = r;
            self.inv_diag[i] = inv_r;
        }
        self.refresh_blocks(p);
        true
    }

    /// Row-wise Cholesky of rows `p..len` (rows before `p` are unchanged). `false` if a
    /// squared pivot is not above `rel` times its diagonal entry (and positive).
    fn factor_from(&mut self, p: usize, rel: f64) -> bool {
        let c = self.cap;
        for i in p..self.len {
            for j in 0..i {
                let s =
                    self.k[i * c + j] - dot(&self.l[i * c..i * c + j], &self.l[j * c..j * c + j]);
                self.l[i * c + j] = s * self.inv_diag[j];
            }
            if !self.set_pivot(i, rel) {
                return false;
            }
        }
        self.refresh_blocks(p);
        true
    }

    /// Recomputes the inverses of the complete diagonal blocks from the one holding row `p`
    /// on (`O(len - p)`).
    fn refresh_blocks(&mut self, p: usize) {
        let c = self.cap;
        for q in p / 4..self.len / 4 {
            let o = 4 * q;
            let at = |r: usize, j: usize| self.l[(o + r) * c + o + j];
            let d = &self.inv_diag[o..o + 4];
            // Column by column: `B_ij = -d_i sum_{j <= k < i} L_ik B_kj`.
            let mut b = [0.0; 16];
            for j in 0..4 {
                b[5 * j] = d[j];
                for r in j + 1..4 {
                    let s: f64 = (j..r).map(|k| at(r, k) * b[4 * k + j]).sum();
                    b[4 * r + j] = -d[r] * s;
                }
            }
            self.binv[16 * q..16 * q + 16].copy_from_slice(&b);
        }
    }

    /// The diagonal of factor row `i` from its off-diagonal part; `false` if the squared
    /// pivot is not above `rel` times its diagonal entry (and positive).
    fn set_pivot(&mut self, i: usize, rel: f64) -> bool {
        let c = self.cap;
        let d = self.k[i * c + i] - dot(&self.l[i * c..i * c + i], &self.l[i * c..i * c + i]);
        if d.is_nan() || d <= 0.0 || d <= rel * self.k[i * c + i].abs() {
            return false;
        }
        let l = libm::sqrt(d);
        self.l[i * c + i] = l;
        self.inv_diag[i] = 1.0 / l;
        true
    }

    /// The ratio test over the working multipliers moving along `dmu` (one per entry): the
    /// first entry to reach its threshold — zero or `l1` for a hard entry (as it falls or
    /// rises), `l1` for an elastic one (as it falls) — before `step`, and the step at which it
    /// does (ties: the first entry). Two entries at a time on two-lane vectors, with every
    /// choice a select: the thresholds (`lo`, `hi`, kept per entry) by the sign of `dmu`,
    /// the best step and its entry per lane — no branch on the modes, which mix, or on the
    /// signs, which change from step to step (the compiler made both selects of the scalar
    /// loop into branches; the cold first QP of the paper's saturating sequence ~4 % faster).
    pub fn first_to_block(&self, dmu: &[f64], step: f64) -> Option<(usize, f64)> {
        use wide::f64x2;
        let len = dmu.len();
        let (mu, lo, hi) = (&self.mu[..len], &self.lo[..len], &self.hi[..len]);
        let pair = |x: &[f64], t: usize| f64x2::from([x[t], x[t + 1]]);
        let (zero, two) = (f64x2::ZERO, f64x2::splat(2.0));
        let (mut best, mut arg, mut idx) = (
            f64x2::splat(step),
            f64x2::splat(-1.0),
            f64x2::from([0.0, 1.0]),
        );
        let mut t = 0;
        while t + 2 <= len {
            let (dm, m) = (pair(dmu, t), pair(mu, t));
            let gap = dm
                .simd_lt(zero)
                .select(m - pair(lo, t), pair(hi, t) - m)
                .fast_max(zero);
            let r = gap / dm.abs();
            let better = r.simd_lt(best);
            best = better.select(r, best);
            arg = better.select(idx, arg);
            idx += two;
            t += 2;
        }
        let ([b0, b1], [a0, a1]) = (best.to_array(), arg.to_array());
        let (mut step, mut first) = if b1 < b0 || (b1 == b0 && a1 >= 0.0 && (a0 < 0.0 || a1 < a0)) {
            (b1, a1)
        } else {
            (b0, a0)
        };
        if t < len {
            let dm = dmu[t];
            let gap = if dm < 0.0 {
                mu[t] - lo[t]
            } else {
                hi[t] - mu[t]
            }
            .max(0.0);
            let r = gap / dm.abs();
            if r < step {
                (step, first) = (r, t as f64);
            }
        }
        (first >= 0.0).then_some((first as usize, step))
    }

    /// Solves `L y = b` in place (first `len` entries).
    pub fn forward(&self, b: &mut [f64]) {
        self.forward_from(b, 0);
    }

    /// [`forward`](Self::forward) with `b[..from]` solved already (rows before `from`).
    pub fn forward_from(&self, b: &mut [f64], from: usize) {
        let c = self.cap;
        let l = &self.l;
        let len = self.len;
        let row1 = |b: &mut [f64], i: usize| {
            b[i] = (b[i] - dot(&l[i * c..i * c + i], &b[..i])) * self.inv_diag[i];
        };
        let mut i = from;
        while i < len && !i.is_multiple_of(4) {
            row1(b, i);
            i += 1;
        }
        // Four rows at a time: their products with the solved part share its loads, and the
        // block's own triangle is its inverse times what is left.
        while i + 4 <= len {
            let row = |r: usize| &l[r * c..r * c + i];
            let d = dot4([row(i), row(i + 1), row(i + 2), row(i + 3)], &b[..i]);
            let r = [
                b[i] - d[0],
                b[i + 1] - d[1],
                b[i + 2] - d[2],
                b[i + 3] - d[3],
            ];
            let m = &self.binv[4 * i..4 * i + 16];
            let y0 = m[0] * r[0];
            let y1 = m[4] * r[0] + m[5] * r[1];
            let y2 = (m[8] * r[0] + m[9] * r[1]) + m[10] * r[2];
            let y3 = (m[12] * r[0] + m[13] * r[1]) + (m[14] * r[2] + m[15] * r[3]);
            b[i..i + 4].copy_from_slice(&[y0, y1, y2, y3]);
            i += 4;
        }
        while i < len {
            row1(b, i);
            i += 1;
        }
    }

    /// Solves `L' y = b` in place (first `len` entries).
    pub fn backward(&self, b: &mut [f64]) {
        let c = self.cap;
        let l = &self.l;
        let mut i = self.len;
        // The rows after the last complete block one at a time.
        while !i.is_multiple_of(4) {
            i -= 1;
            let x = b[i] * self.inv_diag[i];
            b[i] = x;
            for (bt, h) in b[..i].iter_mut().zip(&l[i * c..i * c + i]) {
                *bt -= h * x;
            }
        }
        // Four rows at a time (`lo = i - 4 .. i`): the block's transposed inverse times its
        // part of `b`, then one pass over `b[..lo]` for all four. (Updating the next block's
        // four entries first, in a pass of their own, was no faster.)
        while i >= 4 {
            let lo = i - 4;
            let m = &self.binv[4 * lo..4 * lo + 16];
            let v = [b[lo], b[lo + 1], b[lo + 2], b[lo + 3]];
            let x0 = (m[0] * v[0] + m[4] * v[1]) + (m[8] * v[2] + m[12] * v[3]);
            let x1 = (m[5] * v[1] + m[9] * v[2]) + m[13] * v[3];
            let x2 = m[10] * v[2] + m[14] * v[3];
            let x3 = m[15] * v[3];
            b[lo..i].copy_from_slice(&[x0, x1, x2, x3]);
            let row = |r: usize| &l[(lo + r) * c..(lo + r) * c + lo];
            let rows = row(0).iter().zip(row(1)).zip(row(2).iter().zip(row(3)));
            for (bj, ((a0, a1), (a2, a3))) in b[..lo].iter_mut().zip(rows) {
                *bj -= (a0 * x0 + a1 * x1) + (a2 * x2 + a3 * x3);
            }
            i = lo;
        }
    }
}

/// `(r_t' v)` for four rows over the same `v` (each at least as long), two two-lane partial
/// sums each. Written with `wide`'s two-lane vectors (SSE2 on x86-64, plain pairs elsewhere):
/// left to itself, the compiler packed pairs of rows instead of pairs of columns and
/// shuffled every product into place (~20 instructions per 8 multiply-adds, now 13; the cold
/// first QP of the paper's saturating sequence ~5 % faster).
#[inline]
fn dot4(r: [&[f64]; 4], v: &[f64]) -> [f64; 4] {
    use wide::f64x2;
    let n = v.len();
    let m = n - n % 4;
    let pair = |x: &[f64], j: usize| f64x2::from([x[j], x[j + 1]]);
    let [a, b, c, d] = r.map(|x| &x[..n]);
    let mut s = [[f64x2::ZERO; 2]; 4];
    let mut j = 0;
    while j < m {
        for h in 0..2 {
            let vj = pair(v, j + 2 * h);
            s[0][h] += pair(a, j + 2 * h) * vj;
            s[1][h] += pair(b, j + 2 * h) * vj;
            s[2][h] += pair(c, j + 2 * h) * vj;
            s[3][h] += pair(d, j + 2 * h) * vj;
        }
        j += 4;
    }
    let mut out = s.map(|p| (p[0] + p[1]).reduce_add());
    for j in m..n {
        for (o, x) in out.iter_mut().zip(r) {
            *o += x[j] * v[j];
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Pushes a hard entry with multiplier 0 (its factor row solved for).
    fn hard(ws: &mut WorkingSet, row: usize, side: f64, gram: impl Fn(usize) -> f64) -> bool {
        ws.push(row, side, Mode::Hard, 0.0, 0.0, f64::INFINITY, gram, None)
    }

    /// Gram of a few vectors in R^3 (the third dependent on the first two).
    fn g(i: usize, j: usize) -> f64 {
        let v = [
            [1.0, 0.0, 0.5],
            [0.2, 1.0, 0.0],
            [1.2, 1.0, 0.5],
            [0.0, 0.3, 2.0],
        ];
        dot(&v[i], &v[j])
    }

    fn solve(ws: &WorkingSet, b: &[f64]) -> Vec<f64> {
        let mut y = b.to_vec();
        ws.forward(&mut y);
        ws.backward(&mut y);
        y
    }

    #[test]
    fn push_remove_and_modes_keep_the_factor() {
        let mut ws = WorkingSet::new(4);
        assert!(hard(&mut ws, 0, 1.0, |r| g(r, 0)));
        assert!(hard(&mut ws, 1, -1.0, |r| g(r, 1)));
        // Dependent on the two hard rows: refused.
        assert!(!hard(&mut ws, 2, 1.0, |r| g(r, 2)));
        assert_eq!(ws.len, 2);
        // With a regularising rho it is accepted.
        assert!(ws.push(
            2,
            1.0,
            Mode::Elastic,
            0.0,
            0.5,
            f64::INFINITY,
            |r| g(r, 2),
            None
        ));
        assert!(hard(&mut ws, 3, 1.0, |r| g(r, 3)));
        let check = |ws: &WorkingSet| {
            let n = ws.len;
            let kmat = |a: usize, b: usize| {
                let v = ws.side[a] * ws.side[b] * g(ws.row[a], ws.row[b]);
                v + if a == b { ws.rho[a] } else { 0.0 }
            };
            let b: Vec<f64> = (0..n).map(|i| 1.0 + i as f64).collect();
            let y = solve(ws, &b);
            for a in 0..n {
                let r: f64 = (0..n).map(|c| kmat(a, c) * y[c]).sum::<f64>() - b[a];
                assert!(r.abs() < 1e-12, "residual {r}");
            }
        };
        check(&ws);
        assert!(ws.set_mode(2, Mode::Elastic, 2.0));
        check(&ws);
        // Row 2 cannot be held hard next to rows 0 and 1: the downdate fails and leaves the
        // set (mode, rho and a consistent factor) as it was.
        assert!(!ws.set_mode(2, Mode::Hard, 0.0));
        assert_eq!((ws.mode[2], ws.rho[2]), (Mode::Elastic, 2.0));
        check(&ws);
        assert!(ws.remove(1));
        assert_eq!(&ws.row[..3], &[0, 2, 3]);
        check(&ws);
        assert!(ws.remove(0));
        check(&ws);
    }

    #[test]
    fn push_with_a_known_row_builds_the_factor_push_builds() {
        let mut by_push = WorkingSet::new(4);
        assert!(hard(&mut by_push, 0, 1.0, |r| g(r, 0)));
        assert!(hard(&mut by_push, 3, -1.0, |r| g(r, 3)));
        let mut solved = by_push.clone();
        // Row 1 on side +1: its column of K is side * side_t * G(row_t, 1).
        let mut lrow: Vec<f64> = (0..2)
            .map(|t| solved.side[t] * g(solved.row[t], 1))
            .collect();
        solved.forward(&mut lrow);
        assert!(hard(&mut by_push, 1, 1.0, |r| g(r, 1)));
        assert!(solved.push(
            1,
            1.0,
            Mode::Hard,
            0.0,
            0.0,
            f64::INFINITY,
            |r| g(r, 1),
            Some(&lrow)
        ));
        assert_eq!(solved.len, 3);
        for i in 0..3 {
            for j in 0..=i {
                let (a, b) = (by_push.l[i * 4 + j], solved.l[i * 4 + j]);
                assert!((a - b).abs() < 1e-14, "L[{i}][{j}]: {a} vs {b}");
            }
        }
        // A dependent row (row 2 = row 0 + row 1) is refused, the set unchanged; so is a row
        // of the wrong length.
        let mut lrow: Vec<f64> = (0..3)
            .map(|t| solved.side[t] * g(solved.row[t], 2))
            .collect();
        solved.forward(&mut lrow);
        assert!(!solved.push(
            2,
            1.0,
            Mode::Hard,
            0.0,
            0.0,
            f64::INFINITY,
            |r| g(r, 2),
            Some(&lrow)
        ));
        assert!(!solved.push(
            2,
            1.0,
            Mode::Hard,
            0.0,
            0.5,
            f64::INFINITY,
            |r| g(r, 2),
            Some(&lrow[..2])
        ));
        assert_eq!(solved.len, 3);
    }

    #[test]
    fn a_forward_solve_resumes_after_the_unchanged_entries() {
        let mut ws = WorkingSet::new(4);
        for (r, side) in [(0, 1.0), (1, -1.0), (3, 1.0)] {
            assert!(hard(&mut ws, r, side, |q| g(q, r)));
        }
        ws.stable = ws.len;
        // Entries stay stable until changed; each change lowers the mark to its entry.
        assert!(ws.set_mode(2, Mode::Elastic, 0.5));
        assert_eq!(ws.stable, 2);
        // The right-hand side of an entry belongs to its row: solve, change entry 1, and
        // resume the forward solve at the mark.
        let rhs =
            |ws: &WorkingSet| -> Vec<f64> { (0..ws.len).map(|t| ws.row[t] as f64 + 0.5).collect() };
        let mut y = rhs(&ws);
        ws.forward(&mut y);
        ws.stable = ws.len;
        assert!(ws.remove(1));
        assert_eq!(ws.stable, 1);
        let mut resumed = rhs(&ws);
        resumed[..ws.stable].copy_from_slice(&y[..ws.stable]);
        ws.forward_from(&mut resumed, ws.stable);
        let mut full = rhs(&ws);
        ws.forward(&mut full);
        assert_eq!(resumed, full);
        ws.clear();
        assert_eq!(ws.stable, 0);
    }

    #[test]
    fn blocked_triangular_solves_match_the_plain_ones() {
        // Up to eleven rows of a diagonally dominant Gram matrix: every length modulo the block
        // size, resumed at every entry; then after a removal and a mode change (which must
        // refresh the blocks' inverses from the entry changed on).
        let gram = |i: usize, j: usize| {
            let v = ((i * 7 + j * 7 + i * j) % 11) as f64 / 11.0;
            if i == j {
                8.0 + i as f64
            } else {
                v
            }
        };
        let check = |ws: &WorkingSet, what: &str| {
            let len = ws.len;
            let b: Vec<f64> = (0..len).map(|i| 1.0 - 0.3 * i as f64).collect();
            // The plain row-by-row solves.
            let c = ws.cap;
            let mut y = b.clone();
            for i in 0..len {
                let s: f64 = (0..i).map(|j| ws.l[i * c + j] * y[j]).sum();
                y[i] = (y[i] - s) / ws.l[i * c + i];
            }
            let fwd = y.clone();
            for i in (0..len).rev() {
                let s: f64 = (i + 1..len).map(|j| ws.l[j * c + i] * y[j]).sum();
                y[i] = (y[i] - s) / ws.l[i * c + i];
            }
            for from in 0..len {
                let mut z = b.clone();
                z[..from].copy_from_slice(&fwd[..from]);
                ws.forward_from(&mut z, from);
                for (a, e) in z.iter().zip(&fwd) {
                    assert!(
                        (a - e).abs() < 1e-14,
                        "{what}, len {len} from {from}: {a} vs {e}"
                    );
                }
            }
            let mut z = fwd.clone();
            ws.backward(&mut z);
            for (a, e) in z.iter().zip(&y) {
                assert!((a - e).abs() < 1e-14, "{what}, len {len}: {a} vs {e}");
            }
        };
        for len in 1..=11 {
            let mut ws = WorkingSet::new(12);
            for r in 0..len {
                assert!(hard(&mut ws, r, 1.0, |q| gram(q, r)));
            }
            check(&ws, "pushed");
            if len >= 3 {
                assert!(ws.remove(1));
                check(&ws, "after a removal");
                assert!(ws.set_mode(1, Mode::Elastic, 0.5));
                check(&ws, "after a mode change");
            }
        }
    }

    #[test]
    fn the_ratio_test_finds_the_first_threshold_of_each_mode() {
        // Five entries of a diagonal K: hard with no l1, hard soft (l1 = 2), elastic (l1 = 1),
        // hard soft (l1 = 5), hard soft (l1 = 3) — an odd count, so the last entry is not part
        // of a pair.
        let mut ws = WorkingSet::new(5);
        let diag = |i: usize, j: usize| if i == j { 1.0 } else { 0.0 };
        for (r, mode, l1) in [
            (0, Mode::Hard, f64::INFINITY),
            (1, Mode::Hard, 2.0),
            (2, Mode::Elastic, 1.0),
            (3, Mode::Hard, 5.0),
            (4, Mode::Hard, 3.0),
        ] {
            assert!(ws.push(r, 1.0, mode, 0.0, 0.0, l1, |q| diag(q, r), None));
        }
        ws.mu[..5].copy_from_slice(&[1.0, 1.5, 3.0, 4.0, 0.5]);
        // The plain rule: a hard entry stops at 0 falling or at l1 rising, an elastic one at
        // l1 falling; the smallest step wins.
        let plain = |ws: &WorkingSet, dmu: &[f64], cap: f64| {
            let mut best: Option<(usize, f64)> = None;
            for t in 0..5 {
                let (mu, dm) = (ws.mu[t], dmu[t]);
                let st = match ws.mode[t] {
                    Mode::Hard if dm < 0.0 => mu / -dm,
                    Mode::Hard if dm > 0.0 => (ws.l1(t) - mu) / dm,
                    Mode::Elastic if dm < 0.0 => (mu - ws.l1(t)) / -dm,
                    _ => f64::INFINITY,
                };
                if st < best.map_or(cap, |b| b.1) {
                    best = Some((t, st));
                }
            }
            best
        };
        // Ties (entries 0 and 2 both block at step 1, then entries 1 and 2) go to the first.
        for dmu in [
            [-1.0, 0.0, 0.0, 0.0, 0.0],
            [0.1, 1.0, 0.0, 0.0, 0.0],
            [0.0, 0.0, -1.0, 0.0, 0.0],
            [0.0, 0.0, 1.0, 3.0, 0.0],
            [5.0, 0.0, 0.0, 0.0, 0.0],
            [-0.2, 0.4, -0.5, 0.1, 0.0],
            [-0.2, 0.4, -0.5, 0.1, -1.0],
            [0.0, 0.0, 0.0, 0.0, 10.0],
            [-1.0, 0.0, -2.0, 0.0, 0.0],
            [0.0, 0.5, -2.0, 0.0, 0.0],
            [0.0, 0.0, 0.0, 0.0, 0.0],
        ] {
            for cap in [f64::INFINITY, 1.0, 0.1] {
                let got = ws.first_to_block(&dmu, cap);
                let want = plain(&ws, &dmu, cap);
                assert_eq!(got.map(|g| g.0), want.map(|w| w.0), "{dmu:?} cap {cap}");
                if let (Some(g), Some(w)) = (got, want) {
                    assert!((g.1 - w.1).abs() < 1e-15, "{dmu:?}: {} vs {}", g.1, w.1);
                }
            }
        }
    }

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig {
            cases: 96,
            rng_seed: proptest::test_runner::RngSeed::Fixed(7),
            failure_persistence: None,
            ..Default::default()
        })]
        /// Random pushes, removals and mode changes on the Gram matrix of random vectors: after
        /// each, the triangular solves (with their diagonal reciprocals and block inverses,
        /// resumed part-way too) solve `K y = b` for the set as it stands.
        #[test]
        fn random_updates_keep_the_solves_exact(
            vecs in proptest::collection::vec(proptest::collection::vec(-1.0f64..1.0, 6), 14),
            ops in proptest::collection::vec((0u8..3, 0usize..14, proptest::bool::ANY), 1..80),
        ) {
            let gram = |i: usize, j: usize| {
                let d: f64 = vecs[i].iter().zip(&vecs[j]).map(|(a, b)| a * b).sum();
                d + if i == j { 0.05 } else { 0.0 }
            };
            let mut ws = WorkingSet::new(14);
            let mut member = [false; 14];
            for (op, r, flag) in ops {
                match op {
                    0 if !member[r] => {
                        let (mode, rho) = if flag { (Mode::Elastic, 0.3) } else { (Mode::Hard, 0.0) };
                        let side = if r % 3 == 0 { -1.0 } else { 1.0 };
                        // Half the pushes bring their factor row, as `add` does: the forward
                        // solve of the entry's column of `K`.
                        let mut lrow: Vec<f64> = (0..ws.len)
                            .map(|t| side * ws.side[t] * gram(ws.row[t], r))
                            .collect();
                        ws.forward(&mut lrow);
                        let known = (r % 2 == 0).then_some(&lrow[..]);
                        if ws.push(r, side, mode, 0.0, rho, 1.0, |q| gram(q, r), known) {
                            member[r] = true;
                        }
                    }
                    1 if ws.len > 0 => {
                        let t = r % ws.len;
                        member[ws.row[t]] = false;
                        proptest::prop_assert!(ws.remove(t));
                    }
                    2 if ws.len > 0 => {
                        let t = r % ws.len;
                        let (mode, rho) = match ws.mode[t] {
                            Mode::Hard => (Mode::Elastic, 0.3),
                            Mode::Elastic => (Mode::Hard, 0.0),
                        };
                        // A downdate may fail (the set is then as it was).
                        ws.set_mode(t, mode, rho);
                    }
                    _ => continue,
                }
                let n = ws.len;
                let k = |a: usize, b: usize| {
                    ws.side[a] * ws.side[b] * gram(ws.row[a], ws.row[b])
                        + if a == b { ws.rho[a] } else { 0.0 }
                };
                let b: Vec<f64> = (0..n).map(|i| 1.0 + 0.1 * i as f64).collect();
                let mut y = b.clone();
                ws.forward(&mut y);
                let fwd = y.clone();
                for from in [n / 2, n.saturating_sub(1)] {
                    let mut z = b.clone();
                    z[..from].copy_from_slice(&fwd[..from]);
                    ws.forward_from(&mut z, from);
                    for (a, e) in z.iter().zip(&fwd) {
                        proptest::prop_assert!((a - e).abs() <= 1e-9 * (1.0 + e.abs()));
                    }
                }
                ws.backward(&mut y);
                let scale = 1.0 + y.iter().fold(0.0f64, |m, v| m.max(v.abs()));
                for a in 0..n {
                    let r: f64 = (0..n).map(|c| k(a, c) * y[c]).sum::<f64>() - b[a];
                    proptest::prop_assert!(r.abs() <= 1e-9 * scale, "len {n}, row {a}: residual {r:e}");
                }
            }
        }
    }
}
