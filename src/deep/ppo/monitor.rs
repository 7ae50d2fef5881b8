//! The finished episodes behind `ep_rew_mean`, with the semantics of stable-baselines3's
//! `Monitor` (each episode's undiscounted return, rounded to 6 decimals) and of the algorithm's
//! `ep_info_buffer` (the last [`EP_INFO_WINDOW`] of them).

use super::config::EP_INFO_WINDOW;
use std::collections::VecDeque;

/// Python's `round(x, 6)` up to the last bit (Monitor rounds episode returns so).
pub(super) fn round6(x: f64) -> f64 {
    (x * 1e6).round() / 1e6
}

/// Each env's return so far in its current episode, and the returns of the last finished ones.
#[derive(Debug, Clone)]
pub(super) struct Monitor {
    /// Per env, the f64 sum of the env's rewards in the episode under way.
    running: Vec<f64>,
    /// Rounded returns of the last ≤ [`EP_INFO_WINDOW`] finished episodes, oldest first.
    window: VecDeque<f64>,
    /// Episodes finished so far, over all envs.
    episodes: u64,
}

impl Monitor {
    /// No episode finished yet in any of `n_envs` envs.
    pub(super) fn new(n_envs: usize) -> Self {
        Monitor {
            running: vec![0.0; n_envs],
            window: VecDeque::with_capacity(EP_INFO_WINDOW),
            episodes: 0,
        }
    }

    /// Env `e` received `reward` (the env's own f64, before the rollout stores it as f32).
    pub(super) fn reward(&mut self, e: usize, reward: f64) {
        self.running[e] += reward;
    }

    /// Env `e`'s episode ended: its rounded return enters the window, whose oldest return
    /// leaves once the window is full.
    pub(super) fn episode_end(&mut self, e: usize) {
        self.window.push_back(round6(self.running[e]));
        if self.window.len() > EP_INFO_WINDOW {
            self.window.pop_front();
        }
        self.running[e] = 0.0;
        self.episodes += 1;
    }

    /// Episodes finished so far.
    pub(super) fn episodes(&self) -> u64 {
        self.episodes
    }

    /// The window's returns, oldest first.
    pub(super) fn recent(&self) -> impl Iterator<Item = f64> + '_ {
        self.window.iter().copied()
    }

    /// SB3's `ep_rew_mean`: the mean of the window's returns, `None` before the first episode.
    pub(super) fn ep_rew_mean(&self) -> Option<f64> {
        if self.window.is_empty() {
            None
        } else {
            Some(self.window.iter().sum::<f64>() / self.window.len() as f64)
        }
    }
}
