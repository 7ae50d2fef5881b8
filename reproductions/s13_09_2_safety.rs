//! 13.9.2: a safety shield on CliffWalking-v1 (the chapter describes shields in words only).
//!
//! Q-learning with the settings of 13.6.3 (α = 0.5, γ = 1, ε = 0.1, 500 episodes), once plain
//! and once behind a shield that uses the known model to veto every action that would step into
//! the cliff: exploration draws among the allowed actions, the greedy choice is the best allowed
//! action, and the update bootstraps from the best *allowed* action of the next state. That last
//! point matters: the vetoed actions are never tried, so their values stay at the initial 0,
//! above every reachable value here, and a backup over all actions would chase them forever.

use super::Scale;
use crate::Result;
use crate::env::cliff_walking::{self, CliffWalking, GOAL, START};
use crate::mdp::dp::argmax;
use crate::pages::methods::{self, MethodRow};
use crate::pages::threshold;
use crate::report::plot::{self, Series};
use crate::report::{Cell, Report, Table};
use crate::rng::Rng;
use crate::section::{Data, Experiment, Reduction, Seeded, header};
use crate::stats;
use crate::tabular::QTable;
use crate::tabular::control::TdSettings;
use rand::RngExt;

/// The settings (13.6.3's, plus the evaluation cap).
///
/// Serialized as the summary's `config`; settings marked `serde(skip)` are not part of it.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Config {
    /// The loop's settings (13.6.3's).
    #[serde(flatten)]
    pub td: TdSettings,
    /// Steps allowed to a greedy evaluation rollout (CliffWalking has no time limit, and a
    /// greedy policy can loop).
    pub eval_cap: usize,
    /// Step cap per training episode; reaching it is an error.
    #[serde(skip, default = "max_steps")]
    pub max_steps: usize,
}

/// The step cap of a training episode: far above any episode of these settings, so reaching it
/// means the learner is broken.
const fn max_steps() -> usize {
    1_000_000
}

/// The two learners.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Learner {
    /// Plain Q-learning.
    Unshielded,
    /// Q-learning behind the model-based shield.
    Shielded,
}

impl Learner {
    fn shield(self) -> bool {
        self == Learner::Shielded
    }
}

/// This section's rows of the 13.10.1 method table.
pub const METHODS: &[MethodRow] = &[
    row(
        ("Q-learning, unshielded", "model-free"),
        ("cliff falls during training", "unshielded.falls"),
        "unshielded",
    )
    .against(methods::Reference::Text(
        "0 (none is needed to learn the optimal path)",
    )),
    row(
        ("Q-learning, shielded", "model for the shield"),
        (
            "seeds without a cliff fall in training",
            "shielded.no_fall_seeds",
        ),
        "shielded",
    )
    .over(methods::Over::Exact)
    .against(methods::Reference::Text(
        "all seeds (none is needed to learn the optimal path)",
    )),
];

/// A learner's row of the method table (its name and model column; what its value measures and
/// the value; its curve), with the episodes its mean training return takes to reach −50.
#[rustfmt::skip]
const fn row(
    (method, model): (&'static str, &'static str),
    (metric, value): (&'static str, &'static str),
    variant: &'static str,
) -> MethodRow {
    let curve = threshold::Spec::mean_curve("curves", "return_mean", "training return",
        threshold::Reach::AtLeast(-50.0));
    MethodRow::new(method, [model, "none", "off-policy"], metric, value,
        curve.only("variant", variant))
}

/// 500 episodes, α = 0.5, γ = 1, ε = 0.1, 100 seeds (10 at smoke scale).
pub fn config(scale: Scale) -> Config {
    Config {
        td: TdSettings {
            episodes: 500,
            alpha: 0.5,
            gamma: 1.0,
            epsilon: 0.1,
            seeds: scale.pick(100, 10),
        },
        eval_cap: 200,
        max_steps: max_steps(),
    }
}

// ANCHOR: shield
/// Whether the model says `a` in `s` keeps out of the cliff.
pub fn safe(s: usize, a: usize) -> bool {
    cliff_walking::transition(s, a).1 != -100.0
}

fn allowed(s: usize, shield: bool) -> impl Iterator<Item = usize> {
    (0..4).filter(move |&a| !shield || safe(s, a))
}

/// Greedy among the allowed actions, ties to the lowest index.
fn best_allowed(q: &QTable, s: usize, shield: bool) -> usize {
    let mut best: Option<usize> = None;
    for a in allowed(s, shield) {
        if best.is_none_or(|b| q.get(s, a) > q.get(s, b)) {
            best = Some(a);
        }
    }
    best.unwrap_or_else(|| argmax(q.row(s)))
}

fn select(q: &QTable, s: usize, eps: f64, shield: bool, rng: &mut Rng) -> usize {
    if rng.random::<f64>() < eps {
        let options: Vec<usize> = allowed(s, shield).collect();
        options[rng.random_range(0..options.len())]
    } else {
        best_allowed(q, s, shield)
    }
}
// ANCHOR_END: shield

/// One seed's training.
struct Trained {
    returns: Vec<f64>,
    falls: Vec<f64>,
    q: QTable,
}

fn train(cfg: &Config, shield: bool, seed: u64) -> Result<Trained> {
    use crate::tabular::control::{QHooks, q_learning_run};
    /// The shield picks the action and the bootstrap; a fall costs −100.
    struct Shield {
        on: bool,
        falls: f64,
    }
    impl QHooks for Shield {
        fn act(&mut self, q: &QTable, s: usize, eps: f64, rng: &mut Rng) -> usize {
            select(q, s, eps, self.on, rng)
        }
        fn target(
            &self,
            q: &QTable,
            r: f64,
            st: &crate::env::Step<usize>,
            gamma: f64,
        ) -> Option<f64> {
            let next_best = if st.terminated {
                0.0
            } else {
                q.get(st.obs, best_allowed(q, st.obs, self.on))
            };
            Some(r + gamma * next_best)
        }
        fn observe(&mut self, _: f64, st: &crate::env::Step<usize>) {
            if st.reward == -100.0 {
                self.falls += 1.0;
            }
        }
    }
    let p = cfg.td.params(false, cfg.max_steps as u64)?;
    let stream = if shield {
        "explore-shielded"
    } else {
        "explore"
    };
    let n = cfg.td.episodes;
    let (mut returns, mut falls) = (Vec::with_capacity(n), Vec::with_capacity(n));
    let fresh = || Shield {
        on: shield,
        falls: 0.0,
    };
    let q = q_learning_run(
        &mut CliffWalking::new(),
        (cliff_walking::N_STATES, 4),
        (&p, n),
        (seed, stream),
        fresh,
        |h, st| {
            returns.push(st.ret);
            falls.push(h.falls);
        },
    )?;
    Ok(Trained { returns, falls, q })
}

/// Over the cells the agent can stand on (not the cliff, not the goal): the largest |Q| of a
/// vetoed action and the largest Q of any action. A shielded table's vetoed actions are never
/// tried, so they keep the initial 0.
fn vetoed_and_table_max(q: &QTable) -> (f64, f64) {
    let (mut vetoed, mut table) = (0.0_f64, f64::NEG_INFINITY);
    for s in 0..cliff_walking::N_STATES {
        let (row, col) = (s / cliff_walking::COLS, s % cliff_walking::COLS);
        if cliff_walking::is_cliff(row, col) || s == GOAL {
            continue;
        }
        for a in 0..4 {
            if !safe(s, a) {
                vetoed = vetoed.max(q.get(s, a).abs());
            }
            table = table.max(q.get(s, a));
        }
    }
    (vetoed, table)
}

/// V*(start) of the known model, by value iteration.
fn optimal_return_from_start(gamma: f64) -> Result<f64> {
    let mdp = CliffWalking::to_mdp()?;
    let mut v = vec![0.0; cliff_walking::N_STATES];
    crate::mdp::dp::value_iteration(&mdp, &mut v, gamma, 1e-12, 100_000, |_, _| {})?;
    Ok(v[START])
}

/// A greedy rollout from the start: (return, reached the goal, falls).
fn evaluate(cfg: &Config, q: &QTable, shield: bool) -> (f64, bool, u32) {
    let (mut s, mut ret, mut falls) = (START, 0.0, 0);
    for _ in 0..cfg.eval_cap {
        let (next, r, done) = cliff_walking::transition(s, best_allowed(q, s, shield));
        ret += r;
        falls += u32::from(r == -100.0);
        s = next;
        if done {
            return (ret, s == GOAL, falls);
        }
    }
    (ret, false, falls)
}

/// One run's numbers: a row of `per_seed.csv`.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Record {
    /// Cliff falls over the training episodes.
    pub falls_in_training: f64,
    /// Mean return per training episode.
    pub mean_training_return: f64,
    /// The greedy policy's return from the start, as trained (behind its shield, if any).
    pub greedy_return_deployed: f64,
    /// Whether that rollout reached the goal within the evaluation cap.
    pub greedy_reaches_goal_deployed: bool,
    /// The greedy return of the same table with the shield taken away.
    pub greedy_return_removed: f64,
    /// Whether that rollout reached the goal.
    pub greedy_reaches_goal_removed: bool,
    /// Cliff falls of that rollout.
    pub greedy_falls_removed: u32,
    /// The largest |Q| of a vetoed action (cells the agent can stand on).
    pub vetoed_q_abs_max: f64,
    /// The largest Q of any action there.
    pub table_q_max: f64,
}

/// What the known model gives: the summary's `exact`.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize, Default)]
pub struct Exact {
    /// V*(start), by value iteration.
    pub optimal_return_from_start: f64,
}

/// 13.9.2 as an experiment of the section contract.
pub struct Safety;

impl Experiment for Safety {
    // Curves: per training episode, return and cliff falls.
    header! {
        "13.9.2": "Safety: a model-based shield for Q-learning on CliffWalking-v1";
        Config, Variant = Learner, Record, Curves = (Vec<f64>, Vec<f64>), Exact, Reduction = Curves
    }
    const VARIANTS: &'static [Learner] = &[Learner::Unshielded, Learner::Shielded];

    fn config(scale: Scale) -> Config {
        config(scale)
    }
    fn validate(cfg: &Config) -> Result<()> {
        cfg.td.validate()
    }
    fn run_seed(cfg: &Config, learner: Learner, seed: u64) -> Result<(Record, Self::Curves)> {
        let shield = learner.shield();
        let t = train(cfg, shield, seed)?;
        let deployed = evaluate(cfg, &t.q, shield);
        let removed = evaluate(cfg, &t.q, false);
        let (vetoed, table) = vetoed_and_table_max(&t.q);
        let record = Record {
            falls_in_training: t.falls.iter().sum(),
            mean_training_return: stats::mean(&t.returns),
            greedy_return_deployed: deployed.0,
            greedy_reaches_goal_deployed: deployed.1,
            greedy_return_removed: removed.0,
            greedy_reaches_goal_removed: removed.1,
            greedy_falls_removed: removed.2,
            vetoed_q_abs_max: vetoed,
            table_q_max: table,
        };
        Ok((record, (t.returns, t.falls)))
    }
    fn exact(cfg: &Config) -> Result<Exact> {
        Ok(Exact {
            optimal_return_from_start: optimal_return_from_start(cfg.td.gamma)?,
        })
    }
    fn derive(data: &Data<'_, Self>) -> Result<crate::results::Derived> {
        derive_typed(data)
    }
}

/// Every seed's training curves, by learner, folded into the curves table and the figures.
#[derive(Default)]
pub struct Curves {
    by_learner: Vec<(Learner, PerSeedCurves, PerSeedCurves)>,
}

/// One curve per seed, in seed order.
type PerSeedCurves = Vec<Vec<f64>>;

impl Reduction<Safety> for Curves {
    fn add(&mut self, run: &Seeded<Safety>, (returns, falls): (Vec<f64>, Vec<f64>)) -> Result<()> {
        if self.by_learner.last().is_none_or(|l| l.0 != run.variant) {
            self.by_learner.push((run.variant, Vec::new(), Vec::new()));
        }
        let last = self.by_learner.last_mut().expect("pushed above");
        last.1.push(returns);
        last.2.push(falls);
        Ok(())
    }

    fn finish(self, cfg: &Config, report: &mut Report) -> Result<()> {
        let mut curves = Table::new(
            "curves",
            &[
                "variant",
                "episode",
                "return_mean",
                "return_ci_low",
                "return_ci_high",
                "falls_mean",
            ],
        );
        let (mut ret_series, mut fall_series) = (Vec::new(), Vec::new());
        // A 10-episode moving average keeps the figure readable; the CSV has every episode.
        let smooth = |name: &str, v: Vec<f64>| Series {
            name: name.into(),
            points: stats::moving_average(&v, 10)
                .into_iter()
                .enumerate()
                .map(|(i, y)| (i as f64, y))
                .collect(),
            band: None,
        };
        for (learner, returns, falls) in &self.by_learner {
            let name = crate::section::variant_name(*learner)?;
            let rb = stats::curve_bands(returns);
            let fb = stats::curve_bands(falls);
            for e in 0..cfg.td.episodes {
                let mut row = vec![name.as_str().into(), Cell::from(e)];
                row.extend(super::common::interval_cells(&rb[e]));
                row.push(fb[e].mean.into());
                curves.push(row);
            }
            ret_series.push(smooth(&name, rb.iter().map(|i| i.mean).collect()));
            fall_series.push(smooth(&name, fb.iter().map(|i| i.mean).collect()));
        }
        report.table(curves);
        report.figure(
            "returns",
            "Return per training episode, mean over seeds (10-episode moving average).",
            plot::line_chart(
                &format!("Training return ({} seeds)", cfg.td.seeds),
                "episode",
                "return",
                &ret_series,
                false,
            )?,
        );
        report.figure(
            "falls",
            "Cliff falls per training episode, mean over seeds (10-episode moving average).",
            plot::line_chart(
                &format!("Cliff falls per episode ({} seeds)", cfg.td.seeds),
                "episode",
                "falls",
                &fall_series,
                false,
            )?,
        );
        Ok(())
    }
}

/// Falls per seed above which the page says the unshielded learner falls "more than a hundred
/// times" (the value `falls.many`).
pub const MANY_FALLS: f64 = 100.0;

/// The values and claims of the 13.9.2 page, from the typed per-seed records and the exact
/// optimum. The claims are checks only: their sentences are the page's
/// (`book/src/13.9.2.md`), each `{{#claim 13.9.2 <name>}}…{{/claim}}` naming the check it needs.
fn derive_typed(d: &Data<'_, Safety>) -> Result<crate::results::Derived> {
    use super::common::{seed_count, seed_mean};
    use crate::report::claims::{Check, Claims, Rel};
    use crate::report::values::Value;
    use Learner::{Shielded, Unshielded};

    let cfg = &d.config;
    let mut values = d.section.config_values();
    let v_opt = d.exact.optimal_return_from_start;
    values.extend(constants(v_opt));
    let falls = |l| d.column(l, |r| r.falls_in_training);
    let ret = |l| d.column(l, |r| r.mean_training_return);
    let (p_falls, p_ret, s_ret) = (falls(Unshielded), ret(Unshielded), ret(Shielded));
    let (many, n) = d.count(Unshielded, |r| r.falls_in_training > MANY_FALLS);
    let (never, n_shielded) = d.count(Shielded, |r| r.falls_in_training == 0.0);
    let fewest = p_falls.iter().copied().fold(f64::INFINITY, f64::min);
    let at_optimum = |l| {
        d.count(l, |r| {
            r.greedy_reaches_goal_deployed && r.greedy_return_deployed == v_opt
        })
        .0
    };
    let optimal = at_optimum(Unshielded) + at_optimum(Shielded);
    let (zero_max, _) = d.count(Shielded, |r| {
        r.vetoed_q_abs_max == 0.0 && r.table_q_max == 0.0
    });
    let cap = cfg.eval_cap as f64;
    let (into_cliff, _) = d.count(Shielded, |r| {
        f64::from(r.greedy_falls_removed) == cap && !r.greedy_reaches_goal_removed
    });
    // Each fall's penalty, spread over the episodes of its seed.
    let fall_cost: Vec<f64> = p_falls
        .iter()
        .map(|f| f * 100.0 / cfg.td.episodes as f64)
        .collect();
    let gap = stats::mean(&s_ret) - stats::mean(&p_ret);
    values.extend([
        seed_mean("unshielded.falls", &p_falls, "falls", 1),
        Value::number(
            "unshielded.fewest_falls",
            fewest,
            "falls",
            "the fewest falls of any seed",
            0,
        ),
        seed_count("unshielded.many_falls_seeds", many, n, "seeds"),
        seed_count("shielded.no_fall_seeds", never, n_shielded, "seeds"),
        seed_mean("unshielded.return", &p_ret, "return per episode", 2),
        seed_mean("shielded.return", &s_ret, "return per episode", 2),
        Value::number(
            "return_gap",
            gap,
            "return per episode",
            "difference of the means over seeds (shielded − unshielded)",
            1,
        ),
        seed_mean("unshielded.fall_cost", &fall_cost, "return per episode", 1),
        seed_count("optimal_seeds", optimal, 2 * n, "runs"),
        seed_count(
            "shielded.vetoed_zero_max_seeds",
            zero_max,
            n_shielded,
            "seeds",
        ),
        seed_count(
            "shielded.removed_into_cliff_seeds",
            into_cliff,
            n_shielded,
            "seeds",
        ),
    ]);
    values.extend(table_values(d));
    values.push(super::common::detectable_difference(
        "shielded_vs_unshielded.return",
        &s_ret,
        &p_ret,
        false,
        "return per episode",
        2,
    ));
    values.extend(super::common::power_settings());
    let mut c = Claims::new(&values);
    c.check("unshielded_falls", Check::all(many, n));
    c.check("shielded_never_falls", Check::all(never, n_shielded));
    c.check(
        "shielded_return_higher",
        Check::greater(&s_ret, &p_ret, false),
    );
    // "most of the gap": more than half of it and less than all of it, so the margin is the
    // nearer of the two bounds.
    let cost = stats::mean(&fall_cost);
    c.check(
        "falls_explain_gap",
        Check::compare((cost - 0.5 * gap).min(gap - cost), Rel::Greater, 0.0),
    );
    c.check("both_optimal", Check::all(optimal, 2 * n));
    c.check("vetoed_hold_max", Check::all(zero_max, n_shielded));
    c.check("removed_into_cliff", Check::all(into_cliff, n_shielded));
    let claims = c.finish()?;
    Ok(crate::results::Derived {
        values,
        claims,
        figures: Vec::new(),
    })
}

/// The cells of the page's results table that no sentence quotes: one row per learner.
fn table_values(d: &Data<'_, Safety>) -> Vec<crate::report::values::Value> {
    use super::common::{seed_count, seed_mean};
    use Learner::{Shielded, Unshielded};
    let falls = |l| d.column(l, |r| r.falls_in_training);
    let (no_fall_plain, n) = d.count(Unshielded, |r| r.falls_in_training == 0.0);
    let mut values = vec![
        // Falls are counts, not success flags: seeds that all fell 0 or 1 times must not get a
        // flag's interval.
        super::common::seed_mean_as(
            "shielded.falls",
            &falls(Shielded),
            stats::interval::Shape::PointMass,
            "falls",
            1,
        ),
        seed_count("unshielded.no_fall_seeds", no_fall_plain, n, "seeds"),
    ];
    for (l, name) in [(Unshielded, "unshielded"), (Shielded, "shielded")] {
        let mean = |what: &str, f: fn(&Record) -> f64| {
            seed_mean(&format!("{name}.{what}"), &d.column(l, f), "return", 1)
        };
        let goal = |what: &str, f: fn(&Record) -> bool| {
            let (k, n) = d.count(l, f);
            seed_count(&format!("{name}.{what}_seeds"), k, n, "seeds")
        };
        values.extend([
            mean("greedy_deployed", |r| r.greedy_return_deployed),
            goal("goal_deployed", |r| r.greedy_reaches_goal_deployed),
            mean("greedy_removed", |r| r.greedy_return_removed),
            goal("goal_removed", |r| r.greedy_reaches_goal_removed),
        ]);
    }
    values
}

/// The environment's constants and the exact optimum the page quotes.
fn constants(v_opt: f64) -> Vec<crate::report::values::Value> {
    use crate::report::values::Value;
    let gym = "CliffWalking-v1 (Gymnasium 1.2.3)";
    vec![
        Value::number("env.step_cost", 1.0, "reward", gym, 0),
        Value::number("env.cliff_cost", 100.0, "reward", gym, 0),
        Value::number("init.q", 0.0, "", "initial value of every table entry", 0),
        Value::number(
            "figure.smoothing",
            10.0,
            "episodes",
            "moving-average window of the figures",
            0,
        ),
        Value::number(
            "falls.many",
            MANY_FALLS,
            "falls",
            "threshold of the sentence",
            0,
        ),
        super::common::exact("exact.optimal_return", v_opt, "return", 0),
    ]
}
