//! rlbook as an mdbook preprocessor: figures ([`super::figures`]), then the value tags
//! ([`super::tags`]) and the version stamp ([`super::stamp`]), then KaTeX. The same
//! [`Preprocessor`] runs in process for `rlbook book` and as the command `rlbook preprocess`
//! for plain `mdbook build`/`mdbook serve`, so the two give the same pages.

use super::figures::{self, Figure};
use super::scan::{TagError, line_of};
use super::tags::{Store, expand_all, expand_pages};
use super::{code_pages, data_pages};
use anyhow::{Context, anyhow};
use mdbook_preprocessor::book::{Book, BookItem};
use mdbook_preprocessor::errors::Result;
use mdbook_preprocessor::{Preprocessor as MdPreprocessor, PreprocessorContext};
use std::io::{Read, Write};
use std::path::Path;

/// The name under which book.toml declares the preprocessor (`[preprocessor.rlbook]`).
pub const NAME: &str = "rlbook";

/// The tag replaced by the list of figures.
pub const FIGURES_TAG: &str = "{{#figures}}";

/// Figures, tags and the stamp, then KaTeX with the options of `[preprocessor.rlbook.katex]`.
pub struct Preprocessor {
    /// The sections whose results, pages and values the book shows.
    pub registry: &'static crate::section::Registry,
    /// The directory inside the repository whose commit the stamp names, when the book is
    /// built from a staged copy of its sources outside it (`rlbook book --results`); none: the
    /// book's own root.
    pub stamp_root: Option<std::path::PathBuf>,
    /// The sections shown from a reader's own results (`rlbook book --results`), whose claims
    /// are shown, marked, where they do not hold.
    pub own: Vec<String>,
}

impl MdPreprocessor for Preprocessor {
    fn name(&self) -> &str {
        NAME
    }

    fn run(&self, ctx: &PreprocessorContext, mut book: Book) -> Result<Book> {
        let src = ctx.root.join(&ctx.config.book.src);
        // Every page reads one generation of results: no run replaces a section's files while
        // the pages quote them (plain `mdbook build` runs only this; `rlbook book` holds the
        // same shared lock around its build, and two shared locks do not wait for each other).
        let _generation = crate::fsx::ReadLock::acquire(&src.join("results"))
            .map_err(|e| anyhow::anyhow!("{e}"))?;
        let mut store = Store::new(&src.join("results"), self.registry).with_own(self.own.clone());
        let stamp = super::stamp::stamp(self.stamp_root.as_deref().unwrap_or(&ctx.root));
        let mut failure = None;
        // The generated pages first (they may hold figures), then the figures over the whole
        // book, so that the list of figures can name them all.
        let mut all: Vec<Figure> = Vec::new();
        book.for_each_mut(|item| {
            if failure.is_some() {
                return;
            }
            if let BookItem::Chapter(ch) = item
                && let Some(path) = ch.source_path.clone()
            {
                match expand_pages(&ch.content, &mut store) {
                    Ok(text) => ch.content = text,
                    Err(e) => {
                        failure = Some(anyhow!("{}", located(&src, &path, &ch.content, &e)));
                        return;
                    }
                }
                let key = path
                    .file_stem()
                    .map(|s| s.to_string_lossy().into_owned())
                    .unwrap_or_default();
                let page = path.to_string_lossy().replace('\\', "/");
                match figures::expand_page(&ch.content, &key, &page, &src) {
                    Ok((text, figs)) => {
                        ch.content = text;
                        all.extend(figs);
                    }
                    Err(e) => failure = Some(anyhow!("{page}: {e}")),
                }
            }
        });
        let list = figures::list(&all);
        let ids: Vec<&str> = self.registry.sections.iter().map(|r| r.id).collect();
        let data_list = data_pages::list(&src, &ids);
        let mut data_page = None;
        let mut code_page = None;
        book.for_each_mut(|item| {
            if failure.is_some() {
                return;
            }
            if let BookItem::Chapter(ch) = item {
                if ch.content.contains(data_pages::TAG) {
                    ch.content = ch.content.replace(data_pages::TAG, &data_list);
                    data_page = ch.path.clone();
                }
                if ch.content.contains(code_pages::TAG) {
                    // Filled in once every page is expanded, from the links they hold.
                    ch.content = ch.content.replace(code_pages::TAG, code_pages::PLACEHOLDER);
                    code_page = ch.path.clone();
                }
                ch.content = dedent_rust_blocks(&ch.content.replace(FIGURES_TAG, &list));
                match expand_all(&ch.content, &mut store) {
                    Ok(text) => ch.content = format!("{text}\n\n{stamp}\n"),
                    Err(e) => {
                        let message = match &ch.source_path {
                            Some(path) => located(&src, path, &ch.content, &e),
                            None => format!("{}: in {}: {}", ch.name, e.tag, e.message),
                        };
                        failure = Some(anyhow!("{message}"));
                    }
                }
            }
        });
        if let Some(e) = failure {
            return Err(e);
        }
        // mdbook-katex reads its options from `preprocessor.katex`; ours live under our own
        // table so that plain mdbook does not look for an `mdbook-katex` command as well.
        let mut katex_ctx = ctx.clone();
        let opts: Option<serde_json::Value> = ctx.config.get("preprocessor.rlbook.katex")?;
        if let Some(opts) = opts {
            katex_ctx.config.set("preprocessor.katex", opts)?;
        }
        let mut book = mdbook_katex::preprocess::KatexProcessor.run(&katex_ctx, book)?;
        book.for_each_mut(|item| {
            if let BookItem::Chapter(ch) = item {
                ch.content = escape_tildes(&ch.content);
            }
        });
        // The data files' pages are tables of plain cells, escaped for Markdown: they need
        // none of the passes above, and the math pass must not read a cell's `$`.
        if let Some(path) = data_page {
            data_pages::attach(&mut book.items, &path, &src, &ids, &stamp)
                .map_err(|e| anyhow!("{e}"))?;
        }
        // The source pages, likewise: the files the chapters link to, as highlighted code.
        if let Some(path) = code_page {
            let mut contents = Vec::new();
            book.for_each_mut(|item| {
                if let BookItem::Chapter(ch) = item {
                    contents.push(ch.content.clone());
                }
            });
            let files = code_pages::linked_files(contents.iter().map(String::as_str));
            let list = code_pages::list(&files);
            book.for_each_mut(|item| {
                if let BookItem::Chapter(ch) = item
                    && ch.path.as_deref() == Some(path.as_path())
                {
                    ch.content = ch.content.replace(code_pages::PLACEHOLDER, &list);
                }
            });
            code_pages::attach(&mut book.items, &path, &src.join("code"), &files, &stamp)
                .map_err(|e| anyhow!("{e}"))?;
        }
        Ok(book)
    }

    fn supports_renderer(&self, renderer: &str) -> Result<bool> {
        Ok(renderer == "html")
    }
}

/// A tag's error as `<page>:<line>: in <tag>: <why>`, the line counted in the page's source file
/// (under `src`) as its author wrote it; where the source does not hold the tag (it came from an
/// include or a generated part), the line of the expanded page, said so.
pub fn located(src: &Path, page: &Path, text: &str, e: &TagError) -> String {
    let source = std::fs::read_to_string(src.join(page)).unwrap_or_default();
    let line = match e.line_in(&source, text) {
        Some(line) => line.to_string(),
        None => format!("{} (of the page after its includes)", line_of(text, e.at)),
    };
    let page = page.to_string_lossy().replace('\\', "/");
    format!("{page}:{line}: in {}: {}", e.tag, e.message)
}

/// Removes the indentation that every line of a `rust` code block shares: a listing taken from
/// inside an `impl` or a `match` by an anchored include starts at the left margin.
pub fn dedent_rust_blocks(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    let mut block: Option<Vec<&str>> = None;
    for line in text.split_inclusive('\n') {
        let fence = line.trim_start().starts_with("```");
        match &mut block {
            None => {
                out += line;
                if fence && line.trim_start()[3..].trim().starts_with("rust") {
                    block = Some(Vec::new());
                }
            }
            Some(lines) if !fence => lines.push(line),
            Some(lines) => {
                let indent = lines
                    .iter()
                    .filter(|l| !l.trim().is_empty())
                    .map(|l| l.len() - l.trim_start_matches(' ').len())
                    .min()
                    .unwrap_or(0);
                for l in lines.iter() {
                    out += if l.trim().is_empty() {
                        l.trim_start_matches(' ')
                    } else {
                        &l[indent..]
                    };
                }
                out += line;
                block = None;
            }
        }
    }
    if let Some(lines) = block {
        lines.iter().for_each(|l| out += l);
    }
    out
}

/// Replaces `~` outside code with `&#126;`. Markdown reads two tildes in one paragraph as
/// strikethrough, and KaTeX's HTML for `\tilde` contains a literal `~`: a sentence with two
/// such accents (or two "~8" approximations) would otherwise be struck through.
pub fn escape_tildes(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    let mut in_fence = false;
    for line in text.split_inclusive('\n') {
        if line.trim_start().starts_with("```") {
            in_fence = !in_fence;
            out += line;
            continue;
        }
        if in_fence {
            out += line;
            continue;
        }
        let mut in_code = false;
        for ch in line.chars() {
            match ch {
                '`' => {
                    in_code = !in_code;
                    out.push(ch);
                }
                '~' if !in_code => out += "&#126;",
                _ => out.push(ch),
            }
        }
    }
    out
}

/// The command-line protocol: `supports <renderer>` answers by exit code; otherwise read
/// `[context, book]` JSON on stdin and write the processed book as JSON on stdout.
pub fn run_protocol(
    args: &[String],
    registry: &'static crate::section::Registry,
) -> anyhow::Result<std::process::ExitCode> {
    use std::process::ExitCode;
    if let [cmd, renderer] = args
        && cmd == "supports"
    {
        let yes = Preprocessor {
            registry,
            stamp_root: None,
            own: Vec::new(),
        }
        .supports_renderer(renderer)?;
        return Ok(if yes {
            ExitCode::SUCCESS
        } else {
            ExitCode::FAILURE
        });
    }
    if !args.is_empty() {
        anyhow::bail!("usage: rlbook preprocess [supports <renderer>]");
    }
    let mut input = Vec::new();
    std::io::stdin()
        .read_to_end(&mut input)
        .context("reading the book from stdin")?;
    let out = process_json(&input, registry)?;
    let mut stdout = std::io::stdout().lock();
    stdout
        .write_all(&out)
        .context("writing the book to stdout")?;
    stdout.flush().context("writing the book to stdout")?;
    Ok(ExitCode::SUCCESS)
}

/// One round of the protocol on bytes: `[context, book]` in, the processed book out.
pub fn process_json(
    input: &[u8],
    registry: &'static crate::section::Registry,
) -> anyhow::Result<Vec<u8>> {
    let (ctx, book) = mdbook_preprocessor::parse_input(input)?;
    let book = Preprocessor {
        registry,
        stamp_root: None,
        own: Vec::new(),
    }
    .run(&ctx, book)?;
    Ok(serde_json::to_vec(&book)?)
}

#[cfg(test)]
mod tests {
    use super::escape_tildes;

    #[test]
    fn rust_listings_lose_their_common_indentation_only() {
        let page = "a\n```rust\n    fn f() {\n\n        x\n    }\n```\n  b\n```text\n  t\n```\n";
        assert_eq!(
            super::dedent_rust_blocks(page),
            "a\n```rust\nfn f() {\n\n    x\n}\n```\n  b\n```text\n  t\n```\n"
        );
    }

    #[test]
    fn tildes_are_escaped_outside_code_only() {
        assert_eq!(escape_tildes("a ~8 and ~10"), "a &#126;8 and &#126;10");
        assert_eq!(escape_tildes("`a~b` ~"), "`a~b` &#126;");
        assert_eq!(
            escape_tildes("```\nx ~ y\n```\n~"),
            "```\nx ~ y\n```\n&#126;"
        );
    }
}
