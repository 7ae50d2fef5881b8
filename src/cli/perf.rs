//! The book's performance page, generated from measurements only: criterion's estimates
//! (collected by `rlbook perf` into `results/perf/criterion.json`), the Python peers' timings
//! (`tools/peers/results/*.json`, written by `tools/peers/record.py`), stable-baselines3's runs
//! (`tools/peers/results/ppo_sb3_eval.csv`) and the section wall times in
//! `results/timings.json`. Nothing on the page is typed by hand; a missing measurement shows as
//! "–" and is listed under the tables.

mod arith;
pub mod compare;
mod derive;
pub mod history;
pub mod sections;
mod side_by_side;
mod trend;

use anyhow::{Context, Result, anyhow};
use rlbook::env::gridworld::Gridworld;
use serde_json::{Value, json};
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// Where `rlbook perf` writes the collected criterion estimates, relative to the results dir.
pub const CRITERION_FILE: &str = "perf/criterion.json";

/// One criterion benchmark's median time per iteration and its throughput.
#[derive(Debug, Clone, PartialEq)]
struct Bench {
    median_s: f64,
    /// Elements (or bytes) per iteration, if the benchmark declares a throughput.
    elements: Option<f64>,
    bytes: Option<f64>,
    /// The date it was collected on (YYYY-MM-DD), if recorded.
    collected: Option<String>,
}

/// "on D" when every benchmark was collected on one date, else "between D1 and D2".
fn collected_span(benches: &BTreeMap<String, Bench>, default: &str) -> String {
    let dates: std::collections::BTreeSet<&str> = benches
        .values()
        .map(|b| b.collected.as_deref().unwrap_or(default))
        .collect();
    match (dates.first(), dates.last()) {
        (Some(a), Some(b)) if a != b => format!("between {a} and {b}"),
        (Some(a), _) => format!("on {a}"),
        _ => format!("on {default}"),
    }
}

/// One peer timing: seconds for the work of one iteration of `bench` (or per element).
#[derive(Debug, Clone)]
struct PeerTiming {
    seconds: f64,
    per_element: bool,
}

/// One benchmark's estimate as criterion left it under its output directory.
#[derive(Debug, Clone, PartialEq)]
pub struct Fresh {
    /// Median time per iteration (ns) and its confidence interval.
    pub median_ns: f64,
    /// Lower bound of the median's confidence interval (ns).
    pub low_ns: f64,
    /// Upper bound of the median's confidence interval (ns).
    pub high_ns: f64,
    /// The fastest sample's time per iteration (ns), from criterion's `sample.json`: load on a
    /// shared machine only ever adds time, so the fastest sample moves far less between
    /// sittings than the median.
    pub fastest_ns: Option<f64>,
    /// criterion's throughput declaration (`{"Elements": n}`, `{"Bytes": n}` or null).
    pub throughput: Value,
    /// When criterion wrote the estimate (seconds since 1970, UTC).
    pub measured_unix: u64,
}

/// Every `<dir>/**/new/{benchmark,estimates}.json` pair under criterion's output directory,
/// by benchmark id.
pub fn read_criterion(criterion: &Path) -> Result<BTreeMap<String, Fresh>> {
    let mut benches = BTreeMap::new();
    walk(criterion, &mut benches)?;
    if benches.is_empty() {
        return Err(anyhow!(
            "no criterion estimates under {} (run `cargo bench` first)",
            criterion.display()
        ));
    }
    Ok(benches)
}

/// What [`collect`] did with the estimates file.
#[derive(Debug, Clone, PartialEq)]
pub enum Collected {
    /// Written, keeping this many benchmarks of the earlier file that the sitting lacks.
    Written {
        /// Earlier benchmarks kept.
        kept: usize,
    },
    /// Left as it was: the sitting measured only part of it on another CPU, and the page
    /// would set this machine's figures beside the other's.
    Unchanged {
        /// The file's CPU.
        theirs: String,
        /// This machine's CPU.
        ours: String,
    },
}

/// Writes the estimates in `fresh`, with a description of the machine, to `out` (atomically).
/// Benchmarks that `out` already holds and `fresh` lacks are kept with the date they were
/// collected on, so that re-measuring a few benchmarks leaves the others on the page; but only
/// on the same CPU: a partial sitting on another CPU leaves `out` unchanged.
pub fn collect(fresh: &BTreeMap<String, Fresh>, out: &Path) -> Result<Collected> {
    let machine = machine();
    let mut benches = serde_json::Map::new();
    if let Ok(old) = read_json(out) {
        let old_date = old.pointer("/machine/collected").cloned();
        let (theirs, ours) = (&old["machine"]["cpu"], &machine["cpu"]);
        let map = old["benches"].as_object().cloned().unwrap_or_default();
        let partial = map.keys().any(|id| !fresh.contains_key(id));
        if partial && theirs != ours {
            return Ok(Collected::Unchanged {
                theirs: theirs.as_str().unwrap_or("?").to_string(),
                ours: ours.as_str().unwrap_or("?").to_string(),
            });
        }
        for (id, mut b) in map {
            if b.get("collected").is_none()
                && let (Some(obj), Some(d)) = (b.as_object_mut(), &old_date)
            {
                obj.insert("collected".into(), d.clone());
            }
            benches.insert(id, b);
        }
    }
    let kept = benches.keys().filter(|id| !fresh.contains_key(*id)).count();
    for (id, f) in fresh {
        benches.insert(
            id.clone(),
            json!({
                "median_ns": f.median_ns,
                "low_ns": f.low_ns,
                "high_ns": f.high_ns,
                "throughput": f.throughput,
                "collected": date_of(f.measured_unix),
            }),
        );
    }
    let doc = json!({
        "machine": machine,
        "command": "cargo bench && cargo run --release -- perf",
        "benches": benches,
    });
    write_atomically(out, &(serde_json::to_string_pretty(&doc)? + "\n"))?;
    Ok(Collected::Written { kept })
}

fn walk(dir: &Path, into: &mut BTreeMap<String, Fresh>) -> Result<()> {
    let entries =
        std::fs::read_dir(dir).with_context(|| format!("reading directory {}", dir.display()))?;
    for entry in entries {
        let path = entry?.path();
        if !path.is_dir() {
            continue;
        }
        let (meta, est) = (path.join("benchmark.json"), path.join("estimates.json"));
        if path.file_name().is_some_and(|n| n == "new") && meta.is_file() && est.is_file() {
            let measured_unix = std::fs::metadata(&est)
                .and_then(|m| m.modified())
                .ok()
                .and_then(|t| t.duration_since(std::time::UNIX_EPOCH).ok())
                .map_or(0, |d| d.as_secs());
            let meta: Value = read_json(&meta)?;
            let est: Value = read_json(&est)?;
            let id = meta["full_id"]
                .as_str()
                .ok_or_else(|| anyhow!("{}: no full_id", path.display()))?;
            let median = &est["median"];
            let ns = |p: &str| median.pointer(p).and_then(Value::as_f64);
            let (Some(m), Some(lo), Some(hi)) = (
                ns("/point_estimate"),
                ns("/confidence_interval/lower_bound"),
                ns("/confidence_interval/upper_bound"),
            ) else {
                return Err(anyhow!("{}: no median estimate", path.display()));
            };
            into.insert(
                id.to_string(),
                Fresh {
                    median_ns: m,
                    low_ns: lo,
                    high_ns: hi,
                    fastest_ns: fastest_sample(&path.join("sample.json")),
                    throughput: meta["throughput"].clone(),
                    measured_unix,
                },
            );
        } else if path.file_name().is_none_or(|n| n != "report") {
            walk(&path, into)?;
        }
    }
    Ok(())
}

/// The smallest time per iteration among criterion's samples (`times[i] / iters[i]`).
fn fastest_sample(path: &Path) -> Option<f64> {
    let s = read_json(path).ok()?;
    let (times, iters) = (s["times"].as_array()?, s["iters"].as_array()?);
    times
        .iter()
        .zip(iters)
        .filter_map(|(t, n)| Some(t.as_f64()? / n.as_f64()?))
        .filter(|x| x.is_finite() && *x > 0.0)
        .min_by(f64::total_cmp)
}

fn read_json(path: &Path) -> Result<Value> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    serde_json::from_str(&text).with_context(|| format!("parsing {}", path.display()))
}

/// The machine the benchmarks ran on: CPU, cores, caches, SIMD flags, compiler, date.
pub fn machine() -> Value {
    let cpuinfo = std::fs::read_to_string("/proc/cpuinfo").unwrap_or_default();
    let cpu = cpuinfo
        .lines()
        .find(|l| l.starts_with("model name"))
        .and_then(|l| l.split_once(':'))
        .map_or("unknown", |(_, v)| v.trim())
        .to_string();
    let flags: Vec<&str> = cpuinfo
        .lines()
        .find(|l| l.starts_with("flags"))
        .map(|l| l.split_whitespace().collect())
        .unwrap_or_default();
    let simd: Vec<&str> = ["sse4_2", "avx", "avx2", "fma", "avx512f"]
        .into_iter()
        .filter(|f| flags.contains(f))
        .collect();
    let rustc = rustc_version();
    json!({
        "cpu": cpu,
        "logical_cores": std::thread::available_parallelism().map_or(0, usize::from),
        "cache_bytes": caches(),
        "simd_flags": simd,
        "rustc": rustc,
        "collected": today(),
    })
}

/// `rustc --version` of the toolchain on the path (or `$RUSTC`), empty if there is none.
pub fn rustc_version() -> String {
    std::process::Command::new(std::env::var("RUSTC").unwrap_or("rustc".into()))
        .arg("--version")
        .output()
        .ok()
        .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
        .unwrap_or_default()
}

/// Writes `text` to `path` whole or not at all: into a temporary file in the same directory,
/// then renamed over `path` (a rename within one file system is atomic).
pub fn write_atomically(path: &Path, text: &str) -> Result<()> {
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    }
    // Synced, renamed and under the directory's lock, like every file rlbook writes.
    rlbook::fsx::write_file_atomically(path, text.as_bytes())?;
    Ok(())
}

/// Data/unified cache sizes of cpu0 by level (`{"L1": .., "L2": .., "L3": ..}`), from sysfs.
fn caches() -> Value {
    let mut out = serde_json::Map::new();
    for i in 0..8 {
        let dir = format!("/sys/devices/system/cpu/cpu0/cache/index{i}");
        let read = |f: &str| std::fs::read_to_string(format!("{dir}/{f}")).ok();
        let (Some(level), Some(kind), Some(size)) = (read("level"), read("type"), read("size"))
        else {
            continue;
        };
        if kind.trim() == "Instruction" {
            continue;
        }
        let size = size.trim();
        let bytes = match size.strip_suffix('K') {
            Some(k) => k.parse::<u64>().ok().map(|k| k * 1024),
            None => size
                .strip_suffix('M')
                .and_then(|m| m.parse::<u64>().ok())
                .map(|m| m << 20),
        };
        if let Some(b) = bytes {
            out.insert(format!("L{}", level.trim()), b.into());
        }
    }
    Value::Object(out)
}

/// Today's UTC date as YYYY-MM-DD.
/// Today's date (UTC), YYYY-MM-DD.
pub fn today() -> String {
    date_of(now_unix())
}

/// Seconds since 1970 (UTC), now.
pub fn now_unix() -> u64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs())
}

/// The UTC date of `secs` since 1970 as YYYY-MM-DD (civil-from-days, so no date crate is needed
/// for one line).
pub fn date_of(secs: u64) -> String {
    let z = (secs / 86_400) as i64 + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    let y = yoe + era * 400 + i64::from(m <= 2);
    format!("{y:04}-{m:02}-{d:02}")
}

fn load_benches(results: &Path) -> Result<(Value, BTreeMap<String, Bench>)> {
    let doc = read_json(&results.join(CRITERION_FILE))?;
    let mut out = BTreeMap::new();
    if let Some(map) = doc["benches"].as_object() {
        for (id, b) in map {
            let f = |k: &str| b[k].as_f64().unwrap_or(f64::NAN) * 1e-9;
            out.insert(
                id.clone(),
                Bench {
                    median_s: f("median_ns"),
                    elements: b.pointer("/throughput/Elements").and_then(Value::as_f64),
                    bytes: b.pointer("/throughput/Bytes").and_then(Value::as_f64),
                    collected: b["collected"].as_str().map(String::from),
                },
            );
        }
    }
    Ok((doc["machine"].clone(), out))
}

/// Every peer JSON in `peers`, and the timings indexed by benchmark id.
fn load_peers(peers: &Path) -> Result<(Vec<Value>, BTreeMap<String, PeerTiming>)> {
    let mut docs = Vec::new();
    let mut index = BTreeMap::new();
    let Ok(entries) = std::fs::read_dir(peers) else {
        return Ok((docs, index));
    };
    let mut paths: Vec<PathBuf> = entries
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "json"))
        .collect();
    paths.sort();
    for p in paths {
        let doc = read_json(&p)?;
        let Some(timings) = doc["timings"].as_array() else {
            continue; // an older file without the shared schema
        };
        for t in timings {
            let (Some(bench), Some(s)) = (t["bench"].as_str(), t["seconds_per_iter"].as_f64())
            else {
                return Err(anyhow!(
                    "{}: a timing without bench or seconds",
                    p.display()
                ));
            };
            index.insert(
                bench.to_string(),
                PeerTiming {
                    seconds: s,
                    per_element: t["per_element"].as_bool().unwrap_or(false),
                },
            );
        }
        docs.push(doc);
    }
    Ok((docs, index))
}

/// Seconds as the shortest readable unit.
fn fmt_time(s: f64) -> String {
    if !s.is_finite() {
        return "–".into();
    }
    let (v, unit) = if s >= 1.0 {
        (s, "s")
    } else if s >= 1e-3 {
        (s * 1e3, "ms")
    } else if s >= 1e-6 {
        (s * 1e6, "µs")
    } else {
        (s * 1e9, "ns")
    };
    format!("{} {unit}", sig3(v))
}

/// Three significant digits, thousands separated, no exponent.
fn sig3(v: f64) -> String {
    let digits = if v.abs() >= 100.0 {
        0
    } else if v.abs() >= 10.0 {
        1
    } else {
        2
    };
    let s = format!("{v:.digits$}");
    let (int, frac) = s
        .split_once('.')
        .map_or((s.as_str(), None), |(a, b)| (a, Some(b)));
    let (sign, int) = int.strip_prefix('-').map_or(("", int), |i| ("-", i));
    let mut grouped = String::new();
    for (i, ch) in int.chars().enumerate() {
        if i > 0 && (int.len() - i) % 3 == 0 {
            grouped.push(',');
        }
        grouped.push(ch);
    }
    match frac {
        Some(f) => format!("{sign}{grouped}.{f}"),
        None => format!("{sign}{grouped}"),
    }
}

fn fmt_ratio(r: f64) -> String {
    if r.is_finite() {
        format!("{}×", sig3(r))
    } else {
        "–".into()
    }
}

/// A comparison row of the per-section table: our criterion benchmark against the peer timing
/// recorded under the same id.
struct SectionRow {
    section: &'static str,
    work: &'static str,
    bench: &'static str,
}

const SECTION_ROWS: &[SectionRow] = &[
    SectionRow {
        section: "13.6.1",
        work: "Blackjack MC control, 1,000 episodes",
        bench: "blackjack_mc_1000_episodes",
    },
    SectionRow {
        section: "13.6.2",
        work: "random walk, one run (100 episodes × 7 methods)",
        bench: "random_walk_td0_mc_100_episodes_7_methods",
    },
    SectionRow {
        section: "13.6.3",
        work: "SARSA on CliffWalking, 500 episodes",
        bench: "cliff_sarsa_500_episodes",
    },
    SectionRow {
        section: "13.6.4",
        work: "Q-learning on Taxi, 1,000 episodes",
        bench: "taxi_q_learning_1000_episodes",
    },
    SectionRow {
        section: "13.7.2",
        work: "DQN on CartPole, per environment step (30 episodes)",
        bench: "dqn_training/faithful_30_episodes",
    },
    SectionRow {
        section: "13.7.2",
        work: "one DQN update (batch 64, Adam)",
        bench: "dqn_train_step_4_64_64_2/batch_64_adam",
    },
    SectionRow {
        section: "13.8.2-reinforce",
        work: "one REINFORCE update (4 × 300 Pendulum steps)",
        bench: "pg/reinforce_update_faithful",
    },
    SectionRow {
        section: "13.8.3",
        work: "one A2C episode on MountainCar and its update",
        bench: "pg/a2c_episode_update",
    },
    SectionRow {
        section: "13.9.1",
        work: "ε-greedy bandit, one 1,000-pull run",
        bench: "bandit_1000_pulls/epsilon_greedy",
    },
    SectionRow {
        section: "13.9.1",
        work: "softmax bandit, one 1,000-pull run",
        bench: "bandit_1000_pulls/softmax",
    },
    SectionRow {
        section: "13.9.3",
        work: "Q-learning on the 5×5 grid, 500 episodes, unshaped",
        bench: "shaping_500_episodes/baseline",
    },
    SectionRow {
        section: "13.9.3",
        work: "the same, shaped",
        bench: "shaping_500_episodes/shaped",
    },
];

/// The PPO configs: (name, update benchmark). Both use the same 8,192-step rollout.
const PPO_CONFIGS: [(&str, &str); 2] = [("A", "ppo_update/config_A"), ("B", "ppo_update/config_B")];
const PPO_ROLLOUT: &str = "ppo_rollout/n_steps_2048_x_4_envs";

/// Our time and the peer's for the same work, or why one is missing.
fn pair(
    benches: &BTreeMap<String, Bench>,
    peers: &BTreeMap<String, PeerTiming>,
    id: &str,
) -> Option<(f64, f64)> {
    let b = benches.get(id)?;
    let p = peers.get(id)?;
    if p.per_element {
        Some((b.median_s / b.elements?, p.seconds))
    } else {
        Some((b.median_s, p.seconds))
    }
}

/// SB3's steps per CPU-second (mean, min, max, n) for `config`, from the runs that recorded
/// their CPU time.
fn sb3_speed(peers: &Path, config: &str) -> Result<Option<(f64, f64, f64, usize)>> {
    let path = peers.join("ppo_sb3_eval.csv");
    let Ok(mut rdr) = csv::Reader::from_path(&path) else {
        return Ok(None);
    };
    let headers = rdr.headers()?.clone();
    let col = |n: &str| headers.iter().position(|h| h == n);
    let (Some(c), Some(cpu), Some(ts)) = (col("config"), col("cpu_seconds"), col("timesteps"))
    else {
        return Ok(None);
    };
    let mut rates = Vec::new();
    for rec in rdr.records() {
        let rec = rec.with_context(|| format!("reading {}", path.display()))?;
        if &rec[c] != config {
            continue;
        }
        if let (Ok(cpu), Ok(ts)) = (rec[cpu].parse::<f64>(), rec[ts].parse::<f64>()) {
            rates.push(ts / cpu);
        }
    }
    if rates.is_empty() {
        return Ok(None);
    }
    let lo = rates.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = rates.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    Ok(Some((rlbook::stats::mean(&rates), lo, hi, rates.len())))
}

/// Writes `<results>/book/performance.md` from the measurements named in the module docs.
/// `peers` is `tools/peers/results`. Returns the path and the measurements that were missing.
pub fn write_performance_page(results: &Path, peers: &Path) -> Result<(PathBuf, Vec<String>)> {
    let (files, missing) = performance_files(results, peers)?;
    for (rel, text) in &files {
        write_if_changed(&results.join("book").join(rel), text)?;
    }
    Ok((results.join("book/performance.md"), missing))
}

/// Writes `text` to `path` unless the file already holds exactly that, so that building the
/// book from an up-to-date tree (as the tests do) leaves the committed files untouched.
pub fn write_if_changed(path: &Path, text: &str) -> Result<()> {
    if std::fs::read_to_string(path).is_ok_and(|old| old == text) {
        return Ok(());
    }
    rlbook::fsx::write_file_atomically(path, text.as_bytes())?;
    Ok(())
}

/// A generated file: its path under `<results>/book` and its text.
pub type GeneratedFile = (PathBuf, String);

/// The generated performance files, as (path under `<results>/book`, text), and the
/// measurements that were missing.
pub fn performance_files(
    results: &Path,
    peers: &Path,
) -> Result<(Vec<GeneratedFile>, Vec<String>)> {
    let (machine, benches) = load_benches(results)?;
    let (peer_docs, peer_index) = load_peers(peers)?;
    let pairs = side_by_side::load(peers)?;
    let timings = super::methods::timings_for_page(results);
    let mut missing = Vec::new();
    let mut md = String::new();

    let simd = machine["simd_flags"]
        .as_array()
        .map(|a| {
            a.iter()
                .filter_map(Value::as_str)
                .collect::<Vec<_>>()
                .join(", ")
        })
        .unwrap_or_default();
    writeln!(
        md,
        "Benchmarks collected {} from a {} ({} logical cores; SIMD: {simd}), built with {}.\n",
        collected_span(&benches, machine["collected"].as_str().unwrap_or("?")),
        machine["cpu"].as_str().unwrap_or("?"),
        machine["logical_cores"],
        machine["rustc"].as_str().unwrap_or("?"),
    )?;

    let (arith_md, arith_missing) = arith::section(sections::load_if_present(results)?.as_ref());
    md += arith_md.trim_start();
    missing.extend(arith_missing);

    // Per section.
    md += "\n### The chapter's loops against ours\n\n";
    md += "The same work in one thread: the chapter's Python (or PyTorch) loop timed by its peer script, and rlbook's criterion median. The last column is the wall time of the whole reproduction (all seeds and variants) from its start to its finish as `rlbook regenerate` runs it, at once with the others on both cores.\n\n";
    md += "The speed-up column divides the peer script's timing by criterion's median, taken in separate sittings; the next column is the same section's comparison timed side by side as whole processes (the section below), where one exists.\n\n";
    md += "| section | work | chapter's Python | rlbook | speed-up | side by side [range] | whole reproduction in rlbook |\n|---|---|---|---|---|---|---|\n";
    // Each section's rows also go to `book/perf/<section>.md`, which its own page includes.
    let mut per_section: BTreeMap<&str, String> = BTreeMap::new();
    for row in SECTION_ROWS {
        let (ours, theirs) = match pair(&benches, &peer_index, row.bench) {
            Some(p) => p,
            None => {
                missing.push(format!("`{}` (rlbook or peer)", row.bench));
                (f64::NAN, f64::NAN)
            }
        };
        let wall = match timings.get(row.section).and_then(Value::as_f64) {
            None => "–".to_string(),
            // timings.json keeps tenths of a second.
            Some(s) if s < 0.05 => "< 0.1 s".to_string(),
            Some(s) => format!("{s:.1} s"),
        };
        let together = pairs
            .get(row.section)
            .map_or("–".to_string(), side_by_side::Pair::ratio_cell);
        writeln!(
            md,
            "| {} | {} | {} | {} | {} | {together} | {wall} |",
            row.section,
            row.work,
            fmt_time(theirs),
            fmt_time(ours),
            fmt_ratio(theirs / ours),
        )?;
        let sec = per_section.entry(row.section).or_insert_with(|| {
            "| work (one thread) | chapter's Python | rlbook | speed-up |\n|---|---|---|---|\n"
                .into()
        });
        writeln!(
            sec,
            "| {} | {} | {} | {} |",
            row.work,
            fmt_time(theirs),
            fmt_time(ours),
            fmt_ratio(theirs / ours),
        )?;
    }

    // Environments.
    md += "\n### Environment steps against Gymnasium 1.2.3\n\n";
    md += "Random actions, resets at episode ends, `gym.make` with its wrappers on the Python side.\n\n";
    md += "| environment | Gymnasium steps/s | rlbook steps/s | speed-up |\n|---|---|---|---|\n";
    for (id, b) in benches.range("env_step/".to_string().."env_step0".to_string()) {
        let name = id.trim_start_matches("env_step/");
        let Some(p) = peer_index.get(id) else {
            continue; // our own environments (the chapter's grids, the bandit) have no peer
        };
        let (Some(n), false) = (b.elements, p.per_element) else {
            missing.push(format!("`{id}` throughput"));
            continue;
        };
        writeln!(
            md,
            "| {name} | {} | {} | {} |",
            sig3(n / p.seconds),
            sig3(n / b.median_s),
            fmt_ratio(p.seconds / b.median_s),
        )?;
    }

    // PPO.
    md += "\n### PPO against stable-baselines3\n\n";
    md += "Two measurements. Side by side: both whole runs (training and the chapter's evaluation, one thread) as processes alternated in one run, the speed-up being stable-baselines3's CPU seconds over ours per round, median and [range] (the section below has the command). Separately: stable-baselines3's steps per CPU-second of training, the mean (and range) over its recorded runs of `tools/peers/ppo_sb3.py`, against the criterion medians of one 8,192-step rollout plus one update, timed in separate sittings.\n\n";
    let mut ppo_table = String::from(
        "| config | side by side: stable-baselines3 CPU time | rlbook CPU time | speed-up [range] (rounds) | separately: stable-baselines3 steps/CPU-s (runs) | rlbook steps/s | speed-up |\n|---|---|---|---|---|---|---|\n",
    );
    for (config, update) in PPO_CONFIGS {
        let ours = match (benches.get(PPO_ROLLOUT), benches.get(update)) {
            (Some(r), Some(u)) => r.elements.map(|n| n / (r.median_s + u.median_s)),
            _ => None,
        };
        let sb3 = sb3_speed(peers, config)?;
        if ours.is_none() {
            missing.push(format!("`{PPO_ROLLOUT}` or `{update}`"));
        }
        if sb3.is_none() {
            missing.push(format!("stable-baselines3 CPU time for config {config}"));
        }
        let ours = ours.unwrap_or(f64::NAN);
        let (sb3_text, ratio) = match sb3 {
            Some((m, lo, hi, n)) => (
                format!("{} [{} – {}] ({n})", sig3(m), sig3(lo), sig3(hi)),
                ours / m,
            ),
            None => ("–".into(), f64::NAN),
        };
        let together = match pairs.get(&format!("ppo-{config}")) {
            Some(p) => format!(
                "{} s | {} s | {} ({}) ",
                sig3(derive::median(&p.theirs)),
                sig3(derive::median(&p.ours)),
                p.ratio_cell(),
                p.rounds
            ),
            None => "– | – | – ".into(),
        };
        writeln!(
            ppo_table,
            "| {config} | {together}| {sb3_text} | {} | {} |",
            sig3(ours),
            fmt_ratio(ratio),
        )?;
    }
    md += &ppo_table;
    per_section.insert("13.8.2-ppo", ppo_table);
    md += &side_by_side::section(&pairs, &mut missing)?;

    // DP and memory bandwidth.
    md += "\n### Value-iteration sweeps against memory bandwidth\n\n";
    let bw = |id: &str| {
        benches
            .get(id)
            .and_then(|b| b.bytes.map(|n| n / b.median_s))
    };
    let (triad, read) = (
        bw("memory_bandwidth/triad_f64_3x256MiB"),
        bw("memory_bandwidth/read_f64_256MiB"),
    );
    match (triad, read) {
        (Some(t), Some(r)) => writeln!(
            md,
            "Measured bandwidth of one core (arrays of 256 MiB, far beyond the caches): STREAM-style triad {:.1} GB/s, read-only sum {:.1} GB/s.\n",
            t / 1e9,
            r / 1e9
        )?,
        _ => missing.push("`memory_bandwidth/*`".into()),
    }
    md += "One in-place sweep on a generated n × n gridworld reads the whole model (transition offsets, transitions, terminal flags) and reads and writes the value vector; the bytes column counts exactly those arrays, so the bandwidth column is a lower bound on the traffic the sweep causes. \"Fits in\" is the smallest cache level that holds all of them.\n\n";
    md += "| states | fits in | sweep time | state updates/s | bytes per sweep | GB/s | share of read bandwidth |\n|---|---|---|---|---|---|---|\n";
    let cache = |level: &str| {
        machine
            .pointer(&format!("/cache_bytes/{level}"))
            .and_then(Value::as_f64)
    };
    let mut sweeps: Vec<(usize, &Bench)> = benches
        .iter()
        .filter_map(|(id, b)| Some((id.strip_prefix("vi_sweep/")?.parse().ok()?, b)))
        .collect();
    sweeps.sort_by_key(|(n, _)| *n);
    if sweeps.is_empty() {
        missing.push("`vi_sweep/*`".into());
    }
    for (n, b) in sweeps {
        let side = (n as f64).sqrt().round() as usize;
        let mdp = Gridworld::generated(side).to_mdp()?;
        let bytes = (mdp.model_bytes() + 2 * 8 * mdp.n_states()) as f64;
        let gbs = bytes / b.median_s / 1e9;
        let share = read.map_or("–".to_string(), |r| {
            format!("{:.0}%", 100.0 * bytes / b.median_s / r)
        });
        let fits = ["L1", "L2", "L3"]
            .into_iter()
            .find(|l| cache(l).is_some_and(|c| bytes <= c))
            .unwrap_or("memory only");
        writeln!(
            md,
            "| {} | {fits} | {} | {} | {} MB | {gbs:.1} | {share} |",
            sig3(n as f64),
            fmt_time(b.median_s),
            sig3(n as f64 / b.median_s),
            sig3(bytes / 1e6),
        )?;
    }

    // Network kernels.
    md += "\n### Network kernels against PyTorch\n\n";
    md += "| work | PyTorch (one thread) | rlbook | speed-up |\n|---|---|---|---|\n";
    for (id, work) in [
        ("nn_forward_4_64_64_2/batch_1", "forward 4-64-64-2, batch 1"),
        (
            "nn_forward_4_64_64_2/batch_64",
            "forward 4-64-64-2, batch 64",
        ),
        (
            "dqn_train_step_4_64_64_2/batch_64_adam",
            "DQN training step, batch 64",
        ),
    ] {
        let (ours, theirs) = pair(&benches, &peer_index, id).unwrap_or_else(|| {
            missing.push(format!("`{id}` (rlbook or peer)"));
            (f64::NAN, f64::NAN)
        });
        writeln!(
            md,
            "| {work} | {} | {} | {} |",
            fmt_time(theirs),
            fmt_time(ours),
            fmt_ratio(theirs / ours)
        )?;
    }
    let gflops = |id: &str| {
        benches
            .get(id)
            .and_then(|b| b.elements.map(|e| e / b.median_s / 1e9))
    };
    if let (Some(step), Some(peak)) = (
        gflops("dqn_train_step_4_64_64_2/batch_64_adam"),
        gflops("f32_peak_no_fma/mul_add_chains"),
    ) {
        writeln!(
            md,
            "\nArithmetic rates in the same build: the DQN step {step:.1} GFLOP/s, against {peak:.1} GFLOP/s for independent chains of separate multiplies and adds (`f32_peak_no_fma`, about the most one core issues without fused multiply-add).",
        )?;
    }
    if let (Some(sep), Some(fused)) = (
        gflops("nn_matmul_128x64x64/separate"),
        gflops("nn_matmul_128x64x64/fused"),
    ) {
        let fma_peak = gflops("f32_peak_fma/fma_chains")
            .map(|p| {
                format!(", against {p:.1} GFLOP/s for independent fused chains (`f32_peak_fma`)")
            })
            .unwrap_or_default();
        writeln!(
            md,
            "\nOne 128×64×64 matrix product (`nn_matmul_128x64x64`, PPO's dominant product) runs at {sep:.1} GFLOP/s with separate multiplies and adds and {fused:.1} GFLOP/s with fused multiply-adds (PPO's networks){fma_peak}.",
        )?;
    }

    // History of the tracked set.
    let history = history::load(&results.join(history::HISTORY_FILE))?;
    let tolerance = super::instructions::TOLERANCE;
    let counts = super::instructions::load(&results.join(super::instructions::COUNTS_FILE)).ok();
    let (trend_md, trend_files) =
        trend::section(&history, counts.as_ref(), compare::THRESHOLD, tolerance)?;
    md += &trend_md;

    // Provenance.
    md += "\n### Where the numbers come from\n\n";
    md += "| peer | command | date | CPU | versions |\n|---|---|---|---|---|\n";
    for d in &peer_docs {
        let versions = d["versions"]
            .as_object()
            .map(|m| {
                m.iter()
                    .map(|(k, v)| format!("{k} {}", v.as_str().unwrap_or("?")))
                    .collect::<Vec<_>>()
                    .join(", ")
            })
            .unwrap_or_default();
        writeln!(
            md,
            "| {} | `{}` | {} | {} | {versions} |",
            d["peer"].as_str().unwrap_or("?"),
            d["command"].as_str().unwrap_or("?"),
            d["date"].as_str().unwrap_or("?"),
            d["cpu"].as_str().unwrap_or("?"),
        )?;
    }
    if !missing.is_empty() {
        md += "\nMissing measurements: ";
        md += &missing.join(", ");
        md += ".\n";
    }
    let mut files = Vec::new();
    for (section, table) in per_section {
        let text = format!(
            "{table}\nMeasured on {} ({}); how, and the commands: [Performance](performance.md).\n",
            machine["cpu"].as_str().unwrap_or("?"),
            machine["collected"].as_str().unwrap_or("?"),
        );
        files.push((PathBuf::from(format!("perf/{section}.md")), text));
    }
    files.extend(trend_files);
    files.push((PathBuf::from("performance.md"), md));
    // The prose's values and claims, beside the measurements they come from (`results/perf`).
    match derive::derive(&benches, &peer_index, peers, &pairs)? {
        Some(d) => {
            for (name, json) in [
                ("values.json", serde_json::to_string_pretty(&d.values)?),
                ("claims.json", serde_json::to_string_pretty(&d.claims)?),
            ] {
                files.push((Path::new("../perf").join(name), json + "\n"));
            }
        }
        None => {
            missing.push("the values the page's prose quotes (`results/perf/values.json`)".into())
        }
    }
    Ok((files, missing))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dates_are_civil() {
        let d = today();
        assert_eq!(d.len(), 10);
        assert!(d.starts_with("20"), "{d}");
        assert_eq!(date_of(0), "1970-01-01");
        assert_eq!(date_of(951_782_400), "2000-02-29");
        assert_eq!(date_of(1_767_225_599), "2025-12-31");
    }

    #[test]
    fn numbers_read_well() {
        assert_eq!(sig3(21_500_000.0), "21,500,000");
        assert_eq!(sig3(12.34), "12.3");
        assert_eq!(sig3(1.234), "1.23");
        assert_eq!(fmt_time(0.000_436), "436 µs");
        assert_eq!(fmt_time(12.9), "12.9 s");
        assert_eq!(fmt_ratio(f64::NAN), "–");
    }

    /// The committed measurements cover every comparison the page makes: a benchmark renamed
    /// without its peer (or a peer file not re-recorded) shows up here, not as a silent "–".
    #[test]
    fn the_committed_measurements_cover_the_page() {
        let root = Path::new(env!("CARGO_MANIFEST_DIR"));
        let tmp = tempfile::tempdir().unwrap();
        let results = tmp.path().join("results");
        std::fs::create_dir_all(results.join("perf")).unwrap();
        for f in [CRITERION_FILE, "timings.json"] {
            std::fs::copy(root.join("results").join(f), results.join(f)).unwrap();
        }
        let (path, missing) =
            write_performance_page(&results, &root.join("tools/peers/results")).unwrap();
        assert!(missing.is_empty(), "missing: {missing:?}");
        let page = std::fs::read_to_string(path).unwrap();
        for needle in [
            "| 13.6.4 |",
            "| CartPole-v1 |",
            "| A |",
            "| B |",
            "| 1,000,000 |",
        ] {
            assert!(page.contains(needle), "no `{needle}` in the page");
        }
    }

    /// The committed performance page and per-section tables are what the committed
    /// measurements give: a new peer or benchmark file without `rlbook perf` fails here.
    #[test]
    fn the_committed_performance_pages_are_up_to_date() {
        let root = Path::new(env!("CARGO_MANIFEST_DIR"));
        let (files, _) =
            performance_files(&root.join("results"), &root.join("tools/peers/results")).unwrap();
        for (rel, text) in files {
            let path = root.join("results/book").join(&rel);
            let committed = std::fs::read_to_string(&path).unwrap_or_default();
            assert!(
                committed == text,
                "{} is stale: run `cargo run --release -- perf` (or `-- book`)",
                path.display()
            );
        }
    }

    #[test]
    fn collect_reads_criterion_layout() {
        let tmp = tempfile::tempdir().unwrap();
        let new = tmp.path().join("crit/grp/fn/new");
        std::fs::create_dir_all(&new).unwrap();
        std::fs::write(
            new.join("benchmark.json"),
            r#"{"full_id":"grp/fn","throughput":{"Elements":10}}"#,
        )
        .unwrap();
        std::fs::write(
            new.join("sample.json"),
            r#"{"sampling_mode":"Linear","iters":[1.0,2.0,3.0],"times":[2100.0,3700.0,6000.0]}"#,
        )
        .unwrap();
        std::fs::write(
            new.join("estimates.json"),
            r#"{"median":{"point_estimate":2000.0,"confidence_interval":{"lower_bound":1900.0,"upper_bound":2100.0}}}"#,
        )
        .unwrap();
        let out = tmp.path().join("results/perf/criterion.json");
        // An earlier collection holds a benchmark this sitting did not measure: it is kept.
        std::fs::create_dir_all(out.parent().unwrap()).unwrap();
        let earlier = |cpu: &Value| {
            json!({
                "machine": {"collected": "2020-01-02", "cpu": cpu},
                "benches": {
                    "old/one": {"median_ns": 5.0, "low_ns": 4.0, "high_ns": 6.0, "throughput": null},
                    "grp/fn": {"median_ns": 1.0, "low_ns": 1.0, "high_ns": 1.0, "throughput": null},
                },
            })
            .to_string()
        };
        let fresh = read_criterion(&tmp.path().join("crit")).unwrap();
        assert!(fresh["grp/fn"].measured_unix > 1_600_000_000);
        assert_eq!(fresh["grp/fn"].fastest_ns, Some(1850.0));
        // Measured on another CPU, the earlier file is left alone.
        let other = earlier(&json!("another CPU"));
        std::fs::write(&out, &other).unwrap();
        assert!(matches!(
            collect(&fresh, &out).unwrap(),
            Collected::Unchanged { .. }
        ));
        assert_eq!(std::fs::read_to_string(&out).unwrap(), other);
        std::fs::write(&out, earlier(&machine()["cpu"])).unwrap();
        assert_eq!(
            collect(&fresh, &out).unwrap(),
            Collected::Written { kept: 1 }
        );
        let (_, b) = load_benches(&tmp.path().join("results")).unwrap();
        assert!((b["grp/fn"].median_s - 2e-6).abs() < 1e-18);
        assert_eq!(b["grp/fn"].elements, Some(10.0));
        assert_eq!(b["grp/fn"].collected.as_deref(), Some(today().as_str()));
        assert_eq!(b["old/one"].collected.as_deref(), Some("2020-01-02"));
        assert_eq!(
            collected_span(&b, "?"),
            format!("between 2020-01-02 and {}", today())
        );
        assert!(read_criterion(&tmp.path().join("nothing-here")).is_err());
    }

    #[test]
    fn written_files_are_whole() {
        let tmp = tempfile::tempdir().unwrap();
        let path = tmp.path().join("a/b.txt");
        write_atomically(&path, "one\n").unwrap();
        write_atomically(&path, "two\n").unwrap();
        assert_eq!(std::fs::read_to_string(&path).unwrap(), "two\n");
        assert_eq!(std::fs::read_dir(tmp.path().join("a")).unwrap().count(), 1);
    }
}
