//! 13.6.4: tabular Q-learning on `Taxi-v3`, checked against Q* from value iteration.
//!
//! `faithful` is the chapter's loop: it reads only `terminated`, so the 200-step time limit that
//! `gym.make` adds never ends an episode (we switch the limit off, which is what ignoring
//! `truncated` amounts to: Gymnasium's `TimeLimit` keeps stepping the inner env after it reports
//! truncation). `corrected` ends an episode on truncation and bootstraps from the cut state.
//! Beyond the chapter: Q* by value iteration on Taxi's transition table, the share of reachable
//! states whose learned greedy action is optimal, and the exact returns of the optimal greedy
//! and ε-greedy policies from the start distribution.

use super::common::{SeedStat, band_series, ci_json, interval_cells, line_series, markdown_table};
use super::{Ctx, Scale};
use crate::env::Env;
use crate::env::taxi::{self, MAX_EPISODE_STEPS, N_ACTIONS, N_STATES, Taxi};
use crate::mdp::{TabularMdp, dp, exact};
use crate::pages::{methods, threshold};
use crate::report::npfmt::int_array;
use crate::report::plot;
use crate::report::{Cell, Report, Table};
use crate::results::{Derived, Section};
use crate::tabular::QTable;
use crate::tabular::control::{TdParams, epsilon_soft_probs, q_learning_episode};
use crate::{Error, Result, rng, seeds, stats};
use serde_json::json;

/// The chapter's settings for 13.6.4, plus the multi-seed and reference settings.
///
/// Serialized as the summary's `config`; settings marked `serde(skip)` are not part of it.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Config {
    /// Training episodes per run (the chapter: 1000).
    pub episodes: usize,
    /// Step size α (0.1).
    pub alpha: f64,
    /// Discount γ (0.99).
    pub gamma: f64,
    /// Constant exploration ε (0.1).
    pub epsilon: f64,
    /// Runs for the multi-seed statistics.
    pub seeds: usize,
    /// Value-iteration stopping threshold for Q*.
    #[serde(skip)]
    pub vi_theta: f64,
    /// Two actions count as equally optimal when their Q* differ by less than this.
    #[serde(skip)]
    pub tie_tolerance: f64,
}

/// This section's rows of the 13.10.1 method table.
pub const METHODS: &[methods::MethodRow] = &[
    methods::MethodRow {
        method: "Q-learning (faithful)",
        kind: ["model-free", "none", "off-policy"],
        metric: "return, last 100 episodes",
        value: "faithful.last100",
        over: methods::Over::Seeds,
        reference: methods::Reference::Value {
            name: "exact.eps_greedy_return",
            label: "optimal policy played ε-greedily",
        },
        threshold: threshold::Spec::MeanCurve {
            file: "curves",
            filter: None,
            y: "faithful_mean",
            what: "return",
            skip: 0,
            level: -50.0,
            above: true,
        },
    },
    methods::MethodRow {
        method: "Q-learning (corrected)",
        kind: ["model-free", "none", "off-policy"],
        metric: "return, last 100 episodes",
        value: "corrected.last100",
        over: methods::Over::Seeds,
        reference: methods::Reference::Value {
            name: "exact.eps_greedy_return",
            label: "optimal policy played ε-greedily",
        },
        threshold: threshold::Spec::MeanCurve {
            file: "curves",
            filter: None,
            y: "corrected_mean",
            what: "return",
            skip: 0,
            level: -50.0,
            above: true,
        },
    },
];

/// The chapter's 13.6.4 loop and our references.
pub const CONFIG: Config = Config {
    episodes: 1000,
    alpha: 0.1,
    gamma: 0.99,
    epsilon: 0.1,
    seeds: 100,
    vi_theta: 1e-13,
    tie_tolerance: 1e-9,
};

/// The reduced scale for tests.
pub const SMOKE: Config = Config {
    episodes: 150,
    seeds: 4,
    ..CONFIG
};

/// What the chapter printed: `Optimal Policy Snippet (first 10 states): [0 4 4 4 2 0 1 1 0 2]`.
pub const CHAPTER_SNIPPET: [usize; 10] = [0, 4, 4, 4, 2, 0, 1, 1, 0, 2];

/// The two loops.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Variant {
    /// The chapter's: truncation ignored, episodes run to the dropoff.
    Faithful,
    /// Episodes cut at 200 steps, bootstrapping from the cut state.
    Corrected,
}

impl Variant {
    /// The name used in files.
    pub fn name(self) -> &'static str {
        match self {
            Variant::Faithful => "faithful",
            Variant::Corrected => "corrected",
        }
    }
}

/// One training run.
#[derive(Debug, Clone)]
pub struct TaxiRun {
    /// The seed it ran with (the per-seed table's `seed`).
    pub seed: u64,
    /// The learned table.
    pub q: QTable,
    /// Undiscounted return of every episode.
    pub returns: Vec<f64>,
    /// Steps of every episode.
    pub steps: Vec<u64>,
}

/// Runs the chapter's Q-learning loop for `cfg.episodes` episodes with seed `seed`.
pub fn train(cfg: &Config, variant: Variant, seed: u64) -> Result<TaxiRun> {
    if cfg.episodes == 0 {
        return Err(Error::InvalidConfig {
            field: "episodes",
            reason: "at least one episode".into(),
        });
    }
    let params = TdParams {
        alpha: cfg.alpha,
        gamma: cfg.gamma,
        epsilon: cfg.epsilon,
        honour_truncation: variant == Variant::Corrected,
        max_steps: 10_000_000,
    };
    params.validate()?;
    let mut env = Taxi::new();
    if variant == Variant::Faithful {
        env.set_max_steps(None);
    }
    let mut env_rng = rng::stream(seed, "env");
    let mut policy_rng = rng::stream(seed, "policy");
    let mut q = QTable::new(N_STATES, N_ACTIONS);
    let mut returns = Vec::with_capacity(cfg.episodes);
    let mut steps = Vec::with_capacity(cfg.episodes);
    for _ in 0..cfg.episodes {
        let st = q_learning_episode(&mut env, &mut q, &params, &mut env_rng, &mut policy_rng)?;
        returns.push(st.ret);
        steps.push(st.steps);
    }
    Ok(TaxiRun {
        seed,
        q,
        returns,
        steps,
    })
}

/// The exact references: Q*, the optimal action sets and the reachable states.
#[derive(Debug, Clone)]
pub struct Reference {
    /// The model.
    pub mdp: TabularMdp,
    /// V* (γ = `cfg.gamma`).
    pub v: Vec<f64>,
    /// Q*(s, a), flattened `s * 6 + a`.
    pub q: Vec<f64>,
    /// Whether action a is optimal in s (within the tie tolerance), flattened like `q`.
    pub optimal: Vec<bool>,
    /// States reachable from a start state under some policy, terminal states excluded.
    pub reachable: Vec<bool>,
    /// Value-iteration sweeps.
    pub sweeps: usize,
}

/// Value iteration on Taxi's table and the derived sets.
pub fn reference(cfg: &Config) -> Result<Reference> {
    let mdp = Taxi::to_mdp()?;
    let mut v = vec![0.0; N_STATES];
    let conv = dp::value_iteration(&mdp, &mut v, cfg.gamma, cfg.vi_theta, 100_000, |_, _| {})?;
    let mut q = vec![0.0; N_STATES * N_ACTIONS];
    let mut optimal = vec![false; N_STATES * N_ACTIONS];
    for s in 0..N_STATES {
        if mdp.is_terminal(s) {
            continue;
        }
        for a in 0..N_ACTIONS {
            q[s * N_ACTIONS + a] = mdp.q_value(s, a, &v, cfg.gamma);
        }
        let best = q[s * N_ACTIONS..(s + 1) * N_ACTIONS]
            .iter()
            .copied()
            .fold(f64::NEG_INFINITY, f64::max);
        for a in 0..N_ACTIONS {
            optimal[s * N_ACTIONS + a] = best - q[s * N_ACTIONS + a] < cfg.tie_tolerance;
        }
    }
    let mut reachable = vec![false; N_STATES];
    let mut stack = Taxi::start_states();
    while let Some(s) = stack.pop() {
        if reachable[s] || mdp.is_terminal(s) {
            continue;
        }
        reachable[s] = true;
        for a in 0..N_ACTIONS {
            for t in mdp.transitions(s, a) {
                if !t.done && !reachable[t.next] {
                    stack.push(t.next);
                }
            }
        }
    }
    Ok(Reference {
        mdp,
        v,
        q,
        optimal,
        reachable,
        sweeps: conv.sweeps,
    })
}

/// The largest Bellman-optimality residual |V*(s) − max_a Q*(s, a)| over non-terminal states,
/// recomputing Q* from V* (a check of the value-iteration result).
pub fn bellman_residual(r: &Reference, gamma: f64) -> f64 {
    (0..N_STATES)
        .filter(|&s| !r.mdp.is_terminal(s))
        .map(|s| (r.v[s] - dp::greedy_action(&r.mdp, s, &r.v, gamma).1).abs())
        .fold(0.0, f64::max)
}

/// The share of reachable states whose greedy action under `q` is optimal.
pub fn agreement(q: &QTable, r: &Reference) -> f64 {
    let states: Vec<usize> = (0..N_STATES).filter(|&s| r.reachable[s]).collect();
    let good = states
        .iter()
        .filter(|&&s| r.optimal[s * N_ACTIONS + q.greedy(s)])
        .count();
    good as f64 / states.len() as f64
}

fn mean_over_starts(v: &[f64]) -> f64 {
    let starts = Taxi::start_states();
    starts.iter().map(|&s| v[s]).sum::<f64>() / starts.len() as f64
}

fn describe(s: usize) -> String {
    let names = ["R", "G", "Y", "B", "taxi"];
    match taxi::decode(s) {
        Ok(d) => format!(
            "taxi ({}, {}), passenger {}, destination {}",
            d.row, d.col, names[d.passenger], names[d.destination]
        ),
        Err(_) => "?".into(),
    }
}

/// Runs 13.6.4.
pub fn run(ctx: &Ctx) -> Result<Report> {
    let mut cfg = match ctx.scale {
        Scale::Full => CONFIG,
        Scale::Smoke => SMOKE,
    };
    cfg.seeds = ctx.seed_count(cfg.seeds)?;
    let mut report = Report::new("13.6.4", "Q-learning on Taxi-v3");
    let r = reference(&cfg)?;
    let residual = bellman_residual(&r, cfg.gamma);

    let variants = [Variant::Faithful, Variant::Corrected];
    let runs: Vec<Vec<TaxiRun>> = seeds::Grid::new("13.6.4", ctx.seed, &variants, cfg.seeds)
        .collect(|&variant, r| train(&cfg, variant, r.seed))?;

    // Exact references from the start distribution.
    let opt_policy: Vec<usize> = (0..N_STATES)
        .map(|s| dp::argmax(&r.q[s * N_ACTIONS..(s + 1) * N_ACTIONS]))
        .collect();
    let v_opt_undiscounted = exact::evaluate_deterministic(&r.mdp, &opt_policy, 1.0)?;
    let eps_probs = epsilon_soft_probs(&opt_policy, N_ACTIONS, cfg.epsilon);
    let v_eps_undiscounted = exact::evaluate_stochastic(&r.mdp, &eps_probs, 1.0)?;
    let optimal_return = mean_over_starts(&r.v);
    let optimal_return_undiscounted = mean_over_starts(&v_opt_undiscounted);
    let eps_greedy_return = mean_over_starts(&v_eps_undiscounted);
    let never_visited_first_ten: Vec<usize> = (0..10).filter(|&s| !r.reachable[s]).collect();

    let mut policy = Table::new("policy", &["variant", "state", "action"]);
    let mut per_seed = Table::new(
        "per_seed",
        &[
            "variant",
            "seed",
            "last_100_mean_return",
            "episodes_over_200_steps",
            "total_steps",
            "agreement_with_optimal",
            "greedy_return_discounted",
            "first_ten",
        ],
    );
    let mut variant_json = serde_json::Map::new();
    let mut md_rows = Vec::new();
    for (vi, &variant) in variants.iter().enumerate() {
        let vr = &runs[vi];
        let seed0 = &vr[0];
        for s in 0..N_STATES {
            policy.push(vec![
                variant.name().into(),
                s.into(),
                seed0.q.greedy(s).into(),
            ]);
        }
        let mut last100 = Vec::new();
        let mut long = Vec::new();
        let mut agree = Vec::new();
        let mut greedy_ret = Vec::new();
        let mut snippet_matches = 0usize;
        let mut stable_prefix = 0usize;
        for run in vr {
            let n = run.returns.len();
            let l = stats::mean(&run.returns[n.saturating_sub(100)..]);
            let over = run
                .steps
                .iter()
                .filter(|&&k| k > u64::from(MAX_EPISODE_STEPS))
                .count();
            let ag = agreement(&run.q, &r);
            let greedy = run.q.greedy_policy();
            // Iterative rather than a 500 × 500 LU per run: a greedy policy that loops needs
            // ~3000 sweeps at γ = 0.99, still far cheaper than 200 dense factorisations.
            let mut vg = vec![0.0; N_STATES];
            dp::evaluate_policy(&r.mdp, &greedy, &mut vg, cfg.gamma, 1e-10, 1_000_000)?;
            let g = mean_over_starts(&vg);
            let first_ten: Vec<usize> = greedy[..10].to_vec();
            if first_ten == CHAPTER_SNIPPET {
                snippet_matches += 1;
            }
            if first_ten[..4] == CHAPTER_SNIPPET[..4] {
                stable_prefix += 1;
            }
            per_seed.push(vec![
                variant.name().into(),
                (run.seed as usize).into(),
                l.into(),
                over.into(),
                (run.steps.iter().sum::<u64>() as usize).into(),
                ag.into(),
                g.into(),
                int_array(&first_ten.iter().map(|&a| a as i64).collect::<Vec<_>>()).into(),
            ]);
            last100.push(l);
            long.push(over as f64);
            agree.push(ag);
            greedy_ret.push(g);
        }
        let first_ten0: Vec<i64> = seed0.q.greedy_policy()[..10]
            .iter()
            .map(|&a| a as i64)
            .collect();
        let untouched0: Vec<usize> = (0..10).filter(|&s| seed0.q.untouched(s)).collect();
        let s0_last = stats::mean(&seed0.returns[seed0.returns.len().saturating_sub(100)..]);
        let s0_long = seed0
            .steps
            .iter()
            .filter(|&&k| k > u64::from(MAX_EPISODE_STEPS))
            .count();
        let (last100_s, long_s, agree_s) = (
            SeedStat::of(&last100),
            SeedStat::of(&long),
            SeedStat::of(&agree),
        );
        variant_json.insert(
            variant.name().into(),
            json!({
                "seed0": {
                    "first_ten": first_ten0,
                    "first_ten_untouched_states": untouched0,
                    "last_100_mean_return": s0_last,
                    "episodes_over_200_steps": s0_long,
                    "longest_episode_steps": seed0.steps.iter().max(),
                    "agreement_with_optimal": agreement(&seed0.q, &r),
                },
                "over_seeds": {
                    "last_100_mean_return": last100_s.json(),
                    "episodes_over_200_steps": long_s.json(),
                    "agreement_with_optimal": agree_s.json(),
                    "greedy_return_discounted": ci_json(&greedy_ret),
                    "seeds_matching_chapter_snippet": snippet_matches,
                    "seeds_matching_first_four": stable_prefix,
                    "last_100_min": last100.iter().copied().fold(f64::INFINITY, f64::min),
                    "last_100_max": last100.iter().copied().fold(f64::NEG_INFINITY, f64::max),
                },
            }),
        );
        md_rows.push(vec![
            format!("`{}`", variant.name()),
            format!("{:.2}", s0_last),
            last100_s.md(2),
            format!("{s0_long}"),
            long_s.md(1),
            agree_s.md(3),
            format!("{}", int_array(&first_ten0)),
        ]);
    }
    for s in 0..N_STATES {
        policy.push(vec!["optimal".into(), s.into(), opt_policy[s].into()]);
    }

    // Curves: per-episode return, mean over seeds with bands, and seed 0 as the chapter plots.
    let mut curves = Table::new(
        "curves",
        &[
            "episode",
            "faithful_seed0",
            "faithful_mean",
            "faithful_low",
            "faithful_high",
            "corrected_mean",
            "corrected_low",
            "corrected_high",
        ],
    );
    let bands: Vec<Vec<stats::Interval>> = runs
        .iter()
        .map(|vr| {
            let rs: Vec<Vec<f64>> = vr.iter().map(|r| r.returns.clone()).collect();
            stats::curve_bands(&rs)
        })
        .collect();
    for e in 0..cfg.episodes {
        let mut row = vec![Cell::from(e), runs[0][0].returns[e].into()];
        row.extend(interval_cells(&bands[0][e]));
        row.extend(interval_cells(&bands[1][e]));
        curves.push(row);
    }

    let first_ten_optimal: Vec<Vec<usize>> = (0..10)
        .map(|s| {
            (0..N_ACTIONS)
                .filter(|&a| r.reachable[s] && r.optimal[s * N_ACTIONS + a])
                .collect()
        })
        .collect();
    let mut snippet_md = String::from(
        "| state | decoded | reachable | chapter | ours (seed 0, faithful) | optimal actions (Q*) |\n|---|---|---|---|---|---|\n",
    );
    let greedy0 = runs[0][0].q.greedy_policy();
    for s in 0..10 {
        snippet_md += &format!(
            "| {s} | {} | {} | {} | {} | {:?} |\n",
            describe(s),
            if r.reachable[s] {
                "yes"
            } else {
                "no (terminal)"
            },
            CHAPTER_SNIPPET[s],
            greedy0[s],
            first_ten_optimal[s]
        );
    }

    report.scalar("config", cfg);
    report.scalar("chapter_snippet", CHAPTER_SNIPPET);
    report.scalar("chapter_claim_last_100", "~8-10 per episode");
    report.scalar("variants", variant_json);
    report.scalar(
        "exact",
        json!({
            "value_iteration_sweeps": r.sweeps,
            "bellman_residual": residual,
            "optimal_return_from_start_discounted": optimal_return,
            "optimal_return_from_start_undiscounted": optimal_return_undiscounted,
            "epsilon_greedy_optimal_return_undiscounted": eps_greedy_return,
            "reachable_states": r.reachable.iter().filter(|&&x| x).count(),
            "first_ten_never_visited": never_visited_first_ten,
            "first_ten_optimal_actions": first_ten_optimal,
        }),
    );
    report.table(policy);
    report.table(per_seed);
    report.table(curves);
    report.text(
        "results.md",
        markdown_table(
            &[
                "variant",
                "last-100 mean, seed 0",
                "last-100 mean over seeds [95% CI]",
                "episodes > 200 steps, seed 0",
                "episodes > 200 steps over seeds",
                "greedy action optimal (share of 400 reachable states)",
                "first ten states, seed 0",
            ],
            &md_rows,
        ),
    );
    report.text("snippet.md", snippet_md);
    report.text(
        "exact.md",
        markdown_table(
            &["quantity", "value"],
            &[
                vec![
                    "optimal expected discounted return from the start distribution (γ = 0.99)"
                        .into(),
                    format!("{optimal_return:.4}"),
                ],
                vec![
                    "optimal expected undiscounted return per episode".into(),
                    format!("{optimal_return_undiscounted:.4}"),
                ],
                vec![
                    format!(
                        "expected undiscounted return of the ε-greedy (ε = {}) optimal policy",
                        cfg.epsilon
                    ),
                    format!("{eps_greedy_return:.4}"),
                ],
                vec![
                    "largest Bellman-optimality residual of Q*".into(),
                    format!("{residual:.1e}"),
                ],
                vec!["value-iteration sweeps".into(), r.sweeps.to_string()],
            ],
        ),
    );

    let x = |t: usize| t as f64;
    let rs = |vi: usize| -> Vec<Vec<f64>> {
        runs[vi]
            .iter()
            .map(|r| stats::moving_average(&r.returns, 20))
            .collect()
    };
    report.figure(
        "learning_curve_seed0",
        "Return per episode of the faithful loop on seed 0, as the chapter plots it.",
        plot::line_chart(
            "Q-learning on Taxi-v3 (seed 0, faithful)",
            "episode",
            "total reward",
            &[line_series("seed 0", &runs[0][0].returns, x)],
            false,
        )?,
    );
    let mut seeds_series = vec![
        band_series("faithful (truncation ignored)", &rs(0), x),
        band_series("corrected (200-step limit)", &rs(1), x),
        line_series(
            "ε-greedy optimum (exact)",
            &vec![eps_greedy_return; cfg.episodes],
            x,
        ),
        line_series(
            "greedy optimum (exact)",
            &vec![optimal_return_undiscounted; cfg.episodes],
            x,
        ),
    ];
    // Early episodes lose hundreds; the two exact references differ by a few points. Show the
    // range where the learners meet them, with the early episodes on the lower edge.
    plot::clip_below(&mut seeds_series, FIGURE_FLOOR);
    report.figure(
        "learning_curve_seeds",
        "Return per episode (moving average over 20 episodes), mean over seeds with 95% bands.",
        plot::line_chart(
            &format!("Q-learning on Taxi-v3, {} seeds", cfg.seeds),
            "episode",
            "total reward (20-episode moving average)",
            &seeds_series,
            false,
        )?,
    );
    Ok(report)
}

/// The first ten greedy actions of a run, as `per_seed.csv` writes them (`[0 4 4 4 3 0 2 0 0 3]`).
fn parse_first_ten(cell: &str) -> Result<Vec<usize>> {
    cell.trim_matches(|c| c == '[' || c == ']')
        .split_whitespace()
        .map(|w| {
            w.parse::<usize>()
                .map_err(|e| Error::format(format!("first_ten cell {cell:?}"), e))
        })
        .collect()
}

/// A list of indices (states or actions) from the summary.
fn action_list(j: &serde_json::Value, what: &str) -> Result<Vec<usize>> {
    let bad = || {
        Error::format(
            format!("summary of 13.6.4: {what}"),
            "not a list of indices",
        )
    };
    j.as_array()
        .ok_or_else(bad)?
        .iter()
        .map(|a| a.as_u64().map(|a| a as usize).ok_or_else(bad))
        .collect()
}

/// A list of lists of action indices from the summary (the optimal actions of the first ten
/// states).
fn action_sets(j: &serde_json::Value, what: &str) -> Result<Vec<Vec<usize>>> {
    let bad = || Error::format(format!("summary of 13.6.4: {what}"), "not a list of lists");
    j.as_array()
        .ok_or_else(bad)?
        .iter()
        .map(|set| action_list(set, what))
        .collect()
}

/// How closely the page claims Q* satisfies the Bellman optimality equation.
const BELLMAN_TOLERANCE: f64 = 1e-9;

/// Lower edge of the over-seeds figure (reward units): both exact references and the last
/// episodes of both loops lie well above it.
const FIGURE_FLOOR: f64 = -60.0;

/// The values and claims of the 13.6.4 page, from the committed per-seed table and summary.
pub fn derive(s: &Section) -> Result<Derived> {
    use super::common::{exact, seed_count, seed_mean};
    use crate::report::claims::{Check, Claims, Rel};
    use crate::report::values::Value;
    let mut values = s.config_values();
    let env = |name: &str, x: f64| Value::number(name, x, "", "Taxi-v3 (Gymnasium 1.2.3)", 0);
    // Rewards read off the environment's own transition function: a move, a delivery at G
    // and a pickup where the passenger is not.
    let state = |row, col, passenger, destination| taxi::TaxiState {
        row,
        col,
        passenger,
        destination,
    };
    let (g_row, g_col) = taxi::DEPOTS[1];
    let step_cost = -taxi::transition(state(2, 2, 0, 1), 0).1;
    let delivery = taxi::transition(state(g_row, g_col, 4, 1), 5).1;
    let illegal = -taxi::transition(state(2, 2, 0, 1), 4).1;
    let delivered = (0..N_STATES)
        .filter(|&i| taxi::decode(i).is_ok_and(|d| d.passenger == d.destination))
        .count();
    let claimed_low = 8.0;
    values.extend([
        env("env.states", N_STATES as f64),
        env("env.grid", 5.0),
        env("env.actions", N_ACTIONS as f64),
        env("env.step_cost", step_cost),
        env("env.delivery_reward", delivery),
        env("env.illegal_cost", illegal),
        env("env.time_limit", f64::from(MAX_EPISODE_STEPS)),
        env("env.delivered_states", delivered as f64),
        Value::number(
            "chapter.claimed_low",
            claimed_low,
            "return",
            "lower end of the chapter's \"~8-10 per episode\"",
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
            "settings.vi_theta_log10",
            CONFIG.vi_theta.log10().round(),
            "",
            "value-iteration stopping threshold, as a power of ten",
            0,
        ),
        Value::number(
            "settings.tie_tolerance_log10",
            CONFIG.tie_tolerance.log10().round(),
            "",
            "tolerance under which two actions count as equally optimal, as a power of ten",
            0,
        ),
        Value::number(
            "check.bellman_tolerance_log10",
            BELLMAN_TOLERANCE.log10().round(),
            "",
            "tolerance of the Bellman-optimality check, as a power of ten",
            0,
        ),
        Value::number(
            "figure.smoothing",
            20.0,
            "episodes",
            "moving-average window of the figure",
            0,
        ),
    ]);
    let ex = |p: &str| s.number(&format!("exact.{p}"));
    let v_disc = ex("optimal_return_from_start_discounted")?;
    let v_opt = ex("optimal_return_from_start_undiscounted")?;
    let v_eps = ex("epsilon_greedy_optimal_return_undiscounted")?;
    let reachable = ex("reachable_states")?;
    let residual = ex("bellman_residual")?;
    values.extend([
        exact("exact.optimal_return_discounted", v_disc, "return", 2),
        exact("exact.optimal_return", v_opt, "return", 2),
        exact("exact.eps_greedy_return", v_eps, "return", 2),
        exact("exact.reachable_states", reachable, "states", 0),
        exact("exact.sweeps", ex("value_iteration_sweeps")?, "sweeps", 0),
    ]);

    let per_seed = s.table("per_seed")?;
    let (fa, co) = (
        per_seed.filter("variant", "faithful")?,
        per_seed.filter("variant", "corrected")?,
    );
    let n = fa.rows.len();
    let col = |t: &crate::results::CsvTable, c: &str| t.f64s(c);
    let pair = |c: &str| per_seed.f64s_pair("variant", ("faithful", "corrected"), c);
    let (fa_last, co_last) = pair("last_100_mean_return")?;
    let (fa_steps, co_steps) = pair("total_steps")?;
    let (fa_agree, co_agree) = pair("agreement_with_optimal")?;
    let (fa_greedy, co_greedy) = pair("greedy_return_discounted")?;
    let fa_over = col(&fa, "episodes_over_200_steps")?;
    let max = |xs: &[f64]| xs.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let both = |a: &[f64], b: &[f64]| -> Vec<f64> { a.iter().chain(b).copied().collect() };
    let all_last = both(&fa_last, &co_last);
    let all_greedy = both(&fa_greedy, &co_greedy);
    let runs = all_last.len();

    // The snippets: every run's first ten greedy actions, against Q*'s optimal sets.
    let snippets: Vec<Vec<usize>> = fa
        .strs("first_ten")?
        .into_iter()
        .chain(co.strs("first_ten")?)
        .map(parse_first_ten)
        .collect::<Result<_>>()?;
    let optimal = action_sets(
        s.json("exact.first_ten_optimal_actions")?,
        "first_ten_optimal_actions",
    )?;
    let never = action_list(
        s.json("exact.first_ten_never_visited")?,
        "first_ten_never_visited",
    )?;
    let chapter = action_list(s.json("chapter_snippet")?, "chapter_snippet")?;
    let is_optimal = |state: usize, a: usize| optimal[state].contains(&a);
    let terminal_zero = snippets
        .iter()
        .filter(|f| never.iter().all(|&st| f[st] == 0))
        .count();
    let first_four = snippets.iter().filter(|f| f[..4] == chapter[..4]).count();
    let corner = [4, 6, 7, 8, 9];
    let corner_wrong = snippets
        .iter()
        .filter(|f| corner.iter().any(|&st| !is_optimal(st, f[st])))
        .count();
    let chapter_matches = snippets.iter().filter(|f| **f == chapter).count();
    let distinct = snippets
        .iter()
        .collect::<std::collections::BTreeSet<_>>()
        .len();
    let seed0 = parse_first_ten(fa.strs("first_ten")?[0])?;
    let snippet_states = chapter.len();

    values.extend([
        seed_mean("faithful.last100", &fa_last, "return", 2),
        seed_mean("corrected.last100", &co_last, "return", 2),
        Value::number(
            "runs.last100_max",
            max(&all_last),
            "return",
            "largest last-100 mean over the runs of both loops",
            2,
        ),
        seed_mean("faithful.over_200", &fa_over, "episodes", 1),
        Value::number(
            "faithful.seed0_longest",
            s.number("variants.faithful.seed0.longest_episode_steps")?,
            "steps",
            "the longest episode of the faithful loop on seed 0",
            0,
        ),
        seed_mean("faithful.total_steps", &fa_steps, "steps", 0),
        seed_mean("corrected.total_steps", &co_steps, "steps", 0),
        seed_mean("faithful.agreement", &fa_agree, "share", 3),
        seed_mean("corrected.agreement", &co_agree, "share", 3),
        seed_mean("faithful.greedy_return", &fa_greedy, "return", 1),
        seed_mean("corrected.greedy_return", &co_greedy, "return", 1),
        seed_count(
            "runs.last100_negative",
            all_last.iter().filter(|x| **x < 0.0).count(),
            runs,
            "runs",
        ),
        seed_count(
            "runs.greedy_negative",
            all_greedy.iter().filter(|x| **x < 0.0).count(),
            runs,
            "runs",
        ),
        seed_count(
            "faithful.long_seeds",
            fa_over.iter().filter(|x| **x > 0.0).count(),
            n,
            "seeds",
        ),
        seed_count("runs.terminal_zero", terminal_zero, runs, "runs"),
        seed_count("runs.first_four", first_four, runs, "runs"),
        seed_count("runs.corner_wrong", corner_wrong, runs, "runs"),
        seed_count("runs.chapter_snippet", chapter_matches, runs, "runs"),
        Value::count(
            "runs.distinct_snippets",
            distinct as u64,
            "snippets",
            "distinct first-ten greedy actions over the runs of both loops",
        )
        .with_n(runs),
    ]);

    values.extend([
        super::common::detectable_difference(
            "faithful_vs_corrected.total_steps",
            &fa_steps,
            &co_steps,
            true,
            "steps",
            0,
        ),
        super::common::detectable_difference(
            "faithful_vs_corrected.agreement",
            &fa_agree,
            &co_agree,
            true,
            "share",
            3,
        ),
        super::common::detectable_difference(
            "faithful_vs_corrected.last100",
            &fa_last,
            &co_last,
            true,
            "return",
            2,
        ),
    ]);
    values.extend(super::common::power_settings());
    values.push(Value::number(
        "exact.bellman_residual",
        residual,
        "",
        "largest |Q* − T Q*| over the states and actions (summary.json)",
        0,
    ));
    let mut c = Claims::new(&values);
    let all = |k: usize, of: usize| Check::Count {
        k: k as u64,
        n: of as u64,
        at_least: of as u64,
        at_most: of as u64,
    };
    let none = |k: usize, of: usize| Check::Count {
        k: k as u64,
        n: of as u64,
        at_least: 0,
        at_most: 0,
    };
    // The page names the snippet's states by number; these are the ones it names.
    const TERMINAL: [usize; 2] = [0, 5];
    const PICKUP: [usize; 3] = [1, 2, 3];
    const TIED: [usize; 3] = [4, 6, 7];
    const SOUTH_ONLY: [usize; 2] = [8, 9];
    let (south, east, west, north, pickup) = (0, 2, 3, 1, 4);
    c.check(
        "last100_negative",
        all(all_last.iter().filter(|x| **x < 0.0).count(), runs),
    );
    // The chapter's "~8-10 per episode" is the threshold (chapter.claimed_low).
    c.check(
        "optimum_below_chapter",
        Check::Compare {
            left: v_opt,
            rel: Rel::Less,
            right: claimed_low,
        },
    );
    c.check(
        "eps_optimum",
        Check::Compare {
            left: v_eps,
            rel: Rel::Less,
            right: claimed_low,
        },
    );
    c.check(
        "faithful_below_eps_optimum",
        Check::Below {
            a: fa_last.clone(),
            reference: v_eps,
        },
    );
    c.check(
        "corrected_below_eps_optimum",
        Check::Below {
            a: co_last.clone(),
            reference: v_eps,
        },
    );
    c.check(
        "greedy_negative",
        all(all_greedy.iter().filter(|x| **x < 0.0).count(), runs),
    );
    c.check(
        "faithful_runs_long",
        all(fa_over.iter().filter(|x| **x > 0.0).count(), n),
    );
    c.check(
        "faithful_more_steps",
        Check::Greater {
            a: fa_steps.clone(),
            b: co_steps.clone(),
            shift: 0.0,
            paired: true,
        },
    );
    c.check(
        "faithful_more_optimal",
        Check::Greater {
            a: fa_agree.clone(),
            b: co_agree.clone(),
            shift: 0.0,
            paired: true,
        },
    );
    c.check(
        "faithful_better_last100",
        Check::Greater {
            a: fa_last.clone(),
            b: co_last.clone(),
            shift: 0.0,
            paired: true,
        },
    );
    // A state of the first ten the sentence gets wrong: named as terminal but with the
    // passenger not delivered or reachable, or not named but delivered or unreachable.
    let misnamed = (0..snippet_states)
        .filter(|st| {
            let named = TERMINAL.contains(st);
            let delivered = taxi::decode(*st).is_ok_and(|d| d.passenger == d.destination);
            named != delivered || named != never.contains(st)
        })
        .count();
    c.check("terminal_states", none(misnamed, snippet_states));
    let chapter_zero = usize::from(TERMINAL.iter().all(|&st| chapter[st] == 0));
    c.check(
        "terminal_prints_zero",
        all(terminal_zero + chapter_zero, runs + 1),
    );
    c.check(
        "pickup_states",
        all(
            PICKUP.iter().filter(|&&st| optimal[st] == [pickup]).count(),
            PICKUP.len(),
        ),
    );
    c.check("first_four_stable", all(first_four, runs));
    c.check(
        "tied_states",
        all(
            TIED.iter()
                .filter(|&&st| optimal[st] == [south, east])
                .count()
                + SOUTH_ONLY
                    .iter()
                    .filter(|&&st| optimal[st] == [south])
                    .count(),
            TIED.len() + SOUTH_ONLY.len(),
        ),
    );
    // "usually": more than half of the runs.
    c.check(
        "corner_wrong",
        Check::Count {
            k: corner_wrong as u64,
            n: runs as u64,
            at_least: runs as u64 / 2 + 1,
            at_most: runs as u64,
        },
    );
    // The four picks the page names: (run's snippet, state, action).
    let picks = [
        (&seed0, 4, west),
        (&seed0, 9, west),
        (&chapter, 6, north),
        (&chapter, 7, north),
    ];
    c.check(
        "seed0_and_chapter_picks",
        all(
            picks.iter().filter(|(f, st, a)| f[*st] == *a).count(),
            picks.len(),
        ),
    );
    c.check(
        "seed0_and_chapter_wrong",
        none(
            picks
                .iter()
                .filter(|(_, st, a)| is_optimal(*st, *a))
                .count(),
            picks.len(),
        ),
    );
    c.check(
        "snippets_differ",
        Check::Compare {
            left: distinct as f64,
            rel: Rel::Greater,
            right: 1.0,
        },
    );
    c.check(
        "snippets_vary",
        Check::Count {
            k: chapter_matches as u64,
            n: runs as u64,
            at_least: 1,
            at_most: 1,
        },
    );
    c.check(
        "bellman",
        Check::Exact {
            value: residual,
            reference: 0.0,
            tol: BELLMAN_TOLERANCE,
        },
    );
    c.check(
        "reachable",
        Check::Compare {
            left: reachable,
            rel: Rel::Equal,
            right: (N_STATES - delivered) as f64,
        },
    );
    let claims = c.finish()?;
    Ok(Derived {
        values,
        claims,
        figures: Vec::new(),
    })
}
