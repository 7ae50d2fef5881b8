//! The `rlbook` binary's user-facing behaviour.

use std::process::Command;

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
