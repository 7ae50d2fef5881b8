//! How long one matrix product of a given shape takes on one core when it runs alone, over
//! and over on the same operands: the time the roofline bound's products need on the code the
//! reproductions run, with their operands in the nearest caches and nothing else between
//! them. A section's products timed this way, against their roofline bound, say how far the
//! kernels themselves are from what the machine allows; what a section's CPU time has beyond
//! them and its counted element-wise work is the work the counts leave out.
//!
//! A trial repeats the product until at least [`MIN_TRIAL_S`] has passed; the time is the
//! best of the trials (load only ever slows a trial down). Each product runs the fused
//! kernel (`nn::kernels`, [`Accumulate::Fused`]) the networks use, from the values already in
//! its output, with its left operand as the section ran it: rows (a forward pass, an input
//! gradient) or given transposed (a weight gradient).

use crate::nn::aligned::Aligned;
use crate::nn::kernels::{Accumulate, Start, gemm_at_acc, gemm_from};
use std::time::Instant;

/// The shortest trial, in seconds: thousands of the smallest products, a few of the largest.
pub const MIN_TRIAL_S: f64 = 0.002;

/// Trials per shape; the best is kept.
pub const TRIALS: usize = 3;

/// The best of `trials` timings of one `m × k` by `k × n` f32 product (its left operand given
/// transposed, `k × m`, when `transposed`), in seconds per product, on this thread.
pub fn seconds_per_product(m: usize, k: usize, n: usize, transposed: bool, trials: usize) -> f64 {
    // Values of both signs well inside f32's range, so that no trial sees zeros or
    // subnormals, and sums that stay finite over any number of repetitions.
    let fill =
        |len: usize| -> Vec<f32> { (0..len).map(|i| ((i % 61) as f32 - 30.0) / 64.0).collect() };
    // The three operands share one buffer that starts a cache line, each starting at its own
    // place in a 4-KiB page (0, 1 and 2 KiB in), so that no load of one and store of another
    // share the low 12 bits of their addresses at the same index (which stalls the load on
    // many x86 cores): otherwise the time would depend on where the allocator put them.
    let page = 1024;
    let start = |end: usize, within: usize| end.div_ceil(page) * page + within;
    let b_at = start(m * k, page / 4);
    let c_at = start(b_at + k * n, page / 2);
    let mut buf = Aligned::filled(0.0f32, c_at + m * n);
    buf[..m * k].copy_from_slice(&fill(m * k));
    buf[b_at..b_at + k * n].copy_from_slice(&fill(k * n));
    let mut product = || {
        let (ab, c) = buf.split_at_mut(c_at);
        let (a, b) = (
            std::hint::black_box(&ab[..m * k]),
            std::hint::black_box(&ab[b_at..]),
        );
        let c = &mut c[..m * n];
        if transposed {
            gemm_at_acc(Accumulate::Fused, m, k, n, a, b, c);
        } else {
            gemm_from(Accumulate::Fused, Start::Current, m, k, n, a, b, c);
        }
        std::hint::black_box(c);
    };
    // The kernels count each product for the open charge; a charge of nobody's clears that
    // count after every trial, so the timed products never search a long list of shapes.
    crate::cost::charge(None, || {
        let mut reps = 1u64;
        loop {
            let start = Instant::now();
            (0..reps).for_each(|_| product());
            if start.elapsed().as_secs_f64() >= MIN_TRIAL_S {
                break;
            }
            reps *= 2;
        }
        (0..trials.max(1))
            .map(|_| {
                crate::cost::charge(None, || {
                    let start = Instant::now();
                    (0..reps).for_each(|_| product());
                    start.elapsed().as_secs_f64() / reps as f64
                })
            })
            .fold(f64::INFINITY, f64::min)
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Both layouts run and give a positive, finite time (no speed is asserted: the machine is
    /// shared), and a product with a hundred times the work does not take less time.
    #[test]
    fn both_layouts_have_a_time() {
        for transposed in [false, true] {
            let small = seconds_per_product(1, 8, 8, transposed, 1);
            let large = seconds_per_product(80, 80, 80, transposed, 1);
            assert!(small.is_finite() && small > 0.0, "{small}");
            assert!(large > small, "{large} <= {small}");
        }
    }
}
