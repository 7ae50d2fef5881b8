//! The element type of a network: `f32` for training, `f64` for gradient checks.

use std::fmt::Debug;
use std::ops::{Add, AddAssign, Div, Mul, Neg, Sub};

/// A floating-point element type of the network core (`f32` or `f64`).
///
/// Only what the layers and losses need; every transcendental goes through [`crate::math`].
pub trait Scalar:
    Copy
    + Debug
    + Default
    + PartialOrd
    + Send
    + Sync
    + 'static
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
    + AddAssign
{
    /// 0.
    const ZERO: Self;
    /// 1.
    const ONE: Self;
    /// The nearest value of this type to `x` (round to nearest).
    fn from_f64(x: f64) -> Self;
    /// Exact widening to f64.
    fn to_f64(self) -> f64;
    /// Hyperbolic tangent through [`crate::math`].
    fn tanh(self) -> Self;
    /// [`Scalar::tanh`] of every element of `xs`, in place, with the same bits per element
    /// (a type may override it with a faster loop).
    fn tanh_in_place(xs: &mut [Self]) {
        xs.iter_mut().for_each(|v| *v = v.tanh());
    }
    /// Correctly rounded square root.
    fn sqrt(self) -> Self;
    /// `self · a + b` with one rounding (IEEE 754 fused multiply-add).
    fn mul_add(self, a: Self, b: Self) -> Self;
    /// Whether the value is neither NaN nor infinite.
    fn is_finite(self) -> bool;
}

impl Scalar for f32 {
    const ZERO: Self = 0.0;
    const ONE: Self = 1.0;
    #[inline]
    fn from_f64(x: f64) -> Self {
        x as f32
    }
    #[inline]
    fn to_f64(self) -> f64 {
        f64::from(self)
    }
    #[inline]
    fn tanh(self) -> Self {
        // The branch-free float32 tanh: libm's took most of the time of tanh networks.
        crate::math::tanhf_vec(self)
    }
    #[inline]
    fn tanh_in_place(xs: &mut [Self]) {
        crate::math::tanhf_in_place(xs)
    }
    #[inline]
    fn sqrt(self) -> Self {
        f32::sqrt(self)
    }
    #[inline(always)]
    fn mul_add(self, a: Self, b: Self) -> Self {
        f32::mul_add(self, a, b)
    }
    #[inline]
    fn is_finite(self) -> bool {
        f32::is_finite(self)
    }
}

impl Scalar for f64 {
    const ZERO: Self = 0.0;
    const ONE: Self = 1.0;
    #[inline]
    fn from_f64(x: f64) -> Self {
        x
    }
    #[inline]
    fn to_f64(self) -> f64 {
        self
    }
    #[inline]
    fn tanh(self) -> Self {
        crate::math::tanh(self)
    }
    #[inline]
    fn sqrt(self) -> Self {
        f64::sqrt(self)
    }
    #[inline(always)]
    fn mul_add(self, a: Self, b: Self) -> Self {
        f64::mul_add(self, a, b)
    }
    #[inline]
    fn is_finite(self) -> bool {
        f64::is_finite(self)
    }
}
