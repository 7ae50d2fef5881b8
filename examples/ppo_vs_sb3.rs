//! Compares our 13.8.2 PPO runs (`results/13.8.2-ppo/eval.csv`, `progress.csv`) with
//! stable-baselines3's own runs (`tools/peers/results/ppo_sb3_eval.csv`, `ppo_sb3_progress.csv`,
//! from `tools/peers/ppo_sb3.py`): evaluation rewards and final ep_rew_mean. Prints both tables
//! and writes them to `tools/peers/results/ppo_compare.md` (the book page includes it).
//!
//!     cargo run --release --example ppo_vs_sb3

use rlbook::reproductions::s13_08_2_ppo::{
    compare_with_sb3, read_eval_csv, read_final_ep_rew_mean,
};
use std::path::Path;

fn main() -> anyhow::Result<()> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let ours_dir = root.join("results/13.8.2-ppo");
    let peer_dir = root.join("tools/peers/results");
    let eval = compare_with_sb3(
        "eval reward",
        &read_eval_csv(&ours_dir.join("eval.csv"))?,
        &read_eval_csv(&peer_dir.join("ppo_sb3_eval.csv"))?,
    );
    let train = compare_with_sb3(
        "final ep_rew_mean",
        &read_final_ep_rew_mean(&ours_dir.join("progress.csv"))?,
        &read_final_ep_rew_mean(&peer_dir.join("ppo_sb3_progress.csv"))?,
    );
    let md = format!(
        "Evaluation reward (deterministic actions, the chapter's protocol per config):\n\n{eval}\n\
         Final training ep_rew_mean (last 100 episodes at the last rollout):\n\n{train}"
    );
    print!("{md}");
    let out = peer_dir.join("ppo_compare.md");
    std::fs::write(&out, &md).map_err(|e| anyhow::anyhow!("{}: {e}", out.display()))?;
    Ok(())
}
