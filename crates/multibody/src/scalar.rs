//! The scalar type the algorithms are generic over.
//!
//! Every algorithm in this crate is written once for a scalar `T: Scalar`. With `T = f64` it
//! simulates; with `T` a forward-mode dual number of [`num_dual`] (for example `DualSVec64<6>`)
//! the same code returns exact first derivatives, which is how the plant Jacobians of the MPC are
//! obtained (the paper's eq. 3-5) without finite differences.

use nalgebra::RealField;
use num_dual::DualNum;

/// A real scalar usable by the tree algorithms: `f64` or a first-order dual number over `f64`.
///
/// The bound combines nalgebra's [`RealField`] (matrix algebra, LU) with num-dual's [`DualNum`]
/// (so that nested dual numbers can be built on top of it, e.g. for constraint Hessians).
/// Both traits name their elementary functions alike (`sin`, `sqrt`, ...): call them through
/// the helpers of this module or with a fully qualified path.
pub trait Scalar: RealField + Copy + DualNum<Primitive = f64> {}

impl<T: RealField + Copy + DualNum<Primitive = f64>> Scalar for T {}

/// Converts an `f64` constant into the scalar type.
#[inline]
pub fn cst<T: Scalar>(v: f64) -> T {
    nalgebra::convert(v)
}

/// The real (value) part of a scalar, dropping any derivative parts.
#[inline]
pub fn re<T: Scalar>(v: T) -> f64 {
    num_dual::DualStruct::re(&v)
}

/// `true` if the value part is finite (neither NaN nor infinite).
#[inline]
pub fn is_finite<T: Scalar>(v: T) -> bool {
    re(v).is_finite()
}
