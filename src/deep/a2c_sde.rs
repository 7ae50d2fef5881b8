//! Advantage actor-critic with the semantics of **stable-baselines3**'s
//! `A2C("MlpPolicy", use_sde=True)` on a one-dimensional Box action space (Pendulum-v1's
//! torque) over vectorised environments behind [`VecNormalize`]: the learner behind
//! rl-baselines3-zoo's published A2C setting for Pendulum-v1 ([`A2cSdeConfig::zoo_pendulum`]).
//!
//! What differs from [`super::a2c_vec`] (read in SB3 2.9.2's `common/distributions.py`,
//! `common/policies.py`, `common/on_policy_algorithm.py` and rl_zoo3's `utils.py`):
//!
//! - **Policy**: a tanh MLP `obs-64-64` gives the features z, a linear head the mean μ(s);
//!   the exploration is gSDE ([`StateDependentNoise`]): at the start of every rollout each env
//!   draws an exploration matrix W with entries N(0, σ²) (σ = e^{log σ}, a learned 64 × 1
//!   parameter starting at e^{-2}), and acts μ(s) + z(s)·W for the rollout's `n_steps` steps
//!   (`sde_sample_freq=-1`). The environment gets the action clipped to the torque bounds; the
//!   buffer keeps it unclipped.
//! - **Initialisation**: PyTorch's default `nn.Linear` initialisation of every layer
//!   (`ortho_init=False`).
//! - **Learning rate**: rl_zoo3's `lin_7e-4`, lr = 7e-4 × (1 − steps/total_timesteps), set
//!   before each update with the step count after that update's rollout.
//! - **Evaluation**: the mean μ(s) on observations normalised with the frozen statistics,
//!   clipped to the bounds (`predict(deterministic=True)`).
//!
//! The rollout, advantages and update are [`super::a2c_vec`]'s: GAE per env, a time-limit
//! truncation bootstrapped with γ·V(terminal obs), one clipped RMSprop step per rollout on
//! loss −mean(Â·ln π) − ent_coef·mean H + vf_coef·mean((R − V)²). What is not SB3's: the
//! random streams (`init`, `env<i>`, `noise`), our f32 kernels; runs agree with SB3's in
//! distribution, not bit for bit.

use super::vec_envs::{VecEnvs, advantages_by_env};
use super::vec_normalize::VecNormalize;
use crate::env::{Env, Pendulum, Space};
use crate::nn::clip_grad_norm_by;
use crate::nn::heads::StateDependentNoise;
use crate::nn::kernels::Accumulate;
use crate::nn::{Activation, Mlp, Optimizer, RmsProp, RmsPropConfig, SquareSum, Tape};
use crate::rng::{self, Rng};
use crate::{Error, Result};

pub use super::a2c_vec::{A2cVecConfig, UpdateLog};

/// Settings of [`A2cSde`]: [`A2cVecConfig`]'s, the initial log σ of the exploration and
/// whether the learning rate falls linearly to zero.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct A2cSdeConfig {
    /// The A2C settings ([`A2cVecConfig`]; `learning_rate` is the initial rate), written as
    /// fields of this record.
    #[serde(flatten)]
    pub a2c: A2cVecConfig,
    /// Initial value of every entry of log σ (SB3's `log_std_init`).
    pub log_std_init: f64,
    /// lr × (1 − steps/total) instead of a constant lr (rl_zoo3's `lin_` schedules).
    pub linear_lr: bool,
}

impl A2cSdeConfig {
    /// rl-baselines3-zoo's `hyperparams/a2c.yml` Pendulum-v1 entry (zoo commit 22e3ff2):
    /// `normalize: True`, `n_envs: 8`, `n_timesteps: 1e6`, `ent_coef: 0.0`,
    /// `max_grad_norm: 0.5`, `n_steps: 8`, `gae_lambda: 0.9`, `vf_coef: 0.4`, `gamma: 0.9`,
    /// `use_rms_prop: True`, `normalize_advantage: False`, `learning_rate: lin_7e-4`,
    /// `use_sde: True`, `log_std_init=-2`, `ortho_init=False`; VecNormalize discounts with the
    /// entry's γ, as the zoo passes it on.
    pub fn zoo_pendulum() -> Self {
        A2cSdeConfig {
            a2c: A2cVecConfig {
                n_envs: 8,
                n_steps: 8,
                gamma: 0.9,
                gae_lambda: 0.9,
                vf_coef: 0.4,
                norm_obs: true,
                norm_reward: true,
                ..A2cVecConfig::sb3(1_000_000)
            },
            log_std_init: -2.0,
            linear_lr: true,
        }
    }

    /// The learning rate of the update after `steps` env steps.
    pub fn lr_at(&self, steps: u64) -> f64 {
        let lr = self.a2c.learning_rate;
        if self.linear_lr {
            lr * (1.0 - steps as f64 / self.a2c.total_timesteps as f64)
        } else {
            lr
        }
    }
}

/// One rollout's storage, step-major (`[step][env]`).
#[derive(Debug, Clone, Default)]
struct Buffer {
    obs: Vec<f32>,
    actions: Vec<f64>,
    rewards: Vec<f32>,
    dones: Vec<bool>,
    values: Vec<f32>,
    advantages: Vec<f64>,
    returns: Vec<f64>,
}

const HEAD: StateDependentNoise = StateDependentNoise::SB3;

/// The vectorised gSDE A2C learner with its environments and normaliser (see the module docs).
#[derive(Debug)]
pub struct A2cSde<E> {
    cfg: A2cSdeConfig,
    /// Feature network `obs → hidden…` (tanh after every layer): z(s).
    pub features: Mlp<f32>,
    /// Mean head `z → 1`.
    pub mean: Mlp<f32>,
    /// log σ of the exploration matrix's entries (features × 1).
    pub log_std: Vec<f32>,
    /// Value network `obs → hidden… → 1`.
    pub vf: Mlp<f32>,
    opts: [RmsProp; 4],
    envs: VecEnvs<E>,
    noise_rng: Rng,
    /// Each env's exploration matrix for the current rollout.
    matrices: Vec<Vec<f64>>,
    bounds: (f64, f64),
    buf: Buffer,
    grads: [Vec<f32>; 4],
}

impl A2cSde<Pendulum> {
    /// A learner on `cfg.a2c.n_envs` Pendulum-v1 envs (200-step limit) from `seed`.
    pub fn pendulum(cfg: A2cSdeConfig, seed: u64) -> Result<Self> {
        let envs = (0..cfg.a2c.n_envs).map(|_| Pendulum::new()).collect();
        Self::new(cfg, envs, seed)
    }
}

impl<E> A2cSde<E>
where
    E: Env<Action = f32>,
    E::Obs: AsRef<[f32]>,
{
    /// A learner over `envs` (exactly `cfg.a2c.n_envs`, a one-dimensional Box action space)
    /// with all randomness derived from `seed`; resets every env and the normaliser.
    pub fn new(cfg: A2cSdeConfig, envs: Vec<E>, seed: u64) -> Result<Self> {
        let a = &cfg.a2c;
        a.validate()?;
        if envs.len() != a.n_envs {
            return Err(Error::InvalidConfig {
                field: "envs",
                reason: format!("n_envs is {}, got {} envs", a.n_envs, envs.len()),
            });
        }
        let bounds = match envs[0].action_space() {
            Space::Box { low, high } if low.len() == 1 => (f64::from(low[0]), f64::from(high[0])),
            other => {
                return Err(Error::InvalidConfig {
                    field: "action space",
                    reason: format!("gSDE A2C here needs a 1-D Box space, got {other:?}"),
                });
            }
        };
        let envs = VecEnvs::new(envs, seed, a.normalize())?;
        let obs_dim = envs.obs_dim;
        let width = *a.hidden.last().unwrap_or(&1);
        let mut trunk = vec![obs_dim];
        trunk.extend_from_slice(&a.hidden);
        let mut vf_sizes = trunk.clone();
        vf_sizes.push(1);
        let mut r = rng::stream(seed, "init");
        let tanh = Activation::Tanh;
        let net = |sizes: &[usize], out, r: &mut Rng| -> Result<Mlp<f32>> {
            Ok(Mlp::torch_default(sizes, tanh, out, r)?.with_accumulate(Accumulate::Fused))
        };
        let features = net(&trunk, tanh, &mut r)?;
        let mean = net(&[width, 1], Activation::Identity, &mut r)?;
        let vf = net(&vf_sizes, Activation::Identity, &mut r)?;
        let log_std = vec![cfg.log_std_init as f32; width];
        let rms = RmsPropConfig {
            alpha: a.rmsprop_alpha,
            eps: a.rmsprop_eps,
            ..RmsPropConfig::rmsprop(a.learning_rate)
        };
        let sizes = [features.n_params(), mean.n_params(), width, vf.n_params()];
        let opts = [0, 1, 2, 3].map(|i| RmsProp::new(sizes[i], rms));
        let [o0, o1, o2, o3] = opts;
        Ok(A2cSde {
            opts: [o0?, o1?, o2?, o3?],
            grads: sizes.map(|n| vec![0.0; n]),
            noise_rng: rng::stream(seed, "noise"),
            matrices: vec![vec![0.0; width]; a.n_envs],
            features,
            mean,
            log_std,
            vf,
            envs,
            bounds,
            buf: Buffer::default(),
            cfg,
        })
    }

    /// The settings.
    pub fn config(&self) -> &A2cSdeConfig {
        &self.cfg
    }

    /// Env steps taken so far, summed over envs.
    pub fn timesteps(&self) -> u64 {
        self.envs.timesteps
    }

    /// Every finished training episode's raw (unnormalised) return, in the order they
    /// finished (within one step, in env order): what SB3's `Monitor` wrappers record.
    pub fn episode_returns(&self) -> &[f64] {
        &self.envs.finished_returns
    }

    /// Every finished training episode as (env steps of all envs together once the step that
    /// ended it is done, its raw return), in the order they finished.
    pub fn finished(&self) -> Vec<(u64, f64)> {
        let f = &self.envs;
        f.finished
            .iter()
            .zip(&f.finished_returns)
            .map(|(e, &r)| (e.step, r))
            .collect()
    }

    /// The normaliser (its statistics as training left them).
    pub fn normalizer(&self) -> &VecNormalize {
        &self.envs.norm
    }

    /// z(s) and μ(s) of `n` normalised observations (row-major).
    fn features_and_mean(&self, obs: &[f32], n: usize, tapes: &mut [Tape<f32>; 2]) -> Vec<f32> {
        let z = self.features.forward(obs, n, &mut tapes[0]).to_vec();
        self.mean.forward(&z, n, &mut tapes[1]);
        z
    }

    /// Collects one rollout of `n_steps` per env with fresh exploration matrices, and
    /// computes its advantages and returns.
    pub fn collect_rollout(&mut self) -> Result<()> {
        let (n, m) = (self.cfg.a2c.n_steps, self.cfg.a2c.n_envs);
        for w in &mut self.matrices {
            HEAD.sample_matrix(&self.log_std, &mut self.noise_rng, w);
        }
        let b = &mut self.buf;
        b.obs.clear();
        b.rewards.clear();
        b.values.clear();
        b.actions.clear();
        b.dones.clear();
        let mut tapes = [Tape::new(), Tape::new()];
        let (mut vf_tape, mut one) = (Tape::new(), Tape::new());
        let width = self.log_std.len();
        let mut noise = [0.0];
        for _ in 0..n {
            let z = self.features_and_mean(&self.envs.last_obs, m, &mut tapes);
            let mu = tapes[1].output();
            let values = self.vf.forward(&self.envs.last_obs, m, &mut vf_tape);
            self.buf.obs.extend_from_slice(&self.envs.last_obs);
            self.buf.values.extend_from_slice(values);
            for e in 0..m {
                HEAD.noise(
                    &z[e * width..(e + 1) * width],
                    &self.matrices[e],
                    &mut noise,
                );
                self.buf.actions.push(f64::from(mu[e]) + noise[0]);
            }
            // The env gets the action clipped to its bounds; the buffer keeps it unclipped.
            let (lo, hi) = self.bounds;
            let actions = &self.buf.actions[self.buf.actions.len() - m..];
            let vf = &self.vf;
            self.envs.step(
                |e| actions[e].clamp(lo, hi) as f32,
                self.cfg.a2c.gamma as f32,
                |row| vf.forward(row, 1, &mut one)[0],
                &mut self.buf.rewards,
                &mut self.buf.dones,
            )?;
        }
        let last_values = self
            .vf
            .forward(&self.envs.last_obs, m, &mut vf_tape)
            .to_vec();
        let b = &mut self.buf;
        advantages_by_env(
            &b.rewards,
            &b.values,
            &b.dones,
            &last_values,
            self.cfg.a2c.gamma,
            self.cfg.a2c.gae_lambda,
            &mut b.advantages,
            &mut b.returns,
        )
    }

    /// A2C's loss on the last rollout and its gradients, clipped to the global norm.
    pub fn compute_gradients(&mut self) -> Result<UpdateLog> {
        let (ent_coef, vf_coef) = (self.cfg.a2c.ent_coef, self.cfg.a2c.vf_coef);
        let n = self.buf.actions.len();
        let inv = 1.0 / n as f64;
        let mut tapes = [Tape::new(), Tape::new()];
        let mut vf_tape = Tape::new();
        let z = self.features_and_mean(&self.buf.obs, n, &mut tapes);
        let mu = tapes[1].output().to_vec();
        let values = self.vf.forward(&self.buf.obs, n, &mut vf_tape).to_vec();
        for g in &mut self.grads {
            g.fill(0.0);
        }
        let width = self.log_std.len();
        let mut dmu = vec![0.0f32; n];
        let mut dvalues = vec![0.0f32; n];
        let (mut policy_loss, mut entropy, mut value_loss) = (0.0, 0.0, 0.0);
        for i in 0..n {
            let zi = &z[i * width..(i + 1) * width];
            let (a, adv) = ([self.buf.actions[i]], self.buf.advantages[i]);
            let (lp, h) = HEAD.log_prob_entropy(&mu[i..=i], zi, &self.log_std, &a);
            policy_loss -= adv * lp * inv;
            entropy += h * inv;
            let grads = (&mut dmu[i..=i], &mut self.grads[2][..]);
            HEAD.backward(
                &mu[i..=i],
                zi,
                &self.log_std,
                &a,
                -adv * inv,
                -ent_coef * inv,
                grads,
            );
            let dv = f64::from(values[i]) - self.buf.returns[i];
            value_loss += dv * dv * inv;
            dvalues[i] = (vf_coef * 2.0 * dv * inv) as f32;
        }
        let mut dz = vec![0.0f32; n * width];
        let [g_features, g_mean, _, g_vf] = &mut self.grads;
        self.mean
            .backward(&mut tapes[1], &dmu, g_mean, Some(&mut dz));
        self.features.backward(&mut tapes[0], &dz, g_features, None);
        self.vf.backward(&mut vf_tape, &dvalues, g_vf, None);
        let loss = policy_loss - ent_coef * entropy + vf_coef * value_loss;
        if !loss.is_finite() {
            return Err(Error::NonFinite {
                what: "gSDE A2C loss".into(),
                step: self.envs.timesteps,
            });
        }
        let [a, b, c, d] = &mut self.grads;
        let max = self.cfg.a2c.max_grad_norm;
        let grad_norm = clip_grad_norm_by(&mut [a, b, c, d], max, SquareSum::Interleaved)?;
        Ok(UpdateLog {
            policy_loss,
            value_loss,
            entropy,
            loss,
            grad_norm,
        })
    }

    /// SB3's `A2C.train` after the schedule has set the learning rate: one clipped RMSprop
    /// step on the last rollout.
    pub fn train(&mut self) -> Result<UpdateLog> {
        let lr = self.cfg.lr_at(self.envs.timesteps);
        let log = self.compute_gradients()?;
        let params: [&mut [f32]; 4] = [
            self.features.params_mut(),
            self.mean.params_mut(),
            &mut self.log_std,
            self.vf.params_mut(),
        ];
        for ((opt, p), g) in self.opts.iter_mut().zip(params).zip(&self.grads) {
            opt.set_lr(lr);
            opt.step(p, g)?;
        }
        Ok(log)
    }

    /// SB3's `learn`: rollouts and updates until at least `total_timesteps` env steps;
    /// `on_update` sees the step count and each update's log.
    pub fn learn(&mut self, mut on_update: impl FnMut(u64, &UpdateLog)) -> Result<()> {
        if self.cfg.a2c.total_timesteps == 0 {
            return Err(Error::InvalidConfig {
                field: "total_timesteps",
                reason: "must be > 0".into(),
            });
        }
        while self.envs.timesteps < self.cfg.a2c.total_timesteps {
            self.collect_rollout()?;
            let log = self.train()?;
            on_update(self.envs.timesteps, &log);
        }
        Ok(())
    }

    /// The deterministic action for a raw observation: μ of the observation normalised with
    /// the frozen statistics, clipped to the action bounds (`predict(deterministic=True)`).
    pub fn mean_action(&self, obs: &[f32]) -> f32 {
        let mut x = vec![0.0f32; self.envs.obs_dim];
        self.envs.norm.normalize_obs(obs, &mut x);
        let mut tapes = [Tape::new(), Tape::new()];
        self.features_and_mean(&x, 1, &mut tapes);
        f64::from(tapes[1].output()[0]).clamp(self.bounds.0, self.bounds.1) as f32
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn small() -> A2cSdeConfig {
        let mut cfg = A2cSdeConfig::zoo_pendulum();
        cfg.a2c.total_timesteps = 64 * 20;
        cfg
    }

    #[test]
    fn the_zoo_setting_is_the_published_entry() {
        let c = A2cSdeConfig::zoo_pendulum();
        let a = &c.a2c;
        assert_eq!((a.n_envs, a.n_steps, a.total_timesteps), (8, 8, 1_000_000));
        assert_eq!(
            (a.gamma, a.gae_lambda, a.vf_coef, a.ent_coef),
            (0.9, 0.9, 0.4, 0.0)
        );
        assert_eq!((a.learning_rate, a.max_grad_norm), (7e-4, 0.5));
        assert!(a.norm_obs && a.norm_reward && c.linear_lr);
        assert_eq!(c.log_std_init, -2.0);
        // lin_7e-4 after the first rollout of 64 steps, and at the end.
        assert!((c.lr_at(64) - 7e-4 * (1.0 - 64e-6)).abs() < 1e-18);
        assert_eq!(c.lr_at(1_000_000), 0.0);
    }

    #[test]
    fn a_rollout_explores_around_the_mean_with_one_matrix_per_env() {
        let mut l = A2cSde::pendulum(small(), 3).unwrap();
        l.collect_rollout().unwrap();
        let (n, m) = (8, 8);
        assert_eq!(l.buf.actions.len(), n * m);
        // Every action is its mean plus z·W with the env's own W: recompute both from the
        // stored observations.
        let mut tapes = [Tape::new(), Tape::new()];
        let z = l.features_and_mean(&l.buf.obs, n * m, &mut tapes);
        let mu = tapes[1].output().to_vec();
        let w = l.log_std.len();
        let mut noise = [0.0];
        for i in 0..n * m {
            HEAD.noise(&z[i * w..(i + 1) * w], &l.matrices[i % m], &mut noise);
            let want = f64::from(mu[i]) + noise[0];
            assert!((l.buf.actions[i] - want).abs() < 1e-9, "row {i}");
        }
        // σ = e^-2 on 64 tanh features: the noise is neither zero nor the same across envs.
        let dev: Vec<f64> = (0..m)
            .map(|e| l.buf.actions[e] - f64::from(mu[e]))
            .collect();
        assert!(dev.iter().all(|d| d.abs() > 0.0));
        assert!(dev.windows(2).any(|p| p[0] != p[1]));
    }

    #[test]
    fn an_update_moves_every_part_and_keeps_the_loss_finite() {
        let mut l = A2cSde::pendulum(small(), 1).unwrap();
        let before = (
            l.mean.params().to_vec(),
            l.log_std.clone(),
            l.vf.params().to_vec(),
        );
        l.collect_rollout().unwrap();
        let log = l.train().unwrap();
        assert!(log.loss.is_finite() && log.grad_norm > 0.0);
        assert_ne!(before.0, l.mean.params());
        assert_ne!(before.1, l.log_std);
        assert_ne!(before.2, l.vf.params());
    }

    #[test]
    fn learning_runs_whole_rollouts_and_is_deterministic() {
        let run = |seed| {
            let mut l = A2cSde::pendulum(small(), seed).unwrap();
            l.learn(|_, _| {}).unwrap();
            (
                l.timesteps(),
                l.mean_action(&[1.0, 0.0, 0.0]),
                l.log_std.clone(),
            )
        };
        let (a, b) = (run(2), run(2));
        assert_eq!(a.0, 64 * 20);
        assert_eq!(a, b);
        assert!(a.1.abs() <= 2.0);
    }
}
