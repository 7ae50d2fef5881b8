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
//! Every run logs `ep_rew_mean` after each rollout, as SB3's logger does (`progress.csv`); its
//! evaluation is its row of the per-seed table `eval.csv`. The page's comparison tables
//! ([`super::ppo_sb3_page`]) set our `eval.csv` beside SB3's own runs
//! (`tools/peers/ppo_sb3.py`): Welch's t-test, a permutation test and a Welch interval of the
//! difference of means. They are kept out of the run so that the reproduction does not depend
//! on how many peer seeds happen to exist.

use super::Scale;
use super::baselines::Baselines;
use super::common::{seed_count, seed_mean};
use super::ppo_sb3_page::{SB3_EVAL_FILE, SB3_PROGRESS_FILE, Sb3Eval, Sb3Progress};
use crate::deep::ppo::{EvalProtocol, Ppo, PpoConfig, evaluate};
use crate::env::Pendulum;
use crate::pages::methods::{self, MethodRow};
use crate::pages::threshold;
use crate::report::claims::{ALPHA, Check, Claim, Claims, Rel};
use crate::report::plot::{self, Series};
use crate::report::values::Value;
use crate::report::{Report, Table};
use crate::results::CsvTable;
use crate::rng;
use crate::section::fold::ByVariant;
use crate::section::peer::{Ends, difference_values, ends, min_max, one_run_interval};
use crate::section::spooled::Spooled;
use crate::section::{Data, Experiment, Reduction, Seeded, Start, tables};
use crate::stats;
use crate::{Error, Result};

/// The chapter's configurations, written in the `config` column by their serde names.
///
/// A variant's settings are its [`RunConfig`] in the section's [`Config`], so a variant with
/// settings of its own (published tuned ones, say) is one more name here and one more entry
/// there.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum Variant {
    /// Config A: SB3's defaults with 300,000 steps, the chapter's evaluation loop.
    A,
    /// Config B: batch 128, 20 epochs, lr 1e-3, 500,000 steps, `evaluate_policy`.
    B,
}

impl Variant {
    /// The name the tables write ("A", "B"), as the peer's files write it too.
    pub fn name(self) -> &'static str {
        match self {
            Variant::A => "A",
            Variant::B => "B",
        }
    }
}

/// One of the chapter's two configurations.
///
/// Serialized as an entry of the summary's `config.configs`.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct RunConfig {
    /// Which configuration.
    pub name: Variant,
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

impl RunConfig {
    /// The steps a run takes: whole rollouts up to the first that reaches `total_timesteps`.
    pub fn whole_rollouts(&self) -> u64 {
        let size = self.ppo.rollout_size() as u64;
        self.total_timesteps.div_ceil(size) * size
    }
}

/// The settings of 13.8.2 (PPO).
///
/// Serialized as the summary's `config`.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Config {
    /// Seeds per config (unless the caller asks for another number).
    pub seeds: usize,
    /// The configurations, in the order the tables list them: A and B.
    pub configs: Vec<RunConfig>,
    /// Episodes of the second evaluation every trained policy gets, 13.8.2-reinforce's
    /// protocol ([`super::s13_08_2_reinforce::evaluate`]: one env reset from the seed's
    /// `eval-env` stream), so that its page can set PPO beside REINFORCE on the same start
    /// states; that section's `eval_episodes`.
    pub reinforce_eval_episodes: usize,
}

impl Config {
    /// The settings of `variant`.
    pub fn get(&self, variant: Variant) -> Result<&RunConfig> {
        self.configs
            .iter()
            .find(|c| c.name == variant)
            .ok_or_else(|| Error::format("13.8.2-ppo config", format!("no config {variant:?}")))
    }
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
            name: Variant::A,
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
            name: Variant::B,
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
                reinforce_eval_episodes: 10,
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
                    reinforce_eval_episodes: 1,
                }
            }
        }
    }
}

/// One training run and its evaluation.
#[derive(Debug, Clone, PartialEq)]
pub struct Run {
    /// The trained policy (for evaluations beyond the chapter's).
    pub net: crate::deep::ppo::ActorCritic,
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
    let (mut eval_envs, mut eval_rngs) = eval_envs(rc, seed);
    let (mean_reward, std_reward) =
        evaluate(&ppo.net, &mut eval_envs, &mut eval_rngs, rc.eval, 1_000_000)?;
    Ok(Run {
        net: ppo.net,
        progress,
        mean_reward,
        std_reward,
    })
}

/// Config `rc`'s evaluation envs with their reset streams for run seed `seed`: what a trained
/// policy and the trivial baselines are evaluated on.
fn eval_envs(rc: &RunConfig, seed: u64) -> (Vec<Pendulum>, Vec<rng::Rng>) {
    let envs = (0..rc.ppo.n_envs).map(|_| Pendulum::new()).collect();
    let rngs = (0..rc.ppo.n_envs)
        .map(|i| rng::stream(seed, &format!("eval-env{i}")))
        .collect();
    (envs, rngs)
}

/// One run's evaluation: its row of the per-seed table `eval.csv` after `config` and `seed`.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Record {
    /// Evaluation mean reward under the config's protocol.
    pub mean_reward: f64,
    /// Evaluation std of the protocol's values (population std, as NumPy's default).
    pub std_reward: f64,
}

/// One logged rollout of one run: a row of `progress.csv`.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Logged {
    /// The run's config.
    pub config: Variant,
    /// The run seed.
    pub seed: u64,
    /// Steps taken so far, over all envs.
    pub timesteps: u64,
    /// The mean return of the last [`crate::deep::ppo::EP_INFO_WINDOW`] training episodes.
    pub ep_rew_mean: f64,
}

/// One trivial policy's evaluation under one config's protocol: a row of `baselines.csv`.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Baseline {
    /// The config whose evaluation it ran.
    pub config: Variant,
    /// The trivial policy ([`crate::deep::baselines::policies`]).
    pub policy: String,
    /// The run seed whose evaluation streams it used.
    pub seed: u64,
    /// Evaluation mean reward.
    pub mean_reward: f64,
    /// Evaluation std of the protocol's values.
    pub std_reward: f64,
}

/// One run's curves: what the reduction folds beside its `eval.csv` row.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Curves {
    /// (timesteps, ep_rew_mean) after every rollout.
    pub progress: Vec<(u64, f64)>,
    /// The trained policy's mean return under 13.8.2-reinforce's evaluation.
    pub reinforce_eval: f64,
}

/// One policy's evaluation under 13.8.2-reinforce's protocol on one seed: a row of
/// `reinforce_protocol.csv` (a trained config's, or a trivial policy's on the same start
/// states).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ReinforceProtocol {
    /// `A`, `B`, or a trivial policy ([`crate::deep::baselines::policies`]).
    pub policy: String,
    /// The run seed whose `eval-env` stream reset the env.
    pub seed: u64,
    /// Mean return per 200-step episode.
    pub eval_return: f64,
}

/// 13.8.2 (PPO) as an experiment of the section contract.
pub struct PpoPendulum;

impl Experiment for PpoPendulum {
    const ID: &'static str = "13.8.2-ppo";
    const TITLE: &'static str =
        "PPO with stable-baselines3's semantics on Pendulum-v1, configs A and B";
    type Config = Config;
    type Variant = Variant;
    type Record = Record;
    /// Every rollout's log, and the evaluation under 13.8.2-reinforce's protocol.
    type Curves = Curves;
    type Exact = ();
    type Reduction = Fold;
    const PER_SEED_TABLE: &'static str = "eval";
    const VARIANT_COLUMN: &'static str = "config";

    fn config(scale: Scale) -> Config {
        Config::for_scale(scale)
    }
    fn variants(config: &Config) -> Vec<Variant> {
        config.configs.iter().map(|c| c.name).collect()
    }
    fn validate(config: &Config) -> Result<()> {
        config.configs.iter().try_for_each(|c| c.ppo.validate())
    }
    fn run_seed(config: &Config, variant: Variant, seed: u64) -> Result<(Record, Self::Curves)> {
        let r = run_one(config.get(variant)?, seed, |_, _| {})?;
        let record = Record {
            mean_reward: r.mean_reward,
            std_reward: r.std_reward,
        };
        // The clipped mean action, as the chapter's evaluation takes it.
        let mut tape = crate::nn::Tape::new();
        let act = |obs: &[f32; 3]| Ok(r.net.mean_action(obs, &mut tape)[0].clamp(-2.0, 2.0));
        let reinforce_eval =
            super::s13_08_2_reinforce::evaluate(config.reinforce_eval_episodes, seed, act)?;
        let curves = Curves {
            progress: r.progress,
            reinforce_eval,
        };
        Ok((record, curves))
    }
    fn derive(data: &Data<'_, Self>) -> Result<crate::results::Derived> {
        derive(data)
    }
}

impl Start<Config> for Fold {
    fn start(_: &Config) -> Fold {
        Fold {
            progress: Spooled::new("progress"),
            bands: ByVariant::default(),
            seeds: Vec::new(),
            first: None,
            reinforce_protocol: Vec::new(),
        }
    }
}

/// The fold of the runs: every logged rollout into `progress.csv` (spooled, one row per
/// rollout of every run), each config's curves into their bands beside its first seed's curve
/// (the x positions), and the first config's seeds, on which the trivial baselines run.
pub struct Fold {
    progress: Spooled,
    bands: ByVariant<Variant, Vec<(u64, f64)>, stats::CurveBands>,
    seeds: Vec<u64>,
    first: Option<Variant>,
    /// Every run's evaluation under 13.8.2-reinforce's protocol, in run order.
    reinforce_protocol: Vec<ReinforceProtocol>,
}

impl Reduction<PpoPendulum> for Fold {
    fn add(&mut self, run: &Seeded<PpoPendulum>, curves: Curves) -> Result<()> {
        self.reinforce_protocol.push(ReinforceProtocol {
            policy: run.variant.name().to_string(),
            seed: run.seed,
            eval_return: curves.reinforce_eval,
        });
        let curve = curves.progress;
        for &(timesteps, ep_rew_mean) in &curve {
            let logged = Logged {
                config: run.variant,
                seed: run.seed,
                timesteps,
                ep_rew_mean,
            };
            self.progress.push(&logged)?;
        }
        if *self.first.get_or_insert(run.variant) == run.variant {
            self.seeds.push(run.seed);
        }
        let push = |b: &mut stats::CurveBands, c: &Vec<(u64, f64)>| {
            b.push(&c.iter().map(|p| p.1).collect::<Vec<_>>())
        };
        self.bands
            .add(run.variant, curve, stats::CurveBands::new, push)
    }

    fn finish(self, config: &Config, report: &mut Report) -> Result<()> {
        report.table(self.progress.finish()?);
        let mut series = Vec::new();
        for k in self.bands.finish() {
            let xs: Vec<f64> = k.first.iter().map(|p| p.0 as f64).collect();
            let name = format!("rlbook, config {}", k.variant.name());
            series.push(banded(&name, &xs, &k.fold.finish()?));
        }
        // The page is about matching stable-baselines3: its committed curves go on the same axes.
        series.extend(sb3_series(&config.configs)?);
        report.table(baselines(config, &self.seeds)?);
        report.table(reinforce_protocol(
            config,
            &self.seeds,
            self.reinforce_protocol,
        )?);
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
        Ok(())
    }
}

/// A curve through `bands` (a mean with its 95% band) at `xs`, as far as both go.
fn banded(name: &str, xs: &[f64], bands: &[stats::Interval]) -> Series {
    let n = xs.len().min(bands.len());
    super::common::bands_series(name, &bands[..n], |t| xs[t])
}

/// The trivial baselines under each config's own evaluation (`baselines.csv`, columns as
/// `eval.csv` with the policy added): the uniformly random policy and zero torque, on the
/// config's `n_envs` evaluation envs reset from every seed's `eval-env{i}` streams, as
/// [`run_one`] evaluates a trained policy.
pub fn baselines(cfg: &Config, seeds: &[u64]) -> Result<Table> {
    use crate::deep::baselines::{Actor, policies};
    use crate::deep::ppo::evaluate_with;
    let space = crate::env::Env::action_space(&Pendulum::new());
    let mut rows = Vec::new();
    for rc in &cfg.configs {
        for p in policies::<f32>(&space)? {
            for &seed in seeds {
                let (mut envs, mut rngs) = eval_envs(rc, seed);
                let mut actor = Actor::new(p.policy, space.clone(), seed);
                let act = |_: &[f32]| -> Result<f32> { actor.act() };
                let (mean_reward, std_reward) =
                    evaluate_with(act, &mut envs, &mut rngs, rc.eval, 1_000_000)?;
                rows.push(Baseline {
                    config: rc.name,
                    policy: p.name.clone(),
                    seed,
                    mean_reward,
                    std_reward,
                });
            }
        }
    }
    tables::write("baselines", &rows)
}

/// `reinforce_protocol.csv`: every run's evaluation under 13.8.2-reinforce's protocol, then
/// the trivial policies' on the first config's seeds under the same protocol (the loop
/// 13.8.2-reinforce's `baselines.csv` comes from, so on its seeds the same numbers).
fn reinforce_protocol(
    cfg: &Config,
    seeds: &[u64],
    mut rows: Vec<ReinforceProtocol>,
) -> Result<Table> {
    let episodes = cfg.reinforce_eval_episodes;
    let trivial = crate::deep::baselines::evaluate_all(Pendulum::new, seeds, "eval-env", episodes)?;
    rows.extend(trivial.iter().map(|e| ReinforceProtocol {
        policy: e.policy.clone(),
        seed: e.seed,
        eval_return: e.mean_return(),
    }));
    tables::write("reinforce_protocol", &rows)
}

/// stable-baselines3's committed `ep_rew_mean` curves of `configs`, mean over its seeds with
/// 95% bands (a config without SB3 runs has none).
fn sb3_series(configs: &[RunConfig]) -> Result<Vec<Series>> {
    let mut series = Vec::new();
    let sb3 = sb3_table("ppo_sb3_progress.csv")?;
    for rc in configs {
        let t = sb3.filter("config", rc.name.name())?;
        let curves = t.f64s_by("seed", "ep_rew_mean")?;
        let steps = t.f64s_by("seed", "timesteps")?;
        let (Some(xs), false) = (steps.first(), curves.is_empty()) else {
            continue;
        };
        let name = format!("stable-baselines3, config {}", rc.name.name());
        series.push(banded(&name, xs, &stats::curve_bands(&curves)));
    }
    Ok(series)
}

/// One side's per-seed numbers in one config, in seed order: each run's ends of training and
/// `(seed, evaluation)`.
struct Side {
    finals: Vec<Ends>,
    evals: Vec<(String, f64)>,
}

impl Side {
    /// Ours in `variant`: the typed rows of `progress.csv` and the per-seed records.
    fn ours(d: &Data<'_, PpoPendulum>, progress: &[Logged], variant: Variant) -> Side {
        let logged = progress.iter().filter(|r| r.config == variant);
        Side {
            finals: ends(logged.map(|r| (r.seed.to_string(), r.timesteps as f64, r.ep_rew_mean))),
            evals: (d.runs.iter().filter(|r| r.variant == variant))
                .map(|r| (r.seed.to_string(), r.record.mean_reward))
                .collect(),
        }
    }

    /// SB3's in config `config`: its committed progress and eval tables (peer files, read
    /// into their records).
    fn sb3(progress: &CsvTable, eval: &CsvTable, config: &str) -> Result<Side> {
        let logged: Vec<Sb3Progress> = tables::records(progress, SB3_PROGRESS_FILE)?;
        let rows = (logged.into_iter().filter(|r| r.config == config))
            .map(|r| (r.seed, r.timesteps, r.ep_rew_mean));
        let evals: Vec<Sb3Eval> = tables::records(eval, SB3_EVAL_FILE)?;
        Ok(Side {
            finals: ends(rows),
            evals: (evals.into_iter().filter(|r| r.config == config))
                .map(|r| (r.seed, r.mean_reward))
                .collect(),
        })
    }

    /// The final ep_rew_mean of every seed.
    fn final_rewards(&self) -> Vec<f64> {
        self.finals.iter().map(|r| r.last).collect()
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
fn derive(d: &Data<'_, PpoPendulum>) -> Result<crate::results::Derived> {
    let (a, b) = (d.config.get(Variant::A)?, d.config.get(Variant::B)?);
    let mut values = setting_values(&d.config, a, b);
    values.extend(env_values(a));
    let progress: Vec<Logged> = tables::read(d.section, "progress")?;
    let sb3_eval = sb3_table(SB3_EVAL_FILE)?;
    let sb3_progress = sb3_table(SB3_PROGRESS_FILE)?;
    let mut sides = Vec::new();
    // Whole rollouts: every run of ours ends at rollouts × rollout_size steps.
    let mut rollout_gap: f64 = 0.0;
    for rc in [a, b] {
        let name = rc.name.name();
        let ours = Side::ours(d, &progress, rc.name);
        let expected = rc.whole_rollouts() as f64;
        let first = ours.finals.first().map_or(0.0, |r| r.steps);
        values.push(Value::number(
            &format!("ours.{name}.timesteps"),
            first,
            "steps",
            "steps of the first seed's run (progress.csv)",
            0,
        ));
        for r in &ours.finals {
            rollout_gap = rollout_gap.max((r.steps - expected).abs());
        }
        rollout_gap = rollout_gap.max((first - expected).abs());
        sides.push((name, ours, Side::sb3(&sb3_progress, &sb3_eval, name)?));
    }
    let (compared, diffs) = comparison_values(&sides);
    values.extend(compared);
    let (low_values, low, sb3_b_rest) = low_seed_values(&sides)?;
    values.extend(low_values);

    // The chapter's config A evaluation against the seeds.
    let (_, ours_a, sb3_a) = &sides[0];
    let above = |rows: &[(String, f64)]| rows.iter().filter(|r| r.1 > a.chapter_eval).count();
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
    let baselines: Vec<Baseline> = tables::read(d.section, "baselines")?;
    let (trivial, mut extra) = trivial_and_chapter_range(&baselines, &sides)?;
    values.extend(trivial);
    let (protocol_values, protocol_extra) = reinforce_protocol_values(d)?;
    values.extend(protocol_values);
    extra.extend(protocol_extra);
    let facts = Facts {
        a,
        b,
        sides: &sides,
        rollout_gap,
        diffs,
        low,
        sb3_b_rest,
        b_pred,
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
fn setting_values(config: &Config, a: &RunConfig, b: &RunConfig) -> Vec<Value> {
    use crate::section::run_config::decimals;
    let setting = |name: &str, x: f64, digits: u8| Value::number(name, x, "", "setting", digits);
    // A recorded setting, shown with as many decimals as its shortest text has.
    let recorded = |name: &str, x: f64| setting(name, x, decimals(x));
    let ppo = &a.ppo;
    let sb3 = "SB3 2.9.2 ActorCriticPolicy";
    let mut values = vec![
        Value::count("config.seeds", config.seeds as u64, "seeds", "setting"),
        recorded("config.n_envs", ppo.n_envs as f64),
        recorded("config.gamma", ppo.gamma),
        recorded("config.gae_lambda", ppo.gae_lambda),
        recorded("config.clip_range", ppo.clip_range),
        recorded("config.ent_coef", ppo.ent_coef),
        recorded("config.vf_coef", ppo.vf_coef),
        recorded("config.max_grad_norm", ppo.max_grad_norm),
        recorded("config.log_std_init", ppo.log_std_init),
        recorded(
            "config.hidden",
            ppo.hidden.first().map_or(f64::NAN, |&w| w as f64),
        ),
        Value::number(
            "init.sigma",
            ppo.log_std_init.exp(),
            "",
            "initial standard deviation, exp(log_std_init)",
            0,
        ),
        recorded("config.adam_eps", ppo.adam_eps),
        Value::number(
            "torch.adam_eps",
            crate::nn::AdamConfig::adam(ppo.learning_rate).eps,
            "",
            "torch.optim.Adam's default eps (torch 2.15)",
            8,
        ),
        Value::number(
            "config.advantage_eps",
            crate::deep::ppo::ADVANTAGE_EPS,
            "",
            "SB3 2.9.2 PPO.train: (A − mean) / (std + eps) per minibatch",
            8,
        ),
        // The page writes the hidden layers' gain as the square root of this.
        Value::number(
            "init.hidden_gain_squared",
            crate::deep::ppo::HIDDEN_GAIN.powi(2),
            "",
            sb3,
            0,
        ),
        Value::number(
            "init.policy_head_gain",
            crate::deep::ppo::POLICY_HEAD_GAIN,
            "",
            sb3,
            2,
        ),
        Value::number(
            "init.value_head_gain",
            crate::deep::ppo::VALUE_HEAD_GAIN,
            "",
            sb3,
            0,
        ),
        Value::count(
            "sb3.ep_info_window",
            crate::deep::ppo::EP_INFO_WINDOW as u64,
            "episodes",
            "SB3 2.9.2 ep_info_buffer (stats_window_size)",
        ),
        setting("config.rollout_size", ppo.rollout_size() as f64, 0),
    ];
    for rc in [a, b] {
        let p = |field: &str| format!("config.{}.{field}", rc.name.name());
        let size = rc.ppo.rollout_size();
        values.extend([
            recorded(&p("n_steps"), rc.ppo.n_steps as f64),
            recorded(&p("batch_size"), rc.ppo.batch_size as f64),
            recorded(&p("n_epochs"), rc.ppo.n_epochs as f64),
            recorded(&p("learning_rate"), rc.ppo.learning_rate),
            recorded(&p("total_timesteps"), rc.total_timesteps as f64),
            Value::number(
                &p("rollouts"),
                rc.total_timesteps.div_ceil(size as u64) as f64,
                "rollouts",
                "whole rollouts to reach total_timesteps",
                0,
            ),
            Value::number(
                &p("minibatch_steps"),
                (size / rc.ppo.batch_size * rc.ppo.n_epochs) as f64,
                "steps",
                "minibatch gradient steps per rollout: rollout_size / batch_size × n_epochs",
                0,
            ),
            Value::number(
                &format!("chapter.{}.eval", rc.name.name()),
                rc.chapter_eval,
                "return",
                "the chapter's printed evaluation (one unseeded run)",
                2,
            ),
            Value::number(
                &format!("chapter.{}.final", rc.name.name()),
                rc.chapter_ep_rew_mean,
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
        for i in 0..b.ppo.n_envs {
            values.push(Value::count(
                &format!("eval.B.env{i}_episodes"),
                ((episodes + i) / b.ppo.n_envs) as u64,
                "episodes",
                "SB3 2.9.2 evaluate_policy: (n_eval_episodes + i) // n_envs on env i",
            ));
        }
    }
    values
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

/// Pendulum-v1's dimensions and bounds, and the arithmetic per sample of config A's networks.
fn env_values(a: &RunConfig) -> Vec<Value> {
    use crate::env::{Env, Space, pendulum};
    let env = Pendulum::new();
    let dim = |space: Space| match space {
        Space::Box { low, .. } => low.len(),
        _ => 0,
    };
    let (obs, act) = (dim(env.observation_space()), dim(env.action_space()));
    let gym = "Pendulum-v1 (Gymnasium 1.2.3)";
    let max_torque = f64::from(pendulum::MAX_TORQUE);
    let steps = f64::from(pendulum::MAX_EPISODE_STEPS);
    let worst = -(std::f64::consts::PI.powi(2)
        + 0.1 * pendulum::MAX_SPEED.powi(2)
        + 0.001 * max_torque.powi(2));
    let worst_is =
        "Pendulum-v1 (Gymnasium 1.2.3): −(π² + 0.1·8² + 0.001·2²), the worst state and torque";
    let per_env = a.ppo.n_steps as f64 / steps;
    let products =
        "forward, input-gradient and weight-gradient products of the policy and value networks";
    let multiply_adds = a.ppo.multiply_adds_per_sample(obs, act) as f64;
    vec![
        Value::number("env.obs_dim", obs as f64, "", gym, 0),
        Value::number("env.act_dim", act as f64, "", gym, 0),
        Value::number("env.time_limit", steps, "steps", gym, 0),
        Value::number("env.max_torque", max_torque, "N·m", gym, 0),
        Value::number("env.min_reward", worst, "reward", worst_is, 1),
        Value::number("env.max_reward", 0.0, "reward", gym, 0),
        Value::number(
            "rollout.episodes_per_env",
            per_env,
            "episodes",
            "n_steps / time limit",
            2,
        ),
        Value::number(
            "arith.multiply_adds_per_sample",
            multiply_adds,
            "multiply-adds",
            products,
            0,
        ),
    ]
}

/// Ours against SB3 per config: means, spreads and Welch differences of the final training
/// reward and the evaluation, with the comparison's settings; and the four Welch p-values
/// (A final, A eval, B final, B eval).
fn comparison_values(sides: &Sides) -> (Vec<Value>, Vec<f64>) {
    let mut values = Vec::new();
    let mut diffs = Vec::new();
    for (name, ours, sb3) in sides {
        let (of, sf) = (ours.final_rewards(), sb3.final_rewards());
        let (oe, se) = (ours.eval_rewards(), sb3.eval_rewards());
        for (who, f, e) in [("ours", &of, &oe), ("sb3", &sf, &se)] {
            let (lo, hi) = min_max(e);
            let per_seed = "one seed's evaluation: the lowest/highest over seeds";
            let sd = "standard deviation over seeds of the final ep_rew_mean";
            let key = |what: &str| format!("{who}.{name}.{what}");
            values.extend([
                seed_mean(&key("final"), f, "return", 1),
                seed_mean(&key("eval"), e, "return", 1),
                Value::number(&key("eval_min"), lo, "return", per_seed, 0),
                Value::number(&key("eval_max"), hi, "return", per_seed, 0),
                Value::number(&key("final_sd"), stats::std_dev(f), "return", sd, 0),
            ]);
        }
        for (what, x, y) in [("final", &of, &sf), ("eval", &oe, &se)] {
            let (v, p) = difference_values(&format!("diff.{name}.{what}"), x, y, "SB3", "return");
            values.extend(v);
            diffs.push(p);
        }
    }
    let holm = stats::onesided::holm(&diffs);
    let holm_min = holm.iter().copied().fold(f64::INFINITY, f64::min);
    let zoo = "rl-baselines3-zoo benchmark.md: std_reward of its PPO agent on Pendulum-v1 over 750 episodes";
    values.extend([
        Value::number(
            "diff.holm_smallest_p",
            holm_min,
            "",
            "the smallest of the four Welch p-values after Holm's adjustment for four tests",
            2,
        ),
        Value::number(
            "compare.train_margin",
            train_margin(),
            "return",
            "equivalence margin: rl-baselines3-zoo's published std_reward of PPO on Pendulum-v1 over the square root of the ep_rew_mean window",
            1,
        ),
        Value::number(
            "compare.tost_level_pct",
            100.0 * (1.0 - 2.0 * ALPHA),
            "%",
            "level of the interval whose inclusion in the margin two one-sided tests at alpha decide",
            0,
        ),
        Value::number("zoo.ppo_pendulum_std", ZOO_PPO_PENDULUM_STD, "return", zoo, 1),
        Value::number("compare.alpha", ALPHA, "", "significance level of every claim", 2),
        Value::count(
            "compare.permutations",
            PERMUTATIONS as u64,
            "relabellings",
            "setting of the comparison table (examples/ppo_vs_sb3.rs)",
        ),
    ]);
    (values, diffs)
}

/// Config B's SB3 seeds that end below our lowest final ep_rew_mean: their values, how many
/// there are, and the final ep_rew_mean of SB3's other seeds.
fn low_seed_values(sides: &Sides) -> Result<(Vec<Value>, usize, Vec<f64>)> {
    let mut values = Vec::new();
    let (_, ours_b, sb3_b) = &sides[1];
    let ours_b_low = min_max(&ours_b.final_rewards()).0;
    let mut low: Vec<&Ends> = sb3_b
        .finals
        .iter()
        .filter(|r| r.last < ours_b_low)
        .collect();
    low.sort_by(|x, y| x.last.total_cmp(&y.last));
    // The page names two such seeds; with fewer (another run, smoke scale) their values are
    // NaN and the count claim below fails instead of the derivation.
    for i in 0..low.len().max(2) {
        let (seed, final_rew, eval) = match low.get(i) {
            Some(r) => (
                (r.seed.parse::<f64>())
                    .map_err(|e| Error::format("ppo_sb3_progress.csv seed", e))?,
                r.last,
                (sb3_b.evals.iter().find(|e| e.0 == r.seed)).map_or(f64::NAN, |e| e.1),
            ),
            None => (f64::NAN, f64::NAN, f64::NAN),
        };
        let key = |what: &str| format!("sb3.B.low{i}.{what}");
        values.extend([
            Value::number(&key("seed"), seed, "", "seed label", 0),
            Value::number(
                &key("final"),
                final_rew,
                "return",
                "one SB3 seed's final ep_rew_mean",
                0,
            ),
            Value::number(&key("eval"), eval, "return", "one SB3 seed's evaluation", 0),
        ]);
    }
    let n = sb3_b.finals.len();
    let rest: Vec<f64> = (sb3_b.finals.iter().map(|r| r.last))
        .filter(|&x| x >= ours_b_low)
        .collect();
    let rest_sd = "standard deviation over SB3's other seeds of the final ep_rew_mean";
    let lowest = "the lowest final ep_rew_mean over our seeds";
    values.extend([
        seed_count("sb3.B.below_ours", low.len(), n, "seeds"),
        Value::number(
            "sb3.B.final_sd_rest",
            stats::std_dev(&rest),
            "return",
            rest_sd,
            0,
        ),
        Value::number("ours.B.final_min", ours_b_low, "return", lowest, 0),
    ]);
    Ok((values, low.len(), rest))
}

/// SB3's speed per CPU-second from its recorded CPU times, per config, with the speed the
/// update arithmetic alone would give config B; and the per-run speeds (A, B).
fn sb3_speed_values(
    a: &RunConfig,
    b: &RunConfig,
    sb3_eval: &crate::results::CsvTable,
) -> Result<(Vec<Value>, Vec<Vec<f64>>)> {
    // SB3's recorded CPU time (empty for the first runs, made before it was recorded).
    let mut values = Vec::new();
    let mut sb3_speed = Vec::new();
    let runs: Vec<Sb3Eval> = tables::records(sb3_eval, SB3_EVAL_FILE)?;
    for rc in [a, b] {
        let mut secs = Vec::new();
        let mut per_s = Vec::new();
        let of_config: Vec<&Sb3Eval> = (runs.iter())
            .filter(|r| r.config == rc.name.name())
            .collect();
        for r in &of_config {
            if let Some(x) = r.cpu_seconds {
                secs.push(x);
                per_s.push(r.timesteps / x);
            }
        }
        let (lo, hi) = min_max(&secs);
        let p = |f: &str| format!("sb3.{}.{f}", rc.name.name());
        let m = "one SB3 run's CPU time inside learn(): the lowest/highest over the recorded runs";
        values.extend([
            seed_count(&p("cpu_runs"), secs.len(), of_config.len(), "runs"),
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
    let epochs_ratio = b.ppo.n_epochs as f64 / a.ppo.n_epochs as f64;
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
/// rliable's view of the deterministic evaluation, ours against SB3's runs per config, what
/// the (unpaired) comparisons can detect, and the performance profile.
fn rliable_values(sides: &Sides) -> Result<(Vec<Value>, crate::report::Figure)> {
    let mut values = Vec::new();
    // rliable's view of the deterministic evaluation, ours against SB3's runs per config, and
    // what the (unpaired) comparisons can detect.
    let evals: Vec<(String, Vec<f64>)> = (sides.iter())
        .flat_map(|(name, ours, sb3)| {
            [
                (format!("ours.{name}"), ours.eval_rewards()),
                (format!("sb3.{name}"), sb3.eval_rewards()),
            ]
        })
        .collect();
    let scores: Vec<super::common::Scores> = (evals.iter())
        .map(|(key, per_seed)| super::common::Scores { key, per_seed })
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
    a: &'a RunConfig,
    b: &'a RunConfig,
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
    let epochs_ratio = b.ppo.n_epochs as f64 / a.ppo.n_epochs as f64;
    let mb = |rc: &RunConfig| (rc.ppo.rollout_size() / rc.ppo.batch_size * rc.ppo.n_epochs) as f64;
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
    let count = |k: usize, n: usize, at_least, at_most| Check::Count {
        k: k as u64,
        n: n as u64,
        at_least,
        at_most,
    };
    let below = |a, reference| Check::Below { a, reference };
    c.check("b_low_seeds", count(f.low, sb3_b.finals.len(), 1, 1));
    let sd_all = stats::std_dev(&sb3_b.final_rewards());
    let sd_rest = stats::std_dev(&f.sb3_b_rest);
    c.check(
        "b_spread_from_low_seeds",
        cmp(sd_rest, Rel::Less, 0.5 * sd_all),
    );
    c.check("eval_a_undecided", cmp(f.diffs[1], Rel::AtLeast, ALPHA));
    c.check("eval_b_undecided", cmp(f.diffs[3], Rel::AtLeast, ALPHA));
    let inside = (b.chapter_eval - f.b_pred.0).min(f.b_pred.1 - b.chapter_eval);
    c.check("chapter_b_inside", cmp(inside, Rel::Greater, 0.0));
    c.check(
        "chapter_a_above_ours",
        below(ours_a.eval_rewards(), a.chapter_eval),
    );
    c.check(
        "chapter_a_above_sb3",
        below(sb3_a.eval_rewards(), a.chapter_eval),
    );
    // "Some, but fewer than half".
    let n = ours_a.evals.len();
    let few = count(f.ours_above, n, 1, (n as u64).saturating_sub(1) / 2);
    c.check("chapter_a_few_seeds", few);
    c.check(
        "chapter_a_no_sb3_seed",
        Check::none(f.sb3_above, sb3_a.evals.len()),
    );
    let arith = (f.sb3_speed[0].iter())
        .map(|x| x * (1.0 + 1.0 / epochs_ratio) / 2.0)
        .collect();
    let nearer_a = Check::Greater {
        a: f.sb3_speed[1].clone(),
        b: arith,
        shift: 0.0,
        paired: false,
    };
    c.check("sb3_b_speed_nearer_a", nearer_a);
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

/// Per config: the trivial baselines under the config's own evaluation (`baselines.csv`), with
/// whether our trained policy beats the best of them; and the chapter's "from about −1500 to
/// about −100", its start against our first logged `ep_rew_mean` and its end against our last.
fn trivial_and_chapter_range(
    baselines: &[Baseline],
    sides: &Sides,
) -> Result<(Vec<Value>, Vec<Extra>)> {
    let said =
        "the chapter's sentence after config B's log: rewards improving \"from ~ -1500 to ~ -100\"";
    let mut values = vec![
        Value::number("chapter.start", CHAPTER_RANGE.0, "return", said, 0),
        Value::number("chapter.end", CHAPTER_RANGE.1, "return", said, 0),
    ];
    let mut extra = Vec::new();
    for (name, ours, _) in sides {
        let lower = name.to_lowercase();
        let trivial = trivial(baselines, name, ours)?;
        values.extend(trivial.values(&format!("{name}.eval"), "return", 1));
        extra.push(Extra {
            id: format!("ours_{lower}_vs_baseline"),
            check: super::baselines::beats(&ours.eval_rewards(), &trivial),
            either: true,
        });
        let firsts: Vec<f64> = ours.finals.iter().map(|r| r.first).collect();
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

/// rl-baselines3-zoo's published mean return of its tuned PPO agent on Pendulum-v1
/// (benchmark.md of DLR-RM/rl-baselines3-zoo, row `ppo | Pendulum-v1`: −172.225 ± 104.159 over
/// 750 episodes, trained for 100k steps with its `hyperparams/ppo.yml` entry).
const ZOO_PPO_PENDULUM_MEAN: f64 = -172.225;

/// Config A under 13.8.2-reinforce's protocol (`reinforce_protocol.csv`), which that page sets
/// beside its variants: each config's mean over seeds, the trivial policies' on the same start
/// states, config A against the best of them (a paired one-sided p of its own, outside this
/// page's Holm family, which stays as it was: the check is "p below [`ALPHA`]") and whether
/// rl-baselines3-zoo's published PPO mean lies inside config A's interval.
fn reinforce_protocol_values(d: &Data<'_, PpoPendulum>) -> Result<(Vec<Value>, Vec<Extra>)> {
    let rows: Vec<ReinforceProtocol> = tables::read(d.section, "reinforce_protocol")?;
    let of = |policy: &str| -> Vec<(u64, f64)> {
        rows.iter()
            .filter(|r| r.policy == policy)
            .map(|r| (r.seed, r.eval_return))
            .collect()
    };
    let a = of(Variant::A.name());
    let seeds: Vec<u64> = a.iter().map(|r| r.0).collect();
    let trivial_rows = rows
        .iter()
        .filter(|r| r.policy != Variant::A.name() && r.policy != Variant::B.name());
    let trivial = Baselines::of_rows(
        trivial_rows.map(|r| (r.policy.as_str(), r.seed, r.eval_return)),
        &seeds,
    )?;
    let a: Vec<f64> = a.iter().map(|r| r.1).collect();
    let b: Vec<f64> = of(Variant::B.name()).iter().map(|r| r.1).collect();
    let unit = "return per 200-step episode";
    let mut values = vec![
        seed_mean("reinforce_protocol.A.eval", &a, unit, 1),
        seed_mean("reinforce_protocol.B.eval", &b, unit, 1),
    ];
    values.extend(trivial.values("reinforce_protocol", unit, 0));
    let best = trivial.best().1;
    let p = stats::onesided::paired_greater(&a, best).p;
    let method = "exact sign-flip test (or paired t where the arrangements are many), one-sided, paired by seed; a test of its own";
    values.push(Value::number(
        "reinforce_protocol.A.vs_baseline_p",
        p,
        "",
        method,
        3,
    ));
    values.push(seed_count(
        "reinforce_protocol.A.above_baseline_seeds",
        a.iter().zip(best).filter(|(x, y)| x > y).count(),
        a.len(),
        "seeds",
    ));
    let zoo = "rl-baselines3-zoo benchmark.md: mean_reward of its PPO agent on Pendulum-v1 over 750 episodes";
    values.push(Value::number(
        "zoo.ppo_pendulum_mean",
        ZOO_PPO_PENDULUM_MEAN,
        "return",
        zoo,
        1,
    ));
    let mean_a = stats::mean(&a);
    let half = values[0]
        .interval
        .as_ref()
        .map_or(0.0, |i| (i.high - i.low) / 2.0);
    let extra = vec![
        Extra {
            id: "reinforce_protocol_a_vs_baseline".to_string(),
            check: Check::compare(p, Rel::Less, ALPHA),
            either: true,
        },
        // The zoo's figure inside config A's 95% interval: its distance from our mean below
        // the interval's half-width.
        Extra {
            id: "reinforce_protocol_a_at_zoo".to_string(),
            check: Check::compare((mean_a - ZOO_PPO_PENDULUM_MEAN).abs(), Rel::Less, half),
            either: true,
        },
    ];
    Ok((values, extra))
}

/// Config `name`'s trivial policies, each evaluated on our seeds of that config in their order
/// (the page's tests pair by seed).
fn trivial(rows: &[Baseline], name: &str, ours: &Side) -> Result<Baselines> {
    let mut policies: Vec<(String, Vec<(String, f64)>)> = Vec::new();
    for r in rows.iter().filter(|r| r.config.name() == name) {
        let run = (r.seed.to_string(), r.mean_reward);
        match policies.iter_mut().find(|p| p.0 == r.policy) {
            Some(p) => p.1.push(run),
            None => policies.push((r.policy.clone(), vec![run])),
        }
    }
    if policies.is_empty() {
        return Err(Error::format("baselines.csv", "no trivial policy"));
    }
    let seeds = ours.evals.iter().map(|e| &e.0);
    let mut out = Vec::new();
    for (policy, runs) in policies {
        if !runs.iter().map(|r| &r.0).eq(seeds.clone()) {
            return Err(Error::format(
                "baselines.csv",
                format!("{policy}: its seeds are not the variants' seeds"),
            ));
        }
        out.push((policy, runs.into_iter().map(|r| r.1).collect()));
    }
    Ok(Baselines { policies: out })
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
    fn a_variants_name_is_its_cell() {
        for v in [Variant::A, Variant::B] {
            assert_eq!(crate::section::variant_name(v).unwrap(), v.name());
        }
    }
}
