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
//! Every run logs `ep_rew_mean` after each rollout, as SB3's logger does. The page's comparison
//! tables ([`super::ppo_sb3_page`]) set our `eval.csv` beside SB3's own runs
//! (`tools/peers/ppo_sb3.py`): Welch's t-test, a permutation test and a Welch interval of the
//! difference of means. They are kept out of [`run`] so that the reproduction does not depend
//! on how many peer seeds happen to exist.

use super::common::{SeedStat, seed_count, seed_mean};
use super::{Ctx, Scale};
use crate::deep::ppo::{EvalProtocol, Ppo, PpoConfig, evaluate};
use crate::env::Pendulum;
use crate::pages::methods::{self, MethodRow};
use crate::pages::threshold;
use crate::report::claims::{ALPHA, Check, Claim, Claims, Rel};
use crate::report::plot::{self, Series};
use crate::report::values::Value;
use crate::report::{Cell, Report, Table};
use crate::rng;
use crate::stats::{self, Interval, twosample};
use crate::{Error, Result};
use serde_json::json;

/// One of the chapter's two configurations.
///
/// Serialized as an entry of the summary's `config.configs`.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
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
///
/// Serialized as the summary's `config`; settings marked `serde(skip)` are not part of it.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Config {
    /// Seeds per config (unless the caller asks for another number).
    pub seeds: usize,
    /// Config A and config B.
    pub configs: Vec<RunConfig>,
}

/// This section's rows of the 13.10.1 method table.
pub const METHODS: &[MethodRow] = &[
    row("PPO, config A", "A", "ours.A.eval", "chapter.A.eval"),
    row("PPO, config B", "B", "ours.B.eval", "chapter.B.eval"),
];

/// The method-table row of config `config`: our mean evaluation against the chapter's single
/// run, with the table's threshold on each seed's `ep_rew_mean` (−400).
#[rustfmt::skip]
const fn row(
    method: &'static str, config: &'static str, value: &'static str, chapter: &'static str,
) -> MethodRow {
    let curve = threshold::Spec::per_seed("progress", threshold::Steps::Column("timesteps"),
        ("ep_rew_mean", "ep_rew_mean"), 1, threshold::Reach::AtLeast(-400.0));
    let kind = ["model-free", "clipped policy gradient", "on-policy"];
    let reference = methods::Reference::value(chapter, "the chapter's single run");
    MethodRow::new(method, kind, "mean eval reward", value, curve.only("config", config))
        .against(reference)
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

/// What one config keeps of its runs as they arrive: its parts of the progress (spooled) and
/// eval tables, the per-seed final and evaluation rewards, the first seed's progress (the
/// curve's steps), and the progress curves folded into their bands.
struct Kept {
    progress: Table,
    eval: Table,
    finals: Vec<f64>,
    evals: Vec<f64>,
    first_progress: Option<Vec<(u64, f64)>>,
    bands: stats::CurveBands,
}

impl Kept {
    fn push(&mut self, name: &str, seed: u64, r: Run) -> Result<()> {
        for &(t, rew) in &r.progress {
            self.progress.push(vec![
                Cell::Str(name.to_string()),
                Cell::from(seed),
                Cell::Int(t as i64),
                rew.into(),
            ]);
        }
        self.eval.push(vec![
            Cell::Str(name.to_string()),
            Cell::from(seed),
            r.mean_reward.into(),
            r.std_reward.into(),
        ]);
        self.finals
            .push(r.progress.last().map_or(f64::NAN, |p| p.1));
        self.evals.push(r.mean_reward);
        self.bands
            .push(&r.progress.iter().map(|p| p.1).collect::<Vec<_>>())?;
        if self.first_progress.is_none() {
            self.first_progress = Some(r.progress);
        }
        Ok(())
    }
}

/// Runs 13.8.2 (PPO).
pub fn run(ctx: &Ctx) -> Result<Report> {
    let mut cfg = Config::for_scale(ctx.scale);
    for rc in &cfg.configs {
        rc.ppo.validate()?;
    }
    let n = ctx.seed_count(cfg.seeds)?;
    cfg.seeds = n;
    let k = cfg.configs.len();
    let mut report = Report::new(
        "13.8.2-ppo",
        "PPO (stable-baselines3 semantics) on Pendulum-v1",
    );
    let group = crate::progress::multi();
    // B runs take about three times as long as A runs: start them first so that both cores
    // stay busy to the end.
    let b_first: Vec<usize> = (0..k).rev().collect();
    // Each run is reduced as it arrives: its progress rows go to its config's part of the
    // table (spooled; the grid hands the configs over B first), its curve into the bands.
    let progress_columns = ["config", "seed", "timesteps", "ep_rew_mean"];
    let eval_columns = ["config", "seed", "mean_reward", "std_reward"];
    let mut kept: Vec<Kept> = cfg
        .configs
        .iter()
        .map(|_| {
            Ok(Kept {
                progress: Table::spooled("progress", &progress_columns)?,
                eval: Table::new("eval", &eval_columns),
                finals: Vec::new(),
                evals: Vec::new(),
                first_progress: None,
                bands: stats::CurveBands::new()?,
            })
        })
        .collect::<Result<_>>()?;
    crate::seeds::Grid::new("13.8.2-ppo", ctx.seed, &cfg.configs, n)
        .variant_order(&b_first)
        .in_group(&group)
        .run(
            |rc, at| {
                let pb = crate::progress::run_bar(
                    &group,
                    rc.total_timesteps.div_ceil(rc.ppo.rollout_size() as u64)
                        * rc.ppo.rollout_size() as u64,
                    &format!("{} seed {}", rc.name, at.seed),
                );
                let r = run_one(rc, at.seed, |t, rew| {
                    pb.set_position(t);
                    pb.set_message(format!("ep_rew_mean {rew:.1}"));
                });
                pb.finish_and_clear();
                r
            },
            |rc, at, r| kept[at.variant].push(rc.name, at.seed, r),
        )?;

    // The tables in config order.
    let mut progress = Table::spooled("progress", &progress_columns)?;
    let mut eval = Table::new("eval", &eval_columns);
    for k in &mut kept {
        progress.append(std::mem::replace(
            &mut k.progress,
            Table::new("progress", &progress_columns),
        ))?;
        eval.append(std::mem::replace(
            &mut k.eval,
            Table::new("eval", &eval_columns),
        ))?;
    }
    let mut md = String::from(
        "| config | steps | final ep_rew_mean (95% CI over seeds) | eval reward (95% CI over seeds) | chapter: final ep_rew_mean / eval |\n\
         |---|---|---|---|---|\n",
    );
    let mut summary = serde_json::Map::new();
    let mut series = Vec::new();
    for (rc, k) in cfg.configs.iter().zip(kept) {
        let (finals, evals) = (k.finals, k.evals);
        // The first seed's rollouts give the steps and the curve's x positions.
        let first = k.first_progress.unwrap_or_default();
        let steps = first.last().map_or(0, |p| p.0);
        let final_ci = SeedStat::of(&finals);
        let eval_ci = SeedStat::of(&evals);
        let entry = json!({
            "timesteps": steps,
            "final_ep_rew_mean": final_ci.estimate_json(),
            "eval_mean_reward": eval_ci.estimate_json(),
            "chapter_eval_reward": rc.chapter_eval,
            "chapter_final_ep_rew_mean_approx": rc.chapter_ep_rew_mean,
        });
        md += &format!(
            "| {} | {} | {} | {} | ≈{:.0} / {} |\n",
            rc.name,
            steps,
            final_ci.md(1),
            eval_ci.md(1),
            rc.chapter_ep_rew_mean,
            rc.chapter_eval,
        );
        summary.insert(rc.name.to_string(), entry);
        let bands = k.bands.finish()?;
        let xs: Vec<f64> = first.iter().map(|p| p.0 as f64).collect();
        series.push(Series {
            name: format!("rlbook, config {}", rc.name),
            points: xs.iter().zip(&bands).map(|(&x, b)| (x, b.mean)).collect(),
            band: Some(
                xs.iter()
                    .zip(&bands)
                    .map(|(&x, b)| (x, b.low, b.high))
                    .collect(),
            ),
        });
    }
    // The page is about matching stable-baselines3: its committed curves go on the same axes.
    series.extend(sb3_series(&cfg.configs)?);
    report.scalar("configs", serde_json::Value::Object(summary));
    report.scalar("config", &cfg);
    report.scalar("seeds", n);
    report.table(progress);
    report.table(eval);
    report.table(baselines(
        &cfg,
        &crate::deep::baselines::run_seeds(ctx.seed, n),
    )?);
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

/// stable-baselines3's committed `ep_rew_mean` curves of `configs`, mean over its seeds with
/// 95% bands (a config without SB3 runs has none).
fn sb3_series(configs: &[RunConfig]) -> Result<Vec<Series>> {
    let mut series = Vec::new();
    let sb3 = sb3_table("ppo_sb3_progress.csv")?;
    for rc in configs {
        let t = sb3.filter("config", rc.name)?;
        let curves = t.f64s_by("seed", "ep_rew_mean")?;
        let steps = t.f64s_by("seed", "timesteps")?;
        let (Some(xs), false) = (steps.first(), curves.is_empty()) else {
            continue;
        };
        let bands = stats::curve_bands(&curves);
        series.push(Series {
            name: format!("stable-baselines3, config {}", rc.name),
            points: xs.iter().zip(&bands).map(|(&x, b)| (x, b.mean)).collect(),
            band: Some(
                xs.iter()
                    .zip(&bands)
                    .map(|(&x, b)| (x, b.low, b.high))
                    .collect(),
            ),
        });
    }
    Ok(series)
}

/// Random relabellings of the permutation test of the comparison with stable-baselines3
/// ([`super::ppo_sb3_page`]).
pub const PERMUTATIONS: usize = 20_000;

/// Where stable-baselines3's committed runs of this section are, relative to the repository
/// root (the parent of `results/`): `ppo_sb3_eval.csv` and `ppo_sb3_progress.csv` from
/// `tools/peers/ppo_sb3.py`.
pub const SB3_RESULTS: &str = super::common::PEER_RESULTS;

/// The spread of one evaluation episode's return that rl-baselines3-zoo publishes for its
/// trained PPO agent on Pendulum-v1: `std_reward` 104.159 over 750 deterministic episodes
/// (benchmark.md of DLR-RM/rl-baselines3-zoo, row `ppo | Pendulum-v1`).
pub const ZOO_PPO_PENDULUM_STD: f64 = 104.159;

/// The equivalence margin of the training-reward comparison with SB3 (reward units per
/// episode): the standard error of one `ep_rew_mean`, a mean over SB3's window of
/// [`crate::deep::ppo::EP_INFO_WINDOW`] episodes, when one episode's return spreads as
/// rl-baselines3-zoo's published [`ZOO_PPO_PENDULUM_STD`]. A difference of means within it
/// is smaller than the noise of the logged number itself; it comes from outside these runs.
pub fn train_margin() -> f64 {
    ZOO_PPO_PENDULUM_STD / (crate::deep::ppo::EP_INFO_WINDOW as f64).sqrt()
}

/// Where [`train_margin`] comes from, as the claim's evidence says it.
const TRAIN_MARGIN_BASIS: &str = "rl-baselines3-zoo's published spread of one PPO episode on \
    Pendulum-v1 (std_reward 104.159, benchmark.md), divided by the square root of the 100 \
    episodes an ep_rew_mean averages";

/// Reads one of SB3's committed CSV files (under [`SB3_RESULTS`]).
fn sb3_table(file: &str) -> Result<crate::results::CsvTable> {
    let path = super::common::peer_results_file(
        file,
        "stable-baselines3's committed runs (they come from tools/peers/ppo_sb3.py), which \
         13.8.2-ppo's page compares with",
    )?;
    super::common::read_csv_table(&path)
}

/// Per seed of `config`, in order of first appearance: `(seed, last timesteps, ep_rew_mean
/// at them)` from a progress table (ours and SB3's share the columns).
fn final_rows(t: &crate::results::CsvTable, config: &str) -> Result<Vec<(String, f64, f64)>> {
    let t = t.filter("config", config)?;
    let (seeds, steps, rew) = (
        t.strs("seed")?,
        t.f64s("timesteps")?,
        t.f64s("ep_rew_mean")?,
    );
    let mut out: Vec<(String, f64, f64)> = Vec::new();
    for i in 0..seeds.len() {
        match out.iter_mut().find(|r| r.0 == seeds[i]) {
            Some(r) if r.1 < steps[i] => (r.1, r.2) = (steps[i], rew[i]),
            Some(_) => {}
            None => out.push((seeds[i].to_string(), steps[i], rew[i])),
        }
    }
    Ok(out)
}

/// `(seed, mean_reward)` of `config` from an eval table (ours and SB3's share the columns).
fn eval_rows(t: &crate::results::CsvTable, config: &str) -> Result<Vec<(String, f64)>> {
    let t = t.filter("config", config)?;
    Ok(t.strs("seed")?
        .into_iter()
        .map(str::to_string)
        .zip(t.f64s("mean_reward")?)
        .collect())
}

/// The difference of means `mean(a) − mean(b)` with its Welch interval at `level` (e.g. 0.95),
/// and Welch's two-sided p-value. With fewer than two runs, or no spread, on a side (a
/// `--seeds 1` run) the interval's ends and the p-value are NaN: the values are written as
/// `null` and the claims that use them do not hold, instead of the whole run failing.
fn welch_difference(a: &[f64], b: &[f64], level: f64) -> Result<(Interval, f64)> {
    let d = stats::mean(a) - stats::mean(b);
    let Some(w) = twosample::welch_t_test(a, b) else {
        return Ok((
            Interval {
                mean: d,
                low: f64::NAN,
                high: f64::NAN,
            },
            f64::NAN,
        ));
    };
    let se = (stats::std_dev(a).powi(2) / a.len() as f64
        + stats::std_dev(b).powi(2) / b.len() as f64)
        .sqrt();
    let half = stats::onesided::t_quantile(0.5 + level / 2.0, w.df) * se;
    Ok((
        Interval {
            mean: d,
            low: d - half,
            high: d + half,
        },
        w.p,
    ))
}

/// One of the two configs as its run recorded it (an entry of summary.json's `config.configs`):
/// the page's settings are read from this record, so they are the settings that ran.
struct Recorded<'a> {
    /// "A" or "B".
    name: &'a str,
    n_envs: usize,
    n_steps: usize,
    batch_size: usize,
    n_epochs: usize,
    total_timesteps: u64,
    /// Widths of the hidden layers.
    hidden: Vec<usize>,
    eval: EvalProtocol,
    /// The whole entry, for the settings quoted as they are.
    json: super::run_config::RunConfig<'a>,
}

impl<'a> Recorded<'a> {
    fn read(json: super::run_config::RunConfig<'a>) -> Result<Self> {
        let count = |path: &str| json.number(path).map(|x| x as usize);
        let mut hidden = Vec::new();
        while let Ok(w) = count(&format!("ppo.hidden.{}", hidden.len())) {
            hidden.push(w);
        }
        let eval = match json.text("eval.protocol")? {
            "rounds" => EvalProtocol::Rounds {
                rounds: count("eval.rounds")?,
            },
            "evaluate_policy" => EvalProtocol::EvaluatePolicy {
                episodes: count("eval.episodes")?,
            },
            other => {
                return Err(Error::format(
                    "13.8.2-ppo config",
                    format!("unknown evaluation protocol {other}"),
                ));
            }
        };
        Ok(Recorded {
            name: json.text("name")?,
            n_envs: count("ppo.n_envs")?,
            n_steps: count("ppo.n_steps")?,
            batch_size: count("ppo.batch_size")?,
            n_epochs: count("ppo.n_epochs")?,
            total_timesteps: json.number("total_timesteps")? as u64,
            hidden,
            eval,
            json,
        })
    }

    /// Steps per rollout over all environments, as [`PpoConfig::rollout_size`].
    fn rollout_size(&self) -> usize {
        self.n_steps * self.n_envs
    }
}

/// One side's per-seed numbers in one config, in seed order: `(seed, last timesteps, final
/// ep_rew_mean)` and `(seed, evaluation)`.
struct Side {
    finals: Vec<(String, f64, f64)>,
    evals: Vec<(String, f64)>,
}

impl Side {
    /// Config `config`'s rows of a progress and an eval table (ours and SB3's share columns).
    fn read(
        progress: &crate::results::CsvTable,
        eval: &crate::results::CsvTable,
        config: &str,
    ) -> Result<Side> {
        Ok(Side {
            finals: final_rows(progress, config)?,
            evals: eval_rows(eval, config)?,
        })
    }

    /// The final ep_rew_mean of every seed.
    fn final_rewards(&self) -> Vec<f64> {
        self.finals.iter().map(|r| r.2).collect()
    }

    /// The evaluation of every seed.
    fn eval_rewards(&self) -> Vec<f64> {
        self.evals.iter().map(|r| r.1).collect()
    }
}

/// Each config's name with our side and SB3's.
type Sides<'a> = [(&'a str, Side, Side)];

/// The values and claims of the 13.8.2 (PPO) page: the chapter's settings, our runs, and the
/// comparison with stable-baselines3's committed runs (read from [`SB3_RESULTS`]).
pub fn derive(s: &crate::results::Section) -> Result<crate::results::Derived> {
    let recorded = super::run_config::RunConfig::of(s)?;
    let (a, b) = (
        Recorded::read(recorded.at("configs.0")?)?,
        Recorded::read(recorded.at("configs.1")?)?,
    );
    let (a, b) = (&a, &b);
    let mut values = setting_values(s, &recorded, a, b)?;
    values.extend(env_values(a));
    let sb3_eval = sb3_table("ppo_sb3_eval.csv")?;
    let sb3_progress = sb3_table("ppo_sb3_progress.csv")?;
    let mut sides = Vec::new();
    for rc in [a, b] {
        let ours = Side::read(s.table("progress")?, s.table("eval")?, rc.name)?;
        let sb3 = Side::read(&sb3_progress, &sb3_eval, rc.name)?;
        sides.push((rc.name, ours, sb3));
    }
    // Whole rollouts: every run of ours ends at rollouts × rollout_size steps.
    let mut rollout_gap: f64 = 0.0;
    for ((_, ours, _), rc) in sides.iter().zip([a, b]) {
        let expected = (rc.total_timesteps.div_ceil(rc.rollout_size() as u64)
            * rc.rollout_size() as u64) as f64;
        let recorded = s.number(&format!("configs.{}.timesteps", rc.name))?;
        values.push(Value::number(
            &format!("ours.{}.timesteps", rc.name),
            recorded,
            "steps",
            "steps of every run (summary.json)",
            0,
        ));
        for r in &ours.finals {
            rollout_gap = rollout_gap.max((r.1 - expected).abs());
        }
        rollout_gap = rollout_gap.max((recorded - expected).abs());
    }
    let (compared, diffs) = comparison_values(&sides)?;
    values.extend(compared);
    let (low_values, low, sb3_b_rest) = low_seed_values(&sides)?;
    values.extend(low_values);

    // The chapter's config A evaluation against the seeds.
    let (_, ours_a, sb3_a) = &sides[0];
    let ch_a = s.number("configs.A.chapter_eval_reward")?;
    let above = |rows: &[(String, f64)]| rows.iter().filter(|r| r.1 > ch_a).count();
    let (ours_above, sb3_above) = (above(&ours_a.evals), above(&sb3_a.evals));
    values.extend([
        seed_count(
            "ours.A.above_chapter",
            ours_above,
            ours_a.evals.len(),
            "seeds",
        ),
        seed_count("sb3.A.above_chapter", sb3_above, sb3_a.evals.len(), "seeds"),
    ]);
    let (speed_values, sb3_speed) = sb3_speed_values(a, b, &sb3_eval)?;
    values.extend(speed_values);

    // The chapter's B evaluation is one run: it is judged against where one run of ours falls,
    // not against our mean's interval.
    let b_pred = one_run_interval(&sides[1].1.eval_rewards());
    let one_run =
        "95% Student-t prediction interval for one run from our seeds, mean ± t·s·√(1 + 1/n)";
    values.extend([
        Value::number("ours.B.eval_one_run_low", b_pred.0, "return", one_run, 1),
        Value::number("ours.B.eval_one_run_high", b_pred.1, "return", one_run, 1),
    ]);
    let (rliable, profile) = rliable_values(&sides)?;
    values.extend(rliable);
    let (trivial, extra) = trivial_and_chapter_range(s, &sides)?;
    values.extend(trivial);
    let facts = Facts {
        a,
        b,
        sides: &sides,
        rollout_gap,
        diffs,
        low,
        sb3_b_rest,
        b_pred,
        ch_a,
        ch_b: s.number("configs.B.chapter_eval_reward")?,
        ours_above,
        sb3_above,
        sb3_speed,
    };
    let claims = claims(&values, &facts, extra)?;
    Ok(crate::results::Derived {
        values,
        claims,
        figures: vec![profile],
    })
}

/// The page's settings: the two configs as their runs recorded them, and what follows from
/// them (rollouts, minibatch steps, evaluation episodes per env).
fn setting_values(
    s: &crate::results::Section,
    recorded: &super::run_config::RunConfig<'_>,
    a: &Recorded,
    b: &Recorded,
) -> Result<Vec<Value>> {
    let setting = |name: &str, x: f64, digits: u8| Value::number(name, x, "", "setting", digits);
    let ppo = a.json.at("ppo")?;
    let mut values = vec![
        Value::count(
            "config.seeds",
            recorded.number("seeds")? as u64,
            "seeds",
            "setting",
        ),
        ppo.setting("config.n_envs", "n_envs")?,
        ppo.setting("config.gamma", "gamma")?,
        ppo.setting("config.gae_lambda", "gae_lambda")?,
        ppo.setting("config.clip_range", "clip_range")?,
        ppo.setting("config.ent_coef", "ent_coef")?,
        ppo.setting("config.vf_coef", "vf_coef")?,
        ppo.setting("config.max_grad_norm", "max_grad_norm")?,
        ppo.setting("config.log_std_init", "log_std_init")?,
        ppo.setting("config.hidden", "hidden.0")?,
        Value::number(
            "init.sigma",
            ppo.number("log_std_init")?.exp(),
            "",
            "initial standard deviation, exp(log_std_init)",
            0,
        ),
        Value::number(
            "init.policy_head_gain",
            0.01,
            "",
            "SB3 2.9.2 ActorCriticPolicy",
            2,
        ),
        Value::number(
            "init.value_head_gain",
            1.0,
            "",
            "SB3 2.9.2 ActorCriticPolicy",
            0,
        ),
        Value::count(
            "sb3.ep_info_window",
            crate::deep::ppo::EP_INFO_WINDOW as u64,
            "episodes",
            "SB3 2.9.2 ep_info_buffer (stats_window_size)",
        ),
        setting("config.rollout_size", a.rollout_size() as f64, 0),
    ];
    for rc in [a, b] {
        let p = |field: &str| format!("config.{}.{field}", rc.name);
        values.extend([
            rc.json.setting(&p("n_steps"), "ppo.n_steps")?,
            rc.json.setting(&p("batch_size"), "ppo.batch_size")?,
            rc.json.setting(&p("n_epochs"), "ppo.n_epochs")?,
            rc.json.setting(&p("learning_rate"), "ppo.learning_rate")?,
            rc.json.setting(&p("total_timesteps"), "total_timesteps")?,
            Value::number(
                &p("rollouts"),
                rc.total_timesteps.div_ceil(rc.rollout_size() as u64) as f64,
                "rollouts",
                "whole rollouts to reach total_timesteps",
                0,
            ),
            Value::number(
                &p("minibatch_steps"),
                (rc.rollout_size() / rc.batch_size * rc.n_epochs) as f64,
                "steps",
                "minibatch gradient steps per rollout: rollout_size / batch_size × n_epochs",
                0,
            ),
            Value::number(
                &format!("chapter.{}.eval", rc.name),
                s.number(&format!("configs.{}.chapter_eval_reward", rc.name))?,
                "return",
                "the chapter's printed evaluation (one unseeded run)",
                2,
            ),
            Value::number(
                &format!("chapter.{}.final", rc.name),
                s.number(&format!(
                    "configs.{}.chapter_final_ep_rew_mean_approx",
                    rc.name
                ))?,
                "return",
                "the chapter's last logged ep_rew_mean, read from its log",
                0,
            ),
        ]);
        let protocol = match rc.eval {
            EvalProtocol::Rounds { rounds } => ("eval_rounds", rounds),
            EvalProtocol::EvaluatePolicy { episodes } => ("eval_episodes", episodes),
        };
        values.push(setting(&p(protocol.0), protocol.1 as f64, 0));
    }
    if let EvalProtocol::EvaluatePolicy { episodes } = b.eval {
        // SB3's evaluate_policy gives env i (n + i) // n_envs of the n episodes.
        for i in 0..b.n_envs {
            values.push(Value::count(
                &format!("eval.B.env{i}_episodes"),
                ((episodes + i) / b.n_envs) as u64,
                "episodes",
                "SB3 2.9.2 evaluate_policy: (n_eval_episodes + i) // n_envs on env i",
            ));
        }
    }
    Ok(values)
}

/// Pendulum-v1's dimensions and bounds, and the arithmetic per sample of config A's networks.
fn env_values(a: &Recorded) -> Vec<Value> {
    use crate::env::{Env, Space, pendulum};
    let mut values = Vec::new();
    let env = Pendulum::new();
    let dim = |space: Space| match space {
        Space::Box { low, .. } => low.len() as f64,
        _ => f64::NAN,
    };
    let gym = "Pendulum-v1 (Gymnasium 1.2.3)";
    let max_torque = f64::from(pendulum::MAX_TORQUE);
    values.extend([
        Value::number("env.obs_dim", dim(env.observation_space()), "", gym, 0),
        Value::number("env.act_dim", dim(env.action_space()), "", gym, 0),
        Value::number(
            "env.time_limit",
            f64::from(pendulum::MAX_EPISODE_STEPS),
            "steps",
            gym,
            0,
        ),
        Value::number("env.max_torque", max_torque, "N·m", gym, 0),
        Value::number(
            "env.min_reward",
            -(std::f64::consts::PI.powi(2)
                + 0.1 * pendulum::MAX_SPEED.powi(2)
                + 0.001 * max_torque.powi(2)),
            "reward",
            "Pendulum-v1 (Gymnasium 1.2.3): −(π² + 0.1·8² + 0.001·2²), the worst state and torque",
            1,
        ),
        Value::number("env.max_reward", 0.0, "reward", gym, 0),
        Value::number(
            "rollout.episodes_per_env",
            a.n_steps as f64 / f64::from(pendulum::MAX_EPISODE_STEPS),
            "episodes",
            "n_steps / time limit",
            2,
        ),
    ]);
    // Multiply-adds per sample through both networks: the forward product of every layer,
    // then the input-gradient and weight-gradient products of the backward pass.
    let mut widths = vec![dim(env.observation_space()) as usize];
    widths.extend(&a.hidden);
    let forward = |out: usize| {
        let mut w = widths.clone();
        w.push(out);
        w.windows(2).map(|p| p[0] * p[1]).sum::<usize>()
    };
    values.push(Value::number(
        "arith.multiply_adds_per_sample",
        (3 * (forward(dim(env.action_space()) as usize) + forward(1))) as f64,
        "multiply-adds",
        "forward, input-gradient and weight-gradient products of the policy and value networks",
        0,
    ));

    values
}

/// Ours against SB3 per config: means, spreads and Welch differences of the final training
/// reward and the evaluation, with the comparison's settings; and the four Welch p-values
/// (A final, A eval, B final, B eval).
fn comparison_values(sides: &Sides) -> Result<(Vec<Value>, Vec<f64>)> {
    let mut values = Vec::new();
    let mut diffs = Vec::new();
    for (name, ours, sb3) in sides {
        let (of, sf) = (ours.final_rewards(), sb3.final_rewards());
        let (oe, se) = (ours.eval_rewards(), sb3.eval_rewards());
        let minmax = |xs: &[f64]| {
            (
                xs.iter().copied().fold(f64::INFINITY, f64::min),
                xs.iter().copied().fold(f64::NEG_INFINITY, f64::max),
            )
        };
        for (who, f, e) in [("ours", &of, &oe), ("sb3", &sf, &se)] {
            let (lo, hi) = minmax(e);
            let per_seed = "one seed's evaluation: the lowest/highest over seeds";
            values.extend([
                seed_mean(&format!("{who}.{name}.final"), f, "return", 1),
                seed_mean(&format!("{who}.{name}.eval"), e, "return", 1),
                Value::number(&format!("{who}.{name}.eval_min"), lo, "return", per_seed, 0),
                Value::number(&format!("{who}.{name}.eval_max"), hi, "return", per_seed, 0),
                Value::number(
                    &format!("{who}.{name}.final_sd"),
                    stats::std_dev(f),
                    "return",
                    "standard deviation over seeds of the final ep_rew_mean",
                    0,
                ),
            ]);
        }
        for (what, x, y) in [("final", &of, &sf), ("eval", &oe, &se)] {
            let (ci, p) = welch_difference(x, y, 0.95)?;
            let (ci90, _) = welch_difference(x, y, 0.90)?;
            values.push(Value {
                n: None,
                interval: Some(crate::report::values::Bounds {
                    low: ci90.low,
                    high: ci90.high,
                    level: 0.90,
                }),
                ..Value::number(
                    &format!("diff.{name}.{what}90"),
                    ci90.mean,
                    "return",
                    "difference of means over seeds (ours − SB3), Welch 90% interval (the one two one-sided tests at 5% use)",
                    1,
                )
            });
            values.push(Value {
                n: None,
                ..Value::interval(
                    &format!("diff.{name}.{what}"),
                    &ci,
                    0,
                    "return",
                    "difference of means over seeds (ours − SB3), Welch 95% interval",
                    1,
                )
            });
            values.push(Value::number(
                &format!("diff.{name}.{what}_p"),
                p,
                "",
                "Welch's t-test, two-sided",
                2,
            ));
            diffs.push(p);
        }
    }
    let holm = stats::onesided::holm(&diffs);
    values.push(Value::number(
        "diff.holm_smallest_p",
        holm.iter().copied().fold(f64::INFINITY, f64::min),
        "",
        "the smallest of the four Welch p-values after Holm's adjustment for four tests",
        2,
    ));
    values.push(Value::number(
        "compare.train_margin",
        train_margin(),
        "return",
        "equivalence margin: rl-baselines3-zoo's published std_reward of PPO on Pendulum-v1 over the square root of the ep_rew_mean window",
        1,
    ));
    values.push(Value::number(
        "compare.tost_level_pct",
        100.0 * (1.0 - 2.0 * ALPHA),
        "%",
        "level of the interval whose inclusion in the margin two one-sided tests at alpha decide",
        0,
    ));
    values.push(Value::number(
        "zoo.ppo_pendulum_std",
        ZOO_PPO_PENDULUM_STD,
        "return",
        "rl-baselines3-zoo benchmark.md: std_reward of its PPO agent on Pendulum-v1 over 750 episodes",
        1,
    ));
    values.push(Value::number(
        "compare.alpha",
        ALPHA,
        "",
        "significance level of every claim",
        2,
    ));
    values.push(Value::count(
        "compare.permutations",
        PERMUTATIONS as u64,
        "relabellings",
        "setting of the comparison table (examples/ppo_vs_sb3.rs)",
    ));

    Ok((values, diffs))
}

/// Config B's SB3 seeds that end below our lowest final ep_rew_mean: their values, how many
/// there are, and the final ep_rew_mean of SB3's other seeds.
fn low_seed_values(sides: &Sides) -> Result<(Vec<Value>, usize, Vec<f64>)> {
    let mut values = Vec::new();
    // Config B's two SB3 seeds below our lowest final ep_rew_mean.
    let (_, ours_b, sb3_b) = &sides[1];
    let ours_b_low = ours_b
        .final_rewards()
        .into_iter()
        .fold(f64::INFINITY, f64::min);
    let mut low: Vec<&(String, f64, f64)> =
        sb3_b.finals.iter().filter(|r| r.2 < ours_b_low).collect();
    low.sort_by(|x, y| x.2.total_cmp(&y.2));
    // The page names two such seeds; with fewer (another run, smoke scale) their values are
    // NaN and the count claim below fails instead of the derivation.
    for i in 0..low.len().max(2) {
        let (seed, final_rew, eval) = match low.get(i) {
            Some(r) => (
                r.0.parse::<f64>()
                    .map_err(|e| Error::format("ppo_sb3_progress.csv seed", e))?,
                r.2,
                sb3_b
                    .evals
                    .iter()
                    .find(|e| e.0 == r.0)
                    .map_or(f64::NAN, |e| e.1),
            ),
            None => (f64::NAN, f64::NAN, f64::NAN),
        };
        values.extend([
            Value::number(&format!("sb3.B.low{i}.seed"), seed, "", "seed label", 0),
            Value::number(
                &format!("sb3.B.low{i}.final"),
                final_rew,
                "return",
                "one SB3 seed's final ep_rew_mean",
                0,
            ),
            Value::number(
                &format!("sb3.B.low{i}.eval"),
                eval,
                "return",
                "one SB3 seed's evaluation",
                0,
            ),
        ]);
    }
    values.push(seed_count(
        "sb3.B.below_ours",
        low.len(),
        sb3_b.finals.len(),
        "seeds",
    ));
    let sb3_b_rest: Vec<f64> = sb3_b
        .finals
        .iter()
        .filter(|r| r.2 >= ours_b_low)
        .map(|r| r.2)
        .collect();
    values.push(Value::number(
        "sb3.B.final_sd_rest",
        stats::std_dev(&sb3_b_rest),
        "return",
        "standard deviation over SB3's other seeds of the final ep_rew_mean",
        0,
    ));
    values.push(Value::number(
        "ours.B.final_min",
        ours_b_low,
        "return",
        "the lowest final ep_rew_mean over our seeds",
        0,
    ));

    Ok((values, low.len(), sb3_b_rest))
}

/// SB3's speed per CPU-second from its recorded CPU times, per config, with the speed the
/// update arithmetic alone would give config B; and the per-run speeds (A, B).
fn sb3_speed_values(
    a: &Recorded,
    b: &Recorded,
    sb3_eval: &crate::results::CsvTable,
) -> Result<(Vec<Value>, Vec<Vec<f64>>)> {
    // SB3's recorded CPU time (empty for the first runs, made before it was recorded).
    let mut values = Vec::new();
    let mut sb3_speed = Vec::new();
    for rc in [a, b] {
        let t = sb3_eval.filter("config", rc.name)?;
        let (cpu, steps) = (t.strs("cpu_seconds")?, t.f64s("timesteps")?);
        let mut secs = Vec::new();
        let mut per_s = Vec::new();
        for (c, n) in cpu.iter().zip(&steps) {
            if c.is_empty() {
                continue;
            }
            let x: f64 = c
                .parse()
                .map_err(|e| Error::format("ppo_sb3_eval.csv cpu_seconds", e))?;
            secs.push(x);
            per_s.push(n / x);
        }
        let lo = secs.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = secs.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let p = |f: &str| format!("sb3.{}.{f}", rc.name);
        let m = "one SB3 run's CPU time inside learn(): the lowest/highest over the recorded runs";
        values.extend([
            seed_count(&p("cpu_runs"), secs.len(), t.rows.len(), "runs"),
            Value::number(&p("cpu_s_min"), lo, "s", m, 0),
            Value::number(&p("cpu_s_max"), hi, "s", m, 0),
            Value::number(&p("cpu_min_min"), lo / 60.0, "min", m, 1),
            Value::number(&p("cpu_min_max"), hi / 60.0, "min", m, 1),
            seed_mean(&p("steps_per_cpu_s"), &per_s, "steps/CPU-s", 0),
        ]);
        sb3_speed.push(per_s);
    }
    // B repeats A's update arithmetic `epochs_ratio` times per rollout: if that arithmetic alone
    // set the pace, B's speed would be A's divided by it; with the same speed as A's, per
    // minibatch overhead would. The midpoint of the two is the bound the claim tests.
    let epochs_ratio = b.n_epochs as f64 / a.n_epochs as f64;
    let speed_arith = stats::mean(&sb3_speed[0]) / epochs_ratio;
    let speed_mid = (stats::mean(&sb3_speed[0]) + speed_arith) / 2.0;
    values.extend([
        Value::number(
            "config.epochs_ratio",
            epochs_ratio,
            "",
            "config B's epochs per rollout over config A's: passes over each rollout's samples",
            0,
        ),
        Value::number(
            "sb3.speed_arith",
            speed_arith,
            "steps/CPU-s",
            "SB3's mean speed in config A divided by config.epochs_ratio: B's speed if the updates' arithmetic alone set the pace",
            0,
        ),
        Value::number(
            "sb3.speed_midpoint",
            speed_mid,
            "steps/CPU-s",
            "midway between SB3's mean speed in config A and sb3.speed_arith",
            0,
        ),
    ]);

    Ok((values, sb3_speed))
}

/// A 95% Student-t prediction interval for one more run, mean ± t·s·√(1 + 1/n), from one
/// number per seed; NaN below two seeds (smoke scale), where the claim using it fails.
fn one_run_interval(xs: &[f64]) -> (f64, f64) {
    let n = xs.len() as f64;
    let half =
        stats::onesided::t_quantile(0.975, n - 1.0) * stats::std_dev(xs) * (1.0 + 1.0 / n).sqrt();
    let m = stats::mean(xs);
    if n < 2.0 {
        (f64::NAN, f64::NAN)
    } else {
        (m - half, m + half)
    }
}

/// rliable's view of the deterministic evaluation, ours against SB3's runs per config, what
/// the (unpaired) comparisons can detect, and the performance profile.
fn rliable_values(sides: &Sides) -> Result<(Vec<Value>, crate::report::Figure)> {
    let mut values = Vec::new();
    // rliable's view of the deterministic evaluation, ours against SB3's runs per config, and
    // what the (unpaired) comparisons can detect.
    let evals: Vec<(String, Vec<f64>)> = sides
        .iter()
        .flat_map(|(name, ours, sb3)| {
            [
                (format!("ours.{name}"), ours.eval_rewards()),
                (format!("sb3.{name}"), sb3.eval_rewards()),
            ]
        })
        .collect();
    let scores: Vec<super::common::Scores> = evals
        .iter()
        .map(|(k, xs)| super::common::Scores {
            key: k,
            per_seed: xs,
        })
        .collect();
    values.extend(super::common::rliable_values(
        &scores,
        &[("ours.A", "sb3.A"), ("ours.B", "sb3.B")],
        "reward",
        1,
    ));
    values.extend(super::common::power_settings());
    for (name, ours, sb3) in sides {
        values.extend(super::common::detectable_values_unpaired(
            &format!("ours_vs_sb3.{name}.eval"),
            &ours.eval_rewards(),
            &sb3.eval_rewards(),
            "reward",
            1,
        ));
    }
    let profile = super::common::profile_figure(
        "profile",
        "PPO on Pendulum-v1, ours and stable-baselines3: performance profile of the evaluation",
        "mean evaluation reward",
        &scores,
    )?;
    Ok((values, profile))
}

/// What the page's claims are decided on, gathered by [`derive`].
struct Facts<'a> {
    a: &'a Recorded<'a>,
    b: &'a Recorded<'a>,
    sides: &'a Sides<'a>,
    /// The largest distance of a run's steps from whole rollouts.
    rollout_gap: f64,
    /// The four Welch p-values (A final, A eval, B final, B eval).
    diffs: Vec<f64>,
    /// SB3's B seeds below our lowest final ep_rew_mean.
    low: usize,
    /// The final ep_rew_mean of SB3's other B seeds.
    sb3_b_rest: Vec<f64>,
    /// The prediction interval for one run of ours in B.
    b_pred: (f64, f64),
    /// The chapter's A evaluation.
    ch_a: f64,
    /// The chapter's B evaluation.
    ch_b: f64,
    /// Our seeds whose A evaluation is above the chapter's.
    ours_above: usize,
    /// SB3's seeds whose A evaluation is above the chapter's.
    sb3_above: usize,
    /// SB3's per-run speeds, A and B.
    sb3_speed: Vec<Vec<f64>>,
}

/// The checks of the page's sentences (the sentences are in book/src/13.8.2-ppo.md).
fn claims(values: &[Value], f: &Facts, extra: Vec<Extra>) -> Result<Vec<Claim>> {
    let (a, b) = (f.a, f.b);
    let (ours_a, sb3_a) = (&f.sides[0].1, &f.sides[0].2);
    let sb3_b = &f.sides[1].2;
    let epochs_ratio = b.n_epochs as f64 / a.n_epochs as f64;
    let mb = |rc: &Recorded| (rc.rollout_size() / rc.batch_size * rc.n_epochs) as f64;
    let cmp = |left, rel, right| Check::Compare { left, rel, right };
    // Exactly zero: the distance of a quantity from the value the sentence gives it.
    let zero = |value| Check::Exact {
        value,
        reference: 0.0,
        tol: 0.0,
    };
    let mut c = Claims::new(values);
    c.check("whole_rollouts", zero(f.rollout_gap));
    // Agreement within the margin, or not established: two one-sided tests decide which of the
    // page's two sentences is shown.
    c.either(
        "train_a_agrees",
        Check::Indistinguishable {
            a: ours_a.final_rewards(),
            b: sb3_a.final_rewards(),
            margin: train_margin(),
            basis: TRAIN_MARGIN_BASIS.to_string(),
        },
    );
    c.check("train_b_undecided", cmp(f.diffs[2], Rel::Greater, ALPHA));
    c.check(
        "b_low_seeds",
        Check::Count {
            k: f.low as u64,
            n: sb3_b.finals.len() as u64,
            at_least: 1,
            at_most: 1,
        },
    );
    c.check(
        "b_spread_from_low_seeds",
        cmp(
            stats::std_dev(&f.sb3_b_rest),
            Rel::Less,
            0.5 * stats::std_dev(&sb3_b.final_rewards()),
        ),
    );
    c.check("eval_a_undecided", cmp(f.diffs[1], Rel::AtLeast, ALPHA));
    c.check("eval_b_undecided", cmp(f.diffs[3], Rel::AtLeast, ALPHA));
    c.check(
        "chapter_b_inside",
        cmp(
            (f.ch_b - f.b_pred.0).min(f.b_pred.1 - f.ch_b),
            Rel::Greater,
            0.0,
        ),
    );
    c.check(
        "chapter_a_above_ours",
        Check::Below {
            a: ours_a.eval_rewards(),
            reference: f.ch_a,
        },
    );
    c.check(
        "chapter_a_above_sb3",
        Check::Below {
            a: sb3_a.eval_rewards(),
            reference: f.ch_a,
        },
    );
    // "Some, but fewer than half".
    c.check(
        "chapter_a_few_seeds",
        Check::Count {
            k: f.ours_above as u64,
            n: ours_a.evals.len() as u64,
            at_least: 1,
            at_most: (ours_a.evals.len() as u64).saturating_sub(1) / 2,
        },
    );
    c.check(
        "chapter_a_no_sb3_seed",
        Check::none(f.sb3_above, sb3_a.evals.len()),
    );
    let arith = f.sb3_speed[0]
        .iter()
        .map(|x| x * (1.0 + 1.0 / epochs_ratio) / 2.0)
        .collect();
    c.check(
        "sb3_b_speed_nearer_a",
        Check::Greater {
            a: f.sb3_speed[1].clone(),
            b: arith,
            shift: 0.0,
            paired: false,
        },
    );
    c.check("same_minibatch_steps", zero((mb(a) - mb(b)).abs()));
    for x in extra {
        if x.either {
            c.either(&x.id, x.check);
        } else {
            c.check(&x.id, x.check);
        }
    }
    c.finish()
}

/// The chapter's sentence after config B's log: "rewards improving from ~ -1500 to ~ -100".
pub const CHAPTER_RANGE: (f64, f64) = (-1500.0, -100.0);

/// A check [`claims`] adds to the page's family: its claim's id, and whether the page has a
/// sentence for either verdict.
struct Extra {
    id: String,
    check: Check,
    either: bool,
}

/// Per config: the trivial baselines under the config's own evaluation (baselines.csv), with
/// whether our trained policy beats the best of them; and the chapter's "from about −1500 to
/// about −100", its start against our first logged `ep_rew_mean` and its end against our last.
fn trivial_and_chapter_range(
    s: &crate::results::Section,
    sides: &Sides,
) -> Result<(Vec<Value>, Vec<Extra>)> {
    let said =
        "the chapter's sentence after config B's log: rewards improving \"from ~ -1500 to ~ -100\"";
    let mut values = vec![
        Value::number("chapter.start", CHAPTER_RANGE.0, "return", said, 0),
        Value::number("chapter.end", CHAPTER_RANGE.1, "return", said, 0),
    ];
    let mut extra = Vec::new();
    let (baselines, progress) = (s.table("baselines")?, s.table("progress")?);
    for (name, ours, _) in sides {
        let lower = name.to_lowercase();
        let seeds: Vec<&str> = ours.evals.iter().map(|r| r.0.as_str()).collect();
        let trivial = super::baselines::Baselines::read(
            &baselines.filter("config", name)?,
            "mean_reward",
            &seeds,
        )?;
        values.extend(trivial.values(&format!("{name}.eval"), "return", 1));
        extra.push(Extra {
            id: format!("ours_{lower}_vs_baseline"),
            check: super::baselines::beats(&ours.eval_rewards(), &trivial),
            either: true,
        });
        let firsts: Vec<f64> = progress
            .filter("config", name)?
            .f64s_by("seed", "ep_rew_mean")?
            .iter()
            .map(|curve| curve[0])
            .collect();
        values.push(seed_mean(
            &format!("ours.{name}.first"),
            &firsts,
            "return",
            0,
        ));
        extra.push(Extra {
            id: format!("chapter_start_{lower}"),
            check: Check::Above {
                a: firsts,
                reference: CHAPTER_RANGE.0,
            },
            either: false,
        });
        extra.push(Extra {
            id: format!("chapter_end_{lower}"),
            check: Check::Below {
                a: ours.final_rewards(),
                reference: CHAPTER_RANGE.1,
            },
            either: false,
        });
    }
    Ok((values, extra))
}

/// The trivial baselines under each config's own evaluation (`baselines.csv`, columns as
/// `eval.csv` with the policy added): the uniformly random policy and zero torque, on the
/// config's `n_envs` evaluation envs reset from every seed's `eval-env{i}` streams, as
/// [`run_one`] evaluates a trained policy.
pub fn baselines(cfg: &Config, seeds: &[u64]) -> Result<Table> {
    use crate::deep::baselines::{Actor, policies};
    use crate::deep::ppo::evaluate_with;
    let mut t = Table::new(
        "baselines",
        &["config", "policy", "seed", "mean_reward", "std_reward"],
    );
    let space = crate::env::Env::action_space(&Pendulum::new());
    for rc in &cfg.configs {
        for p in policies::<f32>(&space)? {
            for &seed in seeds {
                let mut envs: Vec<Pendulum> = (0..rc.ppo.n_envs).map(|_| Pendulum::new()).collect();
                let mut rngs: Vec<_> = (0..rc.ppo.n_envs)
                    .map(|i| rng::stream(seed, &format!("eval-env{i}")))
                    .collect();
                let mut actor = Actor::new(p.policy, space.clone(), seed);
                let (mean, std) = evaluate_with(
                    |_: &[f32]| -> Result<f32> { actor.act() },
                    &mut envs,
                    &mut rngs,
                    rc.eval,
                    1_000_000,
                )?;
                t.push(vec![
                    Cell::Str(rc.name.to_string()),
                    Cell::Str(p.name.clone()),
                    Cell::from(seed),
                    mean.into(),
                    std.into(),
                ]);
            }
        }
    }
    Ok(t)
}

#[cfg(test)]
mod tests {
    use super::*;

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

    #[test]
    fn final_rows_take_each_seeds_last_rollout_and_welch_interval_covers_the_difference() {
        let cell = |x: &str| x.to_string();
        let t = crate::results::CsvTable::new(
            "progress",
            ["config", "seed", "timesteps", "ep_rew_mean"]
                .map(cell)
                .to_vec(),
            vec![
                ["A", "1", "16", "-5"].map(cell).to_vec(),
                ["A", "1", "8", "-9"].map(cell).to_vec(),
                ["B", "1", "32", "-1"].map(cell).to_vec(),
                ["A", "0", "8", "-7"].map(cell).to_vec(),
            ],
        );
        let rows = final_rows(&t, "A").unwrap();
        assert_eq!(
            rows,
            vec![("1".to_string(), 16.0, -5.0), ("0".to_string(), 8.0, -7.0)]
        );
        let (a, b) = ([1.0, 2.0, 3.0, 4.0], [0.0, 1.0, 1.5, 2.5]);
        let (ci95, p) = welch_difference(&a, &b, 0.95).unwrap();
        let (ci90, _) = welch_difference(&a, &b, 0.90).unwrap();
        assert!((ci95.mean - 1.25).abs() < 1e-12);
        assert!(ci95.low < ci90.low && ci90.high < ci95.high);
        assert!(p > 0.0 && p < 1.0);
    }
}
