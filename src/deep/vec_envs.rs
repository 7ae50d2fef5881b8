//! stable-baselines3's `DummyVecEnv` behind `VecNormalize`, stepped the way its
//! `collect_rollouts` steps them: the environments and their normaliser that the vectorised
//! A2C learners ([`super::a2c_vec`], [`super::a2c_sde`]) share.
//!
//! Envs are stepped in env order; a finished env (terminated or truncated) is reset at once and
//! its reset observation is what the policy sees next, while the final observation is kept for
//! the bootstrap: on a time-limit truncation that is not a termination (`TimeLimit.truncated`)
//! the normalised reward becomes `r + γ·V(terminal obs)`, the terminal observation normalised
//! with the statistics after the step, and the step counts as done.

use super::gae::gae;
use super::vec_normalize::{VecNormalize, VecNormalizeConfig};
use crate::env::Env;
use crate::rng::{self, Rng};
use crate::{Error, Result};

/// One finished training episode, in the order episodes finish (env order within a step).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct FinishedEpisode {
    /// Env steps taken by all envs together once the step that ended it is done.
    pub step: u64,
    /// Its length in steps.
    pub length: u32,
    /// Whether it terminated (reached the goal) rather than ran out of time.
    pub terminated: bool,
}

/// The environments, their random streams (`env<i>` of the run seed) and the normaliser.
#[derive(Debug)]
pub struct VecEnvs<E> {
    envs: Vec<E>,
    env_rngs: Vec<Rng>,
    /// The normaliser (its statistics as training left them).
    pub norm: VecNormalize,
    /// Observation width.
    pub obs_dim: usize,
    /// The normalised observations the policy acts on next, one row per env.
    pub last_obs: Vec<f32>,
    /// Env steps taken so far, summed over envs.
    pub timesteps: u64,
    lengths: Vec<u32>,
    returns: Vec<f64>,
    /// Every finished training episode, in the order they finished.
    pub finished: Vec<FinishedEpisode>,
    /// Every finished training episode's raw return, in the same order.
    pub finished_returns: Vec<f64>,
    // Per-step scratch, kept to avoid allocating every step.
    raw_next: Vec<f32>,
    terminal: Vec<f32>,
    rewards: Vec<f64>,
    dones: Vec<bool>,
    timeouts: Vec<bool>,
    next_obs: Vec<f32>,
    scaled: Vec<f32>,
    row: Vec<f32>,
}

impl<E> VecEnvs<E>
where
    E: Env,
    E::Obs: AsRef<[f32]>,
{
    /// Resets every env from its stream of `seed` and the normaliser, as SB3's `_setup_learn`
    /// does (the reset observations enter the observation statistics).
    pub fn new(mut envs: Vec<E>, seed: u64, norm: VecNormalizeConfig) -> Result<Self> {
        let m = envs.len();
        if m == 0 {
            return Err(Error::InvalidConfig {
                field: "envs",
                reason: "need at least one env".into(),
            });
        }
        let mut env_rngs: Vec<Rng> = (0..m)
            .map(|i| rng::stream(seed, &format!("env{i}")))
            .collect();
        let mut raw = Vec::new();
        for (env, r) in envs.iter_mut().zip(env_rngs.iter_mut()) {
            raw.extend_from_slice(env.reset(r)?.as_ref());
        }
        let d = raw.len() / m;
        let mut norm = VecNormalize::new(m, d, norm)?;
        let mut last_obs = vec![0.0; raw.len()];
        norm.reset(&raw, &mut last_obs);
        Ok(VecEnvs {
            envs,
            env_rngs,
            norm,
            obs_dim: d,
            last_obs,
            timesteps: 0,
            lengths: vec![0; m],
            returns: vec![0.0; m],
            finished: Vec::new(),
            finished_returns: Vec::new(),
            raw_next: vec![0.0; m * d],
            terminal: vec![0.0; m * d],
            rewards: vec![0.0; m],
            dones: vec![false; m],
            timeouts: vec![false; m],
            next_obs: vec![0.0; m * d],
            scaled: vec![0.0; m],
            row: vec![0.0; d],
        })
    }

    /// The first env (for its spaces).
    pub fn first(&self) -> &E {
        &self.envs[0]
    }

    /// Steps every env with its action, normalises, bootstraps timeouts with
    /// `gamma · value(normalised terminal obs)`, and appends the scaled rewards and done flags
    /// (one per env) to `rewards` and `dones`.
    pub fn step(
        &mut self,
        actions: impl Fn(usize) -> E::Action,
        gamma: f32,
        mut value: impl FnMut(&[f32]) -> f32,
        rewards: &mut Vec<f32>,
        dones: &mut Vec<bool>,
    ) -> Result<()> {
        let (m, d) = (self.envs.len(), self.obs_dim);
        for e in 0..m {
            let step = self.envs[e].step(actions(e))?;
            self.rewards[e] = step.reward;
            self.returns[e] += step.reward;
            self.dones[e] = step.done();
            // SB3 reads `TimeLimit.truncated`, which Gymnasium sets to truncated and not
            // terminated: a step that reaches the goal on the last allowed step is terminal.
            self.timeouts[e] = step.truncated && !step.terminated;
            self.lengths[e] += 1;
            let next = if self.dones[e] {
                self.finished.push(FinishedEpisode {
                    step: self.timesteps + m as u64,
                    length: std::mem::take(&mut self.lengths[e]),
                    terminated: step.terminated,
                });
                self.finished_returns
                    .push(std::mem::take(&mut self.returns[e]));
                self.terminal[e * d..(e + 1) * d].copy_from_slice(step.obs.as_ref());
                self.envs[e].reset(&mut self.env_rngs[e])?
            } else {
                step.obs
            };
            self.raw_next[e * d..(e + 1) * d].copy_from_slice(next.as_ref());
        }
        self.norm.step(
            &self.raw_next,
            &self.rewards,
            &self.dones,
            &mut self.next_obs,
            &mut self.scaled,
        );
        for e in (0..m).filter(|&e| self.timeouts[e]) {
            self.norm
                .normalize_obs(&self.terminal[e * d..(e + 1) * d], &mut self.row);
            self.scaled[e] += gamma * value(&self.row);
        }
        rewards.extend_from_slice(&self.scaled);
        dones.extend_from_slice(&self.dones);
        self.last_obs.copy_from_slice(&self.next_obs);
        self.timesteps += m as u64;
        Ok(())
    }
}

/// GAE per env over its column of a step-major rollout (`[step][env]`, `m` envs),
/// bootstrapped from `last_values`; a timeout is a done here (its bootstrap is already in the
/// reward). Writes the advantages and the returns (advantage + value), step-major.
#[allow(clippy::too_many_arguments)]
pub fn advantages_by_env(
    rewards: &[f32],
    values: &[f32],
    dones: &[bool],
    last_values: &[f32],
    gamma: f64,
    gae_lambda: f64,
    advantages: &mut Vec<f64>,
    returns: &mut Vec<f64>,
) -> Result<()> {
    let m = last_values.len();
    let n = rewards.len() / m.max(1);
    advantages.resize(n * m, 0.0);
    returns.resize(n * m, 0.0);
    let (mut r, mut v, mut dn, mut a) = (vec![0.0; n], vec![0.0; n], vec![false; n], vec![0.0; n]);
    for e in 0..m {
        for t in 0..n {
            r[t] = f64::from(rewards[t * m + e]);
            v[t] = f64::from(values[t * m + e]);
            dn[t] = dones[t * m + e];
        }
        gae(
            &r,
            &v,
            &dn,
            f64::from(last_values[e]),
            gamma,
            gae_lambda,
            &mut a,
        )?;
        for t in 0..n {
            advantages[t * m + e] = a[t];
            returns[t * m + e] = a[t] + v[t];
        }
    }
    Ok(())
}
