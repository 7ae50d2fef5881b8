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

use super::common::{SeedStat, fmt_ci, interval_json, seed_count, seed_mean, seed_share};
use super::{Ctx, Scale};
use crate::deep::a2c::{A2c, A2cConfig, EpisodeStats};
use crate::pages::methods::MethodRow;
use crate::pages::threshold;
use crate::report::plot::{self, Series};
use crate::report::{Cell, Report, Table};
use crate::results::{Derived, Section};
use crate::rng;
use crate::stats;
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
///
/// Serialized as the summary's `config`; settings marked `serde(skip)` are not part of it.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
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

/// This section's rows of the 13.10.1 method table.
pub const METHODS: &[MethodRow] = &[
    row("A2C (faithful)", "faithful.greedy_success", "faithful"),
    row("A2C (corrected)", "corrected.greedy_success", "corrected"),
];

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
    /// episodes.
    pub fn for_scale(scale: Scale) -> Self {
        let full = Config {
            learner: A2cConfig::chapter(),
            episodes: 8000,
            seeds: 10,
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

/// Figures plot at most ~2,000 points per series: with 8,000 episodes the SVGs would otherwise
/// be several times larger for no visible detail (the moving average is 100 episodes wide).
const MAX_PLOTTED_POINTS: usize = 2000;

/// One seed's figure curve: the `w`-episode moving average of `f`, thinned to at most
/// [`MAX_PLOTTED_POINTS`] points, and the stride between kept episodes.
fn thinned_curve(r: &Run, f: impl Fn(&EpisodeStats) -> f64, w: usize) -> (Vec<f64>, usize) {
    let smooth = stats::moving_average(&r.episodes.iter().map(&f).collect::<Vec<_>>(), w);
    let stride = smooth.len().div_ceil(MAX_PLOTTED_POINTS).max(1);
    (smooth.into_iter().step_by(stride).collect(), stride)
}

/// The mean over seeds of thinned curves with its 95% band; `bounds` clips the band (not the
/// mean) to a quantity's range: a normal interval over five seeds of a share can otherwise
/// reach below 0.
fn band(
    name: &str,
    thinned: stats::CurveBands,
    stride: usize,
    bounds: (f64, f64),
) -> Result<Series> {
    let bands = thinned.finish()?;
    let mut series = super::common::bands_series(name, &bands, |i| (i * stride) as f64);
    if let Some(b) = series.band.as_mut() {
        for (_, lo, hi) in b.iter_mut() {
            *lo = lo.clamp(bounds.0, bounds.1);
            *hi = hi.clamp(bounds.0, bounds.1);
        }
    }
    Ok(series)
}

/// What one variant keeps of its runs once each has been written into the tables: the
/// per-seed numbers of the summaries, and the figures' thinned curves folded into their bands
/// (spooled, see [`stats::CurveBands`]).
struct Kept {
    seeds_json: Vec<serde_json::Value>,
    tail_k: usize,
    eval_k: usize,
    rates: Vec<f64>,
    steps: Vec<f64>,
    shaped: stats::CurveBands,
    goal: stats::CurveBands,
    stride: usize,
    /// The shaped return at each episode of [`CHAPTER_TRACE`] that the run reaches.
    trace: Vec<Vec<f64>>,
}

/// Runs 13.8.3.
pub fn run(ctx: &Ctx) -> Result<Report> {
    let mut cfg = Config::for_scale(ctx.scale);
    cfg.validate()?;
    let n = ctx.seed_count(cfg.seeds)?;
    cfg.seeds = n;
    let mut report = Report::new("13.8.3", "A2C on MountainCar-v0");
    // Every episode of every seed: spooled, so that memory does not grow with the seeds.
    let mut curves = Table::spooled(
        "curves",
        &[
            "variant",
            "seed",
            "episode",
            "shaped_return",
            "env_return",
            "reached_goal",
        ],
    )?;
    let mut per_seed = String::from(
        "| variant | seed | goal share, last 500 training episodes | greedy success (100 episodes) | greedy mean steps | value-head max change |\n|---|---|---|---|---|---|\n",
    );
    let mut kept: Vec<Kept> = VARIANTS
        .iter()
        .map(|_| {
            Ok(Kept {
                seeds_json: Vec::new(),
                tail_k: 0,
                eval_k: 0,
                rates: Vec::new(),
                steps: Vec::new(),
                shaped: stats::CurveBands::new()?,
                goal: stats::CurveBands::new()?,
                stride: 0,
                trace: Vec::new(),
            })
        })
        .collect::<Result<_>>()?;
    crate::seeds::Grid::new("13.8.3", ctx.seed, &VARIANTS, n)
    .run(
        |&v, r| run_one(v, r.seed, &cfg),
        |v, at, r| {
            let seed = at.seed;
            let k = &mut kept[at.variant];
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
            k.tail_k += tk;
            k.eval_k += ek;
            k.rates.push(ek as f64 / r.eval.len() as f64);
            k.steps.push(ms);
            let (tw, ew) = (
                stats::interval::wilson(tk, cfg.tail),
                stats::interval::wilson(ek, r.eval.len()),
            );
            per_seed += &format!(
                "| {} | {seed} | {tk}/{} = {} | {ek}/{} = {} | {ms:.1} | {:.3e} |\n",
                v.name(),
                cfg.tail,
                fmt_ci(&tw, 3),
                r.eval.len(),
                fmt_ci(&ew, 2),
                r.value_head_max_change
            );
            k.seeds_json.push(json!({
                "seed": seed,
                "tail_goal_share": interval_json(&tw),
                "training_episodes_reaching_goal": r.episodes.iter().filter(|e| e.reached_goal).count(),
                "greedy_success": interval_json(&ew),
                "greedy_mean_steps": ms,
                "value_head_max_change": r.value_head_max_change,
            }));
            let (shaped, stride) = thinned_curve(&r, |e| e.shaped_return, cfg.smooth);
            k.shaped.push(&shaped)?;
            k.goal
                .push(&thinned_curve(&r, |e| f64::from(u8::from(e.reached_goal)), cfg.smooth).0)?;
            k.stride = stride;
            k.trace.push(
                CHAPTER_TRACE
                    .iter()
                    .take_while(|&&(e, _)| e < cfg.episodes)
                    .map(|&(e, _)| r.episodes[e].shaped_return)
                    .collect(),
            );
            Ok(())
        },
    )?;

    let mut pooled = String::from(
        "| variant | seeds | goal share, last 500 training episodes (pooled, Wilson 95%) | greedy success (pooled, Wilson 95%) | greedy success, mean over seeds (95% interval over seeds) | greedy mean steps (95% interval over seeds) |\n|---|---|---|---|---|---|\n",
    );
    let mut summary = serde_json::Map::new();
    let (mut s_ret, mut s_goal) = (vec![], vec![]);
    let mut traces = Vec::new();
    for (v, k) in VARIANTS.iter().zip(kept) {
        let (tail_k, eval_k) = (k.tail_k, k.eval_k);
        let tail_pool = stats::interval::wilson(tail_k, cfg.tail * n);
        let eval_pool = stats::interval::wilson(eval_k, cfg.eval_episodes * n);
        let rate_ci = super::common::share_ci(&k.rates);
        let steps_ci = SeedStat::of(&k.steps);
        pooled += &format!(
            "| {} | {n} | {tail_k}/{} = {} | {eval_k}/{} = {} | {} | {} |\n",
            v.name(),
            cfg.tail * n,
            fmt_ci(&tail_pool, 3),
            cfg.eval_episodes * n,
            fmt_ci(&eval_pool, 3),
            fmt_ci(&rate_ci, 3),
            steps_ci.md(1)
        );
        summary.insert(
            v.name().to_string(),
            json!({
                "per_seed": k.seeds_json,
                "tail_goal_share_pooled": interval_json(&tail_pool),
                "greedy_success_pooled": interval_json(&eval_pool),
                "greedy_success_mean_over_seeds": interval_json(&rate_ci),
                "greedy_mean_steps": steps_ci.estimate_json(),
            }),
        );
        s_ret.push(band(
            v.name(),
            k.shaped,
            k.stride,
            (f64::NEG_INFINITY, f64::INFINITY),
        )?);
        s_goal.push(band(v.name(), k.goal, k.stride, (0.0, 1.0))?);
        traces.push(k.trace);
    }
    let mut trace = String::from(
        "| episode | chapter shaped return | faithful (mean [min, max] over seeds) | corrected | shielded-trunk |\n|---|---|---|---|---|\n",
    );
    for (t, &(e, c)) in CHAPTER_TRACE.iter().enumerate() {
        if e >= cfg.episodes {
            break;
        }
        let col = |vi: usize| {
            let xs: Vec<f64> = traces[vi].iter().map(|r| r[t]).collect();
            let lo = xs.iter().copied().fold(f64::INFINITY, f64::min);
            let hi = xs.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            format!("{:.1} [{lo:.1}, {hi:.1}]", stats::mean(&xs))
        };
        trace += &format!("| {e} | {c:.1} | {} | {} | {} |\n", col(0), col(1), col(2));
    }
    report.scalar("variants", serde_json::Value::Object(summary));
    report.scalar("config", &cfg);
    report.scalar("seeds", n);
    report.scalar("episodes", cfg.episodes);
    report.scalar("eval_episodes", cfg.eval_episodes);
    report.scalar("tail_episodes", cfg.tail);
    report.table(curves);
    report.table(baselines(
        &cfg,
        &crate::deep::baselines::run_seeds(ctx.seed, n),
    )?);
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

/// The values and claims of the 13.8.3 page, from the run's results (the per-seed summary and
/// every training episode in curves.csv).
pub fn derive(s: &Section) -> Result<Derived> {
    use crate::report::claims::{Check, Claims};
    use crate::report::values::Value;
    let setting = |name: &str, x: f64, digits: u8| Value::number(name, x, "", "setting", digits);
    let cfg = super::run_config::RunConfig::of(s)?;
    let learner = cfg.at("learner")?;
    let episodes = cfg.number("episodes")?;
    let tail = cfg.number("tail")?;
    let n_eval = cfg.number("eval_episodes")?;
    let mut values = vec![
        cfg.setting("config.episodes", "episodes")?,
        cfg.setting("config.seeds", "seeds")?,
        cfg.setting("config.eval_episodes", "eval_episodes")?,
        cfg.setting("config.tail_episodes", "tail")?,
        learner.setting("config.hidden", "hidden")?,
        // MountainCar-v0's observation (position, velocity).
        setting("config.inputs", 2.0, 0),
        learner.setting("config.max_steps", "max_steps")?,
        cfg.setting("config.smooth", "smooth")?,
        setting("chapter.print_every", 100.0, 0),
        Value::number(
            "env.step_reward",
            -1.0,
            "",
            "MountainCar-v0 (Gymnasium 1.2.3)",
            0,
        ),
        Value::number(
            "env.limit",
            f64::from(crate::env::mountain_car::MAX_EPISODE_STEPS),
            "steps",
            "MountainCar-v0's time limit (Gymnasium 1.2.3), which the greedy evaluation keeps",
            0,
        ),
        Value::number(
            "env.timeout_return",
            -f64::from(crate::env::mountain_car::MAX_EPISODE_STEPS),
            "",
            "MountainCar-v0 (Gymnasium 1.2.3): every step of a full episode costs 1",
            0,
        ),
        Value::number(
            "config.bonus_max",
            learner.number("velocity_bonus")? * crate::env::mountain_car::MAX_SPEED,
            "",
            "the shaping coefficient times MountainCar-v0's speed limit",
            1,
        ),
        Value::number(
            "gae.horizon",
            1.0 / (1.0 - learner.number("gamma")? * learner.number("lambda")?),
            "steps",
            "1 / (1 − γλ), the effective horizon of GAE's discounting",
            0,
        ),
    ];
    let curves = s.table("curves")?;
    let names = ["faithful", "corrected", "shielded-trunk"];
    struct PerVariant {
        tail_share: Vec<f64>,
        greedy: Vec<f64>,
        steps: Vec<f64>,
        head: Vec<f64>,
        trained_successes: Vec<f64>,
        first: Vec<Option<usize>>,
        last: Vec<Option<usize>>,
    }
    let mut per = std::collections::BTreeMap::new();
    for v in names {
        let rows = s
            .json(&format!("variants.{v}.per_seed"))?
            .as_array()
            .ok_or_else(|| Error::format("13.8.3 summary", format!("{v}.per_seed is no list")))?;
        let get = |r: &serde_json::Value, path: &[&str]| {
            let mut x = r;
            for p in path {
                x = &x[p];
            }
            x.as_f64()
                .ok_or_else(|| Error::format("13.8.3 summary", format!("{v}: no {path:?}")))
        };
        let mut pv = PerVariant {
            tail_share: Vec::new(),
            greedy: Vec::new(),
            steps: Vec::new(),
            head: Vec::new(),
            trained_successes: Vec::new(),
            first: Vec::new(),
            last: Vec::new(),
        };
        let vc = curves.filter("variant", v)?;
        let seeds = vc.f64s("seed")?;
        let goal = vc.bools("reached_goal")?;
        let ep = vc.f64s("episode")?;
        for r in rows {
            pv.tail_share
                .push(get(r, &["tail_goal_share", "estimate"])?);
            pv.greedy.push(get(r, &["greedy_success", "estimate"])?);
            pv.steps.push(get(r, &["greedy_mean_steps"])?);
            pv.head.push(get(r, &["value_head_max_change"])?);
            pv.trained_successes
                .push(get(r, &["training_episodes_reaching_goal"])?);
            let seed = get(r, &["seed"])?;
            let hits: Vec<usize> = (0..seeds.len())
                .filter(|&i| seeds[i] == seed && goal[i])
                .map(|i| ep[i] as usize)
                .collect();
            pv.first.push(hits.first().copied());
            pv.last.push(hits.last().copied());
        }
        per.insert(v, pv);
    }
    let n_seeds = per["faithful"].tail_share.len();
    for v in names {
        let p = &per[v];
        let key = v.replace('-', "_");
        let pooled_k: f64 = p.tail_share.iter().map(|x| x * tail).sum::<f64>().round();
        let pooled_greedy: f64 = p.greedy.iter().map(|x| x * n_eval).sum::<f64>().round();
        values.extend([
            seed_share(
                &format!("{key}.tail_share"),
                &p.tail_share,
                "share of episodes",
                2,
            ),
            Value::number(
                &format!("{key}.tail_share_pooled"),
                pooled_k / (tail * n_seeds as f64),
                "share of episodes",
                "pooled over the seeds' last episodes (not an interval over seeds)",
                3,
            ),
            seed_share(
                &format!("{key}.greedy_success"),
                &p.greedy,
                "share of episodes",
                2,
            ),
            Value::count(
                &format!("{key}.greedy_successes_pooled"),
                pooled_greedy as u64,
                "episodes",
                "greedy evaluation episodes reaching the flag, pooled over seeds",
            )
            .with_n((n_eval as usize) * n_seeds),
            seed_mean(&format!("{key}.greedy_steps"), &p.steps, "steps", 0),
            Value::number(
                &format!("{key}.head_change_min"),
                stats::quantile(&p.head, 0.0),
                "",
                "smallest over seeds",
                2,
            ),
            Value::number(
                &format!("{key}.head_change_max"),
                stats::quantile(&p.head, 1.0),
                "",
                "largest over seeds",
                2,
            ),
        ]);
        for (i, ((&share, &succ), first)) in p
            .tail_share
            .iter()
            .zip(&p.trained_successes)
            .zip(&p.first)
            .enumerate()
        {
            values.push(Value::number(
                &format!("{key}.seed{i}.tail_share"),
                share,
                "share of episodes",
                "one seed",
                2,
            ));
            values.push(Value::count(
                &format!("{key}.seed{i}.training_successes"),
                succ as u64,
                "episodes",
                "training episodes reaching the flag",
            ));
            // NaN where the seed never reaches the flag.
            values.push(Value::number(
                &format!("{key}.seed{i}.first_success"),
                first.map_or(f64::NAN, |f| f as f64),
                "episode",
                "first training episode reaching the flag",
                0,
            ));
        }
    }
    let f = &per["faithful"];
    let c0 = &per["corrected"];
    let sh = &per["shielded-trunk"];
    let firsts: Vec<f64> = f.first.iter().flatten().map(|&x| x as f64).collect();
    values.push(Value::count(
        "faithful.first_success_min",
        stats::quantile(&firsts, 0.0) as u64,
        "episode",
        "earliest first success over seeds",
    ));
    values.push(Value::count(
        "faithful.first_success_max",
        stats::quantile(&firsts, 1.0) as u64,
        "episode",
        "latest first success over seeds",
    ));
    let reached = |p: &PerVariant| p.trained_successes.iter().filter(|&&k| k > 0.0).count();
    let never_greedy = |p: &PerVariant| p.greedy.iter().filter(|&&g| g == 0.0).count();
    // Corrected seed 0: from its first success on, how many episodes reach the flag.
    let c0_first = c0.first[0].unwrap_or(episodes as usize);
    let c0_after = episodes as usize - c0_first;
    values.extend([
        seed_count("faithful.seeds_reaching", reached(f), n_seeds, "seeds"),
        seed_count(
            "faithful.head_unchanged_seeds",
            f.head.iter().filter(|&&h| h == 0.0).count(),
            n_seeds,
            "seeds",
        ),
        seed_count(
            "corrected.never_greedy_seeds",
            never_greedy(c0),
            n_seeds,
            "seeds",
        ),
        Value::count(
            "corrected.seed0.episodes_from_first",
            c0_after as u64,
            "episodes",
            "episodes from corrected seed 0's first success to the end",
        ),
        seed_count(
            "shielded_trunk.seeds_reaching",
            reached(sh),
            n_seeds,
            "seeds",
        ),
        Value::count(
            "shielded_trunk.training_successes",
            sh.trained_successes.iter().sum::<f64>() as u64,
            "episodes",
            "training episodes reaching the flag, all seeds",
        ),
        Value::count(
            "shielded_trunk.last_success",
            sh.last.iter().flatten().max().copied().unwrap_or(0) as u64,
            "episode",
            "latest training success over seeds",
        ),
    ]);
    let paired_p = |a: &[f64], b: &[f64]| crate::stats::onesided::paired_greater(a, b).p;
    values.push(Value::number(
        "compare.tail_share_p",
        paired_p(&f.tail_share, &c0.tail_share),
        "",
        "exact sign-flip test, one-sided, faithful vs corrected by seed",
        3,
    ));
    values.push(Value::number(
        "compare.greedy_p",
        paired_p(&f.greedy, &c0.greedy),
        "",
        "exact sign-flip test, one-sided, faithful vs corrected by seed",
        4,
    ));
    values.push(Value::number(
        "compare.min_p",
        0.5f64.powi(n_seeds as i32),
        "",
        "1 / 2^n, the smallest p of an exact sign-flip test over n pairs",
        3,
    ));
    // Corrected seeds whose greedy policy reaches the flag.
    let corrected_ok: Vec<usize> = (0..n_seeds).filter(|&i| c0.greedy[i] > 0.0).collect();
    let late_first = corrected_ok
        .iter()
        .filter_map(|&i| c0.first[i])
        .min()
        .map_or(f64::NAN, |e| e as f64);
    values.push(seed_count(
        "corrected.greedy_seeds",
        corrected_ok.len(),
        n_seeds,
        "seeds",
    ));
    values.push(Value::number(
        "corrected.late_first_success",
        late_first,
        "episode",
        "earliest first training success of the corrected seeds whose greedy policy succeeds",
        0,
    ));
    values.push(Value::number(
        "faithful.tail_share_min",
        stats::quantile(&f.tail_share, 0.0),
        "share of episodes",
        "lowest seed",
        2,
    ));
    values.push(Value::number(
        "faithful.tail_share_max",
        stats::quantile(&f.tail_share, 1.0),
        "share of episodes",
        "highest seed",
        2,
    ));
    // rliable's view of the goal share over the last training episodes (one number per seed for
    // every variant), and what the paired tests can detect.
    let scores = [
        super::common::Scores {
            key: "faithful",
            per_seed: &f.tail_share,
        },
        super::common::Scores {
            key: "corrected",
            per_seed: &c0.tail_share,
        },
        super::common::Scores {
            key: "shielded_trunk",
            per_seed: &sh.tail_share,
        },
    ];
    values.extend(super::common::rliable_values(
        &scores,
        &[("faithful", "corrected"), ("faithful", "shielded_trunk")],
        "share of episodes",
        2,
    ));
    values.extend(super::common::power_settings());
    let diff = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(x, y)| x - y).collect::<Vec<f64>>();
    values.extend(super::common::detectable_values(
        "faithful_vs_corrected.tail_share",
        &diff(&f.tail_share, &c0.tail_share),
        "share of episodes",
        2,
    ));
    values.extend(super::common::detectable_values(
        "faithful_vs_corrected.greedy",
        &diff(&f.greedy, &c0.greedy),
        "share of episodes",
        2,
    ));
    let profile = super::common::profile_figure(
        "profile",
        "A2C variants on MountainCar-v0: performance profile of the goal share, last training episodes",
        "share of the last training episodes reaching the flag",
        &scores,
    )?;
    let all = |k: usize, n: usize| Check::Count {
        k: k as u64,
        n: n as u64,
        at_least: n as u64,
        at_most: n as u64,
    };
    // "every a in A above every b in B": the pairs (a_i, b_j) in that order, and |A|·|B|.
    let pairs = |a: &[f64], b: &[f64], above: fn(f64, f64) -> bool| {
        let k = a
            .iter()
            .map(|&x| b.iter().filter(|&&y| above(x, y)).count())
            .sum::<usize>();
        (k, a.len() * b.len())
    };
    // The trivial baselines under the same greedy evaluation, on the same seeds
    // (baselines.csv), and each variant's greedy success against the best of them: a family
    // of tests of its own (see `super::baselines::beats_each`), so the page's comparisons
    // between variants keep theirs.
    let variant_seeds: Vec<String> = s
        .json("variants.faithful.per_seed")?
        .as_array()
        .ok_or_else(|| Error::format("13.8.3 summary", "faithful.per_seed is no list"))?
        .iter()
        .map(|r| {
            r["seed"]
                .as_u64()
                .map(|x| x.to_string())
                .ok_or_else(|| Error::format("13.8.3 summary", "a per-seed row has no seed"))
        })
        .collect::<Result<_>>()?;
    let table = s.table("baselines")?;
    let trivial = super::baselines::Baselines::read(table, "greedy_success", &variant_seeds)?;
    values.extend(trivial.share_values("greedy_success", "share of episodes", 2));
    values.extend(
        super::baselines::Baselines::read(table, "greedy_mean_steps", &variant_seeds)?.each(
            "greedy_steps",
            "steps",
            0,
        ),
    );
    let (vs_values, vs_checks) = super::baselines::beats_each(
        &[
            ("faithful", &f.greedy),
            ("corrected", &c0.greedy),
            ("shielded_trunk", &sh.greedy),
        ],
        &trivial,
    );
    values.extend(vs_values);
    let mut c = Claims::new(&values);
    c.check("faithful_every_seed", all(reached(f), n_seeds));
    c.check(
        "faithful_greedy",
        Check::Below {
            a: f.steps.clone(),
            reference: f64::from(crate::env::mountain_car::MAX_EPISODE_STEPS),
        },
    );
    c.check(
        "faithful_head_frozen",
        all(f.head.iter().filter(|&&h| h == 0.0).count(), n_seeds),
    );
    c.check(
        "corrected_critic_learns",
        all(c0.head.iter().filter(|&&h| h > 0.0).count(), n_seeds),
    );
    // "in most seeds": more than half of them.
    c.check(
        "corrected_mostly_fails",
        Check::Count {
            k: never_greedy(c0) as u64,
            n: n_seeds as u64,
            at_least: n_seeds as u64 / 2 + 1,
            at_most: n_seeds as u64,
        },
    );
    // "can get there ... each as reliably as the best faithful seed": at least one corrected
    // seed whose greedy policy succeeds, and every such seed at the best faithful rate.
    let best_faithful = stats::quantile(&f.greedy, 1.0);
    let ok = corrected_ok.len();
    c.check(
        "corrected_some_succeed",
        Check::Count {
            k: corrected_ok
                .iter()
                .filter(|&&i| c0.greedy[i] >= best_faithful)
                .count() as u64,
            n: ok as u64,
            at_least: ok.max(1) as u64,
            at_most: ok as u64,
        },
    );
    // "their first training successes come later than every faithful seed's": the pairs
    // (corrected seed, faithful seed with a success); a corrected seed with no training
    // success is later than none.
    let late_firsts: Vec<f64> = corrected_ok
        .iter()
        .map(|&i| c0.first[i].map_or(f64::NEG_INFINITY, |e| e as f64))
        .collect();
    let (k, n) = pairs(&late_firsts, &firsts, |a, b| a > b);
    c.check(
        "corrected_late",
        Check::Count {
            k: k as u64,
            n: n as u64,
            at_least: n.max(1) as u64,
            at_most: n as u64,
        },
    );
    c.check(
        "fix_worse_greedy",
        Check::Greater {
            a: f.greedy.clone(),
            b: c0.greedy.clone(),
            shift: 0.0,
            paired: true,
        },
    );
    // Whether ten paired seeds establish the second order depends on the draw; the page says
    // which.
    c.either(
        "fix_worse_share",
        Check::Greater {
            a: f.tail_share.clone(),
            b: c0.tail_share.clone(),
            shift: 0.0,
            paired: true,
        },
    );
    let (k, n) = pairs(&sh.head, &c0.head, |a, b| a > b);
    c.check("shielded_head_moves_more", all(k, n));
    let (k, n) = pairs(&sh.trained_successes, &f.trained_successes, |a, b| a < b);
    c.check("shielded_fails", all(k, n));
    c.check(
        "shielded_no_late_success",
        Check::Count {
            k: sh.greedy.iter().filter(|&&g| g > 0.0).count() as u64,
            n: n_seeds as u64,
            at_least: 0,
            at_most: 0,
        },
    );
    // Whether each variant's greedy policy reaches the flag more often than the best trivial
    // policy: the page has a sentence for either verdict.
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

/// The trivial baselines under this page's greedy evaluation (`baselines.csv`): the uniformly
/// random action and each constant action, each reset from every seed's own `eval-env` stream
/// for [`Config::eval_episodes`] episodes of MountainCar-v0 with its 200-step limit, as
/// [`run_one`] evaluates a trained policy; per policy and seed the share of episodes reaching
/// the flag and the mean steps, the two numbers a trained policy is scored by.
pub fn baselines(cfg: &Config, seeds: &[u64]) -> Result<Table> {
    let mut t = Table::new(
        "baselines",
        &["policy", "seed", "greedy_success", "greedy_mean_steps"],
    );
    let all = crate::deep::baselines::evaluate_all(
        crate::env::MountainCar::new,
        seeds,
        "eval-env",
        cfg.eval_episodes,
    )?;
    for e in all {
        let steps: Vec<f64> = e.episodes.iter().map(|x| f64::from(x.steps)).collect();
        t.push(vec![
            Cell::Str(e.policy.clone()),
            Cell::from(e.seed),
            e.terminated_share().into(),
            stats::mean(&steps).into(),
        ]);
    }
    Ok(t)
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
