//! The matrix-product kernel of the network core, with a fixed order of every sum.
//!
//! Floating-point addition is not associative, so a result is only reproducible if the order in
//! which each sum is formed is part of the code. The kernels spell that order out in plain
//! scalar arithmetic (no `mul_add`, no runtime-dispatched SIMD): whatever the compiler vectorises
//! (it may process several *independent* outputs at once), each output is the same sequence of
//! roundings on every machine, for every tile size and remainder path.

use super::Scalar;

/// Columns per register tile of [`gemm_acc`].
const NT: usize = 16;

/// `c[r][j] += Σ_k a[r][k] · b[k][j]` for `r < m`, `j < n`, with `a` row-major `m × k`, `b`
/// row-major `k × n` and `c` row-major `m × n`.
///
/// Order: each `c[r][j]` starts from its current value and adds the products for `k = 0, 1, …`
/// one at a time, on every path (two-row tiles, the odd last row, the columns left over after
/// the 16-wide tiles). All three products of a dense layer use this one kernel: the forward
/// pass (`a` = inputs, `b` = weights stored input-major), the weight gradient (`a` = inputs
/// transposed, `b` = output gradients) and the input gradient (`a` = output gradients, `b` =
/// weights transposed). Outputs along `j` are independent and vectorise without changing any
/// sum.
pub fn gemm_acc<T: Scalar>(m: usize, k: usize, n: usize, a: &[T], b: &[T], c: &mut [T]) {
    assert!(
        a.len() >= m * k && b.len() >= k * n && c.len() >= m * n,
        "gemm: shapes"
    );
    let a = &a[..m * k];
    let b = &b[..k * n];
    let mut j0 = 0;
    while j0 + NT <= n {
        let mut r = 0;
        // Two rows share every load of `b`; two rows by 16 columns of f32 fill half of the
        // SSE2 register file and leave room for the loaded `b` values.
        while r + 2 <= m {
            let (a0s, a1s) = (&a[r * k..(r + 1) * k], &a[(r + 1) * k..(r + 2) * k]);
            let mut acc0: [T; NT] = c[r * n + j0..r * n + j0 + NT].try_into().unwrap();
            let mut acc1: [T; NT] = c[(r + 1) * n + j0..(r + 1) * n + j0 + NT]
                .try_into()
                .unwrap();
            for ((&a0, &a1), brow) in a0s.iter().zip(a1s).zip(b.chunks_exact(n)) {
                let brow: &[T; NT] = brow[j0..j0 + NT].try_into().unwrap();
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
            let a0s = &a[r * k..(r + 1) * k];
            let mut acc: [T; NT] = c[r * n + j0..r * n + j0 + NT].try_into().unwrap();
            for (&a0, brow) in a0s.iter().zip(b.chunks_exact(n)) {
                let brow: &[T; NT] = brow[j0..j0 + NT].try_into().unwrap();
                for j in 0..NT {
                    acc[j] += a0 * brow[j];
                }
            }
            c[r * n + j0..r * n + j0 + NT].copy_from_slice(&acc);
        }
        j0 += NT;
    }
    // Remaining columns (fewer than one tile): same order per output. Eight rows at a time
    // interleave eight independent sums, so a narrow product (a one-output head, n = 1) is
    // not bound by the latency of one chain of additions.
    if j0 < n {
        const RT: usize = 8;
        let mut r0 = 0;
        while r0 + RT <= m {
            for j in j0..n {
                let mut acc: [T; RT] = std::array::from_fn(|i| c[(r0 + i) * n + j]);
                for (kk, brow) in b.chunks_exact(n).enumerate() {
                    let bv = brow[j];
                    for i in 0..RT {
                        acc[i] += a[(r0 + i) * k + kk] * bv;
                    }
                }
                for i in 0..RT {
                    c[(r0 + i) * n + j] = acc[i];
                }
            }
            r0 += RT;
        }
        for r in r0..m {
            let ar = &a[r * k..(r + 1) * k];
            for j in j0..n {
                let mut s = c[r * n + j];
                for (&av, brow) in ar.iter().zip(b.chunks_exact(n)) {
                    s += av * brow[j];
                }
                c[r * n + j] = s;
            }
        }
    }
}

/// Writes the transpose of the row-major `rows × cols` matrix `x` into `out` (`cols × rows`).
pub fn transpose<T: Scalar>(x: &[T], rows: usize, cols: usize, out: &mut Vec<T>) {
    assert_eq!(x.len(), rows * cols, "transpose: shape");
    out.clear();
    out.resize(rows * cols, T::ZERO);
    for (r, row) in x.chunks_exact(cols).enumerate() {
        for (cidx, &v) in row.iter().enumerate() {
            out[cidx * rows + r] = v;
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
        // Sizes that hit the 2-row tile, the odd-row tile, the column remainder with its
        // eight-row blocks and its leftover rows.
        for &(m, k, n) in &[
            (1, 3, 2),
            (3, 5, 17),
            (4, 4, 64),
            (5, 64, 33),
            (64, 7, 16),
            (64, 64, 1),
            (19, 5, 18),
        ] {
            let a: Vec<f64> = (0..m * k)
                .map(|i| ((i * 37 % 11) as f64 - 5.0) / 3.0)
                .collect();
            let b: Vec<f64> = (0..k * n)
                .map(|i| ((i * 53 % 13) as f64 - 6.0) / 7.0)
                .collect();
            let c0: Vec<f64> = (0..m * n).map(|i| (i % 5) as f64 / 9.0).collect();
            let mut c = c0.clone();
            gemm_acc(m, k, n, &a, &b, &mut c);
            let want = naive(m, k, n, &a, &b, &c0);
            assert!(c.iter().zip(&want).all(|(x, y)| x.to_bits() == y.to_bits()));
        }
    }

    #[test]
    fn transpose_round_trips() {
        let x: Vec<f64> = (0..12).map(f64::from).collect();
        let (mut t, mut back) = (Vec::new(), Vec::new());
        transpose(&x, 3, 4, &mut t);
        assert_eq!(t[1], x[4]);
        transpose(&t, 4, 3, &mut back);
        assert_eq!(back, x);
    }
}
