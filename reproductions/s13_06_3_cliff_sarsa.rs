//! 13.6.3: SARSA on `CliffWalking-v1` (the chapter's loop), Q-learning beside it, and the exact
//! references: the optimal return from the start, and the best policy among ε-soft policies,
//! which is the fixed point that SARSA with a constant ε approaches.
//!
//! The best ε-soft policy is found by value iteration on the "ε-soft" MDP in which choosing
//! action a executes a with probability 1 − ε and a uniformly random action otherwise: a policy
//! of that MDP is the ε-greedy version of a deterministic policy of the original, with the same
//! returns, so its optimum is the optimum among ε-greedy policies.

use super::common::{
    SeedStat, bands_series, ci_json, exact, interval_cells, markdown_table, seed_count, seed_mean,
};
use super::{Ctx, Scale};
use crate::env::CliffWalking;
use crate::env::cliff_walking::{self, COLS, GOAL, N_STATES, ROWS, START};
use crate::mdp::{TabularMdp, Transition, dp, exact};
use crate::pages::{methods, threshold};
use crate::report::plot::{self, GridCell};
use crate::report::{Cell, Report, Table};
use crate::results::{Derived, Section};
use crate::tabular::QTable;
use crate::tabular::control::{
    TdParams, epsilon_soft_probs, greedy_path, q_learning_episode, sarsa_episode,
};
use crate::{Error, Result, rng, seeds, stats};
use plotters::style::RGBColor;
use serde_json::json;

/// The chapter's settings for 13.6.3, plus the multi-seed setting.
///
/// Serialized as the summary's `config`; settings marked `serde(skip)` are not part of it.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Config {
    /// Episodes per run (500).
    pub episodes: usize,
    /// Step size α (0.5).
    pub alpha: f64,
    /// Discount γ (1).
    pub gamma: f64,
    /// Constant ε (0.1).
    pub epsilon: f64,
    /// Runs for the averaged curves and the statistics.
    pub seeds: usize,
}

/// This section's rows of the 13.10.1 method table.
pub const METHODS: &[methods::MethodRow] = &[
    methods::MethodRow {
        method: "SARSA",
        kind: ["model-free", "none", "on-policy"],
        metric: "online return, last 100 episodes",
        value: "sarsa.online_last100",
        over: methods::Over::Seeds,
        reference: methods::Reference::Value {
            name: "exact.soft_return",
            label: "best ε-soft policy",
        },
        threshold: threshold::Spec::MeanCurve {
            file: "curves",
            filter: None,
            y: "sarsa_mean",
            what: "online return",
            skip: 0,
            level: -50.0,
            above: true,
        },
    },
    methods::MethodRow {
        method: "Q-learning",
        kind: ["model-free", "none", "off-policy"],
        metric: "online return, last 100 episodes",
        value: "q_learning.online_last100",
        over: methods::Over::Seeds,
        reference: methods::Reference::Value {
            name: "exact.edge_epsilon_return",
            label: "optimal path played ε-greedily",
        },
        threshold: threshold::Spec::MeanCurve {
            file: "curves",
            filter: None,
            y: "q_learning_mean",
            what: "online return",
            skip: 0,
            level: -50.0,
            above: true,
        },
    },
];

/// The chapter's loop, 100 runs for the averages.
pub const CONFIG: Config = Config {
    episodes: 500,
    alpha: 0.5,
    gamma: 1.0,
    epsilon: 0.1,
    seeds: 100,
};

/// The reduced scale for tests.
pub const SMOKE: Config = Config {
    episodes: 100,
    seeds: 4,
    ..CONFIG
};

/// The two learners.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Algo {
    /// On-policy: target r + γ Q(s′, a′) with a′ the next ε-greedy action (the chapter's).
    Sarsa,
    /// Off-policy: target r + γ max Q(s′, ·).
    QLearning,
}

impl Algo {
    /// The name used in files.
    pub fn name(self) -> &'static str {
        match self {
            Algo::Sarsa => "sarsa",
            Algo::QLearning => "q_learning",
        }
    }
}

/// One training run.
#[derive(Debug, Clone)]
pub struct CliffRun {
    /// The learned table.
    pub q: QTable,
    /// Online (exploring) return of every episode.
    pub returns: Vec<f64>,
}

/// Trains `algo` with the chapter's settings on seed `seed`.
pub fn train(cfg: &Config, algo: Algo, seed: u64) -> Result<CliffRun> {
    if cfg.episodes == 0 {
        return Err(Error::InvalidConfig {
            field: "episodes",
            reason: "at least one episode".into(),
        });
    }
    let p = TdParams {
        alpha: cfg.alpha,
        gamma: cfg.gamma,
        epsilon: cfg.epsilon,
        honour_truncation: false,
        max_steps: 10_000_000,
    };
    p.validate()?;
    let mut env = CliffWalking::new();
    let mut q = QTable::new(N_STATES, 4);
    let mut env_rng = rng::stream(seed, "env");
    let mut pol = rng::stream(seed, "policy");
    let mut returns = Vec::with_capacity(cfg.episodes);
    for _ in 0..cfg.episodes {
        let st = match algo {
            Algo::Sarsa => sarsa_episode(&mut env, &mut q, &p, &mut env_rng, &mut pol)?,
            Algo::QLearning => q_learning_episode(&mut env, &mut q, &p, &mut env_rng, &mut pol)?,
        };
        returns.push(st.ret);
    }
    Ok(CliffRun { q, returns })
}

/// The ε-soft MDP: action a is executed with probability 1 − ε, a uniform random action with ε.
pub fn epsilon_soft_mdp(epsilon: f64) -> Result<TabularMdp> {
    let mut terminal = vec![false; N_STATES];
    terminal[GOAL] = true;
    TabularMdp::from_fn(N_STATES, 4, terminal, |s, a| {
        (0..4)
            .map(|b| {
                let (next, reward, done) = cliff_walking::transition(s, b);
                let prob = epsilon / 4.0 + if a == b { 1.0 - epsilon } else { 0.0 };
                Transition {
                    prob,
                    next,
                    reward,
                    done,
                }
            })
            .collect()
    })
}

/// The exact references.
#[derive(Debug, Clone)]
pub struct Reference {
    /// V* of the task (γ = 1).
    pub v_opt: Vec<f64>,
    /// The optimal greedy policy (lowest index on ties).
    pub opt_policy: Vec<usize>,
    /// The best ε-soft policy's greedy actions.
    pub soft_policy: Vec<usize>,
    /// The best ε-soft policy's values (its ε-greedy version, evaluated exactly).
    pub v_soft: Vec<f64>,
    /// The ε-greedy value of the optimal greedy policy (what "act optimally but explore" earns).
    pub v_opt_soft: Vec<f64>,
}

/// Computes the references by value iteration and exact linear solves.
pub fn reference(cfg: &Config) -> Result<Reference> {
    let mdp = CliffWalking::to_mdp()?;
    let mut v_opt = vec![0.0; N_STATES];
    dp::value_iteration(&mdp, &mut v_opt, cfg.gamma, 1e-12, 100_000, |_, _| {})?;
    let opt_policy = dp::greedy_policy(&mdp, &v_opt, cfg.gamma);
    let soft = epsilon_soft_mdp(cfg.epsilon)?;
    let mut v = vec![0.0; N_STATES];
    dp::value_iteration(&soft, &mut v, cfg.gamma, 1e-12, 1_000_000, |_, _| {})?;
    let soft_policy = dp::greedy_policy(&soft, &v, cfg.gamma);
    let v_soft = exact::evaluate_stochastic(
        &mdp,
        &epsilon_soft_probs(&soft_policy, 4, cfg.epsilon),
        cfg.gamma,
    )?;
    let v_opt_soft = exact::evaluate_stochastic(
        &mdp,
        &epsilon_soft_probs(&opt_policy, 4, cfg.epsilon),
        cfg.gamma,
    )?;
    Ok(Reference {
        v_opt,
        opt_policy,
        soft_policy,
        v_soft,
        v_opt_soft,
    })
}

/// The greedy path of a deterministic policy from the start (at most 100 steps).
pub fn policy_path(policy: &[usize]) -> (Vec<usize>, f64, bool) {
    let mut q = QTable::new(N_STATES, 4);
    for (s, &a) in policy.iter().enumerate() {
        *q.get_mut(s, a) = 1.0;
    }
    greedy_path(&q, START, cliff_walking::transition, 100)
}

/// The highest row (0 = top) a path passes through: which corridor it travels along.
pub fn top_row(path: &[usize]) -> usize {
    path.iter().map(|s| s / COLS).min().unwrap_or(ROWS - 1)
}

/// The online-return figure's lower clip: the first episodes of a zero table cost thousands.
const FIGURE_CLIP: f64 = -120.0;

const ARROWS: [(f64, f64); 4] = [(0.0, 1.0), (1.0, 0.0), (0.0, -1.0), (-1.0, 0.0)];

fn fill(s: usize) -> RGBColor {
    if s == START {
        RGBColor(190, 235, 190)
    } else if s == GOAL {
        RGBColor(250, 225, 120)
    } else if cliff_walking::is_cliff(s / COLS, s % COLS) {
        RGBColor(245, 190, 185)
    } else {
        RGBColor(255, 255, 255)
    }
}

fn is_cliff_state(s: usize) -> bool {
    cliff_walking::is_cliff(s / COLS, s % COLS)
}

fn policy_grid(q: &QTable, title: &str) -> Result<String> {
    let cells: Vec<GridCell> = (0..N_STATES)
        .map(|s| GridCell {
            fill: fill(s),
            arrow: (s != GOAL && !is_cliff_state(s)).then(|| ARROWS[q.greedy(s)]),
            label: if s == GOAL {
                "Goal".into()
            } else {
                format!("V={:.1}", q.max(s))
            },
        })
        .collect();
    plot::grid(ROWS, COLS, title, &cells)
}

fn path_grid(policy: &[usize], values: &[f64], title: &str) -> Result<String> {
    let (path, _, _) = policy_path(policy);
    let on_path: Vec<bool> = (0..N_STATES).map(|s| path.contains(&s)).collect();
    let cells: Vec<GridCell> = (0..N_STATES)
        .map(|s| GridCell {
            fill: if on_path[s] && s != START && s != GOAL {
                RGBColor(200, 220, 250)
            } else {
                fill(s)
            },
            arrow: (on_path[s] && s != GOAL).then(|| ARROWS[policy[s]]),
            label: if is_cliff_state(s) {
                "cliff".into()
            } else {
                format!("{:.1}", values[s])
            },
        })
        .collect();
    plot::grid(ROWS, COLS, title, &cells)
}

/// What one learner keeps of its runs as they arrive: the per-seed numbers of the summary,
/// the online returns folded into the curve's bands, and seed 0's run.
struct Kept {
    last: Vec<f64>,
    eps_ret: Vec<f64>,
    /// Greedy paths along each row, and (last) those that never reach the goal.
    rows: [usize; ROWS + 1],
    greedy_ret: Vec<f64>,
    bands: stats::CurveBands,
    /// The same, after a 10-episode moving average (the figure).
    smooth: stats::CurveBands,
    seed0: Option<CliffRun>,
}

impl Kept {
    fn new() -> Result<Kept> {
        Ok(Kept {
            last: Vec::new(),
            eps_ret: Vec::new(),
            rows: [0; ROWS + 1],
            greedy_ret: Vec::new(),
            bands: stats::CurveBands::new()?,
            smooth: stats::CurveBands::new()?,
            seed0: None,
        })
    }
}

/// Runs 13.6.3.
pub fn run(ctx: &Ctx) -> Result<Report> {
    let mut cfg = match ctx.scale {
        Scale::Full => CONFIG,
        Scale::Smoke => SMOKE,
    };
    cfg.seeds = ctx.seed_count(cfg.seeds)?;
    let mut report = Report::new("13.6.3", "SARSA and Q-learning on CliffWalking-v1");
    let r = reference(&cfg)?;
    let mdp = CliffWalking::to_mdp()?;
    let algos = [Algo::Sarsa, Algo::QLearning];
    let mut per_seed = Table::new(
        "per_seed",
        &[
            "algo",
            "seed",
            "mean_return_last_100",
            "greedy_reaches_goal",
            "greedy_return",
            "greedy_top_row",
            "epsilon_greedy_return_exact",
        ],
    );
    // Each run is reduced to its per-seed numbers and folded into the curve's bands as it
    // arrives; only seed 0's run is kept whole (its policy and curve are drawn).
    let mut kept: Vec<Kept> = algos.iter().map(|_| Kept::new()).collect::<Result<_>>()?;
    seeds::Grid::new("13.6.3", ctx.seed, &algos, cfg.seeds).run(
        |&algo, r| train(&cfg, algo, r.seed),
        |&algo, at, run| {
            let k = &mut kept[at.variant];
            let n = run.returns.len();
            let l = stats::mean(&run.returns[n.saturating_sub(100)..]);
            let (path, ret, ok) = greedy_path(&run.q, START, cliff_walking::transition, 100);
            let top = top_row(&path);
            k.rows[if ok { top } else { ROWS }] += 1;
            let pol = run.q.greedy_policy();
            let ve = exact::evaluate_stochastic(
                &mdp,
                &epsilon_soft_probs(&pol, 4, cfg.epsilon),
                cfg.gamma,
            )?;
            per_seed.push(vec![
                algo.name().into(),
                (at.seed as usize).into(),
                l.into(),
                ok.into(),
                ret.into(),
                top.into(),
                ve[START].into(),
            ]);
            k.last.push(l);
            k.eps_ret.push(ve[START]);
            if ok {
                k.greedy_ret.push(ret);
            }
            k.bands.push(&run.returns)?;
            k.smooth.push(&stats::moving_average(&run.returns, 10))?;
            if k.seed0.is_none() {
                k.seed0 = Some(run);
            }
            Ok(())
        },
    )?;

    let (soft_path, soft_path_ret, _) = policy_path(&r.soft_policy);
    let (opt_path, opt_path_ret, _) = policy_path(&r.opt_policy);
    let mut algo_json = serde_json::Map::new();
    let mut md_rows = Vec::new();
    let mut bands = Vec::new();
    let mut seed0 = Vec::new();
    let mut smooth_bands = Vec::new();
    for (ai, (&algo, k)) in algos.iter().zip(kept).enumerate() {
        let Kept {
            last,
            eps_ret,
            rows,
            greedy_ret,
            bands: b,
            smooth,
            seed0: s0,
        } = k;
        smooth_bands.push(smooth.finish()?);
        let s0 = s0.ok_or_else(|| Error::InvalidConfig {
            field: "seeds",
            reason: "at least one seed is needed".into(),
        })?;
        bands.push(b.finish()?);
        let (p0, ret0, ok0) = greedy_path(&s0.q, START, cliff_walking::transition, 100);
        let last_s = SeedStat::of(&last);
        algo_json.insert(
            algo.name().into(),
            json!({
                "seed0": {
                    "greedy_path": p0,
                    "greedy_return": ret0,
                    "greedy_reaches_goal": ok0,
                    "greedy_top_row": top_row(&p0),
                    "mean_return_last_100": stats::mean(&s0.returns[s0.returns.len().saturating_sub(100)..]),
                },
                "over_seeds": {
                    "mean_return_last_100": last_s.json(),
                    "epsilon_greedy_return_exact": ci_json(&eps_ret),
                    "epsilon_greedy_return_exact_median": stats::median(&eps_ret),
                    "epsilon_greedy_return_exact_iqm": stats::iqm(&eps_ret),
                    "greedy_return_when_reaching_goal": ci_json(&greedy_ret),
                    "greedy_path_top_row_counts": {
                        "row0": rows[0], "row1": rows[1], "row2": rows[2], "row3": rows[3],
                        "no_goal": rows[ROWS],
                    },
                },
            }),
        );
        md_rows.push(vec![
            format!("{}", if ai == 0 { "SARSA" } else { "Q-learning" }),
            format!(
                "{:.1}",
                stats::mean(&s0.returns[s0.returns.len() - 100.min(s0.returns.len())..])
            ),
            last_s.md(1),
            format!(
                "{:.1} / {:.1}",
                stats::median(&eps_ret),
                stats::iqm(&eps_ret)
            ),
            format!("{} / {} / {} / {}", rows[0], rows[1], rows[2], rows[ROWS]),
            format!("{} (row {})", ret0, top_row(&p0)),
        ]);
        seed0.push(s0);
    }

    let mut curves = Table::new(
        "curves",
        &[
            "episode",
            "sarsa_seed0",
            "sarsa_mean",
            "sarsa_low",
            "sarsa_high",
            "q_learning_seed0",
            "q_learning_mean",
            "q_learning_low",
            "q_learning_high",
        ],
    );
    for e in 0..cfg.episodes {
        let mut row = vec![Cell::from(e), seed0[0].returns[e].into()];
        row.extend(interval_cells(&bands[0][e]));
        row.push(seed0[1].returns[e].into());
        row.extend(interval_cells(&bands[1][e]));
        curves.push(row);
    }
    let mut policies = Table::new("policy", &["policy", "state", "action", "value"]);
    for s in 0..N_STATES {
        policies.push(vec![
            "sarsa_seed0".into(),
            s.into(),
            seed0[0].q.greedy(s).into(),
            seed0[0].q.max(s).into(),
        ]);
    }
    for s in 0..N_STATES {
        policies.push(vec![
            "q_learning_seed0".into(),
            s.into(),
            seed0[1].q.greedy(s).into(),
            seed0[1].q.max(s).into(),
        ]);
    }
    for s in 0..N_STATES {
        policies.push(vec![
            "optimal".into(),
            s.into(),
            r.opt_policy[s].into(),
            r.v_opt[s].into(),
        ]);
    }
    for s in 0..N_STATES {
        policies.push(vec![
            "best_epsilon_soft".into(),
            s.into(),
            r.soft_policy[s].into(),
            r.v_soft[s].into(),
        ]);
    }

    report.scalar("config", cfg);
    report.scalar(
        "chapter_claim",
        "learns a safe path along the top, avoiding the cliff",
    );
    report.scalar("algorithms", algo_json);
    report.scalar(
        "exact",
        json!({
            "optimal_return_from_start": r.v_opt[START],
            "optimal_path": opt_path,
            "optimal_path_return": opt_path_ret,
            "optimal_policy_epsilon_greedy_return": r.v_opt_soft[START],
            "best_epsilon_soft_return": r.v_soft[START],
            "best_epsilon_soft_path": soft_path,
            "best_epsilon_soft_path_top_row": top_row(&soft_path),
            "best_epsilon_soft_greedy_path_return": soft_path_ret,
        }),
    );
    report.table(curves);
    report.table(per_seed);
    report.table(policies);
    report.text(
        "results.md",
        markdown_table(
            &[
                "learner",
                "online return, last 100 episodes, seed 0",
                "same over seeds [95% CI]",
                "exact ε-greedy return of the learned greedy policy, median / IQM over seeds",
                "greedy path along row 0 / 1 / 2 / never reaches goal (seeds)",
                "greedy return, seed 0 (row)",
            ],
            &md_rows,
        ),
    );
    report.text(
        "exact.md",
        markdown_table(
            &[
                "policy",
                "greedy path along row",
                "return of the greedy path",
                "exact expected return with ε = 0.1 exploration",
            ],
            &[
                vec![
                    "optimal (value iteration)".into(),
                    top_row(&opt_path).to_string(),
                    format!("{opt_path_ret}"),
                    format!("{:.3}", r.v_opt_soft[START]),
                ],
                vec![
                    "best ε-soft policy (value iteration on the ε-soft MDP)".into(),
                    top_row(&soft_path).to_string(),
                    format!("{soft_path_ret}"),
                    format!("{:.3}", r.v_soft[START]),
                ],
            ],
        ),
    );

    let x = |t: usize| t as f64;
    let mut sarsa = bands_series("SARSA", &smooth_bands[0], x);
    let mut ql = bands_series("Q-learning", &smooth_bands[1], x);
    // The first episodes of a zero table cost thousands; clip to the classic figure's range.
    for s in [&mut sarsa, &mut ql] {
        for p in &mut s.points {
            p.1 = p.1.max(FIGURE_CLIP);
        }
        if let Some(b) = &mut s.band {
            for p in b {
                p.1 = p.1.max(FIGURE_CLIP);
                p.2 = p.2.max(FIGURE_CLIP);
            }
        }
    }
    report.figure(
        "online_return",
        "Online return per episode (10-episode moving average), mean over seeds with 95% bands, clipped at -120.",
        plot::line_chart(
            &format!("CliffWalking-v1, ε = 0.1, α = 0.5, {} seeds", cfg.seeds),
            "episode",
            "sum of rewards during episode",
            &[
                sarsa,
                ql,
                super::common::line_series("best ε-soft policy (exact)", &vec![r.v_soft[START]; cfg.episodes], x),
                // The page compares the learners with the optimal (edge) path walked under the
                // same exploration: draw that exact return too.
                super::common::line_series(
                    "optimal policy under ε = 0.1 exploration (exact)",
                    &vec![r.v_opt_soft[START]; cfg.episodes],
                    x,
                ),
            ],
            false,
        )?,
    );
    report.figure(
        "sarsa_policy_seed0",
        "SARSA on seed 0: greedy action and max Q in every cell (the chapter's figure).",
        policy_grid(&seed0[0].q, "SARSA, seed 0: greedy policy and V = max Q")?,
    );
    report.figure(
        "q_learning_policy_seed0",
        "Q-learning on seed 0: greedy action and max Q in every cell.",
        policy_grid(
            &seed0[1].q,
            "Q-learning, seed 0: greedy policy and V = max Q",
        )?,
    );
    let pol0: Vec<usize> = seed0[0].q.greedy_policy();
    let vals0: Vec<f64> = (0..N_STATES).map(|s| seed0[0].q.max(s)).collect();
    report.figure(
        "sarsa_path_seed0",
        "SARSA's greedy path on seed 0.",
        path_grid(&pol0, &vals0, "SARSA, seed 0: greedy path")?,
    );
    let pol1: Vec<usize> = seed0[1].q.greedy_policy();
    let vals1: Vec<f64> = (0..N_STATES).map(|s| seed0[1].q.max(s)).collect();
    report.figure(
        "q_learning_path_seed0",
        "Q-learning's greedy path on seed 0.",
        path_grid(&pol1, &vals1, "Q-learning, seed 0: greedy path")?,
    );
    report.figure(
        "optimal_path",
        "The optimal path (value iteration) with V*.",
        path_grid(&r.opt_policy, &r.v_opt, "Optimal policy: path and V*")?,
    );
    report.figure(
        "best_epsilon_soft_path",
        "The best ε-soft policy's greedy path, with its exact values under ε = 0.1 exploration.",
        path_grid(
            &r.soft_policy,
            &r.v_soft,
            "Best ε-soft policy (ε = 0.1): path and exact values",
        )?,
    );
    Ok(report)
}

/// The values and claims of the 13.6.3 page, from the run's results. The claims are checks
/// only: their sentences are the page's (`book/src/13.6.3.md`, and `sarsa_top_row` quoted on
/// 13.10.1), each `{{#claim 13.6.3 <name>}}…{{/claim}}` naming the check it needs.
pub fn derive(s: &Section) -> Result<Derived> {
    use crate::report::claims::{Check, Claims, Rel};
    use crate::report::values::Value;
    let mut values = s.config_values();
    let env =
        |name: &str, x: f64| Value::number(name, x, "", "CliffWalking-v1 (Gymnasium 1.2.3)", 0);
    values.extend([
        env("env.rows", ROWS as f64),
        env("env.cols", COLS as f64),
        env("env.start", START as f64),
        env("env.goal", GOAL as f64),
        env("env.cliff_cells", (COLS - 2) as f64),
        // Rows count from the top, as the exact table's "greedy path along row" does.
        env("env.top_row", 0.0),
        env("env.step_cost", 1.0),
        env("env.cliff_cost", 100.0),
        Value::number(
            "figure.smoothing",
            10.0,
            "episodes",
            "moving-average window of the figure",
            0,
        ),
        Value::number(
            "figure.clip",
            FIGURE_CLIP,
            "",
            "lower clip of the figure",
            0,
        ),
        Value::number(
            "window.last",
            100.0,
            "episodes",
            "the closing window of each run",
            0,
        ),
    ]);
    let exact_num = |p: &str| s.number(&format!("exact.{p}"));
    let v_opt = exact_num("optimal_return_from_start")?;
    let opt_path_ret = exact_num("optimal_path_return")?;
    let edge = exact_num("optimal_policy_epsilon_greedy_return")?;
    let soft = exact_num("best_epsilon_soft_return")?;
    let soft_row = exact_num("best_epsilon_soft_path_top_row")?;
    let soft_path_ret = exact_num("best_epsilon_soft_greedy_path_return")?;
    // The return of the path up one cell, along the edge and down into the goal: COLS + 1
    // steps at one cost each, from the grid's geometry rather than the run.
    let gamma = s.number("config.gamma")?;
    let edge_path_ret = -(0..=COLS).map(|t| gamma.powi(t as i32)).sum::<f64>();
    values.extend([
        exact("exact.optimal_return", v_opt, "return", 0),
        exact("exact.edge_epsilon_return", edge, "return", 1),
        exact("exact.soft_return", soft, "return", 1),
        exact("exact.soft_row", soft_row, "row", 0),
        exact("exact.soft_steps", -soft_path_ret, "steps", 0),
    ]);
    let per_seed = s.table("per_seed")?;
    let pick = |algo: &str| per_seed.filter("algo", algo);
    let (sarsa, ql) = (pick("sarsa")?, pick("q_learning")?);
    let n = sarsa.rows.len();
    let last = |t: &crate::results::CsvTable| t.f64s("mean_return_last_100");
    let (sarsa_last, ql_last) = (last(&sarsa)?, last(&ql)?);
    let reaches = |t: &crate::results::CsvTable| t.bools("greedy_reaches_goal");
    let rows = |t: &crate::results::CsvTable| t.f64s("greedy_top_row");
    let (s_reach, s_rows, s_ret) = (
        reaches(&sarsa)?,
        rows(&sarsa)?,
        sarsa.f64s("greedy_return")?,
    );
    let s_is_top: Vec<bool> = (0..n).map(|i| s_reach[i] && s_rows[i] == 0.0).collect();
    let s_top: Vec<f64> = (0..n).filter(|&i| s_is_top[i]).map(|i| -s_ret[i]).collect();
    let s_eps = sarsa.f64s("epsilon_greedy_return_exact")?;
    // The top row's corridor, as SARSA's policies along it earn under exploration.
    let top_row_worst = (0..n)
        .filter(|&i| s_is_top[i])
        .map(|i| s_eps[i])
        .fold(f64::INFINITY, f64::min);
    let (q_reach, q_rows, q_ret) = (reaches(&ql)?, rows(&ql)?, ql.f64s("greedy_return")?);
    let q_edge = (0..ql.rows.len())
        .filter(|&i| q_reach[i] && q_rows[i] == 2.0 && q_ret[i] == opt_path_ret)
        .count();
    let s_no_goal = s_reach.iter().filter(|r| !**r).count();
    values.extend([
        seed_mean("sarsa.online_last100", &sarsa_last, "return", 1),
        seed_mean("q_learning.online_last100", &ql_last, "return", 1),
        seed_count("sarsa.top_row_seeds", s_top.len(), n, "seeds"),
        seed_count("sarsa.no_goal_seeds", s_no_goal, n, "seeds"),
        Value::number(
            "sarsa.top_row_median_steps",
            crate::stats::median(&s_top),
            "steps",
            "median over the seeds whose greedy path runs along row 0",
            0,
        ),
        seed_count("q_learning.edge_seeds", q_edge, ql.rows.len(), "seeds"),
        Value::number(
            "sarsa.top_row_worst_epsilon_return",
            top_row_worst,
            "return",
            "exact expected return under ε-exploration, lowest over the seeds whose SARSA greedy path runs along row 0",
            1,
        ),
        Value::number(
            "sarsa.gap_to_soft",
            crate::stats::mean(&sarsa_last) - soft,
            "return",
            "mean over seeds minus the exact best ε-soft return",
            1,
        ),
        Value::number(
            "q_learning.gap_to_edge",
            crate::stats::mean(&ql_last) - edge,
            "return",
            "mean over seeds minus the exact ε-greedy return of the edge path",
            1,
        ),
    ]);
    values.push(super::common::detectable_difference(
        "sarsa_vs_q_learning.last100",
        &sarsa_last,
        &ql_last,
        true,
        "return",
        1,
    ));
    values.extend(super::common::power_settings());
    let mut c = Claims::new(&values);
    let all_of = |k: usize, n: usize| Check::Count {
        k: k as u64,
        n: n as u64,
        at_least: n as u64,
        at_most: n as u64,
    };
    c.check(
        "optimum",
        Check::Exact {
            value: v_opt,
            reference: edge_path_ret,
            tol: 1e-9,
        },
    );
    // "the edge is the worst corridor … every SARSA policy along the top row earns at least …":
    // the best ε-soft policy and each top-row SARSA policy, every one above the edge.
    let corridors: Vec<f64> = std::iter::once(soft)
        .chain((0..n).filter(|&i| s_is_top[i]).map(|i| s_eps[i]))
        .collect();
    c.check(
        "soft_beats_edge",
        all_of(
            corridors.iter().filter(|&&x| x > edge).count(),
            corridors.len(),
        ),
    );
    c.check(
        "sarsa_top_row",
        Check::Count {
            k: s_top.len() as u64,
            n: n as u64,
            at_least: n as u64 / 2 + 1,
            at_most: n as u64,
        },
    );
    c.check(
        "sarsa_longer_than_soft",
        Check::Compare {
            left: -soft_path_ret,
            rel: Rel::Less,
            right: s_top.iter().copied().fold(f64::INFINITY, f64::min),
        },
    );
    // "In the other seeds … never reaches the goal, while … finite in every seed": each seed
    // is a top-row seed or one whose greedy path misses the goal, and its ε-greedy return is
    // finite.
    let others_as_said = (0..n)
        .filter(|&i| (s_is_top[i] || !s_reach[i]) && s_eps[i].is_finite())
        .count();
    c.check("sarsa_no_goal", all_of(others_as_said, n));
    c.check("q_learning_edge", all_of(q_edge, ql.rows.len()));
    c.check(
        "q_learning_earns_less",
        Check::Greater {
            a: sarsa_last.clone(),
            b: ql_last.clone(),
            shift: 0.0,
            paired: true,
        },
    );
    c.check(
        "q_learning_below_edge",
        Check::Below {
            a: ql_last.clone(),
            reference: edge,
        },
    );
    c.check(
        "sarsa_below_soft",
        Check::Below {
            a: sarsa_last.clone(),
            reference: soft,
        },
    );
    let claims = c.finish()?;
    Ok(Derived {
        values,
        claims,
        figures: Vec::new(),
    })
}
