//! 13.6.4: tabular Q-learning on `Taxi-v3`, checked against Q* from value iteration.
//!
//! `faithful` is the chapter's loop: it reads only `terminated`, so the 200-step time limit that
//! `gym.make` adds never ends an episode (we switch the limit off, which is what ignoring
//! `truncated` amounts to: Gymnasium's `TimeLimit` keeps stepping the inner env after it reports
//! truncation). `corrected` ends an episode on truncation and bootstraps from the cut state.
//! Beyond the chapter: Q* by value iteration on Taxi's transition table, the share of reachable
//! states whose learned greedy action is optimal, and the exact returns of the optimal greedy
//! and ε-greedy policies from the start distribution.

use super::Scale;
use super::common::{bands_series, interval_cells, line_series};
use crate::env::Env;
use crate::env::taxi::{self, MAX_EPISODE_STEPS, N_ACTIONS, N_STATES, Taxi};
use crate::mdp::{TabularMdp, dp, exact};
use crate::pages::methods::{self, MethodRow};
use crate::pages::threshold;
use crate::report::npfmt::int_array;
use crate::report::values::Value;
use crate::report::{Cell, Report, Table, plot};
use crate::results::Derived;
use crate::section::fold::{ByVariant, Kept};
use crate::section::{Data, Experiment, Reduction, Seeded, header};
use crate::tabular::QTable;
use crate::tabular::control::{Chapter, TdSettings, epsilon_soft_probs, q_learning_run};
use crate::{Error, Result, stats};
use serde::{Deserialize, Serialize};

/// The chapter's settings for 13.6.4, plus the multi-seed and reference settings.
///
/// Serialized as the summary's `config`; settings marked `serde(skip)` are not part of it.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Config {
    /// The loop's settings: 1000 episodes, α = 0.1, γ = 0.99, ε = 0.1 (the chapter's).
    #[serde(flatten)]
    pub td: TdSettings,
    /// Value-iteration stopping threshold for Q*.
    #[serde(skip, default = "vi_theta")]
    pub vi_theta: f64,
    /// Two actions count as equally optimal when their Q* differ by less than this.
    #[serde(skip, default = "tie_tolerance")]
    pub tie_tolerance: f64,
}

const fn vi_theta() -> f64 {
    1e-13
}

const fn tie_tolerance() -> f64 {
    1e-9
}

/// One row of the 13.10.1 method table: Q-learning with `loop_`'s handling of truncation,
/// judged by its mean curve `y`.
#[rustfmt::skip]
const fn row(method: &'static str, value: &'static str, y: &'static str) -> MethodRow {
    let curve =
        threshold::Spec::mean_curve("curves", y, "return", threshold::Reach::AtLeast(-50.0));
    let reference = methods::Reference::value("exact.eps_greedy_return",
        "optimal policy played ε-greedily");
    MethodRow::new(method, ["model-free", "none", "off-policy"],
        "return, last 100 episodes", value, curve).against(reference)
}

/// This section's rows of the 13.10.1 method table.
pub const METHODS: &[MethodRow] = &[
    row("Q-learning (faithful)", "faithful.last100", "faithful_mean"),
    row(
        "Q-learning (corrected)",
        "corrected.last100",
        "corrected_mean",
    ),
];

/// The chapter's 13.6.4 loop and our references.
pub const CONFIG: Config = Config {
    td: TdSettings {
        episodes: 1000,
        alpha: 0.1,
        gamma: 0.99,
        epsilon: 0.1,
        seeds: 100,
    },
    vi_theta: vi_theta(),
    tie_tolerance: tie_tolerance(),
};

/// The reduced scale for tests.
pub const SMOKE: Config = Config {
    td: TdSettings {
        episodes: 150,
        seeds: 4,
        ..CONFIG.td
    },
    ..CONFIG
};

/// What the chapter printed: `Optimal Policy Snippet (first 10 states): [0 4 4 4 2 0 1 1 0 2]`.
pub const CHAPTER_SNIPPET: [usize; 10] = [0, 4, 4, 4, 2, 0, 1, 1, 0, 2];

/// The two loops.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Variant {
    /// The chapter's: truncation ignored, episodes run to the dropoff.
    Faithful,
    /// Episodes cut at 200 steps, bootstrapping from the cut state.
    Corrected,
}

/// One training run.
#[derive(Debug, Clone, Serialize, Deserialize)]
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

/// Runs the chapter's Q-learning loop for `cfg.td.episodes` episodes with seed `seed`.
pub fn train(cfg: &Config, variant: Variant, seed: u64) -> Result<TaxiRun> {
    let params = cfg.td.params(variant == Variant::Corrected, 10_000_000)?;
    let mut env = Taxi::new();
    if variant == Variant::Faithful {
        env.set_max_steps(None);
    }
    let n = cfg.td.episodes;
    let (mut returns, mut steps) = (Vec::with_capacity(n), Vec::with_capacity(n));
    let q = q_learning_run(
        &mut env,
        (N_STATES, N_ACTIONS),
        (&params, n),
        (seed, "policy"),
        || Chapter,
        |_, st| {
            returns.push(st.ret);
            steps.push(st.steps);
        },
    )?;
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
    /// V* (γ = `cfg.td.gamma`).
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
    let conv = dp::value_iteration(&mdp, &mut v, cfg.td.gamma, cfg.vi_theta, 100_000, |_, _| {})?;
    let (q, optimal) = dp::optimal_actions(&mdp, &v, cfg.td.gamma, cfg.tie_tolerance);
    let reachable = mdp.reachable(Taxi::start_states());
    Ok(Reference {
        mdp,
        v,
        q,
        optimal,
        reachable,
        sweeps: conv.sweeps,
    })
}

impl Reference {
    /// Q*'s greedy policy (ties to the lowest action).
    fn policy(&self) -> Vec<usize> {
        (0..N_STATES)
            .map(|s| dp::argmax(&self.q[s * N_ACTIONS..(s + 1) * N_ACTIONS]))
            .collect()
    }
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

/// The greedy actions of the first ten states, as the chapter prints them and as
/// `per_seed.csv` writes them (`[0 4 4 4 3 0 2 0 0 3]`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub struct Snippet(pub [usize; 10]);

impl Serialize for Snippet {
    fn serialize<S: serde::Serializer>(&self, s: S) -> std::result::Result<S::Ok, S::Error> {
        s.serialize_str(&int_array(&self.0.map(|a| a as i64)))
    }
}

impl<'de> Deserialize<'de> for Snippet {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> std::result::Result<Self, D::Error> {
        use serde::de::Error as _;
        let cell = String::deserialize(d)?;
        let actions = cell
            .trim_matches(|c| c == '[' || c == ']')
            .split_whitespace()
            .map(str::parse::<usize>)
            .collect::<std::result::Result<Vec<_>, _>>()
            .map_err(|e| D::Error::custom(format!("first_ten {cell:?}: {e}")))?;
        actions
            .try_into()
            .map(Snippet)
            .map_err(|_| D::Error::custom(format!("first_ten {cell:?}: not ten actions")))
    }
}

/// One run's numbers: a row of `per_seed.csv`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Record {
    /// Mean return of the last 100 episodes.
    pub last_100_mean_return: f64,
    /// Episodes longer than the 200-step limit.
    pub episodes_over_200_steps: usize,
    /// Steps over the whole run.
    pub total_steps: u64,
    /// Share of reachable states whose greedy action is optimal.
    pub agreement_with_optimal: f64,
    /// Exact discounted return (γ = `config.td.gamma`) of the learned greedy policy from the
    /// start distribution.
    pub greedy_return_discounted: f64,
    /// The greedy actions of the first ten states.
    pub first_ten: Snippet,
}

/// The mean of the last 100 returns of a run.
fn last_100(returns: &[f64]) -> f64 {
    stats::mean(&returns[returns.len().saturating_sub(100)..])
}

impl Record {
    fn of(run: &TaxiRun, cfg: &Config, r: &Reference) -> Result<Record> {
        let greedy = run.q.greedy_policy();
        // Iterative rather than a 500 × 500 LU per run: a greedy policy that loops needs
        // ~3000 sweeps at γ = 0.99, still far cheaper than 200 dense factorisations.
        let mut vg = vec![0.0; N_STATES];
        dp::evaluate_policy(&r.mdp, &greedy, &mut vg, cfg.td.gamma, 1e-10, 1_000_000)?;
        let mut first_ten = [0; 10];
        first_ten.copy_from_slice(&greedy[..10]);
        Ok(Record {
            last_100_mean_return: last_100(&run.returns),
            episodes_over_200_steps: run
                .steps
                .iter()
                .filter(|&&k| k > u64::from(MAX_EPISODE_STEPS))
                .count(),
            total_steps: run.steps.iter().sum(),
            agreement_with_optimal: agreement(&run.q, r),
            greedy_return_discounted: mean_over_starts(&vg),
            first_ten: Snippet(first_ten),
        })
    }
}

/// What the known model gives: the summary's `exact`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
pub struct Exact {
    /// Value-iteration sweeps until no change above `vi_theta`.
    pub value_iteration_sweeps: usize,
    /// [`bellman_residual`] of the computed Q*.
    pub bellman_residual: f64,
    /// V* averaged over the start distribution (γ = `config.td.gamma`).
    pub optimal_return_from_start_discounted: f64,
    /// The optimal greedy policy's expected undiscounted return from the start distribution.
    pub optimal_return_from_start_undiscounted: f64,
    /// The same policy's, followed ε-greedily (ε = `config.td.epsilon`).
    pub epsilon_greedy_optimal_return_undiscounted: f64,
    /// States reachable from a start state, terminal states excluded.
    pub reachable_states: usize,
    /// The states of the first ten that no episode reaches.
    pub first_ten_never_visited: Vec<usize>,
    /// The optimal actions of each of the first ten states (none where unreachable).
    pub first_ten_optimal_actions: Vec<Vec<usize>>,
}

impl Exact {
    fn of(cfg: &Config, r: &Reference) -> Result<Exact> {
        let policy = r.policy();
        let v_opt = exact::evaluate_deterministic(&r.mdp, &policy, 1.0)?;
        let eps_probs = epsilon_soft_probs(&policy, N_ACTIONS, cfg.td.epsilon);
        let v_eps = exact::evaluate_stochastic(&r.mdp, &eps_probs, 1.0)?;
        Ok(Exact {
            value_iteration_sweeps: r.sweeps,
            bellman_residual: bellman_residual(r, cfg.td.gamma),
            optimal_return_from_start_discounted: mean_over_starts(&r.v),
            optimal_return_from_start_undiscounted: mean_over_starts(&v_opt),
            epsilon_greedy_optimal_return_undiscounted: mean_over_starts(&v_eps),
            reachable_states: r.reachable.iter().filter(|&&x| x).count(),
            first_ten_never_visited: (0..10).filter(|&s| !r.reachable[s]).collect(),
            first_ten_optimal_actions: (0..10)
                .map(|s| {
                    (0..N_ACTIONS)
                        .filter(|&a| r.reachable[s] && r.optimal[s * N_ACTIONS + a])
                        .collect()
                })
                .collect(),
        })
    }
}

/// 13.6.4 as an experiment of the section contract.
pub struct TaxiQ;

impl Experiment for TaxiQ {
    // Curves: the whole run; the reduction folds every seed's returns and keeps seed 0's run.
    header! {
        "13.6.4": "Q-learning on Taxi-v3, against Q* from value iteration";
        Config, Variant, Record, Curves = TaxiRun, Exact, Reduction = Curves
    }
    const VARIANTS: &'static [Variant] = &[Variant::Faithful, Variant::Corrected];

    fn config(scale: Scale) -> Config {
        scale.pick(CONFIG, SMOKE)
    }
    fn run_seed(cfg: &Config, variant: Variant, seed: u64) -> Result<(Record, TaxiRun)> {
        let run = train(cfg, variant, seed)?;
        // Value iteration on the 500 states takes a few sweeps, far less than the run.
        let r = reference(cfg)?;
        Ok((Record::of(&run, cfg, &r)?, run))
    }
    fn exact(cfg: &Config) -> Result<Exact> {
        Exact::of(cfg, &reference(cfg)?)
    }
    fn derive(d: &Data<'_, Self>) -> Result<Derived> {
        derive_typed(d)
    }
}

/// The moving-average window of the over-seeds figure.
const SMOOTHING: usize = 20;

/// Lower edge of the over-seeds figure (reward units): both exact references and the last
/// episodes of both loops lie well above it.
const FIGURE_FLOOR: f64 = -60.0;

/// The fold of 13.6.4's runs into its curves, seed 0's policies and the figures: each loop's
/// returns folded into 95% bands, raw (the curves table) and as a moving average (the
/// figure), and its first run, seed 0's (`run_seed(base, 0)` is the base seed).
#[derive(Default)]
pub struct Curves(ByVariant<Variant, TaxiRun, [stats::CurveBands; 2]>);

/// Seed 0's run as the summary's `seed0`: what the page quotes of it that no per-seed column
/// holds.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Seed0 {
    /// The longest episode of the faithful loop on seed 0, in steps.
    pub faithful_longest_episode_steps: u64,
}

/// The summary's key of [`Seed0`].
const SEED0: &str = "seed0";

impl Reduction<TaxiQ> for Curves {
    fn add(&mut self, run: &Seeded<TaxiQ>, r: TaxiRun) -> Result<()> {
        let start = || Ok([stats::CurveBands::new()?, stats::CurveBands::new()?]);
        self.0.add(run.variant, r, start, |[raw, smoothed], r| {
            raw.push(&r.returns)?;
            smoothed.push(&stats::moving_average(&r.returns, SMOOTHING))
        })
    }

    fn finish(self, cfg: &Config, report: &mut Report) -> Result<()> {
        let r = reference(cfg)?;
        let ex = Exact::of(cfg, &r)?;
        let mut policy = Table::new("policy", &["variant", "state", "action"]);
        let mut kept = Vec::new();
        for Kept {
            variant,
            first,
            fold: [raw, smoothed],
        } in self.0.finish()
        {
            let name = crate::section::variant_name(variant)?;
            for s in 0..N_STATES {
                policy.push(vec![
                    name.as_str().into(),
                    s.into(),
                    first.q.greedy(s).into(),
                ]);
            }
            kept.push((variant, first, raw.finish()?, smoothed.finish()?));
        }
        for (s, a) in r.policy().into_iter().enumerate() {
            policy.push(vec!["optimal".into(), s.into(), a.into()]);
        }
        let of = |v: Variant| {
            kept.iter()
                .find(|k| k.0 == v)
                .ok_or_else(|| Error::format("13.6.4", "a loop has no runs"))
        };
        let (fa, co) = (of(Variant::Faithful)?, of(Variant::Corrected)?);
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
        for e in 0..cfg.td.episodes {
            let mut row = vec![Cell::from(e), fa.1.returns[e].into()];
            row.extend(interval_cells(&fa.2[e]));
            row.extend(interval_cells(&co.2[e]));
            curves.push(row);
        }
        report.scalar(
            SEED0,
            Seed0 {
                faithful_longest_episode_steps: fa.1.steps.iter().copied().max().unwrap_or(0),
            },
        );
        report.table(policy);
        report.table(curves);
        figures(cfg, &ex, &fa.1.returns, [&fa.3, &co.3], report)
    }
}

/// The chapter's plot of seed 0 and the over-seeds figure with the two exact references.
fn figures(
    cfg: &Config,
    ex: &Exact,
    seed0: &[f64],
    smoothed: [&[stats::Interval]; 2],
    report: &mut Report,
) -> Result<()> {
    let x = |t: usize| t as f64;
    report.figure(
        "learning_curve_seed0",
        "Return per episode of the faithful loop on seed 0, as the chapter plots it.",
        plot::line_chart(
            "Q-learning on Taxi-v3 (seed 0, faithful)",
            "episode",
            "total reward",
            &[line_series("seed 0", seed0, x)],
            false,
        )?,
    );
    let flat = |y: f64| vec![y; cfg.td.episodes];
    let mut series = vec![
        bands_series("faithful (truncation ignored)", smoothed[0], x),
        bands_series("corrected (200-step limit)", smoothed[1], x),
        line_series(
            "ε-greedy optimum (exact)",
            &flat(ex.epsilon_greedy_optimal_return_undiscounted),
            x,
        ),
        line_series(
            "greedy optimum (exact)",
            &flat(ex.optimal_return_from_start_undiscounted),
            x,
        ),
    ];
    // Early episodes lose hundreds; the two exact references differ by a few points. Show the
    // range where the learners meet them, with the early episodes on the lower edge.
    plot::clip_below(&mut series, FIGURE_FLOOR);
    report.figure(
        "learning_curve_seeds",
        "Return per episode (moving average over 20 episodes), mean over seeds with 95% bands.",
        plot::line_chart(
            &format!("Q-learning on Taxi-v3, {} seeds", cfg.td.seeds),
            "episode",
            "total reward (20-episode moving average)",
            &series,
            false,
        )?,
    );
    Ok(())
}

/// How closely the page claims Q* satisfies the Bellman optimality equation.
const BELLMAN_TOLERANCE: f64 = 1e-9;

/// The lower end of the chapter's "~8-10 per episode", the threshold its claim is judged by.
const CLAIMED_LOW: f64 = 8.0;

/// The states of the first ten whose greedy action the snippet shows.
const SNIPPET_STATES: usize = CHAPTER_SNIPPET.len();

/// The states with the passenger at the destination (delivered: terminal).
fn delivered(s: usize) -> bool {
    taxi::decode(s).is_ok_and(|d| d.passenger == d.destination)
}

/// The environment's constants, read off its own transition function, and the page's settings.
fn setting_values() -> Vec<Value> {
    let state = |row, col, passenger, destination| taxi::TaxiState {
        row,
        col,
        passenger,
        destination,
    };
    let (g_row, g_col) = taxi::DEPOTS[1];
    let move_cost = -taxi::transition(state(2, 2, 0, 1), 0).1;
    let delivery = taxi::transition(state(g_row, g_col, 4, 1), 5).1;
    let illegal = -taxi::transition(state(2, 2, 0, 1), 4).1;
    let delivered_states = (0..N_STATES).filter(|&s| delivered(s)).count() as f64;
    // A move, a delivery at G and a pickup where the passenger is not.
    let env = [
        ("env.states", N_STATES as f64),
        ("env.grid", 5.0),
        ("env.actions", N_ACTIONS as f64),
        ("env.step_cost", move_cost),
        ("env.delivery_reward", delivery),
        ("env.illegal_cost", illegal),
        ("env.time_limit", f64::from(MAX_EPISODE_STEPS)),
        ("env.delivered_states", delivered_states),
    ];
    let gym = "Taxi-v3 (Gymnasium 1.2.3)";
    let mut values: Vec<Value> = env
        .iter()
        .map(|&(name, x)| Value::number(name, x, "", gym, 0))
        .collect();
    let pow10 = |name: &str, x: f64, what: &str| {
        let what = format!("{what}, as a power of ten");
        Value::number(name, x.log10().round(), "", &what, 0)
    };
    values.extend([
        Value::number(
            "chapter.claimed_low",
            CLAIMED_LOW,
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
        pow10(
            "settings.vi_theta_log10",
            CONFIG.vi_theta,
            "value-iteration stopping threshold",
        ),
        pow10(
            "settings.tie_tolerance_log10",
            CONFIG.tie_tolerance,
            "tolerance under which two actions count as equally optimal",
        ),
        pow10(
            "check.bellman_tolerance_log10",
            BELLMAN_TOLERANCE,
            "tolerance of the Bellman-optimality check",
        ),
        Value::number(
            "figure.smoothing",
            SMOOTHING as f64,
            "episodes",
            "moving-average window of the figure",
            0,
        ),
    ]);
    values
}

/// The known model's numbers as page values.
fn exact_values(ex: &Exact) -> Vec<Value> {
    let (disc, greedy) = (
        ex.optimal_return_from_start_discounted,
        ex.optimal_return_from_start_undiscounted,
    );
    let eps = ex.epsilon_greedy_optimal_return_undiscounted;
    let (reachable, sweeps) = (ex.reachable_states as f64, ex.value_iteration_sweeps as f64);
    [
        ("exact.optimal_return_discounted", disc, "return", 2),
        ("exact.optimal_return", greedy, "return", 2),
        ("exact.eps_greedy_return", eps, "return", 2),
        ("exact.reachable_states", reachable, "states", 0),
        ("exact.sweeps", sweeps, "sweeps", 0),
    ]
    .iter()
    .map(|&(name, x, unit, digits)| super::common::exact(name, x, unit, digits))
    .collect()
}

/// Every run's snippet against Q*'s optimal sets, counted the ways the page counts them.
struct Snippets {
    /// Runs whose never-visited states print `0`.
    terminal_zero: usize,
    /// Runs whose first four entries are the chapter's.
    first_four: usize,
    /// Runs with a non-optimal entry in one of the corner-R states.
    corner_wrong: usize,
    /// Runs that print the chapter's snippet exactly.
    chapter: usize,
    /// Distinct snippets.
    distinct: usize,
    /// Runs of both loops.
    runs: usize,
}

/// The states with the taxi in corner R and the passenger waiting elsewhere.
const CORNER: [usize; 5] = [4, 6, 7, 8, 9];

impl Snippets {
    fn of(d: &Data<'_, TaxiQ>) -> Snippets {
        let all: Vec<[usize; 10]> = d.runs.iter().map(|r| r.record.first_ten.0).collect();
        let optimal = &d.exact.first_ten_optimal_actions;
        let chapter = CHAPTER_SNIPPET;
        let count = |f: &dyn Fn(&[usize; 10]) -> bool| all.iter().filter(|s| f(s)).count();
        Snippets {
            terminal_zero: count(&|f| d.exact.first_ten_never_visited.iter().all(|&s| f[s] == 0)),
            first_four: count(&|f| f[..4] == chapter[..4]),
            corner_wrong: count(&|f| CORNER.iter().any(|&s| !optimal[s].contains(&f[s]))),
            chapter: count(&|f| *f == chapter),
            distinct: all.iter().collect::<std::collections::BTreeSet<_>>().len(),
            runs: all.len(),
        }
    }
}

/// The per-seed statistics the page quotes.
fn seed_values(d: &Data<'_, TaxiQ>, seed0: &Seed0, sn: &Snippets) -> Vec<Value> {
    use super::common::{seed_count, seed_mean};
    use Variant::{Corrected, Faithful};
    let both =
        |f: fn(&Record) -> f64| -> Vec<f64> { d.runs.iter().map(|r| f(&r.record)).collect() };
    let all_last = both(|r| r.last_100_mean_return);
    let all_greedy = both(|r| r.greedy_return_discounted);
    let (fa_over, n) = (d.column(Faithful, over_200), d.count(Faithful, |_| true).1);
    let runs = sn.runs;
    let mean = |name: &str, v, f: fn(&Record) -> f64, unit, digits| {
        seed_mean(name, &d.column(v, f), unit, digits)
    };
    let negative = |xs: &[f64]| xs.iter().filter(|x| **x < 0.0).count();
    vec![
        mean("faithful.last100", Faithful, last100, "return", 2),
        mean("corrected.last100", Corrected, last100, "return", 2),
        Value::number(
            "runs.last100_max",
            all_last.iter().copied().fold(f64::NEG_INFINITY, f64::max),
            "return",
            "largest last-100 mean over the runs of both loops",
            2,
        ),
        seed_mean("faithful.over_200", &fa_over, "episodes", 1),
        Value::number(
            "faithful.seed0_longest",
            seed0.faithful_longest_episode_steps as f64,
            "steps",
            "the longest episode of the faithful loop on seed 0",
            0,
        ),
        mean("faithful.total_steps", Faithful, total_steps, "steps", 0),
        mean("corrected.total_steps", Corrected, total_steps, "steps", 0),
        mean("faithful.agreement", Faithful, agreement_of, "share", 3),
        mean("corrected.agreement", Corrected, agreement_of, "share", 3),
        mean("faithful.greedy_return", Faithful, greedy_of, "return", 1),
        mean("corrected.greedy_return", Corrected, greedy_of, "return", 1),
        seed_count("runs.last100_negative", negative(&all_last), runs, "runs"),
        seed_count("runs.greedy_negative", negative(&all_greedy), runs, "runs"),
        seed_count(
            "faithful.long_seeds",
            fa_over.iter().filter(|x| **x > 0.0).count(),
            n,
            "seeds",
        ),
        seed_count("runs.terminal_zero", sn.terminal_zero, runs, "runs"),
        seed_count("runs.first_four", sn.first_four, runs, "runs"),
        seed_count("runs.corner_wrong", sn.corner_wrong, runs, "runs"),
        seed_count("runs.chapter_snippet", sn.chapter, runs, "runs"),
        Value::count(
            "runs.distinct_snippets",
            sn.distinct as u64,
            "snippets",
            "distinct first-ten greedy actions over the runs of both loops",
        )
        .with_n(runs),
    ]
}

fn last100(r: &Record) -> f64 {
    r.last_100_mean_return
}
fn over_200(r: &Record) -> f64 {
    r.episodes_over_200_steps as f64
}
fn total_steps(r: &Record) -> f64 {
    r.total_steps as f64
}
fn agreement_of(r: &Record) -> f64 {
    r.agreement_with_optimal
}
fn greedy_of(r: &Record) -> f64 {
    r.greedy_return_discounted
}

/// How large a faithful-minus-corrected difference the seeds can see, and the residual of Q*.
fn power_values(d: &Data<'_, TaxiQ>) -> Vec<Value> {
    use Variant::{Corrected, Faithful};
    let mdd = |key: &str, f: fn(&Record) -> f64, unit: &str, digits| {
        let (a, b) = (d.column(Faithful, f), d.column(Corrected, f));
        super::common::detectable_difference(key, &a, &b, true, unit, digits)
    };
    let mut values = vec![
        mdd("faithful_vs_corrected.total_steps", total_steps, "steps", 0),
        mdd("faithful_vs_corrected.agreement", agreement_of, "share", 3),
        mdd("faithful_vs_corrected.last100", last100, "return", 2),
    ];
    values.extend(super::common::power_settings());
    values.push(Value::number(
        "exact.bellman_residual",
        d.exact.bellman_residual,
        "",
        "largest |Q* − T Q*| over the states and actions (summary.json)",
        0,
    ));
    values
}

/// The cells of the page's tables that no sentence quotes: seed 0's numbers of each loop, and
/// the snippet table's actions (the chapter's, seed 0's of each loop, Q*'s optimal ones).
fn table_values(d: &Data<'_, TaxiQ>) -> Vec<Value> {
    use super::common::{exact, seed_mean};
    let mut values = vec![seed_mean(
        "corrected.over_200",
        &d.column(Variant::Corrected, over_200),
        "episodes",
        1,
    )];
    let action =
        |name: String, a: usize, method: &str| Value::number(&name, a as f64, "action", method, 0);
    for (i, a) in CHAPTER_SNIPPET.iter().enumerate() {
        values.push(action(
            format!("snippet.chapter.s{i}"),
            *a,
            "printed in the chapter",
        ));
    }
    for v in [Variant::Faithful, Variant::Corrected] {
        let name = crate::section::variant_name(v).unwrap_or_default();
        if let Some(r) = d.of(v).next() {
            let seed0 = |what: &str| format!("the {name} loop on seed 0: {what}");
            values.push(Value::number(
                &format!("{name}.seed0.last100"),
                r.last_100_mean_return,
                "return",
                &seed0("mean return of the last 100 episodes"),
                2,
            ));
            values.push(Value::count(
                &format!("{name}.seed0.over_200"),
                r.episodes_over_200_steps as u64,
                "episodes",
                &seed0("episodes longer than the time limit"),
            ));
            for (i, a) in r.first_ten.0.iter().enumerate() {
                values.push(action(
                    format!("snippet.{name}.s{i}"),
                    *a,
                    &seed0("greedy action"),
                ));
            }
        }
    }
    for (i, set) in d.exact.first_ten_optimal_actions.iter().enumerate() {
        for (k, a) in set.iter().enumerate() {
            values.push(exact(
                &format!("snippet.optimal.s{i}.{k}"),
                *a as f64,
                "action",
                0,
            ));
        }
    }
    values
}

/// The values and claims of the 13.6.4 page, from typed data: the per-seed records, the
/// known model's numbers and seed 0's longest episode. The claims are checks only: their
/// sentences are the page's (`book/src/13.6.4.md`).
fn derive_typed(d: &Data<'_, TaxiQ>) -> Result<Derived> {
    let seed0: Seed0 = d.scalar(SEED0)?;
    let sn = Snippets::of(d);
    let mut values = d.section.config_values();
    values.extend(setting_values());
    values.extend(exact_values(&d.exact));
    values.extend(seed_values(d, &seed0, &sn));
    values.extend(power_values(d));
    values.extend(table_values(d));
    let claims = claims(d, &sn, &values)?;
    Ok(Derived {
        values,
        claims,
        figures: Vec::new(),
    })
}

/// The checks of the page's claims.
fn claims(
    d: &Data<'_, TaxiQ>,
    sn: &Snippets,
    values: &[Value],
) -> Result<Vec<crate::report::claims::Claim>> {
    use crate::report::claims::{Check, Claims, Rel};
    use Variant::{Corrected, Faithful};
    let below = |left: f64| Check::compare(left, Rel::Less, CLAIMED_LOW);
    let greater = |f: fn(&Record) -> f64| {
        Check::greater(&d.column(Faithful, f), &d.column(Corrected, f), true)
    };
    let ex = &d.exact;
    let runs = sn.runs;
    let (negative_last, _) = count_runs(d, |r| r.last_100_mean_return < 0.0);
    let (negative_greedy, _) = count_runs(d, |r| r.greedy_return_discounted < 0.0);
    let (long, n) = d.count(Faithful, |r| r.episodes_over_200_steps > 0);
    let mut c = Claims::new(values);
    c.check("last100_negative", Check::all(negative_last, runs));
    // The chapter's "~8-10 per episode" is the threshold (chapter.claimed_low).
    c.check(
        "optimum_below_chapter",
        below(ex.optimal_return_from_start_undiscounted),
    );
    c.check(
        "eps_optimum",
        below(ex.epsilon_greedy_optimal_return_undiscounted),
    );
    for (claim, v) in [
        ("faithful_below_eps_optimum", Faithful),
        ("corrected_below_eps_optimum", Corrected),
    ] {
        c.check(
            claim,
            Check::below(
                &d.column(v, last100),
                ex.epsilon_greedy_optimal_return_undiscounted,
            ),
        );
    }
    c.check("greedy_negative", Check::all(negative_greedy, runs));
    c.check("faithful_runs_long", Check::all(long, n));
    c.check("faithful_more_steps", greater(total_steps));
    c.check("faithful_more_optimal", greater(agreement_of));
    c.check("faithful_better_last100", greater(last100));
    snippet_claims(d, sn, &mut c);
    c.check(
        "bellman",
        Check::exact(ex.bellman_residual, 0.0, BELLMAN_TOLERANCE),
    );
    c.check(
        "reachable",
        Check::compare(
            ex.reachable_states as f64,
            Rel::Equal,
            (0..N_STATES).filter(|&s| !delivered(s)).count() as f64,
        ),
    );
    c.finish()
}

/// How many runs of both loops have `property`, and how many runs there are.
fn count_runs(d: &Data<'_, TaxiQ>, property: impl Fn(&Record) -> bool) -> (usize, usize) {
    let (a, n) = d.count(Variant::Faithful, &property);
    let (b, m) = d.count(Variant::Corrected, &property);
    (a + b, n + m)
}

/// The checks of the sentences about the snippet of the first ten states.
fn snippet_claims(d: &Data<'_, TaxiQ>, sn: &Snippets, c: &mut crate::report::claims::Claims) {
    use crate::report::claims::{Check, Rel};
    // The page names the snippet's states by number; these are the ones it names.
    const TERMINAL: [usize; 2] = [0, 5];
    const PICKUP: [usize; 3] = [1, 2, 3];
    const TIED: [usize; 3] = [4, 6, 7];
    const SOUTH_ONLY: [usize; 2] = [8, 9];
    let (south, east, west, north, pickup) = (0, 2, 3, 1, 4);
    let optimal = &d.exact.first_ten_optimal_actions;
    let never = &d.exact.first_ten_never_visited;
    let chapter = CHAPTER_SNIPPET;
    let runs = sn.runs;
    // A state of the first ten the sentence gets wrong: named as terminal but with the
    // passenger not delivered or reachable, or not named but delivered or unreachable.
    let misnamed = (0..SNIPPET_STATES)
        .filter(|st| {
            let named = TERMINAL.contains(st);
            named != delivered(*st) || named != never.contains(st)
        })
        .count();
    c.check("terminal_states", Check::none(misnamed, SNIPPET_STATES));
    let chapter_zero = usize::from(TERMINAL.iter().all(|&st| chapter[st] == 0));
    c.check(
        "terminal_prints_zero",
        Check::all(sn.terminal_zero + chapter_zero, runs + 1),
    );
    let has =
        |states: &[usize], set: &[usize]| states.iter().filter(|&&s| optimal[s] == set).count();
    c.check(
        "pickup_states",
        Check::all(has(&PICKUP, &[pickup]), PICKUP.len()),
    );
    c.check("first_four_stable", Check::all(sn.first_four, runs));
    c.check(
        "tied_states",
        Check::all(
            has(&TIED, &[south, east]) + has(&SOUTH_ONLY, &[south]),
            TIED.len() + SOUTH_ONLY.len(),
        ),
    );
    // "usually": more than half of the runs.
    c.check("corner_wrong", Check::most(sn.corner_wrong, runs));
    // The five picks the page names: (run's snippet, state, action); seed 0's is the faithful
    // loop's first run.
    let seed0 = d
        .of(Variant::Faithful)
        .next()
        .map_or([usize::MAX; 10], |r| r.first_ten.0);
    let picks = [
        (seed0, 4, west),
        (seed0, 9, west),
        (chapter, 6, north),
        (chapter, 7, north),
        (chapter, 9, east),
    ];
    c.check(
        "seed0_and_chapter_picks",
        Check::all(
            picks.iter().filter(|(f, st, a)| f[*st] == *a).count(),
            picks.len(),
        ),
    );
    c.check(
        "seed0_and_chapter_wrong",
        Check::none(
            picks
                .iter()
                .filter(|(_, st, a)| optimal[*st].contains(a))
                .count(),
            picks.len(),
        ),
    );
    c.check(
        "snippets_differ",
        Check::compare(sn.distinct as f64, Rel::Greater, 1.0),
    );
    c.check("snippets_vary", Check::count(sn.chapter, runs, 1, 1));
}
