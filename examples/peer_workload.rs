//! One named workload of a peer comparison, as a whole process: the same work that
//! `tools/peers/workload.py NAME` does in the chapter's Python (or stable-baselines3), so the
//! two processes can be timed against each other (`examples/side_by_side.rs`).
//!
//!     cargo run --release --example peer_workload -- 13.6.4
//!
//! Names: see [`WORKLOADS`], and the workloads counted in environment steps,
//! `rlbook::pages::perf::side_by_side::PER_STEP` (the chapter's DQN loop, and each
//! environment's steps against Gymnasium), whose step counts are read from there. One thread;
//! prints one line saying what was done (the work's result is printed so that it cannot be
//! optimised away).

use rand::RngExt;
use rlbook::deep::a2c::{A2c, A2cConfig};
use rlbook::deep::dqn_loop;
use rlbook::deep::reinforce::{Reinforce, ReinforceConfig};
use rlbook::env::{Blackjack, CartPole, CliffWalking, Env, MountainCar, Pendulum, Taxi};
use rlbook::pages::perf::side_by_side::PER_STEP;
use rlbook::reproductions::Scale;
use rlbook::reproductions::s13_06_1_blackjack_mc as bj;
use rlbook::reproductions::s13_06_2_td as td;
use rlbook::reproductions::s13_06_3_cliff_sarsa as cliff;
use rlbook::reproductions::s13_06_4_taxi_q_learning as taxi;
use rlbook::reproductions::s13_07_2_dqn as dqn;
use rlbook::reproductions::s13_08_2_ppo;
use rlbook::reproductions::s13_09_1_bandit as bandit;
use rlbook::reproductions::s13_09_3_shaping as shaping;
use rlbook::rng;
use rlbook::tabular::mc::Indexing;

/// Every workload name with the work it stands for (the Python side's `WORKLOADS` lists the
/// same names with the same work).
const WORKLOADS: [(&str, &str); 12] = [
    ("13.6.1", "Blackjack MC control, 10,000 episodes"),
    (
        "13.6.2",
        "random walk, 100 runs of 100 episodes x 7 methods",
    ),
    ("13.6.3", "SARSA on CliffWalking, 5,000 episodes"),
    ("13.6.4", "Q-learning on Taxi, 1,000 episodes"),
    (
        "13.8.2-reinforce",
        "REINFORCE on Pendulum, 5 updates of 4 x 300 steps",
    ),
    (
        "13.8.3",
        "A2C on MountainCar, 20 episodes and their updates",
    ),
    (
        "13.9.1-epsilon_greedy",
        "epsilon-greedy bandit, 200 runs of 1,000 pulls",
    ),
    ("13.9.1-softmax", "softmax bandit, 50 runs of 1,000 pulls"),
    (
        "13.9.3-baseline",
        "Q-learning on the 5x5 grid, 20 learners of 500 episodes",
    ),
    (
        "13.9.3-shaped",
        "the same, shaped, 10 learners of 500 episodes",
    ),
    ("ppo-A", "PPO config A on Pendulum, trained and evaluated"),
    ("ppo-B", "PPO config B on Pendulum, trained and evaluated"),
];

/// Steps `env` through `actions`, drawn up front (as `tools/peers/workload.py` draws its own
/// from NumPy), resetting at every episode's end, terminated or truncated; says the total
/// reward and the episodes begun.
fn env_steps<E: Env>(mut env: E, actions: &[E::Action]) -> anyhow::Result<String> {
    let mut r = rng::stream(0, "peer-env");
    env.reset(&mut r)?;
    let (mut total, mut episodes) = (0.0, 1u64);
    for &a in actions {
        let s = env.step(a)?;
        total += s.reward;
        std::hint::black_box(&s.obs);
        if s.done() {
            env.reset(&mut r)?;
            episodes += 1;
        }
    }
    Ok(format!("reward {total}, {episodes} episodes begun"))
}

/// `steps` uniform discrete actions below `n` from the workload's own stream.
fn discrete(n: usize, steps: u64) -> Vec<usize> {
    let mut r = rng::stream(0, "peer-actions");
    (0..steps).map(|_| r.random_range(0..n)).collect()
}

/// A workload counted in environment steps ([`PER_STEP`]), `None` for another name.
fn per_step(name: &str) -> anyhow::Result<Option<String>> {
    let Some(&(_, _, steps)) = PER_STEP.iter().find(|(n, _, _)| *n == name) else {
        return Ok(None);
    };
    Ok(Some(match name {
        // The chapter's loop (13.7.2's faithful variant, as tools/peers/dqn_torch.py runs it),
        // stopped after exactly `steps` environment steps.
        "13.7.2" => {
            let cfg = dqn::Config::for_scale(Scale::Full);
            let run = dqn_loop::train_steps(&dqn::Variant::Faithful.spec(&cfg), 0, steps)?;
            format!("{} episodes begun", run.lengths.len())
        }
        "env-CartPole-v1" => env_steps(CartPole::new(), &discrete(2, steps))?,
        "env-MountainCar-v0" => env_steps(MountainCar::new(), &discrete(3, steps))?,
        "env-Pendulum-v1" => {
            let mut r = rng::stream(0, "peer-torques");
            let torques: Vec<f32> = (0..steps).map(|_| r.random_range(-2.0f32..2.0)).collect();
            env_steps(Pendulum::new(), &torques)?
        }
        "env-Taxi-v3" => env_steps(Taxi::new(), &discrete(6, steps))?,
        "env-CliffWalking-v1" => env_steps(CliffWalking::new(), &discrete(4, steps))?,
        "env-Blackjack-v1" => env_steps(Blackjack::new(), &discrete(2, steps))?,
        _ => anyhow::bail!("no work for the per-step workload {name}"),
    }))
}

fn run(name: &str) -> anyhow::Result<String> {
    if let Some(done) = per_step(name)? {
        return Ok(done);
    }
    Ok(match name {
        "13.6.1" => {
            let cfg = bj::Config {
                episodes: 10_000,
                ..bj::CONFIG
            };
            let run = bj::train(&cfg, Indexing::Faithful, 0)?;
            format!("{} curve points", run.curve.len())
        }
        "13.6.2" => {
            let cfg = td::config();
            let mut n = 0;
            for seed in 0..100 {
                n += td::compare_run(&cfg, seed)?.len();
            }
            format!("{n} curves")
        }
        "13.6.3" => {
            let cfg = cliff::Config {
                episodes: 5_000,
                ..cliff::CONFIG
            };
            let run = cliff::train(&cfg, cliff::Algo::Sarsa, 0)?;
            format!("{} episodes", run.returns.len())
        }
        "13.6.4" => {
            let run = taxi::train(&taxi::CONFIG, taxi::Variant::Faithful, 0)?;
            format!("{} episodes", run.returns.len())
        }
        // The chapter's REINFORCE as the peer runs it: every episode is cut at 300 steps and
        // Pendulum never ends earlier, so both sides do exactly 5 x 1,200 steps.
        "13.8.2-reinforce" => {
            let cfg = ReinforceConfig::chapter();
            let mut l = Reinforce::new(&cfg, &mut rng::stream(0, "a"), &mut rng::stream(0, "c"))?;
            let (mut e, mut p) = (rng::stream(0, "env"), rng::stream(0, "pi"));
            let mut loss = 0.0;
            for u in 1..=5 {
                l.collect(&mut e, &mut p)?;
                loss += l.update(u)?.actor_loss;
            }
            format!("actor loss sum {loss:.3}")
        }
        // MountainCar ends early only at the goal, which an untrained policy seldom reaches
        // in 200 steps, so both sides do close to 20 x 200 steps.
        "13.8.3" => {
            let mut l = A2c::new(&A2cConfig::chapter(), &mut rng::stream(0, "init"))?;
            let (mut e, mut p) = (rng::stream(0, "env"), rng::stream(0, "pi"));
            let mut steps = 0.0;
            for ep in 1..=20 {
                steps -= l.train_episode(ep, &mut e, &mut p)?.env_return;
            }
            format!("{steps} steps")
        }
        "13.9.1-epsilon_greedy" | "13.9.1-softmax" => {
            let cfg = bandit::config(Scale::Full);
            let want = &name["13.9.1-".len()..];
            let s = *cfg.strategies[..2]
                .iter()
                .find(|s| s.name() == want)
                .ok_or_else(|| anyhow::anyhow!("no bandit strategy {want}"))?;
            // Runs are counted so that the Python side takes a few seconds (a softmax pull
            // costs it about seven times an epsilon-greedy one).
            let runs = if want == "softmax" { 50 } else { 200 };
            let mut regret = 0.0;
            for seed in 0..runs {
                let run = bandit::run_one(&cfg, s, seed, 1000, 1000)?;
                regret += run.regret.last().copied().unwrap_or(0.0);
            }
            format!("mean regret {:.2}", regret / runs as f64)
        }
        "13.9.3-baseline" | "13.9.3-shaped" => {
            let cfg = shaping::config(Scale::Full);
            let shaped = name.ends_with("shaped");
            // The shaped learner costs the Python side about twice as much per run.
            let runs = if shaped { 10 } else { 20 };
            let mut n = 0;
            for seed in 0..runs {
                n += shaping::learn(&cfg, shaped, seed)?.steps.len();
            }
            format!("{n} episodes")
        }
        "ppo-A" | "ppo-B" => {
            let config = &name[4..];
            let cfg = s13_08_2_ppo::Config::for_scale(Scale::Full);
            let rc = cfg
                .configs
                .iter()
                .find(|c| c.name.name() == config)
                .ok_or_else(|| anyhow::anyhow!("no PPO config {config}"))?;
            let run = s13_08_2_ppo::run_one(rc, 0, |_, _| {})?;
            format!("eval {:.2}", run.mean_reward)
        }
        _ => {
            let names: Vec<&str> = WORKLOADS
                .iter()
                .map(|(n, _)| *n)
                .chain(PER_STEP.iter().map(|(n, _, _)| *n))
                .collect();
            anyhow::bail!("unknown workload {name}; valid: {}", names.join(", "))
        }
    })
}

fn main() -> anyhow::Result<()> {
    let name = std::env::args()
        .nth(1)
        .ok_or_else(|| anyhow::anyhow!("usage: peer_workload NAME"))?;
    let result = run(&name)?;
    let work = WORKLOADS
        .iter()
        .copied()
        .chain(PER_STEP.iter().map(|(n, w, _)| (*n, *w)))
        .find(|(n, _)| *n == name)
        .map_or("", |(_, w)| w);
    // An example's output, not rlbook's CLI: stdout is its whole interface.
    println!("{name}: {work}: {result}");
    Ok(())
}
