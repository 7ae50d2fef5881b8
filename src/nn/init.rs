//! Initialisers, drawn from rlbook's ChaCha streams. Weights are returned in PyTorch's layout
//! (`out × in`, row-major) and in PyTorch's draw order (weight row by row, then bias), so the
//! same scheme consumes the same number of draws in the same order as `nn.Linear` does.

use crate::rng::Rng;
use rand::RngExt;

/// `nn.Linear.reset_parameters`: weight by `kaiming_uniform_(a = √5)`, which is uniform in
/// ±1/√fan_in, and bias uniform in ±1/√fan_in. Returns `(weight out × in, bias)`.
pub fn torch_linear(outputs: usize, inputs: usize, rng: &mut Rng) -> (Vec<f64>, Vec<f64>) {
    let bound = 1.0 / (inputs as f64).sqrt();
    let mut uniform = || -bound + 2.0 * bound * rng.random::<f64>();
    let w = (0..outputs * inputs).map(|_| uniform()).collect();
    let b = (0..outputs).map(|_| uniform()).collect();
    (w, b)
}

/// `nn.init.orthogonal_(w, gain)` for a `rows × cols` weight: a standard-normal matrix (the
/// transpose if it is wide), its QR factorisation with the signs fixed so that R has a positive
/// diagonal, Q transposed back if needed, times `gain`. Rows (or columns, whichever are fewer)
/// are orthonormal up to `gain`. QR here is modified Gram–Schmidt applied twice in f64, which
/// yields the same unique Q as PyTorch's Householder QR with its sign correction.
pub fn orthogonal(rows: usize, cols: usize, gain: f64, rng: &mut Rng) -> Vec<f64> {
    let flat: Vec<f64> = (0..rows * cols)
        .map(|_| crate::rng::standard_normal(rng))
        .collect();
    // Work on a tall p × q matrix stored by columns.
    let wide = rows < cols;
    let (p, q) = if wide { (cols, rows) } else { (rows, cols) };
    let mut colv: Vec<Vec<f64>> = (0..q)
        .map(|j| {
            (0..p)
                .map(|i| {
                    if wide {
                        flat[j * cols + i]
                    } else {
                        flat[i * cols + j]
                    }
                })
                .collect()
        })
        .collect();
    for j in 0..q {
        for _pass in 0..2 {
            for prev in 0..j {
                let proj: f64 = (0..p).map(|i| colv[prev][i] * colv[j][i]).sum();
                for i in 0..p {
                    colv[j][i] -= proj * colv[prev][i];
                }
            }
        }
        let norm = colv[j].iter().map(|v| v * v).sum::<f64>().sqrt();
        // A zero column has probability zero for a Gaussian matrix; leave it zero rather than
        // divide by zero.
        if norm > 0.0 {
            for v in &mut colv[j] {
                *v /= norm;
            }
        }
    }
    let mut out = vec![0.0; rows * cols];
    for r in 0..rows {
        for c in 0..cols {
            let v = if wide { colv[r][c] } else { colv[c][r] };
            out[r * cols + c] = gain * v;
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng;

    #[test]
    fn torch_linear_stays_in_its_bounds_and_fills_them() {
        let (w, b) = torch_linear(64, 4, &mut rng::stream(1, "init"));
        assert_eq!((w.len(), b.len()), (256, 64));
        assert!(w.iter().chain(&b).all(|v| v.abs() <= 0.5));
        let max = w.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        assert!(
            max > 0.45,
            "uniform ±0.5 should come close to its bound, got {max}"
        );
    }

    #[test]
    fn orthogonal_rows_or_columns_are_orthonormal_times_gain() {
        for &(rows, cols, gain) in &[(64, 4, 2f64.sqrt()), (2, 64, 0.01), (16, 16, 1.0)] {
            let w = orthogonal(rows, cols, gain, &mut rng::stream(3, "init"));
            // The shorter side's vectors are orthonormal.
            let (n, len) = if rows <= cols {
                (rows, cols)
            } else {
                (cols, rows)
            };
            let at = |v: usize, i: usize| {
                if rows <= cols {
                    w[v * cols + i]
                } else {
                    w[i * cols + v]
                }
            };
            for u in 0..n {
                for v in 0..n {
                    let d: f64 = (0..len).map(|i| at(u, i) * at(v, i)).sum::<f64>() / (gain * gain);
                    let want = if u == v { 1.0 } else { 0.0 };
                    assert!((d - want).abs() < 1e-12, "{rows}x{cols} ({u},{v}): {d}");
                }
            }
        }
    }
}
