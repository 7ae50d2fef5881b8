//! 13.8.3's reference, `zoo`: rl-baselines3-zoo's MountainCar-v0 settings for A2C
//! (`hyperparams/a2c.yml`: 16 envs, observation and reward normalisation, 1M steps, no entropy
//! bonus, otherwise stable-baselines3's defaults) on our own learner
//! ([`crate::deep::a2c_vec`], [`Config::zoo`]), set beside stable-baselines3's own runs of the
//! same settings on this machine (`tools/peers/a2c_sb3.py`, committed as
//! `tools/peers/results/a2c_sb3_eval.csv`, its rows of setting `zoo`), beside the zoo's
//! published figure, and with the settings in which it differs from the chapter's loop.
//!
//! Both sides are evaluated as the page evaluates the chapter's variants and its trivial
//! baselines: [`Config::eval_episodes`] greedy episodes (argmax of the logits, the
//! normaliser's statistics frozen) of a fresh MountainCar-v0 with its 200-step limit, each from
//! the next start state of rlbook's `eval-env` stream of the run's seed (the peer script sets
//! that state after Gymnasium's reset).

use super::{A2cMountainCar, Config, Record, Variant};
use crate::deep::a2c_vec::{A2cVec, FinishedEpisode};
use crate::env::MountainCar;
use crate::nn::RmsPropConfig;
use crate::report::claims::{ALPHA, Check, Claim, Claims, Rel};
use crate::report::values::Value;
use crate::reproductions::common::{
    peer_results_file, read_csv_table, seed_count, seed_mean, seed_share,
};
use crate::results::CsvTable;
use crate::section::Data;
use crate::section::baselines::Baselines;
use crate::section::page::Page;
use crate::section::sb3_peer::{Peer, Published, comparison_values, differ_p, gap_and_half};
use crate::stats::{self, interval};
use crate::{Result, rng};
use serde::{Deserialize, Serialize};

/// stable-baselines3's committed runs of the zoo's settings, in `tools/peers/results`.
pub const SB3_FILE: &str = "a2c_sb3_eval.csv";

/// The setting of [`SB3_FILE`] whose rows are rl-baselines3-zoo's MountainCar-v0 entry.
pub const SB3_SETTING: &str = "zoo";

/// rl-baselines3-zoo's published figure for its trained A2C agent on MountainCar-v0
/// (`benchmark.md`, row `a2c | MountainCar-v0`: mean −111.263, standard deviation 24.087 over
/// the 1,348 deterministic evaluation episodes of one agent trained for 1M steps).
const ZOO_PUBLISHED: Published = Published {
    mean: -111.263,
    sd: 24.087,
    episodes: 1348,
    steps: 1_000_000,
};

/// [`SB3_FILE`] whole: stable-baselines3's committed A2C runs.
fn peer_table() -> Result<CsvTable> {
    let what = "stable-baselines3's committed runs of rl-baselines3-zoo's settings (from \
                tools/peers/a2c_sb3.py), which 13.8.3's page sets beside its zoo reference";
    read_csv_table(&peer_results_file(SB3_FILE, what)?)
}

/// The `zoo` rows of [`SB3_FILE`]: stable-baselines3's runs of the zoo's settings, and the
/// share of each run's greedy episodes that reach the flag.
pub fn peer() -> Result<(Peer, Vec<f64>)> {
    peer_of(&peer_table()?)
}

/// [`peer`] from the table `t` in [`SB3_FILE`]'s format (`tools/peers/a2c_sb3.py`'s columns:
/// setting, seed, greedy_success, mean_greedy_return, eval_episodes, timesteps,
/// train_cpu_seconds).
fn peer_of(t: &CsvTable) -> Result<(Peer, Vec<f64>)> {
    /// The column of a row this page reads beyond [`Peer`]'s.
    #[derive(serde::Deserialize)]
    struct Success {
        setting: String,
        greedy_success: f64,
    }
    let rows: Vec<Success> = crate::section::tables::records(t, SB3_FILE)?;
    let shares = (rows.iter())
        .filter(|r| r.setting == SB3_SETTING)
        .map(|r| r.greedy_success)
        .collect();
    Ok((Peer::of_table(t, SB3_SETTING, SB3_FILE)?, shares))
}

/// One finished training episode of a `zoo` run: a row of `zoo_episodes.csv`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ZooEpisode {
    /// The run seed.
    pub seed: u64,
    /// The episode's place among the run's finished episodes, from 0.
    pub episode: usize,
    /// Env steps of all 16 envs together when it finished.
    pub step: u64,
    /// Its return in MountainCar-v0's own rewards, −(steps taken): the zoo shapes nothing.
    pub env_return: f64,
    /// Whether it reached the flag.
    pub reached_goal: bool,
}

/// The table of every `zoo` training episode.
pub const EPISODES: &str = "zoo_episodes";

impl ZooEpisode {
    /// Run `seed`'s finished episodes as rows.
    pub fn rows(seed: u64, episodes: &[FinishedEpisode]) -> impl Iterator<Item = ZooEpisode> {
        episodes
            .iter()
            .enumerate()
            .map(move |(episode, e)| ZooEpisode {
                seed,
                episode,
                step: e.step,
                env_return: -f64::from(e.length),
                reached_goal: e.terminated,
            })
    }
}

/// The values of the value network's output layer.
fn value_head(l: &A2cVec<MountainCar>) -> Vec<f32> {
    let layers = l.vf.layers();
    let head = &layers[layers.len() - 1];
    l.vf.params()[head.w..head.b + head.outputs].to_vec()
}

/// Trains and evaluates one `zoo` run from run seed `seed`: its record (the same numbers as a
/// chapter run's, the tail share over its last [`Config::tail`] finished episodes) and every
/// finished training episode.
pub fn run_one(seed: u64, cfg: &Config) -> Result<(Record, Vec<FinishedEpisode>)> {
    let mut learner = A2cVec::mountain_car(cfg.zoo.clone(), seed)?;
    let v0 = value_head(&learner);
    learner.learn(|_, _| {})?;
    let moved = value_head(&learner).into_iter().zip(v0);
    let value_head_max_change = moved
        .map(|(a, b)| f64::from((a - b).abs()))
        .fold(0.0, f64::max);
    let mut starts = rng::stream(seed, "eval-env");
    let eval = learner.evaluate(&mut MountainCar::new(), cfg.eval_episodes, &mut starts)?;
    let episodes = learner.finished_episodes().to_vec();
    let tail = &episodes[episodes.len().saturating_sub(cfg.tail)..];
    let steps: Vec<f64> = eval.iter().map(|e| f64::from(e.0)).collect();
    let record = Record {
        tail_goal_episodes: tail.iter().filter(|e| e.terminated).count(),
        training_episodes_reaching_goal: learner.episodes().1 as usize,
        greedy_successes: eval.iter().filter(|e| e.1).count(),
        greedy_mean_steps: stats::mean(&steps),
        value_head_max_change,
    };
    Ok((record, episodes))
}

/// Points of the reference's return-by-step curve: at every fiftieth of its budget.
pub const STEP_POINTS: usize = 50;

/// Episodes averaged at each point of the curve: the window of stable-baselines3's logged
/// `ep_rew_mean`.
pub const STEP_WINDOW: usize = 100;

/// The mean return of the last [`STEP_WINDOW`] episodes finished by each of [`STEP_POINTS`]
/// evenly spaced steps of a `budget`-step run. Before its first episode ends (only at smoke
/// scale: at the zoo's budget the first point comes after about a hundred episodes) a point is
/// `floor`, the return of an episode that runs out of time.
pub fn by_step(episodes: &[FinishedEpisode], budget: u64, floor: f64) -> Vec<f64> {
    (1..=STEP_POINTS as u64)
        .map(|k| {
            let point = k * budget / STEP_POINTS as u64;
            let done = episodes.partition_point(|e| e.step <= point);
            let from = done.saturating_sub(STEP_WINDOW);
            let returns: Vec<f64> = (episodes[from..done].iter())
                .map(|e| -f64::from(e.length))
                .collect();
            if returns.is_empty() {
                floor
            } else {
                stats::mean(&returns)
            }
        })
        .collect()
}

/// A setting as (the chapter's value, the reference's value).
type SettingPair = (f64, f64);

/// A yes or no as a number, so two switches compare as settings do.
fn switch(on: bool) -> f64 {
    f64::from(u8::from(on))
}

/// The settings in which the zoo's differ from the chapter's loop, and those they share, each
/// as (chapter's, zoo's). The chapter's loop steps one environment and updates after each
/// whole episode (of at most `max_steps`), normalises its advantages over the episode, shapes
/// its rewards and never clips its gradient (no clipping is an infinite bound); its RMSprop is
/// PyTorch's default one.
fn setting_pairs(cfg: &Config) -> ([SettingPair; 10], [SettingPair; 4]) {
    let (h, z) = (&cfg.learner, &cfg.zoo);
    let rms = RmsPropConfig::rmsprop(h.lr);
    let width = z.hidden.first().map_or(f64::NAN, |&w| w as f64);
    let differ = [
        (h.hidden as f64, width),
        (h.lambda, z.gae_lambda),
        (h.ent_coef, z.ent_coef),
        (1.0, z.n_envs as f64),
        (f64::from(h.max_steps), z.n_steps as f64),
        (h.velocity_bonus, 0.0),
        (switch(false), switch(z.norm_reward)),
        (switch(true), switch(false)),
        (rms.eps, z.rmsprop_eps),
        (f64::INFINITY, z.max_grad_norm),
    ];
    let shared = [
        (h.lr, z.learning_rate),
        (h.gamma, z.gamma),
        (h.vf_coef, z.vf_coef),
        (rms.alpha, z.rmsprop_alpha),
    ];
    (differ, shared)
}

/// What the zoo's values and claims are made from.
pub struct Sides {
    /// Our zoo runs' seeds, in order.
    seeds: Vec<u64>,
    /// Their mean greedy returns (−mean steps).
    ours: Vec<f64>,
    /// Their greedy success shares.
    greedy: Vec<f64>,
    /// stable-baselines3's runs.
    sb3: Peer,
    /// Their greedy success shares.
    sb3_greedy: Vec<f64>,
    /// The mean env steps of the chapter's (faithful) runs: MountainCar's −1 per step summed
    /// over their training episodes.
    faithful_steps: Vec<f64>,
}

impl Sides {
    /// Our zoo runs in `d`, SB3's committed runs, and `faithful_steps`, the env steps of each
    /// faithful run.
    pub fn read(d: &Data<'_, A2cMountainCar>, faithful_steps: Vec<f64>) -> Result<Sides> {
        let runs: Vec<_> = (d.runs.iter())
            .filter(|r| r.variant == Variant::Zoo)
            .collect();
        let eval = d.config.eval_episodes as f64;
        let (sb3, sb3_greedy) = peer()?;
        Ok(Sides {
            seeds: runs.iter().map(|r| r.seed).collect(),
            ours: runs.iter().map(|r| -r.record.greedy_mean_steps).collect(),
            greedy: (runs.iter())
                .map(|r| r.record.greedy_successes as f64 / eval)
                .collect(),
            sb3,
            sb3_greedy,
            faithful_steps,
        })
    }

    /// The greedy success shares of our zoo runs, seed by seed.
    pub fn greedy(&self) -> &[f64] {
        &self.greedy
    }
}

/// Seeds whose greedy policy reaches the flag in every evaluation episode, of their greedy
/// success shares.
fn flag_seeds(greedy: &[f64]) -> usize {
    greedy.iter().filter(|&&g| g == 1.0).count()
}

/// The one-sided p of the zoo's greedy success over the best trivial baseline's, paired by seed
/// (exact sign-flip test): a family of its own, so the chapter's variants' comparisons with the
/// baselines keep their Holm adjustment.
fn vs_baseline_p(s: &Sides, trivial: &Baselines) -> f64 {
    stats::onesided::paired_greater(&s.greedy, trivial.best().1).p
}

/// The zoo reference's values: its settings as the run recorded them, ours and SB3's greedy
/// evaluations (means with the validity table's intervals, seeds reaching the flag with
/// Agresti–Coull intervals, one row per seed), the permutation test between them, the zoo's
/// published figure and how far each side's mean lies from it, the comparison with the best
/// trivial baseline, the budget against a faithful run's, and the settings that differ from the
/// chapter's.
pub fn values(s: &Sides, d: &Data<'_, A2cMountainCar>, trivial: &Baselines, out: &mut Page) {
    let z = &d.config.zoo;
    let recorded = d.section.config_values().into_iter();
    (out.values).extend(recorded.filter(|v| v.name.starts_with("config.zoo.")));
    for (i, w) in z.hidden.iter().enumerate() {
        let name = format!("config.zoo.hidden{}", i + 1);
        out.number(&name, *w as f64, "", "setting", 0);
    }
    let batch = (z.n_steps * z.n_envs) as f64;
    out.number("zoo.batch", batch, "steps", "n_steps × n_envs", 0);
    let updates = (z.total_timesteps as f64 / batch).ceil();
    let what = "updates of one run: total_timesteps over n_steps × n_envs, rounded up";
    out.number("zoo.updates", updates, "updates", what, 0);
    let what = "episodes averaged at each point of the reference's figure";
    out.number("zoo.curve_window", STEP_WINDOW as f64, "episodes", what, 0);
    let what = "points of the reference's figure, evenly spaced over its budget";
    out.number("zoo.curve_points", STEP_POINTS as f64, "points", what, 0);
    let share = "share of episodes";
    out.values
        .push(seed_share("zoo.greedy_success", &s.greedy, share, 2));
    for (key, evals, flags, seeds) in [
        ("zoo", &s.ours, flag_seeds(&s.greedy), &s.seeds),
        (
            "sb3.zoo",
            &s.sb3.evals,
            flag_seeds(&s.sb3_greedy),
            &s.sb3.seeds,
        ),
    ] {
        out.values
            .push(seed_mean(&format!("{key}.eval"), evals, "return", 2));
        let (m, what) = (evals.len(), "seeds");
        out.values
            .push(seed_count(&format!("{key}.flag_seeds"), flags, m, what));
        let what = "share of seeds whose greedy policy reaches the flag in every evaluation \
                    episode, Agresti–Coull 95% interval";
        let ci = interval::agresti_coull(flags, m);
        let name = format!("{key}.flag_share");
        out.values
            .push(Value::interval(&name, &ci, m, "share", what, 2));
        let (gap, half) = gap_and_half(evals, ZOO_PUBLISHED.mean);
        let what = "|mean over seeds − rl-baselines3-zoo's published mean|";
        out.number(&format!("{key}.published_gap"), gap, "return", what, 2);
        let what = "the 95% interval's half on the published figure's side";
        out.number(&format!("{key}.interval_half"), half, "return", what, 2);
        for (seed, x) in seeds.iter().zip(evals) {
            let name = format!("{key}.seed{seed}.eval");
            out.number(&name, *x, "return", "one seed's greedy evaluation", 2);
        }
    }
    (out.values).extend(comparison_values(&s.ours, &s.sb3, 2));
    let cite = "rl-baselines3-zoo's published figure for A2C on MountainCar-v0 (benchmark.md)";
    (out.values).extend(ZOO_PUBLISHED.values("zoo", cite));
    let what = "exact sign-flip test, one-sided, paired by seed, the zoo's greedy success \
                against the best trivial baseline's, a family of its own";
    let p = vs_baseline_p(s, trivial);
    out.number("zoo_vs_baseline.p", p, "", what, 3);
    let steps = stats::mean(&s.faithful_steps);
    let what = "mean over faithful seeds of the env steps of all training episodes";
    out.number("faithful.mean_env_steps", steps, "steps", what, 0);
    let (differ, shared) = setting_pairs(&d.config);
    let k = differ.iter().filter(|(a, b)| a != b).count();
    out.values.push(seed_count(
        "zoo.settings_differ",
        k,
        differ.len(),
        "settings",
    ));
    let k = shared.iter().filter(|(a, b)| a == b).count();
    out.values.push(seed_count(
        "zoo.settings_shared",
        k,
        shared.len(),
        "settings",
    ));
    let rms = RmsPropConfig::rmsprop(d.config.learner.lr);
    let what = "the chapter's RMSprop (PyTorch's defaults)";
    out.number("chapter.rmsprop_eps", rms.eps, "", what, 8);
    out.number("chapter.rmsprop_alpha", rms.alpha, "", what, 2);
}

/// The zoo reference's claims, a family of their own: whether its greedy policy reaches the
/// flag in most seeds, whether the zoo's published mean lies inside our interval,
/// whether the permutation test tells the two sides apart, whether both were evaluated alike,
/// whether it beats the best trivial baseline, its budget against a faithful run's, and the
/// settings that differ and are shared.
///
/// The sentence that says the permutation test "cannot tell" holds for the p-value before any
/// adjustment for the page's other tests, which could only raise it; a sentence that they
/// differ quotes the unadjusted p.
pub fn claims(
    s: &Sides,
    d: &Data<'_, A2cMountainCar>,
    trivial: &Baselines,
    values: &[Value],
) -> Result<Vec<Claim>> {
    let cfg = &d.config;
    let mut c = Claims::new(values);
    let (flag, n) = (flag_seeds(&s.greedy), s.greedy.len());
    c.either("zoo_reaches_flag_most_seeds", Check::most(flag, n));
    c.either("zoo_reaches_flag_every_seed", Check::all(flag, n));
    let (gap, half) = gap_and_half(&s.ours, ZOO_PUBLISHED.mean);
    c.either(
        "zoo_published_inside",
        Check::compare(gap, Rel::AtMost, half),
    );
    let p = differ_p(&s.ours, &s.sb3.evals, 0);
    c.either(
        "zoo_sb3_returns_not_told_apart",
        Check::compare(p, Rel::AtLeast, ALPHA),
    );
    let same = usize::from(s.sb3.same_evaluation(&s.seeds, cfg.eval_episodes));
    c.check("zoo_sb3_same_evaluation", Check::all(same, 1));
    let p = vs_baseline_p(s, trivial);
    c.either("zoo_vs_baseline", Check::compare(p, Rel::Less, ALPHA));
    let fewer = Check::compare(
        cfg.zoo.total_timesteps as f64,
        Rel::Less,
        stats::mean(&s.faithful_steps),
    );
    c.either("zoo_budget_below_faithful", fewer);
    let (differ, shared) = setting_pairs(cfg);
    let k = differ.iter().filter(|(a, b)| a != b).count();
    c.check("zoo_settings_differ", Check::all(k, differ.len()));
    let k = shared.iter().filter(|(a, b)| a == b).count();
    c.check("zoo_settings_shared", Check::all(k, shared.len()));
    c.finish()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ended(step: u64, length: u32) -> FinishedEpisode {
        FinishedEpisode {
            step,
            length,
            terminated: length < 200,
        }
    }

    #[test]
    fn the_curve_averages_the_episodes_finished_by_each_point() {
        // Budget 5,000: points every 100 steps. Episodes end at steps 150, 250 and 260.
        let eps = [ended(150, 150), ended(250, 120), ended(260, 100)];
        let c = by_step(&eps, 5_000, -200.0);
        assert_eq!(c.len(), STEP_POINTS);
        assert_eq!(c[0], -200.0);
        assert_eq!(c[1], -150.0);
        assert_eq!(c[2], -(150.0 + 120.0 + 100.0) / 3.0);
        assert_eq!(c[49], c[2]);
        // Only the last hundred count: fifty timed-out episodes, then a hundred of 100 steps,
        // one ending at each step. By step 75 all 75 finished count; by step 150 the first
        // fifty have left the window (all 150 would average −133.3).
        let many: Vec<_> = (1..=150)
            .map(|i| ended(i, if i <= 50 { 200 } else { 100 }))
            .collect();
        let early = by_step(&many, 75 * 50, -200.0)[0];
        assert!(
            (early + (50.0 * 200.0 + 25.0 * 100.0) / 75.0).abs() < 1e-9,
            "{early}"
        );
        assert_eq!(by_step(&many, 150 * 50, -200.0)[0], -100.0);
    }

    #[test]
    fn the_published_figure_is_inside_an_interval_exactly_when_its_gap_is_at_most_the_half() {
        let xs: Vec<f64> = (0..10).map(|i| -115.0 + f64::from(i)).collect();
        let si = interval::seed_interval(&xs).unwrap().interval;
        for published in [si.low + 1e-9, si.high - 1e-9, stats::mean(&xs)] {
            let (gap, half) = gap_and_half(&xs, published);
            assert!(gap <= half, "{published}");
        }
        for published in [si.low - 1e-9, si.high + 1e-9] {
            let (gap, half) = gap_and_half(&xs, published);
            assert!(gap > half, "{published}");
        }
    }

    #[test]
    fn the_peer_scripts_rows_read_as_seeds_returns_episodes_and_shares() {
        let header = "setting,seed,greedy_success,mean_greedy_return,eval_episodes,timesteps,\
                      train_cpu_seconds";
        let rows = [
            "zoo,0,1.0,-114.24,100,1000000,110.5",
            "zoo,1,0.98,-113.55,100,1000000,2",
        ];
        let lines: Vec<Vec<String>> = (rows.iter())
            .map(|r| r.split(',').map(str::to_string).collect())
            .collect();
        let columns = header.split(',').map(str::to_string).collect();
        let t = CsvTable::new(SB3_FILE, columns, lines);
        let (p, shares) = peer_of(&t).unwrap();
        assert_eq!(p.seeds, [0, 1]);
        assert_eq!(p.evals, [-114.24, -113.55]);
        assert_eq!(p.episodes, [100.0, 100.0]);
        assert_eq!(shares, [1.0, 0.98]);
        assert_eq!(flag_seeds(&shares), 1);
        assert!(p.same_evaluation(&[1, 0], 100));
    }

    #[test]
    fn the_zoo_settings_differ_from_the_chapters_in_ten_and_share_four() {
        let cfg = Config::for_scale(crate::reproductions::Scale::Full);
        let (differ, shared) = setting_pairs(&cfg);
        assert!(differ.iter().all(|(a, b)| a != b), "{differ:?}");
        assert!(shared.iter().all(|(a, b)| a == b), "{shared:?}");
        // The chapter's λ and entropy weight on the zoo's side make two of them equal.
        let mut same = cfg.clone();
        (same.zoo.gae_lambda, same.zoo.ent_coef) = (cfg.learner.lambda, cfg.learner.ent_coef);
        let (differ, _) = setting_pairs(&same);
        assert_eq!(differ.iter().filter(|(a, b)| a == b).count(), 2);
    }
}
