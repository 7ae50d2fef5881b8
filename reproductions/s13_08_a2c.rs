//! 13.8.3: the chapter's advantage actor-critic on MountainCar-v0 ([`crate::deep::a2c`]).
//!
//! The chapter's loop: shared trunk 2-256-256 (ReLU), logits and value heads, RMSprop lr 7e-4,
//! γ = 0.99, GAE λ = 0.95, value coefficient 0.5, entropy coefficient 0.01, shaping
//! +10·|velocity| per step, the running state normaliser merged after every episode, one update
//! per episode of at most 200 steps, 8,000 episodes.
//!
//! Variants, one seed set for all:
//! - `faithful`: the chapter's loop, including `returns = advantages + values` with `values`
//!   attached, which leaves the value head without gradient (its weights are checked to stay
//!   at their initial values, see `value_head_max_change` in the summary).
//! - `corrected`: the critic's target detached, so the value head regresses onto λ-returns.
//! - `shielded-trunk`: `corrected` with the critic's gradient stopped at the value head, so
//!   the trunk learns from the actor alone (as in `faithful`) while GAE gets a trained
//!   baseline. It tests whether `corrected` fails because the critic's MSE on shaped returns
//!   of order −50 swamps the actor's normalised gradient in the shared trunk.
//!
//! After training, every run's greedy policy (argmax of the logits, normaliser frozen) drives
//! [`Config::eval_episodes`] episodes of MountainCar-v0 with its 200-step limit.

use super::{Ctx, Scale};
use crate::deep::a2c::{A2c, A2cConfig, EpisodeStats};
use crate::report::plot::{self, Series};
use crate::report::{Cell, Report, Table};
use crate::rng;
use crate::stats::{self, Interval};
use crate::{Error, Result};
use serde_json::json;

/// The chapter's printed trace: (episode, shaped return of that episode).
pub const CHAPTER_TRACE: [(usize, f64); 8] = [
    (0, -193.33),
    (1000, -169.89),
    (2000, -156.38),
    (3000, -151.15),
    (4000, -174.38),
    (5000, -180.46),
    (6800, -96.53),
    (7900, -174.74),
];

/// The variants, in report order.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Variant {
    /// The chapter's loop (critic without gradient).
    Faithful,
    /// The critic's target detached.
    Corrected,
    /// The target detached and the critic's gradient kept out of the trunk.
    ShieldedTrunk,
}

/// All variants.
pub const VARIANTS: [Variant; 3] = [
    Variant::Faithful,
    Variant::Corrected,
    Variant::ShieldedTrunk,
];

impl Variant {
    /// Name used in files and tables.
    pub fn name(self) -> &'static str {
        match self {
            Variant::Faithful => "faithful",
            Variant::Corrected => "corrected",
            Variant::ShieldedTrunk => "shielded-trunk",
        }
    }

    fn learner_config(self, base: &A2cConfig) -> A2cConfig {
        A2cConfig {
            detach_target: self != Variant::Faithful,
            critic_into_trunk: self != Variant::ShieldedTrunk,
            ..base.clone()
        }
    }
}

/// The settings of 13.8.3.
#[derive(Debug, Clone, PartialEq)]
pub struct Config {
    /// The learner (the chapter's; the variant sets the target's detachment).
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
}

impl Config {
    /// `Full`: the chapter's network and settings and its 8,000 episodes per run, 5 seeds per
    /// variant. `Smoke`: 2 seeds, 4 episodes of at most 40 steps, a 16-wide trunk, 3 evaluation
    /// episodes.
    pub fn for_scale(scale: Scale) -> Self {
        let full = Config {
            learner: A2cConfig::chapter(),
            episodes: 8000,
            seeds: 5,
            eval_episodes: 100,
            tail: 500,
            smooth: 100,
        };
        match scale {
            Scale::Full => full,
            Scale::Smoke => Config {
                learner: A2cConfig {
                    hidden: 16,
                    max_steps: 40,
                    ..A2cConfig::chapter()
                },
                episodes: 4,
                seeds: 2,
                eval_episodes: 3,
                tail: 2,
                smooth: 2,
            },
        }
    }

    fn validate(&self) -> Result<()> {
        if self.episodes == 0 || self.eval_episodes == 0 || self.tail == 0 || self.smooth == 0 {
            return Err(Error::InvalidConfig {
                field: "episodes",
                reason: "episodes, eval_episodes, tail and smooth must be > 0".into(),
            });
        }
        if self.tail > self.episodes {
            return Err(Error::InvalidConfig {
                field: "tail",
                reason: format!("tail {} exceeds episodes {}", self.tail, self.episodes),
            });
        }
        Ok(())
    }
}

/// One training run.
#[derive(Debug, Clone, PartialEq)]
pub struct Run {
    /// Every training episode.
    pub episodes: Vec<EpisodeStats>,
    /// Greedy evaluation: (steps, reached the flag) per episode.
    pub eval: Vec<(u32, bool)>,
    /// The largest |change| of any value-head parameter over training.
    pub value_head_max_change: f64,
}

/// Trains and evaluates one run of `variant` from base seed `seed`.
pub fn run_one(variant: Variant, seed: u64, cfg: &Config) -> Result<Run> {
    cfg.validate()?;
    let mut learner = A2c::new(
        &variant.learner_config(&cfg.learner),
        &mut rng::stream(seed, "init"),
    )?;
    let v0 = learner.value.params().to_vec();
    let mut env_rng = rng::stream(seed, "env");
    let mut policy_rng = rng::stream(seed, "policy");
    let mut episodes = Vec::with_capacity(cfg.episodes);
    for e in 0..cfg.episodes {
        episodes.push(learner.train_episode(e as u64, &mut env_rng, &mut policy_rng)?);
    }
    let value_head_max_change = learner
        .value
        .params()
        .iter()
        .zip(&v0)
        .map(|(a, b)| f64::from((a - b).abs()))
        .fold(0.0, f64::max);
    let eval = learner.evaluate(cfg.eval_episodes, &mut rng::stream(seed, "eval-env"))?;
    Ok(Run {
        episodes,
        eval,
        value_head_max_change,
    })
}

fn interval_json(i: Interval) -> serde_json::Value {
    json!({"estimate": i.mean, "low": i.low, "high": i.high})
}

fn fmt_ci(i: Interval, d: usize) -> String {
    format!("{:.d$} [{:.d$}, {:.d$}]", i.mean, i.low, i.high)
}

/// Figures plot at most ~2,000 points per series: with 8,000 episodes the SVGs would otherwise
/// be several times larger for no visible detail (the moving average is 100 episodes wide).
const MAX_PLOTTED_POINTS: usize = 2000;

/// `bounds` clips the band (not the mean) to a quantity's range: a normal interval over five
/// seeds of a share can otherwise reach below 0.
fn band(
    name: &str,
    runs: &[&Run],
    f: impl Fn(&EpisodeStats) -> f64,
    w: usize,
    bounds: (f64, f64),
) -> Series {
    let smooth: Vec<Vec<f64>> = runs
        .iter()
        .map(|r| stats::moving_average(&r.episodes.iter().map(&f).collect::<Vec<_>>(), w))
        .collect();
    let len = smooth.first().map_or(0, Vec::len);
    let stride = len.div_ceil(MAX_PLOTTED_POINTS).max(1);
    let thinned: Vec<Vec<f64>> = smooth
        .iter()
        .map(|xs| xs.iter().copied().step_by(stride).collect())
        .collect();
    let mut series = super::common::band_series(name, &thinned, |i| (i * stride) as f64);
    if let Some(b) = series.band.as_mut() {
        for (_, lo, hi) in b.iter_mut() {
            *lo = lo.clamp(bounds.0, bounds.1);
            *hi = hi.clamp(bounds.0, bounds.1);
        }
    }
    series
}

/// Runs 13.8.3.
pub fn run(ctx: &Ctx) -> Result<Report> {
    let cfg = Config::for_scale(ctx.scale);
    cfg.validate()?;
    let n = ctx.seed_count(cfg.seeds)?;
    let mut report = Report::new("13.8.3", "A2C on MountainCar-v0");
    let jobs = n * VARIANTS.len();
    let bar = crate::progress::bar(jobs as u64, "13.8.3");
    let runs = crate::seeds::run_parallel(
        ctx.seed,
        jobs,
        |j, _| run_one(VARIANTS[j / n], rng::run_seed(ctx.seed, j % n), &cfg),
        || bar.inc(1),
    )?;
    bar.finish_and_clear();

    let mut curves = Table::new(
        "curves",
        &[
            "variant",
            "seed",
            "episode",
            "shaped_return",
            "env_return",
            "reached_goal",
        ],
    );
    let mut per_seed = String::from(
        "| variant | seed | goal share, last 500 training episodes | greedy success (100 episodes) | greedy mean steps | value-head max change |\n|---|---|---|---|---|---|\n",
    );
    let mut pooled = String::from(
        "| variant | seeds | goal share, last 500 training episodes (pooled, Wilson 95%) | greedy success (pooled, Wilson 95%) | greedy success, mean over seeds (bootstrap 95%) | greedy mean steps (bootstrap 95%) |\n|---|---|---|---|---|---|\n",
    );
    let mut summary = serde_json::Map::new();
    let (mut s_ret, mut s_goal) = (vec![], vec![]);
    for (vi, v) in VARIANTS.iter().enumerate() {
        let vr: Vec<&Run> = runs[vi * n..(vi + 1) * n].iter().collect();
        let mut seeds_json = Vec::new();
        let (mut tail_k, mut eval_k) = (0usize, 0usize);
        let (mut rates, mut steps) = (vec![], vec![]);
        for (s, r) in vr.iter().enumerate() {
            let seed = rng::run_seed(ctx.seed, s);
            for (e, st) in r.episodes.iter().enumerate() {
                curves.push(vec![
                    Cell::from(v.name()),
                    Cell::from(seed),
                    e.into(),
                    st.shaped_return.into(),
                    st.env_return.into(),
                    Cell::Bool(st.reached_goal),
                ]);
            }
            let tail = &r.episodes[r.episodes.len() - cfg.tail..];
            let tk = tail.iter().filter(|e| e.reached_goal).count();
            let ek = r.eval.iter().filter(|e| e.1).count();
            let ms = stats::mean(&r.eval.iter().map(|e| f64::from(e.0)).collect::<Vec<_>>());
            tail_k += tk;
            eval_k += ek;
            rates.push(ek as f64 / r.eval.len() as f64);
            steps.push(ms);
            let (tw, ew) = (
                super::s13_07_dqn::wilson(tk, cfg.tail),
                super::s13_07_dqn::wilson(ek, r.eval.len()),
            );
            per_seed += &format!(
                "| {} | {seed} | {tk}/{} = {} | {ek}/{} = {} | {ms:.1} | {:.3e} |\n",
                v.name(),
                cfg.tail,
                fmt_ci(tw, 3),
                r.eval.len(),
                fmt_ci(ew, 2),
                r.value_head_max_change
            );
            seeds_json.push(json!({
                "seed": seed,
                "tail_goal_share": interval_json(tw),
                "training_episodes_reaching_goal": r.episodes.iter().filter(|e| e.reached_goal).count(),
                "greedy_success": interval_json(ew),
                "greedy_mean_steps": ms,
                "value_head_max_change": r.value_head_max_change,
            }));
        }
        let tail_pool = super::s13_07_dqn::wilson(tail_k, cfg.tail * n);
        let eval_pool = super::s13_07_dqn::wilson(eval_k, cfg.eval_episodes * n);
        let salt = ctx.seed.wrapping_add(100 * vi as u64);
        let rate_ci = stats::bootstrap_mean_ci(&rates, salt);
        let steps_ci = stats::bootstrap_mean_ci(&steps, salt + 1);
        pooled += &format!(
            "| {} | {n} | {tail_k}/{} = {} | {eval_k}/{} = {} | {} | {} |\n",
            v.name(),
            cfg.tail * n,
            fmt_ci(tail_pool, 3),
            cfg.eval_episodes * n,
            fmt_ci(eval_pool, 3),
            fmt_ci(rate_ci, 3),
            fmt_ci(steps_ci, 1)
        );
        summary.insert(
            v.name().to_string(),
            json!({
                "per_seed": seeds_json,
                "tail_goal_share_pooled": interval_json(tail_pool),
                "greedy_success_pooled": interval_json(eval_pool),
                "greedy_success_mean_over_seeds": interval_json(rate_ci),
                "greedy_mean_steps": interval_json(steps_ci),
            }),
        );
        s_ret.push(band(
            v.name(),
            &vr,
            |e| e.shaped_return,
            cfg.smooth,
            (f64::NEG_INFINITY, f64::INFINITY),
        ));
        s_goal.push(band(
            v.name(),
            &vr,
            |e| f64::from(u8::from(e.reached_goal)),
            cfg.smooth,
            (0.0, 1.0),
        ));
    }
    let mut trace = String::from(
        "| episode | chapter shaped return | faithful (mean [min, max] over seeds) | corrected | shielded-trunk |\n|---|---|---|---|---|\n",
    );
    for &(e, c) in &CHAPTER_TRACE {
        if e >= cfg.episodes {
            break;
        }
        let col = |vi: usize| {
            let xs: Vec<f64> = runs[vi * n..(vi + 1) * n]
                .iter()
                .map(|r| r.episodes[e].shaped_return)
                .collect();
            let lo = xs.iter().copied().fold(f64::INFINITY, f64::min);
            let hi = xs.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            format!("{:.1} [{lo:.1}, {hi:.1}]", stats::mean(&xs))
        };
        trace += &format!("| {e} | {c:.1} | {} | {} | {} |\n", col(0), col(1), col(2));
    }
    report.scalar("variants", serde_json::Value::Object(summary));
    report.scalar("seeds", n);
    report.scalar("episodes", cfg.episodes);
    report.scalar("eval_episodes", cfg.eval_episodes);
    report.scalar("tail_episodes", cfg.tail);
    report.table(curves);
    report.text("per_seed.md", per_seed);
    report.text("summary.md", pooled);
    report.text("trace.md", trace);
    let w = cfg.smooth;
    report.figure(
        "shaped_return",
        &format!(
            "Shaped return per episode ({w}-episode moving average), mean over seeds with 95% band"
        ),
        plot::line_chart(
            "A2C on MountainCar-v0",
            "episode",
            "shaped return",
            &s_ret,
            false,
        )?,
    );
    report.figure(
        "goal_rate",
        &format!("Share of training episodes that reach the flag ({w}-episode moving average)"),
        plot::line_chart(
            "Reaching the flag",
            "episode",
            "share of episodes",
            &s_goal,
            false,
        )?,
    );
    Ok(report)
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
}
