//! Rows stored in blocks of [`LANES`] rows whose fields are arrays over the block's lanes
//! (an "array of structures of arrays"), so that the interior point's sweeps over the rows
//! run the same arithmetic on all lanes of a block at once: the compiler turns the
//! constant-length lane loop of [`Blocks::lanes`] into vector instructions, which a vector of
//! row structs (one row's fields side by side) defeats. Only the sweeps' gathers from and
//! scatters into the stage vectors (`y[col]`) stay one row (or one pair of rows,
//! [`Blocks::groups`]) at a time, in passes of their own. The sweeps ([`sweep!`]) and the cold code read and write whole rows
//! ([`Blocks::get`], [`Blocks::put`]), as copies of the row struct; the per-solve setup
//! writes the fields it sets in place ([`Blocks::at_mut`], [`Blocks::describe`]).
//!
//! Measured on a stand-alone copy of the soft rows' predictor sweep (160 rows, as in the
//! paper's QP): 1.1 us as a vector of row structs, 0.92 us in blocks with the baseline
//! two-lane vectors, 0.64 us with AVX. With the AVX copy of the whole iteration
//! ([`crate::simd`]), the shifted interior point on the paper's saturating sequence went from
//! a median of 64.5 to 47.8 us (best of two interleaved runs of the `ocp_qp` bench each).

use alloc::vec;
use alloc::vec::Vec;

/// Rows per block: four `f64` lanes fill an AVX register.
pub(super) const LANES: usize = 4;

/// A block of [`LANES`] rows (made by [`lane_rows!`]).
pub(super) trait Block: Copy + Default {
    /// One row's fields.
    type Row: Copy + Default;
    /// Row `l` of the block.
    fn get(&self, l: usize) -> Self::Row;
    /// Overwrites row `l` of the block.
    fn put(&mut self, l: usize, r: &Self::Row);
}

/// Defines a row struct with the given fields (and docs) and its block struct, each field
/// an array over the lanes, with the [`Block`] impl between the two.
macro_rules! lane_rows {
    (
        $(#[$rm:meta])* $row:ident,
        $(#[$bm:meta])* $block:ident {
            $( $(#[$fm:meta])* $f:ident: $t:ty ),* $(,)?
        }
    ) => {
        $(#[$rm])*
        #[derive(Debug, Clone, Copy, Default)]
        struct $row {
            $( $(#[$fm])* $f: $t ),*
        }

        $(#[$bm])*
        #[derive(Debug, Clone, Copy, Default)]
        struct $block {
            $( $f: [$t; $crate::ipm::lanes::LANES] ),*
        }

        impl $crate::ipm::lanes::Block for $block {
            type Row = $row;
            #[inline(always)]
            fn get(&self, l: usize) -> $row {
                $row { $( $f: self.$f[l] ),* }
            }
            #[inline(always)]
            fn put(&mut self, l: usize, r: &$row) {
                $( self.$f[l] = r.$f; )*
            }
        }
    };
}
pub(super) use lane_rows;

/// Rows in blocks, with room for a fixed number of rows (sized once: nothing allocates
/// afterwards).
#[derive(Debug, Clone)]
pub(super) struct Blocks<B> {
    blocks: Vec<B>,
    len: usize,
}

impl<B: Block> Blocks<B> {
    /// Room for `cap` rows, none in use.
    pub fn new(cap: usize) -> Self {
        Self {
            blocks: vec![B::default(); cap.div_ceil(LANES)],
            len: 0,
        }
    }

    /// Rows in use.
    pub fn len(&self) -> usize {
        self.len
    }

    /// Rows there is room for.
    pub fn capacity(&self) -> usize {
        self.blocks.len() * LANES
    }

    /// Rows `0..len` in use (`len` at most the capacity).
    pub fn set_len(&mut self, len: usize) {
        debug_assert!(len <= self.capacity());
        self.len = len;
    }

    /// A copy of row `i`.
    #[inline(always)]
    pub fn get(&self, i: usize) -> B::Row {
        self.blocks[i / LANES].get(i % LANES)
    }

    /// Overwrites row `i` (within the capacity).
    #[inline(always)]
    pub fn put(&mut self, i: usize, r: &B::Row) {
        self.blocks[i / LANES].put(i % LANES, r);
    }

    /// Row `i`'s block and lane: its fields are `block.field[lane]`.
    #[inline(always)]
    pub fn at(&self, i: usize) -> (&B, usize) {
        (&self.blocks[i / LANES], i % LANES)
    }

    /// As [`at`](Self::at), to change the row's fields in place.
    #[inline(always)]
    pub fn at_mut(&mut self, i: usize) -> (&mut B, usize) {
        (&mut self.blocks[i / LANES], i % LANES)
    }

    /// Describes row `i` (at most `len`) through `f` on its block and lane: the fields `f`
    /// writes change, the others keep the row's iterate if it is in use (for the warm
    /// start), otherwise they start from a default row. In place, not on a copy of the row:
    /// setting up a QP describes every row, and copying each whole row in and out made that
    /// a sixth of a one-iteration solve.
    #[inline(always)]
    pub fn describe(&mut self, i: usize, f: impl FnOnce(&mut B, usize)) {
        let fresh = i >= self.len;
        let (b, l) = self.at_mut(i);
        if fresh {
            b.put(l, &B::Row::default());
        }
        f(b, l);
    }

    /// Copies of the rows in use, in order.
    pub fn rows(&self) -> impl Iterator<Item = B::Row> + '_ {
        (0..self.len).map(|i| self.get(i))
    }

    /// Changes the rows `range` one at a time through `f`.
    pub fn modify(&mut self, range: core::ops::Range<usize>, mut f: impl FnMut(&mut B::Row)) {
        for i in range {
            let mut r = self.get(i);
            f(&mut r);
            self.put(i, &r);
        }
    }

    /// Changes every row in use through `f`.
    pub fn modify_all(&mut self, f: impl FnMut(&mut B::Row)) {
        self.modify(0..self.len, f);
    }

    /// The full blocks in use, and the last block with its number of rows in use if it is
    /// not full (for [`lanes`](Self::lanes) and [`sweep!`]).
    #[inline(always)]
    pub fn split_full(&mut self) -> (&mut [B], Option<(&mut B, usize)>) {
        let (full, rem) = (self.len / LANES, self.len % LANES);
        let (head, tail) = self.blocks.split_at_mut(full);
        let last = tail.first_mut().filter(|_| rem > 0).map(|b| (b, rem));
        (head, last)
    }

    /// `f(block, lane)` on every row in use, in order, reading only: the fields `f` reads,
    /// not copies of whole rows as [`rows`](Self::rows) makes.
    #[inline(always)]
    pub fn each(&self, mut f: impl FnMut(&B, usize)) {
        for (i, b) in self.blocks[..self.len.div_ceil(LANES)].iter().enumerate() {
            for l in 0..LANES.min(self.len - i * LANES) {
                f(b, l);
            }
        }
    }

    /// `f(block, lane, width)` on every row in use, in order: one row at a time (`width` 1,
    /// as [`lanes`](Self::lanes)), or with `paired` one pair of rows `2i, 2i + 1` at a time
    /// (lanes `lane`, `lane + 1` of `block`, `width` 2; the number of rows in use must be
    /// even).
    /// The gathers and scatters of rows that come in pairs (the two sides of a bound, which
    /// share their entry of `y`) read and write that entry once per pair; each copy of `f`
    /// is compiled with its constant number of lanes.
    #[inline(always)]
    pub fn groups(&mut self, paired: bool, mut f: impl FnMut(&mut B, usize, usize)) {
        if !paired {
            self.lanes(|b, l| f(b, l, 1));
            return;
        }
        debug_assert!(self.len.is_multiple_of(2));
        let (head, last) = self.split_full();
        for b in head {
            for l in (0..LANES).step_by(2) {
                f(b, l, 2);
            }
        }
        if let Some((b, rem)) = last {
            for l in (0..rem).step_by(2) {
                f(b, l, 2);
            }
        }
    }

    /// `f(block, lane)` on every row in use, in order: the full blocks with a lane loop of
    /// constant length (which the compiler vectorises), then the rows of the last block.
    #[inline(always)]
    pub fn lanes(&mut self, mut f: impl FnMut(&mut B, usize)) {
        let (head, last) = self.split_full();
        for b in head {
            for l in 0..LANES {
                f(b, l);
            }
        }
        if let Some((b, rem)) = last {
            for l in 0..rem {
                f(b, l);
            }
        }
    }
}

/// `sweep!(blocks, |r, l| body)` runs `body` on a copy `r` (`&mut` row) of every row in use
/// of the [`Blocks`] `blocks`, `l` its lane, and writes the copies back: the row-struct code
/// of [`Blocks::modify`] in the lane loops of [`Blocks::lanes`]. A macro, not a method taking
/// a closure: the body must be compiled into the caller (in the AVX copy of
/// [`crate::simd`] too), and a large closure called from two loops is not always inlined.
macro_rules! sweep {
    ($blocks:expr, |$r:ident, $l:ident| $body:block) => {{
        let (head, last) = $blocks.split_full();
        for b in head {
            for $l in 0..$crate::ipm::lanes::LANES {
                let mut row = $crate::ipm::lanes::Block::get(b, $l);
                {
                    let $r = &mut row;
                    $body
                }
                $crate::ipm::lanes::Block::put(b, $l, &row);
            }
        }
        if let Some((b, rem)) = last {
            for $l in 0..rem {
                let mut row = $crate::ipm::lanes::Block::get(b, $l);
                {
                    let $r = &mut row;
                    $body
                }
                $crate::ipm::lanes::Block::put(b, $l, &row);
            }
        }
    }};
}
pub(super) use sweep;

#[cfg(test)]
mod tests {
    use super::*;

    lane_rows!(
        /// A test row.
        Row,
        /// Its block.
        RowBlock {
            /// A value.
            v: f64,
            /// An index.
            i: usize,
        }
    );

    #[test]
    fn lanes_visit_the_rows_in_use_in_order() {
        for len in [0, 1, 3, 4, 5, 8, 11] {
            let mut b: Blocks<RowBlock> = Blocks::new(12);
            assert_eq!(b.capacity(), 12);
            b.set_len(len);
            b.modify_all(|r| r.v = 1.0);
            let mut seen = Vec::new();
            sweep!(b, |r, l| {
                r.i = seen.len();
                seen.push(l);
            });
            assert_eq!(seen.len(), len);
            assert!(seen.iter().enumerate().all(|(k, &l)| l == k % LANES));
            assert!(b.rows().enumerate().all(|(k, r)| r.i == k && r.v == 1.0));
            let mut read = Vec::new();
            b.each(|blk, l| read.push(blk.i[l]));
            assert_eq!(read, (0..len).collect::<Vec<_>>());
            // Rows past `len` are untouched.
            assert!((len..12).all(|k| b.get(k).v == 0.0));
        }
    }
}
