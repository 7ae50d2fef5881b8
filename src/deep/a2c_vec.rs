//! Advantage actor-critic with the semantics of **stable-baselines3**'s `A2C("MlpPolicy")` on a
//! discrete action space over vectorised environments, optionally behind [`VecNormalize`]:
//! the learner behind rl-baselines3-zoo's published A2C settings ([`A2cVecConfig::zoo_mountain_car`]).
//!
//! What is SB3's (read in `a2c/a2c.py`, `common/on_policy_algorithm.py`, `common/buffers.py`,
//! `common/policies.py`, `common/vec_env/dummy_vec_env.py`):
//!
//! - **Policy**: separate policy and value MLPs `obs-64-64` with tanh, a linear logits head and
//!   a linear value head; orthogonal weights with gain √2 on the hidden layers, 0.01 on the
//!   logits head, 1 on the value head; zero biases (`ActorCriticPolicy`, `ortho_init=True`).
//! - **Vectorised envs** (`DummyVecEnv`): envs stepped in env order; a finished env (terminated
//!   or truncated) is reset at once and its reset observation is what the policy sees next,
//!   while the final observation is kept (`terminal_observation`) for the bootstrap.
//! - **Rollout** (`collect_rollouts`): `n_steps` steps per env, actions sampled from the
//!   softmax of the logits; on a time-limit truncation that is not a termination
//!   (`TimeLimit.truncated`) the (normalised) reward becomes `r + γ·V(terminal obs)`, the
//!   terminal observation normalised with the statistics after the step; the step counts as
//!   done for GAE. After the rollout, V of each env's next observation bootstraps the last step.
//! - **Advantages** (`RolloutBuffer.compute_returns_and_advantage`): GAE per env with
//!   `gae_lambda` (1.0 by default: discounted n-step returns minus values); returns =
//!   advantages + values.
//! - **Update** (`A2C.train`): one gradient step per rollout on all `n_steps·n_envs` samples;
//!   advantages not normalised (`normalize_advantage=False`);
//!   loss = −mean(Â·ln π(a|s)) + ent_coef·(−mean H) + vf_coef·mean((R − V)²);
//!   one global gradient-norm clip over both networks (`max_grad_norm` 0.5); RMSprop with
//!   α 0.99, eps 1e-5, no weight decay (built in `A2C.__init__` as the policy's optimizer
//!   kwargs), constant learning rate 7e-4.
//! - **Loop** (`learn`): rollouts until at least `total_timesteps` env steps (1e6 at 16×5 per
//!   rollout is exactly 12,500 updates).
//!
//! What is not SB3's: the random streams (ChaCha8: `init`, `env<i>` per env as
//! [`crate::deep::ppo`] derives them, `action`), advantages in f64 (SB3's in f32), our
//! fixed-order f32 kernels with fused multiply-adds; runs agree with SB3's in distribution,
//! not bit for bit.

use super::vec_envs::{VecEnvs, advantages_by_env};
use super::vec_normalize::{VecNormalize, VecNormalizeConfig};
use crate::env::{Env, MountainCar, Space};
use crate::nn::heads::Categorical;
use crate::nn::kernels::Accumulate;
use crate::nn::{
    Activation, Mlp, Optimizer, RmsProp, RmsPropConfig, Scalar, SquareSum, Tape, argmax,
    clip_grad_norm_by,
};
use crate::rng::{self, Rng};

pub use super::vec_envs::FinishedEpisode;
use crate::{Error, Result};

/// Settings of [`A2cVec`], with SB3's names; [`A2cVecConfig::sb3`] holds `A2C`'s defaults.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct A2cVecConfig {
    /// Environments stepped in lockstep (≥ 1).
    pub n_envs: usize,
    /// Steps per env per rollout (≥ 1).
    pub n_steps: usize,
    /// Env steps (summed over envs) after which `learn` stops, rounded up to whole rollouts.
    pub total_timesteps: u64,
    /// RMSprop learning rate (> 0, constant).
    pub learning_rate: f64,
    /// Discount γ in [0, 1] (also the discount of [`VecNormalize`]'s running return).
    pub gamma: f64,
    /// GAE λ in [0, 1].
    pub gae_lambda: f64,
    /// Weight of the entropy bonus (≥ 0).
    pub ent_coef: f64,
    /// Weight of the value loss (≥ 0).
    pub vf_coef: f64,
    /// Bound on the global gradient norm (> 0).
    pub max_grad_norm: f64,
    /// Hidden widths of both the policy and the value MLP.
    pub hidden: Vec<usize>,
    /// RMSprop smoothing α in [0, 1).
    pub rmsprop_alpha: f64,
    /// RMSprop ε (≥ 0).
    pub rmsprop_eps: f64,
    /// Normalise observations ([`VecNormalize`]).
    pub norm_obs: bool,
    /// Scale rewards by the running deviation of the discounted return ([`VecNormalize`]).
    pub norm_reward: bool,
}

impl A2cVecConfig {
    /// SB3's `A2C` defaults on one env without normalisation: n_steps 5, lr 7e-4, γ 0.99,
    /// λ 1.0, ent_coef 0, vf_coef 0.5, max_grad_norm 0.5, 64-64, RMSprop α 0.99 eps 1e-5.
    pub fn sb3(total_timesteps: u64) -> Self {
        A2cVecConfig {
            n_envs: 1,
            n_steps: 5,
            total_timesteps,
            learning_rate: 7e-4,
            gamma: 0.99,
            gae_lambda: 1.0,
            ent_coef: 0.0,
            vf_coef: 0.5,
            max_grad_norm: 0.5,
            hidden: vec![64, 64],
            rmsprop_alpha: 0.99,
            rmsprop_eps: 1e-5,
            norm_obs: false,
            norm_reward: false,
        }
    }

    /// rl-baselines3-zoo's `hyperparams/a2c.yml` MountainCar-v0 entry: `normalize: true`,
    /// `n_envs: 16`, `n_timesteps: 1e6`, `ent_coef: 0.0`, everything else SB3's defaults.
    pub fn zoo_mountain_car() -> Self {
        A2cVecConfig {
            n_envs: 16,
            norm_obs: true,
            norm_reward: true,
            ent_coef: 0.0,
            ..Self::sb3(1_000_000)
        }
    }

    pub(crate) fn normalize(&self) -> VecNormalizeConfig {
        VecNormalizeConfig {
            norm_obs: self.norm_obs,
            norm_reward: self.norm_reward,
            gamma: self.gamma,
            ..VecNormalizeConfig::sb3()
        }
    }

    pub(crate) fn validate(&self) -> Result<()> {
        let bad = |field: &'static str, reason: String| Err(Error::InvalidConfig { field, reason });
        if self.n_envs == 0 || self.n_steps == 0 || self.hidden.is_empty() {
            return bad(
                "a2c_vec sizes",
                "n_envs, n_steps, hidden must be non-empty".into(),
            );
        }
        for (f, v) in [("ent_coef", self.ent_coef), ("vf_coef", self.vf_coef)] {
            if !(v >= 0.0 && v.is_finite()) {
                return bad(f, format!("must be finite and >= 0, got {v}"));
            }
        }
        if !(0.0..=1.0).contains(&self.gamma) || !(0.0..=1.0).contains(&self.gae_lambda) {
            return bad("gamma/gae_lambda", "must lie in [0, 1]".into());
        }
        Ok(())
    }
}

/// The losses and gradient norm of one update (SB3's `train/` keys).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct UpdateLog {
    /// −mean(Â·ln π(a|s)).
    pub policy_loss: f64,
    /// mean((R − V)²).
    pub value_loss: f64,
    /// mean entropy of the policy over the batch (nats).
    pub entropy: f64,
    /// The total loss that was differentiated.
    pub loss: f64,
    /// The global gradient norm before clipping.
    pub grad_norm: f64,
}

const HEAD: Categorical = Categorical::EXACT;

/// One batch for [`loss_and_gradients`]: `obs` row-major (`n × obs_dim`), one action,
/// advantage and return per row.
#[derive(Debug, Clone, Copy)]
pub struct Batch<'a, T> {
    /// The (normalised) observations.
    pub obs: &'a [T],
    /// The actions taken.
    pub actions: &'a [usize],
    /// The advantages Â.
    pub advantages: &'a [f64],
    /// The value targets R = Â + V.
    pub returns: &'a [f64],
}

/// A2C's loss on `batch` and its gradients, **added** into `g_pi` and `g_vf` (the layouts of
/// the networks' parameters): with N rows, dL/d ln π_i = −Â_i/N, dL/dH_i = −ent_coef/N,
/// dL/dV_i = vf_coef·2(V_i − R_i)/N. Returns the log with `grad_norm` 0 (not clipped here).
/// Generic over the scalar so that the gradient is checked in f64.
#[allow(clippy::too_many_arguments)]
pub fn loss_and_gradients<T: Scalar>(
    pi: &Mlp<T>,
    vf: &Mlp<T>,
    batch: Batch<'_, T>,
    ent_coef: f64,
    vf_coef: f64,
    tapes: &mut [Tape<T>; 2],
    g_pi: &mut [T],
    g_vf: &mut [T],
) -> UpdateLog {
    let n = batch.actions.len();
    assert!(
        n > 0 && batch.advantages.len() == n && batch.returns.len() == n,
        "a2c_vec: batch shapes"
    );
    let k = pi.outputs();
    let logits = pi.forward(batch.obs, n, &mut tapes[0]).to_vec();
    let values = vf.forward(batch.obs, n, &mut tapes[1]).to_vec();
    let inv = 1.0 / n as f64;
    let mut dlogits = vec![T::ZERO; n * k];
    let mut dvalues = vec![T::ZERO; n];
    let (mut policy_loss, mut entropy, mut value_loss) = (0.0, 0.0, 0.0);
    for i in 0..n {
        let (row, a, adv) = (
            &logits[i * k..(i + 1) * k],
            batch.actions[i],
            batch.advantages[i],
        );
        let (lp, h) = HEAD.log_prob_entropy(row, a);
        policy_loss -= adv * lp * inv;
        entropy += h * inv;
        HEAD.backward(
            row,
            a,
            -adv * inv,
            -ent_coef * inv,
            &mut dlogits[i * k..(i + 1) * k],
        );
        let d = values[i].to_f64() - batch.returns[i];
        value_loss += d * d * inv;
        dvalues[i] = T::from_f64(vf_coef * 2.0 * d * inv);
    }
    pi.backward(&mut tapes[0], &dlogits, g_pi, None);
    vf.backward(&mut tapes[1], &dvalues, g_vf, None);
    UpdateLog {
        policy_loss,
        value_loss,
        entropy,
        loss: policy_loss - ent_coef * entropy + vf_coef * value_loss,
        grad_norm: 0.0,
    }
}

/// One rollout's storage, step-major (`[step][env]`), as SB3's `RolloutBuffer` before it
/// flattens.
#[derive(Debug, Clone, Default)]
struct Buffer {
    obs: Vec<f32>,
    actions: Vec<usize>,
    rewards: Vec<f32>,
    dones: Vec<bool>,
    values: Vec<f32>,
    advantages: Vec<f64>,
    returns: Vec<f64>,
}

/// The vectorised A2C learner with its environments and normaliser (see the module docs).
#[derive(Debug)]
pub struct A2cVec<E> {
    cfg: A2cVecConfig,
    /// Policy network `obs → hidden… → n_actions` logits.
    pub pi: Mlp<f32>,
    /// Value network `obs → hidden… → 1`.
    pub vf: Mlp<f32>,
    opt_pi: RmsProp,
    opt_vf: RmsProp,
    envs: VecEnvs<E>,
    action_rng: Rng,
    buf: Buffer,
    g_pi: Vec<f32>,
    g_vf: Vec<f32>,
    tapes: [Tape<f32>; 2],
}

impl A2cVec<MountainCar> {
    /// A learner on `cfg.n_envs` MountainCar-v0 envs (200-step limit) from `seed`.
    pub fn mountain_car(cfg: A2cVecConfig, seed: u64) -> Result<Self> {
        let envs = (0..cfg.n_envs).map(|_| MountainCar::new()).collect();
        Self::new(cfg, envs, seed)
    }
}

impl<E> A2cVec<E>
where
    E: Env<Action = usize>,
    E::Obs: AsRef<[f32]>,
{
    /// A learner over `envs` (exactly `cfg.n_envs`, a discrete action space) with all
    /// randomness derived from `seed`; resets every env and the normaliser, as SB3's
    /// `_setup_learn` does (the reset observations enter the observation statistics).
    pub fn new(cfg: A2cVecConfig, envs: Vec<E>, seed: u64) -> Result<Self> {
        cfg.validate()?;
        if envs.len() != cfg.n_envs {
            return Err(Error::InvalidConfig {
                field: "envs",
                reason: format!("n_envs is {}, got {} envs", cfg.n_envs, envs.len()),
            });
        }
        let n_actions = match envs[0].action_space() {
            Space::Discrete { n } if n > 0 => n,
            other => {
                return Err(Error::InvalidConfig {
                    field: "action space",
                    reason: format!("A2C here needs a Discrete space, got {other:?}"),
                });
            }
        };
        let envs = VecEnvs::new(envs, seed, cfg.normalize())?;
        let obs_dim = envs.obs_dim;
        let sizes = |out: usize| {
            let mut s = vec![obs_dim];
            s.extend_from_slice(&cfg.hidden);
            s.push(out);
            s
        };
        let gains = |head: f64| {
            let mut g = vec![std::f64::consts::SQRT_2; cfg.hidden.len()];
            g.push(head);
            g
        };
        let mut init = rng::stream(seed, "init");
        let (tanh, id) = (Activation::Tanh, Activation::Identity);
        let pi = Mlp::orthogonal(&sizes(n_actions), tanh, id, &gains(0.01), &mut init)?
            .with_accumulate(Accumulate::Fused);
        let vf = Mlp::orthogonal(&sizes(1), tanh, id, &gains(1.0), &mut init)?
            .with_accumulate(Accumulate::Fused);
        let rms = RmsPropConfig {
            alpha: cfg.rmsprop_alpha,
            eps: cfg.rmsprop_eps,
            ..RmsPropConfig::rmsprop(cfg.learning_rate)
        };
        Ok(A2cVec {
            opt_pi: RmsProp::new(pi.n_params(), rms)?,
            opt_vf: RmsProp::new(vf.n_params(), rms)?,
            g_pi: vec![0.0; pi.n_params()],
            g_vf: vec![0.0; vf.n_params()],
            action_rng: rng::stream(seed, "action"),
            cfg,
            pi,
            vf,
            envs,
            buf: Buffer::default(),
            tapes: [Tape::new(), Tape::new()],
        })
    }

    /// The settings.
    pub fn config(&self) -> &A2cVecConfig {
        &self.cfg
    }

    /// Env steps taken so far, summed over envs.
    pub fn timesteps(&self) -> u64 {
        self.envs.timesteps
    }

    /// Training episodes finished so far, and how many of them terminated (reached the goal).
    pub fn episodes(&self) -> (u64, u64) {
        let f = &self.envs.finished;
        (
            f.len() as u64,
            f.iter().filter(|e| e.terminated).count() as u64,
        )
    }

    /// Every training episode finished so far, in the order they finished (within one step,
    /// in env order): what SB3's `Monitor` wrappers record, with the step count at the end.
    pub fn finished_episodes(&self) -> &[FinishedEpisode] {
        &self.envs.finished
    }

    /// The normaliser (its statistics as training left them).
    pub fn normalizer(&self) -> &VecNormalize {
        &self.envs.norm
    }

    /// The last rollout's scaled rewards (with the timeout bootstraps), step-major.
    pub fn rollout_rewards(&self) -> &[f32] {
        &self.buf.rewards
    }

    /// The last rollout's done flags, step-major.
    pub fn rollout_dones(&self) -> &[bool] {
        &self.buf.dones
    }

    /// The last rollout's observations as the policy saw them, step-major.
    pub fn rollout_obs(&self) -> &[f32] {
        &self.buf.obs
    }

    /// The gradients of the last [`A2cVec::compute_gradients`] (after clipping): policy, value.
    pub fn gradients(&self) -> (&[f32], &[f32]) {
        (&self.g_pi, &self.g_vf)
    }

    /// V of one normalised observation (the timeout bootstrap's value, which the tests check).
    #[cfg(test)]
    fn value_of(&self, obs: &[f32], tape: &mut Tape<f32>) -> f32 {
        self.vf.forward(obs, 1, tape)[0]
    }

    /// Collects one rollout of `n_steps` per env and computes its advantages and returns
    /// (SB3's `collect_rollouts` through `VecNormalize` over a `DummyVecEnv`, [`VecEnvs`]).
    pub fn collect_rollout(&mut self) -> Result<()> {
        let (n, m) = (self.cfg.n_steps, self.cfg.n_envs);
        let k = self.pi.outputs();
        let gamma = self.cfg.gamma as f32;
        for v in [
            &mut self.buf.obs,
            &mut self.buf.rewards,
            &mut self.buf.values,
        ] {
            v.clear();
        }
        self.buf.actions.clear();
        self.buf.dones.clear();
        let (mut pi_tape, mut vf_tape, mut one) = (Tape::new(), Tape::new(), Tape::new());
        for _ in 0..n {
            let logits = self.pi.forward(&self.envs.last_obs, m, &mut pi_tape);
            let values = self.vf.forward(&self.envs.last_obs, m, &mut vf_tape);
            self.buf.obs.extend_from_slice(&self.envs.last_obs);
            self.buf.values.extend_from_slice(values);
            for e in 0..m {
                let a = HEAD.sample(&logits[e * k..(e + 1) * k], &mut self.action_rng);
                self.buf.actions.push(a);
            }
            let actions = &self.buf.actions[self.buf.actions.len() - m..];
            let vf = &self.vf;
            self.envs.step(
                |e| actions[e],
                gamma,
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
            self.cfg.gamma,
            self.cfg.gae_lambda,
            &mut b.advantages,
            &mut b.returns,
        )
    }

    /// The gradients of A2C's loss on the last rollout, clipped to the global norm
    /// `max_grad_norm` ([`A2cVec::gradients`]); `train` steps the optimisers with them.
    pub fn compute_gradients(&mut self) -> Result<UpdateLog> {
        self.g_pi.fill(0.0);
        self.g_vf.fill(0.0);
        let batch = Batch {
            obs: &self.buf.obs,
            actions: &self.buf.actions,
            advantages: &self.buf.advantages,
            returns: &self.buf.returns,
        };
        let mut log = loss_and_gradients(
            &self.pi,
            &self.vf,
            batch,
            self.cfg.ent_coef,
            self.cfg.vf_coef,
            &mut self.tapes,
            &mut self.g_pi,
            &mut self.g_vf,
        );
        if !log.loss.is_finite() {
            return Err(Error::NonFinite {
                what: "A2C loss".into(),
                step: self.envs.timesteps,
            });
        }
        log.grad_norm = clip_grad_norm_by(
            &mut [&mut self.g_pi, &mut self.g_vf],
            self.cfg.max_grad_norm,
            SquareSum::Interleaved,
        )?;
        Ok(log)
    }

    /// SB3's `A2C.train`: one clipped RMSprop step on the last rollout.
    pub fn train(&mut self) -> Result<UpdateLog> {
        let log = self.compute_gradients()?;
        self.opt_pi.step(self.pi.params_mut(), &self.g_pi)?;
        self.opt_vf.step(self.vf.params_mut(), &self.g_vf)?;
        Ok(log)
    }

    /// SB3's `learn`: rollouts and updates until at least `total_timesteps` env steps;
    /// `on_update` sees the step count and each update's log.
    pub fn learn(&mut self, mut on_update: impl FnMut(u64, &UpdateLog)) -> Result<()> {
        if self.cfg.total_timesteps == 0 {
            return Err(Error::InvalidConfig {
                field: "total_timesteps",
                reason: "must be > 0".into(),
            });
        }
        while self.envs.timesteps < self.cfg.total_timesteps {
            self.collect_rollout()?;
            let log = self.train()?;
            on_update(self.envs.timesteps, &log);
        }
        Ok(())
    }

    /// Greedy evaluation on `env`: `episodes` episodes, each reset from `rng` in turn, taking
    /// the argmax of the logits on observations normalised with the frozen statistics (the
    /// zoo's `training=False`). Returns the steps of each episode and whether it terminated.
    /// With a fresh [`MountainCar`] and a section's `eval-env` stream this plays the same
    /// start states as [`crate::deep::a2c::A2c::evaluate`].
    pub fn evaluate<F>(
        &self,
        env: &mut F,
        episodes: usize,
        rng: &mut Rng,
    ) -> Result<Vec<(u32, bool)>>
    where
        F: Env<Action = usize, Obs = E::Obs>,
    {
        let mut tape = Tape::new();
        let mut x = vec![0.0f32; self.envs.obs_dim];
        let mut out = Vec::with_capacity(episodes);
        for _ in 0..episodes {
            let mut obs = env.reset(rng)?;
            let mut steps = 0u32;
            loop {
                self.envs.norm.normalize_obs(obs.as_ref(), &mut x);
                let a = argmax(self.pi.forward(&x, 1, &mut tape));
                let step = env.step(a)?;
                steps += 1;
                if step.done() {
                    out.push((steps, step.terminated));
                    break;
                }
                obs = step.obs;
            }
        }
        Ok(out)
    }
}

#[cfg(test)]
mod tests;
