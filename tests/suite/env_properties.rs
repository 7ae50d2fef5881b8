//! Property tests of the environments, and checks of the tabular models against the envs.

use proptest::prelude::*;
use rlbook::env::blackjack::{BlackjackModel, card_prob};
use rlbook::env::cartpole::{THETA_THRESHOLD, X_THRESHOLD};
use rlbook::env::taxi::{self, TaxiState};
use rlbook::env::{
    Blackjack, CartPole, CartPoleState, CliffWalking, Env, GaussianBandit, GridworldEnv,
    MountainCar, Pendulum, ShapingGrid, Taxi,
};
use rlbook::mdp::dp;
use rlbook::rng;

/// Steps `env` with `actions`, resetting after every finished episode; returns how many steps
/// were accepted. Any panic fails the property.
fn drive<E: Env>(env: &mut E, actions: &[E::Action], seed: u64) -> usize {
    let mut r = rng::stream(seed, "prop");
    env.reset(&mut r).unwrap();
    let mut ok = 0;
    for &a in actions {
        match env.step(a) {
            Ok(s) => {
                ok += 1;
                if s.done() {
                    env.reset(&mut r).unwrap();
                }
            }
            Err(_) => {
                // Out-of-space actions are refused and leave the episode usable.
            }
        }
    }
    ok
}

proptest! {
    #[test]
    fn taxi_encode_decode_round_trip(i in 0usize..500) {
        let s = taxi::decode(i).unwrap();
        prop_assert_eq!(taxi::encode(s).unwrap(), i);
    }

    #[test]
    fn taxi_decode_encode_round_trip(row in 0usize..5, col in 0usize..5, p in 0usize..5, d in 0usize..4) {
        let s = TaxiState { row, col, passenger: p, destination: d };
        prop_assert_eq!(taxi::decode(taxi::encode(s).unwrap()).unwrap(), s);
    }

    #[test]
    fn arbitrary_discrete_actions_never_panic(actions in prop::collection::vec(0usize..8, 0..300), seed in 0u64..1000) {
        drive(&mut Taxi::new(), &actions, seed);
        drive(&mut CliffWalking::new(), &actions, seed);
        drive(&mut CartPole::new(), &actions, seed);
        drive(&mut MountainCar::new(), &actions, seed);
        drive(&mut Blackjack::new(), &actions, seed);
        drive(&mut GridworldEnv::chapter(), &actions, seed);
        drive(&mut ShapingGrid::new(), &actions, seed);
        drive(&mut GaussianBandit::chapter(), &actions, seed);
    }

    #[test]
    fn arbitrary_torques_never_panic(torques in prop::collection::vec(prop::num::f32::ANY, 0..300), seed in 0u64..1000) {
        let mut env = Pendulum::new();
        let accepted = drive(&mut env, &torques, seed);
        prop_assert_eq!(accepted, torques.iter().filter(|u| u.is_finite()).count());
        prop_assert!(env.state().theta_dot.abs() <= 8.0);
    }

    #[test]
    fn out_of_space_actions_are_errors(a in 2usize..1000) {
        let mut env = CartPole::new();
        env.reset(&mut rng::stream(0, "prop")).unwrap();
        prop_assert!(env.step(a).is_err());
        prop_assert!(env.step(1).is_ok());
    }

    #[test]
    fn cartpole_terminates_exactly_past_a_threshold(
        x in -2.4f64..2.4, x_dot in -3.0f64..3.0, theta in -0.2094f64..0.2094,
        theta_dot in -3.0f64..3.0, action in 0usize..2,
    ) {
        let mut env = CartPole::new();
        env.set_state(CartPoleState { x, x_dot, theta, theta_dot }).unwrap();
        let step = env.step(action).unwrap();
        let s = env.state();
        let crossed = s.x.abs() > X_THRESHOLD || s.theta.abs() > THETA_THRESHOLD;
        prop_assert_eq!(step.terminated, crossed);
        // The observation is the float32 rounding of that state.
        prop_assert_eq!(step.obs, [s.x as f32, s.x_dot as f32, s.theta as f32, s.theta_dot as f32]);
    }

    #[test]
    fn blackjack_sums_agree_with_the_cards(cards in prop::collection::vec(1u8..=10, 4..40), hits in 0usize..10) {
        let mut env = Blackjack::scripted(cards).unwrap();
        let mut obs = env.reset(&mut rng::stream(0, "unused")).unwrap();
        for _ in 0..=hits {
            let hand = env.state().player;
            let hard: u32 = hand.iter().map(|&c| u32::from(c)).sum();
            let soft = hand.contains(&1) && hard + 10 <= 21;
            prop_assert_eq!(obs.usable_ace, soft);
            prop_assert_eq!(u32::from(obs.player_sum), if soft { hard + 10 } else { hard });
            prop_assert!(obs.player_sum >= 4);
            prop_assert_eq!(obs.dealer_showing, env.state().dealer[0]);
            match env.step(1) {
                Ok(s) => {
                    obs = s.obs;
                    if s.terminated {
                        prop_assert!(obs.player_sum > 21);
                        prop_assert_eq!(s.reward, -1.0);
                        break;
                    }
                }
                // The script ran out of cards: an error, not a panic.
                Err(_) => break,
            }
        }
    }
}

#[test]
fn time_limits_truncate_as_registered_and_switch_off() {
    let mut r = rng::stream(1, "limit");
    let mut env = MountainCar::new();
    env.reset(&mut r).unwrap();
    let mut n = 0;
    loop {
        n += 1;
        let s = env.step(1).unwrap();
        if s.done() {
            assert!(s.truncated && !s.terminated);
            break;
        }
    }
    assert_eq!(n, 200);
    assert!(
        env.step(1).is_err(),
        "stepping a finished episode is an error"
    );
    env.set_max_steps(None);
    env.reset(&mut r).unwrap();
    for _ in 0..1000 {
        assert!(!env.step(1).unwrap().truncated);
    }
}

#[test]
fn cliff_walking_optimum_is_the_13_step_path() {
    let mdp = CliffWalking::to_mdp().unwrap();
    let mut v = vec![0.0; mdp.n_states()];
    dp::value_iteration(&mdp, &mut v, 1.0, 1e-12, 1000, |_, _| {}).unwrap();
    assert_eq!(v[rlbook::env::cliff_walking::START], -13.0);
}

#[test]
fn taxi_model_matches_the_env_everywhere() {
    let mdp = Taxi::to_mdp().unwrap();
    let mut env = Taxi::new();
    for s in 0..500 {
        if mdp.is_terminal(s) {
            continue;
        }
        for a in 0..6 {
            env.set_state(s).unwrap();
            let step = env.step(a).unwrap();
            let t = mdp.transitions(s, a);
            assert_eq!(t.len(), 1);
            assert_eq!(
                (t[0].next, t[0].reward, t[0].done),
                (step.obs, step.reward, step.terminated)
            );
        }
    }
}

#[test]
fn shaping_grid_optimum_takes_eight_steps() {
    let mdp = ShapingGrid::to_mdp().unwrap();
    let mut v = vec![0.0; 25];
    dp::value_iteration(&mdp, &mut v, 1.0, 1e-12, 1000, |_, _| {}).unwrap();
    // Seven −1 steps and the +1 arrival.
    assert_eq!(v[0], -6.0);
}

#[test]
fn blackjack_model_matches_the_env_hit_by_hit() {
    let model = BlackjackModel::new().unwrap();
    let mdp = &model.mdp;
    let mut env = Blackjack::new();
    // Every reachable non-natural observation from a representative two- or three-card hand.
    for d in 1..=10u8 {
        for hand in [
            vec![2, 2],
            vec![2, 3],
            vec![3, 3],
            vec![4, 4],
            vec![5, 5],
            vec![10, 1],
            vec![1, 1],
            vec![1, 5],
            vec![10, 9],
            vec![10, 2],
            vec![6, 1],
            vec![10, 10, 1],
            vec![9, 1, 1],
            vec![10, 6, 5],
        ] {
            let obs = env
                .set_state(rlbook::env::BlackjackState {
                    player: hand.clone(),
                    dealer: vec![d, 5],
                })
                .unwrap();
            let natural = rlbook::env::blackjack::is_natural(&hand);
            let i = BlackjackModel::index(obs, natural).unwrap();
            let t = mdp.transitions(i, 1);
            for c in 1..=10u8 {
                env.set_state(rlbook::env::BlackjackState {
                    player: hand.clone(),
                    dealer: vec![d, 5],
                })
                .unwrap();
                env.set_cards(vec![c]).unwrap();
                let s = env.step(1).unwrap();
                let p: f64 = t
                    .iter()
                    .filter(|tr| {
                        tr.reward == s.reward
                            && tr.done == s.terminated
                            && (s.terminated
                                || BlackjackModel::index(s.obs, false) == Some(tr.next))
                    })
                    .map(|tr| tr.prob)
                    .sum();
                assert!(
                    p >= card_prob(c) - 1e-15,
                    "hand {hand:?} dealer {d} card {c}"
                );
            }
        }
    }
}

#[test]
fn blackjack_model_stick_value_matches_simulation() {
    // Always sticking: the model's exact expected return against 200k simulated deals.
    let model = BlackjackModel::new().unwrap();
    let exact: f64 = BlackjackModel::start_distribution()
        .iter()
        .map(|&(i, p)| {
            p * model
                .mdp
                .q_value(i, 0, &vec![0.0; model.mdp.n_states()], 1.0)
        })
        .sum();
    let mut env = Blackjack::new();
    let mut r = rng::stream(5, "blackjack-sim");
    let n = 200_000;
    let mut total = 0.0;
    for _ in 0..n {
        env.reset(&mut r).unwrap();
        total += env.step(0).unwrap().reward;
    }
    let mean = total / n as f64;
    // The standard error is below 0.0022; 0.01 is over four of them.
    assert!(
        (mean - exact).abs() < 0.01,
        "simulated {mean}, exact {exact}"
    );
    // Sticking at once loses: the dealer wins most hands.
    assert!(exact < -0.1);
}
