//! `Pendulum-v1`, faithful to Gymnasium 1.2.3 (`gymnasium.envs.classic_control.pendulum`) with
//! NumPy 2 semantics.
//!
//! An inverted pendulum starts at a random angle; a torque at the pivot swings it up.
//!
//! - **Actions**: `Box(1)` float32 torque in [−2, 2] N·m. Gymnasium clips the torque into that
//!   range instead of rejecting it, and so does this port; only a non-finite torque is an error.
//! - **Observation**: `Box(3)` float32 `[cos θ, sin θ, θ̇]`, bounds ±1, ±1, ±8, each the
//!   round-to-nearest float32 of its f64 value.
//! - **Reward**: `−(normalize(θ)² + 0.1·θ̇² + 0.001·u²)` with θ, θ̇ the state *before* the step,
//!   normalize(θ) the angle wrapped into [−π, π), in [−16.27, 0].
//! - **Start state**: θ uniform in [−π, π), θ̇ uniform in [−1, 1).
//! - **Termination**: never.
//! - **Truncation**: 200 steps (`gym.make`'s `TimeLimit`), switchable off.
//! - **Dynamics**: g = 10, m = l = 1, dt = 0.05; θ̇′ = clip(θ̇ + (15 sin θ + 3u)·dt, ±8),
//!   θ′ = θ + θ̇′·dt. The state angle θ is never wrapped (it grows without bound as the
//!   pendulum spins); only the cost uses the wrapped angle.
//!
//! NumPy 2 details kept bit for bit: the action is a float32 array, so `u` stays float32 and
//! `0.001 * u**2` and `3.0 * u` are float32 products (NEP 50: a Python float does not promote a
//! float32 scalar); `x**2` on a NumPy scalar is C `pow(x, 2)`, not `x * x`; `%` is Python's
//! floored modulo.

use super::{Env, Space, Step, TimeLimit, env_error};
use crate::Result;
use crate::math;
use crate::rng::Rng;
use rand::RngExt;
use std::f64::consts::PI;

const ID: &str = "Pendulum-v1";
/// Largest angular speed (rad/s); the speed is clipped to ±this.
pub const MAX_SPEED: f64 = 8.0;
/// Largest torque (N·m); torques are clipped to ±this.
pub const MAX_TORQUE: f32 = 2.0;
const DT: f64 = 0.05;
const G: f64 = 10.0;
const M: f64 = 1.0;
const L: f64 = 1.0;
/// `gym.make("Pendulum-v1")`'s `max_episode_steps`.
pub const MAX_EPISODE_STEPS: u32 = 200;

/// The full f64 state (`env.unwrapped.state`): angle and angular velocity.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PendulumState {
    /// Angle from upright (rad), unbounded (never wrapped).
    pub theta: f64,
    /// Angular velocity (rad/s), in [−8, 8] after any step.
    pub theta_dot: f64,
}

impl PendulumState {
    fn obs(self) -> [f32; 3] {
        [
            math::cos(self.theta) as f32,
            math::sin(self.theta) as f32,
            self.theta_dot as f32,
        ]
    }
}

/// Gymnasium's `angle_normalize`: `((x + π) % 2π) − π` with Python's floored `%`.
pub fn angle_normalize(x: f64) -> f64 {
    py_mod(x + PI, 2.0 * PI) - PI
}

/// Python's float `%` (sign of the divisor), which NumPy's float64 scalars share.
fn py_mod(a: f64, b: f64) -> f64 {
    let m = a % b;
    if m != 0.0 {
        if (b < 0.0) != (m < 0.0) { m + b } else { m }
    } else {
        0.0_f64.copysign(b)
    }
}

/// `Pendulum-v1` with its 200-step time limit (see the module docs for the spec).
#[derive(Debug, Clone)]
pub struct Pendulum {
    state: PendulumState,
    limit: TimeLimit,
}

impl Default for Pendulum {
    fn default() -> Self {
        Self::new()
    }
}

impl Pendulum {
    /// A new environment with the registered 200-step limit; call `reset` before stepping.
    pub fn new() -> Self {
        Pendulum {
            state: PendulumState {
                theta: 0.0,
                theta_dot: 0.0,
            },
            limit: TimeLimit::new(Some(MAX_EPISODE_STEPS)),
        }
    }

    /// One step of the physics from `s` with torque `u` (clipped to ±2): the next state and
    /// the reward.
    pub fn dynamics(s: PendulumState, u: f32) -> (PendulumState, f64) {
        let (th, thdot) = (s.theta, s.theta_dot);
        let u = u.clamp(-MAX_TORQUE, MAX_TORQUE);
        let u_cost = 0.001_f32 * math::powf(u, 2.0);
        let costs =
            math::pow(angle_normalize(th), 2.0) + 0.1 * math::pow(thdot, 2.0) + f64::from(u_cost);
        // `3 * g / (2 * l)` and `3.0 / (m * l**2)` are folded by Python left to right.
        let gravity_coef = 3.0 * G / (2.0 * L);
        let torque_coef = (3.0 / (M * (L * L))) as f32;
        let newthdot = thdot + (gravity_coef * math::sin(th) + f64::from(torque_coef * u)) * DT;
        let newthdot = newthdot.clamp(-MAX_SPEED, MAX_SPEED);
        let newth = th + newthdot * DT;
        (
            PendulumState {
                theta: newth,
                theta_dot: newthdot,
            },
            -costs,
        )
    }
}

impl Env for Pendulum {
    type Obs = [f32; 3];
    type Action = f32;
    type State = PendulumState;

    fn id(&self) -> &'static str {
        ID
    }

    fn action_space(&self) -> Space {
        Space::Box {
            low: vec![-MAX_TORQUE],
            high: vec![MAX_TORQUE],
        }
    }

    fn observation_space(&self) -> Space {
        Space::Box {
            low: vec![-1.0, -1.0, -MAX_SPEED as f32],
            high: vec![1.0, 1.0, MAX_SPEED as f32],
        }
    }

    fn reset(&mut self, rng: &mut Rng) -> Result<[f32; 3]> {
        // NumPy's uniform(−h, h) is −h + (h − (−h))·U[0, 1).
        let theta = -PI + (PI - -PI) * rng.random::<f64>();
        let theta_dot = -1.0 + (1.0 - -1.0) * rng.random::<f64>();
        self.state = PendulumState { theta, theta_dot };
        self.limit.restart();
        Ok(self.state.obs())
    }

    fn step(&mut self, u: f32) -> Result<Step<[f32; 3]>> {
        if !u.is_finite() {
            return Err(env_error(ID, format!("non-finite torque {u}")));
        }
        self.limit.check(ID)?;
        crate::cost::add_elements(crate::cost::Elementwise::PendulumStep, 1);
        let (next, reward) = Self::dynamics(self.state, u);
        self.state = next;
        let truncated = self.limit.advance(false);
        Ok(Step {
            obs: self.state.obs(),
            reward,
            terminated: false,
            truncated,
        })
    }

    fn state(&self) -> PendulumState {
        self.state
    }

    fn set_state(&mut self, state: PendulumState) -> Result<[f32; 3]> {
        if !(state.theta.is_finite() && state.theta_dot.is_finite()) {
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn angle_normalize_wraps_into_minus_pi_pi() {
        for &x in &[-10.0, -PI, -1.0, 0.0, 1.0, PI, 7.0, 100.0] {
            let a = angle_normalize(x);
            assert!((-PI..PI).contains(&a), "{x} -> {a}");
            assert!(
                ((x - a) / (2.0 * PI)).fract().abs() < 1e-9
                    || ((x - a) / (2.0 * PI)).fract().abs() > 1.0 - 1e-9
            );
        }
    }
}
