//! The vector width of the hot kernels, chosen at run time: a [`Kernel`] is compiled twice,
//! as built (SSE2 on x86-64: two lanes) and with AVX enabled (four lanes), and
//! [`Isa::run`] takes the AVX copy where the CPU has AVX (checked once, when a solver is
//! built). The kernels are plain arithmetic on arrays of the stage sizes that the compiler
//! vectorises either way (see `add_columns`), so one source serves both.
//!
//! Why by hand: a binary built for the baseline x86-64 runs everywhere but leaves half of an
//! AVX register unused, and one built with `-C target-cpu` fails on older CPUs. The two
//! copies give a portable binary the wider registers (on the paper's QPs: 18-22 % fewer
//! instructions per active-set solve; a crate such as `multiversion` generates such copies
//! with a macro per function, where one generic trampoline over [`Kernel`] serves every kernel
//! here and keeps the `unsafe` in one place). AVX only, without FMA: every operation and its
//! order stay those of the baseline copy, so both give bit-identical results (a test checks
//! it); fused multiply-adds measured only 1-3 % faster and would make the copies differ.
//! The one `unsafe` call of the crate (whose lints deny `unsafe` elsewhere) is the entry into
//! the AVX copy, guarded by the run-time check; without `std` (no run-time detection) or off x86-64 the baseline copy always runs.

/// A computation to run with the vector width [`Isa`] picks. Implementors mark `run`
/// `#[inline(always)]`, and the functions it calls too, so that the whole computation is
/// compiled into each copy.
pub(crate) trait Kernel {
    /// What the computation returns.
    type Out;
    /// Runs it.
    fn run(self) -> Self::Out;
}

/// Which copy of the kernels runs: AVX where the CPU has it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct Isa {
    avx: bool,
}

impl Isa {
    /// The widest copy this CPU runs (AVX is detected on x86-64 with `std`; otherwise the
    /// baseline).
    pub fn detect() -> Self {
        #[cfg(all(feature = "std", target_arch = "x86_64"))]
        let avx = std::is_x86_feature_detected!("avx");
        #[cfg(not(all(feature = "std", target_arch = "x86_64")))]
        let avx = false;
        Self { avx }
    }

    /// The baseline copy (as built), whatever the CPU.
    #[cfg(test)]
    pub fn baseline() -> Self {
        Self { avx: false }
    }

    /// Says so on stderr when this CPU runs only the baseline copy (for the tests comparing
    /// the copies: they then compare the baseline copy with itself).
    #[cfg(test)]
    pub fn note_if_baseline_only() {
        if !Self::detect().avx {
            std::eprintln!("no AVX on this CPU: both solvers ran the baseline copy");
        }
    }

    /// Runs `k`, in its AVX copy if this `Isa` says so.
    #[inline(always)]
    pub fn run<K: Kernel>(self, k: K) -> K::Out {
        #[cfg(all(feature = "std", target_arch = "x86_64"))]
        if self.avx {
            #[allow(unsafe_code)]
            // SAFETY: `avx` is true only when `is_x86_feature_detected!("avx")` found AVX
            // on this CPU (`detect`), the one requirement of calling an
            // `#[target_feature(enable = "avx")]` function.
            return unsafe { run_avx(k) };
        }
        k.run()
    }
}

/// `k` compiled with AVX enabled (its `#[inline(always)]` body is compiled into this copy).
#[cfg(all(feature = "std", target_arch = "x86_64"))]
#[target_feature(enable = "avx")]
fn run_avx<K: Kernel>(k: K) -> K::Out {
    k.run()
}
