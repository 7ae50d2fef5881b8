//! The committed `results/` must be exactly what a fresh run writes, and two runs must write
//! byte-identical trees (for the reproductions cheap enough to run at full scale in a test;
//! `rlbook check` covers all of them).

use rlbook::report::compare::compare_dirs;
use rlbook::reproductions::{Ctx, REGISTRY};
use std::path::Path;

fn run_cheap_into(dir: &Path) -> Vec<&'static str> {
    let ctx = Ctx {
        out: dir.to_path_buf(),
        ..Ctx::default()
    };
    let mut ids = Vec::new();
    for r in REGISTRY.iter().filter(|r| r.cheap) {
        let report = r.run_and_derive(&ctx).unwrap();
        rlbook::report::write(&report, dir).unwrap();
        ids.push(r.id);
    }
    ids
}

#[test]
fn two_runs_write_byte_identical_results() {
    let (a, b) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
    let ids = run_cheap_into(a.path());
    run_cheap_into(b.path());
    let diffs = compare_dirs(a.path(), b.path(), &ids).unwrap();
    assert!(diffs.is_empty(), "{diffs:#?}");
}

#[test]
fn committed_results_are_what_a_fresh_run_writes() {
    let committed = Path::new(env!("CARGO_MANIFEST_DIR")).join("results");
    let fresh = tempfile::tempdir().unwrap();
    let ids = run_cheap_into(fresh.path());
    let diffs = compare_dirs(&committed, fresh.path(), &ids).unwrap();
    let listing: Vec<String> = diffs.iter().map(|d| d.to_string()).collect();
    assert!(
        diffs.is_empty(),
        "results/ is stale; run `cargo run --release -- regenerate`:\n{}",
        listing.join("\n")
    );
}

#[test]
fn rewriting_replaces_the_old_directory_whole() {
    let out = tempfile::tempdir().unwrap();
    let report = (rlbook::reproductions::find("13.5").unwrap().run)(&Ctx::default()).unwrap();
    rlbook::report::write(&report, out.path()).unwrap();
    let stale = out.path().join("13.5").join("stale.csv");
    std::fs::write(&stale, "old").unwrap();
    rlbook::report::write(&report, out.path()).unwrap();
    assert!(
        !stale.exists(),
        "a rewrite leaves no file of the old run behind"
    );
    assert!(out.path().join("13.5/summary.json").exists());
    let leftovers: Vec<_> = std::fs::read_dir(out.path())
        .unwrap()
        .filter_map(|e| e.ok())
        .filter(|e| e.file_name().to_string_lossy().starts_with('.'))
        .collect();
    assert!(
        leftovers.is_empty(),
        "no staging directories are left behind"
    );
}

#[test]
fn a_directory_that_is_not_a_result_of_the_reproduction_is_not_replaced() {
    let out = tempfile::tempdir().unwrap();
    let report = (rlbook::reproductions::find("13.5").unwrap().run)(&Ctx::default()).unwrap();
    let mine = out.path().join("13.5");
    std::fs::create_dir(&mine).unwrap();
    std::fs::write(mine.join("notes.txt"), "mine").unwrap();
    let err = rlbook::report::write(&report, out.path())
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("13.5") && err.contains("summary.json"),
        "{err}"
    );
    assert_eq!(
        std::fs::read_to_string(mine.join("notes.txt")).unwrap(),
        "mine"
    );
    // A result of another reproduction is not one of 13.5's either.
    std::fs::remove_file(mine.join("notes.txt")).unwrap();
    std::fs::write(mine.join("summary.json"), r#"{"id": "13.6.2"}"#).unwrap();
    assert!(rlbook::report::write(&report, out.path()).is_err());
    assert!(mine.join("summary.json").exists());
}

#[test]
fn leftovers_of_the_earlier_two_rename_writer_are_cleaned_up() {
    let out = tempfile::tempdir().unwrap();
    let report = (rlbook::reproductions::find("13.5").unwrap().run)(&Ctx::default()).unwrap();
    // Killed between its two renames: the old copy aside, the new one staged, no 13.5.
    rlbook::report::write(&report, out.path()).unwrap();
    std::fs::rename(out.path().join("13.5"), out.path().join(".old-13.5-4242")).unwrap();
    std::fs::create_dir(out.path().join(".staging-13.5-AbC123")).unwrap();
    std::fs::create_dir(out.path().join(".staging-13.5-mine")).unwrap();
    rlbook::report::write(&report, out.path()).unwrap();
    let mut names: Vec<String> = std::fs::read_dir(out.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .collect();
    names.sort();
    // What does not have the exact shape of rlbook's old names stays.
    assert_eq!(names, [".staging-13.5-mine", "13.5"]);
}
