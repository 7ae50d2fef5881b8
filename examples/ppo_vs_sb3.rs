//! Prints the comparison of our 13.8.2 PPO runs with stable-baselines3's own runs, the tables
//! the 13.8.2-ppo page renders at build time from the committed results
//! ([`rlbook::reproductions::ppo_sb3_page`]): evaluation rewards and final ep_rew_mean. Writes nothing.
//!
//!     cargo run --release --example ppo_vs_sb3

use std::path::Path;

fn main() -> anyhow::Result<()> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let md = rlbook::reproductions::ppo_sb3_page::tables(
        &root.join("results"),
        &root.join("tools/peers/results"),
    )?;
    print!("{md}");
    Ok(())
}
