//! Proximal Policy Optimisation with the semantics of **stable-baselines3 2.9.2** `PPO("MlpPolicy")`
//! on a continuous (Box) action space, checked line by line against SB3's `OnPolicyAlgorithm`,
//! `PPO.train`, `RolloutBuffer`, `ActorCriticPolicy`, `DiagGaussianDistribution`, `DummyVecEnv`
//! and `Monitor` (torch 2.15, gymnasium 1.2.3).
//!
//! # What is SB3's, point by point
//!
//! - **Policy**: separate policy and value MLPs `obs-64-64` with tanh, a linear action head (the
//!   Gaussian mean) and a linear value head; a state-independent log-std vector initialised to
//!   [`PpoConfig::log_std_init`] (0). Orthogonal weights with gain √2 on the hidden layers, 0.01
//!   on the action head, 1 on the value head; zero biases.
//! - **Vectorised envs** (`DummyVecEnv`): [`PpoConfig::n_envs`] environments stepped in lockstep
//!   in env order; an env that is done (terminated or truncated) is reset at once and its reset
//!   observation is what the policy sees next, while the final observation is kept for the
//!   bootstrap. Rewards are stored as f32, as `DummyVecEnv`'s reward buffer is.
//! - **Rollout**: `n_steps` steps per env. Actions are sampled from N(μ, σ) unclipped and stored
//!   unclipped (with their log-probability); only the copy passed to the env is clipped to the
//!   action bounds. On a time-limit truncation (not a termination) the reward becomes
//!   `r + γ·V(final observation)`, and the step counts as done for GAE.
//! - **GAE** (`compute_returns_and_advantage`): per env, backwards, with done cutting bootstrap
//!   and accumulation; the last step bootstraps from V(the observation after the rollout).
//!   Returns = advantages + values.
//! - **Training**: `n_epochs` passes; each pass draws a fresh permutation of all
//!   `n_steps·n_envs` samples and walks it in minibatches of `batch_size` (the last one shorter
//!   if it does not divide). Per minibatch: advantages normalised with the minibatch's mean and
//!   unbiased std (+1e-8) if it holds more than one sample; ratio `exp(log π − log π_old)`;
//!   loss = −mean(min(A·ρ, A·clip(ρ, 1±ε))) + ent_coef·(−mean H) + vf_coef·mean((R − V)²) (no
//!   value clipping); one global gradient-norm clip over all parameters (its sum of squares in
//!   eight interleaved f64 partial sums, [`SquareSum::Interleaved`]); one Adam step (eps
//!   [`PpoConfig::adam_eps`] = 1e-5, constant learning rate).
//! - **Loop** (`learn`): rollouts until at least `total_timesteps` env steps have been taken
//!   (so 300,000 becomes 37 rollouts of 8,192 = 303,104 steps), logging after each rollout and
//!   before its update.
//! - **ep_rew_mean** (`Monitor` + `ep_info_buffer`): the undiscounted return of each finished
//!   episode (f64 sum of the env's rewards, rounded to 6 decimals), mean of the last 100.
//! - **Deterministic actions** (`predict(deterministic=True)`): the mean μ, clipped to bounds.
//!
//! Gradients of `min` follow autograd exactly: where A·ρ and A·clip(ρ) tie (ρ inside the clip
//! range) each side gets half the gradient, and `clamp` passes gradient on its closed range.
//!
//! What is not SB3's: random streams (ChaCha8 per component: `init`, `env<i>`, `action`,
//! `minibatch`), the GAE arithmetic (f64 here, f32 in SB3) and our fixed-order f32 kernels
//! (fused multiply-adds in every matrix product, [`Accumulate::Fused`], and our own float32
//! tanh); so runs agree with SB3's in distribution, not bit for bit.

use crate::deep::gae;
use crate::env::{Env, Space};
use crate::nn::heads::DiagGaussian;
use crate::nn::kernels::Accumulate;
use crate::nn::{Activation, Adam, AdamConfig, Mlp, Optimizer, SquareSum, Tape, clip_grad_norm_by};
use crate::rng::{self, Rng};
use crate::{Error, Result};
use rand::seq::SliceRandom;
use std::collections::VecDeque;

/// Number of finished episodes ep_rew_mean averages over (SB3's `stats_window_size`).
pub const EP_INFO_WINDOW: usize = 100;

/// PPO's settings (SB3's names and defaults where SB3 has them).
///
/// Serialized (with SB3's names) inside the `config` of the sections that train PPO.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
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

/// SB3's `ActorCriticPolicy` for Box actions: policy MLP (mean), value MLP, log-std vector.
#[derive(Debug, Clone, PartialEq)]
pub struct ActorCritic {
    /// Policy network `obs → hidden… → act_dim` (tanh hidden, linear mean head).
    pub pi: Mlp<f32>,
    /// Value network `obs → hidden… → 1` (tanh hidden, linear head).
    pub vf: Mlp<f32>,
    /// State-independent log standard deviation per action dimension (nats).
    pub log_std: Vec<f32>,
}

impl ActorCritic {
    /// SB3's initialisation: orthogonal weights (√2 hidden, 0.01 action head, 1 value head),
    /// zero biases, log-std `log_std_init`; the policy net is drawn before the value net.
    pub fn sb3(
        obs_dim: usize,
        act_dim: usize,
        hidden: &[usize],
        log_std_init: f64,
        rng: &mut Rng,
    ) -> Result<Self> {
        let sizes = |out: usize| {
            let mut s = vec![obs_dim];
            s.extend_from_slice(hidden);
            s.push(out);
            s
        };
        let gains = |head: f64| {
            let mut g = vec![std::f64::consts::SQRT_2; hidden.len()];
            g.push(head);
            g
        };
        let pi = Mlp::orthogonal(
            &sizes(act_dim),
            Activation::Tanh,
            Activation::Identity,
            &gains(0.01),
            rng,
        )?;
        let vf = Mlp::orthogonal(
            &sizes(1),
            Activation::Tanh,
            Activation::Identity,
            &gains(1.0),
            rng,
        )?;
        // Fused multiply-adds in every matrix product: half the instructions of separate ones
        // where the CPU has FMA (PyTorch's CPU kernels fuse too), the same bits everywhere.
        Ok(ActorCritic {
            pi: pi.with_accumulate(Accumulate::Fused),
            vf: vf.with_accumulate(Accumulate::Fused),
            log_std: vec![log_std_init as f32; act_dim],
        })
    }

    /// Deterministic action of one observation (the Gaussian mean, unclipped).
    pub fn mean_action(&self, obs: &[f32], tape: &mut Tape<f32>) -> Vec<f32> {
        self.pi.forward(obs, 1, tape).to_vec()
    }

    /// V(obs) of one observation.
    pub fn value(&self, obs: &[f32], tape: &mut Tape<f32>) -> f32 {
        self.vf.forward(obs, 1, tape)[0]
    }
}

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

/// Means over one update's minibatches (SB3's `train/` keys).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct UpdateLog {
    /// Clipped-surrogate loss (−mean min(A·ρ, A·clip ρ)), mean over all minibatches.
    pub policy_loss: f64,
    /// Value MSE, mean over all minibatches.
    pub value_loss: f64,
    /// Approximate KL(old ‖ new), mean over the last epoch's minibatches (nats).
    pub approx_kl: f64,
    /// Share of samples with |ρ − 1| > ε, over all minibatches, in [0, 1].
    pub clip_fraction: f64,
    /// exp(log-std) of the first action dimension after the update.
    pub std: f64,
}

/// One rollout's storage, step-major (`[step][env]`), as SB3's `RolloutBuffer` before it
/// flattens.
#[derive(Debug, Clone, Default)]
struct Buffer {
    obs: Vec<f32>,
    actions: Vec<f32>,
    rewards: Vec<f32>,
    dones: Vec<bool>,
    values: Vec<f32>,
    log_probs: Vec<f64>,
    advantages: Vec<f64>,
    returns: Vec<f64>,
}

/// Scratch space of the training pass, reused across minibatches.
#[derive(Debug, Clone, Default)]
struct Scratch {
    obs: Vec<f32>,
    adv: Vec<f64>,
    dmean: Vec<f32>,
    dvalue: Vec<f32>,
    gpi: Vec<f32>,
    gvf: Vec<f32>,
    gls: Vec<f32>,
    pi_tape: Tape<f32>,
    vf_tape: Tape<f32>,
}

/// A PPO learner with its vectorised environments (see the module docs).
#[derive(Debug)]
pub struct Ppo<E> {
    cfg: PpoConfig,
    /// The policy and value networks.
    pub net: ActorCritic,
    envs: Vec<E>,
    env_rngs: Vec<Rng>,
    action_rng: Rng,
    batch_rng: Rng,
    opt_pi: Adam,
    opt_vf: Adam,
    opt_ls: Adam,
    obs_dim: usize,
    act_dim: usize,
    low: Vec<f32>,
    high: Vec<f32>,
    last_obs: Vec<f32>,
    ep_return: Vec<f64>,
    ep_info: VecDeque<f64>,
    episodes: u64,
    timesteps: u64,
    iterations: usize,
    updates: u64,
    buf: Buffer,
    scratch: Scratch,
}

/// Python's `round(x, 6)` up to the last bit (Monitor rounds episode returns so).
fn round6(x: f64) -> f64 {
    (x * 1e6).round() / 1e6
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
            ep_return: vec![0.0; cfg.n_envs],
            ep_info: VecDeque::with_capacity(EP_INFO_WINDOW),
            cfg,
            net,
            envs,
            env_rngs,
            obs_dim,
            act_dim,
            low,
            high,
            last_obs,
            episodes: 0,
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
        self.ep_info.iter().copied()
    }

    /// Collects one rollout of `n_steps` per env into the buffer and computes its advantages
    /// and returns (SB3's `collect_rollouts`).
    pub fn collect_rollout(&mut self) -> Result<RolloutLog> {
        let (n, m, od) = (self.cfg.n_steps, self.cfg.n_envs, self.obs_dim);
        let gamma = self.cfg.gamma as f32;
        let b = &mut self.buf;
        b.obs.clear();
        b.actions.clear();
        b.rewards.clear();
        b.dones.clear();
        b.values.clear();
        b.log_probs.clear();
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
                self.ep_return[e] += step.reward;
                let done = step.done();
                if done {
                    if step.truncated && !step.terminated {
                        // SB3 bootstraps a timeout through the reward: r + γ·V(final obs).
                        let v = self.net.value(step.obs.as_ref(), &mut one_tape);
                        reward += gamma * v;
                    }
                    self.ep_info.push_back(round6(self.ep_return[e]));
                    if self.ep_info.len() > EP_INFO_WINDOW {
                        self.ep_info.pop_front();
                    }
                    self.ep_return[e] = 0.0;
                    self.episodes += 1;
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
        // GAE per env over its column of the step-major buffer. A timeout is a done here: its
        // bootstrap is already in the reward, and the next stored value belongs to a new
        // episode.
        b.advantages.resize(n * m, 0.0);
        b.returns.resize(n * m, 0.0);
        let (mut r, mut v, mut d, mut a) =
            (vec![0.0; n], vec![0.0; n], vec![false; n], vec![0.0; n]);
        for e in 0..m {
            for t in 0..n {
                r[t] = f64::from(b.rewards[t * m + e]);
                v[t] = f64::from(b.values[t * m + e]);
                d[t] = b.dones[t * m + e];
            }
            gae::gae(
                &r,
                &v,
                &d,
                f64::from(last_values[e]),
                self.cfg.gamma,
                self.cfg.gae_lambda,
                &mut a,
            )?;
            for t in 0..n {
                b.advantages[t * m + e] = a[t];
                b.returns[t * m + e] = a[t] + v[t];
            }
        }
        self.iterations += 1;
        Ok(RolloutLog {
            iteration: self.iterations,
            timesteps: self.timesteps,
            ep_rew_mean: if self.ep_info.is_empty() {
                None
            } else {
                Some(self.ep_info.iter().sum::<f64>() / self.ep_info.len() as f64)
            },
            episodes: self.episodes,
        })
    }

    /// One PPO update on the collected rollout (SB3's `PPO.train`). A non-finite loss is an
    /// error naming the update (counted from 1) and stops before the parameters change.
    pub fn train(&mut self) -> Result<UpdateLog> {
        let total = self.cfg.rollout_size();
        if self.buf.log_probs.len() != total {
            return Err(Error::InvalidConfig {
                field: "train",
                reason: "no rollout collected".to_string(),
            });
        }
        self.updates += 1;
        let update = self.updates;
        let mut idx: Vec<usize> = (0..total).collect();
        let mut log = UpdateLog::default();
        let (mut n_mb, mut clipped, mut kl_sum, mut kl_n) = (0usize, 0usize, 0.0, 0usize);
        for epoch in 0..self.cfg.n_epochs {
            idx.shuffle(&mut self.batch_rng);
            if epoch + 1 == self.cfg.n_epochs {
                kl_sum = 0.0;
                kl_n = 0;
            }
            for mb in idx.chunks(self.cfg.batch_size) {
                let s = self.minibatch(mb, update)?;
                log.policy_loss += s.policy_loss;
                log.value_loss += s.value_loss;
                clipped += s.clipped;
                kl_sum += s.approx_kl;
                kl_n += 1;
                n_mb += 1;
            }
        }
        log.policy_loss /= n_mb as f64;
        log.value_loss /= n_mb as f64;
        log.approx_kl = kl_sum / kl_n as f64;
        log.clip_fraction = clipped as f64 / (self.cfg.n_epochs * total) as f64;
        log.std = crate::math::exp(f64::from(self.net.log_std[0]));
        Ok(log)
    }

    fn minibatch(&mut self, mb: &[usize], update: u64) -> Result<MinibatchLog> {
        let log = self.loss_and_grads(mb);
        if !log.loss.is_finite() {
            return Err(Error::NonFinite {
                what: format!(
                    "PPO loss (policy {}, value {}) in update {update}",
                    log.policy_loss, log.value_loss
                ),
                step: update,
            });
        }
        let s = &mut self.scratch;
        // The interleaved sum of squares: the sequential one is bound by addition latency
        // and took 3% of an update.
        clip_grad_norm_by(
            &mut [&mut s.gpi, &mut s.gvf, &mut s.gls],
            self.cfg.max_grad_norm,
            SquareSum::Interleaved,
        )?;
        self.opt_pi.step(self.net.pi.params_mut(), &s.gpi)?;
        self.opt_vf.step(self.net.vf.params_mut(), &s.gvf)?;
        self.opt_ls.step(&mut self.net.log_std, &s.gls)?;
        Ok(log)
    }

    /// The loss of minibatch `mb` (indices into the rollout) and its gradients, left in the
    /// scratch buffers `gpi`, `gvf`, `gls` (unclipped).
    fn loss_and_grads(&mut self, mb: &[usize]) -> MinibatchLog {
        let (od, ad, bsz) = (self.obs_dim, self.act_dim, mb.len());
        let eps = self.cfg.clip_range;
        let s = &mut self.scratch;
        let b = &self.buf;
        s.obs.clear();
        s.adv.clear();
        for &i in mb {
            s.obs.extend_from_slice(&b.obs[i * od..(i + 1) * od]);
            s.adv.push(b.advantages[i]);
        }
        if self.cfg.normalize_advantage && bsz > 1 {
            let mean = s.adv.iter().sum::<f64>() / bsz as f64;
            let var = s.adv.iter().map(|a| (a - mean) * (a - mean)).sum::<f64>() / (bsz - 1) as f64;
            let denom = var.sqrt() + 1e-8;
            for a in &mut s.adv {
                *a = (*a - mean) / denom;
            }
        }
        let head = DiagGaussian;
        let means = self.net.pi.forward(&s.obs, bsz, &mut s.pi_tape);
        let values = self.net.vf.forward(&s.obs, bsz, &mut s.vf_tape);
        s.dmean.clear();
        s.dmean.resize(bsz * ad, 0.0);
        s.dvalue.clear();
        s.dvalue.resize(bsz, 0.0);
        s.gls.clear();
        s.gls.resize(ad, 0.0);
        let inv_b = 1.0 / bsz as f64;
        let (mut pg, mut vl, mut kl, mut clipped) = (0.0, 0.0, 0.0, 0usize);
        for (k, &i) in mb.iter().enumerate() {
            let mean = &means[k * ad..(k + 1) * ad];
            let action = [f64::from(b.actions[i])];
            let logp = head.log_prob(mean, &self.net.log_std, &action);
            let log_ratio = logp - b.log_probs[i];
            let ratio = crate::math::exp(log_ratio);
            let (term, g_ratio) = clipped_surrogate(s.adv[k], ratio, eps);
            pg -= term;
            if (ratio - 1.0).abs() > eps {
                clipped += 1;
            }
            kl += (ratio - 1.0) - log_ratio;
            // dL/dlog π = dL/dρ · ρ with L ∋ −mean(term).
            let g_logp = -inv_b * g_ratio * ratio;
            head.backward(
                mean,
                &self.net.log_std,
                &action,
                g_logp,
                0.0,
                (&mut s.dmean[k * ad..(k + 1) * ad], &mut s.gls),
            );
            let err = f64::from(values[k]) - b.returns[i];
            vl += err * err;
            s.dvalue[k] = (self.cfg.vf_coef * 2.0 * err * inv_b) as f32;
        }
        // ANCHOR: ppo_loss
        let policy_loss = pg * inv_b;
        let value_loss = vl * inv_b;
        let entropy = head.entropy(&self.net.log_std);
        let loss = policy_loss - self.cfg.ent_coef * entropy + self.cfg.vf_coef * value_loss;
        // ANCHOR_END: ppo_loss
        if self.cfg.ent_coef != 0.0 {
            // −ent_coef·mean(H) with H independent of the state: dL/dlog σ_d = −ent_coef.
            for g in &mut s.gls {
                *g -= self.cfg.ent_coef as f32;
            }
        }
        s.gpi.clear();
        s.gpi.resize(self.net.pi.n_params(), 0.0);
        s.gvf.clear();
        s.gvf.resize(self.net.vf.n_params(), 0.0);
        self.net
            .pi
            .backward(&mut s.pi_tape, &s.dmean, &mut s.gpi, None);
        self.net
            .vf
            .backward(&mut s.vf_tape, &s.dvalue, &mut s.gvf, None);
        MinibatchLog {
            loss,
            policy_loss,
            value_loss,
            approx_kl: kl * inv_b,
            clipped,
        }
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

#[derive(Debug, Clone, Copy)]
struct MinibatchLog {
    loss: f64,
    policy_loss: f64,
    value_loss: f64,
    approx_kl: f64,
    clipped: usize,
}

// ANCHOR: ppo_clipped_surrogate
/// The clipped surrogate of one sample, `min(A·ρ, A·clip(ρ, 1 − ε, 1 + ε))`, and its derivative
/// with respect to ρ as autograd computes it: at a tie (ρ inside [1 − ε, 1 + ε], so both terms
/// are equal) each side gets half the upstream gradient, and `clamp` passes gradient on its
/// closed range. The derivative is A where the unclipped term is active and 0 where the clipped
/// one is.
pub fn clipped_surrogate(adv: f64, ratio: f64, eps: f64) -> (f64, f64) {
    let clamped = ratio.clamp(1.0 - eps, 1.0 + eps);
    let l1 = adv * ratio;
    let l2 = adv * clamped;
    let clamp_grad = if (1.0 - eps..=1.0 + eps).contains(&ratio) {
        1.0
    } else {
        0.0
    };
    let (w1, w2) = if l1 < l2 {
        (1.0, 0.0)
    } else if l1 > l2 {
        (0.0, 1.0)
    } else {
        (0.5, 0.5)
    };
    (l1.min(l2), w1 * adv + w2 * adv * clamp_grad)
}
// ANCHOR_END: ppo_clipped_surrogate

/// Deterministic evaluation with SB3's semantics on `envs` stepped in lockstep (a `DummyVecEnv`
/// freshly reset from `rngs`): actions are the clipped policy mean.
///
/// Serialized as `{"protocol": "rounds" | "evaluate_policy", <its count>}`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(tag = "protocol", rename_all = "snake_case")]
pub enum EvalProtocol {
    /// The chapter's config-A loop, `rounds` times: reset all envs, step until every env is
    /// done on the same step, a round's value = mean over envs of their f32-accumulated returns.
    /// Result: mean and population std of the rounds.
    Rounds {
        /// Number of rounds (≥ 1).
        rounds: usize,
    },
    /// SB3's `evaluate_policy(model, env, n_eval_episodes)`: env i runs `(n + i) / n_envs`
    /// episodes; mean and population std of the finished episodes' (Monitor) returns.
    EvaluatePolicy {
        /// Number of episodes (≥ 1).
        episodes: usize,
    },
}

/// Runs `protocol` with the clipped mean action of `net` on `envs` (resetting each from its
/// stream in `rngs`); returns (mean, population std) of the protocol's values. Fails after
/// `max_steps` lockstep steps without finishing (an env that never ends).
pub fn evaluate<E>(
    net: &ActorCritic,
    envs: &mut [E],
    rngs: &mut [Rng],
    protocol: EvalProtocol,
    max_steps: usize,
) -> Result<(f64, f64)>
where
    E: Env<Action = f32>,
    E::Obs: AsRef<[f32]>,
{
    let m = envs.len();
    if m == 0 || rngs.len() != m {
        return Err(Error::InvalidConfig {
            field: "eval envs",
            reason: format!("need one rng per env and at least one env, got {m} envs"),
        });
    }
    let (low, high) = match envs[0].action_space() {
        Space::Box { low, high } if low.len() == 1 => (low[0], high[0]),
        other => {
            return Err(Error::InvalidConfig {
                field: "action space",
                reason: format!("need a one-dimensional Box, got {other:?}"),
            });
        }
    };
    let mut tape = Tape::new();
    let mut obs: Vec<Vec<f32>> = Vec::with_capacity(m);
    fn reset_all<E: Env>(envs: &mut [E], rngs: &mut [Rng], obs: &mut Vec<Vec<f32>>) -> Result<()>
    where
        E::Obs: AsRef<[f32]>,
    {
        obs.clear();
        for (env, r) in envs.iter_mut().zip(rngs.iter_mut()) {
            obs.push(env.reset(r)?.as_ref().to_vec());
        }
        Ok(())
    }
    let mut values = Vec::new();
    let stuck = || Error::NoConvergence {
        what: "PPO evaluation (an env never finished)",
        sweeps: max_steps,
    };
    match protocol {
        EvalProtocol::Rounds { rounds } => {
            for _ in 0..rounds {
                reset_all(envs, rngs, &mut obs)?;
                let mut totals = vec![0.0f32; m];
                let mut steps = 0;
                loop {
                    let mut all_done = true;
                    for e in 0..m {
                        let a = net.mean_action(&obs[e], &mut tape)[0].clamp(low, high);
                        let step = envs[e].step(a)?;
                        // The chapter adds float32 rewards into `[0] * num_envs`: f32 sums.
                        totals[e] += step.reward as f32;
                        if step.done() {
                            obs[e] = envs[e].reset(&mut rngs[e])?.as_ref().to_vec();
                        } else {
                            obs[e] = step.obs.as_ref().to_vec();
                            all_done = false;
                        }
                    }
                    steps += 1;
                    if all_done {
                        break;
                    }
                    if steps >= max_steps {
                        return Err(stuck());
                    }
                }
                values.push(f64::from(totals.iter().sum::<f32>() / m as f32));
            }
        }
        EvalProtocol::EvaluatePolicy { episodes } => {
            reset_all(envs, rngs, &mut obs)?;
            let targets: Vec<usize> = (0..m).map(|i| (episodes + i) / m).collect();
            let mut counts = vec![0usize; m];
            let mut current = vec![0.0f64; m];
            let mut steps = 0;
            while counts.iter().zip(&targets).any(|(c, t)| c < t) {
                for e in 0..m {
                    let a = net.mean_action(&obs[e], &mut tape)[0].clamp(low, high);
                    let step = envs[e].step(a)?;
                    current[e] += step.reward;
                    if step.done() {
                        if counts[e] < targets[e] {
                            values.push(round6(current[e]));
                            counts[e] += 1;
                        }
                        current[e] = 0.0;
                        obs[e] = envs[e].reset(&mut rngs[e])?.as_ref().to_vec();
                    } else {
                        obs[e] = step.obs.as_ref().to_vec();
                    }
                }
                steps += 1;
                if steps >= max_steps {
                    return Err(stuck());
                }
            }
        }
    }
    if values.is_empty() {
        return Err(Error::InvalidConfig {
            field: "eval protocol",
            reason: "no rounds or episodes requested".to_string(),
        });
    }
    let n = values.len() as f64;
    let mean = values.iter().sum::<f64>() / n;
    let var = values.iter().map(|v| (v - mean) * (v - mean)).sum::<f64>() / n;
    Ok((mean, var.sqrt()))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::env::{Pendulum, Step, TimeLimit};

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
}
