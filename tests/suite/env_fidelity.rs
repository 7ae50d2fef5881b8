//! Our environments against Gymnasium 1.2.3 traces (`tests/fixtures/*.json`, recorded by
//! `tools/make_fixtures.py`).
//!
//! (a) Every recorded transition, started from the recorded state before it: the tabular envs
//! exactly; the physics envs with every flag exact, every float32 observation within one float32
//! ulp and the reward within 1e-12 relative (the default build's `libm` differs from glibc in the
//! last bit of some sin/cos), counting how many transitions are bit-identical. Under the
//! `platform-libm` feature every transition must be bit-identical.
//!
//! (b) With `platform-libm` on Linux: whole episodes replayed open-loop from the start state, bit
//! for bit. Without that feature an open-loop replay of CartPole would diverge from a one-ulp
//! difference (the pole amplifies a perturbation by about 8% per step), which is why (a) exists.

use rlbook::env::{
    Blackjack, BlackjackState, CartPole, CartPoleState, CliffWalking, Env, MountainCar,
    MountainCarState, Pendulum, PendulumState, Taxi,
};
use serde_json::Value;

fn fixture(name: &str) -> Value {
    let path = format!("{}/tests/fixtures/{name}.json", env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{path}: {e}"));
    serde_json::from_str(&text).unwrap()
}

fn episodes(v: &Value) -> &Vec<Value> {
    v["episodes"].as_array().unwrap()
}

fn floats(v: &Value) -> Vec<f64> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect()
}

/// Distance in float32 ulps between two finite floats of the same sign region.
fn ulps_f32(a: f32, b: f32) -> u32 {
    let key = |x: f32| {
        let i = x.to_bits() as i32;
        if i < 0 { i32::MIN - i } else { i }
    };
    key(a).abs_diff(key(b))
}

/// The state before step `i` of an episode.
fn before(ep: &Value, i: usize) -> &Value {
    if i == 0 {
        &ep["start_state"]
    } else {
        &ep["steps"][i - 1]["state"]
    }
}

#[derive(Default, Debug)]
struct Tally {
    transitions: usize,
    bit_identical: usize,
    max_obs_ulps: u32,
    max_reward_rel: f64,
}

/// Per-transition check of a physics env. `make_state` turns a recorded state into ours,
/// `state_bits` our state into the f64s Gymnasium records.
fn per_transition<E, F, G, A>(
    name: &str,
    mut env: E,
    make_state: F,
    state_vec: G,
    action: A,
) -> Tally
where
    E: Env,
    E::Obs: AsRef<[f32]>,
    F: Fn(&[f64]) -> E::State,
    G: Fn(&E::State) -> Vec<f64>,
    A: Fn(&Value) -> E::Action,
{
    let fx = fixture(name);
    let mut t = Tally::default();
    for (e, ep) in episodes(&fx).iter().enumerate() {
        for (i, st) in ep["steps"].as_array().unwrap().iter().enumerate() {
            env.set_state(make_state(&floats(before(ep, i)))).unwrap();
            env.time_limit_mut().elapsed = i as u32;
            let step = env.step(action(&st["action"])).unwrap();
            let want_obs = floats(&st["obs"]);
            let want_r = st["reward"].as_f64().unwrap();
            let ctx = format!("{name} episode {e} step {i}");
            assert_eq!(
                step.terminated,
                st["terminated"].as_bool().unwrap(),
                "{ctx}"
            );
            assert_eq!(step.truncated, st["truncated"].as_bool().unwrap(), "{ctx}");
            let mut identical = want_r.to_bits() == step.reward.to_bits();
            for (&ours, &theirs) in step.obs.as_ref().iter().zip(&want_obs) {
                let theirs = theirs as f32;
                let d = ulps_f32(ours, theirs);
                assert!(d <= 1, "{ctx}: obs {ours} vs {theirs} ({d} ulps)");
                t.max_obs_ulps = t.max_obs_ulps.max(d);
                identical &= d == 0;
            }
            let rel = (step.reward - want_r).abs() / want_r.abs().max(f64::MIN_POSITIVE);
            assert!(rel <= 1e-12, "{ctx}: reward {} vs {want_r}", step.reward);
            t.max_reward_rel = t.max_reward_rel.max(rel);
            let ours_state = state_vec(&env.state());
            let want_state = floats(&st["state"]);
            identical &= ours_state
                .iter()
                .zip(&want_state)
                .all(|(a, b)| a.to_bits() == b.to_bits());
            t.transitions += 1;
            t.bit_identical += usize::from(identical);
        }
    }
    eprintln!("{name}: {t:?}");
    assert!(
        t.transitions > 1000,
        "{name}: only {} transitions",
        t.transitions
    );
    if cfg!(feature = "platform-libm") && cfg!(target_os = "linux") {
        assert_eq!(
            t.bit_identical, t.transitions,
            "{name}: platform-libm must be exact"
        );
    }
    t
}

fn cartpole_state(s: &[f64]) -> CartPoleState {
    CartPoleState::from_array([s[0], s[1], s[2], s[3]])
}

fn pendulum_state(s: &[f64]) -> PendulumState {
    PendulumState {
        theta: s[0],
        theta_dot: s[1],
    }
}

fn mountain_state(s: &[f64]) -> MountainCarState {
    MountainCarState {
        position: s[0],
        velocity: s[1],
    }
}

fn discrete_action(a: &Value) -> usize {
    a.as_u64().unwrap() as usize
}

#[test]
fn cartpole_every_transition() {
    let t = per_transition(
        "cartpole_v1",
        CartPole::new(),
        cartpole_state,
        |s| s.to_array().to_vec(),
        discrete_action,
    );
    // Most transitions involve sin/cos inputs where libm and glibc agree.
    assert!(t.bit_identical * 2 > t.transitions, "{t:?}");
}

#[test]
fn pendulum_every_transition() {
    let t = per_transition(
        "pendulum_v1",
        Pendulum::new(),
        pendulum_state,
        |s| vec![s.theta, s.theta_dot],
        |a| a.as_f64().unwrap() as f32,
    );
    assert!(t.bit_identical * 2 > t.transitions, "{t:?}");
}

#[test]
fn mountain_car_every_transition() {
    let t = per_transition(
        "mountaincar_v0",
        MountainCar::new(),
        mountain_state,
        |s| vec![s.position, s.velocity],
        discrete_action,
    );
    assert!(t.bit_identical * 2 > t.transitions, "{t:?}");
}

fn discrete_per_transition<E: Env<Obs = usize, Action = usize, State = usize>>(
    name: &str,
    mut env: E,
) -> usize {
    let fx = fixture(name);
    let mut n = 0;
    for (e, ep) in episodes(&fx).iter().enumerate() {
        for (i, st) in ep["steps"].as_array().unwrap().iter().enumerate() {
            env.set_state(before(ep, i).as_u64().unwrap() as usize)
                .unwrap();
            env.time_limit_mut().elapsed = i as u32;
            let step = env.step(discrete_action(&st["action"])).unwrap();
            let ctx = format!("{name} episode {e} step {i}");
            assert_eq!(step.obs as u64, st["obs"].as_u64().unwrap(), "{ctx}");
            assert_eq!(step.reward, st["reward"].as_f64().unwrap(), "{ctx}");
            assert_eq!(
                step.terminated,
                st["terminated"].as_bool().unwrap(),
                "{ctx}"
            );
            assert_eq!(step.truncated, st["truncated"].as_bool().unwrap(), "{ctx}");
            n += 1;
        }
    }
    eprintln!("{name}: {n} transitions, all exactly equal");
    n
}

#[test]
fn cliff_walking_every_transition() {
    assert!(discrete_per_transition("cliffwalking_v1", CliffWalking::new()) > 1000);
}

#[test]
fn taxi_every_transition() {
    assert!(discrete_per_transition("taxi_v3", Taxi::new()) > 1000);
}

fn hands(v: &Value) -> BlackjackState {
    let cards = |k: &str| -> Vec<u8> {
        v[k].as_array()
            .unwrap()
            .iter()
            .map(|c| c.as_u64().unwrap() as u8)
            .collect()
    };
    BlackjackState {
        player: cards("player"),
        dealer: cards("dealer"),
    }
}

fn blackjack_obs_json(o: rlbook::env::BlackjackObs) -> Vec<u64> {
    vec![
        u64::from(o.player_sum),
        u64::from(o.dealer_showing),
        u64::from(o.usable_ace),
    ]
}

#[test]
fn blackjack_every_transition() {
    let fx = fixture("blackjack_v1");
    let mut env = Blackjack::new();
    let mut n = 0;
    for (e, ep) in episodes(&fx).iter().enumerate() {
        let cards: Vec<u8> = ep["cards"]
            .as_array()
            .unwrap()
            .iter()
            .map(|c| c.as_u64().unwrap() as u8)
            .collect();
        for (i, st) in ep["steps"].as_array().unwrap().iter().enumerate() {
            let state = hands(before(ep, i));
            // Player hits are dealt before any dealer draw, so the cards dealt so far are the
            // two hands' cards.
            let dealt = state.player.len() + state.dealer.len();
            env.set_state(state).unwrap();
            env.set_cards(cards[dealt..].to_vec()).unwrap();
            let step = env.step(discrete_action(&st["action"])).unwrap();
            let ctx = format!("blackjack episode {e} step {i}");
            let want: Vec<u64> = st["obs"]
                .as_array()
                .unwrap()
                .iter()
                .map(|x| x.as_u64().unwrap())
                .collect();
            assert_eq!(blackjack_obs_json(step.obs), want, "{ctx}");
            assert_eq!(step.reward, st["reward"].as_f64().unwrap(), "{ctx}");
            assert_eq!(
                step.terminated,
                st["terminated"].as_bool().unwrap(),
                "{ctx}"
            );
            assert!(!step.truncated, "{ctx}");
            assert_eq!(env.state(), hands(&st["state"]), "{ctx}");
            n += 1;
        }
    }
    eprintln!("blackjack: {n} transitions, all exactly equal");
    assert!(n > 500);
}

#[test]
fn blackjack_whole_episodes_from_the_card_sequence() {
    // Blackjack has no floats, so open-loop replay is exact in every build.
    let fx = fixture("blackjack_v1");
    let mut rng = rlbook::rng::stream(0, "unused");
    for (e, ep) in episodes(&fx).iter().enumerate() {
        let cards = ep["cards"]
            .as_array()
            .unwrap()
            .iter()
            .map(|c| c.as_u64().unwrap() as u8)
            .collect();
        let mut env = Blackjack::scripted(cards).unwrap();
        let obs = env.reset(&mut rng).unwrap();
        let start: Vec<u64> = floats(&ep["start_obs"]).iter().map(|&x| x as u64).collect();
        assert_eq!(blackjack_obs_json(obs), start, "episode {e}");
        for st in ep["steps"].as_array().unwrap() {
            let step = env.step(discrete_action(&st["action"])).unwrap();
            assert_eq!(step.reward, st["reward"].as_f64().unwrap(), "episode {e}");
        }
        assert!(env.step(0).is_err(), "episode {e} must be finished");
    }
}

#[cfg(all(feature = "platform-libm", target_os = "linux"))]
mod open_loop {
    use super::*;

    fn replay<E, F, G, A>(name: &str, mut env: E, make_state: F, state_vec: G, action: A) -> usize
    where
        E: Env,
        E::Obs: AsRef<[f32]>,
        F: Fn(&[f64]) -> E::State,
        G: Fn(&E::State) -> Vec<f64>,
        A: Fn(&Value) -> E::Action,
    {
        let fx = fixture(name);
        let mut n = 0;
        for (e, ep) in episodes(&fx).iter().enumerate() {
            let obs = env
                .set_state(make_state(&floats(&ep["start_state"])))
                .unwrap();
            let start: Vec<u32> = floats(&ep["start_obs"])
                .iter()
                .map(|&x| (x as f32).to_bits())
                .collect();
            let ours: Vec<u32> = obs.as_ref().iter().map(|x| x.to_bits()).collect();
            assert_eq!(ours, start, "{name} episode {e} start");
            for (i, st) in ep["steps"].as_array().unwrap().iter().enumerate() {
                let ctx = format!("{name} episode {e} step {i}");
                let step = env.step(action(&st["action"])).unwrap();
                let want: Vec<u32> = floats(&st["obs"])
                    .iter()
                    .map(|&x| (x as f32).to_bits())
                    .collect();
                let ours: Vec<u32> = step.obs.as_ref().iter().map(|x| x.to_bits()).collect();
                assert_eq!(ours, want, "{ctx}: obs");
                assert_eq!(
                    step.reward.to_bits(),
                    st["reward"].as_f64().unwrap().to_bits(),
                    "{ctx}: reward"
                );
                assert_eq!(
                    step.terminated,
                    st["terminated"].as_bool().unwrap(),
                    "{ctx}"
                );
                assert_eq!(step.truncated, st["truncated"].as_bool().unwrap(), "{ctx}");
                let s: Vec<u64> = state_vec(&env.state())
                    .iter()
                    .map(|x| x.to_bits())
                    .collect();
                let w: Vec<u64> = floats(&st["state"]).iter().map(|x| x.to_bits()).collect();
                assert_eq!(s, w, "{ctx}: state");
                n += 1;
            }
        }
        eprintln!("{name}: {n} steps replayed open-loop, bit for bit");
        n
    }

    #[test]
    fn cartpole_open_loop_bit_for_bit() {
        replay(
            "cartpole_v1",
            CartPole::new(),
            cartpole_state,
            |s| s.to_array().to_vec(),
            discrete_action,
        );
    }

    #[test]
    fn pendulum_open_loop_bit_for_bit() {
        replay(
            "pendulum_v1",
            Pendulum::new(),
            pendulum_state,
            |s| vec![s.theta, s.theta_dot],
            |a| a.as_f64().unwrap() as f32,
        );
    }

    #[test]
    fn mountain_car_open_loop_bit_for_bit() {
        replay(
            "mountaincar_v0",
            MountainCar::new(),
            mountain_state,
            |s| vec![s.position, s.velocity],
            discrete_action,
        );
    }

    #[test]
    fn tabular_open_loop() {
        for (name, mut env) in [
            (
                "taxi_v3",
                Box::new(Taxi::new()) as Box<dyn Env<Obs = usize, Action = usize, State = usize>>,
            ),
            ("cliffwalking_v1", Box::new(CliffWalking::new())),
        ] {
            let fx = fixture(name);
            for ep in episodes(&fx) {
                env.set_state(ep["start_state"].as_u64().unwrap() as usize)
                    .unwrap();
                for st in ep["steps"].as_array().unwrap() {
                    let step = env.step(discrete_action(&st["action"])).unwrap();
                    assert_eq!(step.obs as u64, st["obs"].as_u64().unwrap());
                    assert_eq!(step.reward, st["reward"].as_f64().unwrap());
                    assert_eq!(step.truncated, st["truncated"].as_bool().unwrap());
                }
            }
        }
    }
}
