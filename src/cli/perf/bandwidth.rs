//! A sitting's read-bandwidth probe, FMA peak and element-wise rates, each timed on this
//! thread inside a window of the quiet gate (`rlbook::quiet::inproc`). The probe reads one
//! core's rate on an array sized for each cache level and one beyond them all
//! (`rlbook::pages::perf::roofline::probe_bytes`, from cpu0's caches in sysfs); the peak is the
//! best of [`PEAK_TRIALS`] trials of fused multiply-add chains (`rlbook::nn::peak`); the
//! element-wise rates are the best trials of each kind of element-wise work
//! (`rlbook::cost::rates`). Any of them, taken on a loaded machine, is recorded as refused
//! without its figures. `rlbook run` and `rlbook regenerate` take all three
//! ([`super::sections::record`]).

use anyhow::Result;
use rlbook::nn::bandwidth::{MIN_TRIAL_S, TRIALS, read_bytes_per_s};
use rlbook::pages::perf::alone::{Alone, ShapeCalls};
use rlbook::pages::perf::bandwidth::{Probe, Sitting};
use rlbook::pages::perf::elementwise::Rates;
use rlbook::pages::perf::peak::Peak;
use rlbook::pages::perf::roofline::probe_bytes;
use std::collections::BTreeMap;

/// Trials of the FMA peak; the best is kept (load only ever slows a trial down).
pub const PEAK_TRIALS: usize = 50;

/// Iterations of one trial of the peak: 320 million FLOPs, a few milliseconds on one core.
pub const PEAK_ITERATIONS: u64 = 1_000_000;

/// The FMA peak of this core under the quiet gate, rounded to whole MFLOP/s ([`Peak::judged`]);
/// `None` where the CPU lacks FMA3 and AVX. `date` is the sitting's.
#[cfg(any(target_os = "linux", target_os = "android"))]
pub fn peak(date: &str) -> Result<Option<Peak>> {
    let (rate, window) = rlbook::quiet::inproc::measure(|| {
        rlbook::nn::peak::fma_flops_per_s(PEAK_TRIALS, PEAK_ITERATIONS)
    })?;
    let cpu = rlbook::quiet::stat::this_cpu();
    Ok(rate.map(|p| {
        Peak::judged(
            (date, &cpu),
            (PEAK_TRIALS, rlbook::nn::peak::vector_bits()),
            (p / 1e6).round() * 1e6,
            window.window_s,
            window.other_share,
        )
    }))
}

/// Elsewhere the quiet gate cannot read the machine's busy time, so there is no peak.
#[cfg(not(any(target_os = "linux", target_os = "android")))]
pub fn peak(_date: &str) -> Result<Option<Peak>> {
    Ok(None)
}

/// The arrays of the probe, as f32 elements by level: [`probe_bytes`] of `caches` rounded
/// down to whole elements.
pub fn plan(caches: &BTreeMap<String, f64>) -> Vec<(&'static str, usize)> {
    probe_bytes(caches)
        .into_iter()
        .map(|(l, b)| (l, (b / 4.0) as usize))
        .collect()
}

/// Probes every level of [`plan`] on this thread under the quiet gate and judges the window
/// ([`Probe::judged`]); `date` is the sitting's.
#[cfg(any(target_os = "linux", target_os = "android"))]
pub fn probe(date: &str) -> Result<Probe> {
    let caches: BTreeMap<String, f64> = super::caches()
        .into_iter()
        .map(|(l, b)| (l, b as f64))
        .collect();
    let arrays = plan(&caches);
    let (rates, window) = rlbook::quiet::inproc::measure(|| {
        arrays
            .iter()
            .map(|(l, n)| Ok((*l, (n * 4) as f64, read_bytes_per_s(*n)?)))
            .collect::<rlbook::Result<Vec<_>>>()
    })?;
    Ok(Probe::judged(
        Sitting {
            date: date.to_string(),
            cpu: rlbook::quiet::stat::this_cpu(),
            cache_bytes: caches,
            trials: TRIALS,
            min_trial_s: MIN_TRIAL_S,
        },
        &rates?,
        window.window_s,
        window.other_share,
    ))
}

/// Elsewhere the quiet gate cannot read the machine's busy time, so there is no probe.
#[cfg(not(any(target_os = "linux", target_os = "android")))]
pub fn probe(_date: &str) -> Result<Probe> {
    anyhow::bail!("the bandwidth probe needs /proc/stat (Linux)")
}

/// The element-wise rates of this core ([`rlbook::cost::rates`]), every kind timed on this
/// thread inside one window of the quiet gate ([`Rates::judged`]); `date` is the sitting's.
#[cfg(any(target_os = "linux", target_os = "android"))]
pub fn rates(date: &str) -> Result<Rates> {
    use rlbook::cost::{Elementwise, rates};
    let (measured, window) = rlbook::quiet::inproc::measure(|| {
        Elementwise::ALL
            .into_iter()
            .map(|k| {
                Ok((
                    k.name().to_string(),
                    rates::elements_per_s(k, rates::TRIALS)?,
                ))
            })
            .collect::<rlbook::Result<BTreeMap<String, f64>>>()
    })?;
    Ok(Rates::judged(
        (date, &rlbook::quiet::stat::this_cpu()),
        (rates::TRIALS, rates::ELEMENTS),
        measured?
            .into_iter()
            // Three significant digits: the best of a few trials says no more than that.
            .map(|(k, r)| (k, round_sig3(r)))
            .collect(),
        window.window_s,
        window.other_share,
    ))
}

/// One section's products timed alone on this core ([`rlbook::cost::alone`]): every shape in
/// the layout it ran (`([m, k, n], transposed, calls)`), each shape's best time per product
/// times its calls, summed, inside one window of the quiet gate ([`Alone::judged`]).
#[cfg(any(target_os = "linux", target_os = "android"))]
pub fn products_alone(shapes: &[ShapeCalls]) -> Result<Alone> {
    use rlbook::cost::alone::{MIN_TRIAL_S, TRIALS, seconds_per_product};
    let (seconds, window) = rlbook::quiet::inproc::measure(|| {
        shapes
            .iter()
            .map(|([m, k, n], transposed, calls)| {
                *calls as f64
                    * seconds_per_product(
                        *m as usize,
                        *k as usize,
                        *n as usize,
                        *transposed,
                        TRIALS,
                    )
            })
            .sum::<f64>()
    })?;
    Ok(Alone::judged(
        &rlbook::quiet::stat::this_cpu(),
        (shapes.len(), TRIALS, MIN_TRIAL_S),
        round_sig3(seconds),
        window.window_s,
        window.other_share,
    ))
}

/// Elsewhere the quiet gate cannot read the machine's busy time, so nothing is timed.
#[cfg(not(any(target_os = "linux", target_os = "android")))]
pub fn products_alone(_shapes: &[ShapeCalls]) -> Result<Alone> {
    anyhow::bail!("timing the products alone needs /proc/stat (Linux)")
}

/// Elsewhere the quiet gate cannot read the machine's busy time, so there are no rates.
#[cfg(not(any(target_os = "linux", target_os = "android")))]
pub fn rates(_date: &str) -> Result<Rates> {
    anyhow::bail!("the element-wise rates need /proc/stat (Linux)")
}

/// `x` rounded to three significant digits.
fn round_sig3(x: f64) -> f64 {
    // Through the decimal text, so that the stored number is the shortest that reads back.
    format!("{x:.2e}").parse().unwrap_or(x)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The arrays follow cpu0's caches as sysfs describes them: a fake `cache/` directory of a
    /// 48-KiB L1d (the instruction cache is not a data level), 1.25-MiB L2 and 30-MiB L3 gives
    /// arrays of half each level and 256 MiB for memory, in f32 elements.
    #[test]
    fn the_probe_sizes_come_from_the_caches() {
        let tmp = tempfile::tempdir().unwrap();
        for (i, level, kind, size) in [
            (0, "1", "Data", "48K"),
            (1, "1", "Instruction", "32K"),
            (2, "2", "Unified", "1280K"),
            (3, "3", "Unified", "30M"),
        ] {
            let d = tmp.path().join(format!("index{i}"));
            std::fs::create_dir_all(&d).unwrap();
            std::fs::write(d.join("level"), format!("{level}\n")).unwrap();
            std::fs::write(d.join("type"), format!("{kind}\n")).unwrap();
            std::fs::write(d.join("size"), format!("{size}\n")).unwrap();
        }
        let caches: BTreeMap<String, f64> = super::super::caches_in(tmp.path())
            .into_iter()
            .map(|(l, b)| (l, b as f64))
            .collect();
        assert_eq!(
            plan(&caches),
            vec![
                ("L1", 6144),
                ("L2", 163_840),
                ("L3", 3_932_160),
                ("memory", 67_108_864)
            ]
        );
    }
}
