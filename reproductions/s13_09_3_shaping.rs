//! 13.9.3: potential-based reward shaping on the chapter's 5x5 gridworld.
//!
//! The chapter runs Q-learning (500 episodes, α = 0.1, γ = 0.99, ε = 0.1) with and without the
//! shaping term γΦ(s′) − Φ(s), Φ = −(Manhattan distance to the goal), and plots each learner's
//! episode total. The shaped total contains the shaping terms, so the two curves are on
//! different scales; we keep that plot for comparison (`faithful`) and then compare the learners
//! on what matters, the unshaped return and the steps to the goal, over many seeds. The exact
//! optimal action values under both rewards show that the optimal policies agree and that
//! Q̃* = Q* − Φ (Ng, Harada & Russell, 1999).

use super::{Ctx, Scale};
use crate::env::{Env, ShapingGrid};
use crate::mdp::{TabularMdp, Transition, dp};
use crate::report::plot::{self, GridCell, Series};
use crate::report::{Cell, Report, Table};
use crate::stats;
use crate::tabular::{QTable, epsilon_greedy, validate};
use crate::{Error, Result, progress, rng, seeds};
use serde_json::json;

/// The chapter's settings.
#[derive(Debug, Clone, Copy, PartialEq)]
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
    pub max_steps: usize,
}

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

/// Φ(s) = −(|x − 4| + |y − 4|) for s = 5x + y.
pub fn potential(s: usize) -> f64 {
    let (x, y) = ((s / N) as f64, (s % N) as f64);
    -((x - 4.0).abs() + (y - 4.0).abs())
}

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
            if shaped {
                r += cfg.gamma * potential(st.obs) - potential(s);
            }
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

    // Many seeds, compared on the unshaped return and the steps to the goal.
    let pb = progress::bar(2 * cfg.seeds as u64, "13.9.3 seeds");
    let base = seeds::run_parallel(
        ctx.seed,
        cfg.seeds,
        |_, s| learn(&cfg, false, s),
        || pb.inc(1),
    )?;
    let shaped = seeds::run_parallel(
        ctx.seed,
        cfg.seeds,
        |_, s| learn(&cfg, true, s),
        || pb.inc(1),
    )?;
    pb.finish_and_clear();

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

    let mut md = String::from(
        "| learner | return, last 100 episodes (95% CI) | steps to goal, last 100 | steps to goal, first 50 | episodes until 10 steps or fewer (median) | states with an optimal greedy action |\n|---|---|---|---|---|---|\n",
    );
    for (name, runs) in [("baseline", &base), ("shaped", &shaped)] {
        let returns: Vec<Vec<f64>> = runs.iter().map(|l| l.returns.clone()).collect();
        let steps: Vec<Vec<f64>> = runs.iter().map(|l| l.steps.clone()).collect();
        let (rb, sb) = (stats::curve_bands(&returns), stats::curve_bands(&steps));
        let (rs, ss) = (
            super::common::band_series(name, &returns, |t| t as f64),
            super::common::band_series(name, &steps, |t| t as f64),
        );
        for e in 0..cfg.episodes {
            curves.push(vec![
                name.into(),
                Cell::from(e),
                rb[e].mean.into(),
                rb[e].low.into(),
                rb[e].high.into(),
                sb[e].mean.into(),
                sb[e].low.into(),
                sb[e].high.into(),
            ]);
        }
        ret_series.push(rs);
        step_series.push(ss);
        let tail = |v: &Vec<f64>, from: usize, to: usize| stats::mean(&v[from..to]);
        let last_ret: Vec<f64> = returns
            .iter()
            .map(|r| tail(r, cfg.episodes - 100, cfg.episodes))
            .collect();
        let last_steps: Vec<f64> = steps
            .iter()
            .map(|r| tail(r, cfg.episodes - 100, cfg.episodes))
            .collect();
        let first_steps: Vec<f64> = steps
            .iter()
            .map(|r| tail(r, 0, 50.min(cfg.episodes)))
            .collect();
        // The first episode from which a 10-episode moving average of the steps is ≤ 10 (the
        // shortest path is 8 steps).
        let reach: Vec<f64> = steps
            .iter()
            .map(|r| {
                let ma = stats::moving_average(r, 10);
                ma.iter()
                    .position(|&m| m <= 10.0)
                    .map_or(cfg.episodes as f64, |e| e as f64)
            })
            .collect();
        let optimal_share: Vec<f64> = runs
            .iter()
            .map(|l| {
                let ok = non_terminal
                    .iter()
                    .filter(|&&s| optimal_set(&q_base[s], 1e-9).contains(&l.q.greedy(s)))
                    .count();
                ok as f64 / non_terminal.len() as f64
            })
            .collect();
        let (r_ci, s_ci, f_ci, o_ci) = (
            stats::bootstrap_mean_ci(&last_ret, ctx.seed),
            stats::bootstrap_mean_ci(&last_steps, ctx.seed),
            stats::bootstrap_mean_ci(&first_steps, ctx.seed),
            stats::bootstrap_mean_ci(&optimal_share, ctx.seed),
        );
        md += &format!(
            "| {name} | {:.2} [{:.2}, {:.2}] | {:.2} [{:.2}, {:.2}] | {:.1} [{:.1}, {:.1}] | {:.0} | {:.0}% [{:.0}, {:.0}] |\n",
            r_ci.mean,
            r_ci.low,
            r_ci.high,
            s_ci.mean,
            s_ci.low,
            s_ci.high,
            f_ci.mean,
            f_ci.low,
            f_ci.high,
            stats::median(&reach),
            100.0 * o_ci.mean,
            100.0 * o_ci.low,
            100.0 * o_ci.high
        );
        per_variant.insert(
            name.to_string(),
            json!({
                "return_last_100": r_ci,
                "steps_last_100": s_ci,
                "steps_first_50": f_ci,
                "episodes_until_moving_average_steps_at_most_10_median": stats::median(&reach),
                "share_of_states_with_optimal_greedy_action": o_ci,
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

    report.scalar("config", json!({"episodes": cfg.episodes, "alpha": cfg.alpha, "gamma": cfg.gamma, "epsilon": cfg.epsilon, "seeds": cfg.seeds}));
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
