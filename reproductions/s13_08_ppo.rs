//! 13.8.2 (PPO): stable-baselines3's `PPO("MlpPolicy")` on Pendulum-v1, in the chapter's two
//! configurations, with rlbook's [`crate::deep::ppo`] (SB3 2.9.2 semantics).
//!
//! - Config A: n_steps 2048 × 4 envs, batch 64, 10 epochs, lr 3e-4, 300,000 steps (37 rollouts
//!   = 303,104 steps, as SB3 rounds up to whole rollouts). Evaluation as the chapter's loop:
//!   10 rounds of resetting the 4 envs and running one deterministic episode in each; the
//!   chapter prints `Mean Eval Reward: -146.56026`.
//! - Config B: batch 128, 20 epochs, lr 1e-3, 500,000 steps (62 rollouts = 507,904 steps).
//!   Evaluation `evaluate_policy(model, vec_env, n_eval_episodes=10)` (deterministic); the
//!   chapter prints `Mean Reward: -160.35 +/- 109.37`.
//!
//! Every run logs `ep_rew_mean` after each rollout, as SB3's logger does. [`compare_with_sb3`]
//! sets our `eval.csv` beside SB3's own runs (`tools/peers/ppo_sb3.py`): Welch's t-test, a
//! permutation test and a bootstrap interval of the difference of means
//! (`cargo run --release --example ppo_vs_sb3`). It is kept out of [`run`] so that the
//! reproduction does not depend on how many peer seeds happen to exist.

use super::{Ctx, Scale};
use crate::deep::ppo::{EvalProtocol, Ppo, PpoConfig, evaluate};
use crate::env::Pendulum;
use crate::report::plot::{self, Series};
use crate::report::{Cell, Report, Table};
use crate::rng;
use crate::stats::{self, Interval, twosample};
use crate::{Error, Result};
use serde_json::json;
use std::path::Path;

/// One of the chapter's two configurations.
#[derive(Debug, Clone, PartialEq)]
pub struct RunConfig {
    /// "A" or "B".
    pub name: &'static str,
    /// PPO settings.
    pub ppo: PpoConfig,
    /// SB3's `total_timesteps` (training stops after the first rollout that reaches it).
    pub total_timesteps: u64,
    /// The chapter's evaluation of this config.
    pub eval: EvalProtocol,
    /// The chapter's printed evaluation reward.
    pub chapter_eval: f64,
    /// The chapter's last printed ep_rew_mean (≈, read from its log).
    pub chapter_ep_rew_mean: f64,
}

/// The settings of 13.8.2 (PPO).
#[derive(Debug, Clone, PartialEq)]
pub struct Config {
    /// Seeds per config (unless the caller asks for another number).
    pub seeds: usize,
    /// Config A and config B.
    pub configs: Vec<RunConfig>,
}

impl Config {
    /// The chapter's settings (`Full`: 20 seeds) or a seconds-long version of the same code path
    /// (`Smoke`: 2 seeds, 256 steps per env per rollout, 2 rollouts, 2 epochs, short evaluations).
    pub fn for_scale(scale: Scale) -> Self {
        let a = RunConfig {
            name: "A",
            ppo: PpoConfig {
                n_steps: 2048,
                batch_size: 64,
                n_epochs: 10,
                learning_rate: 3e-4,
                ..PpoConfig::sb3_default()
            },
            total_timesteps: 300_000,
            eval: EvalProtocol::Rounds { rounds: 10 },
            chapter_eval: -146.56026,
            chapter_ep_rew_mean: -198.0,
        };
        let b = RunConfig {
            name: "B",
            ppo: PpoConfig {
                n_steps: 2048,
                batch_size: 128,
                n_epochs: 20,
                learning_rate: 1e-3,
                clip_range: 0.2,
                ..PpoConfig::sb3_default()
            },
            total_timesteps: 500_000,
            eval: EvalProtocol::EvaluatePolicy { episodes: 10 },
            chapter_eval: -160.35,
            chapter_ep_rew_mean: -181.0,
        };
        match scale {
            Scale::Full => Config {
                // Twice the minimum of 10: a run takes seconds, and the comparison with
                // SB3 is only as sharp as the smaller sample allows.
                seeds: 20,
                configs: vec![a, b],
            },
            Scale::Smoke => {
                let small = |c: RunConfig, eval| RunConfig {
                    ppo: PpoConfig {
                        n_steps: 256,
                        n_epochs: 2,
                        ..c.ppo
                    },
                    total_timesteps: 2048,
                    eval,
                    ..c
                };
                Config {
                    seeds: 2,
                    configs: vec![
                        small(a, EvalProtocol::Rounds { rounds: 1 }),
                        small(b, EvalProtocol::EvaluatePolicy { episodes: 2 }),
                    ],
                }
            }
        }
    }
}

/// One training run and its evaluation.
#[derive(Debug, Clone, PartialEq)]
pub struct Run {
    /// (timesteps, ep_rew_mean) after every rollout.
    pub progress: Vec<(u64, f64)>,
    /// Evaluation mean reward.
    pub mean_reward: f64,
    /// Evaluation std of the protocol's values (population std, as NumPy's default).
    pub std_reward: f64,
}

/// Trains and evaluates config `rc` from base seed `seed`; `on_rollout(timesteps, ep_rew_mean)`
/// is called after every rollout (for a progress bar).
pub fn run_one(rc: &RunConfig, seed: u64, mut on_rollout: impl FnMut(u64, f64)) -> Result<Run> {
    let envs = (0..rc.ppo.n_envs).map(|_| Pendulum::new()).collect();
    let mut ppo = Ppo::new(rc.ppo.clone(), envs, seed)?;
    let mut progress = Vec::new();
    // SB3 logs no ep_rew_mean for a rollout before the first finished episode; neither do we.
    ppo.learn(rc.total_timesteps, |log| {
        if let Some(r) = log.ep_rew_mean {
            progress.push((log.timesteps, r));
            on_rollout(log.timesteps, r);
        }
    })?;
    let mut eval_envs: Vec<Pendulum> = (0..rc.ppo.n_envs).map(|_| Pendulum::new()).collect();
    let mut eval_rngs: Vec<_> = (0..rc.ppo.n_envs)
        .map(|i| rng::stream(seed, &format!("eval-env{i}")))
        .collect();
    let (mean_reward, std_reward) =
        evaluate(&ppo.net, &mut eval_envs, &mut eval_rngs, rc.eval, 1_000_000)?;
    Ok(Run {
        progress,
        mean_reward,
        std_reward,
    })
}

fn interval_json(i: Interval) -> serde_json::Value {
    json!({"estimate": i.mean, "low": i.low, "high": i.high})
}

fn fmt_interval(i: Interval) -> String {
    format!("{:.1} [{:.1}, {:.1}]", i.mean, i.low, i.high)
}

/// Runs 13.8.2 (PPO).
pub fn run(ctx: &Ctx) -> Result<Report> {
    let cfg = Config::for_scale(ctx.scale);
    for rc in &cfg.configs {
        rc.ppo.validate()?;
    }
    let n = ctx.seed_count(cfg.seeds)?;
    let k = cfg.configs.len();
    let mut report = Report::new(
        "13.8.2-ppo",
        "PPO (stable-baselines3 semantics) on Pendulum-v1",
    );
    let group = crate::progress::multi();
    let overall = group.add(crate::progress::bar((n * k) as u64, "13.8.2-ppo"));
    // B runs take about three times as long as A runs: start them first so that both cores
    // stay busy to the end. Results are put back in (config, seed) order.
    let order: Vec<(usize, usize)> = (0..k)
        .rev()
        .flat_map(|c| (0..n).map(move |s| (c, s)))
        .collect();
    let done = crate::seeds::run_parallel(
        ctx.seed,
        n * k,
        |job, _| {
            let (c, s) = order[job];
            let rc = &cfg.configs[c];
            let seed = rng::run_seed(ctx.seed, s);
            let pb = crate::progress::run_bar(
                &group,
                rc.total_timesteps.div_ceil(rc.ppo.rollout_size() as u64)
                    * rc.ppo.rollout_size() as u64,
                &format!("{} seed {seed}", rc.name),
            );
            let r = run_one(rc, seed, |t, rew| {
                pb.set_position(t);
                pb.set_message(format!("ep_rew_mean {rew:.1}"));
            });
            pb.finish_and_clear();
            r.map(|r| ((c, s), r))
        },
        || overall.inc(1),
    )?;
    overall.finish_and_clear();
    let mut runs: Vec<Vec<Option<Run>>> = vec![vec![None; n]; k];
    for ((c, s), r) in done {
        runs[c][s] = Some(r);
    }
    let runs: Vec<Vec<Run>> = runs
        .into_iter()
        .map(|v| v.into_iter().map(|r| r.expect("every job ran")).collect())
        .collect();

    let mut progress = Table::new("progress", &["config", "seed", "timesteps", "ep_rew_mean"]);
    let mut eval = Table::new("eval", &["config", "seed", "mean_reward", "std_reward"]);
    let mut md = String::from(
        "| config | steps | final ep_rew_mean (95% CI over seeds) | eval reward (95% CI over seeds) | chapter: final ep_rew_mean / eval |\n\
         |---|---|---|---|---|\n",
    );
    let mut summary = serde_json::Map::new();
    let mut series = Vec::new();
    for (c, rc) in cfg.configs.iter().enumerate() {
        for (s, r) in runs[c].iter().enumerate() {
            let seed = rng::run_seed(ctx.seed, s);
            for &(t, rew) in &r.progress {
                progress.push(vec![
                    Cell::Str(rc.name.to_string()),
                    Cell::from(seed),
                    Cell::Int(t as i64),
                    rew.into(),
                ]);
            }
            eval.push(vec![
                Cell::Str(rc.name.to_string()),
                Cell::from(seed),
                r.mean_reward.into(),
                r.std_reward.into(),
            ]);
        }
        let salt = ctx.seed.wrapping_add(1000 * c as u64);
        let finals: Vec<f64> = runs[c]
            .iter()
            .map(|r| r.progress.last().map_or(f64::NAN, |p| p.1))
            .collect();
        let evals: Vec<f64> = runs[c].iter().map(|r| r.mean_reward).collect();
        let steps = runs[c][0].progress.last().map_or(0, |p| p.0);
        let final_ci = stats::bootstrap_mean_ci(&finals, salt);
        let eval_ci = stats::bootstrap_mean_ci(&evals, salt + 1);
        let entry = json!({
            "timesteps": steps,
            "final_ep_rew_mean": interval_json(final_ci),
            "eval_mean_reward": interval_json(eval_ci),
            "chapter_eval_reward": rc.chapter_eval,
            "chapter_final_ep_rew_mean_approx": rc.chapter_ep_rew_mean,
        });
        md += &format!(
            "| {} | {} | {} | {} | ≈{:.0} / {} |\n",
            rc.name,
            steps,
            fmt_interval(final_ci),
            fmt_interval(eval_ci),
            rc.chapter_ep_rew_mean,
            rc.chapter_eval,
        );
        summary.insert(rc.name.to_string(), entry);
        let curves: Vec<Vec<f64>> = runs[c]
            .iter()
            .map(|r| r.progress.iter().map(|p| p.1).collect())
            .collect();
        let bands = stats::curve_bands(&curves);
        let xs: Vec<f64> = runs[c][0].progress.iter().map(|p| p.0 as f64).collect();
        series.push(Series {
            name: format!("config {}", rc.name),
            points: xs.iter().zip(&bands).map(|(&x, b)| (x, b.mean)).collect(),
            band: Some(
                xs.iter()
                    .zip(&bands)
                    .map(|(&x, b)| (x, b.low, b.high))
                    .collect(),
            ),
        });
    }
    report.scalar("configs", serde_json::Value::Object(summary));
    report.scalar("seeds", n);
    report.table(progress);
    report.table(eval);
    report.text("summary.md", md);
    report.figure(
        "progress",
        "ep_rew_mean (mean return of the last 100 training episodes) after every rollout, mean over seeds with 95% band",
        plot::line_chart(
            "PPO on Pendulum-v1",
            "timesteps",
            "ep_rew_mean",
            &series,
            false,
        )?,
    );
    Ok(report)
}

/// Opens a CSV and finds the positions of `names` among its columns (an error names the file
/// and the missing column).
fn open_csv(path: &Path, names: &[&str]) -> Result<(csv::Reader<std::fs::File>, Vec<usize>)> {
    let ctx = || path.display().to_string();
    let mut rdr = csv::Reader::from_path(path).map_err(|e| Error::format(ctx(), e))?;
    let headers = rdr.headers().map_err(|e| Error::format(ctx(), e))?.clone();
    let cols = names
        .iter()
        .map(|name| {
            headers
                .iter()
                .position(|h| h == *name)
                .ok_or_else(|| Error::format(ctx(), format!("no column `{name}`")))
        })
        .collect::<Result<Vec<_>>>()?;
    Ok((rdr, cols))
}

/// Reads `(config, mean_reward)` pairs from an eval CSV with (at least) the columns `config` and
/// `mean_reward` (ours: `results/13.8.2-ppo/eval.csv`; SB3's: `ppo_sb3_eval.csv`).
pub fn read_eval_csv(path: &Path) -> Result<Vec<(String, f64)>> {
    let ctx = || path.display().to_string();
    let (mut rdr, cols) = open_csv(path, &["config", "mean_reward"])?;
    let (c, m) = (cols[0], cols[1]);
    let mut out = Vec::new();
    for rec in rdr.records() {
        let rec = rec.map_err(|e| Error::format(ctx(), e))?;
        let v: f64 = rec[m].parse().map_err(|e| Error::format(ctx(), e))?;
        out.push((rec[c].to_string(), v));
    }
    Ok(out)
}

/// The final `ep_rew_mean` of every run, as `(config, value)`, from a progress CSV with the
/// columns `config`, `seed`, `timesteps`, `ep_rew_mean` (the row with the most timesteps of
/// each (config, seed); ours and SB3's files share these columns).
pub fn read_final_ep_rew_mean(path: &Path) -> Result<Vec<(String, f64)>> {
    let ctx = || path.display().to_string();
    let (mut rdr, cols) = open_csv(path, &["config", "seed", "timesteps", "ep_rew_mean"])?;
    let (c, s, t, r) = (cols[0], cols[1], cols[2], cols[3]);
    let mut last: Vec<((String, String), (u64, f64))> = Vec::new();
    for rec in rdr.records() {
        let rec = rec.map_err(|e| Error::format(ctx(), e))?;
        let key = (rec[c].to_string(), rec[s].to_string());
        let ts: u64 = rec[t].parse().map_err(|e| Error::format(ctx(), e))?;
        let v: f64 = rec[r].parse().map_err(|e| Error::format(ctx(), e))?;
        match last.iter_mut().find(|(k, _)| *k == key) {
            Some((_, cur)) if cur.0 < ts => *cur = (ts, v),
            Some(_) => {}
            None => last.push((key, (ts, v))),
        }
    }
    Ok(last.into_iter().map(|((c, _), (_, v))| (c, v)).collect())
}

/// A markdown table comparing our evaluation rewards with SB3's per config (seeded, so the
/// same inputs give the same table): means with 95% bootstrap intervals, the difference of
/// means with its bootstrap interval, Welch's t-test and a 20,000-relabelling permutation test.
/// `quantity` names the compared number in the header (e.g. "eval reward").
pub fn compare_with_sb3(quantity: &str, ours: &[(String, f64)], sb3: &[(String, f64)]) -> String {
    let cfg = Config::for_scale(Scale::Full);
    let mut md = format!(
        "| config | ours: {quantity} (95% CI) | SB3: {quantity} (95% CI) | chapter | ours − SB3 (95% CI) | Welch's t-test p | permutation p |\n\
         |---|---|---|---|---|---|---|\n",
    );
    for (c, rc) in cfg.configs.iter().enumerate() {
        let pick = |xs: &[(String, f64)]| -> Vec<f64> {
            xs.iter()
                .filter(|(n, _)| n == rc.name)
                .map(|p| p.1)
                .collect()
        };
        let (a, b) = (pick(ours), pick(sb3));
        if a.is_empty() || b.is_empty() {
            md += &format!(
                "| {} | {} seeds | {} seeds | {} | – | – | – |\n",
                rc.name,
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
        let salt = 77 + c as u64;
        let welch = twosample::welch_t_test(&a, &b);
        md += &format!(
            "| {} | {} (n = {}) | {} (n = {}) | {} | {} | {} | {:.3} |\n",
            rc.name,
            fmt_interval(stats::bootstrap_mean_ci(&a, salt)),
            a.len(),
            fmt_interval(stats::bootstrap_mean_ci(&b, salt + 1)),
            b.len(),
            chapter,
            fmt_interval(twosample::bootstrap_diff_ci(&a, &b, salt + 2)),
            welch.map_or("– (needs 2 seeds each)".to_string(), |w| format!(
                "{:.3} (t = {:.2}, df = {:.1})",
                w.p, w.t, w.df
            )),
            twosample::permutation_test(&a, &b, 20_000, salt + 3),
        );
    }
    md
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn comparison_table_has_a_row_per_config_and_flags_a_real_difference() {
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
        let md = compare_with_sb3("eval reward", &ours, &sb3);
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
    fn smoke_run_writes_one_progress_row_per_rollout_and_one_eval_row_per_run() {
        let cfg = Config::for_scale(Scale::Smoke);
        let run = run_one(&cfg.configs[0], 5, |_, _| {}).unwrap();
        // 2048 steps in rollouts of 256 × 4 = 1024: two rollouts, each with finished episodes.
        assert_eq!(
            run.progress.iter().map(|p| p.0).collect::<Vec<_>>(),
            vec![1024, 2048]
        );
        assert!(run.mean_reward < 0.0 && run.std_reward >= 0.0);
    }
}
