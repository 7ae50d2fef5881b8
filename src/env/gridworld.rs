//! Deterministic gridworlds with clipped moves, as the chapter's dynamic-programming example
//! (13.4/13.5) uses: a 3x3 grid, states 0..8 row-major, goal 8 (+1 on entering), hole 4 (−1 on
//! entering), −0.01 for every other transition, both 4 and 8 terminal. Also generated larger
//! grids of the same kind, for benchmarks.

use crate::Result;
use crate::mdp::{TabularMdp, Transition};

/// Action indices of the chapter's gridworld: 0 up, 1 down, 2 left, 3 right.
pub const ACTION_NAMES: [&str; 4] = ["up", "down", "left", "right"];

/// The chapter's literal `next_state[s, a]` table for the 3x3 grid, which is authoritative;
/// [`Gridworld::chapter`] reproduces it in every non-terminal state.
pub const CHAPTER_NEXT_STATE: [[usize; 4]; 9] = [
    [0, 3, 0, 1],
    [1, 4, 0, 2],
    [2, 5, 1, 2],
    [0, 6, 3, 4],
    [4, 7, 3, 5],
    [2, 8, 4, 5],
    [3, 6, 6, 7],
    [4, 7, 6, 8],
    [5, 8, 7, 8],
];

/// A rows × cols grid; moves that would leave the grid leave the agent where it is.
#[derive(Debug, Clone, PartialEq)]
pub struct Gridworld {
    /// Number of rows (row 0 at the top).
    pub rows: usize,
    /// Number of columns.
    pub cols: usize,
    /// Goal state (terminal); entering it pays `goal_reward`.
    pub goal: usize,
    /// Hole states (terminal); entering one pays `hole_reward`.
    pub holes: Vec<usize>,
    /// Reward of every other transition.
    pub step_reward: f64,
    /// Reward for entering the goal.
    pub goal_reward: f64,
    /// Reward for entering a hole.
    pub hole_reward: f64,
}

impl Gridworld {
    /// The chapter's 3x3 grid (goal 8, hole 4, rewards +1 / −1 / −0.01).
    pub fn chapter() -> Self {
        Gridworld {
            rows: 3,
            cols: 3,
            goal: 8,
            holes: vec![4],
            step_reward: -0.01,
            goal_reward: 1.0,
            hole_reward: -1.0,
        }
    }

    /// An n × n grid for benchmarks: goal in the bottom-right corner, a hole every 7th cell on
    /// the anti-diagonal band so that values are not trivially monotone.
    pub fn generated(n: usize) -> Self {
        let holes = (0..n * n)
            .filter(|&s| s != 0 && s != n * n - 1 && (s / n + s % n) % 7 == 3 && s % 3 == 0)
            .collect();
        Gridworld {
            rows: n,
            cols: n,
            goal: n * n - 1,
            holes,
            ..Self::chapter()
        }
    }

    /// Number of states.
    pub fn n_states(&self) -> usize {
        self.rows * self.cols
    }

    /// The state reached by `action` from `state` (clipped at the edges).
    pub fn next_state(&self, state: usize, action: usize) -> usize {
        let (r, c) = (state / self.cols, state % self.cols);
        let (r, c) = match action {
            0 => (r.saturating_sub(1), c),
            1 => ((r + 1).min(self.rows - 1), c),
            2 => (r, c.saturating_sub(1)),
            _ => (r, (c + 1).min(self.cols - 1)),
        };
        r * self.cols + c
    }

    /// Whether `s` is the goal or a hole.
    pub fn is_terminal(&self, s: usize) -> bool {
        s == self.goal || self.holes.contains(&s)
    }

    /// The reward for a transition into `next` (the chapter's `rewards[s, a]`).
    pub fn reward_into(&self, next: usize) -> f64 {
        if next == self.goal {
            self.goal_reward
        } else if self.holes.contains(&next) {
            self.hole_reward
        } else {
            self.step_reward
        }
    }

    /// The grid as a [`TabularMdp`]: deterministic transitions, terminal goal and holes.
    pub fn to_mdp(&self) -> Result<TabularMdp> {
        let n = self.n_states();
        let mut terminal = vec![false; n];
        terminal[self.goal] = true;
        for &h in &self.holes {
            terminal[h] = true;
        }
        let term = terminal.clone();
        TabularMdp::from_fn(n, 4, terminal, |s, a| {
            let next = self.next_state(s, a);
            // The same value as `reward_into(next)`, without its linear search of `holes`
            // (quadratic in the grid's size for the 10^6-state grids of benches/dp.rs).
            let reward = if next == self.goal {
                self.goal_reward
            } else if term[next] {
                self.hole_reward
            } else {
                self.step_reward
            };
            vec![Transition {
                prob: 1.0,
                next,
                reward,
                done: term[next],
            }]
        })
    }
}

/// A [`Gridworld`] behind the [`Env`](super::Env) interface: the chapter's 3x3 grid
/// ([`GridworldEnv::chapter`]) or any other.
///
/// - **Actions**: `Discrete(4)`: 0 up (row − 1), 1 down, 2 left, 3 right, clipped at the edges.
/// - **Observation**: `Discrete(rows·cols)`, `row * cols + col`, row 0 at the top.
/// - **Reward**: the grid's reward for the entered cell (chapter: +1 goal 8, −1 hole 4, −0.01
///   otherwise).
/// - **Start state**: `start` (0 unless set).
/// - **Termination**: entering the goal or a hole. **Truncation**: none unless a limit is set.
#[derive(Debug, Clone)]
pub struct GridworldEnv {
    /// The grid.
    pub grid: Gridworld,
    /// The start state of every episode.
    pub start: usize,
    state: usize,
    limit: super::TimeLimit,
}

impl GridworldEnv {
    /// `grid` starting from `start`; fails if `start` is not a cell of the grid.
    pub fn new(grid: Gridworld, start: usize) -> Result<Self> {
        if start >= grid.n_states() {
            return Err(super::env_error(
                "Gridworld",
                format!("start {start} outside {} states", grid.n_states()),
            ));
        }
        Ok(GridworldEnv {
            grid,
            start,
            state: start,
            limit: super::TimeLimit::new(None),
        })
    }

    /// The chapter's 3x3 grid, starting in state 0.
    pub fn chapter() -> Self {
        GridworldEnv {
            grid: Gridworld::chapter(),
            start: 0,
            state: 0,
            limit: super::TimeLimit::new(None),
        }
    }
}

impl super::Env for GridworldEnv {
    type Obs = usize;
    type Action = usize;
    type State = usize;

    fn id(&self) -> &'static str {
        "Gridworld"
    }

    fn action_space(&self) -> super::Space {
        super::Space::Discrete { n: 4 }
    }

    fn observation_space(&self) -> super::Space {
        super::Space::Discrete {
            n: self.grid.n_states(),
        }
    }

    fn reset(&mut self, _rng: &mut crate::rng::Rng) -> Result<usize> {
        self.state = self.start;
        self.limit.restart();
        Ok(self.state)
    }

    fn step(&mut self, action: usize) -> Result<super::Step<usize>> {
        super::check_discrete("Gridworld", action, 4)?;
        self.limit.check("Gridworld")?;
        let next = self.grid.next_state(self.state, action);
        let terminated = self.grid.is_terminal(next);
        self.state = next;
        let truncated = self.limit.advance(terminated);
        Ok(super::Step {
            obs: next,
            reward: self.grid.reward_into(next),
            terminated,
            truncated,
        })
    }

    fn state(&self) -> usize {
        self.state
    }

    fn set_state(&mut self, state: usize) -> Result<usize> {
        if state >= self.grid.n_states() {
            return Err(super::env_error(
                "Gridworld",
                format!("state {state} outside {} states", self.grid.n_states()),
            ));
        }
        self.state = state;
        self.limit.restart();
        Ok(state)
    }

    fn time_limit(&self) -> &super::TimeLimit {
        &self.limit
    }

    fn time_limit_mut(&mut self) -> &mut super::TimeLimit {
        &mut self.limit
    }
}

/// The chapter's 5x5 reward-shaping grid (13.9.3), with its own conventions.
///
/// - **Actions**: `Discrete(4)`: 0 up (y + 1), 1 down (y − 1), 2 left (x − 1), 3 right (x + 1),
///   clipped at the edges.
/// - **Observation**: `Discrete(25)`, `x * 5 + y` (the chapter's `Q[x, y]` layout).
/// - **Reward**: +1 for reaching the goal (4, 4), −1 for every other step.
/// - **Start state**: (0, 0). **Termination**: reaching the goal. **Truncation**: none unless set.
#[derive(Debug, Clone)]
pub struct ShapingGrid {
    state: usize,
    limit: super::TimeLimit,
}

impl Default for ShapingGrid {
    fn default() -> Self {
        Self::new()
    }
}

impl ShapingGrid {
    /// Side length.
    pub const SIZE: usize = 5;
    /// The goal, (4, 4).
    pub const GOAL: usize = 24;

    /// A new environment; call `reset` before stepping.
    pub fn new() -> Self {
        ShapingGrid {
            state: 0,
            limit: super::TimeLimit::new(None),
        }
    }

    /// The deterministic outcome of `action` from `state`: next state, reward, terminated.
    pub fn transition(state: usize, action: usize) -> (usize, f64, bool) {
        let n = Self::SIZE;
        let (x, y) = (state / n, state % n);
        let (x, y) = match action {
            0 => (x, (y + 1).min(n - 1)),
            1 => (x, y.saturating_sub(1)),
            2 => (x.saturating_sub(1), y),
            _ => ((x + 1).min(n - 1), y),
        };
        let next = x * n + y;
        let goal = next == Self::GOAL;
        (next, if goal { 1.0 } else { -1.0 }, goal)
    }

    /// The model view: 25 states, 4 actions, the goal terminal.
    pub fn to_mdp() -> Result<TabularMdp> {
        let mut terminal = vec![false; 25];
        terminal[Self::GOAL] = true;
        TabularMdp::from_fn(25, 4, terminal, |s, a| {
            let (next, reward, done) = Self::transition(s, a);
            vec![Transition {
                prob: 1.0,
                next,
                reward,
                done,
            }]
        })
    }
}

impl super::Env for ShapingGrid {
    type Obs = usize;
    type Action = usize;
    type State = usize;

    fn id(&self) -> &'static str {
        "ShapingGrid5x5"
    }

    fn action_space(&self) -> super::Space {
        super::Space::Discrete { n: 4 }
    }

    fn observation_space(&self) -> super::Space {
        super::Space::Discrete { n: 25 }
    }

    fn reset(&mut self, _rng: &mut crate::rng::Rng) -> Result<usize> {
        self.state = 0;
        self.limit.restart();
        Ok(0)
    }

    fn step(&mut self, action: usize) -> Result<super::Step<usize>> {
        super::check_discrete("ShapingGrid5x5", action, 4)?;
        self.limit.check("ShapingGrid5x5")?;
        let (next, reward, terminated) = Self::transition(self.state, action);
        self.state = next;
        let truncated = self.limit.advance(terminated);
        Ok(super::Step {
            obs: next,
            reward,
            terminated,
            truncated,
        })
    }

    fn state(&self) -> usize {
        self.state
    }

    fn set_state(&mut self, state: usize) -> Result<usize> {
        if state >= 25 {
            return Err(super::env_error(
                "ShapingGrid5x5",
                format!("state {state} outside Discrete(25)"),
            ));
        }
        self.state = state;
        self.limit.restart();
        Ok(state)
    }

    fn time_limit(&self) -> &super::TimeLimit {
        &self.limit
    }

    fn time_limit_mut(&mut self) -> &mut super::TimeLimit {
        &mut self.limit
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn chapter_grid_matches_the_chapters_table() {
        // The chapter's row for the hole (4) says "up stays in 4" where clipping would give 1;
        // the hole is terminal, so no transition out of it is ever used, and only the rows of
        // non-terminal states have to agree.
        let g = Gridworld::chapter();
        assert_eq!(CHAPTER_NEXT_STATE[4][0], 4);
        for (s, row) in CHAPTER_NEXT_STATE
            .iter()
            .enumerate()
            .filter(|(s, _)| !g.is_terminal(*s))
        {
            for (a, &next) in row.iter().enumerate() {
                assert_eq!(g.next_state(s, a), next, "state {s} action {a}");
            }
        }
    }
}
