//! How fast one core reads f32 from an array of a given size: the read bandwidth of whichever
//! cache level (or main memory) holds the array, against which the roofline bound sets a
//! product's operand bytes ([`crate::pages::perf::roofline`]).
//!
//! The probe sums the array with [`LANES`] independent f32 accumulators, so that no add waits
//! on the one before it: with one accumulator the sum would be bound by the add's latency
//! (3–4 cycles per element), not by the loads. The sum of every batch of passes is checked
//! against the exact sum of the array's contents times the batch, which the compiler cannot
//! know (the array is behind `black_box` on every pass), so no pass can be dropped, hoisted
//! out of the loop or fused with the next. A trial repeats passes until at least [`MIN_TRIAL_S`] has passed (a pass of
//! a 16-KiB array takes well under a microsecond, far below what one clock reading resolves
//! against its own cost), and the rate is the best of [`TRIALS`] trials: load on a shared
//! machine only ever slows a trial down.

use super::aligned::Aligned;
use crate::{Error, Result};
use std::time::Instant;

/// Independent f32 accumulators of the sum: eight 8-lane registers (or four 16-lane ones with
/// AVX-512F), enough to cover an add's latency at two loads per cycle.
pub const LANES: usize = 64;

/// The shortest trial, in seconds: 50 ms is thousands of passes of a cache-sized array and at
/// least one pass of a memory-sized one at any bandwidth above 5 GB/s, and short enough that
/// [`TRIALS`] trials of every level take a few seconds.
pub const MIN_TRIAL_S: f64 = 0.05;

/// Trials per array; the best is kept. Twenty, a second per level: on the Zen 3 machines of
/// this kind the same probe read L1 at anywhere from 93 to 198 GB/s from one run to the next,
/// slow spells lasting a quarter of a second or more, which five trials (a quarter second) could
/// sit wholly inside; the best over a second is far likelier to be the core's own rate.
pub const TRIALS: usize = 20;

/// Bytes read between two readings of the clock: passes are timed in batches of at least
/// this many bytes, so that reading the clock costs nothing measurable beside them.
const BYTES_PER_CHECK: usize = 4 << 20;

/// The probe's contents: element `i` is `i mod 3`, so that a pass that skipped or repeated
/// part of the array would sum to something else. The first element starts a cache line, as a
/// network's weights do ([`Aligned`]): from the 16-byte offset a `Vec` may get, every other
/// 32-byte load spans two lines, and on a Zen 3 core (family 25 model 1) a 16-KiB array read
/// 96 GB/s from that offset against 130 GB/s from a 32- or 64-byte boundary, no faster than
/// the core's L2 (89 GB/s), so the probe refused its own rates.
pub fn pattern(len: usize) -> Aligned<f32> {
    let mut xs = Aligned::filled(0.0f32, len);
    for (i, x) in xs.iter_mut().enumerate() {
        *x = (i % 3) as f32;
    }
    xs
}

/// The exact sum of [`pattern`]`(len)`.
pub fn pattern_sum(len: usize) -> f64 {
    let (whole, rest) = (len / 3, len % 3);
    // Each whole period 0, 1, 2 adds 3; a trailing 0 (and 1) adds 0 (or 1).
    (3 * whole + usize::from(rest == 2)) as f64
}

/// The most passes over a [`pattern`] of `len` elements that [`sum_passes`] sums exactly:
/// every accumulator's partial sum (at most 2 per element it adds) stays below 2^24.
pub fn max_exact_passes(len: usize) -> u64 {
    let per_pass = 2 * (len / LANES + 1) as u64;
    ((1u64 << 24) - 1) / per_pass
}

/// The sum of `passes` passes over `xs`, each pass adding every element into one of
/// [`LANES`] accumulators, reduced once at the end in f64 (a reduction per pass would cost as
/// much as a pass over an L1-sized array). Exact for arrays of small integers while every
/// accumulator stays below 2^24 ([`max_exact_passes`] for a [`pattern`]).
pub fn sum_passes(xs: &[f32], passes: u64) -> f64 {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx512f") {
        // SAFETY: the CPU has the feature `sum_avx512` is compiled for.
        return unsafe { sum_avx512(xs, passes) };
    }
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx") {
        // SAFETY: the CPU has the feature `sum_avx` is compiled for.
        return unsafe { sum_avx(xs, passes) };
    }
    sum_body(xs, passes)
}

/// One pass: [`sum_passes`]`(xs, 1)`.
pub fn sum(xs: &[f32]) -> f64 {
    sum_passes(xs, 1)
}

/// [`sum_body`] with each block of eight accumulators held in its own 256-bit register.
/// Compiling `sum_body` for AVX is not enough: the optimiser keeps its 64-float array in
/// memory, and every add then waits on the store of the one before it, which bounds the
/// probe by store forwarding (about 48 GB/s at every level on the EPYC) instead of by the
/// loads. Eight named registers leave nothing on the stack.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx")]
unsafe fn sum_avx(xs: &[f32], passes: u64) -> f64 {
    use std::arch::x86_64::{
        __m256, _mm256_add_ps, _mm256_loadu_ps, _mm256_setzero_ps, _mm256_storeu_ps,
    };
    let z: __m256 = _mm256_setzero_ps();
    let (mut a0, mut a1, mut a2, mut a3) = (z, z, z, z);
    let (mut a4, mut a5, mut a6, mut a7) = (z, z, z, z);
    let mut tail = 0.0f64;
    for _ in 0..passes {
        // Opaque on every pass: the compiler may not reuse one pass's loads for the next.
        let xs = std::hint::black_box(xs);
        let chunks = xs.chunks_exact(LANES);
        tail += chunks
            .remainder()
            .iter()
            .map(|x| f64::from(*x))
            .sum::<f64>();
        for c in chunks {
            let p = c.as_ptr();
            // SAFETY: `c` holds LANES = 64 f32, so the eight unaligned 8-float loads at
            // offsets 0, 8, …, 56 stay inside it.
            unsafe {
                a0 = _mm256_add_ps(a0, _mm256_loadu_ps(p));
                a1 = _mm256_add_ps(a1, _mm256_loadu_ps(p.add(8)));
                a2 = _mm256_add_ps(a2, _mm256_loadu_ps(p.add(16)));
                a3 = _mm256_add_ps(a3, _mm256_loadu_ps(p.add(24)));
                a4 = _mm256_add_ps(a4, _mm256_loadu_ps(p.add(32)));
                a5 = _mm256_add_ps(a5, _mm256_loadu_ps(p.add(40)));
                a6 = _mm256_add_ps(a6, _mm256_loadu_ps(p.add(48)));
                a7 = _mm256_add_ps(a7, _mm256_loadu_ps(p.add(56)));
            }
        }
    }
    let mut acc = [0.0f32; LANES];
    for (k, r) in [a0, a1, a2, a3, a4, a5, a6, a7].iter().enumerate() {
        // SAFETY: each register fills exactly its own 8 floats of `acc`.
        unsafe { _mm256_storeu_ps(acc.as_mut_ptr().add(8 * k), *r) };
    }
    acc.iter().map(|a| f64::from(*a)).sum::<f64>() + tail
}

/// [`sum_body`] with each block of sixteen accumulators held in its own 512-bit register:
/// the loads as wide as the matrix kernels' on a CPU with AVX-512F ([`crate::nn::kernels`]).
/// With 256-bit loads a core that loads two 512-bit vectors per cycle reads its L1 at half its
/// rate, no faster than its L2 can refill it (a Zen 5 core, family 26 model 2, read 198 GB/s
/// from L1 and 190 GB/s from L2 that way), so the probe would not see the level the kernels
/// read from.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
unsafe fn sum_avx512(xs: &[f32], passes: u64) -> f64 {
    use std::arch::x86_64::{
        __m512, _mm512_add_ps, _mm512_loadu_ps, _mm512_setzero_ps, _mm512_storeu_ps,
    };
    let z: __m512 = _mm512_setzero_ps();
    let (mut a0, mut a1, mut a2, mut a3) = (z, z, z, z);
    let mut tail = 0.0f64;
    for _ in 0..passes {
        // Opaque on every pass: the compiler may not reuse one pass's loads for the next.
        let xs = std::hint::black_box(xs);
        let chunks = xs.chunks_exact(LANES);
        tail += chunks
            .remainder()
            .iter()
            .map(|x| f64::from(*x))
            .sum::<f64>();
        for c in chunks {
            let p = c.as_ptr();
            // SAFETY: `c` holds LANES = 64 f32, so the four unaligned 16-float loads at
            // offsets 0, 16, 32 and 48 stay inside it.
            unsafe {
                a0 = _mm512_add_ps(a0, _mm512_loadu_ps(p));
                a1 = _mm512_add_ps(a1, _mm512_loadu_ps(p.add(16)));
                a2 = _mm512_add_ps(a2, _mm512_loadu_ps(p.add(32)));
                a3 = _mm512_add_ps(a3, _mm512_loadu_ps(p.add(48)));
            }
        }
    }
    let mut acc = [0.0f32; LANES];
    for (k, r) in [a0, a1, a2, a3].iter().enumerate() {
        // SAFETY: each register fills exactly its own 16 floats of `acc`.
        unsafe { _mm512_storeu_ps(acc.as_mut_ptr().add(16 * k), *r) };
    }
    acc.iter().map(|a| f64::from(*a)).sum::<f64>() + tail
}

#[inline(always)]
fn sum_body(xs: &[f32], passes: u64) -> f64 {
    let mut acc = [0.0f32; LANES];
    let mut tail = 0.0f64;
    for _ in 0..passes {
        // Opaque on every pass: the compiler may not reuse one pass's loads for the next.
        let xs = std::hint::black_box(xs);
        let chunks = xs.chunks_exact(LANES);
        tail += chunks
            .remainder()
            .iter()
            .map(|x| f64::from(*x))
            .sum::<f64>();
        for c in chunks {
            // Lane by lane, so each accumulator adds its own elements and nothing
            // reassociates.
            for (a, x) in acc.iter_mut().zip(c) {
                *a += *x;
            }
        }
    }
    acc.iter().map(|a| f64::from(*a)).sum::<f64>() + tail
}

/// Bytes per second of `passes` passes over `bytes` bytes in `seconds`.
pub fn bytes_per_s(bytes: f64, passes: u64, seconds: f64) -> f64 {
    bytes * passes as f64 / seconds
}

/// The best read rate, in bytes per second, of [`TRIALS`] trials of at least [`MIN_TRIAL_S`]
/// each, summing an array of `elements` f32 on this thread. An error if a pass's sum is not
/// the array's (which would mean the probe did not read what it times).
pub fn read_bytes_per_s(elements: usize) -> Result<f64> {
    let xs = pattern(elements.max(1));
    let want = pattern_sum(xs.len());
    let bytes = (xs.len() * std::mem::size_of::<f32>()) as f64;
    let per_check = ((BYTES_PER_CHECK / (xs.len() * 4)).max(1) as u64)
        .min(max_exact_passes(xs.len()))
        .max(1);
    let batch = |passes: u64| {
        let s = sum_passes(&xs, passes);
        let want = want * passes as f64;
        if s == want {
            Ok(())
        } else {
            Err(Error::format(
                "the bandwidth probe",
                format!(
                    "{passes} passes over {} f32 summed to {s}, not {want}",
                    xs.len()
                ),
            ))
        }
    };
    // One untimed pass brings the array into the level it fits in.
    batch(1)?;
    let mut best = 0.0f64;
    for _ in 0..TRIALS {
        let t = Instant::now();
        let mut passes = 0u64;
        let secs = loop {
            batch(per_check)?;
            passes += per_check;
            let s = t.elapsed().as_secs_f64();
            if s >= MIN_TRIAL_S {
                break s;
            }
        };
        best = best.max(bytes_per_s(bytes, passes, secs));
    }
    Ok(best)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The sum is exact for every length, whole chunks of [`LANES`] or not, and the pattern's
    /// closed form agrees with it; a changed element changes it.
    #[test]
    fn the_sum_reads_every_element_once() {
        for len in [0, 1, 2, 3, 63, 64, 65, 127, 1000, 4096, 100_003] {
            let xs = pattern(len);
            let direct: f64 = xs.iter().map(|x| f64::from(*x)).sum();
            assert_eq!(pattern_sum(len), direct, "{len}");
            assert_eq!(sum(&xs), direct, "{len}");
            assert_eq!(sum_body(&xs, 1), direct, "{len}");
            assert_eq!(sum_passes(&xs, 3), 3.0 * direct, "{len}");
        }
        // At the most passes the probe takes, an L1-sized pattern still sums exactly.
        let xs = pattern(4096);
        let n = max_exact_passes(xs.len());
        assert!(n >= 256, "{n}");
        assert_eq!(sum_passes(&xs, n), n as f64 * pattern_sum(4096));
        let mut xs = pattern(1000);
        xs[999] += 1.0;
        assert_eq!(sum(&xs), pattern_sum(1000) + 1.0);
    }

    /// The register paths (256- and 512-bit) add each element into the same lane as the
    /// generic body, so all give the same sum, bit for bit, on arrays whose sums are not exact in f32 as well.
    #[cfg(target_arch = "x86_64")]
    #[test]
    fn the_avx_path_sums_as_the_generic_body_does() {
        if !std::arch::is_x86_feature_detected!("avx") {
            return;
        }
        for len in [0, 5, 64, 65, 640, 1000, 4097] {
            let xs: Vec<f32> = (0..len).map(|i| 0.1 + (i % 7) as f32 * 1.37).collect();
            for passes in [1, 2, 7] {
                // SAFETY: the CPU has AVX (checked above).
                let avx = unsafe { sum_avx(&xs, passes) };
                assert_eq!(
                    avx.to_bits(),
                    sum_body(&xs, passes).to_bits(),
                    "{len} {passes}"
                );
                if std::arch::is_x86_feature_detected!("avx512f") {
                    // SAFETY: the CPU has AVX-512F (checked here).
                    let wide = unsafe { sum_avx512(&xs, passes) };
                    assert_eq!(wide.to_bits(), avx.to_bits(), "{len} {passes}");
                }
            }
        }
    }

    /// Every pattern starts a cache line, whatever its length, so no 32-byte load of the
    /// register path spans two lines.
    #[test]
    fn the_pattern_starts_a_cache_line() {
        for len in [1, 3, 64, 4096, 100_003] {
            assert_eq!(pattern(len).as_ptr() as usize % 64, 0, "{len}");
        }
    }

    /// 10 passes over 1 MiB in 1 ms is 10.49 GB/s.
    #[test]
    fn bytes_and_seconds_give_the_rate() {
        let r = bytes_per_s(1_048_576.0, 10, 1e-3);
        assert!((r - 1.048_576e10).abs() < 1.0, "{r}");
    }
}
