//! Deep reinforcement-learning agents built on [`crate::nn`]: DQN with its Double and Dueling
//! variants ([`dqn`]).

pub mod dqn;
