//! The performance page's history section: each headline benchmark's normalised time over the
//! recorded sittings, as a table and two line charts (environments, learners), and how the
//! tracked set is checked and extended.

use super::history::{CALIBRATIONS, HEADLINE, HISTORY_FILE, Record, bench_commands};
use super::{GeneratedFile, fmt_time, sig3};
use crate::cli::instructions::Counts;
use crate::cli::instructions::workloads::WORKLOADS;
use anyhow::Result;
use rlbook::report::plot::{Series, line_chart_counted};
use std::fmt::Write as _;
use std::path::PathBuf;

/// Records shown in the table (the newest ones); the charts show all.
const TABLE_RECORDS: usize = 8;

/// A chart of the section: its file under `<results>/book`, its title, which ids it shows.
type Chart = (&'static str, &'static str, fn(&str) -> bool);

/// The section's charts.
const CHARTS: [Chart; 2] = [
    ("perf/history_envs.svg", "environment steps", |id: &str| {
        id.starts_with("env_step/")
    }),
    (
        "perf/history_learners.svg",
        "updates and sweeps",
        |id: &str| !id.starts_with("env_step/"),
    ),
];

/// Benchmark `id`'s normalised time in each record that has it and ran on the newest record's
/// CPU, relative to the first of them: (record number from 1, ratio).
fn relative(history: &[Record], id: &str) -> Vec<(usize, f64)> {
    let Some(newest) = history.last() else {
        return Vec::new();
    };
    let pts: Vec<(usize, f64)> = history
        .iter()
        .enumerate()
        .filter(|(_, r)| r.comparable(newest))
        .filter_map(|(i, r)| Some((i + 1, r.normalised(id)?)))
        .collect();
    let Some(&(_, first)) = pts.first() else {
        return Vec::new();
    };
    pts.into_iter().map(|(i, x)| (i, x / first)).collect()
}

/// The markdown of the section and its chart files.
pub fn section(
    history: &[Record],
    counts: Option<&Counts>,
    threshold: f64,
    tolerance: f64,
) -> Result<(String, Vec<GeneratedFile>)> {
    let mut md = String::from("\n### Tracked benchmarks over time\n\n");
    let mut files = Vec::new();
    writeln!(
        md,
        "Every `rlbook perf` adds one record to `results/{HISTORY_FILE}`: the commit, the machine, every benchmark's median and interval, and the calibration measured in the same sitting, `{}` (independent chains of fused multiply-adds, the most arithmetic one core does). Load from other jobs only ever adds time, so the figures below use each benchmark's fastest sample (criterion takes 10 to 100), which moves far less between sittings than the median; each is divided by the calibration's fastest sample in the same sitting, which removes a slower-clocked or different sitting, and then by the first record's value: 1.00 is the first record's speed, 1.20 is 20% slower. The latest median column is criterion's median as usual. Only records from the newest record's CPU are set against each other (the others show as –): a different processor changes the ratios too.\n",
        CALIBRATIONS[0]
    )?;
    if history.is_empty() {
        md += "No records yet.\n";
    } else {
        let shown = &history[history.len().saturating_sub(TABLE_RECORDS)..];
        let first = history.len() - shown.len();
        md += "| record | commit | date | CPU | calibration GFLOP/s |\n|---|---|---|---|---|\n";
        for (i, r) in shown.iter().enumerate() {
            writeln!(
                md,
                "| {} | `{}` | {} | {} | {:.1} |",
                first + i + 1,
                r.short_commit(),
                r.date,
                r.machine.cpu,
                r.calibration.gflops
            )?;
        }
        md += "\n| benchmark | latest median |";
        for i in 0..shown.len() {
            write!(md, " {} |", first + i + 1)?;
        }
        md += "\n|---|---|";
        md += &"---|".repeat(shown.len());
        md += "\n";
        for t in HEADLINE {
            let rel = relative(history, t.id);
            let latest = history
                .iter()
                .rev()
                .find_map(|r| r.benches.get(t.id))
                .map_or("–".to_string(), |e| fmt_time(e.median_ns * 1e-9));
            write!(md, "| `{}` ({}) | {latest} |", t.id, t.what)?;
            for i in 0..shown.len() {
                let n = first + i + 1;
                match rel.iter().find(|(k, _)| *k == n) {
                    Some((_, x)) => write!(md, " {x:.2} |")?,
                    None => md += " – |",
                }
            }
            md += "\n";
        }
        for (file, title, member) in CHARTS {
            let series: Vec<Series> = HEADLINE
                .iter()
                .filter(|t| member(t.id))
                .map(|t| Series {
                    name: t.id.to_string(),
                    points: relative(history, t.id)
                        .into_iter()
                        .map(|(i, x)| (i as f64, x))
                        .collect(),
                    band: None,
                })
                .filter(|s| !s.points.is_empty())
                .collect();
            if series.is_empty() {
                continue;
            }
            let svg = line_chart_counted(
                &format!("Tracked {title}, normalised"),
                "record",
                "fastest sample / calibration, relative to record 1",
                &series,
            )?;
            // A numbered figure with its data and code (the book's `{{#figure}}` tag); `file`
            // is `perf/<name>.svg` under results/book.
            let name = file.strip_prefix("perf/").unwrap_or(file);
            writeln!(
                md,
                "\n{{{{#figure book/perf {name} data=results/perf/history.jsonl code=src/cli/perf/trend.rs}}}}\nTracked {title} over the records, each benchmark's fastest sample over the calibration loop relative to its first record: a line that climbs is a benchmark that got slower.\n{{{{#endfigure}}}}"
            )?;
            files.push((PathBuf::from(file), svg));
        }
    }
    writeln!(
        md,
        "\n**Comparing a change.** `rlbook perf --compare` sets the estimates criterion holds now against the newest record from the same CPU (`--compare REV`: the record made at commit REV), normalised as above, and gives each benchmark's change with its noise band: the larger of the criterion intervals' combined half-width and the median step between successive records of that benchmark. It writes nothing, and exits with failure when a headline benchmark is slower by more than its noise band and by more than {:.0}%. The threshold is that high because these machines have two cores shared with other jobs: the same code measured twice moves by tens of percent in the median, and even the normalised fastest sample moves by a few percent for some benchmarks and by tens of percent for others when the machine is overloaded; those get wide noise bands from the history. A kernel made 30% slower still shows where the noise is small.",
        100.0 * threshold
    )?;
    writeln!(
        md,
        "\n**A check that noise cannot fool.** `cargo run -- instructions` runs a fixed small workload of each headline path under valgrind (callgrind, no cache simulation) and counts the instructions it executes, which do not depend on the machine's load; CI fails when a count rises by more than {:.0}% over `results/perf/instructions.json`. The same binary gives the same counts on every run (and nearly the same when it starts from another directory, which moves its stack), so the tolerance only has to absorb code-layout changes, while an extra pass over a workload's data costs far more. A change that is meant to cost more re-records the counts with `cargo run -- instructions --update` in the same commit and says why.",
        100.0 * tolerance
    )?;
    if let Some(c) = counts {
        writeln!(
            md,
            "\nThe committed counts ({}, {}; fused products on the {} path):\n",
            c.rustc, c.profile, c.kernel_path
        )?;
        md += "| workload | work | instructions |\n|---|---|---|\n";
        for w in WORKLOADS {
            let n = c
                .counts
                .get(w.name)
                .map_or("–".to_string(), |&n| sig3(n as f64));
            writeln!(md, "| `{}` | {} | {n} |", w.name, w.what)?;
        }
    }
    md += "\n**Re-measuring the tracked set** (a few minutes instead of the whole `cargo bench`), then recording it:\n\n```sh\n";
    for c in bench_commands() {
        md += &c;
        md += "\n";
    }
    md += "cargo run --release -- perf\n```\n";
    md += "\n**Adding a benchmark to the tracked set:** add its criterion id and bench target to `HEADLINE` in `src/cli/perf/history.rs` (the commands above and the table follow), and a workload of the same path to `WORKLOADS` in `src/cli/instructions/workloads.rs`, then `cargo run -- instructions --update`. Every benchmark of a sitting is recorded whether tracked or not, so a newly tracked one has its history from the records that measured it.\n";
    Ok((md, files))
}

#[cfg(test)]
mod tests {
    use super::super::history::tests::record;
    use super::*;

    #[test]
    fn the_section_charts_each_tracked_benchmark_relative_to_its_first_record() {
        let id = "env_step/CartPole-v1";
        let h = [
            record("a", 10, 100.0, &[(id, 1000.0)]),
            // Busier sitting (calibration twice as slow) and 10% slower code.
            record(
                "b",
                20_000,
                200.0,
                &[(id, 2200.0), ("pg/a2c_episode_update", 3.0)],
            ),
        ];
        let rel = relative(&h, id);
        assert_eq!(rel.len(), 2);
        assert!((rel[1].1 - 1.1).abs() < 1e-12);
        let (md, files) = section(&h, None, 0.25, 0.02).unwrap();
        assert!(md.contains("| 1.00 | 1.10 |"), "{md}");
        assert!(md.contains("25%") && md.contains("2%"));
        assert_eq!(files.len(), 2);
        assert!(files[0].1.contains("<svg"));
        let (empty, none) = section(&[], None, 0.25, 0.02).unwrap();
        assert!(empty.contains("No records yet") && none.is_empty());
    }
}
