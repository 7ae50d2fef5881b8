//! One setting of 13.8.2's REINFORCE on Pendulum-v1 over a range of seeds, each seed's
//! deterministic evaluation set beside zero torque's on the same start states: how a setting
//! is tried before it becomes a variant of the section.
//!
//!     cargo run --release --example reinforce_pendulum_sweep -- bootstrapped 1500 10 10 2 gamma=0.9
//!
//! Arguments: the variant whose fixes it keeps (`corrected` or `bootstrapped`), updates, seeds,
//! first seed, threads, then any number of `setting=value` overrides of the chapter's learner
//! (`gamma`, `lr_actor`, `lr_critic`, `entropy_beta`, `episodes_per_update`,
//! `steps_per_episode`, `hidden`, `clip`). Each seed trains as the section's run of that
//! variant does ([`run_one`], the same streams) and is evaluated as the section evaluates it
//! (10 episodes of Pendulum-v1 with its 200-step limit, reset from the seed's `eval-env`
//! stream), which is also where zero torque is evaluated. Choose the setting on seeds other
//! than the page's (the page runs seeds 0–9), so that the page's test of it is not the test it
//! was picked by.

use rlbook::cost::{Account, charge};
use rlbook::deep::baselines::evaluate_all;
use rlbook::env::Pendulum;
use rlbook::reproductions::s13_08_2_reinforce::{Config, Variant, run_one};
use rlbook::section::Scale;
use rlbook::stats::onesided::paired_greater;
use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};

/// Applies one `setting=value` override to `cfg`'s learner.
fn set(cfg: &mut Config, kv: &str) -> anyhow::Result<()> {
    let (k, v) = kv
        .split_once('=')
        .ok_or_else(|| anyhow::anyhow!("expected setting=value, got {kv}"))?;
    let l = &mut cfg.learner;
    match k {
        "gamma" => l.gamma = v.parse()?,
        "lr_actor" => l.lr_actor = v.parse()?,
        "lr_critic" => l.lr_critic = v.parse()?,
        "entropy_beta" => l.entropy_beta = v.parse()?,
        "clip" => l.clip = v.parse()?,
        "episodes_per_update" => l.episodes_per_update = v.parse()?,
        "steps_per_episode" => l.steps_per_episode = v.parse()?,
        "hidden" => l.hidden = v.parse()?,
        other => anyhow::bail!("unknown setting {other}"),
    }
    Ok(())
}

fn main() -> anyhow::Result<()> {
    let args: Vec<String> = std::env::args().collect();
    let variant = match args.get(1).map_or("bootstrapped", String::as_str) {
        "corrected" => Variant::Corrected,
        "bootstrapped" => Variant::Bootstrapped,
        other => anyhow::bail!("variant must be corrected or bootstrapped, got {other}"),
    };
    let num = |i: usize, default: usize| args.get(i).map_or(Ok(default), |s| s.parse::<usize>());
    let (updates, seeds, first, threads) = (num(2, 1500)?, num(3, 10)?, num(4, 10)?, num(5, 2)?);
    let mut cfg = Config::for_scale(Scale::Full);
    cfg.updates = updates;
    for kv in args.iter().skip(6) {
        set(&mut cfg, kv)?;
    }
    let seed_list: Vec<u64> = (first..first + seeds).map(|s| s as u64).collect();
    let zero: Vec<f64> = evaluate_all(Pendulum::new, &seed_list, "eval-env", cfg.eval_episodes)?
        .into_iter()
        .filter(|e| e.policy == "zero_torque")
        .map(|e| e.mean_return())
        .collect();
    println!(
        "{variant:?} {updates} updates, {:?}",
        serde_json::to_string(&variant.learner(&cfg))?
    );
    let results = Mutex::new(vec![(f64::NAN, 0.0); seeds]);
    let next = AtomicUsize::new(0);
    std::thread::scope(|s| {
        let workers: Vec<_> = (0..threads.max(1))
            .map(|_| {
                s.spawn(|| -> anyhow::Result<()> {
                    loop {
                        let i = next.fetch_add(1, Ordering::Relaxed);
                        if i >= seeds {
                            return Ok(());
                        }
                        let account = Account::new();
                        let (record, curves) =
                            charge(Some(&account), || run_one(variant, seed_list[i], &cfg))?;
                        let cpu = account.total().as_secs_f64();
                        let tail = curves.iter().rev().take(100).map(|u| u.avg_reward);
                        let tail = tail.sum::<f64>() / curves.len().min(100) as f64;
                        println!(
                            "seed {}: eval {:.1}, zero torque {:.1}, last-100 reward {tail:.0}, CPU {cpu:.1} s",
                            seed_list[i], record.eval_return, zero[i]
                        );
                        results.lock().expect("results")[i] = (record.eval_return, cpu);
                    }
                })
            })
            .collect();
        workers
            .into_iter()
            .try_for_each(|w| w.join().expect("a worker panicked"))
    })?;
    let results = results.into_inner()?;
    let eval: Vec<f64> = results.iter().map(|r| r.0).collect();
    let mean = |xs: &[f64]| xs.iter().sum::<f64>() / xs.len() as f64;
    let wins = eval.iter().zip(&zero).filter(|(a, b)| a > b).count();
    println!(
        "mean eval {:.1} against zero torque {:.1}; above it in {wins} of {seeds} seeds; paired sign-flip p = {:.4}; CPU {:.1} s in all",
        mean(&eval),
        mean(&zero),
        paired_greater(&eval, &zero).p,
        results.iter().map(|r| r.1).sum::<f64>()
    );
    Ok(())
}
