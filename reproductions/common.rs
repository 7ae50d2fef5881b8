//! Helpers shared by the multi-seed tabular reproductions: confidence intervals as JSON,
//! curves with bands, and small markdown tables.

use crate::report::plot::Series;
use crate::report::values::Value;
use crate::stats::{self, Interval, bootstrap_mean_ci};
use serde_json::{Value as Json, json};

/// Mean and 95% percentile-bootstrap interval of `xs` as `{mean, low, high, n}`; `seed` fixes
/// the resampling stream.
pub fn ci_json(xs: &[f64], seed: u64) -> Json {
    let ci = bootstrap_mean_ci(xs, seed);
    json!({"mean": ci.mean, "low": ci.low, "high": ci.high, "n": xs.len()})
}

/// The bootstrap interval itself.
pub fn ci(xs: &[f64], seed: u64) -> Interval {
    bootstrap_mean_ci(xs, seed)
}

/// `mean [low, high]` with `digits` decimals, for markdown.
pub fn fmt_ci(ci: &Interval, digits: usize) -> String {
    format!(
        "{:.*} [{:.*}, {:.*}]",
        digits, ci.mean, digits, ci.low, digits, ci.high
    )
}

/// A series of the per-step mean over runs, with a 95% band, at x = `x_of(t)`.
pub fn band_series(name: &str, runs: &[Vec<f64>], x_of: impl Fn(usize) -> f64) -> Series {
    let bands = stats::curve_bands(runs);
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

/// The mean of one number per seed with its Student-t 95% interval, as a page value.
pub fn seed_mean(name: &str, per_seed: &[f64], unit: &str, digits: u8) -> Value {
    Value::interval(
        name,
        &crate::stats::onesided::t_mean_ci(per_seed),
        per_seed.len(),
        unit,
        "mean over seeds, Student-t 95% interval",
        digits,
    )
}

/// A count of seeds (or runs) out of `n`, as a page value.
pub fn seed_count(name: &str, k: usize, n: usize, unit: &str) -> Value {
    Value::count(name, k as u64, unit, "count over seeds").with_n(n)
}

/// An exact number (a solution of the known model), as a page value.
pub fn exact(name: &str, x: f64, unit: &str, digits: u8) -> Value {
    Value::number(name, x, unit, "exact (known model)", digits)
}
