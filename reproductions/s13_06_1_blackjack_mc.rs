//! 13.6.1: every-visit Monte-Carlo control with ε-greedy exploration on `Blackjack-v1`.
//!
//! `faithful` keeps the chapter's `player_sum - 12` indexing, under which the sums 4..=11 write
//! into the rows of 14..=21 (NumPy's negative indexing) and act on them; `corrected` gives every
//! sum its own row. Beyond the chapter: the exact optimal policy and values by dynamic
//! programming over Blackjack's model (infinite deck, `sab=True`), each learned policy's
//! expected return evaluated exactly, and its agreement with the optimum state by state.

use super::common::{band_series, ci, ci_json, fmt_ci, line_series, markdown_table};
use super::{Ctx, Scale};
use crate::env::blackjack::{Blackjack, BlackjackModel, BlackjackObs, MODEL_STATES};
use crate::mdp::{dp, exact};
use crate::report::plot::{self, HeatPanel};
use crate::report::{Cell, Report, Table};
use crate::tabular::control::epsilon_soft_probs;
use crate::tabular::mc::{Indexing, McControl};
use crate::{Error, Result, rng, seeds, stats};
use serde_json::json;

/// The chapter's settings for 13.6.1, plus the multi-seed setting.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Config {
    /// Episodes per run (100,000).
    pub episodes: usize,
    /// Constant ε (0.1).
    pub epsilon: f64,
    /// Discount γ (1).
    pub gamma: f64,
    /// The learning curve records the mean return of the last this many episodes, every this
    /// many episodes (100).
    pub every: usize,
    /// Runs for the statistics.
    pub seeds: usize,
}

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

/// The 200 decision states with sums 12..=21 (not the natural split), as (obs, model index).
pub fn decision_states() -> Vec<(BlackjackObs, usize)> {
    let mut out = Vec::new();
    for ace in [false, true] {
        for s in 12..=21u8 {
            for d in 1..=10u8 {
                let o = BlackjackObs {
                    player_sum: s,
                    dealer_showing: d,
                    usable_ace: ace,
                };
                if let Some(i) = BlackjackModel::index(o, false) {
                    out.push((o, i));
                }
            }
        }
    }
    out
}

/// How many of the 200 decision states a policy gets right (a tie counts either way).
pub fn agreement(policy: &[usize], r: &Reference) -> usize {
    decision_states()
        .iter()
        .filter(|&&(_, i)| policy[i] == r.policy[i] || r.gap[i] < 1e-12)
        .count()
}

fn panel(
    title: &str,
    ace: bool,
    cell: impl Fn(BlackjackObs) -> (f64, String),
    lo: f64,
    hi: f64,
) -> HeatPanel {
    let sums: Vec<u8> = (12..=21u8).rev().collect();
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
    let mut runs = Vec::new();
    for &(ix, name) in &variants {
        let pb = crate::progress::bar(cfg.seeds as u64, name);
        runs.push(seeds::run_parallel(
            ctx.seed,
            cfg.seeds,
            |_, s| train(&cfg, ix, s),
            || pb.inc(1),
        )?);
        pb.finish_and_clear();
    }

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
        for ace in [false, true] {
            let lo = if ace { 12 } else { 4 };
            for s in lo..=21u8 {
                for d in 1..=10u8 {
                    let o = BlackjackObs {
                        player_sum: s,
                        dealer_showing: d,
                        usable_ace: ace,
                    };
                    if let Some(i) = BlackjackModel::index(o, false) {
                        t.push(vec![
                            name.into(),
                            usize::from(ace).into(),
                            usize::from(s).into(),
                            usize::from(d).into(),
                            act(o, i).into(),
                        ]);
                    }
                }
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
    let mut vjson = serde_json::Map::new();
    let mut md_rows = Vec::new();
    let mut seed0_policies = Vec::new();
    for (vi, &(_, name)) in variants.iter().enumerate() {
        let mut rets = Vec::new();
        let mut agrees = Vec::new();
        let mut low = Vec::new();
        let mut last = Vec::new();
        for (i, run) in runs[vi].iter().enumerate() {
            let pol = model_policy(&run.mc);
            let v = exact::evaluate_deterministic(&r.model.mdp, &pol, 1.0)?;
            let ret = start_value(&v);
            let ag = agreement(&pol, &r);
            let tail = stats::mean(&run.curve[run.curve.len().saturating_sub(10)..]);
            per_seed.push(vec![
                name.into(),
                (rng::run_seed(ctx.seed, i) as usize).into(),
                ret.into(),
                ag.into(),
                (run.mc.low_sum_updates as usize).into(),
                (*run.curve.last().unwrap_or(&0.0)).into(),
            ]);
            rets.push(ret);
            agrees.push(ag as f64);
            low.push(run.mc.low_sum_updates as f64);
            last.push(tail);
        }
        let s0 = &runs[vi][0];
        let pol0 = model_policy(&s0.mc);
        write_policy(&mut policy_csv, name, &|_, i| pol0[i]);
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
                    "expected_return_exact": ci_json(&rets, ctx.seed),
                    "agreement_of_200": ci_json(&agrees, ctx.seed),
                    "low_sum_updates": ci_json(&low, ctx.seed),
                    "online_return_last_1000_episodes": ci_json(&last, ctx.seed),
                },
            }),
        );
        md_rows.push(vec![
            format!("`{name}`"),
            format!("{:.4}", rets[0]),
            fmt_ci(&ci(&rets, ctx.seed), 4),
            format!("{}", agrees[0]),
            fmt_ci(&ci(&agrees, ctx.seed), 1),
            if vi == 0 {
                format!("{}", s0.mc.low_sum_updates)
            } else {
                "0".into()
            },
            fmt_ci(&ci(&last, ctx.seed), 4),
        ]);
        seed0_policies.push(pol0);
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
    let bands: Vec<Vec<stats::Interval>> = runs
        .iter()
        .map(|rs| stats::curve_bands(&rs.iter().map(|r| r.curve.clone()).collect::<Vec<_>>()))
        .collect();
    for k in 0..bands[0].len() {
        curves.push(vec![
            Cell::from(k * cfg.every),
            runs[0][0].curve[k].into(),
            bands[0][k].mean.into(),
            bands[0][k].low.into(),
            bands[0][k].high.into(),
            bands[1][k].mean.into(),
            bands[1][k].low.into(),
            bands[1][k].high.into(),
        ]);
    }

    report.scalar(
        "config",
        json!({"episodes": cfg.episodes, "epsilon": cfg.epsilon, "gamma": cfg.gamma, "seeds": cfg.seeds}),
    );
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
                |o| action_cell(runs[0][0].mc.greedy(o)),
                0.0,
                1.0,
            ),
            panel(
                "corrected (seed 0)",
                ace,
                |o| action_cell(runs[1][0].mc.greedy(o)),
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
                    let v = runs[1][0].mc.value(o);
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
    let skip_first =
        |rs: &[McRun]| -> Vec<Vec<f64>> { rs.iter().map(|r| r.curve[1..].to_vec()).collect() };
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
                line_series("faithful, seed 0", &runs[0][0].curve[1..], x1),
                band_series("faithful, mean", &skip_first(&runs[0]), x1),
                band_series("corrected, mean", &skip_first(&runs[1]), x1),
                line_series("ε-greedy optimum (exact)", &vec![eps_optimal_return; n_points], x1),
                line_series("greedy optimum (exact)", &vec![r.optimal_return; n_points], x1),
            ],
            false,
        )?,
    );
    Ok(report)
}
