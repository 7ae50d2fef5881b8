//! The peer comparisons timed side by side (`tools/peers/results/side_by_side.json`, written
//! by `examples/side_by_side.rs`): rlbook's and the Python peer's process for the same named
//! workload, alternated for several rounds, each round's ratio of CPU seconds, and the median
//! with its range.

use super::derive::median;
use super::sig3;
use crate::{Error, Result};
use serde::Deserialize;
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::Path;

/// The file, relative to `tools/peers/results`.
pub const FILE: &str = "side_by_side.json";

/// What each workload is; `examples/peer_workload.rs` and `tools/peers/workload.py` do the
/// same work under the same names.
pub const WORK: [(&str, &str); 12] = [
    ("13.6.1", "Blackjack MC control, 10,000 episodes"),
    (
        "13.6.2",
        "random walk, 100 runs (100 episodes × 7 methods each)",
    ),
    ("13.6.3", "SARSA on CliffWalking, 5,000 episodes"),
    ("13.6.4", "Q-learning on Taxi, 1,000 episodes"),
    (
        "13.8.2-reinforce",
        "REINFORCE on Pendulum, 5 updates of 4 × 300 steps",
    ),
    (
        "13.8.3",
        "A2C on MountainCar, 20 episodes (up to 200 steps) and their updates",
    ),
    (
        "13.9.1-epsilon_greedy",
        "ε-greedy bandit, 200 runs of 1,000 pulls",
    ),
    ("13.9.1-softmax", "softmax bandit, 50 runs of 1,000 pulls"),
    (
        "13.9.3-baseline",
        "Q-learning on the 5×5 grid, 20 learners of 500 episodes, unshaped",
    ),
    ("13.9.3-shaped", "the same, shaped, 10 learners"),
    (
        "ppo-A",
        "PPO config A on Pendulum (300,000 steps), trained and evaluated",
    ),
    (
        "ppo-B",
        "PPO config B on Pendulum (500,000 steps), trained and evaluated",
    ),
];

/// One workload timed side by side.
#[derive(Debug, Clone, PartialEq)]
pub struct Pair {
    /// Rounds (one process of each side per round).
    pub rounds: usize,
    /// rlbook's CPU seconds per round.
    pub ours: Vec<f64>,
    /// The Python side's CPU seconds per round.
    pub theirs: Vec<f64>,
    /// Median, smallest and largest ratio theirs/ours over the rounds.
    pub ratio: (f64, f64, f64),
    /// The machine's one-minute load average before and after the rounds.
    pub load: (Option<f64>, Option<f64>),
    /// When and where it was measured.
    pub date: String,
    /// The processor.
    pub cpu: String,
    /// The command that measured it.
    pub command: String,
}

impl Pair {
    /// "median× [min – max]", or "ratio× (one round)" where a single round gives no range.
    pub fn ratio_cell(&self) -> String {
        let (m, lo, hi) = self.ratio;
        if self.rounds < 2 {
            return format!("{}× (one round)", sig3(m));
        }
        format!("{}× [{} – {}]", sig3(m), sig3(lo), sig3(hi))
    }
}

/// One side's rounds in the file.
#[derive(Debug, Clone, Default, Deserialize)]
struct Side {
    /// CPU seconds of each round's process.
    #[serde(default)]
    cpu_s: Vec<f64>,
}

/// One workload as `examples/side_by_side.rs` writes it (its own summary of the ratio is
/// ignored: the page recomputes it from the rounds).
#[derive(Debug, Clone, Deserialize)]
struct Workload {
    #[serde(default)]
    rlbook: Side,
    #[serde(default)]
    python: Side,
    #[serde(default)]
    load_average: Vec<Option<f64>>,
    #[serde(default)]
    date: Option<String>,
    #[serde(default)]
    cpu: Option<String>,
    #[serde(default)]
    command: Option<String>,
}

/// The whole file.
#[derive(Debug, Clone, Deserialize)]
struct File {
    workloads: BTreeMap<String, Workload>,
}

/// Every workload in `peers/side_by_side.json`, by name; empty when the file is absent.
pub fn load(peers: &Path) -> Result<BTreeMap<String, Pair>> {
    let path = peers.join(FILE);
    let Some(doc) = super::data::read_json_if_present::<File>(&path)? else {
        return Ok(BTreeMap::new());
    };
    let mut out = BTreeMap::new();
    for (name, w) in doc.workloads {
        let (ours, theirs) = (w.rlbook.cpu_s, w.python.cpu_s);
        if ours.is_empty() || ours.len() != theirs.len() {
            return Err(Error::format(
                path.display().to_string(),
                format!("{name} has no paired rounds"),
            ));
        }
        // The ratio is recomputed from the rounds, so the page never quotes a summary that
        // disagrees with the times it summarises.
        let ratios: Vec<f64> = ours.iter().zip(&theirs).map(|(a, b)| b / a).collect();
        let lo = ratios.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = ratios.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let text = |k: Option<String>| k.unwrap_or_else(|| "?".to_string());
        out.insert(
            name,
            Pair {
                rounds: ours.len(),
                ratio: (median(&ratios), lo, hi),
                ours,
                theirs,
                load: (
                    w.load_average.first().copied().flatten(),
                    w.load_average.get(1).copied().flatten(),
                ),
                date: text(w.date),
                cpu: text(w.cpu),
                command: text(w.command),
            },
        );
    }
    Ok(out)
}

use super::fmt_time as secs;

/// The page's section: every pair with its rounds, medians, ratio and range, load and command.
pub fn section(
    pairs: &BTreeMap<String, Pair>,
    missing: &mut Vec<String>,
) -> std::result::Result<String, std::fmt::Error> {
    let mut md = String::from("\n### Side by side, whole processes\n\n");
    md += "Each pair was timed in one run: rlbook's `peer_workload NAME` (an example program) and the Python peer's `tools/peers/workload.py NAME`, both doing the work in the second column as whole processes (start-up included), one thread each (`OMP_NUM_THREADS=1`), alternated (ours, theirs, ours, theirs, …) for the rounds shown. Each process's CPU seconds (user plus system) are the kernel's account of the finished process; the speed-up is the Python side's CPU seconds over ours in each round, given as the median over the rounds with the smallest and largest in brackets. The machine is shared with other jobs (the load column is its one-minute load average before and after the rounds): alternating makes that load fall on both sides, and the bracket shows how much it moved the ratio.\n\n";
    md += "| workload | work | rounds | Python CPU time (median) | rlbook CPU time (median) | speed-up [range] | load average | date | processor |\n|---|---|---|---|---|---|---|---|---|\n";
    for (name, work) in WORK {
        let Some(p) = pairs.get(name) else {
            missing.push(format!("side-by-side timing of `{name}` (`{FILE}`)"));
            continue;
        };
        let load = match p.load {
            (Some(a), Some(b)) => format!("{a:.1} → {b:.1}"),
            _ => "–".into(),
        };
        writeln!(
            md,
            "| {name} | {work} | {} | {} | {} | {} | {load} | {} | {} |",
            p.rounds,
            secs(median(&p.theirs)),
            secs(median(&p.ours)),
            p.ratio_cell(),
            p.date,
            p.cpu,
        )?;
    }
    let single: Vec<&str> = WORK
        .iter()
        .filter(|(n, _)| pairs.get(*n).is_some_and(|p| p.rounds == 1))
        .map(|(n, _)| *n)
        .collect();
    if !single.is_empty() {
        writeln!(
            md,
            "\nTimed in a single round, so without a range: {}.",
            single.join(", ")
        )?;
    }
    // Every command is "build && run"; the build step is shown once.
    let mut lines: Vec<&str> = Vec::new();
    for (n, _) in WORK {
        if let Some(p) = pairs.get(n) {
            for part in p.command.split(" && ") {
                if !lines.contains(&part) {
                    lines.push(part);
                }
            }
        }
    }
    if !lines.is_empty() {
        md += "\nThe commands, from the repository's root, with stable-baselines3, PyTorch and gymnasium 1.2.3 in `tools/.venv` (`tools/peers/README.md`):\n\n";
    }
    for c in lines {
        writeln!(md, "    {c}")?;
    }
    Ok(md)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The ratio and its range come from the rounds, whatever summary the file carries.
    #[test]
    fn ratios_are_recomputed_from_the_rounds() {
        let tmp = tempfile::tempdir().unwrap();
        let doc = serde_json::json!({"workloads": {"13.6.4": {
            "rlbook": {"cpu_s": [0.01, 0.02, 0.01]},
            "python": {"cpu_s": [4.0, 4.0, 5.0]},
            "ratio": {"median": 1.0, "min": 1.0, "max": 1.0},
            "load_average": [6.5, 7.0], "date": "2026-12-15", "cpu": "X", "command": "run it",
        }}});
        std::fs::write(tmp.path().join(FILE), doc.to_string()).unwrap();
        let pairs = load(tmp.path()).unwrap();
        let p = &pairs["13.6.4"];
        assert_eq!(p.rounds, 3);
        assert_eq!(p.ratio, (400.0, 200.0, 500.0));
        assert_eq!(p.ratio_cell(), "400× [200 – 500]");
        let single = Pair {
            rounds: 1,
            ratio: (26.6, 26.6, 26.6),
            ..p.clone()
        };
        assert_eq!(single.ratio_cell(), "26.6× (one round)");
        let mut missing = Vec::new();
        let md = section(&pairs, &mut missing).unwrap();
        assert!(
            md.contains("| 13.6.4 |") && md.contains("    run it"),
            "{md}"
        );
        assert!(md.contains("6.5 → 7.0"), "{md}");
        assert!(missing.iter().any(|m| m.contains("ppo-B")), "{missing:?}");
    }

    /// Rounds without a partner are refused rather than paired up wrongly.
    #[test]
    fn unpaired_rounds_are_an_error() {
        let tmp = tempfile::tempdir().unwrap();
        let doc = serde_json::json!({"workloads": {"ppo-B": {
            "rlbook": {"cpu_s": [10.0, 11.0]}, "python": {"cpu_s": [180.0]},
        }}});
        std::fs::write(tmp.path().join(FILE), doc.to_string()).unwrap();
        assert!(load(tmp.path()).is_err());
        assert!(load(&tmp.path().join("absent")).unwrap().is_empty());
    }
}
