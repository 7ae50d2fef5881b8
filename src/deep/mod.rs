//! Deep reinforcement-learning agents and their building blocks, on [`crate::nn`]:
//!
//! - [`baselines`]: trivial policies (uniformly random, each constant action) evaluated under
//!   a section's own protocol;
//! - [`dqn`]: DQN with its Double and Dueling variants;
//! - [`dqn_loop`]: the chapter's DQN training loop on CartPole-v1 and its greedy evaluation;
//! - [`dqn_steps`]: a DQN loop counted in environment steps, in the published implementations'
//!   shape (stable-baselines3's rollouts, CleanRL's per-step training);
//! - [`gae`]: generalised advantage estimation over a rollout with `done` flags;
//! - [`running_norm`]: the chapter's running mean/variance observation normaliser;
//! - [`reinforce`]: REINFORCE with a learned baseline on Pendulum-v1 (13.8.2);
//! - [`a2c`]: the chapter's one-episode advantage actor-critic on MountainCar-v0 (13.8.3).
//! - [`a2c_vec`]: A2C with stable-baselines3's semantics over vectorised envs (n-step
//!   rollouts, timeout bootstrap, one clipped RMSprop step per rollout), behind
//!   [`vec_normalize`];
//! - [`a2c_sde`]: the same A2C with gSDE exploration on Pendulum-v1's torque, as
//!   rl-baselines3-zoo's A2C setting for Pendulum-v1 uses it;
//! - [`vec_envs`]: stable-baselines3's `DummyVecEnv` behind `VecNormalize`, stepped as its
//!   rollouts step them (shared by [`a2c_vec`] and [`a2c_sde`]);
//! - [`vec_normalize`]: stable-baselines3's `VecNormalize` (running observation statistics and
//!   reward scaling by the discounted return's deviation);
//! - [`ppo`]: PPO with stable-baselines3 2.9.2's semantics (clipped surrogate, GAE with
//!   timeout bootstrapping, 4 envs in lockstep).

pub mod a2c;
pub mod a2c_sde;
pub mod a2c_vec;
pub mod baselines;
pub mod dqn;
pub mod dqn_loop;
pub mod dqn_steps;
pub mod gae;
pub mod ppo;
pub mod reinforce;
pub mod running_norm;
pub mod vec_envs;
pub mod vec_normalize;
