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

use super::{Ctx, Scale};
use crate::deep::dqn::{Batch, Head, Learner, LearnerConfig, Replay, TargetRule};
use crate::env::{CartPole, Env};
use crate::nn::AdamConfig;
use crate::report::plot::{self, Series};
use crate::report::{Cell, Report, Table};
use crate::rng::{self, Rng};
use crate::stats::{self, Interval};
use crate::{Error, Result};
use rand::RngExt;
use serde_json::json;

/// The settings of 13.7.2.
#[derive(Debug, Clone, PartialEq)]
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

/// Wilson score interval (95%) of a proportion `k / n`.
pub fn wilson(k: usize, n: usize) -> Interval {
    let (k, n) = (k as f64, n as f64);
    let z = 1.959963984540054;
    let p = k / n;
    let denom = 1.0 + z * z / n;
    let centre = (p + z * z / (2.0 * n)) / denom;
    let half = z * (p * (1.0 - p) / n + z * z / (4.0 * n * n)).sqrt() / denom;
    Interval {
        mean: p,
        low: (centre - half).max(0.0),
        high: (centre + half).min(1.0),
    }
}

/// Percentile-bootstrap 95% interval of the median (values may be +∞ for "never"), from a
/// seeded stream. Infinite ends mean the interval is open on that side.
fn bootstrap_median_ci(xs: &[f64], seed: u64) -> Interval {
    let n = xs.len();
    // As many resamples as stats::bootstrap_mean_ci draws.
    let mut r = rng::stream(seed, "bootstrap-median");
    let mut meds: Vec<f64> = (0..2000)
        .map(|_| {
            let s: Vec<f64> = (0..n).map(|_| xs[r.random_range(0..n)]).collect();
            stats::median(&s)
        })
        .collect();
    meds.sort_by(f64::total_cmp);
    let at = |q: f64| meds[((q * (meds.len() - 1) as f64).round()) as usize];
    Interval {
        mean: stats::median(xs),
        low: at(0.025),
        high: at(0.975),
    }
}

fn finite_or_null(x: f64) -> serde_json::Value {
    if x.is_finite() { json!(x) } else { json!(null) }
}

fn interval_json(i: Interval) -> serde_json::Value {
    json!({"estimate": finite_or_null(i.mean), "low": finite_or_null(i.low), "high": finite_or_null(i.high)})
}

fn fmt_interval(i: Interval, digits: usize) -> String {
    let f = |x: f64| {
        if x.is_finite() {
            format!("{x:.digits$}")
        } else {
            "never".to_string()
        }
    };
    format!("{} [{}, {}]", f(i.mean), f(i.low), f(i.high))
}

/// Runs 13.7.2.
pub fn run(ctx: &Ctx) -> Result<Report> {
    let cfg = Config::for_scale(ctx.scale);
    cfg.validate()?;
    let n = ctx.seed_count(cfg.seeds)?;
    let mut report = Report::new("13.7.2", "DQN, Double DQN and Dueling DQN on CartPole-v1");
    let bar = crate::progress::bar((n * VARIANTS.len()) as u64, "13.7.2");
    // One parallel map over (variant, seed) pairs keeps both cores busy to the end even though
    // faithful runs take far longer than the others; results come back in index order.
    let jobs = n * VARIANTS.len();
    let runs = crate::seeds::run_parallel(
        ctx.seed,
        jobs,
        |index, _| {
            let (v, s) = (VARIANTS[index / n], index % n);
            run_one(v, rng::run_seed(ctx.seed, s), &cfg)
        },
        || bar.inc(1),
    )?;
    bar.finish_and_clear();

    let mut curves = Table::new(
        "curves",
        &["variant", "seed", "episode", "return", "length"],
    );
    let mut md = String::from(
        "| variant | last-50 mean return | median first episode at 500 (seeds never) | seeds solved (last-100 mean ≥ 475) | greedy evaluation return | env steps | episodes > 500 steps (cut at cap) |\n\
         |---|---|---|---|---|---|---|\n",
    );
    let mut summary = serde_json::Map::new();
    let mut series = Vec::new();
    let mut length_series = Vec::new();
    for (vi, v) in VARIANTS.iter().enumerate() {
        let vr = &runs[vi * n..(vi + 1) * n];
        for (s, r) in vr.iter().enumerate() {
            for (e, (ret, len)) in r.returns.iter().zip(&r.lengths).enumerate() {
                curves.push(vec![
                    Cell::Str(v.name().to_string()),
                    Cell::from(rng::run_seed(ctx.seed, s)),
                    e.into(),
                    (*ret).into(),
                    Cell::Int(i64::from(*len)),
                ]);
            }
        }
        let tail = |r: &Run, k: usize| stats::mean(&r.returns[r.returns.len().saturating_sub(k)..]);
        let last50: Vec<f64> = vr.iter().map(|r| tail(r, 50)).collect();
        let first500: Vec<f64> = vr
            .iter()
            .map(|r| {
                r.returns
                    .iter()
                    .position(|&x| x >= 500.0)
                    .map_or(f64::INFINITY, |e| e as f64)
            })
            .collect();
        let solved = vr.iter().filter(|r| tail(r, 100) >= cfg.solved).count();
        let evals: Vec<f64> = vr.iter().map(|r| r.eval).collect();
        let steps: u64 = vr
            .iter()
            .flat_map(|r| &r.lengths)
            .map(|&l| u64::from(l))
            .sum();
        let capped: usize = vr.iter().map(|r| r.capped).sum();
        let over500: usize = vr
            .iter()
            .flat_map(|r| &r.lengths)
            .filter(|&&l| l > 500)
            .count();
        let salt = ctx.seed.wrapping_add(1000 * vi as u64);
        let last50_ci = stats::bootstrap_mean_ci(&last50, salt);
        let first_ci = bootstrap_median_ci(&first500, salt);
        let solved_ci = wilson(solved, n);
        let eval_ci = stats::bootstrap_mean_ci(&evals, salt + 1);
        let never = first500.iter().filter(|x| x.is_infinite()).count();
        md += &format!(
            "| {} | {} | {} ({never}/{n}) | {}/{} = {} | {} | {} | {} ({}) |\n",
            v.name(),
            fmt_interval(last50_ci, 1),
            fmt_interval(first_ci, 0),
            solved,
            n,
            fmt_interval(solved_ci, 2),
            fmt_interval(eval_ci, 1),
            steps,
            over500,
            capped
        );
        summary.insert(
            v.name().to_string(),
            json!({
                "last50_mean_return": interval_json(last50_ci),
                "median_first_episode_500": interval_json(first_ci),
                "seeds_never_500": never,
                "share_solved": interval_json(solved_ci),
                "greedy_eval_return": interval_json(eval_ci),
                "env_steps": steps,
                "episodes_capped": capped,
                "episodes_over_500_steps": over500,
            }),
        );
        // Figure: 10-episode moving average per seed, then mean and band across seeds;
        // faithful returns above 500 drawn as 500 so all four share one scale.
        let smooth: Vec<Vec<f64>> = vr
            .iter()
            .map(|r| {
                let clipped: Vec<f64> = r.returns.iter().map(|x| x.min(500.0)).collect();
                stats::moving_average(&clipped, 10)
            })
            .collect();
        let bands = stats::curve_bands(&smooth);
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
        let lens: Vec<Vec<f64>> = vr
            .iter()
            .map(|r| r.lengths.iter().map(|&l| f64::from(l)).collect())
            .collect();
        let lb = stats::curve_bands(&lens);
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
    report.scalar("seeds", n);
    report.scalar("episodes", cfg.episodes);
    report.scalar("faithful_cap_steps", cfg.faithful_cap);
    report.scalar("eval_episodes", cfg.eval_episodes);
    report.table(curves);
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wilson_interval_brackets_the_proportion() {
        let w = wilson(7, 10);
        assert!(w.low < 0.7 && 0.7 < w.high);
        assert!((w.low - 0.3968).abs() < 1e-3 && (w.high - 0.8922).abs() < 1e-3);
        let z = wilson(0, 10);
        assert_eq!(z.low, 0.0);
        assert!(z.high > 0.25);
    }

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
