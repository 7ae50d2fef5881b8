//! Collecting one rollout from the vectorised environments (stable-baselines3's
//! `collect_rollouts` over a `DummyVecEnv`).

use super::learner::Ppo;
use crate::Result;
use crate::env::Env;
use crate::nn::Tape;
use crate::nn::heads::DiagGaussian;

/// What is logged after each rollout (before its update), like SB3's `rollout/` and `time/`
/// keys.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RolloutLog {
    /// Rollouts collected so far (SB3's `iterations`), from 1.
    pub iteration: usize,
    /// Env steps so far, summed over envs (SB3's `total_timesteps`).
    pub timesteps: u64,
    /// Mean undiscounted return of the last ≤ 100 finished episodes; `None` before the first.
    pub ep_rew_mean: Option<f64>,
    /// Episodes finished so far.
    pub episodes: u64,
}

impl<E> Ppo<E>
where
    E: Env<Action = f32>,
    E::Obs: AsRef<[f32]>,
{
    /// Collects one rollout of `n_steps` per env into the buffer and computes its advantages
    /// and returns (SB3's `collect_rollouts`).
    pub fn collect_rollout(&mut self) -> Result<RolloutLog> {
        let (n, m, od) = (self.cfg.n_steps, self.cfg.n_envs, self.obs_dim);
        let gamma = self.cfg.gamma as f32;
        let b = &mut self.buf;
        b.clear();
        let mut pi_tape = Tape::new();
        let mut vf_tape = Tape::new();
        let mut one_tape = Tape::new();
        let head = DiagGaussian;
        let mut action = [0.0f64];
        for _ in 0..n {
            let means = self.net.pi.forward(&self.last_obs, m, &mut pi_tape);
            let values = self.net.vf.forward(&self.last_obs, m, &mut vf_tape);
            b.obs.extend_from_slice(&self.last_obs);
            b.values.extend_from_slice(values);
            for e in 0..m {
                let mean = &means[e..e + 1];
                head.sample(mean, &self.net.log_std, &mut self.action_rng, &mut action);
                // SB3 samples in f32: the stored action and its log-probability are the f32
                // value's, so old and new log-probabilities refer to the same action.
                let a = action[0] as f32;
                b.actions.push(a);
                b.log_probs
                    .push(head.log_prob(mean, &self.net.log_std, &[f64::from(a)]));
            }
            for e in 0..m {
                let a = b.actions[b.actions.len() - m + e];
                let clipped = a.clamp(self.low[0], self.high[0]);
                let step = self.envs[e].step(clipped)?;
                let mut reward = step.reward as f32;
                self.monitor.reward(e, step.reward);
                let done = step.done();
                if done {
                    if step.truncated && !step.terminated {
                        // SB3 bootstraps a timeout through the reward: r + γ·V(final obs).
                        let v = self.net.value(step.obs.as_ref(), &mut one_tape);
                        reward += gamma * v;
                    }
                    self.monitor.episode_end(e);
                    let obs = self.envs[e].reset(&mut self.env_rngs[e])?;
                    self.last_obs[e * od..(e + 1) * od].copy_from_slice(obs.as_ref());
                } else {
                    self.last_obs[e * od..(e + 1) * od].copy_from_slice(step.obs.as_ref());
                }
                b.rewards.push(reward);
                b.dones.push(done);
            }
            self.timesteps += m as u64;
        }
        let last_values = self
            .net
            .vf
            .forward(&self.last_obs, m, &mut vf_tape)
            .to_vec();
        b.compute_returns_and_advantage(n, m, &last_values, self.cfg.gamma, self.cfg.gae_lambda)?;
        self.iterations += 1;
        Ok(RolloutLog {
            iteration: self.iterations,
            timesteps: self.timesteps,
            ep_rew_mean: self.monitor.ep_rew_mean(),
            episodes: self.monitor.episodes(),
        })
    }
}
