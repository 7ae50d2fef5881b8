//! The performance page's table of the deep reproductions against the arithmetic limit, from
//! `results/perf/sections.json` ([`super::data::Costs`]).

use super::data::Costs;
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
    let peak = costs.fma_peak_flops_per_s;
    let deep: Vec<_> = costs
        .sections
        .iter()
        .filter(|(_, s)| s.flops_fused + s.flops_separate > 0)
        .collect();
    let _ = write!(
        md,
        "FLOPs are those of the matrix products, counted exactly from each product's shape as the kernels run it (a multiply and an add per term), over every variant and seed of the last full-scale run; the element-wise work around them (activations, losses, optimiser steps, environments) is not counted. The peak is the best rate of independent 256-bit fused multiply-add chains on one core (`rlbook::nn::peak`), measured by the most recent full-scale `rlbook run` or `rlbook regenerate`: {}. A rate is per busy core (FLOPs over the section's CPU time, on whichever threads did its work); the bound is the time both cores would need at the peak. Reproductions run at once on one thread pool, so a section's wall time runs from its start to its finish while others ran too.\n\n",
        peak.map_or("–".into(), |p| format!(
            "{} GFLOP/s per core",
            sig3(p / 1e9)
        )),
    );
    if peak.is_none() {
        missing.push("the FMA peak (`results/perf/sections.json`)".to_string());
    }
    md += "| section | matrix-product FLOPs | fused | CPU time | GFLOP/s per busy core | share of the peak | bound on both cores | wall, start to finish | peak memory, run alone | peak heap | run on |\n|---|---|---|---|---|---|---|---|---|---|---|\n";
    if deep.is_empty() {
        missing.push("FLOP counts of the deep reproductions (`results/perf/sections.json`)".into());
    }
    for (id, s) in &deep {
        let flops = (s.flops_fused + s.flops_separate) as f64;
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
            "| {id} | {} | {:.0}% | {} | {} | {share} | {bound} | {} | {} | {} | {} |",
            sci(flops),
            100.0 * s.flops_fused as f64 / flops,
            fmt_time(s.cpu_s),
            sig3(rate / 1e9),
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
            let _ = writeln!(
                md,
                "\nThe whole suite ({} reproductions on {} threads, {}): {} FLOPs, whose bound on {} cores at the peak is {}; it took {} wall ({}× the bound) and {} CPU ({:.2} cores busy on average), with a peak memory of {}.",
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
        _ => missing.push("a whole-suite run (`rlbook regenerate`)".into()),
    }
    (md, missing)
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
