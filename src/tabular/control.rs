//! One-episode loops of tabular TD control (Q-learning and SARSA) on environments with
//! discrete observations and actions, written the way the chapter's notebooks write them.

use super::{QTable, epsilon_greedy};
use crate::env::{Env, Step};
use crate::rng::Rng;
use crate::{Error, Result};

/// Hyperparameters of a one-step TD control loop.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TdParams {
    /// Step size α, in (0, 1].
    pub alpha: f64,
    /// Discount γ, in [0, 1].
    pub gamma: f64,
    /// Exploration probability ε, in [0, 1] (constant over the run).
    pub epsilon: f64,
    /// Whether the loop ends an episode on `truncated` (and bootstraps from the cut state). The
    /// chapter's loops read only `terminated`; with this off the caller should switch the
    /// environment's time limit off too, as the chapter's loop in effect does.
    pub honour_truncation: bool,
    /// Safety cap on the steps of one episode: exceeding it is an error, not a hang.
    pub max_steps: u64,
}

impl TdParams {
    /// The parameters of a loop with step size `alpha`, discount `gamma`, constant exploration
    /// `epsilon` and step cap `max_steps`, ending an episode on `truncated` only where
    /// `honour_truncation`; an error where [`TdParams::validate`] refuses them.
    pub fn checked(
        (alpha, gamma, epsilon): (f64, f64, f64),
        honour_truncation: bool,
        max_steps: u64,
    ) -> Result<TdParams> {
        let p = TdParams {
            alpha,
            gamma,
            epsilon,
            honour_truncation,
            max_steps,
        };
        p.validate()?;
        Ok(p)
    }

    /// Checks the ranges of α, γ, ε and that the step cap is positive.
    pub fn validate(&self) -> Result<()> {
        super::validate(self.alpha, self.gamma, self.epsilon)?;
        if self.max_steps == 0 {
            return Err(Error::InvalidConfig {
                field: "max_steps",
                reason: "must be positive".into(),
            });
        }
        Ok(())
    }
}

/// The settings a tabular TD-control experiment records, the chapter's loop over episodes
/// and the seeds run: a section's config holds them whole (`#[serde(flatten)]` keeps them
/// top-level fields of its summary's `config`, in this order) beside its own.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct TdSettings {
    /// Episodes per run.
    pub episodes: usize,
    /// Step size α, in (0, 1].
    pub alpha: f64,
    /// Discount γ, in [0, 1].
    pub gamma: f64,
    /// Constant exploration ε, in [0, 1].
    pub epsilon: f64,
    /// Runs (seeds) per variant.
    pub seeds: usize,
}

impl TdSettings {
    /// The loop's parameters ([`TdParams::checked`]), ending an episode on `truncated` only
    /// where `honour_truncation`, with step cap `max_steps`; an error for a run of no episode.
    pub fn params(&self, honour_truncation: bool, max_steps: u64) -> Result<TdParams> {
        if self.episodes == 0 {
            return Err(Error::InvalidConfig {
                field: "episodes",
                reason: "at least one episode".into(),
            });
        }
        TdParams::checked(
            (self.alpha, self.gamma, self.epsilon),
            honour_truncation,
            max_steps,
        )
    }

    /// Checks α, γ and ε ([`super::validate`]).
    pub fn validate(&self) -> Result<()> {
        super::validate(self.alpha, self.gamma, self.epsilon)
    }
}

/// What one episode did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EpisodeStats {
    /// Undiscounted sum of rewards.
    pub ret: f64,
    /// Number of steps taken.
    pub steps: u64,
    /// Whether it ended in a terminal state (false: cut by the time limit).
    pub terminated: bool,
}

fn too_long(what: &str, steps: u64) -> Error {
    Error::NonFinite {
        what: format!("{what}: episode exceeded the safety cap on its length"),
        step: steps,
    }
}

/// What a Q-learning loop may change about the chapter's, each with the chapter's behaviour as
/// its default: the action it takes (a shield restricts it), the reward it learns from
/// (shaping adds to it), the update's target (a shield bootstraps from the best allowed
/// action), and what it records of each step.
pub trait QHooks {
    /// The action in `s`: ε-greedy on `q` by default.
    fn act(&mut self, q: &QTable, s: usize, epsilon: f64, rng: &mut Rng) -> usize {
        epsilon_greedy(q, s, epsilon, rng)
    }
    /// The reward the learner is given for `step` from `s`: the environment's by default.
    fn reward(&mut self, _s: usize, step: &Step<usize>) -> f64 {
        step.reward
    }
    /// The update's target for reward `r` and `step`, or `None` for the chapter's
    /// [`QTable::q_learning_update`] (r + γ max Q(s′, ·), r alone after a terminal step).
    fn target(&self, _q: &QTable, _r: f64, _step: &Step<usize>, _gamma: f64) -> Option<f64> {
        None
    }
    /// Sees each step after its update, with the reward the learner was given.
    fn observe(&mut self, _given: f64, _step: &Step<usize>) {}
}

/// The chapter's loop, unchanged.
#[derive(Debug, Clone, Copy, Default)]
pub struct Chapter;

impl QHooks for Chapter {}

/// One Q-learning episode: ε-greedy behaviour, target r + γ max Q(s′, ·) (r alone after a
/// terminal transition). `env_rng` seeds the reset, `policy_rng` drives exploration.
pub fn q_learning_episode<E: Env<Obs = usize, Action = usize>>(
    env: &mut E,
    q: &mut QTable,
    p: &TdParams,
    env_rng: &mut Rng,
    policy_rng: &mut Rng,
) -> Result<EpisodeStats> {
    q_learning_episode_with(env, q, p, env_rng, policy_rng, &mut Chapter)
}

/// One Q-learning episode with `hooks` changing what [`QHooks`] lets them change; the return in
/// the stats is the environment's reward, whatever the learner was given.
pub fn q_learning_episode_with<E: Env<Obs = usize, Action = usize>, H: QHooks>(
    env: &mut E,
    q: &mut QTable,
    p: &TdParams,
    env_rng: &mut Rng,
    policy_rng: &mut Rng,
    hooks: &mut H,
) -> Result<EpisodeStats> {
    let mut s = env.reset(env_rng)?;
    let mut stats = EpisodeStats {
        ret: 0.0,
        steps: 0,
        terminated: false,
    };
    loop {
        let a = hooks.act(q, s, p.epsilon, policy_rng);
        let st = env.step(a)?;
        let r = hooks.reward(s, &st);
        match hooks.target(q, r, &st, p.gamma) {
            None => q.q_learning_update(s, a, r, st.obs, st.terminated, p.alpha, p.gamma),
            Some(target) => q.td_update(s, a, target, p.alpha),
        }
        .map_err(|_| nonfinite_q("Q-learning", stats.steps))?;
        hooks.observe(r, &st);
        stats.ret += st.reward;
        stats.steps += 1;
        s = st.obs;
        if st.terminated || (p.honour_truncation && st.truncated) {
            stats.terminated = st.terminated;
            return Ok(stats);
        }
        if stats.steps >= p.max_steps {
            return Err(too_long("Q-learning", stats.steps));
        }
    }
}

/// A run of the chapter's Q-learning loop: `episodes` episodes of [`q_learning_episode_with`]
/// on `env` from a zero table of `(states, actions)`, each reset drawn from the stream `"env"`
/// of `seed` and the exploration from its stream `explore`. `hooks` makes each episode's
/// hooks; `seen` is handed them with the episode's stats when it ends. Returns the table.
pub fn q_learning_run<E: Env<Obs = usize, Action = usize>, H: QHooks>(
    env: &mut E,
    (states, actions): (usize, usize),
    (p, episodes): (&TdParams, usize),
    (seed, explore): (u64, &str),
    mut hooks: impl FnMut() -> H,
    mut seen: impl FnMut(&H, &EpisodeStats),
) -> Result<QTable> {
    let mut env_rng = crate::rng::stream(seed, "env");
    let mut policy_rng = crate::rng::stream(seed, explore);
    let mut q = QTable::new(states, actions);
    for _ in 0..episodes {
        let mut h = hooks();
        let st = q_learning_episode_with(env, &mut q, p, &mut env_rng, &mut policy_rng, &mut h)?;
        seen(&h, &st);
    }
    Ok(q)
}

fn nonfinite_q(what: &str, step: u64) -> Error {
    Error::NonFinite {
        what: format!("{what} Q value"),
        step,
    }
}

/// One SARSA episode as the chapter writes it: the first action is drawn before the loop, the
/// next action is drawn in the new state (also when it is terminal, so the exploration stream
/// advances as the chapter's does) and the target is r + γ Q(s′, a′) (r alone after a terminal
/// transition, which equals the chapter's target because a terminal row is never updated).
pub fn sarsa_episode<E: Env<Obs = usize, Action = usize>>(
    env: &mut E,
    q: &mut QTable,
    p: &TdParams,
    env_rng: &mut Rng,
    policy_rng: &mut Rng,
) -> Result<EpisodeStats> {
    let mut s = env.reset(env_rng)?;
    let mut a = epsilon_greedy(q, s, p.epsilon, policy_rng);
    let mut stats = EpisodeStats {
        ret: 0.0,
        steps: 0,
        terminated: false,
    };
    loop {
        let st = env.step(a)?;
        let a2 = epsilon_greedy(q, st.obs, p.epsilon, policy_rng);
        q.sarsa_update(s, a, st.reward, st.obs, a2, st.terminated, p.alpha, p.gamma)
            .map_err(|_| nonfinite_q("SARSA", stats.steps))?;
        stats.ret += st.reward;
        stats.steps += 1;
        s = st.obs;
        a = a2;
        if st.terminated || (p.honour_truncation && st.truncated) {
            stats.terminated = st.terminated;
            return Ok(stats);
        }
        if stats.steps >= p.max_steps {
            return Err(too_long("SARSA", stats.steps));
        }
    }
}

/// The path the greedy policy of `q` takes from `start` under the deterministic `transition`,
/// until `is_goal` or `max_len` steps (a greedy policy can loop): the visited states, the
/// start included, and whether the goal was reached.
pub fn greedy_path(
    q: &QTable,
    start: usize,
    transition: impl Fn(usize, usize) -> (usize, f64, bool),
    max_len: usize,
) -> (Vec<usize>, f64, bool) {
    let mut path = vec![start];
    let mut s = start;
    let mut ret = 0.0;
    for _ in 0..max_len {
        let (next, r, done) = transition(s, q.greedy(s));
        ret += r;
        path.push(next);
        if done {
            return (path, ret, true);
        }
        s = next;
    }
    (path, ret, false)
}

/// The ε-greedy action probabilities of a deterministic policy: π(a|s) = ε/|A| plus 1 − ε on
/// `policy[s]`, flattened as `probs[s * n_actions + a]`.
pub fn epsilon_soft_probs(policy: &[usize], n_actions: usize, epsilon: f64) -> Vec<f64> {
    let mut probs = vec![epsilon / n_actions as f64; policy.len() * n_actions];
    for (s, &a) in policy.iter().enumerate() {
        probs[s * n_actions + a] += 1.0 - epsilon;
    }
    probs
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn checked_parameters_are_the_fields_and_refuse_what_validate_refuses() {
        let p = TdParams::checked((0.5, 1.0, 0.1), false, 7).unwrap();
        assert_eq!(
            (p.alpha, p.gamma, p.epsilon, p.max_steps),
            (0.5, 1.0, 0.1, 7)
        );
        assert!(!p.honour_truncation);
        assert!(TdParams::checked((0.5, 1.0, 0.1), true, 0).is_err());
        assert!(TdParams::checked((1.5, 1.0, 0.1), true, 7).is_err());
    }

    #[test]
    fn td_settings_give_the_loops_parameters_and_refuse_a_run_of_no_episode() {
        let s = TdSettings {
            episodes: 3,
            alpha: 0.5,
            gamma: 1.0,
            epsilon: 0.1,
            seeds: 2,
        };
        let p = s.params(true, 9).unwrap();
        assert_eq!(p, TdParams::checked((0.5, 1.0, 0.1), true, 9).unwrap());
        let none = TdSettings { episodes: 0, ..s };
        let e = none.params(false, 9).unwrap_err().to_string();
        assert!(e.contains("episodes"), "{e}");
        assert!(TdSettings { alpha: 0.0, ..s }.validate().is_err());
        // Flattened into a config, its fields stay top-level, in order, beside the config's own.
        #[derive(serde::Serialize, serde::Deserialize)]
        struct Config {
            #[serde(flatten)]
            td: TdSettings,
            cap: usize,
        }
        let json = serde_json::to_string(&Config { td: s, cap: 4 }).unwrap();
        assert_eq!(
            json,
            r#"{"episodes":3,"alpha":0.5,"gamma":1.0,"epsilon":0.1,"seeds":2,"cap":4}"#
        );
        let back: Config = serde_json::from_str(&json).unwrap();
        assert_eq!((back.td, back.cap), (s, 4));
    }
    use crate::env::CliffWalking;

    #[test]
    fn episodes_end_and_are_counted() {
        let mut env = CliffWalking::new();
        let mut q = QTable::new(48, 4);
        let p = TdParams {
            alpha: 0.5,
            gamma: 1.0,
            epsilon: 0.1,
            honour_truncation: false,
            max_steps: 1_000_000,
        };
        let (mut e, mut pr) = (crate::rng::stream(0, "env"), crate::rng::stream(0, "pol"));
        for _ in 0..50 {
            let st = sarsa_episode(&mut env, &mut q, &p, &mut e, &mut pr).unwrap();
            assert!(st.terminated && st.steps >= 13 && st.ret <= -13.0);
            let st = q_learning_episode(&mut env, &mut q, &p, &mut e, &mut pr).unwrap();
            assert!(st.terminated && st.steps >= 13);
        }
        let tight = TdParams { max_steps: 3, ..p };
        let mut fresh = QTable::new(48, 4);
        assert!(q_learning_episode(&mut env, &mut fresh, &tight, &mut e, &mut pr).is_err());
        let probs = epsilon_soft_probs(&[1, 0], 4, 0.2);
        assert_eq!(probs[1], 0.05 + 0.8);
        assert_eq!((probs[4], probs[5]), (0.05 + 0.8, 0.05));
    }

    /// Hooks that take only action 3, left (a shield that allows nothing else), learn from a
    /// reward shifted by 1, and count the steps they see.
    struct OnlyLeft {
        seen: u64,
        given: f64,
    }

    impl QHooks for OnlyLeft {
        fn act(&mut self, _: &QTable, _: usize, _: f64, _: &mut Rng) -> usize {
            3
        }
        fn reward(&mut self, _: usize, step: &Step<usize>) -> f64 {
            step.reward + 1.0
        }
        fn observe(&mut self, given: f64, _: &Step<usize>) {
            self.seen += 1;
            self.given += given;
        }
    }

    #[test]
    fn hooks_choose_the_action_and_reward_and_see_every_step() {
        let mut env = CliffWalking::new();
        let p = TdParams {
            alpha: 0.5,
            gamma: 1.0,
            epsilon: 0.1,
            honour_truncation: false,
            max_steps: 1_000_000,
        };
        let (mut e, mut pr) = (crate::rng::stream(0, "env"), crate::rng::stream(0, "pol"));
        // The chapter's hooks are the plain loop, draw for draw.
        let (mut a, mut b) = (QTable::new(48, 4), QTable::new(48, 4));
        let (mut e2, mut pr2) = (crate::rng::stream(0, "env"), crate::rng::stream(0, "pol"));
        for _ in 0..20 {
            let x = q_learning_episode(&mut env, &mut a, &p, &mut e, &mut pr).unwrap();
            let y = q_learning_episode_with(&mut env, &mut b, &p, &mut e2, &mut pr2, &mut Chapter)
                .unwrap();
            assert_eq!(x, y);
        }
        assert_eq!(a.row(36), b.row(36));
        // Moving left from the start (column 0) hits the wall: the episode never ends, so the
        // step cap ends it.
        let mut q = QTable::new(48, 4);
        let mut hooks = OnlyLeft {
            seen: 0,
            given: 0.0,
        };
        let tight = TdParams { max_steps: 5, ..p };
        let err = q_learning_episode_with(&mut env, &mut q, &tight, &mut e, &mut pr, &mut hooks);
        assert!(err.is_err());
        assert_eq!(hooks.seen, 5);
        // Each step costs -1, learnt as 0, so the one action tried stays at 0.
        assert_eq!(hooks.given, 0.0);
        assert_eq!(q.row(36), &[0.0, 0.0, 0.0, 0.0]);
    }
}
