//! The `rlbook` binary's user-facing behaviour.

use std::io::Write;
use std::process::{Command, Stdio};

fn rlbook(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_rlbook"))
        .args(args)
        .output()
        .unwrap()
}

#[test]
fn list_shows_every_id() {
    let out = rlbook(&["list"]);
    assert!(out.status.success());
    let text = String::from_utf8(out.stdout).unwrap();
    for r in rlbook::reproductions::REGISTRY {
        assert!(text.contains(r.id), "{} missing from `rlbook list`", r.id);
    }
}

#[test]
fn an_unknown_id_fails_and_lists_the_valid_ones() {
    let out = rlbook(&["run", "99.9", "--out", "/nonexistent-never-written"]);
    assert!(!out.status.success());
    let err = String::from_utf8(out.stderr).unwrap();
    assert!(err.contains("99.9") && err.contains("13.5"), "{err}");
}

#[test]
fn run_writes_results_and_check_compares_them() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path().to_str().unwrap();
    assert!(rlbook(&["run", "13.5", "--out", d]).status.success());
    assert!(dir.path().join("13.5/policy_iteration.csv").exists());
    let ok = rlbook(&["check", "--results", d, "13.5"]);
    assert!(
        ok.status.success(),
        "{}",
        String::from_utf8_lossy(&ok.stdout)
    );
    // Tamper with one value: check must fail and name the file and the column.
    let csv = dir.path().join("13.5/policy_iteration.csv");
    let text = std::fs::read_to_string(&csv)
        .unwrap()
        .replacen("0.7019", "0.7018", 1);
    std::fs::write(&csv, text).unwrap();
    let bad = rlbook(&["check", "--results", d, "13.5"]);
    assert!(!bad.status.success());
    let msg = String::from_utf8(bad.stdout).unwrap();
    assert!(
        msg.contains("policy_iteration.csv") && msg.contains("column value"),
        "{msg}"
    );
}

#[test]
fn check_reruns_a_section_with_the_seeds_its_results_record() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path().to_str().unwrap();
    let run = rlbook(&["run", "13.9.2", "--seed", "7", "--seeds", "3", "--out", d]);
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    // Three seeds are too few for some of 13.9.2's claims, so check may still fail, but on
    // claims only: the rerun must reproduce every file.
    let check = rlbook(&["check", "--results", d, "13.9.2"]);
    let said = String::from_utf8_lossy(&check.stdout);
    assert!(
        said.contains("check: 0 differences") || check.status.success(),
        "check reran 13.9.2 with other seeds than it recorded:\n{said}"
    );
}

#[test]
fn check_reruns_a_section_whose_seed_count_is_not_named_seeds() {
    // 13.6.2 counts its seeds as `runs` in its config: check must still rerun it with the
    // count it recorded, not the default 1,000.
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path().to_str().unwrap();
    let run = rlbook(&["run", "13.6.2", "--seeds", "3", "--out", d]);
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let check = rlbook(&["check", "--results", d, "13.6.2"]);
    let said = String::from_utf8_lossy(&check.stdout);
    assert!(
        said.contains("check: 0 differences") || check.status.success(),
        "check reran 13.6.2 with other seeds than it recorded:\n{said}"
    );
}

#[test]
fn zero_seeds_is_an_error() {
    let out = rlbook(&[
        "run",
        "13.5",
        "--seeds",
        "0",
        "--out",
        "/nonexistent-never-written",
    ]);
    assert!(!out.status.success());
    assert!(String::from_utf8(out.stderr).unwrap().contains("seeds"));
}

fn rlbook_to(args: &[&str], stdout: Stdio) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_rlbook"))
        .args(args)
        .stdout(stdout)
        .stderr(Stdio::piped())
        .output()
        .unwrap()
}

fn dev_full() -> Stdio {
    Stdio::from(
        std::fs::OpenOptions::new()
            .write(true)
            .open("/dev/full")
            .unwrap(),
    )
}

fn stderr(out: &std::process::Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

/// Runs `rlbook args` with a stdout pipe whose reader has gone away before the first write.
fn rlbook_into_closed_pipe(args: &[&str], stdin: Option<&str>) -> std::process::Output {
    let mut child = Command::new(env!("CARGO_BIN_EXE_rlbook"))
        .args(args)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    drop(child.stdout.take());
    let mut input = child.stdin.take().unwrap();
    input.write_all(stdin.unwrap_or("").as_bytes()).unwrap();
    drop(input);
    child.wait_with_output().unwrap()
}

#[test]
fn a_full_stdout_is_an_error_not_a_panic() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path().to_str().unwrap();
    let trace_req = dir.path().join("req.json");
    std::fs::write(
        &trace_req,
        r#"{"env": "Taxi-v3", "state": 0, "actions": [0, 1, 2]}"#,
    )
    .unwrap();
    rlbook(&["run", "13.5", "--out", d]);
    for args in [
        vec!["list"],
        vec!["run", "13.5", "--out", d],
        vec!["check", "--results", d, "13.5"],
        vec!["trace", trace_req.to_str().unwrap()],
    ] {
        let out = rlbook_to(&args, dev_full());
        let err = stderr(&out);
        assert_eq!(out.status.code(), Some(1), "{args:?}: {err}");
        // A run's summary of what it changed comes first on stderr; the error ends it.
        assert!(
            err.lines()
                .last()
                .is_some_and(|l| l.starts_with("error: writing to stdout: No space left on device")),
            "{args:?}: {err}"
        );
        assert!(!err.contains("panicked"), "{args:?}: {err}");
    }
}

#[test]
fn a_closed_pipe_ends_quietly_and_run_still_runs_everything() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path().to_str().unwrap();
    let out = rlbook_into_closed_pipe(&["run", "13.5", "13.6.3", "13.9.3", "--out", d], None);
    assert!(out.status.success(), "{}", stderr(&out));
    assert!(!stderr(&out).contains("panicked"), "{}", stderr(&out));
    for id in ["13.5", "13.6.3", "13.9.3"] {
        assert!(dir.path().join(id).join("summary.json").is_file(), "{id}");
    }
    let out = rlbook_into_closed_pipe(&["list"], None);
    assert!(
        out.status.success() && out.stderr.is_empty(),
        "{}",
        stderr(&out)
    );
    // A long trajectory, far beyond a pipe's buffer.
    let actions = vec!["0"; 20_000].join(",");
    let req =
        format!(r#"{{"env": "Taxi-v3", "state": 0, "actions": [{actions}], "time_limit": false}}"#);
    let out = rlbook_into_closed_pipe(&["trace"], Some(&req));
    assert!(
        out.status.success() && out.stderr.is_empty(),
        "{}",
        stderr(&out)
    );
}

#[test]
fn seeds_above_the_bound_are_refused_with_a_clear_error() {
    let over = (rlbook::reproductions::MAX_SEEDS + 1).to_string();
    let out = rlbook(&[
        "run",
        "13.9.3",
        "--seeds",
        &over,
        "--out",
        "/nonexistent-never-written",
    ]);
    let err = stderr(&out);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(
        err.contains(&over) && err.contains("--seeds") && !err.contains("panicked"),
        "{err}"
    );
    // The bound is the one the help text states.
    let help = String::from_utf8(rlbook(&["run", "--help"]).stdout).unwrap();
    assert!(
        help.contains(&format!("at most {}", rlbook::reproductions::MAX_SEEDS)),
        "{help}"
    );
}

#[test]
fn a_base_seed_whose_runs_would_wrap_to_the_default_seeds_is_refused() {
    let top = u64::MAX.to_string();
    let out = rlbook(&[
        "run",
        "13.9.1",
        "--seed",
        &top,
        "--out",
        "/nonexistent-never-written",
    ]);
    let err = stderr(&out);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains("--seed") && !err.contains("panicked"), "{err}");
}

#[test]
fn seeds_at_or_above_2_pow_63_are_written_unsigned() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path().to_str().unwrap();
    let base = 1u64 << 63;
    let out = rlbook(&[
        "run",
        "13.6.3",
        "--seed",
        &base.to_string(),
        "--seeds",
        "2",
        "--out",
        d,
    ]);
    assert!(out.status.success(), "{}", stderr(&out));
    let csv = std::fs::read_to_string(dir.path().join("13.6.3/per_seed.csv")).unwrap();
    let seeds: Vec<&str> = csv
        .lines()
        .skip(1)
        .map(|l| l.split(',').nth(1).unwrap())
        .collect();
    let (a, b) = (base.to_string(), (base + 1).to_string());
    assert_eq!(seeds, [&a, &b, &a, &b], "{csv}");
}

#[test]
fn seeds_given_to_a_deterministic_reproduction_are_not_silently_ignored() {
    let dir = tempfile::tempdir().unwrap();
    let out = rlbook(&[
        "run",
        "13.5",
        "--seeds",
        "3",
        "--out",
        dir.path().to_str().unwrap(),
    ]);
    assert!(out.status.success());
    assert!(
        stderr(&out).contains("warning: 13.5 is deterministic"),
        "{}",
        stderr(&out)
    );
}

#[test]
fn an_os_error_is_printed_once() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("file");
    std::fs::write(&file, "").unwrap();
    let out = rlbook(&["run", "13.5", "--out", file.to_str().unwrap()]);
    let err = stderr(&out);
    assert!(!out.status.success());
    assert_eq!(err.matches("os error").count(), 1, "{err}");
}

#[cfg(not(feature = "polars"))]
#[test]
fn export_without_polars_says_which_feature_it_needs() {
    let out = rlbook(&["export", "--parquet"]);
    let err = stderr(&out);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(err.contains("--features polars"), "{err}");
}

#[test]
fn an_unreadable_timings_file_is_refused_before_anything_is_written() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path().to_str().unwrap();
    let timings = dir.path().join("timings.json");
    std::fs::write(&timings, "{\"13.5\": 1.0,").unwrap();
    let out = Command::new(super::ownership::bin())
        .args(["run", "13.5", "--out", d])
        .output()
        .unwrap();
    let err = stderr(&out);
    assert_eq!(out.status.code(), Some(1), "{err}");
    // Which file, and where it stopped parsing.
    assert!(
        err.contains("timings.json") && err.contains("line 1 column"),
        "{err}"
    );
    assert_eq!(
        std::fs::read_to_string(&timings).unwrap(),
        "{\"13.5\": 1.0,"
    );
    let mut names: Vec<_> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .collect();
    names.sort();
    assert_eq!(names, ["timings.json"]);
}

#[test]
fn trace_says_when_actions_went_unused() {
    let out = rlbook_into_closed_pipe(
        &["trace"],
        Some(r#"{"env": "Blackjack-v1", "cards": [10, 10, 10, 10], "actions": [0, 0, 0]}"#),
    );
    assert!(out.status.success());
    assert!(
        stderr(&out).contains("the last 2 actions were not run"),
        "{}",
        stderr(&out)
    );
}

#[test]
fn an_unknown_environment_is_named_as_such() {
    let out = Command::new(super::ownership::bin())
        .arg("trace")
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .and_then(|mut c| {
            c.stdin.take().unwrap().write_all(
                br#"{"env": "Blackjack-v2", "cards": [10, 10, 10, 10], "actions": [0]}"#,
            )?;
            c.wait_with_output()
        })
        .unwrap();
    let err = stderr(&out);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(err.contains("unknown environment `Blackjack-v2`"), "{err}");
    assert!(!err.contains("not a field"), "{err}");
}

/// The README's bound on `--seed` is the one the command line applies.
#[test]
fn the_readmes_seed_bound_is_the_clis() {
    let readme =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/README.md")).unwrap();
    let stated = readme
        .split("`S` at most ")
        .nth(1)
        .and_then(|rest| rest.split(" |").next())
        .expect("the command table states the bound of `--seed`");
    // Terms such as 2^64, 1, 2^32, joined by − or +.
    let mut total: i128 = 0;
    let mut sign = 1;
    for tok in stated.split_whitespace() {
        match tok {
            "−" | "-" => sign = -1,
            "+" => sign = 1,
            t => {
                let v = match t.split_once('^') {
                    Some((b, e)) => b.parse::<i128>().unwrap().pow(e.parse().unwrap()),
                    None => t.parse::<i128>().unwrap(),
                };
                total += sign * v;
            }
        }
    }
    assert_eq!(
        total,
        i128::from(rlbook::reproductions::MAX_BASE_SEED),
        "{stated}"
    );
}
