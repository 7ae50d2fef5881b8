//! One number per seed as the pages and summaries show it: its mean and the 95% interval the
//! validity table allows for the shape of the numbers, as JSON, markdown and CSV cells.

use crate::report::Cell;
use crate::report::cells::interval_cells;
use crate::stats::interval::Shape;
use crate::stats::{self, Interval};
use serde_json::{Value as Json, json};

/// Mean of one number per seed and its 95% interval as `{mean, low, high, n, method}`, by the
/// estimator the validity table allows at that n for the shape of the numbers
/// ([`number_shape`]; `low`/`high` null where it allows none).
pub fn ci_json(xs: &[f64]) -> Json {
    SeedStat::of(xs).json()
}

/// The 95% interval over seeds of a per-seed return, count or rate that the validity table
/// allows for the shape of the numbers ([`number_shape`]; NaN ends where it allows none).
pub fn ci(xs: &[f64]) -> Interval {
    ci_with_method(xs, number_shape(xs)).0
}

/// The shape of per-seed returns, counts or rates as the data show it ([`Shape::of`]), except
/// that numbers that happen to be 0 or 1 are not read as success flags: a count that is zero in
/// every seed is one value (a point mass), and counts of 0 and 1 are two values (two-point).
/// Success flags take [`share_ci`] instead.
pub fn number_shape(xs: &[f64]) -> Shape {
    match Shape::of(xs) {
        Shape::Binary if xs.iter().all(|&x| x == xs[0]) => Shape::PointMass,
        Shape::Binary => Shape::TwoPoint,
        shape => shape,
    }
}

/// [`ci`] for a per-seed share in [0, 1]: where every seed's share is 0 or 1 (each seed succeeds
/// or fails), the interval of the share of seeds.
pub fn share_ci(xs: &[f64]) -> Interval {
    ci_with_method(xs, Shape::of(xs)).0
}

/// The interval for `shape` data and the name of the estimator, or why there is none.
pub fn ci_with_method(xs: &[f64], shape: Shape) -> (Interval, String) {
    match crate::stats::interval::seed_interval_as(xs, shape) {
        Ok(si) => (si.interval, si.estimator.label().to_string()),
        Err(refused) => (
            Interval {
                mean: stats::mean(xs),
                low: f64::NAN,
                high: f64::NAN,
            },
            refused.to_string(),
        ),
    }
}

/// `mean [low, high]` with `digits` decimals, for markdown; `mean [no valid interval]` where the
/// validity table refused one.
pub fn fmt_ci(ci: &Interval, digits: usize) -> String {
    if ci.low.is_nan() || ci.high.is_nan() {
        return format!("{:.*} [no valid interval]", digits, ci.mean);
    }
    format!(
        "{:.*} [{:.*}, {:.*}]",
        digits, ci.mean, digits, ci.low, digits, ci.high
    )
}

/// One number per seed summarised once for all its renderings: the summary's JSON, a markdown
/// cell and a CSV row's mean and interval ends show the same interval, by the estimator of
/// [`ci_json`] (the shape of the numbers, [`number_shape`]).
#[derive(Debug, Clone, PartialEq)]
pub struct SeedStat {
    /// The mean over seeds and its 95% interval (NaN ends where the validity table allows none).
    pub ci: Interval,
    /// The number of seeds.
    pub n: usize,
    /// The estimator's name, or why there is no interval.
    pub method: String,
}

impl SeedStat {
    /// The statistic of `xs`, one number per seed.
    pub fn of(xs: &[f64]) -> Self {
        let (ci, method) = ci_with_method(xs, number_shape(xs));
        SeedStat {
            ci,
            n: xs.len(),
            method,
        }
    }

    /// `{mean, low, high, n, method}`, the same object as [`ci_json`] of the seeds.
    pub fn json(&self) -> Json {
        let c = &self.ci;
        json!({"mean": c.mean, "low": c.low, "high": c.high, "n": self.n, "method": self.method})
    }

    /// `mean [low, high]` with `digits` decimals, as [`fmt_ci`].
    pub fn md(&self, digits: usize) -> String {
        fmt_ci(&self.ci, digits)
    }

    /// The mean and the interval's ends, as three cells of a CSV row ([`interval_cells`]).
    pub fn cells(&self) -> [Cell; 3] {
        interval_cells(&self.ci)
    }

    /// `{estimate, low, high}`, the deep sections' summary form ([`interval_json`]).
    pub fn estimate_json(&self) -> Json {
        interval_json(&self.ci)
    }
}

/// An interval as `{estimate, low, high}` (an end that is NaN or infinite is null), the form of
/// the deep sections' summaries for intervals over seeds and pooled intervals alike.
pub fn interval_json(i: &Interval) -> Json {
    json!({"estimate": i.mean, "low": i.low, "high": i.high})
}

/// Averages `xs` over consecutive blocks of `block` values (the last block may be shorter).
pub fn block_means(xs: &[f64], block: usize) -> Vec<f64> {
    xs.chunks(block.max(1)).map(stats::mean).collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::report::Cell;

    #[test]
    fn counts_of_zero_and_one_are_not_success_flags() {
        assert_eq!(number_shape(&[0.0; 10]), Shape::PointMass);
        assert_eq!(number_shape(&[-13.0; 10]), Shape::PointMass);
        let zero_or_one: Vec<f64> = (0..10).map(|i| f64::from(i % 3 == 0)).collect();
        assert_eq!(number_shape(&zero_or_one), Shape::TwoPoint);
        let returns: Vec<f64> = (0..10).map(|i| -20.0 + f64::from(i) * 1.5).collect();
        assert_eq!(number_shape(&returns), Shape::Continuous);
    }

    #[test]
    fn summaries_refuse_intervals_where_the_values_would() {
        // A constant or two-valued column used to get a Student-t interval of zero width or one
        // reaching past the values' range; now both are refused and say why.
        for xs in [vec![0.0; 20], [vec![1.0; 19], vec![0.99]].concat()] {
            let i = ci(&xs);
            assert!(i.low.is_nan() && i.high.is_nan(), "{xs:?} -> {i:?}");
            let j = ci_json(&xs);
            assert!(j["low"].is_null(), "{j}");
            assert!(
                j["method"].as_str().unwrap().starts_with("no interval"),
                "{j}"
            );
        }
        let returns: Vec<f64> = (0..20).map(|i| -20.0 + f64::from(i) * 1.5).collect();
        let i = ci(&returns);
        assert!(i.low < i.mean && i.mean < i.high);
        assert_eq!(ci_json(&returns)["method"], "Student-t 95% interval");
    }

    #[test]
    fn a_seed_stat_renders_as_the_json_and_markdown_of_its_seeds() {
        // Ten seeds get a Student-t interval; one seed gets none (NaN ends, null in JSON).
        let ten = vec![1.0, 2.5, 0.5, 4.0, 3.25, 1.0, 2.5, 0.5, 4.0, 3.25];
        for xs in [ten.clone(), vec![7.0]] {
            let s = SeedStat::of(&xs);
            assert_eq!(s.json(), ci_json(&xs));
            assert_eq!(s.md(3), fmt_ci(&ci(&xs), 3));
            let c = ci(&xs);
            let want: [Cell; 3] = [c.mean.into(), c.low.into(), c.high.into()];
            assert_eq!(format!("{:?}", s.cells()), format!("{want:?}"));
        }
        assert!(SeedStat::of(&[7.0]).ci.low.is_nan());
        let s = SeedStat::of(&ten);
        assert_eq!((s.ci.mean, s.n), (2.25, 10));
        assert!(s.ci.low < 2.25 && s.ci.high > 2.25, "{s:?}");
    }

    #[test]
    fn the_deep_summary_form_keeps_the_estimate_and_writes_missing_ends_as_null() {
        let s = SeedStat::of(&[7.0]);
        let j = s.estimate_json();
        assert_eq!(j["estimate"], 7.0);
        assert!(j["low"].is_null() && j["high"].is_null(), "{j}");
        // A median that never happened (a first success that never came) is infinite: null too.
        let never = Interval {
            mean: f64::INFINITY,
            low: 3.0,
            high: f64::INFINITY,
        };
        let j = interval_json(&never);
        assert!(j["estimate"].is_null() && j["high"].is_null(), "{j}");
        assert_eq!(j["low"], 3.0);
        assert_eq!(j.as_object().unwrap().len(), 3);
    }
}
