//! Confidence intervals for a mean: percentile bootstrap and the normal approximation.

use crate::rng::{self, Rng};
use rand::RngExt;
use serde::Serialize;

/// A point estimate with a 95% interval.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Interval {
    /// The estimate (the sample mean).
    pub mean: f64,
    /// Lower end of the interval.
    pub low: f64,
    /// Upper end of the interval.
    pub high: f64,
}

/// Mean ± 1.96 standard errors (a degenerate interval for fewer than two values).
pub fn normal_mean_ci(xs: &[f64]) -> Interval {
    let m = super::mean(xs);
    let se = super::std_dev(xs) / (xs.len() as f64).sqrt();
    Interval {
        mean: m,
        low: m - 1.96 * se,
        high: m + 1.96 * se,
    }
}

/// Number of bootstrap resamples.
pub const RESAMPLES: usize = 2000;

/// 95% percentile-bootstrap interval of the mean of `xs`, from 2000 resamples (`RESAMPLES`) drawn
/// from a ChaCha8 stream seeded by `seed` (so the interval is reproducible).
pub fn bootstrap_mean_ci(xs: &[f64], seed: u64) -> Interval {
    let n = xs.len();
    let m = super::mean(xs);
    if n < 2 {
        return Interval {
            mean: m,
            low: m,
            high: m,
        };
    }
    let mut rng: Rng = rng::stream(seed, "bootstrap");
    let mut means = Vec::with_capacity(RESAMPLES);
    for _ in 0..RESAMPLES {
        let mut s = 0.0;
        for _ in 0..n {
            s += xs[rng.random_range(0..n)];
        }
        means.push(s / n as f64);
    }
    Interval {
        mean: m,
        low: super::quantile(&means, 0.025),
        high: super::quantile(&means, 0.975),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bootstrap_covers_the_true_mean_about_95_percent_of_the_time() {
        // 200 samples of size 50 from U(0, 1): the interval should contain 0.5 in roughly 95%
        // of them (binomial: 190 ± 6).
        let mut rng: Rng = rng::stream(1, "coverage");
        let mut covered = 0;
        for k in 0..200 {
            let xs: Vec<f64> = (0..50).map(|_| rng.random::<f64>()).collect();
            let ci = bootstrap_mean_ci(&xs, k);
            assert!(ci.low <= ci.mean && ci.mean <= ci.high);
            if ci.low <= 0.5 && 0.5 <= ci.high {
                covered += 1;
            }
        }
        assert!((175..=200).contains(&covered), "covered {covered} of 200");
    }

    #[test]
    fn bootstrap_and_normal_intervals_agree_for_large_samples() {
        let mut rng: Rng = rng::stream(2, "agree");
        let xs: Vec<f64> = (0..2000).map(|_| rng.random::<f64>()).collect();
        let (b, n) = (bootstrap_mean_ci(&xs, 0), normal_mean_ci(&xs));
        let half = n.high - n.mean;
        assert!((b.low - n.low).abs() < 0.15 * half && (b.high - n.high).abs() < 0.15 * half);
    }
}
