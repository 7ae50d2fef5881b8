//! `MountainCar-v0`, faithful to Gymnasium 1.2.3 (`gymnasium.envs.classic_control.mountain_car`).
//!
//! An under-powered car in a valley must rock back and forth to reach the flag on the right hill.
//!
//! - **Actions**: `Discrete(3)`: 0 accelerate left, 1 do nothing, 2 accelerate right.
//! - **Observation**: `Box(2)` float32 `[position, velocity]`, position in [−1.2, 0.6],
//!   velocity in [−0.07, 0.07], the round-to-nearest float32 of the f64 state.
//! - **Reward**: −1 for every step.
//! - **Start state**: position uniform in [−0.6, −0.4), velocity 0.
//! - **Termination**: position ≥ 0.5 and velocity ≥ 0 (the goal).
//! - **Truncation**: 200 steps (`gym.make`'s `TimeLimit`), switchable off.
//! - **Dynamics**: `v += (a − 1)·0.001 + cos(3p)·(−0.0025)`, the two terms summed before they are
//!   added to v; v clipped to ±0.07; `p += v` clipped to [−1.2, 0.6]; at the left wall
//!   (p = −1.2) a negative velocity becomes 0 (an inelastic wall). The goal is not a wall: p
//!   clips at 0.6.

use super::{Env, Space, Step, TimeLimit, check_discrete, env_error};
use crate::Result;
use crate::math;
use crate::rng::Rng;
use rand::RngExt;

const ID: &str = "MountainCar-v0";
/// Left end of the track (m), an inelastic wall.
pub const MIN_POSITION: f64 = -1.2;
/// Right end of the track (m).
pub const MAX_POSITION: f64 = 0.6;
/// Largest speed; the velocity is clipped to ±this.
pub const MAX_SPEED: f64 = 0.07;
/// Position of the flag.
pub const GOAL_POSITION: f64 = 0.5;
const FORCE: f64 = 0.001;
const GRAVITY: f64 = 0.0025;
/// `gym.make("MountainCar-v0")`'s `max_episode_steps`.
pub const MAX_EPISODE_STEPS: u32 = 200;

/// The full f64 state (`env.unwrapped.state`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MountainCarState {
    /// Position in [−1.2, 0.6].
    pub position: f64,
    /// Velocity in [−0.07, 0.07].
    pub velocity: f64,
}

impl MountainCarState {
    fn obs(self) -> [f32; 2] {
        [self.position as f32, self.velocity as f32]
    }
}

/// `MountainCar-v0` with its 200-step time limit (see the module docs for the spec).
#[derive(Debug, Clone)]
pub struct MountainCar {
    state: MountainCarState,
    limit: TimeLimit,
}

impl Default for MountainCar {
    fn default() -> Self {
        Self::new()
    }
}

impl MountainCar {
    /// A new environment with the registered 200-step limit; call `reset` before stepping.
    pub fn new() -> Self {
        MountainCar {
            state: MountainCarState {
                position: -0.5,
                velocity: 0.0,
            },
            limit: TimeLimit::new(Some(MAX_EPISODE_STEPS)),
        }
    }

    /// One step of the physics from `s` with `action` (0, 1 or 2): the next state and whether
    /// it is the goal.
    pub fn dynamics(s: MountainCarState, action: usize) -> (MountainCarState, bool) {
        let push = (action as f64 - 1.0) * FORCE;
        let mut velocity = s.velocity + (push + math::cos(3.0 * s.position) * (-GRAVITY));
        velocity = velocity.clamp(-MAX_SPEED, MAX_SPEED);
        let position = (s.position + velocity).clamp(MIN_POSITION, MAX_POSITION);
        if position == MIN_POSITION && velocity < 0.0 {
            velocity = 0.0;
        }
        let terminated = position >= GOAL_POSITION && velocity >= 0.0;
        (MountainCarState { position, velocity }, terminated)
    }
}

impl Env for MountainCar {
    type Obs = [f32; 2];
    type Action = usize;
    type State = MountainCarState;

    fn id(&self) -> &'static str {
        ID
    }

    fn action_space(&self) -> Space {
        Space::Discrete { n: 3 }
    }

    fn observation_space(&self) -> Space {
        Space::Box {
            low: vec![MIN_POSITION as f32, -MAX_SPEED as f32],
            high: vec![MAX_POSITION as f32, MAX_SPEED as f32],
        }
    }

    fn reset(&mut self, rng: &mut Rng) -> Result<[f32; 2]> {
        let position = -0.6 + (-0.4 - -0.6) * rng.random::<f64>();
        self.state = MountainCarState {
            position,
            velocity: 0.0,
        };
        self.limit.restart();
        Ok(self.state.obs())
    }

    fn step(&mut self, action: usize) -> Result<Step<[f32; 2]>> {
        check_discrete(ID, action, 3)?;
        self.limit.check(ID)?;
        crate::cost::add_elements(crate::cost::Elementwise::MountainCarStep, 1);
        let (next, terminated) = Self::dynamics(self.state, action);
        self.state = next;
        let truncated = self.limit.advance(terminated);
        Ok(Step {
            obs: self.state.obs(),
            reward: -1.0,
            terminated,
            truncated,
        })
    }

    fn state(&self) -> MountainCarState {
        self.state
    }

    fn set_state(&mut self, state: MountainCarState) -> Result<[f32; 2]> {
        let ok = (MIN_POSITION..=MAX_POSITION).contains(&state.position)
            && (-MAX_SPEED..=MAX_SPEED).contains(&state.velocity);
        if !ok {
            return Err(env_error(
                ID,
                format!(
                    "state {state:?} outside position [{MIN_POSITION}, {MAX_POSITION}] × \
                     velocity [−{MAX_SPEED}, {MAX_SPEED}]"
                ),
            ));
        }
        self.state = state;
        self.limit.restart();
        Ok(self.state.obs())
    }

    fn time_limit(&self) -> &TimeLimit {
        &self.limit
    }

    fn time_limit_mut(&mut self) -> &mut TimeLimit {
        &mut self.limit
    }
}
