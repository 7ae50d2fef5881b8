//! A DQN loop counted in environment steps on CartPole-v1, in the shape of the published DQN
//! implementations (stable-baselines3 with rl-baselines3-zoo's settings, CleanRL's `dqn.py`)
//! rather than the chapter's episode loop ([`super::dqn_loop`]).
//!
//! Step t (from 0) acts ε-greedily with ε(t) = start + (t/T)·(end − start)/fraction while
//! t/T ≤ fraction and `end` after (T the step budget): SB3's `LinearSchedule` of the progress
//! `1 − t/T` read before the step, and CleanRL's `linear_schedule(…, t)`, the same line. The
//! transition is stored with done = `terminated` and the episode's true last observation, so
//! a truncated episode still bootstraps (SB3's `handle_timeout_termination`, CleanRL's
//! `final_observation`); the replay is sampled uniformly with replacement (SB3's
//! `ReplayBuffer.sample`, which CleanRL uses). When training and target copies happen is the
//! [`Timing`]:
//!
//! - [`Timing::Rollouts`] (SB3's `OffPolicyAlgorithm.learn`): steps come in rollouts of
//!   `train_freq`; a step before `learning_starts` acts uniformly at random; after a rollout,
//!   if more than `learning_starts` steps are done, `gradient_steps` updates; the target is
//!   copied after every `target_every`-th step counted from the first (`DQN._on_step`). The
//!   last rollout is finished even past the budget, as SB3's is.
//! - [`Timing::PerStep`] (CleanRL): after step t, if t > `learning_starts`, `gradient_steps`
//!   updates when t is a multiple of `train_freq` and a target copy when t is a multiple of
//!   `target_every`.
//!
//! Every run ends with the chapter's greedy evaluation ([`super::dqn_loop::greedy_eval`]).

use super::dqn::{Batch, Head, Learner, LearnerConfig, Replay, TargetRule, TdLoss};
use super::dqn_loop::{ACTIONS, OBS_DIM, Run, greedy_eval, invalid};
use crate::Result;
use crate::env::{CartPole, Env};
use crate::nn::AdamConfig;
use crate::rng::{self, Rng};
use rand::RngExt;
use serde::{Deserialize, Serialize};

/// When a step-based run trains and copies its target network (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Timing {
    /// stable-baselines3: rollouts of `train_freq` steps, then `gradient_steps` updates;
    /// uniform random actions before `learning_starts`.
    Rollouts,
    /// CleanRL: after each step past `learning_starts`, updates every `train_freq`-th step.
    PerStep,
}

/// The settings of a step-based DQN run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StepSettings {
    /// Environment steps of training (the budget T).
    pub steps: usize,
    /// When updates and target copies happen.
    pub timing: Timing,
    /// Adam learning rate (PyTorch's other Adam defaults, eps 1e-8).
    pub lr: f64,
    /// Discount γ.
    pub gamma: f64,
    /// Transitions per minibatch.
    pub batch: usize,
    /// Replay capacity (transitions; the oldest is dropped when full).
    pub buffer: usize,
    /// Steps before the first update.
    pub learning_starts: usize,
    /// Steps between trainings.
    pub train_freq: usize,
    /// Gradient steps per training.
    pub gradient_steps: usize,
    /// Steps between hard target copies.
    pub target_every: usize,
    /// ε at step 0.
    pub eps_start: f64,
    /// ε after the decay.
    pub eps_end: f64,
    /// Share of the budget over which ε falls linearly from `eps_start` to `eps_end`.
    pub eps_fraction: f64,
    /// Hidden widths (ReLU), PyTorch's default Linear init.
    pub hidden: Vec<usize>,
    /// The loss the predictions are fitted with.
    pub loss: TdLoss,
    /// The global gradient norm clipped to before each Adam step, if any.
    pub max_grad_norm: Option<f64>,
}

impl StepSettings {
    /// Fails on settings the loop cannot run with.
    pub fn validate(&self) -> Result<()> {
        let positive = [
            ("steps", self.steps),
            ("batch", self.batch),
            ("buffer", self.buffer),
            ("train_freq", self.train_freq),
            ("gradient_steps", self.gradient_steps),
            ("target_every", self.target_every),
        ];
        for (field, x) in positive {
            if x == 0 {
                return invalid(field, "must be at least 1");
            }
        }
        if self.hidden.contains(&0) {
            return invalid("hidden", "every hidden width must be at least 1");
        }
        if !(0.0..=1.0).contains(&self.eps_start) || !(0.0..=1.0).contains(&self.eps_end) {
            return invalid("epsilon", "ε must be in [0, 1]");
        }
        if !(self.eps_fraction > 0.0 && self.eps_fraction <= 1.0) {
            return invalid("eps_fraction", "must be in (0, 1]");
        }
        Ok(())
    }

    /// ε at step `t` (from 0) of the budget.
    pub fn epsilon(&self, t: usize) -> f64 {
        let done = t as f64 / self.steps as f64;
        if done > self.eps_fraction {
            self.eps_end
        } else {
            self.eps_start + done * (self.eps_end - self.eps_start) / self.eps_fraction
        }
    }
}

/// A step-based run: its episodes and evaluation, and how often it trained and copied.
#[derive(Debug, Clone, PartialEq)]
pub struct Trained {
    /// Every finished training episode and the greedy evaluation (the episode the budget cut
    /// is not counted, as neither anchor logs it).
    pub run: Run,
    /// Environment steps taken (the budget, or more when the last rollout passes it).
    pub steps: usize,
    /// Gradient steps.
    pub updates: u64,
    /// Hard target copies.
    pub syncs: u64,
}

/// The acting, stepping and storing of one run.
struct Actor {
    env: CartPole,
    env_rng: Rng,
    explore: Rng,
    obs: [f32; OBS_DIM],
    total: f64,
    length: u32,
}

impl Actor {
    /// Takes step `t`: ε-greedy (uniform when `random`), stored into `replay`; a finished
    /// episode goes into `run` and the environment is reset.
    fn step(
        &mut self,
        s: &StepSettings,
        t: usize,
        random: bool,
        learner: &mut Learner,
        replay: &mut Replay,
        run: &mut Run,
    ) -> Result<()> {
        // The ε draw is made only when it can matter, as neither anchor draws it during the
        // uniform warm-up.
        let action = if random || self.explore.random::<f64>() < s.epsilon(t) {
            self.explore.random_range(0..ACTIONS)
        } else {
            learner.greedy(&self.obs)
        };
        let step = self.env.step(action)?;
        self.total += step.reward;
        self.length += 1;
        let r = step.reward as f32;
        replay.push(&self.obs, action, r, &step.obs, step.terminated);
        if step.terminated || step.truncated {
            run.returns.push(self.total);
            run.lengths.push(self.length);
            (self.total, self.length) = (0.0, 0);
            self.obs = self.env.reset(&mut self.env_rng)?;
        } else {
            self.obs = step.obs;
        }
        Ok(())
    }
}

/// Trains one step-based run of `s` from seed `seed` on CartPole-v1 and evaluates its final
/// network greedily for `eval_episodes` episodes. The streams are the chapter loop's: `env`,
/// `explore`, `replay`, `init` and `eval-env` of the seed.
pub fn train(s: &StepSettings, seed: u64, eval_episodes: usize) -> Result<Trained> {
    s.validate()?;
    let mut replay_rng = rng::stream(seed, "replay");
    let mut eval_rng = rng::stream(seed, "eval-env");
    let mut learner = Learner::new(
        &LearnerConfig {
            obs_dim: OBS_DIM,
            hidden: s.hidden.clone(),
            actions: ACTIONS,
            head: Head::Plain,
            target: TargetRule::Max,
            gamma: s.gamma,
            adam: AdamConfig::adam(s.lr),
        },
        &mut rng::stream(seed, "init"),
    )?
    .with_objective(s.loss, s.max_grad_norm)?;
    let mut env = CartPole::new();
    let mut env_rng = rng::stream(seed, "env");
    let obs = env.reset(&mut env_rng)?;
    let mut actor = Actor {
        env,
        env_rng,
        explore: rng::stream(seed, "explore"),
        obs,
        total: 0.0,
        length: 0,
    };
    let mut replay = Replay::new(s.buffer, OBS_DIM)?;
    let mut batch = Batch::default();
    let mut run = Run::default();
    let (mut t, mut syncs) = (0usize, 0u64);
    let mut update = |learner: &mut Learner, replay: &Replay| -> Result<()> {
        for _ in 0..s.gradient_steps {
            replay.sample_with_replacement(s.batch, &mut replay_rng, &mut batch)?;
            learner.train_step(&batch)?;
        }
        Ok(())
    };
    match s.timing {
        Timing::Rollouts => {
            while t < s.steps {
                for _ in 0..s.train_freq {
                    let random = t < s.learning_starts;
                    actor.step(s, t, random, &mut learner, &mut replay, &mut run)?;
                    t += 1;
                    if t % s.target_every == 0 {
                        learner.sync_target();
                        syncs += 1;
                    }
                }
                if t > s.learning_starts {
                    update(&mut learner, &replay)?;
                }
            }
        }
        Timing::PerStep => {
            for step in 0..s.steps {
                actor.step(s, step, false, &mut learner, &mut replay, &mut run)?;
                if step > s.learning_starts {
                    if step % s.train_freq == 0 {
                        update(&mut learner, &replay)?;
                    }
                    if step % s.target_every == 0 {
                        learner.sync_target();
                        syncs += 1;
                    }
                }
            }
            t = s.steps;
        }
    }
    run.eval = greedy_eval(&mut learner, eval_episodes, &mut eval_rng)?;
    Ok(Trained {
        run,
        steps: t,
        updates: learner.updates(),
        syncs,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A few-hundred-step version of each anchor's shape.
    fn tiny(timing: Timing) -> StepSettings {
        StepSettings {
            steps: 300,
            timing,
            lr: 1e-3,
            gamma: 0.99,
            batch: 8,
            buffer: 1_000,
            learning_starts: 100,
            train_freq: 64,
            gradient_steps: 3,
            target_every: 10,
            eps_start: 1.0,
            eps_end: 0.05,
            eps_fraction: 0.5,
            hidden: vec![8],
            loss: TdLoss::Huber,
            max_grad_norm: Some(10.0),
        }
    }

    #[test]
    fn epsilon_falls_linearly_then_stays_at_its_end() {
        let s = StepSettings {
            steps: 1_000,
            eps_start: 1.0,
            eps_end: 0.04,
            eps_fraction: 0.16,
            ..tiny(Timing::Rollouts)
        };
        assert_eq!(s.epsilon(0), 1.0);
        // Halfway through the decay (step 80 of 160): halfway between start and end.
        assert!((s.epsilon(80) - 0.52).abs() < 1e-12, "{}", s.epsilon(80));
        assert!((s.epsilon(160) - 0.04).abs() < 1e-12, "{}", s.epsilon(160));
        assert_eq!(s.epsilon(161), 0.04);
        assert_eq!(s.epsilon(999), 0.04);
        assert!(s.epsilon(159) > 0.04);
    }

    #[test]
    fn rollouts_train_after_each_rollout_past_the_start_and_copy_every_k_steps() {
        let s = tiny(Timing::Rollouts);
        let r = train(&s, 1, 1).unwrap();
        // Rollouts end at 64, 128, …, 320: the last passes the budget of 300. Those ending
        // past step 100 (128, 192, 256, 320) train 3 steps each.
        assert_eq!(r.steps, 320);
        assert_eq!(r.updates, 4 * 3);
        assert_eq!(r.syncs, 32, "after steps 10, 20, …, 320");
        let steps: u32 = r.run.lengths.iter().sum();
        assert!(steps as usize <= r.steps);
    }

    #[test]
    fn per_step_trains_on_multiples_of_the_frequency_past_the_start() {
        let s = tiny(Timing::PerStep);
        let r = train(&s, 1, 1).unwrap();
        // Steps 101..299: multiples of 64 are 128, 192, 256; of 10 are 110, …, 290.
        assert_eq!(r.steps, 300);
        assert_eq!(r.updates, 3 * 3);
        assert_eq!(r.syncs, 19);
    }

    #[test]
    fn huber_and_mse_give_their_gradients_on_known_numbers() {
        let (pred, target) = ([0.0f32, 3.0, -2.0], [0.5f32, 0.0, 0.0]);
        let mut g = [0.0f32; 3];
        // MSE: (2/n)(p − t).
        let l = TdLoss::Mse.apply(&pred, &target, &mut g);
        assert_eq!(g, [-1.0 / 3.0, 2.0, -4.0 / 3.0]);
        assert!((l - (0.25 + 9.0 + 4.0) / 3.0).abs() < 1e-12);
        // Huber δ = 1: (p − t)/n inside, ±1/n outside.
        let l = TdLoss::Huber.apply(&pred, &target, &mut g);
        assert_eq!(g, [-0.5 / 3.0, 1.0 / 3.0, -1.0 / 3.0]);
        assert!((l - (0.125 + 2.5 + 1.5) / 3.0).abs() < 1e-12);
    }

    #[test]
    fn clipping_scales_the_gradient_to_the_global_norm() {
        let config = LearnerConfig {
            obs_dim: 4,
            hidden: vec![16],
            actions: 2,
            head: Head::Plain,
            target: TargetRule::Max,
            gamma: 0.99,
            adam: AdamConfig::adam(1e-3),
        };
        let learner = |clip| {
            Learner::new(&config, &mut rng::stream(3, "init"))
                .unwrap()
                .with_objective(TdLoss::Mse, clip)
                .unwrap()
        };
        let batch = Batch::synthetic(&mut rng::stream(3, "batch"), 32);
        let norm = |g: &[f32]| g.iter().map(|&x| f64::from(x).powi(2)).sum::<f64>().sqrt();
        let mut free = learner(None);
        free.gradient(&batch).unwrap();
        let full = norm(free.grads());
        assert!(full > 0.0);
        let mut clipped = learner(Some(full / 4.0));
        clipped.gradient(&batch).unwrap();
        assert!((norm(clipped.grads()) - full / 4.0).abs() < 1e-4 * full);
        for (c, f) in clipped.grads().iter().zip(free.grads()) {
            assert!((c * 4.0 - f).abs() <= 1e-5 * f.abs().max(1e-3), "{c} {f}");
        }
        // A bound above the norm leaves the gradient as it is.
        let mut loose = learner(Some(full * 2.0));
        loose.gradient(&batch).unwrap();
        assert_eq!(loose.grads(), free.grads());
        assert!(
            learner(None)
                .with_objective(TdLoss::Mse, Some(0.0))
                .is_err()
        );
    }

    #[test]
    fn invalid_settings_are_refused() {
        for bad in [
            StepSettings {
                steps: 0,
                ..tiny(Timing::PerStep)
            },
            StepSettings {
                eps_fraction: 0.0,
                ..tiny(Timing::PerStep)
            },
            StepSettings {
                train_freq: 0,
                ..tiny(Timing::Rollouts)
            },
        ] {
            assert!(train(&bad, 0, 1).is_err());
        }
    }
}
