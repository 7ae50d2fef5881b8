//! TD prediction on random-walk chains (Sutton & Barto's examples 6.2 and 12.1): TD(0),
//! constant-α Monte Carlo, and online TD(λ) with accumulating eligibility traces.
//!
//! A chain has `n` non-terminal states 1..=n between terminals 0 and n + 1; an episode starts in
//! the middle and moves left or right with probability 1/2 each; only the terminal transitions
//! pay (`left_reward`, `right_reward`); γ = 1.

use crate::rng::Rng;
use crate::{Error, Result};
use rand::RngExt;

/// A random-walk chain.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RandomWalk {
    /// Number of non-terminal states (odd, so that there is a middle).
    pub n: usize,
    /// Reward on leaving through the left end.
    pub left_reward: f64,
    /// Reward on leaving through the right end.
    pub right_reward: f64,
}

/// One episode: the visited states (start first, the terminal last) and the final reward.
#[derive(Debug, Clone, PartialEq)]
pub struct Walk {
    /// States visited, 1..=n, then the terminal 0 or n + 1.
    pub states: Vec<usize>,
    /// The reward of the last transition (all others pay 0).
    pub reward: f64,
}

impl RandomWalk {
    /// Fails unless `n` is odd and at least 1.
    pub fn new(n: usize, left_reward: f64, right_reward: f64) -> Result<Self> {
        if n == 0 || n.is_multiple_of(2) {
            return Err(Error::InvalidConfig {
                field: "n",
                reason: format!("{n} states: an odd positive number is needed"),
            });
        }
        Ok(RandomWalk {
            n,
            left_reward,
            right_reward,
        })
    }

    /// The exact values V(1..=n) (index 0 is state 1): linear between the two rewards.
    pub fn true_values(&self) -> Vec<f64> {
        let m = (self.n + 1) as f64;
        (1..=self.n)
            .map(|i| self.left_reward + (self.right_reward - self.left_reward) * i as f64 / m)
            .collect()
    }

    /// Draws one episode.
    pub fn episode(&self, rng: &mut Rng) -> Walk {
        let mut s = self.n.div_ceil(2);
        let mut states = vec![s];
        while s != 0 && s != self.n + 1 {
            s = if rng.random::<bool>() { s + 1 } else { s - 1 };
            states.push(s);
        }
        let reward = if s == 0 {
            self.left_reward
        } else {
            self.right_reward
        };
        Walk { states, reward }
    }
}

fn reward_of(walk: &Walk, t: usize) -> f64 {
    if t + 2 == walk.states.len() {
        walk.reward
    } else {
        0.0
    }
}

// ANCHOR: td0
/// TD(0) on one episode: V(s) += α [r + V(s′) − V(s)], V of the terminals fixed at 0.
/// `v` has n + 2 entries (terminals included).
pub fn td0(v: &mut [f64], walk: &Walk, alpha: f64) {
    for t in 0..walk.states.len() - 1 {
        let (s, s2) = (walk.states[t], walk.states[t + 1]);
        v[s] += alpha * (reward_of(walk, t) + v[s2] - v[s]);
    }
}
// ANCHOR_END: td0

// ANCHOR: constant_alpha_mc
/// Constant-α every-visit Monte Carlo: V(s) += α [G − V(s)] after the episode (γ = 1, so G is
/// the final reward for every step).
pub fn constant_alpha_mc(v: &mut [f64], walk: &Walk, alpha: f64) {
    for &s in &walk.states[..walk.states.len() - 1] {
        v[s] += alpha * (walk.reward - v[s]);
    }
}
// ANCHOR_END: constant_alpha_mc

// ANCHOR: td_lambda
/// Online TD(λ) with accumulating traces, γ = 1: after every step δ = r + V(s′) − V(s),
/// e(s) ← e(s) + 1, V ← V + α δ e, e ← λ e. `e` is scratch of the same length as `v`.
pub fn td_lambda(v: &mut [f64], e: &mut [f64], walk: &Walk, alpha: f64, lambda: f64) {
    e.iter_mut().for_each(|x| *x = 0.0);
    let last = v.len() - 1;
    for t in 0..walk.states.len() - 1 {
        let (s, s2) = (walk.states[t], walk.states[t + 1]);
        let delta = reward_of(walk, t) + v[s2] - v[s];
        e[s] += 1.0;
        for i in 1..last {
            v[i] += alpha * delta * e[i];
            e[i] *= lambda;
        }
    }
}
// ANCHOR_END: td_lambda

/// RMS error of V(1..=n) against the true values.
pub fn rms(v: &[f64], truth: &[f64]) -> f64 {
    let n = truth.len();
    let ss: f64 = (0..n)
        .map(|i| (v[i + 1] - truth[i]) * (v[i + 1] - truth[i]))
        .sum();
    (ss / n as f64).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn walks_end_at_a_terminal_and_td_learns() {
        let w = RandomWalk::new(5, 0.0, 1.0).unwrap();
        assert_eq!(w.true_values()[2], 0.5);
        assert!(RandomWalk::new(4, 0.0, 1.0).is_err());
        let mut rng = crate::rng::stream(0, "walk");
        let mut v = vec![0.5; 7];
        (v[0], v[6]) = (0.0, 0.0);
        let before = rms(&v, &w.true_values());
        for _ in 0..200 {
            let ep = w.episode(&mut rng);
            assert!(matches!(ep.states.last(), Some(0) | Some(6)));
            td0(&mut v, &ep, 0.05);
        }
        assert!(rms(&v, &w.true_values()) < before);
        // λ = 0 is TD(0).
        let ep = w.episode(&mut rng);
        let (mut a, mut b, mut e) = (v.clone(), v.clone(), vec![0.0; 7]);
        td0(&mut a, &ep, 0.1);
        td_lambda(&mut b, &mut e, &ep, 0.1, 0.0);
        assert_eq!(a, b);
    }
}
