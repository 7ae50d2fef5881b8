//! `CliffWalking-v1`, faithful to Gymnasium 1.2.3 (`gymnasium.envs.toy_text.cliffwalking`,
//! registered with `is_slippery=False`).
//!
//! A 4 × 12 grid; the agent walks from the bottom-left corner to the bottom-right corner along a
//! cliff.
//!
//! - **Actions**: `Discrete(4)`: 0 up, 1 right, 2 down, 3 left. Moves off the grid leave the
//!   agent in place.
//! - **Observation**: `Discrete(48)`, `row * 12 + col`, row 0 at the top.
//! - **Reward**: −1 per step; −100 for stepping into the cliff (row 3, columns 1..=10).
//! - **Start state**: 36, i.e. (3, 0).
//! - **Termination**: entering the goal 47, i.e. (3, 11). Falling into the cliff does **not**
//!   terminate: the agent is sent back to the start (observation 36) with −100.
//! - **Truncation**: none (`gym.make` adds no `TimeLimit`); an optional limit can be set.

use super::{Env, Space, Step, TimeLimit, check_discrete, env_error};
use crate::Result;
use crate::mdp::{TabularMdp, Transition};
use crate::rng::Rng;

const ID: &str = "CliffWalking-v1";
/// Grid rows.
pub const ROWS: usize = 4;
/// Grid columns.
pub const COLS: usize = 12;
/// Number of states.
pub const N_STATES: usize = ROWS * COLS;
/// The start state, (3, 0).
pub const START: usize = 36;
/// The goal state, (3, 11).
pub const GOAL: usize = 47;

/// Whether `(row, col)` is a cliff cell.
pub fn is_cliff(row: usize, col: usize) -> bool {
    row == ROWS - 1 && (1..COLS - 1).contains(&col)
}

/// The deterministic outcome of `action` in `state`: next state, reward, terminated.
pub fn transition(state: usize, action: usize) -> (usize, f64, bool) {
    let (row, col) = (state / COLS, state % COLS);
    let (row, col) = match action {
        0 => (row.saturating_sub(1), col),
        1 => (row, (col + 1).min(COLS - 1)),
        2 => ((row + 1).min(ROWS - 1), col),
        _ => (row, col.saturating_sub(1)),
    };
    if is_cliff(row, col) {
        (START, -100.0, false)
    } else {
        let next = row * COLS + col;
        (next, -1.0, next == GOAL)
    }
}

/// `CliffWalking-v1` (see the module docs for the spec).
#[derive(Debug, Clone)]
pub struct CliffWalking {
    state: usize,
    limit: TimeLimit,
}

impl Default for CliffWalking {
    fn default() -> Self {
        Self::new()
    }
}

impl CliffWalking {
    /// A new environment without a time limit (as registered); call `reset` before stepping.
    pub fn new() -> Self {
        CliffWalking {
            state: START,
            limit: TimeLimit::new(None),
        }
    }

    /// The model view: 48 states, 4 actions, the goal terminal.
    pub fn to_mdp() -> Result<TabularMdp> {
        let mut terminal = vec![false; N_STATES];
        terminal[GOAL] = true;
        TabularMdp::from_fn(N_STATES, 4, terminal, |s, a| {
            let (next, reward, done) = transition(s, a);
            vec![Transition {
                prob: 1.0,
                next,
                reward,
                done,
            }]
        })
    }
}

impl Env for CliffWalking {
    type Obs = usize;
    type Action = usize;
    type State = usize;

    fn id(&self) -> &'static str {
        ID
    }

    fn action_space(&self) -> Space {
        Space::Discrete { n: 4 }
    }

    fn observation_space(&self) -> Space {
        Space::Discrete { n: N_STATES }
    }

    fn reset(&mut self, _rng: &mut Rng) -> Result<usize> {
        self.state = START;
        self.limit.restart();
        Ok(self.state)
    }

    fn step(&mut self, action: usize) -> Result<Step<usize>> {
        check_discrete(ID, action, 4)?;
        self.limit.check(ID)?;
        let (next, reward, terminated) = transition(self.state, action);
        self.state = next;
        let truncated = self.limit.advance(terminated);
        Ok(Step {
            obs: next,
            reward,
            terminated,
            truncated,
        })
    }

    fn state(&self) -> usize {
        self.state
    }

    /// Any of the 48 cells is accepted, as Gymnasium's transition table has rows for all of
    /// them (the cliff cells and the goal included).
    fn set_state(&mut self, state: usize) -> Result<usize> {
        if state >= N_STATES {
            return Err(env_error(
                ID,
                format!("state {state} outside Discrete({N_STATES})"),
            ));
        }
        self.state = state;
        self.limit.restart();
        Ok(state)
    }

    fn time_limit(&self) -> &TimeLimit {
        &self.limit
    }

    fn time_limit_mut(&mut self) -> &mut TimeLimit {
        &mut self.limit
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn falling_returns_to_start_without_terminating() {
        assert_eq!(transition(START, 1), (START, -100.0, false));
        assert_eq!(transition(35, 2), (GOAL, -1.0, true));
        assert_eq!(transition(0, 0), (0, -1.0, false));
    }
}
