//! The book's sources staged over a reader's own results (`rlbook book --results DIR`): a
//! scratch copy of the book made of symbolic links, whose `src/results` shows each section
//! that DIR holds from DIR and every other file from the book's own results, so that every
//! value, claim, figure, data page and download of a section of DIR reads DIR.

use anyhow::{Context, Result, bail};
use rlbook::section::Reproduction;
use std::path::{Path, PathBuf};

/// A staged book (removed on drop, with the scratch directory it lives in).
pub struct Staged {
    _scratch: rlbook::fsx::Scratch,
    /// The staged book's root, to build from.
    pub book: PathBuf,
    /// The sections shown from the reader's directory, in registry order.
    pub own: Vec<String>,
    /// The reader's directory, resolved.
    pub results_dir: PathBuf,
    /// The book's own results, resolved.
    pub committed: PathBuf,
}

impl Staged {
    /// Stages the book at `book` over the results directory `results`; refuses a directory
    /// that holds no section's results, naming what it looked for.
    pub fn new(book: &Path, results: &Path, sections: &[Reproduction]) -> Result<Staged> {
        let results_dir = results
            .canonicalize()
            .with_context(|| format!("--results {}", results.display()))?;
        let committed = book
            .join("src/results")
            .canonicalize()
            .with_context(|| format!("the book's results, {}/src/results", book.display()))?;
        let own: Vec<String> = sections
            .iter()
            .filter(|r| results_dir.join(r.id).join("summary.json").is_file())
            .map(|r| r.id.to_string())
            .collect();
        if own.is_empty() {
            bail!(
                "{} holds no section's results (no <id>/summary.json for any of the {} sections; a sweep's results are one level down, in its NAME=V directories)",
                results.display(),
                sections.len()
            );
        }
        let book = book
            .canonicalize()
            .with_context(|| format!("the book {}", book.display()))?;
        let repo = committed
            .parent()
            .context("the book's results have no parent directory")?
            .to_path_buf();
        let scratch = rlbook::fsx::Scratch::create(&std::env::temp_dir())
            .context("creating a directory for the staged book")?;
        let work = scratch.path().to_path_buf();
        // The results, one link per entry, each section of the reader's from the reader's.
        let staged_results = work.join("results");
        mkdir(&staged_results)?;
        for e in read_dir(&committed)? {
            let name = e.file_name();
            let mine = own.iter().any(|id| *id == *name.to_string_lossy());
            if !mine {
                link(&e.path(), &staged_results.join(&name))?;
            }
        }
        for id in &own {
            link(&results_dir.join(id), &staged_results.join(id))?;
        }
        // The tags find the peers' timings beside the results, as in the repository.
        for name in ["tools"] {
            if repo.join(name).exists() {
                link(&repo.join(name), &work.join(name))?;
            }
        }
        let staged_book = work.join("book");
        mkdir(&staged_book)?;
        for e in read_dir(&book)? {
            if e.file_name() != "src" {
                link(&e.path(), &staged_book.join(e.file_name()))?;
            }
        }
        let src = staged_book.join("src");
        mkdir(&src)?;
        for e in read_dir(&book.join("src"))? {
            if e.file_name() != "results" {
                link(&e.path(), &src.join(e.file_name()))?;
            }
        }
        link(&staged_results, &src.join("results"))?;
        Ok(Staged {
            _scratch: scratch,
            book: staged_book,
            own,
            results_dir,
            committed,
        })
    }
}

fn read_dir(dir: &Path) -> Result<Vec<std::fs::DirEntry>> {
    let mut out = Vec::new();
    for e in std::fs::read_dir(dir).with_context(|| format!("reading {}", dir.display()))? {
        let e = e.with_context(|| format!("reading {}", dir.display()))?;
        // Lock files and staging directories of rlbook's own are not results.
        if !e.file_name().to_string_lossy().starts_with(".rlbook") {
            out.push(e);
        }
    }
    Ok(out)
}

fn mkdir(dir: &Path) -> Result<()> {
    std::fs::create_dir(dir).with_context(|| format!("creating {}", dir.display()))
}

#[cfg(unix)]
fn link(target: &Path, at: &Path) -> Result<()> {
    std::os::unix::fs::symlink(target, at)
        .with_context(|| format!("linking {} to {}", at.display(), target.display()))
}

#[cfg(not(unix))]
fn link(_: &Path, _: &Path) -> Result<()> {
    bail!("rlbook book --results stages the book with symbolic links, which need a Unix system")
}
