//! `results/perf/sections.json`: what each reproduction's last full-scale run cost (CPU time,
//! wall time from its start to its finish, matrix-product FLOPs, peak memory), the last whole
//! suite (`regenerate`) and the FMA peak of the machine they ran on, measured in the same run.
//!
//! Reproductions that share a process share its resident memory, so a reproduction's peak
//! resident memory is recorded only when it ran alone in its process (`rlbook run <id>`);
//! its peak heap, counted per reproduction by the binary's allocator (`rlbook::cost`), is
//! recorded for every run, in `regenerate` too.

use crate::cli::schedule::Finished;
use anyhow::{Context, Result};
use rlbook::pages::perf::alone::{Alone, ShapeCalls};
use rlbook::pages::perf::bandwidth::Probe;
use rlbook::pages::perf::elementwise::Rates;
use rlbook::pages::perf::peak::Peak;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::Path;

/// The file, relative to the results directory.
pub const SECTIONS_FILE: &str = "perf/sections.json";

/// One reproduction's last full-scale run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SectionCost {
    /// CPU seconds of its own work, on every thread.
    pub cpu_s: f64,
    /// Seconds from its start to its finish (other reproductions may have run meanwhile).
    pub wall_s: f64,
    /// Matrix-product FLOPs with fused multiply-adds.
    pub flops_fused: u64,
    /// Matrix-product FLOPs with separate multiplies and adds.
    pub flops_separate: u64,
    /// Peak resident memory of its process, where it ran alone in one (bytes).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub peak_rss_bytes: Option<u64>,
    /// The most heap bytes its own work held at once, on every thread (absent in records
    /// made before it was counted).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub peak_heap_bytes: Option<u64>,
    /// The date of the run (YYYY-MM-DD).
    pub date: String,
    /// Its matrix products by shape, `[m, k, n, calls]`, from which the page makes its
    /// roofline bound (absent in records made before shapes were counted).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub products: Vec<[u64; 4]>,
    /// Of those, the calls whose left operand was given transposed, by the same `[m, k, n,
    /// calls]` (absent in records made before layouts were counted).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub transposed: Vec<[u64; 4]>,
    /// Its products timed alone after its run, as the quiet gate judged them (absent in
    /// records made before they were timed).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub products_alone: Option<Alone>,
    /// Its element-wise work by kind (`rlbook::cost::Elementwise::name`), which the roofline
    /// bound charges at the sitting's rates (absent in records made before it was counted).
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub elements: BTreeMap<String, u64>,
}

/// The last run of the whole suite.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Suite {
    /// Reproductions run.
    pub reproductions: usize,
    /// Threads of the pool.
    pub threads: usize,
    /// Seconds from the first start to the last finish.
    pub wall_s: f64,
    /// CPU seconds of all reproductions.
    pub cpu_s: f64,
    /// Peak resident memory of the process (bytes), if known.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub peak_rss_bytes: Option<u64>,
    /// The date of the run (YYYY-MM-DD).
    pub date: String,
}

/// The whole file.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Costs {
    /// The best rate of FMA chains (`fma_peak.vector_bits` wide) on one core, FLOP/s, measured
    /// by the last recording run (`rlbook::nn::peak`) when its window was quiet.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fma_peak_flops_per_s: Option<f64>,
    /// The quiet gate's window around that peak; a refused peak keeps it without a rate
    /// ([`rlbook::pages::perf::peak`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fma_peak: Option<rlbook::pages::perf::peak::PeakSitting>,
    /// The same peak measured just before the run, FLOP/s, where both it and the peak after
    /// the run were quiet: how far the two differ is how much the machine's speed moved while
    /// the run's CPU time was measured.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fma_peak_before_flops_per_s: Option<f64>,
    /// The last whole suite.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub suite: Option<Suite>,
    /// By reproduction id.
    pub sections: BTreeMap<String, SectionCost>,
    /// The read-bandwidth probe of the last recording run that ran matrix products, quiet or
    /// refused ([`super::bandwidth`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub bandwidth: Option<rlbook::pages::perf::bandwidth::Probe>,
    /// The element-wise rates of the same sitting as the probe, quiet or refused
    /// ([`super::bandwidth::rates`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub elementwise: Option<Rates>,
}

/// Reads `<results>/perf/sections.json` (empty if absent).
pub fn load(results: &Path) -> Result<Costs> {
    Ok(load_if_present(results)?.unwrap_or_default())
}

/// Reads `<results>/perf/sections.json`, `None` if it does not exist.
pub fn load_if_present(results: &Path) -> Result<Option<Costs>> {
    let path = results.join(SECTIONS_FILE);
    match rlbook::fsx::read_regular(&path) {
        Ok(t) => serde_json::from_str(&t)
            .map(Some)
            .with_context(|| format!("{} does not parse", path.display())),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
        Err(e) => Err(e).with_context(|| format!("reading {}", path.display())),
    }
}

/// This process's peak resident memory so far (`VmHWM`), where the system reports it.
pub fn peak_rss_bytes() -> Option<u64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kb: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024)
}

/// What a sitting measured of the machine itself: the FMA peak (`None` where the CPU has no
/// FMA) and the bandwidth probe (`None` where the run had no matrix products).
#[derive(Debug, Clone, PartialEq)]
pub struct Measured {
    /// The peak as judged by the quiet gate.
    pub peak: Option<Peak>,
    /// The probe as judged by the quiet gate.
    pub probe: Option<Probe>,
    /// The element-wise rates as judged by the quiet gate (taken with the probe).
    pub rates: Option<Rates>,
    /// Each section's products timed alone, as judged by the quiet gate, by id (the sections
    /// that ran matrix products).
    pub alone: Vec<(&'static str, Alone)>,
}

/// Merges `done` (and `suite`, for a whole-suite run) into `<out>/perf/sections.json`, with a
/// fresh measurement of the FMA peak ([`super::bandwidth::peak`]) and, where `done` ran matrix
/// products (the deep reproductions, the only ones the roofline bound is for), of the read
/// bandwidths ([`super::bandwidth::probe`]) and the element-wise rates
/// ([`super::bandwidth::rates`]), each recorded as refused on a loaded machine, under the
/// directory's lock. Returns all three.
pub fn record(
    out: &Path,
    done: &[Finished],
    suite: Option<Suite>,
    date: &str,
    before: Option<&Peak>,
) -> Result<Measured> {
    record_with(
        out,
        (done, before),
        suite,
        date,
        (
            super::bandwidth::peak,
            super::bandwidth::probe,
            super::bandwidth::rates,
            super::bandwidth::products_alone,
        ),
    )
}

/// [`record`] with `sitting` taking the peak, the bandwidth probe and the element-wise rates of
/// the sitting dated by their argument, and timing one section's products alone (by shape,
/// layout and calls, [`rlbook::pages::perf::alone::by_layout`]).
fn record_with(
    out: &Path,
    (done, before): (&[Finished], Option<&Peak>),
    suite: Option<Suite>,
    date: &str,
    sitting: (
        impl FnOnce(&str) -> Result<Option<Peak>>,
        impl FnOnce(&str) -> Result<Probe>,
        impl FnOnce(&str) -> Result<Rates>,
        impl FnMut(&[ShapeCalls]) -> Result<Alone>,
    ),
) -> Result<Measured> {
    let (peak, probe, rates, mut time_alone) = sitting;
    let lock = rlbook::fsx::DirLock::acquire(&out.join("perf"))?;
    let mut costs = load(out)?;
    // One reproduction alone in the process: the process's peak is its own.
    let alone = if done.len() == 1 {
        peak_rss_bytes()
    } else {
        None
    };
    for f in done {
        costs.sections.insert(
            f.id.to_string(),
            SectionCost {
                cpu_s: round3(f.cpu.as_secs_f64()),
                wall_s: round3(f.wall.as_secs_f64()),
                flops_fused: f.flops_fused,
                flops_separate: f.flops_separate,
                peak_rss_bytes: alone,
                peak_heap_bytes: Some(f.peak_heap_bytes),
                date: date.to_string(),
                products: rows(&f.products),
                transposed: rows(&f.transposed),
                products_alone: None,
                elements: f
                    .elements
                    .iter()
                    .map(|(k, n)| (k.to_string(), *n))
                    .collect(),
            },
        );
    }
    if suite.is_some() {
        costs.suite = suite;
    }
    // A refused peak replaces the last one, as a refused probe does: the file describes the
    // sitting of its costs, not an older one.
    let peak = peak(date)?;
    if let Some(p) = &peak {
        costs.fma_peak_flops_per_s = p.flops_per_s;
        costs.fma_peak = Some(p.sitting.clone());
        // Only a quiet peak on both sides of the run says how the machine's speed moved.
        costs.fma_peak_before_flops_per_s = p.flops_per_s.and(before.and_then(|b| b.flops_per_s));
    }
    let (probe, rates) = if done.iter().any(|f| f.flops_fused + f.flops_separate > 0) {
        let (p, r) = (probe(date)?, rates(date)?);
        costs.bandwidth = Some(p.clone());
        costs.elementwise = Some(r.clone());
        (Some(p), Some(r))
    } else {
        (None, None)
    };
    let mut timed = Vec::new();
    // The same sections as the probe is for: those that ran matrix products.
    for f in done
        .iter()
        .filter(|f| f.flops_fused + f.flops_separate > 0 && !f.products.is_empty())
    {
        let shapes =
            rlbook::pages::perf::alone::by_layout(&rows(&f.products), &rows(&f.transposed));
        let a = time_alone(&shapes)?;
        if let Some(s) = costs.sections.get_mut(f.id) {
            s.products_alone = Some(a.clone());
        }
        timed.push((f.id, a));
    }
    let text = serde_json::to_string_pretty(&costs)? + "\n";
    lock.write_file("sections.json", text.as_bytes())?;
    Ok(Measured {
        peak,
        probe,
        rates,
        alone: timed,
    })
}

/// Products by shape as the file's `[m, k, n, calls]` rows.
fn rows(products: &BTreeMap<[u64; 3], u64>) -> Vec<[u64; 4]> {
    products
        .iter()
        .map(|([m, k, n], calls)| [*m, *k, *n, *calls])
        .collect()
}

fn round3(x: f64) -> f64 {
    (x * 1000.0).round() / 1000.0
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::time::Duration;

    fn finished(id: &'static str, cpu: u64) -> Finished {
        Finished {
            id,
            dir: id.into(),
            wall: Duration::from_millis(1500),
            cpu: Duration::from_millis(cpu),
            flops_fused: 10,
            flops_separate: 20,
            peak_heap_bytes: cpu * 7,
            products: [([1, 2, 5], 1)].into_iter().collect(),
            transposed: [([1, 2, 5], 1)].into_iter().collect(),
            elements: [("adam", 7)].into_iter().collect(),
        }
    }

    #[test]
    fn records_merge_and_keep_earlier_sections() {
        let dir = tempfile::tempdir().unwrap();
        record_with(
            dir.path(),
            (&[finished("a", 1000)], None),
            None,
            "2026-01-01",
            (
                peak_at(0.0),
                move |d: &str| Ok(probe(d, 0.01)),
                rates_at(0.01),
                alone_at(0.01),
            ),
        )
        .unwrap();
        let suite = Suite {
            reproductions: 2,
            threads: 2,
            wall_s: 2.0,
            cpu_s: 3.0,
            peak_rss_bytes: Some(5),
            date: "2026-01-02".into(),
        };
        record_with(
            dir.path(),
            (&[finished("b", 2000), finished("c", 3000)], None),
            Some(suite.clone()),
            "2026-01-02",
            (
                peak_at(0.0),
                move |d: &str| Ok(probe(d, 0.01)),
                rates_at(0.01),
                alone_at(0.01),
            ),
        )
        .unwrap();
        let c = load(dir.path()).unwrap();
        assert_eq!(c.sections.len(), 3);
        assert_eq!(c.sections["a"].cpu_s, 1.0);
        assert_eq!(c.sections["a"].date, "2026-01-01");
        assert_eq!(c.sections["c"].flops_separate, 20);
        assert_eq!(c.sections["c"].peak_heap_bytes, Some(21000));
        assert_eq!(c.sections["c"].products, vec![[1, 2, 5, 1]]);
        // Alone in the process: its peak; sharing it: none.
        assert_eq!(
            c.sections["a"].peak_rss_bytes.is_some(),
            peak_rss_bytes().is_some()
        );
        assert_eq!(c.sections["b"].peak_rss_bytes, None);
        assert_eq!(c.suite, Some(suite));
        // The performance page reads the same file through its own reader.
        let page = rlbook::pages::perf::data::Costs::load(dir.path())
            .unwrap()
            .unwrap();
        assert_eq!(page.sections.len(), 3);
        assert_eq!(page.sections["c"].flops_separate, 20);
        assert_eq!(page.sections["c"].products, vec![[1, 2, 5, 1]]);
        assert_eq!(page.suite.unwrap().peak_rss_bytes, Some(5));
    }

    /// The peak a sitting of the date it is given would measure with the others at `share` of
    /// a core: 100 GFLOP/s.
    fn peak_at(share: f64) -> impl FnOnce(&str) -> Result<Option<Peak>> {
        move |d: &str| {
            Ok(Some(Peak::judged(
                (d, "AMD EPYC"),
                (50, 256),
                1e11,
                2.0,
                share,
            )))
        }
    }

    /// A sitting's peak is recorded with its window; a refused one replaces the last rate by
    /// nothing and keeps its window (the page's reader then has no peak), and a quiet one
    /// after it gives a rate again. A CPU without FMA keeps what the file had.
    #[test]
    fn a_refused_peak_is_recorded_without_its_rate() {
        let dir = tempfile::tempdir().unwrap();
        let page = |dir: &Path| {
            rlbook::pages::perf::data::Costs::load(dir)
                .unwrap()
                .unwrap()
        };
        let sitting = |share: f64| {
            (
                peak_at(share),
                move |d: &str| Ok(probe(d, 0.0)),
                rates_at(0.0),
                alone_at(0.0),
            )
        };
        let m = record_with(
            dir.path(),
            (&[finished("a", 1000)], None),
            None,
            "2026-01-06",
            sitting(0.0),
        )
        .unwrap();
        assert_eq!(m.peak.unwrap().flops_per_s, Some(1e11));
        assert_eq!(page(dir.path()).fma_peak(), Some(1e11));
        let m = record_with(
            dir.path(),
            (&[finished("a", 1000)], None),
            None,
            "2026-01-07",
            sitting(0.4),
        )
        .unwrap();
        assert!(m.peak.as_ref().unwrap().sitting.refusal().is_some());
        let text = std::fs::read_to_string(dir.path().join(SECTIONS_FILE)).unwrap();
        assert!(!text.contains("fma_peak_flops_per_s"), "{text}");
        let p = page(dir.path());
        assert!(p.fma_peak().is_none());
        let s = p.fma_peak.unwrap();
        assert!(!s.quiet && s.date == "2026-01-07" && s.other_share == 0.4);
        record_with(
            dir.path(),
            (&[finished("a", 1000)], None),
            None,
            "2026-01-08",
            (
                |_: &str| Ok(None),
                move |d: &str| Ok(probe(d, 0.0)),
                rates_at(0.0),
                alone_at(0.0),
            ),
        )
        .unwrap();
        assert_eq!(page(dir.path()).fma_peak.unwrap().date, "2026-01-07");
        record_with(
            dir.path(),
            (&[finished("a", 1000)], None),
            None,
            "2026-01-09",
            sitting(0.01),
        )
        .unwrap();
        assert_eq!(page(dir.path()).fma_peak(), Some(1e11));
    }

    /// The element-wise rates a sitting of the date it is given would measure with the others
    /// at `share` of a core: 2 billion Adam parameters a second.
    fn rates_at(share: f64) -> impl FnOnce(&str) -> Result<Rates> {
        move |d: &str| {
            Ok(Rates::judged(
                (d, "AMD EPYC"),
                (10, 16384),
                [("adam".to_string(), 2e9)].into_iter().collect(),
                1.0,
                share,
            ))
        }
    }

    /// A section's products as a sitting with the others at `share` of a core would time them
    /// alone: a millisecond per call, one shape and layout each; each layout comes with its
    /// own calls.
    fn alone_at(share: f64) -> impl FnMut(&[ShapeCalls]) -> Result<Alone> {
        move |shapes: &[ShapeCalls]| {
            assert_eq!(shapes, &[([1, 2, 5], true, 1)]);
            let calls: u64 = shapes.iter().map(|s| s.2).sum();
            Ok(Alone::judged(
                "AMD EPYC",
                (shapes.len(), 3, 0.002),
                1e-3 * calls as f64,
                1.0,
                share,
            ))
        }
    }

    /// A probe as the sitting of `date` would take it with the others at `share` of a core.
    fn probe(date: &str, share: f64) -> Probe {
        rlbook::pages::perf::bandwidth::Probe::judged(
            rlbook::pages::perf::bandwidth::Sitting {
                date: date.into(),
                cpu: "AMD EPYC".into(),
                cache_bytes: [("L1".to_string(), 32768.0)].into_iter().collect(),
                trials: 5,
                min_trial_s: 0.05,
            },
            &[("L1", 16384.0, 2e11), ("memory", 268_435_456.0, 1e10)],
            2.0,
            share,
        )
    }

    /// A run with matrix products records its sitting's probe, a loaded one as refused and
    /// without rates (the page's reader then has no bandwidths); a run without products takes
    /// no probe and keeps the last one.
    #[test]
    fn a_sitting_with_products_records_its_probe_and_a_loaded_one_as_refused() {
        let dir = tempfile::tempdir().unwrap();
        let got = record_with(
            dir.path(),
            (&[finished("a", 1000)], None),
            None,
            "2026-01-03",
            (
                peak_at(0.0),
                move |d: &str| Ok(probe(d, 0.4)),
                rates_at(0.4),
                alone_at(0.4),
            ),
        )
        .unwrap()
        .probe
        .unwrap();
        assert!(!got.quiet);
        let text = std::fs::read_to_string(dir.path().join(SECTIONS_FILE)).unwrap();
        assert!(
            text.contains("\"quiet\": false") && !text.contains("bytes_per_s"),
            "{text}"
        );
        let page = rlbook::pages::perf::data::Costs::load(dir.path())
            .unwrap()
            .unwrap();
        let p = page.bandwidth.unwrap();
        assert!(p.bandwidths().is_none() && p.date == "2026-01-03");
        let mut tabular = finished("t", 10);
        tabular.flops_fused = 0;
        tabular.flops_separate = 0;
        let none = record_with(
            dir.path(),
            (&[tabular], None),
            None,
            "2026-01-04",
            (
                peak_at(0.0),
                |_: &str| -> Result<Probe> { panic!("a run without products takes no probe") },
                |_: &str| -> Result<Rates> { panic!("a run without products takes no rates") },
                |_: &[ShapeCalls]| -> Result<Alone> { panic!("a run without products times none") },
            ),
        )
        .unwrap();
        assert!(none.probe.is_none() && none.rates.is_none() && none.peak.is_some());
        assert_eq!(load(dir.path()).unwrap().bandwidth, Some(got));
        assert!(
            load(dir.path())
                .unwrap()
                .elementwise
                .unwrap()
                .usable()
                .is_none()
        );
        record_with(
            dir.path(),
            (&[finished("a", 1000)], None),
            None,
            "2026-01-05",
            (
                peak_at(0.0),
                move |d: &str| Ok(probe(d, 0.0)),
                rates_at(0.0),
                alone_at(0.0),
            ),
        )
        .unwrap();
        let page = rlbook::pages::perf::data::Costs::load(dir.path())
            .unwrap()
            .unwrap();
        assert_eq!(page.bandwidth.unwrap().bandwidths().unwrap()["L1"], 2e11);
        assert_eq!(page.elementwise.unwrap().usable().unwrap()["adam"], 2e9);
        assert_eq!(page.sections["a"].elements["adam"], 7);
        assert_eq!(page.sections["a"].transposed, vec![[1, 2, 5, 1]]);
        let alone = page.sections["a"].products_alone.as_ref().unwrap();
        assert_eq!((alone.usable(), alone.shapes), (Some(1e-3), 1));
    }

    /// The peak before the run is kept beside the one after it only when both were quiet.
    #[test]
    fn the_peak_before_the_run_is_kept_only_beside_a_quiet_one_after() {
        let dir = tempfile::tempdir().unwrap();
        let sitting = |share: f64| {
            (
                peak_at(share),
                move |d: &str| Ok(probe(d, 0.0)),
                rates_at(0.0),
                alone_at(0.0),
            )
        };
        let before = |share: f64| peak_at(share)("2026-01-10").unwrap().unwrap();
        let recorded = |b: &Peak, after: f64| {
            record_with(
                dir.path(),
                (&[finished("a", 1000)], Some(b)),
                None,
                "2026-01-10",
                sitting(after),
            )
            .unwrap();
            load(dir.path()).unwrap().fma_peak_before_flops_per_s
        };
        assert_eq!(recorded(&before(0.0), 0.0), Some(1e11));
        assert_eq!(recorded(&before(0.0), 0.4), None);
        assert_eq!(recorded(&before(0.4), 0.0), None);
        let page = rlbook::pages::perf::data::Costs::load(dir.path())
            .unwrap()
            .unwrap();
        assert_eq!(page.fma_peak_before_flops_per_s, None);
    }

    #[test]
    fn a_missing_file_is_empty_and_a_damaged_one_an_error() {
        let dir = tempfile::tempdir().unwrap();
        assert_eq!(load(dir.path()).unwrap(), Costs::default());
        std::fs::create_dir_all(dir.path().join("perf")).unwrap();
        std::fs::write(dir.path().join(SECTIONS_FILE), "{").unwrap();
        assert!(format!("{:#}", load(dir.path()).unwrap_err()).contains("sections.json"));
    }
}
