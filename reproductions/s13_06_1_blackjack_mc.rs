//! 13.6.1: every-visit Monte-Carlo control with ε-greedy exploration on `Blackjack-v1`.
//!
//! `faithful` keeps the chapter's `player_sum - 12` indexing, under which the sums 4..=11 write
//! into the rows of 14..=21 (NumPy's negative indexing) and act on them; `corrected` gives every
//! sum its own row. Beyond the chapter: the exact optimal policy and values by dynamic
//! programming over Blackjack's model (infinite deck, `sab=True`), each learned policy's
//! expected return evaluated exactly, and its agreement with the optimum state by state.

use super::Scale;
use super::common::{bands_series, exact as exact_value, interval_cells, line_series};
use super::common::{seed_count, seed_mean};
use crate::env::blackjack::{Blackjack, BlackjackModel, BlackjackObs, MODEL_STATES};
use crate::mdp::{dp, exact};
use crate::pages::methods::{self, MethodRow};
use crate::pages::threshold;
use crate::report::claims::{Check, Claims, Rel};
use crate::report::plot::{self, HeatPanel};
use crate::report::values::Value;
use crate::report::{Cell, Report, Table};
use crate::results::Derived;
use crate::section::fold::{ByVariant, Kept};
use crate::section::{Data, Experiment, Reduction, Seeded, header, tables};
use crate::tabular::control::epsilon_soft_probs;
use crate::tabular::mc::{Indexing, McControl};
use crate::{Error, Result, rng, stats};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// The chapter's settings for 13.6.1, plus the multi-seed setting.
///
/// Serialized as the summary's `config`; settings marked `serde(skip)` are not part of it.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Config {
    /// Episodes per run (100,000).
    pub episodes: usize,
    /// Constant ε (0.1).
    pub epsilon: f64,
    /// Discount γ (1).
    pub gamma: f64,
    /// The learning curve records the mean return of the last this many episodes, every this
    /// many episodes (100).
    #[serde(skip, default = "chapter_every")]
    pub every: usize,
    /// Runs for the statistics.
    pub seeds: usize,
}

/// The chapter's curve interval, which the summary's `config` does not record.
fn chapter_every() -> usize {
    CONFIG.every
}

/// This section's rows of the 13.10.1 method table.
pub const METHODS: &[MethodRow] = &[
    row(
        "MC control (faithful)",
        "faithful.expected_return",
        "faithful_mean",
    ),
    row(
        "MC control (corrected)",
        "corrected.expected_return",
        "corrected_mean",
    ),
];

/// A variant's row of the method table: the learned policy's exact expected return against the
/// optimum, and the episodes its mean curve takes to reach −0.15.
#[rustfmt::skip]
const fn row(method: &'static str, value: &'static str, y: &'static str) -> MethodRow {
    let curve = threshold::Spec::mean_curve("curves", y, "100-episode mean return",
        threshold::Reach::AtLeast(-0.15));
    MethodRow::new(method, ["model-free", "none", "on-policy"],
        "expected return of the learned policy", value, curve.skip(1))
        .against(methods::Reference::value("exact.optimal_return", "optimal policy"))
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

/// The two loops, written in the `variant` column by their snake-case names.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Variant {
    /// The chapter's `player_sum - 12` rows, aliasing the sums below 12.
    Faithful,
    /// A row for every sum.
    Corrected,
}

impl Variant {
    /// The table indexing the variant trains with.
    pub fn indexing(self) -> Indexing {
        match self {
            Variant::Faithful => Indexing::Faithful,
            Variant::Corrected => Indexing::Corrected,
        }
    }
}
/// One training run.
#[derive(Debug, Clone, Serialize, Deserialize)]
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

/// One run's numbers: a row of `per_seed.csv`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Record {
    /// The learned greedy policy's exact expected return from the initial deal.
    pub expected_return_exact: f64,
    /// Decision states (of 200) where it acts as the optimum does.
    pub agreement_of_200: usize,
    /// Updates of sums below 12 (under the faithful indexing, written into other sums' rows).
    pub low_sum_updates: usize,
    /// The learning curve's last point.
    pub last_curve_point: f64,
}

/// The exact optimum of Blackjack's model: the summary's `exact`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
pub struct Exact {
    /// Decision states whose two actions are worth the same.
    pub decision_states_with_tied_actions: usize,
    /// The optimal policy's exact return from the deal, played ε-greedily.
    pub epsilon_greedy_optimal_return: f64,
    /// The optimal action (1 hit) without a usable ace: rows sums 12..=21, columns cards 1..=10.
    pub optimal_policy_no_ace: Vec<Vec<usize>>,
    /// The same with a usable ace.
    pub optimal_policy_usable_ace: Vec<Vec<usize>>,
    /// V* from the initial deal.
    pub optimal_return_from_deal: f64,
}

impl Exact {
    /// The optimal action of a decision state (sum 12..=21, card 1..=10).
    fn action(&self, ace: bool, sum: u8, dealer: u8) -> Result<usize> {
        let table = if ace {
            &self.optimal_policy_usable_ace
        } else {
            &self.optimal_policy_no_ace
        };
        usize::from(sum)
            .checked_sub(12)
            .and_then(|r| table.get(r))
            .and_then(|row| row.get(usize::from(dealer).wrapping_sub(1)))
            .copied()
            .ok_or_else(|| Error::format("summary of 13.6.1: exact", "not a 10 × 10 table"))
    }
}

/// The curve points the online tail averages (10 points of 100 episodes: the last 1000).
const TAIL_POINTS: usize = 10;

/// The summary's key for [`Online`].
const ONLINE: &str = "online_return_last_1000_episodes";

/// Each seed's online return over its last 1000 episodes (the mean of the curve's last ten
/// points), by variant: not a column of `per_seed.csv`, so the reduction writes it.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Online {
    /// The faithful loop's seeds.
    pub faithful: Vec<f64>,
    /// The corrected loop's seeds.
    pub corrected: Vec<f64>,
}

/// The table of seed 0's policies and the optimum.
const POLICY: &str = "policy";

/// One row of `policy.csv`: a policy's action (1 hit, 0 stick) in a state the player acts in.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
struct PolicyRow {
    variant: String,
    usable_ace: usize,
    player_sum: usize,
    dealer_showing: usize,
    action: usize,
}

/// 13.6.1 as an experiment of the section contract.
pub struct BlackjackMc;

impl Experiment for BlackjackMc {
    // Curves: the whole run; the reduction folds every seed's curve and keeps seed 0's run.
    header! {
        "13.6.1": "Every-visit Monte-Carlo control on Blackjack-v1, against the DP optimum";
        Config, Variant, Record, Curves = McRun, Exact, Reduction = Fold
    }
    const VARIANTS: &'static [Variant] = &[Variant::Faithful, Variant::Corrected];

    fn config(scale: Scale) -> Config {
        scale.pick(CONFIG, SMOKE)
    }
    fn run_seed(cfg: &Config, variant: Variant, seed: u64) -> Result<(Record, McRun)> {
        let run = train(cfg, variant.indexing(), seed)?;
        let r = reference()?;
        let pol = model_policy(&run.mc);
        let v = exact::evaluate_deterministic(&r.model.mdp, &pol, 1.0)?;
        let record = Record {
            expected_return_exact: start_value(&v),
            agreement_of_200: agreement(&pol, &r),
            low_sum_updates: run.mc.low_sum_updates as usize,
            last_curve_point: *run.curve.last().unwrap_or(&0.0),
        };
        Ok((record, run))
    }
    fn exact(cfg: &Config) -> Result<Exact> {
        let r = reference()?;
        let eps = exact::evaluate_stochastic(
            &r.model.mdp,
            &epsilon_soft_probs(&r.policy, 2, cfg.epsilon),
            1.0,
        )?;
        let table = |ace: bool| -> Vec<Vec<usize>> {
            (12..=21u8)
                .map(|s| {
                    (1..=10u8)
                        .map(|d| {
                            let o = BlackjackObs {
                                player_sum: s,
                                dealer_showing: d,
                                usable_ace: ace,
                            };
                            r.policy[BlackjackModel::index(o, false).unwrap_or(0)]
                        })
                        .collect()
                })
                .collect()
        };
        Ok(Exact {
            decision_states_with_tied_actions: decision_states()
                .iter()
                .filter(|&&(_, i)| r.gap[i] < 1e-12)
                .count(),
            epsilon_greedy_optimal_return: start_value(&eps),
            optimal_policy_no_ace: table(false),
            optimal_policy_usable_ace: table(true),
            optimal_return_from_deal: r.optimal_return,
        })
    }
    fn derive(d: &Data<'_, Self>) -> Result<Derived> {
        let r = reference()?;
        let policies = Policies::load(d)?;
        let mut values = setting_values(d)?;
        let facts = Facts::of(d, &r, &policies)?;
        values.extend(facts.values(d)?);
        let claims = facts.claims(d, &r, &values)?;
        Ok(Derived {
            values,
            claims,
            figures: Vec::new(),
        })
    }
}

/// The fold of 13.6.1's runs into its curves, seed 0's policies and values, and the figures:
/// each variant's curves folded into their bands, each seed's online tail, and seed 0's run,
/// whose policy and curve are drawn.
#[derive(Default)]
pub struct Fold(ByVariant<Variant, McRun, (stats::CurveBands, Vec<f64>)>);

impl Reduction<BlackjackMc> for Fold {
    fn add(&mut self, run: &Seeded<BlackjackMc>, r: McRun) -> Result<()> {
        let start = || Ok((stats::CurveBands::new()?, Vec::new()));
        self.0.add(run.variant, r, start, |(bands, tails), r| {
            tails.push(stats::mean(
                &r.curve[r.curve.len().saturating_sub(TAIL_POINTS)..],
            ));
            bands.push(&r.curve)
        })
    }

    fn finish(self, cfg: &Config, report: &mut Report) -> Result<()> {
        let r = reference()?;
        let (mut seed0, mut bands, mut tails) = (Vec::new(), Vec::new(), Vec::new());
        for Kept { first, fold, .. } in self.0.finish() {
            seed0.push(first);
            bands.push(fold.0.finish()?);
            tails.push(fold.1);
        }
        let ([fa, co], [fa_b, co_b], [fa_t, co_t]) = (&seed0[..], &bands[..], &tails[..]) else {
            return Err(Error::format("13.6.1", "a variant has no runs"));
        };
        let (pf, pc) = (model_policy(&fa.mc), model_policy(&co.mc));
        let mut policy = Vec::new();
        for (name, pol) in [
            ("faithful", &pf),
            ("corrected", &pc),
            ("optimal", &r.policy),
        ] {
            for o in acting_states() {
                if let Some(i) = BlackjackModel::index(o, false) {
                    policy.push(PolicyRow {
                        variant: name.into(),
                        usable_ace: usize::from(o.usable_ace),
                        player_sum: usize::from(o.player_sum),
                        dealer_showing: usize::from(o.dealer_showing),
                        action: pol[i],
                    });
                }
            }
        }
        report.table(tables::write(POLICY, &policy)?);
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
        for k in 0..fa_b.len() {
            let mut row = vec![Cell::from(k * cfg.every), fa.curve[k].into()];
            row.extend(interval_cells(&fa_b[k]));
            row.extend(interval_cells(&co_b[k]));
            curves.push(row);
        }
        report.table(curves);
        report.table(seed0_values(co, &r));
        report.scalar(
            ONLINE,
            Online {
                faithful: fa_t.clone(),
                corrected: co_t.clone(),
            },
        );
        policy_figures(fa, co, &r, report)?;
        let eps_return = BlackjackMc::exact(cfg)?.epsilon_greedy_optimal_return;
        learning_curve(cfg, fa, &bands, eps_return, r.optimal_return, report)
    }
}

/// The policy and value heat maps, without and with a usable ace.
fn policy_figures(fa: &McRun, co: &McRun, r: &Reference, report: &mut Report) -> Result<()> {
    let optimal = |o: BlackjackObs| BlackjackModel::index(o, false);
    for ace in [false, true] {
        let tag = if ace { "usable_ace" } else { "no_ace" };
        let ace_name = if ace { "usable ace" } else { "no usable ace" };
        let panels = vec![
            panel(
                "faithful (seed 0)",
                ace,
                |o| action_cell(fa.mc.greedy(o)),
                0.0,
                1.0,
            ),
            panel(
                "corrected (seed 0)",
                ace,
                |o| action_cell(co.mc.greedy(o)),
                0.0,
                1.0,
            ),
            panel(
                "optimal (DP)",
                ace,
                |o| action_cell(optimal(o).map_or(0, |i| r.policy[i])),
                0.0,
                1.0,
            ),
        ];
        report.figure(
            &format!("policy_{tag}"),
            &format!("Greedy policies with {ace_name}: H hit, S stick; rows player sum, columns dealer card."),
            plot::heatmaps(&format!("Blackjack policy, {ace_name}"), "dealer showing", "player sum", &panels)?,
        );
        let shown = |v: f64| (v, format!("{v:.2}"));
        let vpanels = vec![
            panel(
                "corrected, max Q (seed 0)",
                ace,
                |o| shown(co.mc.value(o)),
                -1.0,
                1.0,
            ),
            panel(
                "optimal V* (DP)",
                ace,
                |o| shown(optimal(o).map_or(0.0, |i| r.v[i])),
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
    Ok(())
}

/// Seed 0's faithful curve and both variants' mean curves with their bands, beside the two
/// exact optima.
fn learning_curve(
    cfg: &Config,
    fa: &McRun,
    bands: &[Vec<stats::Interval>],
    eps_return: f64,
    optimal_return: f64,
    report: &mut Report,
) -> Result<()> {
    // The bands past the chapter's placeholder at episode 0 (each step's band depends on that
    // step's values only, so these are the bands of the curves without their first point).
    let skip_first = |b: &[stats::Interval]| b[1.min(b.len())..].to_vec();
    let x1 = |k: usize| ((k + 1) * cfg.every) as f64;
    let n_points = bands[0].len().saturating_sub(1);
    report.figure(
        "learning_curve",
        "Mean return of the last 100 episodes, every 100 episodes: seed 0 (faithful) and the mean over seeds with 95% bands.",
        plot::line_chart_with(
            &format!("MC control on Blackjack-v1, {} seeds", cfg.seeds),
            "episode",
            "average return (last 100 episodes)",
            &[
                line_series("faithful, seed 0", &fa.curve[1..], x1),
                bands_series("faithful, mean", &skip_first(&bands[0]), x1),
                bands_series("corrected, mean", &skip_first(&bands[1]), x1),
                line_series("ε-greedy optimum (exact)", &vec![eps_return; n_points], x1),
                line_series("greedy optimum (exact)", &vec![optimal_return; n_points], x1),
            ],
            false,
            // One seed's curve swings over the whole range; drawn faint, it leaves the means
            // and their bands readable.
            &plot::Look {
                faint: vec![0],
                ..Default::default()
            },
        )?,
    );
    Ok(())
}

/// A policy by state (usable ace, sum, dealer card): its action, 1 hit, 0 stick.
type PolicyMap = BTreeMap<(bool, u8, u8), usize>;

/// Seed 0's policies and the optimum as `policy.csv` holds them.
struct Policies {
    faithful: PolicyMap,
    corrected: PolicyMap,
    optimal: PolicyMap,
}

impl Policies {
    fn load(d: &Data<'_, BlackjackMc>) -> Result<Policies> {
        let mut by: BTreeMap<String, PolicyMap> = BTreeMap::new();
        for p in tables::read::<PolicyRow>(d.section, POLICY)? {
            let key = (
                p.usable_ace == 1,
                p.player_sum as u8,
                p.dealer_showing as u8,
            );
            by.entry(p.variant).or_default().insert(key, p.action);
        }
        let mut take = |v: &str| {
            by.remove(v)
                .ok_or_else(|| Error::format("results/13.6.1/policy.csv", format!("no {v} rows")))
        };
        Ok(Policies {
            faithful: take("faithful")?,
            corrected: take("corrected")?,
            optimal: take("optimal")?,
        })
    }
}

/// How many cents per unit bet the page allows "near-optimal" to lose beyond the optimum.
const NEAR_OPTIMAL_CENTS: f64 = 2.0;

/// The multiple of the optimum's loss that the page says the faithful loop's loss exceeds.
const LOSS_MULTIPLE: f64 = 3.0;

/// How closely the committed optimum must match a fresh solve of the model: the solve is
/// exact dynamic programming on an acyclic game, so only floating-point rounding separates
/// the two.
const OPTIMUM_TOLERANCE: f64 = 1e-12;

/// The sum the chapter's first row holds (`player_sum - 12` = 0), read off the row function.
fn first_row_sum() -> u8 {
    (4..=21u8)
        .find(|&s| Indexing::Faithful.row(s) == 0 && s >= 12)
        .unwrap_or(12)
}

/// The sum of the table's rows whose row a sum shares under the faithful indexing.
fn alias_of(sum: u8) -> Option<u8> {
    (first_row_sum()..=21).find(|&t| Indexing::Faithful.row(t) == Indexing::Faithful.row(sum))
}

/// The example of an aliased sum the page names.
const EXAMPLE_SUM: u8 = 8;

/// The settings, the game's rules and the aliasing of the chapter's table.
fn setting_values(d: &Data<'_, BlackjackMc>) -> Result<Vec<Value>> {
    let mut values = d.section.config_values();
    let env = |name: &str, x: f64| Value::number(name, x, "", "Blackjack-v1 (Gymnasium 1.2.3)", 0);
    let first = first_row_sum();
    let sum = |name: &str, x: Option<u8>, what: &str| {
        Value::number(name, x.map_or(f64::NAN, f64::from), "", what, 0)
    };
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
        sum(
            "table.first_sum",
            Some(first),
            "player sum of the chapter's first row (`player_sum - 12` = 0)",
        ),
        sum(
            "quirk.last_low_sum",
            Some(first - 1),
            "largest sum below the table's first row",
        ),
        sum(
            "quirk.first_alias",
            if first > 4 { alias_of(4) } else { None },
            "the row the smallest sum shares under the faithful indexing",
        ),
        sum(
            "quirk.example_sum",
            Some(EXAMPLE_SUM),
            "an example of an aliased sum",
        ),
        sum(
            "quirk.example_alias",
            alias_of(EXAMPLE_SUM),
            "the row the example sum shares under the faithful indexing",
        ),
        Value::number(
            "curve.every",
            d.config.every as f64,
            "episodes",
            "the learning curve's window and interval (curves.csv)",
            0,
        ),
        Value::number(
            "online.window",
            (TAIL_POINTS * d.config.every) as f64,
            "episodes",
            "the episodes the online return of the results table averages",
            0,
        ),
    ]);
    Ok(values)
}

/// What the page's claims count, from the records, seed 0's policies and the exact optimum.
struct Facts {
    fa_ret: Vec<f64>,
    co_ret: Vec<f64>,
    fa_agree: Vec<f64>,
    co_agree: Vec<f64>,
    fa_low: Vec<f64>,
    /// |Q*(s, stick) − Q*(s, hit)| of the decision states seed 0's corrected loop gets wrong.
    wrong_gaps: Vec<f64>,
    wrong_ace: usize,
    all_median: f64,
    /// The faithful loop's printed (no-ace, 12..=21) entries on seed 0, and how many are optimal.
    printed: (usize, usize),
    /// Hard low-sum states where the faithful loop sticks and the optimum hits, of how many.
    low_sticks: (usize, usize),
    follows_alias: usize,
    optimum_hits_low: usize,
    n_low: usize,
    example_sticks: usize,
    basic_ok: usize,
    rule_where_strong: usize,
    weak: (usize, usize),
}

impl Facts {
    fn of(d: &Data<'_, BlackjackMc>, r: &Reference, p: &Policies) -> Result<Facts> {
        let e = &d.exact;
        let first = first_row_sum();
        let col = |v, f: fn(&Record) -> f64| d.column(v, f);
        let (mut wrong_gaps, mut wrong_ace) = (Vec::new(), 0);
        let (mut basic_ok, mut printed) = (0, (0, 0));
        let decisions = decision_states();
        for &(o, i) in &decisions {
            let key = (o.usable_ace, o.player_sum, o.dealer_showing);
            let best = e.action(o.usable_ace, o.player_sum, o.dealer_showing)?;
            if p.corrected.get(&key).is_some_and(|&a| a != best) {
                wrong_gaps.push(r.gap[i]);
                wrong_ace += usize::from(o.usable_ace);
            }
            if !o.usable_ace && p.faithful.contains_key(&key) {
                printed.0 += 1;
                printed.1 += usize::from(p.faithful[&key] == best);
            }
            basic_ok += usize::from(
                best == stated_basic_strategy(o.usable_ace, o.player_sum, o.dealer_showing),
            );
        }
        let all_gaps: Vec<f64> = decisions.iter().map(|&(_, i)| r.gap[i]).collect();
        let hard = |m: &PolicyMap, sum: u8, c: u8| m.get(&(false, sum, c)).copied();
        let low: Vec<(u8, u8)> = (4..first)
            .flat_map(|s| (1..=10u8).map(move |c| (s, c)))
            .collect();
        let mut low_sticks = (0, 0);
        for &(s, c) in &low {
            let o = BlackjackObs {
                player_sum: s,
                dealer_showing: c,
                usable_ace: false,
            };
            if let (Some(a), Some(i)) = (hard(&p.faithful, s, c), BlackjackModel::index(o, false)) {
                low_sticks.0 += usize::from(a == 0 && r.policy[i] == 1);
                low_sticks.1 += 1;
            }
        }
        let follows_alias = low
            .iter()
            .filter(|&&(s, c)| {
                alias_of(s) == Some(s + 10)
                    && hard(&p.faithful, s, c).is_some()
                    && hard(&p.faithful, s, c) == hard(&p.faithful, s + 10, c)
            })
            .count();
        let alias = alias_of(EXAMPLE_SUM).unwrap_or(EXAMPLE_SUM);
        let example_sticks = (1..=10u8)
            .filter(|&c| {
                hard(&p.faithful, EXAMPLE_SUM, c) == Some(0)
                    && hard(&p.optimal, alias, c) == Some(0)
            })
            .count();
        // The chapter's rule (hit below 17) against the optimum, card by card, and the
        // optimum's hard sticking sums against a weak dealer card.
        let mut rule_where_strong = 0;
        for c in 1..=10u8 {
            let mut rule = true;
            for s in first..=21 {
                rule &= e.action(false, s, c)? == usize::from(s < 17);
            }
            rule_where_strong += usize::from(rule == (c == 1 || c >= 7));
        }
        let mut weak = (0, 0);
        for s in first..=21 {
            for c in 2..=6u8 {
                let sticks = s >= 13 || (s == 12 && (4..=6).contains(&c));
                weak.0 += usize::from(e.action(false, s, c)? == usize::from(!sticks));
                weak.1 += 1;
            }
        }
        Ok(Facts {
            fa_ret: col(Variant::Faithful, |r| r.expected_return_exact),
            co_ret: col(Variant::Corrected, |r| r.expected_return_exact),
            fa_agree: col(Variant::Faithful, |r| r.agreement_of_200 as f64),
            co_agree: col(Variant::Corrected, |r| r.agreement_of_200 as f64),
            fa_low: col(Variant::Faithful, |r| r.low_sum_updates as f64),
            wrong_gaps,
            wrong_ace,
            all_median: stats::median(&all_gaps),
            printed,
            low_sticks,
            follows_alias,
            optimum_hits_low: low
                .iter()
                .filter(|&&(s, c)| hard(&p.optimal, s, c) == Some(1))
                .count(),
            n_low: low.len(),
            example_sticks,
            basic_ok,
            rule_where_strong,
            weak,
        })
    }

    /// The page's numbers: the optimum, the loops over seeds and seed 0's policies.
    fn values(&self, d: &Data<'_, BlackjackMc>) -> Result<Vec<Value>> {
        let (fa, co) = (Variant::Faithful, Variant::Corrected);
        let online: Online =
            serde_json::from_value(d.section.scalars.get(ONLINE).cloned().unwrap_or_default())
                .map_err(|e| Error::format("summary of 13.6.1", format!("{ONLINE}: {e}")))?;
        let seed0 = |v| {
            d.of(v)
                .next()
                .ok_or_else(|| Error::format("13.6.1", "no runs"))
        };
        let (fa0, co0) = (seed0(fa)?, seed0(co)?);
        let mut values = self.headline_values(d, fa0);
        values.extend(super::common::power_settings());
        values.extend(self.threshold_values());
        values.extend(self.table_values([
            ("faithful", fa, fa0, &online.faithful),
            ("corrected", co, co0, &online.corrected),
        ]));
        Ok(values)
    }

    /// The optimum's values, the means over seeds of both loops and seed 0's policies against
    /// the optimum.
    fn headline_values(&self, d: &Data<'_, BlackjackMc>, fa0: &Record) -> Vec<Value> {
        let opt = d.exact.optimal_return_from_deal;
        let n_wrong = self.wrong_gaps.len();
        vec![
            exact_value("exact.optimal_return", opt, "return", 4),
            exact_value("exact.optimal_loss_cents", -100.0 * opt, "cents", 1),
            exact_value(
                "exact.eps_greedy_return",
                d.exact.epsilon_greedy_optimal_return,
                "return",
                4,
            ),
            Value::count(
                "exact.decision_states",
                decision_states().len() as u64,
                "states",
                "decision states with sums 12 to 21 (Blackjack model)",
            ),
            seed_mean("faithful.expected_return", &self.fa_ret, "return", 4),
            seed_mean("corrected.expected_return", &self.co_ret, "return", 4),
            Value::number(
                "corrected.gap_cents",
                100.0 * (opt - stats::mean(&self.co_ret)),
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
            seed_mean("faithful.agreement", &self.fa_agree, "states", 1),
            seed_mean("corrected.agreement", &self.co_agree, "states", 1),
            Value::number(
                "agreement.difference",
                stats::mean(&self.co_agree) - stats::mean(&self.fa_agree),
                "states",
                "corrected minus faithful, mean over seeds",
                1,
            ),
            seed_mean("faithful.low_sum_updates", &self.fa_low, "updates", 0),
            Value::number(
                "faithful.seed0_aliased",
                self.aliased(fa0),
                "updates",
                "updates of sums below 12 written into another sum's row, seed 0",
                0,
            ),
            seed_count(
                "corrected.seed0_wrong",
                n_wrong,
                decision_states().len(),
                "states",
            ),
            seed_count(
                "corrected.seed0_wrong_ace",
                self.wrong_ace,
                n_wrong,
                "states",
            ),
            Value::number(
                "corrected.seed0_wrong_gap_median",
                stats::median(&self.wrong_gaps),
                "return",
                "median of |Q*(s, stick) − Q*(s, hit)| over the decision states seed 0 gets wrong",
                2,
            ),
            Value::number(
                "corrected.seed0_wrong_gap_max",
                self.wrong_max(),
                "return",
                "largest |Q*(s, stick) − Q*(s, hit)| over the decision states seed 0 gets wrong",
                2,
            ),
            Value::number(
                "exact.gap_median",
                self.all_median,
                "return",
                "median of |Q*(s, stick) − Q*(s, hit)| over all decision states",
                2,
            ),
            seed_count(
                "faithful.seed0_printed_ok",
                self.printed.1,
                self.printed.0,
                "entries",
            ),
            seed_count(
                "faithful.seed0_low_sticks",
                self.low_sticks.0,
                self.low_sticks.1,
                "states",
            ),
            super::common::detectable_difference(
                "corrected_vs_faithful.agreement",
                &self.co_agree,
                &self.fa_agree,
                true,
                "states",
                1,
            ),
        ]
    }

    /// Seed 0's faithful policy around the aliased low sums, and the page's fixed thresholds.
    fn threshold_values(&self) -> [Value; 4] {
        [
            seed_count(
                "faithful.seed0_follows_alias",
                self.follows_alias,
                self.n_low,
                "states",
            ),
            seed_count(
                "exact.low_hits",
                self.optimum_hits_low,
                self.n_low,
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
        ]
    }

    /// The page's results table, cell by cell: each variant's seed-0 record and its online
    /// tails over seeds.
    fn table_values(&self, rows: [(&str, Variant, &Record, &[f64]); 2]) -> Vec<Value> {
        // The page's results table, cell by cell.
        let mut values = Vec::new();
        for (name, v, rec, tails) in rows {
            values.extend([
                Value::number(
                    &format!("{name}.seed0_return"),
                    rec.expected_return_exact,
                    "return",
                    "exact expected return of seed 0's greedy policy",
                    4,
                ),
                Value::number(
                    &format!("{name}.seed0_agreement"),
                    rec.agreement_of_200 as f64,
                    "states",
                    "decision states where seed 0's greedy policy acts optimally",
                    0,
                ),
                seed_mean(&format!("{name}.online_last1000"), tails, "return", 4),
            ]);
            if v == Variant::Corrected {
                values.push(Value::number(
                    "corrected.seed0_aliased",
                    self.aliased_as(rec, Indexing::Corrected),
                    "updates",
                    "updates of sums below 12 written into another sum's row, seed 0",
                    0,
                ));
            }
        }
        values
    }

    /// The largest action-value gap among the states seed 0's corrected loop gets wrong.
    fn wrong_max(&self) -> f64 {
        self.wrong_gaps.iter().copied().fold(0.0, f64::max)
    }

    /// A faithful run's updates of low sums that land in another sum's row.
    fn aliased(&self, rec: &Record) -> f64 {
        self.aliased_as(rec, Indexing::Faithful)
    }

    /// A run's updates of low sums that land in another sum's row under `indexing`: all of
    /// them if every sum below the first row shares a row with a sum of the table.
    fn aliased_as(&self, rec: &Record, indexing: Indexing) -> f64 {
        let first = first_row_sum();
        let shares = (4..first).all(|s| (first..=21).any(|t| indexing.row(t) == indexing.row(s)));
        if shares {
            rec.low_sum_updates as f64
        } else {
            0.0
        }
    }

    /// The page's claims, checked.
    fn claims(
        &self,
        d: &Data<'_, BlackjackMc>,
        r: &Reference,
        values: &[Value],
    ) -> Result<Vec<crate::report::claims::Claim>> {
        let opt = d.exact.optimal_return_from_deal;
        let mut c = Claims::new(values);
        let median = stats::median(&self.wrong_gaps);
        let fa0 = d.of(Variant::Faithful).next();
        let (aliased0, low0) = fa0.map_or((0, 0), |rec| {
            (self.aliased(rec) as usize, rec.low_sum_updates)
        });
        c.check("aliasing", Check::all(self.follows_alias, self.n_low));
        c.check(
            "basic_strategy",
            Check::all(self.basic_ok, decision_states().len()),
        );
        c.check(
            "optimum_recomputed",
            Check::exact(opt, r.optimal_return, OPTIMUM_TOLERANCE),
        );
        c.check("optimum_loses", Check::compare(opt, Rel::Less, 0.0));
        c.check(
            "corrected_near_optimal",
            Check::above(&self.co_ret, opt - NEAR_OPTIMAL_CENTS / 100.0),
        );
        c.check(
            "wrong_states_gaps",
            Check::compare(median, Rel::Less, self.all_median),
        );
        c.check(
            "wrong_states_not_all_close",
            Check::compare(self.wrong_max(), Rel::Greater, self.all_median),
        );
        c.check(
            "wrong_states_ace",
            Check::most(self.wrong_ace, self.wrong_gaps.len()),
        );
        c.check(
            "faithful_loses",
            Check::below(&self.fa_ret, LOSS_MULTIPLE * opt),
        );
        // At least one update: "every visit lands in other rows" says nothing of a run without.
        c.check(
            "faithful_aliased_updates",
            Check::count(aliased0, low0, low0.max(1), low0),
        );
        c.check("faithful_sticks_low", Check::all(self.example_sticks, 10));
        c.check(
            "optimum_hits_low",
            Check::all(self.optimum_hits_low, self.n_low),
        );
        c.check(
            "faithful_agreement",
            Check::greater(&self.co_agree, &self.fa_agree, true),
        );
        // "would have looked near-optimal": most of the printed entries optimal.
        c.check(
            "faithful_printed",
            Check::most(self.printed.1, self.printed.0),
        );
        c.check("chapter_rule", Check::all(self.rule_where_strong, 10));
        c.check("weak_dealer_sticks", Check::all(self.weak.0, self.weak.1));
        c.finish()
    }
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
