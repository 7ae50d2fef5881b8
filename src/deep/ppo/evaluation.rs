//! Deterministic evaluation of a PPO policy with stable-baselines3's semantics.

use super::monitor::round6;
use super::policy::ActorCritic;
use crate::env::{Env, Space};
use crate::nn::Tape;
use crate::rng::Rng;
use crate::{Error, Result};

/// Deterministic evaluation with SB3's semantics on `envs` stepped in lockstep (a `DummyVecEnv`
/// freshly reset from `rngs`): actions are the clipped policy mean.
///
/// Serialized as `{"protocol": "rounds" | "evaluate_policy", <its count>}`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(tag = "protocol", rename_all = "snake_case")]
pub enum EvalProtocol {
    /// The chapter's config-A loop, `rounds` times: reset all envs, step until every env is
    /// done on the same step, a round's value = mean over envs of their f32-accumulated returns.
    /// Result: mean and population std of the rounds.
    Rounds {
        /// Number of rounds (≥ 1).
        rounds: usize,
    },
    /// SB3's `evaluate_policy(model, env, n_eval_episodes)`: env i runs `(n + i) / n_envs`
    /// episodes; mean and population std of the finished episodes' (Monitor) returns.
    EvaluatePolicy {
        /// Number of episodes (≥ 1).
        episodes: usize,
    },
}

/// Runs `protocol` with the clipped mean action of `net` on `envs` (resetting each from its
/// stream in `rngs`); returns (mean, population std) of the protocol's values. Fails after
/// `max_steps` lockstep steps without finishing (an env that never ends).
pub fn evaluate<E>(
    net: &ActorCritic,
    envs: &mut [E],
    rngs: &mut [Rng],
    protocol: EvalProtocol,
    max_steps: usize,
) -> Result<(f64, f64)>
where
    E: Env<Action = f32>,
    E::Obs: AsRef<[f32]>,
{
    let mut tape = Tape::new();
    evaluate_with(
        |obs: &[f32]| Ok(net.mean_action(obs, &mut tape)[0]),
        envs,
        rngs,
        protocol,
        max_steps,
    )
}

/// [`evaluate`] with any policy in place of the network's mean: `act(observation)` is the
/// action before clipping (a trivial baseline's, see [`crate::deep::baselines`]). Called in
/// env order at every lockstep step, as the network would be.
pub fn evaluate_with<E, P>(
    mut act: P,
    envs: &mut [E],
    rngs: &mut [Rng],
    protocol: EvalProtocol,
    max_steps: usize,
) -> Result<(f64, f64)>
where
    E: Env<Action = f32>,
    E::Obs: AsRef<[f32]>,
    P: FnMut(&[f32]) -> Result<f32>,
{
    let m = envs.len();
    if m == 0 || rngs.len() != m {
        return Err(Error::InvalidConfig {
            field: "eval envs",
            reason: format!("need one rng per env and at least one env, got {m} envs"),
        });
    }
    let bounds = match envs[0].action_space() {
        Space::Box { low, high } if low.len() == 1 => (low[0], high[0]),
        other => {
            return Err(Error::InvalidConfig {
                field: "action space",
                reason: format!("need a one-dimensional Box, got {other:?}"),
            });
        }
    };
    let values = match protocol {
        EvalProtocol::Rounds { rounds: n } => rounds(&mut act, envs, rngs, bounds, n, max_steps)?,
        EvalProtocol::EvaluatePolicy { episodes } => {
            evaluate_policy(&mut act, envs, rngs, bounds, episodes, max_steps)?
        }
    };
    if values.is_empty() {
        return Err(Error::InvalidConfig {
            field: "eval protocol",
            reason: "no rounds or episodes requested".to_string(),
        });
    }
    let n = values.len() as f64;
    let mean = values.iter().sum::<f64>() / n;
    let var = values.iter().map(|v| (v - mean) * (v - mean)).sum::<f64>() / n;
    Ok((mean, var.sqrt()))
}

/// [`EvalProtocol::Rounds`]: one value per round, the mean over envs of their returns.
fn rounds<E, P>(
    act: &mut P,
    envs: &mut [E],
    rngs: &mut [Rng],
    (low, high): (f32, f32),
    rounds: usize,
    max_steps: usize,
) -> Result<Vec<f64>>
where
    E: Env<Action = f32>,
    E::Obs: AsRef<[f32]>,
    P: FnMut(&[f32]) -> Result<f32>,
{
    let m = envs.len();
    let mut obs = Vec::with_capacity(m);
    let mut values = Vec::new();
    for _ in 0..rounds {
        reset_all(envs, rngs, &mut obs)?;
        let mut totals = vec![0.0f32; m];
        let mut steps = 0;
        loop {
            let mut all_done = true;
            for e in 0..m {
                let a = act(&obs[e])?.clamp(low, high);
                let step = envs[e].step(a)?;
                // The chapter adds float32 rewards into `[0] * num_envs`: f32 sums.
                totals[e] += step.reward as f32;
                if step.done() {
                    obs[e] = envs[e].reset(&mut rngs[e])?.as_ref().to_vec();
                } else {
                    obs[e] = step.obs.as_ref().to_vec();
                    all_done = false;
                }
            }
            steps += 1;
            if all_done {
                break;
            }
            if steps >= max_steps {
                return Err(stuck(max_steps));
            }
        }
        values.push(f64::from(totals.iter().sum::<f32>() / m as f32));
    }
    Ok(values)
}

/// [`EvalProtocol::EvaluatePolicy`]: the first `(episodes + i) / n_envs` episodes of env i,
/// one value per episode (its Monitor return).
fn evaluate_policy<E, P>(
    act: &mut P,
    envs: &mut [E],
    rngs: &mut [Rng],
    (low, high): (f32, f32),
    episodes: usize,
    max_steps: usize,
) -> Result<Vec<f64>>
where
    E: Env<Action = f32>,
    E::Obs: AsRef<[f32]>,
    P: FnMut(&[f32]) -> Result<f32>,
{
    let m = envs.len();
    let mut obs = Vec::with_capacity(m);
    let mut values = Vec::new();
    reset_all(envs, rngs, &mut obs)?;
    let targets: Vec<usize> = (0..m).map(|i| (episodes + i) / m).collect();
    let mut counts = vec![0usize; m];
    let mut current = vec![0.0f64; m];
    let mut steps = 0;
    while counts.iter().zip(&targets).any(|(c, t)| c < t) {
        for e in 0..m {
            let a = act(&obs[e])?.clamp(low, high);
            let step = envs[e].step(a)?;
            current[e] += step.reward;
            if step.done() {
                if counts[e] < targets[e] {
                    values.push(round6(current[e]));
                    counts[e] += 1;
                }
                current[e] = 0.0;
                obs[e] = envs[e].reset(&mut rngs[e])?.as_ref().to_vec();
            } else {
                obs[e] = step.obs.as_ref().to_vec();
            }
        }
        steps += 1;
        if steps >= max_steps {
            return Err(stuck(max_steps));
        }
    }
    Ok(values)
}

/// Resets every env from its stream, in env order, into `obs`.
fn reset_all<E: Env>(envs: &mut [E], rngs: &mut [Rng], obs: &mut Vec<Vec<f32>>) -> Result<()>
where
    E::Obs: AsRef<[f32]>,
{
    obs.clear();
    for (env, r) in envs.iter_mut().zip(rngs.iter_mut()) {
        obs.push(env.reset(r)?.as_ref().to_vec());
    }
    Ok(())
}

/// The error of an evaluation that ran `max_steps` lockstep steps without finishing.
fn stuck(max_steps: usize) -> Error {
    Error::NoConvergence {
        what: "PPO evaluation (an env never finished)",
        sweeps: max_steps,
    }
}
