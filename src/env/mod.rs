//! Environments: the chapter's own gridworlds and bandit, and ports of the six Gymnasium
//! environments the chapter runs on, faithful to **Gymnasium 1.2.3** as `gym.make` registers them
//! (the one release line with both `CliffWalking-v1` and `Taxi-v3`).
//!
//! Every environment implements [`Env`]: `reset` with a caller's RNG stream, `step` returning a
//! [`Step`] (observation, reward, `terminated`, `truncated`), the action and observation
//! [`Space`]s, and get/set of the full internal state so that a run can be replayed from any
//! point. The time limit that `gym.make` wraps around an environment (`TimeLimit`: 200 steps for
//! Taxi, Pendulum and MountainCar, 500 for CartPole, none for CliffWalking and Blackjack) is part
//! of the environment here ([`TimeLimit`]), reported as `truncated`, and can be switched off for
//! the chapter's loops that ignore it. Misuse (an action outside the space, stepping a finished
//! episode, a state outside its range) is an [`Error::Env`], never a panic.
//!
//! The tabular environments also have a model view (`to_mdp`): the full table P(s′, r | s, a) as
//! a [`crate::mdp::TabularMdp`] that the dynamic-programming solvers accept.
//!
//! # Bit-for-bit fidelity
//!
//! The continuous environments (CartPole, Pendulum, MountainCar) evaluate every float expression
//! in the order Gymnasium's Python does, because floating-point addition and multiplication are
//! not associative: `a + b + c` is `(a + b) + c`, and a constant that Python folds (`3 * g / (2 *
//! l)`) is folded the same way here. Squares are `x * x` where Gymnasium calls `np.square`, but
//! `math::pow(x, 2.0)` where it writes `x ** 2` on a NumPy scalar, since NumPy evaluates that
//! with C `pow`, which differs from `x * x` in the last bit on about 0.1% of inputs. No `mul_add`
//! anywhere: a fused multiply-add rounds once where Python rounds twice. Where NumPy 2 evaluates
//! an intermediate in float32 (Pendulum: the float32 torque times a Python float stays float32
//! under NEP 50), so do we. Float32 observations are the round-to-nearest of the f64 state, which
//! is what `as f32` and NumPy's `astype(float32)` both do.
//!
//! Transcendental functions go through [`crate::math`]. By default that is the pure-Rust `libm`
//! crate, so every result of rlbook is the same bits on every machine. Gymnasium calls the
//! platform's C library (glibc on Linux), which disagrees with `libm` by one ulp on a few percent
//! of sin/cos/exp inputs, so Gymnasium's own numbers differ between platforms. With the cargo
//! feature `platform-libm` the facade calls std (the platform libm): built that way on Linux, these
//! ports reproduce Gymnasium 1.2.3 bit for bit (checked by `tests/suite/env_fidelity.rs` against traces
//! recorded by `tools/make_fixtures.py`), which shows that every difference left in the default
//! build comes from the last bit of a transcendental and from nothing else.

pub mod bandit;
pub mod blackjack;
pub mod cartpole;
pub mod cliff_walking;
pub mod gridworld;
pub mod mountain_car;
pub mod pendulum;
pub mod taxi;

pub use bandit::GaussianBandit;
pub use blackjack::{Blackjack, BlackjackObs, BlackjackState, CardSource};
pub use cartpole::{CartPole, CartPoleState};
pub use cliff_walking::CliffWalking;
pub use gridworld::{GridworldEnv, ShapingGrid};
pub use mountain_car::{MountainCar, MountainCarState};
pub use pendulum::{Pendulum, PendulumState};
pub use taxi::Taxi;

use crate::rng::Rng;
use crate::{Error, Result};

/// The result of one [`Env::step`], as Gymnasium's `(obs, reward, terminated, truncated, info)`
/// without the info dict.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Step<O> {
    /// The observation after the step.
    pub obs: O,
    /// The reward of the step.
    pub reward: f64,
    /// The episode reached a terminal state of the MDP (nothing to bootstrap after it).
    pub terminated: bool,
    /// The episode was cut by the time limit (the state is not terminal; bootstrap from it).
    /// Can be true together with `terminated`, as in Gymnasium's `TimeLimit`.
    pub truncated: bool,
}

impl<O> Step<O> {
    /// Whether the episode is over for either reason.
    pub fn done(&self) -> bool {
        self.terminated || self.truncated
    }
}

/// A description of an action or observation space, in Gymnasium's terms.
#[derive(Debug, Clone, PartialEq)]
pub enum Space {
    /// `Discrete(n)`: the integers 0..n.
    Discrete {
        /// Number of values.
        n: usize,
    },
    /// `Box(low, high)` of float32, one bound per component (infinite bounds allowed).
    Box {
        /// Lower bound of each component.
        low: Vec<f32>,
        /// Upper bound of each component.
        high: Vec<f32>,
    },
    /// `Tuple(spaces)`: one value from each space.
    Tuple(Vec<Space>),
}

/// The truncation that Gymnasium's `TimeLimit` wrapper adds, plus the episode's done flag.
///
/// `truncated` becomes true on the step after which `elapsed >= max_steps`, exactly as
/// `TimeLimit.step` computes it. With the limit switched off (`max_steps = None`) an episode is
/// never truncated.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct TimeLimit {
    /// The registered `max_episode_steps`, or `None` when switched off.
    pub max_steps: Option<u32>,
    /// Steps taken since the last reset (or since the state was set).
    pub elapsed: u32,
    /// Whether the episode has ended (terminated or truncated) and must be reset.
    pub done: bool,
    /// Whether `reset` (or `set_state`) has been called at all.
    pub started: bool,
}

impl TimeLimit {
    /// A limit of `max_steps` steps (`None`: no limit), before the first reset.
    pub fn new(max_steps: Option<u32>) -> Self {
        TimeLimit {
            max_steps,
            elapsed: 0,
            done: false,
            started: false,
        }
    }

    /// Starts a new episode.
    pub fn restart(&mut self) {
        self.elapsed = 0;
        self.done = false;
        self.started = true;
    }

    /// Fails unless a step is allowed now.
    pub fn check(&self, env: &'static str) -> Result<()> {
        if !self.started {
            return Err(env_error(env, "step called before reset"));
        }
        if self.done {
            return Err(env_error(
                env,
                "step called on a finished episode (terminated or truncated); call reset",
            ));
        }
        Ok(())
    }

    /// Counts a step that ended with `terminated` and returns `truncated`.
    pub fn advance(&mut self, terminated: bool) -> bool {
        self.elapsed = self.elapsed.saturating_add(1);
        let truncated = self.max_steps.is_some_and(|m| self.elapsed >= m);
        self.done = terminated || truncated;
        truncated
    }
}

/// An error of environment `env`.
pub(crate) fn env_error(env: &'static str, reason: impl Into<String>) -> Error {
    Error::Env {
        env,
        reason: reason.into(),
    }
}

/// Fails unless `action < n`.
pub(crate) fn check_discrete(env: &'static str, action: usize, n: usize) -> Result<()> {
    if action < n {
        Ok(())
    } else {
        Err(env_error(
            env,
            format!("action {action} outside the action space Discrete({n})"),
        ))
    }
}

/// A reinforcement-learning environment with Gymnasium's step semantics.
pub trait Env {
    /// The observation type (an index for discrete spaces, float32 arrays for boxes).
    type Obs: Clone + std::fmt::Debug;
    /// The action type (an index for discrete spaces, a float32 torque for Pendulum).
    type Action: Copy + std::fmt::Debug;
    /// The full internal state (f64 for the physics envs), enough to replay from any point.
    type State: Clone + std::fmt::Debug + PartialEq;

    /// The Gymnasium id (`"CartPole-v1"`), or rlbook's name for the chapter's own envs.
    fn id(&self) -> &'static str;
    /// The action space.
    fn action_space(&self) -> Space;
    /// The observation space.
    fn observation_space(&self) -> Space;
    /// Starts a new episode, drawing the start state (and, for envs that are random when
    /// stepped, the seed of their own generator) from `rng`.
    fn reset(&mut self, rng: &mut Rng) -> Result<Self::Obs>;
    /// Takes one step. Fails on an action outside the space, before the first reset, and after
    /// the episode terminated or was truncated.
    fn step(&mut self, action: Self::Action) -> Result<Step<Self::Obs>>;
    /// The full internal state.
    fn state(&self) -> Self::State;
    /// Puts the environment into `state`, as at the start of an episode: the time limit counts
    /// from here and the episode is running. Fails if the state is outside its range.
    fn set_state(&mut self, state: Self::State) -> Result<Self::Obs>;
    /// The time limit and episode bookkeeping.
    fn time_limit(&self) -> &TimeLimit;
    /// Mutable access to the time limit (to switch it off, or to set the elapsed count).
    fn time_limit_mut(&mut self) -> &mut TimeLimit;

    /// Sets (`Some(n)`) or switches off (`None`) the time limit.
    fn set_max_steps(&mut self, max_steps: Option<u32>) {
        self.time_limit_mut().max_steps = max_steps;
    }
}
