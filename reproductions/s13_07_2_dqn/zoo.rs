//! 13.7.2's second reference, `zoo` (rl-baselines3-zoo's CartPole-v1 settings for DQN with
//! stable-baselines3's loop, [`Config::zoo`]), set beside stable-baselines3's own runs of the
//! same settings on this machine (`tools/peers/dqn_sb3.py`, committed as
//! `tools/peers/results/dqn_sb3_eval.csv`, its rows of setting `zoo`) and beside the zoo's
//! published figure; and the settings in which it differs from the chapter's loop.
//!
//! Both sides are evaluated alike: 100 greedy episodes of the final network with the 500-step
//! limit, each from the start state of rlbook's `eval-env` stream of the same seed (the peer
//! script checks that before it trains). Training is independent on the two sides, so the
//! comparison is of two samples, not of pairs.

use super::references::{ZOO, budget_check, solve_checks, solve_values};
use super::{Config, Dqn, LIMIT, Out, Seeds, Variant};
use crate::Result;
use crate::report::claims::{ALPHA, Check, Claim, Claims, Rel};
use crate::report::values::Value;
use crate::section::Data;
use crate::section::sb3_peer::{Peer, comparison_values, differ_p, permutation_method};
use crate::stats::interval;

/// stable-baselines3's committed runs of 13.7.2's settings, in `tools/peers/results`.
pub const SB3_FILE: &str = "dqn_sb3_eval.csv";

/// The setting of [`SB3_FILE`] whose rows are rl-baselines3-zoo's CartPole-v1 entry.
pub const SB3_SETTING: &str = "zoo";

/// rl-baselines3-zoo's published figure for its trained DQN agent on CartPole-v1: the mean and
/// standard deviation of the return over its evaluation episodes, one trained agent
/// (`benchmark.md`, row `dqn | CartPole-v1`: 500.000, 0.000, 50k steps, 300 episodes).
const ZOO_PUBLISHED: (f64, f64, usize) = (500.0, 0.0, 300);

/// The `zoo` rows of [`SB3_FILE`]: stable-baselines3's runs of the zoo's settings.
pub fn peer() -> Result<Peer> {
    let what = "stable-baselines3's committed runs of rl-baselines3-zoo's settings (from \
                tools/peers/dqn_sb3.py), which 13.7.2's page sets beside its zoo reference";
    Peer::read(SB3_FILE, SB3_SETTING, what)
}

/// 1 for a seed whose greedy evaluation return is at least `solved`, else 0.
fn solved_flags(evals: &[f64], solved: f64) -> Vec<f64> {
    evals
        .iter()
        .map(|&x| f64::from(u8::from(x >= solved)))
        .collect()
}

/// What the derivation reads: ours and SB3's greedy evaluations per seed.
struct Sides {
    ours: Vec<f64>,
    sb3: Peer,
    /// Our zoo runs' seeds.
    our_seeds: Vec<u64>,
}

impl Sides {
    fn read(s: &Seeds, d: &Data<'_, Dqn>) -> Result<Sides> {
        let our_seeds = (d.runs.iter())
            .filter(|r| r.variant == Variant::Zoo)
            .map(|r| r.seed)
            .collect();
        Ok(Sides {
            ours: s.evals(Variant::Zoo),
            sb3: peer()?,
            our_seeds,
        })
    }

    /// Whether SB3's runs were evaluated as ours: the same seeds, as many episodes each.
    fn same_evaluation(&self, cfg: &Config) -> bool {
        (self.sb3).same_evaluation(&self.our_seeds, cfg.eval_episodes)
    }
}

/// The zoo reference's values: its settings as the run recorded them, ours and SB3's greedy
/// evaluations (means, solve rates with Agresti–Coull intervals, seeds at the limit), the two
/// permutation tests, the zoo's published figure, and the settings that differ from the
/// chapter's.
pub(super) fn values(s: &Seeds, d: &Data<'_, Dqn>, out: &mut Out) -> Result<()> {
    let z = &d.config.zoo;
    ZOO.settings_values(d, z, out);
    let what = "environment steps over which ε falls (eps_fraction × steps)";
    let decay = (z.eps_fraction * z.steps as f64).round();
    out.number("zoo.eps_decay_steps", decay, "steps", what, 0);
    let sides = Sides::read(s, d)?;
    let solved = s.solved_at;
    for (key, evals) in [("zoo", &sides.ours), ("sb3.zoo", &sides.sb3.evals)] {
        solve_values(out, key, evals, solved);
        let at = evals.iter().filter(|&&x| x >= LIMIT).count();
        out.seeds(&format!("{key}.at_limit_seeds"), at, evals.len(), "seeds");
    }
    out.0.extend(comparison_values(&sides.ours, &sides.sb3, 0));
    let (fo, fs) = (
        solved_flags(&sides.ours, solved),
        solved_flags(&sides.sb3.evals, solved),
    );
    let p = differ_p(&fo, &fs, 1);
    out.p(
        "zoo_vs_sb3.solved_p",
        p,
        &permutation_method("solved flags"),
        2,
    );
    let (mean, sd, episodes) = ZOO_PUBLISHED;
    let cite = "rl-baselines3-zoo's published figure for DQN on CartPole-v1 (benchmark.md)";
    out.number("zoo.published_mean", mean, "return", cite, 0);
    out.number("zoo.published_sd", sd, "return", cite, 0);
    out.number(
        "zoo.published_episodes",
        episodes as f64,
        "episodes",
        cite,
        0,
    );
    ZOO.apart_values(&d.config.chapter, z, out);
    Ok(())
}

/// The zoo reference's claims: whether it solves the task and in most seeds, whether its mean
/// and SB3's have valid intervals, whether the permutation tests tell the two sides apart,
/// how many seeds score the zoo's published figure, whether the two sides were evaluated
/// alike, the settings that differ and are shared, and its budget against the chapter's loop.
///
/// The two tests' sentences that say "cannot be told apart" hold for the p-value before any
/// adjustment for the page's other tests, which could only raise it; a sentence that they
/// differ quotes the unadjusted p.
pub(super) fn claims(s: &Seeds, d: &Data<'_, Dqn>, values: &[Value]) -> Result<Vec<Claim>> {
    let cfg = &d.config;
    let sides = Sides::read(s, d)?;
    let (ours, sb3) = (&sides.ours, &sides.sb3.evals);
    let not_shown = |p: f64| Check::compare(p, Rel::AtLeast, ALPHA);
    let mut c = Claims::new(values);
    solve_checks(&mut c, ZOO.key, ours, s.solved_at);
    // "Neither mean has an interval: at least half of each side's seeds sit at one extreme":
    // the validity table refuses both for that reason (not for too few seeds).
    let at_one_extreme = |xs: &[f64]| {
        interval::seed_interval(xs).is_err_and(|r| r.shape == interval::Shape::PointMass)
    };
    let refused = [ours, sb3].iter().filter(|xs| at_one_extreme(xs)).count();
    c.either("zoo_means_without_interval", Check::all(refused, 2));
    let p = differ_p(ours, sb3, 0);
    c.either("zoo_sb3_returns_not_told_apart", not_shown(p));
    let flags = (
        solved_flags(ours, s.solved_at),
        solved_flags(sb3, s.solved_at),
    );
    c.either(
        "zoo_sb3_solve_rates_not_told_apart",
        not_shown(differ_p(&flags.0, &flags.1, 1)),
    );
    let at = ours.iter().filter(|&&x| x >= ZOO_PUBLISHED.0).count();
    c.either("zoo_every_seed_at_published", Check::all(at, ours.len()));
    let same = usize::from(sides.same_evaluation(cfg));
    c.check("zoo_sb3_same_evaluation", Check::all(same, 1));
    ZOO.apart_checks(&cfg.chapter, &cfg.zoo, &mut c);
    let fewer = budget_check(cfg.zoo.steps, Rel::Less, s);
    c.either("zoo_budget_below_corrected", fewer);
    c.finish()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::deep::dqn::TdLoss;

    #[test]
    fn solved_flags_mark_the_threshold_inclusive() {
        assert_eq!(solved_flags(&[474.9, 475.0, 500.0], 475.0), [0.0, 1.0, 1.0]);
    }

    #[test]
    fn the_zoo_settings_differ_from_the_chapters_in_seven_and_share_two() {
        let cfg = Config::for_scale(crate::reproductions::Scale::Full);
        assert_eq!(ZOO.apart(&cfg.chapter, &cfg.zoo), [(7, 7), (2, 2)]);
        // The chapter's loss and bound, set on the zoo's side, make two of them equal.
        let mut same = cfg.clone();
        (same.zoo.loss, same.zoo.max_grad_norm) = (TdLoss::Mse, None);
        assert_eq!(ZOO.apart(&same.chapter, &same.zoo), [(5, 7), (2, 2)]);
    }

    #[test]
    fn the_committed_sb3_runs_are_ten_seeds_of_the_pages_evaluation() {
        let p = peer().unwrap();
        assert_eq!(p.seeds, (0..10).collect::<Vec<u64>>());
        assert!(p.episodes.iter().all(|&e| e == 100.0));
        assert!(p.evals.iter().all(|&x| (0.0..=LIMIT).contains(&x)));
    }
}
