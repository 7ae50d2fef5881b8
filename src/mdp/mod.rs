//! Tabular Markov decision processes with a known model, and the dynamic-programming methods
//! that solve them: in-place policy evaluation, policy improvement, policy iteration and value
//! iteration ([`dp`]), and exact policy evaluation by a linear solve ([`exact`]).

pub mod dp;
pub mod exact;
mod model;

pub use model::{TabularMdp, Transition};
