//! Helpers shared by the multi-seed reproductions: intervals over seeds as JSON and values,
//! curves with bands, and small markdown tables.

use crate::report::plot::Series;
use crate::report::values::Value;
use crate::stats::interval::seed_interval;
use crate::stats::{self, Interval};
use serde_json::{Value as Json, json};

/// Mean of one number per seed and its 95% interval as `{mean, low, high, n, method}`, by the
/// estimator the validity table allows at that n (`low`/`high` null where it allows none).
pub fn ci_json(xs: &[f64]) -> Json {
    let (ci, method) = ci_with_method(xs);
    json!({"mean": ci.mean, "low": ci.low, "high": ci.high, "n": xs.len(), "method": method})
}

/// The 95% interval over seeds that the validity table allows (NaN ends where it allows none).
pub fn ci(xs: &[f64]) -> Interval {
    ci_with_method(xs).0
}

/// [`ci`] and the name of the estimator, or why there is none.
pub fn ci_with_method(xs: &[f64]) -> (Interval, String) {
    match seed_interval(xs) {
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

/// The mean of one number per seed with its 95% interval by the estimator the validity table
/// allows at that n and shape (Student-t on continuous numbers, Agresti–Coull on success
/// flags), named in the value's method; a value without an interval where the table allows
/// none.
pub fn seed_mean(name: &str, per_seed: &[f64], unit: &str, digits: u8) -> Value {
    match seed_interval(per_seed) {
        Ok(si) => Value::interval(
            name,
            &si.interval,
            per_seed.len(),
            unit,
            &format!("mean over seeds, {}", si.estimator.label()),
            digits,
        ),
        Err(refused) => Value::number(
            name,
            stats::mean(per_seed),
            unit,
            &format!("mean over seeds; {refused}"),
            digits,
        )
        .with_n(per_seed.len()),
    }
}

/// [`seed_mean`] for a share in [0, 1]: the interval clipped to [0, 1] (clipping never removes
/// a possible true value, so the coverage is unchanged).
pub fn seed_share(name: &str, per_seed: &[f64], unit: &str, digits: u8) -> Value {
    let mut v = seed_mean(name, per_seed, unit, digits);
    if let Some(b) = &mut v.interval {
        if b.low >= 0.0 && b.high <= 1.0 {
            return v;
        }
        b.low = b.low.max(0.0);
        b.high = b.high.min(1.0);
        v.method += " clipped to [0, 1]";
    }
    v
}

/// A count of seeds (or runs) out of `n`, as a page value.
pub fn seed_count(name: &str, k: usize, n: usize, unit: &str) -> Value {
    Value::count(name, k as u64, unit, "count over seeds").with_n(n)
}

/// An exact number (a solution of the known model), as a page value.
pub fn exact(name: &str, x: f64, unit: &str, digits: u8) -> Value {
    Value::number(name, x, unit, "exact (known model)", digits)
}

/// Where the Python peers' committed results are (`tools/peers/*.py` write them), relative to
/// the repository root, the parent of `results/`.
pub const PEER_RESULTS: &str = "tools/peers/results";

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
    Ok(crate::results::CsvTable {
        name: path
            .file_stem()
            .map_or_else(String::new, |f| f.to_string_lossy().to_string()),
        columns,
        rows,
    })
}
