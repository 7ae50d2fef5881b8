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
    /// A bimodal continuous outcome: N(−20, 8²) with probability 0.3 (a seed that learns),
    /// N(−150, 15²) otherwise; no two seeds tie.
    Bimodal,
    /// Success/failure returns: −20 with probability `p`, −150 otherwise (the outcome of a
    /// deep-RL seed read as a number), at p = 0.3 and at the rare p = 0.1 and 0.05.
    TwoPoint(f64),
    /// A rare success: 0 with probability 1 − `p`, else uniform on [0.2, 1] (a share of goal
    /// episodes that only the few seeds that learn make positive).
    RareSuccess(f64),
    /// Lognormal(0, 0.5): skewness 1.75; mean e^0.125.
    MildLognormal,
    /// Lognormal(0, 1): skewness 6.2; mean e^0.5.
    Lognormal,
    /// Lognormal(0, 1.5): skewness 33; mean e^1.125.
    StrongLognormal,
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
            Family::Bimodal => {
                if r.random::<f64>() < 0.3 {
                    -20.0 + 8.0 * standard_normal(r)
                } else {
                    -150.0 + 15.0 * standard_normal(r)
                }
            }
            Family::TwoPoint(p) => {
                if r.random::<f64>() < p {
                    -20.0
                } else {
                    -150.0
                }
            }
            Family::RareSuccess(p) => {
                if r.random::<f64>() < p {
                    0.2 + 0.8 * r.random::<f64>()
                } else {
                    0.0
                }
            }
            Family::MildLognormal => (0.5 * standard_normal(r)).exp(),
            Family::Lognormal => standard_normal(r).exp(),
            Family::StrongLognormal => (1.5 * standard_normal(r)).exp(),
            Family::Pareto3 => (1.0 - r.random::<f64>()).powf(-1.0 / 3.0),
        }
    }

    fn mean(self) -> f64 {
        match self {
            Family::T3 => 0.0,
            Family::Bimodal | Family::TwoPoint(_) => {
                let p = if let Family::TwoPoint(p) = self {
                    p
                } else {
                    0.3
                };
                p * -20.0 + (1.0 - p) * -150.0
            }
            Family::RareSuccess(p) => p * 0.6,
            Family::MildLognormal => 0.125f64.exp(),
            Family::Lognormal => 0.5f64.exp(),
            Family::StrongLognormal => 1.125f64.exp(),
            Family::Pareto3 => 1.5,
        }
    }

    /// The population's interquartile mean (the mean between its 25% and 75% quantiles),
    /// estimated from 400,000 draws (its Monte-Carlo error is far below any interval's width).
    fn iqm(self) -> f64 {
        let mut r = rng::stream(0, &format!("population-iqm-{self:?}"));
        let xs: Vec<f64> = (0..400_000).map(|_| self.draw(&mut r)).collect();
        rlbook::stats::iqm(&xs)
    }

    /// The shape a value made from such data has: what [`Shape::of`] reads from a sample that
    /// shows it, or what the section must declare (skewness).
    fn shape(self) -> Shape {
        match self {
            Family::T3 | Family::Bimodal => Shape::Continuous,
            Family::TwoPoint(_) => Shape::TwoPoint,
            Family::RareSuccess(_) => Shape::PointMass,
            Family::MildLognormal
            | Family::Lognormal
            | Family::StrongLognormal
            | Family::Pareto3 => Shape::Skewed,
        }
    }
}

/// Every simulated family, grouped by the shape it has.
fn families_by_shape() -> Vec<(Shape, Vec<Family>)> {
    vec![
        (Shape::Continuous, vec![Family::T3, Family::Bimodal]),
        (
            Shape::TwoPoint,
            vec![
                Family::TwoPoint(0.3),
                Family::TwoPoint(0.1),
                Family::TwoPoint(0.05),
            ],
        ),
        (
            Shape::PointMass,
            vec![Family::RareSuccess(0.1), Family::RareSuccess(0.05)],
        ),
        (
            Shape::Skewed,
            vec![
                Family::MildLognormal,
                Family::Lognormal,
                Family::StrongLognormal,
                Family::Pareto3,
            ],
        ),
    ]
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
        eprintln!("{est:?} {shape:?} n = {n}: {cells:?}");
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

/// Per number of seeds, each case's name and simulated coverage.
type CoverageTable = Vec<(usize, Vec<(String, f64)>)>;

fn coverage_table(
    est: Estimator,
    shape: Shape,
    families: &[Family],
) -> Vec<(usize, Vec<(String, f64)>)> {
    coverage_table_at(est, shape, families, &SIZES)
}

fn coverage_table_at(
    est: Estimator,
    shape: Shape,
    families: &[Family],
    sizes: &[usize],
) -> Vec<(usize, Vec<(String, f64)>)> {
    sizes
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
        .collect()
}

#[test]
fn mean_estimators_cover_where_the_table_allows_them() {
    for (shape, families) in families_by_shape() {
        // The t-interval is cheap enough to check at 100 seeds too, the size of the tabular
        // and bandit sections (and 1,000 runs only narrows it further).
        let t = coverage_table_at(Estimator::StudentT, shape, &families, &[5, 10, 20, 100]);
        check(Estimator::StudentT, shape, &t, covers);
        let est = Estimator::PercentileBootstrap;
        check(est, shape, &coverage_table(est, shape, &families), covers);
    }
}

#[test]
fn the_iqm_interval_covers_where_the_table_allows_it() {
    let est = Estimator::IqmBootstrap;
    for (shape, families) in families_by_shape() {
        check(est, shape, &coverage_table(est, shape, &families), covers);
    }
}

/// The data decide the shapes they can show: continuous draws never look two-point or like a
/// point mass, a two-point sample that shows both outcomes is two-point, and a rare-success
/// sample with some but at most half the seeds successful is a point mass.
#[test]
fn the_shape_is_read_from_the_data() {
    let mut r = rng::stream(0, "shape-of");
    for _ in 0..500 {
        for f in [
            Family::T3,
            Family::Bimodal,
            Family::Lognormal,
            Family::Pareto3,
        ] {
            let xs: Vec<f64> = (0..10).map(|_| f.draw(&mut r)).collect();
            assert_eq!(Shape::of(&xs), Shape::Continuous, "{f:?} {xs:?}");
        }
        let xs: Vec<f64> = (0..10)
            .map(|_| Family::TwoPoint(0.3).draw(&mut r))
            .collect();
        let k = xs.iter().filter(|&&x| x == -20.0).count();
        let want = if k == 0 || k == 10 {
            Shape::PointMass
        } else {
            Shape::TwoPoint
        };
        assert_eq!(Shape::of(&xs), want, "{xs:?}");
        let xs: Vec<f64> = (0..10)
            .map(|_| Family::RareSuccess(0.1).draw(&mut r))
            .collect();
        let k = xs.iter().filter(|&&x| x > 0.0).count();
        let want = match k {
            0 => Shape::Binary,
            1 => Shape::TwoPoint,
            2..=5 => Shape::PointMass,
            _ => Shape::Continuous,
        };
        assert_eq!(Shape::of(&xs), want, "{xs:?}");
    }
    assert_eq!(Shape::of(&[0.0, 1.0, 1.0]), Shape::Binary);
    assert_eq!(Shape::of(&[500.0; 10]), Shape::PointMass);
}

#[test]
fn share_of_seeds_intervals_cover_where_the_table_allows_them() {
    for est in [Estimator::AgrestiCoull, Estimator::StudentT] {
        let table: Vec<(usize, Vec<(String, f64)>)> = SIZES
            .iter()
            .map(|&n| {
                let cells = [0.05, 0.1, 0.3, 0.5]
                    .iter()
                    .map(|&p| (format!("p = {p}"), exact_binary_coverage(est, p, n)))
                    .collect();
                (n, cells)
            })
            .collect();
        check(est, Shape::Binary, &table, covers_at_least);
    }
}

/// The probability of improvement of X over Y (Y of `fy`, shifted by `shift`) by `est`: the
/// population value is estimated from 400,000 pairs.
fn poi_coverage(est: Estimator, fx: Family, fy: Family, shift: f64, n: usize, reps: usize) -> f64 {
    use rlbook::stats::rliable::{
        probability_of_improvement, probability_of_improvement_ci,
        probability_of_improvement_delong, probability_of_improvement_newcombe,
    };
    let mut r = rng::stream(n as u64, &format!("poi-{fx:?}-{fy:?}-{shift}"));
    let mut truth = 0.0;
    let pairs = 400_000;
    for _ in 0..pairs {
        let (x, y) = (fx.draw(&mut r), fy.draw(&mut r) + shift);
        truth += if x > y {
            1.0
        } else if x == y {
            0.5
        } else {
            0.0
        };
    }
    truth /= pairs as f64;
    let hits = (0..reps)
        .filter(|_| {
            let x: Vec<f64> = (0..n).map(|_| fx.draw(&mut r)).collect();
            let y: Vec<f64> = (0..n).map(|_| fy.draw(&mut r) + shift).collect();
            let ci = match est {
                Estimator::PoiBootstrap => probability_of_improvement_ci(&x, &y),
                Estimator::PoiNewcombe => probability_of_improvement_newcombe(&x, &y),
                Estimator::PoiDeLong => probability_of_improvement_delong(&x, &y),
                _ => unreachable!("not a two-sample estimator"),
            };
            assert!((ci.mean - probability_of_improvement(&x, &y)).abs() < 1e-12);
            ci.low <= truth && truth <= ci.high
        })
        .count();
    hits as f64 / reps as f64
}

/// The two-sample cases: heavy tails with a moderate and a large shift, and success/failure
/// outcomes (ties in most pairs) with equal and with different success rates.
fn poi_table(est: Estimator, reps: usize) -> Vec<(usize, Vec<(String, f64)>)> {
    let cases = [
        ("T3 vs T3 − 1", Family::T3, Family::T3, -1.0),
        ("T3 vs T3 − 2", Family::T3, Family::T3, -2.0),
        (
            "TwoPoint(0.3) vs itself",
            Family::TwoPoint(0.3),
            Family::TwoPoint(0.3),
            0.0,
        ),
        (
            "TwoPoint(0.6) vs TwoPoint(0.1)",
            Family::TwoPoint(0.6),
            Family::TwoPoint(0.1),
            0.0,
        ),
    ];
    SIZES
        .iter()
        .map(|&n| {
            let cells = cases
                .iter()
                .map(|&(name, fx, fy, shift)| {
                    (name.to_string(), poi_coverage(est, fx, fy, shift, n, reps))
                })
                .collect();
            (n, cells)
        })
        .collect()
}

/// Whether `est` is within tolerance on every case at `n`: two-sided on the continuous cases,
/// at least 92.5% on the success/failure cases, whose ties make the statistic discrete (as for
/// a share of seeds, over-covering there is the price of discreteness, not a misleading
/// interval).
fn poi_ok(cells: &[(String, f64)]) -> bool {
    cells.iter().all(|(name, c)| {
        if name.starts_with("TwoPoint") {
            covers_at_least(*c)
        } else {
            covers(*c)
        }
    })
}

/// The bootstrap at 2,000 replications (standard error 0.49 points): each draws 2,000
/// resamples of two samples. The closed-form intervals at [`REPS`]. Every table is printed
/// before any is asserted, so a failure shows them all.
#[test]
fn the_probability_of_improvement_intervals_cover_where_the_table_allows_them() {
    let tables: Vec<(Estimator, CoverageTable)> = [
        (Estimator::PoiNewcombe, REPS),
        (Estimator::PoiDeLong, REPS),
        (Estimator::PoiBootstrap, 2000),
    ]
    .iter()
    .map(|&(est, reps)| (est, poi_table(est, reps)))
    .collect();
    for (est, table) in &tables {
        for (n, cells) in table {
            eprintln!("{est:?} n = {n}: {cells:?}");
        }
    }
    for (est, table) in &tables {
        for (n, cells) in table {
            let allowed = is_valid(*est, Shape::Continuous, *n);
            assert_eq!(
                allowed,
                poi_ok(cells),
                "{est:?} at n = {n}: table says {allowed}, coverage {cells:?}"
            );
        }
    }
}
