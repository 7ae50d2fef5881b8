//! Exploration strategies for the k-armed bandit (13.9.1), all with sample-average estimates:
//! the chapter's two (ε-greedy with ε decayed geometrically after every pull; softmax with the
//! temperature τ_t = τ₀ / ln(t + 1)), and two the chapter names without code: UCB1 and Gaussian
//! Thompson sampling. Also the Lai–Robbins constant for Gaussian arms.

use crate::mdp::dp::argmax;
use crate::rng::{Rng, standard_normal};
use crate::{Error, Result};
use rand::RngExt;

/// Which strategy, with its parameters.
///
/// Serialized as `{"strategy": <name>, <parameters>...}`, with the [`Strategy::name`] names.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(tag = "strategy")]
pub enum Strategy {
    /// ε-greedy starting at `epsilon`, multiplied by `decay` after every pull (the chapter:
    /// 0.1 and 0.995).
    #[serde(rename = "epsilon_greedy")]
    EpsilonGreedy {
        /// Initial ε ∈ [0, 1].
        epsilon: f64,
        /// Factor applied after every pull, in (0, 1].
        decay: f64,
    },
    /// Softmax over the estimates with τ_t = `tau0` / ln(t + 1) at pull t = 1, 2, … (the
    /// chapter: τ₀ = 5).
    #[serde(rename = "softmax")]
    Softmax {
        /// Initial temperature scale τ₀ > 0.
        tau0: f64,
    },
    /// UCB1: every arm once, then argmax Q + c·sqrt(2 ln t / N).
    #[serde(rename = "ucb1")]
    Ucb1 {
        /// Exploration scale c > 0 (1 is Auer et al.'s UCB1).
        c: f64,
    },
    /// Thompson sampling for unit-variance Gaussian arms with a N(0, `prior_var`) prior on each
    /// mean: sample each posterior, pull the argmax.
    #[serde(rename = "thompson")]
    GaussianThompson {
        /// Prior variance of each arm's mean, > 0.
        prior_var: f64,
    },
}

impl Strategy {
    /// The four strategies of 13.9.1 at their settings, the chapter's two first: ε-greedy (ε 0.1
    /// decayed by 0.995 per pull) and softmax (τ₀ 5), then UCB1 (c 1) and Gaussian Thompson
    /// sampling (prior variance 1).
    pub fn chapter() -> [Strategy; 4] {
        [
            Strategy::EpsilonGreedy {
                epsilon: 0.1,
                decay: 0.995,
            },
            Strategy::Softmax { tau0: 5.0 },
            Strategy::Ucb1 { c: 1.0 },
            Strategy::GaussianThompson { prior_var: 1.0 },
        ]
    }

    /// A short name for files and legends.
    pub fn name(&self) -> &'static str {
        match self {
            Strategy::EpsilonGreedy { .. } => "epsilon_greedy",
            Strategy::Softmax { .. } => "softmax",
            Strategy::Ucb1 { .. } => "ucb1",
            Strategy::GaussianThompson { .. } => "thompson",
        }
    }

    /// The name readers know the strategy by, for figure legends.
    pub fn label(&self) -> &'static str {
        match self {
            Strategy::EpsilonGreedy { .. } => "ε-greedy",
            Strategy::Softmax { .. } => "softmax (Boltzmann)",
            Strategy::Ucb1 { .. } => "UCB1",
            Strategy::GaussianThompson { .. } => "Thompson sampling",
        }
    }

    /// Fails on parameters outside their ranges.
    pub fn validate(&self) -> Result<()> {
        let bad = |field: &'static str, reason: String| Err(Error::InvalidConfig { field, reason });
        match *self {
            Strategy::EpsilonGreedy { epsilon, decay } => {
                if !(0.0..=1.0).contains(&epsilon) {
                    return bad("epsilon", format!("{epsilon} is outside [0, 1]"));
                }
                if !(decay > 0.0 && decay <= 1.0) {
                    return bad("decay", format!("{decay} is outside (0, 1]"));
                }
            }
            Strategy::Softmax { tau0 } if !(tau0 > 0.0 && tau0.is_finite()) => {
                return bad("tau0", format!("{tau0} must be positive"));
            }
            Strategy::Ucb1 { c } if !(c > 0.0 && c.is_finite()) => {
                return bad("c", format!("{c} must be positive"));
            }
            Strategy::GaussianThompson { prior_var }
                if !(prior_var > 0.0 && prior_var.is_finite()) =>
            {
                return bad("prior_var", format!("{prior_var} must be positive"));
            }
            _ => {}
        }
        Ok(())
    }
}

/// A learner's state: sample-average estimates and pull counts, plus the decaying ε.
#[derive(Debug, Clone)]
pub struct Learner {
    strategy: Strategy,
    /// Sample-average estimate of each arm's mean (0 before its first pull).
    pub q: Vec<f64>,
    /// Pulls of each arm.
    pub counts: Vec<u64>,
    sums: Vec<f64>,
    epsilon: f64,
    /// Scratch space for per-arm scores (softmax weights, UCB indices, posterior samples).
    probs: Vec<f64>,
}

impl Learner {
    /// A fresh learner for `arms` arms.
    pub fn new(strategy: Strategy, arms: usize) -> Result<Self> {
        strategy.validate()?;
        let epsilon = match strategy {
            Strategy::EpsilonGreedy { epsilon, .. } => epsilon,
            _ => 0.0,
        };
        Ok(Learner {
            strategy,
            q: vec![0.0; arms],
            counts: vec![0; arms],
            sums: vec![0.0; arms],
            epsilon,
            probs: vec![0.0; arms],
        })
    }

    // ANCHOR: bandit_select
    /// The arm to pull at pull number `t` (1-based).
    pub fn select(&mut self, t: u64, rng: &mut Rng) -> usize {
        let k = self.q.len();
        match self.strategy {
            Strategy::EpsilonGreedy { decay, .. } => {
                let arm = if rng.random::<f64>() < self.epsilon {
                    rng.random_range(0..k)
                } else {
                    argmax(&self.q)
                };
                self.epsilon *= decay;
                arm
            }
            Strategy::Softmax { tau0 } => {
                let tau = tau0 / crate::math::ln(t as f64 + 1.0);
                // The chapter's exp(Q/τ)/Σexp(Q/τ) without the max shift; the estimates stay
                // small here, so no overflow, and the shift would change the rounding.
                let mut total = 0.0;
                for (p, &q) in self.probs.iter_mut().zip(&self.q) {
                    *p = crate::math::exp(q / tau);
                    total += *p;
                }
                let u = rng.random::<f64>() * total;
                let mut acc = 0.0;
                for (a, &p) in self.probs.iter().enumerate() {
                    acc += p;
                    if u < acc {
                        return a;
                    }
                }
                k - 1
            }
            // ANCHOR: ucb1
            Strategy::Ucb1 { c } => {
                if let Some(a) = self.counts.iter().position(|&n| n == 0) {
                    return a;
                }
                let log_t = crate::math::ln(t as f64);
                for a in 0..k {
                    self.probs[a] = self.q[a] + c * (2.0 * log_t / self.counts[a] as f64).sqrt();
                }
                argmax(&self.probs)
            }
            // ANCHOR_END: ucb1
            Strategy::GaussianThompson { prior_var } => {
                for a in 0..k {
                    let precision = 1.0 / prior_var + self.counts[a] as f64;
                    self.probs[a] =
                        self.sums[a] / precision + standard_normal(rng) / precision.sqrt();
                }
                argmax(&self.probs)
            }
        }
    }
    // ANCHOR_END: bandit_select

    /// Records `reward` from `arm` (incremental sample average, as the chapter).
    pub fn update(&mut self, arm: usize, reward: f64) {
        self.counts[arm] += 1;
        self.sums[arm] += reward;
        self.q[arm] += (reward - self.q[arm]) / self.counts[arm] as f64;
    }
}

/// The Lai–Robbins constant for unit-variance Gaussian arms: Σ over suboptimal arms of
/// Δ_a / KL(μ_a ‖ μ*) = Σ 2 / Δ_a. Any consistent strategy's expected regret is at least
/// (C − o(1)) ln t as t → ∞.
pub fn lai_robbins_constant(means: &[f64]) -> f64 {
    let best = means.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    means
        .iter()
        .filter(|&&m| m < best)
        .map(|&m| 2.0 / (best - m))
        .sum()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_strategy_serializes_under_its_file_name() {
        let all = Strategy::chapter();
        for s in all {
            let v = serde_json::to_value(s).unwrap();
            assert_eq!(v["strategy"], s.name(), "{v}");
        }
        // Four different strategies, so every name is one file's.
        let mut names: Vec<&str> = all.iter().map(Strategy::name).collect();
        names.sort_unstable();
        names.dedup();
        assert_eq!(names.len(), 4);
    }

    #[test]
    fn lai_robbins_constant_of_the_chapters_arms() {
        let c = lai_robbins_constant(&[0.1, 0.5, 0.9, 0.3, 0.7]);
        assert!((c - (2.0 / 0.8 + 2.0 / 0.4 + 2.0 / 0.6 + 2.0 / 0.2)).abs() < 1e-12);
    }

    #[test]
    fn softmax_matches_its_probabilities() {
        let mut l = Learner::new(Strategy::Softmax { tau0: 5.0 }, 2).unwrap();
        l.q = vec![0.0, 1.0];
        let mut rng = crate::rng::stream(3, "t");
        let t = 9; // τ = 5 / ln 10
        let n = 50_000;
        let ones = (0..n).filter(|_| l.select(t, &mut rng) == 1).count() as f64 / n as f64;
        let tau = 5.0 / (10f64).ln();
        let p1 = 1.0 / (1.0 + (-1.0 / tau).exp());
        assert!((ones - p1).abs() < 0.01, "{ones} vs {p1}");
    }

    #[test]
    fn epsilon_decays_after_every_pull_and_ucb_tries_every_arm_first() {
        let mut l = Learner::new(
            Strategy::EpsilonGreedy {
                epsilon: 0.1,
                decay: 0.5,
            },
            3,
        )
        .unwrap();
        let mut rng = crate::rng::stream(0, "t");
        l.select(1, &mut rng);
        l.select(2, &mut rng);
        assert_eq!(l.epsilon, 0.025);
        let mut u = Learner::new(Strategy::Ucb1 { c: 1.0 }, 3).unwrap();
        let arms: Vec<usize> = (1..=3)
            .map(|t| {
                let a = u.select(t, &mut rng);
                u.update(a, 0.0);
                a
            })
            .collect();
        assert_eq!(arms, vec![0, 1, 2]);
        assert!(Learner::new(Strategy::Softmax { tau0: 0.0 }, 3).is_err());
    }
}
