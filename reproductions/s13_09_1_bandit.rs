//! 13.9.1: exploration on the chapter's 5-armed Gaussian bandit.
//!
//! The chapter compares, in one unseeded run of 1000 pulls, ε-greedy with ε = 0.1 multiplied by
//! 0.995 after every pull, and softmax with τ_t = 5 / ln(t + 1), both on sample-average
//! estimates. We run exactly those two, add UCB1 and Gaussian Thompson sampling (named in the
//! chapter's text), average over many runs with 95% intervals, draw the Lai–Robbins asymptotic
//! rate C·ln t, and continue to a longer horizon to show where each strategy's regret goes.

use super::{Ctx, Scale};
use crate::Result;
use crate::bandit::{Learner, Strategy, lai_robbins_constant};
use crate::env::{Env, GaussianBandit};
use crate::report::plot::{self, Series};
use crate::report::{Cell, Report, Table};
use crate::stats::{self, Interval};
use crate::{progress, rng, seeds};
use serde_json::json;

/// The experiment's settings.
#[derive(Debug, Clone, PartialEq)]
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
        strategies: vec![
            Strategy::EpsilonGreedy {
                epsilon: 0.1,
                decay: 0.995,
            },
            Strategy::Softmax { tau0: 5.0 },
            Strategy::Ucb1 { c: 1.0 },
            Strategy::GaussianThompson { prior_var: 1.0 },
        ],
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
    let mut regret = Vec::with_capacity(pulls / every);
    for t in 1..=pulls {
        let arm = learner.select(t as u64, &mut choice_rng);
        let step = env.step(arm)?;
        learner.update(arm, step.reward);
        cum += best - cfg.means[arm];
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
    let mut mean_series = Vec::new();
    let mut long_series = Vec::new();
    let mut per_strategy = serde_json::Map::new();
    let mut md = String::from(
        "| strategy | regret at t = 1000 (95% CI) | median | pulls on the best arm | regret at t = LONG (95% CI) | d regret / d ln t, last doubling | runs stuck off the best arm at the end |\n|---|---|---|---|---|---|---|\n",
    )
    .replace("LONG", &cfg.long_pulls.to_string());
    let total = (cfg.strategies.len() * (cfg.runs + cfg.long_runs)) as u64;
    let pb = progress::bar(total, "13.9.1 runs");
    for &s in &cfg.strategies {
        let runs = seeds::run_parallel(
            ctx.seed,
            cfg.runs,
            |_, seed| run_one(&cfg, s, seed, cfg.pulls, 1),
            || pb.inc(1),
        )?;
        let b = bands(&runs);
        for (i, iv) in b.iter().enumerate() {
            regret_table.push(vec![
                s.name().into(),
                Cell::from(i + 1),
                iv.mean.into(),
                iv.low.into(),
                iv.high.into(),
            ]);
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
        let finals: Vec<f64> = runs
            .iter()
            .map(|r| *r.regret.last().unwrap_or(&0.0))
            .collect();
        let shares: Vec<f64> = runs.iter().map(|r| r.best_share).collect();
        let final_ci = stats::bootstrap_mean_ci(&finals, ctx.seed);
        let share_ci = stats::bootstrap_mean_ci(&shares, ctx.seed);

        // The longer horizon, on seeds disjoint from the short runs.
        let every = 100;
        let long_base = ctx.seed + 1_000_000;
        let long = seeds::run_parallel(
            long_base,
            cfg.long_runs,
            |_, seed| run_one(&cfg, s, seed, cfg.long_pulls, every),
            || pb.inc(1),
        )?;
        let lb = bands(&long);
        for (i, iv) in lb.iter().enumerate() {
            long_table.push(vec![
                s.name().into(),
                Cell::from((i + 1) * every),
                iv.mean.into(),
                iv.low.into(),
                iv.high.into(),
            ]);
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
        let long_finals: Vec<f64> = long
            .iter()
            .map(|r| *r.regret.last().unwrap_or(&0.0))
            .collect();
        let long_ci = stats::bootstrap_mean_ci(&long_finals, ctx.seed);
        // Growth of the mean regret per unit of ln t over the last doubling of the horizon:
        // a logarithmic-regret strategy tends to a constant (at best C), a linear one keeps
        // growing.
        let half = lb.len() / 2;
        let slope = (lb[lb.len() - 1].mean - lb[half - 1].mean) / std::f64::consts::LN_2;
        let stuck =
            long.iter().filter(|r| r.late_best_share < 0.5).count() as f64 / long.len() as f64;
        md += &format!(
            "| {} | {:.1} [{:.1}, {:.1}] | {:.1} | {:.1}% | {:.0} [{:.0}, {:.0}] | {:.1} | {:.1}% |\n",
            s.label(),
            final_ci.mean,
            final_ci.low,
            final_ci.high,
            stats::median(&finals),
            100.0 * share_ci.mean,
            long_ci.mean,
            long_ci.low,
            long_ci.high,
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
    pb.finish_and_clear();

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
