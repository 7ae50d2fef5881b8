//! 13.6.3: SARSA on `CliffWalking-v1` (the chapter's loop), Q-learning beside it, and the exact
//! references: the optimal return from the start, and the best policy among ε-soft policies,
//! which is the fixed point that SARSA with a constant ε approaches.
//!
//! The best ε-soft policy is found by value iteration on the "ε-soft" MDP in which choosing
//! action a executes a with probability 1 − ε and a uniformly random action otherwise: a policy
//! of that MDP is the ε-greedy version of a deterministic policy of the original, with the same
//! returns, so its optimum is the optimum among ε-greedy policies.

use super::Scale;
use super::common::{bands_series, exact, interval_cells, line_series, seed_count, seed_mean};
use crate::env::CliffWalking;
use crate::env::cliff_walking::{self, COLS, GOAL, N_STATES, ROWS, START};
use crate::mdp::{TabularMdp, Transition, dp, exact};
use crate::pages::methods::{self, MethodRow};
use crate::pages::threshold;
use crate::report::plot::{self, GridCell};
use crate::report::values::Value;
use crate::report::{Cell, Report, Table};
use crate::results::Derived;
use crate::section::fold::{ByVariant, Kept};
use crate::section::{Data, Experiment, Reduction, Seeded, header};
use crate::tabular::QTable;
use crate::tabular::control::{
    TdSettings, epsilon_soft_probs, greedy_path, q_learning_episode, sarsa_episode,
};
use crate::{Error, Result, rng, stats};
use plotters::style::RGBColor;
use serde::{Deserialize, Serialize};

/// The chapter's settings for 13.6.3, plus the multi-seed setting: the summary's `config`.
pub type Config = TdSettings;

/// This section's rows of the 13.10.1 method table.
pub const METHODS: &[MethodRow] = &[
    row(
        ("SARSA", "on-policy"),
        ("sarsa.online_last100", "sarsa_mean"),
        ("exact.soft_return", "best ε-soft policy"),
    ),
    row(
        ("Q-learning", "off-policy"),
        ("q_learning.online_last100", "q_learning_mean"),
        (
            "exact.edge_epsilon_return",
            "optimal path played ε-greedily",
        ),
    ),
];

/// A learner's row of the method table (its name and kind of data; its value and mean-curve
/// column; its exact reference and label): the online return over the last 100 episodes, and
/// the episodes its mean curve takes to reach −50.
#[rustfmt::skip]
const fn row(
    (method, data): (&'static str, &'static str),
    (value, y): (&'static str, &'static str),
    (name, label): (&'static str, &'static str),
) -> MethodRow {
    let curve = threshold::Spec::mean_curve("curves", y, "online return",
        threshold::Reach::AtLeast(-50.0));
    MethodRow::new(method, ["model-free", "none", data],
        "online return, last 100 episodes", value, curve)
        .against(methods::Reference::value(name, label))
}

/// The chapter's loop, 100 runs for the averages.
pub const CONFIG: Config = TdSettings {
    episodes: 500,
    alpha: 0.5,
    gamma: 1.0,
    epsilon: 0.1,
    seeds: 100,
};

/// The reduced scale for tests.
pub const SMOKE: Config = TdSettings {
    episodes: 100,
    seeds: 4,
    ..CONFIG
};

/// The two learners, written in the `algo` column by their snake-case names.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Algo {
    /// On-policy: target r + γ Q(s′, a′) with a′ the next ε-greedy action (the chapter's).
    Sarsa,
    /// Off-policy: target r + γ max Q(s′, ·).
    QLearning,
}

/// One training run.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct CliffRun {
    /// The learned table.
    pub q: QTable,
    /// Online (exploring) return of every episode.
    pub returns: Vec<f64>,
}

/// Trains `algo` with the chapter's settings on seed `seed`.
pub fn train(cfg: &Config, algo: Algo, seed: u64) -> Result<CliffRun> {
    let p = cfg.params(false, 10_000_000)?;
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

/// One run's numbers: a row of `per_seed.csv`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Record {
    /// Mean online return over the last 100 episodes.
    pub mean_return_last_100: f64,
    /// Whether the greedy path from the start reaches the goal (within 100 steps).
    pub greedy_reaches_goal: bool,
    /// The greedy path's return.
    pub greedy_return: f64,
    /// The highest row the greedy path passes through (0 = top).
    pub greedy_top_row: usize,
    /// The exact expected return from the start of the learned greedy policy played ε-greedily.
    pub epsilon_greedy_return_exact: f64,
}

impl Record {
    fn of(run: &CliffRun, cfg: &Config, mdp: &TabularMdp) -> Result<Record> {
        let n = run.returns.len();
        let (path, greedy_return, greedy_reaches_goal) =
            greedy_path(&run.q, START, cliff_walking::transition, 100);
        let probs = epsilon_soft_probs(&run.q.greedy_policy(), 4, cfg.epsilon);
        Ok(Record {
            mean_return_last_100: stats::mean(&run.returns[n.saturating_sub(100)..]),
            greedy_reaches_goal,
            greedy_return,
            greedy_top_row: top_row(&path),
            epsilon_greedy_return_exact: exact::evaluate_stochastic(mdp, &probs, cfg.gamma)?[START],
        })
    }
}

/// The exact references from the start: the summary's `exact`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
pub struct Exact {
    /// The return of the best ε-soft policy's greedy path (no exploration).
    pub best_epsilon_soft_greedy_path_return: f64,
    /// The best ε-soft policy's greedy path.
    pub best_epsilon_soft_path: Vec<usize>,
    /// The highest row that path passes through.
    pub best_epsilon_soft_path_top_row: usize,
    /// The best ε-soft policy's exact return, played ε-greedily.
    pub best_epsilon_soft_return: f64,
    /// The optimal policy's greedy path.
    pub optimal_path: Vec<usize>,
    /// That path's return.
    pub optimal_path_return: f64,
    /// The optimal policy's exact return, played ε-greedily.
    pub optimal_policy_epsilon_greedy_return: f64,
    /// V*(start).
    pub optimal_return_from_start: f64,
}

/// 13.6.3 as an experiment of the section contract.
pub struct Cliff;

impl Experiment for Cliff {
    // Curves: the whole run; the reduction folds every seed's returns and keeps seed 0's run.
    header! {
        "13.6.3": "SARSA and Q-learning on CliffWalking-v1, against the exact and the best \
                   ε-soft optimum";
        Config, Variant = Algo, Record, Curves = CliffRun, Exact, Reduction = Curves
    }
    const VARIANT_COLUMN: &'static str = "algo";
    const VARIANTS: &'static [Algo] = &[Algo::Sarsa, Algo::QLearning];

    fn config(scale: Scale) -> Config {
        scale.pick(CONFIG, SMOKE)
    }
    fn run_seed(cfg: &Config, algo: Algo, seed: u64) -> Result<(Record, CliffRun)> {
        let run = train(cfg, algo, seed)?;
        Ok((Record::of(&run, cfg, &CliffWalking::to_mdp()?)?, run))
    }
    fn exact(cfg: &Config) -> Result<Exact> {
        let r = reference(cfg)?;
        let (soft_path, soft_ret, _) = policy_path(&r.soft_policy);
        let (opt_path, opt_ret, _) = policy_path(&r.opt_policy);
        Ok(Exact {
            best_epsilon_soft_greedy_path_return: soft_ret,
            best_epsilon_soft_path_top_row: top_row(&soft_path),
            best_epsilon_soft_path: soft_path,
            best_epsilon_soft_return: r.v_soft[START],
            optimal_path: opt_path,
            optimal_path_return: opt_ret,
            optimal_policy_epsilon_greedy_return: r.v_opt_soft[START],
            optimal_return_from_start: r.v_opt[START],
        })
    }
    fn derive(d: &Data<'_, Self>) -> Result<Derived> {
        let values = values(d);
        let claims = claims(d, &values)?;
        Ok(Derived {
            values,
            claims,
            figures: Vec::new(),
        })
    }
}

/// The fold of 13.6.3's runs into its curves, seed 0's policies and the figures: each
/// learner's online returns folded into the curve's bands (raw for `curves.csv`, after a
/// 10-episode moving average for the figure), and its first run, seed 0's, whose policy and
/// curve are drawn.
#[derive(Default)]
pub struct Curves(ByVariant<Algo, CliffRun, [stats::CurveBands; 2]>);

impl Reduction<Cliff> for Curves {
    fn add(&mut self, run: &Seeded<Cliff>, r: CliffRun) -> Result<()> {
        let start = || Ok([stats::CurveBands::new()?, stats::CurveBands::new()?]);
        self.0.add(run.variant, r, start, |[bands, smooth], r| {
            bands.push(&r.returns)?;
            smooth.push(&stats::moving_average(&r.returns, 10))
        })
    }

    fn finish(self, cfg: &Config, report: &mut Report) -> Result<()> {
        let mut seed0 = Vec::new();
        let (mut bands, mut smooth) = (Vec::new(), Vec::new());
        for Kept { first, fold, .. } in self.0.finish() {
            let [b, s] = fold;
            seed0.push(first);
            bands.push(b.finish()?);
            smooth.push(s.finish()?);
        }
        let [sarsa, ql] = &seed0[..] else {
            return Err(Error::format("13.6.3", "a learner has no runs"));
        };
        let mut columns = vec!["episode".to_string()];
        for a in ["sarsa", "q_learning"] {
            columns.extend(["seed0", "mean", "low", "high"].map(|c| format!("{a}_{c}")));
        }
        let mut curves = Table::new(
            "curves",
            &columns.iter().map(String::as_str).collect::<Vec<_>>(),
        );
        for e in 0..cfg.episodes {
            let mut row = vec![Cell::from(e), sarsa.returns[e].into()];
            row.extend(interval_cells(&bands[0][e]));
            row.push(ql.returns[e].into());
            row.extend(interval_cells(&bands[1][e]));
            curves.push(row);
        }
        report.table(curves);
        let r = reference(cfg)?;
        let max = |q: &QTable| (0..N_STATES).map(|s| q.max(s)).collect::<Vec<f64>>();
        let policies = [
            ("sarsa_seed0", sarsa.q.greedy_policy(), max(&sarsa.q)),
            ("q_learning_seed0", ql.q.greedy_policy(), max(&ql.q)),
            ("optimal", r.opt_policy.clone(), r.v_opt.clone()),
            ("best_epsilon_soft", r.soft_policy.clone(), r.v_soft.clone()),
        ];
        let mut policy = Table::new("policy", &["policy", "state", "action", "value"]);
        for (name, actions, values) in &policies {
            for s in 0..N_STATES {
                policy.push(vec![
                    (*name).into(),
                    s.into(),
                    actions[s].into(),
                    values[s].into(),
                ]);
            }
        }
        report.table(policy);
        online_return_figure(cfg, &r, &smooth, report)?;
        let titles = [("sarsa", "SARSA"), ("q_learning", "Q-learning")];
        for ((name, label), run) in titles.iter().zip(&seed0) {
            let caption = if *name == "sarsa" {
                "SARSA on seed 0: greedy action and max Q in every cell (the chapter's figure)."
            } else {
                "Q-learning on seed 0: greedy action and max Q in every cell."
            };
            let title = format!("{label}, seed 0: greedy policy and V = max Q");
            report.figure(
                &format!("{name}_policy_seed0"),
                caption,
                policy_grid(&run.q, &title)?,
            );
        }
        let paths = [
            (
                "sarsa_path_seed0",
                "SARSA's greedy path on seed 0.",
                "SARSA, seed 0: greedy path",
            ),
            (
                "q_learning_path_seed0",
                "Q-learning's greedy path on seed 0.",
                "Q-learning, seed 0: greedy path",
            ),
            (
                "optimal_path",
                "The optimal path (value iteration) with V*.",
                "Optimal policy: path and V*",
            ),
            (
                "best_epsilon_soft_path",
                "The best ε-soft policy's greedy path, with its exact values under ε = 0.1 exploration.",
                "Best ε-soft policy (ε = 0.1): path and exact values",
            ),
        ];
        for ((name, caption, title), (_, actions, values)) in paths.iter().zip(&policies) {
            report.figure(name, caption, path_grid(actions, values, title)?);
        }
        Ok(())
    }
}

/// The online returns of both learners (smoothed, clipped at [`FIGURE_CLIP`]) with the two
/// exact references.
fn online_return_figure(
    cfg: &Config,
    r: &Reference,
    smooth: &[Vec<stats::Interval>],
    report: &mut Report,
) -> Result<()> {
    let x = |t: usize| t as f64;
    let mut series = vec![
        bands_series("SARSA", &smooth[0], x),
        bands_series("Q-learning", &smooth[1], x),
    ];
    // The first episodes of a zero table cost thousands; clip to the classic figure's range.
    for s in &mut series {
        for p in &mut s.points {
            p.1 = p.1.max(FIGURE_CLIP);
        }
        for p in s.band.iter_mut().flatten() {
            p.1 = p.1.max(FIGURE_CLIP);
            p.2 = p.2.max(FIGURE_CLIP);
        }
    }
    let flat = |y: f64| vec![y; cfg.episodes];
    series.push(line_series(
        "best ε-soft policy (exact)",
        &flat(r.v_soft[START]),
        x,
    ));
    // The page compares the learners with the optimal (edge) path walked under the same
    // exploration: draw that exact return too.
    series.push(line_series(
        "optimal policy under ε = 0.1 exploration (exact)",
        &flat(r.v_opt_soft[START]),
        x,
    ));
    report.figure(
        "online_return",
        "Online return per episode (10-episode moving average), mean over seeds with 95% bands, clipped at -120.",
        plot::line_chart(
            &format!("CliffWalking-v1, ε = 0.1, α = 0.5, {} seeds", cfg.seeds),
            "episode",
            "sum of rewards during episode",
            &series,
            false,
        )?,
    );
    Ok(())
}

/// The page's constants: the grid, the figure and the closing window.
fn constants() -> Vec<Value> {
    let env = |(name, x): (&str, usize)| {
        Value::number(name, x as f64, "", "CliffWalking-v1 (Gymnasium 1.2.3)", 0)
    };
    // Rows count from the top, as the exact table's "greedy path along row" does.
    let grid = [
        ("env.rows", ROWS),
        ("env.cols", COLS),
        ("env.start", START),
        ("env.goal", GOAL),
        ("env.cliff_cells", COLS - 2),
        ("env.top_row", 0),
        ("env.step_cost", 1),
        ("env.cliff_cost", 100),
    ];
    let mut values: Vec<Value> = grid.into_iter().map(env).collect();
    values.extend(
        [
            (
                "figure.smoothing",
                10.0,
                "episodes",
                "moving-average window of the figure",
            ),
            ("figure.clip", FIGURE_CLIP, "", "lower clip of the figure"),
            (
                "window.last",
                100.0,
                "episodes",
                "the closing window of each run",
            ),
        ]
        .map(|(name, x, unit, method)| Value::number(name, x, unit, method, 0)),
    );
    values
}

/// Whether a SARSA run's greedy path reaches the goal along the top row.
fn on_top_row(r: &Record) -> bool {
    r.greedy_reaches_goal && r.greedy_top_row == 0
}

/// Whether a Q-learning run's greedy path is the optimal one along the edge.
fn on_edge(r: &Record, e: &Exact) -> bool {
    r.greedy_reaches_goal && r.greedy_top_row == 2 && r.greedy_return == e.optimal_path_return
}

/// SARSA's top-row paths, and their exact returns under exploration.
fn top_row_seeds(d: &Data<'_, Cliff>) -> (Vec<f64>, Vec<f64>) {
    d.of(Algo::Sarsa)
        .filter(|r| on_top_row(r))
        .map(|r| (-r.greedy_return, r.epsilon_greedy_return_exact))
        .unzip()
}

/// The page's values, from typed data.
fn values(d: &Data<'_, Cliff>) -> Vec<Value> {
    use Algo::{QLearning, Sarsa};
    let mut values = d.section.config_values();
    values.extend(constants());
    let x = &d.exact;
    let exacts = |list: [(&str, f64, &str, u8); 3]| list.map(|(n, v, u, k)| exact(n, v, u, k));
    let (soft_ret, soft_row) = (
        x.best_epsilon_soft_greedy_path_return,
        x.best_epsilon_soft_path_top_row as f64,
    );
    values.extend(exacts([
        (
            "exact.optimal_return",
            x.optimal_return_from_start,
            "return",
            0,
        ),
        (
            "exact.edge_epsilon_return",
            x.optimal_policy_epsilon_greedy_return,
            "return",
            1,
        ),
        ("exact.soft_return", x.best_epsilon_soft_return, "return", 1),
    ]));
    values.extend([
        exact("exact.soft_row", soft_row, "row", 0),
        exact("exact.soft_steps", -soft_ret, "steps", 0),
    ]);
    let last = |a| d.column(a, |r| r.mean_return_last_100);
    let (sarsa_last, ql_last) = (last(Sarsa), last(QLearning));
    let (steps, eps) = top_row_seeds(d);
    let ql_n = ql_last.len();
    let (edge, _) = d.count(QLearning, |r| on_edge(r, x));
    values.extend([
        seed_mean("sarsa.online_last100", &sarsa_last, "return", 1),
        seed_mean("q_learning.online_last100", &ql_last, "return", 1),
        Value::number(
            "sarsa.top_row_median_steps",
            stats::median(&steps),
            "steps",
            "median over the seeds whose greedy path runs along row 0",
            0,
        ),
        seed_count("q_learning.edge_seeds", edge, ql_n, "seeds"),
        Value::number(
            "sarsa.top_row_worst_epsilon_return",
            eps.iter().copied().fold(f64::INFINITY, f64::min),
            "return",
            "exact expected return under ε-exploration, lowest over the seeds whose SARSA greedy path runs along row 0",
            1,
        ),
        Value::number(
            "sarsa.gap_to_soft",
            stats::mean(&sarsa_last) - x.best_epsilon_soft_return,
            "return",
            "mean over seeds minus the exact best ε-soft return",
            1,
        ),
        Value::number(
            "q_learning.gap_to_edge",
            stats::mean(&ql_last) - x.optimal_policy_epsilon_greedy_return,
            "return",
            "mean over seeds minus the exact ε-greedy return of the edge path",
            1,
        ),
        super::common::detectable_difference(
            "sarsa_vs_q_learning.last100",
            &sarsa_last,
            &ql_last,
            true,
            "return",
            1,
        ),
    ]);
    values.extend(super::common::power_settings());
    values.extend(table_values(d, Sarsa, "sarsa"));
    values.extend(table_values(d, QLearning, "q_learning"));
    values.extend(exacts([
        (
            "exact.optimal_path_row",
            top_row(&x.optimal_path) as f64,
            "row",
            0,
        ),
        (
            "exact.optimal_path_return",
            x.optimal_path_return,
            "return",
            0,
        ),
        ("exact.soft_path_return", soft_ret, "return", 0),
    ]));
    values
}

/// One learner's row of the page's results table: seed 0's run, the exact ε-greedy returns'
/// median and IQM over seeds, and how many seeds' greedy paths run along each row.
fn table_values(d: &Data<'_, Cliff>, algo: Algo, name: &str) -> Vec<Value> {
    let eps = d.column(algo, |r| r.epsilon_greedy_return_exact);
    let first = d.of(algo).next();
    let seed0 = |field: &str, f: fn(&Record) -> f64, unit: &str, digits: u8| {
        Value::number(
            &format!("{name}.seed0_{field}"),
            first.map_or(f64::NAN, f),
            unit,
            "seed 0",
            digits,
        )
    };
    let along = |row: usize| d.count(algo, |r| r.greedy_reaches_goal && r.greedy_top_row == row);
    let count = |what: &str, (k, n): (usize, usize)| {
        seed_count(&format!("{name}.{what}_seeds"), k, n, "seeds")
    };
    vec![
        seed0("last100", |r| r.mean_return_last_100, "return", 1),
        seed0("greedy_return", |r| r.greedy_return, "return", 0),
        seed0("top_row", |r| r.greedy_top_row as f64, "row", 0),
        Value::number(
            &format!("{name}.epsilon_return_median"),
            stats::median(&eps),
            "return",
            "exact ε-greedy return of the learned greedy policy, median over seeds",
            1,
        ),
        Value::number(
            &format!("{name}.epsilon_return_iqm"),
            stats::iqm(&eps),
            "return",
            "exact ε-greedy return of the learned greedy policy, interquartile mean over seeds",
            1,
        ),
        count("top_row", along(0)),
        count("row1", along(1)),
        count("row2", along(2)),
        count("no_goal", d.count(algo, |r| !r.greedy_reaches_goal)),
    ]
}

/// The page's claims: checks only, their sentences are the page's (`book/src/13.6.3.md`, and
/// `sarsa_top_row` quoted on 13.10.1), each `{{#claim 13.6.3 <name>}}…{{/claim}}` naming the
/// check it needs.
fn claims(d: &Data<'_, Cliff>, values: &[Value]) -> Result<Vec<crate::report::claims::Claim>> {
    use crate::report::claims::{Check, Claims, Rel};
    use Algo::{QLearning, Sarsa};
    let x = &d.exact;
    let (soft, edge) = (
        x.best_epsilon_soft_return,
        x.optimal_policy_epsilon_greedy_return,
    );
    let last = |a| d.column(a, |r| r.mean_return_last_100);
    let (sarsa_last, ql_last) = (last(Sarsa), last(QLearning));
    let (steps, eps) = top_row_seeds(d);
    let all = |(k, n): (usize, usize)| Check::all(k, n);
    let mut c = Claims::new(values);
    // The return of the path up one cell, along the edge and down into the goal: COLS + 1
    // steps at one cost each, from the grid's geometry rather than the run.
    let gamma = d.config.gamma;
    c.check(
        "optimum",
        Check::Exact {
            value: x.optimal_return_from_start,
            reference: -(0..=COLS).map(|t| gamma.powi(t as i32)).sum::<f64>(),
            tol: 1e-9,
        },
    );
    // "the edge is the worst corridor … every SARSA policy along the top row earns at least …":
    // the best ε-soft policy and each top-row SARSA policy, every one above the edge.
    let corridors: Vec<f64> = std::iter::once(soft).chain(eps).collect();
    c.check(
        "soft_beats_edge",
        Check::all(
            corridors.iter().filter(|&&v| v > edge).count(),
            corridors.len(),
        ),
    );
    c.check("sarsa_top_row", Check::most(steps.len(), sarsa_last.len()));
    c.check(
        "sarsa_longer_than_soft",
        Check::compare(
            -x.best_epsilon_soft_greedy_path_return,
            Rel::Less,
            steps.iter().copied().fold(f64::INFINITY, f64::min),
        ),
    );
    // "In the other seeds … never reaches the goal, while … finite in every seed": each seed
    // is a top-row seed or one whose greedy path misses the goal, and its ε-greedy return is
    // finite.
    c.check(
        "sarsa_no_goal",
        all(d.count(Sarsa, |r| {
            (on_top_row(r) || !r.greedy_reaches_goal) && r.epsilon_greedy_return_exact.is_finite()
        })),
    );
    c.check(
        "q_learning_edge",
        all(d.count(QLearning, |r| on_edge(r, x))),
    );
    c.check(
        "q_learning_earns_less",
        Check::greater(&sarsa_last, &ql_last, true),
    );
    c.check("q_learning_below_edge", Check::below(&ql_last, edge));
    c.check("sarsa_below_soft", Check::below(&sarsa_last, soft));
    c.finish()
}
