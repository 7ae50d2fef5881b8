//! Two-sample comparisons of means: Welch's t-test, a permutation test and a bootstrap interval
//! of the difference. Used to compare our seeds with a peer implementation's seeds.

use super::{Interval, mean, quantile};
use crate::rng::{self, Rng};
use rand::RngExt;
use rand::seq::SliceRandom;
use serde::Serialize;

/// Welch's unequal-variance t-test of mean(a) = mean(b).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Welch {
    /// t statistic, (mean a − mean b) / √(s²_a/n_a + s²_b/n_b).
    pub t: f64,
    /// Welch–Satterthwaite degrees of freedom.
    pub df: f64,
    /// Two-sided p-value in [0, 1].
    pub p: f64,
}

/// Welch's t-test; `None` if either sample has fewer than two values or both have zero
/// variance.
pub fn welch_t_test(a: &[f64], b: &[f64]) -> Option<Welch> {
    if a.len() < 2 || b.len() < 2 {
        return None;
    }
    let (na, nb) = (a.len() as f64, b.len() as f64);
    let (va, vb) = (var(a) / na, var(b) / nb);
    let se2 = va + vb;
    if se2 <= 0.0 {
        return None;
    }
    let t = (mean(a) - mean(b)) / se2.sqrt();
    let df = se2 * se2 / (va * va / (na - 1.0) + vb * vb / (nb - 1.0));
    // Two-sided tail of Student's t: P(|T| > |t|) = I_{df/(df+t²)}(df/2, 1/2).
    let p = reg_inc_beta(df / 2.0, 0.5, df / (df + t * t)).clamp(0.0, 1.0);
    Some(Welch { t, df, p })
}

fn var(xs: &[f64]) -> f64 {
    let m = mean(xs);
    xs.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / (xs.len() - 1) as f64
}

/// ln Γ(x) for x > 0 (Lanczos approximation, g = 7, nine terms; |error| < 1e-13 here).
fn ln_gamma(x: f64) -> f64 {
    const C: [f64; 9] = [
        0.999_999_999_999_809_9,
        676.520_368_121_885_1,
        -1_259.139_216_722_402_8,
        771.323_428_777_653_1,
        -176.615_029_162_140_6,
        12.507_343_278_686_905,
        -0.138_571_095_265_720_12,
        9.984_369_578_019_572e-6,
        1.505_632_735_149_311_6e-7,
    ];
    if x < 0.5 {
        // Reflection keeps the series in its accurate range.
        let pi = std::f64::consts::PI;
        return (pi / crate::math::sin(pi * x)).ln() - ln_gamma(1.0 - x);
    }
    let x = x - 1.0;
    let mut s = C[0];
    for (i, c) in C.iter().enumerate().skip(1) {
        s += c / (x + i as f64);
    }
    let t = x + 7.5;
    0.5 * (2.0 * std::f64::consts::PI).ln() + (x + 0.5) * t.ln() - t + s.ln()
}

/// The regularised incomplete beta function I_x(a, b) for a, b > 0 and x in [0, 1], by its
/// continued fraction (modified Lentz), using the symmetry I_x(a, b) = 1 − I_{1−x}(b, a) where
/// the fraction converges slowly.
pub fn reg_inc_beta(a: f64, b: f64, x: f64) -> f64 {
    if x <= 0.0 {
        return 0.0;
    }
    if x >= 1.0 {
        return 1.0;
    }
    let front =
        (ln_gamma(a + b) - ln_gamma(a) - ln_gamma(b) + a * x.ln() + b * (1.0 - x).ln()).exp();
    if x > (a + 1.0) / (a + b + 2.0) {
        return 1.0 - reg_inc_beta(b, a, 1.0 - x);
    }
    let tiny = 1e-300;
    let (mut c, mut d) = (1.0, 1.0 - (a + b) * x / (a + 1.0));
    if d.abs() < tiny {
        d = tiny;
    }
    d = 1.0 / d;
    let mut f = d;
    for m in 1..500 {
        let m = m as f64;
        for num in [
            m * (b - m) * x / ((a + 2.0 * m - 1.0) * (a + 2.0 * m)),
            -(a + m) * (a + b + m) * x / ((a + 2.0 * m) * (a + 2.0 * m + 1.0)),
        ] {
            d = 1.0 + num * d;
            if d.abs() < tiny {
                d = tiny;
            }
            c = 1.0 + num / c;
            if c.abs() < tiny {
                c = tiny;
            }
            d = 1.0 / d;
            f *= c * d;
        }
        if (c * d - 1.0).abs() < 1e-15 {
            break;
        }
    }
    front * f / a
}

/// Two-sided permutation test of mean(a) = mean(b): the share of `resamples` random
/// relabellings (seeded) whose |difference of means| is at least the observed one, counting the
/// observed labelling itself ((k + 1) / (resamples + 1)), in (0, 1].
pub fn permutation_test(a: &[f64], b: &[f64], resamples: usize, seed: u64) -> f64 {
    let observed = (mean(a) - mean(b)).abs();
    let mut pooled: Vec<f64> = a.iter().chain(b).copied().collect();
    let mut r: Rng = rng::stream(seed, "permutation");
    let na = a.len();
    let mut hits = 0usize;
    for _ in 0..resamples {
        pooled.shuffle(&mut r);
        let d = (mean(&pooled[..na]) - mean(&pooled[na..])).abs();
        // A relative tolerance keeps relabellings with the same sums from missing by rounding.
        if d >= observed * (1.0 - 1e-12) {
            hits += 1;
        }
    }
    (hits + 1) as f64 / (resamples + 1) as f64
}

/// 95% percentile-bootstrap interval of mean(a) − mean(b), resampling each sample on its own
/// (2,000 resamples from a seeded stream).
pub fn bootstrap_diff_ci(a: &[f64], b: &[f64], seed: u64) -> Interval {
    let est = mean(a) - mean(b);
    let mut r: Rng = rng::stream(seed, "bootstrap-diff");
    let mut draw = |xs: &[f64]| {
        let n = xs.len();
        (0..n).map(|_| xs[r.random_range(0..n)]).sum::<f64>() / n as f64
    };
    let diffs: Vec<f64> = (0..super::bootstrap::RESAMPLES)
        .map(|_| draw(a) - draw(b))
        .collect();
    Interval {
        mean: est,
        low: quantile(&diffs, 0.025),
        high: quantile(&diffs, 0.975),
    }
}

/// 95% Welch interval of mean(a) − mean(b) for independent samples: the difference ± the
/// Welch–Satterthwaite t quantile times its standard error (NaN ends with fewer than two values
/// on a side or no spread).
pub fn welch_diff_ci(a: &[f64], b: &[f64]) -> Interval {
    let est = mean(a) - mean(b);
    let nan = Interval {
        mean: est,
        low: f64::NAN,
        high: f64::NAN,
    };
    if a.len() < 2 || b.len() < 2 {
        return nan;
    }
    let (va, vb) = (var(a) / a.len() as f64, var(b) / b.len() as f64);
    let se2 = va + vb;
    if se2 <= 0.0 {
        return nan;
    }
    let df = se2 * se2 / (va * va / (a.len() - 1) as f64 + vb * vb / (b.len() - 1) as f64);
    let half = super::onesided::t_quantile(0.975, df) * se2.sqrt();
    Interval {
        mean: est,
        low: est - half,
        high: est + half,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn incomplete_beta_matches_known_values() {
        // I_x(1, 1) = x; I_x(a, 1) = x^a; t-distribution with 1 df is Cauchy:
        // P(|T| > 1) = 0.5.
        assert!((reg_inc_beta(1.0, 1.0, 0.3) - 0.3).abs() < 1e-12);
        assert!((reg_inc_beta(2.5, 1.0, 0.4) - 0.4f64.powf(2.5)).abs() < 1e-12);
        assert!((reg_inc_beta(0.5, 0.5, 0.5) - 0.5).abs() < 1e-12);
    }

    #[test]
    fn welch_matches_scipy() {
        // Welch's formulas in NumPy, the p-value from mpmath.betainc (50-digit arithmetic).
        let w = welch_t_test(
            &[1.0, 2.0, 3.0, 4.0, 5.0],
            &[2.0, 4.0, 6.0, 8.0, 10.0, 12.0],
        )
        .unwrap();
        assert!((w.t + 2.376_354_103_144_018).abs() < 1e-9, "{w:?}");
        assert!((w.df - 6.972_255_729_794_934).abs() < 1e-6, "{w:?}");
        assert!((w.p - 0.049_284_338_206_730_5).abs() < 1e-6, "{w:?}");
    }

    #[test]
    fn permutation_test_separates_and_does_not() {
        let a = [1.0, 1.1, 0.9, 1.05, 0.95, 1.02];
        let b = [3.0, 3.1, 2.9, 3.05, 2.95, 3.02];
        assert!(permutation_test(&a, &b, 2000, 1) < 0.01);
        let c = [1.0, 3.0, 2.0, 2.5, 1.5, 2.2];
        let d = [2.0, 1.2, 2.8, 1.9, 2.1, 2.4];
        assert!(permutation_test(&c, &d, 2000, 1) > 0.3);
        let ci = bootstrap_diff_ci(&a, &b, 2);
        assert!(ci.low < -1.9 && ci.high > -2.1 && ci.high < -1.8);
        let w = welch_diff_ci(&a, &b);
        assert!(w.low < -2.0 && w.high > -2.0 && w.high < -1.8, "{w:?}");
    }
}
