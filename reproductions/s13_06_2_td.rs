//! 13.6.2 (described in words in the chapter, no code): TD(0) against constant-α Monte Carlo on
//! the 5-state random walk, and online TD(λ) with accumulating eligibility traces on the
//! 19-state walk, both against the exact values (the settings of Sutton & Barto's figures 6.2
//! and 12.3, which the chapter's description follows).

use super::common::{band_series, ci, fmt_ci, markdown_table};
use super::{Ctx, Scale};
use crate::report::plot::{self, Series};
use crate::report::{Cell, Report, Table};
use crate::tabular::td::{self, RandomWalk};
use crate::{Result, rng, seeds, stats};
use serde_json::json;

/// Settings of both experiments.
#[derive(Debug, Clone, PartialEq)]
pub struct Config {
    /// Independent runs (each with its own episodes, shared by all methods in the run).
    pub runs: usize,
    /// Episodes per run in the TD(0)/MC comparison.
    pub episodes: usize,
    /// TD(0) step sizes.
    pub td_alphas: Vec<f64>,
    /// Constant-α MC step sizes.
    pub mc_alphas: Vec<f64>,
    /// Episodes per run in the TD(λ) sweep (the error is averaged over them).
    pub lambda_episodes: usize,
    /// The λ values of the sweep.
    pub lambdas: Vec<f64>,
    /// The α grid of the sweep.
    pub lambda_alphas: Vec<f64>,
    /// A run whose |V| exceeds this has diverged (accumulating traces at large α·λ).
    pub divergence: f64,
}

/// The full-scale settings.
pub fn config() -> Config {
    Config {
        runs: 100,
        episodes: 100,
        td_alphas: vec![0.05, 0.1, 0.15],
        mc_alphas: vec![0.01, 0.02, 0.03, 0.04],
        lambda_episodes: 10,
        lambdas: vec![0.0, 0.4, 0.8, 0.9, 0.95, 0.975, 0.99, 1.0],
        lambda_alphas: (1..=20).map(|k| f64::from(k) / 20.0).collect(),
        divergence: 1e3,
    }
}

/// The reduced scale for tests.
pub fn smoke() -> Config {
    Config {
        runs: 4,
        episodes: 20,
        lambda_alphas: vec![0.1, 0.4, 0.8],
        ..config()
    }
}

/// Per run: the RMS error after every episode for each method (TD alphas, then MC alphas).
pub fn compare_run(cfg: &Config, seed: u64) -> Result<Vec<Vec<f64>>> {
    let walk = RandomWalk::new(5, 0.0, 1.0)?;
    let truth = walk.true_values();
    let mut rng = rng::stream(seed, "walk");
    let episodes: Vec<td::Walk> = (0..cfg.episodes).map(|_| walk.episode(&mut rng)).collect();
    let mut out = Vec::new();
    for (k, &alpha) in cfg.td_alphas.iter().chain(&cfg.mc_alphas).enumerate() {
        crate::tabular::validate(alpha, 1.0, 0.0)?;
        let mut v = vec![0.5; 7];
        (v[0], v[6]) = (0.0, 0.0);
        let mut curve = vec![td::rms(&v, &truth)];
        for ep in &episodes {
            if k < cfg.td_alphas.len() {
                td::td0(&mut v, ep, alpha);
            } else {
                td::constant_alpha_mc(&mut v, ep, alpha);
            }
            curve.push(td::rms(&v, &truth));
        }
        out.push(curve);
    }
    Ok(out)
}

/// Per run: for each (λ, α), the RMS error averaged over the episodes, or `None` if diverged.
pub fn lambda_run(cfg: &Config, seed: u64) -> Result<Vec<Vec<Option<f64>>>> {
    let walk = RandomWalk::new(19, -1.0, 1.0)?;
    let truth = walk.true_values();
    let mut rng = rng::stream(seed, "walk19");
    let episodes: Vec<td::Walk> = (0..cfg.lambda_episodes)
        .map(|_| walk.episode(&mut rng))
        .collect();
    let mut e = vec![0.0; 21];
    let mut out = Vec::new();
    for &lambda in &cfg.lambdas {
        let mut row = Vec::new();
        for &alpha in &cfg.lambda_alphas {
            crate::tabular::validate(alpha, 1.0, 0.0)?;
            let mut v = vec![0.0; 21];
            let mut sum = 0.0;
            let mut diverged = false;
            for ep in &episodes {
                td::td_lambda(&mut v, &mut e, ep, alpha, lambda);
                if v.iter().any(|x| !x.is_finite() || x.abs() > cfg.divergence) {
                    diverged = true;
                    break;
                }
                sum += td::rms(&v, &truth);
            }
            row.push((!diverged).then(|| sum / episodes.len() as f64));
        }
        out.push(row);
    }
    Ok(out)
}

/// Runs 13.6.2.
pub fn run(ctx: &Ctx) -> Result<Report> {
    let mut cfg = match ctx.scale {
        Scale::Full => config(),
        Scale::Smoke => smoke(),
    };
    cfg.runs = ctx.seed_count(cfg.runs)?;
    let mut report = Report::new("13.6.2", "TD(0), constant-α MC and TD(λ) on random walks");
    let cmp = seeds::run_parallel(ctx.seed, cfg.runs, |_, s| compare_run(&cfg, s), || {})?;
    let lam = seeds::run_parallel(ctx.seed, cfg.runs, |_, s| lambda_run(&cfg, s), || {})?;

    let names: Vec<String> = cfg
        .td_alphas
        .iter()
        .map(|a| format!("TD(0) α={a}"))
        .chain(cfg.mc_alphas.iter().map(|a| format!("MC α={a}")))
        .collect();
    let mut curves = Table::new("rms_curves", &["method", "episode", "mean", "low", "high"]);
    let mut series = Vec::new();
    let mut md_rows = Vec::new();
    let mut finals = serde_json::Map::new();
    for (m, name) in names.iter().enumerate() {
        let runs: Vec<Vec<f64>> = cmp.iter().map(|r| r[m].clone()).collect();
        for (t, b) in stats::curve_bands(&runs).iter().enumerate() {
            curves.push(vec![
                name.as_str().into(),
                Cell::from(t),
                b.mean.into(),
                b.low.into(),
                b.high.into(),
            ]);
        }
        let last: Vec<f64> = runs.iter().map(|r| r[r.len() - 1]).collect();
        let c = ci(&last, ctx.seed);
        finals.insert(
            name.clone(),
            json!({"mean": c.mean, "low": c.low, "high": c.high}),
        );
        md_rows.push(vec![name.clone(), fmt_ci(&c, 4)]);
        series.push(band_series(name, &runs, |t| t as f64));
    }

    let mut sweep = Table::new(
        "lambda_sweep",
        &[
            "lambda",
            "alpha",
            "mean_rms",
            "low",
            "high",
            "diverged_runs",
        ],
    );
    let mut lam_series: Vec<Series> = Vec::new();
    let mut best = Vec::new();
    for (li, &lambda) in cfg.lambdas.iter().enumerate() {
        let mut pts = Vec::new();
        let mut best_here: Option<(f64, f64)> = None;
        for (ai, &alpha) in cfg.lambda_alphas.iter().enumerate() {
            let ok: Vec<f64> = lam.iter().filter_map(|r| r[li][ai]).collect();
            let diverged = cfg.runs - ok.len();
            if ok.is_empty() {
                sweep.push(vec![
                    lambda.into(),
                    alpha.into(),
                    "".into(),
                    "".into(),
                    "".into(),
                    diverged.into(),
                ]);
                continue;
            }
            let c = ci(&ok, ctx.seed);
            sweep.push(vec![
                lambda.into(),
                alpha.into(),
                c.mean.into(),
                c.low.into(),
                c.high.into(),
                diverged.into(),
            ]);
            if diverged == 0 && c.mean < 0.55 {
                pts.push((alpha, c.mean));
            }
            if diverged == 0 && best_here.is_none_or(|b| c.mean < b.1) {
                best_here = Some((alpha, c.mean));
            }
        }
        if let Some((a, e)) = best_here {
            best.push(json!({"lambda": lambda, "best_alpha": a, "rms": e}));
        }
        lam_series.push(Series {
            name: format!("λ={lambda}"),
            points: pts,
            band: None,
        });
    }

    report.scalar(
        "config",
        json!({"runs": cfg.runs, "episodes": cfg.episodes, "lambda_episodes": cfg.lambda_episodes}),
    );
    report.scalar(
        "chapter_claim",
        "TD bootstraps: lower variance than MC, some bias; traces propagate credit faster",
    );
    report.scalar("final_rms_5_state", finals);
    report.scalar("best_alpha_per_lambda_19_state", best);
    report.table(curves);
    report.table(sweep);
    report.text(
        "final_rms.md",
        markdown_table(
            &[
                "method",
                &format!("RMS error after {} episodes [95% CI]", cfg.episodes),
            ],
            &md_rows,
        ),
    );
    let mut best_md = Vec::new();
    for b in report.scalars["best_alpha_per_lambda_19_state"]
        .as_array()
        .cloned()
        .unwrap_or_default()
    {
        best_md.push(vec![
            format!("{}", b["lambda"]),
            format!("{}", b["best_alpha"]),
            format!("{:.4}", b["rms"].as_f64().unwrap_or(f64::NAN)),
        ]);
    }
    report.text(
        "best_lambda.md",
        markdown_table(
            &[
                "λ",
                "best α on the grid",
                "RMS error (mean of the first 10 episodes)",
            ],
            &best_md,
        ),
    );
    report.figure(
        "td_vs_mc",
        "RMS error over the five states against the episode, averaged over runs with 95% bands.",
        plot::line_chart(
            &format!("5-state random walk, {} runs", cfg.runs),
            "episode",
            "RMS error",
            &series,
            false,
        )?,
    );
    report.figure(
        "td_lambda_sweep",
        "Online TD(λ) with accumulating traces on the 19-state walk: RMS error (first 10 episodes, averaged over runs) against α; points with a diverged run or an error above 0.55 left out.",
        plot::line_chart(
            &format!("19-state random walk, {} runs", cfg.runs),
            "α",
            "average RMS error over the first 10 episodes",
            &lam_series.into_iter().filter(|s| !s.points.is_empty()).collect::<Vec<_>>(),
            false,
        )?,
    );
    Ok(report)
}
