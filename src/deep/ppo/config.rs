//! PPO's settings, with stable-baselines3's names and defaults.

use crate::{Error, Result};

/// Number of finished episodes ep_rew_mean averages over (SB3's `stats_window_size`).
pub const EP_INFO_WINDOW: usize = 100;

/// PPO's settings (SB3's names and defaults where SB3 has them).
///
/// Serialized (with SB3's names) inside the `config` of the sections that train PPO.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct PpoConfig {
    /// Environments stepped in lockstep (≥ 1).
    pub n_envs: usize,
    /// Steps per env per rollout (≥ 1); a rollout holds `n_steps · n_envs` samples.
    pub n_steps: usize,
    /// Minibatch size (1 ..= `n_steps · n_envs`).
    pub batch_size: usize,
    /// Passes over each rollout (≥ 1).
    pub n_epochs: usize,
    /// Adam learning rate (> 0, constant).
    pub learning_rate: f64,
    /// Discount γ in [0, 1].
    pub gamma: f64,
    /// GAE λ in [0, 1].
    pub gae_lambda: f64,
    /// Clip range ε of the probability ratio (> 0).
    pub clip_range: f64,
    /// Weight of the entropy term (≥ 0; SB3's default 0).
    pub ent_coef: f64,
    /// Weight of the value loss (≥ 0; SB3's default 0.5).
    pub vf_coef: f64,
    /// Global gradient-norm clip (> 0; SB3's default 0.5).
    pub max_grad_norm: f64,
    /// Adam's eps (≥ 0; SB3's PPO sets 1e-5).
    pub adam_eps: f64,
    /// Initial log standard deviation of every action dimension (finite; SB3's default 0).
    pub log_std_init: f64,
    /// Hidden widths of both the policy and the value MLP (each > 0).
    pub hidden: Vec<usize>,
    /// Per-minibatch advantage normalisation (SB3's default true).
    pub normalize_advantage: bool,
}

impl PpoConfig {
    /// Multiply-adds per sample through both networks, on `obs_dim` inputs and `act_dim`
    /// action means: the forward product of every layer, then the input-gradient and
    /// weight-gradient products of the backward pass (three products per layer).
    pub fn multiply_adds_per_sample(&self, obs_dim: usize, act_dim: usize) -> usize {
        let forward = |out: usize| {
            let mut w = vec![obs_dim];
            w.extend(&self.hidden);
            w.push(out);
            w.windows(2).map(|p| p[0] * p[1]).sum::<usize>()
        };
        3 * (forward(act_dim) + forward(1))
    }
    /// SB3 2.9.2's `PPO("MlpPolicy", env)` defaults with 4 envs: n_steps 2048, batch 64,
    /// 10 epochs, lr 3e-4, γ 0.99, λ 0.95, clip 0.2, ent 0, vf 0.5, max grad norm 0.5.
    pub fn sb3_default() -> Self {
        PpoConfig {
            n_envs: 4,
            n_steps: 2048,
            batch_size: 64,
            n_epochs: 10,
            learning_rate: 3e-4,
            gamma: 0.99,
            gae_lambda: 0.95,
            clip_range: 0.2,
            ent_coef: 0.0,
            vf_coef: 0.5,
            max_grad_norm: 0.5,
            adam_eps: 1e-5,
            log_std_init: 0.0,
            hidden: vec![64, 64],
            normalize_advantage: true,
        }
    }

    /// Samples per rollout, `n_steps · n_envs`.
    pub fn rollout_size(&self) -> usize {
        self.n_steps * self.n_envs
    }

    /// Checks every setting; an error names the first bad one.
    pub fn validate(&self) -> Result<()> {
        let bad = |field: &'static str, reason: String| Err(Error::InvalidConfig { field, reason });
        if self.n_envs == 0 || self.n_steps == 0 || self.n_epochs == 0 {
            return bad(
                "n_envs/n_steps/n_epochs",
                format!(
                    "all must be >= 1, got {}/{}/{}",
                    self.n_envs, self.n_steps, self.n_epochs
                ),
            );
        }
        if self.batch_size == 0 || self.batch_size > self.rollout_size() {
            return bad(
                "batch_size",
                format!(
                    "must be in 1..={} (n_steps·n_envs), got {}",
                    self.rollout_size(),
                    self.batch_size
                ),
            );
        }
        if !(self.learning_rate.is_finite() && self.learning_rate > 0.0) {
            return bad(
                "learning_rate",
                format!("must be > 0, got {}", self.learning_rate),
            );
        }
        for (field, v) in [("gamma", self.gamma), ("gae_lambda", self.gae_lambda)] {
            if !(0.0..=1.0).contains(&v) {
                return bad(field, format!("must lie in [0, 1], got {v}"));
            }
        }
        if !(self.clip_range.is_finite() && self.clip_range > 0.0) {
            return bad(
                "clip_range",
                format!("must be > 0, got {}", self.clip_range),
            );
        }
        for (field, v) in [("ent_coef", self.ent_coef), ("vf_coef", self.vf_coef)] {
            if !(v.is_finite() && v >= 0.0) {
                return bad(field, format!("must be finite and >= 0, got {v}"));
            }
        }
        if !(self.max_grad_norm.is_finite() && self.max_grad_norm > 0.0) {
            return bad(
                "max_grad_norm",
                format!("must be > 0, got {}", self.max_grad_norm),
            );
        }
        if !(self.adam_eps.is_finite() && self.adam_eps >= 0.0) {
            return bad("adam_eps", format!("must be >= 0, got {}", self.adam_eps));
        }
        if !self.log_std_init.is_finite() {
            return bad(
                "log_std_init",
                format!("must be finite, got {}", self.log_std_init),
            );
        }
        if self.hidden.is_empty() || self.hidden.contains(&0) {
            return bad(
                "hidden",
                format!("need at least one positive width, got {:?}", self.hidden),
            );
        }
        Ok(())
    }
}
