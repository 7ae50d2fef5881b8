//! A section's runs against a peer implementation's committed runs of the same settings (a
//! reference library run on the same machine): each run's ends as a progress log shows them,
//! and the difference of two sides' means with its Welch intervals and p-value as page values.

use crate::report::values::{Bounds, Value};
use crate::stats::{self, Interval, twosample};

/// What a peer script printed that a page quotes, as `tools/peers/record.py`'s `printout`
/// writes it (`tools/peers/results/<name>_printout.json`): the command that printed it and
/// the facts, typed by the section that reads them. A page quotes a printout only through
/// this file, so what it says the peer printed is what the peer printed.
#[derive(Debug, Clone, serde::Deserialize)]
pub struct Printout<F> {
    /// The command line that ran the peer (from the project's root).
    pub command: String,
    /// The facts the page quotes.
    pub facts: F,
}

/// The committed printout of peer `name` (`tools/peers/results/<name>_printout.json`).
pub fn printout<F: serde::de::DeserializeOwned>(name: &str) -> crate::Result<Printout<F>> {
    let file = format!("{name}_printout.json");
    let path = crate::results::peer_results_file(&file, "what the peer printed")?;
    let text = std::fs::read_to_string(&path).map_err(|e| crate::Error::io(&path, e))?;
    serde_json::from_str(&text).map_err(|e| crate::Error::format(file, e.to_string()))
}

/// One run's ends as its progress log shows them.
#[derive(Debug, Clone, PartialEq)]
pub struct Ends {
    /// The seed, as the table writes it.
    pub seed: String,
    /// Its last logged step count.
    pub steps: f64,
    /// The number logged there.
    pub last: f64,
    /// The first number it logged.
    pub first: f64,
}

/// Per run, in order of first appearance, the ends of the `(seed, steps, number)` rows of a
/// progress log (rows of one run need not be in step order).
pub fn ends(rows: impl IntoIterator<Item = (String, f64, f64)>) -> Vec<Ends> {
    let mut out: Vec<Ends> = Vec::new();
    for (seed, steps, x) in rows {
        match out.iter_mut().find(|r| r.seed == seed) {
            Some(r) if r.steps < steps => (r.steps, r.last) = (steps, x),
            Some(_) => {}
            None => out.push(Ends {
                seed,
                steps,
                last: x,
                first: x,
            }),
        }
    }
    out
}

/// The difference of means `mean(a) − mean(b)` with its Welch interval at `level` (e.g. 0.95),
/// and Welch's two-sided p-value. With fewer than two runs, or no spread, on a side (a
/// `--seeds 1` run) the interval's ends and the p-value are NaN: the values are written as
/// `null` and the claims that use them do not hold, instead of the whole run failing.
pub fn welch_difference(a: &[f64], b: &[f64], level: f64) -> (Interval, f64) {
    let d = stats::mean(a) - stats::mean(b);
    let Some(w) = twosample::welch_t_test(a, b) else {
        let nan = Interval {
            mean: d,
            low: f64::NAN,
            high: f64::NAN,
        };
        return (nan, f64::NAN);
    };
    let se = (stats::std_dev(a).powi(2) / a.len() as f64
        + stats::std_dev(b).powi(2) / b.len() as f64)
        .sqrt();
    let half = stats::onesided::t_quantile(0.5 + level / 2.0, w.df) * se;
    let ci = Interval {
        mean: d,
        low: d - half,
        high: d + half,
    };
    (ci, w.p)
}

/// `mean(ours) − mean(peer)` as three values, `<key>90` with its Welch 90% interval (the one
/// two one-sided tests at 5% use), `<key>` with its 95% interval and `<key>_p`, Welch's
/// two-sided p-value; and that p-value. `peer` names the peer in the values' methods.
pub fn difference_values(
    key: &str,
    ours: &[f64],
    other: &[f64],
    peer: &str,
    unit: &str,
) -> (Vec<Value>, f64) {
    let (ci, p) = welch_difference(ours, other, 0.95);
    let (ci90, _) = welch_difference(ours, other, 0.90);
    let means = format!("difference of means over seeds (ours − {peer}), Welch");
    let tost = format!("{means} 90% interval (the one two one-sided tests at 5% use)");
    let bounds = Bounds {
        low: ci90.low,
        high: ci90.high,
        level: 0.90,
    };
    let values = vec![
        Value {
            n: None,
            interval: Some(bounds),
            ..Value::number(&format!("{key}90"), ci90.mean, unit, &tost, 1)
        },
        Value {
            n: None,
            ..Value::interval(key, &ci, 0, unit, &format!("{means} 95% interval"), 1)
        },
        Value::number(&format!("{key}_p"), p, "", "Welch's t-test, two-sided", 2),
    ];
    (values, p)
}

/// A 95% Student-t prediction interval for one more run, mean ± t·s·√(1 + 1/n), from one
/// number per seed: where a single run (a chapter's unseeded one) is expected to fall. NaN
/// below two seeds.
pub fn one_run_interval(xs: &[f64]) -> (f64, f64) {
    let n = xs.len() as f64;
    if n < 2.0 {
        return (f64::NAN, f64::NAN);
    }
    let half =
        stats::onesided::t_quantile(0.975, n - 1.0) * stats::std_dev(xs) * (1.0 + 1.0 / n).sqrt();
    let m = stats::mean(xs);
    (m - half, m + half)
}

/// The smallest and largest of `xs` (∞ and −∞ for none).
pub fn min_max(xs: &[f64]) -> (f64, f64) {
    let lo = xs.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = xs.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    (lo, hi)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ends_take_each_runs_first_row_and_its_last_step() {
        let rows = [("1", 16.0, -5.0), ("1", 8.0, -9.0), ("0", 8.0, -7.0)];
        let e = ends(rows.map(|(s, t, r)| (s.to_string(), t, r)));
        let one = |seed: &str, steps, last, first| Ends {
            seed: seed.to_string(),
            steps,
            last,
            first,
        };
        assert_eq!(e, [one("1", 16.0, -5.0, -5.0), one("0", 8.0, -7.0, -7.0)]);
    }

    #[test]
    fn the_welch_interval_covers_the_difference_and_widens_with_the_level() {
        let (a, b) = ([1.0, 2.0, 3.0, 4.0], [0.0, 1.0, 1.5, 2.5]);
        let (ci95, p) = welch_difference(&a, &b, 0.95);
        let (ci90, _) = welch_difference(&a, &b, 0.90);
        assert!((ci95.mean - 1.25).abs() < 1e-12);
        assert!(ci95.low < ci90.low && ci90.high < ci95.high);
        assert!(p > 0.0 && p < 1.0);
        let (v, _) = difference_values("d", &a, &b, "them", "r");
        assert_eq!(
            v.iter().map(|v| v.name.as_str()).collect::<Vec<_>>(),
            ["d90", "d", "d_p"]
        );
    }

    #[test]
    fn one_run_is_expected_wider_than_the_mean() {
        // Set beside the Student-t interval of the mean on the same numbers, not the validity
        // table's choice: the table rules on intervals of the mean (it refuses one on 4 values),
        // and a prediction interval for one run is not one. Same centre and t quantile, so the
        // half-widths differ by √(1 + 1/n) / √(1/n) = √(n + 1) exactly.
        let xs = [1.0, 2.0, 3.0, 4.0];
        let (lo, hi) = one_run_interval(&xs);
        let mean = stats::onesided::t_mean_ci(&xs);
        assert!(lo < mean.low && mean.high < hi);
        assert!(((lo + hi) / 2.0 - mean.mean).abs() < 1e-12);
        let ratio = (hi - lo) / (mean.high - mean.low);
        assert!((ratio - 5f64.sqrt()).abs() < 1e-12, "ratio {ratio}");
        assert!(one_run_interval(&[1.0]).0.is_nan());
    }
}
