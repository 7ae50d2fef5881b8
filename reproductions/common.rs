//! Helpers shared by the multi-seed reproductions: intervals over seeds as JSON and values,
//! curves with bands, and small markdown tables.

use crate::report::Cell;
use crate::report::plot::Series;
use crate::report::values::Value;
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

/// An interval's mean and ends as three cells of a CSV row: a per-seed statistic's, or one
/// step of a curve band (`mean, low, high` columns).
pub fn interval_cells(i: &Interval) -> [Cell; 3] {
    [i.mean.into(), i.low.into(), i.high.into()]
}

/// An interval as `{estimate, low, high}` (an end that is NaN or infinite is null), the form of
/// the deep sections' summaries for intervals over seeds and pooled intervals alike.
pub fn interval_json(i: &Interval) -> Json {
    json!({"estimate": i.mean, "low": i.low, "high": i.high})
}

/// A series of the per-step mean over runs, with a 95% band, at x = `x_of(t)`.
pub fn band_series(name: &str, runs: &[Vec<f64>], x_of: impl Fn(usize) -> f64) -> Series {
    bands_series(name, &stats::curve_bands(runs), x_of)
}

/// A series of per-step means with their 95% band (from [`stats::curve_bands`] or
/// [`stats::CurveBands`]), at x = `x_of(t)`.
pub fn bands_series(name: &str, bands: &[stats::Interval], x_of: impl Fn(usize) -> f64) -> Series {
    Series {
        name: name.to_string(),
        points: bands
            .iter()
            .enumerate()
            .map(|(t, b)| (x_of(t), b.mean))
            .collect(),
        band: Some(
            bands
                .iter()
                .enumerate()
                .map(|(t, b)| (x_of(t), b.low, b.high))
                .collect(),
        ),
    }
}

/// A plain series without a band.
pub fn line_series(name: &str, ys: &[f64], x_of: impl Fn(usize) -> f64) -> Series {
    Series {
        name: name.to_string(),
        points: ys.iter().enumerate().map(|(t, &y)| (x_of(t), y)).collect(),
        band: None,
    }
}

/// Averages `xs` over consecutive blocks of `block` values (the last block may be shorter).
pub fn block_means(xs: &[f64], block: usize) -> Vec<f64> {
    xs.chunks(block.max(1)).map(stats::mean).collect()
}

/// A markdown table from a header and rows of already-formatted cells.
pub fn markdown_table(header: &[&str], rows: &[Vec<String>]) -> String {
    let mut md = format!(
        "| {} |\n|{}\n",
        header.join(" | "),
        "---|".repeat(header.len())
    );
    for r in rows {
        md += &format!("| {} |\n", r.join(" | "));
    }
    md
}

pub use crate::section::values::{exact, seed_count, seed_mean, seed_mean_as, seed_share};

pub use crate::pages::PEER_RESULTS;

/// The path of one committed peer result, `what` naming it for the error when it is absent.
/// The derivations run from the repository root (`rlbook claims`, the tests); the checkout this
/// crate was built from is the fallback, so a run started elsewhere still finds the files.
pub fn peer_results_file(file: &str, what: &str) -> crate::Result<std::path::PathBuf> {
    let candidates = [
        std::path::Path::new(PEER_RESULTS).join(file),
        std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join(PEER_RESULTS)
            .join(file),
    ];
    candidates.into_iter().find(|p| p.is_file()).ok_or_else(|| {
        crate::Error::format(format!("{PEER_RESULTS}/{file}"), format!("missing: {what}"))
    })
}

/// A whole CSV file as a [`crate::results::CsvTable`] of text cells.
pub fn read_csv_table(path: &std::path::Path) -> crate::Result<crate::results::CsvTable> {
    let ctx = || path.display().to_string();
    let mut rdr = csv::Reader::from_path(path).map_err(|e| crate::Error::format(ctx(), e))?;
    let columns = rdr
        .headers()
        .map_err(|e| crate::Error::format(ctx(), e))?
        .iter()
        .map(str::to_string)
        .collect();
    let mut rows = Vec::new();
    for rec in rdr.records() {
        let rec = rec.map_err(|e| crate::Error::format(ctx(), e))?;
        rows.push(rec.iter().map(str::to_string).collect());
    }
    Ok(crate::results::CsvTable::new(
        &path
            .file_stem()
            .map_or_else(String::new, |f| f.to_string_lossy().to_string()),
        columns,
        rows,
    ))
}

/// One variant's per-seed scores, for [`rliable_values`].
pub struct Scores<'a> {
    /// The variant's name in value names (`faithful`, `ours.A`).
    pub key: &'a str,
    /// One score per seed.
    pub per_seed: &'a [f64],
}

/// rliable's aggregate metrics of a page's variants as values: `rliable.<key>.iqm` (the
/// interquartile mean with its stratified-bootstrap interval where the validity table allows
/// one) for every variant, and `rliable.<a>_over_<b>.poi` (the probability that a run of `a`
/// beats a run of `b`, with its bootstrap interval where both have enough seeds) for every
/// pair in `pairs`.
pub fn rliable_values(
    variants: &[Scores],
    pairs: &[(&str, &str)],
    unit: &str,
    digits: u8,
) -> Vec<Value> {
    use crate::stats::rliable;
    let mut out = Vec::new();
    for v in variants {
        let name = format!("rliable.{}.iqm", v.key);
        let n = v.per_seed.len();
        out.push(match crate::stats::interval::iqm_interval(v.per_seed) {
            Ok(ci) => Value::interval(
                &name,
                &ci,
                n,
                unit,
                "interquartile mean over seeds, stratified-bootstrap 95% interval (rliable)",
                digits,
            ),
            Err(refused) => Value::number(
                &name,
                stats::iqm(v.per_seed),
                unit,
                &format!("interquartile mean over seeds; {refused}"),
                digits,
            )
            .with_n(n),
        });
    }
    let get = |k: &str| variants.iter().find(|v| v.key == k).map(|v| v.per_seed);
    for (a, b) in pairs {
        let (Some(x), Some(y)) = (get(a), get(b)) else {
            continue;
        };
        let name = format!("rliable.{a}_over_{b}.poi");
        let n = x.len().min(y.len());
        out.push(match crate::stats::interval::poi_interval(x, y) {
            Ok(si) => Value::interval(
                &name,
                &si.interval,
                n,
                "probability",
                &format!(
                    "P(a run of the first beats a run of the second, ties counted half), {}",
                    si.estimator.label()
                ),
                2,
            ),
            Err(refused) => Value::number(
                &name,
                rliable::probability_of_improvement(x, y),
                "probability",
                &format!("P(a run of the first beats a run of the second); {refused}"),
                2,
            )
            .with_n(n),
        });
    }
    out
}

/// What a paired comparison of `n` seeds can detect, as values `power.<key>.min_p` (the
/// smallest one-sided p the exact sign-flip test can give, 2^−n, before Holm's adjustment) and
/// `power.<key>.mdd` (the difference a one-sided paired t-test at the 5% level detects with 80%
/// power, given the observed spread of the differences `d`: (t₀.₉₅ + t₀.₈) · s_d / √n).
pub fn detectable_values(key: &str, d: &[f64], unit: &str, digits: u8) -> Vec<Value> {
    use crate::stats::onesided::t_quantile;
    let n = d.len();
    let df = n.saturating_sub(1).max(1) as f64;
    let mdd = (t_quantile(0.95, df) + t_quantile(0.8, df)) * stats::std_dev(d) / (n as f64).sqrt();
    vec![
        Value::number(
            &format!("power.{key}.min_p"),
            0.5f64.powi(n as i32),
            "",
            "smallest attainable one-sided p of the exact sign-flip test, 2^-n",
            4,
        )
        .with_n(n),
        Value::number(
            &format!("power.{key}.mdd"),
            mdd,
            unit,
            "difference detectable with 80% power by a one-sided paired t-test at 5%, from the observed spread",
            digits,
        )
        .with_n(n),
    ]
}

/// The chance that a one-sided paired t-test at 5% on a new set of as many seeds finds a
/// difference as large as the mean of `d` (the per-seed differences), if their spread is the
/// observed one: P(T > t₀.₉₅ − mean / (s_d / √n)) with n − 1 degrees of freedom (the
/// approximation [`detectable_values`] uses), as the value `power.<key>.at_gap`. Both the gap
/// and the spread are themselves estimates from these seeds.
pub fn power_at_gap(key: &str, d: &[f64]) -> Value {
    use crate::stats::onesided::{t_quantile, t_upper_tail};
    let n = d.len();
    let df = n.saturating_sub(1).max(1) as f64;
    let shift = stats::mean(d) / (stats::std_dev(d) / (n as f64).sqrt());
    Value::number(
        &format!("power.{key}.at_gap"),
        t_upper_tail(t_quantile(0.95, df) - shift, df),
        "probability",
        "chance that a one-sided paired t-test at 5% on new seeds finds the observed mean difference, at the observed spread",
        2,
    )
    .with_n(n)
}

/// [`detectable_values`] for two independent samples: `power.<key>.mdd` only, from Welch's
/// standard error with the smaller sample's degrees of freedom less one (their relabellings
/// are too many to enumerate, so the page's tests are Welch tests).
pub fn detectable_values_unpaired(
    key: &str,
    a: &[f64],
    b: &[f64],
    unit: &str,
    digits: u8,
) -> Vec<Value> {
    use crate::stats::onesided::t_quantile;
    let (na, nb) = (a.len(), b.len());
    let se = (stats::std_dev(a).powi(2) / na as f64 + stats::std_dev(b).powi(2) / nb as f64).sqrt();
    let df = (na.min(nb).saturating_sub(1)).max(1) as f64;
    let mdd = (t_quantile(0.95, df) + t_quantile(0.8, df)) * se;
    vec![Value::number(
        &format!("power.{key}.mdd"),
        mdd,
        unit,
        "difference detectable with 80% power by a one-sided Welch test at 5%, from the observed spreads",
        digits,
    )
    .with_n(na.min(nb))]
}

/// The difference between `a` and `b` (one number per seed each, `paired` when they share
/// seeds) that the page's one-sided test at 5% detects with 80% power, as the value
/// `power.<key>.mdd`: [`detectable_values`] on the per-seed differences when paired, else
/// [`detectable_values_unpaired`]. At 100 seeds and more the exact tests behave as the t-test,
/// so the smallest attainable p is not quoted.
pub fn detectable_difference(
    key: &str,
    a: &[f64],
    b: &[f64],
    paired: bool,
    unit: &str,
    digits: u8,
) -> Value {
    if paired {
        let d: Vec<f64> = a.iter().zip(b).map(|(x, y)| x - y).collect();
        detectable_values(key, &d, unit, digits).swap_remove(1)
    } else {
        detectable_values_unpaired(key, a, b, unit, digits).swap_remove(0)
    }
}

/// A variant's key as a reader reads it in a legend: words for identifiers (`shielded_trunk`
/// → `shielded trunk`), and a side and its configuration for the PPO comparison (`ours.A` →
/// `ours, config A`, `sb3.B` → `stable-baselines3, config B`).
pub fn legend_label(key: &str) -> String {
    match key.split_once('.') {
        Some(("ours", config)) => format!("ours, config {config}"),
        Some(("sb3", config)) => format!("stable-baselines3, config {config}"),
        _ => key.replace(['_', '.'], " "),
    }
}

/// The performance profile of every variant (rliable's run-score distribution: the share of
/// seeds scoring above each threshold, over 101 thresholds from the lowest to the highest score)
/// as the derived figure `<name>.svg`.
pub fn profile_figure(
    name: &str,
    title: &str,
    score: &str,
    variants: &[Scores],
) -> crate::Result<crate::report::Figure> {
    use crate::stats::rliable::{performance_profile, profile_thresholds};
    let groups: Vec<&[f64]> = variants.iter().map(|v| v.per_seed).collect();
    let taus = profile_thresholds(&groups, 101);
    let series: Vec<Series> = variants
        .iter()
        .map(|v| Series {
            name: legend_label(v.key),
            points: taus
                .iter()
                .copied()
                .zip(performance_profile(v.per_seed, &taus))
                .collect(),
            band: None,
        })
        .collect();
    Ok(crate::report::Figure {
        name: name.to_string(),
        caption: format!(
            "Performance profile: share of seeds whose {score} is above each threshold"
        ),
        svg: crate::report::plot::line_chart_with(
            title,
            score,
            "share of seeds above",
            &series,
            false,
            &crate::report::plot::Look {
                markers: false,
                families: sides(variants),
            },
        )?,
    })
}

/// Where every key is `side.config` (the PPO comparison: ours and stable-baselines3 at two
/// configurations), each side is a family of the figure, so that one side's curves share a hue
/// and a dash pattern; otherwise no families.
fn sides(variants: &[Scores]) -> Vec<usize> {
    let prefixes: Option<Vec<&str>> = variants
        .iter()
        .map(|v| v.key.split_once('.').map(|(side, _)| side))
        .collect();
    let Some(prefixes) = prefixes else {
        return Vec::new();
    };
    let mut order: Vec<&str> = Vec::new();
    prefixes
        .iter()
        .map(|p| {
            order.iter().position(|o| o == p).unwrap_or_else(|| {
                order.push(p);
                order.len() - 1
            })
        })
        .collect()
}

/// The level and power that [`detectable_values`] assume, as the settings `power.alpha_pct`
/// and `power.power_pct` a page quotes.
pub fn power_settings() -> Vec<Value> {
    vec![
        Value::number(
            "power.alpha_pct",
            5.0,
            "%",
            "setting: one-sided level of the detectable-difference calculation",
            0,
        ),
        Value::number(
            "power.power_pct",
            80.0,
            "%",
            "setting: power of the detectable-difference calculation",
            0,
        ),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn legend_labels_are_words() {
        assert_eq!(legend_label("shielded_trunk"), "shielded trunk");
        assert_eq!(legend_label("ours.A"), "ours, config A");
        assert_eq!(legend_label("sb3.B"), "stable-baselines3, config B");
        assert_eq!(legend_label("faithful"), "faithful");
    }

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
        // A median that never happened (13.7.2's first episode at 500) is infinite: null too.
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
