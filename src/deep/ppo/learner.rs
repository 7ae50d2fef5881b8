//! The PPO learner: its state, its construction (stable-baselines3's `PPO(...)` followed by
//! `_setup_learn`) and the `learn` loop of `OnPolicyAlgorithm`.

use super::buffer::Buffer;
use super::config::PpoConfig;
use super::monitor::Monitor;
use super::policy::ActorCritic;
use super::rollout::RolloutLog;
use super::update::Scratch;
use crate::env::{Env, Space};
use crate::nn::{Adam, AdamConfig};
use crate::rng::{self, Rng};
use crate::{Error, Result};

/// A PPO learner with its vectorised environments (see the module docs).
#[derive(Debug)]
pub struct Ppo<E> {
    pub(super) cfg: PpoConfig,
    /// The policy and value networks.
    pub net: ActorCritic,
    pub(super) envs: Vec<E>,
    pub(super) env_rngs: Vec<Rng>,
    pub(super) action_rng: Rng,
    pub(super) batch_rng: Rng,
    pub(super) opt_pi: Adam,
    pub(super) opt_vf: Adam,
    pub(super) opt_ls: Adam,
    pub(super) obs_dim: usize,
    pub(super) act_dim: usize,
    pub(super) low: Vec<f32>,
    pub(super) high: Vec<f32>,
    pub(super) last_obs: Vec<f32>,
    pub(super) monitor: Monitor,
    pub(super) timesteps: u64,
    pub(super) iterations: usize,
    pub(super) updates: u64,
    pub(super) buf: Buffer,
    pub(super) scratch: Scratch,
}

impl<E> Ppo<E>
where
    E: Env<Action = f32>,
    E::Obs: AsRef<[f32]>,
{
    /// A learner over `envs` (exactly `cfg.n_envs` of them, one-dimensional Box actions) with
    /// all randomness derived from `seed`; resets every env, as SB3's `_setup_learn` does.
    pub fn new(cfg: PpoConfig, mut envs: Vec<E>, seed: u64) -> Result<Self> {
        cfg.validate()?;
        if envs.len() != cfg.n_envs {
            return Err(Error::InvalidConfig {
                field: "envs",
                reason: format!("n_envs is {}, got {} envs", cfg.n_envs, envs.len()),
            });
        }
        let (low, high) = match envs[0].action_space() {
            Space::Box { low, high } if low.len() == 1 => (low, high),
            other => {
                return Err(Error::InvalidConfig {
                    field: "action space",
                    reason: format!("PPO here needs a one-dimensional Box, got {other:?}"),
                });
            }
        };
        let mut env_rngs: Vec<Rng> = (0..cfg.n_envs)
            .map(|i| rng::stream(seed, &format!("env{i}")))
            .collect();
        let mut last_obs = Vec::new();
        for (env, r) in envs.iter_mut().zip(env_rngs.iter_mut()) {
            last_obs.extend_from_slice(env.reset(r)?.as_ref());
        }
        let obs_dim = last_obs.len() / cfg.n_envs;
        let act_dim = 1;
        let net = ActorCritic::sb3(
            obs_dim,
            act_dim,
            &cfg.hidden,
            cfg.log_std_init,
            &mut rng::stream(seed, "init"),
        )?;
        let adam = AdamConfig::adam(cfg.learning_rate).with_eps(cfg.adam_eps);
        Ok(Ppo {
            opt_pi: Adam::new(net.pi.n_params(), adam)?,
            opt_vf: Adam::new(net.vf.n_params(), adam)?,
            opt_ls: Adam::new(act_dim, adam)?,
            action_rng: rng::stream(seed, "action"),
            batch_rng: rng::stream(seed, "minibatch"),
            monitor: Monitor::new(cfg.n_envs),
            cfg,
            net,
            envs,
            env_rngs,
            obs_dim,
            act_dim,
            low,
            high,
            last_obs,
            timesteps: 0,
            iterations: 0,
            updates: 0,
            buf: Buffer::default(),
            scratch: Scratch::default(),
        })
    }

    /// The settings.
    pub fn config(&self) -> &PpoConfig {
        &self.cfg
    }

    /// Env steps taken so far (summed over envs).
    pub fn timesteps(&self) -> u64 {
        self.timesteps
    }

    /// Returns of the last ≤ 100 finished episodes, oldest first.
    pub fn recent_returns(&self) -> impl Iterator<Item = f64> + '_ {
        self.monitor.recent()
    }

    /// SB3's `learn(total_timesteps)`: rollouts and updates until at least `total_timesteps`
    /// env steps; `on_rollout` sees each rollout's log before its update, as SB3's logger.
    pub fn learn(
        &mut self,
        total_timesteps: u64,
        mut on_rollout: impl FnMut(&RolloutLog),
    ) -> Result<Vec<RolloutLog>> {
        if total_timesteps == 0 {
            return Err(Error::InvalidConfig {
                field: "total_timesteps",
                reason: "must be > 0".to_string(),
            });
        }
        let mut logs = Vec::new();
        while self.timesteps < total_timesteps {
            let log = self.collect_rollout()?;
            on_rollout(&log);
            logs.push(log);
            self.train()?;
        }
        Ok(logs)
    }
}
