//! The peer comparisons timed side by side (`tools/peers/results/side_by_side.json`, written
//! by `examples/side_by_side.rs`): rlbook's and the Python peer's process for the same named
//! workload, alternated for several rounds, each round's ratio of CPU seconds, and the median
//! with its range. Only quiet rounds count ([`crate::quiet`]): a workload's ratio is quoted
//! from at least [`MIN_QUIET_ROUNDS`] quiet rounds on one processor model, the model of the
//! latest quiet round, and rounds of another model are shown apart, never beside it. The
//! records written before the gate existed (`workloads` in the file) are of unknown load and
//! are only counted.

use super::derive::median;
use super::sig3;
use crate::quiet::record::Round;
use crate::quiet::{MAX_OTHER_SHARE, MIN_QUIET_ROUNDS};
use crate::{Error, Result};
use serde::Deserialize;
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::Path;

/// The file, relative to `tools/peers/results`.
pub const FILE: &str = "side_by_side.json";

/// What each whole-run workload is (a learning loop run for a fixed number of episodes,
/// updates or runs); `examples/peer_workload.rs` and `tools/peers/workload.py` do the same work
/// under the same names. The workloads counted in environment steps are [`PER_STEP`].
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

/// The workloads that take a fixed number of environment steps on both sides, as (name, work,
/// steps): the chapter's DQN loop (13.7.2's `faithful`, against `tools/peers/dqn_torch.py`'s
/// loop), whose episodes end at different steps in the two languages, and the steps of each
/// environment of the page's table against Gymnasium 1.2.3 ([`env_workload`]), random actions
/// from a seeded stream and a reset at every episode's end. Both sides take the same steps, so
/// a round's ratio is also the ratio per step. The steps are counted so that the Python process
/// runs for a few seconds; `examples/peer_workload.rs` reads them from here, and
/// `tools/peers/workload.py` names the same numbers (a test checks it).
pub const PER_STEP: [(&str, &str, u64); 7] = [
    (
        "13.7.2",
        "the chapter's DQN loop on CartPole-v1, 3,000 environment steps",
        3_000,
    ),
    (
        "env-CartPole-v1",
        "CartPole-v1, 100,000 random-action steps",
        100_000,
    ),
    (
        "env-MountainCar-v0",
        "MountainCar-v0, 100,000 random-action steps",
        100_000,
    ),
    (
        "env-Pendulum-v1",
        "Pendulum-v1, 60,000 random-torque steps",
        60_000,
    ),
    (
        "env-Taxi-v3",
        "Taxi-v3, 100,000 random-action steps",
        100_000,
    ),
    (
        "env-CliffWalking-v1",
        "CliffWalking-v1, 150,000 random-action steps",
        150_000,
    ),
    (
        "env-Blackjack-v1",
        "Blackjack-v1, 20,000 random-action steps",
        20_000,
    ),
];

/// The side-by-side workload of environment `env_id`'s steps (its Gymnasium id).
pub fn env_workload(env_id: &str) -> String {
    format!("env-{env_id}")
}

/// The environment steps a [`PER_STEP`] workload takes; `None` for a whole-run one.
pub fn steps_of(workload: &str) -> Option<u64> {
    PER_STEP
        .iter()
        .find(|(n, _, _)| *n == workload)
        .map(|(_, _, steps)| *steps)
}

/// Every workload with its work, in the page's order: [`WORK`], then [`PER_STEP`].
pub fn all_work() -> impl Iterator<Item = (&'static str, &'static str)> {
    WORK.iter()
        .copied()
        .chain(PER_STEP.iter().map(|(n, w, _)| (*n, *w)))
}

/// One workload's quiet rounds on one processor model.
#[derive(Debug, Clone, PartialEq)]
pub struct Pair {
    /// Quiet rounds (one process of each side per round).
    pub rounds: usize,
    /// rlbook's CPU seconds per quiet round.
    pub ours: Vec<f64>,
    /// The Python side's CPU seconds per quiet round.
    pub theirs: Vec<f64>,
    /// Median, smallest and largest ratio theirs/ours over the quiet rounds.
    pub ratio: (f64, f64, f64),
    /// Rounds of this workload on this processor that were refused as not quiet.
    pub refused: usize,
    /// The first and last quiet round's date.
    pub dates: (String, String),
    /// The processor model.
    pub cpu: String,
    /// The command of the latest quiet round.
    pub command: String,
}

impl Pair {
    /// Whether there are enough quiet rounds to quote the ratio ([`MIN_QUIET_ROUNDS`]).
    pub fn measured(&self) -> bool {
        self.rounds >= MIN_QUIET_ROUNDS
    }

    /// "median× [min – max] (n quiet rounds)", or, with too few quiet rounds, that the ratio
    /// is not measured.
    pub fn ratio_cell(&self) -> String {
        if !self.measured() {
            return not_measured(self.rounds);
        }
        let (m, lo, hi) = self.ratio;
        format!(
            "{}× [{} – {}] ({} quiet rounds)",
            sig3(m),
            sig3(lo),
            sig3(hi),
            self.rounds
        )
    }

    /// "D" or "D1 to D2".
    pub fn date_span(&self) -> String {
        let (a, b) = &self.dates;
        if a == b {
            a.clone()
        } else {
            format!("{a} to {b}")
        }
    }
}

/// The cell of a ratio that has `quiet` quiet rounds, fewer than a ratio needs.
pub fn not_measured(quiet: usize) -> String {
    match quiet {
        0 => "not measured on a quiet machine".to_string(),
        n => format!(
            "not measured on a quiet machine ({n} of the {MIN_QUIET_ROUNDS} quiet rounds needed)"
        ),
    }
}

/// The cell of a speed-up whose two timings came from separate sittings at unknown load: no
/// quiet measurement exists for it, so no ratio is quoted.
pub const NOT_MEASURED_SEPARATELY: &str = "not measured on a quiet machine";

/// A record written before the quiet gate: how many rounds, when, where.
#[derive(Debug, Clone, PartialEq)]
pub struct UnknownLoad {
    /// The workload.
    pub workload: String,
    /// Its rounds.
    pub rounds: usize,
    /// Its date.
    pub date: String,
    /// Its processor.
    pub cpu: String,
}

/// Everything the file says, sorted for the page.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct SideBySide {
    /// The processor model the page's ratios come from: the latest quiet round's.
    pub cpu: Option<String>,
    /// Every workload with rounds on each processor model (quiet or refused), by model and
    /// name; `pairs` is the entry of `cpu`.
    pub by_cpu: BTreeMap<String, BTreeMap<String, Pair>>,
    /// The records of unknown load, kept in the file and never quoted as a ratio.
    pub unknown_load: Vec<UnknownLoad>,
}

impl SideBySide {
    /// The workloads of the page's processor model with enough quiet rounds, by name.
    pub fn pairs(&self) -> BTreeMap<String, Pair> {
        self.cpu
            .as_ref()
            .and_then(|c| self.by_cpu.get(c))
            .map(|m| {
                m.iter()
                    .filter(|(_, p)| p.measured())
                    .map(|(k, p)| (k.clone(), p.clone()))
                    .collect()
            })
            .unwrap_or_default()
    }

    /// Quiet rounds of `workload` on the page's processor model (0 when none).
    pub fn quiet_rounds(&self, workload: &str) -> usize {
        self.cpu
            .as_ref()
            .and_then(|c| self.by_cpu.get(c)?.get(workload))
            .map_or(0, |p| p.rounds)
    }
}

/// One side's rounds in a record of unknown load.
#[derive(Debug, Clone, Default, Deserialize)]
struct Side {
    #[serde(default)]
    cpu_s: Vec<f64>,
}

/// A workload as `examples/side_by_side.rs` wrote it before the quiet gate.
#[derive(Debug, Clone, Deserialize)]
struct Workload {
    #[serde(default)]
    rlbook: Side,
    #[serde(default)]
    python: Side,
    #[serde(default)]
    date: Option<String>,
    #[serde(default)]
    cpu: Option<String>,
}

/// The whole file.
#[derive(Debug, Clone, Deserialize)]
struct File {
    #[serde(default)]
    workloads: BTreeMap<String, Workload>,
    #[serde(default)]
    rounds: Vec<Round>,
}

/// Gathers `rounds` by processor model (with its kernel path, [`Round::machine`]) and
/// workload: the quiet ones into each pair's times and
/// ratio (recomputed from the times, so the page never quotes a summary that disagrees with
/// them), the refused ones counted.
pub fn gather(rounds: &[Round]) -> BTreeMap<String, BTreeMap<String, Pair>> {
    let mut out: BTreeMap<String, BTreeMap<String, Pair>> = BTreeMap::new();
    for r in rounds {
        let machine = r.machine();
        let p = out
            .entry(machine.clone())
            .or_default()
            .entry(r.workload.clone())
            .or_insert_with(|| Pair {
                rounds: 0,
                ours: Vec::new(),
                theirs: Vec::new(),
                ratio: (f64::NAN, f64::NAN, f64::NAN),
                refused: 0,
                dates: (String::new(), String::new()),
                cpu: machine.clone(),
                command: String::new(),
            });
        // A round marked quiet must also pass today's threshold and have both sides.
        let quiet = r.quiet
            && crate::quiet::is_quiet(r.rlbook.other_share)
            && r.python
                .is_some_and(|s| crate::quiet::is_quiet(s.other_share));
        match (quiet, r.python) {
            (true, Some(py)) => {
                p.rounds += 1;
                p.ours.push(r.rlbook.cpu_s);
                p.theirs.push(py.cpu_s);
                if p.dates.0.is_empty() || r.date < p.dates.0 {
                    p.dates.0 = r.date.clone();
                }
                if r.date >= p.dates.1 {
                    p.dates.1 = r.date.clone();
                    p.command = r.command.clone();
                }
            }
            _ => p.refused += 1,
        }
    }
    for p in out.values_mut().flat_map(|m| m.values_mut()) {
        if p.rounds > 0 {
            let ratios: Vec<f64> = p.ours.iter().zip(&p.theirs).map(|(a, b)| b / a).collect();
            let lo = ratios.iter().copied().fold(f64::INFINITY, f64::min);
            let hi = ratios.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            p.ratio = (median(&ratios), lo, hi);
        }
    }
    out
}

/// The processor model of the latest quiet round, if any round was quiet.
fn latest_quiet_cpu(by_cpu: &BTreeMap<String, BTreeMap<String, Pair>>) -> Option<String> {
    by_cpu
        .iter()
        .flat_map(|(c, m)| {
            m.values()
                .filter(|p| p.rounds > 0)
                .map(move |p| (&p.dates.1, c))
        })
        .max()
        .map(|(_, c)| c.clone())
}

/// Everything in `peers/side_by_side.json`; empty when the file is absent.
pub fn load(peers: &Path) -> Result<SideBySide> {
    let path = peers.join(FILE);
    let Some(doc) = super::data::read_json_if_present::<File>(&path)? else {
        return Ok(SideBySide::default());
    };
    let mut unknown_load = Vec::new();
    for (name, w) in doc.workloads {
        let (ours, theirs) = (w.rlbook.cpu_s, w.python.cpu_s);
        if ours.is_empty() || ours.len() != theirs.len() {
            return Err(Error::format(
                path.display().to_string(),
                format!("{name} has no paired rounds"),
            ));
        }
        unknown_load.push(UnknownLoad {
            workload: name,
            rounds: ours.len(),
            date: w.date.unwrap_or_else(|| "?".into()),
            cpu: w.cpu.unwrap_or_else(|| "?".into()),
        });
    }
    let by_cpu = gather(&doc.rounds);
    Ok(SideBySide {
        cpu: latest_quiet_cpu(&by_cpu),
        by_cpu,
        unknown_load,
    })
}

use super::fmt_time as secs;

/// The commands that measure every side-by-side workload on a quiet machine, from the
/// repository's root, and then re-derive the page's sentences.
pub fn commands() -> Vec<String> {
    let run = "OMP_NUM_THREADS=1 target/release/examples/side_by_side --rounds 3 --python tools/.venv/bin/python";
    let (ppo, rest): (Vec<&str>, Vec<&str>) = WORK
        .iter()
        .map(|(n, _)| *n)
        .partition(|n| n.starts_with("ppo-"));
    let per_step: Vec<&str> = PER_STEP.iter().map(|(n, _, _)| *n).collect();
    vec![
        "python3 -m venv tools/.venv && tools/.venv/bin/pip install gymnasium==1.2.3 numpy stable-baselines3==2.9.2 torch==2.15.0".into(),
        "cargo build --release --example peer_workload --example side_by_side".into(),
        format!("{run} {}", rest.join(" ")),
        format!("{run} {}", per_step.join(" ")),
        format!("{run} {}", ppo.join(" ")),
        "cargo run --release -- claims perf".into(),
    ]
}

/// A CPU-time cell: the process's seconds, and for a workload of `steps` environment steps
/// the time per step beside them.
fn cpu_cell(seconds: f64, steps: Option<u64>) -> String {
    match steps {
        Some(n) => format!("{} ({} per step)", secs(seconds), secs(seconds / n as f64)),
        None => secs(seconds),
    }
}

/// The page's section: how a round is judged quiet, the quiet ratios of each processor model
/// in a table of its own, the refused rounds, the records of unknown load, and the commands.
pub fn section(sbs: &SideBySide) -> std::result::Result<String, std::fmt::Error> {
    let mut md = String::from("\n### Side by side, whole processes\n\n");
    writeln!(
        md,
        "Each pair is timed as whole processes: rlbook's `peer_workload NAME` (an example program) and the Python peer's `tools/peers/workload.py NAME`, both doing the work in the second column (start-up included), one thread each (`OMP_NUM_THREADS=1`), alternated (ours, theirs, ours, theirs, …). Each process's CPU seconds (user plus system) are the kernel's account of the finished process; the speed-up is the Python side's CPU seconds over ours in each round, given as the median over the rounds with the smallest and largest in brackets.\n\n\
         A round counts only when the machine was quiet: during each of its two processes, every other process together may use at most {:.0}% of one core (the machine's busy time from `/proc/stat` over the process's run, at least {:.0} s, less the process's own CPU time). Other work on the same cores slows the timed processes through shared caches and memory, and not equally on both sides, so a loaded round moves the ratio itself. A refused round is recorded as refused and not used. A ratio is quoted from at least {MIN_QUIET_ROUNDS} quiet rounds on one processor model, and only rounds of the same model are compared.\n\n\
         The DQN loop and the environment steps are counted in environment steps, not episodes: both sides take the same number of steps (the DQN loop's episodes end at different steps in the two languages), so each round's ratio is also the ratio per step, and their CPU times give the time per step beside the whole process's.\n",
        100.0 * MAX_OTHER_SHARE,
        crate::quiet::MIN_WINDOW_S,
    )?;
    let mut cpus: Vec<&String> = sbs.by_cpu.keys().collect();
    // The page's processor first.
    cpus.sort_by_key(|c| Some(*c) != sbs.cpu.as_ref());
    for cpu in cpus {
        let pairs = &sbs.by_cpu[cpu];
        let which = if Some(cpu) == sbs.cpu.as_ref() {
            "the ratios the page quotes"
        } else {
            "not set beside the other processor's"
        };
        writeln!(md, "\nOn {cpu} ({which}):\n")?;
        md += "| workload | work | quiet rounds | refused rounds | Python CPU time (median) | rlbook CPU time (median) | speed-up [range] | dates |\n|---|---|---|---|---|---|---|---|\n";
        for (name, work) in all_work() {
            let Some(p) = pairs.get(name) else {
                writeln!(
                    md,
                    "| {name} | {work} | 0 | 0 | – | – | {} | – |",
                    not_measured(0)
                )?;
                continue;
            };
            let (theirs, ours) = if p.measured() {
                (
                    cpu_cell(median(&p.theirs), steps_of(name)),
                    cpu_cell(median(&p.ours), steps_of(name)),
                )
            } else {
                ("–".into(), "–".into())
            };
            let dates = if p.rounds > 0 {
                p.date_span()
            } else {
                "–".into()
            };
            writeln!(
                md,
                "| {name} | {work} | {} | {} | {theirs} | {ours} | {} | {dates} |",
                p.rounds,
                p.refused,
                p.ratio_cell(),
            )?;
        }
    }
    if sbs.by_cpu.is_empty() {
        md += "\nNo round has yet been timed on a quiet machine, so every side-by-side speed-up on this page is not measured.\n";
    }
    if !sbs.unknown_load.is_empty() {
        let mut seen: Vec<String> = Vec::new();
        for u in &sbs.unknown_load {
            let s = format!("{} on {}", u.cpu, u.date);
            if !seen.contains(&s) {
                seen.push(s);
            }
        }
        let rounds: usize = sbs.unknown_load.iter().map(|u| u.rounds).sum();
        writeln!(
            md,
            "\nThe file also keeps {rounds} earlier rounds of {} {} ({}), timed before rounds were judged quiet: how busy the machine was during them was not measured, so they are not quoted.",
            sbs.unknown_load.len(),
            if sbs.unknown_load.len() == 1 {
                "workload"
            } else {
                "workloads"
            },
            seen.join("; "),
        )?;
    }
    md += "\n#### How to measure\n\nOn a machine with nothing else running, from the repository's root (the Python side in `tools/.venv`, `tools/peers/README.md`; the PPO pair takes several minutes of CPU time per round). Each command runs a workload's rounds until three were quiet or ten were refused, says on stderr why each refused round was refused, and records every round, refused or not; the last command re-derives this page's sentences from the rounds.\n\n";
    for c in commands() {
        writeln!(md, "    {c}")?;
    }
    Ok(md)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::quiet::record::Side as Proc;

    fn proc(cpu_s: f64, other_share: f64) -> Proc {
        Proc {
            cpu_s,
            wall_s: cpu_s,
            max_rss_kib: 1,
            window_s: 2.0,
            other_share,
        }
    }

    fn round(w: &str, cpu: &str, date: &str, ours: f64, theirs: f64, share: f64) -> Round {
        Round::new(
            w,
            proc(ours, 0.0),
            Some(proc(theirs, share)),
            (cpu, date, 2),
            "run it",
        )
    }

    /// Quiet rounds give the ratio, recomputed from the times; refused rounds are counted and
    /// never enter it; with fewer than three quiet rounds the cell says the ratio is not
    /// measured.
    #[test]
    fn only_quiet_rounds_make_a_ratio() {
        let rounds = vec![
            round("13.6.4", "EPYC", "2026-12-24 01:00", 0.01, 4.0, 0.0),
            round("13.6.4", "EPYC", "2026-12-24 01:01", 0.02, 4.0, 0.01),
            round("13.6.4", "EPYC", "2026-12-24 01:02", 0.01, 99.0, 0.5),
            round("13.6.4", "EPYC", "2026-12-24 01:03", 0.01, 5.0, 0.05),
            round("ppo-B", "EPYC", "2026-12-24 01:04", 10.0, 200.0, 0.0),
        ];
        let by = gather(&rounds);
        let p = &by["EPYC"]["13.6.4"];
        assert_eq!((p.rounds, p.refused), (3, 1));
        assert_eq!(p.ratio, (400.0, 200.0, 500.0));
        assert_eq!(p.ratio_cell(), "400× [200 – 500] (3 quiet rounds)");
        assert_eq!(p.date_span(), "2026-12-24 01:00 to 2026-12-24 01:03");
        let b = &by["EPYC"]["ppo-B"];
        assert!(!b.measured());
        assert_eq!(
            b.ratio_cell(),
            "not measured on a quiet machine (1 of the 3 quiet rounds needed)"
        );
    }

    /// The same processor on another kernel path is another machine for a ratio: rounds
    /// without a recorded path and rounds on the AVX2 path pool (every earlier round ran it),
    /// rounds on the 512-bit tiles are kept apart, and being latest they become the page's.
    #[test]
    fn rounds_on_another_kernel_path_are_kept_apart() {
        let mut rounds = Vec::new();
        for i in 0..3 {
            let at = |h: usize| format!("2026-12-2{h} 0{i}:00");
            rounds.push(round("ppo-B", "EPYC", &at(1), 10.0, 190.0, 0.0));
            rounds.push(
                round("ppo-B", "EPYC", &at(2), 10.0, 200.0, 0.0)
                    .on_kernels(crate::quiet::record::AVX2_KERNELS),
            );
            rounds.push(
                round("ppo-B", "EPYC", &at(3), 7.0, 210.0, 0.0)
                    .on_kernels("x86-64 FMA3+AVX2, AVX-512F tiles"),
            );
        }
        let by = gather(&rounds);
        assert_eq!(by.len(), 2, "{:?}", by.keys());
        assert_eq!(by["EPYC"]["ppo-B"].rounds, 6);
        let wide = "EPYC, x86-64 FMA3+AVX2, AVX-512F tiles";
        let p = &by[wide]["ppo-B"];
        assert_eq!((p.rounds, p.ratio.0, p.cpu.as_str()), (3, 30.0, wide));
        assert_eq!(latest_quiet_cpu(&by).as_deref(), Some(wide));
    }

    /// A ratio belongs to its processor model: the page's model is the latest quiet round's,
    /// its pairs are that model's only, and the other model's rounds get a table of their own.
    #[test]
    fn rounds_of_two_processors_are_never_pooled() {
        let mut rounds = Vec::new();
        for i in 0..3 {
            rounds.push(round(
                "13.6.4",
                "Xeon",
                &format!("2026-12-20 0{i}:00"),
                0.01,
                4.0,
                0.0,
            ));
            rounds.push(round(
                "13.6.4",
                "EPYC",
                &format!("2026-12-21 0{i}:00"),
                0.01,
                2.0,
                0.0,
            ));
        }
        let tmp = tempfile::tempdir().unwrap();
        let doc = serde_json::json!({"rounds": rounds});
        std::fs::write(tmp.path().join(FILE), doc.to_string()).unwrap();
        let sbs = load(tmp.path()).unwrap();
        assert_eq!(sbs.cpu.as_deref(), Some("EPYC"));
        let pairs = sbs.pairs();
        assert_eq!(pairs["13.6.4"].ratio.0, 200.0);
        assert_eq!(pairs["13.6.4"].rounds, 3);
        let md = section(&sbs).unwrap();
        let (epyc, xeon) = (md.find("On EPYC").unwrap(), md.find("On Xeon").unwrap());
        assert!(epyc < xeon, "{md}");
        assert!(md.contains("400× [400 – 400] (3 quiet rounds)"), "{md}");
    }

    /// The records written before the gate are kept and counted, never quoted as a ratio;
    /// with no quiet round the page says every side-by-side speed-up is not measured and
    /// gives the commands that measure them.
    #[test]
    fn records_of_unknown_load_are_not_quoted() {
        let tmp = tempfile::tempdir().unwrap();
        let doc = serde_json::json!({"workloads": {"13.6.4": {
            "rlbook": {"cpu_s": [0.01, 0.02, 0.01]},
            "python": {"cpu_s": [4.0, 4.0, 5.0]},
            "load_average": [6.5, 7.0], "date": "2026-12-15", "cpu": "X", "command": "run it",
        }}});
        std::fs::write(tmp.path().join(FILE), doc.to_string()).unwrap();
        let sbs = load(tmp.path()).unwrap();
        assert!(sbs.pairs().is_empty() && sbs.cpu.is_none());
        let md = section(&sbs).unwrap();
        assert!(!md.contains("400"), "{md}");
        assert!(
            md.contains("3 earlier rounds of 1 workload (X on 2026-12-15)"),
            "{md}"
        );
        assert!(
            md.contains("every side-by-side speed-up on this page is not measured"),
            "{md}"
        );
        assert!(
            md.contains("    cargo build --release --example peer_workload --example side_by_side")
        );
        assert!(
            md.contains("side_by_side --rounds 3 --python tools/.venv/bin/python ppo-A ppo-B"),
            "{md}"
        );
    }

    /// A workload counted in environment steps shows its time per step beside the process's,
    /// from its quiet rounds only, and its ratio is the per-step one; a per-step workload
    /// without rounds says it is not measured; the commands measure the per-step workloads in
    /// a batch of their own.
    #[test]
    fn per_step_workloads_show_their_time_per_step() {
        let mut rounds = Vec::new();
        for i in 0..3 {
            let when = format!("2026-12-24 1{i}:00");
            rounds.push(round("env-CartPole-v1", "EPYC", &when, 0.01, 2.0, 0.0));
        }
        rounds.push(round(
            "env-CartPole-v1",
            "EPYC",
            "2026-12-24 13:00",
            0.01,
            9.0,
            0.4,
        ));
        let by_cpu = gather(&rounds);
        let sbs = SideBySide {
            cpu: Some("EPYC".into()),
            by_cpu,
            unknown_load: Vec::new(),
        };
        let md = section(&sbs).unwrap();
        assert!(
            md.contains("| env-CartPole-v1 | CartPole-v1, 100,000 random-action steps | 3 | 1 | 2.00 s (20.0 µs per step) | 10.0 ms (100 ns per step) | 200× [200 – 200] (3 quiet rounds) |"),
            "{md}"
        );
        assert!(
            md.contains("| 13.7.2 | the chapter's DQN loop on CartPole-v1, 3,000 environment steps | 0 | 0 | – | – | not measured on a quiet machine | – |"),
            "{md}"
        );
        let per_step: Vec<&str> = PER_STEP.iter().map(|(n, _, _)| *n).collect();
        assert!(
            commands().iter().any(|c| c.ends_with(&format!(
                "--python tools/.venv/bin/python {}",
                per_step.join(" ")
            ))),
            "{:?}",
            commands()
        );
        assert_eq!(steps_of("env-Blackjack-v1"), Some(20_000));
        assert_eq!(steps_of("13.6.4"), None);
        assert_eq!(env_workload("Taxi-v3"), "env-Taxi-v3");
    }

    /// Both tools run every workload the page lists: each name is one that rlbook's example
    /// and the Python side dispatch on, and the Python side takes the same environment steps
    /// as [`PER_STEP`] says (the example reads them from it).
    #[test]
    fn both_tools_know_every_workload_and_its_steps() {
        let root = Path::new(env!("CARGO_MANIFEST_DIR"));
        let python = std::fs::read_to_string(root.join("tools/peers/workload.py")).unwrap();
        let example = std::fs::read_to_string(root.join("examples/peer_workload.rs")).unwrap();
        for (name, _) in WORK {
            let quoted = format!("\"{name}\"");
            assert!(python.contains(&quoted), "workload.py lacks {name}");
            assert!(example.contains(&quoted), "peer_workload.rs lacks {name}");
        }
        assert!(
            example.contains("PER_STEP"),
            "peer_workload.rs does not read PER_STEP"
        );
        for (name, _, steps) in PER_STEP {
            // Python's spelling of the number: 100_000.
            let digits = steps.to_string();
            let mut py = String::new();
            for (i, c) in digits.chars().enumerate() {
                if i > 0 && (digits.len() - i) % 3 == 0 {
                    py.push('_');
                }
                py.push(c);
            }
            let line = python
                .lines()
                .find(|l| l.contains(&format!("\"{name}\":")))
                .unwrap_or_else(|| panic!("workload.py lacks {name}"));
            assert!(
                line.contains(&py),
                "workload.py: {name} is not {py} steps: {line}"
            );
        }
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
        assert_eq!(
            load(&tmp.path().join("absent")).unwrap(),
            SideBySide::default()
        );
    }
}
