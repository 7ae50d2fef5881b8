//! Pages the preprocessor makes rather than reads (the data files' and the source files'
//! pages), attached as sub-chapters of the page that lists them.
//!
//! mdBook's sidebar nests an entry, and folds it under its parent, by the depth of its section
//! number alone: a sub-chapter without a number is drawn as one more top-level entry, so every
//! page's sidebar would list all the generated pages. Each one is therefore numbered one level
//! below its parent (the book hides the numbers, `no-section-label`).

use mdbook_preprocessor::book::{BookItem, Chapter, SectionNumber};
use std::path::{Path, PathBuf};

/// One generated page: its sidebar name, its Markdown and its path in the book (`.md`).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Page {
    /// The entry's name in the sidebar and the page title.
    pub name: String,
    /// The page's Markdown, already complete (no later pass reads it).
    pub content: String,
    /// Where the page lives, relative to the book's root (`data/13.6.3/curves.csv.md`).
    pub path: PathBuf,
}

/// Gives the chapter at `path` the sub-chapters `pages`, in order, each numbered one level
/// below it; false when no chapter of `items` is at `path`.
pub fn attach(items: &mut [BookItem], path: &Path, pages: Vec<Page>) -> bool {
    let mut pages = Some(pages);
    attach_into(items, path, &mut pages);
    pages.is_none()
}

fn attach_into(items: &mut [BookItem], path: &Path, pages: &mut Option<Vec<Page>>) {
    for item in items {
        let BookItem::Chapter(ch) = item else {
            continue;
        };
        if ch.path.as_deref() == Some(path) {
            let mut parents = ch.parent_names.clone();
            parents.push(ch.name.clone());
            // A parent without a number (a prefix or suffix chapter) still nests its pages
            // one level down.
            let base: Vec<u32> = ch.number.as_ref().map_or(vec![0], |n| n.to_vec());
            let first = ch.sub_items.len() as u32;
            for (k, p) in pages.take().unwrap_or_default().into_iter().enumerate() {
                let mut sub = Chapter::new(&p.name, p.content, p.path, parents.clone());
                // Generated, not read from a file of the book's sources.
                sub.source_path = None;
                let mut number = base.clone();
                number.push(first + k as u32 + 1);
                sub.number = Some(SectionNumber::new(number));
                ch.sub_items.push(BookItem::Chapter(sub));
            }
            return;
        }
        attach_into(&mut ch.sub_items, path, pages);
        if pages.is_none() {
            return;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn chapter(name: &str, number: Option<Vec<u32>>) -> BookItem {
        let mut ch = Chapter::new(name, String::new(), format!("{name}.md"), Vec::new());
        ch.number = number.map(SectionNumber::new);
        BookItem::Chapter(ch)
    }

    fn page(name: &str) -> Page {
        Page {
            name: name.into(),
            content: format!("# {name}\n"),
            path: PathBuf::from(format!("data/{name}.md")),
        }
    }

    fn subs(item: &BookItem) -> Vec<(String, String, Vec<String>)> {
        let BookItem::Chapter(ch) = item else {
            panic!("not a chapter")
        };
        ch.sub_items
            .iter()
            .map(|s| match s {
                BookItem::Chapter(c) => (
                    c.name.clone(),
                    c.number
                        .as_ref()
                        .map(ToString::to_string)
                        .unwrap_or_default(),
                    c.parent_names.clone(),
                ),
                _ => panic!("not a chapter"),
            })
            .collect()
    }

    #[test]
    fn generated_pages_are_numbered_one_level_below_their_parent() {
        let mut items = vec![
            chapter("a", Some(vec![1])),
            chapter("data", Some(vec![24])),
            chapter("suffix", None),
        ];
        assert!(attach(
            &mut items,
            Path::new("data.md"),
            vec![page("x"), page("y")]
        ));
        assert_eq!(
            subs(&items[1]),
            vec![
                ("x".into(), "24.1.".into(), vec!["data".to_string()]),
                ("y".into(), "24.2.".into(), vec!["data".to_string()]),
            ]
        );
        assert!(attach(&mut items, Path::new("suffix.md"), vec![page("z")]));
        assert_eq!(subs(&items[2])[0].1, "0.1.");
        assert!(!attach(&mut items, Path::new("none.md"), vec![page("w")]));
        assert!(subs(&items[0]).is_empty());
    }
}
