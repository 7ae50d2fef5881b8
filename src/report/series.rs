//! Curves over seeds as plot series: a mean with its 95% band, or a plain line.

use super::plot::Series;
use crate::stats;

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
