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
//!
//! Every run ends with a deterministic evaluation (μ(s) as the action) over
//! [`Config::eval_episodes`] episodes of Pendulum-v1 with its 200-step limit.

use super::{Ctx, Scale};
use crate::deep::reinforce::{Reinforce, ReinforceConfig, UpdateStats};
use crate::env::{Env, Pendulum};
use crate::report::plot::{self, Series};
use crate::report::{Cell, Report, Table};
use crate::rng;
use crate::stats::{self, Interval};
use crate::{Error, Result};
use serde_json::json;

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

/// The variants, in report order.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Variant {
    /// The chapter's loop.
    Faithful,
    /// Per-episode returns only.
    ReturnsFixed,
    /// Per-episode returns and per-step products.
    Corrected,
    /// `Corrected`, and each episode's cut at 300 steps bootstrapped from the critic.
    Bootstrapped,
}

/// All variants.
///
/// `Bootstrapped` comes last so that adding it left the other variants' salts, and so their
/// results, unchanged.
pub const VARIANTS: [Variant; 4] = [
    Variant::Faithful,
    Variant::ReturnsFixed,
    Variant::Corrected,
    Variant::Bootstrapped,
];

impl Variant {
    /// Name used in files and tables.
    pub fn name(self) -> &'static str {
        match self {
            Variant::Faithful => "faithful",
            Variant::ReturnsFixed => "returns-fixed",
            Variant::Corrected => "corrected",
            Variant::Bootstrapped => "bootstrapped",
        }
    }

    fn learner_config(self, base: &ReinforceConfig) -> ReinforceConfig {
        ReinforceConfig {
            per_episode_returns: self != Variant::Faithful,
            per_step_products: matches!(self, Variant::Corrected | Variant::Bootstrapped),
            bootstrap_cut: self == Variant::Bootstrapped,
            ..base.clone()
        }
    }
}

/// The settings of 13.8.2.
#[derive(Debug, Clone, PartialEq)]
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
}

impl Config {
    /// `Full`: the chapter's 3,000 updates for `faithful`, `corrected` and `bootstrapped`, 5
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
            seeds: 5,
            eval_episodes: 10,
            smooth: 20,
        };
        match scale {
            Scale::Full => full,
            Scale::Smoke => Config {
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
            },
        }
    }

    fn updates_of(&self, v: Variant) -> usize {
        if v == Variant::ReturnsFixed {
            self.updates_returns_fixed
        } else {
            self.updates
        }
    }

    fn validate(&self) -> Result<()> {
        if self.updates == 0 || self.updates_returns_fixed == 0 || self.eval_episodes == 0 {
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

/// One training run.
#[derive(Debug, Clone, PartialEq)]
pub struct Run {
    /// Statistics of every update.
    pub updates: Vec<UpdateStats>,
    /// Mean return per 200-step episode of the deterministic policy after training.
    pub eval_return: f64,
}

/// Trains one run of `variant` from base seed `seed`.
pub fn run_one(variant: Variant, seed: u64, cfg: &Config) -> Result<Run> {
    cfg.validate()?;
    let lc = variant.learner_config(&cfg.learner);
    let mut learner = Reinforce::new(
        &lc,
        &mut rng::stream(seed, "actor-init"),
        &mut rng::stream(seed, "critic-init"),
    )?;
    let mut env_rng = rng::stream(seed, "env");
    let mut policy_rng = rng::stream(seed, "policy");
    let n = cfg.updates_of(variant);
    let mut updates = Vec::with_capacity(n);
    for u in 0..n {
        learner.collect(&mut env_rng, &mut policy_rng)?;
        updates.push(learner.update(u as u64)?);
    }
    let mut eval_rng = rng::stream(seed, "eval-env");
    let mut env = Pendulum::new();
    let mut total = 0.0;
    for _ in 0..cfg.eval_episodes {
        let mut obs = env.reset(&mut eval_rng)?;
        loop {
            let step = env.step(learner.mean_action(&obs))?;
            total += step.reward;
            obs = step.obs;
            if step.done() {
                break;
            }
        }
    }
    Ok(Run {
        updates,
        eval_return: total / cfg.eval_episodes as f64,
    })
}

fn interval_json(i: Interval) -> serde_json::Value {
    json!({"estimate": i.mean, "low": i.low, "high": i.high})
}

fn fmt_ci(i: Interval, digits: usize) -> String {
    format!("{:.d$} [{:.d$}, {:.d$}]", i.mean, i.low, i.high, d = digits)
}

/// Mean over seeds with a 95% band of a per-update quantity, smoothed per seed first.
fn band_series(name: &str, runs: &[&Run], f: impl Fn(&UpdateStats) -> f64, w: usize) -> Series {
    let smooth: Vec<Vec<f64>> = runs
        .iter()
        .map(|r| stats::moving_average(&r.updates.iter().map(&f).collect::<Vec<_>>(), w))
        .collect();
    let bands = stats::curve_bands(&smooth);
    Series {
        name: name.to_string(),
        points: bands
            .iter()
            .enumerate()
            .map(|(e, b)| (e as f64, b.mean))
            .collect(),
        band: Some(
            bands
                .iter()
                .enumerate()
                .map(|(e, b)| (e as f64, b.low, b.high))
                .collect(),
        ),
    }
}

/// Runs 13.8.2.
pub fn run(ctx: &Ctx) -> Result<Report> {
    let cfg = Config::for_scale(ctx.scale);
    cfg.validate()?;
    let n = ctx.seed_count(cfg.seeds)?;
    let mut report = Report::new(
        "13.8.2-reinforce",
        "REINFORCE with a learned baseline on Pendulum-v1",
    );
    let jobs = n * VARIANTS.len();
    let bar = crate::progress::bar(jobs as u64, "13.8.2");
    // Longest jobs first (faithful and corrected), so the short ones fill the gaps at the end.
    let order: Vec<usize> = {
        let mut o: Vec<usize> = (0..jobs).collect();
        o.sort_by_key(|&j| std::cmp::Reverse(cfg.updates_of(VARIANTS[j / n])));
        o
    };
    let mut runs: Vec<Option<Run>> = vec![None; jobs];
    let done = crate::seeds::run_parallel(
        ctx.seed,
        jobs,
        |k, _| {
            let j = order[k];
            let (v, s) = (VARIANTS[j / n], j % n);
            run_one(v, rng::run_seed(ctx.seed, s), &cfg).map(|r| (j, r))
        },
        || bar.inc(1),
    )?;
    bar.finish_and_clear();
    for (j, r) in done {
        runs[j] = Some(r);
    }
    let runs: Vec<Run> = runs
        .into_iter()
        .map(|r| r.expect("every job ran"))
        .collect();

    let mut progress = Table::new(
        "progress",
        &["variant", "seed", "update", "avg_reward", "avg_entropy"],
    );
    let mut losses = Table::new(
        "losses",
        &[
            "variant",
            "seed",
            "update",
            "actor_loss",
            "critic_loss",
            "adv_sum",
        ],
    );
    let mut summary = serde_json::Map::new();
    let mut md = String::from(
        "| variant | updates | seeds | mean reward per 300-step episode, last 100 updates | mean entropy (nats), last 100 updates | deterministic policy, return per 200-step episode |\n|---|---|---|---|---|---|\n",
    );
    let (mut s_rew, mut s_ent, mut s_act, mut s_cri) = (vec![], vec![], vec![], vec![]);
    for (vi, v) in VARIANTS.iter().enumerate() {
        let vr: Vec<&Run> = runs[vi * n..(vi + 1) * n].iter().collect();
        for (s, r) in vr.iter().enumerate() {
            let seed = rng::run_seed(ctx.seed, s);
            for (u, st) in r.updates.iter().enumerate() {
                progress.push(vec![
                    Cell::from(v.name()),
                    Cell::from(seed),
                    u.into(),
                    st.avg_reward.into(),
                    st.avg_entropy.into(),
                ]);
                losses.push(vec![
                    Cell::from(v.name()),
                    Cell::from(seed),
                    u.into(),
                    st.actor_loss.into(),
                    st.critic_loss.into(),
                    st.adv_sum.into(),
                ]);
            }
        }
        let tail = |r: &Run, f: &dyn Fn(&UpdateStats) -> f64| {
            let k = r.updates.len().min(100);
            stats::mean(
                &r.updates[r.updates.len() - k..]
                    .iter()
                    .map(f)
                    .collect::<Vec<_>>(),
            )
        };
        let salt = ctx.seed.wrapping_add(100 * vi as u64);
        let rew: Vec<f64> = vr.iter().map(|r| tail(r, &|s| s.avg_reward)).collect();
        let ent: Vec<f64> = vr.iter().map(|r| tail(r, &|s| s.avg_entropy)).collect();
        let ev: Vec<f64> = vr.iter().map(|r| r.eval_return).collect();
        let (rew_ci, ent_ci, ev_ci) = (
            stats::bootstrap_mean_ci(&rew, salt),
            stats::bootstrap_mean_ci(&ent, salt + 1),
            stats::bootstrap_mean_ci(&ev, salt + 2),
        );
        md += &format!(
            "| {} | {} | {} | {} | {} | {} |\n",
            v.name(),
            cfg.updates_of(*v),
            n,
            fmt_ci(rew_ci, 1),
            fmt_ci(ent_ci, 2),
            fmt_ci(ev_ci, 1)
        );
        summary.insert(
            v.name().to_string(),
            json!({
                "updates": cfg.updates_of(*v),
                "last100_avg_reward": interval_json(rew_ci),
                "last100_avg_entropy": interval_json(ent_ci),
                "eval_return_per_200_steps": interval_json(ev_ci),
                "eval_return_per_seed": ev,
                "last100_avg_reward_per_seed": rew,
                "max_abs_adv_sum": vr.iter().flat_map(|r| r.updates.iter().map(|s| s.adv_sum.abs())).fold(0.0, f64::max),
            }),
        );
        let w = cfg.smooth;
        s_rew.push(band_series(v.name(), &vr, |s| s.avg_reward, w));
        s_ent.push(band_series(v.name(), &vr, |s| s.avg_entropy, w));
        s_act.push(band_series(v.name(), &vr, |s| s.actor_loss, w));
        s_cri.push(band_series(v.name(), &vr, |s| s.critic_loss, w));
    }

    // The chapter's printed rows beside ours (mean over seeds of the same update; range).
    let pick = |vi: usize, u: usize, f: &dyn Fn(&UpdateStats) -> f64| -> Option<(f64, f64, f64)> {
        let xs: Vec<f64> = runs[vi * n..(vi + 1) * n]
            .iter()
            .filter_map(|r| r.updates.get(u).map(f))
            .collect();
        (xs.len() == n).then(|| {
            let lo = xs.iter().copied().fold(f64::INFINITY, f64::min);
            let hi = xs.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            (stats::mean(&xs), lo, hi)
        })
    };
    let cell = |x: Option<(f64, f64, f64)>, d: usize| match x {
        Some((m, lo, hi)) => format!("{m:.d$} [{lo:.d$}, {hi:.d$}]"),
        None => "–".to_string(),
    };
    let mut trace = String::from(
        "| update | chapter reward | faithful reward | corrected reward | chapter entropy | faithful entropy | corrected entropy |\n|---|---|---|---|---|---|---|\n",
    );
    for &(u, cr, ce) in &CHAPTER_TRACE {
        if u >= cfg.updates {
            break;
        }
        trace += &format!(
            "| {u} | {cr:.2} | {} | {} | {ce:.2} | {} | {} |\n",
            cell(pick(0, u, &|s| s.avg_reward), 1),
            cell(pick(2, u, &|s| s.avg_reward), 1),
            cell(pick(0, u, &|s| s.avg_entropy), 2),
            cell(pick(2, u, &|s| s.avg_entropy), 2),
        );
    }

    report.scalar("variants", serde_json::Value::Object(summary));
    report.scalar("seeds", n);
    report.scalar("updates", cfg.updates);
    report.scalar("updates_returns_fixed", cfg.updates_returns_fixed);
    report.scalar(
        "steps_per_update",
        cfg.learner.episodes_per_update * cfg.learner.steps_per_episode,
    );
    report.scalar("eval_episodes", cfg.eval_episodes);
    report.table(progress);
    report.table(losses);
    report.text("summary.md", md);
    report.text("trace.md", trace);
    let w = cfg.smooth;
    let panels = [
        (
            "reward",
            "Average reward per episode",
            "reward per 300-step episode",
            s_rew,
            false,
        ),
        (
            "entropy",
            "Average policy entropy",
            "entropy (nats)",
            s_ent,
            false,
        ),
        ("actor_loss", "Actor loss", "actor loss", s_act, false),
        (
            "critic_loss",
            "Critic loss (MSE)",
            "MSE, log scale",
            s_cri,
            true,
        ),
    ];
    for (name, title, ylabel, series, log) in panels {
        report.figure(
            name,
            &format!("{title}: {w}-update moving average, mean over seeds with 95% band"),
            plot::line_chart(title, "update", ylabel, &series, log)?,
        );
    }
    Ok(report)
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
        let base = ReinforceConfig::chapter();
        let f = Variant::Faithful.learner_config(&base);
        assert!(!f.per_episode_returns && !f.per_step_products);
        let r = Variant::ReturnsFixed.learner_config(&base);
        assert!(r.per_episode_returns && !r.per_step_products);
        let c = Variant::Corrected.learner_config(&base);
        assert!(c.per_episode_returns && c.per_step_products && !c.bootstrap_cut);
        let b = Variant::Bootstrapped.learner_config(&base);
        assert!(b.per_episode_returns && b.per_step_products && b.bootstrap_cut);
    }
}
