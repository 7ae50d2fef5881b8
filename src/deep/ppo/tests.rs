//! Tests of the PPO learner against stable-baselines3's semantics.

use super::*;
use crate::env::{Env, Pendulum, Space, Step, TimeLimit};
use crate::rng::{self, Rng};
use crate::{Error, Result};

/// Observation = steps into the episode / 10, reward 1, truncated after 3 steps.
#[derive(Debug, Clone)]
struct Toy {
    t: u32,
    limit: TimeLimit,
}

impl Toy {
    fn new() -> Self {
        Toy {
            t: 0,
            limit: TimeLimit::new(Some(3)),
        }
    }
}

impl Env for Toy {
    type Obs = [f32; 1];
    type Action = f32;
    type State = u32;
    fn id(&self) -> &'static str {
        "Toy"
    }
    fn action_space(&self) -> Space {
        Space::Box {
            low: vec![-2.0],
            high: vec![2.0],
        }
    }
    fn observation_space(&self) -> Space {
        Space::Box {
            low: vec![0.0],
            high: vec![1.0],
        }
    }
    fn reset(&mut self, _rng: &mut Rng) -> Result<[f32; 1]> {
        self.t = 0;
        self.limit.restart();
        Ok([0.0])
    }
    fn step(&mut self, _a: f32) -> Result<Step<[f32; 1]>> {
        self.limit.check("Toy")?;
        self.t += 1;
        let truncated = self.limit.advance(false);
        Ok(Step {
            obs: [self.t as f32 / 10.0],
            reward: 1.0,
            terminated: false,
            truncated,
        })
    }
    fn state(&self) -> u32 {
        self.t
    }
    fn set_state(&mut self, s: u32) -> Result<[f32; 1]> {
        self.t = s;
        Ok([s as f32 / 10.0])
    }
    fn time_limit(&self) -> &TimeLimit {
        &self.limit
    }
    fn time_limit_mut(&mut self) -> &mut TimeLimit {
        &mut self.limit
    }
}

fn toy_cfg() -> PpoConfig {
    PpoConfig {
        n_envs: 1,
        n_steps: 5,
        batch_size: 5,
        n_epochs: 1,
        gamma: 0.5,
        gae_lambda: 0.5,
        hidden: vec![4],
        ..PpoConfig::sb3_default()
    }
}

#[test]
fn gae_bootstraps_a_timeout_through_the_reward_and_cuts_at_it() {
    let mut ppo = Ppo::new(toy_cfg(), vec![Toy::new()], 1).unwrap();
    // V ≡ 1: zero weights, output bias 1.
    let out_b = ppo.net.vf.layers().last().unwrap().b;
    ppo.net.vf.params_mut().fill(0.0);
    ppo.net.vf.params_mut()[out_b] = 1.0;
    let log = ppo.collect_rollout().unwrap();
    // Steps 0–2 are an episode cut by the time limit at step 2 (reward 1 + γ·V = 1.5), steps
    // 3–4 the next one, bootstrapped by V(s_5) = 1. Every δ is 0.5:
    // Â4 = 0.5, Â3 = 0.5 + 0.25·0.5, Â2 = 0.5 (cut), Â1 = 0.5 + 0.25·0.5, Â0 = 0.5 + 0.25·Â1.
    assert_eq!(ppo.buf.rewards, vec![1.0, 1.0, 1.5, 1.0, 1.0]);
    assert_eq!(ppo.buf.dones, vec![false, false, true, false, false]);
    let want = [0.65625, 0.625, 0.5, 0.625, 0.5];
    for (a, w) in ppo.buf.advantages.iter().zip(want) {
        assert!((a - w).abs() < 1e-12, "{:?}", ppo.buf.advantages);
    }
    for (r, a) in ppo.buf.returns.iter().zip(&ppo.buf.advantages) {
        assert!((r - (a + 1.0)).abs() < 1e-12);
    }
    // The policy saw the reset observation after the timeout, not the final one.
    assert_eq!(&ppo.buf.obs, &[0.0, 0.1, 0.2, 0.0, 0.1]);
    assert_eq!(log.episodes, 1);
    assert_eq!(log.ep_rew_mean, Some(3.0));
    assert_eq!(log.timesteps, 5);
}

#[test]
fn surrogate_derivative_matches_finite_differences_off_the_kinks() {
    let eps = 0.2;
    for &adv in &[-1.7, -0.3, 0.4, 2.0] {
        for &ratio in &[0.5, 0.79, 0.9, 1.0, 1.1, 1.19, 1.25, 2.0] {
            let (_, g) = clipped_surrogate(adv, ratio, eps);
            let h = 1e-6;
            let fd = (clipped_surrogate(adv, ratio + h, eps).0
                - clipped_surrogate(adv, ratio - h, eps).0)
                / (2.0 * h);
            assert!((g - fd).abs() < 1e-6, "A {adv} ρ {ratio}: {g} vs {fd}");
        }
    }
    // The clipped side is flat: A > 0 above 1 + ε, A < 0 below 1 − ε.
    assert_eq!(clipped_surrogate(1.0, 1.5, eps), (1.2, 0.0));
    assert_eq!(clipped_surrogate(-1.0, 0.5, eps), (-0.8, 0.0));
    // On the boundary both sides tie and clamp still passes gradient (autograd's rule).
    assert_eq!(clipped_surrogate(2.0, 1.2, eps).1, 2.0);
}

/// The whole minibatch loss against central differences in its parameters, on a fresh
/// Pendulum rollout (ratio 1, so the surrogate is smooth there).
#[test]
fn loss_gradient_matches_finite_differences() {
    let cfg = PpoConfig {
        n_steps: 16,
        batch_size: 64,
        hidden: vec![8, 8],
        ..PpoConfig::sb3_default()
    };
    let envs = (0..4).map(|_| Pendulum::new()).collect();
    let mut ppo = Ppo::new(cfg, envs, 7).unwrap();
    ppo.net.log_std[0] = 0.3;
    ppo.collect_rollout().unwrap();
    let mb: Vec<usize> = (0..64).collect();
    ppo.loss_and_grads(&mb);
    let (gpi, gvf, gls) = (
        ppo.scratch.gpi.clone(),
        ppo.scratch.gvf.clone(),
        ppo.scratch.gls.clone(),
    );
    let h = 3e-3f32;
    let head = ppo.net.pi.layers().last().unwrap().w;
    let vhead = ppo.net.vf.layers().last().unwrap().b;
    let mut check = |which: usize, k: usize, analytic: f32| {
        let at = |delta: f32, p: &mut Ppo<Pendulum>| {
            match which {
                0 => p.net.pi.params_mut()[k] += delta,
                1 => p.net.vf.params_mut()[k] += delta,
                _ => p.net.log_std[k] += delta,
            }
            let l = p.loss_and_grads(&mb).loss;
            match which {
                0 => p.net.pi.params_mut()[k] -= delta,
                1 => p.net.vf.params_mut()[k] -= delta,
                _ => p.net.log_std[k] -= delta,
            }
            l
        };
        let fd = (at(h, &mut ppo) - at(-h, &mut ppo)) / (2.0 * f64::from(h));
        let a = f64::from(analytic);
        assert!(
            (a - fd).abs() <= 2e-2 * a.abs().max(fd.abs()) + 1e-3,
            "net {which} param {k}: analytic {a}, finite difference {fd}"
        );
    };
    check(2, 0, gls[0]);
    for k in [0, 3, head, head + 5] {
        check(0, k, gpi[k]);
    }
    for k in [1, 40, vhead] {
        check(1, k, gvf[k]);
    }
}

#[test]
fn invalid_configs_are_errors() {
    let envs = || (0..4).map(|_| Pendulum::new()).collect::<Vec<_>>();
    for cfg in [
        PpoConfig {
            batch_size: 0,
            ..PpoConfig::sb3_default()
        },
        PpoConfig {
            batch_size: 10_000,
            ..PpoConfig::sb3_default()
        },
        PpoConfig {
            gamma: 1.5,
            ..PpoConfig::sb3_default()
        },
        PpoConfig {
            clip_range: 0.0,
            ..PpoConfig::sb3_default()
        },
        PpoConfig {
            hidden: vec![],
            ..PpoConfig::sb3_default()
        },
    ] {
        assert!(matches!(
            Ppo::new(cfg, envs(), 0),
            Err(Error::InvalidConfig { .. })
        ));
    }
    // Three envs for n_envs = 4.
    assert!(Ppo::new(PpoConfig::sb3_default(), envs()[..3].to_vec(), 0).is_err());
}

#[test]
fn a_non_finite_loss_stops_with_the_update_number() {
    let cfg = PpoConfig {
        n_steps: 8,
        batch_size: 16,
        ..PpoConfig::sb3_default()
    };
    let envs = (0..4).map(|_| Pendulum::new()).collect();
    let mut ppo = Ppo::new(cfg, envs, 3).unwrap();
    ppo.collect_rollout().unwrap();
    ppo.train().unwrap();
    ppo.collect_rollout().unwrap();
    let out_b = ppo.net.vf.layers().last().unwrap().b;
    ppo.net.vf.params_mut()[out_b] = f32::NAN;
    let before = ppo.net.pi.params().to_vec();
    match ppo.train() {
        Err(Error::NonFinite { step, what }) => {
            assert_eq!(step, 2);
            assert!(what.contains("update 2"), "{what}");
        }
        other => panic!("expected a non-finite error, got {other:?}"),
    }
    assert_eq!(ppo.net.pi.params(), &before[..]);
}

#[test]
fn evaluate_policy_splits_episodes_like_sb3() {
    // 10 episodes over 4 envs: 2, 2, 3, 3; every Toy episode returns 3.
    let net = ActorCritic::sb3(1, 1, &[4], 0.0, &mut rng::stream(0, "init")).unwrap();
    let mut envs: Vec<Toy> = (0..4).map(|_| Toy::new()).collect();
    let mut rngs: Vec<Rng> = (0..4).map(|i| rng::stream(0, &format!("e{i}"))).collect();
    let (m, s) = evaluate(
        &net,
        &mut envs,
        &mut rngs,
        EvalProtocol::EvaluatePolicy { episodes: 10 },
        1000,
    )
    .unwrap();
    assert_eq!((m, s), (3.0, 0.0));
    let (m, _) = evaluate(
        &net,
        &mut envs,
        &mut rngs,
        EvalProtocol::Rounds { rounds: 2 },
        1000,
    )
    .unwrap();
    assert_eq!(m, 3.0);
}
