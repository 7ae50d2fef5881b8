//! Products with [`MAX_N`] output column (a value head, a one-dimensional mean), summed in
//! [`LANES`] interleaved partial sums along `k`.
//!
//! Summed one term after another, each output of such a product is one chain of dependent
//! additions and there are no other outputs in its row to interleave: the sum runs at the
//! latency of one addition per term. (Two to four columns were measured slower this way than
//! in sequence, so they stay there; the code is written for any `N` up to four.) Here term `kk` of every output goes to partial sum `kk mod
//! LANES` (in increasing `kk`), the partial sums of one output are eight independent chains
//! that one vector instruction steps together, and they are added pairwise at the end:
//!
//! ```text
//! c = start + (((s0 + s1) + (s2 + s3)) + ((s4 + s5) + (s6 + s7)))
//! ```
//!
//! That is the order of every path (fused instruction or not, any number of rows at once, any
//! remainder of `k`), written out in scalar arithmetic, so the bits are the same on every
//! machine; it is a different order from the one-by-one sum of the wide products, and chosen
//! by the shape alone.

use super::{Scalar, Start, mac};

/// The most output columns a product may have to take this path.
pub(super) const MAX_N: usize = 1;

/// The longest `k` this path takes (the right operand is copied transposed onto the stack,
/// `MAX_N · MAX_K` elements).
pub(super) const MAX_K: usize = 512;

/// Partial sums per output: one 256-bit vector of f32.
pub(super) const LANES: usize = 8;

/// Whether a row-major product of this shape is summed here.
#[inline(always)]
pub(super) fn takes(k: usize, n: usize) -> bool {
    (1..=MAX_N).contains(&n) && k <= MAX_K
}

/// `c[r][j] = start + Σ_kk a[r][kk]·b[kk][j]` in the order of the module, `a` row-major
/// `m × k`, `b` row-major `k × n` with `n ≤ MAX_N` and `k ≤ MAX_K` (see [`takes`]).
#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub(super) fn gemm<T: Scalar, const FUSED: bool>(
    start: Start<'_, T>,
    m: usize,
    k: usize,
    n: usize,
    a: &[T],
    b: &[T],
    c: &mut [T],
) {
    // Dispatch on the width, so that every loop below has constant bounds.
    match n {
        1 => rows::<T, FUSED, 1, 4>(start, m, k, a, b, c),
        _ => unreachable!("narrow product of {n} columns"),
    }
}

/// All rows of an `N`-column product, `R` rows at a time (enough independent vectors to
/// cover the latency of an addition while they fit in registers), then one at a time.
#[inline(always)]
fn rows<T: Scalar, const FUSED: bool, const N: usize, const R: usize>(
    start: Start<'_, T>,
    m: usize,
    k: usize,
    a: &[T],
    b: &[T],
    c: &mut [T],
) {
    // bt[j][kk] = b[kk][j]: each output's weights contiguous, as the rows of `a` are (one
    // column already is).
    let mut copy = [[T::ZERO; MAX_K]; N];
    let bt: [&[T]; N] = if N == 1 {
        [&b[..k]; N]
    } else {
        for (kk, brow) in b[..k * N].chunks_exact(N).enumerate() {
            for j in 0..N {
                copy[j][kk] = brow[j];
            }
        }
        std::array::from_fn(|j| &copy[j][..k])
    };
    let mut r = 0;
    while r + R <= m {
        block::<T, FUSED, N, R>(start, k, a, &bt, c, r);
        r += R;
    }
    while r < m {
        block::<T, FUSED, N, 1>(start, k, a, &bt, c, r);
        r += 1;
    }
}

/// Rows `r..r + R` of the product.
#[inline(always)]
fn block<T: Scalar, const FUSED: bool, const N: usize, const R: usize>(
    start: Start<'_, T>,
    k: usize,
    a: &[T],
    bt: &[&[T]; N],
    c: &mut [T],
    r: usize,
) {
    let mut s = [[[T::ZERO; LANES]; N]; R];
    let full = k / LANES * LANES;
    let arows: [&[T]; R] = std::array::from_fn(|i| &a[(r + i) * k..(r + i + 1) * k]);
    for q in (0..full).step_by(LANES) {
        let bv: [&[T; LANES]; N] = std::array::from_fn(|j| bt[j][q..q + LANES].try_into().unwrap());
        for i in 0..R {
            let av: &[T; LANES] = arows[i][q..q + LANES].try_into().unwrap();
            for j in 0..N {
                for l in 0..LANES {
                    s[i][j][l] = mac::<T, FUSED>(s[i][j][l], av[l], bv[j][l]);
                }
            }
        }
    }
    // The last k mod 8 terms into the first lanes. Constant lane indices (a test per lane
    // rather than an index computed from kk) keep the partial sums in registers.
    let rem = k - full;
    for l in 0..LANES {
        if l < rem {
            for i in 0..R {
                let x = a[(r + i) * k + full + l];
                for j in 0..N {
                    s[i][j][l] = mac::<T, FUSED>(s[i][j][l], x, bt[j][full + l]);
                }
            }
        }
    }
    for i in 0..R {
        for j in 0..N {
            let l = &s[i][j];
            let sum = ((l[0] + l[1]) + (l[2] + l[3])) + ((l[4] + l[5]) + (l[6] + l[7]));
            let at = (r + i) * N + j;
            let from = match start {
                Start::Current => c[at],
                Start::Zero => T::ZERO,
                Start::Row(row) => row[j],
            };
            c[at] = from + sum;
        }
    }
}

/// The order of the module in plain loops, for the tests.
#[cfg(test)]
pub(super) fn reference(x: &[f64], y: &[f64], from: f64, fused: bool) -> f64 {
    let mut s = [0.0f64; LANES];
    for (kk, (&x, &y)) in x.iter().zip(y).enumerate() {
        let l = &mut s[kk % LANES];
        *l = if fused { x.mul_add(y, *l) } else { *l + x * y };
    }
    from + (((s[0] + s[1]) + (s[2] + s[3])) + ((s[4] + s[5]) + (s[6] + s[7])))
}
