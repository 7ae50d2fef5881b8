//! Losses and output heads with their gradients: MSE, Huber, and the dueling aggregation.
//!
//! Each loss returns its value in f64 (summed in f64 in index order, so a reported loss does not
//! depend on the element type) and writes dL/d(prediction) in the network's element type.

use super::Scalar;

/// `nn.MSELoss()` (mean reduction): L = (1/n) Σ (p − t)². Writes dL/dp = (2/n)·(p − t) into
/// `grad`. All three slices have the same length n ≥ 1.
///
/// # Panics
/// On different lengths or n = 0 (a shape bug in the caller).
pub fn mse<T: Scalar>(pred: &[T], target: &[T], grad: &mut [T]) -> f64 {
    let n = pred.len();
    assert!(n > 0 && target.len() == n && grad.len() == n, "mse: shapes");
    let norm = T::from_f64(2.0 / n as f64);
    let mut sum = 0.0f64;
    for i in 0..n {
        let d = pred[i] - target[i];
        sum += d.to_f64() * d.to_f64();
        grad[i] = norm * d;
    }
    sum / n as f64
}

/// `nn.HuberLoss(delta)` (mean reduction): per element ½d² if |d| < δ, else δ(|d| − ½δ), with
/// d = p − t; writes dL/dp = d/n inside, ±δ/n outside. With δ = 1 this is also
/// `nn.SmoothL1Loss()`. δ must be > 0.
///
/// # Panics
/// On different lengths, n = 0, or δ ≤ 0 (bugs in the caller; configs validate δ first).
pub fn huber<T: Scalar>(pred: &[T], target: &[T], delta: f64, grad: &mut [T]) -> f64 {
    let n = pred.len();
    assert!(
        n > 0 && target.len() == n && grad.len() == n,
        "huber: shapes"
    );
    assert!(delta > 0.0, "huber: delta must be > 0");
    let norm = T::from_f64(1.0 / n as f64);
    let dl = T::from_f64(delta);
    let mut sum = 0.0f64;
    for i in 0..n {
        let d = pred[i] - target[i];
        let a = d.to_f64().abs();
        if a < delta {
            sum += 0.5 * d.to_f64() * d.to_f64();
            grad[i] = norm * d;
        } else {
            sum += delta * (a - 0.5 * delta);
            grad[i] = if d > T::ZERO { norm * dl } else { -(norm * dl) };
        }
    }
    sum / n as f64
}

/// The dueling aggregation Q(s, a) = V(s) + (A(s, a) − mean_a′ A(s, a′)) for `batch` rows of
/// `head` = `[V, A_0, …, A_{k−1}]` (`batch × (k + 1)`); writes Q (`batch × k`). The mean sums
/// A in action order and divides by k.
///
/// # Panics
/// On shape mismatches (a bug in the caller).
pub fn dueling_forward<T: Scalar>(head: &[T], batch: usize, k: usize, q: &mut [T]) {
    assert!(
        k > 0 && head.len() == batch * (k + 1) && q.len() == batch * k,
        "dueling: shapes"
    );
    let kf = T::from_f64(k as f64);
    for b in 0..batch {
        let row = &head[b * (k + 1)..(b + 1) * (k + 1)];
        let mut s = T::ZERO;
        for &a in &row[1..] {
            s += a;
        }
        let mean = s / kf;
        for a in 0..k {
            q[b * k + a] = row[0] + (row[1 + a] - mean);
        }
    }
}

/// Backward of [`dueling_forward`]: from dL/dQ (`batch × k`) writes dL/d(head)
/// (`batch × (k + 1)`): dV = Σ_a dQ_a, dA_a = dQ_a − (Σ_a′ dQ_a′)/k.
///
/// # Panics
/// On shape mismatches (a bug in the caller).
pub fn dueling_backward<T: Scalar>(dq: &[T], batch: usize, k: usize, dhead: &mut [T]) {
    assert!(
        k > 0 && dhead.len() == batch * (k + 1) && dq.len() == batch * k,
        "dueling: shapes"
    );
    let kk = T::from_f64(k as f64);
    for b in 0..batch {
        let row = &dq[b * k..(b + 1) * k];
        let mut s = T::ZERO;
        for &g in row {
            s += g;
        }
        let out = &mut dhead[b * (k + 1)..(b + 1) * (k + 1)];
        out[0] = s;
        let mean = s / kk;
        for a in 0..k {
            out[1 + a] = row[a] - mean;
        }
    }
}
