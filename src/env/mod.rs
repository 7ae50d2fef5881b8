//! Environments: the chapter's own gridworlds, and Gymnasium-faithful ports.

pub mod gridworld;
