//! Statistics over seeds: means, intervals chosen by a validity table ([`interval`]), per-step
//! bands for curves, the interquartile mean and rliable's aggregate metrics ([`rliable`]),
//! moving averages, a Welford running mean/variance, one-sided tests for claims
//! ([`onesided`]) and two-sample comparisons of means ([`twosample`]).

mod bands;
mod bootstrap;
pub mod interval;
pub mod onesided;
pub mod rliable;
mod running;
pub mod seeds;
pub mod twosample;

pub use bands::CurveBands;
pub use bootstrap::{Interval, bootstrap_mean_ci, normal_mean_ci};
pub use running::Welford;

/// Arithmetic mean (NaN for an empty slice).
pub fn mean(xs: &[f64]) -> f64 {
    xs.iter().sum::<f64>() / xs.len() as f64
}

/// Sample standard deviation with Bessel's correction (0 for fewer than two values).
pub fn std_dev(xs: &[f64]) -> f64 {
    if xs.len() < 2 {
        return 0.0;
    }
    let m = mean(xs);
    let ss: f64 = xs.iter().map(|x| (x - m) * (x - m)).sum();
    (ss / (xs.len() - 1) as f64).sqrt()
}

/// The `q`-quantile (0 ≤ q ≤ 1) by linear interpolation between order statistics (NumPy's
/// default `linear` method). NaN for an empty slice.
pub fn quantile(xs: &[f64], q: f64) -> f64 {
    if xs.is_empty() {
        return f64::NAN;
    }
    let mut v = xs.to_vec();
    v.sort_by(f64::total_cmp);
    let pos = q.clamp(0.0, 1.0) * (v.len() - 1) as f64;
    let (lo, hi) = (pos.floor() as usize, pos.ceil() as usize);
    v[lo] + (v[hi] - v[lo]) * (pos - lo as f64)
}

/// The median.
pub fn median(xs: &[f64]) -> f64 {
    quantile(xs, 0.5)
}

/// Interquartile mean: the mean of the values between the 25th and 75th percentiles (the
/// middle half after sorting; robust to a few failed seeds).
pub fn iqm(xs: &[f64]) -> f64 {
    let mut v = xs.to_vec();
    v.sort_by(f64::total_cmp);
    let n = v.len();
    let (a, b) = (n / 4, n - n / 4);
    if a >= b {
        return mean(&v);
    }
    mean(&v[a..b])
}

/// Trailing moving average over `window` values (shorter at the start).
pub fn moving_average(xs: &[f64], window: usize) -> Vec<f64> {
    let w = window.max(1);
    let mut out = Vec::with_capacity(xs.len());
    let mut sum = 0.0;
    for i in 0..xs.len() {
        sum += xs[i];
        if i >= w {
            sum -= xs[i - w];
        }
        out.push(sum / (i + 1).min(w) as f64);
    }
    out
}

/// For curves over many runs (`runs[r][t]`, all the same length): per step the mean and a 95%
/// normal-approximation interval of the mean across runs. Bootstrap intervals for every step of
/// a long curve over thousands of runs would cost more than the runs; for n ≥ 30 the two agree
/// closely, and final numbers use [`bootstrap_mean_ci`].
pub fn curve_bands(runs: &[Vec<f64>]) -> Vec<Interval> {
    let len = runs.iter().map(Vec::len).min().unwrap_or(0);
    (0..len)
        .map(|t| {
            let col: Vec<f64> = runs.iter().map(|r| r[t]).collect();
            normal_mean_ci(&col)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn basic_statistics() {
        let xs = [1.0, 2.0, 3.0, 4.0];
        assert_eq!(mean(&xs), 2.5);
        assert!((std_dev(&xs) - 1.2909944487358056).abs() < 1e-15);
        assert_eq!(median(&xs), 2.5);
        assert_eq!(quantile(&xs, 0.0), 1.0);
        assert_eq!(quantile(&xs, 1.0), 4.0);
        assert_eq!(iqm(&[0.0, 1.0, 2.0, 100.0]), 1.5);
        assert_eq!(moving_average(&[1.0, 3.0, 5.0], 2), vec![1.0, 2.0, 4.0]);
    }
}
