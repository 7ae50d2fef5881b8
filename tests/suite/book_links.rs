//! Every page of the book is listed in SUMMARY.md, and every link, image and `{{#include}}` in
//! the book's sources points at a file that exists (results files included), so a stale or
//! renamed result cannot leave a broken figure or an empty table in the built book.

use std::path::{Path, PathBuf};

fn book_src() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("book/src")
}

/// The targets of `[..](target)` / `![..](target)` links and `{{#include target}}` directives.
fn targets(md: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut in_code = false;
    for line in md.lines() {
        if line.trim_start().starts_with("```") {
            in_code = !in_code;
        }
        let mut rest = line;
        while let Some(i) = rest.find("{{#include ") {
            let tail = &rest[i + 11..];
            let end = tail.find("}}").unwrap_or(tail.len());
            // `path:anchor` includes a named region of the file (tests/suite/book_listings.rs checks
            // the anchor); the file must exist.
            let target = tail[..end].trim();
            out.push(target.split(':').next().unwrap_or(target).to_string());
            rest = &tail[end..];
        }
        if in_code {
            continue;
        }
        let mut rest = line;
        while let Some(i) = rest.find("](") {
            let tail = &rest[i + 2..];
            let end = tail.find(')').unwrap_or(tail.len());
            out.push(tail[..end].to_string());
            rest = &tail[end..];
        }
    }
    out.into_iter()
        .filter(|t| !t.starts_with("http") && !t.starts_with('#') && !t.is_empty())
        .map(|t| t.split('#').next().unwrap_or("").to_string())
        .collect()
}

/// Whether `target` is the generated page of a source file (`source/<path>.md` for the file
/// `code/<path>`; src/book/code_pages.rs makes one for every file a page links to this way).
fn generated_source_page(src: &Path, target: &str) -> bool {
    target
        .strip_prefix("source/")
        .and_then(|t| t.strip_suffix(".md"))
        .is_some_and(|path| src.join("code").join(path).is_file())
}

#[test]
fn every_link_and_include_resolves() {
    let src = book_src();
    let mut broken = Vec::new();
    let mut pages = 0;
    for entry in std::fs::read_dir(&src).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_none_or(|e| e != "md") {
            continue;
        }
        pages += 1;
        let md = std::fs::read_to_string(&path).unwrap();
        for t in targets(&md) {
            if !src.join(&t).exists() && !generated_source_page(&src, &t) {
                broken.push(format!(
                    "{}: {t}",
                    path.file_name().unwrap().to_string_lossy()
                ));
            }
        }
    }
    assert!(pages >= 2);
    assert!(
        broken.is_empty(),
        "broken links in the book:\n{}",
        broken.join("\n")
    );
}

#[test]
fn every_page_is_in_the_summary() {
    let src = book_src();
    let summary = std::fs::read_to_string(src.join("SUMMARY.md")).unwrap();
    for entry in std::fs::read_dir(&src).unwrap() {
        let name = entry.unwrap().file_name().to_string_lossy().into_owned();
        if name.ends_with(".md") && name != "SUMMARY.md" {
            assert!(
                summary.contains(&format!("({name})")),
                "{name} is not in SUMMARY.md"
            );
        }
    }
}
