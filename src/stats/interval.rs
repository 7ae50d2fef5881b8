//! Intervals over seeds (one number per seed), chosen by a validity table.
//!
//! Which estimator may give a 95% interval at a given number of seeds is not a matter of
//! taste: at n = 5 or 10 the percentile bootstrap covers far less than 95%, and the Student-t
//! interval breaks down on success/failure data. [`VALIDITY`] records, per estimator, the
//! smallest n at which its simulated coverage (`tests/suite/coverage.rs`) lies within 2.5 points of
//! nominal on skewed, heavy-tailed and two-point data of the kind it is used for. A value is
//! made through [`seed_interval`], which consults the table and refuses an interval (rather than
//! print a misleading one) where no estimator is valid.

use super::Interval;
use super::onesided::t_mean_ci;
use serde::{Deserialize, Serialize};

/// An interval estimator of the mean of one number per seed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Estimator {
    /// Mean ± t(0.975, n − 1) standard errors.
    StudentT,
    /// The 2.5% and 97.5% quantiles of resampled means (the earlier default of this project).
    PercentileBootstrap,
    /// Agresti–Coull interval of a share of seeds (each seed a success or a failure): the Wald
    /// interval after adding z²/2 successes and z²/2 failures.
    AgrestiCoull,
    /// rliable's interquartile mean with its percentile stratified-bootstrap interval (of the
    /// population's interquartile mean, not of the mean).
    IqmBootstrap,
    /// rliable's probability of improvement with its percentile bootstrap interval, each
    /// variant resampled on its own (two samples: see `rliable::probability_of_improvement_ci`).
    PoiBootstrap,
    /// Newcombe's score-type interval of the probability of improvement (Hanley–McNeil
    /// variance with his small-sample N*; `rliable::probability_of_improvement_newcombe`).
    PoiNewcombe,
    /// DeLong's variance of the probability of improvement, Wald on the logit scale with a t
    /// quantile (`rliable::probability_of_improvement_delong`).
    PoiDeLong,
}

impl Estimator {
    /// How a page names the interval.
    pub fn label(self) -> &'static str {
        match self {
            Estimator::StudentT => "Student-t 95% interval",
            Estimator::PercentileBootstrap => "percentile-bootstrap 95% interval",
            Estimator::AgrestiCoull => "Agresti–Coull 95% interval over seeds",
            Estimator::IqmBootstrap => "stratified-bootstrap 95% interval",
            Estimator::PoiBootstrap => "bootstrap 95% interval of the probability of improvement",
            Estimator::PoiNewcombe => "Newcombe's 95% interval of the probability of improvement",
            Estimator::PoiDeLong => "DeLong logit 95% interval of the probability of improvement",
        }
    }
}

/// What kind of per-seed numbers an estimator is applied to. [`Shape::of`] reads the first
/// three from the data; a section declares the others where it knows them (a time to an event
/// is skewed however its ten values happen to fall).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Shape {
    /// Every seed is 0 or 1 (a success flag): the interval is of the share of seeds.
    Binary,
    /// Exactly two distinct values that are not 0 and 1 (a success or a failure read as a
    /// return): an interval needs the outcome declared as a success flag, since from the numbers
    /// alone a seed set without a single success cannot be told from a constant.
    TwoPoint,
    /// A rare outcome: at least half the seeds sit at the smallest (or the largest) value and the
    /// rest are spread (a share of goal episodes that is zero in most seeds), or every seed has
    /// the same value that is not a flag. No interval of the mean is valid for them at n ≤ 100.
    PointMass,
    /// Any other real numbers: a per-seed statistic that is roughly symmetric or bimodal
    /// (returns of bounded episodes, shares of episodes).
    Continuous,
    /// Right-skewed numbers (times to an event, counts of rare events): declared by the
    /// caller, never inferred; no interval of the mean is valid for them at n ≤ 20.
    Skewed,
}

impl Shape {
    /// The shape of `xs` as far as the data show it: binary when every value is exactly 0 or 1;
    /// two-point with exactly two distinct values; a point mass when the most frequent value is
    /// the smallest or the largest and holds at least half the seeds (or every seed); else
    /// continuous. Skewness is not inferred (ten values cannot show it reliably).
    pub fn of(xs: &[f64]) -> Shape {
        if xs.is_empty() {
            return Shape::Continuous;
        }
        if xs.iter().all(|&x| x == 0.0 || x == 1.0) {
            return Shape::Binary;
        }
        let mut v = xs.to_vec();
        v.sort_by(f64::total_cmp);
        let (lo, hi) = (v[0], v[v.len() - 1]);
        let mut distinct = 1;
        for w in v.windows(2) {
            if w[0] != w[1] {
                distinct += 1;
            }
        }
        if distinct == 2 {
            return Shape::TwoPoint;
        }
        let at = |x: f64| v.iter().filter(|&&y| y == x).count();
        if 2 * at(lo).max(at(hi)) >= v.len() {
            return Shape::PointMass;
        }
        Shape::Continuous
    }

    /// Why a value of this shape has no interval, for its method text.
    pub fn why_no_interval(self) -> &'static str {
        match self {
            Shape::Binary | Shape::Continuous => {
                "too few seeds for an interval whose simulated coverage is within 2.5 points of 95%"
            }
            Shape::TwoPoint => {
                "the seeds take only two values; an interval of the mean of a two-valued outcome misses 95% by more than 2.5 points when one outcome is rare (simulated)"
            }
            Shape::PointMass => {
                "at least half the seeds sit at one extreme value (a rare outcome); no interval of the mean covered within 2.5 points of 95% on such data in simulation at 5 to 100 seeds"
            }
            Shape::Skewed => {
                "the per-seed numbers are strongly skewed; no interval of the mean covered within 2.5 points of 95% on such data in simulation at 5 to 100 seeds"
            }
        }
    }
}

/// One row of the validity table: `estimator` may be used on `shape` data from `min_n` seeds
/// on (`None`: never).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Validity {
    /// The estimator.
    pub estimator: Estimator,
    /// The data it is applied to.
    pub shape: Shape,
    /// Smallest number of seeds at which its coverage was measured within 2.5 points of 95%.
    pub min_n: Option<usize>,
}

/// The validity table, in order of preference. Measured by `tests/suite/coverage.rs` at n = 5, 10,
/// 20, which fails when a row allows an estimator where the simulation shows it missing 95% by
/// more than 2.5 points, and when a row refuses one that the simulation shows valid.
/// Continuous data are t with 3 df (heavy tails) and a bimodal normal mixture (30% of seeds
/// near one return, 70% near another); two-point data are success/failure returns with success
/// probability 0.3, 0.1 and 0.05; point-mass data are rare successes (a seed is 0 with
/// probability 0.9 or 0.95, else uniform on [0.2, 1]); skewed data are lognormal with σ = 0.5,
/// 1 and 1.5 and Pareto with shape 3. On the last three shapes no interval of the mean reaches
/// 92.5% at n ≤ 20, nor the Student-t interval at n = 100 (88–92%). Binary data are success flags with probability 0.05, 0.1, 0.3 and 0.5, held
/// to at least 92.5% (discreteness forces over-coverage at some p). rliable's IQM interval is
/// checked against the population IQM: valid from 10 runs on continuous and skewed data, and
/// refused on two-point and point-mass data, where its interval is often a single point and
/// covers 100% or misses. The probability of improvement is checked against the population
/// P(X > Y) on heavy tails shifted by 1 and 2 and on tied success/failure scores: rliable's
/// percentile bootstrap covers 74–94% (refused at every n), DeLong's logit interval over-covers
/// at 5 and 10 runs (98–99.9%; within tolerance from 20), Newcombe's score interval covers 93.8–94.8% on the continuous cases (at least
/// 97% with ties) from 5 runs a side.
pub const VALIDITY: &[Validity] = &[
    Validity {
        estimator: Estimator::AgrestiCoull,
        shape: Shape::Binary,
        min_n: Some(10),
    },
    Validity {
        estimator: Estimator::StudentT,
        shape: Shape::Continuous,
        min_n: Some(10),
    },
    Validity {
        estimator: Estimator::IqmBootstrap,
        shape: Shape::Continuous,
        min_n: Some(10),
    },
    Validity {
        estimator: Estimator::IqmBootstrap,
        shape: Shape::TwoPoint,
        min_n: None,
    },
    Validity {
        estimator: Estimator::IqmBootstrap,
        shape: Shape::PointMass,
        min_n: None,
    },
    Validity {
        estimator: Estimator::PoiBootstrap,
        shape: Shape::Continuous,
        min_n: None,
    },
    Validity {
        estimator: Estimator::PoiNewcombe,
        shape: Shape::Continuous,
        min_n: Some(5),
    },
    Validity {
        estimator: Estimator::PoiDeLong,
        shape: Shape::Continuous,
        min_n: Some(20),
    },
    Validity {
        estimator: Estimator::PercentileBootstrap,
        shape: Shape::Continuous,
        min_n: None,
    },
    Validity {
        estimator: Estimator::StudentT,
        shape: Shape::Binary,
        min_n: None,
    },
    Validity {
        estimator: Estimator::PercentileBootstrap,
        shape: Shape::Binary,
        min_n: None,
    },
    Validity {
        estimator: Estimator::StudentT,
        shape: Shape::TwoPoint,
        min_n: None,
    },
    Validity {
        estimator: Estimator::PercentileBootstrap,
        shape: Shape::TwoPoint,
        min_n: None,
    },
    Validity {
        estimator: Estimator::StudentT,
        shape: Shape::PointMass,
        min_n: None,
    },
    Validity {
        estimator: Estimator::PercentileBootstrap,
        shape: Shape::PointMass,
        min_n: None,
    },
    Validity {
        estimator: Estimator::StudentT,
        shape: Shape::Skewed,
        min_n: None,
    },
    Validity {
        estimator: Estimator::PercentileBootstrap,
        shape: Shape::Skewed,
        min_n: None,
    },
    Validity {
        estimator: Estimator::IqmBootstrap,
        shape: Shape::Skewed,
        min_n: Some(10),
    },
];

/// Whether the table allows `estimator` on `shape` data at `n` seeds.
pub fn is_valid(estimator: Estimator, shape: Shape, n: usize) -> bool {
    VALIDITY
        .iter()
        .any(|v| v.estimator == estimator && v.shape == shape && v.min_n.is_some_and(|m| n >= m))
}

/// An interval over seeds and the estimator that made it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SeedInterval {
    /// The mean and its 95% interval.
    pub interval: Interval,
    /// The estimator.
    pub estimator: Estimator,
}

/// Why no interval was made.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Refused {
    /// The number of seeds.
    pub n: usize,
    /// Their shape.
    pub shape: Shape,
}

impl std::fmt::Display for Refused {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "no interval at n = {}: {}",
            self.n,
            self.shape.why_no_interval()
        )
    }
}

/// The 95% interval of the mean of `xs` by the first estimator the validity table allows for
/// their shape ([`Shape::of`]) and number, or the refusal when none does.
pub fn seed_interval(xs: &[f64]) -> Result<SeedInterval, Refused> {
    seed_interval_as(xs, Shape::of(xs))
}

/// [`seed_interval`] for data the caller declares to be of `shape` (e.g. [`Shape::Skewed`]).
pub fn seed_interval_as(xs: &[f64], shape: Shape) -> Result<SeedInterval, Refused> {
    let n = xs.len();
    VALIDITY
        .iter()
        .filter(|v| {
            !matches!(
                v.estimator,
                Estimator::IqmBootstrap
                    | Estimator::PoiBootstrap
                    | Estimator::PoiNewcombe
                    | Estimator::PoiDeLong
            )
        })
        .find(|v| v.shape == shape && v.min_n.is_some_and(|m| n >= m))
        .map(|v| SeedInterval {
            interval: estimate(v.estimator, xs),
            estimator: v.estimator,
        })
        .ok_or(Refused { n, shape })
}

/// The interquartile mean of `xs` with rliable's stratified-bootstrap interval where the
/// validity table allows it, or the refusal.
pub fn iqm_interval(xs: &[f64]) -> Result<Interval, Refused> {
    let shape = Shape::of(xs);
    if is_valid(Estimator::IqmBootstrap, shape, xs.len()) {
        Ok(super::rliable::iqm_ci(xs))
    } else {
        Err(Refused { n: xs.len(), shape })
    }
}

/// The probability that a run of `x` beats a run of `y` with the first interval the validity
/// table allows at the smaller sample's size, or the refusal. The statistic is one of ranks, so
/// its rows are under [`Shape::Continuous`] whatever the scores look like; the coverage test's
/// cases include heavy tails and success/failure scores that tie in most pairs.
pub fn poi_interval(x: &[f64], y: &[f64]) -> Result<SeedInterval, Refused> {
    use super::rliable::{
        probability_of_improvement_ci, probability_of_improvement_delong,
        probability_of_improvement_newcombe,
    };
    let n = x.len().min(y.len());
    VALIDITY
        .iter()
        .filter(|v| {
            matches!(
                v.estimator,
                Estimator::PoiBootstrap | Estimator::PoiNewcombe | Estimator::PoiDeLong
            )
        })
        .find(|v| v.min_n.is_some_and(|m| n >= m))
        .map(|v| SeedInterval {
            interval: match v.estimator {
                Estimator::PoiNewcombe => probability_of_improvement_newcombe(x, y),
                Estimator::PoiDeLong => probability_of_improvement_delong(x, y),
                _ => probability_of_improvement_ci(x, y),
            },
            estimator: v.estimator,
        })
        .ok_or(Refused {
            n,
            shape: Shape::Continuous,
        })
}

/// The interval `estimator` gives for `xs`, whether or not the table allows it (the coverage
/// test needs every one). The bootstrap stream is fixed, so the interval depends on the data
/// alone.
pub fn estimate(estimator: Estimator, xs: &[f64]) -> Interval {
    match estimator {
        Estimator::StudentT => t_mean_ci(xs),
        Estimator::PercentileBootstrap => super::bootstrap_mean_ci(xs, 0),
        Estimator::AgrestiCoull => {
            let k = xs.iter().filter(|&&x| x == 1.0).count();
            agresti_coull(k, xs.len())
        }
        Estimator::IqmBootstrap => super::rliable::iqm_ci(xs),
        // A two-sample estimator has no one-sample interval.
        Estimator::PoiBootstrap | Estimator::PoiNewcombe | Estimator::PoiDeLong => Interval {
            mean: f64::NAN,
            low: f64::NAN,
            high: f64::NAN,
        },
    }
}

/// The two-sided 95% normal quantile.
const Z: f64 = 1.959_963_984_540_054;

/// Agresti–Coull 95% interval of the proportion `k / n`, clipped to [0, 1]; the estimate is
/// the plain share k / n.
pub fn agresti_coull(k: usize, n: usize) -> Interval {
    if n == 0 {
        return Interval {
            mean: f64::NAN,
            low: 0.0,
            high: 1.0,
        };
    }
    let nt = n as f64 + Z * Z;
    let pt = (k as f64 + Z * Z / 2.0) / nt;
    let half = Z * (pt * (1.0 - pt) / nt).sqrt();
    Interval {
        mean: k as f64 / n as f64,
        low: (pt - half).max(0.0),
        high: (pt + half).min(1.0),
    }
}

/// Wilson score 95% interval of the proportion `k / n` (for pooled episode counts, which are
/// many; over seeds the table prefers [`agresti_coull`]).
pub fn wilson(k: usize, n: usize) -> Interval {
    if n == 0 {
        return Interval {
            mean: f64::NAN,
            low: 0.0,
            high: 1.0,
        };
    }
    let (nf, p) = (n as f64, k as f64 / n as f64);
    let denom = 1.0 + Z * Z / nf;
    let centre = (p + Z * Z / (2.0 * nf)) / denom;
    let half = Z * (p * (1.0 - p) / nf + Z * Z / (4.0 * nf * nf)).sqrt() / denom;
    Interval {
        mean: p,
        low: (centre - half).max(0.0),
        high: (centre + half).min(1.0),
    }
}

/// Distribution-free interval of the median: the order statistics x(j) and x(n + 1 − j) with
/// the largest j whose binomial coverage 1 − 2 P(Bin(n, ½) < j) is at least 95%. Exact for
/// any continuous distribution (so it needs no validity row) and fine with infinite values
/// ("never happened"); `None` below 6 values, where even [min, max] covers less than 95%.
/// Returns the interval (estimate: the sample median) and its coverage.
pub fn median_ci(xs: &[f64]) -> Option<(Interval, f64)> {
    let n = xs.len();
    if n < 6 {
        return None;
    }
    let mut v = xs.to_vec();
    v.sort_by(f64::total_cmp);
    // tail[j] = P(Bin(n, 1/2) < j), built from the binomial probabilities.
    let half_n = 0.5f64.powi(n as i32);
    let mut pmf = half_n;
    let mut below = 0.0;
    let mut j = 0;
    for k in 0..n {
        // below = P(B < k + 1) after adding P(B = k).
        if k > 0 {
            pmf *= (n - k + 1) as f64 / k as f64;
        }
        below += pmf;
        if 1.0 - 2.0 * below >= 0.95 {
            j = k + 1;
        } else {
            break;
        }
    }
    let j = j.max(1);
    let mut tail = 0.0;
    let mut pk = half_n;
    for k in 0..j {
        if k > 0 {
            pk *= (n - k + 1) as f64 / k as f64;
        }
        tail += pk;
    }
    let coverage = 1.0 - 2.0 * tail;
    // j = 1 is [min, max], whose coverage 1 − 2^(1−n) is below 95% for n < 6.
    if coverage < 0.95 {
        return None;
    }
    Some((
        Interval {
            mean: super::median(xs),
            low: v[j - 1],
            high: v[n - j],
        },
        coverage,
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn proportion_intervals_match_hand_computation() {
        // 7 of 10: Wilson 95% is [0.3968, 0.8922]; Agresti–Coull p̃ = 8.92/13.84 = 0.6445,
        // half-width 1.96 · √(p̃(1 − p̃)/13.84) = 0.2522.
        let w = wilson(7, 10);
        assert!((w.low - 0.396_8).abs() < 1e-4 && (w.high - 0.892_2).abs() < 1e-4);
        assert_eq!(wilson(0, 10).low, 0.0);
        let a = agresti_coull(7, 10);
        assert!(
            (a.low - 0.392_3).abs() < 1e-3 && (a.high - 0.896_7).abs() < 1e-3,
            "{a:?}"
        );
        assert_eq!(a.mean, 0.7);
    }

    #[test]
    fn median_interval_uses_the_binomial_order_statistics() {
        // n = 10: P(Bin(10, ½) ≤ 1) = 11/1024, so [x(2), x(9)] covers 1 − 22/1024.
        let xs: Vec<f64> = (1..=10).map(f64::from).collect();
        let (ci, cov) = median_ci(&xs).unwrap();
        assert_eq!((ci.low, ci.high, ci.mean), (2.0, 9.0, 5.5));
        assert!((cov - (1.0 - 22.0 / 1024.0)).abs() < 1e-12);
        // n = 6: only [min, max], 1 − 2/64 = 96.9%; n = 5 has none.
        assert_eq!(median_ci(&xs[..6]).unwrap().0.high, 6.0);
        assert!(median_ci(&xs[..5]).is_none());
        let with_never = [
            3.0,
            f64::INFINITY,
            5.0,
            1.0,
            f64::INFINITY,
            2.0,
            4.0,
            8.0,
            9.0,
            7.0,
        ];
        assert_eq!(median_ci(&with_never).unwrap().0.high, f64::INFINITY);
    }

    #[test]
    fn the_table_refuses_where_nothing_is_valid() {
        assert_eq!(
            seed_interval(&[1.0, 2.0, 3.0]),
            Err(Refused {
                n: 3,
                shape: Shape::Continuous
            })
        );
        let ten: Vec<f64> = (0..10).map(f64::from).collect();
        assert_eq!(seed_interval(&ten).unwrap().estimator, Estimator::StudentT);
        let flags = [1.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0];
        assert_eq!(
            seed_interval(&flags).unwrap().estimator,
            Estimator::AgrestiCoull
        );
        assert!(seed_interval(&flags[..5]).is_err());
        assert!(seed_interval_as(&ten, Shape::Skewed).is_err());
        assert!(!is_valid(
            Estimator::PercentileBootstrap,
            Shape::Continuous,
            20
        ));
    }
}
