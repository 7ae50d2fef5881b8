//! 13.8.2: REINFORCE with a learned baseline on Pendulum-v1 ([`crate::deep::reinforce`]).
//!
//! The chapter's loop: actor 3-128-128 with a 2·tanh mean and softplus + 1e-5 σ, critic
//! 3-128-128-1, AdamW (lr 3e-4 / 1e-3, PyTorch defaults), γ = 0.99, 4 episodes of 300 steps per
//! update, entropy β = 0.01, grad-norm clip 1.0, 3,000 updates.
//!
//! Variants, one change at a time, one seed set for all:
//! - `faithful`: the chapter's loop, both defects kept: returns computed over the
//!   concatenation of the four episodes, and the actor loss's broadcast ([n, 1] log-probs times
//!   [n] advantages), which multiplies every log-probability by Σ_j Â_j ≈ 0.
//! - `returns-fixed`: returns restart at every episode boundary; the broadcast kept. It shows
//!   that the leak is not what stops the chapter's agent (run for fewer updates, see
//!   [`Config::for_scale`]).
//! - `corrected`: both fixed: per-episode returns and Σ_i log π_i·Â_i.
//! - `bootstrapped`: `corrected`, and each episode's cut at 300 steps treated as a time limit:
//!   its last return bootstraps γ·V(s_300) from the critic instead of assuming nothing follows
//!   (Pendulum never terminates, so with γ = 0.99 the last ~100 returns of every episode are
//!   otherwise biased towards 0).
//! - `zoo-gamma`: `bootstrapped` with one setting changed, the discount γ = 0.9 that
//!   rl-baselines3-zoo uses for Pendulum-v1, taken as published (not searched for on the
//!   page's seeds), and 1,500 updates instead of 3,000 (the regenerate's budget).
//!
//! - `zoo-a2c`: not REINFORCE but the page's solving reference ([`zoo_a2c`]): A2C with
//!   rl-baselines3-zoo's published Pendulum-v1 settings on our own learner
//!   ([`crate::deep::a2c_sde`]), beside stable-baselines3's own runs of the same settings.
//!
//! Every run ends with a deterministic evaluation (μ(s) as the action) over
//! [`Config::eval_episodes`] episodes of Pendulum-v1 with its 200-step limit.

pub mod zoo_a2c;

use super::Scale;
use super::baselines::{Baselines, beats_each, below_each};
use super::common::{Scores, bands_series, seed_count, seed_mean};
use crate::deep::a2c_sde::{A2cSdeConfig, A2cVecConfig};
use crate::deep::baselines::episodes_with;
use crate::deep::reinforce::{Reinforce, ReinforceConfig, UpdateStats};
use crate::env::Pendulum;
use crate::pages::methods::MethodRow;
use crate::pages::threshold;
use crate::report::claims::{ALPHA, Check, Claim, Claims, Rel};
use crate::report::plot::{self, Series};
use crate::report::values::Value;
use crate::report::{Report, Table};
use crate::results::Derived;
use crate::rng;
use crate::section::fold::ByVariant;
use crate::section::per_seed::{PerSeed, at, by_seed, diff, tails, windows, wins};
use crate::section::run_config::decimals;
use crate::section::spooled::Spooled;
use crate::section::{Data, Experiment, Reduction, Seeded, Start, tables};
use crate::stats;
use crate::stats::onesided::paired_greater;
use crate::{Error, Result};

/// The chapter's printed trace: (update, average reward per 300-step episode, entropy).
pub const CHAPTER_TRACE: [(usize, f64, f64); 30] = [
    (0, -1907.92, 0.94),
    (100, -1878.24, 2.34),
    (200, -1814.04, 3.01),
    (300, -1803.52, 3.61),
    (400, -2074.49, 3.96),
    (500, -1751.90, 4.59),
    (600, -1849.64, 4.91),
    (700, -1866.67, 5.18),
    (800, -1985.54, 5.36),
    (900, -1779.81, 5.73),
    (1000, -1916.43, 5.96),
    (1100, -2087.99, 6.04),
    (1200, -1835.01, 6.33),
    (1300, -1642.47, 6.56),
    (1400, -1896.86, 6.65),
    (1500, -1826.53, 6.77),
    (1600, -2113.59, 6.88),
    (1700, -1858.91, 7.04),
    (1800, -1759.09, 7.27),
    (1900, -1654.58, 7.40),
    (2000, -1954.49, 7.44),
    (2100, -1880.90, 7.61),
    (2200, -1992.86, 7.69),
    (2300, -1917.06, 7.81),
    (2400, -1775.28, 7.99),
    (2500, -1888.56, 8.04),
    (2600, -2056.87, 8.08),
    (2700, -1673.15, 8.21),
    (2800, -1497.19, 8.38),
    (2900, -1802.42, 8.42),
];

/// The variants, in report order, written in the `variant` column by their serde names.
///
/// A variant's learner is [`Variant::learner`] of the config: a variant with settings of its
/// own (a published tuned setting, say) is one more name here and its settings one more field
/// of [`Config`], which `learner` and `updates` read.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Variant {
    /// The chapter's loop.
    Faithful,
    /// Per-episode returns only.
    ReturnsFixed,
    /// Per-episode returns and per-step products.
    Corrected,
    /// `Corrected`, and each episode's cut at 300 steps bootstrapped from the critic.
    Bootstrapped,
    /// `Bootstrapped` with the discount rl-baselines3-zoo uses on Pendulum-v1
    /// ([`Config::zoo_gamma`]), for [`Config::updates_zoo_gamma`] updates.
    ZooGamma,
    /// The solving reference: A2C with rl-baselines3-zoo's Pendulum-v1 settings
    /// ([`Config::zoo_a2c`]), another learner ([`zoo_a2c::run_one`]).
    ZooA2c,
}

/// The REINFORCE variants, whose learning curves and tests the page compares.
///
/// `Bootstrapped`, then `ZooGamma`, came last so that adding each left the other variants'
/// rows, and so their results, unchanged.
pub const VARIANTS: [Variant; 5] = [
    Variant::Faithful,
    Variant::ReturnsFixed,
    Variant::Corrected,
    Variant::Bootstrapped,
    Variant::ZooGamma,
];

/// Every variant that runs: the REINFORCE variants, then the reference (last, so that adding
/// it left their rows unchanged).
pub const RUNS: [Variant; 6] = [
    Variant::Faithful,
    Variant::ReturnsFixed,
    Variant::Corrected,
    Variant::Bootstrapped,
    Variant::ZooGamma,
    Variant::ZooA2c,
];

impl Variant {
    /// Name used in files and tables.
    pub fn name(self) -> &'static str {
        match self {
            Variant::Faithful => "faithful",
            Variant::ReturnsFixed => "returns-fixed",
            Variant::Corrected => "corrected",
            Variant::Bootstrapped => "bootstrapped",
            Variant::ZooGamma => "zoo-gamma",
            Variant::ZooA2c => "zoo-a2c",
        }
    }

    /// The prefix of its values on the page (`returns_fixed` for `returns-fixed`).
    fn key(self) -> &'static str {
        match self {
            Variant::ReturnsFixed => "returns_fixed",
            Variant::ZooGamma => "zoo_gamma",
            Variant::ZooA2c => "zoo_a2c",
            v => v.name(),
        }
    }

    /// The REINFORCE learner it trains: the config's, with the chapter's defects kept or fixed
    /// (and, for `ZooGamma`, its own discount); none for the reference, which is not REINFORCE.
    pub fn learner(self, cfg: &Config) -> Option<ReinforceConfig> {
        use Variant::{Bootstrapped, Corrected, ZooA2c, ZooGamma};
        if self == ZooA2c {
            return None;
        }
        Some(ReinforceConfig {
            per_episode_returns: self != Variant::Faithful,
            per_step_products: matches!(self, Corrected | Bootstrapped | ZooGamma),
            bootstrap_cut: matches!(self, Bootstrapped | ZooGamma),
            gamma: if self == ZooGamma {
                cfg.zoo_gamma
            } else {
                cfg.learner.gamma
            },
            ..cfg.learner.clone()
        })
    }

    /// The updates it trains for.
    pub fn updates(self, cfg: &Config) -> usize {
        match self {
            Variant::ReturnsFixed => cfg.updates_returns_fixed,
            Variant::ZooGamma => cfg.updates_zoo_gamma,
            _ => cfg.updates,
        }
    }
}

/// The settings of 13.8.2.
///
/// Serialized as the summary's `config`, and read back typed by the derivation.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Config {
    /// The learner (the chapter's, defects per variant).
    pub learner: ReinforceConfig,
    /// Updates of `faithful`, `corrected` and `bootstrapped`.
    pub updates: usize,
    /// Updates of `returns-fixed`.
    pub updates_returns_fixed: usize,
    /// Seeds per variant.
    pub seeds: usize,
    /// Deterministic evaluation episodes (200 steps each) after training.
    pub eval_episodes: usize,
    /// Moving-average window of the figures (updates).
    pub smooth: usize,
    /// The discount of `zoo-gamma`: rl-baselines3-zoo's for Pendulum-v1 (`gamma: 0.9` in its
    /// `hyperparams/a2c.yml` and `ppo.yml` entries), in place of the chapter's 0.99.
    pub zoo_gamma: f64,
    /// Updates of `zoo-gamma` (fewer than the chapter's, to fit the regenerate's budget).
    pub updates_zoo_gamma: usize,
    /// The reference `zoo-a2c`: rl-baselines3-zoo's A2C settings for Pendulum-v1.
    pub zoo_a2c: A2cSdeConfig,
}

/// This section's rows of the 13.10.1 method table.
pub const METHODS: &[MethodRow] = &[
    row(
        "REINFORCE with baseline (faithful)",
        "faithful.eval",
        "faithful",
    ),
    row(
        "REINFORCE with baseline (corrected)",
        "corrected.eval",
        "corrected",
    ),
    row(
        "REINFORCE with baseline (corrected, cut bootstrapped)",
        "bootstrapped.eval",
        "bootstrapped",
    ),
    row(
        "REINFORCE with baseline (cut bootstrapped, rl-baselines3-zoo's discount)",
        "zoo_gamma.eval",
        "zoo-gamma",
    ),
    zoo_a2c_row(),
];

/// The reference's row: its deterministic return, and the env steps (of all its envs together)
/// each seed takes until the mean return of its last ten points (80 episodes) reaches −1000.
#[rustfmt::skip]
const fn zoo_a2c_row() -> MethodRow {
    let smoothed = ("mean_return", "return per 200-step training episode, mean of 10 points");
    let curve = threshold::Spec::per_seed(zoo_a2c::PROGRESS, threshold::Steps::Column("timesteps"),
        smoothed, 10, threshold::Reach::AtLeast(-1000.0));
    MethodRow::new("A2C with gSDE, rl-baselines3-zoo's settings (reference)",
        ["model-free", "actor-critic", "on-policy"],
        "deterministic return per 200 steps", "zoo_a2c.eval", curve)
}

/// A variant's row of the method table: its deterministic return (no reference), and the steps
/// each seed takes until its 10-update mean reward per episode reaches −1000.
#[rustfmt::skip]
const fn row(method: &'static str, value: &'static str, variant: &'static str) -> MethodRow {
    let smoothed = ("avg_reward", "reward per 300-step episode, 10-update mean");
    let steps = threshold::Steps::PerRow("update", 1200.0);
    let curve = threshold::Spec::per_seed("progress", steps, smoothed, 10,
        threshold::Reach::AtLeast(-1000.0)).only("variant", variant);
    let kind = ["model-free", "policy gradient", "on-policy"];
    MethodRow::new(method, kind, "deterministic return per 200 steps", value, curve)
}

impl Config {
    /// `Full`: the chapter's 3,000 updates for `faithful`, `corrected` and `bootstrapped`, 10
    /// seeds each, and
    /// 300 for `returns-fixed` (its entropy has clearly taken the faithful path by then; one
    /// update of 1,200 steps costs ~40 ms of CPU, and the machine these results were made on
    /// was shared, so the budget went to the two variants that matter). `Smoke`: 2 seeds, 3 updates
    /// of 2 × 50 steps, the same code path.
    pub fn for_scale(scale: Scale) -> Self {
        let full = Config {
            learner: ReinforceConfig::chapter(),
            updates: 3000,
            updates_returns_fixed: 300,
            seeds: 10,
            eval_episodes: 10,
            smooth: 20,
            zoo_gamma: 0.9,
            updates_zoo_gamma: 1500,
            zoo_a2c: A2cSdeConfig::zoo_pendulum(),
        };
        let smoke = Config {
            learner: ReinforceConfig {
                episodes_per_update: 2,
                steps_per_episode: 50,
                ..ReinforceConfig::chapter()
            },
            updates: 3,
            updates_returns_fixed: 2,
            seeds: 2,
            eval_episodes: 1,
            smooth: 2,
            zoo_gamma: 0.9,
            updates_zoo_gamma: 3,
            // Fifty rollouts of the zoo's 8 × 8 steps: two whole 200-step episodes per env.
            zoo_a2c: A2cSdeConfig {
                a2c: A2cVecConfig {
                    total_timesteps: 3200,
                    ..A2cSdeConfig::zoo_pendulum().a2c
                },
                ..A2cSdeConfig::zoo_pendulum()
            },
        };
        scale.pick(full, smoke)
    }

    fn validate(&self) -> Result<()> {
        if [
            self.updates,
            self.updates_returns_fixed,
            self.updates_zoo_gamma,
            self.eval_episodes,
        ]
        .contains(&0)
        {
            return Err(Error::InvalidConfig {
                field: "updates",
                reason: "updates and eval_episodes must be > 0".into(),
            });
        }
        if self.smooth == 0 {
            return Err(Error::InvalidConfig {
                field: "smooth",
                reason: "window must be > 0".into(),
            });
        }
        Ok(())
    }
}

/// Trains one run of `variant` from run seed `seed`: its record (the deterministic
/// evaluation after training) and every update's statistics.
pub fn run_one(variant: Variant, seed: u64, cfg: &Config) -> Result<(Record, Vec<UpdateStats>)> {
    cfg.validate()?;
    let lc = variant.learner(cfg).ok_or_else(|| Error::InvalidConfig {
        field: "variant",
        reason: format!("{} is not a REINFORCE variant", variant.name()),
    })?;
    let mut learner = Reinforce::new(
        &lc,
        &mut rng::stream(seed, "actor-init"),
        &mut rng::stream(seed, "critic-init"),
    )?;
    let mut env_rng = rng::stream(seed, "env");
    let mut policy_rng = rng::stream(seed, "policy");
    let n = variant.updates(cfg);
    let mut updates = Vec::with_capacity(n);
    for u in 0..n {
        learner.collect(&mut env_rng, &mut policy_rng)?;
        updates.push(learner.update(u as u64)?);
    }
    let eval_return = evaluate(cfg.eval_episodes, seed, |obs| Ok(learner.mean_action(obs)))?;
    Ok((Record { eval_return }, updates))
}

/// This page's deterministic evaluation of a policy `act` (its action for an observation):
/// `episodes` episodes of Pendulum-v1 with its 200-step limit, reset from run seed `seed`'s
/// `eval-env` stream; the mean return per episode (the sum of every reward in step order over
/// the episode count). The trivial baselines and 13.8.2-ppo's policies under this protocol
/// are evaluated by the same loop ([`crate::deep::baselines::episodes_with`]).
pub fn evaluate(
    episodes: usize,
    seed: u64,
    act: impl FnMut(&[f32; 3]) -> Result<f32>,
) -> Result<f64> {
    let mut eval_rng = rng::stream(seed, "eval-env");
    let (_, total) = episodes_with(&mut Pendulum::new(), act, episodes, &mut eval_rng)?;
    Ok(total / episodes as f64)
}

/// One run's record: its row of `per_seed.csv` after `variant` and `seed`.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Record {
    /// Mean return per 200-step episode of the deterministic policy after training.
    pub eval_return: f64,
}

/// One update of one run: a row of `progress.csv`.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Progress {
    /// The run's variant.
    pub variant: Variant,
    /// The run seed.
    pub seed: u64,
    /// The update, from 0.
    pub update: usize,
    /// Total reward per episode, averaged over the update's episodes.
    pub avg_reward: f64,
    /// Mean entropy of the policy over the update's steps (nats).
    pub avg_entropy: f64,
}

/// One update of one run: a row of `losses.csv`.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Losses {
    /// The run's variant.
    pub variant: Variant,
    /// The run seed.
    pub seed: u64,
    /// The update, from 0.
    pub update: usize,
    /// The actor loss as the chapter computes it.
    pub actor_loss: f64,
    /// The critic's MSE.
    pub critic_loss: f64,
    /// Σ_j Â_j: the factor the faithful broadcast multiplies every log-probability by.
    pub adv_sum: f64,
}

/// One trivial policy's deterministic evaluation on one seed: a row of `baselines.csv`.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Baseline {
    /// The trivial policy ([`crate::deep::baselines::policies`]).
    pub policy: String,
    /// The run seed whose `eval-env` stream it used.
    pub seed: u64,
    /// Mean return per 200-step episode.
    pub eval_return: f64,
}

/// What a run leaves besides its record.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub enum Curves {
    /// A REINFORCE variant's every update.
    Updates(Vec<UpdateStats>),
    /// The reference's every finished training episode: (env steps of all envs together when
    /// it finished, its return).
    Reference(Vec<(u64, f64)>),
}

/// 13.8.2 (REINFORCE) as an experiment of the section contract.
pub struct ReinforcePendulum;

impl Experiment for ReinforcePendulum {
    const ID: &'static str = "13.8.2-reinforce";
    const TITLE: &'static str = "REINFORCE with a learned baseline on Pendulum-v1 (13.8.2)";
    type Config = Config;
    type Variant = Variant;
    type Record = Record;
    /// Every update's statistics, or the reference's training episodes.
    type Curves = Curves;
    type Exact = ();
    type Reduction = Fold;
    const VARIANTS: &'static [Variant] = &RUNS;

    fn config(scale: Scale) -> Config {
        Config::for_scale(scale)
    }
    fn validate(config: &Config) -> Result<()> {
        config.validate()
    }
    fn run_seed(config: &Config, variant: Variant, seed: u64) -> Result<(Record, Self::Curves)> {
        if variant == Variant::ZooA2c {
            let (record, episodes) = zoo_a2c::run_one(seed, config)?;
            return Ok((record, Curves::Reference(episodes)));
        }
        let (record, updates) = run_one(variant, seed, config)?;
        Ok((record, Curves::Updates(updates)))
    }
    fn derive(data: &Data<'_, Self>) -> Result<Derived> {
        derive(data)
    }
}

impl Start<Config> for Fold {
    fn start(config: &Config) -> Fold {
        Fold {
            progress: Spooled::new("progress"),
            losses: Spooled::new("losses"),
            bands: ByVariant::default(),
            smooth: config.smooth,
            seeds: Vec::new(),
            first: None,
            reference: zoo_a2c::Fold::new(&config.zoo_a2c),
        }
    }
}

/// A figure: its file name, title, y label, whether its y axis is logarithmic, and the
/// quantity it draws.
type Panel = (
    &'static str,
    &'static str,
    &'static str,
    bool,
    fn(&UpdateStats) -> f64,
);

/// The per-update quantities the figures draw, in panel order: reward, entropy, actor loss,
/// critic loss.
#[rustfmt::skip]
const PANELS: [Panel; 4] = [
    ("reward", "Average reward per episode", "reward per 300-step episode", false, |s| s.avg_reward),
    ("entropy", "Average policy entropy", "entropy (nats)", false, |s| s.avg_entropy),
    ("actor_loss", "Actor loss", "actor loss", false, |s| s.actor_loss),
    ("critic_loss", "Critic loss (MSE)", "MSE, log scale", true, |s| s.critic_loss),
];

/// The fold of the runs: every update into `progress.csv` and `losses.csv` (spooled), each
/// variant's curves, smoothed per seed, into the figures' bands, and the first variant's
/// seeds, on which the trivial baselines run.
pub struct Fold {
    progress: Spooled,
    losses: Spooled,
    bands: ByVariant<Variant, (), [stats::CurveBands; 4]>,
    smooth: usize,
    seeds: Vec<u64>,
    first: Option<Variant>,
    reference: zoo_a2c::Fold,
}

impl Reduction<ReinforcePendulum> for Fold {
    fn add(&mut self, run: &Seeded<ReinforcePendulum>, curves: Curves) -> Result<()> {
        let (variant, seed) = (run.variant, run.seed);
        let curves = match curves {
            Curves::Updates(updates) => updates,
            Curves::Reference(episodes) => return self.reference.add(seed, &episodes),
        };
        for (update, s) in curves.iter().enumerate() {
            self.progress.push(&Progress {
                variant,
                seed,
                update,
                avg_reward: s.avg_reward,
                avg_entropy: s.avg_entropy,
            })?;
            self.losses.push(&Losses {
                variant,
                seed,
                update,
                actor_loss: s.actor_loss,
                critic_loss: s.critic_loss,
                adv_sum: s.adv_sum,
            })?;
        }
        if *self.first.get_or_insert(variant) == variant {
            self.seeds.push(seed);
        }
        let w = self.smooth;
        let start = || {
            let b = stats::CurveBands::new;
            Ok([b()?, b()?, b()?, b()?])
        };
        let fold = |bands: &mut [stats::CurveBands; 4], _: &()| {
            for (b, panel) in bands.iter_mut().zip(PANELS) {
                let ys: Vec<f64> = curves.iter().map(panel.4).collect();
                b.push(&stats::moving_average(&ys, w))?;
            }
            Ok(())
        };
        self.bands.add(variant, (), start, fold)
    }

    fn finish(self, config: &Config, report: &mut Report) -> Result<()> {
        report.table(self.progress.finish()?);
        report.table(self.losses.finish()?);
        report.table(baselines(config, &self.seeds)?);
        self.reference.finish(report)?;
        let mut series: [Vec<Series>; 4] = Default::default();
        for k in self.bands.finish() {
            for (s, b) in series.iter_mut().zip(k.fold) {
                s.push(bands_series(k.variant.name(), &b.finish()?, |t| t as f64));
            }
        }
        let w = config.smooth;
        for ((name, title, ylabel, log, _), s) in PANELS.into_iter().zip(series) {
            report.figure(
                name,
                &format!("{title}: {w}-update moving average, mean over seeds with 95% band"),
                plot::line_chart(title, "update", ylabel, &s, log)?,
            );
        }
        Ok(())
    }
}

/// The trivial baselines under this page's deterministic evaluation (`baselines.csv`): the
/// uniformly random torque and zero torque, each reset from every seed's own `eval-env`
/// stream for [`Config::eval_episodes`] episodes of Pendulum-v1 with its 200-step limit, as
/// [`run_one`] evaluates a trained policy; one mean return per episode per policy and seed.
pub fn baselines(cfg: &Config, seeds: &[u64]) -> Result<Table> {
    let evaluated =
        crate::deep::baselines::evaluate_all(Pendulum::new, seeds, "eval-env", cfg.eval_episodes)?;
    let rows: Vec<Baseline> = evaluated
        .iter()
        .map(|e| Baseline {
            policy: e.policy.clone(),
            seed: e.seed,
            eval_return: e.mean_return(),
        })
        .collect();
    tables::write("baselines", &rows)
}

/// One variant's runs read back typed: every update's numbers per seed, every update's
/// broadcast factor Σ Â (all seeds, in table order) and each seed's evaluation.
struct Runs {
    reward: PerSeed,
    entropy: PerSeed,
    actor: PerSeed,
    critic: PerSeed,
    adv_sum: Vec<f64>,
    eval: Vec<f64>,
}

/// Every variant's runs, in [`VARIANTS`] order, from `progress.csv`, `losses.csv` and the
/// per-seed records.
fn read_runs(d: &Data<'_, ReinforcePendulum>) -> Result<Vec<Runs>> {
    let progress: Vec<Progress> = tables::read(d.section, "progress")?;
    let losses: Vec<Losses> = tables::read(d.section, "losses")?;
    let runs = VARIANTS.map(|v| {
        let p = || progress.iter().filter(move |r| r.variant == v);
        let q = || losses.iter().filter(move |r| r.variant == v);
        Runs {
            reward: by_seed(p(), |r| r.seed, |r| r.avg_reward),
            entropy: by_seed(p(), |r| r.seed, |r| r.avg_entropy),
            actor: by_seed(q(), |r| r.seed, |r| r.actor_loss),
            critic: by_seed(q(), |r| r.seed, |r| r.critic_loss),
            adv_sum: q().map(|r| r.adv_sum).collect(),
            eval: d.column(v, |r| r.eval_return),
        }
    });
    Ok(runs.into())
}

/// Every seed's mean over its last 100 updates (the page's "last 100 updates").
fn tail(m: &PerSeed) -> Vec<f64> {
    tails(m, 100)
}

/// The rows of the chapter's printed trace that the page quotes beside ours.
const QUOTED_UPDATES: [usize; 4] = [100, 300, 1000, 2900];
/// Updates 200–299: the last hundred updates `returns-fixed` ran, against `faithful`'s.
const RETURNS_FIXED_WINDOW: (usize, usize) = (200, 300);
/// Updates 1,000–1,099: where the page reads `corrected`'s critic error.
const CRITIC_WINDOW: (usize, usize) = (1000, 1100);
/// After the first few hundred updates, where the figure shows both critics settled.
const CRITIC_AFTER: usize = 500;
/// A round level, half way from the faithful level to a swing-up.
const THRESHOLD: f64 = -1000.0;
/// "never reaches a thousandth in any update": the advantages are normalised to unit spread,
/// so their sum is zero but for rounding; 1e-3 is a thousandth of one advantage's spread, the
/// bound this claim used before it moved to the page.
const ADV_BOUND: f64 = 1e-3;

/// The numbers the page's values and checks are made of, one per seed where a `Vec`.
struct Numbers {
    /// Seeds per variant.
    n: usize,
    /// Each variant's evaluation, in [`VARIANTS`] order.
    eval: [Vec<f64>; 4],
    /// The chapter's rows before our last update, those below our lowest faithful entropy,
    /// and those whose reward lies inside our faithful seeds' range.
    rows: usize,
    ent_below: usize,
    rew_inside: usize,
    /// At each of [`QUOTED_UPDATES`]: our faithful mean entropy and the chapter's.
    quoted: Vec<(f64, f64)>,
    /// −β times faithful's entropy, and its actor loss, over the last 100 updates.
    beta_h: Vec<f64>,
    f_tail_actor: Vec<f64>,
    /// Entropy of returns-fixed and faithful over [`RETURNS_FIXED_WINDOW`].
    rf_ent: Vec<f64>,
    f_ent_200: Vec<f64>,
    /// Corrected's entropy over its first and last 100 updates, critic error in
    /// [`CRITIC_WINDOW`], reward over its last 100, and how many of those are below every
    /// faithful seed's.
    c_first: Vec<f64>,
    c_last: Vec<f64>,
    c_critic_1000: Vec<f64>,
    c_tail_reward: Vec<f64>,
    below_faithful: usize,
    /// Bootstrapped's reward over its last 100 updates, and its late fall ([`late_drop`]).
    b_tail: Vec<f64>,
    drop: f64,
    trough_at: usize,
    /// `zoo-gamma`'s evaluation.
    zoo_gamma: Vec<f64>,
    /// The critics' error after [`CRITIC_AFTER`].
    c_crit: Vec<f64>,
    b_crit: Vec<f64>,
    /// Faithful's entropy over updates 2,800–2,999 and 0–99.
    f_ent_late: Vec<f64>,
    f_ent_early: Vec<f64>,
    /// Faithful's updates with |Σ Â| at or above [`ADV_BOUND`], and all its updates.
    adv_over: usize,
    adv_n: usize,
}

impl Numbers {
    fn of(cfg: &Config, runs: &[Runs]) -> Numbers {
        let [f, rf, c, b] = [&runs[0], &runs[1], &runs[2], &runs[3]];
        let (mut ent_below, mut rew_inside, mut rows) = (0, 0, 0);
        let mut quoted = vec![(f64::NAN, f64::NAN); QUOTED_UPDATES.len()];
        for &(u, cr, ce) in CHAPTER_TRACE.iter().take_while(|r| r.0 < cfg.updates) {
            rows += 1;
            let (es, rs) = (
                at(&f.entropy, u).unwrap_or_default(),
                at(&f.reward, u).unwrap_or_default(),
            );
            ent_below += usize::from(ce < stats::quantile(&es, 0.0));
            rew_inside +=
                usize::from(cr >= stats::quantile(&rs, 0.0) && cr <= stats::quantile(&rs, 1.0));
            if let Some(q) = QUOTED_UPDATES.iter().position(|&x| x == u) {
                quoted[q] = (stats::mean(&es), ce);
            }
        }
        let beta = cfg.learner.entropy_beta;
        let (rf_from, rf_to) = RETURNS_FIXED_WINDOW;
        let (c_tail_reward, lowest) = (tail(&c.reward), stats::quantile(&tail(&f.reward), 0.0));
        let (drop, trough_at) = late_drop(&b.reward, cfg.smooth);
        Numbers {
            n: f.reward.len(),
            eval: [&f.eval, &rf.eval, &c.eval, &b.eval].map(Clone::clone),
            zoo_gamma: runs[4].eval.clone(),
            rows,
            ent_below,
            rew_inside,
            quoted,
            beta_h: tail(&f.entropy).iter().map(|h| -beta * h).collect(),
            f_tail_actor: tail(&f.actor),
            rf_ent: windows(&rf.entropy, rf_from, rf_to),
            f_ent_200: windows(&f.entropy, rf_from, rf_to),
            c_first: windows(&c.entropy, 0, 100),
            c_last: tail(&c.entropy),
            c_critic_1000: windows(&c.critic, CRITIC_WINDOW.0, CRITIC_WINDOW.1),
            below_faithful: c_tail_reward.iter().filter(|&&r| r < lowest).count(),
            c_tail_reward,
            b_tail: tail(&b.reward),
            drop,
            trough_at,
            c_crit: windows(&c.critic, CRITIC_AFTER, usize::MAX),
            b_crit: windows(&b.critic, CRITIC_AFTER, usize::MAX),
            f_ent_late: windows(&f.entropy, 2800, 3000),
            f_ent_early: windows(&f.entropy, 0, 100),
            adv_over: f.adv_sum.iter().filter(|x| x.abs() >= ADV_BOUND).count(),
            adv_n: f.adv_sum.len(),
        }
    }

    /// The evaluation of `v`, one number per seed.
    fn eval(&self, v: Variant) -> &[f64] {
        &self.eval[VARIANTS.iter().position(|&x| x == v).unwrap_or(0)]
    }

    /// The seed counts the page quotes beside its paired tests.
    fn counts(&self) -> [(&'static str, usize); 7] {
        let [f, _, c, b] = &self.eval;
        [
            (
                "faithful.entropy_rising_seeds",
                wins(&self.f_ent_late, &self.f_ent_early),
            ),
            (
                "returns_fixed.entropy_above_seeds",
                wins(&self.rf_ent, &self.f_ent_200),
            ),
            (
                "corrected.entropy_falling_seeds",
                wins(&self.c_first, &self.c_last),
            ),
            ("corrected.eval_above_faithful_seeds", wins(c, f)),
            ("bootstrapped.eval_above_corrected_seeds", wins(b, c)),
            (
                "bootstrapped.tail_above_corrected_seeds",
                wins(&self.b_tail, &self.c_tail_reward),
            ),
            (
                "bootstrapped.critic_below_corrected_seeds",
                wins(&self.c_crit, &self.b_crit),
            ),
        ]
    }
}

/// The largest fall of the mean reward curve over seeds (smoothed like the figure) between
/// updates 2,000 and 2,800, and the update where it bottoms out.
fn late_drop(reward: &PerSeed, smooth: usize) -> (f64, usize) {
    let len = reward.first().map_or(0, Vec::len);
    let mean_curve: Vec<f64> = (0..len)
        .map(|u| stats::mean(&at(reward, u).unwrap_or_default()))
        .collect();
    let smooth = stats::moving_average(&mean_curve, smooth);
    let (mut peak, mut drop, mut trough_at) = (f64::NEG_INFINITY, 0.0f64, 0usize);
    for (u, &y) in smooth.iter().enumerate().take(2800).skip(2000) {
        peak = peak.max(y);
        if peak - y > drop {
            drop = peak - y;
            trough_at = u;
        }
    }
    (drop, trough_at)
}

/// Plain numbers, each `(name, number, unit, how it was computed, digits)`.
fn plain<const N: usize>(rows: [(&str, f64, &str, &str, u8); N]) -> [Value; N] {
    rows.map(|(name, x, unit, method, digits)| Value::number(name, x, unit, method, digits))
}

/// Settings, each `(name, number)`, shown with the decimals of their shortest text.
fn settings<const N: usize>(rows: [(&str, f64); N]) -> [Value; N] {
    rows.map(|(name, x)| Value::number(name, x, "", "setting", decimals(x)))
}

/// The settings the page quotes, from the recorded config.
fn setting_values(cfg: &Config) -> Vec<Value> {
    let (l, n) = (&cfg.learner, |x: usize| x as f64);
    let mut values = settings([
        ("config.updates", n(cfg.updates)),
        ("config.updates_returns_fixed", n(cfg.updates_returns_fixed)),
        ("config.seeds", n(cfg.seeds)),
        ("config.eval_episodes", n(cfg.eval_episodes)),
        (
            "config.steps_per_update",
            n(l.episodes_per_update * l.steps_per_episode),
        ),
        ("config.hidden", n(l.hidden)),
        // Pendulum-v1's observation (cos θ, sin θ, angular velocity).
        ("config.inputs", 3.0),
        ("config.episodes_per_update", n(l.episodes_per_update)),
        ("config.steps_per_episode", n(l.steps_per_episode)),
        ("config.smooth", n(cfg.smooth)),
        ("config.clip", l.clip),
        ("config.gamma", l.gamma),
        ("config.lr_actor", l.lr_actor),
        ("config.lr_critic", l.lr_critic),
        ("config.entropy_beta", l.entropy_beta),
        ("config.zoo_gamma", cfg.zoo_gamma),
        ("config.updates_zoo_gamma", n(cfg.updates_zoo_gamma)),
        ("window.tail", 100.0),
    ])
    .to_vec();
    let limit = "Pendulum-v1's time limit (Gymnasium 1.2.3)";
    values.push(Value::number("env.limit", 200.0, "steps", limit, 0));
    values.extend(settings([("chapter.seed", 42.0)]));
    let (first, last) = (CHAPTER_TRACE[0].2, CHAPTER_TRACE[CHAPTER_TRACE.len() - 1].2);
    values.extend(plain([
        ("chapter.first_entropy", first, "", "setting", 2),
        ("chapter.last_entropy", last, "", "setting", 2),
    ]));
    values
}

/// Each variant's means over seeds: reward, entropy and actor loss over its last 100
/// updates, its evaluation, and the largest broadcast factor of any of its updates.
fn variant_values(runs: &[Runs], values: &mut Vec<Value>) {
    for (v, r) in VARIANTS.iter().zip(runs) {
        let name = |what: &str| format!("{}.{what}", v.key());
        let largest = r.adv_sum.iter().map(|x| x.abs()).fold(0.0, f64::max);
        let method = "largest |Σ Â| over every update of every seed";
        values.extend([
            seed_mean(
                &name("tail_reward"),
                &tail(&r.reward),
                "reward per episode",
                0,
            ),
            seed_mean(&name("tail_entropy"), &tail(&r.entropy), "nats", 2),
            seed_mean(&name("eval"), &r.eval, "return per 200-step episode", 0),
            seed_mean(&name("tail_actor_loss"), &tail(&r.actor), "", 2),
            Value::number(&name("max_abs_adv_sum"), largest, "", method, 5),
        ]);
    }
}

/// The chapter's printed rows the page quotes beside ours (NaN where a shorter run, at smoke
/// scale, has no such row), and how many rows agree.
fn chapter_values(x: &Numbers, values: &mut Vec<Value>) {
    for (&u, &(ours, chapter)) in QUOTED_UPDATES.iter().zip(&x.quoted) {
        let quoted = "a row of the chapter's printed trace quoted beside ours";
        values.push(Value::count(
            &format!("window.quoted_{u}"),
            u as u64,
            "update",
            quoted,
        ));
        values.extend(plain([
            (
                &format!("faithful.entropy_at_{u}"),
                ours,
                "nats",
                "mean over seeds at this update",
                2,
            ),
            (
                &format!("chapter.entropy_at_{u}"),
                chapter,
                "nats",
                "the chapter's printed row",
                2,
            ),
        ]));
    }
    values.extend([
        seed_count("chapter.entropy_rows_below", x.ent_below, x.rows, "rows"),
        seed_count("chapter.reward_rows_inside", x.rew_inside, x.rows, "rows"),
    ]);
}

/// The windows the page reads the variants' curves in, and what it reads there.
fn window_values(x: &Numbers, values: &mut Vec<Value>) {
    let ((rf_from, rf_to), (critic_from, critic_to)) = (RETURNS_FIXED_WINDOW, CRITIC_WINDOW);
    let minus_beta_h = "−β times the mean entropy, last 100 updates";
    let rmse = "square root of the mean squared error over updates 1,000–1,099";
    values.push(Value::number(
        "faithful.minus_beta_h",
        stats::mean(&x.beta_h),
        "",
        minus_beta_h,
        2,
    ));
    values.extend(settings([
        ("window.returns_fixed_from", rf_from as f64),
        ("window.returns_fixed_to", (rf_to - 1) as f64),
    ]));
    values.extend([
        seed_mean("returns_fixed.entropy_200_299", &x.rf_ent, "nats", 2),
        seed_mean("faithful.entropy_200_299", &x.f_ent_200, "nats", 2),
        seed_mean("corrected.first_entropy", &x.c_first, "nats", 2),
    ]);
    values.extend(settings([
        ("window.critic_from", critic_from as f64),
        ("window.critic_to", (critic_to - 1) as f64),
    ]));
    values.extend([
        seed_mean(
            "corrected.critic_mse_1000",
            &x.c_critic_1000,
            "squared return",
            0,
        ),
        Value::number(
            "corrected.critic_rmse_1000",
            stats::mean(&x.c_critic_1000).sqrt(),
            "return",
            rmse,
            0,
        ),
        seed_count(
            "corrected.seeds_below_faithful",
            x.below_faithful,
            x.n,
            "seeds",
        ),
    ]);
    for (i, &r) in x.c_tail_reward.iter().enumerate() {
        let name = format!("corrected.seed{i}.tail_reward");
        values.push(Value::number(
            &name,
            r,
            "reward per episode",
            "one seed, last 100 updates",
            0,
        ));
    }
}

/// The evaluation against the trivial baselines and between variants: rliable's view, what
/// the paired tests can detect and the observed gaps; returns the checks against the
/// baselines.
fn comparison_values(
    x: &Numbers,
    trivial: &Baselines,
    values: &mut Vec<Value>,
) -> Vec<(String, Check)> {
    use super::common::{detectable_values, power_at_gap, power_settings, rliable_values};
    let [f, rf, c, b] = &x.eval;
    values.extend(trivial.values("eval", "return per 200-step episode", 0));
    // Each variant against the best trivial baseline: a family of tests of its own (see
    // `super::baselines::beats_each`), so the page's comparisons between variants keep theirs.
    let each = [
        ("faithful", &f[..]),
        ("returns_fixed", &rf[..]),
        ("corrected", &c[..]),
        ("bootstrapped", &b[..]),
    ];
    let (vs_values, vs_checks) = beats_each(&each, trivial);
    values.extend(vs_values);
    // The other direction, its own family too: a setting not shown above may be shown below.
    let (below_values, below_checks) = below_each(&each, trivial);
    values.extend(below_values);
    let (zoo_values, zoo_check) = zoo_gamma_vs_baseline(&x.zoo_gamma, trivial);
    values.extend(zoo_values);
    let pairs = [("bootstrapped", "corrected"), ("corrected", "faithful")];
    values.extend(rliable_values(&scores(x), &pairs, "return", 0));
    values.extend(power_settings());
    let (bc, cf) = (
        "bootstrapped_vs_corrected.eval",
        "corrected_vs_faithful.eval",
    );
    values.extend(detectable_values(bc, &diff(b, c), "return", 0));
    values.extend(detectable_values(cf, &diff(c, f), "return", 0));
    let gap = |a: &str, b: &str| format!("mean over seeds of {a} − {b}, deterministic evaluation");
    values.extend(plain([
        (
            &format!("{cf}_gap"),
            stats::mean(c) - stats::mean(f),
            "return",
            &gap("corrected", "faithful"),
            0,
        ),
        (
            &format!("{bc}_gap"),
            stats::mean(b) - stats::mean(c),
            "return",
            &gap("bootstrapped", "corrected"),
            0,
        ),
    ]));
    values.extend([power_at_gap(bc, &diff(b, c)), power_at_gap(cf, &diff(c, f))]);
    let mut checks = vs_checks;
    checks.extend(below_checks);
    checks.push(zoo_check);
    let n = SETTINGS_VS_BASELINE.len();
    let above = n - not_above_baseline(values);
    let method = "settings whose test against the best trivial baseline has p below the level";
    values
        .push(Value::count("baseline.settings_above", above as u64, "settings", method).with_n(n));
    checks
}

/// `zoo-gamma` against the best trivial baseline, a test of its own: the variant was added after
/// the page's four tests of the chapter's variants were made, so it joins not their Holm family
/// (which stays as it was). The paired one-sided p (exact
/// sign-flip by seed) as `zoo_gamma_vs_baseline.p`, its seeds above the baseline and the range
/// of its seeds, and the check "p below [`ALPHA`]".
fn zoo_gamma_vs_baseline(xs: &[f64], trivial: &Baselines) -> (Vec<Value>, (String, Check)) {
    let best = trivial.best().1;
    let p = paired_greater(xs, best).p;
    let method = "exact sign-flip test, one-sided, paired by seed; a test of its own";
    let q = stats::quantile;
    let mut values = vec![Value::number("zoo_gamma_vs_baseline.p", p, "", method, 3)];
    values.extend(plain([
        ("zoo_gamma.eval_min", q(xs, 0.0), "return", "worst seed", 0),
        ("zoo_gamma.eval_max", q(xs, 1.0), "return", "best seed", 0),
    ]));
    values.push(seed_count(
        "zoo_gamma.eval_above_baseline_seeds",
        wins(xs, best),
        xs.len(),
        "seeds",
    ));
    let check = Check::compare(p, Rel::Less, ALPHA);
    (values, ("zoo_gamma_vs_baseline".to_string(), check))
}

/// The deterministic evaluation of the three variants the performance profile compares.
fn scores(x: &Numbers) -> [Scores<'_>; 3] {
    [Variant::Faithful, Variant::Corrected, Variant::Bootstrapped].map(|v| Scores {
        key: v.key(),
        per_seed: x.eval(v),
    })
}

/// The seeds' spread, the threshold, the late fall of `bootstrapped`, the critics' error and
/// the paired tests' seed counts and p-values.
fn seed_values(x: &Numbers, values: &mut Vec<Value>) {
    let [f, _, c, b] = &x.eval;
    let q = stats::quantile;
    let above = x.b_tail.iter().filter(|&&r| r > THRESHOLD).count();
    values.extend(plain([
        ("corrected.eval_min", q(c, 0.0), "return", "worst seed", 0),
        ("corrected.eval_max", q(c, 1.0), "return", "best seed", 0),
        (
            "bootstrapped.eval_min",
            q(b, 0.0),
            "return",
            "worst seed",
            0,
        ),
        ("bootstrapped.eval_max", q(b, 1.0), "return", "best seed", 0),
        (
            "threshold",
            THRESHOLD,
            "reward per episode",
            "a round level, half way from the faithful level to a swing-up",
            0,
        ),
    ]));
    values.push(seed_count(
        "bootstrapped.seeds_above_threshold",
        above,
        x.n,
        "seeds",
    ));
    let fall = "largest fall of the smoothed mean curve between updates 2,000 and 2,800";
    values.extend([
        Value::number(
            "bootstrapped.late_drop",
            x.drop,
            "reward per episode",
            fall,
            0,
        ),
        Value::count(
            "bootstrapped.late_drop_at",
            x.trough_at as u64,
            "update",
            "where that fall bottoms out",
        ),
    ]);
    values.extend(settings([("window.critic_after", CRITIC_AFTER as f64)]));
    values.extend([
        seed_mean("corrected.critic_after_500", &x.c_crit, "squared return", 0),
        seed_mean(
            "bootstrapped.critic_after_500",
            &x.b_crit,
            "squared return",
            0,
        ),
    ]);
    values.extend(
        x.counts()
            .map(|(name, k)| seed_count(name, k, x.n, "seeds")),
    );
    let (p, sign_flip) = (
        |a, b| paired_greater(a, b).p,
        "exact sign-flip test by seed, one-sided",
    );
    let min_p = "1 / 2^n: the smallest one-sided p of an exact sign-flip test over n seeds";
    values.extend(plain([
        ("corrected.eval_vs_faithful_p", p(c, f), "", sign_flip, 3),
        (
            "bootstrapped.eval_vs_corrected_p",
            p(b, c),
            "",
            sign_flip,
            3,
        ),
        (
            "bootstrapped.tail_vs_corrected_p",
            p(&x.b_tail, &x.c_tail_reward),
            "",
            sign_flip,
            3,
        ),
        ("min_paired_p", 0.5f64.powi(x.n as i32), "", min_p, 3),
        (
            "faithful.adv_sum_bound",
            ADV_BOUND,
            "",
            "a thousandth of one normalised advantage's spread",
            3,
        ),
    ]));
    let over = "count over every update of every faithful seed";
    values.push(
        Value::count(
            "faithful.adv_sum_over_bound",
            x.adv_over as u64,
            "updates",
            over,
        )
        .with_n(x.adv_n),
    );
}

/// The values the page's tables show: each variant's updates, and the chapter's printed
/// trace beside our faithful and corrected seeds (mean, lowest and highest at that update;
/// NaN past a shorter run's last update).
fn table_values(cfg: &Config, runs: &[Runs], values: &mut Vec<Value>) {
    for v in VARIANTS {
        let name = format!("{}.updates", v.key());
        values.push(Value::count(
            &name,
            v.updates(cfg) as u64,
            "updates",
            "setting",
        ));
    }
    let printed = "the chapter's printed row";
    for &(u, cr, ce) in &CHAPTER_TRACE {
        let row = |name: &str| format!("trace.{u}.{name}");
        values.push(Value::count(&row("update"), u as u64, "update", printed));
        values.extend(plain([
            (&row("chapter_reward"), cr, "reward per episode", printed, 2),
            (&row("chapter_entropy"), ce, "nats", printed, 2),
        ]));
        for (v, r) in [
            (Variant::Faithful, &runs[0]),
            (Variant::Corrected, &runs[2]),
        ] {
            for (what, m, unit, d) in [
                ("reward", &r.reward, "reward per episode", 1),
                ("entropy", &r.entropy, "nats", 2),
            ] {
                let xs = at(m, u).filter(|xs| !xs.is_empty());
                let (mean, lo, hi) = xs.map_or((f64::NAN, f64::NAN, f64::NAN), |xs| {
                    (
                        stats::mean(&xs),
                        stats::quantile(&xs, 0.0),
                        stats::quantile(&xs, 1.0),
                    )
                });
                let name = |end: &str| row(&format!("{}.{what}{end}", v.key()));
                values.extend(plain([
                    (&name(""), mean, unit, "mean over seeds at this update", d),
                    (&name("_min"), lo, unit, "lowest seed at this update", d),
                    (&name("_max"), hi, unit, "highest seed at this update", d),
                ]));
            }
        }
    }
}

/// Every setting the page tests against the best trivial baseline: the four of the chapter's
/// variants (Holm-adjusted p) and `zoo-gamma` (its own p).
const SETTINGS_VS_BASELINE: [&str; 5] = [
    "faithful",
    "returns_fixed",
    "corrected",
    "bootstrapped",
    "zoo_gamma",
];

/// How many of [`SETTINGS_VS_BASELINE`] are not shown above the best trivial baseline: their
/// `<setting>_vs_baseline.p` not below [`ALPHA`], the same verdict as each one's own claim (a
/// missing p counts as not shown).
fn not_above_baseline(values: &[Value]) -> usize {
    (SETTINGS_VS_BASELINE.iter())
        .map(|k| estimate(values, &format!("{k}_vs_baseline.p")))
        .filter(|p| p.is_nan() || *p >= ALPHA)
        .count()
}

/// The value of `name` among `values` (NaN if none).
fn estimate(values: &[Value], name: &str) -> f64 {
    values
        .iter()
        .find(|v| v.name == name)
        .map_or(f64::NAN, |v| v.estimate)
}

/// Between `at_least` and all of `n`.
fn count(k: usize, n: usize, at_least: usize) -> Check {
    Check::count(k, n, at_least, n)
}

/// The page's checks, in the order the page states them.
fn claims(x: &Numbers, values: &[Value], vs_checks: Vec<(String, Check)>) -> Result<Vec<Claim>> {
    let ([f, _, c, b], n) = (&x.eval, x.n);
    let mut cl = Claims::new(values);
    // Holm's first step multiplies the smallest p by the number of comparisons.
    let smallest = 0.5f64.powi(n as i32) * x.counts().len() as f64;
    cl.check(
        "seeds_can_decide",
        Check::compare(smallest, Rel::Less, ALPHA),
    );
    // Where the observed gaps fall against what ten seeds detect depends on the draw of seeds:
    // the page writes a sentence for either side.
    let below_mdd = |pair: &str| {
        let mdd = estimate(values, &format!("power.{pair}.eval.mdd"));
        Check::compare(
            estimate(values, &format!("{pair}.eval_gap")),
            Rel::Less,
            mdd,
        )
    };
    cl.either(
        "corrected_gap_below_mdd",
        below_mdd("corrected_vs_faithful"),
    );
    cl.check(
        "bootstrapped_gap_below_mdd",
        below_mdd("bootstrapped_vs_corrected"),
    );
    // A majority of the printed rows: "fails the way the chapter's did".
    cl.check(
        "faithful_like_chapter",
        count(x.rew_inside, x.rows, x.rows / 2 + 1),
    );
    let rising = wins(&x.f_ent_late, &x.f_ent_early);
    cl.check("faithful_entropy_path", Check::all(rising, n));
    cl.check(
        "faithful_faster_than_chapter",
        count(x.ent_below, x.rows, x.rows / 2 + 1),
    );
    cl.check("faithful_adv_sum_tiny", Check::none(x.adv_over, x.adv_n));
    let (value, reference) = (stats::mean(&x.f_tail_actor), stats::mean(&x.beta_h));
    cl.check(
        "faithful_actor_loss_is_entropy",
        Check::exact(value, reference, 0.01),
    );
    cl.check(
        "returns_fixed_entropy_faster",
        Check::greater(&x.rf_ent, &x.f_ent_200, true),
    );
    cl.check(
        "corrected_entropy_falls",
        Check::greater(&x.c_first, &x.c_last, true),
    );
    // "below the lowest faithful seed" in some seeds: at least one.
    cl.check("corrected_mixed_seeds", count(x.below_faithful, n, 1));
    cl.check("corrected_eval_better", Check::greater(c, f, true));
    // An RMS error above 100 in return units; the bound is the one this claim had before it
    // moved to the page, and no outside source for it is recorded.
    let rmse = stats::mean(&x.c_critic_1000).sqrt();
    cl.check(
        "corrected_critic_slow",
        Check::compare(rmse, Rel::Greater, 100.0),
    );
    let p = |a, b| paired_greater(a, b).p;
    cl.check(
        "bootstrapped_eval",
        Check::compare(p(b, c), Rel::AtLeast, ALPHA),
    );
    let tail_p = p(&x.b_tail, &x.c_tail_reward);
    cl.check(
        "bootstrapped_tail_reward",
        Check::compare(tail_p, Rel::AtLeast, ALPHA),
    );
    let passed = x.b_tail.iter().filter(|&&r| r > THRESHOLD).count();
    cl.check("bootstrapped_threshold", count(passed, n, 1));
    cl.check(
        "bootstrapped_unstable",
        Check::compare(x.drop, Rel::Greater, 300.0),
    );
    cl.check(
        "bootstrapped_critic_better",
        Check::greater(&x.c_crit, &x.b_crit, true),
    );
    // Whether each variant beats the best trivial baseline: the page has a sentence for either
    // verdict.
    for (id, check) in vs_checks {
        cl.either(&id, check);
    }
    let above = SETTINGS_VS_BASELINE.len() - not_above_baseline(values);
    cl.either(
        "no_setting_beats_baseline",
        Check::none(above, SETTINGS_VS_BASELINE.len()),
    );
    cl.finish()
}

/// What `tools/peers/reinforce_torch.py` (the chapter's loop in PyTorch) printed on its first
/// update: the shapes the actor loss multiplies and the sum of the normalised advantages.
#[derive(Debug, Clone, serde::Deserialize)]
struct TorchFirstUpdate {
    /// `log_probs`' shape, `[n, 1]`.
    log_probs_shape: Vec<usize>,
    /// The advantages' shape, `[n]`.
    advantages_shape: Vec<usize>,
    /// The shape of their product, which broadcasts to `[n, n]`.
    product_shape: Vec<usize>,
    /// The sum of the normalised advantages (float32, PyTorch's summation order).
    advantages_sum: f64,
}

/// The peer's printout as the file holds it.
#[derive(Debug, Clone, serde::Deserialize)]
struct TorchPrintout {
    first_update: TorchFirstUpdate,
}

/// The peer's printed shapes and sum as page values (`torch.*`); returns the printout.
fn torch_values(values: &mut Vec<Value>) -> Result<TorchFirstUpdate> {
    let p = crate::section::peer::printout::<TorchPrintout>("13.8.2-reinforce")?;
    let (t, what) = (p.facts.first_update, format!("printed by `{}`", p.command));
    let dim = |xs: &[usize], i: usize| xs.get(i).map_or(f64::NAN, |&x| x as f64);
    values.extend(plain([
        (
            "torch.log_probs_rows",
            dim(&t.log_probs_shape, 0),
            "",
            &what,
            0,
        ),
        (
            "torch.advantages_len",
            dim(&t.advantages_shape, 0),
            "",
            &what,
            0,
        ),
        ("torch.product_rows", dim(&t.product_shape, 0), "", &what, 0),
        ("torch.product_cols", dim(&t.product_shape, 1), "", &what, 0),
        ("torch.advantages_sum", t.advantages_sum, "", &what, 1),
    ]));
    Ok(t)
}

/// "The peer's product is the n × n matrix": its two factors are `[n, 1]` and `[n]` and their
/// product `[n, n]`, for the n steps of one of our updates.
fn torch_claims(cfg: &Config, t: &TorchFirstUpdate, values: &[Value]) -> Result<Vec<Claim>> {
    let n = cfg.learner.episodes_per_update * cfg.learner.steps_per_episode;
    let shapes = [
        t.log_probs_shape == [n, 1],
        t.advantages_shape == [n],
        t.product_shape == [n, n],
    ];
    let k = shapes.iter().filter(|&&ok| ok).count();
    let mut c = Claims::new(values);
    c.check("torch_broadcast", Check::all(k, shapes.len()));
    c.finish()
}

/// The values and claims of the 13.8.2 REINFORCE page, from every update of every run
/// (`progress.csv`, `losses.csv`), the per-seed records, the trivial baselines
/// (`baselines.csv`) and the chapter's printed rows.
fn derive(d: &Data<'_, ReinforcePendulum>) -> Result<Derived> {
    let runs = read_runs(d)?;
    let x = Numbers::of(&d.config, &runs);
    // The trivial baselines under the same evaluation, on the same seeds.
    let rows: Vec<Baseline> = tables::read(d.section, "baselines")?;
    let seeds: Vec<u64> = d
        .runs
        .iter()
        .filter(|r| r.variant == Variant::Corrected)
        .map(|r| r.seed)
        .collect();
    let trivial = Baselines::of_rows(
        rows.iter()
            .map(|r| (r.policy.as_str(), r.seed, r.eval_return)),
        &seeds,
    )?;
    let sides = zoo_a2c::Sides::read(d)?;
    let mut values = setting_values(&d.config);
    values.extend(zoo_a2c::values(&sides, d, &trivial));
    variant_values(&runs, &mut values);
    chapter_values(&x, &mut values);
    window_values(&x, &mut values);
    let vs_checks = comparison_values(&x, &trivial, &mut values);
    seed_values(&x, &mut values);
    table_values(&d.config, &runs, &mut values);
    let profile = super::common::profile_figure(
        "profile",
        "REINFORCE variants on Pendulum-v1: performance profile of the deterministic evaluation",
        "deterministic return per 200-step episode",
        &scores(&x),
    )?;
    let torch = torch_values(&mut values)?;
    let mut claims = claims(&x, &values, vs_checks)?;
    claims.extend(torch_claims(&d.config, &torch, &values)?);
    claims.extend(zoo_a2c::claims(&sides, d, &trivial, &values)?);
    Ok(Derived {
        values,
        claims,
        figures: vec![profile],
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn zero_updates_is_an_error() {
        let cfg = Config {
            updates: 0,
            ..Config::for_scale(Scale::Smoke)
        };
        assert!(run_one(Variant::Corrected, 0, &cfg).is_err());
    }

    #[test]
    fn variants_differ_only_in_their_flags() {
        let cfg = Config::for_scale(Scale::Full);
        let f = Variant::Faithful.learner(&cfg).unwrap();
        assert!(!f.per_episode_returns && !f.per_step_products);
        let r = Variant::ReturnsFixed.learner(&cfg).unwrap();
        assert!(r.per_episode_returns && !r.per_step_products);
        let c = Variant::Corrected.learner(&cfg).unwrap();
        assert!(c.per_episode_returns && c.per_step_products && !c.bootstrap_cut);
        let b = Variant::Bootstrapped.learner(&cfg).unwrap();
        assert!(b.per_episode_returns && b.per_step_products && b.bootstrap_cut);
        // zoo-gamma is bootstrapped with its own discount, and nothing else.
        let z = Variant::ZooGamma.learner(&cfg).unwrap();
        assert_eq!(
            z,
            ReinforceConfig {
                gamma: cfg.zoo_gamma,
                ..b.clone()
            }
        );
        assert_ne!(z.gamma, b.gamma);
        assert_eq!(Variant::ZooGamma.updates(&cfg), cfg.updates_zoo_gamma);
        // The reference is another learner: no REINFORCE settings, and run_one refuses it.
        assert!(Variant::ZooA2c.learner(&cfg).is_none());
        assert!(run_one(Variant::ZooA2c, 0, &Config::for_scale(Scale::Smoke)).is_err());
    }

    #[test]
    fn ppo_is_evaluated_under_this_pages_protocol_with_its_episode_count() {
        // 13.8.2-ppo's second evaluation is this page's (same function, same stream); its
        // episode count is a setting of that section, which must be this page's.
        for scale in [Scale::Full, Scale::Smoke] {
            let ppo = super::super::s13_08_2_ppo::Config::for_scale(scale);
            assert_eq!(
                ppo.reinforce_eval_episodes,
                Config::for_scale(scale).eval_episodes
            );
        }
        // The protocol is the one the trivial baselines ran under: zero torque through
        // `evaluate` gives baselines.csv's numbers.
        let cfg = Config::for_scale(Scale::Full);
        let all = crate::deep::baselines::evaluate_all(Pendulum::new, &[0, 3], "eval-env", 10);
        let zero: Vec<_> = all
            .unwrap()
            .into_iter()
            .filter(|e| e.policy == "zero_torque")
            .collect();
        assert_eq!(zero.len(), 2);
        for e in zero {
            let ours = evaluate(cfg.eval_episodes, e.seed, |_| Ok(0.0)).unwrap();
            assert_eq!(ours.to_bits(), e.mean_return().to_bits());
        }
    }

    #[test]
    fn the_variant_column_keeps_its_names() {
        for v in VARIANTS {
            assert_eq!(crate::section::variant_name(v).unwrap(), v.name());
        }
    }
}
