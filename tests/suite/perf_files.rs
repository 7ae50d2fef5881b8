//! The performance files (`results/perf/criterion.json`, `history.jsonl`, `sections.json`,
//! `instructions.json`, and `results/timings.json`):
//! `rlbook perf` refuses, before writing anything, when one of them does not parse, naming it
//! and where it stopped; and two sittings collected at once both land in the history.

use super::ownership::bin;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, SystemTime};

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

/// A results directory holding copies of the committed performance files.
fn results_copy(into: &Path) -> PathBuf {
    let results = into.join("results");
    std::fs::create_dir_all(results.join("perf")).unwrap();
    for e in std::fs::read_dir(root().join("results/perf")).unwrap() {
        let p = e.unwrap().path();
        std::fs::copy(&p, results.join("perf").join(p.file_name().unwrap())).unwrap();
    }
    std::fs::copy(
        root().join("results/timings.json"),
        results.join("timings.json"),
    )
    .unwrap();
    results
}

/// A criterion output directory with the calibration benchmark and one more, measured at
/// `at` (their estimates' modification time).
fn criterion_dir(into: &Path, at: SystemTime) -> PathBuf {
    let crit = into.join("criterion");
    for (id, elements) in [
        ("f32_peak_fma/fma_chains", Some(1_000_000u64)),
        ("env_step/cartpole", None),
    ] {
        let new = crit.join(id).join("new");
        std::fs::create_dir_all(&new).unwrap();
        let throughput = match elements {
            Some(n) => format!("{{\"Elements\":{n}}}"),
            None => "null".into(),
        };
        std::fs::write(
            new.join("benchmark.json"),
            format!("{{\"full_id\":\"{id}\",\"throughput\":{throughput}}}"),
        )
        .unwrap();
        std::fs::write(
            new.join("sample.json"),
            r#"{"iters":[1.0,2.0],"times":[20000.0,39000.0]}"#,
        )
        .unwrap();
        let est = new.join("estimates.json");
        std::fs::write(
            &est,
            r#"{"median":{"point_estimate":20000.0,"confidence_interval":{"lower_bound":19000.0,"upper_bound":21000.0}}}"#,
        )
        .unwrap();
        std::fs::File::options()
            .write(true)
            .open(&est)
            .unwrap()
            .set_modified(at)
            .unwrap();
    }
    crit
}

fn perf(results: &Path, criterion: &Path, slow: bool) -> Command {
    let mut cmd = if slow {
        let mut c = Command::new("strace");
        c.args(["-f", "-qq", "-o", "/dev/null", "-e"])
            .arg("trace=rename,renameat2,openat")
            .arg("-e")
            .arg("inject=rename,renameat2,openat:delay_enter=20000")
            .arg(bin());
        c
    } else {
        Command::new(bin())
    };
    cmd.current_dir(root())
        .arg("perf")
        .arg("--criterion")
        .arg(criterion)
        .arg("--results")
        .arg(results)
        .arg("--peers")
        .arg(root().join("tools/peers/results"))
        .stdout(Stdio::piped())
        .stderr(Stdio::piped());
    cmd
}

fn files(dir: &Path) -> BTreeMap<String, Vec<u8>> {
    std::fs::read_dir(dir)
        .unwrap()
        .map(|e| {
            let p = e.unwrap().path();
            let bytes = if p.is_file() {
                std::fs::read(&p).unwrap()
            } else {
                Vec::new()
            };
            (p.file_name().unwrap().to_string_lossy().into_owned(), bytes)
        })
        .collect()
}

fn text(o: &Output) -> String {
    format!(
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

#[test]
fn an_unparsable_performance_file_stops_perf_before_it_writes_anything() {
    let at = SystemTime::now() - Duration::from_secs(3600);
    for (path, broken) in [
        ("perf/criterion.json", "{\"benches\": {\n  \"a\": 1,"),
        ("perf/history.jsonl", "{\"commit\": \"abc\"\nnot json\n"),
        ("perf/sections.json", "{\"sections\": [1, 2"),
        ("perf/instructions.json", "{\"workloads\": \n"),
        ("timings.json", "{\"13.5\": {\"wall\""),
    ] {
        let file = Path::new(path).file_name().unwrap().to_str().unwrap();
        let tmp = tempfile::tempdir().unwrap();
        let results = results_copy(tmp.path());
        let crit = criterion_dir(tmp.path(), at);
        std::fs::write(results.join(path), broken).unwrap();
        let before = (files(&results.join("perf")), files(&results));
        let o = perf(&results, &crit, false).output().unwrap();
        let out = text(&o);
        assert_eq!(o.status.code(), Some(1), "{file}: {out}");
        assert!(out.contains(file) && out.contains("line"), "{file}: {out}");
        assert!(!out.contains("panicked"), "{file}: {out}");
        let after = (files(&results.join("perf")), files(&results));
        assert!(before == after, "{file}: the performance files changed");
    }
}

#[test]
fn two_sittings_collected_at_once_both_land_in_the_history() {
    let slow = Command::new("strace")
        .arg("-V")
        .output()
        .is_ok_and(|o| o.status.success());
    let tmp = tempfile::tempdir().unwrap();
    let results = results_copy(tmp.path());
    let history = results.join("perf/history.jsonl");
    let lines = |p: &Path| std::fs::read_to_string(p).unwrap().lines().count();
    let before = lines(&history);
    let now = SystemTime::now();
    let children: Vec<_> = (0..2u64)
        .map(|i| {
            let d = tmp.path().join(format!("sitting{i}"));
            // Two sittings an hour apart: each is a record of its own.
            let crit = criterion_dir(&d, now - Duration::from_secs(7200 - 3600 * i));
            perf(&results, &crit, slow).spawn().unwrap()
        })
        .collect();
    for c in children {
        let o = c.wait_with_output().unwrap();
        assert!(o.status.success(), "{}", text(&o));
        assert!(text(&o).contains("recorded 2 benchmarks"), "{}", text(&o));
    }
    assert_eq!(lines(&history), before + 2);
}
