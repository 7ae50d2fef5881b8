//! `Taxi-v3`, faithful to Gymnasium 1.2.3 (`gymnasium.envs.toy_text.taxi`, registered with
//! `is_rainy=False`, `fickle_passenger=False`: deterministic).
//!
//! A taxi on a 5 × 5 grid with walls picks up a passenger at one of four depots and drops them
//! at another.
//!
//! ```text
//! +---------+
//! |R: | : :G|
//! | : | : : |
//! | : : : : |
//! | | : | : |
//! |Y| : |B: |
//! +---------+
//! ```
//!
//! - **Actions**: `Discrete(6)`: 0 south (row + 1), 1 north, 2 east, 3 west, 4 pickup,
//!   5 dropoff. Moving into a wall or off the grid leaves the taxi in place (−1).
//! - **Observation**: `Discrete(500)`, `((row * 5 + col) * 5 + passenger) * 4 + destination`;
//!   depots 0 R (0, 0), 1 G (0, 4), 2 Y (4, 0), 3 B (4, 3); passenger 4 means in the taxi.
//! - **Reward**: −1 per step; +20 for dropping the passenger at the destination; −10 for a
//!   pickup where the passenger is not, or a dropoff that is illegal (passenger not in the taxi,
//!   or taxi not at a depot). Dropping the passenger at a *wrong* depot is legal: −1, the
//!   passenger waits at that depot.
//! - **Start state**: uniform over the 300 states with the passenger at a depot other than the
//!   destination.
//! - **Termination**: the successful dropoff (the state then has passenger = destination).
//! - **Truncation**: 200 steps (`gym.make`'s `TimeLimit`), switchable off.

use super::{Env, Space, Step, TimeLimit, check_discrete, env_error};
use crate::Result;
use crate::mdp::{TabularMdp, Transition};
use crate::rng::Rng;
use rand::RngExt;

const ID: &str = "Taxi-v3";
/// Number of states.
pub const N_STATES: usize = 500;
/// Number of actions.
pub const N_ACTIONS: usize = 6;
/// The depots R, G, Y, B as (row, col).
pub const DEPOTS: [(usize, usize); 4] = [(0, 0), (0, 4), (4, 0), (4, 3)];
/// `gym.make("Taxi-v3")`'s `max_episode_steps`.
pub const MAX_EPISODE_STEPS: u32 = 200;

const MAP: [&[u8; 11]; 7] = [
    b"+---------+",
    b"|R: | : :G|",
    b"| : | : : |",
    b"| : : : : |",
    b"| | : | : |",
    b"|Y| : |B: |",
    b"+---------+",
];

/// A decoded Taxi state.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct TaxiState {
    /// Taxi row, 0..5 (0 at the top).
    pub row: usize,
    /// Taxi column, 0..5.
    pub col: usize,
    /// Passenger location: depot 0..4, or 4 in the taxi.
    pub passenger: usize,
    /// Destination depot, 0..4.
    pub destination: usize,
}

/// Encodes a state; fails if a field is out of range.
pub fn encode(s: TaxiState) -> Result<usize> {
    if s.row >= 5 || s.col >= 5 || s.passenger >= 5 || s.destination >= 4 {
        return Err(env_error(ID, format!("{s:?} out of range")));
    }
    Ok(encode_raw(s))
}

// `transition` keeps every field in range, so its results need no check.
fn encode_raw(s: TaxiState) -> usize {
    ((s.row * 5 + s.col) * 5 + s.passenger) * 4 + s.destination
}

fn decode_raw(i: usize) -> TaxiState {
    TaxiState {
        destination: i % 4,
        passenger: (i / 4) % 5,
        col: (i / 20) % 5,
        row: (i / 100) % 5,
    }
}

/// Decodes a state index; fails unless it is below 500.
pub fn decode(i: usize) -> Result<TaxiState> {
    if i >= N_STATES {
        return Err(env_error(ID, format!("state {i} outside Discrete(500)")));
    }
    Ok(decode_raw(i))
}

/// The deterministic outcome of `action` (< 6) in state `s`: next state, reward, terminated.
pub fn transition(s: TaxiState, action: usize) -> (TaxiState, f64, bool) {
    let mut n = s;
    let mut reward = -1.0;
    let mut terminated = false;
    let taxi = (s.row, s.col);
    match action {
        0 => n.row = (s.row + 1).min(4),
        1 => n.row = s.row.saturating_sub(1),
        2 if MAP[1 + s.row][2 * s.col + 2] == b':' => n.col = (s.col + 1).min(4),
        3 if MAP[1 + s.row][2 * s.col] == b':' => n.col = s.col.saturating_sub(1),
        4 => {
            if s.passenger < 4 && taxi == DEPOTS[s.passenger] {
                n.passenger = 4;
            } else {
                reward = -10.0;
            }
        }
        5 => {
            let depot = DEPOTS.iter().position(|&d| d == taxi);
            match depot {
                Some(d) if s.passenger == 4 && d == s.destination => {
                    n.passenger = d;
                    reward = 20.0;
                    terminated = true;
                }
                Some(d) if s.passenger == 4 => n.passenger = d,
                _ => reward = -10.0,
            }
        }
        // East or west into a wall.
        _ => {}
    }
    (n, reward, terminated)
}

/// `Taxi-v3` with its 200-step time limit (see the module docs for the spec).
#[derive(Debug, Clone)]
pub struct Taxi {
    state: usize,
    limit: TimeLimit,
}

impl Default for Taxi {
    fn default() -> Self {
        Self::new()
    }
}

impl Taxi {
    /// A new environment with the registered 200-step limit; call `reset` before stepping.
    pub fn new() -> Self {
        Taxi {
            state: 0,
            limit: TimeLimit::new(Some(MAX_EPISODE_STEPS)),
        }
    }

    /// The 300 possible start states, in increasing order.
    pub fn start_states() -> Vec<usize> {
        (0..N_STATES)
            .filter(|&i| {
                let s = (i % 4, (i / 4) % 5);
                s.1 < 4 && s.1 != s.0
            })
            .collect()
    }

    /// The model view: 500 states, 6 actions; the states with the passenger delivered
    /// (passenger = destination) are terminal, as they are reached only by the final dropoff.
    pub fn to_mdp() -> Result<TabularMdp> {
        let terminal = (0..N_STATES).map(|i| (i / 4) % 5 == i % 4).collect();
        TabularMdp::from_fn(N_STATES, N_ACTIONS, terminal, |s, a| {
            let (next, reward, done) = transition(decode_raw(s), a);
            vec![Transition {
                prob: 1.0,
                next: encode_raw(next),
                reward,
                done,
            }]
        })
    }
}

impl Env for Taxi {
    type Obs = usize;
    type Action = usize;
    type State = usize;

    fn id(&self) -> &'static str {
        ID
    }

    fn action_space(&self) -> Space {
        Space::Discrete { n: N_ACTIONS }
    }

    fn observation_space(&self) -> Space {
        Space::Discrete { n: N_STATES }
    }

    fn reset(&mut self, rng: &mut Rng) -> Result<usize> {
        // The k-th start state in index order, k uniform over the 300.
        let k = rng.random_range(0..300usize);
        let mut seen = 0;
        for i in 0..N_STATES {
            let (dest, pass) = (i % 4, (i / 4) % 5);
            if pass < 4 && pass != dest {
                if seen == k {
                    self.state = i;
                    break;
                }
                seen += 1;
            }
        }
        self.limit.restart();
        Ok(self.state)
    }

    fn step(&mut self, action: usize) -> Result<Step<usize>> {
        check_discrete(ID, action, N_ACTIONS)?;
        self.limit.check(ID)?;
        let (next, reward, terminated) = transition(decode_raw(self.state), action);
        self.state = encode_raw(next);
        let truncated = self.limit.advance(terminated);
        Ok(Step {
            obs: self.state,
            reward,
            terminated,
            truncated,
        })
    }

    fn state(&self) -> usize {
        self.state
    }

    /// Any of the 500 states is accepted, as Gymnasium's transition table has rows for all.
    fn set_state(&mut self, state: usize) -> Result<usize> {
        decode(state)?;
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
