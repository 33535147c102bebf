//! Stage sizes known at compile time where it pays: the solvers' per-stage kernels are generic
//! over `const NX, NU` and dispatched once per solve, with the wrist models' `nx = 4, nu = 2`
//! as constants (loops unrolled, bounds checks gone) and `0, 0` meaning "read at run time" for
//! every other size, from one source.

/// Stage sizes: compile-time constants when `NX, NU > 0`, otherwise read at run time.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Sz<const NX: usize, const NU: usize> {
    nx: usize,
    nu: usize,
}

impl<const NX: usize, const NU: usize> Sz<NX, NU> {
    /// Sizes `nx`, `nu` (which must equal `NX`, `NU` where those are non-zero).
    pub fn new(nx: usize, nu: usize) -> Self {
        debug_assert!((NX == 0 || NX == nx) && (NU == 0 || NU == nu));
        Self { nx, nu }
    }
    /// States per stage.
    #[inline(always)]
    pub fn nx(self) -> usize {
        if NX > 0 {
            NX
        } else {
            self.nx
        }
    }
    /// Inputs per (non-terminal) stage.
    #[inline(always)]
    pub fn nu(self) -> usize {
        if NU > 0 {
            NU
        } else {
            self.nu
        }
    }
    /// `(nx, nu)`.
    #[inline(always)]
    pub fn dims(self) -> (usize, usize) {
        (self.nx(), self.nu())
    }
    /// Length `nu + nx` of a stage's block `[u; x]`.
    #[inline(always)]
    pub fn ny(self) -> usize {
        self.nx() + self.nu()
    }
}
