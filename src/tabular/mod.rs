//! Tabular model-free learning: an action-value table, ε-greedy selection with the chapter's
//! tie-breaking, and the one-step TD updates (Q-learning, SARSA); the episode loops built on
//! them ([`control`]), every-visit Monte-Carlo control ([`mc`]) and TD prediction with
//! eligibility traces on random-walk chains ([`td`]).

pub mod control;
pub mod mc;
pub mod td;

use crate::rng::Rng;
use crate::{Error, Result};
use rand::RngExt;

/// Action values Q(s, a) for `n_states` × `n_actions`, stored row by row, initialised to 0.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct QTable {
    n_actions: usize,
    values: Vec<f64>,
}

impl QTable {
    /// A table of zeros.
    pub fn new(n_states: usize, n_actions: usize) -> Self {
        QTable {
            n_actions,
            values: vec![0.0; n_states * n_actions],
        }
    }

    /// Number of states.
    pub fn n_states(&self) -> usize {
        self.values.len() / self.n_actions
    }

    /// Number of actions.
    pub fn n_actions(&self) -> usize {
        self.n_actions
    }

    /// Q(s, ·).
    #[inline]
    pub fn row(&self, s: usize) -> &[f64] {
        &self.values[s * self.n_actions..(s + 1) * self.n_actions]
    }

    /// Q(s, a).
    #[inline]
    pub fn get(&self, s: usize, a: usize) -> f64 {
        self.values[s * self.n_actions + a]
    }

    /// Mutable Q(s, a).
    #[inline]
    pub fn get_mut(&mut self, s: usize, a: usize) -> &mut f64 {
        &mut self.values[s * self.n_actions + a]
    }

    /// The greedy action in `s`: the lowest index among the maxima (`np.argmax`).
    #[inline]
    pub fn greedy(&self, s: usize) -> usize {
        crate::mdp::dp::argmax(self.row(s))
    }

    /// max_a Q(s, a).
    #[inline]
    pub fn max(&self, s: usize) -> f64 {
        self.row(s)
            .iter()
            .copied()
            .fold(f64::NEG_INFINITY, f64::max)
    }

    /// The greedy policy in every state.
    pub fn greedy_policy(&self) -> Vec<usize> {
        (0..self.n_states()).map(|s| self.greedy(s)).collect()
    }

    /// Whether every action value of `s` is still exactly 0 (never updated away from the
    /// initial table, so its greedy action is an untouched tie).
    pub fn untouched(&self, s: usize) -> bool {
        self.row(s).iter().all(|&q| q == 0.0)
    }

    // ANCHOR: q_learning_update
    #[allow(clippy::too_many_arguments)]
    /// Q-learning: Q(s,a) += α [r + γ max_a' Q(s',a') − Q(s,a)], with no bootstrap when the
    /// transition terminated. Fails if the update makes Q non-finite.
    pub fn q_learning_update(
        &mut self,
        s: usize,
        a: usize,
        r: f64,
        s2: usize,
        terminated: bool,
        alpha: f64,
        gamma: f64,
    ) -> Result<()> {
        let target = if terminated {
            r
        } else {
            r + gamma * self.max(s2)
        };
        self.td_update(s, a, target, alpha)
    }
    // ANCHOR_END: q_learning_update

    // ANCHOR: sarsa_update
    /// SARSA: Q(s,a) += α [r + γ Q(s',a') − Q(s,a)], with no bootstrap when terminated.
    #[allow(clippy::too_many_arguments)]
    pub fn sarsa_update(
        &mut self,
        s: usize,
        a: usize,
        r: f64,
        s2: usize,
        a2: usize,
        terminated: bool,
        alpha: f64,
        gamma: f64,
    ) -> Result<()> {
        let target = if terminated {
            r
        } else {
            r + gamma * self.get(s2, a2)
        };
        self.td_update(s, a, target, alpha)
    }
    // ANCHOR_END: sarsa_update

    /// Q(s,a) += α (target − Q(s,a)).
    #[inline]
    pub fn td_update(&mut self, s: usize, a: usize, target: f64, alpha: f64) -> Result<()> {
        let q = self.get_mut(s, a);
        *q += alpha * (target - *q);
        if q.is_finite() {
            Ok(())
        } else {
            Err(Error::NonFinite {
                what: format!("Q({s}, {a})"),
                step: 0,
            })
        }
    }
}

// ANCHOR: epsilon_greedy
/// ε-greedy as the chapter writes it: with probability ε a uniformly random action (which may
/// be the greedy one), otherwise the greedy action with ties to the lowest index. One uniform
/// draw decides, a second picks the random action.
#[inline]
pub fn epsilon_greedy(q: &QTable, s: usize, epsilon: f64, rng: &mut Rng) -> usize {
    if rng.random::<f64>() < epsilon {
        rng.random_range(0..q.n_actions())
    } else {
        q.greedy(s)
    }
}
// ANCHOR_END: epsilon_greedy

/// Checks a learning rate α ∈ (0, 1], discount γ ∈ [0, 1] and exploration ε ∈ [0, 1].
pub fn validate(alpha: f64, gamma: f64, epsilon: f64) -> Result<()> {
    let bad = |field: &'static str, v: f64, range: &str| Error::InvalidConfig {
        field,
        reason: format!("{v} is outside {range}"),
    };
    if !(alpha > 0.0 && alpha <= 1.0) {
        return Err(bad("alpha", alpha, "(0, 1]"));
    }
    if !(0.0..=1.0).contains(&gamma) {
        return Err(bad("gamma", gamma, "[0, 1]"));
    }
    if !(0.0..=1.0).contains(&epsilon) {
        return Err(bad("epsilon", epsilon, "[0, 1]"));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn updates_follow_the_td_rules() {
        let mut q = QTable::new(2, 2);
        *q.get_mut(1, 1) = 4.0;
        q.q_learning_update(0, 0, 1.0, 1, false, 0.5, 0.5).unwrap();
        assert_eq!(q.get(0, 0), 0.5 * (1.0 + 0.5 * 4.0));
        q.sarsa_update(0, 1, 1.0, 1, 0, false, 0.5, 0.5).unwrap();
        assert_eq!(q.get(0, 1), 0.5);
        q.q_learning_update(0, 1, 2.0, 1, true, 1.0, 0.9).unwrap();
        assert_eq!(q.get(0, 1), 2.0);
        assert_eq!(q.greedy(0), 1);
        assert!(!q.untouched(1) && QTable::new(1, 3).untouched(0));
    }

    #[test]
    fn epsilon_greedy_explores_at_the_stated_rate() {
        let mut q = QTable::new(1, 4);
        *q.get_mut(0, 2) = 1.0;
        let mut rng = crate::rng::stream(0, "test");
        let n = 40_000;
        let greedy = (0..n)
            .filter(|_| epsilon_greedy(&q, 0, 0.2, &mut rng) == 2)
            .count();
        // P(greedy) = 1 − ε + ε/4 = 0.85; 4 standard errors is about 0.007.
        let p = greedy as f64 / n as f64;
        assert!((p - 0.85).abs() < 0.007, "{p}");
        assert!(validate(0.0, 0.9, 0.1).is_err() && validate(0.5, 1.1, 0.1).is_err());
    }
}
