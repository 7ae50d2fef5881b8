//! Page values and figures that compare variants by their per-seed scores: rliable's
//! aggregates (IQM, probability of improvement, performance profiles) and what a comparison of
//! that many seeds can detect.

use crate::report::plot::Series;
use crate::report::values::Value;
use crate::stats;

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
                ..Default::default()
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
}
