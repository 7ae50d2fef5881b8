//! `rlbook book --results DIR`: the book built from a reader's own results. Every page of a
//! section that DIR holds quotes DIR's numbers, and its figures and downloads are DIR's files;
//! the sections DIR lacks come from the book's own results/, and the build says which is which.

use std::path::Path;
use std::process::{Command, Output};

fn rlbook(args: &[&str]) -> Output {
    Command::new(super::ownership::bin())
        .args(args)
        .output()
        .unwrap()
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

#[test]
fn the_book_from_a_readers_results_shows_their_numbers_and_files() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let tmp = tempfile::tempdir().unwrap();
    let mine = tmp.path().join("mine");
    // A setting of the reader's own, which the page's Regenerate line must show.
    let run = rlbook(&[
        "run",
        "13.6.3",
        "--seeds",
        "5",
        "--set",
        "epsilon=0.2",
        "--out",
        s(&mine),
    ]);
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let committed: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(root.join("results/13.6.3/summary.json")).unwrap(),
    )
    .unwrap();
    assert_ne!(
        committed["scalars"]["config"]["seeds"], 5,
        "the test needs a seed count the committed results do not have"
    );
    let html = tmp.path().join("html");
    let book_dir = root.join("book");
    let out = rlbook(&[
        "book",
        "--dir",
        s(&book_dir),
        "--results",
        s(&mine),
        "--out",
        s(&html),
    ]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    assert!(err.contains("sections 13.6.3 from"), "{err}");
    let page = std::fs::read_to_string(html.join("13.6.3.html")).unwrap();
    assert!(
        page.contains("run 13.6.3 --seeds 5 --set epsilon=0.2</code> (5 seeds of each"),
        "the page's Regenerate line is not the command that made the reader's results"
    );
    // The files the page links (its figures, its data and downloads) are the reader's.
    let figure = std::fs::read_dir(mine.join("13.6.3"))
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .find(|n| n.ends_with(".svg"))
        .expect("13.6.3 draws a figure");
    for file in ["values.json", "per_seed.csv", figure.as_str()] {
        assert!(
            std::fs::read(html.join("results/13.6.3").join(file)).unwrap()
                == std::fs::read(mine.join("13.6.3").join(file)).unwrap(),
            "the book's results/13.6.3/{file} is not the reader's"
        );
    }
    // A section the reader's directory does not hold is the book's own.
    assert!(
        std::fs::read(html.join("results/13.6.4/values.json")).unwrap()
            == std::fs::read(root.join("results/13.6.4/values.json")).unwrap()
    );
    // Nothing was written into the reader's directory or the book.
    assert!(!mine.join("13.6.4").exists());
    // A directory that holds no section's results is refused, naming it.
    let empty = tmp.path().join("empty");
    std::fs::create_dir(&empty).unwrap();
    let other = tmp.path().join("other");
    let out = rlbook(&[
        "book",
        "--dir",
        s(&book_dir),
        "--results",
        s(&empty),
        "--out",
        s(&other),
    ]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success());
    assert!(err.contains("holds no section's results"), "{err}");
    assert!(!other.exists(), "a refused build wrote {}", other.display());
}
