//! The results' CSV files as pages of the book: one generated page per file, at
//! `data/<id>/<file>.csv.html`, showing its columns and first rows as a table with a link to
//! download the whole file; and the list of them, which replaces [`TAG`] on the "Data files"
//! page. A figure's "Data:" link opens the file's page ([`view_link`]), so a reader sees the
//! numbers in the browser instead of a download. The peer tools' committed CSV files (served
//! under [`PEERS_DIR`]), which figures draw beside ours, get pages too, under `data/peers/`.

use super::generated::Page;
use mdbook_preprocessor::book::BookItem;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// The tag replaced by the list of data files; the page holding it gets the files' pages as
/// its sub-chapters.
pub const TAG: &str = "{{#data-files}}";

/// How many rows a file's page shows; the rest are in the download.
pub const PREVIEW_ROWS: usize = 100;

/// Where the peer tools' committed results are served in the book's sources: the book serves
/// the repository's `tools/` under `code/tools/`.
pub const PEERS_DIR: &str = "code/tools/peers/results";

/// The group of the peer tools' files, in place of a section id in their pages' paths
/// (`data/peers/<file>.csv.html`); no section id is a word.
const PEERS: &str = "peers";

/// The page of the data file `path`, named as figures name their data (`results/<id>/<file>.csv`
/// or [`PEERS_DIR`]`/<file>.csv`, from the book's source directory), as a link from a page at
/// the book's root; `None` for a file that is not one of those CSV files.
pub fn view_link(path: &str) -> Option<String> {
    let (group, file) = match path
        .strip_prefix(PEERS_DIR)
        .and_then(|r| r.strip_prefix('/'))
    {
        Some(file) => (PEERS, file),
        None => path.strip_prefix("results/")?.split_once('/')?,
    };
    (!file.contains('/') && file.ends_with(".csv")).then(|| format!("data/{group}/{file}.html"))
}

/// One CSV file the book shows as a page: of section `group`'s results, or of the peer tools'
/// ([`PEERS`]).
#[derive(Debug, Clone, PartialEq, Eq)]
struct DataFile {
    group: String,
    file: String,
}

impl DataFile {
    /// Where the file is, from the book's source directory.
    fn source(&self) -> String {
        if self.group == PEERS {
            format!("{PEERS_DIR}/{}", self.file)
        } else {
            format!("results/{}/{}", self.group, self.file)
        }
    }
}

/// The `*.csv` files of `dir`, by name (none for a directory that is not there).
fn csv_names(dir: &Path) -> Vec<String> {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return Vec::new();
    };
    let mut files: Vec<String> = entries
        .filter_map(|e| e.ok())
        // Anything but a directory is listed, so a FIFO or a socket named like a CSV is
        // refused by its page, naming it, rather than left out of the book unsaid.
        .filter(|e| e.file_type().is_ok_and(|t| !t.is_dir()))
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|f| f.ends_with(".csv"))
        .collect();
    files.sort();
    files
}

/// Every `results/<id>/*.csv` of the sections `ids` under the book's source directory `src`,
/// in the ids' order, files by name; then the peer tools' CSV files.
fn data_files(src: &Path, ids: &[&str]) -> Vec<DataFile> {
    let groups = ids
        .iter()
        .map(|id| (id.to_string(), src.join("results").join(id)))
        .chain([(PEERS.to_string(), src.join(PEERS_DIR))]);
    let mut out = Vec::new();
    for (group, dir) in groups {
        out.extend(csv_names(&dir).into_iter().map(|file| DataFile {
            group: group.clone(),
            file,
        }));
    }
    out
}

/// The list that replaces [`TAG`]: a line per section, its files linked to their pages, then
/// a line of the peer tools' files.
pub fn list(src: &Path, ids: &[&str]) -> String {
    let files = data_files(src, ids);
    let mut out = String::new();
    let peers = format!(
        "the peer tools (`{}`)",
        PEERS_DIR.trim_start_matches("code/")
    );
    for (group, label) in ids
        .iter()
        .map(|id| (*id, id.to_string()))
        .chain([(PEERS, peers)])
    {
        let links: Vec<String> = files
            .iter()
            .filter(|f| f.group == group)
            .map(|f| format!("[`{}`](data/{group}/{}.md)", f.file, f.file))
            .collect();
        if !links.is_empty() {
            let _ = writeln!(out, "- **{label}**: {}", links.join(", "));
        }
    }
    out
}

/// A CSV cell as a Markdown table cell: the characters that would end the cell or start markup
/// escaped.
fn cell(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    for c in text.chars() {
        match c {
            '|' => out += "\\|",
            '<' => out += "&lt;",
            '>' => out += "&gt;",
            '&' => out += "&amp;",
            '*' | '_' | '`' | '$' | '~' | '[' | ']' | '\\' => {
                out.push('\\');
                out.push(c);
            }
            '\n' | '\r' => out.push(' '),
            _ => out.push(c),
        }
    }
    out
}

/// The page of one CSV file (under the book's source directory `src`): where it is, how many
/// rows it has, and its first [`PREVIEW_ROWS`] rows as a table.
fn page(src: &Path, f: &DataFile) -> Result<String, String> {
    let source = f.source();
    let path = src.join(&source);
    let fail = |e: &dyn std::fmt::Display| format!("{source}: {e}");
    // Read through the regular-file check: csv's `from_path` would wait forever on a FIFO.
    let text = crate::fsx::read_regular(&path).map_err(|e| fail(&e))?;
    let mut reader = csv::ReaderBuilder::new()
        .has_headers(true)
        .from_reader(text.as_bytes());
    let header: Vec<String> = reader
        .headers()
        .map_err(|e| fail(&e))?
        .iter()
        .map(cell)
        .collect();
    let mut rows = Vec::new();
    let mut total = 0usize;
    for record in reader.records() {
        let record = record.map_err(|e| fail(&e))?;
        if rows.len() < PREVIEW_ROWS {
            rows.push(record.iter().map(cell).collect::<Vec<_>>());
        }
        total += 1;
    }
    let shown = if total > rows.len() {
        format!("the first {} of its {total} rows", rows.len())
    } else {
        format!("all {total} rows")
    };
    let (title, origin) = if f.group == PEERS {
        let dir = PEERS_DIR.trim_start_matches("code/");
        (
            format!("{} of the peer tools", f.file),
            format!("A peer tool's script in `tools/peers/` wrote this file into `{dir}/`."),
        )
    } else {
        let id = &f.group;
        (
            format!("{} of {id}", f.file),
            format!("Section [{id}](../../{id}.md) wrote this file into `results/{id}/`."),
        )
    };
    let mut out = format!("# {title}\n\n");
    let _ = writeln!(
        out,
        "{origin} Below are its {} columns and {shown}. [Download the whole file](../../{source}) \
         (CSV, {} bytes).\n",
        header.len(),
        std::fs::metadata(&path).map(|m| m.len()).unwrap_or(0),
    );
    let _ = writeln!(out, "| {} |", header.join(" | "));
    let _ = writeln!(out, "|{}", "---|".repeat(header.len()));
    for row in rows {
        let _ = writeln!(out, "| {} |", row.join(" | "));
    }
    Ok(out)
}

/// Gives the chapter at `path` (the one that held [`TAG`]) a generated page per data file of
/// the sections `ids` and of the peer tools, under the book's source directory `src`, each
/// ending with the build's `stamp` like every other page.
pub fn attach(
    items: &mut [BookItem],
    path: &Path,
    src: &Path,
    ids: &[&str],
    stamp: &str,
) -> Result<(), String> {
    let pages = data_files(src, ids)
        .into_iter()
        .map(|f| {
            Ok(Page {
                name: format!("{} {}", f.group, f.file),
                content: format!("{}\n{stamp}\n", page(src, &f)?),
                path: PathBuf::from(format!("data/{}/{}.md", f.group, f.file)),
            })
        })
        .collect::<Result<Vec<_>, String>>()?;
    super::generated::attach(items, path, pages);
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use mdbook_preprocessor::book::Chapter;

    #[test]
    fn a_sections_csv_links_to_its_page_and_nothing_else_does() {
        assert_eq!(
            view_link("results/13.6.3/curves.csv").as_deref(),
            Some("data/13.6.3/curves.csv.html")
        );
        assert_eq!(view_link("results/13.6.3/values.json"), None);
        assert_eq!(view_link("results/perf/x/y.csv"), None);
        assert_eq!(view_link("peers/a.csv"), None);
    }

    #[test]
    fn a_peer_tools_csv_links_to_its_page_under_data_peers() {
        assert_eq!(
            view_link("code/tools/peers/results/ppo_sb3_progress.csv").as_deref(),
            Some("data/peers/ppo_sb3_progress.csv.html")
        );
        assert_eq!(
            view_link("code/tools/peers/results/side_by_side.json"),
            None
        );
        assert_eq!(view_link("code/tools/peers/results/old/a.csv"), None);
        let dir = tempfile::tempdir().unwrap();
        let peers = dir.path().join(PEERS_DIR);
        std::fs::create_dir_all(&peers).unwrap();
        std::fs::write(peers.join("p.csv"), "seed,x\n0,1\n").unwrap();
        std::fs::write(peers.join("p.json"), "{}").unwrap();
        let files = data_files(dir.path(), &["9.9"]);
        assert_eq!(
            files,
            vec![DataFile {
                group: "peers".into(),
                file: "p.csv".into()
            }]
        );
        let p = page(dir.path(), &files[0]).unwrap();
        assert!(p.starts_with("# p.csv of the peer tools\n"), "{p}");
        assert!(p.contains("(../../code/tools/peers/results/p.csv)"), "{p}");
        assert!(p.contains("| 0 | 1 |"), "{p}");
        assert_eq!(
            list(dir.path(), &["9.9"]),
            "- **the peer tools (`tools/peers/results`)**: [`p.csv`](data/peers/p.csv.md)\n"
        );
    }

    #[test]
    fn a_page_shows_the_first_rows_and_counts_them_all() {
        let dir = tempfile::tempdir().unwrap();
        std::fs::create_dir_all(dir.path().join("results/9.9")).unwrap();
        let mut text = String::from("a,b|c\n");
        for i in 0..PREVIEW_ROWS + 5 {
            text += &format!("{i},\"x*{i}\"\n");
        }
        std::fs::write(dir.path().join("results/9.9/t.csv"), &text).unwrap();
        std::fs::write(dir.path().join("results/9.9/values.json"), "[]").unwrap();
        let files = data_files(dir.path(), &["9.9", "none"]);
        assert_eq!(
            files,
            vec![DataFile {
                group: "9.9".into(),
                file: "t.csv".into()
            }]
        );
        let p = page(dir.path(), &files[0]).unwrap();
        assert!(p.contains(&format!(
            "the first {PREVIEW_ROWS} of its {} rows",
            PREVIEW_ROWS + 5
        )));
        assert!(p.contains("| a | b\\|c |"), "{p}");
        assert!(p.contains("| 0 | x\\*0 |"));
        assert!(!p.contains(&format!("| {PREVIEW_ROWS} |")));
        assert!(p.contains("(../../results/9.9/t.csv)"));
        assert_eq!(
            list(dir.path(), &["9.9"]),
            "- **9.9**: [`t.csv`](data/9.9/t.csv.md)\n"
        );
    }

    #[test]
    fn the_pages_nest_under_the_data_page_so_the_sidebar_folds_them() {
        let dir = tempfile::tempdir().unwrap();
        std::fs::create_dir_all(dir.path().join("results/9.9")).unwrap();
        std::fs::write(dir.path().join("results/9.9/t.csv"), "a\n1\n").unwrap();
        std::fs::write(dir.path().join("results/9.9/values.json"), "[]").unwrap();
        let mut data = Chapter::new("Data files", String::new(), "data.md", Vec::new());
        data.number = Some(mdbook_preprocessor::book::SectionNumber::new(vec![24]));
        let mut items = vec![BookItem::Chapter(data)];
        attach(&mut items, Path::new("data.md"), dir.path(), &["9.9"], "").unwrap();
        let BookItem::Chapter(data) = &items[0] else {
            unreachable!()
        };
        let BookItem::Chapter(page) = &data.sub_items[0] else {
            panic!("no page attached")
        };
        // mdBook nests (and folds) a sidebar entry by its number's depth alone.
        assert_eq!(
            page.number.as_ref().map(ToString::to_string).as_deref(),
            Some("24.1.")
        );
        assert_eq!(page.path.as_deref(), Some(Path::new("data/9.9/t.csv.md")));
    }
}
