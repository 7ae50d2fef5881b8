//! One named workload of a peer comparison, as a whole process: the same work that
//! `tools/peers/workload.py NAME` does in the chapter's Python (or stable-baselines3), so the
//! two processes can be timed against each other (`examples/side_by_side.rs`).
//!
//!     cargo run --release --example peer_workload -- 13.6.4
//!
//! Names: see [`WORKLOADS`]. One thread; prints one line saying what was done (the work's
//! result is printed so that it cannot be optimised away).

use rlbook::reproductions::Scale;
use rlbook::reproductions::s13_06_1_blackjack_mc as bj;
use rlbook::reproductions::s13_06_2_td as td;
use rlbook::reproductions::s13_06_3_cliff_sarsa as cliff;
use rlbook::reproductions::s13_06_4_taxi_q_learning as taxi;
use rlbook::reproductions::s13_08_2_ppo;
use rlbook::tabular::mc::Indexing;

/// Every workload name with the work it stands for (the Python side's `WORKLOADS` lists the
/// same names with the same work).
const WORKLOADS: [(&str, &str); 6] = [
    ("13.6.1", "Blackjack MC control, 10,000 episodes"),
    (
        "13.6.2",
        "random walk, 100 runs of 100 episodes x 7 methods",
    ),
    ("13.6.3", "SARSA on CliffWalking, 5,000 episodes"),
    ("13.6.4", "Q-learning on Taxi, 1,000 episodes"),
    ("ppo-A", "PPO config A on Pendulum, trained and evaluated"),
    ("ppo-B", "PPO config B on Pendulum, trained and evaluated"),
];

fn run(name: &str) -> anyhow::Result<String> {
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
        "ppo-A" | "ppo-B" => {
            let config = &name[4..];
            let cfg = s13_08_2_ppo::Config::for_scale(Scale::Full);
            let rc = cfg
                .configs
                .iter()
                .find(|c| c.name == config)
                .ok_or_else(|| anyhow::anyhow!("no PPO config {config}"))?;
            let run = s13_08_2_ppo::run_one(rc, 0, |_, _| {})?;
            format!("eval {:.2}", run.mean_reward)
        }
        _ => {
            let names: Vec<&str> = WORKLOADS.iter().map(|(n, _)| *n).collect();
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
        .find(|(n, _)| *n == name)
        .map_or("", |(_, w)| w);
    // An example's output, not rlbook's CLI: stdout is its whole interface.
    println!("{name}: {work}: {result}");
    Ok(())
}
