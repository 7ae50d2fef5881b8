//! Building the HTML book with mdbook as a library, with math pre-rendered by KaTeX at build
//! time (no JavaScript, no CDN: the KaTeX stylesheet and fonts ship in `book/theme/katex/`).

mod own_results;

use anyhow::{Context, Result, anyhow};
use mdbook_driver::MDBook;
use std::path::{Path, PathBuf};

/// Builds the book rooted at `dir` (its `book.toml`) into `out` (default: the `build-dir` of
/// `book.toml`); returns the output directory. With `results`, a reader's own results directory
/// (a `run --out` or a `merge --out`), every section it holds is shown from it and the others
/// from the book's own results ([`own_results`]); `out` must then be given.
pub fn build(dir: &Path, out: Option<&Path>, results: Option<&Path>) -> Result<PathBuf> {
    let Some(results) = results else {
        return build_from(dir, out, None, Vec::new(), &[]);
    };
    let out = out.context("--results needs --out: the book built from your results is yours")?;
    let staged = own_results::Staged::new(dir, results, super::registry().sections)?;
    super::out::note!(
        "book: sections {} from {}; every other section from {}",
        staged.own.join(", "),
        results.display(),
        dir.join("src/results").display()
    );
    // One generation of each: no run replaces a section of either while the pages quote it.
    let _own = rlbook::fsx::ReadLock::acquire(results)?;
    let _committed = rlbook::fsx::ReadLock::acquire(&dir.join("src/results"))?;
    let sources = [staged.results_dir.as_path(), staged.committed.as_path()];
    build_from(
        &staged.book,
        Some(out),
        Some(dir),
        staged.own.clone(),
        &sources,
    )
}

/// Builds the book rooted at `dir` into `out`; the stamp names the commit of `stamp_root` (the
/// repository's book when `dir` is a staged copy), the claims of the sections `own` are shown
/// marked where they do not hold, and `out` may lie inside none of `sources`.
fn build_from(
    dir: &Path,
    out: Option<&Path>,
    stamp_root: Option<&Path>,
    own: Vec<String>,
    sources: &[&Path],
) -> Result<PathBuf> {
    let mut book = MDBook::load(dir)
        .map_err(|e| anyhow!("{e:#}"))
        .with_context(|| format!("loading the book in {}", dir.display()))?;
    // book.toml declares [preprocessor.rlbook] as a command (for plain `mdbook build`), with its
    // ordering after `links`; registering the same processor under that name in process
    // replaces the command, so both give the same pages.
    book.with_preprocessor(rlbook::book::Preprocessor {
        registry: super::registry(),
        stamp_root: stamp_root.map(Path::to_path_buf),
        own,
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
    let mut inside = vec![src.as_path(), results.as_path()];
    inside.extend(sources);
    rlbook::fsx::build_owned_dir(&dest, &protected, &inside, legacy_ok, |staging| {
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
