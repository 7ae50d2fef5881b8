//! 13.8.2-reinforce's solving reference, `zoo-a2c`: rl-baselines3-zoo's Pendulum-v1 settings
//! for A2C (`hyperparams/a2c.yml`: 8 envs behind VecNormalize, 1M steps, n_steps 8, γ 0.9,
//! GAE λ 0.9, a learning rate falling linearly from 7e-4, gSDE exploration) on our own learner
//! ([`crate::deep::a2c_sde`], [`Config::zoo_a2c`]), set beside stable-baselines3's own runs of
//! the same settings on this machine (`tools/peers/a2c_pendulum_sb3.py`, committed as
//! `tools/peers/results/a2c_pendulum_sb3_eval.csv`), beside the zoo's published figure and the
//! page's trivial baselines.
//!
//! Both sides are evaluated as the page evaluates the REINFORCE variants: [`super::evaluate`],
//! [`Config::eval_episodes`] deterministic episodes (the gSDE mean on observations normalised
//! with the frozen statistics) from the start states of the run seed's `eval-env` stream.

use super::{Config, Record, ReinforcePendulum, Variant, evaluate};
use crate::Result;
use crate::deep::a2c_sde::{A2cSde, A2cSdeConfig};
use crate::report::Report;
use crate::report::claims::{ALPHA, Check, Claim, Claims, Rel};
use crate::report::plot;
use crate::report::values::Value;
use crate::reproductions::common::{bands_series, seed_count, seed_mean};
use crate::section::Data;
use crate::section::baselines::Baselines;
use crate::section::sb3_peer::{Peer, Published, comparison_values, differ_p, gap_and_half};
use crate::section::spooled::Spooled;
use crate::stats::{self, CurveBands};
use serde::{Deserialize, Serialize};

/// stable-baselines3's committed runs of the zoo's settings, in `tools/peers/results`.
pub const SB3_FILE: &str = "a2c_pendulum_sb3_eval.csv";

/// The setting of [`SB3_FILE`] whose rows are rl-baselines3-zoo's Pendulum-v1 entry.
pub const SB3_SETTING: &str = "zoo";

/// The table of the reference's training curve.
pub const PROGRESS: &str = "zoo_a2c_progress";

/// rl-baselines3-zoo's published figure for its trained A2C agent on Pendulum-v1
/// (`benchmark.md`, row `a2c | Pendulum-v1`: mean −162.965, standard deviation 103.210 over
/// the 750 deterministic evaluation episodes of one agent trained for 1M steps).
const ZOO_PUBLISHED: Published = Published {
    mean: -162.965,
    sd: 103.210,
    episodes: 750,
    steps: 1_000_000,
};

/// Trains and evaluates one `zoo-a2c` run from run seed `seed`: its record and every finished
/// training episode as (env steps when it finished, return).
pub fn run_one(seed: u64, cfg: &Config) -> Result<(Record, Vec<(u64, f64)>)> {
    let mut learner = A2cSde::pendulum(cfg.zoo_a2c.clone(), seed)?;
    learner.learn(|_, _| {})?;
    let eval_return = evaluate(cfg.eval_episodes, seed, |obs| Ok(learner.mean_action(obs)))?;
    Ok((Record { eval_return }, learner.finished()))
}

/// One point of a reference run's training curve: a row of `zoo_a2c_progress.csv`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ZooProgress {
    /// The run seed.
    pub seed: u64,
    /// Env steps of all envs together when the episodes finished.
    pub timesteps: u64,
    /// How many episodes finished at that step (all envs at once: Pendulum-v1 always runs
    /// its 200 steps).
    pub episodes: usize,
    /// Their mean raw return.
    pub mean_return: f64,
}

/// `episodes` grouped by the step they finished at, in step order, as rows of `seed`.
fn points(seed: u64, episodes: &[(u64, f64)]) -> Vec<ZooProgress> {
    let mut rows: Vec<ZooProgress> = Vec::new();
    for &(step, ret) in episodes {
        match rows.last_mut() {
            Some(r) if r.timesteps == step => {
                // A running mean, in finishing order.
                r.episodes += 1;
                r.mean_return += (ret - r.mean_return) / r.episodes as f64;
            }
            _ => rows.push(ZooProgress {
                seed,
                timesteps: step,
                episodes: 1,
                mean_return: ret,
            }),
        }
    }
    rows
}

/// The fold of the reference's runs: every point into `zoo_a2c_progress.csv`, and each run's
/// curve into the band of its figure.
pub struct Fold {
    rows: Spooled,
    band: Option<CurveBands>,
    /// The env steps of the first run's points (every run's are the same).
    steps: Vec<u64>,
    n_envs: usize,
}

impl Fold {
    /// An empty fold for runs of `cfg`.
    pub fn new(cfg: &A2cSdeConfig) -> Fold {
        Fold {
            rows: Spooled::new(PROGRESS),
            band: None,
            steps: Vec::new(),
            n_envs: cfg.a2c.n_envs,
        }
    }

    /// Adds run `seed`'s finished episodes.
    pub fn add(&mut self, seed: u64, episodes: &[(u64, f64)]) -> Result<()> {
        let rows = points(seed, episodes);
        for r in &rows {
            self.rows.push(r)?;
        }
        if self.steps.is_empty() {
            self.steps = rows.iter().map(|r| r.timesteps).collect();
        }
        let band = match &mut self.band {
            Some(b) => b,
            None => self.band.insert(CurveBands::new()?),
        };
        band.push(&rows.iter().map(|r| r.mean_return).collect::<Vec<_>>())
    }

    /// The curve's table and figure, when the reference ran.
    pub fn finish(self, report: &mut Report) -> Result<()> {
        let Some(band) = self.band else {
            return Ok(());
        };
        report.table(self.rows.finish()?);
        let steps = &self.steps;
        let x = |i: usize| steps.get(i).map_or(f64::NAN, |&s| s as f64);
        let series = bands_series(Variant::ZooA2c.name(), &band.finish()?, x);
        let svg = plot::line_chart(
            "A2C with rl-baselines3-zoo's settings on Pendulum-v1",
            &format!("environment step (all {} envs together)", self.n_envs),
            "return per 200-step training episode",
            &[series],
            false,
        )?;
        let title = "The reference (rl-baselines3-zoo's A2C settings): mean return of the \
                     episodes finishing together, mean over seeds with 95% band";
        report.figure("reference", title, svg);
        Ok(())
    }
}

/// What the reference's values and claims are made from.
pub struct Sides {
    seeds: Vec<u64>,
    ours: Vec<f64>,
    sb3: Peer,
}

impl Sides {
    /// Our reference runs in `d` and stable-baselines3's committed runs.
    pub fn read(d: &Data<'_, ReinforcePendulum>) -> Result<Sides> {
        let runs: Vec<_> = (d.runs.iter())
            .filter(|r| r.variant == Variant::ZooA2c)
            .collect();
        let what = "stable-baselines3's committed runs of rl-baselines3-zoo's A2C settings \
                    (from tools/peers/a2c_pendulum_sb3.py), which 13.8.2-reinforce's page sets \
                    beside its reference";
        Ok(Sides {
            seeds: runs.iter().map(|r| r.seed).collect(),
            ours: runs.iter().map(|r| r.record.eval_return).collect(),
            sb3: Peer::read(SB3_FILE, SB3_SETTING, what)?,
        })
    }
}

/// The lowest mean over `episodes` evaluation episodes that the zoo's own agent would reach
/// about 97.5% of the time if its episodes spread as published: the published mean less two
/// standard errors of such a mean, `sd / √episodes`. A seed at or above it is at zoo level.
fn zoo_level(episodes: usize) -> f64 {
    ZOO_PUBLISHED.mean - 2.0 * ZOO_PUBLISHED.sd / (episodes as f64).sqrt()
}

/// Seeds of `evals` at zoo level.
fn at_zoo(evals: &[f64], episodes: usize) -> usize {
    let level = zoo_level(episodes);
    evals.iter().filter(|&&x| x >= level).count()
}

/// The reference's values: its settings as the run recorded them, ours and SB3's
/// deterministic evaluations (means with the validity table's intervals, seeds at zoo level,
/// the range over seeds), the permutation test between them, the zoo's published figure and
/// how far each side's mean lies from it, and the comparison with the best trivial baseline.
pub fn values(s: &Sides, d: &Data<'_, ReinforcePendulum>, trivial: &Baselines) -> Vec<Value> {
    let z = &d.config.zoo_a2c.a2c;
    let mut out: Vec<Value> = (d.section.config_values().into_iter())
        .filter(|v| v.name.starts_with("config.zoo_a2c."))
        .collect();
    for (i, w) in z.hidden.iter().enumerate() {
        let name = format!("config.zoo_a2c.hidden{}", i + 1);
        out.push(Value::number(&name, *w as f64, "", "setting", 0));
    }
    let batch = (z.n_steps * z.n_envs) as f64;
    let updates = (z.total_timesteps as f64 / batch).ceil();
    let what = "updates of one run: total_timesteps over n_steps × n_envs, rounded up";
    out.extend([
        Value::number("zoo_a2c.batch", batch, "steps", "n_steps × n_envs", 0),
        Value::number("zoo_a2c.updates", updates, "updates", what, 0),
    ]);
    let episodes = d.config.eval_episodes;
    let level = "rl-baselines3-zoo's published mean less two standard errors of a mean over \
                 this page's evaluation episodes, from its published spread of one episode";
    let level = Value::number("zoo.level", zoo_level(episodes), "return", level, 1);
    out.push(level);
    for (key, evals, seeds) in [
        ("zoo_a2c", &s.ours, &s.seeds),
        ("sb3.zoo", &s.sb3.evals, &s.sb3.seeds),
    ] {
        let name = |what: &str| format!("{key}.{what}");
        for (seed, x) in seeds.iter().zip(evals) {
            let what = "one seed's deterministic evaluation";
            out.push(Value::number(
                &name(&format!("seed{seed}.eval")),
                *x,
                "return",
                what,
                1,
            ));
        }
        let (lo, hi) = (stats::quantile(evals, 0.0), stats::quantile(evals, 1.0));
        let (gap, half) = gap_and_half(evals, ZOO_PUBLISHED.mean);
        let gap_what = "|mean over seeds − rl-baselines3-zoo's published mean|";
        let half_what = "the 95% interval's half on the published figure's side";
        let one = "one seed's deterministic evaluation";
        out.extend([
            seed_mean(&name("eval"), evals, "return per 200-step episode", 1),
            seed_count(
                &name("at_zoo_seeds"),
                at_zoo(evals, episodes),
                evals.len(),
                "seeds",
            ),
            Value::number(&name("eval_min"), lo, "return", one, 0),
            Value::number(&name("eval_max"), hi, "return", one, 0),
            Value::number(&name("published_gap"), gap, "return", gap_what, 1),
            Value::number(&name("interval_half"), half, "return", half_what, 1),
        ]);
    }
    out.extend(comparison_values(&s.ours, &s.sb3, 1));
    let cite = "rl-baselines3-zoo's published figure for A2C on Pendulum-v1 (benchmark.md)";
    out.extend(ZOO_PUBLISHED.values("zoo", cite));
    let best = trivial.best().1;
    let p = stats::onesided::paired_greater(&s.ours, best).p;
    let what = "exact sign-flip test, one-sided, paired by seed, the reference's evaluation \
                against the best trivial baseline's, a family of its own";
    out.push(Value::number("zoo_a2c_vs_baseline.p", p, "", what, 3));
    let above = s.ours.iter().zip(best).filter(|(x, y)| x > y).count();
    out.push(seed_count(
        "zoo_a2c.above_baseline_seeds",
        above,
        s.ours.len(),
        "seeds",
    ));
    out
}

/// The reference's claims, a family of their own: whether it reaches zoo level in most seeds
/// and in every one, and SB3's too; whether the zoo's published mean lies inside our interval;
/// whether the permutation test tells the two sides apart; whether both were evaluated alike;
/// and whether it beats the best trivial baseline.
///
/// The sentence that says the permutation test "cannot tell" holds for the p-value before any
/// adjustment for the page's other tests, which could only raise it.
pub fn claims(
    s: &Sides,
    d: &Data<'_, ReinforcePendulum>,
    trivial: &Baselines,
    values: &[Value],
) -> Result<Vec<Claim>> {
    let episodes = d.config.eval_episodes;
    let mut c = Claims::new(values);
    let (k, n) = (at_zoo(&s.ours, episodes), s.ours.len());
    c.either("zoo_a2c_at_zoo_most_seeds", Check::most(k, n));
    c.either("zoo_a2c_at_zoo_every_seed", Check::all(k, n));
    let (k, n) = (at_zoo(&s.sb3.evals, episodes), s.sb3.evals.len());
    c.either("sb3_at_zoo_most_seeds", Check::most(k, n));
    let (gap, half) = gap_and_half(&s.ours, ZOO_PUBLISHED.mean);
    c.either(
        "zoo_a2c_published_inside",
        Check::compare(gap, Rel::AtMost, half),
    );
    let p = differ_p(&s.ours, &s.sb3.evals, 0);
    c.either(
        "zoo_a2c_sb3_not_told_apart",
        Check::compare(p, Rel::AtLeast, ALPHA),
    );
    let same = usize::from(s.sb3.same_evaluation(&s.seeds, episodes));
    c.check("zoo_a2c_sb3_same_evaluation", Check::all(same, 1));
    let p = stats::onesided::paired_greater(&s.ours, trivial.best().1).p;
    c.either("zoo_a2c_vs_baseline", Check::compare(p, Rel::Less, ALPHA));
    c.finish()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn episodes_finishing_together_make_one_point() {
        let rows = points(3, &[(1600, -100.0), (1600, -300.0), (3200, -50.0)]);
        assert_eq!(rows.len(), 2);
        let point = |r: &ZooProgress| (r.timesteps, r.episodes, r.mean_return);
        assert_eq!(point(&rows[0]), (1600, 2, -200.0));
        assert_eq!(point(&rows[1]), (3200, 1, -50.0));
        assert!(rows.iter().all(|r| r.seed == 3));
    }

    #[test]
    fn zoo_level_is_two_standard_errors_below_the_published_mean() {
        let level = zoo_level(10);
        assert!((level - (-162.965 - 2.0 * 103.210 / 10f64.sqrt())).abs() < 1e-12);
        assert_eq!(at_zoo(&[-160.0, level, -300.0], 10), 2);
    }
}
