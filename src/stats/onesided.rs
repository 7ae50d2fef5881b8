//! One-sided tests for the claims a page makes ("A is larger than B", "A is below a reference",
//! "A and B agree within a margin"), chosen to be valid at the sample sizes we run: exact
//! sign-flip and permutation tests where enumeration is affordable, Student's t otherwise, and
//! Holm's step-down adjustment across the claims of one page.

use super::twosample::reg_inc_beta;
use super::{mean, std_dev};
use serde::{Deserialize, Serialize};

/// The largest number of arrangements an exact test enumerates (2^16 sign patterns, or
/// C(na + nb, na) relabellings); above it the t approximation is used.
pub const EXACT_LIMIT: u64 = 1 << 16;

/// Which test produced a p-value.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Method {
    /// Exact sign-flip test of the mean difference (paired or one-sample).
    ExactSignFlip,
    /// One-sample (or paired) Student t-test.
    StudentT,
    /// Exact two-sample permutation test of the difference of means.
    ExactPermutation,
    /// Welch's unequal-variance t-test.
    Welch,
}

impl Method {
    /// How the page names the test.
    pub fn label(self) -> &'static str {
        match self {
            Method::ExactSignFlip => "exact sign-flip test",
            Method::StudentT => "one-sample t-test",
            Method::ExactPermutation => "exact permutation test",
            Method::Welch => "Welch t-test",
        }
    }
}

/// A one-sided p-value and the test that gave it.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PValue {
    /// P(statistic at least as large as observed | no effect), in (0, 1].
    pub p: f64,
    /// The test.
    pub method: Method,
}

/// Upper tail P(T > t) of Student's t with `df` degrees of freedom.
pub fn t_upper_tail(t: f64, df: f64) -> f64 {
    let two_sided = reg_inc_beta(df / 2.0, 0.5, df / (df + t * t));
    if t >= 0.0 {
        0.5 * two_sided
    } else {
        1.0 - 0.5 * two_sided
    }
}

/// The `q` quantile of Student's t with `df` degrees of freedom (q in (0, 1)), by bisection on
/// [`t_upper_tail`] to 1e-12.
pub fn t_quantile(q: f64, df: f64) -> f64 {
    let (mut lo, mut hi) = (-1e4, 1e4);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if 1.0 - t_upper_tail(mid, df) < q {
            lo = mid;
        } else {
            hi = mid;
        }
        if hi - lo < 1e-12 {
            break;
        }
    }
    0.5 * (lo + hi)
}

/// The Student-t 95% interval of the mean of `xs` (degenerate for fewer than two values).
pub fn t_mean_ci(xs: &[f64]) -> super::Interval {
    let n = xs.len();
    let m = mean(xs);
    if n < 2 {
        return super::Interval {
            mean: m,
            low: m,
            high: m,
        };
    }
    let half = t_quantile(0.975, (n - 1) as f64) * std_dev(xs) / (n as f64).sqrt();
    super::Interval {
        mean: m,
        low: m - half,
        high: m + half,
    }
}

/// Is mean(xs) > mu? Exact sign-flip test of xs − mu when 2^n is small enough, else the
/// one-sample t-test. A sample with no spread gives p = 0 when every value is above mu (and 1
/// otherwise) only through the exact test; the t-test needs spread.
pub fn greater_than(xs: &[f64], mu: f64) -> PValue {
    let d: Vec<f64> = xs.iter().map(|x| x - mu).collect();
    let n = d.len();
    if n == 0 {
        return PValue {
            p: 1.0,
            method: Method::ExactSignFlip,
        };
    }
    if n < 64 && (1u64 << n) <= EXACT_LIMIT {
        let observed: f64 = d.iter().sum();
        let total = 1u64 << n;
        let mut hits = 0u64;
        for mask in 0..total {
            let s: f64 = d
                .iter()
                .enumerate()
                .map(|(i, x)| {
                    if mask >> i & 1 == 1 {
                        -x.abs()
                    } else {
                        x.abs()
                    }
                })
                .sum();
            if s >= observed - 1e-12 * observed.abs().max(1.0) {
                hits += 1;
            }
        }
        return PValue {
            p: hits as f64 / total as f64,
            method: Method::ExactSignFlip,
        };
    }
    let se = std_dev(&d) / (n as f64).sqrt();
    let p = if se > 0.0 {
        t_upper_tail(mean(&d) / se, (n - 1) as f64)
    } else if mean(&d) > 0.0 {
        0.0
    } else {
        1.0
    };
    PValue {
        p,
        method: Method::StudentT,
    }
}

/// Is mean(a) > mean(b) for paired samples (same seeds)? The one-sample test of a − b > 0.
pub fn paired_greater(a: &[f64], b: &[f64]) -> PValue {
    assert_eq!(a.len(), b.len(), "paired samples have equal length");
    let d: Vec<f64> = a.iter().zip(b).map(|(x, y)| x - y).collect();
    greater_than(&d, 0.0)
}

/// C(n, k) in floating point: only compared with [`EXACT_LIMIT`], so rounding is harmless.
fn choose(n: u64, k: u64) -> f64 {
    let k = k.min(n - k);
    (0..k).fold(1.0, |c, i| c * (n - i) as f64 / (i + 1) as f64)
}

/// Is mean(a) − mean(b) > shift for independent samples? Exact permutation test of (a − shift)
/// against b when the relabellings are few enough, else Welch's t-test.
pub fn greater(a: &[f64], b: &[f64], shift: f64) -> PValue {
    let a: Vec<f64> = a.iter().map(|x| x - shift).collect();
    let (na, nb) = (a.len(), b.len());
    if na == 0 || nb == 0 {
        return PValue {
            p: 1.0,
            method: Method::ExactPermutation,
        };
    }
    let combos = choose((na + nb) as u64, na as u64);
    if combos <= EXACT_LIMIT as f64 {
        let pooled: Vec<f64> = a.iter().chain(b).copied().collect();
        let total: f64 = pooled.iter().sum();
        let observed: f64 = a.iter().sum();
        let mut hits = 0u64;
        let mut count = 0u64;
        // Enumerate the na-subsets of the pooled sample; the statistic is the subset's sum.
        let n = pooled.len();
        let mut idx: Vec<usize> = (0..na).collect();
        loop {
            let s: f64 = idx.iter().map(|&i| pooled[i]).sum();
            count += 1;
            if s >= observed - 1e-12 * total.abs().max(1.0) {
                hits += 1;
            }
            // Next combination in lexicographic order.
            let mut i = na;
            while i > 0 && idx[i - 1] == n - na + i - 1 {
                i -= 1;
            }
            if i == 0 {
                break;
            }
            idx[i - 1] += 1;
            for j in i..na {
                idx[j] = idx[j - 1] + 1;
            }
        }
        return PValue {
            p: hits as f64 / count as f64,
            method: Method::ExactPermutation,
        };
    }
    let var = |xs: &[f64]| std_dev(xs).powi(2) / xs.len() as f64;
    let (va, vb) = (var(&a), var(b));
    let se2 = va + vb;
    let diff = mean(&a) - mean(b);
    let p = if se2 > 0.0 {
        let df = se2 * se2 / (va * va / (na as f64 - 1.0) + vb * vb / (nb as f64 - 1.0));
        t_upper_tail(diff / se2.sqrt(), df)
    } else if diff > 0.0 {
        0.0
    } else {
        1.0
    };
    PValue {
        p,
        method: Method::Welch,
    }
}

/// Two one-sided tests of |mean(a) − mean(b)| < margin (independent samples): the larger of
/// the two one-sided p-values.
pub fn equivalent(a: &[f64], b: &[f64], margin: f64) -> PValue {
    // mean(a) − mean(b) > −margin  and  mean(b) − mean(a) > −margin.
    let lower = greater(a, b, -margin);
    let upper = greater(b, a, -margin);
    if lower.p >= upper.p { lower } else { upper }
}

/// Holm's step-down adjustment of `ps`, in their order: each adjusted p is at least the raw
/// one, and the family-wise error over the set is controlled.
pub fn holm(ps: &[f64]) -> Vec<f64> {
    let m = ps.len();
    let mut order: Vec<usize> = (0..m).collect();
    order.sort_by(|&i, &j| ps[i].total_cmp(&ps[j]));
    let mut out = vec![0.0; m];
    let mut running: f64 = 0.0;
    for (rank, &i) in order.iter().enumerate() {
        let adj = ((m - rank) as f64 * ps[i]).min(1.0);
        running = running.max(adj);
        out[i] = running;
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sign_flip_is_exact() {
        // All five differences positive: only the observed pattern reaches the sum, p = 1/32.
        let p = greater_than(&[1.0, 2.0, 3.0, 4.0, 5.0], 0.0);
        assert_eq!(p.method, Method::ExactSignFlip);
        assert!((p.p - 1.0 / 32.0).abs() < 1e-15);
        // Centred at the median: half the patterns or more reach it.
        assert!(greater_than(&[1.0, 2.0, 3.0, 4.0, 5.0], 3.0).p >= 0.5);
    }

    #[test]
    fn permutation_counts_every_split() {
        // a = {3, 4}, b = {1, 2}: only the observed split of C(4, 2) = 6 has sum 7.
        let p = greater(&[3.0, 4.0], &[1.0, 2.0], 0.0);
        assert_eq!(p.method, Method::ExactPermutation);
        assert!((p.p - 1.0 / 6.0).abs() < 1e-15);
        assert!(greater(&[1.0, 2.0], &[3.0, 4.0], 0.0).p > 0.99);
    }

    #[test]
    fn large_samples_use_t_and_agree_with_the_normal_tail() {
        let a: Vec<f64> = (0..40).map(|i| (i % 7) as f64).collect();
        let p = greater_than(&a, 3.0);
        assert_eq!(p.method, Method::StudentT);
        assert!(p.p > 0.3 && p.p < 0.7, "{p:?}");
        // t = 2 with 1000 df is close to the normal tail 0.02275.
        assert!((t_upper_tail(2.0, 1000.0) - 0.02291).abs() < 2e-4);
        assert!((t_upper_tail(-2.0, 1000.0) - (1.0 - 0.02291)).abs() < 2e-4);
    }

    #[test]
    fn t_quantiles_match_tables() {
        // Student t 97.5% points: 2.776 (4 df), 2.262 (9 df), 1.984 (99 df).
        assert!((t_quantile(0.975, 4.0) - 2.776_445).abs() < 1e-5);
        assert!((t_quantile(0.975, 9.0) - 2.262_157).abs() < 1e-5);
        assert!((t_quantile(0.975, 99.0) - 1.984_217).abs() < 1e-5);
    }

    #[test]
    fn holm_matches_hand_computation() {
        let adj = holm(&[0.01, 0.04, 0.03]);
        assert!((adj[0] - 0.03).abs() < 1e-15);
        assert!((adj[2] - 0.06).abs() < 1e-15);
        assert!((adj[1] - 0.06).abs() < 1e-15);
    }

    #[test]
    fn equivalence_needs_a_margin_wider_than_the_noise() {
        let a = [1.0, 1.1, 0.9, 1.05, 0.95, 1.0, 1.02, 0.98];
        let b = [1.01, 1.09, 0.91, 1.04, 0.96, 1.0, 1.03, 0.97];
        assert!(equivalent(&a, &b, 0.2).p < 0.05);
        assert!(equivalent(&a, &b, 0.001).p > 0.05);
    }
}
