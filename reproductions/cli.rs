//! The values the book quotes about the command line itself (its limits), as a values source
//! named [`SOURCE`]: `{{#value cli <name>}}` on a page renders one of [`values`], so a page that
//! states a limit follows the constant that enforces it.

use crate::report::values::Value;

/// The id under which pages name these values.
pub const SOURCE: &str = "cli";

/// The command line's limits, named as pages quote them.
pub fn values() -> Vec<Value> {
    let limit =
        |name: &str, x: f64, unit: &str, method: &str| Value::number(name, x, unit, method, 0);
    vec![
        limit(
            "max_seeds",
            super::MAX_SEEDS as f64,
            "seeds",
            "the largest --seeds (reproductions::MAX_SEEDS)",
        ),
        limit(
            "seed_margin",
            // 2^32: a power of two, so the float is exact (MAX_BASE_SEED itself is not).
            (u64::MAX - super::MAX_BASE_SEED) as f64,
            "",
            "how far the largest --seed lies below 2^64 - 1 (u64::MAX - reproductions::MAX_BASE_SEED)",
        ),
        Value::number(
            "disk_at_max_seeds_gb",
            2.0 * super::CURVES_KB_PER_SEED_13_8_3 * super::MAX_SEEDS as f64 / 1e6,
            "GB",
            "13.8.3's curves.csv per seed (committed results) times MAX_SEEDS, twice: the spool and the results file",
            1,
        ),
        limit(
            "snapshot_digits",
            crate::report::SNAPSHOT_DIGITS as f64,
            "significant digits",
            "the rounding of the snapshot tests (report::SNAPSHOT_DIGITS)",
        ),
        Value::number(
            "rust_version",
            env!("CARGO_PKG_RUST_VERSION").parse().unwrap_or(f64::NAN),
            "",
            "the crate's rust-version (Cargo.toml)",
            2,
        ),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    /// "Reproducing this book" says the bound on `--seeds` is 13.6.2's default number of runs,
    /// and that 13.9.1's default is more than the bound.
    #[test]
    fn the_seed_bound_against_the_defaults_the_book_names() {
        use super::super::{MAX_SEEDS, Scale, s13_06_2_td, s13_09_1_bandit};
        assert_eq!(MAX_SEEDS, s13_06_2_td::config().runs);
        assert!(s13_09_1_bandit::config(Scale::Full).runs > MAX_SEEDS);
    }

    #[test]
    fn every_value_is_a_number_and_the_seed_bound_is_exact() {
        let vs = values();
        assert!(vs.iter().all(|v| v.estimate.is_finite()), "{vs:?}");
        let margin = vs.iter().find(|v| v.name == "seed_margin").unwrap();
        assert_eq!(
            u64::MAX - margin.estimate as u64,
            super::super::MAX_BASE_SEED
        );
        assert_eq!(
            crate::report::values::fmt_number(margin.estimate, 0),
            "4,294,967,296"
        );
    }
}
