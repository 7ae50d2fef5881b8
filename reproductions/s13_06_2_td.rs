//! 13.6.2 (described in words in the chapter, no code): TD(0) against constant-α Monte Carlo on
//! the 5-state random walk, and online TD(λ) with accumulating eligibility traces on the
//! 19-state walk, both against the exact values (the settings of Sutton & Barto's figures 6.2
//! and 12.3, which the chapter's description follows).
//!
//! The comparison is the section's [`Experiment`]: a variant is a rule with its step size, a
//! record one run's error half way and at the end (`per_run.csv`). The λ sweep is a second set
//! of runs on the same seeds that the reduction makes once the comparison is folded (as 13.9.1's
//! long horizon): its tables are folds over runs (each λ's best α is chosen by the mean over
//! runs), so it has no per-seed table of its own for a second experiment to write.

use super::Scale;
use super::common::{bands_series, interval_cells, seed_mean};
use super::run_config::decimals;
use crate::pages::{methods, threshold};
use crate::report::claims::{Check, Claims};
use crate::report::plot::{self, Series};
use crate::report::values::Value;
use crate::report::{Cell, Report, Table};
use crate::results::Derived;
use crate::section::{Data, Experiment, Reduction, Seeded, header, tables};
use crate::tabular::td::{self, RandomWalk};
use crate::{Error, Result, rng, seeds, stats};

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
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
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

/// The prediction rule of a method of the 5-state comparison.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Rule {
    /// One-step TD, bootstrapping from the next state's estimate.
    Td0,
    /// Constant-α Monte Carlo, moving toward the episode's return.
    Mc,
}

impl Rule {
    /// The rule as the `method` column names it, before its step size.
    fn label(self) -> &'static str {
        match self {
            Rule::Td0 => "TD(0)",
            Rule::Mc => "MC",
        }
    }
}

/// A method of the 5-state comparison: a rule with its constant step size, written in the
/// `method` column as `TD(0) α=0.05` or `MC α=0.01` (the step size as Rust prints it, which
/// reads back to the same number).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Method {
    /// The prediction rule.
    pub rule: Rule,
    /// Its step size α.
    pub alpha: f64,
}

impl Method {
    /// The name the tables write.
    pub fn name(self) -> String {
        format!("{} α={}", self.rule.label(), self.alpha)
    }

    /// The prefix of the method's page values: `td0.05`, `mc0.01`.
    fn key(self) -> String {
        let rule = if self.rule == Rule::Td0 { "td" } else { "mc" };
        format!("{rule}{}", self.alpha)
    }
}

impl serde::Serialize for Method {
    fn serialize<S: serde::Serializer>(&self, s: S) -> std::result::Result<S::Ok, S::Error> {
        s.serialize_str(&self.name())
    }
}

impl<'de> serde::Deserialize<'de> for Method {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> std::result::Result<Self, D::Error> {
        let name = String::deserialize(d)?;
        [Rule::Td0, Rule::Mc]
            .into_iter()
            .find_map(|rule| {
                let alpha = name.strip_prefix(rule.label())?.strip_prefix(" α=")?;
                Some(Method {
                    rule,
                    alpha: alpha.parse().ok()?,
                })
            })
            .ok_or_else(|| serde::de::Error::custom(format!("not a method: {name}")))
    }
}

/// One run of one method: a row of `per_run.csv` after `method` and `seed`.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Record {
    /// The RMS error after [`half_way`] episodes.
    pub rms_half: f64,
    /// The RMS error after the last episode.
    pub rms_final: f64,
}

/// A run's episodes of the 5-state walk (drawn from `seed`, the same for every method) and the
/// exact values they are judged against.
fn walk5(cfg: &Config, seed: u64) -> Result<(Vec<td::Walk>, Vec<f64>)> {
    let walk = RandomWalk::new(WALK_5.0, WALK_5.1, WALK_5.2)?;
    let mut rng = rng::stream(seed, "walk");
    let episodes = (0..cfg.episodes).map(|_| walk.episode(&mut rng)).collect();
    Ok((episodes, walk.true_values()))
}

/// `m`'s RMS error before and after every one of `episodes`.
fn curve(m: Method, episodes: &[td::Walk], truth: &[f64]) -> Result<Vec<f64>> {
    crate::tabular::validate(m.alpha, 1.0, 0.0)?;
    let mut v = vec![V_INIT_5; WALK_5.0 + 2];
    (v[0], v[WALK_5.0 + 1]) = (0.0, 0.0);
    let mut out = vec![td::rms(&v, truth)];
    for ep in episodes {
        match m.rule {
            Rule::Td0 => td::td0(&mut v, ep, m.alpha),
            Rule::Mc => td::constant_alpha_mc(&mut v, ep, m.alpha),
        }
        out.push(td::rms(&v, truth));
    }
    Ok(out)
}

/// Per run: the RMS error after every episode for each method (TD alphas, then MC alphas), all
/// on the run's one set of episodes (what `benches/tabular.rs` times).
pub fn compare_run(cfg: &Config, seed: u64) -> Result<Vec<Vec<f64>>> {
    let (episodes, truth) = walk5(cfg, seed)?;
    TdMc::variants(cfg)
        .into_iter()
        .map(|m| curve(m, &episodes, &truth))
        .collect()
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

/// 13.6.2 as an experiment of the section contract.
pub struct TdMc;

impl Experiment for TdMc {
    // Curves: the RMS error after every episode.
    header! {
        "13.6.2": "TD(0) against constant-α MC, and TD(λ) with accumulating traces, on random \
                   walks";
        Config, Variant = Method, Record, Curves = Vec<f64>, Reduction = Folds
    }
    const SEEDS: &'static str = "runs";
    const PER_SEED_TABLE: &'static str = "per_run";
    const VARIANT_COLUMN: &'static str = "method";

    fn config(scale: Scale) -> Config {
        match scale {
            Scale::Full => config(),
            Scale::Smoke => smoke(),
        }
    }
    fn variants(cfg: &Config) -> Vec<Method> {
        let of = |rule, alphas: &[f64]| -> Vec<Method> {
            alphas.iter().map(|&alpha| Method { rule, alpha }).collect()
        };
        [of(Rule::Td0, &cfg.td_alphas), of(Rule::Mc, &cfg.mc_alphas)].concat()
    }
    fn run_seed(cfg: &Config, m: Method, seed: u64) -> Result<(Record, Vec<f64>)> {
        let (episodes, truth) = walk5(cfg, seed)?;
        let c = curve(m, &episodes, &truth)?;
        let record = Record {
            rms_half: c[half_way(cfg.episodes)],
            rms_final: c[c.len() - 1],
        };
        Ok((record, c))
    }
    fn derive(d: &Data<'_, Self>) -> Result<Derived> {
        derive(d)
    }
}

/// The fold of the comparison's runs: every run's curve, method by method (the bands need
/// every run's value at each episode), and the base seed, from which the reduction runs the λ
/// sweep on the same seeds.
#[derive(Default)]
pub struct Folds {
    base_seed: Option<u64>,
    by: Vec<(Method, Vec<Vec<f64>>)>,
}

impl Reduction<TdMc> for Folds {
    fn add(&mut self, run: &Seeded<TdMc>, curve: Vec<f64>) -> Result<()> {
        self.base_seed.get_or_insert(run.seed);
        match self.by.last_mut() {
            Some((m, runs)) if *m == run.variant => runs.push(curve),
            _ => self.by.push((run.variant, vec![curve])),
        }
        Ok(())
    }

    fn finish(self, cfg: &Config, report: &mut Report) -> Result<()> {
        let mut curves = Table::new("rms_curves", &["method", "episode", "mean", "low", "high"]);
        let mut series = Vec::new();
        for (m, runs) in &self.by {
            let name = m.name();
            let bands = stats::curve_bands(runs);
            for (t, b) in bands.iter().enumerate() {
                let mut row = vec![name.as_str().into(), Cell::from(t)];
                row.extend(interval_cells(b));
                curves.push(row);
            }
            series.push(bands_series(&name, &bands, |t| t as f64));
        }
        report.table(curves);
        let base = self
            .base_seed
            .ok_or_else(|| Error::format(TdMc::ID, "no runs"))?;
        let lam_series = lambda_sweep(cfg, base, report)?;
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
                    families: self.by.iter().map(|(m, _)| usize::from(m.rule == Rule::Mc)).collect(),
                    ..Default::default()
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
                &lam_series,
                false,
                // The largest λ keep only their smallest step sizes, one or two points each;
                // the axis reaches the clip, so the reader sees where points are left out.
                &plot::Look {
                    markers: true,
                    families: Vec::new(),
                    reach: vec![FIGURE_CLIP],
                    ..Default::default()
                },
            )?,
        );
        Ok(())
    }
}

/// The table of the sweep's (λ, α) cells over runs.
const SWEEP: &str = "lambda_sweep";
/// The table of every run's error at each λ's best α.
const BEST: &str = "lambda_best_per_run";

/// One run's error at its λ's best α (best by the mean over runs): a row of
/// `lambda_best_per_run.csv`.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct AtBest {
    /// λ.
    pub lambda: f64,
    /// λ's best α on the grid.
    pub alpha: f64,
    /// The run seed.
    pub seed: u64,
    /// The run's RMS error there, averaged over the sweep's episodes.
    pub rms: f64,
}

/// The columns of a `lambda_sweep.csv` row the derivation reads (the row also has the mean and
/// interval of the error, empty where every run diverged).
#[derive(Debug, Clone, PartialEq, serde::Deserialize)]
pub struct SweepCell {
    /// λ.
    pub lambda: f64,
    /// α.
    pub alpha: f64,
    /// How many runs diverged at this (λ, α).
    pub diverged_runs: usize,
}

/// Runs the λ sweep on the comparison's seeds from `base`, writes its two tables and returns
/// the figure's series (one per λ with a point left).
fn lambda_sweep(cfg: &Config, base: u64, report: &mut Report) -> Result<Vec<Series>> {
    let (seeds, lam): (Vec<u64>, Vec<_>) =
        seeds::Grid::new("13.6.2 19-state", base, &[()], cfg.runs)
            .collect(|_, r| Ok((r.seed, lambda_run(cfg, r.seed)?)))?
            .remove(0)
            .into_iter()
            .unzip();
    let columns = [
        "lambda",
        "alpha",
        "mean_rms",
        "low",
        "high",
        "diverged_runs",
    ];
    let mut sweep = Table::new(SWEEP, &columns);
    let (mut series, mut at_best) = (Vec::new(), Vec::new());
    for (li, &lambda) in cfg.lambdas.iter().enumerate() {
        let mut points = Vec::new();
        let mut best: Option<(usize, f64)> = None;
        for (ai, &alpha) in cfg.lambda_alphas.iter().enumerate() {
            let ok: Vec<f64> = lam.iter().filter_map(|r| r[li][ai]).collect();
            let diverged = cfg.runs - ok.len();
            let mut row = vec![lambda.into(), alpha.into()];
            if ok.is_empty() {
                row.extend(["".into(), "".into(), "".into()]);
            } else {
                let c = super::common::SeedStat::of(&ok).ci;
                row.extend(interval_cells(&c));
                if diverged == 0 && c.mean < FIGURE_CLIP {
                    points.push((alpha, c.mean));
                }
                if diverged == 0 && best.is_none_or(|b| c.mean < b.1) {
                    best = Some((ai, c.mean));
                }
            }
            row.push(diverged.into());
            sweep.push(row);
        }
        if let Some((ai, _)) = best {
            let alpha = cfg.lambda_alphas[ai];
            at_best.extend(seeds.iter().zip(&lam).filter_map(|(&seed, r)| {
                r[li][ai].map(|rms| AtBest {
                    lambda,
                    alpha,
                    seed,
                    rms,
                })
            }));
        }
        if !points.is_empty() {
            series.push(Series {
                name: format!("λ={lambda}"),
                points,
                band: None,
            });
        }
    }
    report.table(sweep);
    report.table(tables::write(BEST, &at_best)?);
    Ok(series)
}

/// The λ the page singles out as the intermediate one.
const LAMBDA_MID: f64 = 0.8;

/// The walks' settings and the figure's clip.
fn setting_values(cfg: &Config) -> Vec<Value> {
    let walk = |name: &str, x: f64| Value::number(name, x, "", "random walk (Sutton & Barto)", 0);
    vec![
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
            half_way(cfg.episodes) as f64,
            "episodes",
            "the episode at which per_run.csv also records the error",
            0,
        ),
    ]
}

/// What the sweep's tables say, per λ of the grid: every run's error at the best α (empty
/// where every run diverged at every α), the best α (NaN there) and the smallest α at which
/// some run diverged.
struct Sweep {
    at_best: Vec<Vec<f64>>,
    best_alpha: Vec<f64>,
    diverging: Vec<Option<f64>>,
    /// Every (λ, α) cell.
    cells: Vec<SweepCell>,
}

impl Sweep {
    fn read(d: &Data<'_, TdMc>) -> Result<Sweep> {
        let best: Vec<AtBest> = tables::read(d.section, BEST)?;
        let cells: Vec<SweepCell> = tables::read(d.section, SWEEP)?;
        let of = |l: f64| best.iter().filter(move |b| b.lambda == l);
        let lambdas = &d.config.lambdas;
        Ok(Sweep {
            at_best: lambdas
                .iter()
                .map(|&l| of(l).map(|b| b.rms).collect())
                .collect(),
            best_alpha: lambdas
                .iter()
                .map(|&l| of(l).next().map_or(f64::NAN, |b| b.alpha))
                .collect(),
            diverging: lambdas
                .iter()
                .map(|&l| {
                    cells
                        .iter()
                        .filter(|c| c.lambda == l && c.diverged_runs > 0)
                        .map(|c| c.alpha)
                        .reduce(f64::min)
                })
                .collect(),
            cells,
        })
    }
}

/// The values and claims of the 13.6.2 page, from the per-run records and the sweep's tables.
fn derive(d: &Data<'_, TdMc>) -> Result<Derived> {
    let cfg = &d.config;
    let mut values = d.section.config_values();
    values.extend(setting_values(cfg));
    let td = |i: usize| Method {
        rule: Rule::Td0,
        alpha: cfg.td_alphas[i],
    };
    let mc = |i: usize| Method {
        rule: Rule::Mc,
        alpha: cfg.mc_alphas[i],
    };
    let finals = |m: Method| d.column(m, |r| r.rms_final);
    let halves = |m: Method| d.column(m, |r| r.rms_half);
    let mean_of = |name: &str, xs: &[f64]| seed_mean(name, xs, "RMS error", 3);
    let variants = TdMc::variants(cfg);
    for &m in &variants {
        values.push(mean_of(&format!("{}.final", m.key()), &finals(m)));
    }
    for m in [td(0), mc(0)] {
        values.push(mean_of(&format!("{}.half", m.key()), &halves(m)));
    }
    let sw = Sweep::read(d)?;
    let lambdas = &cfg.lambdas;
    let last = lambdas.len() - 1;
    let mid = lambdas
        .iter()
        .position(|&l| l == LAMBDA_MID)
        .ok_or_else(|| Error::format(TdMc::ID, "λ = 0.8 is not on the sweep's grid"))?;
    let first_diverging = sw
        .diverging
        .iter()
        .position(Option::is_some)
        .unwrap_or(lambdas.len());
    let tail: Vec<f64> = sw.diverging[first_diverging..]
        .iter()
        .flatten()
        .copied()
        .collect();
    let lambda_value =
        |name: &str, x: f64, what: &str| Value::number(name, x, "", what, decimals(x));
    let setting = |name: &str, x: f64| Value::number(name, x, "", "setting", decimals(x));
    values.extend([
        setting("alpha.td_small", td(0).alpha),
        setting("alpha.td_mid", td(1).alpha),
        setting("alpha.td_large", td(2).alpha),
        setting("alpha.mc_small", mc(0).alpha),
        setting("alpha.mc_next", mc(1).alpha),
        setting("lambda.td0", lambdas[0]),
        setting("lambda.mid", LAMBDA_MID),
        setting("lambda.mc", lambdas[last]),
    ]);
    for (l, xs) in lambdas.iter().zip(&sw.at_best) {
        values.push(mean_of(&format!("lambda{l}.at_best"), xs));
    }
    for (l, &a) in lambdas.iter().zip(&sw.best_alpha) {
        let what = format!("the best α on the grid at λ = {l}");
        values.push(lambda_value(&format!("lambda{l}.best_alpha"), a, &what));
    }
    values.extend([
        lambda_value(
            "lambda.first_diverging",
            lambdas.get(first_diverging).copied().unwrap_or(f64::NAN),
            "the smallest λ at which some run diverges at some α",
        ),
        lambda_value(
            "lambda.last_stable",
            lambdas[first_diverging.saturating_sub(1)],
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
    let (td05, td10, td15) = (finals(td(0)), finals(td(1)), finals(td(2)));
    let (mc01, mc02) = (finals(mc(0)), finals(mc(1)));
    let power = |name: &str, a: &[f64], b: &[f64]| {
        super::common::detectable_difference(name, a, b, true, "RMS error", 4)
    };
    values.push(power("mc0.02_vs_td0.15.final", &mc02, &td15));
    values.push(power("td0.1_vs_td0.05.final", &td10, &td05));
    values.extend(super::common::power_settings());
    let mut c = Claims::new(&values);
    let paired = |a: &[f64], b: &[f64]| Check::greater(a, b, true);
    // "Every TD(0) step size ends below every constant-α MC step size": every pair of mean
    // final errors, and, over the runs, the closest pair (the largest TD mean, the smallest MC).
    let of_rule = |rule: Rule| -> Vec<Vec<f64>> {
        variants
            .iter()
            .filter(|m| m.rule == rule)
            .map(|&m| finals(m))
            .collect()
    };
    let (td_all, mc_all) = (of_rule(Rule::Td0), of_rule(Rule::Mc));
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
    c.check("td_smallest_lower_at_end", paired(&halves(td(0)), &td05));
    c.check("mc_smallest_lower_at_end", paired(&halves(mc(0)), &mc01));
    c.check("mc_smallest_not_lowest", paired(&mc01, &mc02));
    c.check("lambda_beats_td0", paired(&sw.at_best[0], &sw.at_best[mid]));
    c.check(
        "lambda_beats_mc",
        paired(&sw.at_best[last], &sw.at_best[mid]),
    );
    divergence_checks(&mut c, lambdas, &sw);
    let claims = c.finish()?;
    Ok(Derived {
        values,
        claims,
        figures: Vec::new(),
    })
}

/// The sweep's claims about the best α and where runs diverge.
fn divergence_checks(c: &mut Claims, lambdas: &[f64], sw: &Sweep) {
    // "never rises as λ grows": no step of the λ grid at which the best α goes up (a λ without
    // a best α, every run diverged, counts as a rise).
    let rises = sw
        .best_alpha
        .windows(2)
        .filter(|w| w[1].partial_cmp(&w[0]).is_none_or(|o| o.is_gt()))
        .count();
    c.check(
        "best_alpha_falls",
        Check::none(rises, sw.best_alpha.len().saturating_sub(1)),
    );
    // The divergence boundary is the intermediate λ the page singles out, fixed before the
    // run: no (λ, α) cell up to it has a diverged run, every larger λ has one, and there the
    // smallest diverging α falls at every step of λ.
    let to_mid: Vec<&SweepCell> = sw.cells.iter().filter(|s| s.lambda <= LAMBDA_MID).collect();
    c.check(
        "no_divergence_to_mid",
        Check::none(
            to_mid.iter().filter(|s| s.diverged_runs > 0).count(),
            to_mid.len(),
        ),
    );
    let beyond: Vec<Option<f64>> = lambdas
        .iter()
        .zip(&sw.diverging)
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
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_method_is_its_column_cell_and_back() {
        for m in TdMc::variants(&config()) {
            let name = crate::section::variant_name(m).unwrap();
            assert_eq!(name, m.name());
            let back: Method = serde_json::from_value(serde_json::json!(name)).unwrap();
            assert_eq!(back, m);
        }
        assert_eq!(
            Method {
                rule: Rule::Td0,
                alpha: 0.05
            }
            .name(),
            "TD(0) α=0.05"
        );
        assert_eq!(
            Method {
                rule: Rule::Mc,
                alpha: 0.1
            }
            .name(),
            "MC α=0.1"
        );
        assert!(serde_json::from_value::<Method>(serde_json::json!("TD(1) α=0.05")).is_err());
    }
}
