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
//!
//! # Where each part lives
//!
//! The files follow stable-baselines3's seams, one job each:
//!
//! - `config`: [`PpoConfig`], the hyperparameters with SB3's names and defaults (`ppo/ppo.py`);
//! - `policy`: [`ActorCritic`], the networks and their initialisation (`common/policies.py`);
//! - `learner`: [`Ppo`], the learner's state, its construction and the `learn` loop
//!   (`common/on_policy_algorithm.py`);
//! - `rollout`: stepping the envs for one rollout, [`RolloutLog`] (`collect_rollouts`);
//! - `buffer`: the rollout's storage and its GAE (`common/buffers.py`, `RolloutBuffer`);
//! - `monitor`: the finished episodes' returns behind `ep_rew_mean` (`common/monitor.py` and
//!   the algorithm's `ep_info_buffer`);
//! - `update`: the clipped-objective epochs, [`UpdateLog`] and [`clipped_surrogate`]
//!   (`PPO.train`);
//! - `evaluation`: [`EvalProtocol`], [`evaluate`] and [`evaluate_with`] (any policy), the deterministic evaluation
//!   (`common/evaluation.py`, and the chapter's own loop).
//!
//! [`SquareSum::Interleaved`]: crate::nn::SquareSum::Interleaved
//! [`Accumulate::Fused`]: crate::nn::kernels::Accumulate::Fused

mod buffer;
mod config;
mod evaluation;
mod learner;
mod monitor;
mod policy;
mod rollout;
mod update;

pub use config::{EP_INFO_WINDOW, PpoConfig};
pub use evaluation::{EvalProtocol, evaluate, evaluate_with};
pub use learner::Ppo;
pub use policy::{ActorCritic, HIDDEN_GAIN, POLICY_HEAD_GAIN, VALUE_HEAD_GAIN};
pub use rollout::RolloutLog;
pub use update::{ADVANTAGE_EPS, UpdateLog, clipped_surrogate};

#[cfg(test)]
mod tests;
