//! The two matrix-product kernels of the network core, with a fixed order of every sum.
//!
//! Floating-point addition is not associative, so a result is only reproducible if the order in
//! which each sum is formed is part of the code. Both kernels spell that order out in plain
//! scalar arithmetic (no `mul_add`, no runtime-dispatched SIMD): whatever the compiler vectorises
//! (it may process several *independent* outputs at once), each output is the same sequence of
//! roundings on every machine, for every tile size and remainder path.

use super::Scalar;

/// Columns per register tile of [`gemm_acc`].
const NT: usize = 16;

/// `c[r][j] += Σ_k a(r, k) · b[k][j]` for `r < m`, `j < n`, with `a(r, k) = a[r·ars + k·acs]`,
/// `b` row-major `k × n` and `c` row-major `m × n`.
///
/// Order: each `c[r][j]` starts from its current value and adds the products for `k = 0, 1, …`
/// one at a time. The layer's forward pass (`a` = inputs, `b` = weights stored input-major) and
/// its weight gradient (`a` = inputs transposed via the strides, `b` = output gradients) both use
/// this kernel, so outputs along `j` are independent and vectorise without changing any sum.
#[allow(clippy::too_many_arguments)]
pub fn gemm_acc<T: Scalar>(
    m: usize,
    k: usize,
    n: usize,
    a: &[T],
    ars: usize,
    acs: usize,
    b: &[T],
    c: &mut [T],
) {
    debug_assert!(b.len() >= k * n && c.len() >= m * n);
    let mut j0 = 0;
    while j0 + NT <= n {
        let mut r = 0;
        // Two rows share every load of `b`; two rows by 16 columns of f32 fill half of the
        // SSE2 register file and leave room for the loaded `b` values.
        while r + 2 <= m {
            let mut acc0 = [T::ZERO; NT];
            let mut acc1 = [T::ZERO; NT];
            acc0.copy_from_slice(&c[r * n + j0..r * n + j0 + NT]);
            acc1.copy_from_slice(&c[(r + 1) * n + j0..(r + 1) * n + j0 + NT]);
            for kk in 0..k {
                let a0 = a[r * ars + kk * acs];
                let a1 = a[(r + 1) * ars + kk * acs];
                let brow: &[T; NT] = b[kk * n + j0..kk * n + j0 + NT].try_into().unwrap();
                for j in 0..NT {
                    acc0[j] += a0 * brow[j];
                    acc1[j] += a1 * brow[j];
                }
            }
            c[r * n + j0..r * n + j0 + NT].copy_from_slice(&acc0);
            c[(r + 1) * n + j0..(r + 1) * n + j0 + NT].copy_from_slice(&acc1);
            r += 2;
        }
        if r < m {
            let mut acc = [T::ZERO; NT];
            acc.copy_from_slice(&c[r * n + j0..r * n + j0 + NT]);
            for kk in 0..k {
                let a0 = a[r * ars + kk * acs];
                let brow: &[T; NT] = b[kk * n + j0..kk * n + j0 + NT].try_into().unwrap();
                for j in 0..NT {
                    acc[j] += a0 * brow[j];
                }
            }
            c[r * n + j0..r * n + j0 + NT].copy_from_slice(&acc);
        }
        j0 += NT;
    }
    // Remaining columns (fewer than one tile): same order, one output at a time.
    if j0 < n {
        for r in 0..m {
            for j in j0..n {
                let mut s = c[r * n + j];
                for kk in 0..k {
                    s += a[r * ars + kk * acs] * b[kk * n + j];
                }
                c[r * n + j] = s;
            }
        }
    }
}

/// Lanes of the fixed-order dot product in [`gemm_dot_acc`].
const LANES: usize = 8;

/// The dot product of `x` and `y` (equal lengths) in rlbook's fixed order: lane `l < 8` sums
/// `x[i]·y[i]` over `i ≡ l (mod 8)` in increasing `i` within whole chunks of 8; the lanes are
/// combined pairwise as `((l0+l1)+(l2+l3))+((l4+l5)+(l6+l7))`; the leftover `len mod 8`
/// products are then added in order.
#[inline]
pub fn dot<T: Scalar>(x: &[T], y: &[T]) -> T {
    let len = x.len().min(y.len());
    let chunks = len / LANES;
    let mut s = [T::ZERO; LANES];
    for c in 0..chunks {
        let xs: &[T; LANES] = x[c * LANES..(c + 1) * LANES].try_into().unwrap();
        let ys: &[T; LANES] = y[c * LANES..(c + 1) * LANES].try_into().unwrap();
        for l in 0..LANES {
            s[l] += xs[l] * ys[l];
        }
    }
    let mut t = ((s[0] + s[1]) + (s[2] + s[3])) + ((s[4] + s[5]) + (s[6] + s[7]));
    for i in chunks * LANES..len {
        t += x[i] * y[i];
    }
    t
}

/// `c[r][j] += dot(a[r], b[j])` for `r < m`, `j < n`, with `a` row-major `m × k` and `b`
/// row-major `n × k`, every dot product in the order of [`dot`].
///
/// The input gradient of a layer (`a` = output gradients, `b` = weights stored input-major, so
/// that row `j` holds the weights leaving input `j`) reduces along contiguous rows; eight lanes
/// keep that reduction vectorisable while fixing its order.
pub fn gemm_dot_acc<T: Scalar>(m: usize, k: usize, n: usize, a: &[T], b: &[T], c: &mut [T]) {
    debug_assert!(a.len() >= m * k && b.len() >= n * k && c.len() >= m * n);
    for r in 0..m {
        let ar = &a[r * k..(r + 1) * k];
        for j in 0..n {
            c[r * n + j] += dot(ar, &b[j * k..(j + 1) * k]);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn naive(m: usize, k: usize, n: usize, a: &[f64], b: &[f64], c0: &[f64]) -> Vec<f64> {
        let mut c = c0.to_vec();
        for r in 0..m {
            for j in 0..n {
                for kk in 0..k {
                    c[r * n + j] += a[r * k + kk] * b[kk * n + j];
                }
            }
        }
        c
    }

    #[test]
    fn gemm_matches_the_sequential_sum_bit_for_bit_on_every_path() {
        // Sizes that hit the 2-row tile, the odd-row tile and the column remainder.
        for &(m, k, n) in &[(1, 3, 2), (3, 5, 17), (4, 4, 64), (5, 64, 33), (64, 7, 16)] {
            let a: Vec<f64> = (0..m * k)
                .map(|i| ((i * 37 % 11) as f64 - 5.0) / 3.0)
                .collect();
            let b: Vec<f64> = (0..k * n)
                .map(|i| ((i * 53 % 13) as f64 - 6.0) / 7.0)
                .collect();
            let c0: Vec<f64> = (0..m * n).map(|i| (i % 5) as f64 / 9.0).collect();
            let mut c = c0.clone();
            gemm_acc(m, k, n, &a, k, 1, &b, &mut c);
            let want = naive(m, k, n, &a, &b, &c0);
            assert!(c.iter().zip(&want).all(|(x, y)| x.to_bits() == y.to_bits()));
        }
    }

    #[test]
    fn strided_a_reads_the_transpose() {
        let (m, k, n) = (3, 4, 18);
        let at: Vec<f64> = (0..k * m).map(|i| i as f64 * 0.25 - 1.0).collect(); // k × m
        let a: Vec<f64> = (0..m * k).map(|i| at[(i % k) * m + i / k]).collect(); // m × k
        let b: Vec<f64> = (0..k * n).map(|i| (i % 7) as f64 - 3.0).collect();
        let mut c1 = vec![0.5; m * n];
        let mut c2 = vec![0.5; m * n];
        gemm_acc(m, k, n, &a, k, 1, &b, &mut c1);
        gemm_acc(m, k, n, &at, 1, m, &b, &mut c2);
        assert_eq!(c1, c2);
    }

    #[test]
    fn dot_has_the_documented_order() {
        let x: Vec<f32> = (0..19).map(|i| 1.0 + i as f32 * 1e-3).collect();
        let y: Vec<f32> = (0..19).map(|i| 1e4 - i as f32 * 7.1).collect();
        let mut lanes = [0.0f32; 8];
        for i in 0..16 {
            lanes[i % 8] += x[i] * y[i];
        }
        let mut want = ((lanes[0] + lanes[1]) + (lanes[2] + lanes[3]))
            + ((lanes[4] + lanes[5]) + (lanes[6] + lanes[7]));
        for i in 16..19 {
            want += x[i] * y[i];
        }
        assert_eq!(dot(&x, &y).to_bits(), want.to_bits());
        let seq: f32 = x.iter().zip(&y).fold(0.0, |s, (a, b)| s + a * b);
        assert!((dot(&x, &y) - seq).abs() <= 1e-3 * seq.abs());
    }
}
