//! Typed readers of the measurements the performance page is made from: criterion's estimates as
//! `rlbook perf` collects them (`results/perf/criterion.json`), the Python peers' timings
//! (`tools/peers/results/<peer>.json`, written by `tools/peers/record.py`), the section costs
//! (`results/perf/sections.json`), the committed instruction counts
//! (`results/perf/instructions.json`) and stable-baselines3's recorded runs
//! (`tools/peers/results/ppo_sb3_eval.csv`).

use crate::{Error, Result};
use serde::Deserialize;
use serde::de::DeserializeOwned;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Where `rlbook perf` writes the collected criterion estimates, relative to the results dir.
pub const CRITERION_FILE: &str = "perf/criterion.json";

/// The section costs, relative to the results directory.
pub const SECTIONS_FILE: &str = "perf/sections.json";

/// The committed instruction counts, relative to the results directory.
pub const COUNTS_FILE: &str = "perf/instructions.json";

/// stable-baselines3's evaluation runs, in `tools/peers/results`.
pub const SB3_EVAL_FILE: &str = "ppo_sb3_eval.csv";

/// `path` parsed as JSON into `T`, or an error naming the file.
pub fn read_json<T: DeserializeOwned>(path: &Path) -> Result<T> {
    let text = crate::fsx::read_regular(path).map_err(|e| Error::io(path, e))?;
    serde_json::from_str(&text)
        .map_err(|e| Error::format(path.display().to_string(), format!("does not parse: {e}")))
}

/// [`read_json`], `None` when the file does not exist.
pub fn read_json_if_present<T: DeserializeOwned>(path: &Path) -> Result<Option<T>> {
    if !path.exists() {
        return Ok(None);
    }
    read_json(path).map(Some)
}

/// The machine the benchmarks ran on, as `rlbook perf` describes it.
#[derive(Debug, Clone, Default, PartialEq, Deserialize)]
pub struct MachineInfo {
    /// CPU model name.
    #[serde(default)]
    pub cpu: Option<String>,
    /// Logical cores the process could use.
    #[serde(default)]
    pub logical_cores: u64,
    /// Data/unified cache sizes of one core by level ("L1", "L2", "L3"), bytes.
    #[serde(default)]
    pub cache_bytes: BTreeMap<String, f64>,
    /// The SIMD flags the kernels care about.
    #[serde(default)]
    pub simd_flags: Vec<String>,
    /// `rustc --version` of the benchmarked build.
    #[serde(default)]
    pub rustc: Option<String>,
    /// The date of the collection (YYYY-MM-DD).
    #[serde(default)]
    pub collected: Option<String>,
}

/// criterion's throughput declaration of a benchmark: elements or bytes per iteration.
#[derive(Debug, Clone, Copy, Default, PartialEq, Deserialize)]
pub struct Throughput {
    /// Elements (steps, FLOPs, states: the benchmark says) per iteration.
    #[serde(rename = "Elements", default)]
    pub elements: Option<f64>,
    /// Bytes per iteration.
    #[serde(rename = "Bytes", default)]
    pub bytes: Option<f64>,
}

/// One benchmark as collected: criterion's median with its interval (ns per iteration).
#[derive(Debug, Clone, PartialEq, Deserialize)]
pub struct CollectedBench {
    /// Median time per iteration, ns.
    pub median_ns: f64,
    /// Lower bound of the median's confidence interval, ns.
    pub low_ns: f64,
    /// Upper bound of the median's confidence interval, ns.
    pub high_ns: f64,
    /// What one iteration does, if the benchmark declares it.
    #[serde(default)]
    pub throughput: Option<Throughput>,
    /// The date it was collected on (YYYY-MM-DD), where it differs from the file's.
    #[serde(default)]
    pub collected: Option<String>,
}

/// The whole `results/perf/criterion.json`.
#[derive(Debug, Clone, PartialEq, Deserialize)]
pub struct CriterionFile {
    /// Where the benchmarks ran.
    #[serde(default)]
    pub machine: MachineInfo,
    /// Every benchmark by criterion id.
    #[serde(default)]
    pub benches: BTreeMap<String, CollectedBench>,
}

/// One benchmark as the page uses it: seconds per iteration and what an iteration does.
#[derive(Debug, Clone, PartialEq)]
pub struct Bench {
    /// Median seconds per iteration.
    pub median_s: f64,
    /// Elements per iteration, if declared.
    pub elements: Option<f64>,
    /// Bytes per iteration, if declared.
    pub bytes: Option<f64>,
    /// The date it was collected on (YYYY-MM-DD), if recorded.
    pub collected: Option<String>,
}

impl CriterionFile {
    /// Reads `<results>/perf/criterion.json`, `None` when nothing has been collected.
    pub fn load(results: &Path) -> Result<Option<CriterionFile>> {
        read_json_if_present(&results.join(CRITERION_FILE))
    }

    /// Every benchmark in seconds, by criterion id.
    pub fn benches(&self) -> BTreeMap<String, Bench> {
        self.benches
            .iter()
            .map(|(id, b)| {
                let t = b.throughput.unwrap_or_default();
                (
                    id.clone(),
                    Bench {
                        median_s: b.median_ns * 1e-9,
                        elements: t.elements,
                        bytes: t.bytes,
                        collected: b.collected.clone(),
                    },
                )
            })
            .collect()
    }
}

/// One timing of a peer script: seconds for one iteration of the benchmark of the same id.
#[derive(Debug, Clone, PartialEq, Deserialize)]
pub struct PeerTimingRecord {
    /// The criterion id of the same work on our side.
    pub bench: String,
    /// Seconds per iteration (or per element, see `per_element`).
    pub seconds_per_iter: f64,
    /// Whether the time is per element of the benchmark's throughput (e.g. per env step).
    #[serde(default)]
    pub per_element: bool,
}

/// One peer file `tools/peers/results/<peer>.json`.
#[derive(Debug, Clone, PartialEq, Deserialize)]
pub struct PeerFile {
    /// The peer's name.
    #[serde(default)]
    pub peer: Option<String>,
    /// The command that recorded it.
    #[serde(default)]
    pub command: Option<String>,
    /// When (YYYY-MM-DD).
    #[serde(default)]
    pub date: Option<String>,
    /// On which CPU.
    #[serde(default)]
    pub cpu: Option<String>,
    /// The versions of Python and its packages.
    #[serde(default)]
    pub versions: BTreeMap<String, String>,
    /// Its timings; a file without them is not a timing file.
    #[serde(default)]
    pub timings: Option<Vec<PeerTimingRecord>>,
}

/// A peer timing as the page uses it.
#[derive(Debug, Clone, PartialEq)]
pub struct PeerTiming {
    /// Seconds per iteration (or per element).
    pub seconds: f64,
    /// Whether `seconds` is per element of the benchmark's throughput.
    pub per_element: bool,
}

/// The peer files that hold timings, in file-name order, and every timing by benchmark id.
pub fn load_peers(peers: &Path) -> Result<(Vec<PeerFile>, BTreeMap<String, PeerTiming>)> {
    let mut docs = Vec::new();
    let mut index = BTreeMap::new();
    let Ok(entries) = std::fs::read_dir(peers) else {
        return Ok((docs, index));
    };
    let mut paths: Vec<PathBuf> = entries
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "json"))
        // The side-by-side file has its own reader (`super::side_by_side`).
        .filter(|p| {
            p.file_name()
                .is_some_and(|n| n != super::side_by_side::FILE)
        })
        .collect();
    paths.sort();
    for p in paths {
        let doc: PeerFile = read_json(&p)?;
        let Some(timings) = &doc.timings else {
            continue;
        };
        for t in timings {
            index.insert(
                t.bench.clone(),
                PeerTiming {
                    seconds: t.seconds_per_iter,
                    per_element: t.per_element,
                },
            );
        }
        docs.push(doc);
    }
    Ok((docs, index))
}

/// One reproduction's last full-scale run, as `results/perf/sections.json` records it.
#[derive(Debug, Clone, PartialEq, Deserialize)]
pub struct SectionCost {
    /// CPU seconds of its own work, on every thread.
    pub cpu_s: f64,
    /// Seconds from its start to its finish (other reproductions may have run meanwhile).
    pub wall_s: f64,
    /// Matrix-product FLOPs with fused multiply-adds.
    pub flops_fused: u64,
    /// Matrix-product FLOPs with separate multiplies and adds.
    pub flops_separate: u64,
    /// Peak resident memory of its process, where it ran alone in one (bytes).
    #[serde(default)]
    pub peak_rss_bytes: Option<u64>,
    /// Peak heap of the reproduction itself (bytes), where recorded.
    #[serde(default)]
    pub peak_heap_bytes: Option<u64>,
    /// Its matrix products by shape, `[m, k, n, calls]` (an `m × k` by `k × n` product run
    /// `calls` times); empty in records made before shapes were counted.
    #[serde(default)]
    pub products: Vec<[u64; 4]>,
    /// Of those, the calls whose left operand was given transposed (a weight gradient), by the
    /// same `[m, k, n, calls]`; empty in records made before layouts were counted.
    #[serde(default)]
    pub transposed: Vec<[u64; 4]>,
    /// Its products timed alone after its run ([`super::alone`]); absent in records made
    /// before they were timed.
    #[serde(default)]
    pub products_alone: Option<super::alone::Alone>,
    /// Its element-wise work by kind (`rlbook::cost::Elementwise::name`): elements,
    /// parameters or environment steps; empty in records made before they were counted.
    #[serde(default)]
    pub elements: BTreeMap<String, u64>,
    /// The date of the run (YYYY-MM-DD).
    pub date: String,
}

/// The last run of the whole suite.
#[derive(Debug, Clone, PartialEq, Deserialize)]
pub struct Suite {
    /// Reproductions run.
    pub reproductions: usize,
    /// Threads of the pool.
    pub threads: usize,
    /// Seconds from the first start to the last finish.
    pub wall_s: f64,
    /// CPU seconds of all reproductions.
    pub cpu_s: f64,
    /// Peak resident memory of the process (bytes), if known.
    #[serde(default)]
    pub peak_rss_bytes: Option<u64>,
    /// The date of the run (YYYY-MM-DD).
    pub date: String,
}

/// The whole `results/perf/sections.json`.
#[derive(Debug, Clone, Default, PartialEq, Deserialize)]
pub struct Costs {
    /// The best rate of FMA chains (`fma_peak.vector_bits` wide) on one core, FLOP/s, measured
    /// by the last recording run; absent when that run's peak was refused. Read it through
    /// [`Costs::fma_peak`].
    #[serde(default)]
    pub fma_peak_flops_per_s: Option<f64>,
    /// The quiet gate's window around that peak ([`super::peak`]); absent in files written
    /// before the peak was gated.
    #[serde(default)]
    pub fma_peak: Option<super::peak::PeakSitting>,
    /// The same peak measured just before the run, FLOP/s, where both were quiet: how much the
    /// machine's speed moved while the run's CPU time was measured.
    #[serde(default)]
    pub fma_peak_before_flops_per_s: Option<f64>,
    /// The last whole suite.
    #[serde(default)]
    pub suite: Option<Suite>,
    /// By reproduction id.
    #[serde(default)]
    pub sections: BTreeMap<String, SectionCost>,
    /// The read-bandwidth probe of the last sitting that ran matrix products, quiet or
    /// refused; absent before any.
    #[serde(default)]
    pub bandwidth: Option<super::bandwidth::Probe>,
    /// The element-wise rates of the last sitting that ran matrix products, quiet or refused
    /// ([`super::elementwise`]); absent before any.
    #[serde(default)]
    pub elementwise: Option<super::elementwise::Rates>,
}

impl Costs {
    /// Reads `<results>/perf/sections.json`, `None` if it does not exist.
    pub fn load(results: &Path) -> Result<Option<Costs>> {
        read_json_if_present(&results.join(SECTIONS_FILE))
    }

    /// The FMA peak the page may use ([`super::peak::usable`]): none from a refused window.
    pub fn fma_peak(&self) -> Option<f64> {
        super::peak::usable(self.fma_peak_flops_per_s, self.fma_peak.as_ref())
    }
}

/// The committed instruction counts (`results/perf/instructions.json`) and what they were
/// measured with.
#[derive(Debug, Clone, PartialEq, Deserialize)]
pub struct Counts {
    /// `rustc --version` of the counted build.
    pub rustc: String,
    /// The cargo profile of the counted build.
    pub profile: String,
    /// The code path of the fused network products under valgrind.
    pub kernel_path: String,
    /// Instructions executed by each workload.
    pub counts: BTreeMap<String, u64>,
}

impl Counts {
    /// Reads `<results>/perf/instructions.json`, `None` if it does not exist.
    pub fn load(results: &Path) -> Result<Option<Counts>> {
        read_json_if_present(&results.join(COUNTS_FILE))
    }
}

/// The counted workloads of `rlbook instructions`, in the order the check runs them: name (its
/// key in the counts file) and what it runs. `src/cli/instructions/workloads.rs` runs them under
/// the same names (a test there checks the two lists agree).
pub const WORKLOADS: &[(&str, &str)] = &[
    (
        "env_step/CartPole-v1",
        "1,000 random-action steps with resets",
    ),
    (
        "env_step/Pendulum-v1",
        "1,000 random-torque steps with resets",
    ),
    (
        "env_step/MountainCar-v0",
        "1,000 random-action steps with resets",
    ),
    ("env_step/Taxi-v3", "1,000 random-action steps with resets"),
    (
        "env_step/CliffWalking-v1",
        "1,000 random-action steps with resets",
    ),
    (
        "env_step/Blackjack-v1",
        "1,000 random-action steps with resets",
    ),
    (
        "dqn_update",
        "one DQN training step, 4-64-64-2, batch 64, Adam",
    ),
    (
        "ppo_minibatch_update",
        "one PPO minibatch update (batch 64, config A's networks)",
    ),
    (
        "vi_sweep_10000",
        "one in-place value-iteration sweep, generated 100 × 100 grid",
    ),
    (
        "reinforce_update",
        "one REINFORCE update on 4 × 300 collected Pendulum steps (chapter's settings)",
    ),
    (
        "a2c_episode_update",
        "one A2C episode on MountainCar and its update (chapter's settings)",
    ),
];

/// One recorded stable-baselines3 run of `tools/peers/ppo_sb3.py`.
#[derive(Debug, Clone, PartialEq, Deserialize)]
pub struct Sb3Run {
    /// "A" or "B".
    pub config: String,
    /// The run's seed.
    pub seed: u64,
    /// Mean evaluation reward under the chapter's protocol.
    pub mean_reward: f64,
    /// CPU seconds inside `learn()`, where the run recorded them (older runs did not).
    #[serde(default, deserialize_with = "csv::invalid_option")]
    pub cpu_seconds: Option<f64>,
    /// Environment steps trained.
    #[serde(default, deserialize_with = "csv::invalid_option")]
    pub timesteps: Option<f64>,
}

/// Every run in `<peers>/ppo_sb3_eval.csv`, in file order; empty when the file is absent.
pub fn load_sb3_runs(peers: &Path) -> Result<Vec<Sb3Run>> {
    let path = peers.join(SB3_EVAL_FILE);
    // Absent is empty; anything there that is not a regular file (a FIFO would block the
    // read forever) is refused by read_regular.
    if !path.exists() {
        return Ok(Vec::new());
    }
    let text = crate::fsx::read_regular(&path).map_err(|e| Error::io(&path, e))?;
    let bad = |e: csv::Error| Error::format(path.display().to_string(), e);
    let mut rdr = csv::Reader::from_reader(text.as_bytes());
    rdr.deserialize().map(|r| r.map_err(bad)).collect()
}

/// stable-baselines3's steps per CPU-second for `config` over the runs that recorded their CPU
/// time: (mean, smallest, largest, runs), `None` without such runs.
pub fn sb3_speed(runs: &[Sb3Run], config: &str) -> Option<(f64, f64, f64, usize)> {
    let rates: Vec<f64> = runs
        .iter()
        .filter(|r| r.config == config)
        .filter_map(|r| Some(r.timesteps? / r.cpu_seconds?))
        .collect();
    if rates.is_empty() {
        return None;
    }
    let lo = rates.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = rates.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    Some((crate::stats::mean(&rates), lo, hi, rates.len()))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn root() -> &'static Path {
        Path::new(env!("CARGO_MANIFEST_DIR"))
    }

    /// Every committed measurement file parses into its reader.
    #[test]
    fn the_committed_measurements_parse() {
        let results = root().join("results");
        let c = CriterionFile::load(&results).unwrap().unwrap();
        assert!(c.benches.len() > 20 && c.machine.cpu.is_some());
        let b = c.benches();
        assert!(b["env_step/CartPole-v1"].elements.is_some());
        assert!(b["memory_bandwidth/read_f64_256MiB"].bytes.is_some());
        assert!(Costs::load(&results).unwrap().unwrap().sections.len() > 5);
        let counts = Counts::load(&results).unwrap().unwrap();
        for (name, _) in WORKLOADS {
            assert!(counts.counts.contains_key(*name), "{name}");
        }
        let peers = root().join("tools/peers/results");
        let (docs, index) = load_peers(&peers).unwrap();
        assert!(docs.len() >= 8 && index.contains_key("blackjack_mc_1000_episodes"));
        let runs = load_sb3_runs(&peers).unwrap();
        assert!(runs.iter().any(|r| r.cpu_seconds.is_none()));
        let (m, lo, hi, n) = sb3_speed(&runs, "A").unwrap();
        assert!(lo <= m && m <= hi && n >= 2, "{m} {lo} {hi} {n}");
        assert!(sb3_speed(&runs, "Z").is_none());
    }

    #[test]
    fn a_damaged_file_is_an_error_naming_it_and_an_absent_one_is_none() {
        let tmp = tempfile::tempdir().unwrap();
        assert_eq!(CriterionFile::load(tmp.path()).unwrap(), None);
        std::fs::create_dir_all(tmp.path().join("perf")).unwrap();
        std::fs::write(tmp.path().join(SECTIONS_FILE), "{").unwrap();
        let e = Costs::load(tmp.path()).unwrap_err().to_string();
        assert!(e.contains("sections.json"), "{e}");
    }
}
