//! The most f32 arithmetic one core does per second, measured: the ceiling against which the
//! deep reproductions' matrix-product rates are read.
//!
//! Independent chains of fused multiply-adds (`acc = acc·m + b`, 2 FLOPs per lane), enough of
//! them to cover the instruction's latency on two FMA pipes, kept in registers, at the width
//! of the fused kernel's f32 column tiles on this CPU ([`super::kernels`]): 512-bit registers
//! (16 lanes) where it has AVX-512F, 256-bit ones (8 lanes) where it has FMA3 and AVX, so a
//! product can in principle reach it. The machine is shared with other jobs, so
//! the rate is the best of several short trials: load only ever slows a trial down.

use std::time::Instant;

/// Chains stepped per iteration: ten accumulators cover a 4–5 cycle latency on two pipes.
const CHAINS: usize = 10;

/// FLOPs of one iteration of 256-bit chains: two fused steps (2 FLOPs each) on every one of
/// the 8 lanes of every chain (twice that with 512-bit chains).
pub const FLOPS_PER_ITERATION: u64 = CHAINS as u64 * 8 * 2 * 2;

/// Whether this CPU's chains (and the kernel's column tiles) are 512 bits wide.
#[cfg(target_arch = "x86_64")]
fn wide() -> bool {
    std::arch::is_x86_feature_detected!("avx512f")
}

/// The width of [`fma_flops_per_s`]'s chains on this CPU, in bits: 512 where it has AVX-512F,
/// 256 otherwise.
pub fn vector_bits() -> u32 {
    #[cfg(target_arch = "x86_64")]
    if wide() {
        return 512;
    }
    256
}

/// The best rate of `trials` trials of `iters` iterations each, in FLOP/s, of fused
/// multiply-add chains at the width of the kernel's column tiles on this thread; `None` where
/// the CPU lacks FMA3 and AVX (or is not x86-64).
pub fn fma_flops_per_s(trials: usize, iters: u64) -> Option<f64> {
    #[cfg(target_arch = "x86_64")]
    return best_rate(trials, iters, wide());
    #[cfg(not(target_arch = "x86_64"))]
    {
        let _ = (trials, iters);
        None
    }
}

/// [`fma_flops_per_s`] of 256-bit chains whatever the CPU has (criterion's `f32_peak_fma256`).
pub fn fma256_flops_per_s(trials: usize, iters: u64) -> Option<f64> {
    #[cfg(target_arch = "x86_64")]
    return best_rate(trials, iters, false);
    #[cfg(not(target_arch = "x86_64"))]
    {
        let _ = (trials, iters);
        None
    }
}

/// The best rate of `trials` trials of 512-bit (`wide`) or 256-bit chains; `None` where the
/// CPU lacks FMA3 and AVX.
#[cfg(target_arch = "x86_64")]
fn best_rate(trials: usize, iters: u64, wide: bool) -> Option<f64> {
    if std::arch::is_x86_feature_detected!("fma") && std::arch::is_x86_feature_detected!("avx") {
        let per = if wide { 2 } else { 1 } * FLOPS_PER_ITERATION;
        let flops = (iters * per) as f64;
        let mut best = 0.0f64;
        for _ in 0..trials.max(1) {
            let t = Instant::now();
            let iters = std::hint::black_box(iters);
            // SAFETY: the CPU has the features the chains are compiled for.
            let out = unsafe {
                if wide {
                    fma_chains_512(iters, -1e-7, 1e-7)
                } else {
                    fma_chains(iters, -1e-7, 1e-7)
                }
            };
            let s = t.elapsed().as_secs_f64();
            std::hint::black_box(out);
            best = best.max(flops / s);
        }
        return Some(best);
    }
    let _ = (trials, iters);
    None
}

/// `iters` iterations of two fused steps on each of [`CHAINS`] 8-lane accumulators; returns
/// their sum so that nothing is optimised away.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx,fma")]
unsafe fn fma_chains(iters: u64, m: f32, b: f32) -> f32 {
    use std::arch::x86_64::*;
    let (m, b) = (_mm256_set1_ps(m), _mm256_set1_ps(b));
    let mut acc = [_mm256_set1_ps(1.0); CHAINS];
    for _ in 0..iters {
        for a in &mut acc {
            *a = _mm256_fmadd_ps(*a, m, b);
            *a = _mm256_fmadd_ps(*a, m, b);
        }
    }
    let s = acc
        .iter()
        .fold(_mm256_setzero_ps(), |s, a| _mm256_add_ps(s, *a));
    let mut out = [0.0f32; 8];
    // SAFETY: `out` holds eight f32.
    unsafe { _mm256_storeu_ps(out.as_mut_ptr(), s) };
    out.iter().sum()
}

/// [`fma_chains`] in 512-bit registers (16 lanes).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
unsafe fn fma_chains_512(iters: u64, m: f32, b: f32) -> f32 {
    use std::arch::x86_64::*;
    let (m, b) = (_mm512_set1_ps(m), _mm512_set1_ps(b));
    let mut acc = [_mm512_set1_ps(1.0); CHAINS];
    for _ in 0..iters {
        for a in &mut acc {
            *a = _mm512_fmadd_ps(*a, m, b);
            *a = _mm512_fmadd_ps(*a, m, b);
        }
    }
    let s = acc
        .iter()
        .fold(_mm512_setzero_ps(), |s, a| _mm512_add_ps(s, *a));
    _mm512_reduce_add_ps(s)
}

#[cfg(test)]
mod tests {
    #[test]
    fn the_peak_is_a_positive_rate_where_the_cpu_has_fma() {
        #[cfg(target_arch = "x86_64")]
        let has = std::arch::is_x86_feature_detected!("fma")
            && std::arch::is_x86_feature_detected!("avx");
        #[cfg(not(target_arch = "x86_64"))]
        let has = false;
        let r = super::fma_flops_per_s(2, 10_000);
        assert_eq!(r.is_some(), has);
        // Any x86-64 core with FMA does well above 1 GFLOP/s of it.
        assert!(r.is_none_or(|r| r > 1e9), "{r:?}");
    }
}
