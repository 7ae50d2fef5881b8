//! `CartPole-v1`, faithful to Gymnasium 1.2.3 (`gymnasium.envs.classic_control.cartpole`).
//!
//! A pole is hinged on a cart that moves along a frictionless track; pushing the cart left or
//! right keeps the pole upright.
//!
//! - **Actions**: `Discrete(2)`: 0 pushes the cart left (force −10 N), 1 right (+10 N).
//! - **Observation**: `Box(4)` float32 `[x, x_dot, theta, theta_dot]` (m, m/s, rad, rad/s), the
//!   round-to-nearest float32 of the f64 state; bounds ±4.8, ±∞, ±0.418879 (24°), ±∞.
//! - **Reward**: +1 for every step, including the terminating one.
//! - **Start state**: every component uniform in [−0.05, 0.05).
//! - **Termination**: on the f64 state after the step, `x < −2.4 || x > 2.4 || theta < −12° ||
//!   theta > 12°` (strict inequalities; 12° is `12 * 2 * π / 360` rad).
//! - **Truncation**: 500 steps (`gym.make`'s `TimeLimit`), switchable off.
//! - **Dynamics**: explicit Euler with τ = 0.02 s, g = 9.8, cart 1.0 kg, pole 0.1 kg, half-length
//!   0.5 m, evaluated in Gymnasium's order of operations.

use super::{Env, Space, Step, TimeLimit, check_discrete, env_error};
use crate::Result;
use crate::math;
use crate::rng::Rng;
use rand::RngExt;

const ID: &str = "CartPole-v1";
const GRAVITY: f64 = 9.8;
const MASSCART: f64 = 1.0;
const MASSPOLE: f64 = 0.1;
// Gymnasium computes these from the masses at construction; the same sums, not literals, so the
// bits agree.
const TOTAL_MASS: f64 = MASSPOLE + MASSCART;
const LENGTH: f64 = 0.5;
const POLEMASS_LENGTH: f64 = MASSPOLE * LENGTH;
const FORCE_MAG: f64 = 10.0;
const TAU: f64 = 0.02;
/// The pole angle (rad) beyond which the episode terminates: 12°.
pub const THETA_THRESHOLD: f64 = 12.0 * 2.0 * std::f64::consts::PI / 360.0;
/// The cart position (m) beyond which the episode terminates.
pub const X_THRESHOLD: f64 = 2.4;
/// `gym.make("CartPole-v1")`'s `max_episode_steps`.
pub const MAX_EPISODE_STEPS: u32 = 500;

/// The full f64 state of the cart-pole (`env.unwrapped.state`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CartPoleState {
    /// Cart position (m).
    pub x: f64,
    /// Cart velocity (m/s).
    pub x_dot: f64,
    /// Pole angle from upright (rad), positive clockwise.
    pub theta: f64,
    /// Pole angular velocity (rad/s).
    pub theta_dot: f64,
}

impl CartPoleState {
    /// The state as `[x, x_dot, theta, theta_dot]`.
    pub fn to_array(self) -> [f64; 4] {
        [self.x, self.x_dot, self.theta, self.theta_dot]
    }

    /// The state from `[x, x_dot, theta, theta_dot]`.
    pub fn from_array(a: [f64; 4]) -> Self {
        CartPoleState {
            x: a[0],
            x_dot: a[1],
            theta: a[2],
            theta_dot: a[3],
        }
    }

    /// Whether this state is past a termination threshold (Gymnasium's test, strict).
    pub fn is_terminal(&self) -> bool {
        self.x < -X_THRESHOLD
            || self.x > X_THRESHOLD
            || self.theta < -THETA_THRESHOLD
            || self.theta > THETA_THRESHOLD
    }

    fn obs(self) -> [f32; 4] {
        [
            self.x as f32,
            self.x_dot as f32,
            self.theta as f32,
            self.theta_dot as f32,
        ]
    }
}

/// `CartPole-v1` with its 500-step time limit (see the module docs for the spec).
#[derive(Debug, Clone)]
pub struct CartPole {
    state: CartPoleState,
    limit: TimeLimit,
}

impl Default for CartPole {
    fn default() -> Self {
        Self::new()
    }
}

impl CartPole {
    /// A new environment with the registered 500-step limit; call `reset` before stepping.
    pub fn new() -> Self {
        CartPole {
            state: CartPoleState::from_array([0.0; 4]),
            limit: TimeLimit::new(Some(MAX_EPISODE_STEPS)),
        }
    }

    /// The physics of one step from `s` with `action` (0 or 1), without any bookkeeping.
    pub fn dynamics(s: CartPoleState, action: usize) -> CartPoleState {
        let force = if action == 1 { FORCE_MAG } else { -FORCE_MAG };
        let costheta = math::cos(s.theta);
        let sintheta = math::sin(s.theta);
        let temp = (force + POLEMASS_LENGTH * (s.theta_dot * s.theta_dot) * sintheta) / TOTAL_MASS;
        let thetaacc = (GRAVITY * sintheta - costheta * temp)
            / (LENGTH * (4.0 / 3.0 - MASSPOLE * (costheta * costheta) / TOTAL_MASS));
        let xacc = temp - POLEMASS_LENGTH * thetaacc * costheta / TOTAL_MASS;
        CartPoleState {
            x: s.x + TAU * s.x_dot,
            x_dot: s.x_dot + TAU * xacc,
            theta: s.theta + TAU * s.theta_dot,
            theta_dot: s.theta_dot + TAU * thetaacc,
        }
    }
}

impl Env for CartPole {
    type Obs = [f32; 4];
    type Action = usize;
    type State = CartPoleState;

    fn id(&self) -> &'static str {
        ID
    }

    fn action_space(&self) -> Space {
        Space::Discrete { n: 2 }
    }

    fn observation_space(&self) -> Space {
        let high = [
            (X_THRESHOLD * 2.0) as f32,
            f32::INFINITY,
            (THETA_THRESHOLD * 2.0) as f32,
            f32::INFINITY,
        ];
        Space::Box {
            low: high.iter().map(|h| -h).collect(),
            high: high.to_vec(),
        }
    }

    fn reset(&mut self, rng: &mut Rng) -> Result<[f32; 4]> {
        // NumPy's uniform(low, high) is low + (high − low)·U[0, 1).
        let mut draw = || -0.05 + 0.1 * rng.random::<f64>();
        self.state = CartPoleState::from_array([draw(), draw(), draw(), draw()]);
        self.limit.restart();
        Ok(self.state.obs())
    }

    fn step(&mut self, action: usize) -> Result<Step<[f32; 4]>> {
        check_discrete(ID, action, 2)?;
        self.limit.check(ID)?;
        crate::cost::add_elements(crate::cost::Elementwise::CartPoleStep, 1);
        self.state = Self::dynamics(self.state, action);
        let terminated = self.state.is_terminal();
        let truncated = self.limit.advance(terminated);
        Ok(Step {
            obs: self.state.obs(),
            reward: 1.0,
            terminated,
            truncated,
        })
    }

    fn state(&self) -> CartPoleState {
        self.state
    }

    fn set_state(&mut self, state: CartPoleState) -> Result<[f32; 4]> {
        if !state.to_array().iter().all(|v| v.is_finite()) {
            return Err(env_error(ID, format!("non-finite state {state:?}")));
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
