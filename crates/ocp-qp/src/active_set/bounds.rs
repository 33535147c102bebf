//! The rows' bounds of the QP being solved, gathered once per solve into flat arrays laid out
//! like the iterate: `lbu, ubu` like the inputs `u`, `lbx, ubx` like the states `x`, `lg, ug`
//! like the packed general rows' values. The test of every row at a point (the scan, several
//! times per solve) is then three branch-free passes over contiguous memory, two rows per
//! comparison, where reading the bounds in place from the QP's per-stage vectors cost a
//! pointer chase and a length check per stage and kind (on the paper's QP: 2.2k instructions
//! per scan before; 0.7k now, and 0.8k for the gather once per solve, where a saturating solve
//! scans several times); and a row's bound is one indexed load
//! ([`RowInfo::at`](super::condense::RowInfo)).

use crate::problem::{OcpDims, OcpQp};
use crate::sized::Sz;
use alloc::vec;
use alloc::vec::Vec;
use wide::f64x2;

/// The bounds of every row, by kind, in the layout of the values they bound.
#[derive(Debug, Clone)]
pub(crate) struct Bounds {
    /// Input bounds (N nu, like `u`).
    pub lbu: Vec<f64>,
    pub ubu: Vec<f64>,
    /// State bounds ((N + 1) nx, like `x`; stage 0's are never read: `x_0` is given, it has no
    /// rows).
    pub lbx: Vec<f64>,
    pub ubx: Vec<f64>,
    /// General rows' bounds (one per general row, stage by stage).
    pub lg: Vec<f64>,
    pub ug: Vec<f64>,
    /// General rows per stage if uniform ([`OcpDims::uniform_ng`]), else 0.
    uniform_ng: usize,
    nx: usize,
    nu: usize,
}

impl Bounds {
    /// Sized for `dims` (every bound infinite until the first [`gather`](Self::gather)).
    pub fn new(dims: &OcpDims) -> Self {
        let (n, nx, nu) = (dims.n, dims.nx, dims.nu);
        let ng: usize = dims.ng.iter().sum();
        let (lo, hi) = (f64::NEG_INFINITY, f64::INFINITY);
        Self {
            lbu: vec![lo; n * nu],
            ubu: vec![hi; n * nu],
            lbx: vec![lo; (n + 1) * nx],
            ubx: vec![hi; (n + 1) * nx],
            lg: vec![lo; ng],
            ug: vec![hi; ng],
            uniform_ng: dims.uniform_ng(),
            nx,
            nu,
        }
    }

    /// Copies `qp`'s bounds (whose shapes the caller checked).
    pub fn gather(&mut self, qp: &OcpQp) {
        match (self.nx, self.nu) {
            (4, 2) => self.gather_sized::<4, 2>(qp),
            _ => self.gather_sized::<0, 0>(qp),
        }
    }

    /// `gather` with the box copies' lengths known at compile time when `NX, NU > 0`.
    fn gather_sized<const NX: usize, const NU: usize>(&mut self, qp: &OcpQp) {
        let (nx, nu) = Sz::<NX, NU>::new(self.nx, self.nu).dims();
        let inputs = self
            .lbu
            .chunks_exact_mut(nu)
            .zip(self.ubu.chunks_exact_mut(nu));
        for (st, (lo, hi)) in qp.stages.iter().zip(inputs) {
            lo.copy_from_slice(&st.lbu.as_slice()[..nu]);
            hi.copy_from_slice(&st.ubu.as_slice()[..nu]);
        }
        // From stage 1 on (stage 0 has no state rows).
        let states = self.lbx[nx..]
            .chunks_exact_mut(nx)
            .zip(self.ubx[nx..].chunks_exact_mut(nx));
        for (st, (lo, hi)) in qp.stages[1..].iter().zip(states) {
            lo.copy_from_slice(&st.lbx.as_slice()[..nx]);
            hi.copy_from_slice(&st.ubx.as_slice()[..nx]);
        }
        match (self.lg.len(), self.uniform_ng) {
            (0, _) => {}
            (_, 2) => self.gather_general::<2>(qp),
            _ => self.gather_general::<0>(qp),
        }
    }

    /// The general rows' few bounds per stage: `G` of them in every stage when `G > 0`
    /// (copies of a compile-time length), else as many as each stage has.
    #[inline(always)]
    fn gather_general<const G: usize>(&mut self, qp: &OcpQp) {
        let mut g = 0;
        for st in &qp.stages {
            let (l, h) = (st.lg.as_slice(), st.ug.as_slice());
            // (With `G > 0` the terminal stage has `G` general rows or none.)
            let ng = l.len().min(h.len());
            let ng = if G > 0 && ng > 0 { G } else { ng };
            let (lo, hi) = (&mut self.lg[g..g + ng], &mut self.ug[g..g + ng]);
            copy_short(lo, &l[..ng]);
            copy_short(hi, &h[..ng]);
            g += ng;
        }
    }

    /// Whether every row holds at inputs `u`, states `x` and general rows' values `vg`
    /// (false for a NaN).
    pub fn hold(&self, u: &[f64], x: &[f64], vg: &[f64]) -> bool {
        let nx = self.nx;
        all_within(u, &self.lbu, &self.ubu)
            & all_within(&x[nx..], &self.lbx[nx..], &self.ubx[nx..])
            & all_within(vg, &self.lg, &self.ug)
    }
}

/// `dst.copy_from_slice(src)` for the few entries of a stage, two at a time (a copy of a
/// run-time length is otherwise a `memcpy` call, which costs more than a few moves).
#[inline(always)]
fn copy_short(dst: &mut [f64], src: &[f64]) {
    let mut d = dst.chunks_exact_mut(2);
    let mut s = src.chunks_exact(2);
    for (d, s) in (&mut d).zip(&mut s) {
        d.copy_from_slice(s);
    }
    if let ([d], [s]) = (d.into_remainder(), s.remainder()) {
        *d = *s;
    }
}

/// Whether `lo <= v <= hi` (false for a NaN: both comparisons fail).
#[inline(always)]
fn inside(v: f64, lo: f64, hi: f64) -> bool {
    (v >= lo) & (v <= hi)
}

/// [`inside`] for two entries at a time: a mask per lane.
#[inline(always)]
fn inside_pair(v: f64x2, lo: f64x2, hi: f64x2) -> f64x2 {
    v.simd_ge(lo) & v.simd_le(hi)
}

/// Whether `lo_j <= v_j <= hi_j` for every `j` (false for a NaN), without a branch per
/// entry: the comparisons' masks are `&`-ed, two entries at a time.
#[inline]
fn all_within(v: &[f64], lo: &[f64], hi: &[f64]) -> bool {
    let n = v.len().min(lo.len()).min(hi.len());
    let pairs = n / 2;
    let mut ok = f64x2::ZERO.simd_eq(f64x2::ZERO);
    for (x, (l, h)) in pairs_of(v, pairs).zip(pairs_of(lo, pairs).zip(pairs_of(hi, pairs))) {
        ok &= inside_pair(x, l, h);
    }
    ok.all() & (n.is_multiple_of(2) || inside(v[n - 1], lo[n - 1], hi[n - 1]))
}

/// The first `pairs` pairs of `s` as two-lane vectors.
#[inline(always)]
fn pairs_of(s: &[f64], pairs: usize) -> impl Iterator<Item = f64x2> + '_ {
    s[..2 * pairs]
        .chunks_exact(2)
        .map(|p| f64x2::from([p[0], p[1]]))
}

/// Calls `f(j)` for every `j` with `lo_j <= v_j <= hi_j` false (out of bounds, or NaN), in
/// increasing order: blocks of 64 entries are tested two at a time without a branch, their
/// outcomes gathered in a bit mask, and only the set bits visited.
pub(crate) fn for_each_outside(v: &[f64], lo: &[f64], hi: &[f64], mut f: impl FnMut(usize)) {
    const BLOCK: usize = 64;
    let n = v.len().min(lo.len()).min(hi.len());
    let mut base = 0;
    while base < n {
        let len = BLOCK.min(n - base);
        let (vb, lb, hb) = (
            &v[base..base + len],
            &lo[base..base + len],
            &hi[base..base + len],
        );
        let pairs = len / 2;
        let mut mask = 0u64;
        let blocks = pairs_of(vb, pairs).zip(pairs_of(lb, pairs).zip(pairs_of(hb, pairs)));
        for (t, (x, (l, h))) in blocks.enumerate() {
            mask |= u64::from(!inside_pair(x, l, h).to_bitmask() & 3) << (2 * t);
        }
        if len % 2 == 1 && !inside(vb[len - 1], lb[len - 1], hb[len - 1]) {
            mask |= 1 << (len - 1);
        }
        while mask != 0 {
            f(base + mask.trailing_zeros() as usize);
            mask &= mask - 1;
        }
        base += len;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn all_within_tests_every_entry_and_fails_on_nan() {
        let lo = [-1.0, -1.0, -1.0, -1.0, -1.0];
        let hi = [1.0, 1.0, 1.0, 1.0, 1.0];
        assert!(all_within(&[0.0, 1.0, -1.0, 0.5, 0.0], &lo, &hi));
        assert!(all_within(&[], &[], &[]));
        // Each entry out of bounds on either side, and a NaN, in every position (both lanes
        // of a pair, and the unpaired last entry) fails the test.
        for j in 0..5 {
            for bad in [1.5, -1.5, f64::NAN] {
                let mut v = [0.0; 5];
                v[j] = bad;
                assert!(!all_within(&v, &lo, &hi), "entry {j} = {bad}");
                assert!(
                    !all_within(&v[..4.max(j + 1)], &lo, &hi),
                    "entry {j} = {bad}"
                );
            }
        }
    }

    #[test]
    fn for_each_outside_visits_exactly_the_rows_out_in_order() {
        // 150 entries: two full blocks of 64 and an odd tail; every 7th entry above, every
        // 11th below, entry 149 (the unpaired last one) NaN, the others on a bound or inside.
        let n = 150;
        let (lo, hi) = (vec![-1.0; n], vec![1.0; n]);
        let mut v = vec![0.0; n];
        let mut expect = Vec::new();
        for j in 0..n {
            v[j] = if j == n - 1 {
                f64::NAN
            } else if j % 7 == 1 {
                1.0 + 1e-12
            } else if j % 11 == 5 {
                -2.0
            } else {
                [1.0, -1.0, 0.3][j % 3]
            };
            if !(v[j] >= -1.0 && v[j] <= 1.0) {
                expect.push(j);
            }
        }
        let mut seen = Vec::new();
        for_each_outside(&v, &lo, &hi, |j| seen.push(j));
        assert_eq!(seen, expect);
        assert!(expect.len() > 30 && expect.contains(&(n - 1)) && expect.contains(&64));
        let mut none = Vec::new();
        for_each_outside(&lo, &lo, &hi, |j| none.push(j));
        assert!(none.is_empty());
    }
}
