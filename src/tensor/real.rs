//! The scalar types the kernels run on: `f32` in the product, `f64` in gradient checks.
//!
//! Every kernel of `tensor` and every layer of `nn` is generic over [`Real`], so the
//! central-difference gradient checks exercise exactly the code the learner runs,
//! only in double precision.

use std::fmt::Debug;
use std::ops::{Add, AddAssign, Div, Mul, MulAssign, Neg, Sub, SubAssign};

/// A floating-point scalar (`f32` or `f64`).
pub trait Real:
    Copy
    + Send
    + Sync
    + Default
    + PartialOrd
    + Debug
    + 'static
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
    + AddAssign
    + SubAssign
    + MulAssign
{
    /// 0.
    const ZERO: Self;
    /// 1.
    const ONE: Self;
    /// Conversion from `f64` (rounding for `f32`).
    fn from_f64(x: f64) -> Self;
    /// Conversion from `f32` (exact).
    fn from_f32(x: f32) -> Self;
    /// Conversion to `f64` (exact).
    fn to_f64(self) -> f64;
    /// Conversion to `f32` (rounding for `f64`).
    fn to_f32(self) -> f32;
    /// eˣ.
    fn exp(self) -> Self;
    /// ln x.
    fn ln(self) -> Self;
    /// √x.
    fn sqrt(self) -> Self;
    /// |x|.
    fn abs(self) -> Self;
    /// The larger of the two (NaN-propagation is not relied upon).
    fn max(self, other: Self) -> Self;
    /// `self * a + b`, fused where the kernels are compiled with FMA.
    fn mul_add(self, a: Self, b: Self) -> Self;
    /// The fast tile kernel for this type on this CPU, if any (see `gemm`).
    fn fast_kernel() -> Option<super::gemm::TileKernel<Self>> {
        None
    }
}

macro_rules! impl_real {
    ($t:ty) => {
        fn from_f64(x: f64) -> Self {
            x as $t
        }
        fn from_f32(x: f32) -> Self {
            x as $t
        }
        fn to_f64(self) -> f64 {
            self as f64
        }
        fn to_f32(self) -> f32 {
            self as f32
        }
        fn exp(self) -> Self {
            <$t>::exp(self)
        }
        fn ln(self) -> Self {
            <$t>::ln(self)
        }
        fn sqrt(self) -> Self {
            <$t>::sqrt(self)
        }
        fn abs(self) -> Self {
            <$t>::abs(self)
        }
        fn max(self, other: Self) -> Self {
            if self >= other {
                self
            } else {
                other
            }
        }
        #[inline(always)]
        fn mul_add(self, a: Self, b: Self) -> Self {
            self * a + b
        }
    };
}

impl Real for f32 {
    const ZERO: Self = 0.0;
    const ONE: Self = 1.0;
    impl_real!(f32);
    fn fast_kernel() -> Option<super::gemm::TileKernel<Self>> {
        super::gemm::f32_fast_kernel()
    }
}

impl Real for f64 {
    const ZERO: Self = 0.0;
    const ONE: Self = 1.0;
    impl_real!(f64);
}
