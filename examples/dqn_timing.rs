//! Wall time of one 13.7.2 training run, for the comparison with `tools/peers/dqn_torch.py`:
//! `cargo run --release --example dqn_timing -- [variant] [episodes] [seed]` prints environment
//! steps and time per episode and per step (one thread; nothing is written).

use rlbook::reproductions::Scale;
use rlbook::reproductions::s13_07_2_dqn::{Config, VARIANTS, run_one};
use std::time::Instant;

fn main() -> anyhow::Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let name = args.first().map_or("faithful", String::as_str);
    let variant = VARIANTS
        .into_iter()
        .find(|v| v.name() == name)
        .ok_or_else(|| anyhow::anyhow!("unknown variant {name}"))?;
    let episodes: usize = args.get(1).map_or(Ok(500), |s| s.parse())?;
    let seed: u64 = args.get(2).map_or(Ok(0), |s| s.parse())?;
    // One greedy evaluation episode only: the peer does no evaluation.
    let cfg = Config {
        episodes,
        eval_episodes: 1,
        ..Config::for_scale(Scale::Full)
    };
    let t0 = Instant::now();
    let run = run_one(variant, seed, &cfg)?;
    let wall = t0.elapsed().as_secs_f64();
    let steps: u64 = run.lengths.iter().map(|&l| u64::from(l)).sum();
    println!(
        "variant {name}, seed {seed}, episodes {episodes}, env steps {steps}, capped {}",
        run.capped
    );
    println!(
        "wall {wall:.2} s: per episode {:.2} ms, per step {:.1} us",
        wall / episodes as f64 * 1e3,
        wall / steps as f64 * 1e6
    );
    Ok(())
}
