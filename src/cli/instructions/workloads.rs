//! The fixed small workloads whose instruction counts CI compares with the committed ones: one
//! of each headline path, set up outside [`measured_workload`] and run inside it, so that the
//! count (callgrind `--toggle-collect`) covers exactly the work and nothing of the setup.
//! Every input is seeded, so each run executes the same instructions.

use anyhow::{Result, anyhow};
use rand::RngExt;
use rlbook::deep::a2c::{A2c, A2cConfig};
use rlbook::deep::dqn::{Batch, Head, Learner, LearnerConfig, TargetRule};
use rlbook::deep::ppo::{Ppo, PpoConfig};
use rlbook::deep::reinforce::{Reinforce, ReinforceConfig};
use rlbook::env::gridworld::Gridworld;
use rlbook::env::{Blackjack, CartPole, CliffWalking, Env, MountainCar, Pendulum, Taxi};
use rlbook::mdp::dp;
use rlbook::nn::AdamConfig;
use rlbook::rng;
use std::hint::black_box;

/// The function whose inclusive instruction count is the workload's cost. Its name is what
/// callgrind's `--toggle-collect` matches, so it must stay a real (never inlined) function.
#[inline(never)]
pub fn measured_workload(work: &mut dyn FnMut() -> Result<()>) -> Result<()> {
    black_box(work())
}

/// One counted workload: its name in the counts file and how to run it (what it runs, for the
/// performance page, is beside its name in [`rlbook::pages::perf::data::WORKLOADS`]).
pub struct Workload {
    /// Its key in `results/perf/instructions.json`.
    pub name: &'static str,
    /// Sets up and runs the workload, the counted part inside [`measured_workload`].
    pub run: fn() -> Result<()>,
}

/// Environment steps per env workload: enough for several resets of every env, few enough
/// that the whole check stays within seconds under valgrind.
const ENV_STEPS: usize = 1000;

/// Every counted workload, in the order the check runs and prints them.
pub const WORKLOADS: &[Workload] = &[
    Workload {
        name: "env_step/CartPole-v1",
        run: || env_steps(CartPole::new(), discrete(2)),
    },
    Workload {
        name: "env_step/Pendulum-v1",
        run: || {
            let mut r = rng::stream(0, "cost-torques");
            let torques = (0..ENV_STEPS)
                .map(|_| r.random_range(-2.0f32..2.0))
                .collect();
            env_steps(Pendulum::new(), torques)
        },
    },
    Workload {
        name: "env_step/MountainCar-v0",
        run: || env_steps(MountainCar::new(), discrete(3)),
    },
    Workload {
        name: "env_step/Taxi-v3",
        run: || env_steps(Taxi::new(), discrete(6)),
    },
    Workload {
        name: "env_step/CliffWalking-v1",
        run: || env_steps(CliffWalking::new(), discrete(4)),
    },
    Workload {
        name: "env_step/Blackjack-v1",
        run: || env_steps(Blackjack::new(), discrete(2)),
    },
    Workload {
        name: "dqn_update",
        run: dqn_update,
    },
    Workload {
        name: "ppo_minibatch_update",
        run: ppo_minibatch_update,
    },
    Workload {
        name: "vi_sweep_10000",
        run: vi_sweep,
    },
    Workload {
        name: "reinforce_update",
        run: reinforce_update,
    },
    Workload {
        name: "a2c_episode_update",
        run: a2c_episode_update,
    },
];

/// The workload called `name`.
pub fn find(name: &str) -> Result<&'static Workload> {
    WORKLOADS
        .iter()
        .find(|w| w.name == name)
        .ok_or_else(|| anyhow!("no workload {name:?}"))
}

fn discrete(n: usize) -> Vec<usize> {
    let mut r = rng::stream(0, "cost-actions");
    (0..ENV_STEPS).map(|_| r.random_range(0..n)).collect()
}

fn env_steps<E: Env>(mut env: E, actions: Vec<E::Action>) -> Result<()> {
    let mut r = rng::stream(0, "cost-env");
    env.reset(&mut r)?;
    measured_workload(&mut || {
        let mut total = 0.0;
        for &a in &actions {
            let s = env.step(a)?;
            total += s.reward;
            black_box(&s.obs);
            if s.done() {
                env.reset(&mut r)?;
            }
        }
        black_box(total);
        Ok(())
    })
}

fn dqn_update() -> Result<()> {
    let cfg = LearnerConfig {
        obs_dim: 4,
        hidden: vec![64, 64],
        actions: 2,
        head: Head::Plain,
        target: TargetRule::Max,
        gamma: 0.99,
        adam: AdamConfig::adam(1e-3),
    };
    let mut learner = Learner::new(&cfg, &mut rng::stream(0, "init"))?;
    let batch = Batch::synthetic(&mut rng::stream(2, "batch"), 64);
    measured_workload(&mut || {
        black_box(learner.train_step(&batch)?);
        Ok(())
    })
}

fn ppo_minibatch_update() -> Result<()> {
    // Config A's networks and minibatch, on a rollout of exactly one minibatch (4 envs × 16
    // steps) trained for one epoch: `train` is then one minibatch update.
    let cfg = PpoConfig {
        n_steps: 16,
        batch_size: 64,
        n_epochs: 1,
        learning_rate: 3e-4,
        ..PpoConfig::sb3_default()
    };
    let envs = (0..cfg.n_envs).map(|_| Pendulum::new()).collect();
    let mut ppo = Ppo::new(cfg, envs, 0)?;
    ppo.collect_rollout()?;
    measured_workload(&mut || {
        black_box(ppo.train()?);
        Ok(())
    })
}

fn vi_sweep() -> Result<()> {
    let mdp = Gridworld::generated(100).to_mdp()?;
    let mut v = vec![0.0; mdp.n_states()];
    // A partly converged V, as in the `vi_sweep` benchmark.
    for _ in 0..3 {
        dp::value_iteration_sweep(&mdp, &mut v, 0.9);
    }
    measured_workload(&mut || {
        black_box(dp::value_iteration_sweep(&mdp, &mut v, black_box(0.9)));
        Ok(())
    })
}

fn reinforce_update() -> Result<()> {
    let cfg = ReinforceConfig::chapter();
    let mut l = Reinforce::new(&cfg, &mut rng::stream(0, "a"), &mut rng::stream(0, "c"))?;
    l.collect(&mut rng::stream(0, "env"), &mut rng::stream(0, "pi"))?;
    measured_workload(&mut || {
        black_box(l.update(1)?);
        Ok(())
    })
}

fn a2c_episode_update() -> Result<()> {
    let mut l = A2c::new(&A2cConfig::chapter(), &mut rng::stream(0, "init"))?;
    let (mut e, mut p) = (rng::stream(0, "env"), rng::stream(0, "pi"));
    measured_workload(&mut || {
        black_box(l.train_episode(1, &mut e, &mut p)?);
        Ok(())
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_are_unique() {
        let mut names: Vec<&str> = WORKLOADS.iter().map(|w| w.name).collect();
        names.sort_unstable();
        names.dedup();
        assert_eq!(names.len(), WORKLOADS.len());
        assert!(find("dqn_update").is_ok());
        assert!(find("nothing").is_err());
    }

    /// The performance page lists the same workloads in the same order.
    #[test]
    fn the_page_describes_every_workload() {
        let here: Vec<&str> = WORKLOADS.iter().map(|w| w.name).collect();
        let page: Vec<&str> = rlbook::pages::perf::data::WORKLOADS
            .iter()
            .map(|(n, _)| *n)
            .collect();
        assert_eq!(here, page);
    }

    /// Every workload runs (natively, unmeasured) without error: a changed API or a config
    /// that no longer validates shows here rather than only under valgrind in CI.
    #[test]
    fn every_workload_runs() {
        for w in WORKLOADS {
            (w.run)().unwrap_or_else(|e| panic!("{}: {e:#}", w.name));
        }
    }
}
