//! 13.9.1: exploration on the chapter's 5-armed Gaussian bandit.
//!
//! The chapter compares, in one unseeded run of 1000 pulls, ε-greedy with ε = 0.1 multiplied by
//! 0.995 after every pull, and softmax with τ_t = 5 / ln(t + 1), both on sample-average
//! estimates. We run exactly those two, add UCB1 and Gaussian Thompson sampling (named in the
//! chapter's text), average over many runs with 95% intervals, draw the Lai–Robbins asymptotic
//! rate C·ln t, and continue to a longer horizon to show where each strategy's regret goes.
//!
//! The short runs are the per-seed experiment (`per_run.csv`, its names from before the section
//! contract); the long runs, on seeds of their own, are run by the reduction once the short ones
//! are in and written as a second typed table (`long_per_run.csv`).

use super::Scale;
use super::common::{bands_series, interval_cells, line_series, seed_count, seed_mean};
use crate::bandit::{Learner, Strategy, lai_robbins_constant};
use crate::env::{Env, GaussianBandit};
use crate::pages::methods::{self, MethodRow};
use crate::pages::threshold;
use crate::report::claims::{Check, Claims, Rel};
use crate::report::plot::{self, Series};
use crate::report::values::Value;
use crate::report::{Cell, Report, Table};
use crate::section::{Data, Experiment, Reduction, Seeded, header, tables};
use crate::stats::{self, CurveBands, Interval};
use crate::{Error, Result, rng, seeds};

/// The experiment's settings: serialized whole as the summary's `config`.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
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
    /// The strategies with their settings, the chapter's two first.
    pub strategies: Vec<Strategy>,
}

/// The strategies compared, by the names the tables write.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Method {
    /// ε-greedy with ε decayed after every pull.
    EpsilonGreedy,
    /// Softmax with τ_t = τ₀ / ln(t + 1).
    Softmax,
    /// UCB1.
    Ucb1,
    /// Gaussian Thompson sampling.
    Thompson,
}

impl Method {
    /// Which method a strategy is.
    pub fn of(s: &Strategy) -> Method {
        match s {
            Strategy::EpsilonGreedy { .. } => Method::EpsilonGreedy,
            Strategy::Softmax { .. } => Method::Softmax,
            Strategy::Ucb1 { .. } => Method::Ucb1,
            Strategy::GaussianThompson { .. } => Method::Thompson,
        }
    }

    /// The method's strategy with its settings in `cfg`.
    fn strategy(self, cfg: &Config) -> Result<Strategy> {
        cfg.strategies
            .iter()
            .copied()
            .find(|s| Method::of(s) == self)
            .ok_or_else(|| Error::format("config of 13.9.1", format!("no strategy {self:?}")))
    }
}

/// One of this section's rows of the 13.10.1 method table.
#[rustfmt::skip]
const fn row(method: &'static str, value: &'static str) -> MethodRow {
    let lai_robbins = "Lai–Robbins C: no consistent strategy beats C·ln t as t grows";
    MethodRow::new(method, ["model-free", "none", "—"], "regret at t = 1000", value,
        threshold::Spec::Text("– (regret is the measure)"))
        .against(methods::Reference::value("lai_robbins.c", lai_robbins))
}

/// This section's rows of the 13.10.1 method table.
pub const METHODS: &[MethodRow] = &[
    row("ε-greedy, decaying ε", "epsilon_greedy.regret"),
    row("softmax, decaying τ", "softmax.regret"),
    row("UCB1", "ucb1.regret"),
    row("Thompson sampling", "thompson.regret"),
];

/// The chapter's settings plus our additions, at `scale`.
pub fn config(scale: Scale) -> Config {
    let (runs, long_pulls, long_runs) = scale.pick((10_000, 20_000, 1_000), (200, 2_000, 50));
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

/// One short run's numbers: a row of `per_run.csv`.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Record {
    /// Cumulative regret at the end of the run.
    pub regret: f64,
    /// Share of its pulls on the best arm.
    pub best_share: f64,
}

/// One long run's numbers: a row of `long_per_run.csv`.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct LongRecord {
    /// The strategy.
    pub strategy: Method,
    /// The run seed (the short run's of the same index plus [`LONG_SEED_OFFSET`]).
    pub seed: u64,
    /// Regret at a quarter of the long horizon.
    pub regret_quarter: f64,
    /// At half of it.
    pub regret_half: f64,
    /// At its end.
    pub regret_end: f64,
    /// Share of the last 1000 pulls on the best arm.
    pub late_best_share: f64,
    /// The arm pulled most often in the last 1000 pulls.
    pub late_top_arm: usize,
}

/// What the known model gives: the summary's `exact`.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize, Default)]
pub struct Exact {
    /// C = Σ 2/Δ over the suboptimal arms.
    pub lai_robbins_constant: f64,
}

/// The offset from the base seed of the long runs' base seed, which keeps them disjoint from
/// the short runs.
pub const LONG_SEED_OFFSET: u64 = 1_000_000;

/// Pulls between two recorded points of a long run.
const LONG_EVERY: usize = 100;

/// The name of the long runs' table.
pub const LONG_PER_RUN: &str = "long_per_run";

/// 13.9.1 as an experiment of the section contract.
pub struct Bandit;

impl Experiment for Bandit {
    // Curves: the cumulative regret after every pull.
    header! {
        "13.9.1": "Exploration: ε-greedy, softmax, UCB1 and Thompson sampling on a 5-armed \
                   bandit";
        Config, Variant = Method, Record, Curves = Vec<f64>, Exact, Reduction = Folds
    }
    const PER_SEED_TABLE: &'static str = "per_run";
    const VARIANT_COLUMN: &'static str = "strategy";
    const SEEDS: &'static str = "runs";

    fn config(scale: Scale) -> Config {
        config(scale)
    }
    fn variants(cfg: &Config) -> Vec<Method> {
        cfg.strategies.iter().map(Method::of).collect()
    }
    fn validate(cfg: &Config) -> Result<()> {
        cfg.strategies.iter().try_for_each(Strategy::validate)
    }
    fn run_seed(cfg: &Config, m: Method, seed: u64) -> Result<(Record, Vec<f64>)> {
        let out = run_one(cfg, m.strategy(cfg)?, seed, cfg.pulls, 1)?;
        let record = Record {
            regret: *out.regret.last().unwrap_or(&0.0),
            best_share: out.best_share,
        };
        Ok((record, out.regret))
    }
    fn exact(cfg: &Config) -> Result<Exact> {
        Ok(Exact {
            lai_robbins_constant: lai_robbins_constant(&cfg.means),
        })
    }
    fn derive(d: &Data<'_, Self>) -> Result<crate::results::Derived> {
        derive(d)
    }
}

/// Each strategy's short runs folded into their bands, its first run (seed 0: the chapter's
/// single run) kept whole.
#[derive(Default)]
pub struct Folds {
    by: Vec<Fold>,
}

struct Fold {
    method: Method,
    first_seed: u64,
    first: Vec<f64>,
    bands: CurveBands,
}

impl Reduction<Bandit> for Folds {
    fn add(&mut self, run: &Seeded<Bandit>, regret: Vec<f64>) -> Result<()> {
        if self.by.last().is_none_or(|f| f.method != run.variant) {
            self.by.push(Fold {
                method: run.variant,
                first_seed: run.seed,
                first: regret.clone(),
                bands: CurveBands::new()?,
            });
        }
        self.by
            .last_mut()
            .expect("pushed above")
            .bands
            .push(&regret)
    }

    fn finish(self, cfg: &Config, report: &mut Report) -> Result<()> {
        let c = lai_robbins_constant(&cfg.means);
        let bound_at = |t: f64| c * crate::math::ln(t);
        let bound_series = |upto: usize, step: usize| {
            let ys: Vec<f64> = (1..=upto / step)
                .map(|i| bound_at((i * step) as f64))
                .collect();
            line_series("Lai–Robbins C·ln t", &ys, |i| ((i + 1) * step) as f64)
        };
        let mut single = Table::new("single_run", &["strategy", "t", "cumulative_regret"]);
        let mut single_series = Vec::new();
        let band_columns = ["strategy", "t", "mean", "ci_low", "ci_high"];
        let (mut short, mut long) = (
            Table::new("regret", &band_columns),
            Table::new("long_horizon", &band_columns),
        );
        let (mut short_series, mut long_series) = (Vec::new(), Vec::new());
        let mut long_records = Vec::new();
        for (k, fold) in self.by.into_iter().enumerate() {
            let s = fold.method.strategy(cfg)?;
            if k < 2 {
                for (i, &r) in fold.first.iter().enumerate() {
                    single.push(vec![s.name().into(), Cell::from(i + 1), r.into()]);
                }
                single_series.push(line_series(s.label(), &fold.first, |i| (i + 1) as f64));
            }
            let b = fold.bands.finish()?;
            short_series.push(band_rows(&mut short, s, &b, 1));
            let base = fold.first_seed + LONG_SEED_OFFSET;
            let (lb, records) = long_runs(cfg, s, base)?;
            long_series.push(band_rows(&mut long, s, &lb, LONG_EVERY));
            long_records.extend(records);
        }
        let mut bound = Table::new("lai_robbins", &["t", "bound"]);
        for t in 1..=cfg.pulls {
            bound.push(vec![Cell::from(t), bound_at(t as f64).into()]);
        }
        short_series.push(bound_series(cfg.pulls, 10));
        long_series.push(bound_series(cfg.long_pulls, LONG_EVERY));
        for t in [short, single, long, bound] {
            report.table(t);
        }
        report.table(tables::write(LONG_PER_RUN, &long_records)?);
        figures(cfg, report, [single_series, short_series, long_series])
    }
}

/// Writes `bands` (one per recorded pull, every `every` pulls) as rows of `table`, and returns
/// them as a figure's series.
fn band_rows(table: &mut Table, s: Strategy, bands: &[Interval], every: usize) -> Series {
    for (i, iv) in bands.iter().enumerate() {
        let mut row = vec![s.name().into(), Cell::from((i + 1) * every)];
        row.extend(interval_cells(iv));
        table.push(row);
    }
    bands_series(s.label(), bands, |i| ((i + 1) * every) as f64)
}

/// `strategy`'s long runs from base seed `base`: their bands and records.
fn long_runs(cfg: &Config, s: Strategy, base: u64) -> Result<(Vec<Interval>, Vec<LongRecord>)> {
    let runs = seeds::Grid::new(s.name(), base, &[s], cfg.long_runs)
        .collect(|&s, r| run_one(cfg, s, r.seed, cfg.long_pulls, LONG_EVERY))?
        .remove(0);
    let curves: Vec<Vec<f64>> = runs.iter().map(|r| r.regret.clone()).collect();
    // The regret at a quarter, half and all of the horizon: the last two doublings.
    let at = |r: &RunOut, t: usize| r.regret[t / LONG_EVERY - 1];
    let records = runs
        .iter()
        .enumerate()
        .map(|(i, r)| LongRecord {
            strategy: Method::of(&s),
            seed: rng::run_seed(base, i),
            regret_quarter: at(r, cfg.long_pulls / 4),
            regret_half: at(r, cfg.long_pulls / 2),
            regret_end: at(r, cfg.long_pulls),
            late_best_share: r.late_best_share,
            late_top_arm: r.late_top_arm,
        })
        .collect();
    Ok((stats::curve_bands(&curves), records))
}

/// The three figures: the chapter's single run, the mean regret and the long horizon.
fn figures(cfg: &Config, report: &mut Report, series: [Vec<Series>; 3]) -> Result<()> {
    let [single, short, long] = series;
    let chart = |title: &str, s: &[Series]| {
        plot::line_chart(title, "pull t", "cumulative regret", s, false)
    };
    report.figure(
        "single_run",
        "One run of each of the chapter's two strategies (seed 0), as the chapter plots it.",
        chart("One run of 1000 pulls (the chapter's plot)", &single)?,
    );
    report.figure(
        "mean_regret",
        "Expected cumulative regret over runs, 95% bands, with the Lai–Robbins asymptotic rate.",
        chart(
            &format!("Mean cumulative regret over {} runs", cfg.runs),
            &short,
        )?,
    );
    let title = format!(
        "Mean cumulative regret to t = {} ({} runs)",
        cfg.long_pulls, cfg.long_runs
    );
    report.figure(
        "long_horizon",
        "The same strategies continued to the longer horizon: which regret keeps growing linearly.",
        chart(&title, &long)?,
    );
    Ok(())
}

/// The opening stretch of pulls over which the page measures how much of ε-greedy's
/// exploration budget is spent ("the first few hundred pulls").
pub const EARLY_PULLS: usize = 300;

/// Linear regret doubles its increase from one doubling of the horizon to the next and
/// logarithmic regret keeps it constant; the page's claims split the two at this factor.
pub const DOUBLING_FACTOR: f64 = 1.5;

/// One strategy's numbers per run: the short runs' in seed order, then the long runs'.
struct Runs {
    regret: Vec<f64>,
    share: Vec<f64>,
    end: Vec<f64>,
    /// Regret added per unit of ln t over the last doubling of the long horizon.
    inc_last: Vec<f64>,
    /// Over the doubling before.
    inc_prev: Vec<f64>,
    late_share: Vec<f64>,
    late_arm: Vec<usize>,
}

impl Runs {
    fn of(d: &Data<'_, Bandit>, long: &[LongRecord], m: Method) -> Runs {
        let long: Vec<&LongRecord> = long.iter().filter(|r| r.strategy == m).collect();
        let each = |f: fn(&LongRecord) -> f64| long.iter().map(|r| f(r)).collect();
        Runs {
            regret: d.column(m, |r| r.regret),
            share: d.column(m, |r| r.best_share),
            end: each(|r| r.regret_end),
            inc_last: each(|r| (r.regret_end - r.regret_half) / std::f64::consts::LN_2),
            inc_prev: each(|r| (r.regret_half - r.regret_quarter) / std::f64::consts::LN_2),
            late_share: each(|r| r.late_best_share),
            late_arm: long.iter().map(|r| r.late_top_arm).collect(),
        }
    }

    /// The long runs off the best arm over their last 1000 pulls (under half of them on it).
    fn stuck(&self) -> impl Iterator<Item = usize> + '_ {
        (0..self.late_share.len()).filter(|&i| self.late_share[i] < 0.5)
    }

    /// The page's values of this strategy.
    fn values(&self, name: &str) -> Vec<Value> {
        let key = |k: &str| format!("{name}.{k}");
        let mean = |k: &str, xs: &[f64], unit: &str, digits| seed_mean(&key(k), xs, unit, digits);
        let (median, share) = (stats::median(&self.regret), stats::mean(&self.share));
        let slope = "regret per ln t";
        vec![
            mean("regret", &self.regret, "regret", 1),
            num(
                &key("regret_median"),
                median,
                "regret",
                "median over runs",
                1,
            ),
            mean("regret_end", &self.end, "regret", 0),
            mean("slope", &self.inc_last, slope, 1),
            mean("slope_prev", &self.inc_prev, slope, 1),
            seed_count(&key("stuck"), self.stuck().count(), self.end.len(), "runs"),
            num(&key("best_share_pct"), 100.0 * share, "%", SHARE, 1),
        ]
    }
}

/// How the share of pulls on the best arm is summarized.
const SHARE: &str = "mean over runs of the share of the pulls on the best arm";

fn num(name: &str, x: f64, unit: &str, method: &str, digits: u8) -> Value {
    Value::number(name, x, unit, method, digits)
}

impl Config {
    /// The largest, second and third largest arm means.
    fn ranked(&self) -> [f64; 3] {
        let mut sorted = self.means.clone();
        sorted.sort_by(|a, b| b.total_cmp(a));
        [sorted[0], sorted[1], sorted[2]]
    }

    /// The smallest gap between the best mean and another.
    fn gap(&self) -> f64 {
        let best = self.ranked()[0];
        let gaps = self.means.iter().filter(|&&m| m < best).map(|m| best - m);
        gaps.fold(f64::INFINITY, f64::min)
    }

    /// ε-greedy's ε₁ and decay (NaN if it is not run).
    fn eps(&self) -> (f64, f64) {
        self.strategies
            .iter()
            .find_map(|s| match *s {
                Strategy::EpsilonGreedy { epsilon, decay } => Some((epsilon, decay)),
                _ => None,
            })
            .unwrap_or((f64::NAN, f64::NAN))
    }

    /// Softmax's τ₀ (NaN if it is not run).
    fn tau0(&self) -> f64 {
        let tau0 = self.strategies.iter().find_map(|s| match *s {
            Strategy::Softmax { tau0 } => Some(tau0),
            _ => None,
        });
        tau0.unwrap_or(f64::NAN)
    }

    /// Softmax's τ at the last pull of a short run, τ₀ / ln(T + 1).
    fn tau_end(&self) -> f64 {
        self.tau0() / crate::math::ln(self.pulls as f64 + 1.0)
    }

    /// ε-greedy's expected random pulls over the first `n` pulls, Σ ε₁ decayᵗ⁻¹.
    fn budget(&self, n: f64) -> f64 {
        let (eps0, decay) = self.eps();
        eps0 * (1.0 - decay.powf(n)) / (1.0 - decay)
    }

    /// ε-greedy's expected random pulls after the last pull of a short run, over an unbounded
    /// horizon.
    fn eps_left_after(&self) -> f64 {
        let (eps0, decay) = self.eps();
        eps0 * decay.powf(self.pulls as f64) / (1.0 - decay)
    }
}

/// The settings, the bandit's and the exploration budget's numbers the page quotes.
fn setting_values(cfg: &Config, c: f64) -> Vec<Value> {
    let (pulls, long_pulls) = (cfg.pulls as f64, cfg.long_pulls as f64);
    let ([best, second, third], (eps0, decay)) = (cfg.ranked(), cfg.eps());
    let total_pulls =
        cfg.strategies.len() as f64 * (cfg.runs as f64 * pulls + cfg.long_runs as f64 * long_pulls);
    let count =
        |name: &str, k: usize, unit: &str, method: &str| Value::count(name, k as u64, unit, method);
    let arm = |name: &str, x: f64| num(name, x, "", "setting (an arm's mean)", 1);
    let early_pct = 100.0 * cfg.budget(EARLY_PULLS as f64) / cfg.budget(pulls);
    let best_arm = crate::mdp::dp::argmax(&cfg.means);
    let ratio = crate::math::exp(-cfg.gap() / cfg.tau_end());
    let means = cfg
        .means
        .iter()
        .enumerate()
        .map(|(k, &m)| arm(&format!("bandit.mean{k}"), m));
    let mut out = vec![
        count("config.runs", cfg.runs, "runs", "setting"),
        count("config.pulls", cfg.pulls, "pulls", "setting"),
        count("config.long_runs", cfg.long_runs, "runs", "setting"),
        count("config.long_pulls", cfg.long_pulls, "pulls", "setting"),
        count("config.arms", cfg.means.len(), "arms", "setting"),
        num("config.epsilon", eps0, "", "setting", 1),
        num("config.decay", decay, "", "setting", 3),
        num("config.tau0", cfg.tau0(), "", "setting", 0),
        count("bandit.best_arm", best_arm, "", "index of the largest mean"),
        num("bandit.best_mean", best, "", "setting", 1),
        arm("bandit.second_mean", second),
        arm("bandit.third_mean", third),
        num(
            "bandit.gap",
            cfg.gap(),
            "",
            "the smallest gap between the best mean and another",
            1,
        ),
        num(
            "lai_robbins.c",
            c,
            "",
            "exact: Σ 2/Δ over the suboptimal arms",
            2,
        ),
        num(
            "lai_robbins.at_pulls",
            c * crate::math::ln(pulls),
            "regret",
            "C ln T at T = pulls",
            1,
        ),
        num(
            "eps.budget",
            cfg.budget(pulls),
            "pulls",
            "expected random pulls over a run, Σ ε₁ decayᵗ⁻¹",
            1,
        ),
        count(
            "eps.early_pulls",
            EARLY_PULLS,
            "pulls",
            "the opening stretch of the sentence",
        ),
        num(
            "eps.early_share_pct",
            early_pct,
            "%",
            "share of the budget spent in the opening stretch",
            0,
        ),
        num(
            "eps.left_after",
            cfg.eps_left_after(),
            "pulls",
            "expected random pulls left after the last pull of a short run, over an unbounded horizon",
            2,
        ),
        num(
            "softmax.tau_end",
            cfg.tau_end(),
            "",
            "τ₀ / ln(T + 1) at T = pulls",
            2,
        ),
        num(
            "softmax.exact_ratio",
            ratio,
            "",
            "exp(−Δ/τ) at T = pulls with exact estimates: the second-best arm's pull rate relative to the best's",
            2,
        ),
        num(
            "compare.doubling_factor",
            DOUBLING_FACTOR,
            "",
            "threshold between the growth of one doubling and the next, fixed before the test",
            1,
        ),
        count(
            "total_pulls_millions",
            (total_pulls / 1e6) as usize,
            "million pulls",
            "runs × pulls, both horizons, every strategy",
        ),
    ];
    out.extend(means);
    out
}

/// The time of one run of each of the chapter's two strategies in its Python, timed by
/// tools/peers/s13_09_exploration.py.
fn python_seconds_per_run() -> Result<f64> {
    use crate::pages::perf::data::{PeerFile, read_json};
    let peer = super::common::peer_results_file(
        "13.9.json",
        "the chapter's Python timed by tools/peers/s13_09_exploration.py",
    )?;
    let file: PeerFile = read_json(&peer)?;
    let timings = file.timings.unwrap_or_default();
    let seconds = |bench: &str| {
        let t = timings.iter().find(|t| t.bench == bench);
        let missing = || Error::format(peer.display().to_string(), format!("no timing {bench}"));
        t.map(|t| t.seconds_per_iter).ok_or_else(missing)
    };
    Ok(seconds("bandit_1000_pulls/epsilon_greedy")? + seconds("bandit_1000_pulls/softmax")?)
}

/// Per run, the largest of ε-greedy's, UCB1's and Thompson sampling's `pick` (paired by seed).
fn others_max(runs: [&Runs; 4], pick: fn(&Runs) -> &Vec<f64>) -> Vec<f64> {
    let [eps, _, ucb, ts] = runs.map(pick);
    (0..eps.len())
        .map(|i| eps[i].max(ucb[i]).max(ts[i]))
        .collect()
}

/// The share of ε-greedy's summed regret at T = pulls from its runs with under half their
/// pulls on the best arm, and how many they are.
fn low_share(eps: &Runs) -> (f64, usize) {
    let low: Vec<usize> = (0..eps.share.len())
        .filter(|&i| eps.share[i] < 0.5)
        .collect();
    let sum = low.iter().map(|&i| eps.regret[i]).sum::<f64>();
    (sum / eps.regret.iter().sum::<f64>(), low.len())
}

/// Softmax's mean regret per pull at T = pulls and at the long horizon, and the long horizon's
/// if the regret grew like C ln t from the short one.
fn softmax_rates(cfg: &Config, soft: &Runs) -> [f64; 3] {
    let (pulls, long_pulls) = (cfg.pulls as f64, cfg.long_pulls as f64);
    let short = stats::mean(&soft.regret) / pulls;
    let if_log =
        short * (crate::math::ln(long_pulls) / crate::math::ln(pulls)) * (pulls / long_pulls);
    [short, stats::mean(&soft.end) / long_pulls, if_log]
}

/// ε-greedy's long runs off the best arm that end on the arm of mean `m`.
fn stuck_on(cfg: &Config, eps: &Runs, m: f64) -> usize {
    let arm = cfg.means.iter().position(|&x| x == m);
    eps.stuck()
        .filter(|&i| Some(eps.late_arm[i]) == arm)
        .count()
}

/// The values and claims of the 13.9.1 page, from the typed short and long runs, the config,
/// the exact Lai–Robbins constant and the Python peer's committed timings
/// (`tools/peers/results/13.9.json`). The claims are checks only: their sentences are the
/// page's (`book/src/13.9.1.md`).
fn derive(d: &Data<'_, Bandit>) -> Result<crate::results::Derived> {
    let cfg = &d.config;
    let c = d.exact.lai_robbins_constant;
    let mut values = setting_values(cfg, c);
    let long: Vec<LongRecord> = tables::read(d.section, LONG_PER_RUN)?;
    let order = [
        Method::EpsilonGreedy,
        Method::Softmax,
        Method::Ucb1,
        Method::Thompson,
    ];
    let by = order.map(|m| Runs::of(d, &long, m));
    for m in Bandit::variants(cfg) {
        let i = order
            .iter()
            .position(|&o| o == m)
            .expect("every method is in the order");
        values.extend(by[i].values(&crate::section::variant_name(m)?));
    }
    let runs = [&by[0], &by[1], &by[2], &by[3]];
    let [eps, soft, _, _] = runs;
    let [_, second, third] = cfg.ranked();
    let eps_stuck = eps.stuck().count();
    let (low_share, low_n) = low_share(eps);
    let [short_rate, long_rate, if_log] = softmax_rates(cfg, soft);
    let per_pull = "regret per pull";
    let detectable = |key: &str, a: &[f64], pick, digits| {
        super::common::detectable_difference(
            key,
            a,
            &others_max(runs, pick),
            true,
            "regret",
            digits,
        )
    };
    values.extend([
        seed_count("eps.stuck_on_0.7", stuck_on(cfg, eps, second), eps_stuck, "runs"),
        seed_count("eps.stuck_on_0.5", stuck_on(cfg, eps, third), eps_stuck, "runs"),
        seed_count(
            "eps.stuck_on_worse",
            eps_stuck - stuck_on(cfg, eps, second) - stuck_on(cfg, eps, third),
            eps_stuck,
            "runs",
        ),
        seed_count("eps.low_share_runs", low_n, eps.share.len(), "runs"),
        num(
            "eps.low_share_regret_pct",
            100.0 * low_share,
            "%",
            "share of the summed regret at T = pulls from the runs with under half their pulls on the best arm",
            0,
        ),
        num("softmax.rate_short", short_rate, per_pull, "mean regret at T = pulls, per pull", 2),
        num("softmax.rate_long", long_rate, per_pull, "mean regret at the long horizon, per pull", 2),
        num(
            "softmax.rate_long_if_log",
            if_log,
            per_pull,
            "the long horizon's regret per pull if the regret grew like C ln t from the short horizon's: the short rate × (ln long / ln short) × (short / long)",
            3,
        ),
        num(
            "python.minutes_for_runs",
            python_seconds_per_run()? * cfg.runs as f64 / 60.0,
            "min",
            "the chapter's two strategies in its Python (tools/peers/results/13.9.json), one run each times the runs",
            0,
        ),
        detectable("softmax_vs_others.regret", &soft.regret, |r| &r.regret, 1),
        detectable("softmax_vs_others.regret_end", &soft.end, |r| &r.end, 0),
    ]);
    values.extend(super::common::power_settings());
    let at_long = c * crate::math::ln(cfg.long_pulls as f64);
    values.push(num(
        "lai_robbins.at_long_pulls",
        at_long,
        "regret",
        "C ln T at T = the long horizon",
        1,
    ));
    let mut cl = Claims::new(&values);
    claims(&mut cl, cfg, c, runs);
    let claims = cl.finish()?;
    Ok(crate::results::Derived {
        values,
        claims,
        figures: Vec::new(),
    })
}

/// The page's checks (its sentences are in `book/src/13.9.1.md`).
fn claims(cl: &mut Claims, cfg: &Config, c: f64, runs: [&Runs; 4]) {
    let [eps, soft, ucb, ts] = runs;
    let bound = c * crate::math::ln(cfg.pulls as f64);
    let greater = |a: Vec<f64>, b: Vec<f64>| Check::greater(&a, &b, true);
    let scaled = |xs: &[f64]| xs.iter().map(|x| DOUBLING_FACTOR * x).collect::<Vec<f64>>();
    let reference = lai_robbins_constant(&cfg.means);
    cl.check("lai_robbins_exact", Check::exact(c, reference, 1e-12));
    for (name, r) in [
        ("eps_below_bound", eps),
        ("ucb_below_bound", ucb),
        ("ts_below_bound", ts),
    ] {
        cl.check(name, Check::below(&r.regret, bound));
    }
    cl.check("softmax_above_bound", Check::above(&soft.regret, bound));
    cl.check("ts_slope_below_c", Check::below(&ts.inc_last, c));
    cl.check("ucb_slope_above_c", Check::above(&ucb.inc_last, c));
    // "most of them in the first stretch": more than half of the budget.
    let early = cfg.budget(EARLY_PULLS as f64) / cfg.budget(cfg.pulls as f64);
    cl.check("eps_budget_early", Check::compare(early, Rel::Greater, 0.5));
    // "fewer than one [random pull] remains": the whole tail of the budget below one pull.
    cl.check(
        "eps_budget_left",
        Check::compare(cfg.eps_left_after(), Rel::Less, 1.0),
    );
    let (median, half_mean) = (stats::median(&eps.regret), 0.5 * stats::mean(&eps.regret));
    cl.check(
        "eps_mean_above_median",
        Check::compare(median, Rel::Less, half_mean),
    );
    // "carry most of the total regret": more than half of it.
    cl.check(
        "eps_low_runs_carry_mean",
        Check::compare(low_share(eps).0, Rel::Greater, 0.5),
    );
    // "some of the long runs, though fewer than half": at least one, and under half of them.
    let (stuck, long_n) = (eps.stuck().count(), eps.late_share.len());
    cl.check(
        "eps_stuck_long",
        Check::count(stuck, long_n, 1, long_n.saturating_sub(1) / 2),
    );
    // "most of them on the second-best arm": more than half of the stuck runs.
    let on_second = stuck_on(cfg, eps, cfg.ranked()[1]);
    cl.check(
        "eps_stuck_on_second",
        Check::count(on_second, stuck, stuck / 2 + 1, stuck),
    );
    cl.check(
        "softmax_tau_above_gap",
        Check::compare(cfg.tau_end(), Rel::Greater, cfg.gap()),
    );
    // "falls only from r1 to r2, where logarithmic growth would bring it to r_log": the rate
    // falls (r2 < r1) and stays above the logarithmic one (r2 > r_log), so the margin is the
    // nearer of the two bounds.
    let [r1, r2, r_log] = softmax_rates(cfg, soft);
    cl.check(
        "softmax_nearly_linear",
        Check::compare((r1 - r2).min(r2 - r_log), Rel::Greater, 0.0),
    );
    let others = |pick| others_max(runs, pick);
    cl.check(
        "softmax_highest_short",
        greater(soft.regret.clone(), others(|r| &r.regret)),
    );
    cl.check(
        "softmax_highest_long",
        greater(soft.end.clone(), others(|r| &r.end)),
    );
    // Closer to linear than to logarithmic growth: the last doubling's increase above
    // DOUBLING_FACTOR times the one before (and, for the two below, under it).
    for (name, r) in [("eps_soft_linear", eps), ("soft_linear", soft)] {
        cl.check(name, greater(r.inc_last.clone(), scaled(&r.inc_prev)));
    }
    for (name, r) in [("ucb_log", ucb), ("ts_log", ts)] {
        cl.check(name, greater(scaled(&r.inc_prev), r.inc_last.clone()));
    }
    let none = ucb.stuck().count() + ts.stuck().count();
    cl.check(
        "none_stuck",
        Check::none(none, ucb.late_share.len() + ts.late_share.len()),
    );
}
