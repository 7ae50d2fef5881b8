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

/// `rlbook book` holds the results for the whole build, not only while the preprocessor reads
/// them: a run racing it never leaves a page quoting one run beside the copies of another
/// run's files that the book offers for download. The build is held up (strace) at every open
/// of the section's per-seed table, which the book copies after the pages are preprocessed.
#[test]
fn the_book_racing_a_run_never_mixes_two_runs() {
    use super::preprocessor_lock as pl;
    if !Command::new("strace")
        .arg("-V")
        .output()
        .is_ok_and(|o| o.status.success())
    {
        assert!(std::env::var_os("CI").is_none(), "CI needs strace");
        eprintln!("strace not found: rlbook book's race is not tested");
        return;
    }
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().canonicalize().unwrap().join("book");
    let page: Vec<String> = pl::blocks().into_iter().map(|(_, b)| b).collect();
    let results = pl::book(&dir, &page.join("\n\n"));
    std::fs::write(
        dir.join("book.toml"),
        "[book]\ntitle = \"t\"\nsrc = \"src\"\n\n[preprocessor.rlbook]\ncommand = \"false\"\n",
    )
    .unwrap();
    let table = results.join("13.9.3/per_seed.csv");
    // The page and the copies of the section's files in the built book.
    let build = |out: &Path, slow: bool| {
        let mut c = if slow {
            let mut c = Command::new("strace");
            c.args(["-f", "-qq", "-o", "/dev/null", "-P"])
                .arg(&table)
                .args([
                    "-e",
                    "trace=openat",
                    "-e",
                    "inject=openat:delay_enter=1500000",
                ])
                .arg(bin());
            c
        } else {
            Command::new(bin())
        };
        let o = c
            .args(["book", "--dir"])
            .arg(&dir)
            .arg("--out")
            .arg(out)
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let copy = out.join("results/13.9.3");
        [
            read(&out.join("page.html")),
            read(&copy.join("per_seed.csv")),
            read(&copy.join("values.json")),
            read(&copy.join("claims.json")),
        ]
    };
    // What the book is after a run of each seed alone.
    let alone: Vec<[Vec<u8>; 4]> = (1..=2)
        .map(|seed| {
            assert!(run(&results, seed).status().unwrap().success());
            build(&tmp.path().join(format!("alone-{seed}")), false)
        })
        .collect();
    assert_ne!(
        alone[0][0], alone[1][0],
        "the page must tell the runs apart"
    );
    for round in 0..3u64 {
        let seed = 1 + round % 2;
        let writer = {
            let results = results.clone();
            std::thread::spawn(move || {
                // The run starts once the build has begun.
                std::thread::sleep(std::time::Duration::from_millis(300 + 100 * round));
                run(&results, seed).output().unwrap()
            })
        };
        let built = build(&tmp.path().join(format!("raced-{round}")), true);
        let o = writer.join().unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        assert!(
            alone.contains(&built),
            "round {round}: the page and the book's copies of the files are not one run's"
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

/// The committed results of `id` copied into `<into>/<id>`.
fn committed_copy(into: &Path, id: &str) -> std::path::PathBuf {
    let from = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("results")
        .join(id);
    let dir = into.join(id);
    std::fs::create_dir_all(&dir).unwrap();
    for e in std::fs::read_dir(&from).unwrap() {
        let p = e.unwrap().path();
        std::fs::copy(&p, dir.join(p.file_name().unwrap())).unwrap();
    }
    dir
}

/// A run given twice in the results of the deep sections: a per-seed or per-step row copied
/// into a table is refused when the results are read, naming where, instead of being counted
/// twice or looked up as the first.
#[test]
fn a_run_listed_twice_is_refused_by_every_sections_reader() {
    use rlbook::results::Section;
    let tables = [
        ("13.8.2-reinforce", "progress.csv"),
        ("13.8.2-reinforce", "losses.csv"),
        ("13.8.2-reinforce", "baselines.csv"),
        ("13.8.2-ppo", "eval.csv"),
        ("13.8.2-ppo", "progress.csv"),
        ("13.8.2-ppo", "baselines.csv"),
        ("13.8.3", "per_seed.csv"),
        ("13.8.3", "curves.csv"),
    ];
    let refused = |tmp: &Path, id: &str, what: &str| {
        let e = match Section::load(tmp, id) {
            Err(e) => e.to_string(),
            Ok(s) => {
                let r = rlbook::reproductions::find(id).unwrap();
                panic!(
                    "{id} {what}: read; derive then {}",
                    match (r.derive)(&s) {
                        Ok(_) => "succeeds".to_string(),
                        Err(e) => format!("fails: {e}"),
                    }
                )
            }
        };
        assert!(e.contains("twice"), "{e}");
        e
    };
    for (id, file) in tables {
        let tmp = tempfile::tempdir().unwrap();
        let dir = committed_copy(tmp.path(), id);
        let text = std::fs::read_to_string(dir.join(file)).unwrap();
        let first = text.lines().nth(1).unwrap();
        std::fs::write(dir.join(file), format!("{text}{first}\n")).unwrap();
        let e = refused(tmp.path(), id, file);
        let rows = text.lines().count() + 1;
        assert!(
            e.contains(file) && e.contains(&format!("row {rows}:")),
            "{id} {file}: {e}"
        );
    }
}

/// `rlbook check`, its renames held up (strace) for 0.7 s each: its own scratch directory's
/// before it reads the settings the results record, and its rerun's after.
fn check(out: &Path) -> Command {
    let mut c = Command::new("strace");
    c.args(["-f", "-qq", "-o", "/dev/null", "-e"])
        .arg("trace=rename,renameat,renameat2")
        .arg("-e")
        .arg("inject=rename,renameat,renameat2:delay_enter=700000")
        .arg(bin())
        .args(["check", "--results"])
        .arg(out)
        .arg("13.9.3")
        .stdout(Stdio::piped())
        .stderr(Stdio::piped());
    c
}

/// `rlbook check` reruns a section with the settings its results record and compares the
/// rerun with those results: a run that replaced the section in between would have check
/// compare one run's rerun with another run's files, and report a difference that neither
/// run has.
#[test]
fn check_racing_a_run_compares_the_results_with_their_own_rerun() {
    let strace = Command::new("strace")
        .arg("-V")
        .output()
        .is_ok_and(|o| o.status.success());
    if !strace {
        assert!(std::env::var_os("CI").is_none(), "CI needs strace");
        eprintln!("strace not found: check's race is not tested");
        return;
    }
    let tmp = tempfile::tempdir().unwrap();
    let out = &tmp.path().canonicalize().unwrap();
    assert!(run(out, 1).status().unwrap().success());
    for round in 0..3u64 {
        let seed = 1 + (round + 1) % 2;
        let checker = check(out).spawn().unwrap();
        // The run starts once check has read the recorded settings, and ends before check
        // compares.
        std::thread::sleep(std::time::Duration::from_millis(900 + 150 * round));
        let writer = run(out, seed).spawn().unwrap();
        let (c, w) = (
            checker.wait_with_output().unwrap(),
            writer.wait_with_output().unwrap(),
        );
        assert!(w.status.success(), "{}", String::from_utf8_lossy(&w.stderr));
        assert!(
            c.status.success(),
            "round {round}: check compared a rerun of one run with another run's results:\n{}{}",
            String::from_utf8_lossy(&c.stdout),
            String::from_utf8_lossy(&c.stderr)
        );
    }
}
