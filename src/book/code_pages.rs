//! The source files the book links to, as pages of the book: one generated page per file, at
//! `source/<path>.html`, showing the file as highlighted Rust with an anchor at each of its
//! named parts, so a figure's "Code:" link or a listing's "Listing from" link opens the code in
//! the browser at the place it names instead of downloading a raw `.rs` file; and the list of
//! them, which replaces [`TAG`] on the "Source code" page.
//!
//! The anchors are the file's `// ANCHOR: <name>` regions (the names the listings include,
//! so `source/src/mdp/dp.rs.html#policy_evaluation` opens the region a listing shows) and its
//! top-level items in rustdoc's style (`fn.policy_iteration`, `struct.Config`).

use super::generated::Page;
use mdbook_preprocessor::book::BookItem;
use std::collections::BTreeSet;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// The tag replaced by the list of source pages; the page holding it gets them as its
/// sub-chapters.
pub const TAG: &str = "{{#code-files}}";

/// What holds [`TAG`]'s place while the other pages are expanded (an HTML comment, which no
/// pass reads).
pub const PLACEHOLDER: &str = "<!-- rlbook: the list of source pages -->";

/// Where the pages live, relative to the book's root.
pub const DIR: &str = "source";

/// The page of the repository file `path` (as figures name their code), as a link from a page at
/// the book's root.
pub fn view_link(path: &str) -> String {
    format!("{DIR}/{path}.html")
}

/// Every source file that the chapters `contents` link to a page of (`source/<path>.html` in
/// HTML, `source/<path>.md` in Markdown), in path order.
pub fn linked_files<'a>(contents: impl IntoIterator<Item = &'a str>) -> BTreeSet<String> {
    let mut out = BTreeSet::new();
    for text in contents {
        for (prefix, suffix) in [("href=\"source/", ".html"), ("](source/", ".md")] {
            let mut rest = text;
            while let Some(i) = rest.find(prefix) {
                rest = &rest[i + prefix.len()..];
                let end = rest.find(['"', ')', '#']).unwrap_or(rest.len());
                if let Some(path) = rest[..end].strip_suffix(suffix) {
                    out.insert(path.to_string());
                }
            }
        }
    }
    out
}

/// The list that replaces [`TAG`]: a line per source file, linked to its page.
pub fn list(files: &BTreeSet<String>) -> String {
    let mut out = String::new();
    for f in files {
        let _ = writeln!(out, "- [`{f}`]({DIR}/{f}.md)");
    }
    out
}

/// A run of the file's lines shown as one code block, opened by the anchors of the named parts
/// it starts.
#[derive(Debug, PartialEq, Eq)]
struct Block<'a> {
    anchors: Vec<String>,
    lines: Vec<&'a str>,
}

/// The rustdoc-style anchor of a top-level item that `line` opens (`fn.name`, `struct.Name`),
/// or `None` for any other line.
fn item_anchor(line: &str) -> Option<String> {
    let mut rest = line;
    if let Some(r) = rest.strip_prefix("pub") {
        rest = match r.strip_prefix('(') {
            Some(r) => r.split_once(") ")?.1,
            None => r.strip_prefix(' ')?,
        };
    }
    for qualifier in ["const ", "unsafe ", "async "] {
        match rest.strip_prefix(qualifier) {
            Some(r) if r.starts_with("fn ") => rest = r,
            _ => {}
        }
    }
    let (kind, r) = rest.split_once(' ')?;
    let kind = match kind {
        "fn" | "struct" | "enum" | "trait" | "type" | "const" | "static" | "mod" => kind,
        _ => return None,
    };
    let name: String = r
        .chars()
        .take_while(|c| c.is_alphanumeric() || *c == '_')
        .collect();
    (!name.is_empty()).then(|| format!("{kind}.{name}"))
}

/// Whether `line` belongs to the doc comments, comments and attributes above an item.
fn is_preamble(line: &str) -> bool {
    line.starts_with("///") || line.starts_with("#[") || line.starts_with("// ")
}

/// The ANCHOR or ANCHOR_END marker `line` is (mdBook's include markers), by its name.
fn marker(line: &str) -> Option<(bool, &str)> {
    let t = line.trim_start().strip_prefix("//")?.trim_start();
    if let Some(name) = t.strip_prefix("ANCHOR_END:") {
        return Some((false, name.trim()));
    }
    t.strip_prefix("ANCHOR:").map(|name| (true, name.trim()))
}

/// `text` cut into blocks at every anchor: each ANCHOR region and each top-level item (with the
/// doc comments and attributes above it) starts a block; the marker lines themselves are left
/// out, as mdBook's includes leave them out.
fn blocks(text: &str) -> Vec<Block<'_>> {
    let mut out = vec![Block {
        anchors: Vec::new(),
        lines: Vec::new(),
    }];
    let mut seen = BTreeSet::new();
    let mut pending: Option<String> = None;
    for line in text.lines() {
        if let Some((start, name)) = marker(line) {
            if !start {
                out.push(Block {
                    anchors: Vec::new(),
                    lines: Vec::new(),
                });
            } else if seen.insert(name.to_string()) {
                pending = Some(name.to_string());
            }
            continue;
        }
        let anchor = pending.take().or_else(|| {
            let a = item_anchor(line)?;
            seen.insert(a.clone()).then_some(a)
        });
        let last = out.last_mut().expect("never empty");
        let Some(anchor) = anchor else {
            last.lines.push(line);
            continue;
        };
        // The doc comments and attributes just above an item open its block with it; when they
        // are all the block holds, the item joins that block.
        let keep = last.lines.len()
            - last
                .lines
                .iter()
                .rev()
                .take_while(|l| is_preamble(l))
                .count();
        if keep == 0 {
            last.anchors.push(anchor);
            last.lines.push(line);
            continue;
        }
        let mut lines = last.lines.split_off(keep);
        lines.push(line);
        out.push(Block {
            anchors: vec![anchor],
            lines,
        });
    }
    out.retain(|b| b.lines.iter().any(|l| !l.trim().is_empty()));
    out
}

/// A code fence longer than any run of backticks in `lines`, so a doc comment's own fence
/// cannot close the block.
fn fence(lines: &[&str]) -> String {
    let longest = lines
        .iter()
        .flat_map(|l| l.split(|c| c != '`'))
        .map(str::len)
        .max()
        .unwrap_or(0);
    "`".repeat(longest.max(2) + 1)
}

/// The page of one source file: where it is, a link to the raw file, and the file in blocks.
fn page(code: &Path, path: &str) -> Result<String, String> {
    let text = std::fs::read_to_string(code.join(path))
        .map_err(|e| format!("source page for {path}: {e}"))?;
    let depth = path.matches('/').count() + 1;
    let up = "../".repeat(depth);
    let mut out = format!("# `{path}`\n\n");
    let _ = writeln!(
        out,
        "The file `{path}` of the repository, as this book was built from it, in {} lines. \
         [Open the plain file]({up}code/{path}).\n",
        text.lines().count()
    );
    for b in blocks(&text) {
        for a in &b.anchors {
            let _ = writeln!(out, "<a id=\"{a}\"></a>\n");
        }
        let f = fence(&b.lines);
        let _ = writeln!(out, "{f}rust\n{}\n{f}\n", b.lines.join("\n"));
    }
    Ok(out)
}

/// Gives the chapter at `path` (the one that held [`TAG`]) a generated page per file of `files`
/// (paths under the book's `code/` directory `code`), each ending with the build's `stamp`.
pub fn attach(
    items: &mut [BookItem],
    path: &Path,
    code: &Path,
    files: &BTreeSet<String>,
    stamp: &str,
) -> Result<(), String> {
    let pages = files
        .iter()
        .map(|f| {
            Ok(Page {
                name: f.clone(),
                content: format!("{}\n{stamp}\n", page(code, f)?),
                path: PathBuf::from(format!("{DIR}/{f}.md")),
            })
        })
        .collect::<Result<Vec<_>, String>>()?;
    super::generated::attach(items, path, pages);
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn items_are_named_as_rustdoc_names_them() {
        assert_eq!(
            item_anchor("pub fn run<E>(x: u8) {").as_deref(),
            Some("fn.run")
        );
        assert_eq!(item_anchor("fn a_b() {}").as_deref(), Some("fn.a_b"));
        assert_eq!(
            item_anchor("pub(crate) struct PerSeed<E> {").as_deref(),
            Some("struct.PerSeed")
        );
        assert_eq!(
            item_anchor("pub const fn new() -> Self {").as_deref(),
            Some("fn.new")
        );
        assert_eq!(
            item_anchor("const N: usize = 3;").as_deref(),
            Some("const.N")
        );
        assert_eq!(item_anchor("    fn inner() {}"), None);
        assert_eq!(item_anchor("impl Foo {"), None);
        assert_eq!(item_anchor("let fn_x = 1;"), None);
    }

    #[test]
    fn blocks_start_at_anchors_with_their_doc_comments() {
        let text = "//! Module.\n\nuse x;\n\n/// Doc.\n#[inline]\npub fn a() {}\n\n\
                    impl T {\n    // ANCHOR: inner\n    fn b() {}\n    // ANCHOR_END: inner\n}\n\
                    fn a() {}\n";
        let b = blocks(text);
        let anchors: Vec<_> = b.iter().map(|b| b.anchors.join(" ")).collect();
        // The second `fn a` repeats an anchor and stays in the block after the region's end.
        assert_eq!(anchors, ["", "fn.a", "inner", ""]);
        assert_eq!(b[1].lines[..3], ["/// Doc.", "#[inline]", "pub fn a() {}"]);
        assert!(b[2].lines.contains(&"    fn b() {}"));
        assert!(
            b.iter()
                .all(|b| !b.lines.iter().any(|l| l.contains("ANCHOR")))
        );
        assert_eq!(b[0].lines, ["//! Module.", "", "use x;", ""]);
        assert_eq!(b[3].lines, ["}", "fn a() {}"]);
        // An anchor whose region opens with an item's doc comment names the same block.
        let b = blocks("// ANCHOR: r\n/// Doc.\nfn c() {}\n");
        assert_eq!(b.len(), 1);
        assert_eq!(b[0].anchors, ["r", "fn.c"]);
    }

    #[test]
    fn a_page_shows_the_file_and_no_fence_inside_it_closes_a_block() {
        let dir = tempfile::tempdir().unwrap();
        std::fs::create_dir_all(dir.path().join("src")).unwrap();
        let text = "/// ```\n/// let x = 1;\n/// ```\npub fn f() {}\n";
        std::fs::write(dir.path().join("src/p.rs"), text).unwrap();
        let p = page(dir.path(), "src/p.rs").unwrap();
        assert!(p.contains("<a id=\"fn.f\"></a>"), "{p}");
        assert!(p.contains("````rust\n/// ```\n"), "{p}");
        assert!(
            p.contains("[Open the plain file](../../code/src/p.rs)"),
            "{p}"
        );
        assert!(page(dir.path(), "src/none.rs").is_err());
    }

    #[test]
    fn linked_files_are_read_from_html_and_markdown_links() {
        let a = "<a href=\"source/reproductions/x.rs.html\"><code>x</code></a>";
        let b = "[`src/mdp/dp.rs`](source/src/mdp/dp.rs.md#policy_evaluation) [y](code/src/y.rs)";
        let files = linked_files([a, b]);
        let got: Vec<&str> = files.iter().map(String::as_str).collect();
        assert_eq!(got, ["reproductions/x.rs", "src/mdp/dp.rs"]);
        assert_eq!(
            list(&files),
            "- [`reproductions/x.rs`](source/reproductions/x.rs.md)\n\
             - [`src/mdp/dp.rs`](source/src/mdp/dp.rs.md)\n"
        );
    }
}
