//! rlbook replaces only what it wrote: a results directory lists its files
//! (`.rlbook-manifest`), and `rlbook run` refuses, naming them and writing nothing, a
//! directory that holds anything else; names that merely look like staging names are not
//! rlbook's and are never touched.
//!
//! `RLBOOK_TEST_BIN` runs these against another binary (to see them fail on an older one).

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};

pub fn bin() -> PathBuf {
    std::env::var_os("RLBOOK_TEST_BIN")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_BIN_EXE_rlbook")))
}

fn run(out: &Path, id: &str, seed: u64) -> Output {
    Command::new(bin())
        .args(["run", id, "--seed", &seed.to_string(), "--out"])
        .arg(out)
        .stdout(Stdio::null())
        .output()
        .unwrap()
}

fn names(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .collect();
    v.sort();
    v
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

#[test]
fn files_added_to_a_results_directory_are_kept_and_named() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path();
    let first = run(out, "13.9.3", 1);
    assert!(first.status.success(), "{}", stderr(&first));
    let dir = out.join("13.9.3");
    // The per-seed table holds the seed; the summary (config and exact model) does not.
    let before = std::fs::read(dir.join("per_seed.csv")).unwrap();
    for added in [["notes.txt", ""], [".mine", ""], ["folder", "inside.txt"]] {
        let extra = dir.join(added[0]);
        if added[1].is_empty() {
            std::fs::write(&extra, "mine").unwrap();
        } else {
            std::fs::create_dir(&extra).unwrap();
            std::fs::write(extra.join(added[1]), "mine").unwrap();
        }
        let o = run(out, "13.9.3", 2);
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(1), "{}: {err}", added[0]);
        assert!(err.contains(added[0]), "{}: {err}", added[0]);
        assert!(!err.contains("panicked"), "{err}");
        // Kept, and the results are the earlier run's, untouched.
        assert!(extra.exists(), "{}", added[0]);
        assert_eq!(std::fs::read(dir.join("per_seed.csv")).unwrap(), before);
        if added[1].is_empty() {
            std::fs::remove_file(&extra).unwrap();
        } else {
            std::fs::remove_dir_all(&extra).unwrap();
        }
    }
    // With them moved away, rlbook's own files are replaced as before.
    let again = run(out, "13.9.3", 2);
    assert!(again.status.success(), "{}", stderr(&again));
    assert_ne!(std::fs::read(dir.join("per_seed.csv")).unwrap(), before);
    assert!(dir.join(".rlbook-manifest").is_file());
}

#[test]
fn a_results_directory_of_the_user_is_refused_before_anything_runs() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path();
    assert!(run(out, "13.9.3", 1).status.success());
    std::fs::write(out.join("13.9.3/notes.txt"), "mine").unwrap();
    refused_for_the_notes(out, "13.9.3");
}

/// `rlbook run 13.5 <id> --out <out>` with the user's notes.txt in `<out>/<id>`: refused,
/// naming the file, and (several ids at once) before 13.5 is written.
fn refused_for_the_notes(out: &Path, id: &str) {
    let o = Command::new(bin())
        .args(["run", "13.5", id, "--out"])
        .arg(out)
        .stdout(Stdio::null())
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(stderr(&o).contains("notes.txt"), "{}", stderr(&o));
    assert!(!out.join("13.5").exists(), "a reproduction ran");
}

#[test]
fn names_that_look_like_staging_names_are_not_rlbooks() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path();
    // The names an earlier rlbook staged under, now the user's own folders.
    for n in [".staging-13.9.3-abc123", ".old-13.9.3-42"] {
        std::fs::create_dir(out.join(n)).unwrap();
        std::fs::write(out.join(n).join("keep.txt"), "mine").unwrap();
    }
    let o = run(out, "13.9.3", 1);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(
        names(out),
        [
            ".old-13.9.3-42",
            ".staging-13.9.3-abc123",
            "13.9.3",
            "perf",
            "timings.json"
        ]
    );
    for n in [".staging-13.9.3-abc123", ".old-13.9.3-42"] {
        assert_eq!(names(&out.join(n)), ["keep.txt"]);
    }
    // With the results gone, the folder that looks like an old copy is not put in their place.
    std::fs::remove_dir_all(out.join("13.9.3")).unwrap();
    let o = run(out, "13.5", 0);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(!out.join("13.9.3").exists());
    assert!(out.join(".old-13.9.3-42/keep.txt").is_file());
}

/// The committed results carry their lists: a file of the user's put beside them stops a run
/// into `results/` before anything runs, and without it the run replaces them with the same
/// bytes, list included.
#[test]
fn a_file_added_to_the_committed_results_is_kept_and_named_before_anything_runs() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path();
    let committed = Path::new(env!("CARGO_MANIFEST_DIR")).join("results/13.9.2");
    let dir = out.join("13.9.2");
    std::fs::create_dir(&dir).unwrap();
    for f in names(&committed) {
        std::fs::copy(committed.join(&f), dir.join(&f)).unwrap();
    }
    std::fs::write(dir.join("notes.txt"), "mine").unwrap();
    refused_for_the_notes(out, "13.9.2");
    assert_eq!(std::fs::read(dir.join("notes.txt")).unwrap(), b"mine");
    std::fs::remove_file(dir.join("notes.txt")).unwrap();
    let o = run(out, "13.9.2", 0);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(names(&dir), names(&committed));
    for f in names(&committed) {
        let same =
            std::fs::read(dir.join(&f)).unwrap() == std::fs::read(committed.join(&f)).unwrap();
        assert!(same, "{f} differs from the committed one");
    }
}

#[test]
fn an_earlier_result_without_a_list_is_replaced_only_if_it_holds_nothing_else() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path();
    assert!(run(out, "13.9.3", 1).status.success());
    // As an rlbook older than the lists wrote them.
    let dir = out.join("13.9.3");
    let _ = std::fs::remove_file(dir.join(".rlbook-manifest"));
    std::fs::write(dir.join("notes.txt"), "mine").unwrap();
    let o = run(out, "13.9.3", 2);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(stderr(&o).contains("notes.txt"), "{}", stderr(&o));
    assert!(dir.join("notes.txt").is_file());
    std::fs::remove_file(dir.join("notes.txt")).unwrap();
    let o = run(out, "13.9.3", 2);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(dir.join(".rlbook-manifest").is_file());
}

/// `rlbook check` runs into a scratch directory of its own; one that an interrupted check left
/// is removed by the next check, and nothing else in the temporary directory is touched.
#[test]
fn an_interrupted_checks_scratch_directory_is_removed_by_the_next() {
    // 13.6.2's check takes about a second (13.9.3's 50 ms), so the interrupt lands while it
    // runs.
    let results = tempfile::tempdir().unwrap();
    assert!(run(results.path(), "13.6.2", 0).status.success());
    let scratch = tempfile::tempdir().unwrap();
    std::fs::write(scratch.path().join("theirs.txt"), "mine").unwrap();
    let check = || {
        let mut c = Command::new(bin());
        // A shell without job control starts background jobs with SIGINT ignored, and the
        // child inherits that (a `.ci/run` started with `&` did): give the check the default
        // disposition, so that the interrupt below interrupts it wherever the tests run.
        // SAFETY: signal() is async-signal-safe, which is all pre_exec asks.
        unsafe {
            std::os::unix::process::CommandExt::pre_exec(&mut c, || {
                libc::signal(libc::SIGINT, libc::SIG_DFL);
                Ok(())
            });
        }
        c.env("TMPDIR", scratch.path())
            .args(["check", "--results"])
            .arg(results.path())
            .arg("13.6.2")
            .stdout(Stdio::null())
            .stderr(Stdio::null());
        c
    };
    let mut child = check().spawn().unwrap();
    // Interrupted as soon as its scratch directory is there.
    let start = std::time::Instant::now();
    while names(scratch.path()).len() < 2 {
        assert!(start.elapsed().as_secs() < 30, "no scratch directory");
        std::thread::sleep(std::time::Duration::from_millis(2));
    }
    let pid = child.id().to_string();
    assert!(
        Command::new("kill")
            .args(["-INT", &pid])
            .status()
            .unwrap()
            .success()
    );
    let status = child.wait().unwrap();
    assert_eq!(status.code(), None, "the check ended before the interrupt");
    assert!(
        names(scratch.path()).len() >= 2,
        "nothing was left to clean up"
    );
    assert!(check().status().unwrap().success());
    assert_eq!(names(scratch.path()), ["theirs.txt"]);
}
