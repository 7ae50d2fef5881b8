//! 13.6.2 (described in words in the chapter, no code): TD(0) against constant-α Monte Carlo on
//! the 5-state random walk, and online TD(λ) with accumulating eligibility traces on the
//! 19-state walk, both against the exact values (the settings of Sutton & Barto's figures 6.2
//! and 12.3, which the chapter's description follows).

use super::common::{SeedStat, band_series, markdown_table};
use super::{Ctx, Scale};
use crate::pages::{methods, threshold};
use crate::report::plot::{self, Series};
use crate::report::{Cell, Report, Table};
use crate::tabular::td::{self, RandomWalk};
use crate::{Result, rng, seeds, stats};
use serde_json::json;

/// The 5-state walk of the TD(0)/MC comparison: (states, reward on the left, on the right).
pub const WALK_5: (usize, f64, f64) = (5, 0.0, 1.0);
/// The 19-state walk of the TD(λ) sweep.
pub const WALK_19: (usize, f64, f64) = (19, -1.0, 1.0);
/// Initial value of every non-terminal state in the TD(0)/MC comparison.
pub const V_INIT_5: f64 = 0.5;
/// The sweep's figure leaves out points with an error above this: high enough that λ = 1
/// (whose smallest step size already errs by 0.62) keeps a point.
pub const FIGURE_CLIP: f64 = 0.7;
/// The episode of the TD(0)/MC comparison at which `per_run.csv` also records the error
/// (half-way), to show which curves end lower than they were half way.
pub fn half_way(episodes: usize) -> usize {
    episodes / 2
}

/// Settings of both experiments.
///
/// Serialized whole as the summary's `config`, which the page's settings values are read from.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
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

/// This section's rows of the 13.10.1 method table.
pub const METHODS: &[methods::MethodRow] = {
    /// A method's row: its final RMS error, and the episodes its mean curve takes to reach 0.1.
    #[rustfmt::skip]
    const fn row(
        method: &'static str, value: &'static str, curve: &'static str,
    ) -> methods::MethodRow {
        let rms = threshold::Spec::mean_curve("rms_curves", "mean", "RMS error",
            threshold::Reach::AtMost(0.1)).only("method", curve);
        methods::MethodRow::new(method, ["model-free", "none", "on-policy"],
            "RMS error after 100 episodes", value, rms)
            .against(methods::Reference::Text("0 (exact values)"))
    }
    &[
        row("TD(0), α = 0.05", "td0.05.final", "TD(0) α=0.05"),
        row("constant-α MC, α = 0.02", "mc0.02.final", "MC α=0.02"),
    ]
};

/// The full-scale settings.
pub fn config() -> Config {
    Config {
        runs: 1000,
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
    let walk = RandomWalk::new(WALK_5.0, WALK_5.1, WALK_5.2)?;
    let truth = walk.true_values();
    let mut rng = rng::stream(seed, "walk");
    let episodes: Vec<td::Walk> = (0..cfg.episodes).map(|_| walk.episode(&mut rng)).collect();
    let mut out = Vec::new();
    for (k, &alpha) in cfg.td_alphas.iter().chain(&cfg.mc_alphas).enumerate() {
        crate::tabular::validate(alpha, 1.0, 0.0)?;
        let mut v = vec![V_INIT_5; WALK_5.0 + 2];
        (v[0], v[WALK_5.0 + 1]) = (0.0, 0.0);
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
    let walk = RandomWalk::new(WALK_19.0, WALK_19.1, WALK_19.2)?;
    let truth = walk.true_values();
    let mut rng = rng::stream(seed, "walk19");
    let episodes: Vec<td::Walk> = (0..cfg.lambda_episodes)
        .map(|_| walk.episode(&mut rng))
        .collect();
    let mut e = vec![0.0; WALK_19.0 + 2];
    let mut out = Vec::new();
    for &lambda in &cfg.lambdas {
        let mut row = Vec::new();
        for &alpha in &cfg.lambda_alphas {
            crate::tabular::validate(alpha, 1.0, 0.0)?;
            let mut v = vec![0.0; WALK_19.0 + 2];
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
    let over_runs = |label| seeds::Grid::new(label, ctx.seed, &[()], cfg.runs);
    // Each run's result beside the seed the runner gave it, which the per-run tables record.
    let (cmp_seeds, cmp): (Vec<u64>, Vec<_>) = over_runs("13.6.2 5-state")
        .collect(|_, r| Ok((r.seed, compare_run(&cfg, r.seed)?)))?
        .remove(0)
        .into_iter()
        .unzip();
    let (lam_seeds, lam): (Vec<u64>, Vec<_>) = over_runs("13.6.2 19-state")
        .collect(|_, r| Ok((r.seed, lambda_run(&cfg, r.seed)?)))?
        .remove(0)
        .into_iter()
        .unzip();

    let names: Vec<String> = cfg
        .td_alphas
        .iter()
        .map(|a| format!("TD(0) α={a}"))
        .chain(cfg.mc_alphas.iter().map(|a| format!("MC α={a}")))
        .collect();
    let mut curves = Table::new("rms_curves", &["method", "episode", "mean", "low", "high"]);
    // One row per run and method: the numbers the page's claims test, paired by run.
    let mut per_run = Table::new("per_run", &["method", "seed", "rms_half", "rms_final"]);
    let mut series = Vec::new();
    let mut md_rows = Vec::new();
    let mut finals = serde_json::Map::new();
    for (m, name) in names.iter().enumerate() {
        let runs: Vec<Vec<f64>> = cmp.iter().map(|r| r[m].clone()).collect();
        for (t, b) in stats::curve_bands(&runs).iter().enumerate() {
            let mut row = vec![name.as_str().into(), Cell::from(t)];
            row.extend(super::common::interval_cells(b));
            curves.push(row);
        }
        for (&seed, r) in cmp_seeds.iter().zip(&runs) {
            per_run.push(vec![
                name.as_str().into(),
                Cell::from(seed),
                r[half_way(cfg.episodes)].into(),
                r[r.len() - 1].into(),
            ]);
        }
        let last: Vec<f64> = runs.iter().map(|r| r[r.len() - 1]).collect();
        let s = SeedStat::of(&last);
        let c = &s.ci;
        finals.insert(
            name.clone(),
            json!({"mean": c.mean, "low": c.low, "high": c.high}),
        );
        md_rows.push(vec![name.clone(), s.md(4)]);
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
    // Every run's error at each λ's best α (best by the mean over runs), paired by run.
    let mut best_per_run = Table::new("lambda_best_per_run", &["lambda", "alpha", "seed", "rms"]);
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
            let s = SeedStat::of(&ok);
            let [mean, low, high] = s.cells();
            sweep.push(vec![
                lambda.into(),
                alpha.into(),
                mean,
                low,
                high,
                diverged.into(),
            ]);
            let c = s.ci;
            if diverged == 0 && c.mean < FIGURE_CLIP {
                pts.push((alpha, c.mean));
            }
            if diverged == 0 && best_here.is_none_or(|b| c.mean < b.1) {
                best_here = Some((alpha, c.mean));
            }
        }
        if let Some((a, e)) = best_here {
            best.push(json!({"lambda": lambda, "best_alpha": a, "rms": e}));
            let ai = cfg
                .lambda_alphas
                .iter()
                .position(|&x| x == a)
                .expect("the best α is on the grid");
            for (&seed, r) in lam_seeds.iter().zip(&lam) {
                if let Some(x) = r[li][ai] {
                    best_per_run.push(vec![lambda.into(), a.into(), Cell::from(seed), x.into()]);
                }
            }
        }
        lam_series.push(Series {
            name: format!("λ={lambda}"),
            points: pts,
            band: None,
        });
    }

    report.scalar("config", &cfg);
    report.scalar(
        "chapter_claim",
        "TD bootstraps: lower variance than MC, some bias; traces propagate credit faster",
    );
    report.scalar("final_rms_5_state", finals);
    report.scalar("best_alpha_per_lambda_19_state", best);
    report.table(curves);
    report.table(per_run);
    report.table(sweep);
    report.table(best_per_run);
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
        plot::line_chart_with(
            &format!("5-state random walk, {} runs", cfg.runs),
            "episode",
            "RMS error",
            &series,
            false,
            // TD(0)'s step sizes one family (solid blues), MC's the other (dashed reds).
            &plot::Look {
                markers: false,
                families: (cfg.td_alphas.iter().map(|_| 0))
                    .chain(cfg.mc_alphas.iter().map(|_| 1))
                    .collect(),
            },
        )?,
    );
    report.figure(
        "td_lambda_sweep",
        &format!("Online TD(λ) with accumulating traces on the 19-state walk: RMS error (first 10 episodes, averaged over runs) against α; points with a diverged run or an error above {FIGURE_CLIP} left out."),
        plot::line_chart_with(
            &format!("19-state random walk, {} runs", cfg.runs),
            "α",
            "average RMS error over the first 10 episodes",
            &lam_series.into_iter().filter(|s| !s.points.is_empty()).collect::<Vec<_>>(),
            false,
            // The largest λ keep only their smallest step sizes, one or two points each.
            &plot::Look {
                markers: true,
                families: Vec::new(),
            },
        )?,
    );
    Ok(report)
}

/// The λ the page singles out as the intermediate one.
const LAMBDA_MID: f64 = 0.8;

/// The values and claims of the 13.6.2 page, from the committed per-run tables and the sweep.
pub fn derive(s: &crate::results::Section) -> Result<crate::results::Derived> {
    use super::run_config::decimals;
    use crate::report::claims::{Check, Claims};
    use crate::report::values::Value;
    let mut values = s.config_values();
    // The settings this run recorded, not `config()`: a smoke-scale run has other episodes.
    let rc = super::run_config::RunConfig::of(s)?;
    let (td_alphas, mc_alphas) = (rc.numbers("td_alphas")?, rc.numbers("mc_alphas")?);
    let lambda_grid = rc.numbers("lambdas")?;
    let episodes = rc.number("episodes")? as usize;
    let walk = |name: &str, x: f64| Value::number(name, x, "", "random walk (Sutton & Barto)", 0);
    values.extend([
        walk("walk5.states", WALK_5.0 as f64),
        walk("walk5.left_reward", WALK_5.1),
        walk("walk5.right_reward", WALK_5.2),
        Value::number("walk5.v_init", V_INIT_5, "", "setting", 1),
        walk("walk19.states", WALK_19.0 as f64),
        walk("walk19.left_reward", WALK_19.1),
        walk("walk19.right_reward", WALK_19.2),
        Value::number(
            "figure.clip",
            FIGURE_CLIP,
            "",
            "upper clip of the sweep's figure",
            2,
        ),
        Value::number(
            "half_way",
            half_way(episodes) as f64,
            "episodes",
            "the episode at which per_run.csv also records the error",
            0,
        ),
    ]);
    let per_run = s.table("per_run")?;
    let col =
        |method: &str, c: &str| -> Result<Vec<f64>> { per_run.filter("method", method)?.f64s(c) };
    // The method names of the run: `TD(0) α=0.05`, `MC α=0.01`, ...
    let td = |i: usize| format!("TD(0) α={}", td_alphas[i]);
    let mc = |i: usize| format!("MC α={}", mc_alphas[i]);
    let finals = |m: &str| col(m, "rms_final");
    let halves = |m: &str| col(m, "rms_half");
    let (td05, td10, td15) = (finals(&td(0))?, finals(&td(1))?, finals(&td(2))?);
    let (mc01, mc02) = (finals(&mc(0))?, finals(&mc(1))?);
    let (td05_half, mc01_half) = (halves(&td(0))?, halves(&mc(0))?);
    let mean_of = |name: &str, xs: &[f64]| super::common::seed_mean(name, xs, "RMS error", 3);
    values.extend([
        mean_of("td0.05.final", &td05),
        mean_of("td0.1.final", &td10),
        mean_of("td0.15.final", &td15),
        mean_of("mc0.01.final", &mc01),
        mean_of("mc0.02.final", &mc02),
        mean_of("td0.05.half", &td05_half),
        mean_of("mc0.01.half", &mc01_half),
    ]);

    // The λ sweep: each λ's best α, every run's error there, and where runs diverge.
    let best = s.table("lambda_best_per_run")?;
    let at_best = |lambda: &str| -> Result<Vec<f64>> { best.filter("lambda", lambda)?.f64s("rms") };
    let (l0, l08, l1) = (
        at_best(&format!("{:?}", lambda_grid[0]))?,
        at_best(&format!("{LAMBDA_MID:?}"))?,
        at_best(&format!("{:?}", lambda_grid.last().unwrap_or(&f64::NAN)))?,
    );
    // NaN when every run diverged at every α of this λ (no best α).
    let best_alpha = |lambda: &str| -> Result<f64> {
        Ok(best
            .filter("lambda", lambda)?
            .f64s("alpha")?
            .first()
            .copied()
            .unwrap_or(f64::NAN))
    };
    let lambda_names: Vec<String> = lambda_grid.iter().map(|l| format!("{l:?}")).collect();
    let best_alphas: Vec<f64> = lambda_names
        .iter()
        .map(|l| best_alpha(l))
        .collect::<Result<_>>()?;
    let sweep = s.table("lambda_sweep")?;
    let (sl, sa, sd) = (
        sweep.f64s("lambda")?,
        sweep.f64s("alpha")?,
        sweep.f64s("diverged_runs")?,
    );
    let smallest_diverging = |lambda: f64| -> Option<f64> {
        (0..sl.len())
            .filter(|&i| sl[i] == lambda && sd[i] > 0.0)
            .map(|i| sa[i])
            .reduce(f64::min)
    };
    let diverging: Vec<Option<f64>> = lambda_grid.iter().map(|&l| smallest_diverging(l)).collect();
    let first_diverging = lambda_grid
        .iter()
        .position(|&l| smallest_diverging(l).is_some())
        .unwrap_or(lambda_grid.len());
    let tail: Vec<f64> = diverging[first_diverging..]
        .iter()
        .flatten()
        .copied()
        .collect();
    let lambda_value =
        |name: &str, x: f64, what: &str| Value::number(name, x, "", what, decimals(x));
    let setting = |name: &str, x: f64| Value::number(name, x, "", "setting", decimals(x));
    values.extend([
        setting("alpha.td_small", td_alphas[0]),
        setting("alpha.td_mid", td_alphas[1]),
        setting("alpha.td_large", td_alphas[2]),
        setting("alpha.mc_small", mc_alphas[0]),
        setting("alpha.mc_next", mc_alphas[1]),
        setting("lambda.td0", lambda_grid[0]),
        setting("lambda.mid", LAMBDA_MID),
        setting("lambda.mc", *lambda_grid.last().unwrap_or(&f64::NAN)),
        super::common::seed_mean("lambda0.at_best", &l0, "RMS error", 3),
        super::common::seed_mean("lambda0.8.at_best", &l08, "RMS error", 3),
        super::common::seed_mean("lambda1.at_best", &l1, "RMS error", 3),
        lambda_value(
            "lambda0.best_alpha",
            best_alphas[0],
            "the best α on the grid at λ = 0",
        ),
        lambda_value(
            "lambda0.8.best_alpha",
            best_alpha(&format!("{LAMBDA_MID:?}"))?,
            "the best α on the grid at λ = 0.8",
        ),
        lambda_value(
            "lambda1.best_alpha",
            *best_alphas.last().unwrap_or(&f64::NAN),
            "the best α on the grid at λ = 1",
        ),
        lambda_value(
            "lambda.first_diverging",
            lambda_grid
                .get(first_diverging)
                .copied()
                .unwrap_or(f64::NAN),
            "the smallest λ at which some run diverges at some α",
        ),
        lambda_value(
            "lambda.last_stable",
            lambda_grid[first_diverging.saturating_sub(1)],
            "the largest λ at which no run diverges at any α",
        ),
        lambda_value(
            "alpha.diverging_first",
            tail.first().copied().unwrap_or(f64::NAN),
            "the smallest diverging α at the first λ with divergence",
        ),
        lambda_value(
            "alpha.diverging_last",
            tail.last().copied().unwrap_or(f64::NAN),
            "the smallest diverging α at λ = 1",
        ),
    ]);
    values.push(super::common::detectable_difference(
        "mc0.02_vs_td0.15.final",
        &mc02,
        &td15,
        true,
        "RMS error",
        4,
    ));
    values.push(super::common::detectable_difference(
        "td0.1_vs_td0.05.final",
        &td10,
        &td05,
        true,
        "RMS error",
        4,
    ));
    values.extend(super::common::power_settings());
    let mut c = Claims::new(&values);
    let paired = |a: &[f64], b: &[f64]| Check::Greater {
        a: a.to_vec(),
        b: b.to_vec(),
        shift: 0.0,
        paired: true,
    };
    // "Every TD(0) step size ends below every constant-α MC step size": every pair of mean
    // final errors, and, over the runs, the closest pair (the largest TD mean, the smallest MC).
    let td_all: Vec<Vec<f64>> = (0..td_alphas.len())
        .map(|i| finals(&td(i)))
        .collect::<Result<_>>()?;
    let mc_all: Vec<Vec<f64>> = (0..mc_alphas.len())
        .map(|i| finals(&mc(i)))
        .collect::<Result<_>>()?;
    let means = |xs: &[Vec<f64>]| -> Vec<f64> { xs.iter().map(|x| stats::mean(x)).collect() };
    let (td_means, mc_means) = (means(&td_all), means(&mc_all));
    let extreme = |m: &[f64], largest: bool| {
        (0..m.len())
            .reduce(|i, j| if (m[j] > m[i]) == largest { j } else { i })
            .unwrap_or(0)
    };
    let (td_worst, mc_best) = (extreme(&td_means, true), extreme(&mc_means, false));
    c.check("td_below_mc", Check::every_below(&td_means, &mc_means));
    c.check(
        "td_below_mc_closest",
        paired(&mc_all[mc_best], &td_all[td_worst]),
    );
    c.check("td_smaller_lower_1", paired(&td10, &td05));
    c.check("td_smaller_lower_2", paired(&td15, &td10));
    c.check("td_smallest_lower_at_end", paired(&td05_half, &td05));
    c.check("mc_smallest_lower_at_end", paired(&mc01_half, &mc01));
    c.check("mc_smallest_not_lowest", paired(&mc01, &mc02));
    c.check("lambda_beats_td0", paired(&l0, &l08));
    c.check("lambda_beats_mc", paired(&l1, &l08));
    // "never rises as λ grows": no step of the λ grid at which the best α goes up (a λ without
    // a best α, every run diverged, counts as a rise).
    let rises = best_alphas
        .windows(2)
        .filter(|w| w[1].partial_cmp(&w[0]).is_none_or(|o| o.is_gt()))
        .count();
    c.check(
        "best_alpha_falls",
        Check::none(rises, best_alphas.len().saturating_sub(1)),
    );
    // The divergence boundary is the intermediate λ the page singles out, fixed before the
    // run: no (λ, α) cell up to it has a diverged run, every larger λ has one, and there the
    // smallest diverging α falls at every step of λ.
    let cells_to_mid: Vec<usize> = (0..sl.len()).filter(|&i| sl[i] <= LAMBDA_MID).collect();
    c.check(
        "no_divergence_to_mid",
        Check::none(
            cells_to_mid.iter().filter(|&&i| sd[i] > 0.0).count(),
            cells_to_mid.len(),
        ),
    );
    let beyond: Vec<Option<f64>> = lambda_grid
        .iter()
        .zip(&diverging)
        .filter(|(l, _)| **l > LAMBDA_MID)
        .map(|(_, d)| *d)
        .collect();
    c.check(
        "divergence_beyond_mid",
        Check::all(beyond.iter().flatten().count(), beyond.len()),
    );
    let falls = beyond
        .windows(2)
        .filter(|w| matches!((w[0], w[1]), (Some(a), Some(b)) if b < a))
        .count();
    c.check(
        "diverging_alpha_falls",
        Check::all(falls, beyond.len().saturating_sub(1)),
    );
    let claims = c.finish()?;
    Ok(crate::results::Derived {
        values,
        claims,
        figures: Vec::new(),
    })
}
