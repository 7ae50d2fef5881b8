//! The most f32 arithmetic one core does per second, measured: the ceiling against which the
//! deep reproductions' matrix-product rates are read.
//!
//! Independent chains of 256-bit fused multiply-adds (`acc = acc·m + b`, 8 lanes, 2 FLOPs per
//! lane), enough of them to cover the instruction's latency on two FMA pipes, kept in
//! registers. This is the width the fused kernel is compiled for ([`super::kernels`], FMA3 +
//! AVX2), so a product can in principle reach it. The machine is shared with other jobs, so
//! the rate is the best of several short trials: load only ever slows a trial down.

use std::time::Instant;

/// Chains stepped per iteration: ten 8-lane accumulators cover a 4–5 cycle latency on two pipes.
const CHAINS: usize = 10;

/// FLOPs of one iteration: two fused steps (2 FLOPs each) on every lane of every chain.
pub const FLOPS_PER_ITERATION: u64 = CHAINS as u64 * 8 * 2 * 2;

/// The best rate of `trials` trials of `iters` iterations each, in FLOP/s, of 256-bit fused
/// multiply-add chains on this thread; `None` where the CPU lacks FMA3 and AVX (or is not
/// x86-64).
pub fn fma_flops_per_s(trials: usize, iters: u64) -> Option<f64> {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("fma") && std::arch::is_x86_feature_detected!("avx") {
        let flops = (iters * FLOPS_PER_ITERATION) as f64;
        let mut best = 0.0f64;
        for _ in 0..trials.max(1) {
            let t = Instant::now();
            // SAFETY: the CPU has the features `fma_chains` is compiled for.
            let out = unsafe { fma_chains(std::hint::black_box(iters), -1e-7, 1e-7) };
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
