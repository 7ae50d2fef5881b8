//! The aggregate metrics of Agarwal et al., "Deep RL at the edge of the statistical precipice"
//! (NeurIPS 2021), as their rliable library defines them, for one task: the interquartile mean
//! (a 25%-trimmed mean) with a stratified-bootstrap interval, the probability that a run of one
//! variant beats a run of another (the Mann–Whitney U statistic over all pairs, ties counted
//! half) with its bootstrap interval, and the performance profile (the share of runs scoring
//! above each threshold). With a single task the stratified bootstrap is a bootstrap over runs.
//! These bootstrap intervals are percentile intervals, as rliable computes them; whether one may
//! be quoted at a given number of runs is decided by [`super::interval::VALIDITY`] like every
//! other interval over seeds.

use super::{Interval, iqm, quantile};
use crate::rng::{self, Rng};
use rand::RngExt;

/// Bootstrap replications (rliable's default for profiles; its aggregate intervals use more,
/// which changes only the resampling noise).
pub const REPS: usize = 2000;

fn resample(xs: &[f64], r: &mut Rng, buf: &mut Vec<f64>) {
    buf.clear();
    buf.extend((0..xs.len()).map(|_| xs[r.random_range(0..xs.len())]));
}

/// The interquartile mean of `xs` with its 95% percentile stratified-bootstrap interval
/// ([`REPS`] resamples of the runs; the stream is fixed, so the interval depends on the data
/// alone). Degenerate below two runs.
pub fn iqm_ci(xs: &[f64]) -> Interval {
    let est = iqm(xs);
    if xs.len() < 2 {
        return Interval {
            mean: est,
            low: est,
            high: est,
        };
    }
    let mut r: Rng = rng::stream(0, "rliable-iqm");
    let mut buf = Vec::with_capacity(xs.len());
    let reps: Vec<f64> = (0..REPS)
        .map(|_| {
            resample(xs, &mut r, &mut buf);
            iqm(&buf)
        })
        .collect();
    Interval {
        mean: est,
        low: quantile(&reps, 0.025),
        high: quantile(&reps, 0.975),
    }
}

/// P(X > Y) for a random run X of `x` and Y of `y`: the share of all pairs in which x wins,
/// ties counting one half (rliable's `probability_of_improvement` for one task).
pub fn probability_of_improvement(x: &[f64], y: &[f64]) -> f64 {
    if x.is_empty() || y.is_empty() {
        return f64::NAN;
    }
    let mut wins = 0.0;
    for a in x {
        for b in y {
            if a > b {
                wins += 1.0;
            } else if a == b {
                wins += 0.5;
            }
        }
    }
    wins / (x.len() * y.len()) as f64
}

/// [`probability_of_improvement`] with its 95% percentile bootstrap interval, each variant's
/// runs resampled on their own as rliable does.
pub fn probability_of_improvement_ci(x: &[f64], y: &[f64]) -> Interval {
    let est = probability_of_improvement(x, y);
    if x.len() < 2 || y.len() < 2 {
        return Interval {
            mean: est,
            low: est,
            high: est,
        };
    }
    let mut r: Rng = rng::stream(0, "rliable-poi");
    let (mut bx, mut by) = (Vec::new(), Vec::new());
    let reps: Vec<f64> = (0..REPS)
        .map(|_| {
            resample(x, &mut r, &mut bx);
            resample(y, &mut r, &mut by);
            probability_of_improvement(&bx, &by)
        })
        .collect();
    Interval {
        mean: est,
        low: quantile(&reps, 0.025),
        high: quantile(&reps, 0.975),
    }
}

/// ψ(a, b): 1 when a beats b, ½ on a tie, 0 otherwise (the kernel of the Mann–Whitney U).
fn kernel(a: f64, b: f64) -> f64 {
    if a > b {
        1.0
    } else if a == b {
        0.5
    } else {
        0.0
    }
}

/// DeLong's variance of [`probability_of_improvement`]: the variances of each run's placement
/// (its share of wins against the other variant), over that variant's runs, divided by their
/// number and summed. Ties are counted half, as in the estimate.
pub fn probability_of_improvement_variance(x: &[f64], y: &[f64]) -> f64 {
    let (nx, ny) = (x.len(), y.len());
    if nx < 2 || ny < 2 {
        return f64::NAN;
    }
    let vx: Vec<f64> = x
        .iter()
        .map(|&a| y.iter().map(|&b| kernel(a, b)).sum::<f64>() / ny as f64)
        .collect();
    let vy: Vec<f64> = y
        .iter()
        .map(|&b| x.iter().map(|&a| kernel(a, b)).sum::<f64>() / nx as f64)
        .collect();
    super::std_dev(&vx).powi(2) / nx as f64 + super::std_dev(&vy).powi(2) / ny as f64
}

/// Newcombe's score-type 95% interval of [`probability_of_improvement`] (his method 5,
/// Statistics in Medicine 2006): the θ whose Hanley–McNeil variance with N* = (m + n)/2 − 1,
/// θ(1 − θ)/(mn) · [1 + (N* − 1)((1 − θ)/(2 − θ) + θ/(1 + θ))], puts the estimate within 1.96
/// of its standard deviations. Solved by bisection on each side, so it stays inside [0, 1]
/// and is not degenerate when every pair is won.
pub fn probability_of_improvement_newcombe(x: &[f64], y: &[f64]) -> Interval {
    let est = probability_of_improvement(x, y);
    let (m, n) = (x.len() as f64, y.len() as f64);
    if x.len() < 2 || y.len() < 2 {
        return Interval {
            mean: est,
            low: f64::NAN,
            high: f64::NAN,
        };
    }
    let n_star = (m + n) / 2.0 - 1.0;
    let var = |t: f64| {
        t * (1.0 - t) / (m * n) * (1.0 + (n_star - 1.0) * ((1.0 - t) / (2.0 - t) + t / (1.0 + t)))
    };
    const Z: f64 = 1.959_963_984_540_054;
    // g(θ) = (est − θ)² − z² var(θ) is negative inside the interval; find where it turns.
    let inside = |t: f64| (est - t).powi(2) <= Z * Z * var(t);
    let edge = |mut a: f64, mut b: f64| {
        // `a` is inside, `b` outside (or the boundary).
        for _ in 0..100 {
            let mid = 0.5 * (a + b);
            if inside(mid) {
                a = mid;
            } else {
                b = mid;
            }
        }
        0.5 * (a + b)
    };
    let low = if inside(0.0) { 0.0 } else { edge(est, 0.0) };
    let high = if inside(1.0) { 1.0 } else { edge(est, 1.0) };
    Interval {
        mean: est,
        low,
        high,
    }
}

/// DeLong's Wald interval of [`probability_of_improvement`] on the logit scale, with a t
/// quantile on `min(m, n) − 1` degrees of freedom; an estimate of 0 or 1 is moved half a pair
/// inwards before the transform.
pub fn probability_of_improvement_delong(x: &[f64], y: &[f64]) -> Interval {
    let est = probability_of_improvement(x, y);
    let var = probability_of_improvement_variance(x, y);
    if !var.is_finite() {
        return Interval {
            mean: est,
            low: f64::NAN,
            high: f64::NAN,
        };
    }
    let pairs = (x.len() * y.len()) as f64;
    let t = (est * pairs + 0.5) / (pairs + 1.0);
    let se = var.max(0.25 / (pairs * pairs)).sqrt() / (t * (1.0 - t));
    let df = (x.len().min(y.len()) - 1) as f64;
    let q = super::onesided::t_quantile(0.975, df);
    let l = (t / (1.0 - t)).ln();
    let inv = |z: f64| 1.0 / (1.0 + (-z).exp());
    Interval {
        mean: est,
        low: inv(l - q * se),
        high: inv(l + q * se),
    }
}

/// The performance profile of `xs` at each threshold: the share of runs whose score is above
/// it (rliable's run-score distribution).
pub fn performance_profile(xs: &[f64], taus: &[f64]) -> Vec<f64> {
    taus.iter()
        .map(|&t| xs.iter().filter(|&&x| x > t).count() as f64 / xs.len() as f64)
        .collect()
}

/// `count` evenly spaced thresholds from the smallest to the largest score of all `groups`
/// (a profile's x axis covering every variant).
pub fn profile_thresholds(groups: &[&[f64]], count: usize) -> Vec<f64> {
    let all = groups.iter().flat_map(|g| g.iter()).copied();
    let (lo, hi) = all.fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), x| {
        (l.min(x), h.max(x))
    });
    if !lo.is_finite() || count < 2 {
        return vec![lo];
    }
    (0..count)
        .map(|i| lo + (hi - lo) * i as f64 / (count - 1) as f64)
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn probability_of_improvement_counts_pairs_and_half_ties() {
        // x = {1, 3}, y = {2, 3}: pairs (1,2) lose, (1,3) lose, (3,2) win, (3,3) tie.
        assert_eq!(
            probability_of_improvement(&[1.0, 3.0], &[2.0, 3.0]),
            1.5 / 4.0
        );
        assert_eq!(probability_of_improvement(&[5.0], &[1.0, 2.0]), 1.0);
        let ci = probability_of_improvement_ci(&[3.0, 4.0, 5.0, 6.0], &[1.0, 2.0, 3.5, 0.0]);
        assert!(
            ci.low <= ci.mean && ci.mean <= ci.high && ci.high <= 1.0,
            "{ci:?}"
        );
    }

    #[test]
    fn iqm_interval_brackets_the_trimmed_mean() {
        // 10 runs: the middle six (2..8 after sorting) are averaged, as scipy's trim_mean(0.25).
        let xs = [9.0, 1.0, 8.0, 2.0, 7.0, 3.0, 6.0, 4.0, 5.0, 100.0];
        let ci = iqm_ci(&xs);
        assert_eq!(ci.mean, (3.0 + 4.0 + 5.0 + 6.0 + 7.0 + 8.0) / 6.0);
        assert!(
            ci.low < ci.mean && ci.mean < ci.high && ci.high < 100.0,
            "{ci:?}"
        );
    }

    #[test]
    fn profiles_fall_from_one_to_zero() {
        let xs = [1.0, 2.0, 3.0, 4.0];
        let taus = profile_thresholds(&[&xs, &[0.0]], 5);
        assert_eq!(taus, vec![0.0, 1.0, 2.0, 3.0, 4.0]);
        assert_eq!(
            performance_profile(&xs, &taus),
            vec![1.0, 0.75, 0.5, 0.25, 0.0]
        );
    }
}
