//! The performance page and each section's speed table, rendered at build time from
//! measurements only ([`data`]): criterion's estimates (collected by `rlbook perf`), the Python
//! peers' timings, stable-baselines3's runs, the side-by-side rounds, the section costs, the
//! benchmark history and the instruction counts. Nothing is typed by hand; a missing
//! measurement shows as "–" and is listed under the tables. The book's tags are
//! `{{#performance}}` (the page's tables) and `{{#speed <id>}}` (one section's rows).
//!
//! The page's prose values and claims (`results/perf/values.json`, `claims.json`) and the
//! history charts (`results/perf/history_*.svg`) are written by `rlbook perf` and `rlbook
//! claims` from [`derive::derive`] and [`trend::charts`]; tests check the committed ones are
//! what the committed measurements give.

pub mod alone;
mod arith;
pub mod bandwidth;
pub mod data;
pub mod derive;
pub mod distance;
pub mod elementwise;
pub mod history;
pub mod peak;
pub mod roofline;
pub mod side_by_side;
pub mod trend;

use crate::env::gridworld::Gridworld;
use crate::{Error, Result};
use data::{Bench, CriterionFile, PeerFile, PeerTiming, Sb3Run};
use side_by_side::{NOT_MEASURED_SEPARATELY, Pair, SideBySide};
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::Path;

/// Everything the page is made from, read once.
#[derive(Debug, Clone)]
pub struct Measurements {
    /// criterion's collected estimates and the machine, `None` before any `rlbook perf`.
    pub criterion: Option<CriterionFile>,
    /// The same benchmarks in seconds, by id.
    pub benches: BTreeMap<String, Bench>,
    /// The peer files with timings.
    pub peer_docs: Vec<PeerFile>,
    /// The peers' timings by benchmark id.
    pub peers: BTreeMap<String, PeerTiming>,
    /// The side-by-side workloads with enough quiet rounds on the page's processor, by name.
    pub pairs: BTreeMap<String, Pair>,
    /// Every side-by-side round and record, by processor.
    pub side_by_side: SideBySide,
    /// stable-baselines3's recorded runs.
    pub sb3: Vec<Sb3Run>,
    /// The section costs.
    pub costs: Option<data::Costs>,
    /// The reproductions' wall times (`results/timings.json`), by id.
    pub timings: BTreeMap<String, f64>,
    /// The benchmark history, oldest first.
    pub history: Vec<history::Record>,
    /// The committed instruction counts.
    pub counts: Option<data::Counts>,
}

impl Measurements {
    /// Reads every measurement under `results` (the repository's `results/`) and `peers`
    /// (`tools/peers/results`).
    pub fn load(results: &Path, peers: &Path) -> Result<Measurements> {
        let criterion = CriterionFile::load(results)?;
        let benches = criterion
            .as_ref()
            .map(CriterionFile::benches)
            .unwrap_or_default();
        let (peer_docs, peer_index) = data::load_peers(peers)?;
        let timings = super::timings::read(&results.join(super::timings::TIMINGS))?
            .into_iter()
            .filter_map(|(id, v)| Some((id, v.as_f64()?)))
            .collect();
        let side_by_side = side_by_side::load(peers)?;
        Ok(Measurements {
            criterion,
            benches,
            peer_docs,
            peers: peer_index,
            pairs: side_by_side.pairs(),
            side_by_side,
            sb3: data::load_sb3_runs(peers)?,
            costs: data::Costs::load(results)?,
            timings,
            history: history::load(&results.join(history::HISTORY_FILE))?,
            counts: data::Counts::load(results)?,
        })
    }

    /// Our time and the peer's for the same work: a per-element peer timing is set against
    /// our time per element.
    fn pair(&self, id: &str) -> Option<(f64, f64)> {
        let b = self.benches.get(id)?;
        let p = self.peers.get(id)?;
        if p.per_element {
            Some((b.median_s / b.elements?, p.seconds))
        } else {
            Some((b.median_s, p.seconds))
        }
    }

    /// Our PPO steps per second for one config: one rollout plus one update.
    fn ppo_speed(&self, update: &str) -> Option<f64> {
        let (r, u) = (self.benches.get(PPO_ROLLOUT)?, self.benches.get(update)?);
        r.elements.map(|n| n / (r.median_s + u.median_s))
    }

    /// A row's side-by-side cell: the quiet ratio of its workload, or that it is not
    /// measured (how many quiet rounds it has), or that the work is not timed side by side.
    fn side_cell(&self, workload: Option<&str>) -> String {
        match workload {
            None => "not timed side by side".into(),
            Some(w) => self.pairs.get(w).map_or_else(
                || side_by_side::not_measured(self.side_by_side.quiet_rounds(w)),
                Pair::ratio_cell,
            ),
        }
    }

    /// A section's wall-time cell (timings.json keeps tenths of a second).
    fn wall(&self, id: &str) -> String {
        match self.timings.get(id) {
            None => "–".to_string(),
            Some(s) if *s < 0.05 => "< 0.1 s".to_string(),
            Some(s) => format!("{s:.1} s"),
        }
    }
}

/// A comparison row of the per-section table: our criterion benchmark against the peer timing
/// recorded under the same id.
pub struct SectionRow {
    /// The reproduction id.
    pub section: &'static str,
    /// The work, for the reader.
    pub work: &'static str,
    /// The criterion id (and the peer timing's).
    pub bench: &'static str,
    /// The side-by-side workload doing the same kind of work (`side_by_side::WORK`), where
    /// one exists.
    pub pair: Option<&'static str>,
}

/// Every section's speed rows, in page order.
pub const SECTION_ROWS: &[SectionRow] = &[
    SectionRow {
        section: "13.6.1",
        work: "Blackjack MC control, 1,000 episodes",
        bench: "blackjack_mc_1000_episodes",
        pair: Some("13.6.1"),
    },
    SectionRow {
        section: "13.6.2",
        work: "random walk, one run (100 episodes × 7 methods)",
        bench: "random_walk_td0_mc_100_episodes_7_methods",
        pair: Some("13.6.2"),
    },
    SectionRow {
        section: "13.6.3",
        work: "SARSA on CliffWalking, 500 episodes",
        bench: "cliff_sarsa_500_episodes",
        pair: Some("13.6.3"),
    },
    SectionRow {
        section: "13.6.4",
        work: "Q-learning on Taxi, 1,000 episodes",
        bench: "taxi_q_learning_1000_episodes",
        pair: Some("13.6.4"),
    },
    SectionRow {
        section: "13.7.2",
        work: "DQN on CartPole, per environment step (30 episodes)",
        bench: "dqn_training/faithful_30_episodes",
        pair: Some("13.7.2"),
    },
    SectionRow {
        section: "13.7.2",
        work: "one DQN update (batch 64, Adam)",
        bench: "dqn_train_step_4_64_64_2/batch_64_adam",
        pair: None,
    },
    SectionRow {
        section: "13.8.2-reinforce",
        work: "one REINFORCE update (4 × 300 Pendulum steps)",
        bench: "pg/reinforce_update_faithful",
        pair: Some("13.8.2-reinforce"),
    },
    SectionRow {
        section: "13.8.3",
        work: "one A2C episode on MountainCar and its update",
        bench: "pg/a2c_episode_update",
        pair: Some("13.8.3"),
    },
    SectionRow {
        section: "13.9.1",
        work: "ε-greedy bandit, one 1,000-pull run",
        bench: "bandit_1000_pulls/epsilon_greedy",
        pair: Some("13.9.1-epsilon_greedy"),
    },
    SectionRow {
        section: "13.9.1",
        work: "softmax bandit, one 1,000-pull run",
        bench: "bandit_1000_pulls/softmax",
        pair: Some("13.9.1-softmax"),
    },
    SectionRow {
        section: "13.9.3",
        work: "Q-learning on the 5×5 grid, 500 episodes, unshaped",
        bench: "shaping_500_episodes/baseline",
        pair: Some("13.9.3-baseline"),
    },
    SectionRow {
        section: "13.9.3",
        work: "the same, shaped",
        bench: "shaping_500_episodes/shaped",
        pair: Some("13.9.3-shaped"),
    },
];

/// The PPO configs: (name, update benchmark). Both use the same 8,192-step rollout.
pub const PPO_CONFIGS: [(&str, &str); 2] =
    [("A", "ppo_update/config_A"), ("B", "ppo_update/config_B")];

/// The rollout benchmark both PPO configs share.
pub const PPO_ROLLOUT: &str = "ppo_rollout/n_steps_2048_x_4_envs";

/// The section that has a PPO speed table of its own.
const PPO_SECTION: &str = "13.8.2-ppo";

/// Seconds as the shortest readable unit.
pub fn fmt_time(s: f64) -> String {
    if !s.is_finite() {
        return "–".into();
    }
    let (v, unit) = if s >= 1.0 {
        (s, "s")
    } else if s >= 1e-3 {
        (s * 1e3, "ms")
    } else if s >= 1e-6 {
        (s * 1e6, "µs")
    } else {
        (s * 1e9, "ns")
    };
    format!("{} {unit}", sig3(v))
}

/// Three significant digits, thousands separated, no exponent.
pub fn sig3(v: f64) -> String {
    let digits = if v.abs() >= 100.0 {
        0
    } else if v.abs() >= 10.0 {
        1
    } else {
        2
    };
    let s = format!("{v:.digits$}");
    let (int, frac) = s
        .split_once('.')
        .map_or((s.as_str(), None), |(a, b)| (a, Some(b)));
    let (sign, int) = int.strip_prefix('-').map_or(("", int), |i| ("-", i));
    let mut grouped = String::new();
    for (i, ch) in int.chars().enumerate() {
        if i > 0 && (int.len() - i) % 3 == 0 {
            grouped.push(',');
        }
        grouped.push(ch);
    }
    match frac {
        Some(f) => format!("{sign}{grouped}.{f}"),
        None => format!("{sign}{grouped}"),
    }
}

/// A ratio as "12.3×", "–" when it is not a number.
pub fn fmt_ratio(r: f64) -> String {
    if r.is_finite() {
        format!("{}×", sig3(r))
    } else {
        "–".into()
    }
}

/// "on D" when every benchmark was collected on one date, else "between D1 and D2".
pub fn collected_span(benches: &BTreeMap<String, Bench>, default: &str) -> String {
    let dates: std::collections::BTreeSet<&str> = benches
        .values()
        .map(|b| b.collected.as_deref().unwrap_or(default))
        .collect();
    match (dates.first(), dates.last()) {
        (Some(a), Some(b)) if a != b => format!("between {a} and {b}"),
        (Some(a), _) => format!("on {a}"),
        _ => format!("on {default}"),
    }
}

fn or_q(s: &Option<String>) -> &str {
    s.as_deref().unwrap_or("?")
}

/// The PPO comparison table (the performance page's and 13.8.2-ppo's), and what it lacked.
fn ppo_table(m: &Measurements, missing: &mut Vec<String>) -> String {
    let mut table = String::from(
        "| config | side by side: stable-baselines3 CPU time | rlbook CPU time | speed-up [range] (quiet rounds) | separately: stable-baselines3 steps/CPU-s (runs) | rlbook steps/s | speed-up |\n|---|---|---|---|---|---|---|\n",
    );
    for (config, update) in PPO_CONFIGS {
        let ours = m.ppo_speed(update);
        let sb3 = data::sb3_speed(&m.sb3, config);
        if ours.is_none() {
            missing.push(format!("`{PPO_ROLLOUT}` or `{update}`"));
        }
        if sb3.is_none() {
            missing.push(format!("stable-baselines3 CPU time for config {config}"));
        }
        let ours = ours.unwrap_or(f64::NAN);
        let sb3_text = match sb3 {
            Some((mean, lo, hi, n)) => {
                format!("{} [{} – {}] ({n})", sig3(mean), sig3(lo), sig3(hi))
            }
            None => "–".into(),
        };
        let name = format!("ppo-{config}");
        let together = match m.pairs.get(&name) {
            Some(p) => format!(
                "{} s | {} s | {} ",
                sig3(derive::median(&p.theirs)),
                sig3(derive::median(&p.ours)),
                p.ratio_cell(),
            ),
            None => format!("– | – | {} ", m.side_cell(Some(&name))),
        };
        // The separate sittings were timed at unknown load, so they give no ratio.
        let _ = writeln!(
            table,
            "| {config} | {together}| {sb3_text} | {} | {NOT_MEASURED_SEPARATELY} |",
            sig3(ours),
        );
    }
    table
}

/// Section `id`'s rows of the chapter's loops against ours, and what they lacked.
fn section_table(m: &Measurements, id: &str, missing: &mut Vec<String>) -> Option<String> {
    if id == PPO_SECTION {
        return Some(ppo_table(m, missing));
    }
    let rows: Vec<&SectionRow> = SECTION_ROWS.iter().filter(|r| r.section == id).collect();
    if rows.is_empty() {
        return None;
    }
    let mut table = String::from(
        "| work (one thread) | chapter's Python (unknown load) | rlbook (unknown load) | speed-up (separate sittings) | side by side, quiet [range] |\n|---|---|---|---|---|\n",
    );
    // The first three timings come from different sittings (criterion's median against the
    // peer script's own timer); where the row's kind of work was also timed as whole processes
    // in one alternating run, that is the comparison to trust, so it stands beside them.
    let mut timed_together: Vec<String> = Vec::new();
    for row in rows {
        let (ours, theirs) = m.pair(row.bench).unwrap_or_else(|| {
            missing.push(format!("`{}` (rlbook or peer)", row.bench));
            (f64::NAN, f64::NAN)
        });
        if let Some(p) = row.pair.and_then(|w| m.pairs.get(w)) {
            let how = format!("{} quiet rounds on {}, {}", p.rounds, p.cpu, p.date_span());
            if !timed_together.contains(&how) {
                timed_together.push(how);
            }
        }
        let _ = writeln!(
            table,
            "| {} | {} | {} | {NOT_MEASURED_SEPARATELY} | {} |",
            row.work,
            fmt_time(theirs),
            fmt_time(ours),
            m.side_cell(row.pair),
        );
    }
    table += "\nThe two times come from separate sittings (the peer script's own timer, criterion's median) on a machine shared with other jobs, at a load that was not measured, so no speed-up is quoted from them.";
    if row_pairs_none(id) {
        table += " This section's loops are not timed side by side.\n";
    } else if timed_together.is_empty() {
        table += " The last column is timed side by side as whole processes, and only rounds on a quiet machine count; none has been measured yet (the commands are on the performance page).\n";
    } else {
        let _ = writeln!(
            table,
            " The last column was timed side by side as whole processes on a quiet machine ({}; CPU time, one thread each, start-up included), the median ratio with its range; the work of each run is in the side-by-side table of the performance page.",
            timed_together.join("; "),
        );
    }
    Some(table)
}

/// Whether no speed row of section `id` has a side-by-side workload.
fn row_pairs_none(id: &str) -> bool {
    SECTION_ROWS
        .iter()
        .filter(|r| r.section == id)
        .all(|r| r.pair.is_none())
}

/// The tag `{{#speed <id>}}`: section `id`'s speed table with the machine it was measured on
/// and a link to the performance page. An id without speed rows is an error.
pub fn speed(m: &Measurements, id: &str) -> Result<String> {
    let mut missing = Vec::new();
    let table = section_table(m, id, &mut missing).ok_or_else(|| {
        Error::format(
            format!("{{{{#speed {id}}}}}"),
            "no speed rows for this section (SECTION_ROWS in src/pages/perf/mod.rs)",
        )
    })?;
    let machine = m
        .criterion
        .as_ref()
        .map(|c| c.machine.clone())
        .unwrap_or_default();
    Ok(format!(
        "{table}\nMeasured on {} ({}); how, and the commands: [Performance](performance.md).\n",
        or_q(&machine.cpu),
        or_q(&machine.collected),
    ))
}

/// The tag `{{#performance}}`: the performance page's tables and the measurements it lacked.
pub fn page(m: &Measurements) -> Result<(String, Vec<String>)> {
    body(m).map_err(|e| Error::format("the performance page", e))
}

fn body(m: &Measurements) -> std::result::Result<(String, Vec<String>), std::fmt::Error> {
    let Some(criterion) = &m.criterion else {
        return Ok((
            format!(
                "No benchmarks have been collected yet: `cargo bench`, then `cargo run --release -- perf`, writes `results/{}`.\n",
                data::CRITERION_FILE
            ),
            vec![format!("`results/{}`", data::CRITERION_FILE)],
        ));
    };
    let machine = &criterion.machine;
    let benches = &m.benches;
    let mut missing = Vec::new();
    let mut md = String::new();

    writeln!(
        md,
        "Benchmarks collected {} from a {} ({} logical cores; SIMD: {}), built with {}.\n",
        collected_span(benches, or_q(&machine.collected)),
        or_q(&machine.cpu),
        machine.logical_cores,
        machine.simd_flags.join(", "),
        or_q(&machine.rustc),
    )?;

    let (arith_md, arith_missing) = arith::section(m.costs.as_ref());
    md += arith_md.trim_start();
    missing.extend(arith_missing);
    md += &roofline::note(
        &machine.cache_bytes,
        m.costs.as_ref().and_then(|c| c.bandwidth.as_ref()),
    );
    md += &elementwise::note(m.costs.as_ref().and_then(|c| c.elementwise.as_ref()));
    md += &distance::section(m.costs.as_ref());

    // Per section.
    md += "\n### The chapter's loops against ours\n\n";
    md += "The same work in one thread: the chapter's Python (or PyTorch) loop timed by its peer script, and rlbook's criterion median. The last column is the wall time of the whole reproduction (all seeds and variants) from its start to its finish as `rlbook regenerate` runs it, at once with the others on both cores.\n\n";
    md += "The two times were taken in separate sittings on a machine shared with other jobs, at a load that was not measured, so the speed-up column quotes no ratio from them; the next column is the same kind of work timed side by side as whole processes on a quiet machine (the section below has the work, the rules and the commands), where it has been measured.\n\n";
    md += "| section | work | chapter's Python (unknown load) | rlbook (unknown load) | speed-up (separate sittings) | side by side, quiet [range] | whole reproduction in rlbook |\n|---|---|---|---|---|---|---|\n";
    for row in SECTION_ROWS {
        let (ours, theirs) = m.pair(row.bench).unwrap_or_else(|| {
            missing.push(format!("`{}` (rlbook or peer)", row.bench));
            (f64::NAN, f64::NAN)
        });
        writeln!(
            md,
            "| {} | {} | {} | {} | {NOT_MEASURED_SEPARATELY} | {} | {} |",
            row.section,
            row.work,
            fmt_time(theirs),
            fmt_time(ours),
            m.side_cell(row.pair),
            m.wall(row.section),
        )?;
    }

    // Environments.
    md += "\n### Environment steps against Gymnasium 1.2.3\n\n";
    md += "Random actions, resets at episode ends, `gym.make` with its wrappers on the Python side.\n\n";
    md += "The two rates are from separate sittings (the peer script's own timer, criterion's median) at a load that was not measured, so no speed-up is quoted from them. The last column is each environment's steps timed side by side as whole processes on a quiet machine, the same number of steps on both sides, so the ratio is per step (start-up included; the work and the times per step are in the side-by-side table below), where it has been measured.\n\n";
    md += "| environment | Gymnasium steps/s (unknown load) | rlbook steps/s (unknown load) | speed-up (separate sittings) | side by side, quiet [range] |\n|---|---|---|---|---|\n";
    for (id, b) in benches.range("env_step/".to_string().."env_step0".to_string()) {
        let name = id.trim_start_matches("env_step/");
        let Some(p) = m.peers.get(id) else {
            continue; // our own environments (the chapter's grids, the bandit) have no peer
        };
        let (Some(n), false) = (b.elements, p.per_element) else {
            missing.push(format!("`{id}` throughput"));
            continue;
        };
        writeln!(
            md,
            "| {name} | {} | {} | {NOT_MEASURED_SEPARATELY} | {} |",
            sig3(n / p.seconds),
            sig3(n / b.median_s),
            m.side_cell(Some(&side_by_side::env_workload(name))),
        )?;
    }

    // PPO.
    md += "\n### PPO against stable-baselines3\n\n";
    md += "Two measurements. Side by side: both whole runs (training and the chapter's evaluation, one thread) as processes alternated, the speed-up being stable-baselines3's CPU seconds over ours per quiet round, median and [range] (the section below has the rules and the command). Separately: stable-baselines3's steps per CPU-second of training, the mean (and range) over its recorded runs of `tools/peers/ppo_sb3.py`, and the criterion medians of one 8,192-step rollout plus one update, timed in separate sittings at a load that was not measured, so no speed-up is quoted from them.\n\n";
    md += &ppo_table(m, &mut missing);
    md += &side_by_side::section(&m.side_by_side)?;

    // DP and memory bandwidth.
    md += "\n### Value-iteration sweeps against memory bandwidth\n\n";
    let bw = |id: &str| {
        benches
            .get(id)
            .and_then(|b| b.bytes.map(|n| n / b.median_s))
    };
    let (triad, read) = (
        bw("memory_bandwidth/triad_f64_3x256MiB"),
        bw("memory_bandwidth/read_f64_256MiB"),
    );
    match (triad, read) {
        (Some(t), Some(r)) => writeln!(
            md,
            "Measured bandwidth of one core (arrays of 256 MiB, far beyond the caches): STREAM-style triad {:.1} GB/s, read-only sum {:.1} GB/s.\n",
            t / 1e9,
            r / 1e9
        )?,
        _ => missing.push("`memory_bandwidth/*`".into()),
    }
    md += "One in-place sweep on a generated n × n gridworld reads the whole model (transition offsets, transitions, terminal flags) and reads and writes the value vector; the bytes column counts exactly those arrays, so the bandwidth column is a lower bound on the traffic the sweep causes. \"Fits in\" is the smallest cache level that holds all of them.\n\n";
    md += "| states | fits in | sweep time | state updates/s | bytes per sweep | GB/s | share of read bandwidth |\n|---|---|---|---|---|---|---|\n";
    let mut sweeps: Vec<(usize, &Bench)> = benches
        .iter()
        .filter_map(|(id, b)| Some((id.strip_prefix("vi_sweep/")?.parse().ok()?, b)))
        .collect();
    sweeps.sort_by_key(|(n, _)| *n);
    if sweeps.is_empty() {
        missing.push("`vi_sweep/*`".into());
    }
    for (n, b) in sweeps {
        let side = (n as f64).sqrt().round() as usize;
        // The generated grid is the benchmark's own model; it only fails for a zero side.
        let Ok(mdp) = Gridworld::generated(side).to_mdp() else {
            missing.push(format!("the model of `vi_sweep/{n}`"));
            continue;
        };
        let bytes = (mdp.model_bytes() + 2 * 8 * mdp.n_states()) as f64;
        let gbs = bytes / b.median_s / 1e9;
        let share = read.map_or("–".to_string(), |r| {
            format!("{:.0}%", 100.0 * bytes / b.median_s / r)
        });
        let fits = ["L1", "L2", "L3"]
            .into_iter()
            .find(|l| machine.cache_bytes.get(*l).is_some_and(|c| bytes <= *c))
            .unwrap_or("memory only");
        writeln!(
            md,
            "| {} | {fits} | {} | {} | {} MB | {gbs:.1} | {share} |",
            sig3(n as f64),
            fmt_time(b.median_s),
            sig3(n as f64 / b.median_s),
            sig3(bytes / 1e6),
        )?;
    }

    // Network kernels.
    md += "\n### Network kernels against PyTorch\n\n";
    md += "The PyTorch timings are the peer script's own, the rlbook ones criterion's medians, from separate sittings at a load that was not measured; these are too short to time as whole processes side by side (a process's start-up would outweigh them), so no speed-up is quoted. The DQN step's cost inside the whole loop is in the DQN workload of the side-by-side table.\n\n";
    md += "| work | PyTorch (one thread, unknown load) | rlbook (unknown load) | speed-up (separate sittings) | side by side |\n|---|---|---|---|---|\n";
    for (id, work) in [
        ("nn_forward_4_64_64_2/batch_1", "forward 4-64-64-2, batch 1"),
        (
            "nn_forward_4_64_64_2/batch_64",
            "forward 4-64-64-2, batch 64",
        ),
        (
            "dqn_train_step_4_64_64_2/batch_64_adam",
            "DQN training step, batch 64",
        ),
    ] {
        let (ours, theirs) = m.pair(id).unwrap_or_else(|| {
            missing.push(format!("`{id}` (rlbook or peer)"));
            (f64::NAN, f64::NAN)
        });
        writeln!(
            md,
            "| {work} | {} | {} | {NOT_MEASURED_SEPARATELY} | {} |",
            fmt_time(theirs),
            fmt_time(ours),
            m.side_cell(None),
        )?;
    }
    let gflops = |id: &str| {
        benches
            .get(id)
            .and_then(|b| b.elements.map(|e| e / b.median_s / 1e9))
    };
    if let (Some(step), Some(peak)) = (
        gflops("dqn_train_step_4_64_64_2/batch_64_adam"),
        gflops("f32_peak_fma256/fma_chains"),
    ) {
        writeln!(
            md,
            "\nArithmetic rates in the same build: the DQN step (fused multiply-adds) {step:.1} GFLOP/s, against {peak:.1} GFLOP/s for independent 256-bit fused chains (`f32_peak_fma256`, the peak the deep reproductions' rates are read against on a processor without AVX-512F).",
        )?;
    }
    if let (Some(sep), Some(fused)) = (
        gflops("nn_matmul_128x64x64/separate"),
        gflops("nn_matmul_128x64x64/fused"),
    ) {
        let fma_peak = gflops("f32_peak_fma256/fma_chains")
            .map(|p| {
                format!(
                    ", against {p:.1} GFLOP/s for independent 256-bit fused chains (`f32_peak_fma256`)"
                )
            })
            .unwrap_or_default();
        writeln!(
            md,
            "\nOne 128×64×64 matrix product (`nn_matmul_128x64x64`, PPO's dominant product) runs at {sep:.1} GFLOP/s with separate multiplies and adds and {fused:.1} GFLOP/s with fused multiply-adds (PPO's networks){fma_peak}.",
        )?;
    }

    // History of the tracked set.
    md += &trend::section(
        &m.history,
        m.counts.as_ref(),
        COMPARE_THRESHOLD,
        INSTRUCTIONS_TOLERANCE,
    )?;

    // Provenance.
    md += "\n### Where the numbers come from\n\n";
    md += "| peer | command | date | CPU | versions |\n|---|---|---|---|---|\n";
    for d in &m.peer_docs {
        let versions = d
            .versions
            .iter()
            .map(|(k, v)| format!("{k} {v}"))
            .collect::<Vec<_>>()
            .join(", ");
        writeln!(
            md,
            "| {} | `{}` | {} | {} | {versions} |",
            or_q(&d.peer),
            or_q(&d.command),
            or_q(&d.date),
            or_q(&d.cpu),
        )?;
    }
    if !missing.is_empty() {
        md += "\nMissing measurements: ";
        md += &missing.join(", ");
        md += ".\n";
    }
    if !matches!(derive::derive(m), Ok(Some(_))) {
        missing.push("the values the page's prose quotes (`results/perf/values.json`)".into());
    }
    Ok((md, missing))
}

/// The smallest normalised slow-down of a headline benchmark that fails `rlbook perf
/// --compare`, as a fraction (the reasoning is at `src/cli/perf/compare.rs`, which uses it).
pub const COMPARE_THRESHOLD: f64 = 0.25;

/// The largest increase of an instruction count that `rlbook instructions` passes, as a
/// fraction (the reasoning is at `src/cli/instructions.rs`, which uses it).
pub const INSTRUCTIONS_TOLERANCE: f64 = 0.02;

#[cfg(test)]
mod tests {
    use super::*;

    fn root() -> &'static Path {
        Path::new(env!("CARGO_MANIFEST_DIR"))
    }

    fn committed() -> Measurements {
        Measurements::load(&root().join("results"), &root().join("tools/peers/results")).unwrap()
    }

    #[test]
    fn numbers_read_well() {
        assert_eq!(sig3(21_500_000.0), "21,500,000");
        assert_eq!(sig3(12.34), "12.3");
        assert_eq!(sig3(1.234), "1.23");
        assert_eq!(fmt_time(0.000_436), "436 µs");
        assert_eq!(fmt_time(12.9), "12.9 s");
        assert_eq!(fmt_ratio(f64::NAN), "–");
    }

    /// The committed measurements cover every comparison the page makes: a benchmark renamed
    /// without its peer (or a peer file not re-recorded) shows up here, not as a silent "–".
    #[test]
    fn the_committed_measurements_cover_the_page() {
        let m = committed();
        let (page, missing) = page(&m).unwrap();
        assert!(missing.is_empty(), "missing: {missing:?}");
        for needle in [
            "| 13.6.4 |",
            "| CartPole-v1 |",
            "| A |",
            "| B |",
            "| 1,000,000 |",
        ] {
            assert!(page.contains(needle), "no `{needle}` in the page");
        }
        // Every section with speed rows has its table, with a number in every row.
        let mut ids: Vec<&str> = SECTION_ROWS.iter().map(|r| r.section).collect();
        ids.push(PPO_SECTION);
        ids.dedup();
        for id in ids {
            let t = speed(&m, id).unwrap();
            assert!(
                t.contains(NOT_MEASURED_SEPARATELY) && t.contains("[Performance](performance.md)"),
                "{id}: {t}"
            );
            // A ratio is quoted only from quiet rounds, and says how many there were.
            assert_eq!(
                t.matches("× [").count(),
                t.matches(" quiet rounds)").count(),
                "{id}: {t}"
            );
        }
        assert!(speed(&m, "13.5").is_err());
    }

    /// A row's side-by-side workload is one the side-by-side tools run, and each row's cell is
    /// its own workload's ratio: two rows of one section (13.9.1's two strategies) do not share
    /// one, and a row without a workload says so with "–" rather than borrowing its section's.
    #[test]
    fn each_row_shows_its_own_side_by_side_ratio() {
        let known: Vec<&str> = side_by_side::all_work().map(|(n, _)| n).collect();
        for row in SECTION_ROWS {
            if let Some(w) = row.pair {
                assert!(known.contains(&w), "{}: unknown workload {w}", row.bench);
            }
        }
        let m = committed();
        let t = speed(&m, "13.9.1").unwrap();
        for w in ["13.9.1-epsilon_greedy", "13.9.1-softmax"] {
            let cell = m.side_cell(Some(w));
            assert!(
                t.contains(&format!("| {cell} |")),
                "{w} ({cell}) not in {t}"
            );
        }
        let t = speed(&m, "13.7.2").unwrap();
        let update = t
            .lines()
            .find(|l| l.starts_with("| one DQN update"))
            .unwrap_or_else(|| panic!("no DQN update row in {t}"));
        assert!(update.ends_with("| not timed side by side |"), "{t}");
    }

    /// The workloads counted in environment steps: the DQN loop and the environments.
    fn per_step_workloads() -> Vec<&'static str> {
        side_by_side::PER_STEP.iter().map(|(n, _, _)| *n).collect()
    }

    /// The committed measurements with every round of `workloads` taken out, as if they had
    /// never been timed side by side.
    fn without_rounds(workloads: &[&str]) -> Measurements {
        let mut m = committed();
        for pairs in m.side_by_side.by_cpu.values_mut() {
            for w in workloads {
                pairs.remove(*w);
            }
        }
        m.side_by_side.by_cpu.retain(|_, pairs| !pairs.is_empty());
        m.pairs = m.side_by_side.pairs();
        m
    }

    /// The committed measurements without any per-step workload's rounds, and with three (or
    /// `n`) quiet rounds of `workloads` in place of theirs, each Python's 2 CPU-s against
    /// rlbook's 10 ms.
    fn with_quiet_rounds(workloads: &[&str], n: usize) -> Measurements {
        use crate::quiet::record::{Round, Side};
        let mut m = without_rounds(&[per_step_workloads(), workloads.to_vec()].concat());
        let side = |cpu_s: f64| Side {
            cpu_s,
            wall_s: cpu_s,
            max_rss_kib: 1,
            window_s: 2.0,
            other_share: 0.0,
        };
        let cpu = m.side_by_side.cpu.clone().unwrap_or_else(|| "EPYC".into());
        let mut rounds = Vec::new();
        for w in workloads {
            for i in 0..n {
                let when = format!("2026-12-31 0{i}:00");
                rounds.push(Round::new(
                    w,
                    side(0.01),
                    Some(side(2.0)),
                    (&cpu, &when, 2),
                    "c",
                ));
            }
        }
        let added = side_by_side::gather(&rounds);
        for (c, ws) in added {
            m.side_by_side.by_cpu.entry(c).or_default().extend(ws);
        }
        m.side_by_side.cpu = Some(cpu);
        m.pairs = m.side_by_side.pairs();
        m
    }

    /// The DQN loop's row and each environment's row quote their side-by-side ratio from
    /// quiet rounds only: with three quiet rounds the ratio and its rounds, with two or none
    /// that it is not measured; the kernels and the DQN update stay not timed side by side.
    #[test]
    fn the_dqn_and_environment_rows_quote_only_quiet_rounds() {
        let env_row = |page: &str, env: &str| {
            page.lines()
                .find(|l| l.starts_with(&format!("| {env} |")))
                .unwrap_or_else(|| panic!("no row for {env}"))
                .to_string()
        };
        let none = without_rounds(&per_step_workloads());
        let (page, _) = super::page(&none).unwrap();
        for env in ["CartPole-v1", "Blackjack-v1"] {
            let row = env_row(&page, env);
            assert!(
                row.ends_with("| not measured on a quiet machine |"),
                "{row}"
            );
        }
        let t = speed(&none, "13.7.2").unwrap();
        assert!(
            t.contains("| DQN on CartPole, per environment step (30 episodes) |")
                && t.contains("| not measured on a quiet machine |")
                && t.contains("| not timed side by side |")
                && t.contains("none has been measured yet"),
            "{t}"
        );

        let quiet = with_quiet_rounds(&["13.7.2", "env-CartPole-v1"], 3);
        let (page, missing) = super::page(&quiet).unwrap();
        assert!(missing.is_empty(), "{missing:?}");
        assert!(
            env_row(&page, "CartPole-v1").ends_with("| 200× [200 – 200] (3 quiet rounds) |"),
            "{page}"
        );
        assert!(
            env_row(&page, "Blackjack-v1").ends_with("| not measured on a quiet machine |"),
            "{page}"
        );
        let t = speed(&quiet, "13.7.2").unwrap();
        let dqn = t
            .lines()
            .find(|l| l.starts_with("| DQN on CartPole"))
            .unwrap();
        assert!(
            dqn.ends_with("| 200× [200 – 200] (3 quiet rounds) |"),
            "{t}"
        );
        let update = t
            .lines()
            .find(|l| l.starts_with("| one DQN update"))
            .unwrap();
        assert!(update.ends_with("| not timed side by side |"), "{t}");
        assert!(t.contains("3 quiet rounds on "), "{t}");
        // The kernels' table keeps its reason and its cell.
        let kernels = &page[page.find("### Network kernels").unwrap()..];
        assert!(
            kernels.contains("too short to time as whole processes side by side")
                && kernels
                    .lines()
                    .filter(|l| l.starts_with("| forward") || l.starts_with("| DQN training"))
                    .all(|l| l.ends_with("| not timed side by side |")),
            "{kernels}"
        );

        let two = with_quiet_rounds(&["env-CartPole-v1"], 2);
        let (page, _) = super::page(&two).unwrap();
        assert!(
            env_row(&page, "CartPole-v1")
                .ends_with("| not measured on a quiet machine (2 of the 3 quiet rounds needed) |"),
            "{page}"
        );
    }

    /// Without collected benchmarks the page says how to collect them rather than failing.
    #[test]
    fn a_tree_without_benchmarks_gets_a_note() {
        let tmp = tempfile::tempdir().unwrap();
        let m = Measurements::load(tmp.path(), &tmp.path().join("peers")).unwrap();
        let (md, missing) = page(&m).unwrap();
        assert!(md.contains("cargo bench") && missing.len() == 1, "{md}");
        let t = speed(&m, "13.6.1").unwrap();
        assert!(t.contains("| – | – | not measured"), "{t}");
    }
}
