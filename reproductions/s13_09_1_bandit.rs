//! 13.9.1: exploration on the chapter's 5-armed Gaussian bandit.
//!
//! The chapter compares, in one unseeded run of 1000 pulls, ε-greedy with ε = 0.1 multiplied by
//! 0.995 after every pull, and softmax with τ_t = 5 / ln(t + 1), both on sample-average
//! estimates. We run exactly those two, add UCB1 and Gaussian Thompson sampling (named in the
//! chapter's text), average over many runs with 95% intervals, draw the Lai–Robbins asymptotic
//! rate C·ln t, and continue to a longer horizon to show where each strategy's regret goes.

use super::common::SeedStat;
use super::{Ctx, Scale};
use crate::Result;
use crate::bandit::{Learner, Strategy, lai_robbins_constant};
use crate::env::{Env, GaussianBandit};
use crate::pages::{methods, threshold};
use crate::report::plot::{self, Series};
use crate::report::{Cell, Report, Table};
use crate::stats::{self, Interval};
use crate::{rng, seeds};
use serde_json::json;

/// The experiment's settings.
///
/// Serialized as the summary's `config`; settings marked `serde(skip)` are not part of it.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Config {
    /// Arm means (rewards are N(μ, 1)).
    pub means: Vec<f64>,
    /// Pulls per run (the chapter: 1000).
    pub pulls: usize,
    /// Runs averaged for the curves at `pulls`.
    pub runs: usize,
    /// The longer horizon.
    pub long_pulls: usize,
    /// Runs at the longer horizon.
    pub long_runs: usize,
    /// The strategies, the chapter's two first.
    pub strategies: Vec<Strategy>,
}

/// This section's rows of the 13.10.1 method table.
pub const METHODS: &[methods::MethodRow] = &[
    methods::MethodRow {
        method: "ε-greedy, decaying ε",
        kind: ["model-free", "none", "—"],
        metric: "regret at t = 1000",
        value: "epsilon_greedy.regret",
        over: methods::Over::Seeds,
        reference: methods::Reference::Value {
            name: "lai_robbins.c",
            label: "Lai–Robbins C: no consistent strategy beats C·ln t as t grows",
        },
        threshold: threshold::Spec::Text("– (regret is the measure)"),
    },
    methods::MethodRow {
        method: "softmax, decaying τ",
        kind: ["model-free", "none", "—"],
        metric: "regret at t = 1000",
        value: "softmax.regret",
        over: methods::Over::Seeds,
        reference: methods::Reference::Value {
            name: "lai_robbins.c",
            label: "Lai–Robbins C: no consistent strategy beats C·ln t as t grows",
        },
        threshold: threshold::Spec::Text("– (regret is the measure)"),
    },
    methods::MethodRow {
        method: "UCB1",
        kind: ["model-free", "none", "—"],
        metric: "regret at t = 1000",
        value: "ucb1.regret",
        over: methods::Over::Seeds,
        reference: methods::Reference::Value {
            name: "lai_robbins.c",
            label: "Lai–Robbins C: no consistent strategy beats C·ln t as t grows",
        },
        threshold: threshold::Spec::Text("– (regret is the measure)"),
    },
    methods::MethodRow {
        method: "Thompson sampling",
        kind: ["model-free", "none", "—"],
        metric: "regret at t = 1000",
        value: "thompson.regret",
        over: methods::Over::Seeds,
        reference: methods::Reference::Value {
            name: "lai_robbins.c",
            label: "Lai–Robbins C: no consistent strategy beats C·ln t as t grows",
        },
        threshold: threshold::Spec::Text("– (regret is the measure)"),
    },
];

/// The chapter's settings plus our additions, at `scale`.
pub fn config(scale: Scale) -> Config {
    let (runs, long_pulls, long_runs) = match scale {
        Scale::Full => (10_000, 20_000, 1_000),
        Scale::Smoke => (200, 2_000, 50),
    };
    Config {
        means: crate::env::bandit::CHAPTER_MEANS.to_vec(),
        pulls: 1000,
        runs,
        long_pulls,
        long_runs,
        strategies: Strategy::chapter().to_vec(),
    }
}

/// One run's record.
pub struct RunOut {
    /// Cumulative pseudo-regret after each pull, at the recorded pulls.
    pub regret: Vec<f64>,
    /// Share of all pulls on the best arm.
    pub best_share: f64,
    /// Share of the last 1000 pulls on the best arm.
    pub late_best_share: f64,
    /// The arm pulled most often in the last 1000 pulls (lowest index on ties).
    pub late_top_arm: usize,
}

/// Runs one learner for `pulls` pulls; records the cumulative regret every `every` pulls.
pub fn run_one(
    cfg: &Config,
    strategy: Strategy,
    seed: u64,
    pulls: usize,
    every: usize,
) -> Result<RunOut> {
    let mut env = GaussianBandit::new(cfg.means.clone())?;
    // The reward noise depends only on the seed, so all strategies see the same draws (common
    // random numbers), which sharpens their comparison.
    env.reset(&mut rng::stream(seed, "bandit-rewards"))?;
    let mut choice_rng = rng::stream(seed, strategy.name());
    let mut learner = Learner::new(strategy, cfg.means.len())?;
    let best = cfg.means.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let best_arm = crate::mdp::dp::argmax(&cfg.means);
    let (mut cum, mut best_pulls, mut late_best) = (0.0, 0u64, 0u64);
    let mut late_counts = vec![0.0; cfg.means.len()];
    let mut regret = Vec::with_capacity(pulls / every);
    for t in 1..=pulls {
        let arm = learner.select(t as u64, &mut choice_rng);
        let step = env.step(arm)?;
        learner.update(arm, step.reward);
        cum += best - cfg.means[arm];
        if t + 1000 > pulls {
            late_counts[arm] += 1.0;
        }
        if arm == best_arm {
            best_pulls += 1;
            if t + 1000 > pulls {
                late_best += 1;
            }
        }
        if t % every == 0 {
            regret.push(cum);
        }
    }
    Ok(RunOut {
        regret,
        best_share: best_pulls as f64 / pulls as f64,
        late_best_share: late_best as f64 / pulls.min(1000) as f64,
        late_top_arm: crate::mdp::dp::argmax(&late_counts),
    })
}

/// Mean and 95% normal interval per recorded pull, from runs reduced in seed order.
fn bands(runs: &[RunOut]) -> Vec<Interval> {
    let curves: Vec<Vec<f64>> = runs.iter().map(|r| r.regret.clone()).collect();
    stats::curve_bands(&curves)
}

/// Runs 13.9.1.
pub fn run(ctx: &Ctx) -> Result<Report> {
    let mut cfg = config(ctx.scale);
    cfg.runs = ctx.seed_count(cfg.runs)?;
    let mut report = Report::new(
        "13.9.1",
        "Exploration strategies on a 5-armed Gaussian bandit",
    );
    let c = lai_robbins_constant(&cfg.means);

    // The chapter's single run, seed 0 of ours.
    let mut single = Table::new("single_run", &["strategy", "t", "cumulative_regret"]);
    let mut single_series = Vec::new();
    for &s in &cfg.strategies[..2] {
        let out = run_one(&cfg, s, ctx.seed, cfg.pulls, 1)?;
        for (i, &r) in out.regret.iter().enumerate() {
            single.push(vec![s.name().into(), Cell::from(i + 1), r.into()]);
        }
        single_series.push(Series {
            name: s.label().into(),
            points: out
                .regret
                .iter()
                .enumerate()
                .map(|(i, &r)| ((i + 1) as f64, r))
                .collect(),
            band: None,
        });
    }

    let mut regret_table = Table::new("regret", &["strategy", "t", "mean", "ci_low", "ci_high"]);
    let mut long_table = Table::new(
        "long_horizon",
        &["strategy", "t", "mean", "ci_low", "ci_high"],
    );
    // One row per run, for statistics over runs (the curves above are means).
    let mut per_run = Table::new("per_run", &["strategy", "seed", "regret", "best_share"]);
    let mut long_per_run = Table::new(
        "long_per_run",
        &[
            "strategy",
            "seed",
            "regret_quarter",
            "regret_half",
            "regret_end",
            "late_best_share",
            "late_top_arm",
        ],
    );
    let mut mean_series = Vec::new();
    let mut long_series = Vec::new();
    let mut per_strategy = serde_json::Map::new();
    let mut md = String::from(
        "| strategy | regret at t = 1000 (95% CI) | median | pulls on the best arm | regret at t = LONG (95% CI) | d regret / d ln t, last doubling | runs stuck off the best arm at the end |\n|---|---|---|---|---|---|---|\n",
    )
    .replace("LONG", &cfg.long_pulls.to_string());
    for &s in &cfg.strategies {
        // Each short run is folded into the bands as it arrives and kept only as its final
        // regret and best-arm share: its regret curve (one number per pull) goes to the bands'
        // spool, so memory does not grow with the number of runs.
        let mut short_bands = stats::CurveBands::new()?;
        let mut finals: Vec<f64> = Vec::with_capacity(cfg.runs);
        let mut shares: Vec<f64> = Vec::with_capacity(cfg.runs);
        seeds::Grid::new(s.name(), ctx.seed, &[s], cfg.runs).run(
            |&s, r| run_one(&cfg, s, r.seed, cfg.pulls, 1),
            |_, _, run| {
                short_bands.push(&run.regret)?;
                finals.push(*run.regret.last().unwrap_or(&0.0));
                shares.push(run.best_share);
                Ok(())
            },
        )?;
        let b = short_bands.finish()?;
        for (i, iv) in b.iter().enumerate() {
            let mut row = vec![s.name().into(), Cell::from(i + 1)];
            row.extend(super::common::interval_cells(iv));
            regret_table.push(row);
        }
        mean_series.push(Series {
            name: s.label().into(),
            points: b
                .iter()
                .enumerate()
                .map(|(i, iv)| ((i + 1) as f64, iv.mean))
                .collect(),
            band: Some(
                b.iter()
                    .enumerate()
                    .map(|(i, iv)| ((i + 1) as f64, iv.low, iv.high))
                    .collect(),
            ),
        });
        for (i, (&regret, &share)) in finals.iter().zip(&shares).enumerate() {
            per_run.push(vec![
                s.name().into(),
                (rng::run_seed(ctx.seed, i) as usize).into(),
                regret.into(),
                share.into(),
            ]);
        }
        let final_s = SeedStat::of(&finals);
        let (final_ci, share_ci) = (final_s.ci, super::common::ci(&shares));

        // The longer horizon, on seeds disjoint from the short runs.
        let every = 100;
        let long_base = ctx.seed + 1_000_000;
        let long = seeds::Grid::new(s.name(), long_base, &[s], cfg.long_runs)
            .collect(|&s, r| run_one(&cfg, s, r.seed, cfg.long_pulls, every))?
            .remove(0);
        let lb = bands(&long);
        for (i, iv) in lb.iter().enumerate() {
            let mut row = vec![s.name().into(), Cell::from((i + 1) * every)];
            row.extend(super::common::interval_cells(iv));
            long_table.push(row);
        }
        long_series.push(Series {
            name: s.label().into(),
            points: lb
                .iter()
                .enumerate()
                .map(|(i, iv)| (((i + 1) * every) as f64, iv.mean))
                .collect(),
            band: Some(
                lb.iter()
                    .enumerate()
                    .map(|(i, iv)| (((i + 1) * every) as f64, iv.low, iv.high))
                    .collect(),
            ),
        });
        // The regret at a quarter, half and all of the horizon: the last two doublings.
        let at = |r: &RunOut, t: usize| r.regret[t / every - 1];
        for (i, r) in long.iter().enumerate() {
            long_per_run.push(vec![
                s.name().into(),
                (rng::run_seed(long_base, i) as usize).into(),
                at(r, cfg.long_pulls / 4).into(),
                at(r, cfg.long_pulls / 2).into(),
                at(r, cfg.long_pulls).into(),
                r.late_best_share.into(),
                r.late_top_arm.into(),
            ]);
        }
        let long_finals: Vec<f64> = long
            .iter()
            .map(|r| *r.regret.last().unwrap_or(&0.0))
            .collect();
        let long_s = SeedStat::of(&long_finals);
        let long_ci = long_s.ci;
        // Growth of the mean regret per unit of ln t over the last doubling of the horizon:
        // a logarithmic-regret strategy tends to a constant (at best C), a linear one keeps
        // growing.
        let half = lb.len() / 2;
        let slope = (lb[lb.len() - 1].mean - lb[half - 1].mean) / std::f64::consts::LN_2;
        let stuck =
            long.iter().filter(|r| r.late_best_share < 0.5).count() as f64 / long.len() as f64;
        md += &format!(
            "| {} | {} | {:.1} | {:.1}% | {} | {:.1} | {:.1}% |\n",
            s.label(),
            final_s.md(1),
            stats::median(&finals),
            100.0 * share_ci.mean,
            long_s.md(0),
            slope,
            100.0 * stuck
        );
        per_strategy.insert(
            s.name().to_string(),
            json!({
                "regret_at_1000": final_ci,
                "regret_at_1000_median": stats::median(&finals),
                "best_arm_share": share_ci,
                "long_horizon": {
                    "pulls": cfg.long_pulls,
                    "regret": long_ci,
                    "regret_per_ln_t_last_doubling": slope,
                    "share_of_runs_off_best_arm_in_last_1000_pulls": stuck,
                },
            }),
        );
    }

    let mut bound = Table::new("lai_robbins", &["t", "bound"]);
    let bound_at = |t: f64| c * crate::math::ln(t);
    for t in 1..=cfg.pulls {
        bound.push(vec![Cell::from(t), bound_at(t as f64).into()]);
    }
    let bound_series = |upto: usize, step: usize| Series {
        name: "Lai–Robbins C·ln t".into(),
        points: (1..=upto / step)
            .map(|i| ((i * step) as f64, bound_at((i * step) as f64)))
            .collect(),
        band: None,
    };
    md += &format!(
        "\nLai–Robbins constant C = Σ 2/Δ = {c:.2}: C·ln 1000 = {:.1}, C·ln {} = {:.1}.\n",
        bound_at(1000.0),
        cfg.long_pulls,
        bound_at(cfg.long_pulls as f64)
    );

    report.scalar("config", &cfg);
    report.scalar("means", &cfg.means);
    report.scalar("pulls", cfg.pulls);
    report.scalar("runs", cfg.runs);
    report.scalar("long_runs", cfg.long_runs);
    report.scalar("lai_robbins_constant", c);
    report.scalar("strategies", per_strategy);
    report.table(regret_table);
    report.table(single);
    report.table(long_table);
    report.table(bound);
    report.table(per_run);
    report.table(long_per_run);
    report.text("summary.md", md);

    report.figure(
        "single_run",
        "One run of each of the chapter's two strategies (seed 0), as the chapter plots it.",
        plot::line_chart(
            "One run of 1000 pulls (the chapter's plot)",
            "pull t",
            "cumulative regret",
            &single_series,
            false,
        )?,
    );
    let mut with_bound = mean_series;
    with_bound.push(bound_series(cfg.pulls, 10));
    report.figure(
        "mean_regret",
        "Expected cumulative regret over runs, 95% bands, with the Lai–Robbins asymptotic rate.",
        plot::line_chart(
            &format!("Mean cumulative regret over {} runs", cfg.runs),
            "pull t",
            "cumulative regret",
            &with_bound,
            false,
        )?,
    );
    long_series.push(bound_series(cfg.long_pulls, 100));
    report.figure(
        "long_horizon",
        "The same strategies continued to the longer horizon: which regret keeps growing linearly.",
        plot::line_chart(
            &format!(
                "Mean cumulative regret to t = {} ({} runs)",
                cfg.long_pulls, cfg.long_runs
            ),
            "pull t",
            "cumulative regret",
            &long_series,
            false,
        )?,
    );
    Ok(report)
}

/// The opening stretch of pulls over which the page measures how much of ε-greedy's
/// exploration budget is spent ("the first few hundred pulls").
pub const EARLY_PULLS: usize = 300;

/// Linear regret doubles its increase from one doubling of the horizon to the next and
/// logarithmic regret keeps it constant; the page's claims split the two at this factor.
pub const DOUBLING_FACTOR: f64 = 1.5;

/// The values and claims of the 13.9.1 page, from `per_run.csv`, `long_per_run.csv`, the
/// summary and the Python peer's committed timings (`tools/peers/results/13.9.json`).
pub fn derive(s: &crate::results::Section) -> Result<crate::results::Derived> {
    use super::common::{seed_count, seed_mean};
    use crate::Error;
    use crate::report::claims::{Check, Claims, Rel};
    use crate::report::values::Value;

    let recorded = super::run_config::RunConfig::of(s)?;
    let strategies = recorded.items("strategies")?;
    let setting = |name: &str, x: f64, digits: u8| Value::number(name, x, "", "setting", digits);
    let means: Vec<f64> = s
        .json("means")?
        .as_array()
        .ok_or_else(|| Error::format("summary of 13.9.1", "means is not a list"))?
        .iter()
        .filter_map(serde_json::Value::as_f64)
        .collect();
    let best_arm = crate::mdp::dp::argmax(&means);
    let best = means[best_arm];
    // The second and third largest means: the arms ε-greedy's stuck runs end on.
    let mut sorted = means.clone();
    sorted.sort_by(|a, b| b.total_cmp(a));
    let (second, third) = (sorted[1], sorted[2]);
    let gap = means
        .iter()
        .filter(|&&m| m < best)
        .map(|m| best - m)
        .fold(f64::INFINITY, f64::min);
    let (pulls, runs, long_runs) = (
        s.number("pulls")?,
        s.number("runs")?,
        s.number("long_runs")?,
    );
    let long_pulls = s.number("strategies.epsilon_greedy.long_horizon.pulls")?;
    let c = s.number("lai_robbins_constant")?;
    let c_ref: f64 = means
        .iter()
        .filter(|&&m| m < best)
        .map(|m| 2.0 / (best - m))
        .sum();
    let (mut eps0, mut decay, mut tau0) = (f64::NAN, f64::NAN, f64::NAN);
    for st in &strategies {
        match st.text("strategy")? {
            "epsilon_greedy" => (eps0, decay) = (st.number("epsilon")?, st.number("decay")?),
            "softmax" => tau0 = st.number("tau0")?,
            _ => {}
        }
    }
    let budget = |n: f64| eps0 * (1.0 - decay.powf(n)) / (1.0 - decay);
    let tau_end = tau0 / crate::math::ln(pulls + 1.0);
    let bound = |t: f64| c * crate::math::ln(t);
    let total_pulls = strategies.len() as f64 * (runs * pulls + long_runs * long_pulls);
    let mut values = vec![
        Value::count("config.runs", runs as u64, "runs", "setting"),
        Value::count("config.pulls", pulls as u64, "pulls", "setting"),
        Value::count("config.long_runs", long_runs as u64, "runs", "setting"),
        Value::count("config.long_pulls", long_pulls as u64, "pulls", "setting"),
        Value::count("config.arms", means.len() as u64, "arms", "setting"),
        setting("config.epsilon", eps0, 1),
        setting("config.decay", decay, 3),
        setting("config.tau0", tau0, 0),
        Value::count(
            "bandit.best_arm",
            best_arm as u64,
            "",
            "index of the largest mean",
        ),
        Value::number("bandit.best_mean", best, "", "setting", 1),
        Value::number(
            "bandit.second_mean",
            second,
            "",
            "setting (an arm's mean)",
            1,
        ),
        Value::number("bandit.third_mean", third, "", "setting (an arm's mean)", 1),
        Value::number(
            "bandit.gap",
            gap,
            "",
            "the smallest gap between the best mean and another",
            1,
        ),
        Value::number(
            "lai_robbins.c",
            c,
            "",
            "exact: Σ 2/Δ over the suboptimal arms",
            2,
        ),
        Value::number(
            "lai_robbins.at_pulls",
            bound(pulls),
            "regret",
            "C ln T at T = pulls",
            1,
        ),
        Value::number(
            "eps.budget",
            budget(pulls),
            "pulls",
            "expected random pulls over a run, Σ ε₁ decayᵗ⁻¹",
            1,
        ),
        Value::count(
            "eps.early_pulls",
            EARLY_PULLS as u64,
            "pulls",
            "the opening stretch of the sentence",
        ),
        Value::number(
            "eps.early_share_pct",
            100.0 * budget(EARLY_PULLS as f64) / budget(pulls),
            "%",
            "share of the budget spent in the opening stretch",
            0,
        ),
        Value::number(
            "eps.left_after",
            eps0 * decay.powf(pulls) / (1.0 - decay),
            "pulls",
            "expected random pulls left after the last pull of a short run, over an unbounded horizon",
            2,
        ),
        Value::number(
            "softmax.tau_end",
            tau_end,
            "",
            "τ₀ / ln(T + 1) at T = pulls",
            2,
        ),
        Value::number(
            "softmax.exact_ratio",
            crate::math::exp(-gap / tau_end),
            "",
            "exp(−Δ/τ) at T = pulls with exact estimates: the second-best arm's pull rate relative to the best's",
            2,
        ),
        Value::number(
            "compare.doubling_factor",
            DOUBLING_FACTOR,
            "",
            "threshold between the growth of one doubling and the next, fixed before the test",
            1,
        ),
        Value::count(
            "total_pulls_millions",
            (total_pulls / 1e6) as u64,
            "million pulls",
            "runs × pulls, both horizons, every strategy",
        ),
    ];

    // Per run, paired across strategies by seed (common random numbers).
    let short = s.table("per_run")?;
    let long = s.table("long_per_run")?;
    let ln2 = std::f64::consts::LN_2;
    struct Runs {
        regret: Vec<f64>,
        share: Vec<f64>,
        end: Vec<f64>,
        inc_last: Vec<f64>,
        inc_prev: Vec<f64>,
        late_share: Vec<f64>,
        late_arm: Vec<f64>,
    }
    let mut by = std::collections::BTreeMap::new();
    for st in &strategies {
        let name = st.text("strategy")?;
        let (a, b) = (
            short.filter("strategy", name)?,
            long.filter("strategy", name)?,
        );
        let (q, h, e) = (
            b.f64s("regret_quarter")?,
            b.f64s("regret_half")?,
            b.f64s("regret_end")?,
        );
        by.insert(
            name,
            Runs {
                regret: a.f64s("regret")?,
                share: a.f64s("best_share")?,
                inc_last: e.iter().zip(&h).map(|(e, h)| (e - h) / ln2).collect(),
                inc_prev: h.iter().zip(&q).map(|(h, q)| (h - q) / ln2).collect(),
                end: e,
                late_share: b.f64s("late_best_share")?,
                late_arm: b.f64s("late_top_arm")?,
            },
        );
        let r = &by[name];
        let stuck = r.late_share.iter().filter(|&&x| x < 0.5).count();
        values.extend([
            seed_mean(&format!("{name}.regret"), &r.regret, "regret", 1),
            Value::number(
                &format!("{name}.regret_median"),
                stats::median(&r.regret),
                "regret",
                "median over runs",
                1,
            ),
            seed_mean(&format!("{name}.regret_end"), &r.end, "regret", 0),
            seed_mean(&format!("{name}.slope"), &r.inc_last, "regret per ln t", 1),
            seed_mean(
                &format!("{name}.slope_prev"),
                &r.inc_prev,
                "regret per ln t",
                1,
            ),
            seed_count(&format!("{name}.stuck"), stuck, r.late_share.len(), "runs"),
        ]);
    }
    let get = |n: &str| &by[n];
    let (eps, soft, ucb, ts) = (
        get("epsilon_greedy"),
        get("softmax"),
        get("ucb1"),
        get("thompson"),
    );
    // ε-greedy's stuck runs: the arm they end on; its short runs: the regret of the runs with
    // fewer than half their pulls on the best arm.
    let arm_of = |m: f64| {
        means
            .iter()
            .position(|&x| x == m)
            .map_or(f64::NAN, |a| a as f64)
    };
    let stuck_on = |arm: f64| {
        (0..eps.late_share.len())
            .filter(|&i| eps.late_share[i] < 0.5 && eps.late_arm[i] == arm)
            .count()
    };
    let eps_stuck = eps.late_share.iter().filter(|&&x| x < 0.5).count();
    let (on_second, on_third) = (stuck_on(arm_of(second)), stuck_on(arm_of(third)));
    let low: Vec<usize> = (0..eps.share.len())
        .filter(|&i| eps.share[i] < 0.5)
        .collect();
    let low_regret: f64 = low.iter().map(|&i| eps.regret[i]).sum();
    let low_share = low_regret / eps.regret.iter().sum::<f64>();
    let soft_rate = (
        stats::mean(&soft.regret) / pulls,
        stats::mean(&soft.end) / long_pulls,
    );
    // The long horizon's regret per pull if the regret grew like C ln t from the short one.
    let soft_rate_if_log =
        soft_rate.0 * (crate::math::ln(long_pulls) / crate::math::ln(pulls)) * (pulls / long_pulls);
    values.extend([
        seed_count("eps.stuck_on_0.7", on_second, eps_stuck, "runs"),
        seed_count("eps.stuck_on_0.5", on_third, eps_stuck, "runs"),
        seed_count("eps.low_share_runs", low.len(), eps.share.len(), "runs"),
        Value::number(
            "eps.low_share_regret_pct",
            100.0 * low_share,
            "%",
            "share of the summed regret at T = pulls from the runs with under half their pulls on the best arm",
            0,
        ),
        Value::number(
            "softmax.rate_short",
            soft_rate.0,
            "regret per pull",
            "mean regret at T = pulls, per pull",
            2,
        ),
        Value::number(
            "softmax.rate_long",
            soft_rate.1,
            "regret per pull",
            "mean regret at the long horizon, per pull",
            2,
        ),
        Value::number(
            "softmax.rate_long_if_log",
            soft_rate_if_log,
            "regret per pull",
            "the long horizon's regret per pull if the regret grew like C ln t from the short horizon's: the short rate × (ln long / ln short) × (short / long)",
            3,
        ),
    ]);
    // The chapter's Python, timed by tools/peers/s13_09_exploration.py.
    let peer = super::common::peer_results_file(
        "13.9.json",
        "the chapter's Python timed by tools/peers/s13_09_exploration.py",
    )?;
    let text = std::fs::read_to_string(&peer).map_err(|e| Error::io(&peer, e))?;
    let json: serde_json::Value =
        serde_json::from_str(&text).map_err(|e| Error::format(peer.display().to_string(), e))?;
    let seconds = |bench: &str| -> Result<f64> {
        json["timings"]
            .as_array()
            .into_iter()
            .flatten()
            .find(|t| t["bench"] == bench)
            .and_then(|t| t["seconds_per_iter"].as_f64())
            .ok_or_else(|| Error::format(peer.display().to_string(), format!("no timing {bench}")))
    };
    let python_per_run =
        seconds("bandit_1000_pulls/epsilon_greedy")? + seconds("bandit_1000_pulls/softmax")?;
    values.push(Value::number(
        "python.minutes_for_runs",
        python_per_run * runs / 60.0,
        "min",
        "the chapter's two strategies in its Python (tools/peers/results/13.9.json), one run each times the runs",
        0,
    ));

    let others_max = |pick: &dyn Fn(&Runs) -> &Vec<f64>| -> Vec<f64> {
        (0..pick(eps).len())
            .map(|i| pick(eps)[i].max(pick(ucb)[i]).max(pick(ts)[i]))
            .collect()
    };
    let scaled = |xs: &[f64], k: f64| xs.iter().map(|x| k * x).collect::<Vec<f64>>();
    let stuck_ucb = ucb.late_share.iter().filter(|&&x| x < 0.5).count();
    let stuck_ts = ts.late_share.iter().filter(|&&x| x < 0.5).count();

    values.extend([
        super::common::detectable_difference(
            "softmax_vs_others.regret",
            &soft.regret,
            &others_max(&|r: &Runs| &r.regret),
            true,
            "regret",
            1,
        ),
        super::common::detectable_difference(
            "softmax_vs_others.regret_end",
            &soft.end,
            &others_max(&|r: &Runs| &r.end),
            true,
            "regret",
            0,
        ),
    ]);
    values.extend(super::common::power_settings());
    let mut cl = Claims::new(&values);
    cl.check(
        "lai_robbins_exact",
        Check::Exact {
            value: c,
            reference: c_ref,
            tol: 1e-12,
        },
    );
    for (name, runs) in [
        ("eps_below_bound", eps),
        ("ucb_below_bound", ucb),
        ("ts_below_bound", ts),
    ] {
        cl.check(
            name,
            Check::Below {
                a: runs.regret.clone(),
                reference: bound(pulls),
            },
        );
    }
    cl.check(
        "softmax_above_bound",
        Check::Above {
            a: soft.regret.clone(),
            reference: bound(pulls),
        },
    );
    cl.check(
        "ts_slope_below_c",
        Check::Below {
            a: ts.inc_last.clone(),
            reference: c,
        },
    );
    cl.check(
        "ucb_slope_above_c",
        Check::Above {
            a: ucb.inc_last.clone(),
            reference: c,
        },
    );
    // "most of them in the first stretch": more than half of the budget.
    cl.check(
        "eps_budget_early",
        Check::Compare {
            left: budget(EARLY_PULLS as f64) / budget(pulls),
            rel: Rel::Greater,
            right: 0.5,
        },
    );
    // "fewer than one [random pull] remains": the whole tail of the budget below one pull.
    cl.check(
        "eps_budget_left",
        Check::Compare {
            left: eps0 * decay.powf(pulls) / (1.0 - decay),
            rel: Rel::Less,
            right: 1.0,
        },
    );
    cl.check(
        "eps_mean_above_median",
        Check::Compare {
            left: stats::median(&eps.regret),
            rel: Rel::Less,
            right: 0.5 * stats::mean(&eps.regret),
        },
    );
    // "carry most of the total regret": more than half of it.
    cl.check(
        "eps_low_runs_carry_mean",
        Check::Compare {
            left: low_share,
            rel: Rel::Greater,
            right: 0.5,
        },
    );
    // "some of the long runs, though fewer than half": at least one, and under half of them.
    let long_n = eps.late_share.len() as u64;
    cl.check(
        "eps_stuck_long",
        Check::Count {
            k: eps_stuck as u64,
            n: long_n,
            at_least: 1,
            at_most: long_n.saturating_sub(1) / 2,
        },
    );
    // "most of them on the second-best arm": more than half of the stuck runs.
    cl.check(
        "eps_stuck_on_second",
        Check::Count {
            k: on_second as u64,
            n: eps_stuck as u64,
            at_least: eps_stuck as u64 / 2 + 1,
            at_most: eps_stuck as u64,
        },
    );
    cl.check(
        "softmax_tau_above_gap",
        Check::Compare {
            left: tau_end,
            rel: Rel::Greater,
            right: gap,
        },
    );
    // "falls only from r1 to r2, where logarithmic growth would bring it to r_log": the rate
    // falls (r2 < r1) and stays above the logarithmic one (r2 > r_log), so the margin is the
    // nearer of the two bounds.
    cl.check(
        "softmax_nearly_linear",
        Check::Compare {
            left: (soft_rate.0 - soft_rate.1).min(soft_rate.1 - soft_rate_if_log),
            rel: Rel::Greater,
            right: 0.0,
        },
    );
    cl.check(
        "softmax_highest_short",
        Check::Greater {
            a: soft.regret.clone(),
            b: others_max(&|r: &Runs| &r.regret),
            shift: 0.0,
            paired: true,
        },
    );
    cl.check(
        "softmax_highest_long",
        Check::Greater {
            a: soft.end.clone(),
            b: others_max(&|r: &Runs| &r.end),
            shift: 0.0,
            paired: true,
        },
    );
    // Closer to linear than to logarithmic growth: the last doubling's increase above
    // DOUBLING_FACTOR times the one before (and, for the two below, under it).
    for (name, runs) in [("eps_soft_linear", eps), ("soft_linear", soft)] {
        cl.check(
            name,
            Check::Greater {
                a: runs.inc_last.clone(),
                b: scaled(&runs.inc_prev, DOUBLING_FACTOR),
                shift: 0.0,
                paired: true,
            },
        );
    }
    for (name, runs) in [("ucb_log", ucb), ("ts_log", ts)] {
        cl.check(
            name,
            Check::Greater {
                a: scaled(&runs.inc_prev, DOUBLING_FACTOR),
                b: runs.inc_last.clone(),
                shift: 0.0,
                paired: true,
            },
        );
    }
    cl.check(
        "none_stuck",
        Check::Count {
            k: (stuck_ucb + stuck_ts) as u64,
            n: (ucb.late_share.len() + ts.late_share.len()) as u64,
            at_least: 0,
            at_most: 0,
        },
    );
    let claims = cl.finish()?;
    Ok(crate::results::Derived {
        values,
        claims,
        figures: Vec::new(),
    })
}
