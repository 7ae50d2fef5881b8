//! `rlbook perf`: collects criterion's estimates into `results/perf/criterion.json`, adds the
//! sitting to the benchmark history, and re-derives what the performance page's prose quotes
//! (`results/perf/values.json`, `claims.json`) and its history charts. The page itself is
//! rendered at build time by the pages layer ([`rlbook::pages::perf`]); nothing here writes a
//! page.

pub mod bandwidth;
pub mod compare;
mod criterion_files;
pub mod history;
pub mod sections;

use anyhow::{Context, Result, anyhow};
pub use criterion_files::Throughput;
use criterion_files::{BenchmarkJson, EstimatesJson, SampleJson};
use rlbook::fsx::DirLock;
use rlbook::pages::perf::Measurements;
use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Where `rlbook perf` writes the collected criterion estimates, relative to the results dir.
pub use rlbook::pages::perf::data::CRITERION_FILE;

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
    /// criterion's throughput declaration, if the benchmark makes one.
    pub throughput: Option<Throughput>,
    /// When criterion wrote the estimate (seconds since 1970, UTC).
    pub measured_unix: u64,
}

/// The machine the benchmarks ran on, as `results/perf/criterion.json` records it. The fields
/// are in the order of their names, the order the file has always had its keys in.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Machine {
    /// Data/unified cache sizes of cpu0 by level ("L1", "L2", "L3"), bytes.
    pub cache_bytes: BTreeMap<String, u64>,
    /// The date of the collection (UTC, YYYY-MM-DD).
    pub collected: String,
    /// The processor's identity (`rlbook::quiet::stat::cpu_identity`: model name, family,
    /// model, stepping and cache sizes; "unknown" when /proc/cpuinfo does not say).
    pub cpu: String,
    /// Logical cores the process could use (0 when unknown).
    pub logical_cores: usize,
    /// `rustc --version` of the toolchain on the path, empty if there is none.
    pub rustc: String,
    /// The SIMD flags the kernels care about that the CPU has.
    pub simd_flags: Vec<String>,
}

/// One benchmark in `results/perf/criterion.json` (ns per iteration), fields in the order of
/// their names like the file's keys.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
struct CollectedEntry {
    /// The date it was collected on (YYYY-MM-DD); absent in entries of old files.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    collected: Option<String>,
    high_ns: f64,
    low_ns: f64,
    median_ns: f64,
    /// criterion's declaration, null when there is none.
    #[serde(default)]
    throughput: Option<Throughput>,
}

/// `results/perf/criterion.json` as [`collect`] writes it (keys in the order of their names).
#[derive(Debug, Serialize)]
struct CollectedFile<'a> {
    benches: BTreeMap<String, CollectedEntry>,
    command: &'a str,
    machine: &'a Machine,
}

/// What [`collect`] reads of an earlier `results/perf/criterion.json`: its benchmarks, its CPU
/// and its date (files from before a field was written lack it).
#[derive(Debug, Deserialize)]
struct EarlierFile {
    #[serde(default)]
    machine: EarlierMachine,
    #[serde(default)]
    benches: BTreeMap<String, CollectedEntry>,
}

/// The earlier file's CPU and collection date.
#[derive(Debug, Default, Deserialize)]
struct EarlierMachine {
    #[serde(default)]
    cpu: Option<String>,
    #[serde(default)]
    collected: Option<String>,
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

/// The lock on `<results>/perf` that a command writing the performance files holds from its
/// first read to its last write, so that two of them never interleave (each writes through
/// [`write_locked`]; taking the lock a second time in the same process would wait forever).
pub fn lock(results: &Path) -> Result<DirLock> {
    Ok(DirLock::acquire(&results.join("perf"))?)
}

/// Writes `text` to `path`, a file in the directory `lock` holds, whole or not at all.
pub fn write_locked(lock: &DirLock, path: &Path, text: &str) -> Result<()> {
    let name = path
        .file_name()
        .and_then(|n| n.to_str())
        .filter(|_| path.parent() == Some(lock.dir()))
        .ok_or_else(|| {
            anyhow!(
                "{} is not a file of {}",
                path.display(),
                lock.dir().display()
            )
        })?;
    lock.write_file(name, text.as_bytes())?;
    Ok(())
}

/// Writes the estimates in `fresh`, with a description of the machine, to `out` (atomically,
/// in the directory `lock` holds). Benchmarks that `out` already holds and `fresh` lacks are
/// kept with the date they were collected on, so that re-measuring a few benchmarks leaves the
/// others on the page; but only on the same CPU: a partial sitting on another CPU leaves `out`
/// unchanged. An earlier file that does not parse is an error naming it (it is never replaced).
pub fn collect(fresh: &BTreeMap<String, Fresh>, out: &Path, lock: &DirLock) -> Result<Collected> {
    let machine = machine();
    let mut benches = BTreeMap::new();
    if let Some(old) = rlbook::pages::perf::data::read_json_if_present::<EarlierFile>(out)? {
        let theirs = old.machine.cpu;
        let partial = old.benches.keys().any(|id| !fresh.contains_key(id));
        if partial && theirs.as_deref() != Some(machine.cpu.as_str()) {
            return Ok(Collected::Unchanged {
                theirs: theirs.unwrap_or_else(|| "?".into()),
                ours: machine.cpu,
            });
        }
        for (id, mut b) in old.benches {
            // An entry from before entries were dated was collected with the whole file.
            if b.collected.is_none() {
                b.collected.clone_from(&old.machine.collected);
            }
            benches.insert(id, b);
        }
    }
    let kept = benches.keys().filter(|id| !fresh.contains_key(*id)).count();
    for (id, f) in fresh {
        benches.insert(
            id.clone(),
            CollectedEntry {
                collected: Some(date_of(f.measured_unix)),
                high_ns: f.high_ns,
                low_ns: f.low_ns,
                median_ns: f.median_ns,
                throughput: f.throughput,
            },
        );
    }
    let doc = CollectedFile {
        benches,
        command: "cargo bench && cargo run --release -- perf",
        machine: &machine,
    };
    write_locked(lock, out, &(serde_json::to_string_pretty(&doc)? + "\n"))?;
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
            let meta: BenchmarkJson = read_json(&meta)?;
            let median = read_json::<EstimatesJson>(&est)?.median;
            into.insert(
                meta.full_id,
                Fresh {
                    median_ns: median.point_estimate,
                    low_ns: median.confidence_interval.lower_bound,
                    high_ns: median.confidence_interval.upper_bound,
                    fastest_ns: fastest_sample(&path.join("sample.json")),
                    throughput: meta.throughput,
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
    let s: SampleJson = read_json(path).ok()?;
    s.times
        .iter()
        .zip(&s.iters)
        .map(|(t, n)| t / n)
        .filter(|x| x.is_finite() && *x > 0.0)
        .min_by(f64::total_cmp)
}

fn read_json<T: DeserializeOwned>(path: &Path) -> Result<T> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    serde_json::from_str(&text).with_context(|| format!("parsing {}", path.display()))
}

/// The machine the benchmarks ran on: CPU, cores, caches, SIMD flags, compiler, date.
pub fn machine() -> Machine {
    let cpuinfo = std::fs::read_to_string("/proc/cpuinfo").unwrap_or_default();
    let cache_bytes = caches();
    let cpu = rlbook::quiet::stat::cpu_identity(&cpuinfo, &cache_bytes);
    let flags: Vec<&str> = cpuinfo
        .lines()
        .find(|l| l.starts_with("flags"))
        .map(|l| l.split_whitespace().collect())
        .unwrap_or_default();
    let simd_flags = ["sse4_2", "avx", "avx2", "fma", "avx512f"]
        .into_iter()
        .filter(|f| flags.contains(f))
        .map(String::from)
        .collect();
    Machine {
        cache_bytes,
        collected: today(),
        cpu,
        logical_cores: std::thread::available_parallelism().map_or(0, usize::from),
        rustc: rustc_version(),
        simd_flags,
    }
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
fn caches() -> BTreeMap<String, u64> {
    rlbook::quiet::stat::this_cache_bytes()
}

#[cfg(test)]
fn caches_in(cache: &Path) -> BTreeMap<String, u64> {
    rlbook::quiet::stat::cache_bytes_in(cache)
}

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

/// The measurements the performance page is made from, under `results` and `peers`.
pub fn measurements(results: &Path, peers: &Path) -> Result<Measurements> {
    Ok(Measurements::load(results, peers)?)
}

/// Re-derives the performance page's values and claims (`<results>/perf/values.json`,
/// `claims.json`) and redraws its history charts (`<results>/perf/history_*.svg`) from the
/// committed measurements, each file written whole and only when it changed, in the directory
/// `lock` holds, removing a history chart the history no longer draws. Returns the files
/// written or removed and the measurements the page lacks.
pub fn write_derived(
    results: &Path,
    peers: &Path,
    lock: &DirLock,
) -> Result<(Vec<PathBuf>, Vec<String>)> {
    let m = measurements(results, peers)?;
    let (_, missing) = rlbook::pages::perf::page(&m)?;
    let dir = results.join("perf");
    let mut files: Vec<(PathBuf, String)> = Vec::new();
    if let Some(d) = rlbook::pages::perf::derive::derive(&m)? {
        files.push((
            dir.join(rlbook::results::VALUES_FILE),
            serde_json::to_string_pretty(&d.values)? + "\n",
        ));
        files.push((
            dir.join(rlbook::results::CLAIMS_FILE),
            serde_json::to_string_pretty(&d.claims)? + "\n",
        ));
    }
    let charts = rlbook::pages::perf::trend::charts(&m.history)?;
    let mut written = Vec::new();
    // A chart the history no longer draws (one sitting on the newest CPU) would be a stale
    // figure beside a page that does not show it; these files are rlbook's own.
    for name in rlbook::pages::perf::trend::chart_files() {
        let path = dir.join(name);
        if charts.iter().all(|(f, _)| *f != name) && path.is_file() {
            std::fs::remove_file(&path).with_context(|| format!("removing {}", path.display()))?;
            written.push(path);
        }
    }
    for (name, svg) in charts {
        files.push((dir.join(name), svg));
    }
    for (path, text) in files {
        if rlbook::fsx::read_regular(&path).is_ok_and(|old| old == text) {
            continue;
        }
        write_locked(lock, &path, &text)?;
        written.push(path);
    }
    Ok((written, missing))
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::{Value, json};

    #[test]
    fn dates_are_civil() {
        let d = today();
        assert_eq!(d.len(), 10);
        assert!(d.starts_with("20"), "{d}");
        assert_eq!(date_of(0), "1970-01-01");
        assert_eq!(date_of(951_782_400), "2000-02-29");
        assert_eq!(date_of(1_767_225_599), "2025-12-31");
    }

    /// Re-deriving from the committed measurements writes nothing: the committed values,
    /// claims and charts are up to date (their own tests say which is stale).
    #[test]
    fn deriving_from_the_committed_measurements_changes_nothing() {
        let root = Path::new(env!("CARGO_MANIFEST_DIR"));
        let tmp = tempfile::tempdir().unwrap();
        let results = tmp.path().join("results");
        std::fs::create_dir_all(results.join("perf")).unwrap();
        for f in [
            CRITERION_FILE,
            "timings.json",
            "perf/sections.json",
            "perf/history.jsonl",
            "perf/instructions.json",
            "perf/values.json",
            "perf/claims.json",
        ] {
            std::fs::copy(root.join("results").join(f), results.join(f)).unwrap();
        }
        // The charts the committed history draws (none from a single sitting).
        for name in rlbook::pages::perf::trend::chart_files() {
            let from = root.join("results/perf").join(name);
            if from.is_file() {
                std::fs::copy(from, results.join("perf").join(name)).unwrap();
            }
        }
        let peers = root.join("tools/peers/results");
        let lock = lock(&results).unwrap();
        let (written, missing) = write_derived(&results, &peers, &lock).unwrap();
        assert!(written.is_empty(), "rewritten: {written:?}");
        assert!(missing.is_empty(), "missing: {missing:?}");
        // A missing file is written whole.
        std::fs::remove_file(results.join("perf/values.json")).unwrap();
        let (written, _) = write_derived(&results, &peers, &lock).unwrap();
        assert_eq!(written, vec![results.join("perf/values.json")]);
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
        let lock = lock(&tmp.path().join("results")).unwrap();
        assert!(fresh["grp/fn"].measured_unix > 1_600_000_000);
        assert_eq!(fresh["grp/fn"].fastest_ns, Some(1850.0));
        // Measured on another CPU, the earlier file is left alone.
        let other = earlier(&json!("another CPU"));
        std::fs::write(&out, &other).unwrap();
        assert!(matches!(
            collect(&fresh, &out, &lock).unwrap(),
            Collected::Unchanged { .. }
        ));
        assert_eq!(std::fs::read_to_string(&out).unwrap(), other);
        std::fs::write(&out, earlier(&json!(machine().cpu))).unwrap();
        assert_eq!(
            collect(&fresh, &out, &lock).unwrap(),
            Collected::Written { kept: 1 }
        );
        let b = rlbook::pages::perf::data::CriterionFile::load(&tmp.path().join("results"))
            .unwrap()
            .unwrap()
            .benches();
        assert!((b["grp/fn"].median_s - 2e-6).abs() < 1e-18);
        assert_eq!(b["grp/fn"].elements, Some(10.0));
        assert_eq!(b["grp/fn"].collected.as_deref(), Some(today().as_str()));
        assert_eq!(b["old/one"].collected.as_deref(), Some("2020-01-02"));
        assert_eq!(
            rlbook::pages::perf::collected_span(&b, "?"),
            format!("between 2020-01-02 and {}", today())
        );
        assert!(read_criterion(&tmp.path().join("nothing-here")).is_err());
        // An earlier file that does not parse is refused and left as it is.
        std::fs::write(&out, "{\"benches\": {").unwrap();
        let e = collect(&fresh, &out, &lock).unwrap_err();
        assert!(format!("{e:#}").contains("criterion.json"), "{e:#}");
        assert_eq!(std::fs::read_to_string(&out).unwrap(), "{\"benches\": {");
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
