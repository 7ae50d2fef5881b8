//! Deep reinforcement-learning agents and their building blocks, on [`crate::nn`]:
//!
//! - [`dqn`]: DQN with its Double and Dueling variants;
//! - [`gae`]: generalised advantage estimation over a rollout with `done` flags;
//! - [`running_norm`]: the chapter's running mean/variance observation normaliser.

pub mod dqn;
pub mod gae;
pub mod running_norm;
