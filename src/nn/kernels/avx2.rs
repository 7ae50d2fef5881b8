//! The f32 column tiles of [`super::gemm_sequential`] in 256-bit registers, for a CPU with
//! AVX2 and FMA3 ([`super::register_tiles`]): a tile of several rows holds 6 × 2 accumulators,
//! which with 2 registers of `b` and one broadcast fill the 16 AVX registers.

use std::arch::x86_64::{
    __m256, _mm256_broadcast_ss, _mm256_fmadd_ps, _mm256_loadu_ps, _mm256_setzero_ps,
    _mm256_storeu_ps,
};

/// One register of f32.
type Vector = __m256;

/// Floats per register.
const L: usize = 8;

/// A register of +0.
#[inline]
#[target_feature(enable = "avx2,fma")]
fn zero() -> Vector {
    _mm256_setzero_ps()
}

/// The `L` floats at `p`.
///
/// # Safety
/// `p..p + L` is readable.
#[inline]
#[target_feature(enable = "avx2,fma")]
unsafe fn load(p: *const f32) -> Vector {
    // SAFETY: the caller's.
    unsafe { _mm256_loadu_ps(p) }
}

/// Writes `x` to the `L` floats at `p`.
///
/// # Safety
/// `p..p + L` is writable.
#[inline]
#[target_feature(enable = "avx2,fma")]
unsafe fn store(p: *mut f32, x: Vector) {
    // SAFETY: the caller's.
    unsafe { _mm256_storeu_ps(p, x) }
}

/// The float at `p` in every lane.
///
/// # Safety
/// `p` is readable.
#[inline]
#[target_feature(enable = "avx2,fma")]
unsafe fn splat(p: *const f32) -> Vector {
    // SAFETY: the caller's.
    unsafe { _mm256_broadcast_ss(&*p) }
}

/// `a·b + c` in every lane, rounded once.
#[inline]
#[target_feature(enable = "avx2,fma")]
fn fmadd(a: Vector, b: Vector, c: Vector) -> Vector {
    _mm256_fmadd_ps(a, b, c)
}

super::register_tiles::register_tiles!(feature: "avx2,fma", rows: 6, wide: 8, widths: [2]);
