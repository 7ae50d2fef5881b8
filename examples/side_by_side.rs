//! Times each peer comparison side by side: rlbook's `peer_workload NAME` and the Python
//! peer's `tools/peers/workload.py NAME` as whole processes, alternated (ours, theirs, ours,
//! theirs, ...) for several rounds, so that load from other jobs on a shared machine falls on
//! both sides. Each process's CPU seconds (user plus system, from the kernel's accounting of
//! the reaped child) are recorded per round, with the ratio theirs/ours per round and its
//! median, minimum and maximum, in `tools/peers/results/side_by_side.json` (workloads measured
//! before and not named now are kept).
//!
//!     cargo build --release --example peer_workload --example side_by_side
//!     OMP_NUM_THREADS=1 target/release/examples/side_by_side --rounds 5 --python tools/.venv/bin/python 13.6.4
//!
//! Both processes run with `OMP_NUM_THREADS=1`; rlbook's examples use one thread.

use anyhow::{Context, Result, anyhow, bail};
use serde_json::{Value, json};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

/// One finished process: CPU seconds (user + system), wall seconds, peak resident memory.
struct Usage {
    cpu_s: f64,
    wall_s: f64,
    max_rss_kib: i64,
}

/// Runs `cmd` to its end and returns the kernel's account of it (`wait4`'s resource usage,
/// which counts every thread of the child, at microsecond resolution).
fn run_measured(cmd: &mut Command) -> Result<Usage> {
    let t0 = std::time::Instant::now();
    let child = cmd
        .stdout(Stdio::null())
        .spawn()
        .with_context(|| format!("starting {cmd:?}"))?;
    let pid = i32::try_from(child.id())?;
    let mut status = 0;
    // SAFETY: an all-zero rusage is a valid value of the plain C struct.
    let mut ru: libc::rusage = unsafe { std::mem::zeroed() };
    // SAFETY: `pid` is our own unreaped child; `status` and `ru` are valid for writes. The
    // `Child` is never waited on afterwards (dropping it does not wait).
    let r = unsafe { libc::wait4(pid, &mut status, 0, &mut ru) };
    let wall_s = t0.elapsed().as_secs_f64();
    if r != pid {
        bail!("wait4 on {cmd:?}: {}", std::io::Error::last_os_error());
    }
    if !(libc::WIFEXITED(status) && libc::WEXITSTATUS(status) == 0) {
        bail!("{cmd:?} failed (wait status {status})");
    }
    let secs = |t: libc::timeval| t.tv_sec as f64 + t.tv_usec as f64 * 1e-6;
    Ok(Usage {
        cpu_s: secs(ru.ru_utime) + secs(ru.ru_stime),
        wall_s,
        max_rss_kib: ru.ru_maxrss,
    })
}

/// The middle value (the mean of the two middle values for an even count).
fn median(xs: &[f64]) -> f64 {
    let mut v = xs.to_vec();
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

fn cpu_model() -> String {
    std::fs::read_to_string("/proc/cpuinfo")
        .unwrap_or_default()
        .lines()
        .find(|l| l.starts_with("model name"))
        .and_then(|l| l.split_once(':'))
        .map_or("unknown".into(), |(_, v)| v.trim().to_string())
}

/// The one-minute load average, which says how shared the machine was.
fn load_average() -> Option<f64> {
    std::fs::read_to_string("/proc/loadavg")
        .ok()?
        .split_whitespace()
        .next()?
        .parse()
        .ok()
}

/// Today's date (UTC) as YYYY-MM-DD, from `date -u` (no date crate for one field).
fn today() -> String {
    Command::new("date")
        .args(["-u", "+%Y-%m-%d"])
        .output()
        .ok()
        .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
        .unwrap_or_default()
}

struct Args {
    rounds: usize,
    python: String,
    workloads: Vec<String>,
}

fn parse_args() -> Result<Args> {
    let mut args = std::env::args().skip(1);
    let (mut rounds, mut python, mut workloads) = (3, "tools/.venv/bin/python".to_string(), vec![]);
    while let Some(a) = args.next() {
        match a.as_str() {
            "--rounds" => {
                rounds = args.next().ok_or_else(|| anyhow!("--rounds N"))?.parse()?;
            }
            "--python" => python = args.next().ok_or_else(|| anyhow!("--python PATH"))?,
            _ => workloads.push(a),
        }
    }
    if workloads.is_empty() || rounds == 0 {
        bail!("usage: side_by_side [--rounds N] [--python PATH] WORKLOAD...");
    }
    Ok(Args {
        rounds,
        python,
        workloads,
    })
}

/// One workload's record: the rounds so far on both sides and their ratios, with the whole
/// command that measured it (every workload it named, so that rerunning it repeats the batch).
fn summary(args: &Args, rust: &[Usage], py: &[Usage], load_before: Option<f64>) -> Value {
    let ratios: Vec<f64> = rust
        .iter()
        .zip(py)
        .map(|(a, b)| b.cpu_s / a.cpu_s)
        .collect();
    let side = |u: &[Usage]| {
        json!({
            "cpu_s": u.iter().map(|x| x.cpu_s).collect::<Vec<_>>(),
            "wall_s": u.iter().map(|x| x.wall_s).collect::<Vec<_>>(),
            "max_rss_kib": u.iter().map(|x| x.max_rss_kib).collect::<Vec<_>>(),
        })
    };
    json!({
        "rounds": ratios.len(),
        "rlbook": side(rust),
        "python": side(py),
        "ratio": {
            "median": median(&ratios),
            "min": ratios.iter().copied().fold(f64::INFINITY, f64::min),
            "max": ratios.iter().copied().fold(f64::NEG_INFINITY, f64::max),
        },
        "load_average": [load_before, load_average()],
        "date": today(),
        "cpu": cpu_model(),
        "logical_cores": std::thread::available_parallelism().map_or(0, usize::from),
        "command": format!(
            "cargo build --release --example peer_workload --example side_by_side && OMP_NUM_THREADS=1 target/release/examples/side_by_side --rounds {} --python {} {}",
            args.rounds, args.python, args.workloads.join(" ")
        ),
    })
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
    let out = root.join("tools/peers/results/side_by_side.json");
    for name in &args.workloads {
        let (mut rust, mut py) = (Vec::new(), Vec::new());
        let load_before = load_average();
        for round in 0..args.rounds {
            let a = run_measured(
                Command::new(&ours)
                    .arg(name)
                    .env("OMP_NUM_THREADS", "1")
                    .current_dir(root),
            )?;
            let b = run_measured(
                Command::new(&args.python)
                    .args(["tools/peers/workload.py", name])
                    .env("OMP_NUM_THREADS", "1")
                    .current_dir(root),
            )?;
            eprintln!(
                "{name} round {}: rlbook {:.3} CPU-s, Python {:.3} CPU-s, ratio {:.1}",
                round + 1,
                a.cpu_s,
                b.cpu_s,
                b.cpu_s / a.cpu_s
            );
            rust.push(a);
            py.push(b);
            // Written after every round, so that a batch cut short keeps the rounds it
            // finished (and says how many); the file is read again just before, so that
            // another batch's workloads written meanwhile are kept.
            let entry = summary(&args, &rust, &py, load_before);
            let mut doc: Value = std::fs::read_to_string(&out)
                .ok()
                .and_then(|t| serde_json::from_str(&t).ok())
                .unwrap_or_else(|| json!({"workloads": {}}));
            doc["workloads"][name] = entry;
            rlbook::fsx::write_file_atomically(
                &out,
                (serde_json::to_string_pretty(&doc)? + "\n").as_bytes(),
            )?;
        }
    }
    Ok(())
}
