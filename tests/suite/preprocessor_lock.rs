//! The preprocessor reads one generation: plain `mdbook build` runs `rlbook preprocess` as a
//! command, which reads a section's values.json and claims.json as two files; a `rlbook run`
//! of the same section racing it never gives a page the numbers of one run and the verdicts
//! and evidence of another.

use super::ownership::bin;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

const ID: &str = "13.9.3";

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

/// A one-page book at `dir` whose results are its own `src/results` (a directory, not a link,
/// so that strace's path filter below sees the paths the preprocessor opens).
pub(super) fn book(dir: &Path, page: &str) -> PathBuf {
    let src = dir.join("src");
    std::fs::create_dir_all(src.join("results")).unwrap();
    std::fs::write(src.join("SUMMARY.md"), "# Summary\n\n- [Page](page.md)\n").unwrap();
    std::fs::write(src.join("page.md"), format!("# Page\n\n{page}\n")).unwrap();
    src.join("results")
}

fn run(results: &Path, seed: u64) -> Command {
    let mut c = Command::new(bin());
    c.args(["run", ID, "--seed", &seed.to_string(), "--out"])
        .arg(results)
        .stdout(Stdio::null())
        .stderr(Stdio::piped());
    c
}

/// The page as plain mdBook's preprocessing leaves it, with `command` as the rlbook
/// preprocessor (set before the book is loaded: mdbook-driver makes its preprocessors then).
fn preprocessed(dir: &Path, command: &str) -> String {
    let toml = "[book]\ntitle = \"t\"\nsrc = \"src\"\n\n[preprocessor.rlbook]\ncommand = \"false\"\n\
                after = [\"links\"]\nrenderers = [\"markdown\"]\n";
    let mut config: mdbook_driver::config::Config = toml.parse().unwrap();
    config.set("preprocessor.rlbook.command", command).unwrap();
    let md = mdbook_driver::MDBook::load_with_config(dir, config).unwrap();
    let renderer = mdbook_driver::builtin_renderers::MarkdownRenderer::new();
    let (book, _) = md
        .preprocess_book(&renderer)
        .unwrap_or_else(|e| panic!("preprocessing failed: {e:#}"));
    book.chapters()
        .find(|c| c.name == "Page")
        .expect("the page")
        .content
        .clone()
}

/// The command that opens the second of the section's values.json and claims.json (whichever
/// it reads second) two seconds late: a run started meanwhile replaces the section between
/// the two reads, unless the preprocessor holds it off.
fn slow_command(results: &Path) -> String {
    let dir = results.join(ID);
    format!(
        "strace -f -qq -o /dev/null -P {} -P {} -e trace=openat -e inject=openat:delay_enter=2000000:when=2 {} preprocess",
        dir.join("values.json").display(),
        dir.join("claims.json").display(),
        bin().display()
    )
}

/// The claim blocks of the section's own page whose tags are all the section's values:
/// `(claim id, block)`.
pub(super) fn blocks() -> Vec<(String, String)> {
    let page = std::fs::read_to_string(root().join(format!("book/src/{ID}.md"))).unwrap();
    let open = format!("{{{{#claim {ID} ");
    let mut out = Vec::new();
    let mut rest = page.as_str();
    while let Some(at) = rest.find(&open) {
        let tail = &rest[at..];
        let Some(end) = tail.find("{{/claim}}") else {
            break;
        };
        let block = &tail[..end + "{{/claim}}".len()];
        let name = tail[open.len()..].split("}}").next().unwrap().to_string();
        let inner = &block[open.len()..];
        let own_values_only = inner
            .match_indices("{{#")
            .all(|(i, _)| inner[i..].starts_with(&format!("{{{{#value {ID} ")));
        if own_values_only && inner.contains("{{#value") {
            out.push((name, block.to_string()));
        }
        rest = &tail[end..];
    }
    out
}

#[test]
fn the_preprocessor_racing_a_run_never_mixes_two_runs() {
    let strace = Command::new("strace")
        .arg("-V")
        .output()
        .is_ok_and(|o| o.status.success());
    if !strace {
        assert!(
            std::env::var_os("CI").is_none(),
            "CI needs strace for this test"
        );
        eprintln!("strace not found: the preprocessor's race is not tested");
        return;
    }
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().canonicalize().unwrap();
    // Each seed's values.json and claims.json, from runs of their own.
    let generations: Vec<(Vec<u8>, Vec<u8>)> = (1..=2)
        .map(|seed| {
            let d = tempfile::tempdir().unwrap();
            assert!(run(d.path(), seed).status().unwrap().success());
            let read = |f: &str| std::fs::read(d.path().join(ID).join(f)).unwrap();
            (read("values.json"), read("claims.json"))
        })
        .collect();
    let holds_in_both = |name: &str| {
        generations.iter().all(|(_, claims)| {
            let list: serde_json::Value = serde_json::from_slice(claims).unwrap();
            list.as_array()
                .unwrap()
                .iter()
                .any(|c| c["id"] == name && c["holds"] == true)
        })
    };
    // A block whose page, built from one run's values and the other's claims, is neither
    // run's page: the one to race.
    let plain = bin().display().to_string() + " preprocess";
    let mut chosen = None;
    for (name, block) in blocks().into_iter().filter(|(n, _)| holds_in_both(n)) {
        let attempt = tmp.path().join(format!("attempt-{name}"));
        let results = book(&attempt, &block);
        assert!(run(&results, 1).status().unwrap().success());
        let page = |values: &[u8], claims: &[u8]| {
            std::fs::write(results.join(ID).join("values.json"), values).unwrap();
            std::fs::write(results.join(ID).join("claims.json"), claims).unwrap();
            preprocessed(&attempt, &plain)
        };
        let ((v1, c1), (v2, c2)) = (&generations[0], &generations[1]);
        let (one, two, mixed) = (page(v1, c1), page(v2, c2), page(v1, c2));
        if one != two && mixed != one && mixed != two {
            chosen = Some((block, [one, two]));
            break;
        }
    }
    let (block, pages) = chosen.expect("no claim block of the page tells the two runs apart");
    let results = book(&dir, &block);
    assert!(run(&results, 1).status().unwrap().success());
    let slow = slow_command(&results);
    for round in 0..4u64 {
        let seed = 1 + (round + 1) % 2;
        let writer = {
            let results = results.clone();
            std::thread::spawn(move || {
                // The run starts once the preprocessor has read the first file.
                std::thread::sleep(std::time::Duration::from_millis(300 + 100 * round));
                run(&results, seed).output().unwrap()
            })
        };
        let page = preprocessed(&dir, &slow);
        let o = writer.join().unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        assert!(
            pages.contains(&page),
            "round {round}: the page quotes one run's values and another's claims:\n{page}"
        );
    }
}
