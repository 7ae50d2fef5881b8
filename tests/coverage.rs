//! The actual coverage of every interval estimator used over seeds, on skewed, heavy-tailed
//! and two-point data at n = 5, 10, 20, checked against the validity table that decides which
//! estimator a value may use (`stats::interval::VALIDITY`): where the table allows an estimator
//! its coverage is within 2.5 points of 95%, and where the coverage misses the table refuses it
//! (so `seed_interval` gives no interval rather than a misleading one).

use rand::RngExt;
use rlbook::rng::{self, Rng, standard_normal};
use rlbook::stats::interval::{Estimator, Shape, estimate, is_valid, seed_interval_as};

/// Replications per cell: the Monte-Carlo standard error of a 95% coverage is
/// √(0.95 · 0.05 / 4000) ≈ 0.34 points, a seventh of the 2.5-point tolerance.
const REPS: usize = 4000;
const NOMINAL: f64 = 0.95;
const TOLERANCE: f64 = 0.025;
const SIZES: [usize; 3] = [5, 10, 20];

/// The simulated distributions of one number per seed.
#[derive(Debug, Clone, Copy)]
enum Family {
    /// Student t with 3 degrees of freedom: symmetric, infinite kurtosis; mean 0.
    T3,
    /// Success/failure returns: −20 with probability 0.3, −150 otherwise (bimodal outcomes
    /// of a deep-RL seed), read as numbers.
    TwoPoint,
    /// Lognormal(0, 0.5): skewness 1.75; mean e^0.125.
    MildLognormal,
    /// Lognormal(0, 1): skewness 6.2; mean e^0.5.
    Lognormal,
    /// Pareto with shape 3 and scale 1: skewed with a heavy right tail; mean 1.5.
    Pareto3,
}

impl Family {
    fn draw(self, r: &mut Rng) -> f64 {
        match self {
            Family::T3 => {
                let chi: f64 = (0..3).map(|_| standard_normal(r).powi(2)).sum();
                standard_normal(r) / (chi / 3.0).sqrt()
            }
            Family::MildLognormal => (0.5 * standard_normal(r)).exp(),
            Family::TwoPoint => {
                if r.random::<f64>() < 0.3 {
                    -20.0
                } else {
                    -150.0
                }
            }
            Family::Lognormal => standard_normal(r).exp(),
            Family::Pareto3 => (1.0 - r.random::<f64>()).powf(-1.0 / 3.0),
        }
    }

    fn mean(self) -> f64 {
        match self {
            Family::T3 => 0.0,
            Family::MildLognormal => 0.125f64.exp(),
            Family::TwoPoint => 0.3 * -20.0 + 0.7 * -150.0,
            Family::Lognormal => 0.5f64.exp(),
            Family::Pareto3 => 1.5,
        }
    }

    /// The population's interquartile mean (the mean between its 25% and 75% quantiles), for
    /// the families the IQM interval is checked on.
    fn iqm(self) -> f64 {
        match self {
            Family::T3 => 0.0,
            // 45% of the middle half at −150, 5% at −20.
            Family::TwoPoint => (0.45 * -150.0 + 0.05 * -20.0) / 0.5,
            _ => unreachable!("the IQM interval is checked on the continuous families"),
        }
    }

    /// The shape a value made from such data has: the strongly skewed families are what a
    /// caller must declare as skewed.
    fn shape(self) -> Shape {
        match self {
            Family::T3 | Family::TwoPoint => Shape::Continuous,
            Family::MildLognormal | Family::Lognormal | Family::Pareto3 => Shape::Skewed,
        }
    }
}

fn simulated_coverage(est: Estimator, fam: Family, n: usize) -> f64 {
    let mut r = rng::stream(n as u64, &format!("coverage-{fam:?}-{est:?}"));
    let mu = if est == Estimator::IqmBootstrap {
        fam.iqm()
    } else {
        fam.mean()
    };
    let hits = (0..REPS)
        .filter(|_| {
            let xs: Vec<f64> = (0..n).map(|_| fam.draw(&mut r)).collect();
            let ci = estimate(est, &xs);
            ci.low <= mu && mu <= ci.high
        })
        .count();
    hits as f64 / REPS as f64
}

/// The exact coverage of an interval of a share of seeds: the binomial probability of every k
/// whose interval contains p.
fn exact_binary_coverage(est: Estimator, p: f64, n: usize) -> f64 {
    let mut total = 0.0;
    let mut choose = 1.0;
    for k in 0..=n {
        if k > 0 {
            choose *= (n - k + 1) as f64 / k as f64;
        }
        let xs: Vec<f64> = (0..n).map(|i| f64::from(u8::from(i < k))).collect();
        let ci = estimate(est, &xs);
        if ci.low <= p && p <= ci.high {
            total += choose * p.powi(k as i32) * (1.0 - p).powi((n - k) as i32);
        }
    }
    total
}

fn covers(c: f64) -> bool {
    (c - NOMINAL).abs() <= TOLERANCE
}

/// For a share of n seeds the coverage can take only the values of sums of binomial
/// probabilities: at n = 10 and p = 0.5 an interval covering k = 2..8 covers 97.85% and one
/// covering k = 3..7 covers 89.1%, nothing in between. So a binary estimator is held to never
/// under-cover by more than the tolerance (over-covering is the price of discreteness).
fn covers_at_least(c: f64) -> bool {
    c >= NOMINAL - TOLERANCE
}

/// Every estimator on every family of its shape at every n: the table allows it exactly where
/// its coverage is within tolerance on all of them.
fn check(
    est: Estimator,
    shape: Shape,
    coverage_by_n: &[(usize, Vec<(String, f64)>)],
    ok: fn(f64) -> bool,
) {
    for (n, cells) in coverage_by_n {
        let all = cells.iter().all(|(_, c)| ok(*c));
        let allowed = is_valid(est, shape, *n);
        assert_eq!(
            allowed, all,
            "{est:?} on {shape:?} data at n = {n}: table says {allowed}, coverage {cells:?}"
        );
        if !allowed {
            // Refused: seed_interval never picks it there.
            let xs = vec![1.0; *n];
            if let Ok(si) = seed_interval_as(&xs, shape) {
                assert_ne!(si.estimator, est);
            }
        }
    }
}

#[test]
fn continuous_and_skewed_estimators_cover_where_the_table_allows_them() {
    for est in [Estimator::StudentT, Estimator::PercentileBootstrap] {
        for (shape, families) in [
            (Shape::Continuous, vec![Family::T3, Family::TwoPoint]),
            (
                Shape::Skewed,
                vec![Family::MildLognormal, Family::Lognormal, Family::Pareto3],
            ),
        ] {
            let table: Vec<(usize, Vec<(String, f64)>)> = SIZES
                .iter()
                .map(|&n| {
                    let cells = families
                        .iter()
                        .map(|&f| {
                            assert_eq!(f.shape(), shape);
                            (format!("{f:?}"), simulated_coverage(est, f, n))
                        })
                        .collect();
                    (n, cells)
                })
                .collect();
            check(est, shape, &table, covers);
        }
    }
}

#[test]
fn the_iqm_interval_covers_where_the_table_allows_it() {
    let est = Estimator::IqmBootstrap;
    let table: Vec<(usize, Vec<(String, f64)>)> = SIZES
        .iter()
        .map(|&n| {
            let cells = [Family::T3, Family::TwoPoint]
                .iter()
                .map(|&f| (format!("{f:?}"), simulated_coverage(est, f, n)))
                .collect();
            (n, cells)
        })
        .collect();
    check(est, Shape::Continuous, &table, covers);
}

#[test]
fn share_of_seeds_intervals_cover_where_the_table_allows_them() {
    for est in [Estimator::AgrestiCoull, Estimator::StudentT] {
        let table: Vec<(usize, Vec<(String, f64)>)> = SIZES
            .iter()
            .map(|&n| {
                let cells = [0.1, 0.3, 0.5]
                    .iter()
                    .map(|&p| (format!("p = {p}"), exact_binary_coverage(est, p, n)))
                    .collect();
                (n, cells)
            })
            .collect();
        check(est, Shape::Binary, &table, covers_at_least);
    }
}

/// The probability of improvement of X over Y, both of a family (Y shifted by `shift`), with
/// its bootstrap interval: the population value is estimated from 400,000 pairs.
fn poi_coverage(fam: Family, shift: f64, n: usize) -> f64 {
    use rlbook::stats::rliable::{probability_of_improvement, probability_of_improvement_ci};
    let mut r = rng::stream(n as u64, &format!("poi-{fam:?}"));
    let mut truth = 0.0;
    let pairs = 400_000;
    for _ in 0..pairs {
        let (x, y) = (fam.draw(&mut r), fam.draw(&mut r) + shift);
        truth += if x > y {
            1.0
        } else if x == y {
            0.5
        } else {
            0.0
        };
    }
    truth /= pairs as f64;
    let reps = 2000;
    let hits = (0..reps)
        .filter(|_| {
            let x: Vec<f64> = (0..n).map(|_| fam.draw(&mut r)).collect();
            let y: Vec<f64> = (0..n).map(|_| fam.draw(&mut r) + shift).collect();
            let ci = probability_of_improvement_ci(&x, &y);
            assert!((ci.mean - probability_of_improvement(&x, &y)).abs() < 1e-12);
            ci.low <= truth && truth <= ci.high
        })
        .count();
    hits as f64 / reps as f64
}

/// 2,000 replications here (standard error 0.49 points): each draws 2,000 resamples of two
/// samples, and the table's decision is far from the tolerance's edge either way.
#[test]
fn the_probability_of_improvement_interval_covers_where_the_table_allows_it() {
    let est = Estimator::PoiBootstrap;
    let table: Vec<(usize, Vec<(String, f64)>)> = SIZES
        .iter()
        .map(|&n| {
            let cells = vec![
                ("T3, shift 1".to_string(), poi_coverage(Family::T3, -1.0, n)),
                (
                    "TwoPoint, shift 0".to_string(),
                    poi_coverage(Family::TwoPoint, 0.0, n),
                ),
            ];
            (n, cells)
        })
        .collect();
    check(est, Shape::Continuous, &table, covers);
}
