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
//! Every run is also evaluated greedily (ε = 0) for [`Config::eval_episodes`] episodes of
//! CartPole-v1 with its 500-step limit, from its own environment stream.

use super::common::{SeedStat, interval_json};
use super::{Ctx, Scale};
use crate::deep::dqn::{Batch, Head, Learner, LearnerConfig, Replay, TargetRule};
use crate::env::{CartPole, Env};
use crate::nn::AdamConfig;
use crate::pages::methods::{self, MethodRow};
use crate::pages::threshold;
use crate::report::plot::{self, Series};
use crate::report::{Cell, Report, Table};
use crate::results::{Derived, Section};
use crate::rng::{self, Rng};
use crate::stats::{self, Interval};
use crate::{Error, Result};
use rand::RngExt;
use serde_json::json;

/// The settings of 13.7.2.
///
/// Serialized as the summary's `config`; settings marked `serde(skip)` are not part of it.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Config {
    /// Episodes per run.
    pub episodes: usize,
    /// Seeds per variant (unless the caller asks for another number).
    pub seeds: usize,
    /// Hidden widths.
    pub hidden: Vec<usize>,
    /// Adam learning rate.
    pub lr: f64,
    /// Discount γ.
    pub gamma: f64,
    /// Replay capacity (transitions).
    pub buffer: usize,
    /// Minibatch size; training starts once the buffer holds more than this.
    pub batch: usize,
    /// ε at the first episode.
    pub eps_start: f64,
    /// Lower bound of ε.
    pub eps_end: f64,
    /// ε multiplier after every episode.
    pub eps_decay: f64,
    /// The target network is copied after every episode whose index is a multiple of this.
    pub target_every: usize,
    /// Steps after which a `faithful` episode is cut (the chapter has no such cap).
    pub faithful_cap: u32,
    /// Greedy evaluation episodes per run.
    pub eval_episodes: usize,
    /// Return threshold of a solved run: mean of the last 100 episodes at least this.
    pub solved: f64,
}

/// This section's rows of the 13.10.1 method table.
pub const METHODS: &[MethodRow] = &[
    row("DQN (faithful loop)", "faithful.eval", "faithful"),
    row("DQN (corrected)", "corrected.eval", "corrected"),
    row("Double DQN", "double.eval", "double"),
    row("Dueling DQN", "dueling.eval", "dueling"),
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
            hidden: vec![64, 64],
            lr: 1e-3,
            gamma: 0.99,
            buffer: 10_000,
            batch: 64,
            eps_start: 1.0,
            eps_end: 0.01,
            eps_decay: 0.995,
            target_every: 10,
            faithful_cap: 10_000,
            eval_episodes: 100,
            solved: 475.0,
        };
        match scale {
            Scale::Full => full,
            Scale::Smoke => Config {
                episodes: 15,
                seeds: 2,
                faithful_cap: 1_000,
                eval_episodes: 3,
                ..full
            },
        }
    }

    fn validate(&self) -> Result<()> {
        let bad = |field: &'static str, reason: &str| {
            Err(Error::InvalidConfig {
                field,
                reason: reason.to_string(),
            })
        };
        if self.episodes == 0 {
            return bad("episodes", "at least one episode is needed");
        }
        if self.batch == 0 || self.buffer < self.batch {
            return bad("batch", "need 0 < batch <= buffer");
        }
        if !(0.0..=1.0).contains(&self.eps_start) || !(0.0..=1.0).contains(&self.eps_end) {
            return bad("epsilon", "ε must be in [0, 1]");
        }
        if !(0.0..=1.0).contains(&self.eps_decay) {
            return bad("eps_decay", "must be in [0, 1]");
        }
        if self.target_every == 0 || self.faithful_cap == 0 || self.eval_episodes == 0 {
            return bad(
                "target_every",
                "target_every, faithful_cap, eval_episodes must be > 0",
            );
        }
        Ok(())
    }
}

/// The four variants, in report order.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Variant {
    /// The chapter's loop (ignores truncation; episodes cut at the cap).
    Faithful,
    /// The 500-step limit honoured, bootstrapping through truncation.
    Corrected,
    /// `Corrected` with Double DQN targets.
    Double,
    /// `Corrected` with a dueling head.
    Dueling,
}

/// All variants.
pub const VARIANTS: [Variant; 4] = [
    Variant::Faithful,
    Variant::Corrected,
    Variant::Double,
    Variant::Dueling,
];

impl Variant {
    /// Name used in files and tables.
    pub fn name(self) -> &'static str {
        match self {
            Variant::Faithful => "faithful",
            Variant::Corrected => "corrected",
            Variant::Double => "double",
            Variant::Dueling => "dueling",
        }
    }

    fn head(self) -> Head {
        if self == Variant::Dueling {
            Head::Dueling
        } else {
            Head::Plain
        }
    }

    fn rule(self) -> TargetRule {
        if self == Variant::Double {
            TargetRule::Double
        } else {
            TargetRule::Max
        }
    }
}

/// One training run.
#[derive(Debug, Clone, PartialEq)]
pub struct Run {
    /// Return of every episode.
    pub returns: Vec<f64>,
    /// Length (steps) of every episode.
    pub lengths: Vec<u32>,
    /// Episodes cut at the faithful cap.
    pub capped: usize,
    /// Mean return of the greedy evaluation episodes.
    pub eval: f64,
}

fn greedy_eval(learner: &mut Learner, episodes: usize, rng: &mut Rng) -> Result<f64> {
    let mut env = CartPole::new();
    let mut total = 0.0;
    for _ in 0..episodes {
        let mut obs = env.reset(rng)?;
        loop {
            let step = env.step(learner.greedy(&obs))?;
            total += step.reward;
            obs = step.obs;
            if step.done() {
                break;
            }
        }
    }
    Ok(total / episodes as f64)
}

/// Trains one run of `variant` from base seed `seed`.
pub fn run_one(variant: Variant, seed: u64, cfg: &Config) -> Result<Run> {
    cfg.validate()?;
    let mut env_rng = rng::stream(seed, "env");
    let mut explore = rng::stream(seed, "explore");
    let mut replay_rng = rng::stream(seed, "replay");
    let mut eval_rng = rng::stream(seed, "eval-env");
    let mut learner = Learner::new(
        &LearnerConfig {
            obs_dim: 4,
            hidden: cfg.hidden.clone(),
            actions: 2,
            head: variant.head(),
            target: variant.rule(),
            gamma: cfg.gamma,
            adam: AdamConfig::adam(cfg.lr),
        },
        &mut rng::stream(seed, "init"),
    )?;
    let mut env = CartPole::new();
    if variant == Variant::Faithful {
        env.set_max_steps(None);
    }
    let mut replay = Replay::new(cfg.buffer, 4)?;
    let mut batch = Batch::default();
    let mut eps = cfg.eps_start;
    let mut run = Run {
        returns: Vec::with_capacity(cfg.episodes),
        lengths: Vec::with_capacity(cfg.episodes),
        capped: 0,
        eval: 0.0,
    };
    for episode in 0..cfg.episodes {
        let mut obs = env.reset(&mut env_rng)?;
        let (mut total, mut length) = (0.0, 0u32);
        loop {
            let action = if explore.random::<f64>() < eps {
                explore.random_range(0..2usize)
            } else {
                learner.greedy(&obs)
            };
            let step = env.step(action)?;
            total += step.reward;
            length += 1;
            replay.push(&obs, action, step.reward as f32, &step.obs, step.terminated);
            obs = step.obs;
            if replay.len() > cfg.batch {
                replay.sample(cfg.batch, &mut replay_rng, &mut batch)?;
                learner.train_step(&batch)?;
            }
            if step.terminated || step.truncated {
                break;
            }
            if variant == Variant::Faithful && length >= cfg.faithful_cap {
                run.capped += 1;
                break;
            }
        }
        run.returns.push(total);
        run.lengths.push(length);
        eps = cfg.eps_end.max(eps * cfg.eps_decay);
        if episode % cfg.target_every == 0 {
            learner.sync_target();
        }
    }
    run.eval = greedy_eval(&mut learner, cfg.eval_episodes, &mut eval_rng)?;
    Ok(run)
}

/// The distribution-free interval of the median (`stats::interval::median_ci`), with NaN ends
/// where there are too few seeds for one.
fn median_interval(xs: &[f64]) -> Interval {
    stats::interval::median_ci(xs).map_or(
        Interval {
            mean: stats::median(xs),
            low: f64::NAN,
            high: f64::NAN,
        },
        |(ci, _)| ci,
    )
}

fn fmt_interval(i: Interval, digits: usize) -> String {
    if i.low.is_nan() || i.high.is_nan() {
        return super::common::fmt_ci(&i, digits);
    }
    let f = |x: f64| {
        if x.is_finite() {
            format!("{x:.digits$}")
        } else {
            "never".to_string()
        }
    };
    format!("{} [{}, {}]", f(i.mean), f(i.low), f(i.high))
}

/// What one variant keeps of its runs once each is in the tables: the per-seed numbers of the
/// summary, the totals, and the figures' curves folded into their bands (spooled, see
/// [`stats::CurveBands`]).
struct Kept {
    last50: Vec<f64>,
    /// The first episode reaching 500, infinite for a seed that never does.
    first500: Vec<f64>,
    solved: usize,
    evals: Vec<f64>,
    steps: u64,
    capped: usize,
    over500: usize,
    /// The 10-episode moving average of the return, clipped at 500.
    smooth: stats::CurveBands,
    lens: stats::CurveBands,
}

impl Kept {
    fn new() -> Result<Kept> {
        Ok(Kept {
            last50: Vec::new(),
            first500: Vec::new(),
            solved: 0,
            evals: Vec::new(),
            steps: 0,
            capped: 0,
            over500: 0,
            smooth: stats::CurveBands::new()?,
            lens: stats::CurveBands::new()?,
        })
    }

    fn push(&mut self, r: &Run, solved_at: f64) -> Result<()> {
        let tail = |k: usize| stats::mean(&r.returns[r.returns.len().saturating_sub(k)..]);
        self.last50.push(tail(50));
        self.first500.push(
            r.returns
                .iter()
                .position(|&x| x >= 500.0)
                .map_or(f64::INFINITY, |e| e as f64),
        );
        if tail(100) >= solved_at {
            self.solved += 1;
        }
        self.evals.push(r.eval);
        self.steps += r.lengths.iter().map(|&l| u64::from(l)).sum::<u64>();
        self.capped += r.capped;
        self.over500 += r.lengths.iter().filter(|&&l| l > 500).count();
        // Figure: 10-episode moving average per seed, then mean and band across seeds;
        // faithful returns above 500 drawn as 500 so all four share one scale.
        let clipped: Vec<f64> = r.returns.iter().map(|x| x.min(500.0)).collect();
        self.smooth.push(&stats::moving_average(&clipped, 10))?;
        let lens: Vec<f64> = r.lengths.iter().map(|&l| f64::from(l)).collect();
        self.lens.push(&lens)
    }
}

/// Runs 13.7.2.
pub fn run(ctx: &Ctx) -> Result<Report> {
    let mut cfg = Config::for_scale(ctx.scale);
    cfg.validate()?;
    let n = ctx.seed_count(cfg.seeds)?;
    cfg.seeds = n;
    let mut report = Report::new("13.7.2", "DQN, Double DQN and Dueling DQN on CartPole-v1");
    // Every episode of every seed: spooled, so that memory does not grow with the seeds.
    let mut curves = Table::spooled(
        "curves",
        &["variant", "seed", "episode", "return", "length"],
    )?;
    let mut md = String::from(
        "| variant | last-50 mean return | median first episode at 500 (seeds never) | seeds solved (last-100 mean ≥ 475) | greedy evaluation return | env steps | episodes > 500 steps (cut at cap) |\n\
         |---|---|---|---|---|---|---|\n",
    );
    // One row per run: the greedy evaluation is a per-seed number that comparisons between
    // variants need (the summary keeps only its interval).
    let mut per_seed = Table::new(
        "per_seed",
        &["variant", "seed", "greedy_eval_return", "episodes_capped"],
    );
    let mut kept: Vec<Kept> = VARIANTS
        .iter()
        .map(|_| Kept::new())
        .collect::<Result<_>>()?;
    // One grid over (variant, seed) pairs keeps both cores busy to the end even though
    // faithful runs take far longer than the others; each run is reduced as it arrives.
    crate::seeds::Grid::new("13.7.2", ctx.seed, &VARIANTS, n).run(
        |&v, at| run_one(v, at.seed, &cfg),
        |v, at, r| {
            for (e, (ret, len)) in r.returns.iter().zip(&r.lengths).enumerate() {
                curves.push(vec![
                    Cell::Str(v.name().to_string()),
                    Cell::from(at.seed),
                    e.into(),
                    (*ret).into(),
                    Cell::Int(i64::from(*len)),
                ]);
            }
            per_seed.push(vec![
                Cell::Str(v.name().to_string()),
                Cell::from(at.seed),
                r.eval.into(),
                r.capped.into(),
            ]);
            kept[at.variant].push(&r, cfg.solved)
        },
    )?;
    let mut summary = serde_json::Map::new();
    let mut series = Vec::new();
    let mut length_series = Vec::new();
    for (v, k) in VARIANTS.iter().zip(kept) {
        let Kept {
            last50,
            first500,
            solved,
            evals,
            steps,
            capped,
            over500,
            smooth,
            lens,
        } = k;
        let last50_ci = SeedStat::of(&last50);
        let first_ci = median_interval(&first500);
        let solved_ci = stats::interval::agresti_coull(solved, n);
        let eval_ci = SeedStat::of(&evals);
        let never = first500.iter().filter(|x| x.is_infinite()).count();
        md += &format!(
            "| {} | {} | {} ({never}/{n}) | {}/{} = {} | {} | {} | {} ({}) |\n",
            v.name(),
            last50_ci.md(1),
            fmt_interval(first_ci, 0),
            solved,
            n,
            fmt_interval(solved_ci, 2),
            eval_ci.md(1),
            steps,
            over500,
            capped
        );
        summary.insert(
            v.name().to_string(),
            json!({
                "last50_mean_return": last50_ci.estimate_json(),
                "median_first_episode_500": interval_json(&first_ci),
                "seeds_never_500": never,
                "share_solved": interval_json(&solved_ci),
                "greedy_eval_return": eval_ci.estimate_json(),
                "env_steps": steps,
                "episodes_capped": capped,
                "episodes_over_500_steps": over500,
            }),
        );
        let bands = smooth.finish()?;
        series.push(Series {
            name: v.name().to_string(),
            points: bands
                .iter()
                .enumerate()
                .map(|(e, b)| (e as f64, b.mean))
                .collect(),
            band: Some(
                bands
                    .iter()
                    .enumerate()
                    .map(|(e, b)| (e as f64, b.low.max(0.0), b.high))
                    .collect(),
            ),
        });
        let lb = lens.finish()?;
        length_series.push(Series {
            name: v.name().to_string(),
            points: lb
                .iter()
                .enumerate()
                .map(|(e, b)| (e as f64, b.mean))
                .collect(),
            band: None,
        });
    }
    report.scalar("variants", serde_json::Value::Object(summary));
    report.scalar("config", &cfg);
    report.scalar("seeds", n);
    report.scalar("episodes", cfg.episodes);
    report.scalar("faithful_cap_steps", cfg.faithful_cap);
    report.scalar("eval_episodes", cfg.eval_episodes);
    report.table(curves);
    report.table(per_seed);
    report.table(baselines(
        &cfg,
        &crate::deep::baselines::run_seeds(ctx.seed, n),
    )?);
    report.text("summary.md", md);
    report.figure(
        "curves",
        "Return per episode (10-episode moving average), mean over seeds with 95% band",
        plot::line_chart(
            "DQN variants on CartPole-v1",
            "episode",
            "return (10-episode moving average; faithful clipped at 500)",
            &series,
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
            &length_series,
            true,
        )?,
    );
    Ok(report)
}

/// The values and claims of the 13.7 page, from every training episode (curves.csv) and every
/// run's greedy evaluation (per_seed.csv).
pub fn derive(s: &Section) -> Result<Derived> {
    use super::common::{seed_count, seed_mean};
    use crate::report::claims::{ALPHA, Check, Claims, Rel};
    use crate::report::values::Value;
    use crate::stats::onesided::paired_greater;
    let setting = |name: &str, x: f64, digits: u8| Value::number(name, x, "", "setting", digits);
    let cfg = super::run_config::RunConfig::of(s)?;
    let episodes = cfg.number("episodes")?;
    let solved_at = cfg.number("solved")?;
    let mut values = vec![
        cfg.setting("config.episodes", "episodes")?,
        cfg.setting("config.seeds", "seeds")?,
        cfg.setting("config.eval_episodes", "eval_episodes")?,
        cfg.setting("config.faithful_cap", "faithful_cap")?,
        cfg.setting("config.buffer", "buffer")?,
        cfg.setting("config.batch", "batch")?,
        cfg.setting("config.target_every", "target_every")?,
        cfg.setting("config.solved", "solved")?,
        cfg.setting("config.eps_decay", "eps_decay")?,
        cfg.setting("config.eps_end", "eps_end")?,
        cfg.setting("config.eps_start", "eps_start")?,
        cfg.setting("config.hidden", "hidden.0")?,
        setting("window.tail", 50.0, 0),
        setting("window.solved", 100.0, 0),
        Value::number(
            "env.limit",
            500.0,
            "steps",
            "CartPole-v1's time limit (Gymnasium 1.2.3)",
            0,
        ),
        Value::number(
            "env.step_reward",
            1.0,
            "",
            "CartPole-v1's reward per step (Gymnasium 1.2.3)",
            0,
        ),
    ];
    let curves = s.table("curves")?;
    let per_seed = s.table("per_seed")?;
    let names = ["faithful", "corrected", "double", "dueling"];
    // Per variant, per seed (in seed order): the returns of every episode, and the greedy
    // evaluation return.
    let mut runs: std::collections::BTreeMap<&str, Vec<Vec<f64>>> = Default::default();
    let mut evals: std::collections::BTreeMap<&str, Vec<f64>> = Default::default();
    for v in names {
        let t = curves.filter("variant", v)?;
        runs.insert(v, t.f64s_by("seed", "return")?);
        evals.insert(
            v,
            per_seed.filter("variant", v)?.f64s("greedy_eval_return")?,
        );
    }
    // The trivial baselines under the same greedy evaluation, on the same seeds.
    let trivial = super::baselines::Baselines::read(
        s.table("baselines")?,
        "greedy_eval_return",
        &per_seed.filter("variant", "corrected")?.strs("seed")?,
    )?;
    values.extend(trivial.values("eval", "return", 1));
    let tail = |xs: &[f64], k: usize| stats::mean(&xs[xs.len().saturating_sub(k)..]);
    // Clamped at both ends: a smoke-scale run is shorter than the windows the page quotes.
    let window =
        |xs: &[f64], from: usize, to: usize| stats::mean(&xs[from.min(xs.len())..to.min(xs.len())]);
    let n = runs["corrected"].len();
    let limit = 500.0;
    let first_500 = |xs: &[f64]| xs.iter().position(|&x| x >= limit).map(|e| e as f64);
    let mut last50 = std::collections::BTreeMap::new();
    for v in names {
        let l: Vec<f64> = runs[v].iter().map(|r| tail(r, 50)).collect();
        let key = v;
        values.push(seed_mean(&format!("{key}.last50"), &l, "return", 0));
        values.push(seed_mean(&format!("{key}.eval"), &evals[v], "return", 0));
        let never = runs[v].iter().filter(|r| first_500(r).is_none()).count();
        values.push(seed_count(
            &format!("{key}.never_500_seeds"),
            never,
            n,
            "seeds",
        ));
        let solved = runs[v].iter().filter(|r| tail(r, 100) >= solved_at).count();
        values.push(seed_count(
            &format!("{key}.solved_seeds"),
            solved,
            n,
            "seeds",
        ));
        values.push(Value::count(
            &format!("{key}.env_steps"),
            s.number(&format!("variants.{v}.env_steps"))? as u64,
            "steps",
            "environment steps of all seeds",
        ));
        let firsts: Vec<f64> = runs[v]
            .iter()
            .map(|r| first_500(r).unwrap_or(episodes))
            .collect();
        values.push(Value::number(&format!("{key}.median_first_500"), stats::median(&firsts), "episode", "median over seeds of the first episode reaching 500 (a seed that never does counts as the run's length)", 0));
        last50.insert(v, l);
    }
    let over = s.number("variants.faithful.episodes_over_500_steps")?;
    let capped = s.number("variants.faithful.episodes_capped")?;
    values.push(
        Value::count(
            "faithful.episodes_over_500",
            over as u64,
            "episodes",
            "faithful episodes longer than 500 steps, all seeds",
        )
        .with_n((episodes as usize) * n),
    );
    values.push(Value::count(
        "faithful.episodes_capped",
        capped as u64,
        "episodes",
        "faithful episodes stopped by the cap, all seeds",
    ));
    let solved_faithful: Vec<usize> = (0..n)
        .filter(|&i| tail(&runs["faithful"][i], 100) >= solved_at)
        .collect();
    // A run without a solved seed (e.g. at smoke scale) quotes NaN; its claim then fails.
    let solved = solved_faithful.first().copied();
    values.push(Value::number(
        "faithful.solved_seed",
        solved.map_or(f64::NAN, |i| i as f64),
        "",
        "the solved faithful seed",
        0,
    ));
    values.push(Value::number(
        "faithful.solved_seed_last50",
        solved.map_or(f64::NAN, |i| tail(&runs["faithful"][i], 50)),
        "return",
        "that seed's last-50 mean",
        0,
    ));
    // Runs that held the pole for the whole limit ten episodes in a row, then fell back.
    let streak = |xs: &[f64]| {
        let (mut best, mut cur) = (0, 0);
        for &x in xs {
            cur = if x >= limit { cur + 1 } else { 0 };
            best = best.max(cur);
        }
        best
    };
    let fell_back = ["corrected", "double", "dueling"]
        .iter()
        .flat_map(|v| runs[v].iter())
        .filter(|r| streak(r) >= 10 && tail(r, 50) < 200.0)
        .count();
    values.push(seed_count(
        "corrected_family.fell_back_runs",
        fell_back,
        3 * n,
        "runs",
    ));
    // Seeds that never reach the limit: faithful and corrected take the same path.
    let never_seeds: Vec<usize> = (0..n)
        .filter(|&i| first_500(&runs["corrected"][i]).is_none())
        .collect();
    let identical = never_seeds
        .iter()
        .filter(|&&i| runs["faithful"][i] == runs["corrected"][i])
        .count();
    values.push(seed_count(
        "faithful.identical_seeds",
        identical,
        never_seeds.len(),
        "seeds",
    ));
    let two_sided =
        |a: &[f64], b: &[f64]| (2.0 * paired_greater(a, b).p.min(paired_greater(b, a).p)).min(1.0);
    // The last two stretches of fifty episodes (episode indices, the end exclusive).
    let (early_w, late_w) = ((400, 450), (450, 500));
    for (name, x) in [
        ("window.early_first", early_w.0),
        ("window.early_last", early_w.1 - 1),
        ("window.late_first", late_w.0),
        ("window.late_last", late_w.1 - 1),
    ] {
        values.push(setting(name, x as f64, 0));
    }
    let rising: Vec<(&str, Vec<f64>, Vec<f64>)> = ["corrected", "double", "dueling"]
        .iter()
        .map(|v| {
            let late: Vec<f64> = runs[v]
                .iter()
                .map(|r| window(r, late_w.0, late_w.1))
                .collect();
            let early: Vec<f64> = runs[v]
                .iter()
                .map(|r| window(r, early_w.0, early_w.1))
                .collect();
            (*v, late, early)
        })
        .collect();
    for (v, late, early) in &rising {
        values.push(seed_mean(
            &format!("{v}.episodes_400_449"),
            early,
            "return",
            0,
        ));
        let k = late.iter().zip(early).filter(|(l, e)| l > e).count();
        values.push(seed_count(&format!("{v}.rising_seeds"), k, n, "seeds"));
        values.push(Value::number(
            &format!("{v}.rise_p"),
            paired_greater(late, early).p,
            "",
            "exact sign-flip test by seed, one-sided, before Holm's adjustment: episodes 450–499 against 400–449",
            2,
        ));
    }
    values.push(Value::number(
        "dueling_vs_corrected.p",
        two_sided(&last50["dueling"], &last50["corrected"]),
        "",
        "exact sign-flip test by seed, two-sided",
        2,
    ));
    values.push(Value::number(
        "double_vs_corrected.eval_p",
        two_sided(&evals["double"], &evals["corrected"]),
        "",
        "exact sign-flip test by seed, two-sided",
        2,
    ));
    values.push(Value::number(
        "faithful_vs_corrected.eval_p",
        two_sided(&evals["faithful"], &evals["corrected"]),
        "",
        "exact sign-flip test by seed, two-sided",
        2,
    ));
    // rliable's view of the greedy evaluation (the one measure on equal terms for all four),
    // and what ten paired seeds can detect in the page's comparisons.
    let scores: Vec<super::common::Scores> = names
        .iter()
        .map(|v| super::common::Scores {
            key: v,
            per_seed: &evals[v],
        })
        .collect();
    values.extend(super::common::rliable_values(
        &scores,
        &[
            ("double", "corrected"),
            ("dueling", "corrected"),
            ("faithful", "corrected"),
        ],
        "return",
        0,
    ));
    let diff = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(x, y)| x - y).collect::<Vec<f64>>();
    values.extend(super::common::power_settings());
    values.extend(super::common::detectable_values(
        "double_vs_corrected.eval",
        &diff(&evals["double"], &evals["corrected"]),
        "return",
        0,
    ));
    values.extend(super::common::detectable_values(
        "double_vs_corrected.last50",
        &diff(&last50["double"], &last50["corrected"]),
        "return",
        0,
    ));
    let dc_last50 = diff(&last50["double"], &last50["corrected"]);
    let dc_gap = stats::mean(&dc_last50);
    values.extend([
        Value::number(
            "double_vs_corrected.last50_gap",
            dc_gap,
            "return",
            "mean over seeds of Double − corrected, last-50 mean return",
            0,
        ),
        super::common::power_at_gap("double_vs_corrected.last50", &dc_last50),
    ]);
    let dc_mdd = values
        .iter()
        .find(|v| v.name == "power.double_vs_corrected.last50.mdd")
        .map_or(f64::NAN, |v| v.estimate);
    let firsts = |v: &str| {
        runs[v]
            .iter()
            .map(|r| first_500(r).unwrap_or(episodes))
            .collect::<Vec<f64>>()
    };
    // Which seeds never reach 500, paired by seed: the exact sign-flip test of corrected's
    // flags against Double's.
    let never = |v: &str| {
        runs[v]
            .iter()
            .map(|r| f64::from(u8::from(first_500(r).is_none())))
            .collect::<Vec<f64>>()
    };
    let never_p = paired_greater(&never("corrected"), &never("double")).p;
    // The direction the page's difference has: Double's seeds failing to reach 500 more often.
    let never_more_p = paired_greater(&never("double"), &never("corrected")).p;
    values.push(Value::number(
        "double_vs_corrected.never_500_more_p",
        never_more_p,
        "",
        "exact sign-flip test by seed, one-sided, before Holm's adjustment: Double's never-500 flags against corrected's",
        4,
    ));
    values.push(Value::number(
        "double_vs_corrected.never_500_p",
        never_p,
        "",
        "exact sign-flip test by seed, one-sided, before Holm's adjustment: corrected's never-500 flags against Double's",
        4,
    ));
    for (name, a, b) in [
        (
            "double_vs_corrected.last50_p",
            &last50["double"],
            &last50["corrected"],
        ),
        (
            "dueling_vs_double.first_500_p",
            &firsts("double"),
            &firsts("dueling"),
        ),
    ] {
        values.push(Value::number(
            name,
            paired_greater(a, b).p,
            "",
            "exact sign-flip test by seed, one-sided",
            3,
        ));
    }
    let one_sided = |a: &[f64], b: &[f64]| paired_greater(a, b).p;
    // A sentence that ten seeds "do not establish" or "do not distinguish" an order: the
    // test's p before Holm's adjustment is at least the level (adjustment only raises it).
    let not_shown = |p: f64| Check::Compare {
        left: p,
        rel: Rel::AtLeast,
        right: ALPHA,
    };
    let mut c = Claims::new(&values);
    let unsolved = ["corrected", "double", "dueling"]
        .iter()
        .map(|v| runs[v].iter().filter(|r| tail(r, 100) >= solved_at).count())
        .sum::<usize>();
    c.check(
        "not_solved",
        Check::Count {
            k: unsolved as u64,
            n: 3 * n as u64,
            at_least: 0,
            at_most: 0,
        },
    );
    c.check(
        "double_gap_below_mdd",
        Check::Compare {
            left: dc_gap,
            rel: Rel::Less,
            right: 0.5 * dc_mdd,
        },
    );
    // "for none of the three is the rise established": the variants whose late episodes are
    // above their earlier ones by a one-sided paired test at the level, before adjustment.
    let rises_shown = rising
        .iter()
        .filter(|(_, late, early)| one_sided(late, early) < ALPHA)
        .count();
    c.check(
        "no_clear_trend",
        Check::Count {
            k: rises_shown as u64,
            n: rising.len() as u64,
            at_least: 0,
            at_most: 0,
        },
    );
    // "Neither Double nor Dueling is a clear improvement": no one-sided paired test of either
    // against the corrected loop, on the last-50 mean or the greedy evaluation, at the level.
    let improvements = ["double", "dueling"]
        .iter()
        .flat_map(|v| {
            [
                one_sided(&last50[v], &last50["corrected"]),
                one_sided(&evals[v], &evals["corrected"]),
            ]
        })
        .collect::<Vec<f64>>();
    c.check(
        "no_clear_improvement",
        Check::Count {
            k: improvements.iter().filter(|&&p| p < ALPHA).count() as u64,
            n: improvements.len() as u64,
            at_least: 0,
            at_most: 0,
        },
    );
    c.check(
        "double_above_corrected",
        not_shown(one_sided(&last50["double"], &last50["corrected"])),
    );
    c.check("double_reaches_500", not_shown(never_more_p));
    c.check(
        "double_eval_not_separable",
        not_shown(two_sided(&evals["double"], &evals["corrected"])),
    );
    c.check(
        "dueling_first_500",
        not_shown(one_sided(&firsts("double"), &firsts("dueling"))),
    );
    c.check(
        "dueling_like_corrected",
        not_shown(two_sided(&last50["dueling"], &last50["corrected"])),
    );
    c.check(
        "faithful_long_episodes",
        Check::Compare {
            left: over,
            rel: Rel::Greater,
            right: 0.0,
        },
    );
    c.check(
        "faithful_only_solved",
        Check::Count {
            k: solved_faithful.len() as u64,
            n: n as u64,
            at_least: 0,
            at_most: 0,
        },
    );
    c.check(
        "faithful_eval_like_corrected",
        not_shown(two_sided(&evals["faithful"], &evals["corrected"])),
    );
    c.check(
        "identical_when_short",
        Check::Count {
            k: identical as u64,
            n: never_seeds.len() as u64,
            at_least: never_seeds.len() as u64,
            at_most: never_seeds.len() as u64,
        },
    );
    // Whether each variant's greedy policy beats the best trivial policy: the page has a
    // sentence for either verdict.
    for v in names {
        c.either(
            &format!("{v}_vs_baseline"),
            super::baselines::beats(&evals[v], &trivial),
        );
    }
    let claims = c.finish()?;
    let figures = vec![super::common::profile_figure(
        "profile",
        "DQN variants on CartPole-v1: performance profile of the greedy evaluation",
        "greedy evaluation return",
        &scores,
    )?];
    Ok(Derived {
        values,
        claims,
        figures,
    })
}

/// The trivial baselines under this page's greedy evaluation (`baselines.csv`): the uniformly
/// random policy and each constant action, on every seed's own evaluation stream, for
/// [`Config::eval_episodes`] episodes of CartPole-v1 with its 500-step limit.
pub fn baselines(cfg: &Config, seeds: &[u64]) -> Result<Table> {
    let mut t = Table::new("baselines", &["policy", "seed", "greedy_eval_return"]);
    for e in
        crate::deep::baselines::evaluate_all(CartPole::new, seeds, "eval-env", cfg.eval_episodes)?
    {
        t.push(vec![
            Cell::Str(e.policy.clone()),
            Cell::from(e.seed),
            e.mean_return().into(),
        ]);
    }
    Ok(t)
}

#[cfg(test)]
mod tests {
    use super::*;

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
                .install(|| run(&ctx).unwrap())
        };
        let (one, two) = (in_pool(1), in_pool(2));
        assert_eq!(one.tables, two.tables, "curves.csv, bit for bit");
        assert_eq!(one.scalars, two.scalars);
    }

    #[test]
    fn zero_episodes_is_an_error() {
        let cfg = Config {
            episodes: 0,
            ..Config::for_scale(Scale::Smoke)
        };
        assert!(run_one(Variant::Corrected, 0, &cfg).is_err());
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
