//! 13.9.3: potential-based reward shaping on the chapter's 5x5 gridworld.
//!
//! The chapter runs Q-learning (500 episodes, α = 0.1, γ = 0.99, ε = 0.1) with and without the
//! shaping term γΦ(s′) − Φ(s), Φ = −(Manhattan distance to the goal), and plots each learner's
//! episode total. The shaped total contains the shaping terms, so the two curves are on
//! different scales; we keep that plot for comparison (`faithful`) and then compare the learners
//! on what matters, the unshaped return and the steps to the goal, over many seeds. The exact
//! optimal action values under both rewards show that the optimal policies agree and that
//! Q̃* = Q* − Φ (Ng, Harada & Russell, 1999).

use super::common::SeedStat;
use super::{Ctx, Scale};
use crate::env::{Env, ShapingGrid};
use crate::mdp::{TabularMdp, Transition, dp};
use crate::pages::{methods, threshold};
use crate::report::plot::{self, GridCell, Series};
use crate::report::{Cell, Report, Table};
use crate::stats;
use crate::tabular::{QTable, epsilon_greedy, validate};
use crate::{Error, Result, rng, seeds};
use serde_json::json;

/// The chapter's settings (written into the summary as `config`).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Config {
    /// Episodes per learner.
    pub episodes: usize,
    /// Learning rate α.
    pub alpha: f64,
    /// Discount γ (also used in the shaping term).
    pub gamma: f64,
    /// Exploration ε (constant).
    pub epsilon: f64,
    /// Seeds for the many-seed comparison.
    pub seeds: usize,
    /// Step cap per episode; reaching it is an error (the chapter's loop has none, and with
    /// ε = 0.1 on this grid no episode comes close).
    #[serde(skip)]
    pub max_steps: usize,
}

/// This section's rows of the 13.10.1 method table.
pub const METHODS: &[methods::MethodRow] = &[
    methods::MethodRow {
        method: "Q-learning",
        kind: ["model-free", "none", "off-policy"],
        metric: "steps to goal, first 50 episodes",
        value: "baseline.first_steps",
        over: methods::Over::Seeds,
        reference: methods::Reference::Value {
            name: "env.shortest_path",
            label: "shortest path",
        },
        threshold: threshold::Spec::MeanCurve {
            file: "curves",
            filter: Some(("variant", "baseline")),
            y: "steps_mean",
            what: "steps to the goal",
            skip: 0,
            level: 10.0,
            above: false,
        },
    },
    methods::MethodRow {
        method: "Q-learning with shaping",
        kind: ["model-free", "none", "off-policy"],
        metric: "steps to goal, first 50 episodes",
        value: "shaped.first_steps",
        over: methods::Over::Seeds,
        reference: methods::Reference::Value {
            name: "env.shortest_path",
            label: "shortest path",
        },
        threshold: threshold::Spec::MeanCurve {
            file: "curves",
            filter: Some(("variant", "shaped")),
            y: "steps_mean",
            what: "steps to the goal",
            skip: 0,
            level: 10.0,
            above: false,
        },
    },
];

/// 500 episodes, α = 0.1, γ = 0.99, ε = 0.1; 100 seeds (10 at smoke scale).
pub fn config(scale: Scale) -> Config {
    Config {
        episodes: 500,
        alpha: 0.1,
        gamma: 0.99,
        epsilon: 0.1,
        seeds: if scale == Scale::Full { 100 } else { 10 },
        max_steps: 1_000_000,
    }
}

const N: usize = ShapingGrid::SIZE;

// ANCHOR: potential
/// Φ(s) = −(|x − 4| + |y − 4|) for s = 5x + y.
pub fn potential(s: usize) -> f64 {
    let (x, y) = ((s / N) as f64, (s % N) as f64);
    -((x - 4.0).abs() + (y - 4.0).abs())
}
// ANCHOR_END: potential

/// One learner's episodes.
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
    validate(cfg.alpha, cfg.gamma, cfg.epsilon)?;
    let mut env = ShapingGrid::new();
    let mut explore = rng::stream(
        seed,
        if shaped {
            "explore-shaped"
        } else {
            "explore-base"
        },
    );
    let mut reset_rng = rng::stream(seed, "env");
    let mut q = QTable::new(N * N, 4);
    let mut out = Learned {
        totals: Vec::with_capacity(cfg.episodes),
        returns: Vec::with_capacity(cfg.episodes),
        steps: Vec::with_capacity(cfg.episodes),
        q: QTable::new(0, 4),
    };
    for ep in 0..cfg.episodes {
        let mut s = env.reset(&mut reset_rng)?;
        let (mut total, mut ret, mut steps) = (0.0, 0.0, 0usize);
        loop {
            let a = epsilon_greedy(&q, s, cfg.epsilon, &mut explore);
            let st = env.step(a)?;
            let mut r = st.reward;
            ret += st.reward;
            // ANCHOR: shaping_term
            if shaped {
                r += cfg.gamma * potential(st.obs) - potential(s);
            }
            // ANCHOR_END: shaping_term
            // The chapter bootstraps from the goal's row too; it is never updated, so it
            // stays 0 and the update equals the terminal one.
            q.q_learning_update(s, a, r, st.obs, false, cfg.alpha, cfg.gamma)?;
            total += r;
            steps += 1;
            s = st.obs;
            if st.terminated {
                break;
            }
            if steps >= cfg.max_steps {
                return Err(Error::NoConvergence {
                    what: "a 13.9.3 episode (step cap)",
                    sweeps: ep,
                });
            }
        }
        out.totals.push(total);
        out.returns.push(ret);
        out.steps.push(steps as f64);
    }
    out.q = q;
    Ok(out)
}

/// The learners of the many-seed comparison: name, and whether the reward is shaped.
const VARIANTS: [(&str, bool); 2] = [("baseline", false), ("shaped", true)];

/// One learner's per-seed statistics, computed from its run as it arrives.
struct SeedSummary {
    last_ret: f64,
    last_steps: f64,
    first_steps: f64,
    reach: f64,
    optimal_states: usize,
    total_steps: f64,
}

impl SeedSummary {
    fn of(l: &Learned, cfg: &Config, q_base: &[[f64; 4]], non_terminal: &[usize]) -> Self {
        let window = |v: &[f64], from: usize, to: usize| stats::mean(&v[from..to]);
        // The first episode from which a 10-episode moving average of the steps is ≤ 10 (the
        // shortest path is 8 steps).
        let reach = stats::moving_average(&l.steps, 10)
            .iter()
            .position(|&m| m <= 10.0)
            .map_or(cfg.episodes as f64, |e| e as f64);
        SeedSummary {
            last_ret: window(&l.returns, cfg.episodes - 100, cfg.episodes),
            last_steps: window(&l.steps, cfg.episodes - 100, cfg.episodes),
            first_steps: window(&l.steps, 0, 50.min(cfg.episodes)),
            reach,
            optimal_states: non_terminal
                .iter()
                .filter(|&&s| optimal_set(&q_base[s], 1e-9).contains(&l.q.greedy(s)))
                .count(),
            total_steps: l.steps.iter().sum(),
        }
    }
}

/// What one learner keeps over seeds: the per-episode curves folded into their 95% bands
/// (which need every seed's value at each episode, so the curves are spooled to a file, see
/// [`stats::CurveBands`]) and the per-seed statistics. The chapter's plotted totals and the
/// action values are dropped on arrival.
struct SeedRecords {
    returns: stats::CurveBands,
    steps: stats::CurveBands,
    summaries: Vec<SeedSummary>,
}

impl SeedRecords {
    fn new() -> Result<Self> {
        Ok(SeedRecords {
            returns: stats::CurveBands::new()?,
            steps: stats::CurveBands::new()?,
            summaries: Vec::new(),
        })
    }

    fn push(&mut self, l: Learned, summary: SeedSummary) -> Result<()> {
        self.returns.push(&l.returns)?;
        self.steps.push(&l.steps)?;
        self.summaries.push(summary);
        Ok(())
    }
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
    dp::value_iteration(mdp, &mut v, gamma, 1e-13, 100_000, |_, _| {})?;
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

/// Runs 13.9.3.
pub fn run(ctx: &Ctx) -> Result<Report> {
    let mut cfg = config(ctx.scale);
    cfg.seeds = ctx.seed_count(cfg.seeds)?;
    let mut report = Report::new("13.9.3", "Reward shaping on a 5x5 gridworld");

    // The chapter's run (our seed 0) and its plot.
    let base0 = learn(&cfg, false, ctx.seed)?;
    let shaped0 = learn(&cfg, true, ctx.seed)?;
    let mut chapter = Table::new(
        "chapter_run",
        &["variant", "episode", "plotted_total", "return", "steps"],
    );
    for (name, l) in [("baseline", &base0), ("shaped", &shaped0)] {
        for e in 0..cfg.episodes {
            chapter.push(vec![
                name.into(),
                Cell::from(e),
                l.totals[e].into(),
                l.returns[e].into(),
                l.steps[e].into(),
            ]);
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

    // Exact references.
    let q_base = q_star(&model(cfg.gamma, false)?, cfg.gamma)?;
    let q_shaped = q_star(&model(cfg.gamma, true)?, cfg.gamma)?;
    let non_terminal: Vec<usize> = (0..N * N).filter(|&s| s != ShapingGrid::GOAL).collect();
    let max_shift_error = non_terminal
        .iter()
        .flat_map(|&s| (0..4).map(move |a| (s, a)))
        .map(|(s, a)| (q_shaped[s][a] - (q_base[s][a] - potential(s))).abs())
        .fold(0.0, f64::max);
    let sets_agree = non_terminal
        .iter()
        .all(|&s| optimal_set(&q_base[s], 1e-9) == optimal_set(&q_shaped[s], 1e-9));
    let optimal_return = q_base[0].iter().copied().fold(f64::NEG_INFINITY, f64::max);

    // Many seeds, compared on the unshaped return and the steps to the goal. Each run is
    // reduced to its curves and per-seed statistics as it arrives.
    let mut per_seed = Table::new(
        "per_seed",
        &[
            "variant",
            "seed",
            "return_last_100",
            "steps_last_100",
            "steps_first_50",
            "episodes_until_steps_at_most_10",
            "optimal_greedy_states",
            "total_steps",
        ],
    );
    let mut kept = [SeedRecords::new()?, SeedRecords::new()?];
    seeds::Grid::new("13.9.3 seeds", ctx.seed, &VARIANTS, cfg.seeds).run(
        |&(_, shaped), r| learn(&cfg, shaped, r.seed),
        |&(name, _), r, l| {
            let summary = SeedSummary::of(&l, &cfg, &q_base, &non_terminal);
            per_seed.push(vec![
                name.into(),
                (r.seed as usize).into(),
                summary.last_ret.into(),
                summary.last_steps.into(),
                summary.first_steps.into(),
                summary.reach.into(),
                summary.optimal_states.into(),
                summary.total_steps.into(),
            ]);
            kept[r.variant].push(l, summary)
        },
    )?;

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
    let mut ret_series = Vec::new();
    let mut step_series = Vec::new();
    let mut per_variant = serde_json::Map::new();

    let mut md = String::from(
        "| learner | return, last 100 episodes (95% CI) | steps to goal, last 100 | steps to goal, first 50 | episodes until 10 steps or fewer (median) | states with an optimal greedy action |\n|---|---|---|---|---|---|\n",
    );
    for (&(name, _), k) in VARIANTS.iter().zip(kept) {
        let (rb, sb) = (k.returns.finish()?, k.steps.finish()?);
        let (rs, ss) = (
            super::common::bands_series(name, &rb, |t| t as f64),
            super::common::bands_series(name, &sb, |t| t as f64),
        );
        for e in 0..cfg.episodes {
            let mut row = vec![name.into(), Cell::from(e)];
            row.extend(super::common::interval_cells(&rb[e]));
            row.extend(super::common::interval_cells(&sb[e]));
            curves.push(row);
        }
        ret_series.push(rs);
        step_series.push(ss);
        let column =
            |f: &dyn Fn(&SeedSummary) -> f64| k.summaries.iter().map(f).collect::<Vec<f64>>();
        let (last_ret, last_steps, first_steps, reach) = (
            column(&|x| x.last_ret),
            column(&|x| x.last_steps),
            column(&|x| x.first_steps),
            column(&|x| x.reach),
        );
        let optimal_share = column(&|x| x.optimal_states as f64 / non_terminal.len() as f64);
        let (ret_s, steps_s, first_s, share_s) = (
            SeedStat::of(&last_ret),
            SeedStat::of(&last_steps),
            SeedStat::of(&first_steps),
            SeedStat::of(&optimal_share),
        );
        let o_ci = &share_s.ci;
        let percent = if o_ci.low.is_nan() {
            format!("{:.0}% [no valid interval]", 100.0 * o_ci.mean)
        } else {
            format!(
                "{:.0}% [{:.0}, {:.0}]",
                100.0 * o_ci.mean,
                100.0 * o_ci.low,
                100.0 * o_ci.high
            )
        };
        md += &format!(
            "| {name} | {} | {} | {} | {:.0} | {percent} |\n",
            ret_s.md(2),
            steps_s.md(2),
            first_s.md(1),
            stats::median(&reach),
        );
        per_variant.insert(
            name.to_string(),
            json!({
                "return_last_100": ret_s.json(),
                "steps_last_100": steps_s.json(),
                "steps_first_50": first_s.json(),
                "episodes_until_moving_average_steps_at_most_10_median": stats::median(&reach),
                "share_of_states_with_optimal_greedy_action": share_s.json(),
            }),
        );
    }
    md += &format!(
        "\nExact: V*(start) = {optimal_return:.6} (γ = 0.99; the shortest path takes 8 steps, an undiscounted return of −6); optimal action sets agree in all {} non-terminal states: {}; max |Q̃* − (Q* − Φ)| = {max_shift_error:.2e}.\n",
        non_terminal.len(),
        if sets_agree { "yes" } else { "**no**" }
    );

    let mut exact_table = Table::new(
        "exact_q",
        &[
            "state",
            "x",
            "y",
            "action",
            "q_star",
            "q_star_shaped",
            "potential",
        ],
    );
    for s in 0..N * N {
        for a in 0..4 {
            exact_table.push(vec![
                Cell::from(s),
                (s / N).into(),
                (s % N).into(),
                a.into(),
                q_base[s][a].into(),
                q_shaped[s][a].into(),
                potential(s).into(),
            ]);
        }
    }

    report.scalar("config", cfg);
    report.scalar("learners", per_variant);
    report.scalar(
        "exact",
        json!({
            "optimal_discounted_value_from_start": optimal_return,
            "optimal_action_sets_agree": sets_agree,
            "max_abs_shaped_minus_shifted": max_shift_error,
        }),
    );
    report.table(chapter);
    report.table(curves);
    report.table(exact_table);
    report.table(per_seed);
    report.table(seed0_q_table(&base0.q, &shaped0.q));
    report.text("summary.md", md);
    report.figure(
        "returns",
        "Unshaped return per episode, mean over seeds with 95% bands.",
        plot::line_chart(
            &format!("Unshaped return per episode ({} seeds)", cfg.seeds),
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
            &format!("Steps to the goal ({} seeds)", cfg.seeds),
            "episode",
            "steps",
            &step_series,
            false,
        )?,
    );
    report.figure(
        "policy_baseline",
        "Seed 0, baseline learner: greedy actions and max_a Q.",
        policy_figure(&base0.q, "Baseline: greedy policy, max Q")?,
    );
    report.figure(
        "policy_shaped",
        "Seed 0, shaped learner: greedy actions and max_a Q (on the shaped scale).",
        policy_figure(&shaped0.q, "With shaping: greedy policy, max Q")?,
    );
    Ok(report)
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
            if delta < 1e-13 {
                break;
            }
        }
        v[0]
    };
    (solve(false), solve(true))
}

/// The values and claims of the 13.9.3 page, from `per_seed.csv`, `exact_q.csv` and
/// `chapter_run.csv`. The claims are checks only: their sentences are the page's
/// (`book/src/13.9.3.md`, and three quoted on 13.10.1), each `{{#claim 13.9.3 <name>}}…{{/claim}}`
/// naming the check it needs.
pub fn derive(s: &crate::results::Section) -> Result<crate::results::Derived> {
    use super::common::{exact, seed_count, seed_mean};
    use crate::report::claims::{Check, Claims, Rel};
    use crate::report::values::Value;

    let mut values = s.config_values();
    let epsilon = s.number("config.epsilon")?;
    let gamma = s.number("config.gamma")?;
    let env = "the chapter's 5x5 gridworld";
    let shortest = -potential(0);
    values.extend([
        Value::number("env.size", N as f64, "cells", env, 0),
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

    // The exact action values, as the run wrote them.
    let q = s.table("exact_q")?;
    let (states, actions) = (q.f64s("state")?, q.f64s("action")?);
    let (q_plain, q_shaped, phi) = (
        q.f64s("q_star")?,
        q.f64s("q_star_shaped")?,
        q.f64s("potential")?,
    );
    let mut qs = vec![[0.0; 4]; N * N];
    let mut qs_shaped = vec![[0.0; 4]; N * N];
    let mut shift_error: f64 = 0.0;
    for i in 0..states.len() {
        let (st, a) = (states[i] as usize, actions[i] as usize);
        qs[st][a] = q_plain[i];
        qs_shaped[st][a] = q_shaped[i];
        if st != ShapingGrid::GOAL {
            shift_error = shift_error.max((q_shaped[i] - (q_plain[i] - phi[i])).abs());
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
    values.extend([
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
    ]);

    // The chapter's run (our seed 0): the shaped learner's plotted total against its return.
    let chapter = s.table("chapter_run")?.filter("variant", "shaped")?;
    let (total, ret) = (chapter.f64s("plotted_total")?, chapter.f64s("return")?);
    let gaps: Vec<f64> = total.iter().zip(&ret).map(|(t, r)| t - r).collect();
    let min_gap = gaps.iter().copied().fold(f64::INFINITY, f64::min);
    let above = gaps.iter().filter(|&&g| g >= shortest - 1e-9).count();
    values.extend([
        Value::number(
            "chapter_run.min_gap",
            min_gap,
            "reward",
            "seed 0, shaped learner: the smallest episode total minus environment return",
            2,
        ),
        seed_count("chapter_run.episodes_above", above, gaps.len(), "episodes"),
    ]);

    let t = s.table("per_seed")?;
    let (base, shaped) = (
        t.filter("variant", "baseline")?,
        t.filter("variant", "shaped")?,
    );
    let n = base.rows.len();
    let pair = |c: &str| t.f64s_pair("variant", ("baseline", "shaped"), c);
    let (b_first, s_first) = pair("steps_first_50")?;
    let (b_reach, s_reach) = pair("episodes_until_steps_at_most_10")?;
    let (b_last, s_last) = pair("return_last_100")?;
    let (b_steps, s_steps) = pair("steps_last_100")?;
    let (b_total, s_total) = pair("total_steps")?;
    let (b_opt, s_opt) = pair("optimal_greedy_states")?;
    let all = non_terminal.len() as f64;
    let perfect = |xs: &[f64]| xs.iter().filter(|&&k| k == all).count();
    let fewest_optimal = b_opt
        .iter()
        .chain(&s_opt)
        .copied()
        .fold(f64::INFINITY, f64::min);
    values.extend([
        seed_mean("baseline.first_steps", &b_first, "steps", 2),
        seed_mean("shaped.first_steps", &s_first, "steps", 2),
        seed_mean("baseline.reach", &b_reach, "episodes", 1),
        seed_mean("shaped.reach", &s_reach, "episodes", 1),
        seed_mean("baseline.last_return", &b_last, "return", 2),
        seed_mean("shaped.last_return", &s_last, "return", 2),
        seed_mean("baseline.last_steps", &b_steps, "steps", 2),
        seed_mean("shaped.last_steps", &s_steps, "steps", 2),
        seed_mean("baseline.total_steps", &b_total, "steps", 0),
        seed_mean("shaped.total_steps", &s_total, "steps", 0),
        seed_count("baseline.all_optimal_seeds", perfect(&b_opt), n, "seeds"),
        seed_count(
            "shaped.all_optimal_seeds",
            perfect(&s_opt),
            shaped.rows.len(),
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
    let most = |k: usize, n: usize| Check::Count {
        k: k as u64,
        n: n as u64,
        at_least: n as u64 / 2 + 1,
        at_most: n as u64 - 1,
    };
    let (lo_mean, hi_mean) = {
        let (b, s) = (stats::mean(&b_last), stats::mean(&s_last));
        (b.min(s), b.max(s))
    };
    values.extend([
        super::common::detectable_difference(
            "baseline_vs_shaped.first_steps",
            &b_first,
            &s_first,
            false,
            "steps",
            2,
        ),
        super::common::detectable_difference(
            "baseline_vs_shaped.reach",
            &b_reach,
            &s_reach,
            false,
            "episodes",
            1,
        ),
        super::common::detectable_difference(
            "baseline_vs_shaped.total_steps",
            &b_total,
            &s_total,
            false,
            "steps",
            0,
        ),
    ]);
    values.extend(super::common::power_settings());
    let mut c = Claims::new(&values);
    let all_of = |k: usize, n: usize| Check::Count {
        k: k as u64,
        n: n as u64,
        at_least: n as u64,
        at_most: n as u64,
    };
    c.check("shaping_inflates_total", all_of(above, gaps.len()));
    c.check(
        "early_steps",
        Check::Greater {
            a: b_first.clone(),
            b: s_first.clone(),
            shift: 0.0,
            paired: false,
        },
    );
    c.check(
        "reach_sooner",
        Check::Greater {
            a: b_reach.clone(),
            b: s_reach.clone(),
            shift: 0.0,
            paired: false,
        },
    );
    c.check(
        "late_same",
        Check::Equivalent {
            a: b_last.clone(),
            b: s_last.clone(),
            margin: LATE_MARGIN,
        },
    );
    // "and so the same path length": every episode that reaches the goal returns the goal's
    // reward less one per other step, 2 - steps, so each seed's late means obey it exactly.
    let obeying = b_last
        .iter()
        .zip(&b_steps)
        .chain(s_last.iter().zip(&s_steps))
        .filter(|(r, k)| (*r + *k - 2.0).abs() <= 1e-9)
        .count();
    c.check(
        "late_steps_follow",
        all_of(obeying, b_last.len() + s_last.len()),
    );
    c.check(
        "late_set_by_exploration",
        Check::Compare {
            left: (lo_mean - eps_low).min(eps_high - hi_mean),
            rel: Rel::AtLeast,
            right: 0.0,
        },
    );
    c.check("sets_agree", all_of(agree, non_terminal.len()));
    c.check(
        "shift_exact",
        Check::Exact {
            value: shift_error,
            reference: 0.0,
            tol: 1e-12,
        },
    );
    c.check("baseline_mostly_optimal", most(perfect(&b_opt), n));
    c.check(
        "shaped_mostly_optimal",
        most(perfect(&s_opt), shaped.rows.len()),
    );
    // "each of the others is wrong in a single state": every seed of either learner that is
    // not optimal everywhere misses exactly one state.
    let imperfect: Vec<f64> = b_opt
        .iter()
        .chain(&s_opt)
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
        Check::Greater {
            a: b_total.clone(),
            b: s_total.clone(),
            shift: 0.0,
            paired: false,
        },
    );
    let claims = c.finish()?;
    Ok(crate::results::Derived {
        values,
        claims,
        figures: Vec::new(),
    })
}
