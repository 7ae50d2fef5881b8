//! Fixed deep-learning workloads for timing whole processes and counting instructions, one
//! thread, nothing written:
//!
//! ```text
//! cargo run --release --example deep_workload -- gemm M K N REPS [rows|at]
//! cargo run --release --example deep_workload -- reinforce UPDATES
//! cargo run --release --example deep_workload -- a2c EPISODES
//! ```
//!
//! `gemm` repeats one fused f32 product of `m × k` by `k × n` (`rows`: a dense layer's forward
//! pass, from its bias; `at`: its weight gradient, `a` given transposed); `reinforce` runs that
//! many collect + update rounds of 13.8.2's chapter learner; `a2c` that many training episodes
//! of 13.8.3's. The work runs inside `measured`, a real function, so that callgrind can count
//! exactly it: `valgrind --tool=callgrind --toggle-collect='*measured*' <binary> reinforce 1`.

use anyhow::{Result, bail};
use rlbook::deep::a2c::{A2c, A2cConfig};
use rlbook::deep::reinforce::{Reinforce, ReinforceConfig};
use rlbook::nn::kernels::{Accumulate, Start, gemm_at_acc, gemm_from};
use rlbook::rng;
use std::hint::black_box;

/// The counted part of a workload.
#[inline(never)]
fn measured(work: &mut dyn FnMut() -> Result<()>) -> Result<()> {
    black_box(work())
}

fn arg(args: &[String], i: usize) -> Result<usize> {
    match args.get(i) {
        Some(s) => Ok(s.parse()?),
        None => bail!("missing argument {i}; see the example's doc comment"),
    }
}

fn main() -> Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    match args.first().map(String::as_str) {
        Some("gemm") => {
            let (m, k, n, reps) = (
                arg(&args, 1)?,
                arg(&args, 2)?,
                arg(&args, 3)?,
                arg(&args, 4)?,
            );
            let at = args.get(5).map(String::as_str) == Some("at");
            let a: Vec<f32> = (0..m * k)
                .map(|i| ((i * 37 % 101) as f32 - 50.0) / 31.0)
                .collect();
            let b: Vec<f32> = (0..k * n)
                .map(|i| ((i * 53 % 97) as f32 - 48.0) / 17.0)
                .collect();
            let bias: Vec<f32> = (0..n).map(|j| j as f32 * 0.01).collect();
            let mut c = vec![0.0f32; m * n];
            measured(&mut || {
                for _ in 0..reps {
                    if at {
                        gemm_at_acc(Accumulate::Fused, m, k, n, &a, &b, &mut c);
                    } else {
                        let a = black_box(&a);
                        gemm_from(Accumulate::Fused, Start::Row(&bias), m, k, n, a, &b, &mut c);
                    }
                }
                Ok(())
            })?;
            println!("gemm {m}x{k}x{n} x{reps}: c[0] = {}", black_box(c[0]));
        }
        Some("reinforce") => {
            let updates = arg(&args, 1)?;
            let cfg = ReinforceConfig::chapter();
            let mut l = Reinforce::new(&cfg, &mut rng::stream(0, "a"), &mut rng::stream(0, "c"))?;
            let (mut e, mut p) = (rng::stream(0, "env"), rng::stream(0, "pi"));
            let mut last = 0.0;
            measured(&mut || {
                for u in 0..updates {
                    l.collect(&mut e, &mut p)?;
                    last = l.update(u as u64)?.avg_reward;
                }
                Ok(())
            })?;
            println!("reinforce x{updates}: last average reward {last}");
        }
        Some("a2c") => {
            let episodes = arg(&args, 1)?;
            let mut l = A2c::new(&A2cConfig::chapter(), &mut rng::stream(0, "init"))?;
            let (mut e, mut p) = (rng::stream(0, "env"), rng::stream(0, "pi"));
            let mut last = 0.0;
            measured(&mut || {
                for ep in 0..episodes {
                    last = l.train_episode(ep as u64, &mut e, &mut p)?.env_return;
                }
                Ok(())
            })?;
            println!("a2c x{episodes}: last return {last}");
        }
        _ => bail!("usage: deep_workload gemm M K N REPS [rows|at] | reinforce N | a2c N"),
    }
    Ok(())
}
