//! A2C with rl-baselines3-zoo's Pendulum-v1 settings (`hyperparams/a2c.yml`: 8 envs,
//! observation and reward normalisation with γ 0.9, 1M steps, n_steps 8, gae_lambda 0.9,
//! vf_coef 0.4, RMSprop, a learning rate falling linearly from 7e-4, gSDE exploration with
//! log σ starting at −2, PyTorch's default initialisation) on our own learner,
//! [`rlbook::deep::a2c_sde`], seed after seed.
//!
//!     cargo run --release --example a2c_zoo_pendulum -- 10 0 2 1000000
//!
//! Arguments: seeds (default 1), first seed (default 0), threads (default 1) and total env
//! steps (default the zoo's 1,000,000). Per seed it prints the deterministic evaluation of
//! 13.8.2-reinforce (10 episodes of Pendulum-v1 with its 200-step limit, reset from the seed's
//! `eval-env` stream, the mean return per episode), which `tools/peers/a2c_pendulum_sb3.py`
//! applies to stable-baselines3's own runs; the mean raw return of the last 80 training
//! episodes (ten per env); and the CPU seconds of the thread that trained and evaluated it.

use rlbook::cost::{Account, charge};
use rlbook::deep::a2c_sde::{A2cSde, A2cSdeConfig};
use rlbook::deep::baselines::episodes_with;
use rlbook::env::Pendulum;
use rlbook::rng;
use std::sync::atomic::{AtomicUsize, Ordering};

/// Evaluation episodes per seed (13.8.2-reinforce's `Config::eval_episodes`).
const EVAL_EPISODES: usize = 10;

/// Training episodes in the closing mean (the last ten of each of the eight envs).
const LAST: usize = 80;

fn run(seed: u64, total: u64) -> anyhow::Result<String> {
    let account = Account::new();
    let line = charge(Some(&account), || -> anyhow::Result<String> {
        let mut cfg = A2cSdeConfig::zoo_pendulum();
        cfg.a2c.total_timesteps = total;
        let mut learner = A2cSde::pendulum(cfg, seed)?;
        learner.learn(|_, _| {})?;
        let (_, sum) = episodes_with(
            &mut Pendulum::new(),
            |obs| Ok(learner.mean_action(obs)),
            EVAL_EPISODES,
            &mut rng::stream(seed, "eval-env"),
        )?;
        let done = learner.episode_returns();
        let tail = &done[done.len().saturating_sub(LAST)..];
        let last = tail.iter().sum::<f64>() / tail.len().max(1) as f64;
        Ok(format!(
            "seed {seed}: mean eval return {:.2}, last {} training episodes {last:.1}, steps {}",
            sum / EVAL_EPISODES as f64,
            tail.len(),
            learner.timesteps()
        ))
    })?;
    Ok(format!(
        "{line}, CPU {:.1} s",
        account.total().as_secs_f64()
    ))
}

fn main() -> anyhow::Result<()> {
    let args: Vec<String> = std::env::args().collect();
    let arg = |i: usize, default: u64| args.get(i).map_or(Ok(default), |s| s.parse::<u64>());
    let (seeds, first, threads, total) = (arg(1, 1)?, arg(2, 0)?, arg(3, 1)?, arg(4, 1_000_000)?);
    let next = AtomicUsize::new(0);
    std::thread::scope(|s| {
        let workers: Vec<_> = (0..threads.max(1))
            .map(|_| {
                s.spawn(|| -> anyhow::Result<()> {
                    loop {
                        let i = next.fetch_add(1, Ordering::Relaxed) as u64;
                        if i >= seeds {
                            return Ok(());
                        }
                        println!("{}", run(first + i, total)?);
                    }
                })
            })
            .collect();
        workers
            .into_iter()
            .try_for_each(|w| w.join().expect("a worker panicked"))
    })
}
