//! The committed `results/` must be exactly what a fresh run writes, and two runs must write
//! byte-identical trees (for the reproductions cheap enough to run at full scale in a test;
//! `rlbook check` covers all of them).

use rlbook::fsx::manifest::{Found, MANIFEST, Manifest};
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
    // The comparison above skips dot-files; the list of what rlbook wrote is compared here.
    for id in ids {
        let list = |d: &Path| std::fs::read(d.join(id).join(MANIFEST)).unwrap_or_default();
        assert!(
            list(&committed) == list(fresh.path()),
            "results/{id}/{MANIFEST} is not the list a fresh run writes"
        );
    }
}

/// Every committed results directory carries rlbook's list of its files, naming exactly the
/// files beside it: a run into `results/` then replaces them and refuses, before it starts,
/// anything else found there.
#[test]
fn every_committed_result_lists_exactly_its_files() {
    let committed = Path::new(env!("CARGO_MANIFEST_DIR")).join("results");
    for r in REGISTRY {
        let dir = committed.join(r.id);
        let Found::Listed(list) = Manifest::read(&dir, MANIFEST).unwrap() else {
            panic!("results/{}/ has no {MANIFEST}", r.id);
        };
        assert_eq!(
            list,
            Manifest::of(&dir, MANIFEST).unwrap(),
            "results/{}/{MANIFEST} does not name exactly the files beside it",
            r.id
        );
    }
}

#[test]
fn rewriting_replaces_the_old_directory_whole() {
    let out = tempfile::tempdir().unwrap();
    let report = (rlbook::reproductions::find("13.5").unwrap().run)(&Ctx::default()).unwrap();
    rlbook::report::write(&report, out.path()).unwrap();
    // A file an earlier run wrote (and listed) that this run does not write.
    let stale = out.path().join("13.5").join("stale.csv");
    std::fs::write(&stale, "old").unwrap();
    let list = out.path().join("13.5").join(MANIFEST);
    let mut text = std::fs::read_to_string(&list).unwrap();
    text.push_str("stale.csv\n");
    std::fs::write(&list, text).unwrap();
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
fn names_an_earlier_writer_used_are_not_taken_for_rlbooks() {
    let out = tempfile::tempdir().unwrap();
    let report = (rlbook::reproductions::find("13.5").unwrap().run)(&Ctx::default()).unwrap();
    // Shaped like the staging names of an earlier rlbook: only `.rlbook-` names are rlbook's,
    // so these are someone else's and stay as they are, even with 13.5 missing.
    std::fs::create_dir(out.path().join(".old-13.5-4242")).unwrap();
    std::fs::write(out.path().join(".old-13.5-4242/summary.json"), "theirs").unwrap();
    std::fs::create_dir(out.path().join(".staging-13.5-AbC123")).unwrap();
    rlbook::report::write(&report, out.path()).unwrap();
    let mut names: Vec<String> = std::fs::read_dir(out.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .collect();
    names.sort();
    assert_eq!(names, [".old-13.5-4242", ".staging-13.5-AbC123", "13.5"]);
    assert_eq!(
        std::fs::read_to_string(out.path().join(".old-13.5-4242/summary.json")).unwrap(),
        "theirs"
    );
}
