//! Every-visit Monte-Carlo control with ε-greedy exploration on Blackjack, as the chapter writes
//! it: a table Q[(player row, dealer card, usable ace), action] updated at the end of every
//! episode, backwards, with the incremental mean Q += (G − Q) / N.
//!
//! The chapter's table has 10 player rows for sums 12..=21 and indexes them with
//! `player_sum - 12`. Blackjack-v1 deals sums from 4 up, and NumPy reads a negative index from
//! the end, so the sums 4..=11 silently share the rows of 14..=21 ([`Indexing::Faithful`]).
//! [`Indexing::Corrected`] gives each of the sums 4..=21 its own row.

use crate::env::Env;
use crate::env::blackjack::{Blackjack, BlackjackObs};
use crate::rng::Rng;
use crate::{Error, Result};
use rand::RngExt;

/// How a player sum finds its row of the table.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum Indexing {
    /// The chapter's `player_sum - 12` into 10 rows with NumPy's wrap-around: 4..=11 alias
    /// 14..=21.
    Faithful,
    /// One row for each sum 4..=21.
    Corrected,
}

impl Indexing {
    /// Number of player rows of the table.
    pub fn rows(self) -> usize {
        match self {
            Indexing::Faithful => 10,
            Indexing::Corrected => 18,
        }
    }

    /// The row of a player sum in 4..=21 (the sums the player acts on).
    #[inline]
    pub fn row(self, player_sum: u8) -> usize {
        let s = i32::from(player_sum);
        match self {
            Indexing::Faithful => (s - 12).rem_euclid(10) as usize,
            Indexing::Corrected => (s - 4) as usize,
        }
    }
}

/// The Monte-Carlo control state: action values and visit counts.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct McControl {
    /// Row layout.
    pub indexing: Indexing,
    /// Q, flattened `((row * 10 + dealer - 1) * 2 + ace) * 2 + action`.
    pub q: Vec<f64>,
    /// Visit counts, same layout.
    pub counts: Vec<f64>,
    /// Updates written for player sums below 12 (in the faithful layout: into another sum's row).
    pub low_sum_updates: u64,
}

impl McControl {
    /// A zero table.
    pub fn new(indexing: Indexing) -> Self {
        let n = indexing.rows() * 10 * 2 * 2;
        McControl {
            indexing,
            q: vec![0.0; n],
            counts: vec![0.0; n],
            low_sum_updates: 0,
        }
    }

    /// The offset of Q(obs, 0).
    #[inline]
    pub fn base(&self, obs: BlackjackObs) -> usize {
        ((self.indexing.row(obs.player_sum) * 10 + usize::from(obs.dealer_showing - 1)) * 2
            + usize::from(obs.usable_ace))
            * 2
    }

    /// The greedy action (0 stick, 1 hit; stick on ties, as `np.argmax`).
    #[inline]
    pub fn greedy(&self, obs: BlackjackObs) -> usize {
        let b = self.base(obs);
        usize::from(self.q[b + 1] > self.q[b])
    }

    /// max_a Q(obs, a).
    pub fn value(&self, obs: BlackjackObs) -> f64 {
        let b = self.base(obs);
        self.q[b].max(self.q[b + 1])
    }

    // ANCHOR: mc_control_episode
    /// One episode: ε-greedy play (a uniform draw below ε explores, as `np.random.rand() <
    /// epsilon`), then every-visit updates backwards with discount γ. Returns the episode's
    /// return (Blackjack pays only at the end).
    pub fn episode(
        &mut self,
        env: &mut Blackjack,
        epsilon: f64,
        gamma: f64,
        env_rng: &mut Rng,
        policy_rng: &mut Rng,
        trajectory: &mut Vec<(BlackjackObs, usize, f64)>,
    ) -> Result<f64> {
        trajectory.clear();
        let mut obs = env.reset(env_rng)?;
        loop {
            let a = if policy_rng.random::<f64>() < epsilon {
                policy_rng.random_range(0..2usize)
            } else {
                self.greedy(obs)
            };
            let st = env.step(a)?;
            trajectory.push((obs, a, st.reward));
            obs = st.obs;
            if st.done() {
                break;
            }
            if trajectory.len() > 64 {
                return Err(Error::Env {
                    env: "Blackjack-v1",
                    reason: "episode longer than any blackjack hand".into(),
                });
            }
        }
        let ret: f64 = trajectory.iter().map(|t| t.2).sum();
        let mut g = 0.0;
        for &(o, a, r) in trajectory.iter().rev() {
            g = r + gamma * g;
            if o.player_sum < 12 {
                self.low_sum_updates += 1;
            }
            let i = self.base(o) + a;
            self.counts[i] += 1.0;
            self.q[i] += (g - self.q[i]) / self.counts[i];
        }
        Ok(ret)
    }
    // ANCHOR_END: mc_control_episode
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn faithful_rows_wrap_like_numpy() {
        assert_eq!(Indexing::Faithful.row(12), 0);
        assert_eq!(Indexing::Faithful.row(21), 9);
        assert_eq!(Indexing::Faithful.row(4), 2); // Q[-8] is Q[2]: sum 14's row
        assert_eq!(Indexing::Faithful.row(11), 9); // Q[-1] is sum 21's row
        assert_eq!(Indexing::Corrected.row(4), 0);
        assert_eq!(Indexing::Corrected.row(21), 17);
    }
}
