//! 13.9: the claims of the exploration, safety and shaping reproductions, at smoke scale.

use rlbook::env::cliff_walking::{CliffWalking, START};
use rlbook::mdp::dp;
use rlbook::reproductions::{Ctx, Scale, s13_09_1_bandit, s13_09_2_safety, s13_09_3_shaping};

fn smoke() -> Ctx {
    Ctx {
        scale: Scale::Smoke,
        ..Ctx::default()
    }
}

#[test]
fn bandit_strategies_rank_as_theory_says() {
    use s13_09_1_bandit::{Bandit, LONG_PER_RUN, LongRecord, Method};
    let r = rlbook::section::run::<Bandit>(&smoke()).unwrap();
    let section = rlbook::results::Section::of(&r);
    let d = rlbook::section::Data::<Bandit>::load(&section).unwrap();
    let regret = |m| rlbook::reproductions::common::ci(&d.column(m, |s| s.regret));
    // Thompson sampling and UCB1 beat both of the chapter's strategies at t = 1000, with
    // intervals that do not overlap.
    for good in [Method::Thompson, Method::Ucb1] {
        for chapter in [Method::Softmax, Method::EpsilonGreedy] {
            assert!(
                regret(good).high < regret(chapter).low,
                "{good:?} vs {chapter:?}"
            );
        }
    }
    assert!((d.exact.lai_robbins_constant - 20.833333333333336).abs() < 1e-9);
    // ε decayed by 0.995 per pull explores about 20 times in all: some runs lock onto a
    // suboptimal arm for good; the logarithmic strategies do not.
    let long: Vec<LongRecord> = rlbook::section::tables::read(&section, LONG_PER_RUN).unwrap();
    let stuck = |m| {
        let runs: Vec<&LongRecord> = long.iter().filter(|r| r.strategy == m).collect();
        assert_eq!(runs.len(), 50);
        runs.iter().filter(|r| r.late_best_share < 0.5).count() as f64 / runs.len() as f64
    };
    assert!(stuck(Method::EpsilonGreedy) > 0.05);
    assert_eq!(stuck(Method::Thompson), 0.0);
}

#[test]
fn a_shield_prevents_every_fall_and_keeps_the_optimal_path() {
    use s13_09_2_safety::{Learner, Safety};
    let r = rlbook::section::run::<Safety>(&smoke()).unwrap();
    let section = rlbook::results::Section::of(&r);
    let d = rlbook::section::Data::<Safety>::load(&section).unwrap();
    assert_eq!(
        d.count(Learner::Shielded, |s| s.falls_in_training == 0.0).0,
        10
    );
    assert!(
        d.of(Learner::Unshielded)
            .all(|s| s.falls_in_training > 10.0)
    );
    // The exact optimal return from the start (γ = 1) is −13; both greedy policies reach it.
    let mdp = CliffWalking::to_mdp().unwrap();
    let mut v = vec![0.0; mdp.n_states()];
    dp::value_iteration(&mdp, &mut v, 1.0, 1e-12, 10_000, |_, _| {}).unwrap();
    assert_eq!(v[START], -13.0);
    assert_eq!(d.exact.optimal_return_from_start, v[START]);
    for learner in [Learner::Unshielded, Learner::Shielded] {
        assert!(
            d.of(learner).all(|s| s.greedy_return_deployed == v[START]),
            "{learner:?}"
        );
    }
    // Without the shield, the shielded learner's untried (still zero) cliff actions look best.
    assert!(
        d.of(Learner::Shielded)
            .all(|s| !s.greedy_reaches_goal_removed)
    );
    assert!(s13_09_2_safety::safe(START, 0) && !s13_09_2_safety::safe(START, 1));
}

#[test]
fn potential_based_shaping_keeps_the_optimal_policy_and_speeds_learning() {
    use s13_09_3_shaping::{Learner, Shaping};
    let r = rlbook::section::run::<Shaping>(&smoke()).unwrap();
    let section = rlbook::results::Section::of(&r);
    let d = rlbook::section::Data::<Shaping>::load(&section).unwrap();
    assert!(d.exact.optimal_action_sets_agree);
    assert!(d.exact.max_abs_shaped_minus_shifted < 1e-9);
    // Early on, every shaped seed walks to the goal in fewer steps than any baseline seed.
    let early = |l| d.column(l, |s| s.steps_first_50);
    let fewest_baseline = early(Learner::Baseline)
        .into_iter()
        .fold(f64::INFINITY, f64::min);
    let (shaped, n) = d.count(Learner::Shaped, |s| s.steps_first_50 < fewest_baseline);
    assert_eq!((shaped, n), (10, 10));
    assert!(s13_09_3_shaping::potential(24) == 0.0 && s13_09_3_shaping::potential(0) == -8.0);
}
