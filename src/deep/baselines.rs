//! Trivial baselines: policies that ignore what they observe (uniformly random actions, or one
//! action always), to be evaluated under a deep section's own protocol and seeds.
//!
//! A learner that does not beat the best of them has not learned the task, whatever its curves
//! do. The policies draw their random actions from a stream of their own
//! ([`POLICY_STREAM`]), so the environment's start states are the ones the section's trained
//! policies met: the same `eval-env` streams of the same seeds.

use crate::env::{Env, Space};
use crate::rng::{self, Rng};
use crate::{Error, Result};
use rand::RngExt;

/// The RNG stream (per seed) of a random policy's actions, kept apart from every stream a
/// section draws its evaluation environments from.
pub const POLICY_STREAM: &str = "baseline-policy";

/// An action type whose space has a uniform distribution and a small set of constant actions
/// worth trying (each action of a discrete space, zero torque of a torque box).
pub trait TrivialAction: Copy + std::fmt::Debug {
    /// One action drawn uniformly from `space`.
    fn uniform(space: &Space, rng: &mut Rng) -> Result<Self>;
    /// The constant actions of `space` a trivial baseline tries, with their names.
    fn constants(space: &Space) -> Result<Vec<(String, Self)>>;
}

impl TrivialAction for usize {
    fn uniform(space: &Space, rng: &mut Rng) -> Result<Self> {
        match space {
            Space::Discrete { n } if *n > 0 => Ok(rng.random_range(0..*n)),
            other => Err(unsupported(other)),
        }
    }

    fn constants(space: &Space) -> Result<Vec<(String, Self)>> {
        match space {
            Space::Discrete { n } => Ok((0..*n).map(|a| (format!("action_{a}"), a)).collect()),
            other => Err(unsupported(other)),
        }
    }
}

impl TrivialAction for f32 {
    fn uniform(space: &Space, rng: &mut Rng) -> Result<Self> {
        match space {
            Space::Box { low, high }
                if low.len() == 1 && low[0].is_finite() && high[0].is_finite() =>
            {
                Ok(low[0] + (high[0] - low[0]) * rng.random::<f32>())
            }
            other => Err(unsupported(other)),
        }
    }

    /// Zero: on a torque box it is doing nothing, the only constant with a meaning of its own.
    fn constants(space: &Space) -> Result<Vec<(String, Self)>> {
        match space {
            Space::Box { low, high } if low.len() == 1 && low[0] <= 0.0 && high[0] >= 0.0 => {
                Ok(vec![("zero_torque".to_string(), 0.0)])
            }
            other => Err(unsupported(other)),
        }
    }
}

fn unsupported(space: &Space) -> Error {
    Error::InvalidConfig {
        field: "action space",
        reason: format!("no trivial baseline for {space:?}"),
    }
}

/// What a trivial policy does at every step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Trivial<A> {
    /// A uniformly random action.
    Uniform,
    /// Always this action.
    Constant(A),
}

/// A trivial policy with its name, as the baselines table writes it.
#[derive(Debug, Clone, PartialEq)]
pub struct Named<A> {
    /// `random`, or the constant's name (`action_0`, `zero_torque`).
    pub name: String,
    /// What it does.
    pub policy: Trivial<A>,
}

/// The trivial policies of `space`: the uniformly random one first, then every constant.
pub fn policies<A: TrivialAction>(space: &Space) -> Result<Vec<Named<A>>> {
    let mut out = vec![Named {
        name: "random".to_string(),
        policy: Trivial::Uniform,
    }];
    for (name, a) in A::constants(space)? {
        out.push(Named {
            name,
            policy: Trivial::Constant(a),
        });
    }
    Ok(out)
}

/// A trivial policy acting in one space, with its own RNG for the random actions.
#[derive(Debug, Clone)]
pub struct Actor<A> {
    policy: Trivial<A>,
    space: Space,
    rng: Rng,
}

impl<A: TrivialAction> Actor<A> {
    /// `policy` in `space`, drawing its random actions from seed `seed`'s [`POLICY_STREAM`].
    pub fn new(policy: Trivial<A>, space: Space, seed: u64) -> Self {
        Actor {
            policy,
            space,
            rng: rng::stream(seed, POLICY_STREAM),
        }
    }

    /// The next action (the observation is not looked at).
    pub fn act(&mut self) -> Result<A> {
        match self.policy {
            Trivial::Uniform => A::uniform(&self.space, &mut self.rng),
            Trivial::Constant(a) => Ok(a),
        }
    }
}

/// One evaluation episode of a trivial policy.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Episode {
    /// The sum of its rewards.
    pub ret: f64,
    /// Its steps.
    pub steps: u32,
    /// Whether it ended in a terminal state (rather than at the time limit).
    pub terminated: bool,
}

/// `episodes` episodes of `actor` on `env`, each reset from `env_rng`, to the env's own end.
/// Also returns the sum of every reward in step order, the accumulation the deep sections'
/// evaluations divide by the episode count.
pub fn episodes<E: Env>(
    env: &mut E,
    actor: &mut Actor<E::Action>,
    episodes: usize,
    env_rng: &mut Rng,
) -> Result<(Vec<Episode>, f64)>
where
    E::Action: TrivialAction,
{
    episodes_with(env, |_| actor.act(), episodes, env_rng)
}

/// [`episodes`] with any policy: `act(observation)` is called once per step, in step order,
/// so a trained policy's deterministic action and a trivial one are evaluated by one loop on
/// the same start states.
pub fn episodes_with<E: Env>(
    env: &mut E,
    mut act: impl FnMut(&E::Obs) -> Result<E::Action>,
    episodes: usize,
    env_rng: &mut Rng,
) -> Result<(Vec<Episode>, f64)> {
    let mut out = Vec::with_capacity(episodes);
    let mut total = 0.0;
    for _ in 0..episodes {
        let mut obs = env.reset(env_rng)?;
        let (mut ret, mut steps) = (0.0, 0u32);
        loop {
            let step = env.step(act(&obs)?)?;
            total += step.reward;
            ret += step.reward;
            steps += 1;
            if step.done() {
                out.push(Episode {
                    ret,
                    steps,
                    terminated: step.terminated,
                });
                break;
            }
            obs = step.obs;
        }
    }
    Ok((out, total))
}

/// One trivial policy's evaluation on one seed.
#[derive(Debug, Clone, PartialEq)]
pub struct Evaluation {
    /// The policy's name ([`Named::name`]).
    pub policy: String,
    /// The seed whose evaluation stream reset the environment.
    pub seed: u64,
    /// Its episodes, in order.
    pub episodes: Vec<Episode>,
    /// The sum of every reward in step order (see [`episodes`]).
    pub total: f64,
}

impl Evaluation {
    /// The mean return per episode, as the deep sections compute it: the running total over
    /// every step, divided by the number of episodes.
    pub fn mean_return(&self) -> f64 {
        self.total / self.episodes.len() as f64
    }

    /// The share of episodes that ended in a terminal state.
    pub fn terminated_share(&self) -> f64 {
        self.episodes.iter().filter(|e| e.terminated).count() as f64 / self.episodes.len() as f64
    }
}

/// Every trivial policy of `make()`'s action space (in [`policies`]' order) on every seed of
/// `seeds` (in order): `n_episodes` episodes of a fresh `make()`, reset from the seed's stream
/// `env_stream`, which is how the deep sections evaluate one trained policy.
pub fn evaluate_all<E, F>(
    make: F,
    seeds: &[u64],
    env_stream: &str,
    n_episodes: usize,
) -> Result<Vec<Evaluation>>
where
    E: Env,
    E::Action: TrivialAction,
    F: Fn() -> E,
{
    if n_episodes == 0 {
        return Err(Error::InvalidConfig {
            field: "eval_episodes",
            reason: "a baseline needs at least one episode".into(),
        });
    }
    let mut out = Vec::with_capacity(seeds.len());
    for p in policies::<E::Action>(&make().action_space())? {
        for &seed in seeds {
            let mut env = make();
            let mut actor = Actor::new(p.policy, env.action_space(), seed);
            let mut env_rng = rng::stream(seed, env_stream);
            let (eps, total) = episodes(&mut env, &mut actor, n_episodes, &mut env_rng)?;
            out.push(Evaluation {
                policy: p.name.clone(),
                seed,
                episodes: eps,
                total,
            });
        }
    }
    Ok(out)
}

/// The seeds of a section's runs from base seed `base`: [`rng::run_seed`]`(base, i)` for
/// `i` in `0..n`, as [`crate::seeds::Grid`] hands them out.
pub fn run_seeds(base: u64, n: usize) -> Vec<u64> {
    (0..n).map(|i| rng::run_seed(base, i)).collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::env::{CartPole, MountainCar, Pendulum};

    #[test]
    fn each_space_has_random_and_its_constants() {
        let names = |ps: Vec<Named<usize>>| ps.into_iter().map(|p| p.name).collect::<Vec<_>>();
        let cp = CartPole::new().action_space();
        assert_eq!(
            names(policies(&cp).unwrap()),
            ["random", "action_0", "action_1"]
        );
        let mc = MountainCar::new().action_space();
        assert_eq!(names(policies(&mc).unwrap()).len(), 4);
        let pe: Vec<Named<f32>> = policies(&Pendulum::new().action_space()).unwrap();
        assert_eq!(pe[1].name, "zero_torque");
        assert_eq!(pe[1].policy, Trivial::Constant(0.0));
    }

    #[test]
    fn random_actions_stay_in_the_space_and_are_not_constant() {
        let space = Pendulum::new().action_space();
        let mut a = Actor::<f32>::new(Trivial::Uniform, space, 3);
        let xs: Vec<f32> = (0..200).map(|_| a.act().unwrap()).collect();
        assert!(xs.iter().all(|x| (-2.0..=2.0).contains(x)));
        assert!(xs.iter().any(|&x| x < -1.0) && xs.iter().any(|&x| x > 1.0));
    }

    #[test]
    fn a_constant_push_left_never_reaches_the_flag_and_the_total_adds_up() {
        let mut env = MountainCar::new();
        let mut actor = Actor::new(Trivial::Constant(0usize), env.action_space(), 1);
        let (eps, total) = episodes(&mut env, &mut actor, 3, &mut rng::stream(1, "e")).unwrap();
        assert!(
            eps.iter()
                .all(|e| !e.terminated && e.steps == 200 && e.ret == -200.0)
        );
        assert_eq!(total, -600.0);
    }

    #[test]
    fn evaluate_all_is_policy_major_and_uses_the_named_stream() {
        let seeds = run_seeds(7, 2);
        let all = evaluate_all(CartPole::new, &seeds, "eval-env", 2).unwrap();
        let keys: Vec<(&str, u64)> = all.iter().map(|e| (e.policy.as_str(), e.seed)).collect();
        assert_eq!(
            keys,
            [
                ("random", 7),
                ("random", 8),
                ("action_0", 7),
                ("action_0", 8),
                ("action_1", 7),
                ("action_1", 8)
            ]
        );
        let mut env = CartPole::new();
        let mut actor = Actor::new(Trivial::Constant(0usize), env.action_space(), 8);
        let (_, total) =
            episodes(&mut env, &mut actor, 2, &mut rng::stream(8, "eval-env")).unwrap();
        assert_eq!(all[3].total, total);
        assert_eq!(all[3].mean_return(), total / 2.0);
        assert!(evaluate_all(CartPole::new, &seeds, "eval-env", 0).is_err());
    }

    #[test]
    fn a_constant_action_ends_cartpole_early() {
        let mut env = CartPole::new();
        let mut actor = Actor::new(Trivial::Constant(1usize), env.action_space(), 1);
        let (eps, _) = episodes(&mut env, &mut actor, 5, &mut rng::stream(2, "e")).unwrap();
        assert!(eps.iter().all(|e| e.terminated && e.steps < 20));
    }
}
