//! 13.7.2 (with 13.7.3): DQN on CartPole-v1, and its Double and Dueling variants.
//!
//! The chapter's loop: MLP 4-64-64-2 (ReLU) with PyTorch's default init, Adam lr 1e-3, MSE,
//! γ = 0.99, a 10,000-transition replay sampled uniformly (64 without replacement) once it holds
//! more than 64, one gradient step per environment step, ε = 1.0 decayed ×0.995 per episode to
//! 0.01, a hard target copy after episodes 0, 10, 20, …, 500 episodes.
//!
//! Variants, one seed set for all:
//! - `faithful`: the chapter's loop exactly. It reads only `terminated`, so CartPole's 500-step
//!   limit never ends an episode; we cut an episode at [`Config::faithful_cap`] steps (stored
//!   transitions keep done = false, as the chapter's loop would) and count how often that
//!   happens.
//! - `corrected`: honours the 500-step limit, and a truncated transition still bootstraps
//!   (only `terminated` zeroes the target).
//! - `double`: `corrected` with Double DQN targets (online argmax, target value).
//! - `dueling`: `corrected` with a dueling head: the last layer gives V and A (two linear
//!   streams on the shared 64 features) and Q = V + (A − mean A).
//!
//! - `cleanrl`: a solving reference, not the chapter's loop: CleanRL's `dqn.py` defaults
//!   (500,000 environment steps, MLP 4-120-84-2, Adam lr 2.5e-4, batch 128 sampled with
//!   replacement from 10,000 transitions, one update every 10 steps after the first 10,000, a
//!   target copy every 500 steps, ε linear from 1 to 0.05 over half the steps, MSE, truncation
//!   bootstrapped), trained by [`crate::deep::dqn_steps`].
//! - `zoo`: a second solving reference: rl-baselines3-zoo's `hyperparams/dqn.yml` entry for
//!   CartPole-v1 with stable-baselines3's DQN semantics (50,000 environment steps in rollouts of
//!   256 with 128 gradient steps after each once 1,000 are done, uniform actions before that,
//!   MLP 4-256-256-2, Adam lr 2.3e-3, batch 64 with replacement from 100,000 transitions, a
//!   target copy every 10 steps, ε linear from 1 to 0.04 over 16% of the steps, Huber loss,
//!   gradient norm clipped at 10), trained by [`crate::deep::dqn_steps`] and set beside
//!   stable-baselines3's own runs of the same settings ([`zoo`]).
//!
//! Every run is also evaluated greedily (ε = 0) for [`Config::eval_episodes`] episodes of
//! CartPole-v1 with its 500-step limit, from its own environment stream.
//!
//! The section is an [`Experiment`]: a run's record is its greedy evaluation and its count of
//! capped episodes (`per_seed.csv`); its episodes are the curves, which the reduction writes
//! whole (`curves.csv`) and the derivation reads back typed ([`Episode`]).

use super::Scale;
use crate::deep::dqn::{Head, TargetRule, TdLoss};
pub use crate::deep::dqn_loop::{Ending, Hyper, Run, Spec};
use crate::deep::dqn_loop::{invalid, train};
use crate::deep::dqn_steps::{self, StepSettings, Timing};
use crate::env::CartPole;
use crate::pages::methods::{self, MethodRow};
use crate::pages::threshold;
use crate::report::plot::{self, Series};
use crate::report::values::Value;
use crate::report::{Report, Table};
use crate::results::Derived;
use crate::section::fold::ByVariant;
use crate::section::spooled::Spooled;
use crate::section::{Data, Experiment, Reduction, Seeded, Start, header, tables};
use crate::{Error, Result, stats};
use serde::{Deserialize, Serialize};

mod references;
pub mod zoo;

/// The settings of 13.7.2.
///
/// Serialized whole as the summary's `config` (the learner's settings flattened into it).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Config {
    /// Episodes per run.
    pub episodes: usize,
    /// Seeds per variant (unless the caller asks for another number).
    pub seeds: usize,
    /// The chapter's learner and loop settings, which all four variants train with.
    #[serde(flatten)]
    pub chapter: Hyper,
    /// Steps after which a `faithful` episode is cut (the chapter has no such cap).
    pub faithful_cap: u32,
    /// Greedy evaluation episodes per run.
    pub eval_episodes: usize,
    /// Return threshold of a solved run: mean of the last 100 episodes at least this (for the
    /// reference, its greedy evaluation return).
    pub solved: f64,
    /// The `cleanrl` reference's settings: CleanRL's `dqn.py` defaults.
    pub cleanrl: StepSettings,
    /// The `zoo` reference's settings: rl-baselines3-zoo's CartPole-v1 entry for DQN.
    pub zoo: StepSettings,
}

/// This section's rows of the 13.10.1 method table.
pub const METHODS: &[MethodRow] = &[
    row("DQN (faithful loop)", "faithful.eval", "faithful"),
    row("DQN (corrected)", "corrected.eval", "corrected"),
    row("Double DQN", "double.eval", "double"),
    row("Dueling DQN", "dueling.eval", "dueling"),
    row(
        "DQN, CleanRL's settings (reference)",
        "cleanrl.eval",
        "cleanrl",
    ),
    row(
        "DQN, rl-baselines3-zoo's settings (reference)",
        "zoo.eval",
        "zoo",
    ),
];

/// A variant's row of the method table: its greedy evaluation against the time limit, and the
/// steps each seed takes until its 20-episode mean return reaches 195.
#[rustfmt::skip]
const fn row(method: &'static str, value: &'static str, variant: &'static str) -> MethodRow {
    let curve = threshold::Spec::per_seed("curves", threshold::Steps::CumSum("length"),
        ("return", "return, 20-episode mean"), 20, threshold::Reach::AtLeast(195.0));
    MethodRow::new(method, ["model-free", "semi-gradient", "off-policy (replay)"],
        "greedy return, 100 evaluation episodes", value, curve.only("variant", variant))
        .against(methods::Reference::value("env.limit", "the time limit"))
}

impl Config {
    /// The chapter's settings (`Full`) or a few-second version of the same code path
    /// (`Smoke`: 2 seeds, 15 episodes, cap 1,000, 3 evaluation episodes).
    pub fn for_scale(scale: Scale) -> Self {
        let full = Config {
            episodes: 500,
            seeds: 10,
            chapter: Hyper {
                hidden: vec![64, 64],
                lr: 1e-3,
                gamma: 0.99,
                buffer: 10_000,
                batch: 64,
                eps_start: 1.0,
                eps_end: 0.01,
                eps_decay: 0.995,
                target_every: 10,
            },
            faithful_cap: 10_000,
            eval_episodes: 100,
            solved: 475.0,
            cleanrl: StepSettings {
                steps: 500_000,
                timing: Timing::PerStep,
                lr: 2.5e-4,
                gamma: 0.99,
                batch: 128,
                buffer: 10_000,
                learning_starts: 10_000,
                train_freq: 10,
                gradient_steps: 1,
                target_every: 500,
                eps_start: 1.0,
                eps_end: 0.05,
                eps_fraction: 0.5,
                hidden: vec![120, 84],
                loss: TdLoss::Mse,
                max_grad_norm: None,
            },
            zoo: StepSettings {
                steps: 50_000,
                timing: Timing::Rollouts,
                lr: 2.3e-3,
                gamma: 0.99,
                batch: 64,
                buffer: 100_000,
                learning_starts: 1_000,
                train_freq: 256,
                gradient_steps: 128,
                target_every: 10,
                eps_start: 1.0,
                eps_end: 0.04,
                eps_fraction: 0.16,
                hidden: vec![256, 256],
                loss: TdLoss::Huber,
                max_grad_norm: Some(10.0),
            },
        };
        let smoke = Config {
            episodes: 15,
            seeds: 2,
            faithful_cap: 1_000,
            eval_episodes: 3,
            cleanrl: StepSettings {
                steps: 3_000,
                learning_starts: 1_000,
                ..full.cleanrl.clone()
            },
            // Three rollouts past the uniform warm-up: every part of the loop runs.
            zoo: StepSettings {
                steps: 1_500,
                ..full.zoo.clone()
            },
            ..full.clone()
        };
        scale.pick(full, smoke)
    }

    fn validate(&self) -> Result<()> {
        if self.episodes == 0 {
            return invalid("episodes", "at least one episode is needed");
        }
        self.chapter.validate()?;
        self.cleanrl.validate()?;
        self.zoo.validate()?;
        if self.faithful_cap == 0 || self.eval_episodes == 0 {
            return invalid(
                "target_every",
                "target_every, faithful_cap, eval_episodes must be > 0",
            );
        }
        Ok(())
    }
}

/// The variants, in report order (the chapter's four, then the reference); the serde name is
/// the `variant` column's cell.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Variant {
    /// The chapter's loop (ignores truncation; episodes cut at the cap).
    Faithful,
    /// The 500-step limit honoured, bootstrapping through truncation.
    Corrected,
    /// `Corrected` with Double DQN targets.
    Double,
    /// `Corrected` with a dueling head.
    Dueling,
    /// The solving reference: CleanRL's `dqn.py` defaults, counted in environment steps.
    Cleanrl,
    /// The second reference: rl-baselines3-zoo's settings with stable-baselines3's loop.
    Zoo,
}

/// The chapter's variants.
pub const VARIANTS: [Variant; 4] = [
    Variant::Faithful,
    Variant::Corrected,
    Variant::Double,
    Variant::Dueling,
];

/// Every variant the section runs: the chapter's, then the references.
pub const ALL: [Variant; 6] = [
    Variant::Faithful,
    Variant::Corrected,
    Variant::Double,
    Variant::Dueling,
    Variant::Cleanrl,
    Variant::Zoo,
];

/// The references, trained in environment steps by [`dqn_steps`] with their own settings.
pub const REFERENCES: [Variant; 2] = [Variant::Cleanrl, Variant::Zoo];

impl Variant {
    /// Name used in files, tables and value names (the serde name).
    pub fn name(self) -> &'static str {
        match self {
            Variant::Faithful => "faithful",
            Variant::Corrected => "corrected",
            Variant::Double => "double",
            Variant::Dueling => "dueling",
            Variant::Cleanrl => "cleanrl",
            Variant::Zoo => "zoo",
        }
    }

    /// A reference's step-based settings ([`Config::cleanrl`], [`Config::zoo`]); `None` for
    /// the chapter's variants.
    pub fn step_settings(self, cfg: &Config) -> Option<&StepSettings> {
        match self {
            Variant::Cleanrl => Some(&cfg.cleanrl),
            Variant::Zoo => Some(&cfg.zoo),
            _ => None,
        }
    }

    /// The chapter's settings, which its four variants train with (the references have their
    /// own, [`Variant::step_settings`]).
    pub fn hyper(self, cfg: &Config) -> &Hyper {
        &cfg.chapter
    }

    /// One run of the chapter's loop under `cfg` as this variant trains it (the references do
    /// not use it: [`run_one`] trains them with [`dqn_steps::train`]).
    pub fn spec(self, cfg: &Config) -> Spec<'_> {
        Spec {
            hyper: self.hyper(cfg),
            head: match self {
                Variant::Dueling => Head::Dueling,
                _ => Head::Plain,
            },
            target: match self {
                Variant::Double => TargetRule::Double,
                _ => TargetRule::Max,
            },
            episodes: cfg.episodes,
            ending: match self {
                Variant::Faithful => Ending::Cap(cfg.faithful_cap),
                _ => Ending::TimeLimit,
            },
            eval_episodes: cfg.eval_episodes,
        }
    }
}

/// Trains one run of `variant` from base seed `seed`.
pub fn run_one(variant: Variant, seed: u64, cfg: &Config) -> Result<Run> {
    cfg.validate()?;
    match variant.step_settings(cfg) {
        Some(s) => Ok(dqn_steps::train(s, seed, cfg.eval_episodes)?.run),
        None => train(&variant.spec(cfg), seed),
    }
}

/// One run's numbers: a row of `per_seed.csv` after `variant` and `seed`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Record {
    /// Mean return of the greedy evaluation episodes.
    pub greedy_eval_return: f64,
    /// Episodes cut at the faithful cap.
    pub episodes_capped: usize,
}

/// 13.7.2 as an experiment of the section contract.
pub struct Dqn;

impl Experiment for Dqn {
    // Curves: the whole run; the reduction writes every episode and folds the figures' bands.
    header! {
        "13.7.2": "DQN, Double DQN and Dueling DQN on CartPole-v1 (13.7.2, 13.7.3)";
        Config, Variant, Record, Curves = Run, Reduction = Folds
    }
    const VARIANTS: &'static [Variant] = &ALL;

    fn config(scale: Scale) -> Config {
        Config::for_scale(scale)
    }
    fn validate(config: &Config) -> Result<()> {
        config.validate()
    }
    fn run_seed(cfg: &Config, variant: Variant, seed: u64) -> Result<(Record, Run)> {
        let run = run_one(variant, seed, cfg)?;
        let record = Record {
            greedy_eval_return: run.eval,
            episodes_capped: run.capped,
        };
        Ok((record, run))
    }
    fn derive(d: &Data<'_, Self>) -> Result<Derived> {
        derive(d)
    }
}

impl Start<Config> for Folds {
    fn start(cfg: &Config) -> Folds {
        Folds {
            curves: Spooled::new(CURVES),
            first: None,
            seeds: Vec::new(),
            bands: ByVariant::default(),
            reference: ByVariant::default(),
            budgets: REFERENCES.map(|v| (v, v.step_settings(cfg).map_or(0, |s| s.steps))),
        }
    }
}

/// One episode of one run: a row of `curves.csv`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Episode {
    /// The variant.
    pub variant: Variant,
    /// The run seed.
    pub seed: u64,
    /// The episode's index, from 0.
    pub episode: usize,
    /// Its return.
    #[serde(rename = "return")]
    pub ret: f64,
    /// Its length in steps.
    pub length: u32,
}

/// The table of every episode of every run.
const CURVES: &str = "curves";

/// The fold of 13.7.2's runs: every episode into the curves table, each chapter variant's
/// moving-average return and episode length into their bands, each reference's return by
/// environment step into its band, and the seeds the trivial baselines are evaluated on.
pub struct Folds {
    curves: Spooled,
    first: Option<Variant>,
    seeds: Vec<u64>,
    bands: ByVariant<Variant, (), [stats::CurveBands; 2]>,
    reference: ByVariant<Variant, (), stats::CurveBands>,
    /// Each reference's step budget.
    budgets: [(Variant, usize); 2],
}

impl Folds {
    /// The step budget of `v` if it is a reference.
    fn budget(&self, v: Variant) -> Option<usize> {
        self.budgets.iter().find(|b| b.0 == v).map(|b| b.1)
    }
}

/// Points of a reference's return-by-step curve: at every fiftieth of its budget.
const STEP_POINTS: usize = 50;

/// Episodes averaged at each point of a reference's curve.
const STEP_WINDOW: usize = 10;

/// The mean return of the last [`STEP_WINDOW`] episodes finished by each of [`STEP_POINTS`]
/// evenly spaced steps of a `budget`-step run (0 before its first episode ends).
fn by_step(r: &Run, budget: usize) -> Vec<f64> {
    let mut ends = Vec::with_capacity(r.lengths.len());
    let mut at = 0u64;
    for &l in &r.lengths {
        at += u64::from(l);
        ends.push(at);
    }
    (1..=STEP_POINTS)
        .map(|k| {
            let point = (k * budget / STEP_POINTS) as u64;
            let done = ends.partition_point(|&e| e <= point);
            let from = done.saturating_sub(STEP_WINDOW);
            if done == 0 {
                0.0
            } else {
                stats::mean(&r.returns[from..done])
            }
        })
        .collect()
}

impl Reduction<Dqn> for Folds {
    fn add(&mut self, run: &Seeded<Dqn>, r: Run) -> Result<()> {
        for (e, (&ret, &length)) in r.returns.iter().zip(&r.lengths).enumerate() {
            let (variant, seed) = (run.variant, run.seed);
            let row = Episode {
                variant,
                seed,
                episode: e,
                ret,
                length,
            };
            self.curves.push(&row)?;
        }
        // The seeds of the first variant are every variant's seeds.
        if *self.first.get_or_insert(run.variant) == run.variant {
            self.seeds.push(run.seed);
        }
        if let Some(budget) = self.budget(run.variant) {
            return self
                .reference
                .add(run.variant, (), stats::CurveBands::new, |band, _| {
                    band.push(&by_step(&r, budget))
                });
        }
        let start = || Ok([stats::CurveBands::new()?, stats::CurveBands::new()?]);
        self.bands.add(run.variant, (), start, |[smooth, lens], _| {
            // 10-episode moving average per seed, then mean and band across seeds; faithful
            // returns above 500 drawn as 500 so all four share one scale.
            let clipped: Vec<f64> = r.returns.iter().map(|x| x.min(500.0)).collect();
            smooth.push(&stats::moving_average(&clipped, 10))?;
            let lengths: Vec<f64> = r.lengths.iter().map(|&l| f64::from(l)).collect();
            lens.push(&lengths)
        })
    }

    fn finish(self, cfg: &Config, report: &mut Report) -> Result<()> {
        report.table(self.curves.finish()?);
        report.table(baselines(cfg, &self.seeds)?);
        let (mut returns, mut lengths) = (Vec::new(), Vec::new());
        let x = |e: usize| e as f64;
        for k in self.bands.finish() {
            let ([smooth, lens], name) = (k.fold, k.variant.name());
            let mut s = super::common::bands_series(name, &smooth.finish()?, x);
            let floor = |b: Vec<_>| b.into_iter().map(|(x, lo, hi)| (x, f64::max(lo, 0.0), hi));
            s.band = s.band.map(|b| floor(b).collect());
            returns.push(s);
            let means: Vec<f64> = lens.finish()?.iter().map(|b| b.mean).collect();
            lengths.push(super::common::line_series(name, &means, x));
        }
        figures(&returns, &lengths, report)?;
        let mut reference = Vec::new();
        let budgets = self.budgets;
        for k in self.reference.finish() {
            let budget = budgets.iter().find(|b| b.0 == k.variant).map_or(0, |b| b.1);
            let x = |i: usize| ((i + 1) * budget / STEP_POINTS) as f64;
            let mut s = super::common::bands_series(k.variant.name(), &k.fold.finish()?, x);
            let floor = |b: Vec<_>| b.into_iter().map(|(x, lo, hi)| (x, f64::max(lo, 0.0), hi));
            s.band = s.band.map(|b| floor(b).collect());
            reference.push(s);
        }
        report.figure(
            "reference",
            "The references (CleanRL's and rl-baselines3-zoo's settings): return by environment \
             step (mean of the last 10 episodes), mean over seeds with 95% band",
            plot::line_chart(
                "DQN with published settings on CartPole-v1",
                "environment step",
                "return (mean of the last 10 episodes)",
                &reference,
                false,
            )?,
        );
        Ok(())
    }
}

/// The training-return and episode-length figures.
fn figures(returns: &[Series], lengths: &[Series], report: &mut Report) -> Result<()> {
    report.figure(
        "curves",
        "Return per episode (10-episode moving average), mean over seeds with 95% band",
        plot::line_chart(
            "DQN variants on CartPole-v1",
            "episode",
            "return (10-episode moving average; faithful clipped at 500)",
            returns,
            false,
        )?,
    );
    report.figure(
        "lengths",
        "Episode length (steps), mean over seeds, log scale: the faithful loop runs past 500",
        plot::line_chart(
            "Episode length",
            "episode",
            "steps (mean over seeds)",
            lengths,
            true,
        )?,
    );
    Ok(())
}

/// One trivial policy's greedy evaluation on one seed: a row of `baselines.csv`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Baseline {
    /// The policy's name.
    pub policy: String,
    /// The run seed whose evaluation stream it played.
    pub seed: u64,
    /// Its mean return over the evaluation episodes.
    pub greedy_eval_return: f64,
}

/// The table of the trivial baselines.
const BASELINES: &str = "baselines";

/// The trivial baselines under this page's greedy evaluation (`baselines.csv`): the uniformly
/// random policy and each constant action, on every seed's own evaluation stream, for
/// [`Config::eval_episodes`] episodes of CartPole-v1 with its 500-step limit.
pub fn baselines(cfg: &Config, seeds: &[u64]) -> Result<Table> {
    let rows: Vec<Baseline> =
        crate::deep::baselines::evaluate_all(CartPole::new, seeds, "eval-env", cfg.eval_episodes)?
            .into_iter()
            .map(|e| Baseline {
                greedy_eval_return: e.mean_return(),
                policy: e.policy,
                seed: e.seed,
            })
            .collect();
    tables::write(BASELINES, &rows)
}

/// CartPole-v1's time limit, and so the largest return of an episode that honours it.
const LIMIT: f64 = 500.0;

/// The mean of the last `k` of `xs`.
fn tail(xs: &[f64], k: usize) -> f64 {
    stats::mean(&xs[xs.len().saturating_sub(k)..])
}

/// The first episode whose return reaches the limit.
fn first_500(xs: &[f64]) -> Option<f64> {
    xs.iter().position(|&x| x >= LIMIT).map(|e| e as f64)
}

/// The last two stretches of fifty episodes (episode indices, the end exclusive).
const EARLY: (usize, usize) = (400, 450);
const LATE: (usize, usize) = (450, 500);

/// The variants that honour the time limit.
const LIMITED: [Variant; 3] = [Variant::Corrected, Variant::Double, Variant::Dueling];

/// Every run as the derivation reads it, per variant (in [`ALL`] order) and seed (in seed
/// order): its episodes from `curves.csv`, its record from `per_seed.csv`.
struct Seeds {
    runs: Vec<Vec<Run>>,
    /// Seeds per variant.
    n: usize,
    /// Episodes per run.
    episodes: usize,
    /// The return threshold of a solved run.
    solved_at: f64,
}

impl Seeds {
    fn read(d: &Data<'_, Dqn>) -> Result<Seeds> {
        let mut runs: Vec<Vec<(u64, Run)>> = vec![Vec::new(); ALL.len()];
        for e in tables::read::<Episode>(d.section, CURVES)? {
            let of = &mut runs[e.variant as usize];
            if of.last().is_none_or(|r| r.0 != e.seed) {
                of.push((e.seed, Run::default()));
            }
            if let Some((_, r)) = of.last_mut() {
                r.returns.push(e.ret);
                r.lengths.push(e.length);
            }
        }
        let mut by = Vec::new();
        for (v, of) in ALL.iter().zip(runs) {
            let records: Vec<&Seeded<Dqn>> = d.runs.iter().filter(|r| r.variant == *v).collect();
            if !records.iter().map(|r| r.seed).eq(of.iter().map(|r| r.0)) {
                let why = format!("{}: its seeds are not those of per_seed.csv", v.name());
                return Err(Error::format("curves.csv of 13.7.2", why));
            }
            let with = |(r, (_, run)): (&&Seeded<Dqn>, (u64, Run))| Run {
                capped: r.record.episodes_capped,
                eval: r.record.greedy_eval_return,
                ..run
            };
            by.push(records.iter().zip(of).map(with).collect());
        }
        let n = d.count(Variant::Corrected, |_| true).1;
        let (episodes, solved_at) = (d.config.episodes, d.config.solved);
        Ok(Seeds {
            runs: by,
            n,
            episodes,
            solved_at,
        })
    }

    /// One number per seed of `v`.
    fn per_seed(&self, v: Variant, f: impl Fn(&Run) -> f64) -> Vec<f64> {
        self.runs[v as usize].iter().map(f).collect()
    }
    fn evals(&self, v: Variant) -> Vec<f64> {
        self.per_seed(v, |r| r.eval)
    }
    fn last50(&self, v: Variant) -> Vec<f64> {
        self.per_seed(v, |r| tail(&r.returns, 50))
    }
    /// [`Seeds::last50`] with every return cut to the limit: what the mean would be had no
    /// episode run past it.
    fn last50_capped(&self, v: Variant) -> Vec<f64> {
        let cut = |r: &Run| -> Vec<f64> { r.returns.iter().map(|&x| x.min(LIMIT)).collect() };
        self.per_seed(v, |r| tail(&cut(r), 50))
    }
    /// The first episode at the limit per seed, the run's length for a seed that never gets
    /// there.
    fn firsts(&self, v: Variant) -> Vec<f64> {
        let never = self.episodes as f64;
        self.per_seed(v, |r| first_500(&r.returns).unwrap_or(never))
    }
    /// Per seed, 1 where it never reaches the limit.
    fn never(&self, v: Variant) -> Vec<f64> {
        self.per_seed(v, |r| f64::from(u8::from(first_500(&r.returns).is_none())))
    }
    /// How many of `v`'s seeds have `property`.
    fn seeds_with(&self, v: Variant, property: impl Fn(&Run) -> bool) -> usize {
        self.runs[v as usize].iter().filter(|r| property(r)).count()
    }
    fn solved(&self, v: Variant) -> usize {
        self.seeds_with(v, |r| tail(&r.returns, 100) >= self.solved_at)
    }
    /// Per seed, the mean return over the late and the early window (clamped at both ends: a
    /// smoke-scale run is shorter than the windows).
    fn windows(&self, v: Variant) -> (Vec<f64>, Vec<f64>) {
        let of = |(from, to): (usize, usize)| {
            self.per_seed(v, |r| {
                let k = r.returns.len();
                stats::mean(&r.returns[from.min(k)..to.min(k)])
            })
        };
        (of(LATE), of(EARLY))
    }
    /// `v`'s episodes longer than the limit, and those stopped by the cap, all seeds.
    fn long(&self, v: Variant) -> (usize, usize) {
        let runs = &self.runs[v as usize];
        let over = |r: &Run| r.lengths.iter().filter(|&&l| f64::from(l) > LIMIT).count();
        (
            runs.iter().map(over).sum(),
            runs.iter().map(|r| r.capped).sum(),
        )
    }
    /// The seeds whose corrected run never reaches the limit, and how many of them the two
    /// loops run identically, episode for episode.
    fn identical(&self) -> (usize, usize) {
        let (f, c) = (&self.runs[0], &self.runs[1]);
        let short: Vec<usize> = (0..self.n)
            .filter(|&i| first_500(&c[i].returns).is_none())
            .collect();
        let same = short.iter().filter(|&&i| f[i].returns == c[i].returns);
        (same.count(), short.len())
    }
}

/// The exact sign-flip test by seed of `a` above `b`, one-sided.
fn one_sided(a: &[f64], b: &[f64]) -> f64 {
    crate::stats::onesided::paired_greater(a, b).p
}

/// The two-sided exact sign-flip test by seed.
fn two_sided(a: &[f64], b: &[f64]) -> f64 {
    (2.0 * one_sided(a, b).min(one_sided(b, a))).min(1.0)
}

/// Paired differences `a - b`.
fn diff(a: &[f64], b: &[f64]) -> Vec<f64> {
    a.iter().zip(b).map(|(x, y)| x - y).collect()
}

/// The values and claims of the 13.7 page, from every training episode (`curves.csv`), every
/// run's record (`per_seed.csv`) and the trivial baselines (`baselines.csv`).
fn derive(d: &Data<'_, Dqn>) -> Result<Derived> {
    let s = Seeds::read(d)?;
    // The trivial baselines under the same greedy evaluation, on the same seeds.
    let rows: Vec<Baseline> = tables::read(d.section, BASELINES)?;
    let seeds = d.runs.iter().filter(|r| r.variant == Variant::Corrected);
    let trivial = super::baselines::Baselines::of_rows(
        rows.iter()
            .map(|r| (r.policy.as_str(), r.seed, r.greedy_eval_return)),
        &seeds.map(|r| r.seed).collect::<Vec<_>>(),
    )?;
    let mut out = Out(setting_values(&d.config));
    out.0.extend(trivial.values("eval", "return", 1));
    variant_values(&s, &mut out);
    faithful_values(&s, &mut out);
    trend_values(&s, &mut out);
    comparison_values(&s, &mut out);
    table_values(&s, &mut out);
    references::cleanrl_values(&s, d, &mut out);
    zoo::values(&s, d, &mut out)?;
    let mut claims = claims(&s, &trivial, &out.0)?;
    claims.extend(references::cleanrl_claims(&s, &d.config, &out.0)?);
    claims.extend(zoo::claims(&s, d, &out.0)?);
    let evals: Vec<Vec<f64>> = VARIANTS.iter().map(|&v| s.evals(v)).collect();
    let figures = vec![super::common::profile_figure(
        "profile",
        "DQN variants on CartPole-v1: performance profile of the greedy evaluation",
        "greedy evaluation return",
        &scores(&evals),
    )?];
    let values = out.0;
    Ok(Derived {
        values,
        claims,
        figures,
    })
}

/// The page's values so far, with the shorthands its parts use.
struct Out(Vec<Value>);

impl Out {
    fn number(&mut self, name: &str, x: f64, unit: &str, method: &str, digits: u8) {
        self.0.push(Value::number(name, x, unit, method, digits));
    }
    /// A p-value.
    fn p(&mut self, name: &str, p: f64, method: &str, digits: u8) {
        self.number(name, p, "", method, digits);
    }
    fn mean(&mut self, name: &str, per_seed: &[f64], unit: &str) {
        let v = super::common::seed_mean(name, per_seed, unit, 0);
        self.0.push(v);
    }
    fn seeds(&mut self, name: &str, k: usize, n: usize, unit: &str) {
        self.0.push(super::common::seed_count(name, k, n, unit));
    }
}

/// The settings the page quotes, from the config that ran, and CartPole-v1's constants.
fn setting_values(cfg: &Config) -> Vec<Value> {
    let h = &cfg.chapter;
    let hidden = h.hidden.first().map_or(f64::NAN, |&w| w as f64);
    let hidden2 = h.hidden.get(1).map_or(f64::NAN, |&w| w as f64);
    let mut values: Vec<Value> = [
        ("config.episodes", cfg.episodes as f64),
        ("config.seeds", cfg.seeds as f64),
        ("config.eval_episodes", cfg.eval_episodes as f64),
        ("config.faithful_cap", f64::from(cfg.faithful_cap)),
        ("config.buffer", h.buffer as f64),
        ("config.batch", h.batch as f64),
        ("config.target_every", h.target_every as f64),
        ("config.solved", cfg.solved),
        ("config.eps_decay", h.eps_decay),
        ("config.eps_end", h.eps_end),
        ("config.eps_start", h.eps_start),
        ("config.hidden", hidden),
        ("config.hidden2", hidden2),
        ("config.lr", h.lr),
        ("config.gamma", h.gamma),
        ("env.obs_dim", crate::deep::dqn_loop::OBS_DIM as f64),
        ("env.actions", crate::deep::dqn_loop::ACTIONS as f64),
        ("window.tail", 50.0),
        ("window.solved", 100.0),
    ]
    .iter()
    .map(|&(name, x)| {
        let digits = crate::section::run_config::decimals(x);
        Value::number(name, x, "", "setting", digits)
    })
    .collect();
    let gym = |what: &str| format!("CartPole-v1's {what} (Gymnasium 1.2.3)");
    let (limit, reward) = (gym("time limit"), gym("reward per step"));
    values.push(Value::number("env.limit", LIMIT, "steps", &limit, 0));
    values.push(Value::number("env.step_reward", 1.0, "", &reward, 0));
    values
}

/// Each variant's statistics over seeds.
fn variant_values(s: &Seeds, out: &mut Out) {
    let first = "median over seeds of the first episode reaching 500 (a seed that never does \
                 counts as the run's length)";
    for v in VARIANTS {
        let k = |what: &str| format!("{}.{what}", v.name());
        out.mean(&k("last50"), &s.last50(v), "return");
        out.mean(&k("eval"), &s.evals(v), "return");
        let never = s.seeds_with(v, |r| first_500(&r.returns).is_none());
        out.seeds(&k("never_500_seeds"), never, s.n, "seeds");
        out.seeds(&k("solved_seeds"), s.solved(v), s.n, "seeds");
        let runs = &s.runs[v as usize];
        let steps = runs.iter().flat_map(|r| &r.lengths).map(|&l| u64::from(l));
        let what = "environment steps of all seeds";
        out.0
            .push(Value::count(&k("env_steps"), steps.sum(), "steps", what));
        let median = stats::median(&s.firsts(v));
        out.number(&k("median_first_500"), median, "episode", first, 0);
    }
}

/// `v`'s episodes longer than the limit and those stopped by the cap, all seeds.
fn long_episodes(s: &Seeds, v: Variant, out: &mut Out) {
    let (key, (over, capped)) = (v.name(), s.long(v));
    let (k, all) = (|what: &str| format!("{key}.{what}"), s.episodes * s.n);
    let what = format!("{key} episodes longer than 500 steps, all seeds");
    let over = Value::count(&k("episodes_over_500"), over as u64, "episodes", &what);
    out.0.push(over.with_n(all));
    let what = format!("{key} episodes stopped by the cap, all seeds");
    let capped = Value::count(&k("episodes_capped"), capped as u64, "episodes", &what);
    out.0.push(capped);
}

/// What sets the faithful loop apart: its long episodes, its solved seed if any, and the seeds
/// on which it runs as the corrected loop does.
fn faithful_values(s: &Seeds, out: &mut Out) {
    let f = &s.runs[Variant::Faithful as usize];
    long_episodes(s, Variant::Faithful, out);
    out.mean(
        "faithful.last50_capped",
        &s.last50_capped(Variant::Faithful),
        "return",
    );
    // A run without a solved seed (e.g. at smoke scale) quotes NaN; its claim then fails.
    let solved = (0..s.n).find(|&i| tail(&f[i].returns, 100) >= s.solved_at);
    let seed = solved.map_or(f64::NAN, |i| i as f64);
    let what = "the solved faithful seed";
    out.number("faithful.solved_seed", seed, "", what, 0);
    let last50 = solved.map_or(f64::NAN, |i| tail(&f[i].returns, 50));
    let what = "that seed's last-50 mean";
    out.number("faithful.solved_seed_last50", last50, "return", what, 0);
    // Runs that held the pole for the whole limit ten episodes in a row, then fell back.
    let streak = |xs: &[f64]| {
        let (mut best, mut cur) = (0, 0);
        for &x in xs {
            cur = if x >= LIMIT { cur + 1 } else { 0 };
            best = best.max(cur);
        }
        best
    };
    let fell = |r: &Run| streak(&r.returns) >= 10 && tail(&r.returns, 50) < 200.0;
    let fell_back = LIMITED.iter().map(|&v| s.seeds_with(v, fell)).sum();
    out.seeds(
        "corrected_family.fell_back_runs",
        fell_back,
        3 * s.n,
        "runs",
    );
    // Seeds that never reach the limit: faithful and corrected take the same path.
    let (same, short) = s.identical();
    out.seeds("faithful.identical_seeds", same, short, "seeds");
}

/// Whether the limited variants are still improving: the windows, and per variant the early
/// mean, the seeds that rise and the test of the rise.
fn trend_values(s: &Seeds, out: &mut Out) {
    let (early, late) = (EARLY, LATE);
    for (name, x) in [
        ("window.early_first", early.0),
        ("window.early_last", early.1 - 1),
        ("window.late_first", late.0),
        ("window.late_last", late.1 - 1),
    ] {
        out.number(name, x as f64, "", "setting", 0);
    }
    let test = "exact sign-flip test by seed, one-sided, before Holm's adjustment: episodes \
                450–499 against 400–449";
    for v in LIMITED {
        let key = v.name();
        let (late, early) = s.windows(v);
        out.mean(&format!("{key}.episodes_400_449"), &early, "return");
        let k = late.iter().zip(&early).filter(|(l, e)| l > e).count();
        out.seeds(&format!("{key}.rising_seeds"), k, s.n, "seeds");
        out.p(&format!("{key}.rise_p"), one_sided(&late, &early), test, 2);
    }
}

/// The greedy evaluations as rliable's scores, in [`VARIANTS`] order.
fn scores(evals: &[Vec<f64>]) -> Vec<super::common::Scores<'_>> {
    VARIANTS
        .iter()
        .zip(evals)
        .map(|(v, e)| super::common::Scores {
            key: v.name(),
            per_seed: e,
        })
        .collect()
}

/// The paired comparisons between variants, rliable's view of the greedy evaluation (the one
/// measure on equal terms for all four), and what ten paired seeds can detect.
fn comparison_values(s: &Seeds, out: &mut Out) {
    use super::common::{detectable_values, power_at_gap, power_settings, rliable_values};
    use Variant::{Corrected, Double, Dueling, Faithful};
    let one = "exact sign-flip test by seed, one-sided";
    let two = "exact sign-flip test by seed, two-sided";
    let (l_du, l_co, l_db) = (s.last50(Dueling), s.last50(Corrected), s.last50(Double));
    let (e_fa, e_co, e_db) = (s.evals(Faithful), s.evals(Corrected), s.evals(Double));
    for (name, p) in [
        ("dueling_vs_corrected.p", two_sided(&l_du, &l_co)),
        ("double_vs_corrected.eval_p", two_sided(&e_db, &e_co)),
        ("faithful_vs_corrected.eval_p", two_sided(&e_fa, &e_co)),
    ] {
        out.number(name, p, "", two, 2);
    }
    let evals: Vec<Vec<f64>> = VARIANTS.iter().map(|&v| s.evals(v)).collect();
    let pairs = ["double", "dueling", "faithful"].map(|v| (v, "corrected"));
    out.0
        .extend(rliable_values(&scores(&evals), &pairs, "return", 0));
    out.0.extend(power_settings());
    let (dc_eval, dc_last50) = (diff(&e_db, &e_co), diff(&l_db, &l_co));
    for (key, d) in [("eval", &dc_eval), ("last50", &dc_last50)] {
        let key = format!("double_vs_corrected.{key}");
        out.0.extend(detectable_values(&key, d, "return", 0));
    }
    let what = "mean over seeds of Double − corrected, last-50 mean return";
    let gap = stats::mean(&dc_last50);
    out.number("double_vs_corrected.last50_gap", gap, "return", what, 0);
    out.0
        .push(power_at_gap("double_vs_corrected.last50", &dc_last50));
    // Which seeds never reach 500, paired by seed; the page's direction first: Double's seeds
    // failing to reach 500 more often.
    let (n_db, n_co) = (s.never(Double), s.never(Corrected));
    let flags = |a: &str, b: &str| {
        format!("{one}, before Holm's adjustment: {a}'s never-500 flags against {b}'s")
    };
    let first_p = one_sided(&s.firsts(Double), &s.firsts(Dueling));
    for (name, p, method, digits) in [
        (
            "never_500_more_p",
            one_sided(&n_db, &n_co),
            flags("Double", "corrected"),
            4,
        ),
        (
            "never_500_p",
            one_sided(&n_co, &n_db),
            flags("corrected", "Double"),
            4,
        ),
        ("last50_p", one_sided(&l_db, &l_co), one.to_string(), 3),
    ] {
        out.number(
            &format!("double_vs_corrected.{name}"),
            p,
            "",
            &method,
            digits,
        );
    }
    out.number("dueling_vs_double.first_500_p", first_p, "", one, 3);
}

/// The cells of the page's results table that no sentence quotes.
fn table_values(s: &Seeds, out: &mut Out) {
    for v in VARIANTS {
        let ci = stats::interval::agresti_coull(s.solved(v), s.n);
        let what = "share of seeds solved, Agresti–Coull 95% interval";
        let name = format!("{}.solved_share", v.name());
        out.0
            .push(Value::interval(&name, &ci, s.n, "share", what, 2));
    }
    for v in LIMITED {
        long_episodes(s, v, out);
    }
}

/// The mean environment steps of a corrected run.
fn corrected_steps(s: &Seeds) -> f64 {
    stats::mean(&s.per_seed(Variant::Corrected, |r| {
        r.lengths.iter().map(|&l| f64::from(l)).sum()
    }))
}

/// The page's claims, decided on the per-seed numbers.
fn claims(
    s: &Seeds,
    trivial: &super::baselines::Baselines,
    values: &[Value],
) -> Result<Vec<crate::report::claims::Claim>> {
    use crate::report::claims::{ALPHA, Check, Claims, Rel};
    use Variant::{Corrected, Double, Dueling, Faithful};
    let compare = |left: f64, rel: Rel, right: f64| Check::Compare { left, rel, right };
    // A sentence that ten seeds "do not establish" or "do not distinguish" an order: the
    // test's p before Holm's adjustment is at least the level (adjustment only raises it).
    let not_shown = |p: f64| compare(p, Rel::AtLeast, ALPHA);
    let (l_co, l_db, l_du) = (s.last50(Corrected), s.last50(Double), s.last50(Dueling));
    let (e_co, e_db, e_fa) = (s.evals(Corrected), s.evals(Double), s.evals(Faithful));
    let mdd = values
        .iter()
        .find(|v| v.name == "power.double_vs_corrected.last50.mdd")
        .map_or(f64::NAN, |v| v.estimate);
    let gap = stats::mean(&diff(&l_db, &l_co));
    let unsolved: usize = LIMITED.iter().map(|&v| s.solved(v)).sum();
    // "for none of the three is the rise established": the variants whose late episodes are
    // above their earlier ones by a one-sided paired test at the level, before adjustment.
    let rises = LIMITED.map(|v| s.windows(v));
    let rises_shown = rises
        .iter()
        .filter(|(l, e)| one_sided(l, e) < ALPHA)
        .count();
    // "Neither Double nor Dueling is a clear improvement": no one-sided paired test of either
    // against the corrected loop, on the last-50 mean or the greedy evaluation, at the level.
    let better: Vec<f64> = [Double, Dueling]
        .iter()
        .flat_map(|&v| {
            [
                one_sided(&s.last50(v), &l_co),
                one_sided(&s.evals(v), &e_co),
            ]
        })
        .collect();
    let better_shown = better.iter().filter(|&&p| p < ALPHA).count();
    let never_more_p = one_sided(&s.never(Double), &s.never(Corrected));
    let first_p = one_sided(&s.firsts(Double), &s.firsts(Dueling));
    let over = s.long(Faithful).0 as f64;
    let (same, short) = s.identical();
    let mut c = Claims::new(values);
    for (claim, check) in [
        ("not_solved", Check::none(unsolved, 3 * s.n)),
        ("double_gap_below_mdd", compare(gap, Rel::Less, 0.5 * mdd)),
        ("no_clear_trend", Check::none(rises_shown, LIMITED.len())),
        (
            "no_clear_improvement",
            Check::none(better_shown, better.len()),
        ),
        ("double_above_corrected", not_shown(one_sided(&l_db, &l_co))),
        ("double_reaches_500", not_shown(never_more_p)),
        (
            "double_eval_not_separable",
            not_shown(two_sided(&e_db, &e_co)),
        ),
        ("dueling_first_500", not_shown(first_p)),
        ("dueling_like_corrected", not_shown(two_sided(&l_du, &l_co))),
        ("faithful_long_episodes", compare(over, Rel::Greater, 0.0)),
        (
            "faithful_long_episodes_inflate",
            compare(
                stats::mean(&s.last50_capped(Faithful)),
                Rel::Less,
                stats::mean(&s.last50(Faithful)),
            ),
        ),
        ("faithful_only_solved", Check::none(s.solved(Faithful), s.n)),
        (
            "faithful_eval_like_corrected",
            not_shown(two_sided(&e_fa, &e_co)),
        ),
        ("identical_when_short", Check::all(same, short)),
    ] {
        c.check(claim, check);
    }
    // Whether each variant's greedy policy beats the best trivial policy: the page has a
    // sentence for either verdict.
    for v in VARIANTS {
        let check = super::baselines::beats(&s.evals(v), trivial);
        c.either(&format!("{}_vs_baseline", v.name()), check);
    }
    c.finish()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::section::Ctx;

    #[test]
    fn the_report_does_not_depend_on_the_thread_count() {
        let ctx = Ctx {
            scale: Scale::Smoke,
            ..Ctx::default()
        };
        let in_pool = |threads: usize| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap()
                .install(|| crate::section::run::<Dqn>(&ctx).unwrap())
        };
        let (one, two) = (in_pool(1), in_pool(2));
        assert_eq!(one.tables, two.tables, "curves.csv, bit for bit");
        assert_eq!(one.scalars, two.scalars);
    }

    #[test]
    fn zero_episodes_is_an_error() {
        let mut cfg = Config::for_scale(Scale::Smoke);
        cfg.episodes = 0;
        assert!(run_one(Variant::Corrected, 0, &cfg).is_err());
    }

    #[test]
    fn the_config_reads_back_flat_and_a_variant_is_its_column_cell() {
        let cfg = Config::for_scale(Scale::Full);
        let json = serde_json::to_value(&cfg).unwrap();
        assert_eq!(json["lr"], serde_json::json!(0.001));
        assert_eq!(json["hidden"], serde_json::json!([64, 64]));
        assert_eq!(serde_json::from_value::<Config>(json).unwrap(), cfg);
        for v in VARIANTS {
            assert_eq!(crate::section::variant_name(v).unwrap(), v.name());
        }
    }

    #[test]
    fn faithful_episodes_stop_at_the_cap_and_corrected_at_500() {
        // A tiny cap makes the faithful loop hit it as soon as an episode lasts 20 steps;
        // random CartPole episodes last 20+ steps often enough in 15 episodes.
        let cfg = Config {
            faithful_cap: 20,
            ..Config::for_scale(Scale::Smoke)
        };
        let f = run_one(Variant::Faithful, 3, &cfg).unwrap();
        assert!(f.lengths.iter().all(|&l| l <= 20));
        assert_eq!(f.capped, f.lengths.iter().filter(|&&l| l == 20).count());
        assert!(f.capped > 0);
        let c = run_one(Variant::Corrected, 3, &cfg).unwrap();
        assert!(c.lengths.iter().all(|&l| l <= 500));
        assert_eq!(c.capped, 0);
    }
}
