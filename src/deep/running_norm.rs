//! The chapter's running mean/variance normaliser of observations (the parallel-variance
//! merge of Chan et al., as in SB3's `RunningMeanStd`).
//!
//! # API
//!
//! - [`RunningNorm::new`]`(dim)`: mean 0, variance 1, count 1e-4 (the chapter's start);
//! - [`RunningNorm::update`]`(batch, n)`: merge the population mean and variance of n rows;
//! - [`RunningNorm::normalize`]`(x, out)`: (x − mean)/√(var + 1e-8);
//! - [`RunningNorm::mean`], [`RunningNorm::var`], [`RunningNorm::count`].

/// Running per-dimension mean and variance of observations, in f64.
#[derive(Debug, Clone, PartialEq)]
pub struct RunningNorm {
    mean: Vec<f64>,
    var: Vec<f64>,
    count: f64,
}

impl RunningNorm {
    /// The pseudo-count the chapter starts from, which keeps the first merge finite.
    pub const INITIAL_COUNT: f64 = 1e-4;
    /// The ε under the square root in [`RunningNorm::normalize`].
    pub const EPS: f64 = 1e-8;

    /// A normaliser for `dim`-dimensional observations: mean 0, variance 1, count 1e-4.
    pub fn new(dim: usize) -> Self {
        RunningNorm {
            mean: vec![0.0; dim],
            var: vec![1.0; dim],
            count: Self::INITIAL_COUNT,
        }
    }

    /// Merges `n` rows of `batch` (row-major, `n × dim`, n ≥ 1), exactly as the chapter:
    /// with δ = batch_mean − mean and N = count + n,
    /// M2 = var·count + batch_var·n + δ²·count·n/N, var ← M2/N, mean ← mean + δ·n/N,
    /// count ← N, where batch_var is the population variance (`np.var`).
    ///
    /// # Panics
    /// If `batch.len() != n · dim` or n = 0.
    pub fn update(&mut self, batch: &[f64], n: usize) {
        let dim = self.mean.len();
        assert!(n > 0 && batch.len() == n * dim, "running norm: shapes");
        let nf = n as f64;
        for j in 0..dim {
            let bm = (0..n).map(|i| batch[i * dim + j]).sum::<f64>() / nf;
            let bv = (0..n)
                .map(|i| {
                    let d = batch[i * dim + j] - bm;
                    d * d
                })
                .sum::<f64>()
                / nf;
            let delta = bm - self.mean[j];
            let tot = self.count + nf;
            let m2 = self.var[j] * self.count + bv * nf + delta * delta * self.count * nf / tot;
            self.var[j] = m2 / tot;
            self.mean[j] += delta * nf / tot;
        }
        self.count += nf;
    }

    /// Writes (x − mean)/√(var + 1e-8) into `out`.
    ///
    /// # Panics
    /// On lengths other than the dimension.
    pub fn normalize(&self, x: &[f64], out: &mut [f64]) {
        assert!(
            x.len() == self.mean.len() && out.len() == x.len(),
            "running norm: shapes"
        );
        for j in 0..x.len() {
            out[j] = (x[j] - self.mean[j]) / (self.var[j] + Self::EPS).sqrt();
        }
    }

    /// The running mean per dimension.
    pub fn mean(&self) -> &[f64] {
        &self.mean
    }

    /// The running (population) variance per dimension.
    pub fn var(&self) -> &[f64] {
        &self.var
    }

    /// The total count merged so far, including the initial 1e-4.
    pub fn count(&self) -> f64 {
        self.count
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn first_update_matches_the_hand_computed_merge() {
        let mut n = RunningNorm::new(1);
        n.update(&[1.0, 3.0], 2);
        // batch mean 2, var 1; δ = 2, N = 2.0001;
        // M2 = 1e-4 + 2 + 4·1e-4·2/2.0001; var = M2/N; mean = 2·2/2.0001.
        let tot = 2.0001;
        let m2 = 1e-4 + 2.0 + 4.0 * 1e-4 * 2.0 / tot;
        assert!((n.var()[0] - m2 / tot).abs() < 1e-15);
        assert!((n.mean()[0] - 4.0 / tot).abs() < 1e-15);
        assert_eq!(n.count(), 2.0001);
        let mut out = [0.0];
        n.normalize(&[2.0], &mut out);
        let want = (2.0 - 4.0 / tot) / (m2 / tot + 1e-8).sqrt();
        assert!((out[0] - want).abs() < 1e-15);
    }

    #[test]
    fn merged_batches_approach_the_pooled_moments() {
        // Two batches per dimension; the initial pseudo-count shifts them by only ~1e-4.
        let mut n = RunningNorm::new(2);
        n.update(&[0.0, 10.0, 2.0, 10.0], 2);
        n.update(&[4.0, 20.0, 6.0, 20.0], 2);
        // Pooled: dim 0 {0,2,4,6}: mean 3, var 5; dim 1 {10,10,20,20}: mean 15, var 25.
        assert!((n.mean()[0] - 3.0).abs() < 1e-3 && (n.var()[0] - 5.0).abs() < 2e-3);
        assert!((n.mean()[1] - 15.0).abs() < 1e-3 && (n.var()[1] - 25.0).abs() < 2e-2);
    }
}
