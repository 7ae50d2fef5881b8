//! The chapter's Gaussian k-armed bandit (13.9.1): a one-state environment behind [`Env`].
//!
//! - **Actions**: `Discrete(k)`: the arm to pull.
//! - **Observation**: `Discrete(1)`: always 0 (there is one state).
//! - **Reward**: N(μ_a, 1) for arm a; the chapter's means are
//!   [`CHAPTER_MEANS`] = [0.1, 0.5, 0.9, 0.3, 0.7].
//! - **Start state**: the one state.
//! - **Termination**: never. **Truncation**: none unless a limit is set.
//!
//! Normal draws use the Box–Muller transform through [`crate::math`] (one draw per pull, the sine
//! half discarded), not `rand_distr`, whose ziggurat calls the platform's `exp`/`ln`: this keeps
//! the rewards the same bits on every machine.

use super::{Env, Space, Step, TimeLimit, check_discrete, env_error};
use crate::Result;
use crate::math;
use crate::rng::Rng;
use rand::{Rng as _, RngExt, SeedableRng};

const ID: &str = "GaussianBandit";

/// The chapter's arm means.
pub const CHAPTER_MEANS: [f64; 5] = [0.1, 0.5, 0.9, 0.3, 0.7];

/// A Gaussian bandit with unit-variance arms.
#[derive(Debug, Clone)]
pub struct GaussianBandit {
    means: Vec<f64>,
    rng: Rng,
    limit: TimeLimit,
}

impl GaussianBandit {
    /// A bandit with arm means `means` (at least one, all finite).
    pub fn new(means: Vec<f64>) -> Result<Self> {
        if means.is_empty() || !means.iter().all(|m| m.is_finite()) {
            return Err(env_error(
                ID,
                format!("arm means {means:?}: need ≥ 1, all finite"),
            ));
        }
        Ok(GaussianBandit {
            means,
            rng: Rng::seed_from_u64(0),
            limit: TimeLimit::new(None),
        })
    }

    /// The chapter's 5-armed bandit.
    pub fn chapter() -> Self {
        GaussianBandit {
            means: CHAPTER_MEANS.to_vec(),
            rng: Rng::seed_from_u64(0),
            limit: TimeLimit::new(None),
        }
    }

    /// The arm means.
    pub fn means(&self) -> &[f64] {
        &self.means
    }

    /// One standard normal draw (Box–Muller).
    fn standard_normal(&mut self) -> f64 {
        // 1 − U[0, 1) lies in (0, 1], so the logarithm is finite.
        let u1 = 1.0 - self.rng.random::<f64>();
        let u2 = self.rng.random::<f64>();
        (-2.0 * math::ln(u1)).sqrt() * math::cos(2.0 * std::f64::consts::PI * u2)
    }
}

impl Env for GaussianBandit {
    type Obs = usize;
    type Action = usize;
    type State = ();

    fn id(&self) -> &'static str {
        ID
    }

    fn action_space(&self) -> Space {
        Space::Discrete {
            n: self.means.len(),
        }
    }

    fn observation_space(&self) -> Space {
        Space::Discrete { n: 1 }
    }

    fn reset(&mut self, rng: &mut Rng) -> Result<usize> {
        self.rng = Rng::seed_from_u64(rng.next_u64());
        self.limit.restart();
        Ok(0)
    }

    fn step(&mut self, action: usize) -> Result<Step<usize>> {
        check_discrete(ID, action, self.means.len())?;
        self.limit.check(ID)?;
        let reward = self.means[action] + self.standard_normal();
        let truncated = self.limit.advance(false);
        Ok(Step {
            obs: 0,
            reward,
            terminated: false,
            truncated,
        })
    }

    fn state(&self) {}

    fn set_state(&mut self, _state: ()) -> Result<usize> {
        self.limit.restart();
        Ok(0)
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
    fn rewards_have_the_arm_means() {
        let mut b = GaussianBandit::chapter();
        b.reset(&mut crate::rng::stream(3, "bandit")).unwrap();
        let n = 20_000;
        for (a, &mu) in CHAPTER_MEANS.iter().enumerate() {
            let mean = (0..n).map(|_| b.step(a).unwrap().reward).sum::<f64>() / n as f64;
            // Standard error 1/sqrt(20000) ≈ 0.007; 0.04 is more than 5 of them.
            assert!((mean - mu).abs() < 0.04, "arm {a}: {mean} vs {mu}");
        }
        assert!(b.step(5).is_err());
    }
}
