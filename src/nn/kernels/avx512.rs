//! The f32 column tiles of [`super::gemm_sequential`] in 512-bit registers, for a CPU with
//! AVX-512F ([`super::register_tiles`]). With 32 registers of 16 floats a tile of several rows
//! holds 6 × 4 accumulators (a 64-wide layer's whole row), 4 registers of `b` and a broadcast;
//! narrower column groups take 6 × 2 and 6 × 1. On a core whose FMA pipes are 512 bits wide
//! that is twice the arithmetic of the AVX2 tiles per cycle: a Zen 5 EPYC (family 26 model 2)
//! ran 512-bit FMA chains at 231 GFLOP/s against 115 for 256-bit ones.

use std::arch::x86_64::{
    __m512, _mm512_fmadd_ps, _mm512_loadu_ps, _mm512_set1_ps, _mm512_setzero_ps, _mm512_storeu_ps,
};

/// One register of f32.
type Vector = __m512;

/// Floats per register.
const L: usize = 16;

/// A register of +0.
#[inline]
#[target_feature(enable = "avx512f")]
fn zero() -> Vector {
    _mm512_setzero_ps()
}

/// The `L` floats at `p`.
///
/// # Safety
/// `p..p + L` is readable.
#[inline]
#[target_feature(enable = "avx512f")]
unsafe fn load(p: *const f32) -> Vector {
    // SAFETY: the caller's.
    unsafe { _mm512_loadu_ps(p) }
}

/// Writes `x` to the `L` floats at `p`.
///
/// # Safety
/// `p..p + L` is writable.
#[inline]
#[target_feature(enable = "avx512f")]
unsafe fn store(p: *mut f32, x: Vector) {
    // SAFETY: the caller's.
    unsafe { _mm512_storeu_ps(p, x) }
}

/// The float at `p` in every lane.
///
/// # Safety
/// `p` is readable.
#[inline]
#[target_feature(enable = "avx512f")]
unsafe fn splat(p: *const f32) -> Vector {
    // SAFETY: the caller's.
    unsafe { _mm512_set1_ps(*p) }
}

/// `a·b + c` in every lane, rounded once.
#[inline]
#[target_feature(enable = "avx512f")]
fn fmadd(a: Vector, b: Vector, c: Vector) -> Vector {
    _mm512_fmadd_ps(a, b, c)
}

super::register_tiles::register_tiles!(feature: "avx512f", rows: 6, wide: 8, widths: [4, 2, 1]);
