//! The PPO-vs-stable-baselines3 tables of 13.8.2 (`{{#ppo_vs_sb3}}`): our runs
//! (`results/13.8.2-ppo`, read through [`Section`]) beside stable-baselines3's own runs
//! (`tools/peers/results/ppo_sb3_eval.csv` and `ppo_sb3_progress.csv`, from
//! `tools/peers/ppo_sb3.py`), per config: each side's mean with its 95% interval over seeds, the
//! difference of means with its Welch interval, Welch's t-test and a seeded permutation test.

use super::Scale;
use super::common::{ci, fmt_ci, read_csv_table};
use super::s13_08_2_ppo::{Config, PERMUTATIONS};
use crate::Result;
use crate::results::{CsvTable, Section};
use crate::section::tables::records;
use crate::stats::twosample;
use std::path::Path;

/// The section whose runs are compared.
pub const SECTION: &str = "13.8.2-ppo";

/// SB3's progress log, in `tools/peers/results`.
pub const SB3_PROGRESS_FILE: &str = "ppo_sb3_progress.csv";

/// SB3's evaluation table.
pub const SB3_EVAL_FILE: &str = crate::pages::perf::data::SB3_EVAL_FILE;

/// A row of stable-baselines3's evaluation table ([`SB3_EVAL_FILE`], written by
/// `tools/peers/ppo_sb3.py`): one run. Its other columns (spread, fps, protocol) are not read.
#[derive(Debug, Clone, serde::Deserialize)]
pub struct Sb3Eval {
    /// The config, "A" or "B".
    pub config: String,
    /// The run's seed, as written.
    pub seed: String,
    /// The mean return of its evaluation episodes.
    pub mean_reward: f64,
    /// CPU seconds of its training; empty for the first runs, made before it was recorded.
    pub cpu_seconds: Option<f64>,
    /// Environment steps it trained for.
    pub timesteps: f64,
}

/// A row of stable-baselines3's progress log ([`SB3_PROGRESS_FILE`]): a run's mean training
/// episode return when it had taken `timesteps` steps.
#[derive(Debug, Clone, serde::Deserialize)]
pub struct Sb3Progress {
    /// The config, "A" or "B".
    pub config: String,
    /// The run's seed, as written.
    pub seed: String,
    /// Environment steps taken so far.
    pub timesteps: f64,
    /// Mean return of the last 100 training episodes (SB3's `rollout/ep_rew_mean`).
    pub ep_rew_mean: f64,
}

/// `(config, mean_reward)` of every run in SB3's evaluation table, in file order.
fn evals(t: &CsvTable) -> Result<Vec<(String, f64)>> {
    let rows: Vec<Sb3Eval> = records(t, SB3_EVAL_FILE)?;
    Ok(rows
        .into_iter()
        .map(|r| (r.config, r.mean_reward))
        .collect())
}

/// `(config, ep_rew_mean)` at each run's last logged timestep, one per (config, seed) in order
/// of first appearance, from SB3's progress table.
fn finals(t: &CsvTable) -> Result<Vec<(String, f64)>> {
    let rows: Vec<Sb3Progress> = records(t, SB3_PROGRESS_FILE)?;
    // ((config, seed), (timesteps, ep_rew_mean)) of the latest row seen per run.
    type Run<'a> = ((&'a str, &'a str), (f64, f64));
    let mut last: Vec<Run> = Vec::new();
    for r in &rows {
        let (key, now) = (
            (r.config.as_str(), r.seed.as_str()),
            (r.timesteps, r.ep_rew_mean),
        );
        match last.iter_mut().find(|(k, _)| *k == key) {
            Some((_, cur)) if cur.0 < now.0 => *cur = now,
            Some(_) => {}
            None => last.push((key, now)),
        }
    }
    Ok(last
        .into_iter()
        .map(|((c, _), (_, v))| (c.to_string(), v))
        .collect())
}

/// `(config, number)` per run, in file order.
type Runs = Vec<(String, f64)>;

/// Our `(config, mean_reward)` per run and `(config, ep_rew_mean)` at each run's last logged
/// timestep, read typed from our results, in the order of [`evals`] and [`finals`].
fn ours_runs(ours: &Section) -> Result<(Runs, Runs)> {
    use super::s13_08_2_ppo::{Logged, PpoPendulum};
    let data = crate::section::Data::<PpoPendulum>::load(ours)?;
    let evals = (data.runs.iter())
        .map(|r| (r.variant.name().to_string(), r.record.mean_reward))
        .collect();
    let progress: Vec<Logged> = crate::section::tables::read(ours, "progress")?;
    let mut finals = Vec::new();
    for rc in &data.config.configs {
        let rows = progress.iter().filter(|r| r.config == rc.name);
        let ends = crate::section::peer::ends(
            rows.map(|r| (r.seed.to_string(), r.timesteps as f64, r.ep_rew_mean)),
        );
        finals.extend(
            ends.into_iter()
                .map(|e| (rc.name.name().to_string(), e.last)),
        );
    }
    Ok((evals, finals))
}

/// A markdown table comparing `ours` with `sb3` per config (seeded, so the same inputs give the
/// same table). `quantity` names the compared number in the header (e.g. "eval reward").
pub fn compare(quantity: &str, ours: &[(String, f64)], sb3: &[(String, f64)]) -> String {
    let cfg = Config::for_scale(Scale::Full);
    let mut md = format!(
        "| config | ours: {quantity} (95% CI) | SB3: {quantity} (95% CI) | chapter | ours − SB3 (95% CI) | Welch's t-test p | permutation p |\n\
         |---|---|---|---|---|---|---|\n",
    );
    for (c, rc) in cfg.configs.iter().enumerate() {
        let pick = |xs: &[(String, f64)]| -> Vec<f64> {
            xs.iter()
                .filter(|(n, _)| n == rc.name.name())
                .map(|p| p.1)
                .collect()
        };
        let (a, b) = (pick(ours), pick(sb3));
        if a.is_empty() || b.is_empty() {
            md += &format!(
                "| {} | {} seeds | {} seeds | {} | – | – | – |\n",
                rc.name.name(),
                a.len(),
                b.len(),
                rc.chapter_eval
            );
            continue;
        }
        let chapter = if quantity.contains("ep_rew_mean") {
            format!("≈{:.0}", rc.chapter_ep_rew_mean)
        } else {
            rc.chapter_eval.to_string()
        };
        // The permutation test's stream, fixed per config so the table is the same every build.
        let salt = 77 + c as u64;
        let welch = twosample::welch_t_test(&a, &b);
        md += &format!(
            "| {} | {} (n = {}) | {} (n = {}) | {} | {} | {} | {:.3} |\n",
            rc.name.name(),
            fmt_ci(&ci(&a), 1),
            a.len(),
            fmt_ci(&ci(&b), 1),
            b.len(),
            chapter,
            fmt_ci(&twosample::welch_diff_ci(&a, &b), 1),
            welch.map_or("– (needs 2 seeds each)".to_string(), |w| format!(
                "{:.3} (t = {:.2}, df = {:.1})",
                w.p, w.t, w.df
            )),
            twosample::permutation_test(&a, &b, PERMUTATIONS, salt + 3),
        );
    }
    md
}

/// The tag `{{#ppo_vs_sb3}}`: both tables, from the committed results under `results` and
/// stable-baselines3's runs under `peers` (`tools/peers/results`).
pub fn tables(results: &Path, peers: &Path) -> Result<String> {
    let ours = Section::load(results, SECTION)?;
    let sb3_eval = read_csv_table(&peers.join(SB3_EVAL_FILE))?;
    let sb3_progress = read_csv_table(&peers.join(SB3_PROGRESS_FILE))?;
    let (ours_evals, ours_finals) = ours_runs(&ours)?;
    let eval = compare("eval reward", &ours_evals, &evals(&sb3_eval)?);
    let train = compare("final ep_rew_mean", &ours_finals, &finals(&sb3_progress)?);
    Ok(format!(
        "Evaluation reward (deterministic actions, the chapter's protocol per config):\n\n{eval}\n\
         Final training ep_rew_mean (last {} episodes at the last rollout):\n\n{train}",
        crate::deep::ppo::EP_INFO_WINDOW
    ))
}

/// The generated page `{{#ppo_vs_sb3}}` as the registry lists it.
pub const PAGE: crate::section::GeneratedPage = crate::section::GeneratedPage {
    tag: "ppo_vs_sb3",
    render: tables,
};

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_table_has_a_row_per_config_and_flags_a_real_difference() {
        let ours: Vec<(String, f64)> = (0..6)
            .flat_map(|i| {
                [
                    ("A".to_string(), -150.0 - i as f64),
                    ("B".to_string(), -160.0 + i as f64),
                ]
            })
            .collect();
        let sb3: Vec<(String, f64)> = (0..4)
            .map(|i| ("A".to_string(), -400.0 - i as f64))
            .collect();
        let md = compare("eval reward", &ours, &sb3);
        let rows: Vec<&str> = md.lines().skip(2).collect();
        assert_eq!(rows.len(), 2);
        assert!(
            rows[0].starts_with("| A |") && rows[0].contains("n = 6") && rows[0].contains("n = 4")
        );
        // A gap of 250 with spreads of a few units: the permutation test rejects.
        let p: f64 = rows[0].rsplit('|').nth(1).unwrap().trim().parse().unwrap();
        assert!(p < 0.05, "{md}");
        assert!(rows[1].contains("0 seeds"), "{md}");
    }

    #[test]
    fn a_final_value_is_the_last_logged_one_of_each_run() {
        let t = CsvTable::new(
            "progress",
            ["config", "seed", "timesteps", "ep_rew_mean"]
                .map(String::from)
                .to_vec(),
            [
                ["A", "0", "10", "1"],
                ["A", "0", "20", "2"],
                ["A", "1", "20", "5"],
                ["A", "1", "10", "4"],
            ]
            .iter()
            .map(|r| r.map(String::from).to_vec())
            .collect(),
        );
        assert_eq!(
            finals(&t).unwrap(),
            vec![("A".to_string(), 2.0), ("A".to_string(), 5.0)]
        );
    }

    /// The committed runs of both sides give both tables with every config compared.
    #[test]
    fn the_committed_runs_give_both_tables() {
        let root = Path::new(env!("CARGO_MANIFEST_DIR"));
        let md = tables(&root.join("results"), &root.join("tools/peers/results")).unwrap();
        assert_eq!(md.matches("| A | ").count(), 2, "{md}");
        assert_eq!(md.matches("| B | ").count(), 2, "{md}");
        assert!(!md.contains("seeds |"), "a config without runs: {md}");
    }
}
