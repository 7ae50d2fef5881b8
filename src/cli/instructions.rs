//! `rlbook instructions`: the regression check that timing noise cannot fool. Each workload of
//! [`workloads::WORKLOADS`] runs in its own process under valgrind's callgrind, which counts
//! the instructions executed inside [`workloads::measured_workload`] only; the counts are set
//! against the committed `results/perf/instructions.json`, and an increase beyond
//! [`TOLERANCE`] fails. A change that is meant to cost more re-records the counts
//! (`--update`) in the same commit and says why.

pub mod workloads;

use anyhow::{Context, Result, anyhow, bail};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::Path;
use std::process::Command;

/// Where the committed counts live, relative to the results directory.
pub const COUNTS_FILE: &str = "perf/instructions.json";

/// The largest increase of a workload's count that passes, as a fraction. The counts are exact
/// for a given binary (the same total on every run; `--update` counts twice and records nothing
/// unless both agree), and moving the binary to another directory or changing code outside the
/// workloads shifted a few of them by at most 0.006%, so 2% is a wide margin for such layout
/// effects while an extra loop in a hot path costs more (four extra iterations of a trivial
/// loop in CartPole's step: +3.9%).
pub const TOLERANCE: f64 = rlbook::pages::perf::INSTRUCTIONS_TOLERANCE;

/// How to re-record the counts after a change that is meant to cost more (or less).
pub const UPDATE_COMMAND: &str = "cargo run -- instructions --update";

/// The symbol pattern callgrind collects inside.
const TOGGLE: &str = "*measured_workload*";

/// The committed counts and what they were measured with: counts are only comparable for the
/// same compiler, build profile and kernel path.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Counts {
    /// The counting tool and its options.
    pub tool: String,
    /// `rustc --version` of the build that was counted.
    pub rustc: String,
    /// The cargo profile the counted binary was built with.
    pub profile: String,
    /// The code the fused network products ran on under valgrind
    /// ([`rlbook::nn::kernels::fused_kernel_path`]).
    pub kernel_path: String,
    /// Instructions executed by each workload.
    pub counts: BTreeMap<String, u64>,
}

/// The profile this binary was built with, and the features that change the counted code, as
/// the counts file names them.
fn profile() -> String {
    let base = if cfg!(debug_assertions) {
        "dev (opt-level 2, debug assertions)"
    } else {
        "release"
    };
    if cfg!(feature = "platform-libm") {
        format!("{base}, feature platform-libm")
    } else {
        base.to_string()
    }
}

/// Runs workload `name` natively and prints the kernel path; this is what valgrind runs.
pub fn run_workload(name: &str) -> Result<()> {
    let w = workloads::find(name)?;
    (w.run)().with_context(|| format!("workload {name}"))?;
    super::out::say!("kernel path: {}", rlbook::nn::kernels::fused_kernel_path());
    Ok(())
}

/// Counts every workload under callgrind; returns the counts with what they were measured with.
pub fn measure() -> Result<Counts> {
    let valgrind = Command::new("valgrind").arg("--version").output();
    let version = match valgrind {
        Ok(o) if o.status.success() => String::from_utf8_lossy(&o.stdout).trim().to_string(),
        _ => bail!("valgrind is not installed (Debian: apt-get install -y valgrind)"),
    };
    let exe = std::env::current_exe().context("locating this binary")?;
    let tmp = tempfile::tempdir()?;
    let mut counts = BTreeMap::new();
    let mut paths = BTreeMap::new();
    for (i, w) in workloads::WORKLOADS.iter().enumerate() {
        let out = tmp.path().join(format!("callgrind.{i}.out"));
        let o = Command::new("valgrind")
            .args(["--tool=callgrind", "--cache-sim=no"])
            .arg(format!("--toggle-collect={TOGGLE}"))
            .arg(format!("--callgrind-out-file={}", out.display()))
            .arg(&exe)
            .args(["instructions", "--workload", w.name])
            // The same environment on every machine: the stack the workload starts from (and
            // so any alignment-dependent path of memcpy and friends) does not move with it.
            .env_clear()
            .env("PATH", std::env::var_os("PATH").unwrap_or_default())
            .output()
            .context("running valgrind")?;
        if !o.status.success() {
            bail!(
                "workload {} failed under valgrind:\n{}",
                w.name,
                String::from_utf8_lossy(&o.stderr)
            );
        }
        let stdout = String::from_utf8_lossy(&o.stdout);
        let path = stdout
            .lines()
            .find_map(|l| l.strip_prefix("kernel path: "))
            .ok_or_else(|| anyhow!("workload {} printed no kernel path", w.name))?;
        paths.insert(path.to_string(), w.name);
        let text = std::fs::read_to_string(&out)
            .with_context(|| format!("reading callgrind's output {}", out.display()))?;
        let n = callgrind_total(&text)?;
        if n == 0 {
            bail!(
                "workload {}: no instructions inside {TOGGLE} (was the function inlined or renamed?)",
                w.name
            );
        }
        counts.insert(w.name.to_string(), n);
    }
    if paths.len() != 1 {
        bail!("the workloads ran on different kernel paths: {paths:?}");
    }
    Ok(Counts {
        tool: format!("{version} --tool=callgrind --cache-sim=no --toggle-collect={TOGGLE}"),
        rustc: crate::cli::perf::rustc_version(),
        profile: profile(),
        kernel_path: paths.into_keys().next().unwrap_or_default(),
        counts,
    })
}

/// The instruction total of a callgrind output file (its `summary:` or `totals:` line).
fn callgrind_total(text: &str) -> Result<u64> {
    text.lines()
        .find_map(|l| {
            l.strip_prefix("summary:")
                .or_else(|| l.strip_prefix("totals:"))
        })
        .and_then(|v| v.split_whitespace().next())
        .ok_or_else(|| anyhow!("no summary line in callgrind's output"))?
        .parse()
        .context("parsing callgrind's summary")
}

/// Reads the committed counts.
pub fn load(path: &Path) -> Result<Counts> {
    let text =
        rlbook::fsx::read_regular(path).with_context(|| format!("reading {}", path.display()))?;
    serde_json::from_str(&text).with_context(|| format!("parsing {}", path.display()))
}

/// Writes `counts` to `path` whole (a temporary file in the same directory, then a rename).
pub fn save(counts: &Counts, path: &Path) -> Result<()> {
    crate::cli::perf::write_atomically(path, &(serde_json::to_string_pretty(counts)? + "\n"))
}

/// The check's report and whether it passed.
#[derive(Debug, Clone, PartialEq)]
pub struct Verdict {
    /// A table of every workload and what is wrong, for the terminal.
    pub report: String,
    /// No count rose beyond [`TOLERANCE`] and the conditions matched.
    pub passed: bool,
}

/// Sets `measured` against `committed`: fails on an increase beyond `tolerance`, on a workload
/// without a committed count (or a count without a workload), and when the two were measured
/// with a different compiler, profile or kernel path (then the counts say nothing).
pub fn judge(committed: &Counts, measured: &Counts, tolerance: f64) -> Verdict {
    let mut report = String::new();
    let mut problems = Vec::new();
    for (what, a, b) in [
        ("compiler", &committed.rustc, &measured.rustc),
        ("profile", &committed.profile, &measured.profile),
        ("kernel path", &committed.kernel_path, &measured.kernel_path),
    ] {
        if a != b {
            problems.push(format!(
                "the counts were recorded with {what} `{a}`, this run used `{b}`: counts depend on it, so they cannot be compared"
            ));
        }
    }
    let _ = writeln!(
        report,
        "{:<26} {:>14} {:>14} {:>9}",
        "workload", "committed", "measured", "change"
    );
    let mut cheaper = Vec::new();
    for (name, &now) in &measured.counts {
        let Some(&then) = committed.counts.get(name) else {
            let _ = writeln!(report, "{name:<26} {:>14} {now:>14}", "–");
            problems.push(format!("{name} has no committed count"));
            continue;
        };
        let change = now as f64 / then as f64 - 1.0;
        let mark = if change > tolerance {
            problems.push(format!(
                "{name} executes {:+.2}% instructions (tolerance {:.0}%)",
                100.0 * change,
                100.0 * tolerance
            ));
            "  MORE"
        } else if change < -tolerance {
            cheaper.push(name.as_str());
            "  less"
        } else {
            ""
        };
        let _ = writeln!(
            report,
            "{name:<26} {then:>14} {now:>14} {:>+8.3}%{mark}",
            100.0 * change
        );
    }
    for name in committed.counts.keys() {
        if !measured.counts.contains_key(name) {
            problems.push(format!("{name} is committed but no workload has that name"));
        }
    }
    if !cheaper.is_empty() {
        let _ = writeln!(
            report,
            "\ncheaper beyond the tolerance: {}; `{UPDATE_COMMAND}` records the new counts",
            cheaper.join(", ")
        );
    }
    let passed = problems.is_empty();
    if passed {
        let _ = writeln!(
            report,
            "\ninstructions: {} workloads within {:.0}% of the committed counts",
            measured.counts.len(),
            100.0 * tolerance
        );
    } else {
        report += "\n";
        for p in &problems {
            let _ = writeln!(report, "FAIL: {p}");
        }
        let _ = writeln!(
            report,
            "If the change is meant to cost more (or the toolchain changed), re-record the counts with `{UPDATE_COMMAND}` and commit results/perf/instructions.json saying why."
        );
    }
    Verdict { report, passed }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn counts(pairs: &[(&str, u64)]) -> Counts {
        Counts {
            tool: "valgrind".into(),
            rustc: "rustc 1".into(),
            profile: profile(),
            kernel_path: "portable".into(),
            counts: pairs.iter().map(|&(k, v)| (k.to_string(), v)).collect(),
        }
    }

    #[test]
    fn an_increase_beyond_the_tolerance_fails() {
        let base = counts(&[("a", 1_000_000), ("b", 2_000)]);
        let same = judge(&base, &base, TOLERANCE);
        assert!(same.passed, "{}", same.report);
        let small = judge(&base, &counts(&[("a", 1_019_000), ("b", 2_000)]), TOLERANCE);
        assert!(small.passed, "{}", small.report);
        let big = judge(&base, &counts(&[("a", 1_021_000), ("b", 2_000)]), TOLERANCE);
        assert!(!big.passed);
        assert!(
            big.report.contains("FAIL: a executes +2.10%"),
            "{}",
            big.report
        );
        assert!(big.report.contains(UPDATE_COMMAND));
        // Cheaper passes, with a hint to lock the saving in.
        let less = judge(&base, &counts(&[("a", 500_000), ("b", 2_000)]), TOLERANCE);
        assert!(less.passed && less.report.contains("cheaper beyond"));
    }

    #[test]
    fn missing_or_incomparable_counts_fail() {
        let base = counts(&[("a", 10)]);
        assert!(!judge(&base, &counts(&[("a", 10), ("new", 5)]), TOLERANCE).passed);
        assert!(!judge(&base, &counts(&[]), TOLERANCE).passed);
        let mut other = base.clone();
        other.kernel_path = "x86-64 FMA3+AVX2".into();
        let v = judge(&base, &other, TOLERANCE);
        assert!(
            !v.passed && v.report.contains("kernel path"),
            "{}",
            v.report
        );
    }

    #[test]
    fn callgrind_totals_parse() {
        let text = "version: 1\ncmd: x\nevents: Ir\nsummary: 12345\n\nfn=(1) f\n1 12345\n";
        assert_eq!(callgrind_total(text).unwrap(), 12345);
        assert!(callgrind_total("events: Ir\n").is_err());
    }

    /// The committed counts name exactly the workloads that exist and were recorded in this
    /// build profile, so a renamed or added workload cannot go uncounted until CI runs valgrind.
    #[test]
    fn the_committed_counts_cover_every_workload() {
        let root = Path::new(env!("CARGO_MANIFEST_DIR"));
        let c = load(&root.join("results").join(COUNTS_FILE)).unwrap();
        let names: Vec<&str> = workloads::WORKLOADS.iter().map(|w| w.name).collect();
        let committed: Vec<&str> = c.counts.keys().map(String::as_str).collect();
        let mut sorted = names.clone();
        sorted.sort_unstable();
        assert_eq!(committed, sorted);
        assert!(c.counts.values().all(|&n| n > 0));
    }
}
