//! Working memory sized once and touched at setup, so that no solve takes a page fault.
//!
//! `vec![0.0; n]` asks the allocator for zeroed memory, which for large blocks is fresh pages
//! the operating system maps only when first written: the first solve after `new` would pay a
//! page fault per 4 KiB it touches (on the paper's QP the active-set solver's Gram matrix and
//! factor are 320 KiB each: the first solve of a process, on the saturating sequence's first
//! QP, took 250-330 us against 150-220 us touched, on this project's test machine). A real-time
//! controller touches its memory at setup instead (as it locks it); these buffers are written
//! element by element through an opaque value, so the writes cannot be folded into the
//! allocation.

use alloc::vec::Vec;

/// `n` zeros, every one written (the pages are resident when this returns).
pub(crate) fn zeros(n: usize) -> Vec<f64> {
    let mut v = Vec::with_capacity(n);
    let zero = core::hint::black_box(0.0);
    v.resize(n, zero);
    v
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn zeros_are_zeros_of_the_asked_length() {
        for n in [0, 1, 7, 70_000] {
            let v = zeros(n);
            assert_eq!(v.len(), n);
            assert!(v.iter().all(|&x| x == 0.0));
        }
    }
}
