//! 13.8.3: the chapter's advantage actor-critic on MountainCar-v0 ([`crate::deep::a2c`]).
//!
//! The chapter's loop: shared trunk 2-256-256 (ReLU), logits and value heads, RMSprop lr 7e-4,
//! γ = 0.99, GAE λ = 0.95, value coefficient 0.5, entropy coefficient 0.01, shaping
//! +10·|velocity| per step, the running state normaliser merged after every episode, one update
//! per episode of at most 200 steps, 8,000 episodes. Variants, one seed set for all:
//! `faithful` (the chapter's `returns = advantages + values` with `values` attached, which
//! leaves the value head without gradient), `corrected` (the critic's target detached) and
//! `shielded-trunk` (`corrected` with the critic's gradient stopped at the value head, so the
//! trunk learns from the actor alone, as in `faithful`, while GAE gets a trained baseline).
//! A fourth, `zoo`, is a reference: rl-baselines3-zoo's MountainCar-v0 settings for
//! stable-baselines3's A2C (16 envs behind VecNormalize, 1M env steps) on
//! [`crate::deep::a2c_vec`], set beside stable-baselines3's own runs ([`zoo`]).
//! After training, every run's greedy policy (argmax of the logits, normaliser frozen) drives
//! [`Config::eval_episodes`] episodes of MountainCar-v0 with its 200-step limit.
//!
//! The section is an [`Experiment`]: a run's record is its goal counts, greedy evaluation and
//! value head's change (`per_seed.csv`); its episodes are the curves, which the reduction
//! writes whole (`curves.csv`, and `zoo_episodes.csv` for the reference, whose episodes end in
//! 16 envs at once) and the derivation reads back typed ([`Episode`]).

use super::Scale;
use super::baselines::{Baselines, beats_each};
use super::common::{seed_count, seed_mean, seed_share};
use crate::deep::a2c::{A2c, A2cConfig, EpisodeStats};
use crate::deep::a2c_vec::{A2cVecConfig, FinishedEpisode};
use crate::pages::methods::MethodRow;
use crate::pages::threshold;
use crate::report::claims::{Check, Claim, Claims};
use crate::report::plot::{self, Series};
use crate::report::values::Value;
use crate::report::{Report, Table};
use crate::results::Derived;
use crate::section::fold::ByVariant;
use crate::section::page::Page;
use crate::section::spooled::Spooled;
use crate::section::{Data, Experiment, Reduction, Seeded, Start, tables};
use crate::stats::{CurveBands, interval::wilson};
use crate::{Error, Result, rng, stats};
use serde::{Deserialize, Serialize};

pub mod zoo;

/// The chapter's printed trace: (episode, shaped return of that episode).
#[rustfmt::skip]
pub const CHAPTER_TRACE: [(usize, f64); 8] = [(0, -193.33), (1000, -169.89), (2000, -156.38),
    (3000, -151.15), (4000, -174.38), (5000, -180.46), (6800, -96.53), (7900, -174.74)];

/// The variants, in report order; the serde name is the `variant` column's cell.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Variant {
    /// The chapter's loop (critic without gradient).
    Faithful,
    /// The critic's target detached.
    Corrected,
    /// The target detached and the critic's gradient kept out of the trunk.
    ShieldedTrunk,
    /// The reference: rl-baselines3-zoo's settings on stable-baselines3's A2C ([`Config::zoo`]).
    Zoo,
}

/// The chapter's variants.
pub const VARIANTS: [Variant; 3] = [
    Variant::Faithful,
    Variant::Corrected,
    Variant::ShieldedTrunk,
];

/// Every variant the section runs: the chapter's, then the reference (last, so every chapter
/// variant's rows keep their place).
pub const ALL: [Variant; 4] = [
    Variant::Faithful,
    Variant::Corrected,
    Variant::ShieldedTrunk,
    Variant::Zoo,
];

impl Variant {
    /// Name used in files and tables (the serde name).
    pub fn name(self) -> &'static str {
        ["faithful", "corrected", "shielded-trunk", "zoo"][self as usize]
    }

    /// The variant's key in value names.
    fn key(self) -> &'static str {
        ["faithful", "corrected", "shielded_trunk", "zoo"][self as usize]
    }

    /// The learner a chapter variant trains: the chapter's settings with the variant's critic
    /// graph (the reference trains [`Config::zoo`] on another learner, [`zoo::run_one`]).
    pub fn learner(self, cfg: &Config) -> A2cConfig {
        A2cConfig {
            detach_target: self != Variant::Faithful,
            critic_into_trunk: self != Variant::ShieldedTrunk,
            ..cfg.learner.clone()
        }
    }
}

/// The settings of 13.8.3, serialized whole as the summary's `config` and read back typed.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Config {
    /// The chapter's learner (each variant sets the critic's graph, [`Variant::learner`]).
    pub learner: A2cConfig,
    /// Training episodes per run.
    pub episodes: usize,
    /// Seeds per variant.
    pub seeds: usize,
    /// Greedy evaluation episodes per run.
    pub eval_episodes: usize,
    /// The last this-many training episodes make the "recent success" share.
    pub tail: usize,
    /// Moving-average window of the figures (episodes).
    pub smooth: usize,
    /// The `zoo` reference's settings: rl-baselines3-zoo's MountainCar-v0 entry for A2C.
    pub zoo: A2cVecConfig,
}

/// This section's rows of the 13.10.1 method table.
pub const METHODS: &[MethodRow] = &[
    row("A2C (faithful)", "faithful.greedy_success", "faithful"),
    row("A2C (corrected)", "corrected.greedy_success", "corrected"),
    zoo_row(),
];

/// The reference's row: its greedy success rate, and the env steps (of all its envs together)
/// each seed takes until its 100-episode share of finished episodes reaching the flag is one
/// half.
#[rustfmt::skip]
const fn zoo_row() -> MethodRow {
    let smoothed = ("reached_goal", "share reaching the flag, 100-episode mean");
    let curve = threshold::Spec::per_seed(zoo::EPISODES, threshold::Steps::Column("step"),
        smoothed, 100, threshold::Reach::AtLeast(0.5));
    MethodRow::new("A2C, rl-baselines3-zoo's settings (reference)",
        ["model-free", "actor-critic", "on-policy"],
        "greedy success rate, 100 evaluation episodes", "zoo.greedy_success", curve)
}

/// A variant's row of the method table: its greedy success rate (no reference), and the steps
/// each seed takes until its 100-episode share reaching the flag is one half.
#[rustfmt::skip]
const fn row(method: &'static str, value: &'static str, variant: &'static str) -> MethodRow {
    let smoothed = ("reached_goal", "share reaching the flag, 100-episode mean");
    let curve = threshold::Spec::per_seed("curves", threshold::Steps::NegCumSum("env_return"),
        smoothed, 100, threshold::Reach::AtLeast(0.5));
    MethodRow::new(method, ["model-free", "actor-critic", "on-policy"],
        "greedy success rate, 100 evaluation episodes", value, curve.only("variant", variant))
}

impl Config {
    /// `Full`: the chapter's network and settings and its 8,000 episodes per run, 10 seeds per
    /// variant. `Smoke`: 2 seeds, 4 episodes of at most 40 steps, a 16-wide trunk, 3 evaluation
    /// episodes. The reference takes the zoo's settings at both scales, `Smoke` with 4,000
    /// env steps (50 updates, the first episodes ending after 3,200).
    pub fn for_scale(scale: Scale) -> Self {
        let (learner, smoke_learner) = (A2cConfig::chapter(), A2cConfig::chapter());
        let full = Config {
            learner,
            episodes: 8000,
            seeds: 10,
            eval_episodes: 100,
            tail: 500,
            smooth: 100,
            zoo: A2cVecConfig::zoo_mountain_car(),
        };
        let smoke = Config {
            learner: A2cConfig {
                hidden: 16,
                max_steps: 40,
                ..smoke_learner
            },
            episodes: 4,
            seeds: 2,
            eval_episodes: 3,
            tail: 2,
            smooth: 2,
            zoo: A2cVecConfig {
                total_timesteps: 4_000,
                ..A2cVecConfig::zoo_mountain_car()
            },
        };
        scale.pick(full, smoke)
    }

    fn validate(&self) -> Result<()> {
        let (field, reason) =
            if [self.episodes, self.eval_episodes, self.tail, self.smooth].contains(&0) {
                (
                    "episodes",
                    "episodes, eval_episodes, tail and smooth must be > 0".into(),
                )
            } else if self.tail > self.episodes {
                let why = format!("tail {} exceeds episodes {}", self.tail, self.episodes);
                ("tail", why)
            } else {
                return Ok(());
            };
        Err(Error::InvalidConfig { field, reason })
    }
}

/// One run's numbers: a row of `per_seed.csv` after `variant` and `seed`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Record {
    /// Training episodes among the last [`Config::tail`] that reach the flag.
    pub tail_goal_episodes: usize,
    /// Training episodes that reach the flag, all of them.
    pub training_episodes_reaching_goal: usize,
    /// Greedy evaluation episodes that reach the flag.
    pub greedy_successes: usize,
    /// Mean steps of the greedy evaluation episodes.
    pub greedy_mean_steps: f64,
    /// The largest |change| of any value-head parameter over training (0 where the head
    /// received no gradient).
    pub value_head_max_change: f64,
}

/// Every training episode of one run: a chapter variant's, one env's episodes in order, or the
/// reference's, finished in 16 envs at once.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum Curves {
    /// A chapter variant's episodes.
    Chapter(Vec<EpisodeStats>),
    /// The reference's finished episodes.
    Zoo(Vec<FinishedEpisode>),
}

/// Trains and evaluates one run of `variant` from run seed `seed`: its record and every
/// training episode.
pub fn run_one(variant: Variant, seed: u64, cfg: &Config) -> Result<(Record, Curves)> {
    cfg.validate()?;
    if variant == Variant::Zoo {
        let (record, episodes) = zoo::run_one(seed, cfg)?;
        return Ok((record, Curves::Zoo(episodes)));
    }
    let mut learner = A2c::new(&variant.learner(cfg), &mut rng::stream(seed, "init"))?;
    let v0 = learner.value.params().to_vec();
    let (mut env_rng, mut policy_rng) = (rng::stream(seed, "env"), rng::stream(seed, "policy"));
    let mut episodes = Vec::with_capacity(cfg.episodes);
    for e in 0..cfg.episodes {
        episodes.push(learner.train_episode(e as u64, &mut env_rng, &mut policy_rng)?);
    }
    let moved = learner.value.params().iter().zip(&v0);
    let value_head_max_change = moved
        .map(|(a, b)| f64::from((a - b).abs()))
        .fold(0.0, f64::max);
    let eval = learner.evaluate(cfg.eval_episodes, &mut rng::stream(seed, "eval-env"))?;
    let reached = |es: &[EpisodeStats]| es.iter().filter(|e| e.reached_goal).count();
    let steps: Vec<f64> = eval.iter().map(|e| f64::from(e.0)).collect();
    let record = Record {
        tail_goal_episodes: reached(&episodes[episodes.len() - cfg.tail..]),
        training_episodes_reaching_goal: reached(&episodes),
        greedy_successes: eval.iter().filter(|e| e.1).count(),
        greedy_mean_steps: stats::mean(&steps),
        value_head_max_change,
    };
    Ok((record, Curves::Chapter(episodes)))
}

/// 13.8.3 as an experiment of the section contract.
pub struct A2cMountainCar;

impl Experiment for A2cMountainCar {
    const ID: &'static str = "13.8.3";
    const TITLE: &'static str = "A2C on MountainCar-v0 (13.8.3)";
    type Config = Config;
    type Variant = Variant;
    type Record = Record;
    /// Every training episode: the reduction writes them and folds the figures' bands.
    type Curves = Curves;
    type Exact = ();
    type Reduction = Folds;
    const VARIANTS: &'static [Variant] = &ALL;

    fn config(scale: Scale) -> Config {
        Config::for_scale(scale)
    }
    fn validate(config: &Config) -> Result<()> {
        config.validate()
    }
    fn run_seed(cfg: &Config, variant: Variant, seed: u64) -> Result<(Record, Self::Curves)> {
        run_one(variant, seed, cfg)
    }
    fn derive(d: &Data<'_, Self>) -> Result<Derived> {
        derive(d)
    }
}

impl Start<Config> for Folds {
    fn start(cfg: &Config) -> Folds {
        let curves = Spooled::new(CURVES);
        let (first, seeds, smooth, bands) = (None, Vec::new(), cfg.smooth, ByVariant::default());
        let zoo = ZooFold {
            episodes: Spooled::new(zoo::EPISODES),
            band: None,
            budget: cfg.zoo.total_timesteps,
            n_envs: cfg.zoo.n_envs,
        };
        Folds {
            curves,
            first,
            seeds,
            smooth,
            bands,
            zoo,
        }
    }
}

/// One training episode of one run: a row of `curves.csv`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Episode {
    /// The variant.
    pub variant: Variant,
    /// The run seed.
    pub seed: u64,
    /// The episode's index, from 0.
    pub episode: usize,
    /// Its shaped return (what the chapter prints).
    pub shaped_return: f64,
    /// Its return in MountainCar-v0's own rewards, −(steps taken).
    pub env_return: f64,
    /// Whether it reached the flag.
    pub reached_goal: bool,
}

/// The table of every training episode of every run.
const CURVES: &str = "curves";

/// Figures plot at most ~2,000 points per series: with 8,000 episodes the SVGs would otherwise
/// be several times larger for no visible detail (the moving average is 100 episodes wide).
const MAX_PLOTTED_POINTS: usize = 2000;

/// One seed's figure curve: the `w`-episode moving average of `f`, thinned to at most
/// [`MAX_PLOTTED_POINTS`] points, and the stride between kept episodes.
fn thinned(es: &[EpisodeStats], f: fn(&EpisodeStats) -> f64, w: usize) -> (Vec<f64>, usize) {
    let smooth = stats::moving_average(&es.iter().map(f).collect::<Vec<_>>(), w);
    let stride = smooth.len().div_ceil(MAX_PLOTTED_POINTS).max(1);
    (smooth.into_iter().step_by(stride).collect(), stride)
}

/// The fold of 13.8.3's runs: every chapter episode into the curves table, each chapter
/// variant's smoothed shaped return and goal share into their bands (with the thinning's
/// stride), the reference's runs into their own ([`ZooFold`]), and the seeds the trivial
/// baselines are evaluated on.
pub struct Folds {
    curves: Spooled,
    first: Option<Variant>,
    seeds: Vec<u64>,
    smooth: usize,
    bands: ByVariant<Variant, (), ([CurveBands; 2], usize)>,
    zoo: ZooFold,
}

/// The fold of the reference's runs: every finished episode into `zoo_episodes.csv`, and each
/// run's return by env step ([`zoo::by_step`]) into the band of its figure.
struct ZooFold {
    episodes: Spooled,
    band: Option<CurveBands>,
    /// The reference's env-step budget.
    budget: u64,
    /// The envs it steps together.
    n_envs: usize,
}

impl ZooFold {
    fn add(&mut self, seed: u64, episodes: &[FinishedEpisode]) -> Result<()> {
        for row in zoo::ZooEpisode::rows(seed, episodes) {
            self.episodes.push(&row)?;
        }
        let floor = -f64::from(crate::env::mountain_car::MAX_EPISODE_STEPS);
        let band = match &mut self.band {
            Some(b) => b,
            None => self.band.insert(CurveBands::new()?),
        };
        band.push(&zoo::by_step(episodes, self.budget, floor))
    }

    /// The episodes' table and the return-by-step figure, when the reference ran.
    fn finish(self, report: &mut Report) -> Result<()> {
        let Some(band) = self.band else {
            return Ok(());
        };
        report.table(self.episodes.finish()?);
        let budget = self.budget as f64;
        let x = |i: usize| (i + 1) as f64 * budget / zoo::STEP_POINTS as f64;
        let mut series = super::common::bands_series(Variant::Zoo.name(), &band.finish()?, x);
        let limit = f64::from(crate::env::mountain_car::MAX_EPISODE_STEPS);
        for (_, lo, hi) in series.band.iter_mut().flatten() {
            *lo = lo.clamp(-limit, 0.0);
            *hi = hi.clamp(-limit, 0.0);
        }
        let w = zoo::STEP_WINDOW;
        let title = format!(
            "The reference (rl-baselines3-zoo's settings): training return by environment step \
             (mean of the last {w} finished episodes), mean over seeds with 95% band"
        );
        let svg = plot::line_chart(
            "A2C with rl-baselines3-zoo's settings on MountainCar-v0",
            &format!("environment step (all {} envs together)", self.n_envs),
            &format!("return (mean of the last {w} episodes)"),
            &[series],
            false,
        )?;
        report.figure("reference", &title, svg);
        Ok(())
    }
}

impl Reduction<A2cMountainCar> for Folds {
    fn add(&mut self, run: &Seeded<A2cMountainCar>, curves: Curves) -> Result<()> {
        let (variant, seed) = (run.variant, run.seed);
        let episodes = match curves {
            Curves::Chapter(episodes) => episodes,
            Curves::Zoo(episodes) => return self.zoo.add(seed, &episodes),
        };
        for (episode, st) in episodes.iter().enumerate() {
            let (shaped_return, env_return) = (st.shaped_return, st.env_return);
            let reached_goal = st.reached_goal;
            self.curves.push(&Episode {
                variant,
                seed,
                episode,
                shaped_return,
                env_return,
                reached_goal,
            })?;
        }
        // The seeds of the first variant are every variant's seeds.
        if *self.first.get_or_insert(variant) == variant {
            self.seeds.push(seed);
        }
        let w = self.smooth;
        let start = || Ok(([CurveBands::new()?, CurveBands::new()?], 0));
        self.bands
            .add(variant, (), start, |([shaped, goal], stride), _| {
                let (curve, by) = thinned(&episodes, |e| e.shaped_return, w);
                shaped.push(&curve)?;
                goal.push(&thinned(&episodes, |e| f64::from(u8::from(e.reached_goal)), w).0)?;
                *stride = by;
                Ok(())
            })
    }

    fn finish(self, cfg: &Config, report: &mut Report) -> Result<()> {
        report.table(self.curves.finish()?);
        report.table(baselines(cfg, &self.seeds)?);
        let (mut shaped, mut goal) = (Vec::new(), Vec::new());
        for k in self.bands.finish() {
            let (([s, g], stride), name) = (k.fold, k.variant.name());
            shaped.push(band(name, s, stride, (f64::NEG_INFINITY, f64::INFINITY))?);
            goal.push(band(name, g, stride, (0.0, 1.0))?);
        }
        let w = cfg.smooth;
        let title = format!(
            "Shaped return per episode ({w}-episode moving average), mean over seeds with 95% band"
        );
        let chart = plot::line_chart;
        let svg = chart(
            "A2C on MountainCar-v0",
            "episode",
            "shaped return",
            &shaped,
            false,
        )?;
        report.figure("shaped_return", &title, svg);
        let title =
            format!("Share of training episodes that reach the flag ({w}-episode moving average)");
        let svg = chart(
            "Reaching the flag",
            "episode",
            "share of episodes",
            &goal,
            false,
        )?;
        report.figure("goal_rate", &title, svg);
        self.zoo.finish(report)
    }
}

/// The mean over seeds of thinned curves with its 95% band; `bounds` clips the band (not the
/// mean) to a quantity's range: a normal interval over five seeds of a share can otherwise
/// reach below 0.
fn band(name: &str, thinned: CurveBands, stride: usize, bounds: (f64, f64)) -> Result<Series> {
    let bands = thinned.finish()?;
    let mut series = super::common::bands_series(name, &bands, |i| (i * stride) as f64);
    for (_, lo, hi) in series.band.iter_mut().flatten() {
        *lo = lo.clamp(bounds.0, bounds.1);
        *hi = hi.clamp(bounds.0, bounds.1);
    }
    Ok(series)
}

/// One trivial policy's greedy evaluation on one seed: a row of `baselines.csv`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Baseline {
    /// The policy's name.
    pub policy: String,
    /// The run seed whose evaluation stream it played.
    pub seed: u64,
    /// The share of its evaluation episodes that reach the flag.
    pub greedy_success: f64,
    /// Its mean steps per evaluation episode.
    pub greedy_mean_steps: f64,
}

/// The table of the trivial baselines.
const BASELINES: &str = "baselines";

/// The trivial baselines under this page's greedy evaluation (`baselines.csv`): the uniformly
/// random action and each constant action, each reset from every seed's own `eval-env` stream
/// for [`Config::eval_episodes`] episodes of MountainCar-v0 with its 200-step limit, as
/// [`run_one`] evaluates a trained policy; per policy and seed the share of episodes reaching
/// the flag and the mean steps, the two numbers a trained policy is scored by.
pub fn baselines(cfg: &Config, seeds: &[u64]) -> Result<Table> {
    let env = crate::env::MountainCar::new;
    let all = crate::deep::baselines::evaluate_all(env, seeds, "eval-env", cfg.eval_episodes)?;
    let row = |e: crate::deep::baselines::Evaluation| {
        let steps: Vec<f64> = e.episodes.iter().map(|x| f64::from(x.steps)).collect();
        let (greedy_success, greedy_mean_steps) = (e.terminated_share(), stats::mean(&steps));
        let (policy, seed) = (e.policy, e.seed);
        Baseline {
            policy,
            seed,
            greedy_success,
            greedy_mean_steps,
        }
    };
    tables::write(BASELINES, &all.into_iter().map(row).collect::<Vec<_>>())
}

/// One variant's runs as the derivation reads them, in seed order: the records, and from the
/// episodes the first and last at the flag and the shaped return at each episode of
/// [`CHAPTER_TRACE`] the runs reach; with the per-seed numbers the page compares.
#[derive(Default)]
struct Per<'a> {
    records: Vec<&'a Record>,
    first: Vec<Option<usize>>,
    last: Vec<Option<usize>>,
    trace: Vec<Vec<f64>>,
    /// Share of the last [`Config::tail`] training episodes at the flag.
    tail_share: Vec<f64>,
    /// Share of greedy evaluation episodes at the flag.
    greedy: Vec<f64>,
    steps: Vec<f64>,
    head: Vec<f64>,
    trained_successes: Vec<f64>,
}

impl<'a> Per<'a> {
    /// `v`'s runs: its records in `d`, its episodes in `episodes` (`curves.csv`'s order).
    fn of(d: &'a Data<'_, A2cMountainCar>, v: Variant, episodes: &[Episode]) -> Result<Per<'a>> {
        let (runs, cfg) = (d.runs.iter().filter(|r| r.variant == v), &d.config);
        let (tail, eval) = (cfg.tail as f64, cfg.eval_episodes as f64);
        let mine: Vec<&Episode> = episodes.iter().filter(|e| e.variant == v).collect();
        let mut p = Per::default();
        for (i, r) in runs.enumerate() {
            // A run's episodes are contiguous, in episode order.
            let eps = mine
                .get(i * cfg.episodes..(i + 1) * cfg.episodes)
                .unwrap_or(&[]);
            if eps.len() != cfg.episodes || eps.iter().any(|e| e.seed != r.seed) {
                let why = format!("{} seed {}: not the run of per_seed.csv", v.name(), r.seed);
                return Err(Error::format("curves.csv of 13.8.3", why));
            }
            let hits = || eps.iter().filter(|e| e.reached_goal).map(|e| e.episode);
            p.first.push(hits().next());
            p.last.push(hits().next_back());
            let shown = CHAPTER_TRACE.iter().take_while(|t| t.0 < cfg.episodes);
            p.trace
                .push(shown.map(|t| eps[t.0].shaped_return).collect());
            let rec = &r.record;
            p.tail_share.push(rec.tail_goal_episodes as f64 / tail);
            p.greedy.push(rec.greedy_successes as f64 / eval);
            p.steps.push(rec.greedy_mean_steps);
            p.head.push(rec.value_head_max_change);
            p.trained_successes
                .push(rec.training_episodes_reaching_goal as f64);
            p.records.push(rec);
        }
        Ok(p)
    }

    fn n(&self) -> usize {
        self.records.len()
    }
    /// Seeds with a training episode at the flag.
    fn reached(&self) -> usize {
        self.trained_successes.iter().filter(|&&k| k > 0.0).count()
    }
    /// Seeds whose greedy policy never reaches the flag.
    fn never_greedy(&self) -> usize {
        self.greedy.iter().filter(|&&g| g == 0.0).count()
    }
    /// The first training successes of the seeds that have one.
    fn firsts(&self) -> Vec<f64> {
        self.first.iter().flatten().map(|&x| x as f64).collect()
    }
    /// The seeds whose greedy policy reaches the flag.
    fn greedy_ok(&self) -> Vec<usize> {
        (0..self.n()).filter(|&i| self.greedy[i] > 0.0).collect()
    }
}

/// `k` of `n` episodes at the flag, with its Wilson interval.
fn wilson_share(out: &mut Page, name: &str, (k, n): (usize, usize), method: &str, digits: u8) {
    let unit = "share of episodes";
    let v = Value::interval(name, &wilson(k, n), n, unit, method, digits);
    out.values.push(v);
}

/// The settings the page quotes, from the config that ran, and MountainCar-v0's constants.
fn setting_values(cfg: &Config, out: &mut Page) {
    use crate::env::mountain_car::{MAX_EPISODE_STEPS, MAX_SPEED};
    let l = &cfg.learner;
    for (name, x) in [
        ("config.episodes", cfg.episodes as f64),
        ("config.seeds", cfg.seeds as f64),
        ("config.eval_episodes", cfg.eval_episodes as f64),
        ("config.tail_episodes", cfg.tail as f64),
        ("config.hidden", l.hidden as f64),
        // MountainCar-v0's observation (position, velocity).
        ("config.inputs", 2.0),
        ("config.max_steps", f64::from(l.max_steps)),
        ("config.smooth", cfg.smooth as f64),
        ("chapter.print_every", 100.0),
        ("config.lr", l.lr),
        ("config.gamma", l.gamma),
        ("config.lambda", l.lambda),
        ("config.vf_coef", l.vf_coef),
        ("config.ent_coef", l.ent_coef),
        ("config.velocity_bonus", l.velocity_bonus),
    ] {
        let digits = crate::section::run_config::decimals(x);
        out.number(name, x, "", "setting", digits);
    }
    let limit = f64::from(MAX_EPISODE_STEPS);
    let gym = "MountainCar-v0 (Gymnasium 1.2.3)";
    out.number("env.step_reward", -1.0, "", gym, 0);
    let kept = "MountainCar-v0's time limit (Gymnasium 1.2.3), which the greedy evaluation keeps";
    out.number("env.limit", limit, "steps", kept, 0);
    let full = format!("{gym}: every step of a full episode costs 1");
    out.number("env.timeout_return", -limit, "", &full, 0);
    out.number(
        "env.goal_position",
        crate::env::mountain_car::GOAL_POSITION,
        "",
        gym,
        1,
    );
    // The state normaliser's start, as the learner builds it.
    let norm = crate::deep::running_norm::RunningNorm::new(1);
    let start = "the state normaliser's start (the chapter's RunningMeanStd)";
    out.number("norm.initial_mean", norm.mean()[0], "", start, 0);
    out.number("norm.initial_var", norm.var()[0], "", start, 0);
    out.number("norm.initial_count", norm.count(), "", start, 4);
    let bonus = "the shaping coefficient times MountainCar-v0's speed limit";
    out.number(
        "config.bonus_max",
        l.velocity_bonus * MAX_SPEED,
        "",
        bonus,
        1,
    );
    let horizon = 1.0 / (1.0 - l.gamma * l.lambda);
    let what = "1 / (1 − γλ), the effective horizon of GAE's discounting";
    out.number("gae.horizon", horizon, "steps", what, 0);
}

/// One variant's statistics over seeds and its per-seed numbers.
fn variant_values(v: Variant, p: &Per<'_>, cfg: &Config, out: &mut Page) {
    let (key, n, share) = (v.key(), p.n(), "share of episodes");
    let name = |what: &str| format!("{key}.{what}");
    let (tail, n_eval) = (cfg.tail as f64, cfg.eval_episodes as f64);
    let pooled_k: f64 = p.tail_share.iter().map(|x| x * tail).sum::<f64>().round();
    let pooled_greedy: f64 = p.greedy.iter().map(|x| x * n_eval).sum::<f64>().round();
    out.values
        .push(seed_share(&name("tail_share"), &p.tail_share, share, 2));
    let pooled = "pooled over the seeds' last episodes (not an interval over seeds)";
    let tail_pooled = pooled_k / (tail * n as f64);
    out.number(&name("tail_share_pooled"), tail_pooled, share, pooled, 3);
    out.values
        .push(seed_share(&name("greedy_success"), &p.greedy, share, 2));
    let what = "greedy evaluation episodes reaching the flag, pooled over seeds";
    let greedy = Value::count(
        &name("greedy_successes_pooled"),
        pooled_greedy as u64,
        "episodes",
        what,
    );
    out.values.push(greedy.with_n(cfg.eval_episodes * n));
    out.values
        .push(seed_mean(&name("greedy_steps"), &p.steps, "steps", 0));
    let (lo, hi) = (stats::quantile(&p.head, 0.0), stats::quantile(&p.head, 1.0));
    out.number(&name("head_change_min"), lo, "", "smallest over seeds", 2);
    out.number(&name("head_change_max"), hi, "", "largest over seeds", 2);
    for i in 0..n {
        let seed = |what: &str| format!("{key}.seed{i}.{what}");
        out.number(&seed("tail_share"), p.tail_share[i], share, "one seed", 2);
        let what = "training episodes reaching the flag";
        let k = p.records[i].training_episodes_reaching_goal;
        out.count(&seed("training_successes"), k, None, "episodes", what);
        // NaN where the seed never reaches the flag.
        let first = p.first[i].map_or(f64::NAN, |f| f as f64);
        let what = "first training episode reaching the flag";
        out.number(&seed("first_success"), first, "episode", what, 0);
    }
}

/// Adds `name`: `k` of the `n` seeds.
fn seeds(out: &mut Page, name: &str, k: usize, n: usize) {
    out.values.push(seed_count(name, k, n, "seeds"));
}

/// Adds `name`: the training episode `e` (an index, not a count).
fn episode(out: &mut Page, name: &str, e: usize, what: &str) {
    out.count(name, e, None, "episode", what);
}

/// The counts over seeds the sentences quote: when the faithful seeds first succeed, which
/// seeds reach the flag, the corrected seeds' late successes, the shielded runs' few.
fn count_values(per: &[Per<'_>], cfg: &Config, out: &mut Page) {
    let (f, c0, sh) = (&per[0], &per[1], &per[2]);
    let (n, firsts) = (f.n(), f.firsts());
    let [min, max] = [0.0, 1.0].map(|q| stats::quantile(&firsts, q) as usize);
    episode(
        out,
        "faithful.first_success_min",
        min,
        "earliest first success over seeds",
    );
    episode(
        out,
        "faithful.first_success_max",
        max,
        "latest first success over seeds",
    );
    seeds(out, "faithful.seeds_reaching", f.reached(), n);
    let unchanged = f.head.iter().filter(|&&h| h == 0.0).count();
    seeds(out, "faithful.head_unchanged_seeds", unchanged, n);
    seeds(out, "corrected.never_greedy_seeds", c0.never_greedy(), n);
    // Corrected seed 0: from its first success on, how many episodes reach the flag.
    let after = cfg.episodes - c0.first[0].unwrap_or(cfg.episodes);
    let what = "episodes from corrected seed 0's first success to the end";
    out.count(
        "corrected.seed0.episodes_from_first",
        after,
        None,
        "episodes",
        what,
    );
    seeds(out, "shielded_trunk.seeds_reaching", sh.reached(), n);
    let k = sh.trained_successes.iter().sum::<f64>() as usize;
    let what = "training episodes reaching the flag, all seeds";
    out.count(
        "shielded_trunk.training_successes",
        k,
        None,
        "episodes",
        what,
    );
    let last = sh.last.iter().flatten().max().copied().unwrap_or(0);
    episode(
        out,
        "shielded_trunk.last_success",
        last,
        "latest training success over seeds",
    );
}

/// The paired tests between faithful and corrected, the corrected seeds that succeed, the
/// spread of the faithful seeds, rliable's view of the goal share and what the paired tests
/// can detect.
fn comparison_values(per: &[Per<'_>], out: &mut Page) {
    use super::common::{detectable_values, power_settings, rliable_values};
    let (f, c0, share) = (&per[0], &per[1], "share of episodes");
    let p = |a: &[f64], b: &[f64]| crate::stats::onesided::paired_greater(a, b).p;
    let test = "exact sign-flip test, one-sided, faithful vs corrected by seed";
    out.number(
        "compare.tail_share_p",
        p(&f.tail_share, &c0.tail_share),
        "",
        test,
        3,
    );
    out.number("compare.greedy_p", p(&f.greedy, &c0.greedy), "", test, 4);
    let smallest = "1 / 2^n, the smallest p of an exact sign-flip test over n pairs";
    out.number("compare.min_p", 0.5f64.powi(f.n() as i32), "", smallest, 3);
    let ok = c0.greedy_ok();
    seeds(out, "corrected.greedy_seeds", ok.len(), f.n());
    let late = ok.iter().filter_map(|&i| c0.first[i]).min();
    let what =
        "earliest first training success of the corrected seeds whose greedy policy succeeds";
    let late = late.map_or(f64::NAN, |e| e as f64);
    out.number("corrected.late_first_success", late, "episode", what, 0);
    let [lo, hi] = [0.0, 1.0].map(|q| stats::quantile(&f.tail_share, q));
    out.number("faithful.tail_share_min", lo, share, "lowest seed", 2);
    out.number("faithful.tail_share_max", hi, share, "highest seed", 2);
    let pairs = [("faithful", "corrected"), ("faithful", "shielded_trunk")];
    out.values
        .extend(rliable_values(&scores(per), &pairs, share, 2));
    out.values.extend(power_settings());
    let diff = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(x, y)| x - y).collect::<Vec<f64>>();
    for (key, a, b) in [
        ("tail_share", &f.tail_share, &c0.tail_share),
        ("greedy", &f.greedy, &c0.greedy),
    ] {
        let key = format!("faithful_vs_corrected.{key}");
        out.values
            .extend(detectable_values(&key, &diff(a, b), share, 2));
    }
}

/// The goal share over the last training episodes as rliable's scores, in [`VARIANTS`] order.
fn scores<'a>(per: &'a [Per<'_>]) -> Vec<super::common::Scores<'a>> {
    let score = |(v, p): (&Variant, &'a Per<'_>)| super::common::Scores {
        key: v.key(),
        per_seed: &p.tail_share,
    };
    VARIANTS.iter().zip(per).map(score).collect()
}

/// The cells of the page's tables that no sentence quotes: per variant the pooled shares with
/// their Wilson intervals, per seed its shares, steps and head change, and the chapter's
/// printed episodes beside ours, with each variant's mean and range over seeds.
fn table_values(per: &[Per<'_>], cfg: &Config, out: &mut Page) {
    for (v, p) in VARIANTS.iter().zip(per) {
        let (key, n) = (v.key(), p.n());
        let sum = |f: fn(&Record) -> usize| p.records.iter().map(|&r| f(r)).sum::<usize>();
        let pooled = "pooled over seeds, Wilson 95%";
        let tail_k = (sum(|r| r.tail_goal_episodes), cfg.tail * n);
        wilson_share(out, &format!("{key}.tail_goal_pooled"), tail_k, pooled, 3);
        let eval_k = (sum(|r| r.greedy_successes), cfg.eval_episodes * n);
        wilson_share(out, &format!("{key}.greedy_pooled"), eval_k, pooled, 3);
        for (i, r) in p.records.iter().enumerate() {
            let seed = |what: &str| format!("{key}.seed{i}.{what}");
            let one = "one seed, Wilson 95%";
            wilson_share(
                out,
                &seed("tail_goal"),
                (r.tail_goal_episodes, cfg.tail),
                one,
                3,
            );
            let greedy = (r.greedy_successes, cfg.eval_episodes);
            wilson_share(out, &seed("greedy"), greedy, one, 2);
            let steps = r.greedy_mean_steps;
            out.number(&seed("greedy_steps"), steps, "steps", "one seed", 1);
            let head = r.value_head_max_change;
            out.number(&seed("head_change"), head, "", "one seed", 3);
        }
    }
    let shown = per[0].trace.first().map_or(0, Vec::len);
    for (t, &(e, chapter)) in CHAPTER_TRACE.iter().enumerate().take(shown) {
        let printed = "the chapter's printed shaped return of that episode";
        out.number(&format!("trace.e{e}.chapter"), chapter, "", printed, 1);
        for (v, p) in VARIANTS.iter().zip(per) {
            let xs: Vec<f64> = p.trace.iter().map(|r| r[t]).collect();
            let lo = xs.iter().copied().fold(f64::INFINITY, f64::min);
            let hi = xs.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            let name = |what: &str| format!("trace.e{e}.{}.{what}", v.key());
            out.number(&name("mean"), stats::mean(&xs), "", "mean over seeds", 1);
            out.number(&name("min"), lo, "", "lowest seed", 1);
            out.number(&name("max"), hi, "", "highest seed", 1);
        }
    }
}

/// The values and claims of the 13.8.3 page, from every run's record (`per_seed.csv`), every
/// training episode (`curves.csv`) and the trivial baselines (`baselines.csv`).
fn derive(d: &Data<'_, A2cMountainCar>) -> Result<Derived> {
    let (cfg, episodes) = (&d.config, tables::read::<Episode>(d.section, CURVES)?);
    let per = VARIANTS
        .iter()
        .map(|&v| Per::of(d, v, &episodes))
        .collect::<Result<Vec<_>>>()?;
    let mut out = Page::default();
    setting_values(cfg, &mut out);
    for (v, p) in VARIANTS.iter().zip(&per) {
        variant_values(*v, p, cfg, &mut out);
    }
    count_values(&per, cfg, &mut out);
    comparison_values(&per, &mut out);
    let profile = super::common::profile_figure(
        "profile",
        "A2C variants on MountainCar-v0: performance profile of the goal share, last training episodes",
        "share of the last training episodes reaching the flag",
        &scores(&per),
    )?;
    // The trivial baselines under the same greedy evaluation, on the same seeds, and each
    // variant's greedy success against the best of them: a family of tests of its own (see
    // `beats_each`), so the page's comparisons between variants keep theirs.
    let rows: Vec<Baseline> = tables::read(d.section, BASELINES)?;
    let seeds: Vec<u64> = d.runs.iter().take(per[0].n()).map(|r| r.seed).collect();
    let of = |f: fn(&Baseline) -> f64| {
        Baselines::of_rows(
            rows.iter().map(|r| (r.policy.as_str(), r.seed, f(r))),
            &seeds,
        )
    };
    let trivial = of(|r| r.greedy_success)?;
    out.values
        .extend(trivial.share_values("greedy_success", "share of episodes", 2));
    out.values
        .extend(of(|r| r.greedy_mean_steps)?.each("greedy_steps", "steps", 0));
    let learners = VARIANTS
        .iter()
        .zip(&per)
        .map(|(v, p)| (v.key(), &p.greedy[..]));
    let (vs_values, vs_checks) = beats_each(&learners.collect::<Vec<_>>(), &trivial);
    out.values.extend(vs_values);
    table_values(&per, cfg, &mut out);
    // The reference last, so that every value and claim of the chapter's variants keeps its
    // place; its claims are a family of their own.
    let sides = zoo::Sides::read(d, env_steps(d, Variant::Faithful, &episodes))?;
    zoo::values(&sides, d, &trivial, &mut out);
    let torch = crate::section::peer::printout::<TorchPrintout>("13.8.3")?;
    let what = format!("printed by `{}`", torch.command);
    let t = torch.facts;
    out.number("torch.episodes", t.episodes, "episodes", &what, 0);
    let change = t.critic_head_max_change;
    out.number("torch.critic_head_max_change", change, "", &what, 3);
    let mut claims = claims(&per, vs_checks, &out.values)?;
    claims.extend(zoo::claims(&sides, d, &trivial, &out.values)?);
    // "as in every one of our faithful runs": the peer's run and ours, one count.
    let frozen = per[0].head.iter().filter(|&&h| h == 0.0).count() + usize::from(change == 0.0);
    let mut c = Claims::new(&out.values);
    c.check("torch_head_frozen", Check::all(frozen, per[0].n() + 1));
    claims.extend(c.finish()?);
    let (values, figures) = (out.values, vec![profile]);
    Ok(Derived {
        values,
        claims,
        figures,
    })
}

/// What `tools/peers/a2c_torch.py` (the chapter's loop in PyTorch) printed after training.
#[derive(Debug, Clone, serde::Deserialize)]
struct TorchPrintout {
    /// Training episodes it ran.
    episodes: f64,
    /// The largest absolute change of any weight of the critic's head over the run.
    critic_head_max_change: f64,
}

/// The env steps of each run of `v` in seed order: MountainCar's −1 per step summed over its
/// training episodes.
fn env_steps(d: &Data<'_, A2cMountainCar>, v: Variant, episodes: &[Episode]) -> Vec<f64> {
    let runs = d.runs.iter().filter(|r| r.variant == v);
    runs.map(|r| {
        let mine = episodes
            .iter()
            .filter(|e| e.variant == v && e.seed == r.seed);
        -mine.map(|e| e.env_return).sum::<f64>()
    })
    .collect()
}

/// "every a in A above every b in B": the pairs (a_i, b_j) in that order, and |A|·|B|.
fn pairs(a: &[f64], b: &[f64], above: fn(f64, f64) -> bool) -> (usize, usize) {
    let k = a
        .iter()
        .map(|&x| b.iter().filter(|&&y| above(x, y)).count());
    (k.sum(), a.len() * b.len())
}

/// `k` of `n`, at least `at_least` of them.
fn at_least(k: usize, n: usize, at_least: usize) -> Check {
    let (k, n, at_least) = (k as u64, n as u64, at_least as u64);
    Check::Count {
        k,
        n,
        at_least,
        at_most: n,
    }
}

/// The page's claims, decided on the per-seed numbers; `vs_baseline` are the checks of each
/// variant against the best trivial baseline.
fn claims(
    per: &[Per<'_>],
    vs_baseline: Vec<(String, Check)>,
    values: &[Value],
) -> Result<Vec<Claim>> {
    let (f, c0, sh) = (&per[0], &per[1], &per[2]);
    let n = f.n();
    let limit = f64::from(crate::env::mountain_car::MAX_EPISODE_STEPS);
    let greater = |a: &[f64], b: &[f64]| {
        let (a, b) = (a.to_vec(), b.to_vec());
        Check::Greater {
            a,
            b,
            shift: 0.0,
            paired: true,
        }
    };
    let mut c = Claims::new(values);
    c.check("faithful_every_seed", Check::all(f.reached(), n));
    let (a, reference) = (f.steps.clone(), limit);
    c.check("faithful_greedy", Check::Below { a, reference });
    let frozen = f.head.iter().filter(|&&h| h == 0.0).count();
    c.check("faithful_head_frozen", Check::all(frozen, n));
    let learns = c0.head.iter().filter(|&&h| h > 0.0).count();
    c.check("corrected_critic_learns", Check::all(learns, n));
    // "in most seeds": more than half of them.
    c.check(
        "corrected_mostly_fails",
        at_least(c0.never_greedy(), n, n / 2 + 1),
    );
    // "can get there ... each as reliably as the best faithful seed": at least one corrected
    // seed whose greedy policy succeeds, and every such seed at the best faithful rate.
    let (best_faithful, ok) = (stats::quantile(&f.greedy, 1.0), c0.greedy_ok());
    let as_good = ok
        .iter()
        .filter(|&&i| c0.greedy[i] >= best_faithful)
        .count();
    c.check(
        "corrected_some_succeed",
        at_least(as_good, ok.len(), ok.len().max(1)),
    );
    // "their first training successes come later than every faithful seed's": the pairs
    // (corrected seed, faithful seed with a success); a corrected seed with no training
    // success is later than none.
    let late = ok
        .iter()
        .map(|&i| c0.first[i].map_or(f64::NEG_INFINITY, |e| e as f64));
    let (k, m) = pairs(&late.collect::<Vec<_>>(), &f.firsts(), |a, b| a > b);
    c.check("corrected_late", at_least(k, m, m.max(1)));
    c.check("fix_worse_greedy", greater(&f.greedy, &c0.greedy));
    // Whether ten paired seeds establish the second order depends on the draw; the page says
    // which.
    c.either("fix_worse_share", greater(&f.tail_share, &c0.tail_share));
    let (k, m) = pairs(&sh.head, &c0.head, |a, b| a > b);
    c.check("shielded_head_moves_more", Check::all(k, m));
    let (k, m) = pairs(&sh.trained_successes, &f.trained_successes, |a, b| a < b);
    c.check("shielded_fails", Check::all(k, m));
    let greedy_ok = sh.greedy_ok().len();
    c.check("shielded_no_late_success", Check::none(greedy_ok, n));
    // Whether each variant's greedy policy reaches the flag more often than the best trivial
    // policy (its own Holm family, see `beats_each`): the page has a sentence for either verdict.
    for (id, check) in vs_baseline {
        c.either(&id, check);
    }
    c.finish()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_tail_longer_than_training_is_an_error() {
        let cfg = Config {
            tail: 10,
            ..Config::for_scale(Scale::Smoke)
        };
        assert!(run_one(Variant::Faithful, 0, &cfg).is_err());
    }

    #[test]
    fn the_config_reads_back_and_a_variant_is_its_column_cell() {
        let cfg = Config::for_scale(Scale::Full);
        let json = serde_json::to_value(&cfg).unwrap();
        // The critic's graph is the variant's, not a setting every variant ran with.
        assert!(json["learner"].get("detach_target").is_none());
        assert_eq!(serde_json::from_value::<Config>(json).unwrap(), cfg);
        for v in ALL {
            assert_eq!(crate::section::variant_name(v).unwrap(), v.name());
        }
        let l = Variant::ShieldedTrunk.learner(&cfg);
        assert!(l.detach_target && !l.critic_into_trunk);
        assert!(!Variant::Faithful.learner(&cfg).detach_target);
    }
}
