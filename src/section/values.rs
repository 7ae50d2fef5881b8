//! The page values a section derives from one number per seed: a mean with the interval the
//! validity table allows at that number of seeds and shape of data, a count of seeds, an exact
//! number of the known model.

use crate::report::values::Value;
use crate::stats::{self, interval::Shape};

/// The mean of one number per seed with its 95% interval by the estimator the validity table
/// allows at that n and shape (Student-t on continuous numbers, Agresti–Coull on success
/// flags), named in the value's method; a value without an interval where the table allows
/// none.
pub fn seed_mean(name: &str, per_seed: &[f64], unit: &str, digits: u8) -> Value {
    seed_mean_as(name, per_seed, Shape::of(per_seed), unit, digits)
}

/// [`seed_mean`] for numbers whose shape the section declares (a time to an event is
/// [`Shape::Skewed`] however its seeds happen to fall).
pub fn seed_mean_as(name: &str, per_seed: &[f64], shape: Shape, unit: &str, digits: u8) -> Value {
    match crate::stats::interval::seed_interval_as(per_seed, shape) {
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
