//! 13.9.3: potential-based reward shaping on the chapter's 5x5 gridworld.
//!
//! The chapter runs Q-learning (500 episodes, α = 0.1, γ = 0.99, ε = 0.1) with and without the
//! shaping term γΦ(s′) − Φ(s), Φ = −(Manhattan distance to the goal), and plots each learner's
//! episode total. The shaped total contains the shaping terms, so the two curves are on
//! different scales; we keep that plot for comparison (`faithful`) and then compare the learners
//! on what matters, the unshaped return and the steps to the goal, over many seeds. The exact
//! optimal action values under both rewards show that the optimal policies agree and that
//! Q̃* = Q* − Φ (Ng, Harada & Russell, 1999).

use super::Scale;
use crate::env::ShapingGrid;
use crate::mdp::{TabularMdp, Transition, dp};
use crate::pages::methods::{self, MethodRow};
use crate::pages::threshold;
use crate::report::plot::{self, GridCell, Series};
use crate::report::{Cell, Report, Table};
use crate::section::{Data, Experiment, Reduction, Seeded, header, tables};
use crate::stats;
use crate::tabular::QTable;
use crate::tabular::control::TdSettings;
use crate::{Error, Result};

/// The chapter's settings.
///
/// Serialized as the summary's `config`; settings marked `serde(skip)` are not part of it.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Config {
    /// The loop's settings.
    #[serde(flatten)]
    pub td: TdSettings,
    /// Step cap per episode; reaching it is an error (the chapter's loop has none, and with
    /// ε = 0.1 on this grid no episode comes close).
    #[serde(skip, default = "max_steps")]
    pub max_steps: usize,
}

/// The step cap of an episode: far above any episode of these settings, so reaching it means
/// the learner is broken.
const fn max_steps() -> usize {
    1_000_000
}

/// This section's rows of the 13.10.1 method table.
pub const METHODS: &[MethodRow] = &[
    row("Q-learning", "baseline.first_steps", "baseline"),
    row("Q-learning with shaping", "shaped.first_steps", "shaped"),
];

/// A learner's row of the method table: its steps to the goal in the first 50 episodes against
/// the shortest path, and the episodes its mean curve takes to come down to 10 steps.
#[rustfmt::skip]
const fn row(method: &'static str, value: &'static str, variant: &'static str) -> MethodRow {
    let curve = threshold::Spec::mean_curve("curves", "steps_mean", "steps to the goal",
        threshold::Reach::AtMost(10.0));
    MethodRow::new(method, ["model-free", "none", "off-policy"],
        "steps to goal, first 50 episodes", value, curve.only("variant", variant))
        .against(methods::Reference::value("env.shortest_path", "shortest path"))
}

/// 500 episodes, α = 0.1, γ = 0.99, ε = 0.1; 100 seeds (10 at smoke scale).
pub fn config(scale: Scale) -> Config {
    Config {
        td: TdSettings {
            episodes: 500,
            alpha: 0.1,
            gamma: 0.99,
            epsilon: 0.1,
            seeds: scale.pick(100, 10),
        },
        max_steps: max_steps(),
    }
}

const N: usize = ShapingGrid::SIZE;

/// Where the exact solves stop: no state's value changed by more than this in a sweep.
const VI_THETA: f64 = 1e-13;

/// How far from zero the shaped optimum may be from the shifted unshaped one, anywhere
/// (floating-point rounding of the two solves).
const SHIFT_TOLERANCE: f64 = 1e-12;

// ANCHOR: potential
/// Φ(s) = −(|x − 4| + |y − 4|) for s = 5x + y.
pub fn potential(s: usize) -> f64 {
    let (x, y) = ((s / N) as f64, (s % N) as f64);
    -((x - 4.0).abs() + (y - 4.0).abs())
}
// ANCHOR_END: potential

/// One learner's episodes.
#[derive(serde::Serialize, serde::Deserialize)]
pub struct Learned {
    /// The chapter's plotted quantity: the sum of the rewards the learner was given.
    pub totals: Vec<f64>,
    /// The environment's own (unshaped) return.
    pub returns: Vec<f64>,
    /// Steps to the goal.
    pub steps: Vec<f64>,
    /// The final action values.
    pub q: QTable,
}

/// Trains one Q-learner (with the shaping term if `shaped`) on seed `seed`, the chapter's loop.
pub fn learn(cfg: &Config, shaped: bool, seed: u64) -> Result<Learned> {
    use crate::env::Step;
    use crate::tabular::control::{QHooks, q_learning_run};
    /// The shaping term and the plotted total of the rewards the learner is given.
    struct Shaping {
        on: bool,
        gamma: f64,
        total: f64,
    }
    impl QHooks for Shaping {
        fn reward(&mut self, s: usize, st: &Step<usize>) -> f64 {
            let mut r = st.reward;
            // ANCHOR: shaping_term
            if self.on {
                r += self.gamma * potential(st.obs) - potential(s);
            }
            // ANCHOR_END: shaping_term
            r
        }
        // The chapter bootstraps from the goal's row too; it is never updated, so it stays 0
        // and the update equals the terminal one.
        fn target(&self, q: &QTable, r: f64, st: &Step<usize>, gamma: f64) -> Option<f64> {
            Some(r + gamma * q.max(st.obs))
        }
        fn observe(&mut self, given: f64, _: &Step<usize>) {
            self.total += given;
        }
    }
    let p = cfg.td.params(false, cfg.max_steps as u64)?;
    let stream = if shaped {
        "explore-shaped"
    } else {
        "explore-base"
    };
    let n = cfg.td.episodes;
    let mut out = Learned {
        totals: Vec::with_capacity(n),
        returns: Vec::with_capacity(n),
        steps: Vec::with_capacity(n),
        q: QTable::new(0, 4),
    };
    let fresh = || Shaping {
        on: shaped,
        gamma: cfg.td.gamma,
        total: 0.0,
    };
    out.q = q_learning_run(
        &mut ShapingGrid::new(),
        (N * N, 4),
        (&p, n),
        (seed, stream),
        fresh,
        |h, st| {
            out.totals.push(h.total);
            out.returns.push(st.ret);
            out.steps.push(st.steps as f64);
        },
    )?;
    Ok(out)
}

/// The two learners of the many-seed comparison.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Learner {
    /// Q-learning on the plain reward.
    Baseline,
    /// Q-learning with the shaping term γΦ(s′) − Φ(s) added to every reward.
    Shaped,
}

impl Learner {
    fn shaped(self) -> bool {
        self == Learner::Shaped
    }
}

/// One run's numbers: a row of `per_seed.csv`.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Record {
    /// Mean unshaped return over the last 100 episodes.
    pub return_last_100: f64,
    /// Mean steps to the goal over the last 100 episodes.
    pub steps_last_100: f64,
    /// Mean steps to the goal over the first 50 episodes.
    pub steps_first_50: f64,
    /// The first episode from which a 10-episode moving average of the steps is at most 10
    /// (the number of episodes if it never is).
    pub episodes_until_steps_at_most_10: f64,
    /// Non-terminal states whose greedy action is optimal for the plain reward.
    pub optimal_greedy_states: usize,
    /// Steps over the whole run.
    pub total_steps: f64,
}

impl Record {
    fn of(l: &Learned, cfg: &Config, q_base: &[[f64; 4]]) -> Self {
        let window = |v: &[f64], from: usize, to: usize| stats::mean(&v[from..to]);
        // The shortest path is 8 steps; 10 leaves room for one detour.
        let reach = stats::moving_average(&l.steps, 10)
            .iter()
            .position(|&m| m <= 10.0)
            .map_or(cfg.td.episodes as f64, |e| e as f64);
        Record {
            return_last_100: window(&l.returns, cfg.td.episodes - 100, cfg.td.episodes),
            steps_last_100: window(&l.steps, cfg.td.episodes - 100, cfg.td.episodes),
            steps_first_50: window(&l.steps, 0, 50.min(cfg.td.episodes)),
            episodes_until_steps_at_most_10: reach,
            optimal_greedy_states: non_terminal()
                .filter(|&s| optimal_set(&q_base[s], 1e-9).contains(&l.q.greedy(s)))
                .count(),
            total_steps: l.steps.iter().sum(),
        }
    }
}

/// The states other than the goal.
fn non_terminal() -> impl Iterator<Item = usize> {
    (0..N * N).filter(|&s| s != ShapingGrid::GOAL)
}

/// What the known model gives: the summary's `exact`.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize, Default)]
pub struct Exact {
    /// V*(start) of the plain reward (γ = `config.td.gamma`).
    pub optimal_discounted_value_from_start: f64,
    /// Whether the optimal action sets of both rewards agree in every non-terminal state.
    pub optimal_action_sets_agree: bool,
    /// The largest |Q̃*(s, a) − (Q*(s, a) − Φ(s))| over non-terminal states and actions.
    pub max_abs_shaped_minus_shifted: f64,
}

/// The grid's model with the reward shaped by γΦ(s′) − Φ(s) (or not).
fn model(gamma: f64, shaped: bool) -> Result<TabularMdp> {
    let mut terminal = vec![false; N * N];
    terminal[ShapingGrid::GOAL] = true;
    TabularMdp::from_fn(N * N, 4, terminal, |s, a| {
        let (next, r, done) = ShapingGrid::transition(s, a);
        let reward = if shaped {
            r + gamma * potential(next) - potential(s)
        } else {
            r
        };
        vec![Transition {
            prob: 1.0,
            next,
            reward,
            done,
        }]
    })
}

/// Q*(s, ·) from V* for every state (0 in the terminal goal).
fn q_star(mdp: &TabularMdp, gamma: f64) -> Result<Vec<[f64; 4]>> {
    let mut v = vec![0.0; mdp.n_states()];
    dp::value_iteration(mdp, &mut v, gamma, VI_THETA, 100_000, |_, _| {})?;
    Ok((0..mdp.n_states())
        .map(|s| {
            let mut row = [0.0; 4];
            if !mdp.is_terminal(s) {
                for (a, q) in row.iter_mut().enumerate() {
                    *q = mdp.q_value(s, a, &v, gamma);
                }
            }
            row
        })
        .collect())
}

/// The actions within `tol` of the best in `row`.
fn optimal_set(row: &[f64; 4], tol: f64) -> Vec<usize> {
    let best = row.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    (0..4).filter(|&a| row[a] >= best - tol).collect()
}

const ARROWS: [(f64, f64); 4] = [(0.0, 1.0), (0.0, -1.0), (-1.0, 0.0), (1.0, 0.0)];

/// Policy arrows and a heatmap of max_a Q, drawn with y pointing up as the chapter does.
fn policy_figure(q: &QTable, title: &str) -> Result<String> {
    let values: Vec<f64> = (0..N * N).map(|s| q.max(s)).collect();
    let (lo, hi) = values
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
            (a.min(v), b.max(v))
        });
    let cells: Vec<GridCell> = (0..N * N)
        .map(|i| {
            // Display row 0 is y = 4.
            let (row, col) = (i / N, i % N);
            let s = col * N + (N - 1 - row);
            let t = if hi > lo {
                (values[s] - lo) / (hi - lo)
            } else {
                0.5
            };
            GridCell {
                fill: plot::heat_color(t),
                arrow: (s != ShapingGrid::GOAL).then(|| ARROWS[q.greedy(s)]),
                label: if s == ShapingGrid::GOAL {
                    "goal".into()
                } else {
                    format!("{:.2}", values[s])
                },
            }
        })
        .collect();
    plot::grid(N, N, title, &cells)
}

/// The learned Q tables of seed 0 that the two policy figures draw, one row per (learner,
/// state, action), with the state's coordinates as in `exact_q.csv` and whether the action is
/// the one the figure's arrow shows (the greedy choice, ties to the lowest action).
fn seed0_q_table(baseline: &QTable, shaped: &QTable) -> Table {
    let mut table = Table::new(
        "seed0_q",
        &["learner", "state", "x", "y", "action", "q", "greedy"],
    );
    for (learner, q) in [("baseline", baseline), ("shaped", shaped)] {
        for s in 0..N * N {
            for a in 0..4 {
                table.push(vec![
                    learner.into(),
                    Cell::from(s),
                    (s / N).into(),
                    (s % N).into(),
                    a.into(),
                    q.get(s, a).into(),
                    (q.greedy(s) == a).into(),
                ]);
            }
        }
    }
    table
}

/// Q(s, ·) for every state.
type ActionValues = Vec<[f64; 4]>;

/// The exact action values of both rewards: (Q*, Q̃*).
fn exact_q(gamma: f64) -> Result<(ActionValues, ActionValues)> {
    Ok((
        q_star(&model(gamma, false)?, gamma)?,
        q_star(&model(gamma, true)?, gamma)?,
    ))
}

/// 13.9.3 as an experiment of the section contract.
pub struct Shaping;

impl Experiment for Shaping {
    // Curves: the whole run; the reduction folds every seed's curves and keeps seed 0's run,
    // which is the chapter's.
    header! {
        "13.9.3": "Reward shaping: Q-learning with and without a potential on a 5x5 gridworld";
        Config, Variant = Learner, Record, Curves = Learned, Exact, Reduction = Curves
    }
    const VARIANTS: &'static [Learner] = &[Learner::Baseline, Learner::Shaped];

    fn config(scale: Scale) -> Config {
        config(scale)
    }
    fn validate(cfg: &Config) -> Result<()> {
        cfg.td.validate()
    }
    fn run_seed(cfg: &Config, learner: Learner, seed: u64) -> Result<(Record, Learned)> {
        let l = learn(cfg, learner.shaped(), seed)?;
        // Solving the 25-state model again for every run costs far less than the run itself.
        let (q_base, _) = exact_q(cfg.td.gamma)?;
        Ok((Record::of(&l, cfg, &q_base), l))
    }
    fn exact(cfg: &Config) -> Result<Exact> {
        let (q_base, q_shaped) = exact_q(cfg.td.gamma)?;
        let max_abs_shaped_minus_shifted = non_terminal()
            .flat_map(|s| (0..4).map(move |a| (s, a)))
            .map(|(s, a)| (q_shaped[s][a] - (q_base[s][a] - potential(s))).abs())
            .fold(0.0, f64::max);
        Ok(Exact {
            optimal_discounted_value_from_start: q_base[0]
                .iter()
                .copied()
                .fold(f64::NEG_INFINITY, f64::max),
            optimal_action_sets_agree: non_terminal()
                .all(|s| optimal_set(&q_base[s], 1e-9) == optimal_set(&q_shaped[s], 1e-9)),
            max_abs_shaped_minus_shifted,
        })
    }
    fn derive(data: &Data<'_, Self>) -> Result<crate::results::Derived> {
        derive_typed(data)
    }
}

/// What one learner keeps over seeds: the per-episode curves folded into their 95% bands
/// (which need every seed's value at each episode, so the curves are spooled to a file, see
/// [`stats::CurveBands`]) and its first run, seed 0's, which is the chapter's run. The other
/// runs' plotted totals and action values are dropped on arrival.
struct Kept {
    learner: Learner,
    first: Learned,
    returns: stats::CurveBands,
    steps: stats::CurveBands,
}

/// The fold of 13.9.3's runs into its curves, the chapter's run and seed 0's Q tables.
#[derive(Default)]
pub struct Curves {
    by_learner: Vec<Kept>,
}

impl Reduction<Shaping> for Curves {
    fn add(&mut self, run: &Seeded<Shaping>, l: Learned) -> Result<()> {
        match self.by_learner.last_mut() {
            Some(k) if k.learner == run.variant => {
                k.returns.push(&l.returns)?;
                k.steps.push(&l.steps)?;
            }
            _ => {
                let (mut returns, mut steps) =
                    (stats::CurveBands::new()?, stats::CurveBands::new()?);
                returns.push(&l.returns)?;
                steps.push(&l.steps)?;
                self.by_learner.push(Kept {
                    learner: run.variant,
                    first: l,
                    returns,
                    steps,
                });
            }
        }
        Ok(())
    }

    fn finish(self, cfg: &Config, report: &mut Report) -> Result<()> {
        let first = |learner: Learner| {
            self.by_learner
                .iter()
                .find(|k| k.learner == learner)
                .map(|k| &k.first)
                .ok_or_else(|| Error::format("13.9.3", "a learner has no runs"))
        };
        let (base0, shaped0) = (first(Learner::Baseline)?, first(Learner::Shaped)?);
        chapter_run(cfg, base0, shaped0, report)?;
        let seed0_q = seed0_q_table(&base0.q, &shaped0.q);

        let mut curves = Table::new(
            "curves",
            &[
                "variant",
                "episode",
                "return_mean",
                "return_ci_low",
                "return_ci_high",
                "steps_mean",
                "steps_ci_low",
                "steps_ci_high",
            ],
        );
        let (mut ret_series, mut step_series) = (Vec::new(), Vec::new());
        let mut policies = Vec::new();
        for k in self.by_learner {
            let name = crate::section::variant_name(k.learner)?;
            let (rb, sb) = (k.returns.finish()?, k.steps.finish()?);
            for e in 0..cfg.td.episodes {
                let mut row = vec![name.as_str().into(), Cell::from(e)];
                row.extend(super::common::interval_cells(&rb[e]));
                row.extend(super::common::interval_cells(&sb[e]));
                curves.push(row);
            }
            ret_series.push(super::common::bands_series(&name, &rb, |t| t as f64));
            step_series.push(super::common::bands_series(&name, &sb, |t| t as f64));
            policies.push((k.learner, k.first.q));
        }
        report.table(curves);
        report.figure(
            "returns",
            "Unshaped return per episode, mean over seeds with 95% bands.",
            plot::line_chart(
                &format!("Unshaped return per episode ({} seeds)", cfg.td.seeds),
                "episode",
                "return (environment reward)",
                &ret_series,
                false,
            )?,
        );
        report.figure(
            "steps",
            "Steps to the goal per episode, mean over seeds with 95% bands (the shortest path is 8).",
            plot::line_chart(
                &format!("Steps to the goal ({} seeds)", cfg.td.seeds),
                "episode",
                "steps",
                &step_series,
                false,
            )?,
        );
        exact_table(cfg, report)?;
        report.table(seed0_q);
        for (learner, q) in &policies {
            let (name, caption, title) = match learner {
                Learner::Baseline => (
                    "policy_baseline",
                    "Seed 0, baseline learner: greedy actions and max_a Q.",
                    "Baseline: greedy policy, max Q",
                ),
                Learner::Shaped => (
                    "policy_shaped",
                    "Seed 0, shaped learner: greedy actions and max_a Q (on the shaped scale).",
                    "With shaping: greedy policy, max Q",
                ),
            };
            report.figure(name, caption, policy_figure(q, title)?);
        }
        Ok(())
    }
}

/// The chapter's run (our seed 0) as a table, and its plot.
fn chapter_run(
    cfg: &Config,
    base0: &Learned,
    shaped0: &Learned,
    report: &mut Report,
) -> Result<()> {
    let mut chapter = Vec::new();
    for (variant, l) in [(Learner::Baseline, base0), (Learner::Shaped, shaped0)] {
        for episode in 0..cfg.td.episodes {
            chapter.push(ChapterEpisode {
                variant,
                episode,
                plotted_total: l.totals[episode],
                ret: l.returns[episode],
                steps: l.steps[episode],
            });
        }
    }
    let series = |name: &str, ys: &[f64]| Series {
        name: name.into(),
        points: ys.iter().enumerate().map(|(i, &y)| (i as f64, y)).collect(),
        band: None,
    };
    report.figure(
        "chapter_plot",
        "The chapter's plot (our seed 0): each learner's episode total of the rewards it was given. The shaped total includes the shaping terms, so the curves are not comparable.",
        plot::line_chart(
            "Episode total as the chapter plots it (seed 0)",
            "episode",
            "total reward given to the learner",
            &[series("baseline", &base0.totals), series("with shaping", &shaped0.totals)],
            false,
        )?,
    );
    report.table(tables::write(CHAPTER_RUN, &chapter)?);
    Ok(())
}

/// The table of the chapter's run.
const CHAPTER_RUN: &str = "chapter_run";

/// One episode of the chapter's run (our seed 0): a row of `chapter_run.csv`.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
struct ChapterEpisode {
    variant: Learner,
    /// From 0.
    episode: usize,
    /// The sum of the rewards the learner was given (shaping terms included).
    plotted_total: f64,
    /// The environment's own return.
    #[serde(rename = "return")]
    ret: f64,
    /// Steps to the goal.
    steps: f64,
}

/// The table of the exact action values.
const EXACT_Q: &str = "exact_q";

/// One (state, action) of the exact solve: a row of `exact_q.csv`.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
struct ExactQ {
    /// The state, `x · 5 + y`.
    state: usize,
    x: usize,
    y: usize,
    action: usize,
    /// Q*(s, a) of the plain reward.
    q_star: f64,
    /// Q̃*(s, a) of the shaped reward.
    q_star_shaped: f64,
    /// Φ(s).
    potential: f64,
}

/// The exact action values of both rewards and the potential, one row per (state, action).
fn exact_table(cfg: &Config, report: &mut Report) -> Result<()> {
    let (q_base, q_shaped) = exact_q(cfg.td.gamma)?;
    let mut rows = Vec::with_capacity(4 * N * N);
    for state in 0..N * N {
        for action in 0..4 {
            rows.push(ExactQ {
                state,
                x: state / N,
                y: state % N,
                action,
                q_star: q_base[state][action],
                q_star_shaped: q_shaped[state][action],
                potential: potential(state),
            });
        }
    }
    report.table(tables::write(EXACT_Q, &rows)?);
    Ok(())
}

/// The equivalence margin of the late-episode comparison (reward units, i.e. a tenth of a
/// step, since every step costs one).
pub const LATE_MARGIN: f64 = 0.1;

/// Over the deterministic policies that pick an optimal action (of `q_star`) in every state,
/// the lowest and highest exact expected unshaped return from the start when each step is
/// instead a uniform random action with probability `epsilon`: value iteration with min and
/// max over the optimal actions (γ = 1; the goal is reached with probability one).
fn epsilon_optimal_return_range(q_star: &[[f64; 4]], epsilon: f64) -> (f64, f64) {
    let ns = N * N;
    let optimal: Vec<Vec<usize>> = (0..ns).map(|s| optimal_set(&q_star[s], 1e-9)).collect();
    let backup = |v: &[f64], s: usize, a: usize| {
        let (next, r, done) = ShapingGrid::transition(s, a);
        r + if done { 0.0 } else { v[next] }
    };
    let solve = |pick_max: bool| {
        let mut v = vec![0.0; ns];
        for _ in 0..100_000 {
            let mut delta: f64 = 0.0;
            for s in (0..ns).filter(|&s| s != ShapingGrid::GOAL) {
                let noise: f64 = (0..4).map(|b| backup(&v, s, b)).sum::<f64>() * epsilon / 4.0;
                let values = optimal[s]
                    .iter()
                    .map(|&a| (1.0 - epsilon) * backup(&v, s, a) + noise);
                let new = if pick_max {
                    values.fold(f64::NEG_INFINITY, f64::max)
                } else {
                    values.fold(f64::INFINITY, f64::min)
                };
                delta = delta.max((new - v[s]).abs());
                v[s] = new;
            }
            if delta < VI_THETA {
                break;
            }
        }
        v[0]
    };
    (solve(false), solve(true))
}

/// The page's settings and the environment's constants, with `shortest`, the return of a
/// shortest path (minus the Manhattan distance from the start to the goal).
fn setting_values(shortest: f64) -> Vec<crate::report::values::Value> {
    use crate::report::values::Value;
    let env = "the chapter's 5x5 gridworld";
    let mut values = Vec::new();
    values.extend([
        Value::number("env.size", N as f64, "cells", env, 0),
        Value::number(
            "env.last",
            (N - 1) as f64,
            "",
            "the last row's and column's index",
            0,
        ),
        Value::number(
            "check.vi_theta",
            VI_THETA,
            "",
            "setting of the exact solves",
            13,
        ),
        Value::number(
            "check.shift_tolerance",
            SHIFT_TOLERANCE,
            "",
            "tolerance of the exact check",
            12,
        ),
        Value::number("env.goal_reward", 1.0, "reward", env, 0),
        Value::number("env.step_reward", -1.0, "reward", env, 0),
        Value::number(
            "env.shortest_path",
            shortest,
            "steps",
            "Manhattan distance from the start to the goal",
            0,
        ),
        Value::number(
            "window.first",
            50.0,
            "episodes",
            "the opening window of each run",
            0,
        ),
        Value::number(
            "window.last",
            100.0,
            "episodes",
            "the closing window of each run",
            0,
        ),
        Value::number(
            "reach.steps",
            10.0,
            "steps",
            "threshold of the moving average of steps to the goal",
            0,
        ),
        Value::number(
            "reach.window",
            10.0,
            "episodes",
            "window of that moving average",
            0,
        ),
        Value::number(
            "compare.late_margin",
            LATE_MARGIN,
            "return",
            "equivalence margin, fixed before the test",
            1,
        ),
    ]);

    values
}

/// What the exact solves (`exact_q.csv`) establish, for the values and checks of the page.
struct ExactFacts {
    /// Their values.
    values: Vec<crate::report::values::Value>,
    /// Non-terminal states whose optimal action sets agree, shaped and plain.
    agree: usize,
    /// Non-terminal states.
    states: usize,
    /// Lowest and highest exact return of an optimal policy under ε-exploration.
    epsilon_range: (f64, f64),
    /// Largest |Q*_shaped − (Q* − Φ)| over non-terminal states.
    shift_error: f64,
}

/// Reads the exact action values as the run wrote them and derives what the page says of them.
fn exact_facts(
    s: &crate::results::Section,
    epsilon: f64,
    gamma: f64,
    shortest: f64,
) -> Result<ExactFacts> {
    use super::common::{exact, seed_count};
    use crate::report::values::Value;
    // The exact action values, as the run wrote them.
    let mut qs = vec![[0.0; 4]; N * N];
    let mut qs_shaped = vec![[0.0; 4]; N * N];
    let mut shift_error: f64 = 0.0;
    for r in tables::read::<ExactQ>(s, EXACT_Q)? {
        qs[r.state][r.action] = r.q_star;
        qs_shaped[r.state][r.action] = r.q_star_shaped;
        if r.state != ShapingGrid::GOAL {
            shift_error = shift_error.max((r.q_star_shaped - (r.q_star - r.potential)).abs());
        }
    }
    let non_terminal: Vec<usize> = (0..N * N).filter(|&s| s != ShapingGrid::GOAL).collect();
    let agree = non_terminal
        .iter()
        .filter(|&&s| optimal_set(&qs[s], 1e-9) == optimal_set(&qs_shaped[s], 1e-9))
        .count();
    let (eps_low, eps_high) = epsilon_optimal_return_range(&qs, epsilon);
    // The shaping terms along a shortest path: follow the lowest-index optimal action.
    let (mut st, mut direct) = (0usize, 0.0);
    while st != ShapingGrid::GOAL {
        let a = optimal_set(&qs[st], 1e-9)[0];
        let (next, _, _) = ShapingGrid::transition(st, a);
        direct += gamma * potential(next) - potential(st);
        st = next;
    }
    let values = vec![
        seed_count("exact.agreeing_states", agree, non_terminal.len(), "states"),
        Value::number(
            "exact.epsilon_return_low",
            eps_low,
            "return",
            "exact (known model): lowest expected return of an optimal policy under ε-exploration",
            2,
        ),
        Value::number(
            "exact.epsilon_return_high",
            eps_high,
            "return",
            "exact (known model): highest expected return of an optimal policy under ε-exploration",
            2,
        ),
        exact("shaping.direct_path_total", direct, "reward", 2),
        exact("shaping.any_path_at_least", shortest, "reward", 0),
    ];
    Ok(ExactFacts {
        values,
        agree,
        states: non_terminal.len(),
        epsilon_range: (eps_low, eps_high),
        shift_error,
    })
}

/// The chapter's run (our seed 0, `chapter_run.csv`): the shaped learner's plotted total
/// against its return; the values, and how many of its episodes plot at least `shortest` above
/// their return, out of how many.
fn chapter_run_values(
    s: &crate::results::Section,
    shortest: f64,
) -> Result<(Vec<crate::report::values::Value>, usize, usize)> {
    use super::common::seed_count;
    use crate::report::values::Value;
    // The chapter's run (our seed 0): the shaped learner's plotted total against its return.
    let gaps: Vec<f64> = tables::read::<ChapterEpisode>(s, CHAPTER_RUN)?
        .iter()
        .filter(|e| e.variant == Learner::Shaped)
        .map(|e| e.plotted_total - e.ret)
        .collect();
    let min_gap = gaps.iter().copied().fold(f64::INFINITY, f64::min);
    let above = gaps.iter().filter(|&&g| g >= shortest - 1e-9).count();
    let values = vec![
        Value::number(
            "chapter_run.min_gap",
            min_gap,
            "reward",
            "seed 0, shaped learner: the smallest episode total minus environment return",
            2,
        ),
        seed_count("chapter_run.episodes_above", above, gaps.len(), "episodes"),
    ];
    Ok((values, above, gaps.len()))
}

/// The per-seed columns of one learner that the page's values and checks read.
struct Columns {
    /// Mean steps per episode over the first 50 episodes.
    first: Vec<f64>,
    /// Episodes until the moving average of steps to the goal is at most 10.
    reach: Vec<f64>,
    /// Mean return over the last 100 episodes.
    last: Vec<f64>,
    /// Mean steps per episode over the last 100 episodes.
    steps: Vec<f64>,
    /// Steps over the whole run.
    total: Vec<f64>,
    /// States whose greedy action is optimal at the end.
    opt: Vec<f64>,
}

impl Columns {
    /// `learner`'s columns, in seed order.
    fn of(d: &Data<'_, Shaping>, learner: Learner) -> Columns {
        Columns {
            first: d.column(learner, |r| r.steps_first_50),
            reach: d.column(learner, |r| r.episodes_until_steps_at_most_10),
            last: d.column(learner, |r| r.return_last_100),
            steps: d.column(learner, |r| r.steps_last_100),
            total: d.column(learner, |r| r.total_steps),
            opt: d.column(learner, |r| r.optimal_greedy_states as f64),
        }
    }
}

/// The page's checks (their sentences are in `book/src/13.9.3.md`), from the baseline's and the
/// shaped learner's columns, the exact facts, and the chapter run's episodes that plot at
/// least a shortest path above their return, out of how many.
fn checks(
    values: &[crate::report::values::Value],
    [bl, sh]: [&Columns; 2],
    exact: &ExactFacts,
    (above, episodes): (usize, usize),
) -> Result<Vec<crate::report::claims::Claim>> {
    use crate::report::claims::{Check, Claims, Rel};
    let (n, n_shaped) = (bl.opt.len(), sh.opt.len());
    let all = exact.states as f64;
    let perfect = |xs: &[f64]| xs.iter().filter(|&&k| k == all).count();
    let most = |k: usize, n: usize| Check::Count {
        k: k as u64,
        n: n as u64,
        at_least: n as u64 / 2 + 1,
        at_most: n as u64 - 1,
    };
    let (lo_mean, hi_mean) = {
        let (b, s) = (stats::mean(&bl.last), stats::mean(&sh.last));
        (b.min(s), b.max(s))
    };
    let (eps_low, eps_high) = exact.epsilon_range;
    let mut c = Claims::new(values);
    c.check("shaping_inflates_total", Check::all(above, episodes));
    c.check("early_steps", Check::greater(&bl.first, &sh.first, false));
    c.check("reach_sooner", Check::greater(&bl.reach, &sh.reach, false));
    c.check(
        "late_same",
        Check::Equivalent {
            a: bl.last.clone(),
            b: sh.last.clone(),
            margin: LATE_MARGIN,
        },
    );
    // "and so the same path length": every episode that reaches the goal returns the goal's
    // reward less one per other step, 2 - steps, so each seed's late means obey it exactly.
    let obeying = bl
        .last
        .iter()
        .zip(&bl.steps)
        .chain(sh.last.iter().zip(&sh.steps))
        .filter(|(r, k)| (*r + *k - 2.0).abs() <= 1e-9)
        .count();
    c.check(
        "late_steps_follow",
        Check::all(obeying, bl.last.len() + sh.last.len()),
    );
    c.check(
        "late_set_by_exploration",
        Check::compare(
            (lo_mean - eps_low).min(eps_high - hi_mean),
            Rel::AtLeast,
            0.0,
        ),
    );
    c.check("sets_agree", Check::all(exact.agree, exact.states));
    c.check(
        "shift_exact",
        Check::exact(exact.shift_error, 0.0, SHIFT_TOLERANCE),
    );
    c.check("baseline_mostly_optimal", most(perfect(&bl.opt), n));
    c.check("shaped_mostly_optimal", most(perfect(&sh.opt), n_shaped));
    // "each of the others is wrong in a single state": every seed of either learner that is
    // not optimal everywhere misses exactly one state.
    let imperfect: Vec<f64> = bl
        .opt
        .iter()
        .chain(&sh.opt)
        .copied()
        .filter(|&k| k != all)
        .collect();
    c.check(
        "misses_one_state",
        Check::all(
            imperfect.iter().filter(|&&k| k == all - 1.0).count(),
            imperfect.len(),
        ),
    );
    c.check(
        "shorter_episodes",
        Check::greater(&bl.total, &sh.total, false),
    );
    c.finish()
}

/// The values and claims of the 13.9.3 page, from the typed per-seed records and the tables
/// `exact_q.csv` and `chapter_run.csv`. The claims are checks only: their sentences are the
/// page's (`book/src/13.9.3.md`, and three quoted on 13.10.1), each
/// `{{#claim 13.9.3 <name>}}…{{/claim}}` naming the check it needs.
fn derive_typed(d: &Data<'_, Shaping>) -> Result<crate::results::Derived> {
    use super::common::{exact, seed_count, seed_mean};
    use crate::report::values::Value;

    use Learner::{Baseline, Shaped};

    let s = d.section;
    let mut values = s.config_values();
    let (epsilon, gamma) = (d.config.td.epsilon, d.config.td.gamma);
    let shortest = -potential(0);
    values.extend(setting_values(shortest));
    let mut exact_facts = exact_facts(s, epsilon, gamma, shortest)?;
    values.append(&mut exact_facts.values);
    let states = exact_facts.states;
    let (chapter_values, above, episodes) = chapter_run_values(s, shortest)?;
    values.extend(chapter_values);

    let (baseline, shaped) = (Columns::of(d, Baseline), Columns::of(d, Shaped));
    let (bl, sh) = (&baseline, &shaped);
    let (n, n_shaped) = (bl.opt.len(), sh.opt.len());
    let all = states as f64;
    let perfect = |xs: &[f64]| xs.iter().filter(|&&k| k == all).count();
    let fewest_optimal = bl
        .opt
        .iter()
        .chain(&sh.opt)
        .copied()
        .fold(f64::INFINITY, f64::min);
    values.extend([
        seed_mean("baseline.first_steps", &bl.first, "steps", 2),
        seed_mean("shaped.first_steps", &sh.first, "steps", 2),
        seed_mean("baseline.reach", &bl.reach, "episodes", 1),
        seed_mean("shaped.reach", &sh.reach, "episodes", 1),
        seed_mean("baseline.last_return", &bl.last, "return", 2),
        seed_mean("shaped.last_return", &sh.last, "return", 2),
        seed_mean("baseline.last_steps", &bl.steps, "steps", 2),
        seed_mean("shaped.last_steps", &sh.steps, "steps", 2),
        seed_mean("baseline.total_steps", &bl.total, "steps", 0),
        seed_mean("shaped.total_steps", &sh.total, "steps", 0),
        // A trailing window of 10 first leaves episode zero out at episode 10.
        seed_count(
            "shaped.reach_at_window_seeds",
            sh.reach.iter().filter(|&&e| e == 10.0).count(),
            n_shaped,
            "seeds",
        ),
        seed_count("baseline.all_optimal_seeds", perfect(&bl.opt), n, "seeds"),
        seed_count(
            "shaped.all_optimal_seeds",
            perfect(&sh.opt),
            n_shaped,
            "seeds",
        ),
        Value::number(
            "greedy.most_missed",
            all - fewest_optimal,
            "states",
            "the most states any seed's greedy policy gets wrong",
            0,
        ),
    ]);
    values.extend([
        super::common::detectable_difference(
            "baseline_vs_shaped.first_steps",
            &bl.first,
            &sh.first,
            false,
            "steps",
            2,
        ),
        super::common::detectable_difference(
            "baseline_vs_shaped.reach",
            &bl.reach,
            &sh.reach,
            false,
            "episodes",
            1,
        ),
        super::common::detectable_difference(
            "baseline_vs_shaped.total_steps",
            &bl.total,
            &sh.total,
            false,
            "steps",
            0,
        ),
    ]);
    // The rest of the page's results table (one row per learner, the other cells above).
    for (name, reach, opt) in [
        ("baseline", &bl.reach, &bl.opt),
        ("shaped", &sh.reach, &sh.opt),
    ] {
        values.extend([
            Value::number(
                &format!("{name}.reach_median"),
                stats::median(reach),
                "episodes",
                "median over seeds",
                0,
            ),
            seed_mean(&format!("{name}.optimal_states"), opt, "states", 2),
        ]);
    }
    values.push(exact(
        "exact.optimal_value",
        d.exact.optimal_discounted_value_from_start,
        "return",
        4,
    ));
    values.extend(super::common::power_settings());
    let claims = checks(
        &values,
        [&baseline, &shaped],
        &exact_facts,
        (above, episodes),
    )?;
    Ok(crate::results::Derived {
        values,
        claims,
        figures: Vec::new(),
    })
}
