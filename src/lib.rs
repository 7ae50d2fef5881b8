//! rlbook: seeded, deterministic Rust reproductions of the experiments in a textbook chapter on
//! reinforcement-learning foundations ("Control IV – Reinforcement Learning Foundations").
//!
//! Every experiment is a [`reproductions`] module with the chapter's settings at its top and a
//! `run` that returns a [`report::Report`]; [`report::write`] turns a report into files under
//! `results/<id>/`. Randomness comes from [`rng`], transcendental functions from [`math`], so a
//! run gives the same bits on every machine.

pub mod bandit;
pub mod book;
pub mod cost;
pub mod deep;
pub mod env;
pub mod error;
pub mod fsx;
pub mod math;
pub mod mdp;
pub mod nn;
pub mod pages;
pub mod progress;
pub mod quiet;
pub mod report;
pub mod results;
pub mod rng;
pub mod section;
pub mod seeds;
pub mod stats;
pub mod tabular;

#[cfg(feature = "polars")]
pub mod frames;

#[path = "../reproductions/mod.rs"]
pub mod reproductions;

pub use error::{Error, Result};
