//! 13.6.1: every-visit Monte-Carlo control with ε-greedy exploration on `Blackjack-v1`.
//!
//! `faithful` keeps the chapter's `player_sum - 12` indexing, under which the sums 4..=11 write
//! into the rows of 14..=21 (NumPy's negative indexing) and act on them; `corrected` gives every
//! sum its own row. Beyond the chapter: the exact optimal policy and values by dynamic
//! programming over Blackjack's model (infinite deck, `sab=True`), each learned policy's
//! expected return evaluated exactly, and its agreement with the optimum state by state.

use super::common::{SeedStat, bands_series, ci_json, interval_cells, line_series, markdown_table};
use super::{Ctx, Scale};
use crate::env::blackjack::{Blackjack, BlackjackModel, BlackjackObs, MODEL_STATES};
use crate::mdp::{dp, exact};
use crate::pages::{methods, threshold};
use crate::report::plot::{self, HeatPanel};
use crate::report::{Cell, Report, Table};
use crate::results::{CsvTable, Derived, Section};
use crate::tabular::control::epsilon_soft_probs;
use crate::tabular::mc::{Indexing, McControl};
use crate::{Error, Result, rng, seeds, stats};
use serde_json::json;

/// The chapter's settings for 13.6.1, plus the multi-seed setting.
///
/// Serialized as the summary's `config`; settings marked `serde(skip)` are not part of it.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Config {
    /// Episodes per run (100,000).
    pub episodes: usize,
    /// Constant ε (0.1).
    pub epsilon: f64,
    /// Discount γ (1).
    pub gamma: f64,
    /// The learning curve records the mean return of the last this many episodes, every this
    /// many episodes (100).
    #[serde(skip)]
    pub every: usize,
    /// Runs for the statistics.
    pub seeds: usize,
}

/// This section's rows of the 13.10.1 method table.
pub const METHODS: &[methods::MethodRow] = &[
    methods::MethodRow {
        method: "MC control (faithful)",
        kind: ["model-free", "none", "on-policy"],
        metric: "expected return of the learned policy",
        value: "faithful.expected_return",
        over: methods::Over::Seeds,
        reference: methods::Reference::Value {
            name: "exact.optimal_return",
            label: "optimal policy",
        },
        threshold: threshold::Spec::MeanCurve {
            file: "curves",
            filter: None,
            y: "faithful_mean",
            what: "100-episode mean return",
            skip: 1,
            level: -0.15,
            above: true,
        },
    },
    methods::MethodRow {
        method: "MC control (corrected)",
        kind: ["model-free", "none", "on-policy"],
        metric: "expected return of the learned policy",
        value: "corrected.expected_return",
        over: methods::Over::Seeds,
        reference: methods::Reference::Value {
            name: "exact.optimal_return",
            label: "optimal policy",
        },
        threshold: threshold::Spec::MeanCurve {
            file: "curves",
            filter: None,
            y: "corrected_mean",
            what: "100-episode mean return",
            skip: 1,
            level: -0.15,
            above: true,
        },
    },
];

/// The chapter's loop; 100 runs of each variant.
pub const CONFIG: Config = Config {
    episodes: 100_000,
    epsilon: 0.1,
    gamma: 1.0,
    every: 100,
    seeds: 100,
};

/// The reduced scale for tests.
pub const SMOKE: Config = Config {
    episodes: 5_000,
    seeds: 4,
    ..CONFIG
};

/// One training run.
#[derive(Debug, Clone)]
pub struct McRun {
    /// The learned table.
    pub mc: McControl,
    /// The chapter's `avg_returns`: at every episode k with k % every == 0, the mean of the last
    /// `every` returns (0 before episode `every`, the chapter's placeholder).
    pub curve: Vec<f64>,
}

/// Trains with `indexing` on seed `seed`.
pub fn train(cfg: &Config, indexing: Indexing, seed: u64) -> Result<McRun> {
    if cfg.episodes == 0 || cfg.every == 0 {
        return Err(Error::InvalidConfig {
            field: "episodes",
            reason: "episodes and the curve interval must be positive".into(),
        });
    }
    crate::tabular::validate(1.0, cfg.gamma, cfg.epsilon)?;
    let mut env = Blackjack::new();
    let mut mc = McControl::new(indexing);
    let (mut env_rng, mut pol) = (rng::stream(seed, "env"), rng::stream(seed, "policy"));
    let mut returns = Vec::with_capacity(cfg.episodes);
    let mut curve = Vec::with_capacity(cfg.episodes / cfg.every + 1);
    let mut traj = Vec::with_capacity(16);
    for k in 0..cfg.episodes {
        let g = mc.episode(
            &mut env,
            cfg.epsilon,
            cfg.gamma,
            &mut env_rng,
            &mut pol,
            &mut traj,
        )?;
        returns.push(g);
        if k % cfg.every == 0 {
            curve.push(if k >= cfg.every {
                stats::mean(&returns[returns.len() - cfg.every..])
            } else {
                0.0
            });
        }
    }
    Ok(McRun { mc, curve })
}

/// The model and its exact optimum.
#[derive(Debug, Clone)]
pub struct Reference {
    /// Blackjack's model.
    pub model: BlackjackModel,
    /// V* over the model's states.
    pub v: Vec<f64>,
    /// The optimal action per model state (stick on ties).
    pub policy: Vec<usize>,
    /// |Q*(s, stick) − Q*(s, hit)| per model state (ties have a gap of 0).
    pub gap: Vec<f64>,
    /// Expected return of the optimal policy from the initial deal.
    pub optimal_return: f64,
}

/// Value iteration (γ = 1; the model is acyclic, so it is exact after a few sweeps).
pub fn reference() -> Result<Reference> {
    let model = BlackjackModel::new()?;
    let mut v = vec![0.0; MODEL_STATES];
    dp::value_iteration(&model.mdp, &mut v, 1.0, 1e-15, 1000, |_, _| {})?;
    let policy = dp::greedy_policy(&model.mdp, &v, 1.0);
    let gap = (0..MODEL_STATES)
        .map(|s| {
            if model.mdp.is_terminal(s) {
                0.0
            } else {
                (model.mdp.q_value(s, 0, &v, 1.0) - model.mdp.q_value(s, 1, &v, 1.0)).abs()
            }
        })
        .collect();
    let optimal_return = start_value(&v);
    Ok(Reference {
        model,
        v,
        policy,
        gap,
        optimal_return,
    })
}

/// Σ over the initial deal of P(s₀) V(s₀).
pub fn start_value(v: &[f64]) -> f64 {
    BlackjackModel::start_distribution()
        .iter()
        .map(|&(s, p)| p * v[s])
        .sum()
}

/// The learned greedy policy as a policy of the model (what the agent does in every state,
/// aliasing included).
pub fn model_policy(mc: &McControl) -> Vec<usize> {
    (0..MODEL_STATES)
        .map(|i| match BlackjackModel::obs_of(i) {
            Some((o, _)) if !(o.usable_ace && o.player_sum < 12) => mc.greedy(o),
            _ => 0,
        })
        .collect()
}

/// Every state the player acts in, in the order of the tables: without a usable ace (sums 4 to
/// 21) then with one (12 to 21, the least a soft hand can be), each sum against dealer cards 1
/// to 10.
fn acting_states() -> impl Iterator<Item = BlackjackObs> {
    [false, true].into_iter().flat_map(|ace| {
        let lo = if ace { 12 } else { 4 };
        (lo..=21u8).flat_map(move |s| {
            (1..=10u8).map(move |d| BlackjackObs {
                player_sum: s,
                dealer_showing: d,
                usable_ace: ace,
            })
        })
    })
}

/// The 200 decision states with sums 12..=21 (not the natural split), as (obs, model index).
pub fn decision_states() -> Vec<(BlackjackObs, usize)> {
    acting_states()
        .filter(|o| o.player_sum >= 12)
        .filter_map(|o| BlackjackModel::index(o, false).map(|i| (o, i)))
        .collect()
}

/// How many of the 200 decision states a policy gets right (a tie counts either way).
pub fn agreement(policy: &[usize], r: &Reference) -> usize {
    decision_states()
        .iter()
        .filter(|&&(_, i)| policy[i] == r.policy[i] || r.gap[i] < 1e-12)
        .count()
}

/// The numbers the two value heat maps draw, one row per state the player acts in (sums 4 to 21
/// without a usable ace, 12 to 21 with one): the corrected loop's `max_a Q` on seed 0 and the
/// exact `V*` of the same state.
fn seed0_values(corrected: &McRun, r: &Reference) -> Table {
    let mut table = Table::new(
        "seed0_values",
        &[
            "usable_ace",
            "player_sum",
            "dealer_showing",
            "corrected_max_q",
            "optimal_v",
        ],
    );
    for o in acting_states() {
        let optimal = BlackjackModel::index(o, false).map_or(0.0, |i| r.v[i]);
        table.push(vec![
            usize::from(o.usable_ace).into(),
            usize::from(o.player_sum).into(),
            usize::from(o.dealer_showing).into(),
            corrected.mc.value(o).into(),
            optimal.into(),
        ]);
    }
    table
}

fn panel(
    title: &str,
    ace: bool,
    cell: impl Fn(BlackjackObs) -> (f64, String),
    lo: f64,
    hi: f64,
) -> HeatPanel {
    // Without a usable ace the player also acts on sums 4 to 11, where the faithful loop's
    // indexing aliases rows: the figure shows them. With a usable ace the sum is at least 12.
    let low = if ace { 12 } else { 4 };
    let sums: Vec<u8> = (low..=21u8).rev().collect();
    let mut values = Vec::new();
    let mut labels = Vec::new();
    for &s in &sums {
        let (mut vr, mut lr) = (Vec::new(), Vec::new());
        for d in 1..=10u8 {
            let (v, l) = cell(BlackjackObs {
                player_sum: s,
                dealer_showing: d,
                usable_ace: ace,
            });
            vr.push(v);
            lr.push(l);
        }
        values.push(vr);
        labels.push(lr);
    }
    HeatPanel {
        title: title.to_string(),
        x_ticks: (1..=10)
            .map(|d| if d == 1 { "A".into() } else { d.to_string() })
            .collect(),
        y_ticks: sums.iter().map(|s| s.to_string()).collect(),
        values,
        labels,
        low: lo,
        high: hi,
    }
}

fn action_cell(a: usize) -> (f64, String) {
    (
        if a == 1 { 0.8 } else { 0.2 },
        if a == 1 { "H".into() } else { "S".into() },
    )
}

/// What one indexing keeps of its runs as they arrive: the per-seed numbers of the summary,
/// the learning curves folded into their bands, and seed 0's run.
struct Kept {
    rets: Vec<f64>,
    agrees: Vec<f64>,
    low: Vec<f64>,
    last: Vec<f64>,
    bands: stats::CurveBands,
    seed0: Option<McRun>,
}

impl Kept {
    fn new() -> Result<Kept> {
        Ok(Kept {
            rets: Vec::new(),
            agrees: Vec::new(),
            low: Vec::new(),
            last: Vec::new(),
            bands: stats::CurveBands::new()?,
            seed0: None,
        })
    }
}

/// Runs 13.6.1.
pub fn run(ctx: &Ctx) -> Result<Report> {
    let mut cfg = match ctx.scale {
        Scale::Full => CONFIG,
        Scale::Smoke => SMOKE,
    };
    cfg.seeds = ctx.seed_count(cfg.seeds)?;
    let mut report = Report::new("13.6.1", "Monte-Carlo control on Blackjack-v1");
    let r = reference()?;
    let eps_opt = exact::evaluate_stochastic(
        &r.model.mdp,
        &epsilon_soft_probs(&r.policy, 2, cfg.epsilon),
        1.0,
    )?;
    let eps_optimal_return = start_value(&eps_opt);

    let variants = [
        (Indexing::Faithful, "faithful"),
        (Indexing::Corrected, "corrected"),
    ];

    let mut policy_csv = Table::new(
        "policy",
        &[
            "variant",
            "usable_ace",
            "player_sum",
            "dealer_showing",
            "action",
        ],
    );
    let write_policy = |t: &mut Table, name: &str, act: &dyn Fn(BlackjackObs, usize) -> usize| {
        for o in acting_states() {
            if let Some(i) = BlackjackModel::index(o, false) {
                t.push(vec![
                    name.into(),
                    usize::from(o.usable_ace).into(),
                    usize::from(o.player_sum).into(),
                    usize::from(o.dealer_showing).into(),
                    act(o, i).into(),
                ]);
            }
        }
    };
    let mut per_seed = Table::new(
        "per_seed",
        &[
            "variant",
            "seed",
            "expected_return_exact",
            "agreement_of_200",
            "low_sum_updates",
            "last_curve_point",
        ],
    );
    // Each run is reduced to its per-seed numbers and folded into the curve's bands as it
    // arrives; only seed 0's run is kept whole (its policy and curve are drawn).
    let mut kept: Vec<Kept> = variants
        .iter()
        .map(|_| Kept::new())
        .collect::<Result<_>>()?;
    seeds::Grid::new("13.6.1", ctx.seed, &variants, cfg.seeds).run(
        |&(ix, _), r| train(&cfg, ix, r.seed),
        |&(_, name), at, run| {
            let k = &mut kept[at.variant];
            let pol = model_policy(&run.mc);
            let v = exact::evaluate_deterministic(&r.model.mdp, &pol, 1.0)?;
            let ret = start_value(&v);
            let ag = agreement(&pol, &r);
            let tail = stats::mean(&run.curve[run.curve.len().saturating_sub(10)..]);
            per_seed.push(vec![
                name.into(),
                (at.seed as usize).into(),
                ret.into(),
                ag.into(),
                (run.mc.low_sum_updates as usize).into(),
                (*run.curve.last().unwrap_or(&0.0)).into(),
            ]);
            k.rets.push(ret);
            k.agrees.push(ag as f64);
            k.low.push(run.mc.low_sum_updates as f64);
            k.last.push(tail);
            k.bands.push(&run.curve)?;
            if k.seed0.is_none() {
                k.seed0 = Some(run);
            }
            Ok(())
        },
    )?;
    let mut vjson = serde_json::Map::new();
    let mut md_rows = Vec::new();
    let mut seed0_policies = Vec::new();
    let mut bands = Vec::new();
    let mut seed0_runs: Vec<McRun> = Vec::new();
    for (vi, (&(_, name), k)) in variants.iter().zip(kept).enumerate() {
        let Kept {
            rets,
            agrees,
            low,
            last,
            bands: b,
            seed0,
        } = k;
        bands.push(b.finish()?);
        let s0 = seed0.ok_or_else(|| Error::InvalidConfig {
            field: "seeds",
            reason: "at least one seed is needed".into(),
        })?;
        let pol0 = model_policy(&s0.mc);
        write_policy(&mut policy_csv, name, &|_, i| pol0[i]);
        let (rets_s, agrees_s, last_s) = (
            SeedStat::of(&rets),
            SeedStat::of(&agrees),
            SeedStat::of(&last),
        );
        vjson.insert(
            name.into(),
            json!({
                "seed0": {
                    "expected_return_exact": rets[0],
                    "agreement_of_200": agrees[0],
                    "low_sum_updates": s0.mc.low_sum_updates,
                    "low_sum_updates_aliased": if vi == 0 { s0.mc.low_sum_updates } else { 0 },
                    "policy_no_ace": (12..=21u8).map(|s| (1..=10u8).map(|d| s0.mc.greedy(BlackjackObs{player_sum: s, dealer_showing: d, usable_ace: false})).collect::<Vec<_>>()).collect::<Vec<_>>(),
                },
                "over_seeds": {
                    "expected_return_exact": rets_s.json(),
                    "agreement_of_200": agrees_s.json(),
                    "low_sum_updates": ci_json(&low),
                    "online_return_last_1000_episodes": last_s.json(),
                },
            }),
        );
        md_rows.push(vec![
            format!("`{name}`"),
            format!("{:.4}", rets[0]),
            rets_s.md(4),
            format!("{}", agrees[0]),
            agrees_s.md(1),
            if vi == 0 {
                format!("{}", s0.mc.low_sum_updates)
            } else {
                "0".into()
            },
            last_s.md(4),
        ]);
        seed0_policies.push(pol0);
        seed0_runs.push(s0);
    }
    write_policy(&mut policy_csv, "optimal", &|_, i| r.policy[i]);
    md_rows.push(vec![
        "optimal (DP)".into(),
        format!("{:.4}", r.optimal_return),
        "exact".into(),
        "200".into(),
        "".into(),
        "".into(),
        format!("{eps_optimal_return:.4} (exact, ε-greedy)"),
    ]);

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
    for k in 0..bands[0].len() {
        let mut row = vec![Cell::from(k * cfg.every), seed0_runs[0].curve[k].into()];
        row.extend(interval_cells(&bands[0][k]));
        row.extend(interval_cells(&bands[1][k]));
        curves.push(row);
    }

    report.scalar("config", cfg);
    report.scalar(
        "chapter_claim",
        "near-optimal policy (hit below ~17, stick above)",
    );
    report.scalar("variants", vjson);
    report.scalar(
        "exact",
        json!({
            "optimal_return_from_deal": r.optimal_return,
            "epsilon_greedy_optimal_return": eps_optimal_return,
            "optimal_policy_no_ace": (12..=21u8).map(|s| (1..=10u8).map(|d| r.policy[BlackjackModel::index(BlackjackObs{player_sum: s, dealer_showing: d, usable_ace: false}, false).unwrap_or(0)]).collect::<Vec<_>>()).collect::<Vec<_>>(),
            "optimal_policy_usable_ace": (12..=21u8).map(|s| (1..=10u8).map(|d| r.policy[BlackjackModel::index(BlackjackObs{player_sum: s, dealer_showing: d, usable_ace: true}, false).unwrap_or(0)]).collect::<Vec<_>>()).collect::<Vec<_>>(),
            "decision_states_with_tied_actions": decision_states().iter().filter(|&&(_, i)| r.gap[i] < 1e-12).count(),
        }),
    );
    report.table(policy_csv);
    report.table(per_seed);
    report.table(curves);
    report.table(seed0_values(&seed0_runs[1], &r));
    report.text(
        "results.md",
        markdown_table(
            &[
                "policy",
                "exact expected return, seed 0",
                "over seeds [95% CI]",
                "agrees with the optimum (of 200 states), seed 0",
                "over seeds",
                "updates aliased into other rows, seed 0",
                "online return, last 1000 episodes [95% CI]",
            ],
            &md_rows,
        ),
    );

    for ace in [false, true] {
        let tag = if ace { "usable_ace" } else { "no_ace" };
        let ace_name = if ace { "usable ace" } else { "no usable ace" };
        let panels = vec![
            panel(
                "faithful (seed 0)",
                ace,
                |o| action_cell(seed0_runs[0].mc.greedy(o)),
                0.0,
                1.0,
            ),
            panel(
                "corrected (seed 0)",
                ace,
                |o| action_cell(seed0_runs[1].mc.greedy(o)),
                0.0,
                1.0,
            ),
            panel(
                "optimal (DP)",
                ace,
                |o| action_cell(BlackjackModel::index(o, false).map_or(0, |i| r.policy[i])),
                0.0,
                1.0,
            ),
        ];
        report.figure(
            &format!("policy_{tag}"),
            &format!("Greedy policies with {ace_name}: H hit, S stick; rows player sum, columns dealer card."),
            plot::heatmaps(&format!("Blackjack policy, {ace_name}"), "dealer showing", "player sum", &panels)?,
        );
        let vpanels = vec![
            panel(
                "corrected, max Q (seed 0)",
                ace,
                |o| {
                    let v = seed0_runs[1].mc.value(o);
                    (v, format!("{v:.2}"))
                },
                -1.0,
                1.0,
            ),
            panel(
                "optimal V* (DP)",
                ace,
                |o| {
                    let v = BlackjackModel::index(o, false).map_or(0.0, |i| r.v[i]);
                    (v, format!("{v:.2}"))
                },
                -1.0,
                1.0,
            ),
        ];
        report.figure(
            &format!("values_{tag}"),
            &format!("State values with {ace_name}: learned max Q beside the exact V*."),
            plot::heatmaps(
                &format!("Blackjack values, {ace_name}"),
                "dealer showing",
                "player sum",
                &vpanels,
            )?,
        );
    }
    // The bands past the chapter's placeholder at episode 0 (each step's band depends on that
    // step's values only, so these are the bands of the curves without their first point).
    let skip_first = |b: &[stats::Interval]| b[1.min(b.len())..].to_vec();
    let x1 = |k: usize| ((k + 1) * cfg.every) as f64;
    let n_points = bands[0].len().saturating_sub(1);
    report.figure(
        "learning_curve",
        "Mean return of the last 100 episodes, every 100 episodes: seed 0 (faithful) and the mean over seeds with 95% bands.",
        plot::line_chart(
            &format!("MC control on Blackjack-v1, {} seeds", cfg.seeds),
            "episode",
            "average return (last 100 episodes)",
            &[
                line_series("faithful, seed 0", &seed0_runs[0].curve[1..], x1),
                bands_series("faithful, mean", &skip_first(&bands[0]), x1),
                bands_series("corrected, mean", &skip_first(&bands[1]), x1),
                line_series("ε-greedy optimum (exact)", &vec![eps_optimal_return; n_points], x1),
                line_series("greedy optimum (exact)", &vec![r.optimal_return; n_points], x1),
            ],
            false,
        )?,
    );
    Ok(report)
}

/// One row of `policy.csv`: the observation and the action (1 hit, 0 stick).
fn policy_rows(t: &CsvTable, variant: &str) -> Result<Vec<(BlackjackObs, usize)>> {
    let t = t.filter("variant", variant)?;
    let (ace, sum, dealer, action) = (
        t.f64s("usable_ace")?,
        t.f64s("player_sum")?,
        t.f64s("dealer_showing")?,
        t.f64s("action")?,
    );
    Ok((0..t.rows.len())
        .map(|i| {
            (
                BlackjackObs {
                    player_sum: sum[i] as u8,
                    dealer_showing: dealer[i] as u8,
                    usable_ace: ace[i] == 1.0,
                },
                action[i] as usize,
            )
        })
        .collect())
}

/// The optimal action of a decision state from the summary's `optimal_policy_*` tables
/// (rows player sum 12..=21, columns dealer card 1..=10).
fn summary_action(s: &Section, ace: bool, sum: u8, dealer: u8) -> Result<usize> {
    let table = if ace {
        "exact.optimal_policy_usable_ace"
    } else {
        "exact.optimal_policy_no_ace"
    };
    s.json(table)?
        .get(usize::from(sum - 12))
        .and_then(|row| row.get(usize::from(dealer - 1)))
        .and_then(serde_json::Value::as_u64)
        .map(|a| a as usize)
        .ok_or_else(|| Error::format(format!("summary of 13.6.1: {table}"), "not a 10 × 10 table"))
}

/// The basic strategy as the page states it (1 hit, 0 stick): with no usable ace, stick on 17
/// or more, on 13–16 against a dealer 2–6 and on 12 against 4–6; with a usable ace, hit soft 17
/// or less and stick on soft 18 unless the dealer shows 9, 10 or an ace.
fn stated_basic_strategy(ace: bool, sum: u8, dealer: u8) -> usize {
    let stick = if ace {
        sum >= 19 || (sum == 18 && (2..=8).contains(&dealer))
    } else {
        sum >= 17
            || ((13..=16).contains(&sum) && (2..=6).contains(&dealer))
            || (sum == 12 && (4..=6).contains(&dealer))
    };
    usize::from(!stick)
}

/// How many cents per unit bet the page allows "near-optimal" to lose beyond the optimum.
const NEAR_OPTIMAL_CENTS: f64 = 2.0;

/// The multiple of the optimum's loss that the page says the faithful loop's loss exceeds.
const LOSS_MULTIPLE: f64 = 3.0;

/// How closely the committed optimum must match a fresh solve of the model: the solve is
/// exact dynamic programming on an acyclic game, so only floating-point rounding separates
/// the two.
const OPTIMUM_TOLERANCE: f64 = 1e-12;

/// The values and claims of the 13.6.1 page, from the committed per-seed table, seed 0's
/// policies and the summary's exact optimum. The action-value gaps of the decision states are
/// not among the committed files; they come from the exact model (`reference`, a few
/// milliseconds of dynamic programming), checked against the committed optimum first.
pub fn derive(s: &Section) -> Result<Derived> {
    use super::common::{exact as exact_value, seed_count, seed_mean};
    use crate::report::claims::{Check, Claims, Rel};
    use crate::report::values::Value;
    let mut values = s.config_values();
    let opt = s.number("exact.optimal_return_from_deal")?;
    // The committed optimum must be the model's: a claim (optimum_recomputed) checks it.
    let r = reference()?;
    let env = |name: &str, x: f64| Value::number(name, x, "", "Blackjack-v1 (Gymnasium 1.2.3)", 0);
    // The aliasing, read off the faithful row function: the sums below the table's first row
    // and the sums of 12..=21 whose row they share.
    let faithful_row = |sum: u8| Indexing::Faithful.row(sum);
    let first_row_sum = (4..=21u8)
        .find(|&s| faithful_row(s) == 0 && s >= 12)
        .unwrap_or(12);
    let low_sums: Vec<u8> = (4..first_row_sum).collect();
    let alias_of = |sum: u8| (first_row_sum..=21).find(|&t| faithful_row(t) == faithful_row(sum));
    let aliases: Vec<Option<u8>> = low_sums.iter().map(|&s| alias_of(s)).collect();
    let example = 8u8;
    let curves = s.table("curves")?;
    let episodes_col = curves.f64s("episode")?;
    let every = episodes_col.get(1).copied().unwrap_or(f64::NAN) - episodes_col[0];
    values.extend([
        env("env.min_sum", 4.0),
        env("env.max_sum", 21.0),
        env("env.dealer_stands_on", 17.0),
        env("env.natural_payout", 1.0),
        Value::number(
            "table.rows",
            Indexing::Faithful.rows() as f64,
            "rows",
            "player rows of the chapter's table",
            0,
        ),
        Value::number(
            "table.first_sum",
            f64::from(first_row_sum),
            "",
            "player sum of the chapter's first row (`player_sum - 12` = 0)",
            0,
        ),
        Value::number(
            "quirk.last_low_sum",
            f64::from(first_row_sum - 1),
            "",
            "largest sum below the table's first row",
            0,
        ),
        Value::number(
            "quirk.first_alias",
            aliases
                .first()
                .copied()
                .flatten()
                .map_or(f64::NAN, f64::from),
            "",
            "the row the smallest sum shares under the faithful indexing",
            0,
        ),
        Value::number(
            "quirk.example_sum",
            f64::from(example),
            "",
            "an example of an aliased sum",
            0,
        ),
        Value::number(
            "quirk.example_alias",
            alias_of(example).map_or(f64::NAN, f64::from),
            "",
            "the row the example sum shares under the faithful indexing",
            0,
        ),
        Value::number(
            "curve.every",
            every,
            "episodes",
            "the learning curve's window and interval (curves.csv)",
            0,
        ),
    ]);

    let per_seed = s.table("per_seed")?;
    let (fa, co) = (
        per_seed.filter("variant", "faithful")?,
        per_seed.filter("variant", "corrected")?,
    );
    let (fa_ret, co_ret) = (
        fa.f64s("expected_return_exact")?,
        co.f64s("expected_return_exact")?,
    );
    let (fa_agree, co_agree) = (fa.f64s("agreement_of_200")?, co.f64s("agreement_of_200")?);
    let fa_low = fa.f64s("low_sum_updates")?;
    let decisions = decision_states();
    let n_decisions = decisions.len();

    // Seed 0's policies against the optimum, with the exact gaps between the two actions.
    let policy = s.table("policy")?;
    let (fa0, co0) = (
        policy_rows(policy, "faithful")?,
        policy_rows(policy, "corrected")?,
    );
    let model_index = |o: BlackjackObs| {
        BlackjackModel::index(o, false)
            .ok_or_else(|| Error::format("results/13.6.1/policy.csv", format!("{o:?}")))
    };
    let decision_rows = |rows: &[(BlackjackObs, usize)]| -> Vec<(BlackjackObs, usize)> {
        rows.iter()
            .copied()
            .filter(|(o, _)| o.player_sum >= first_row_sum)
            .collect()
    };
    let mut wrong_gaps = Vec::new();
    let mut wrong_ace = 0usize;
    for &(o, a) in &decision_rows(&co0) {
        let i = model_index(o)?;
        if a != summary_action(s, o.usable_ace, o.player_sum, o.dealer_showing)? {
            wrong_gaps.push(r.gap[i]);
            wrong_ace += usize::from(o.usable_ace);
        }
    }
    let all_gaps: Vec<f64> = decisions.iter().map(|&(_, i)| r.gap[i]).collect();
    let (wrong_median, all_median) = (stats::median(&wrong_gaps), stats::median(&all_gaps));
    let wrong_max = wrong_gaps.iter().copied().fold(0.0, f64::max);
    // What the chapter prints: the no-ace rows 12..=21.
    let printed_ok = |rows: &[(BlackjackObs, usize)]| -> Result<usize> {
        let mut k = 0;
        for &(o, a) in rows.iter().filter(|(o, _)| !o.usable_ace) {
            if a == summary_action(s, false, o.player_sum, o.dealer_showing)? {
                k += 1;
            }
        }
        Ok(k)
    };
    let printed = decision_rows(&fa0)
        .iter()
        .filter(|(o, _)| !o.usable_ace)
        .count();
    let fa_printed_ok = printed_ok(&decision_rows(&fa0))?;
    // The low hard sums on seed 0 (faithful): where the agent sticks and the optimum hits.
    let low_hard: Vec<(BlackjackObs, usize)> = fa0
        .iter()
        .copied()
        .filter(|(o, _)| !o.usable_ace && o.player_sum < first_row_sum)
        .collect();
    let mut low_stick_vs_hit = 0usize;
    for &(o, a) in &low_hard {
        if a == 0 && r.policy[model_index(o)?] == 1 {
            low_stick_vs_hit += 1;
        }
    }
    // The chapter's rule and the stated basic strategy against the exact tables.
    let mut basic_ok = 0usize;
    for &(o, _) in &decisions {
        let exact_a = summary_action(s, o.usable_ace, o.player_sum, o.dealer_showing)?;
        basic_ok += usize::from(
            exact_a == stated_basic_strategy(o.usable_ace, o.player_sum, o.dealer_showing),
        );
    }
    let mut rule_cards = Vec::new();
    for d in 1..=10u8 {
        let mut all_ok = true;
        for sum in first_row_sum..=21 {
            all_ok &= summary_action(s, false, sum, d)? == usize::from(sum < 17);
        }
        if all_ok {
            rule_cards.push(d);
        }
    }

    let optimum_loss_cents = -100.0 * opt;
    let co_mean = stats::mean(&co_ret);
    values.extend([
        exact_value("exact.optimal_return", opt, "return", 4),
        exact_value("exact.optimal_loss_cents", optimum_loss_cents, "cents", 1),
        exact_value(
            "exact.eps_greedy_return",
            s.number("exact.epsilon_greedy_optimal_return")?,
            "return",
            4,
        ),
        Value::count(
            "exact.decision_states",
            n_decisions as u64,
            "states",
            "decision states with sums 12 to 21 (Blackjack model)",
        ),
        seed_mean("faithful.expected_return", &fa_ret, "return", 4),
        seed_mean("corrected.expected_return", &co_ret, "return", 4),
        Value::number(
            "corrected.gap_cents",
            100.0 * (opt - co_mean),
            "cents",
            "the exact optimum minus the mean over seeds, per unit bet",
            1,
        ),
        Value::number(
            "margin.near_optimal_cents",
            NEAR_OPTIMAL_CENTS,
            "cents",
            "the margin of \"near-optimal\", fixed before the claim was tested",
            0,
        ),
        seed_mean("faithful.agreement", &fa_agree, "states", 1),
        seed_mean("corrected.agreement", &co_agree, "states", 1),
        Value::number(
            "agreement.difference",
            stats::mean(&co_agree) - stats::mean(&fa_agree),
            "states",
            "corrected minus faithful, mean over seeds",
            1,
        ),
        seed_mean("faithful.low_sum_updates", &fa_low, "updates", 0),
        Value::number(
            "faithful.seed0_aliased",
            s.number("variants.faithful.seed0.low_sum_updates_aliased")?,
            "updates",
            "updates of sums below 12 written into another sum's row, seed 0",
            0,
        ),
        seed_count(
            "corrected.seed0_wrong",
            wrong_gaps.len(),
            n_decisions,
            "states",
        ),
        seed_count(
            "corrected.seed0_wrong_ace",
            wrong_ace,
            wrong_gaps.len(),
            "states",
        ),
        Value::number(
            "corrected.seed0_wrong_gap_median",
            wrong_median,
            "return",
            "median of |Q*(s, stick) − Q*(s, hit)| over the decision states seed 0 gets wrong",
            2,
        ),
        Value::number(
            "corrected.seed0_wrong_gap_max",
            wrong_max,
            "return",
            "largest |Q*(s, stick) − Q*(s, hit)| over the decision states seed 0 gets wrong",
            2,
        ),
        Value::number(
            "exact.gap_median",
            all_median,
            "return",
            "median of |Q*(s, stick) − Q*(s, hit)| over all decision states",
            2,
        ),
        seed_count(
            "faithful.seed0_printed_ok",
            fa_printed_ok,
            printed,
            "entries",
        ),
        seed_count(
            "faithful.seed0_low_sticks",
            low_stick_vs_hit,
            low_hard.len(),
            "states",
        ),
    ]);

    values.push(super::common::detectable_difference(
        "corrected_vs_faithful.agreement",
        &co_agree,
        &fa_agree,
        true,
        "states",
        1,
    ));
    values.extend(super::common::power_settings());
    // Seed 0's policies and the optimum as policy.csv holds them, by (usable ace, sum, card).
    let optimal0 = policy_rows(policy, "optimal")?;
    let lookup =
        |rows: &[(BlackjackObs, usize)]| -> std::collections::BTreeMap<(bool, u8, u8), usize> {
            rows.iter()
                .map(|&(o, a)| ((o.usable_ace, o.player_sum, o.dealer_showing), a))
                .collect()
        };
    let (fa_at, op_at) = (lookup(&fa0), lookup(&optimal0));
    let hard = |m: &std::collections::BTreeMap<(bool, u8, u8), usize>, sum: u8, d: u8| {
        m.get(&(false, sum, d)).copied()
    };
    let cards = 1..=10u8;
    // Every hard low-sum state whose faithful action is that of the row it is stored in.
    let low_states: Vec<(u8, u8)> = low_sums
        .iter()
        .flat_map(|&sum| cards.clone().map(move |d| (sum, d)))
        .collect();
    let follows_alias = low_states
        .iter()
        .filter(|&&(sum, d)| {
            alias_of(sum) == Some(sum + 10)
                && hard(&fa_at, sum, d).is_some()
                && hard(&fa_at, sum, d) == hard(&fa_at, sum + 10, d)
        })
        .count();
    let optimum_hits_low = low_states
        .iter()
        .filter(|&&(sum, d)| hard(&op_at, sum, d) == Some(1))
        .count();
    let example_alias = alias_of(example).unwrap_or(example);
    let example_sticks = cards
        .clone()
        .filter(|&d| {
            hard(&fa_at, example, d) == Some(0) && hard(&op_at, example_alias, d) == Some(0)
        })
        .count();
    // The chapter's rule (hit below 17) against the optimum, dealer card by dealer card, and
    // the optimum's hard sticking sums against a weak dealer card.
    let strong = |d: u8| d == 1 || d >= 7;
    let rule_where_strong = cards
        .clone()
        .filter(|&d| rule_cards.contains(&d) == strong(d))
        .count();
    let mut weak_ok = 0usize;
    let weak: Vec<(u8, u8)> = (first_row_sum..=21)
        .flat_map(|sum| (2..=6u8).map(move |d| (sum, d)))
        .collect();
    for &(sum, d) in &weak {
        let sticks = sum >= 13 || (sum == 12 && (4..=6).contains(&d));
        weak_ok += usize::from(summary_action(s, false, sum, d)? == usize::from(!sticks));
    }
    let aliased0 = s.number("variants.faithful.seed0.low_sum_updates_aliased")?;
    values.extend([
        seed_count(
            "faithful.seed0_follows_alias",
            follows_alias,
            low_states.len(),
            "states",
        ),
        seed_count(
            "exact.low_hits",
            optimum_hits_low,
            low_states.len(),
            "states",
        ),
        Value::number(
            "threshold.loss_multiple",
            LOSS_MULTIPLE,
            "",
            "the multiple of the optimum's loss the faithful loop's is said to exceed",
            0,
        ),
        Value::number(
            "check.optimum_tolerance_log10",
            OPTIMUM_TOLERANCE.log10().round(),
            "",
            "agreement asked between the committed optimum and a fresh solve of the model, as a power of ten",
            0,
        ),
    ]);

    let mut c = Claims::new(&values);
    let all = |k: usize, n: usize| Check::Count {
        k: k as u64,
        n: n as u64,
        at_least: n as u64,
        at_most: n as u64,
    };
    let most = |k: usize, n: usize| Check::Count {
        k: k as u64,
        n: n as u64,
        at_least: n as u64 / 2 + 1,
        at_most: n as u64,
    };
    c.check("aliasing", all(follows_alias, low_states.len()));
    c.check("basic_strategy", all(basic_ok, n_decisions));
    c.check(
        "optimum_recomputed",
        Check::Exact {
            value: opt,
            reference: r.optimal_return,
            tol: OPTIMUM_TOLERANCE,
        },
    );
    c.check(
        "optimum_loses",
        Check::Compare {
            left: opt,
            rel: Rel::Less,
            right: 0.0,
        },
    );
    c.check(
        "corrected_near_optimal",
        Check::Above {
            a: co_ret.clone(),
            reference: opt - NEAR_OPTIMAL_CENTS / 100.0,
        },
    );
    c.check(
        "wrong_states_gaps",
        Check::Compare {
            left: wrong_median,
            rel: Rel::Less,
            right: all_median,
        },
    );
    c.check(
        "wrong_states_not_all_close",
        Check::Compare {
            left: wrong_max,
            rel: Rel::Greater,
            right: all_median,
        },
    );
    c.check("wrong_states_ace", most(wrong_ace, wrong_gaps.len()));
    c.check(
        "faithful_loses",
        Check::Below {
            a: fa_ret.clone(),
            reference: LOSS_MULTIPLE * opt,
        },
    );
    c.check(
        "faithful_aliased_updates",
        Check::Count {
            k: aliased0 as u64,
            n: fa_low[0] as u64,
            at_least: fa_low[0] as u64,
            at_most: fa_low[0] as u64,
        },
    );
    c.check(
        "faithful_sticks_low",
        all(example_sticks, cards.clone().count()),
    );
    c.check("optimum_hits_low", all(optimum_hits_low, low_states.len()));
    c.check(
        "faithful_agreement",
        Check::Greater {
            a: co_agree.clone(),
            b: fa_agree.clone(),
            shift: 0.0,
            paired: true,
        },
    );
    // "would have looked near-optimal": most of the printed entries optimal.
    c.check("faithful_printed", most(fa_printed_ok, printed));
    c.check("chapter_rule", all(rule_where_strong, cards.count()));
    c.check("weak_dealer_sticks", all(weak_ok, weak.len()));
    let claims = c.finish()?;
    Ok(Derived {
        values,
        claims,
        figures: Vec::new(),
    })
}
