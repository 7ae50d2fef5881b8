//! The performance page's history section: each headline benchmark's normalised time over the
//! recorded sittings, as a table and two line charts (environments, learners), and how the
//! tracked set is checked and extended. The charts are drawn by [`charts`] into
//! `results/perf/` when the history grows (`rlbook perf`, `rlbook claims`); the page names
//! them as numbered figures.

use super::data::{Counts, WORKLOADS};
use super::history::{CALIBRATIONS, HEADLINE, HISTORY_FILE, Record, bench_commands};
use super::{fmt_time, sig3};
use crate::report::plot::{Series, line_chart_counted};
use std::fmt::Write as _;

/// A result of this module's formatting (writing into a `String` cannot fail otherwise).
type Fmt<T> = std::result::Result<T, std::fmt::Error>;

/// Records shown in the table (the newest ones); the charts show all.
const TABLE_RECORDS: usize = 8;

/// The fewest sittings on one CPU a chart is drawn from: a single sitting is one point, which
/// says nothing about a trend, so it is shown as a table instead.
const MIN_SITTINGS: usize = 2;

/// The records the charts set against each other, those from the newest record's CPU with its
/// calibration, as (record number from 1, record).
fn sittings(history: &[Record]) -> Vec<(usize, &Record)> {
    let Some(newest) = history.last() else {
        return Vec::new();
    };
    history
        .iter()
        .enumerate()
        .filter(|(_, r)| r.comparable(newest))
        .map(|(i, r)| (i + 1, r))
        .collect()
}

/// A chart of the section: its file under `results/perf/`, its title, which ids it shows.
type Chart = (&'static str, &'static str, fn(&str) -> bool);

/// The section's charts.
const CHARTS: [Chart; 2] = [
    ("history_envs.svg", "environment steps", |id: &str| {
        id.starts_with("env_step/")
    }),
    ("history_learners.svg", "updates and sweeps", |id: &str| {
        !id.starts_with("env_step/")
    }),
];

/// The series of one chart: each tracked benchmark it shows that has points.
fn series(history: &[Record], member: fn(&str) -> bool) -> Vec<Series> {
    HEADLINE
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
        .collect()
}

/// Every file [`charts`] can draw, under `results/perf/`: those it does not draw for a history
/// are not part of the page (`rlbook claims perf` removes them).
pub fn chart_files() -> impl Iterator<Item = &'static str> {
    CHARTS.iter().map(|(file, _, _)| *file)
}

/// The charts of the history, as (file name under `results/perf/`, SVG), each with a marker at
/// every point; a chart without points, or from fewer than [`MIN_SITTINGS`] sittings on the
/// newest record's CPU, is left out.
pub fn charts(history: &[Record]) -> crate::Result<Vec<(&'static str, String)>> {
    let mut out = Vec::new();
    if sittings(history).len() < MIN_SITTINGS {
        return Ok(out);
    }
    for (file, title, member) in CHARTS {
        let series = series(history, member);
        if series.is_empty() {
            continue;
        }
        let svg = line_chart_counted(
            &format!("Tracked {title}, normalised"),
            "record",
            "fastest sample / calibration, relative to record 1",
            &series,
        )?;
        out.push((file, svg));
    }
    Ok(out)
}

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

/// The markdown of the section (the charts it names are [`charts`]).
pub fn section(
    history: &[Record],
    counts: Option<&Counts>,
    threshold: f64,
    tolerance: f64,
) -> Fmt<String> {
    let mut md = String::from("\n### Tracked benchmarks over time\n\n");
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
        md += &over_time(history)?;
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
        for (name, what) in WORKLOADS {
            let n = c
                .counts
                .get(*name)
                .map_or("–".to_string(), |&n| sig3(n as f64));
            writeln!(md, "| `{name}` | {what} | {n} |")?;
        }
    }
    md += "\n**Re-measuring the tracked set** (a few minutes instead of the whole `cargo bench`), then recording it:\n\n```sh\n";
    for c in bench_commands() {
        md += &c;
        md += "\n";
    }
    md += "cargo run --release -- perf\n```\n";
    md += "\n**Adding a benchmark to the tracked set:** add its criterion id and bench target to `HEADLINE` in `src/pages/perf/history.rs` (the commands above and the table follow), and a workload of the same path to `WORKLOADS` in `src/cli/instructions/workloads.rs` (with its description in `src/pages/perf/data.rs`), then `cargo run -- instructions --update`. Every benchmark of a sitting is recorded whether tracked or not, so a newly tracked one has its history from the records that measured it.\n";
    Ok(md)
}

/// The charts' part of the section: the figures when the newest record's CPU has at least
/// [`MIN_SITTINGS`] sittings, else a table of its one sitting and why it has no chart.
fn over_time(history: &[Record]) -> Fmt<String> {
    let mut md = String::new();
    let sittings = sittings(history);
    let Some(&(n, newest)) = sittings.last() else {
        return Ok(md);
    };
    let cpu = &newest.machine.cpu;
    if sittings.len() < MIN_SITTINGS {
        writeln!(
            md,
            "\nOne sitting is not a history: {cpu}, the newest record's CPU, has only record {n}, so there is no line to draw yet, only the values a chart would start from. A second `rlbook perf` on this CPU adds the charts.\n"
        )?;
        md += "| record | date | commit | CPU | calibration fastest sample |\n|---|---|---|---|---|\n";
        writeln!(
            md,
            "| {n} | {} | `{}` | {cpu} | {} |",
            newest.date,
            newest.short_commit(),
            fmt_time(newest.calibration.estimate.typical_ns() * 1e-9)
        )?;
        md += "\n| benchmark | fastest sample | over the calibration's |\n|---|---|---|\n";
        for t in HEADLINE {
            let (Some(b), Some(x)) = (newest.benches.get(t.id), newest.normalised(t.id)) else {
                continue;
            };
            writeln!(
                md,
                "| `{}` ({}) | {} | {x:.2} |",
                t.id,
                t.what,
                fmt_time(b.typical_ns() * 1e-9)
            )?;
        }
        return Ok(md);
    }
    let numbers: Vec<String> = sittings.iter().map(|(i, _)| i.to_string()).collect();
    for (file, title, member) in CHARTS {
        if series(history, member).is_empty() {
            continue;
        }
        // A numbered figure with its data and code (the book's `{{#figure}}` tag).
        writeln!(
            md,
            "\n{{{{#figure perf {file} data=results/perf/history.jsonl code=src/pages/perf/trend.rs}}}}\nTracked {title} at the {} sittings recorded on {cpu} (records {}), a marker at each: every benchmark's fastest sample over the calibration loop, relative to its first of these records (1.00; above it is slower, below it is faster).\n{{{{#endfigure}}}}",
            sittings.len(),
            numbers.join(", ")
        )?;
    }
    Ok(md)
}

#[cfg(test)]
mod tests {
    use super::super::history::{Calibration, Estimate, Machine};
    use super::*;

    /// A record of one sitting with the calibration at `cal_ns` and `benches` as (id, ns).
    fn record(commit: &str, t: u64, cal_ns: f64, benches: &[(&str, f64)]) -> Record {
        let est = |ns: f64| Estimate {
            median_ns: ns,
            low_ns: ns,
            high_ns: ns,
            fastest_ns: Some(ns),
        };
        Record {
            commit: commit.into(),
            dirty: false,
            date: "2026-01-01".into(),
            measured_unix: t,
            machine: Machine {
                cpu: "test cpu".into(),
                logical_cores: 2,
                simd_flags: vec![],
                rustc: "rustc 1".into(),
            },
            calibration: Calibration {
                bench: CALIBRATIONS[0].into(),
                gflops: 1000.0 / cal_ns,
                estimate: est(cal_ns),
            },
            benches: benches
                .iter()
                .map(|&(id, ns)| (id.into(), est(ns)))
                .collect(),
        }
    }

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
        let md = section(&h, None, 0.25, 0.02).unwrap();
        assert!(md.contains("| 1.00 | 1.10 |"), "{md}");
        assert!(md.contains("25%") && md.contains("2%"));
        assert_eq!(md.matches("{{#figure perf history_").count(), 2, "{md}");
        let files = charts(&h).unwrap();
        assert_eq!(files.len(), 2);
        assert!(files[0].1.contains("<svg"));
        let empty = section(&[], None, 0.25, 0.02).unwrap();
        assert!(empty.contains("No records yet") && !empty.contains("{{#figure"));
        assert!(charts(&[]).unwrap().is_empty());
    }

    /// One sitting on the newest CPU is a point, not a history: the page shows that sitting's
    /// figures as a table and draws no chart; from two sittings on, the charts are drawn with a
    /// marker at every point and a caption that claims no direction.
    #[test]
    fn one_sitting_is_a_table_and_two_are_a_chart_with_markers() {
        let id = "env_step/CartPole-v1";
        let other_cpu = |mut r: Record| {
            r.machine.cpu = "other cpu".into();
            r
        };
        // Two sittings on another CPU, then the newest CPU's only one.
        let one = [
            other_cpu(record("a", 10, 100.0, &[(id, 1000.0)])),
            other_cpu(record("b", 20, 100.0, &[(id, 1100.0)])),
            record("c0ffee1234567", 30, 50.0, &[(id, 400.0)]),
        ];
        assert!(charts(&one).unwrap().is_empty());
        let md = section(&one, None, 0.25, 0.02).unwrap();
        assert!(!md.contains("{{#figure"), "{md}");
        assert!(md.contains("One sitting is not a history"), "{md}");
        // The sitting's date, commit and the ratio a chart would plot (400 / 50).
        assert!(
            md.contains("| 3 | 2026-01-01 | `c0ffee1234` | test cpu |"),
            "{md}"
        );
        assert!(md.contains("| 8.00 |"), "{md}");

        let two = [
            record("a", 10, 100.0, &[(id, 1000.0)]),
            record(
                "b",
                20,
                100.0,
                &[(id, 1200.0), ("pg/a2c_episode_update", 3.0)],
            ),
        ];
        let files = charts(&two).unwrap();
        assert_eq!(files.len(), 2);
        // CartPole has two points; the learner series has only the second record's one.
        assert!(files[0].1.matches("<circle").count() >= 2, "{}", files[0].1);
        assert!(files[1].1.matches("<circle").count() >= 1, "{}", files[1].1);
        let md = section(&two, None, 0.25, 0.02).unwrap();
        assert_eq!(md.matches("{{#figure perf history_").count(), 2, "{md}");
        assert!(!md.contains("One sitting is not a history"), "{md}");
        assert!(!md.contains("climbs"), "{md}");
        assert!(md.contains("the 2 sittings recorded on test cpu"), "{md}");
    }

    /// The committed charts are what the committed history gives: a record added without
    /// `rlbook perf` (or `rlbook claims`) fails here.
    #[test]
    fn the_committed_charts_are_drawn_from_the_committed_history() {
        let results = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("results");
        let history = super::super::history::load(&results.join(HISTORY_FILE)).unwrap();
        let files = charts(&history).unwrap();
        for name in chart_files() {
            let path = results.join("perf").join(name);
            let committed = std::fs::read_to_string(&path).ok();
            let drawn = files.iter().find(|(f, _)| *f == name).map(|(_, svg)| svg);
            assert!(
                committed.as_ref() == drawn,
                "{} is stale: run `cargo run -- claims perf`",
                path.display()
            );
        }
    }
}
