//! The performance page's table of the deep reproductions against the arithmetic limit, from
//! `results/perf/sections.json` ([`super::data::Costs`]).

use super::data::Costs;
use super::roofline;
use super::{fmt_time, sig3};
use std::fmt::Write as _;

/// The markdown of the section, and the measurements it lacked; `None` (no file yet) gives a
/// note that the next `rlbook regenerate` records them.
pub fn section(costs: Option<&Costs>) -> (String, Vec<String>) {
    let mut md = String::from("\n### The deep reproductions against the arithmetic limit\n\n");
    let Some(costs) = costs else {
        md += "No full-scale run has recorded its costs yet: `rlbook regenerate` writes them into `results/perf/sections.json`, and this section then shows each deep reproduction's matrix-product FLOPs, its rate against the measured fused multiply-add peak of one core, and the whole suite's FLOP bound against its wall time.\n";
        return (md, Vec::new());
    };
    let mut missing = Vec::new();
    let peak = costs.fma_peak();
    let deep: Vec<_> = costs
        .sections
        .iter()
        .filter(|(_, s)| s.flops_fused + s.flops_separate > 0)
        .collect();
    let _ = write!(
        md,
        "FLOPs are those of the matrix products, counted exactly from each product's shape as the kernels run it (a multiply and an add per term), over every variant and seed of the last full-scale run. The peak is the best rate of independent {}-bit fused multiply-add chains on one core, the width of the kernel's column tiles on that processor (`rlbook::nn::peak`), measured by the most recent full-scale `rlbook run` or `rlbook regenerate`: {}. A rate is per busy core (FLOPs over the section's CPU time, on whichever threads did its work); the bound on both cores is the time both would need at the peak. On one core, the FLOP bound is the FLOPs at the peak; the roofline bound takes, product by product, the longer of that time and the time its operand bytes need at the read bandwidth of the cache level they fit in, and adds the section's counted element-wise work at its measured rates (the element-wise column; the paragraphs below the table); the last of these columns is the section's CPU time over the roofline bound. Reproductions run at once on one thread pool, so a section's wall time runs from its start to its finish while others ran too.\n\n",
        costs.fma_peak.as_ref().map_or(256, |s| s.vector_bits),
        peak_text(costs),
    );
    // A refused peak is a measurement recorded as refused, not a missing one.
    if peak.is_none() && costs.fma_peak.is_none() {
        missing.push("the FMA peak (`results/perf/sections.json`)".to_string());
    }
    md += "| section | matrix-product FLOPs | fused | CPU time | GFLOP/s per busy core | share of the peak | bound on both cores | FLOP bound, one core | element-wise at its rates, one core | roofline bound, one core | CPU time over the roofline bound | wall, start to finish | peak memory, run alone | peak heap | run on |\n|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n";
    let rows = roofline::deep_rows(costs);
    if deep.is_empty() {
        missing.push("FLOP counts of the deep reproductions (`results/perf/sections.json`)".into());
    }
    for ((id, s), row) in deep.iter().zip(&rows) {
        let flops = (s.flops_fused + s.flops_separate) as f64;
        let (roof, over) = match (row.roofline_s, row.over_roofline()) {
            (Some(b), Some(r)) => (fmt_time(b), format!("{}×", sig3(r))),
            _ => ("not measured".to_string(), "not measured".to_string()),
        };
        let rate = flops / s.cpu_s;
        let (share, bound) = match peak {
            Some(p) => (
                format!("{:.0}%", 100.0 * rate / p),
                fmt_time(flops / (2.0 * p)),
            ),
            None => ("–".into(), "–".into()),
        };
        let _ = writeln!(
            md,
            "| {id} | {} | {:.0}% | {} | {} | {share} | {bound} | {} | {} | {roof} | {over} | {} | {} | {} | {} |",
            sci(flops),
            100.0 * s.flops_fused as f64 / flops,
            fmt_time(s.cpu_s),
            sig3(rate / 1e9),
            row.flop_s.map_or("–".into(), fmt_time),
            row.elementwise_s
                .map_or_else(|| "not measured".to_string(), fmt_time),
            fmt_time(s.wall_s),
            s.peak_rss_bytes.map_or("–".into(), mib),
            s.peak_heap_bytes.map_or("–".into(), mib),
            s.date,
        );
    }
    match (&costs.suite, peak) {
        (Some(suite), Some(p)) => {
            let total: f64 = costs
                .sections
                .values()
                .map(|s| (s.flops_fused + s.flops_separate) as f64)
                .sum();
            let bound = total / (suite.threads as f64 * p);
            let cores = suite.threads as f64;
            let roof = rows
                .iter()
                .map(|r| r.roofline_s)
                .sum::<Option<f64>>()
                .filter(|_| !rows.is_empty())
                .map_or_else(
                    || " Its roofline bound is not measured.".to_string(),
                    |b| {
                        format!(
                            " Its roofline bound on {} cores is {}: the wall time is {}× it.",
                            suite.threads,
                            fmt_time(b / cores),
                            sig3(suite.wall_s / (b / cores)),
                        )
                    },
                );
            let _ = writeln!(
                md,
                "\nThe whole suite ({} reproductions on {} threads, {}): {} FLOPs, whose bound on {} cores at the peak is {}; it took {} wall ({}× the bound) and {} CPU ({:.2} cores busy on average), with a peak memory of {}.{roof}",
                suite.reproductions,
                suite.threads,
                suite.date,
                sci(total),
                suite.threads,
                fmt_time(bound),
                fmt_time(suite.wall_s),
                sig3(suite.wall_s / bound),
                fmt_time(suite.cpu_s),
                suite.cpu_s / suite.wall_s,
                suite.peak_rss_bytes.map_or("–".into(), mib),
            );
        }
        // Without a peak there is no bound; the paragraph above says why.
        (Some(_), None) => {}
        (None, _) => missing.push("a whole-suite run (`rlbook regenerate`)".into()),
    }
    (md, missing)
}

/// The peak as the page states it: its rate with the window it was timed in, or, for a file
/// written before the peak was gated, with that said; a refused peak is not measured, and
/// why; none at all is "–".
fn peak_text(costs: &Costs) -> String {
    let rate = |p: f64| format!("{} GFLOP/s per core", sig3(p / 1e9));
    match (costs.fma_peak(), &costs.fma_peak) {
        (Some(p), Some(s)) => format!(
            "{} ({}, {}, best of {} trials while other processes used {:.1}% of a core)",
            rate(p),
            s.date,
            s.cpu,
            s.trials,
            100.0 * s.other_share
        ),
        (Some(p), None) => format!(
            "{} (timed before the peak was measured under the quiet gate, at a load that was not measured)",
            rate(p)
        ),
        (None, Some(s)) => format!(
            "not measured, because the last sitting's peak ({}, {}) was refused: {}, so the columns that need it are empty",
            s.date,
            s.cpu,
            s.refusal().unwrap_or_default()
        ),
        (None, None) => "–".into(),
    }
}

/// `1.23 × 10^12`, for counts too large to read digit by digit.
fn sci(x: f64) -> String {
    if x <= 0.0 || !x.is_finite() {
        return sig3(x);
    }
    let e = x.log10().floor();
    format!("{:.2} × 10<sup>{e}</sup>", x / 10f64.powf(e))
}

fn mib(bytes: u64) -> String {
    format!("{} MiB", sig3(bytes as f64 / (1u64 << 20) as f64))
}

#[cfg(test)]
mod tests {
    use super::super::data::{SectionCost, Suite};
    use super::*;

    fn costs() -> Costs {
        let mut c = Costs {
            fma_peak_flops_per_s: Some(100e9),
            suite: Some(Suite {
                reproductions: 2,
                threads: 2,
                wall_s: 30.0,
                cpu_s: 50.0,
                peak_rss_bytes: Some(3 << 20),
                date: "2026-01-02".into(),
            }),
            ..Costs::default()
        };
        c.sections.insert(
            "13.8.3".into(),
            SectionCost {
                cpu_s: 40.0,
                wall_s: 25.0,
                flops_fused: 0,
                flops_separate: 2_000_000_000_000,
                peak_rss_bytes: None,
                peak_heap_bytes: Some(5 << 20),
                date: "2026-01-02".into(),
                products: Vec::new(),
                transposed: Vec::new(),
                products_alone: None,
                elements: Default::default(),
            },
        );
        c.sections.insert(
            "13.5".into(),
            SectionCost {
                cpu_s: 10.0,
                wall_s: 5.0,
                flops_fused: 0,
                flops_separate: 0,
                peak_rss_bytes: Some(1 << 20),
                peak_heap_bytes: None,
                date: "2026-01-02".into(),
                products: Vec::new(),
                transposed: Vec::new(),
                products_alone: None,
                elements: Default::default(),
            },
        );
        c
    }

    #[test]
    fn rates_shares_and_bounds_follow_from_the_file() {
        let (md, missing) = section(Some(&costs()));
        assert!(missing.is_empty(), "{missing:?}");
        // 2e12 FLOPs in 40 CPU-s: 50 GFLOP/s, half the peak; 10 s on two cores at the peak.
        assert!(
            md.contains("| 13.8.3 | 2.00 × 10<sup>12</sup> | 0% | 40.0 s | 50.0 | 50% | 10.0 s |"),
            "{md}"
        );
        // Peak heap where recorded; the memory of a shared process is not one section's.
        assert!(
            md.contains("| 25.0 s | – | 5.00 MiB | 2026-01-02 |"),
            "{md}"
        );
        // Sections without products have no row.
        assert!(!md.contains("| 13.5 |"), "{md}");
        assert!(
            md.contains(
                "bound on 2 cores at the peak is 10.0 s; it took 30.0 s wall (3.00× the bound)"
            ),
            "{md}"
        );
    }

    /// With a quiet probe, the shapes of its products, quiet element-wise rates and its counted
    /// elements, a section's CPU time stands against its roofline bound: a million 1×256×256
    /// products live in L2 (512 KiB) and at 100 GB/s their bytes take 2.64 s; 1.36 billion
    /// Adam parameters at 1 per ns take 1.36 s; the bound is 4.00 s, 40 CPU-s is 10.0 times
    /// that, and the suite's 30 s wall 15.0 times the bound on two cores. Without the shapes,
    /// the counts or the rates, or with a refused probe, the bound is not measured.
    #[test]
    fn the_roofline_bound_needs_a_quiet_probe_and_the_shapes() {
        use super::super::bandwidth::{Probe, Sitting};
        let caches: std::collections::BTreeMap<String, f64> =
            [("L1", 32768.0), ("L2", 524_288.0), ("L3", 33_554_432.0)]
                .into_iter()
                .map(|(k, v)| (k.to_string(), v))
                .collect();
        let probe = |share: f64| {
            Probe::judged(
                Sitting {
                    date: "2026-01-02".into(),
                    cpu: "EPYC".into(),
                    cache_bytes: caches.clone(),
                    trials: 5,
                    min_trial_s: 0.05,
                },
                &[
                    ("L1", 16384.0, 200e9),
                    ("L2", 262_144.0, 100e9),
                    ("L3", 16_777_216.0, 50e9),
                    ("memory", 268_435_456.0, 10e9),
                ],
                2.0,
                share,
            )
        };
        let mut c = costs();
        c.bandwidth = Some(probe(0.01));
        let (md, _) = section(Some(&c));
        assert!(
            md.contains("| 10.0 s | 20.0 s | not measured | not measured |"),
            "{md}"
        );
        assert!(md.contains("Its roofline bound is not measured."), "{md}");
        c.sections.get_mut("13.8.3").unwrap().products = vec![[1, 256, 256, 1_000_000]];
        let (md, _) = section(Some(&c));
        assert!(
            md.contains("| 20.0 s | not measured | not measured | not measured |"),
            "{md}"
        );
        let rates = |share: f64| {
            super::super::elementwise::Rates::judged(
                ("2026-01-02", "EPYC"),
                (10, 16384),
                [("adam".to_string(), 1e9)].into_iter().collect(),
                1.0,
                share,
            )
        };
        c.elementwise = Some(rates(0.01));
        let (md, _) = section(Some(&c));
        assert!(
            md.contains("| 20.0 s | not measured | not measured |"),
            "{md}"
        );
        c.sections.get_mut("13.8.3").unwrap().elements =
            [("adam".to_string(), 1_360_000_000)].into_iter().collect();
        let (md, missing) = section(Some(&c));
        assert!(missing.is_empty(), "{missing:?}");
        assert!(
            md.contains("| 10.0 s | 20.0 s | 1.36 s | 4.00 s | 10.00× |"),
            "{md}"
        );
        assert!(
            md.contains("Its roofline bound on 2 cores is 2.00 s: the wall time is 15.0× it."),
            "{md}"
        );
        c.elementwise = Some(rates(0.2));
        let (md, _) = section(Some(&c));
        assert!(
            md.contains("| 20.0 s | not measured | not measured | not measured |"),
            "{md}"
        );
        c.elementwise = Some(rates(0.01));
        c.bandwidth = Some(probe(0.2));
        let (md, _) = section(Some(&c));
        assert!(
            md.contains("| 20.0 s | 1.36 s | not measured | not measured |")
                && !md.contains("4.00 s"),
            "{md}"
        );
    }

    /// The peak's sentence follows its gate: a quiet window's rate with where and when; a
    /// file from before the gate says so; a refused window gives no rate, no share column and
    /// no bound, says why, and is not listed as missing.
    #[test]
    fn the_peak_is_used_only_from_a_quiet_window() {
        use super::super::peak::Peak;
        let mut c = costs();
        let (md, _) = section(Some(&c));
        assert!(
            md.contains(
                "100 GFLOP/s per core (timed before the peak was measured under the quiet gate"
            ),
            "{md}"
        );
        let q = Peak::judged(("2026-12-24", "AMD EPYC"), (50, 256), 100e9, 2.0, 0.004);
        c.fma_peak = Some(q.sitting);
        let (md, missing) = section(Some(&c));
        assert!(missing.is_empty(), "{missing:?}");
        assert!(
            md.contains("100 GFLOP/s per core (2026-12-24, AMD EPYC, best of 50 trials while other processes used 0.4% of a core)")
                && md.contains("| 50% | 10.0 s |"),
            "{md}"
        );
        let r = Peak::judged(("2026-12-25", "AMD EPYC"), (50, 256), 100e9, 2.0, 0.3);
        c.fma_peak_flops_per_s = r.flops_per_s;
        c.fma_peak = Some(r.sitting);
        let (md, missing) = section(Some(&c));
        assert!(
            md.contains("not measured, because the last sitting's peak (2026-12-25, AMD EPYC) was refused: other processes used 30.0% of a core")
                && md.contains("| 50.0 | – | – |")
                && !md.contains("100 GFLOP/s"),
            "{md}"
        );
        // The suite's bound needs the peak; the refused peak itself is not missing.
        assert!(
            missing.is_empty() && !md.contains("The whole suite"),
            "{missing:?}"
        );
        // A file that keeps a rate beside a refused window still gives none.
        c.fma_peak_flops_per_s = Some(100e9);
        assert_eq!(c.fma_peak(), None);
    }

    #[test]
    fn absent_measurements_are_listed() {
        let (md, missing) = section(Some(&Costs::default()));
        assert_eq!(missing.len(), 3, "{missing:?}");
        assert!(md.contains("`rlbook regenerate`: –"), "{md}");
        let (md, missing) = section(None);
        assert!(
            missing.is_empty() && md.contains("`rlbook regenerate`"),
            "{md}"
        );
    }
}
