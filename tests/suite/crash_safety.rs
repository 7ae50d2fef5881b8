//! A results directory is always either the old or the new complete copy: killed at any point
//! where a write renames or deletes (the kernel's SIGKILL, injected by `strace -e inject`), or
//! with that call failing, and the next run cleans up what the killed one left. Concurrent
//! writers into one directory all succeed and lose no timing entry.
//!
//! The fault injection needs `strace` (`.ci/run` installs it); without it, and outside CI, the
//! test says so and passes.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};

const BIN: &str = env!("CARGO_BIN_EXE_rlbook");
/// The system calls a write's renames and deletions go through.
const CALLS: [&str; 5] = ["rename", "renameat", "renameat2", "unlink", "unlinkat"];

type Tree = BTreeMap<PathBuf, Vec<u8>>;

fn tree(dir: &Path) -> Tree {
    fn walk(root: &Path, dir: &Path, into: &mut Tree) {
        for e in std::fs::read_dir(dir).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                walk(root, &p, into);
            } else {
                let bytes = std::fs::read(&p).unwrap();
                into.insert(p.strip_prefix(root).unwrap().to_path_buf(), bytes);
            }
        }
    }
    let mut t = Tree::new();
    walk(dir, dir, &mut t);
    t
}

fn run(out: &Path, id: &str, seed: u64) -> Output {
    Command::new(BIN)
        .args(["run", id, "--seed", &seed.to_string(), "--out"])
        .arg(out)
        .stdout(Stdio::null())
        .output()
        .unwrap()
}

fn leftovers(dir: &Path) -> Vec<String> {
    std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .filter(|n| n.starts_with('.'))
        .collect()
}

/// Whether strace is installed (in CI it must be); without it the fault-injection tests are skipped.
pub fn strace_available() -> bool {
    let ok = Command::new("strace")
        .arg("-V")
        .output()
        .is_ok_and(|o| o.status.success());
    if !ok {
        assert!(
            std::env::var_os("CI").is_none(),
            "strace is needed for the fault-injection test (apt-get install strace)"
        );
        eprintln!("strace not found: fault injection skipped");
    }
    ok
}

/// How many times each of [`CALLS`] is made by `rlbook run 13.6.3` over an earlier result.
fn call_counts(old: &Path) -> BTreeMap<&'static str, usize> {
    let dir = tempfile::tempdir().unwrap();
    copy_tree(old, dir.path());
    let log = dir.path().join("strace.log");
    let status = Command::new("strace")
        .args(["-f", "-qq", "-o"])
        .arg(&log)
        .arg("-e")
        .arg(format!("trace={}", CALLS.join(",")))
        .arg(BIN)
        .args(["run", "13.6.3", "--seed", "2", "--out"])
        .arg(dir.path().join("out"))
        .stdout(Stdio::null())
        .status()
        .unwrap();
    assert!(status.success());
    let text = std::fs::read_to_string(&log).unwrap();
    CALLS
        .iter()
        .map(|c| {
            let n = text
                .lines()
                .filter(|l| {
                    l.split_whitespace()
                        .nth(1)
                        .is_some_and(|w| w.starts_with(&format!("{c}(")))
                })
                .count();
            (*c, n)
        })
        .collect()
}

fn copy_tree(from: &Path, to: &Path) {
    for (rel, bytes) in tree(from) {
        let p = to.join("out").join(rel);
        std::fs::create_dir_all(p.parent().unwrap()).unwrap();
        std::fs::write(p, bytes).unwrap();
    }
}

#[test]
fn a_write_killed_or_failing_at_any_rename_or_delete_leaves_a_complete_copy() {
    if !strace_available() {
        return;
    }
    // The old state: a result of seed 1 and its timings; the new one would be seed 2's.
    let old = tempfile::tempdir().unwrap();
    assert!(run(old.path(), "13.6.3", 1).status.success());
    let new = tempfile::tempdir().unwrap();
    assert!(run(new.path(), "13.6.3", 2).status.success());
    let (old_copy, new_copy) = (
        tree(&old.path().join("13.6.3")),
        tree(&new.path().join("13.6.3")),
    );
    assert_ne!(old_copy, new_copy);

    let counts = call_counts(old.path());
    assert!(counts["rename"] + counts["renameat2"] >= 2, "{counts:?}");
    let mut faults = 0;
    for (call, &n) in &counts {
        for when in 1..=n {
            for action in ["signal=KILL", "error=EIO"] {
                let dir = tempfile::tempdir().unwrap();
                copy_tree(old.path(), dir.path());
                let out = dir.path().join("out");
                let o = Command::new("strace")
                    .args(["-f", "-qq", "-o", "/dev/null"])
                    .arg("-e")
                    .arg(format!("inject={call}:{action}:when={when}"))
                    .arg(BIN)
                    .args(["run", "13.6.3", "--seed", "2", "--out"])
                    .arg(&out)
                    .stdout(Stdio::null())
                    .output()
                    .unwrap();
                let err = String::from_utf8_lossy(&o.stderr);
                let what = format!("{call} #{when} {action}");
                assert!(!err.contains("panicked"), "{what}: {err}");
                let now = tree(&out.join("13.6.3"));
                assert!(
                    now == old_copy || now == new_copy,
                    "{what}: 13.6.3 is neither the old nor the new copy"
                );
                let timings = std::fs::read_to_string(out.join("timings.json")).unwrap();
                let t: serde_json::Value = serde_json::from_str(&timings)
                    .unwrap_or_else(|e| panic!("{what}: timings.json: {e}"));
                assert!(t["13.6.3"].is_number(), "{what}");
                // The next start cleans up whatever was left.
                assert!(run(&out, "13.9.3", 0).status.success(), "{what}");
                assert!(leftovers(&out).is_empty(), "{what}: {:?}", leftovers(&out));
                let now = tree(&out.join("13.6.3"));
                assert!(now == old_copy || now == new_copy, "{what}: after recovery");
                faults += 1;
            }
        }
    }
    eprintln!("{faults} faults injected at {counts:?}");
    assert!(faults >= 4, "{faults}");
}

#[test]
fn concurrent_writers_into_one_directory_all_succeed_and_merge_their_timings() {
    // Where strace is there, each writer is slowed at every rename and open, so that the
    // writes overlap as they would on a loaded machine.
    let slow = strace_available();
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().to_path_buf();
    let ids = ["13.5", "13.6.2", "13.6.3", "13.9.2", "13.9.3"];
    let children: Vec<_> = ids
        .iter()
        .chain(&["13.5", "13.6.3", "13.9.3"])
        .map(|id| {
            let mut cmd = if slow {
                let mut c = Command::new("strace");
                c.args(["-f", "-qq", "-o", "/dev/null", "-e"])
                    .arg("trace=rename,renameat2,openat")
                    .arg("-e")
                    .arg("inject=rename,renameat2,openat:delay_enter=30000")
                    .arg(BIN);
                c
            } else {
                Command::new(BIN)
            };
            cmd.args(["run", id, "--out"])
                .arg(&out)
                .stdout(Stdio::null())
                .stderr(Stdio::piped())
                .spawn()
                .unwrap()
        })
        .collect();
    for c in children {
        let o = c.wait_with_output().unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    }
    let timings: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("timings.json")).unwrap()).unwrap();
    for id in ids {
        assert!(timings[id].is_number(), "{id} lost from {timings}");
        assert!(out.join(id).join("summary.json").is_file(), "{id}");
    }
    assert!(leftovers(&out).is_empty(), "{:?}", leftovers(&out));
}
