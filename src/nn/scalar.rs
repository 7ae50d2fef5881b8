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
    /// Copies the 4 × 4 block whose rows start at `x[0]`, `x[stride_x]`, `x[2·stride_x]`,
    /// `x[3·stride_x]` into `out` transposed (rows at multiples of `stride_out`). A type may
    /// override it with register shuffles; it moves values only, so the bits are the same.
    ///
    /// # Panics
    /// If either slice is too short for its four rows.
    #[inline(always)]
    fn transpose_4x4(x: &[Self], stride_x: usize, out: &mut [Self], stride_out: usize) {
        for j in 0..4 {
            for i in 0..4 {
                out[j * stride_out + i] = x[i * stride_x + j];
            }
        }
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
    #[cfg(target_arch = "x86_64")]
    #[inline(always)]
    fn transpose_4x4(x: &[Self], stride_x: usize, out: &mut [Self], stride_out: usize) {
        use std::arch::x86_64::{
            _mm_loadu_ps, _mm_movehl_ps, _mm_movelh_ps, _mm_storeu_ps, _mm_unpackhi_ps,
            _mm_unpacklo_ps,
        };
        let (rx, ro) = (&x[..3 * stride_x + 4], &mut out[..3 * stride_out + 4]);
        // SAFETY: SSE is part of x86-64; every load and store reads or writes four floats
        // inside the slices just bounds-checked.
        unsafe {
            let px = rx.as_ptr();
            let r0 = _mm_loadu_ps(px);
            let r1 = _mm_loadu_ps(px.add(stride_x));
            let r2 = _mm_loadu_ps(px.add(2 * stride_x));
            let r3 = _mm_loadu_ps(px.add(3 * stride_x));
            // (a0 b0 a1 b1), (c0 d0 c1 d1), (a2 b2 a3 b3), (c2 d2 c3 d3) ...
            let t0 = _mm_unpacklo_ps(r0, r1);
            let t1 = _mm_unpacklo_ps(r2, r3);
            let t2 = _mm_unpackhi_ps(r0, r1);
            let t3 = _mm_unpackhi_ps(r2, r3);
            // ... then their low and high halves paired: the four columns.
            let po = ro.as_mut_ptr();
            _mm_storeu_ps(po, _mm_movelh_ps(t0, t1));
            _mm_storeu_ps(po.add(stride_out), _mm_movehl_ps(t1, t0));
            _mm_storeu_ps(po.add(2 * stride_out), _mm_movelh_ps(t2, t3));
            _mm_storeu_ps(po.add(3 * stride_out), _mm_movehl_ps(t3, t2));
        }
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
