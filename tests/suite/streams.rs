//! Output streams and the kinds of files rlbook reads: a stdout or stderr that cannot be
//! written never panics and never stops the results from being written, and a FIFO (or any
//! file that is not a regular one) where rlbook reads a file is refused at once, never waited
//! on while the directory's lock is held.

use super::ownership::bin;
use std::fs::{File, OpenOptions};
use std::path::Path;
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

fn full() -> File {
    OpenOptions::new().write(true).open("/dev/full").unwrap()
}

/// Runs `cmd`, killing it and failing the test if it has not finished within a minute.
fn bounded(mut cmd: Command, what: &str) -> Output {
    let mut child = cmd
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let start = Instant::now();
    loop {
        if child.try_wait().unwrap().is_some() {
            return child.wait_with_output().unwrap();
        }
        if start.elapsed() > Duration::from_secs(60) {
            child.kill().unwrap();
            let _ = child.wait();
            panic!("{what}: still running after a minute");
        }
        std::thread::sleep(Duration::from_millis(50));
    }
}

/// `rlbook run 13.9.3 --out <out>`, which must succeed.
fn run_13_9_3(out: &Path) {
    let o = Command::new(bin())
        .args(["run", "13.9.3", "--out"])
        .arg(out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

fn mkfifo(path: &Path) {
    let ok = Command::new("mkfifo").arg(path).status().unwrap();
    assert!(ok.success());
}

#[test]
fn a_stderr_that_cannot_be_written_does_not_stop_the_results() {
    let tmp = tempfile::tempdir().unwrap();
    // --seed on a deterministic reproduction makes a warning on stderr.
    let o = Command::new(bin())
        .args(["run", "13.5", "--seed", "3", "--out"])
        .arg(tmp.path())
        .stdout(Stdio::null())
        .stderr(full())
        .status()
        .unwrap();
    assert!(o.success(), "{o:?}");
    assert!(tmp.path().join("13.5/summary.json").is_file());
}

#[test]
fn neither_stream_writable_still_writes_the_results_and_fails_quietly() {
    let tmp = tempfile::tempdir().unwrap();
    let o = Command::new(bin())
        .args(["run", "13.5", "--seed", "3", "--out"])
        .arg(tmp.path())
        .stdout(full())
        .stderr(full())
        .status()
        .unwrap();
    // The full stdout is an error (exit 1, not a panic's 101), after the results are written.
    assert_eq!(o.code(), Some(1), "{o:?}");
    assert!(tmp.path().join("13.5/summary.json").is_file());
}

#[test]
fn a_fifo_where_a_record_file_belongs_is_refused_at_once() {
    for record in ["timings.json", "perf/sections.json"] {
        let tmp = tempfile::tempdir().unwrap();
        let fifo = tmp.path().join(record);
        std::fs::create_dir_all(fifo.parent().unwrap()).unwrap();
        mkfifo(&fifo);
        let mut cmd = Command::new(bin());
        cmd.args(["run", "13.9.3", "--out"]).arg(tmp.path());
        let o = bounded(cmd, record);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(1), "{record}: {err}");
        assert!(
            err.contains(record) && err.contains("not a regular file"),
            "{err}"
        );
        // Refused before anything ran.
        assert!(!tmp.path().join("13.9.3").exists(), "{record}");
    }
}

#[test]
fn a_fifo_among_a_sections_results_is_refused_by_its_readers() {
    let tmp = tempfile::tempdir().unwrap();
    run_13_9_3(tmp.path());
    let dir = tmp.path().join("13.9.3");
    let csv = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .find(|p| p.extension().is_some_and(|e| e == "csv"))
        .unwrap();
    std::fs::remove_file(&csv).unwrap();
    mkfifo(&csv);
    let mut cmd = Command::new(bin());
    cmd.args(["claims", "--results"])
        .arg(tmp.path())
        .arg("13.9.3");
    let o = bounded(cmd, "claims");
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(err.contains("not a regular file"), "{err}");
}

/// The peak resident memory (kB) of `rlbook trace` answering `steps` steps, read while it
/// waits to write its answer into a pipe nobody reads yet (by then every step is made).
fn trace_peak_kb(steps: usize) -> u64 {
    use std::io::{Read, Write};
    let actions = vec!["0.0"; steps].join(",");
    let request = format!(
        r#"{{"env": "Pendulum-v1", "state": [0.5, 0.0], "time_limit": false, "actions": [{actions}]}}"#
    );
    let mut child = Command::new(bin())
        .arg("trace")
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    child
        .stdin
        .take()
        .unwrap()
        .write_all(request.as_bytes())
        .unwrap();
    let status = format!("/proc/{}/status", child.id());
    let hwm = || -> Option<u64> {
        let text = std::fs::read_to_string(&status).ok()?;
        let line = text.lines().find(|l| l.starts_with("VmHWM:"))?;
        line.split_whitespace().nth(1)?.parse().ok()
    };
    let (mut last, mut same) = (0, 0);
    let start = Instant::now();
    while same < 15 {
        assert!(
            start.elapsed() < Duration::from_secs(120),
            "trace did not settle"
        );
        std::thread::sleep(Duration::from_millis(20));
        let now = hwm().unwrap_or(last);
        if now == last {
            same += 1;
        } else {
            (last, same) = (now, 0);
        }
    }
    let mut answer = Vec::new();
    child
        .stdout
        .take()
        .unwrap()
        .read_to_end(&mut answer)
        .unwrap();
    assert!(child.wait().unwrap().success());
    let v: serde_json::Value = serde_json::from_slice(&answer).unwrap();
    assert_eq!(v["steps"].as_array().unwrap().len(), steps);
    last
}

#[test]
fn trace_memory_does_not_grow_with_the_steps() {
    let (few, many) = (trace_peak_kb(20_000), trace_peak_kb(200_000));
    // The request itself (its text and the list of torques) is the only part that grows:
    // tens of bytes per step. Holding every step's answer took about a kilobyte per step.
    let per_step = (many.saturating_sub(few) * 1024) as f64 / 180_000.0;
    eprintln!("trace: peak {few} kB at 20,000 steps, {many} kB at 200,000");
    assert!(
        per_step < 150.0,
        "peak {few} kB at 20,000 steps, {many} kB at 200,000: {per_step:.0} bytes per step"
    );
}

/// A copy of the committed `results/perf` and `tools/peers/results` under `root`, for a
/// command that reads them but must not touch the repository's own.
fn copy_perf_files(root: &Path) {
    let repo = Path::new(env!("CARGO_MANIFEST_DIR"));
    for (from, to) in [
        ("results/perf", "results/perf"),
        ("tools/peers/results", "peers"),
    ] {
        std::fs::create_dir_all(root.join(to)).unwrap();
        for e in std::fs::read_dir(repo.join(from)).unwrap() {
            let e = e.unwrap();
            if e.file_type().unwrap().is_file() {
                std::fs::copy(e.path(), root.join(to).join(e.file_name())).unwrap();
            }
        }
    }
}

/// Runs `cmd` (bounded) and asserts it failed at once naming `file` as not a regular file.
fn refused_naming(cmd: Command, file: &str) {
    let o = bounded(cmd, file);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{file}: {err}");
    assert!(
        err.contains(file) && err.contains("not a regular file"),
        "{file}: {err}"
    );
}

#[test]
fn a_fifo_among_the_committed_results_is_refused_by_checks_comparison() {
    let tmp = tempfile::tempdir().unwrap();
    run_13_9_3(tmp.path());
    // The chart is read by the comparison alone (not by the claims or the summary).
    let svg = tmp.path().join("13.9.3/chapter_plot.svg");
    std::fs::remove_file(&svg).unwrap();
    mkfifo(&svg);
    let mut cmd = Command::new(bin());
    cmd.args(["check", "--results"])
        .arg(tmp.path())
        .arg("13.9.3");
    refused_naming(cmd, "chapter_plot.svg");
}

#[test]
fn a_fifo_among_a_sections_csvs_is_refused_by_the_books_data_pages() {
    let tmp = tempfile::tempdir().unwrap();
    let results = tmp.path().join("mine");
    run_13_9_3(&results);
    // A CSV no figure or summary names: only the data pages list it.
    mkfifo(&results.join("13.9.3/extra.csv"));
    let mut cmd = Command::new(bin());
    cmd.args(["book", "--dir"])
        .arg(Path::new(env!("CARGO_MANIFEST_DIR")).join("book"))
        .arg("--results")
        .arg(&results)
        .arg("--out")
        .arg(tmp.path().join("html"));
    refused_naming(cmd, "extra.csv");
}

#[test]
fn a_fifo_at_the_committed_instruction_counts_is_refused_before_anything_is_counted() {
    let tmp = tempfile::tempdir().unwrap();
    std::fs::create_dir(tmp.path().join("perf")).unwrap();
    mkfifo(&tmp.path().join("perf/instructions.json"));
    let mut cmd = Command::new(bin());
    cmd.args(["instructions", "--results"]).arg(tmp.path());
    refused_naming(cmd, "instructions.json");
}

#[test]
fn a_fifo_among_the_peers_results_is_refused_by_the_performance_page() {
    for file in ["ppo_sb3_eval.csv", "nn.json"] {
        let tmp = tempfile::tempdir().unwrap();
        copy_perf_files(tmp.path());
        let fifo = tmp.path().join("peers").join(file);
        std::fs::remove_file(&fifo).unwrap();
        mkfifo(&fifo);
        let mut cmd = Command::new(bin());
        cmd.args(["claims", "--results"])
            .arg(tmp.path().join("results"))
            .arg("--peers")
            .arg(tmp.path().join("peers"))
            .arg("perf");
        refused_naming(cmd, file);
    }
}
