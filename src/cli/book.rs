//! Building the HTML book with mdbook as a library, with math pre-rendered by KaTeX at build
//! time (no JavaScript, no CDN: the KaTeX stylesheet and fonts ship in `book/theme/katex/`).

use anyhow::{Context, Result, anyhow};
use mdbook_driver::MDBook;
use std::path::{Path, PathBuf};

/// Builds the book rooted at `dir` (its `book.toml`) into `out` (default: the `build-dir` of
/// `book.toml`); returns the output directory.
pub fn build(dir: &Path, out: Option<&Path>) -> Result<PathBuf> {
    let mut book = MDBook::load(dir)
        .map_err(|e| anyhow!("{e:#}"))
        .with_context(|| format!("loading the book in {}", dir.display()))?;
    // book.toml declares [preprocessor.rlbook] as a command (for plain `mdbook build`), with its
    // ordering after `links`; registering the same processor under that name in process
    // replaces the command, so both give the same pages.
    book.with_preprocessor(rlbook::book::Preprocessor {
        registry: super::registry(),
    });
    let dest = match out {
        Some(out) => std::path::absolute(out),
        None => std::path::absolute(book.root.join(&book.config.build.build_dir)),
    }
    .with_context(|| format!("resolving the output directory of {}", dir.display()))?;
    // Rendered into a staging directory and swapped in: mdbook empties its build directory
    // first, which must never be a directory of the user's. A build lists its files, and a
    // later one replaces only a directory holding nothing else. Before the lists, the default
    // location held builds without one; those are still replaced there (and only there).
    let legacy_ok = out.is_none() && dest.join("index.html").is_file();
    let cwd = std::env::current_dir().context("reading the working directory")?;
    let (root, src) = (book.root.clone(), book.source_dir());
    let protected = [root.as_path(), cwd.as_path()];
    // Every page is rendered from one generation of the results: a run waits until the build
    // has read them. A build inside the results (whose parent's lock it would then wait for
    // while holding this one) is refused, as the build copies them.
    let results = src.join("results");
    let _one_generation = rlbook::fsx::ReadLock::acquire(&results)?;
    rlbook::fsx::build_owned_dir(&dest, &protected, &[&src, &results], legacy_ok, |staging| {
        // The generated pages (13.10.1, the performance page, the speed tables, the PPO
        // comparison) are rendered by the preprocessor: nothing is written into the sources.
        book.config.build.build_dir = staging.to_path_buf();
        book.build()
            .map_err(|e| anyhow!("{e:#}"))
            .with_context(|| format!("building the book in {}", dir.display()))?;
        let html = book.build_dir_for("html");
        Ok(match html.strip_prefix(staging) {
            Ok(rel) if !rel.as_os_str().is_empty() => dest.join(rel),
            _ => dest.clone(),
        })
    })
}
