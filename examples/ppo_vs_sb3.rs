//! Compares our 13.8.2 PPO evaluation rewards (`results/13.8.2-ppo/eval.csv`) with
//! stable-baselines3's own runs (`tools/peers/results/ppo_sb3_eval.csv`, from
//! `tools/peers/ppo_sb3.py`), prints the table and writes it to
//! `tools/peers/results/ppo_compare.md` (the book page includes it).
//!
//!     cargo run --release --example ppo_vs_sb3

use rlbook::reproductions::s13_08_ppo::{compare_with_sb3, read_eval_csv};
use std::path::Path;

fn main() -> anyhow::Result<()> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let ours = read_eval_csv(&root.join("results/13.8.2-ppo/eval.csv"))?;
    let sb3 = read_eval_csv(&root.join("tools/peers/results/ppo_sb3_eval.csv"))?;
    let md = compare_with_sb3(&ours, &sb3);
    print!("{md}");
    let out = root.join("tools/peers/results/ppo_compare.md");
    std::fs::write(&out, &md).map_err(|e| anyhow::anyhow!("{}: {e}", out.display()))?;
    Ok(())
}
