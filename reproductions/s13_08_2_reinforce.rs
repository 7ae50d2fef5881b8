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

use super::common::SeedStat;
use super::{Ctx, Scale};
use crate::deep::reinforce::{Reinforce, ReinforceConfig, UpdateStats};
use crate::env::{Env, Pendulum};
use crate::pages::methods::MethodRow;
use crate::pages::threshold;
use crate::report::plot::{self, Series};
use crate::report::{Cell, Report, Table};
use crate::results::{Derived, Section};
use crate::rng;
use crate::stats;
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
///
/// Serialized as the summary's `config`; settings marked `serde(skip)` are not part of it.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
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
];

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

/// Mean over seeds with a 95% band of a per-update quantity, smoothed per seed first.
fn band_series(name: &str, smooth: stats::CurveBands) -> Result<Series> {
    let bands = smooth.finish()?;
    Ok(Series {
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
    })
}

/// What one variant keeps of its runs as they arrive: its part of the progress and losses
/// tables (spooled), the per-seed numbers of the summary, the figures' smoothed curves folded
/// into their bands (reward, entropy, actor loss, critic loss), and each seed's reward and
/// entropy at the updates of [`CHAPTER_TRACE`] (`None` past its last update).
struct Kept {
    progress: Table,
    losses: Table,
    rew: Vec<f64>,
    ent: Vec<f64>,
    ev: Vec<f64>,
    max_abs_adv_sum: f64,
    bands: [stats::CurveBands; 4],
    trace: Vec<Vec<Option<(f64, f64)>>>,
}

impl Kept {
    fn push(&mut self, v: Variant, seed: u64, r: &Run, w: usize, traced: &[usize]) -> Result<()> {
        for (u, st) in r.updates.iter().enumerate() {
            self.progress.push(vec![
                Cell::from(v.name()),
                Cell::from(seed),
                u.into(),
                st.avg_reward.into(),
                st.avg_entropy.into(),
            ]);
            self.losses.push(vec![
                Cell::from(v.name()),
                Cell::from(seed),
                u.into(),
                st.actor_loss.into(),
                st.critic_loss.into(),
                st.adv_sum.into(),
            ]);
        }
        let tail = |f: &dyn Fn(&UpdateStats) -> f64| {
            let k = r.updates.len().min(100);
            stats::mean(
                &r.updates[r.updates.len() - k..]
                    .iter()
                    .map(f)
                    .collect::<Vec<_>>(),
            )
        };
        self.rew.push(tail(&|s| s.avg_reward));
        self.ent.push(tail(&|s| s.avg_entropy));
        self.ev.push(r.eval_return);
        self.max_abs_adv_sum = r
            .updates
            .iter()
            .map(|s| s.adv_sum.abs())
            .fold(self.max_abs_adv_sum, f64::max);
        let quantities: [fn(&UpdateStats) -> f64; 4] = [
            |s| s.avg_reward,
            |s| s.avg_entropy,
            |s| s.actor_loss,
            |s| s.critic_loss,
        ];
        for (b, f) in self.bands.iter_mut().zip(quantities) {
            let smooth = stats::moving_average(&r.updates.iter().map(f).collect::<Vec<_>>(), w);
            b.push(&smooth)?;
        }
        self.trace.push(
            traced
                .iter()
                .map(|&u| r.updates.get(u).map(|s| (s.avg_reward, s.avg_entropy)))
                .collect(),
        );
        Ok(())
    }
}

/// Runs 13.8.2.
pub fn run(ctx: &Ctx) -> Result<Report> {
    let mut cfg = Config::for_scale(ctx.scale);
    cfg.validate()?;
    let n = ctx.seed_count(cfg.seeds)?;
    cfg.seeds = n;
    let mut report = Report::new(
        "13.8.2-reinforce",
        "REINFORCE with a learned baseline on Pendulum-v1",
    );
    // Longest jobs first (faithful and corrected), so the short ones fill the gaps at the end.
    let longest_first: Vec<usize> = {
        let mut o: Vec<usize> = (0..VARIANTS.len()).collect();
        o.sort_by_key(|&v| std::cmp::Reverse(cfg.updates_of(VARIANTS[v])));
        o
    };
    // Every update of every seed, spooled so that memory does not grow with the seeds; one
    // part per variant, since the grid hands the variants over longest first.
    let progress_columns = ["variant", "seed", "update", "avg_reward", "avg_entropy"];
    let losses_columns = [
        "variant",
        "seed",
        "update",
        "actor_loss",
        "critic_loss",
        "adv_sum",
    ];
    let mut kept: Vec<Kept> = VARIANTS
        .iter()
        .map(|_| {
            Ok(Kept {
                progress: Table::spooled("progress", &progress_columns)?,
                losses: Table::spooled("losses", &losses_columns)?,
                rew: Vec::new(),
                ent: Vec::new(),
                ev: Vec::new(),
                max_abs_adv_sum: 0.0,
                bands: [
                    stats::CurveBands::new()?,
                    stats::CurveBands::new()?,
                    stats::CurveBands::new()?,
                    stats::CurveBands::new()?,
                ],
                trace: Vec::new(),
            })
        })
        .collect::<Result<_>>()?;
    let traced: Vec<usize> = CHAPTER_TRACE
        .iter()
        .map(|&(u, _, _)| u)
        .take_while(|&u| u < cfg.updates)
        .collect();
    crate::seeds::Grid::new("13.8.2", ctx.seed, &VARIANTS, n)
        .variant_order(&longest_first)
        .run(
            |&v, at| run_one(v, at.seed, &cfg),
            |v, at, r| kept[at.variant].push(*v, at.seed, &r, cfg.smooth, &traced),
        )?;

    let mut summary = serde_json::Map::new();
    let mut md = String::from(
        "| variant | updates | seeds | mean reward per 300-step episode, last 100 updates | mean entropy (nats), last 100 updates | deterministic policy, return per 200-step episode |\n|---|---|---|---|---|---|\n",
    );
    let (mut s_rew, mut s_ent, mut s_act, mut s_cri) = (vec![], vec![], vec![], vec![]);
    // The tables in variant order: the first variant's parts, then the others' appended.
    let (mut progress, mut losses) = (
        Table::spooled("progress", &progress_columns)?,
        Table::spooled("losses", &losses_columns)?,
    );
    for k in &mut kept {
        let empty = |columns: &[&str]| Table::new("", columns);
        progress.append(std::mem::replace(&mut k.progress, empty(&progress_columns)))?;
        losses.append(std::mem::replace(&mut k.losses, empty(&losses_columns)))?;
    }
    let mut traces = Vec::new();
    for (v, k) in VARIANTS.iter().zip(kept) {
        let (rew, ent, ev) = (k.rew, k.ent, k.ev);
        let (rew_ci, ent_ci, ev_ci) = (SeedStat::of(&rew), SeedStat::of(&ent), SeedStat::of(&ev));
        md += &format!(
            "| {} | {} | {} | {} | {} | {} |\n",
            v.name(),
            cfg.updates_of(*v),
            n,
            rew_ci.md(1),
            ent_ci.md(2),
            ev_ci.md(1)
        );
        summary.insert(
            v.name().to_string(),
            json!({
                "updates": cfg.updates_of(*v),
                "last100_avg_reward": rew_ci.estimate_json(),
                "last100_avg_entropy": ent_ci.estimate_json(),
                "eval_return_per_200_steps": ev_ci.estimate_json(),
                "eval_return_per_seed": ev,
                "last100_avg_reward_per_seed": rew,
                "max_abs_adv_sum": k.max_abs_adv_sum,
            }),
        );
        let [b_rew, b_ent, b_act, b_cri] = k.bands;
        s_rew.push(band_series(v.name(), b_rew)?);
        s_ent.push(band_series(v.name(), b_ent)?);
        s_act.push(band_series(v.name(), b_act)?);
        s_cri.push(band_series(v.name(), b_cri)?);
        traces.push(k.trace);
    }

    // The chapter's printed rows beside ours (mean over seeds of the same update; range).
    let pick = |vi: usize, u: usize, f: &dyn Fn(&(f64, f64)) -> f64| -> Option<(f64, f64, f64)> {
        let t = traced.iter().position(|&x| x == u)?;
        let xs: Vec<f64> = traces[vi]
            .iter()
            .filter_map(|r: &Vec<Option<(f64, f64)>>| r[t].as_ref().map(f))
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
            cell(pick(0, u, &|s| s.0), 1),
            cell(pick(2, u, &|s| s.0), 1),
            cell(pick(0, u, &|s| s.1), 2),
            cell(pick(2, u, &|s| s.1), 2),
        );
    }

    report.scalar("variants", serde_json::Value::Object(summary));
    report.scalar("config", &cfg);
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
    report.table(baselines(
        &cfg,
        &crate::deep::baselines::run_seeds(ctx.seed, n),
    )?);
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

/// The values and claims of the 13.8.2 REINFORCE page, from every update of every run
/// (progress.csv, losses.csv), the per-seed summaries and the chapter's printed rows.
pub fn derive(s: &Section) -> Result<Derived> {
    use super::common::{seed_count, seed_mean};
    use crate::report::claims::{Check, Claims, Rel};
    use crate::report::values::Value;
    let setting = |name: &str, x: f64, digits: u8| Value::number(name, x, "", "setting", digits);
    let cfg = super::run_config::RunConfig::of(s)?;
    let l = cfg.at("learner")?;
    let updates = cfg.number("updates")?;
    let entropy_beta = l.number("entropy_beta")?;
    let smooth_window = cfg.number("smooth")? as usize;
    let mut values = vec![
        cfg.setting("config.updates", "updates")?,
        cfg.setting("config.updates_returns_fixed", "updates_returns_fixed")?,
        cfg.setting("config.seeds", "seeds")?,
        cfg.setting("config.eval_episodes", "eval_episodes")?,
        setting(
            "config.steps_per_update",
            l.number("episodes_per_update")? * l.number("steps_per_episode")?,
            0,
        ),
        l.setting("config.hidden", "hidden")?,
        // Pendulum-v1's observation (cos θ, sin θ, angular velocity).
        setting("config.inputs", 3.0, 0),
        l.setting("config.episodes_per_update", "episodes_per_update")?,
        l.setting("config.steps_per_episode", "steps_per_episode")?,
        cfg.setting("config.smooth", "smooth")?,
        l.setting("config.clip", "clip")?,
        l.setting("config.gamma", "gamma")?,
        l.setting("config.lr_actor", "lr_actor")?,
        l.setting("config.lr_critic", "lr_critic")?,
        l.setting("config.entropy_beta", "entropy_beta")?,
        setting("window.tail", 100.0, 0),
        Value::number(
            "env.limit",
            200.0,
            "steps",
            "Pendulum-v1's time limit (Gymnasium 1.2.3)",
            0,
        ),
        setting("chapter.seed", 42.0, 0),
        setting("chapter.first_entropy", CHAPTER_TRACE[0].2, 2),
        setting(
            "chapter.last_entropy",
            CHAPTER_TRACE[CHAPTER_TRACE.len() - 1].2,
            2,
        ),
    ];
    let progress = s.table("progress")?;
    let losses = s.table("losses")?;
    let names = ["faithful", "returns-fixed", "corrected", "bootstrapped"];
    // Per variant: per seed (in seed order) the series over updates.
    type Series = Vec<Vec<f64>>;
    let by_seed =
        |t: &crate::results::CsvTable, col: &str| -> Result<Series> { t.f64s_by("seed", col) };
    let mut reward = std::collections::BTreeMap::new();
    let mut entropy = std::collections::BTreeMap::new();
    let mut actor = std::collections::BTreeMap::new();
    let mut critic = std::collections::BTreeMap::new();
    for v in names {
        let p = progress.filter("variant", v)?;
        let q = losses.filter("variant", v)?;
        reward.insert(v, by_seed(&p, "avg_reward")?);
        entropy.insert(v, by_seed(&p, "avg_entropy")?);
        actor.insert(v, by_seed(&q, "actor_loss")?);
        critic.insert(v, by_seed(&q, "critic_loss")?);
    }
    let window =
        |xs: &[f64], from: usize, to: usize| stats::mean(&xs[from.min(xs.len())..to.min(xs.len())]);
    let per_seed_window = |m: &Series, from: usize, to: usize| {
        m.iter().map(|x| window(x, from, to)).collect::<Vec<f64>>()
    };
    let tail = |m: &Series| {
        m.iter()
            .map(|x| window(x, x.len().saturating_sub(100), x.len()))
            .collect::<Vec<f64>>()
    };
    let eval = |v: &str| -> Result<Vec<f64>> {
        s.json(&format!("variants.{v}.eval_return_per_seed"))?
            .as_array()
            .map(|a| a.iter().filter_map(serde_json::Value::as_f64).collect())
            .ok_or_else(|| {
                Error::format(
                    "13.8.2-reinforce summary",
                    format!("{v}: eval_return_per_seed"),
                )
            })
    };
    let n = reward["faithful"].len();
    for v in names {
        let key = v.replace('-', "_");
        values.push(seed_mean(
            &format!("{key}.tail_reward"),
            &tail(&reward[v]),
            "reward per episode",
            0,
        ));
        values.push(seed_mean(
            &format!("{key}.tail_entropy"),
            &tail(&entropy[v]),
            "nats",
            2,
        ));
        values.push(seed_mean(
            &format!("{key}.eval"),
            &eval(v)?,
            "return per 200-step episode",
            0,
        ));
        values.push(seed_mean(
            &format!("{key}.tail_actor_loss"),
            &tail(&actor[v]),
            "",
            2,
        ));
        values.push(Value::number(
            &format!("{key}.max_abs_adv_sum"),
            s.number(&format!("variants.{v}.max_abs_adv_sum"))?,
            "",
            "largest |Σ Â| over every update of every seed",
            5,
        ));
    }
    // The chapter's printed rows beside our mean and range over seeds at the same update.
    let (mut ent_below, mut rew_inside, mut rows) = (0usize, 0usize, 0usize);
    const QUOTED_UPDATES: [usize; 4] = [100, 300, 1000, 2900];
    let mut quoted = std::collections::BTreeMap::new();
    for &(u, cr, ce) in &CHAPTER_TRACE {
        if u >= updates as usize {
            break;
        }
        rows += 1;
        let at = |m: &Series| m.iter().map(|x| x[u]).collect::<Vec<f64>>();
        let (es, rs) = (at(&entropy["faithful"]), at(&reward["faithful"]));
        if ce < stats::quantile(&es, 0.0) {
            ent_below += 1;
        }
        if cr >= stats::quantile(&rs, 0.0) && cr <= stats::quantile(&rs, 1.0) {
            rew_inside += 1;
        }
        if QUOTED_UPDATES.contains(&u) {
            quoted.insert(u, (stats::mean(&es), ce));
        }
    }
    // A shorter run (smoke scale) has no row at these updates: its values are NaN.
    for u in QUOTED_UPDATES {
        values.push(Value::count(
            &format!("window.quoted_{u}"),
            u as u64,
            "update",
            "a row of the chapter's printed trace quoted beside ours",
        ));
        let (ours, chapter) = quoted.get(&u).copied().unwrap_or((f64::NAN, f64::NAN));
        values.push(Value::number(
            &format!("faithful.entropy_at_{u}"),
            ours,
            "nats",
            "mean over seeds at this update",
            2,
        ));
        values.push(Value::number(
            &format!("chapter.entropy_at_{u}"),
            chapter,
            "nats",
            "the chapter's printed row",
            2,
        ));
    }
    values.push(seed_count(
        "chapter.entropy_rows_below",
        ent_below,
        rows,
        "rows",
    ));
    values.push(seed_count(
        "chapter.reward_rows_inside",
        rew_inside,
        rows,
        "rows",
    ));
    let f_tail_ent = tail(&entropy["faithful"]);
    let f_tail_actor = tail(&actor["faithful"]);
    let beta_h: Vec<f64> = f_tail_ent.iter().map(|h| -entropy_beta * h).collect();
    values.push(Value::number(
        "faithful.minus_beta_h",
        stats::mean(&beta_h),
        "",
        "−β times the mean entropy, last 100 updates",
        2,
    ));
    // returns-fixed against faithful over the same updates, 200–299.
    // The last hundred updates returns-fixed ran, the end of its shorter run.
    let (rf_from, rf_to) = (200, 300);
    let rf_ent = per_seed_window(&entropy["returns-fixed"], rf_from, rf_to);
    let f_ent_200 = per_seed_window(&entropy["faithful"], rf_from, rf_to);
    values.push(setting("window.returns_fixed_from", rf_from as f64, 0));
    values.push(setting("window.returns_fixed_to", (rf_to - 1) as f64, 0));
    values.push(seed_mean(
        "returns_fixed.entropy_200_299",
        &rf_ent,
        "nats",
        2,
    ));
    values.push(seed_mean("faithful.entropy_200_299", &f_ent_200, "nats", 2));
    // corrected: entropy falls, critic error after 1,000 updates.
    let c_first = per_seed_window(&entropy["corrected"], 0, 100);
    let c_last = tail(&entropy["corrected"]);
    values.push(seed_mean("corrected.first_entropy", &c_first, "nats", 2));
    let (critic_from, critic_to) = (1000, 1100);
    let c_critic_1000 = per_seed_window(&critic["corrected"], critic_from, critic_to);
    values.push(setting("window.critic_from", critic_from as f64, 0));
    values.push(setting("window.critic_to", (critic_to - 1) as f64, 0));
    values.push(seed_mean(
        "corrected.critic_mse_1000",
        &c_critic_1000,
        "squared return",
        0,
    ));
    values.push(Value::number(
        "corrected.critic_rmse_1000",
        stats::mean(&c_critic_1000).sqrt(),
        "return",
        "square root of the mean squared error over updates 1,000–1,099",
        0,
    ));
    let f_tail_reward = tail(&reward["faithful"]);
    let c_tail_reward = tail(&reward["corrected"]);
    let below_faithful = c_tail_reward
        .iter()
        .filter(|&&r| r < stats::quantile(&f_tail_reward, 0.0))
        .count();
    values.push(seed_count(
        "corrected.seeds_below_faithful",
        below_faithful,
        n,
        "seeds",
    ));
    for (i, r) in c_tail_reward.iter().enumerate() {
        values.push(Value::number(
            &format!("corrected.seed{i}.tail_reward"),
            *r,
            "reward per episode",
            "one seed, last 100 updates",
            0,
        ));
    }
    let (f_eval, c_eval, b_eval) = (eval("faithful")?, eval("corrected")?, eval("bootstrapped")?);
    // The trivial baselines under the same evaluation, on the same seeds (baselines.csv), and
    // each variant against the best of them: a family of tests of its own (see
    // `super::baselines::beats_each`), so the page's comparisons between variants keep theirs.
    let trivial = super::baselines::Baselines::read(
        s.table("baselines")?,
        "eval_return",
        &super::baselines::seed_order(&progress.filter("variant", "corrected")?)?,
    )?;
    values.extend(trivial.values("eval", "return per 200-step episode", 0));
    let rf_eval = eval("returns-fixed")?;
    let (vs_values, vs_checks) = super::baselines::beats_each(
        &[
            ("faithful", &f_eval),
            ("returns_fixed", &rf_eval),
            ("corrected", &c_eval),
            ("bootstrapped", &b_eval),
        ],
        &trivial,
    );
    values.extend(vs_values);
    // rliable's view of the deterministic evaluation, and what the paired tests can detect.
    let scores = [
        super::common::Scores {
            key: "faithful",
            per_seed: &f_eval,
        },
        super::common::Scores {
            key: "corrected",
            per_seed: &c_eval,
        },
        super::common::Scores {
            key: "bootstrapped",
            per_seed: &b_eval,
        },
    ];
    values.extend(super::common::rliable_values(
        &scores,
        &[("bootstrapped", "corrected"), ("corrected", "faithful")],
        "return",
        0,
    ));
    values.extend(super::common::power_settings());
    let diff = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(x, y)| x - y).collect::<Vec<f64>>();
    values.extend(super::common::detectable_values(
        "bootstrapped_vs_corrected.eval",
        &diff(&b_eval, &c_eval),
        "return",
        0,
    ));
    values.extend(super::common::detectable_values(
        "corrected_vs_faithful.eval",
        &diff(&c_eval, &f_eval),
        "return",
        0,
    ));
    let cf_gap = stats::mean(&c_eval) - stats::mean(&f_eval);
    values.push(Value::number(
        "corrected_vs_faithful.eval_gap",
        cf_gap,
        "return",
        "mean over seeds of corrected − faithful, deterministic evaluation",
        0,
    ));
    let bc_gap = stats::mean(&b_eval) - stats::mean(&c_eval);
    values.extend([
        Value::number(
            "bootstrapped_vs_corrected.eval_gap",
            bc_gap,
            "return",
            "mean over seeds of bootstrapped − corrected, deterministic evaluation",
            0,
        ),
        super::common::power_at_gap("bootstrapped_vs_corrected.eval", &diff(&b_eval, &c_eval)),
        super::common::power_at_gap("corrected_vs_faithful.eval", &diff(&c_eval, &f_eval)),
    ]);
    let bc_mdd = values
        .iter()
        .find(|v| v.name == "power.bootstrapped_vs_corrected.eval.mdd")
        .map_or(f64::NAN, |v| v.estimate);
    let cf_mdd = values
        .iter()
        .find(|v| v.name == "power.corrected_vs_faithful.eval.mdd")
        .map_or(f64::NAN, |v| v.estimate);
    let profile = super::common::profile_figure(
        "profile",
        "REINFORCE variants on Pendulum-v1: performance profile of the deterministic evaluation",
        "deterministic return per 200-step episode",
        &scores,
    )?;
    values.push(Value::number(
        "corrected.eval_min",
        stats::quantile(&c_eval, 0.0),
        "return",
        "worst seed",
        0,
    ));
    values.push(Value::number(
        "corrected.eval_max",
        stats::quantile(&c_eval, 1.0),
        "return",
        "best seed",
        0,
    ));
    values.push(Value::number(
        "bootstrapped.eval_min",
        stats::quantile(&b_eval, 0.0),
        "return",
        "worst seed",
        0,
    ));
    values.push(Value::number(
        "bootstrapped.eval_max",
        stats::quantile(&b_eval, 1.0),
        "return",
        "best seed",
        0,
    ));
    let b_tail = tail(&reward["bootstrapped"]);
    let threshold = -1000.0;
    values.push(Value::number(
        "threshold",
        threshold,
        "reward per episode",
        "a round level, half way from the faithful level to a swing-up",
        0,
    ));
    let b_pass = b_tail.iter().filter(|&&r| r > threshold).count();
    values.push(seed_count(
        "bootstrapped.seeds_above_threshold",
        b_pass,
        n,
        "seeds",
    ));
    // The bootstrapped mean curve (smoothed like the figure): its fall and recovery late on.
    let mean_curve: Vec<f64> = (0..reward["bootstrapped"][0].len())
        .map(|u| {
            stats::mean(
                &reward["bootstrapped"]
                    .iter()
                    .map(|x| x[u])
                    .collect::<Vec<f64>>(),
            )
        })
        .collect();
    let smooth = stats::moving_average(&mean_curve, smooth_window);
    let (from, to) = (2000, 2800.min(smooth.len()));
    let (mut peak, mut drop, mut trough_at) = (f64::NEG_INFINITY, 0.0f64, 0usize);
    for (u, &y) in smooth.iter().enumerate().take(to).skip(from) {
        peak = peak.max(y);
        if peak - y > drop {
            drop = peak - y;
            trough_at = u;
        }
    }
    values.push(Value::number(
        "bootstrapped.late_drop",
        drop,
        "reward per episode",
        "largest fall of the smoothed mean curve between updates 2,000 and 2,800",
        0,
    ));
    values.push(Value::count(
        "bootstrapped.late_drop_at",
        trough_at as u64,
        "update",
        "where that fall bottoms out",
    ));
    // After the first few hundred updates, where the figure shows both critics settled.
    let critic_after = 500;
    let c_crit = per_seed_window(&critic["corrected"], critic_after, usize::MAX);
    let b_crit = per_seed_window(&critic["bootstrapped"], critic_after, usize::MAX);
    values.push(setting("window.critic_after", critic_after as f64, 0));
    values.push(seed_mean(
        "corrected.critic_after_500",
        &c_crit,
        "squared return",
        0,
    ));
    values.push(seed_mean(
        "bootstrapped.critic_after_500",
        &b_crit,
        "squared return",
        0,
    ));
    // Between variants: exact paired sign-flip tests (the same seeds for every variant),
    // Holm-adjusted over the page; the counts of seeds are quoted beside them.
    let paired = |a: &[f64], b: &[f64]| Check::Greater {
        a: a.to_vec(),
        b: b.to_vec(),
        shift: 0.0,
        paired: true,
    };
    let wins = |a: &[f64], b: &[f64]| a.iter().zip(b).filter(|(x, y)| x > y).count();
    let f_ent_late = per_seed_window(&entropy["faithful"], 2800, 3000);
    let f_ent_early = per_seed_window(&entropy["faithful"], 0, 100);
    let counts = [
        (
            "faithful.entropy_rising_seeds",
            wins(&f_ent_late, &f_ent_early),
        ),
        (
            "returns_fixed.entropy_above_seeds",
            wins(&rf_ent, &f_ent_200),
        ),
        ("corrected.entropy_falling_seeds", wins(&c_first, &c_last)),
        (
            "corrected.eval_above_faithful_seeds",
            wins(&c_eval, &f_eval),
        ),
        (
            "bootstrapped.eval_above_corrected_seeds",
            wins(&b_eval, &c_eval),
        ),
        (
            "bootstrapped.tail_above_corrected_seeds",
            wins(&b_tail, &c_tail_reward),
        ),
        (
            "bootstrapped.critic_below_corrected_seeds",
            wins(&c_crit, &b_crit),
        ),
    ];
    for &(name, k) in &counts {
        values.push(seed_count(name, k, n, "seeds"));
    }
    values.push(Value::number(
        "corrected.eval_vs_faithful_p",
        crate::stats::onesided::paired_greater(&c_eval, &f_eval).p,
        "",
        "exact sign-flip test by seed, one-sided",
        3,
    ));
    for (name, a, b) in [
        ("bootstrapped.eval_vs_corrected_p", &b_eval, &c_eval),
        ("bootstrapped.tail_vs_corrected_p", &b_tail, &c_tail_reward),
    ] {
        values.push(Value::number(
            name,
            crate::stats::onesided::paired_greater(a, b).p,
            "",
            "exact sign-flip test by seed, one-sided",
            3,
        ));
    }
    values.push(Value::number(
        "min_paired_p",
        0.5f64.powi(n as i32),
        "",
        "1 / 2^n: the smallest one-sided p of an exact sign-flip test over n seeds",
        3,
    ));
    // "never reaches a thousandth in any update": the broadcast factor of every update of
    // every faithful run against 1e-3. The advantages are normalised to unit spread, so their
    // sum is zero but for rounding; 1e-3 is a thousandth of one advantage's spread, the bound
    // this claim used before it moved to the page.
    let adv_bound = 1e-3;
    let f_adv = losses.filter("variant", "faithful")?.f64s("adv_sum")?;
    let adv_over = f_adv.iter().filter(|x| x.abs() >= adv_bound).count();
    values.push(Value::number(
        "faithful.adv_sum_bound",
        adv_bound,
        "",
        "a thousandth of one normalised advantage's spread",
        3,
    ));
    values.push(
        Value::count(
            "faithful.adv_sum_over_bound",
            adv_over as u64,
            "updates",
            "count over every update of every faithful seed",
        )
        .with_n(f_adv.len()),
    );
    let mut c = Claims::new(&values);
    // Holm's first step multiplies the smallest p by the number of comparisons.
    c.check(
        "seeds_can_decide",
        Check::Compare {
            left: 0.5f64.powi(n as i32) * counts.len() as f64,
            rel: Rel::Less,
            right: crate::report::claims::ALPHA,
        },
    );
    // Where the observed gaps fall against what ten seeds detect depends on the draw of seeds:
    // the page writes a sentence for either side.
    c.either(
        "corrected_gap_below_mdd",
        Check::Compare {
            left: cf_gap,
            rel: Rel::Less,
            right: cf_mdd,
        },
    );
    c.check(
        "bootstrapped_gap_below_mdd",
        Check::Compare {
            left: bc_gap,
            rel: Rel::Less,
            right: bc_mdd,
        },
    );
    // A majority of the printed rows: "fails the way the chapter's did".
    c.check(
        "faithful_like_chapter",
        Check::Count {
            k: rew_inside as u64,
            n: rows as u64,
            at_least: rows as u64 / 2 + 1,
            at_most: rows as u64,
        },
    );
    c.check(
        "faithful_entropy_path",
        Check::all(wins(&f_ent_late, &f_ent_early), n),
    );
    c.check(
        "faithful_faster_than_chapter",
        Check::Count {
            k: ent_below as u64,
            n: rows as u64,
            at_least: rows as u64 / 2 + 1,
            at_most: rows as u64,
        },
    );
    c.check("faithful_adv_sum_tiny", Check::none(adv_over, f_adv.len()));
    c.check(
        "faithful_actor_loss_is_entropy",
        Check::Exact {
            value: stats::mean(&f_tail_actor),
            reference: stats::mean(&beta_h),
            tol: 0.01,
        },
    );
    c.check("returns_fixed_entropy_faster", paired(&rf_ent, &f_ent_200));
    c.check("corrected_entropy_falls", paired(&c_first, &c_last));
    // "below the lowest faithful seed" in some seeds: at least one.
    c.check(
        "corrected_mixed_seeds",
        Check::Count {
            k: below_faithful as u64,
            n: n as u64,
            at_least: 1,
            at_most: n as u64,
        },
    );
    c.check("corrected_eval_better", paired(&c_eval, &f_eval));
    // An RMS error above 100 in return units; the bound is the one this claim had before it
    // moved to the page, and no outside source for it is recorded.
    c.check(
        "corrected_critic_slow",
        Check::Compare {
            left: stats::mean(&c_critic_1000).sqrt(),
            rel: Rel::Greater,
            right: 100.0,
        },
    );
    c.check(
        "bootstrapped_eval",
        Check::Compare {
            left: crate::stats::onesided::paired_greater(&b_eval, &c_eval).p,
            rel: Rel::AtLeast,
            right: crate::report::claims::ALPHA,
        },
    );
    c.check(
        "bootstrapped_tail_reward",
        Check::Compare {
            left: crate::stats::onesided::paired_greater(&b_tail, &c_tail_reward).p,
            rel: Rel::AtLeast,
            right: crate::report::claims::ALPHA,
        },
    );
    c.check(
        "bootstrapped_threshold",
        Check::Count {
            k: b_pass as u64,
            n: n as u64,
            at_least: 1,
            at_most: n as u64,
        },
    );
    c.check(
        "bootstrapped_unstable",
        Check::Compare {
            left: drop,
            rel: Rel::Greater,
            right: 300.0,
        },
    );
    c.check("bootstrapped_critic_better", paired(&c_crit, &b_crit));
    // Whether each variant beats the best trivial baseline: the page has a sentence for either
    // verdict.
    for (id, check) in vs_checks {
        c.either(&id, check);
    }
    let claims = c.finish()?;
    Ok(Derived {
        values,
        claims,
        figures: vec![profile],
    })
}

/// The trivial baselines under this page's deterministic evaluation (`baselines.csv`): the
/// uniformly random torque and zero torque, each reset from every seed's own `eval-env`
/// stream for [`Config::eval_episodes`] episodes of Pendulum-v1 with its 200-step limit, as
/// [`run_one`] evaluates a trained policy; one mean return per episode per policy and seed.
pub fn baselines(cfg: &Config, seeds: &[u64]) -> Result<Table> {
    let mut t = Table::new("baselines", &["policy", "seed", "eval_return"]);
    for e in
        crate::deep::baselines::evaluate_all(Pendulum::new, seeds, "eval-env", cfg.eval_episodes)?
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
