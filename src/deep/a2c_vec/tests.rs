use super::*;
use crate::env::{Step, TimeLimit};
use crate::nn::gradcheck::{max_relative_error, numeric_gradient};

/// A counter env: obs [x, 0] with x = 0.5 + steps taken, reward 1 per step, three actions
/// that do nothing; it terminates on step `terminate_at` (if any), besides its time limit.
#[derive(Debug, Clone)]
struct Counter {
    x: f32,
    terminate_at: Option<u32>,
    limit: TimeLimit,
}

impl Counter {
    fn new(limit: u32, terminate_at: Option<u32>) -> Self {
        Counter {
            x: 0.5,
            terminate_at,
            limit: TimeLimit::new(Some(limit)),
        }
    }
}

impl Env for Counter {
    type Obs = [f32; 2];
    type Action = usize;
    type State = u32;
    fn id(&self) -> &'static str {
        "Counter"
    }
    fn action_space(&self) -> Space {
        Space::Discrete { n: 3 }
    }
    fn observation_space(&self) -> Space {
        Space::Box {
            low: vec![0.0; 2],
            high: vec![100.0; 2],
        }
    }
    fn reset(&mut self, _rng: &mut Rng) -> Result<[f32; 2]> {
        self.limit.restart();
        self.x = 0.5;
        Ok([self.x, 0.0])
    }
    fn step(&mut self, _a: usize) -> Result<Step<[f32; 2]>> {
        self.limit.check("Counter")?;
        self.x += 1.0;
        let terminated = self.terminate_at == Some(self.limit.elapsed + 1);
        let truncated = self.limit.advance(terminated);
        Ok(Step {
            obs: [self.x, 0.0],
            reward: 1.0,
            terminated,
            truncated,
        })
    }
    fn state(&self) -> u32 {
        self.limit.elapsed
    }
    fn set_state(&mut self, _s: u32) -> Result<[f32; 2]> {
        unimplemented!("not needed by the learner")
    }
    fn time_limit(&self) -> &TimeLimit {
        &self.limit
    }
    fn time_limit_mut(&mut self) -> &mut TimeLimit {
        &mut self.limit
    }
}

fn tiny(n_envs: usize, n_steps: usize, normalize: bool) -> A2cVecConfig {
    A2cVecConfig {
        n_envs,
        n_steps,
        hidden: vec![8, 8],
        norm_obs: normalize,
        norm_reward: normalize,
        ..A2cVecConfig::sb3(1000)
    }
}

fn counter_learner(terminate_at: Option<u32>, normalize: bool) -> A2cVec<Counter> {
    A2cVec::new(
        tiny(1, 2, normalize),
        vec![Counter::new(2, terminate_at)],
        3,
    )
    .unwrap()
}

#[test]
fn a_timeout_adds_the_discounted_value_of_its_terminal_observation() {
    let mut l = counter_learner(None, false);
    l.collect_rollout().unwrap();
    assert_eq!(l.rollout_dones(), &[false, true]);
    // After two steps the episode is cut with x = 2.5; the policy then sees the reset 0.5.
    assert_eq!(l.rollout_obs(), &[0.5, 0.0, 1.5, 0.0]);
    let v = l.value_of(&[2.5, 0.0], &mut Tape::new());
    assert_ne!(v, 0.0);
    assert_eq!(l.rollout_rewards(), &[1.0, 1.0 + 0.99f32 * v]);
}

#[test]
fn a_termination_on_the_last_allowed_step_is_not_bootstrapped() {
    let mut l = counter_learner(Some(2), false);
    l.collect_rollout().unwrap();
    assert_eq!(l.rollout_dones(), &[false, true]);
    assert_eq!(l.rollout_rewards(), &[1.0, 1.0]);
}

#[test]
fn a_normalised_timeout_bootstraps_from_the_terminal_observation_under_the_new_statistics() {
    let mut l = counter_learner(None, true);
    l.collect_rollout().unwrap();
    // The rollout's last step is the timeout, so the statistics now are the ones after it.
    let norm = l.normalizer();
    let mut x = [0.0f32; 2];
    norm.normalize_obs(&[2.5, 0.0], &mut x);
    let v = l.value_of(&x, &mut Tape::new());
    let want = norm.normalize_reward(1.0) + 0.99f32 * v;
    assert_eq!(l.rollout_rewards()[1], want);
    assert_ne!(want, norm.normalize_reward(1.0));
}

#[test]
fn a_rollout_takes_n_steps_per_env_and_resets_finished_envs_from_their_own_streams() {
    let mut envs = vec![MountainCar::new(), MountainCar::new()];
    envs.iter_mut().for_each(|e| e.set_max_steps(Some(3)));
    let mut l = A2cVec::new(tiny(2, 5, false), envs, 11).unwrap();
    l.collect_rollout().unwrap();
    assert_eq!(l.timesteps(), 10);
    assert_eq!(l.episodes(), (2, 0));
    // Both envs time out on their third step, the sixth of the rollout's ten.
    let ended = FinishedEpisode {
        step: 6,
        length: 3,
        terminated: false,
    };
    assert_eq!(l.finished_episodes(), [ended, ended]);
    let dones: Vec<bool> = l.rollout_dones().to_vec();
    assert_eq!(
        dones,
        [
            false, false, false, false, true, true, false, false, false, false
        ]
    );
    for e in 0..2 {
        // Env e's second reset state is the second draw of its own stream.
        let mut r = rng::stream(11, &format!("env{e}"));
        let mut fresh = MountainCar::new();
        fresh.reset(&mut r).unwrap();
        let second = fresh.reset(&mut r).unwrap();
        let row = &l.rollout_obs()[(3 * 2 + e) * 2..(3 * 2 + e) * 2 + 2];
        assert_eq!(row, &second[..], "env {e}");
        assert_eq!(row[1], 0.0);
    }
}

#[test]
fn learn_stops_after_whole_rollouts_past_the_budget_and_repeats_from_its_seed() {
    let cfg = A2cVecConfig {
        total_timesteps: 100,
        ..tiny(4, 5, true)
    };
    let run = || {
        let mut l = A2cVec::mountain_car(cfg.clone(), 5).unwrap();
        let mut updates = 0;
        l.learn(|_, _| updates += 1).unwrap();
        (l.timesteps(), updates, l.pi.params().to_vec())
    };
    let (a, b) = (run(), run());
    assert_eq!((a.0, a.1), (100, 5));
    assert_eq!(a, b);
}

#[test]
fn the_loss_gradient_matches_central_differences() {
    let mut r = rng::stream(2, "gradcheck");
    let (tanh, id) = (Activation::Tanh, Activation::Identity);
    let g = std::f64::consts::SQRT_2;
    let pi = Mlp::<f64>::orthogonal(&[2, 5, 4, 3], tanh, id, &[g, g, 1.0], &mut r).unwrap();
    let vf = Mlp::<f64>::orthogonal(&[2, 5, 4, 1], tanh, id, &[g, g, 1.0], &mut r).unwrap();
    let obs = [0.3, -1.2, 1.1, 0.4, -0.5, 0.9, 2.0, -0.1];
    let actions = [0, 2, 1, 2];
    let advantages = [0.7, -1.3, 0.2, 2.1];
    let returns = [1.0, -0.5, 0.3, -2.0];
    let batch = Batch {
        obs: &obs,
        actions: &actions,
        advantages: &advantages,
        returns: &returns,
    };
    let (ent, vfc) = (0.05, 0.5);
    let loss = |pi: &Mlp<f64>, vf: &Mlp<f64>| {
        let (mut a, mut b) = (vec![0.0; pi.n_params()], vec![0.0; vf.n_params()]);
        let mut tapes = [Tape::new(), Tape::new()];
        loss_and_gradients(pi, vf, batch, ent, vfc, &mut tapes, &mut a, &mut b)
    };
    let (mut g_pi, mut g_vf) = (vec![0.0; pi.n_params()], vec![0.0; vf.n_params()]);
    let mut tapes = [Tape::new(), Tape::new()];
    let log = loss_and_gradients(&pi, &vf, batch, ent, vfc, &mut tapes, &mut g_pi, &mut g_vf);
    assert!(log.policy_loss != 0.0 && log.value_loss > 0.0 && log.entropy > 0.0);
    let num_pi = numeric_gradient(pi.params(), 1e-6, |p| {
        let mut net = pi.clone();
        net.params_mut().copy_from_slice(p);
        loss(&net, &vf).loss
    });
    let num_vf = numeric_gradient(vf.params(), 1e-6, |p| {
        let mut net = vf.clone();
        net.params_mut().copy_from_slice(p);
        loss(&pi, &net).loss
    });
    assert!(max_relative_error(&g_pi, &num_pi, 1e-4) < 1e-6);
    assert!(max_relative_error(&g_vf, &num_vf, 1e-4) < 1e-6);
}

#[test]
fn gradients_above_the_bound_are_scaled_to_it_as_one_vector() {
    let grads = |max_grad_norm: f64| {
        let cfg = A2cVecConfig {
            max_grad_norm,
            ..tiny(2, 5, false)
        };
        let mut l = A2cVec::mountain_car(cfg, 9).unwrap();
        l.collect_rollout().unwrap();
        let log = l.compute_gradients().unwrap();
        let (p, v) = l.gradients();
        (log.grad_norm, [p, v].concat())
    };
    let (norm, free) = grads(1e9);
    let (norm_clipped, clipped) = grads(0.5);
    assert_eq!(norm, norm_clipped);
    // Unnormalised rewards of −1 against values near 0: the value loss alone is far above 0.5.
    assert!(norm > 1.0, "{norm}");
    let scale = (0.5 / (norm + 1e-6)) as f32;
    for (c, f) in clipped.iter().zip(&free) {
        assert_eq!(*c, f * scale);
    }
    let clipped_norm = clipped
        .iter()
        .map(|x| f64::from(*x).powi(2))
        .sum::<f64>()
        .sqrt();
    assert!((clipped_norm - 0.5).abs() < 1e-5, "{clipped_norm}");
}

#[test]
fn the_zoo_entry_is_sb3s_defaults_with_sixteen_normalised_envs() {
    let z = A2cVecConfig::zoo_mountain_car();
    assert_eq!((z.n_envs, z.n_steps, z.total_timesteps), (16, 5, 1_000_000));
    assert!(z.norm_obs && z.norm_reward && z.ent_coef == 0.0 && z.gae_lambda == 1.0);
    assert_eq!(
        (z.learning_rate, z.rmsprop_eps, z.max_grad_norm),
        (7e-4, 1e-5, 0.5)
    );
}
