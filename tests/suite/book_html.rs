//! The built HTML book has no broken internal link: every `href` and `src` in every page
//! resolves to a file of the build, and every `#fragment` to an element id of its target page.
//! (mdbook 0.5 has no maintained link-checker plugin that runs offline; this is ours.) The book
//! is built by the real `rlbook book` into a temporary directory.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};
use std::process::Command;

fn html_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            html_files(&p, out);
        } else if p.extension().is_some_and(|x| x == "html") {
            out.push(p);
        }
    }
}

/// Values of `attr="..."` in `html`.
fn attr_values<'a>(html: &'a str, attr: &str) -> Vec<&'a str> {
    let pat = format!(" {attr}=\"");
    let mut out = Vec::new();
    let mut rest = html;
    while let Some(i) = rest.find(&pat) {
        let tail = &rest[i + pat.len()..];
        let end = tail.find('"').unwrap_or(tail.len());
        out.push(&tail[..end]);
        rest = &tail[end..];
    }
    out
}

fn ids(html: &str) -> BTreeSet<String> {
    attr_values(html, "id")
        .into_iter()
        .map(String::from)
        .collect()
}

fn is_external(t: &str) -> bool {
    t.is_empty()
        || t.starts_with("http://")
        || t.starts_with("https://")
        || t.starts_with("mailto:")
        || t.starts_with("data:")
        || t.starts_with("javascript:")
        || t.starts_with("{{")
}

#[test]
fn every_internal_link_of_the_built_book_resolves() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("html");
    let status = Command::new(env!("CARGO_BIN_EXE_rlbook"))
        .args(["book", "--dir"])
        .arg(root.join("book"))
        .arg("--out")
        .arg(&out)
        .current_dir(root)
        .output()
        .expect("running rlbook book");
    assert!(
        status.status.success(),
        "rlbook book failed: {}",
        String::from_utf8_lossy(&status.stderr)
    );
    let mut pages = Vec::new();
    html_files(&out, &mut pages);
    assert!(pages.len() > 20, "only {} pages built", pages.len());
    let mut id_cache: BTreeMap<PathBuf, BTreeSet<String>> = BTreeMap::new();
    let mut broken = Vec::new();
    let mut checked = 0usize;
    for page in &pages {
        let html = std::fs::read_to_string(page).unwrap();
        let rel = page.strip_prefix(&out).unwrap().display().to_string();
        for t in attr_values(&html, "href")
            .into_iter()
            .chain(attr_values(&html, "src"))
        {
            if is_external(t) {
                continue;
            }
            let t = t.replace("&amp;", "&");
            let (path, frag) = match t.split_once('#') {
                Some((p, f)) => (p, Some(f)),
                None => (t.as_str(), None),
            };
            let path = path.split('?').next().unwrap_or("");
            let target = if path.is_empty() {
                page.clone()
            } else {
                page.parent().unwrap().join(path)
            };
            checked += 1;
            if !target.exists() {
                broken.push(format!("{rel}: `{t}` -> no file {}", target.display()));
                continue;
            }
            if let Some(f) = frag.filter(|f| !f.is_empty())
                && target.extension().is_some_and(|x| x == "html")
            {
                let ids = id_cache
                    .entry(target.clone())
                    .or_insert_with(|| ids(&std::fs::read_to_string(&target).unwrap_or_default()));
                if !ids.contains(f) {
                    broken.push(format!("{rel}: `{t}` -> no id `{f}`"));
                }
            }
        }
    }
    assert!(checked > 500, "only {checked} links checked");
    // Every CSV of a section opens as a page of the book, and the pages link to those views
    // rather than to any raw CSV file (a download in most browsers); only the view itself
    // offers the download.
    let mut views = 0;
    for dir in std::fs::read_dir(root.join("results")).unwrap() {
        let dir = dir.unwrap().path();
        let id = dir.file_name().unwrap().to_string_lossy().into_owned();
        if !dir.join("summary.json").is_file() {
            continue;
        }
        for f in std::fs::read_dir(&dir).unwrap() {
            let name = f.unwrap().file_name().to_string_lossy().into_owned();
            if name.ends_with(".csv") {
                let view = out.join("data").join(&id).join(format!("{name}.html"));
                assert!(view.is_file(), "no page for results/{id}/{name}");
                views += 1;
            }
        }
    }
    assert!(views > 20, "only {views} data pages");
    // The peer tools' committed CSV files, which figures draw beside ours, open as pages too.
    for f in std::fs::read_dir(root.join("tools/peers/results")).unwrap() {
        let name = f.unwrap().file_name().to_string_lossy().into_owned();
        if name.ends_with(".csv") {
            let view = out.join("data/peers").join(format!("{name}.html"));
            assert!(view.is_file(), "no page for tools/peers/results/{name}");
        }
    }
    for page in &pages {
        let rel = page.strip_prefix(&out).unwrap();
        if rel.starts_with("data") || rel == Path::new("print.html") {
            continue;
        }
        let html = std::fs::read_to_string(page).unwrap();
        let raw: Vec<&str> = attr_values(&html, "href")
            .into_iter()
            .filter(|t| !is_external(t) && t.split('#').next().is_some_and(|p| p.ends_with(".csv")))
            .collect();
        assert!(
            raw.is_empty(),
            "{}: links raw CSV files {raw:?}",
            rel.display()
        );
    }
    assert!(
        broken.is_empty(),
        "{} broken links:\n{}",
        broken.len(),
        broken.join("\n")
    );
}
