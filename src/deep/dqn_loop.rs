//! The chapter's DQN training loop on CartPole-v1 (13.7's code): ε-greedy steps into a uniform
//! replay, one gradient step per environment step once the replay holds more than a minibatch,
//! ε decayed per episode, a hard target copy every few episodes, then a greedy evaluation of the
//! final network with the time limit.

use super::dqn::{Batch, Head, Learner, LearnerConfig, Replay, TargetRule};
use crate::env::{CartPole, Env};
use crate::nn::AdamConfig;
use crate::rng::{self, Rng};
use crate::{Error, Result};
use rand::RngExt;
use serde::{Deserialize, Serialize};

/// The settings a run trains with: the network, the optimiser, the replay and the exploration
/// schedule.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Hyper {
    /// Hidden widths.
    pub hidden: Vec<usize>,
    /// Adam learning rate.
    pub lr: f64,
    /// Discount γ.
    pub gamma: f64,
    /// Replay capacity (transitions).
    pub buffer: usize,
    /// Minibatch size; training starts once the buffer holds more than this.
    pub batch: usize,
    /// ε at the first episode.
    pub eps_start: f64,
    /// Lower bound of ε.
    pub eps_end: f64,
    /// ε multiplier after every episode.
    pub eps_decay: f64,
    /// The target network is copied after every episode whose index is a multiple of this.
    pub target_every: usize,
}

/// An invalid setting.
pub fn invalid(field: &'static str, reason: &str) -> Result<()> {
    Err(Error::InvalidConfig {
        field,
        reason: reason.to_string(),
    })
}

impl Hyper {
    /// Fails on settings the loop cannot run with.
    pub fn validate(&self) -> Result<()> {
        if self.batch == 0 || self.buffer < self.batch {
            return invalid("batch", "need 0 < batch <= buffer");
        }
        if !(0.0..=1.0).contains(&self.eps_start) || !(0.0..=1.0).contains(&self.eps_end) {
            return invalid("epsilon", "ε must be in [0, 1]");
        }
        if !(0.0..=1.0).contains(&self.eps_decay) {
            return invalid("eps_decay", "must be in [0, 1]");
        }
        if self.target_every == 0 {
            return invalid(
                "target_every",
                "target_every, faithful_cap, eval_episodes must be > 0",
            );
        }
        Ok(())
    }
}

/// How a training episode ends besides the pole falling.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Ending {
    /// At CartPole-v1's time limit (`terminated or truncated`).
    TimeLimit,
    /// The time limit ignored, as a loop reading only `terminated` does; the episode is cut
    /// after this many steps so that the loop ends at all.
    Cap(u32),
}

/// One run: what it trains with and for how long.
#[derive(Debug, Clone, PartialEq)]
pub struct Spec<'a> {
    /// The settings.
    pub hyper: &'a Hyper,
    /// Plain or dueling head.
    pub head: Head,
    /// Plain (max) or Double targets.
    pub target: TargetRule,
    /// Training episodes.
    pub episodes: usize,
    /// How an episode ends.
    pub ending: Ending,
    /// Greedy evaluation episodes (ε = 0, with the time limit) after training.
    pub eval_episodes: usize,
}

/// One training run.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Run {
    /// Return of every episode.
    pub returns: Vec<f64>,
    /// Length (steps) of every episode.
    pub lengths: Vec<u32>,
    /// Episodes cut at the cap ([`Ending::Cap`]).
    pub capped: usize,
    /// Mean return of the greedy evaluation episodes.
    pub eval: f64,
}

/// The mean return of `episodes` greedy (ε = 0) episodes of CartPole-v1 with its time limit,
/// from `rng`: every run's evaluation.
pub fn greedy_eval(learner: &mut Learner, episodes: usize, rng: &mut Rng) -> Result<f64> {
    let mut env = CartPole::new();
    let mut total = 0.0;
    for _ in 0..episodes {
        let mut obs = env.reset(rng)?;
        loop {
            let step = env.step(learner.greedy(&obs))?;
            total += step.reward;
            obs = step.obs;
            if step.done() {
                break;
            }
        }
    }
    Ok(total / episodes as f64)
}

/// CartPole-v1's observation width (cart position and velocity, pole angle and angular
/// velocity): the network's inputs.
pub const OBS_DIM: usize = 4;

/// CartPole-v1's actions (push left, push right): the network's outputs.
pub const ACTIONS: usize = 2;

/// Trains one run of `spec` from seed `seed`: its own streams for the environment,
/// exploration, replay sampling, initial weights and the evaluation's environment.
pub fn train(spec: &Spec<'_>, seed: u64) -> Result<Run> {
    let (mut learner, mut run) = learn(spec, seed, None)?;
    let mut eval_rng = rng::stream(seed, "eval-env");
    run.eval = greedy_eval(&mut learner, spec.eval_episodes, &mut eval_rng)?;
    Ok(run)
}

/// The same loop for exactly `steps` environment steps in all, the last episode cut where the
/// count is reached, and no evaluation (`eval` is NaN): the chapter's work per step, for timing
/// against a Python loop whose episodes end at other steps (`examples/peer_workload.rs`).
/// `spec.episodes` is ignored: the steps decide.
pub fn train_steps(spec: &Spec<'_>, seed: u64, steps: u64) -> Result<Run> {
    // An episode takes at least one step, so `steps` episodes always suffice.
    let episodes = usize::try_from(steps).map_err(|_| Error::InvalidConfig {
        field: "steps",
        reason: format!("{steps} steps do not fit in memory"),
    })?;
    let spec = Spec {
        episodes,
        ..spec.clone()
    };
    let (_, mut run) = learn(&spec, seed, Some(steps))?;
    run.eval = f64::NAN;
    Ok(run)
}

/// The training loop of [`train`], stopped after `budget` environment steps in all when one is
/// given; returns the trained learner and the run (its `eval` not yet set).
fn learn(spec: &Spec<'_>, seed: u64, budget: Option<u64>) -> Result<(Learner, Run)> {
    let h = spec.hyper;
    h.validate()?;
    let mut env_rng = rng::stream(seed, "env");
    let mut explore = rng::stream(seed, "explore");
    let mut replay_rng = rng::stream(seed, "replay");
    let mut learner = Learner::new(
        &LearnerConfig {
            obs_dim: OBS_DIM,
            hidden: h.hidden.clone(),
            actions: ACTIONS,
            head: spec.head,
            target: spec.target,
            gamma: h.gamma,
            adam: AdamConfig::adam(h.lr),
        },
        &mut rng::stream(seed, "init"),
    )?;
    let mut env = CartPole::new();
    let cap = match spec.ending {
        Ending::TimeLimit => None,
        Ending::Cap(cap) => {
            env.set_max_steps(None);
            Some(cap)
        }
    };
    let mut replay = Replay::new(h.buffer, 4)?;
    let mut batch = Batch::default();
    let mut eps = h.eps_start;
    let mut run = Run {
        returns: Vec::with_capacity(spec.episodes),
        lengths: Vec::with_capacity(spec.episodes),
        capped: 0,
        eval: 0.0,
    };
    let mut taken = 0u64;
    for episode in 0..spec.episodes {
        let mut obs = env.reset(&mut env_rng)?;
        let (mut total, mut length) = (0.0, 0u32);
        let out_of_steps = loop {
            let action = if explore.random::<f64>() < eps {
                explore.random_range(0..2usize)
            } else {
                learner.greedy(&obs)
            };
            let step = env.step(action)?;
            total += step.reward;
            length += 1;
            replay.push(&obs, action, step.reward as f32, &step.obs, step.terminated);
            obs = step.obs;
            if replay.len() > h.batch {
                replay.sample(h.batch, &mut replay_rng, &mut batch)?;
                learner.train_step(&batch)?;
            }
            taken += 1;
            let out = budget.is_some_and(|b| taken >= b);
            if step.terminated || step.truncated {
                break out;
            }
            if cap.is_some_and(|c| length >= c) {
                run.capped += 1;
                break out;
            }
            if out {
                break true;
            }
        };
        run.returns.push(total);
        run.lengths.push(length);
        if out_of_steps {
            break;
        }
        eps = h.eps_end.max(eps * h.eps_decay);
        if episode % h.target_every == 0 {
            learner.sync_target();
        }
    }
    Ok((learner, run))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A small net and a fast-decaying ε, so that a few dozen episodes cover both the random
    /// and the greedy actions and training starts early.
    fn hyper() -> Hyper {
        Hyper {
            hidden: vec![16],
            lr: 1e-3,
            gamma: 0.99,
            buffer: 1_000,
            batch: 8,
            eps_start: 1.0,
            eps_end: 0.05,
            eps_decay: 0.8,
            target_every: 2,
        }
    }

    /// A step budget runs the same loop and cuts it at its step: the episodes before the cut
    /// are the whole run's, the cut episode is as long as the steps left, a budget that ends
    /// with an episode ends there, and one beyond the run's episodes still takes exactly its
    /// steps. No evaluation is run.
    #[test]
    fn a_step_budget_cuts_the_chapters_loop_at_its_step() {
        let h = hyper();
        let spec = Spec {
            hyper: &h,
            head: Head::Plain,
            target: TargetRule::Max,
            episodes: 12,
            ending: Ending::Cap(10_000),
            eval_episodes: 1,
        };
        let full = train(&spec, 3).unwrap();
        let steps = |r: &Run| r.lengths.iter().map(|&l| u64::from(l)).sum::<u64>();
        let first5 = steps(&Run {
            lengths: full.lengths[..5].to_vec(),
            ..Run::default()
        });
        assert!(full.lengths[5] > 2, "{:?}", full.lengths);
        let cut = train_steps(&spec, 3, first5 + 2).unwrap();
        assert_eq!(steps(&cut), first5 + 2);
        assert_eq!(cut.lengths.len(), 6);
        assert_eq!(cut.returns[..5], full.returns[..5]);
        assert_eq!(cut.lengths[5], 2);
        assert!(cut.eval.is_nan());
        let at_end = train_steps(&spec, 3, first5).unwrap();
        assert_eq!(at_end.lengths, full.lengths[..5]);
        let beyond = train_steps(&spec, 3, steps(&full) + 50).unwrap();
        assert_eq!(steps(&beyond), steps(&full) + 50);
        assert!(beyond.lengths.len() > full.lengths.len());
        assert_eq!(beyond.lengths[..12], full.lengths[..]);
    }
}
