//! Readers see one generation: `rlbook claims` racing a `run` of the same id never leaves
//! values.json and claims.json derived from one run's data beside another run's data.

use super::ownership::bin;
use std::path::Path;
use std::process::{Command, Stdio};

fn run(out: &Path, seed: u64) -> Command {
    let mut c = Command::new(bin());
    c.args(["run", "13.9.3", "--seed", &seed.to_string(), "--out"])
        .arg(out)
        .stdout(Stdio::null())
        .stderr(Stdio::piped());
    c
}

/// `rlbook claims`, held up (strace, where there is one) for a second and a half at its first
/// open of the section's directory itself, which it makes to write what it derived: a run
/// started meanwhile replaces the section between claims' reads and its writes, unless claims
/// holds it off.
fn claims(out: &Path, slow: bool) -> Command {
    let mut c = if slow {
        let mut c = Command::new("strace");
        c.args(["-f", "-qq", "-o", "/dev/null", "-P"])
            .arg(out.join("13.9.3"))
            .args(["-e", "trace=openat", "-e"])
            .arg("inject=openat:delay_enter=1500000:when=1")
            .arg(bin());
        c
    } else {
        Command::new(bin())
    };
    c.args(["claims", "--results"])
        .arg(out)
        .arg("13.9.3")
        .stdout(Stdio::null())
        .stderr(Stdio::piped());
    c
}

fn read(p: &Path) -> Vec<u8> {
    std::fs::read(p).unwrap()
}

#[test]
fn claims_racing_a_run_never_mix_two_runs() {
    let slow = Command::new("strace")
        .arg("-V")
        .output()
        .is_ok_and(|o| o.status.success());
    // What each seed's run writes, from runs of their own.
    let expected: Vec<(Vec<u8>, Vec<u8>, Vec<u8>)> = (1..=2)
        .map(|seed| {
            let d = tempfile::tempdir().unwrap();
            assert!(run(d.path(), seed).status().unwrap().success());
            let s = d.path().join("13.9.3");
            (
                // The per-seed table holds the seed; the summary does not.
                read(&s.join("per_seed.csv")),
                read(&s.join("values.json")),
                read(&s.join("claims.json")),
            )
        })
        .collect();
    assert_ne!(
        expected[0].1, expected[1].1,
        "the seeds must give other values"
    );
    let tmp = tempfile::tempdir().unwrap();
    let out = &tmp.path().canonicalize().unwrap();
    assert!(run(out, 1).status().unwrap().success());
    for round in 0..4u64 {
        let seed = 1 + (round + 1) % 2;
        let reader = claims(out, slow).spawn().unwrap();
        // The run starts once claims has read the section.
        std::thread::sleep(std::time::Duration::from_millis(300 + 100 * round));
        let writer = run(out, seed).spawn().unwrap();
        for c in [reader, writer] {
            let o = c.wait_with_output().unwrap();
            assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        }
        let dir = out.join("13.9.3");
        let per_seed = read(&dir.join("per_seed.csv"));
        let generation = expected
            .iter()
            .find(|e| e.0 == per_seed)
            .expect("per_seed.csv is one run's");
        assert!(
            read(&dir.join("values.json")) == generation.1
                && read(&dir.join("claims.json")) == generation.2,
            "round {round}: values.json or claims.json derived from another run's data"
        );
    }
}

/// A section's results read back must say each thing once: a repeated JSON key, claim id or
/// value name is refused, naming it, instead of one of them silently winning.
#[test]
fn repeated_keys_and_ids_in_results_are_refused() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path();
    assert!(run(out, 1).status().unwrap().success());
    let dir = out.join("13.9.3");
    // A key of summary.json repeated: `rlbook claims` reads it.
    let summary = std::fs::read_to_string(dir.join("summary.json")).unwrap();
    let twice = summary.replacen("{", "{\n  \"id\": \"13.9.3\",", 1);
    assert!(twice.matches("\"id\"").count() >= 2);
    std::fs::write(dir.join("summary.json"), &twice).unwrap();
    let o = Command::new(bin())
        .args(["claims", "--results"])
        .arg(out)
        .arg("13.9.3")
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(err.contains("duplicate key `id`"), "{err}");
    std::fs::write(dir.join("summary.json"), &summary).unwrap();
    // A claim repeated: `rlbook check` reads the committed claims.
    let claims: serde_json::Value =
        serde_json::from_slice(&read(&dir.join("claims.json"))).unwrap();
    let mut list = claims.as_array().unwrap().clone();
    list.push(list[0].clone());
    std::fs::write(
        dir.join("claims.json"),
        serde_json::to_string_pretty(&list).unwrap(),
    )
    .unwrap();
    let o = Command::new(bin())
        .args(["check", "--results"])
        .arg(out)
        .arg("13.9.3")
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    let id = list[0]["id"].as_str().unwrap();
    assert!(
        err.contains(&format!("claim `{id}` appears more than once")),
        "{err}"
    );
}
