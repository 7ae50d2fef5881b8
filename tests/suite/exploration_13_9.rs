//! 13.9: the claims of the exploration, safety and shaping reproductions, at smoke scale.

use rlbook::env::cliff_walking::{CliffWalking, START};
use rlbook::mdp::dp;
use rlbook::reproductions::{Ctx, Scale, s13_09_1_bandit, s13_09_2_safety, s13_09_3_shaping};
use serde_json::Value;

fn smoke() -> Ctx {
    Ctx {
        scale: Scale::Smoke,
        ..Ctx::default()
    }
}

fn f(v: &Value, path: &[&str]) -> f64 {
    path.iter()
        .fold(v, |v, k| &v[*k])
        .as_f64()
        .unwrap_or_else(|| panic!("{path:?} missing"))
}

#[test]
fn bandit_strategies_rank_as_theory_says() {
    let r = s13_09_1_bandit::run(&smoke()).unwrap();
    let s = &r.scalars["strategies"];
    let regret = |name: &str, end: &str| f(s, &[name, "regret_at_1000", end]);
    // Thompson sampling and UCB1 beat both of the chapter's strategies at t = 1000, with
    // intervals that do not overlap.
    for good in ["thompson", "ucb1"] {
        for chapter in ["softmax", "epsilon_greedy"] {
            assert!(
                regret(good, "high") < regret(chapter, "low"),
                "{good} vs {chapter}"
            );
        }
    }
    assert!(
        (r.scalars["lai_robbins_constant"].as_f64().unwrap() - 20.833333333333336).abs() < 1e-9
    );
    // ε decayed by 0.995 per pull explores about 20 times in all: some runs lock onto a
    // suboptimal arm for good; the logarithmic strategies do not.
    let stuck = |name: &str| {
        f(
            s,
            &[
                name,
                "long_horizon",
                "share_of_runs_off_best_arm_in_last_1000_pulls",
            ],
        )
    };
    assert!(stuck("epsilon_greedy") > 0.05);
    assert_eq!(stuck("thompson"), 0.0);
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
