//! A2C with rl-baselines3-zoo's MountainCar-v0 settings (`hyperparams/a2c.yml`: 16 envs,
//! observation and reward normalisation, 1M steps, ent_coef 0, otherwise stable-baselines3's
//! A2C defaults) on our own learner, [`rlbook::deep::a2c_vec`], seed after seed.
//!
//!     cargo run --release --example a2c_zoo_mountaincar -- 10 0 2 1000000
//!
//! Arguments: seeds (default 1), first seed (default 0), threads (default 1) and total env
//! steps (default the zoo's 1,000,000). Per seed it prints the greedy evaluation over 100
//! episodes of MountainCar-v0 (200-step limit) reset from the seed's `eval-env` stream, the
//! start states the chapter's A2C is evaluated on: the share reaching the flag, the mean
//! greedy return (−steps), the training episodes that reached the flag, and the CPU seconds
//! of the thread that trained and evaluated it.

use rlbook::cost::{Account, charge};
use rlbook::deep::a2c_vec::{A2cVec, A2cVecConfig};
use rlbook::env::MountainCar;
use rlbook::rng;
use std::sync::atomic::{AtomicUsize, Ordering};

/// Evaluation episodes per seed (the chapter's A2C protocol).
const EVAL_EPISODES: usize = 100;

fn run(seed: u64, total: u64) -> anyhow::Result<String> {
    let account = Account::new();
    let line = charge(Some(&account), || -> anyhow::Result<String> {
        let cfg = A2cVecConfig {
            total_timesteps: total,
            ..A2cVecConfig::zoo_mountain_car()
        };
        let mut learner = A2cVec::mountain_car(cfg, seed)?;
        learner.learn(|_, _| {})?;
        let eval = learner.evaluate(
            &mut MountainCar::new(),
            EVAL_EPISODES,
            &mut rng::stream(seed, "eval-env"),
        )?;
        let reached = eval.iter().filter(|e| e.1).count();
        let mean_return = -eval.iter().map(|e| f64::from(e.0)).sum::<f64>() / eval.len() as f64;
        let (episodes, goals) = learner.episodes();
        Ok(format!(
            "seed {seed}: greedy success {reached}/{EVAL_EPISODES}, mean greedy return {mean_return:.2}, \
             training episodes reaching the flag {goals}/{episodes}, steps {}",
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
