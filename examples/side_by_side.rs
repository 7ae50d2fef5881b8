//! Times each peer comparison side by side: rlbook's `peer_workload NAME` and the Python
//! peer's `tools/peers/workload.py NAME` as whole processes, alternated (ours, theirs, ours,
//! theirs, ...) for several rounds, so that load from other jobs on a shared machine falls on
//! both sides. Each process's CPU seconds (user plus system, from the kernel's accounting of
//! the reaped child) are recorded per round in `tools/peers/results/side_by_side.json`, under
//! `rounds` (appended; everything else in the file is kept as it was).
//!
//! A round counts only on a quiet machine ([`rlbook::quiet`]): during each process, the CPU
//! time every other process used (the machine's busy time from `/proc/stat` less the child's
//! own) must stay at most `MAX_OTHER_SHARE` of one core. A refused round is recorded as
//! refused, with the share measured, and said on stderr; the batch of a workload runs until
//! `--rounds` rounds were quiet or `--max-refusals` were refused, and a workload that gave up
//! makes the program exit with an error after the others ran.
//!
//!     cargo build --release --example peer_workload --example side_by_side
//!     OMP_NUM_THREADS=1 target/release/examples/side_by_side --rounds 5 --python tools/.venv/bin/python 13.6.4
//!
//! Both processes run with `OMP_NUM_THREADS=1`; rlbook's examples use one thread.

use anyhow::{Context, Result, anyhow, bail};
use rlbook::quiet::record::{Batch, Round, run_batch};
use rlbook::quiet::run::run_measured;
use rlbook::quiet::stat;
use serde_json::{Value, json};
use std::path::{Path, PathBuf};
use std::process::Command;

/// The time now (UTC) as `YYYY-MM-DD HH:MM`, from `date -u` (no date crate for one field).
fn now() -> String {
    Command::new("date")
        .args(["-u", "+%Y-%m-%d %H:%M"])
        .output()
        .ok()
        .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
        .unwrap_or_default()
}

struct Args {
    out: Option<PathBuf>,
    rounds: usize,
    max_refusals: usize,
    python: String,
    workloads: Vec<String>,
}

/// Refused rounds a workload may have before its batch gives up: enough to ride out another
/// job's short burst, few enough that a busy machine is reported within minutes (the short
/// workloads' windows are 2 s each) rather than spun on.
const DEFAULT_MAX_REFUSALS: usize = 10;

/// Seconds to wait after a refused round before the next, so that a burst of other work can
/// end rather than refuse several rounds in a row.
const WAIT_AFTER_REFUSAL_S: u64 = 5;

fn parse_args() -> Result<Args> {
    let mut args = std::env::args().skip(1);
    let (mut rounds, mut python, mut workloads) = (3, "tools/.venv/bin/python".to_string(), vec![]);
    let mut max_refusals = DEFAULT_MAX_REFUSALS;
    // Another file than the committed one, for trying the program out.
    let mut out = None;
    while let Some(a) = args.next() {
        match a.as_str() {
            "--rounds" => {
                rounds = args.next().ok_or_else(|| anyhow!("--rounds N"))?.parse()?;
            }
            "--max-refusals" => {
                max_refusals = args
                    .next()
                    .ok_or_else(|| anyhow!("--max-refusals N"))?
                    .parse()?;
            }
            "--out" => out = Some(args.next().ok_or_else(|| anyhow!("--out PATH"))?.into()),
            "--python" => python = args.next().ok_or_else(|| anyhow!("--python PATH"))?,
            _ => workloads.push(a),
        }
    }
    if workloads.is_empty() || rounds == 0 || max_refusals == 0 {
        bail!(
            "usage: side_by_side [--rounds N] [--max-refusals N] [--python PATH] [--out FILE] WORKLOAD..."
        );
    }
    Ok(Args {
        out,
        rounds,
        max_refusals,
        python,
        workloads,
    })
}

/// The whole command that measured a batch (every workload it named, so that rerunning it
/// repeats the batch).
fn command(args: &Args) -> String {
    format!(
        "cargo build --release --example peer_workload --example side_by_side && OMP_NUM_THREADS=1 target/release/examples/side_by_side --rounds {} --python {} {}",
        args.rounds,
        args.python,
        args.workloads.join(" ")
    )
}

/// Appends `round` to the file's `rounds`, the file read again just before (another batch may
/// have written meanwhile) and written whole; everything else in it is kept as it was.
fn append(out: &Path, round: &Round) -> Result<()> {
    let mut doc: Value = match std::fs::read_to_string(out) {
        Ok(t) => {
            serde_json::from_str(&t).with_context(|| format!("{} does not parse", out.display()))?
        }
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => json!({}),
        Err(e) => return Err(e).with_context(|| format!("reading {}", out.display())),
    };
    let obj = doc
        .as_object_mut()
        .ok_or_else(|| anyhow!("{} is not a JSON object", out.display()))?;
    let rounds = obj.entry("rounds").or_insert_with(|| json!([]));
    rounds
        .as_array_mut()
        .ok_or_else(|| anyhow!("`rounds` in {} is not a list", out.display()))?
        .push(serde_json::to_value(round)?);
    rlbook::fsx::write_file_atomically(
        out,
        (serde_json::to_string_pretty(&doc)? + "\n").as_bytes(),
    )?;
    Ok(())
}

fn main() -> Result<()> {
    let args = parse_args()?;
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let ours: PathBuf = std::env::current_exe()?
        .parent()
        .ok_or_else(|| anyhow!("no directory for this executable"))?
        .join("peer_workload");
    if !ours.is_file() {
        bail!(
            "{} is missing: cargo build --release --example peer_workload",
            ours.display()
        );
    }
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| root.join("tools/peers/results/side_by_side.json"));
    let (cpu, cores) = (
        stat::this_cpu(),
        std::thread::available_parallelism().map_or(0, usize::from),
    );
    let cmd = command(&args);
    // The path `peer_workload` takes too: the same detection on the same CPU.
    let kernels = rlbook::nn::kernels::fused_kernel_path();
    let mut gave_up = Vec::new();
    for name in &args.workloads {
        let one_round = || -> rlbook::Result<Round> {
            let env = |c: &mut Command| {
                c.env("OMP_NUM_THREADS", "1").current_dir(root);
            };
            let mut ours_cmd = Command::new(&ours);
            ours_cmd.arg(name);
            env(&mut ours_cmd);
            let a = run_measured(&mut ours_cmd)?;
            // A refused rlbook process refuses the round: the peer's process (minutes, for
            // PPO) is not run for a round that cannot count.
            let b = if a.quiet() {
                let mut theirs = Command::new(&args.python);
                theirs.args(["tools/peers/workload.py", name]);
                env(&mut theirs);
                Some(run_measured(&mut theirs)?.into())
            } else {
                None
            };
            Ok(Round::new(name, a.into(), b, (&cpu, &now(), cores), &cmd).on_kernels(kernels))
        };
        let keep = |r: &Round, b: &Batch| -> rlbook::Result<()> {
            append(&out, r).map_err(|e| rlbook::Error::format(out.display().to_string(), e))?;
            match r.refusal() {
                None => eprintln!(
                    "{name}: quiet round {} of {}: rlbook {:.3} CPU-s, Python {:.3} CPU-s, ratio {:.1}",
                    b.quiet,
                    args.rounds,
                    r.rlbook.cpu_s,
                    r.python.map_or(f64::NAN, |p| p.cpu_s),
                    r.ratio().unwrap_or(f64::NAN),
                ),
                Some(why) => {
                    eprintln!(
                        "{name}: round refused ({} of at most {}): {why}",
                        b.refused, args.max_refusals
                    );
                    std::thread::sleep(std::time::Duration::from_secs(WAIT_AFTER_REFUSAL_S));
                }
            }
            Ok(())
        };
        let b = run_batch(args.rounds, args.max_refusals, one_round, keep)?;
        if b.gave_up(args.rounds) {
            eprintln!(
                "{name}: gave up after {} refused rounds with {} of {} quiet; run it again on a quiet machine",
                b.refused, b.quiet, args.rounds
            );
            gave_up.push(name.as_str());
        }
    }
    if !gave_up.is_empty() {
        bail!(
            "the machine was not quiet enough for: {} (the refused rounds are recorded as refused)",
            gave_up.join(", ")
        );
    }
    Ok(())
}
