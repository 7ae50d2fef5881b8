//! Wall-clock speed of one 13.8.2 PPO run on one thread, to set beside SB3's fps from
//! `tools/peers/ppo_sb3.py` (both count env steps, rollout collection and updates together).
//!
//!     cargo run --release --example ppo_speed -- A 0
//!
//! Arguments: config (`A` or `B`, default A) and seed (default 0). Prints the steps, seconds,
//! steps per second, final ep_rew_mean and the evaluation reward.

use rlbook::reproductions::Scale;
use rlbook::reproductions::s13_08_2_ppo::{Config, run_one};
use std::time::Instant;

fn main() -> anyhow::Result<()> {
    let args: Vec<String> = std::env::args().collect();
    let name = args.get(1).map_or("A", String::as_str);
    let seed: u64 = args.get(2).map_or(Ok(0), |s| s.parse())?;
    let cfg = Config::for_scale(Scale::Full);
    let rc = cfg
        .configs
        .iter()
        .find(|c| c.name.name() == name)
        .ok_or_else(|| anyhow::anyhow!("unknown config {name}; valid: A, B"))?;
    let t0 = Instant::now();
    let run = run_one(rc, seed, |_, _| {})?;
    let secs = t0.elapsed().as_secs_f64();
    let (steps, rew) = run.progress.last().copied().unwrap_or((0, f64::NAN));
    println!(
        "config {name} seed {seed}: {steps} steps in {secs:.2} s = {:.0} steps/s (train + eval wall time), final ep_rew_mean {rew:.2}, eval {:.2} +/- {:.2}",
        steps as f64 / secs,
        run.mean_reward,
        run.std_reward
    );
    Ok(())
}
