//! One rollout's storage and its advantages and returns (stable-baselines3's `RolloutBuffer`
//! and its `compute_returns_and_advantage`).

use crate::Result;
use crate::deep::gae;

/// One rollout's storage, step-major (`[step][env]`), as SB3's `RolloutBuffer` before it
/// flattens.
#[derive(Debug, Clone, Default)]
pub(super) struct Buffer {
    pub(super) obs: Vec<f32>,
    pub(super) actions: Vec<f32>,
    pub(super) rewards: Vec<f32>,
    pub(super) dones: Vec<bool>,
    pub(super) values: Vec<f32>,
    pub(super) log_probs: Vec<f64>,
    pub(super) advantages: Vec<f64>,
    pub(super) returns: Vec<f64>,
}

impl Buffer {
    /// Empties what a rollout collects; advantages and returns are overwritten whole by
    /// [`Buffer::compute_returns_and_advantage`].
    pub(super) fn clear(&mut self) {
        self.obs.clear();
        self.actions.clear();
        self.rewards.clear();
        self.dones.clear();
        self.values.clear();
        self.log_probs.clear();
    }

    /// GAE per env over its column of the collected `n_steps × n_envs` rollout, bootstrapped
    /// from `last_values` (V of each env's observation after the rollout); returns =
    /// advantages + values.
    pub(super) fn compute_returns_and_advantage(
        &mut self,
        n_steps: usize,
        n_envs: usize,
        last_values: &[f32],
        gamma: f64,
        gae_lambda: f64,
    ) -> Result<()> {
        let (n, m) = (n_steps, n_envs);
        // A timeout is a done here: its bootstrap is already in the reward, and the next stored
        // value belongs to a new episode.
        self.advantages.resize(n * m, 0.0);
        self.returns.resize(n * m, 0.0);
        let (mut r, mut v, mut d, mut a) =
            (vec![0.0; n], vec![0.0; n], vec![false; n], vec![0.0; n]);
        for e in 0..m {
            for t in 0..n {
                r[t] = f64::from(self.rewards[t * m + e]);
                v[t] = f64::from(self.values[t * m + e]);
                d[t] = self.dones[t * m + e];
            }
            gae::gae(
                &r,
                &v,
                &d,
                f64::from(last_values[e]),
                gamma,
                gae_lambda,
                &mut a,
            )?;
            for t in 0..n {
                self.advantages[t * m + e] = a[t];
                self.returns[t * m + e] = a[t] + v[t];
            }
        }
        Ok(())
    }
}
