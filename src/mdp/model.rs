//! The model P(s′, r | s, a) of a finite MDP, stored flat for fast sweeps.

use crate::{Error, Result};

/// One outcome of taking an action: with probability `prob` the environment moves to `next`,
/// pays `reward`, and (if `done`) the episode ends there, so nothing is bootstrapped after it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Transition {
    /// Probability of this outcome, in (0, 1].
    pub prob: f64,
    /// Next state index.
    pub next: usize,
    /// Reward received on this transition.
    pub reward: f64,
    /// Whether the episode terminates on this transition.
    pub done: bool,
}

/// A finite MDP: `n_states` × `n_actions`, each pair with a list of [`Transition`]s whose
/// probabilities sum to 1. States marked `terminal` are absorbing with value 0; DP skips them.
#[derive(Debug, Clone, PartialEq)]
pub struct TabularMdp {
    n_states: usize,
    n_actions: usize,
    offsets: Vec<usize>,
    transitions: Vec<Transition>,
    terminal: Vec<bool>,
}

impl TabularMdp {
    /// Builds the model by asking `outcomes(s, a)` for every non-terminal pair. Fails if a
    /// probability is outside (0, 1], the probabilities of a pair do not sum to 1 (within
    /// 1e-9), a next state is out of range, or a reward is not finite.
    pub fn from_fn(
        n_states: usize,
        n_actions: usize,
        terminal: Vec<bool>,
        mut outcomes: impl FnMut(usize, usize) -> Vec<Transition>,
    ) -> Result<Self> {
        if terminal.len() != n_states {
            return Err(Error::InvalidConfig {
                field: "terminal",
                reason: format!("{} flags for {n_states} states", terminal.len()),
            });
        }
        let mut offsets = Vec::with_capacity(n_states * n_actions + 1);
        let mut transitions = Vec::new();
        offsets.push(0);
        for s in 0..n_states {
            for a in 0..n_actions {
                if !terminal[s] {
                    let ts = outcomes(s, a);
                    let total: f64 = ts.iter().map(|t| t.prob).sum();
                    let bad = ts.iter().find(|t| {
                        !(t.prob > 0.0 && t.prob <= 1.0)
                            || t.next >= n_states
                            || !t.reward.is_finite()
                    });
                    if let Some(t) = bad {
                        return Err(Error::InvalidConfig {
                            field: "transition",
                            reason: format!("state {s}, action {a}: {t:?}"),
                        });
                    }
                    if (total - 1.0).abs() > 1e-9 {
                        return Err(Error::InvalidConfig {
                            field: "transition",
                            reason: format!("state {s}, action {a}: probabilities sum to {total}"),
                        });
                    }
                    transitions.extend(ts);
                }
                offsets.push(transitions.len());
            }
        }
        Ok(TabularMdp {
            n_states,
            n_actions,
            offsets,
            transitions,
            terminal,
        })
    }

    /// Number of states.
    pub fn n_states(&self) -> usize {
        self.n_states
    }

    /// Number of actions (the same in every state).
    pub fn n_actions(&self) -> usize {
        self.n_actions
    }

    /// Bytes of the model's arrays (transition offsets, transitions, terminal flags): what one
    /// full value-iteration sweep must stream from memory besides the value vector, used to
    /// compare sweep speed with the machine's memory bandwidth.
    pub fn model_bytes(&self) -> usize {
        self.offsets.len() * std::mem::size_of::<usize>()
            + self.transitions.len() * std::mem::size_of::<Transition>()
            + self.terminal.len() * std::mem::size_of::<bool>()
    }

    /// Whether `s` is an absorbing terminal state.
    pub fn is_terminal(&self, s: usize) -> bool {
        self.terminal[s]
    }

    /// The outcomes of action `a` in state `s` (empty for terminal states).
    #[inline]
    pub fn transitions(&self, s: usize, a: usize) -> &[Transition] {
        let i = s * self.n_actions + a;
        &self.transitions[self.offsets[i]..self.offsets[i + 1]]
    }

    /// The one-step lookahead Σ p·(r + γ·V(s′)), with nothing bootstrapped after a terminating
    /// transition. For a deterministic transition this is exactly `r + γ·V(s′)` in floating
    /// point, as the chapter's code computes it.
    #[inline]
    pub fn q_value(&self, s: usize, a: usize, v: &[f64], gamma: f64) -> f64 {
        let mut q = 0.0;
        for t in self.transitions(s, a) {
            let target = if t.done {
                t.reward
            } else {
                t.reward + gamma * v[t.next]
            };
            q += t.prob * target;
        }
        q
    }

    /// The non-terminal states some policy reaches from `starts` (the starts included unless
    /// terminal), by any transition that does not end the episode.
    pub fn reachable(&self, starts: Vec<usize>) -> Vec<bool> {
        let mut seen = vec![false; self.n_states];
        let mut stack = starts;
        while let Some(s) = stack.pop() {
            if seen[s] || self.is_terminal(s) {
                continue;
            }
            seen[s] = true;
            for a in 0..self.n_actions {
                for t in self.transitions(s, a) {
                    if !t.done && !seen[t.next] {
                        stack.push(t.next);
                    }
                }
            }
        }
        seen
    }
}
