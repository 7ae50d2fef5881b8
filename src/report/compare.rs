//! Comparing a fresh results directory with the committed one, for `rlbook check`.

use crate::{Error, Result};
use std::collections::BTreeSet;
use std::fs;
use std::path::{Path, PathBuf};

/// One way in which two results trees differ.
#[derive(Debug, Clone, PartialEq)]
pub enum Difference {
    /// The file exists in the expected tree but the fresh run did not write it.
    Missing(PathBuf),
    /// The fresh run wrote a file that the expected tree lacks.
    Extra(PathBuf),
    /// Both have the file and its bytes differ; `details` names the first differing values.
    Changed {
        /// Path relative to the tree roots.
        file: PathBuf,
        /// Up to a few lines such as `line 7, column value: 0.5 != 0.25`.
        details: Vec<String>,
    },
}

impl std::fmt::Display for Difference {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Difference::Missing(p) => write!(f, "missing in fresh run: {}", p.display()),
            Difference::Extra(p) => write!(f, "not in expected results: {}", p.display()),
            Difference::Changed { file, details } => {
                write!(f, "differs: {}", file.display())?;
                for d in details {
                    write!(f, "\n    {d}")?;
                }
                Ok(())
            }
        }
    }
}

fn files_under(root: &Path) -> Result<BTreeSet<PathBuf>> {
    let mut out = BTreeSet::new();
    let mut stack = vec![PathBuf::new()];
    while let Some(rel) = stack.pop() {
        let dir = root.join(&rel);
        for entry in fs::read_dir(&dir).map_err(|e| Error::io(&dir, e))? {
            let entry = entry.map_err(|e| Error::io(&dir, e))?;
            let name = entry.file_name();
            if name.to_string_lossy().starts_with('.') {
                continue;
            }
            let child = rel.join(&name);
            if entry.path().is_dir() {
                stack.push(child);
            } else {
                out.insert(child);
            }
        }
    }
    Ok(out)
}

const MAX_DETAILS: usize = 5;

fn describe_change(file: &Path, expected: &str, actual: &str) -> Vec<String> {
    let is_csv = file.extension().is_some_and(|e| e == "csv");
    let header: Vec<&str> = if is_csv {
        expected.lines().next().unwrap_or("").split(',').collect()
    } else {
        Vec::new()
    };
    let mut details = Vec::new();
    let (el, al): (Vec<&str>, Vec<&str>) = (expected.lines().collect(), actual.lines().collect());
    for (i, (e, a)) in el.iter().zip(&al).enumerate() {
        if e == a {
            continue;
        }
        if is_csv && i > 0 {
            for (c, (ev, av)) in e.split(',').zip(a.split(',')).enumerate() {
                if ev != av {
                    let col = header.get(c).copied().unwrap_or("?");
                    details.push(format!(
                        "line {}, column {col}: expected {ev}, got {av}",
                        i + 1
                    ));
                }
            }
        } else {
            details.push(format!(
                "line {}: expected `{}`, got `{}`",
                i + 1,
                e.trim(),
                a.trim()
            ));
        }
        if details.len() >= MAX_DETAILS {
            details.truncate(MAX_DETAILS);
            details.push("…".to_string());
            return details;
        }
    }
    if el.len() != al.len() {
        details.push(format!("expected {} lines, got {}", el.len(), al.len()));
    }
    if details.is_empty() {
        details.push("bytes differ (line endings or trailing bytes)".to_string());
    }
    details
}

/// Every difference between the trees `expected` and `actual`, restricted to the reproduction
/// directories named in `ids` (other directories under `expected` are ignored).
pub fn compare_dirs(expected: &Path, actual: &Path, ids: &[&str]) -> Result<Vec<Difference>> {
    let mut diffs = Vec::new();
    for id in ids {
        let (e_root, a_root) = (expected.join(id), actual.join(id));
        let e_files = if e_root.is_dir() {
            files_under(&e_root)?
        } else {
            BTreeSet::new()
        };
        let a_files = if a_root.is_dir() {
            files_under(&a_root)?
        } else {
            BTreeSet::new()
        };
        for f in e_files.difference(&a_files) {
            diffs.push(Difference::Missing(Path::new(id).join(f)));
        }
        for f in a_files.difference(&e_files) {
            diffs.push(Difference::Extra(Path::new(id).join(f)));
        }
        for f in e_files.intersection(&a_files) {
            let (ep, ap) = (e_root.join(f), a_root.join(f));
            // A FIFO on either side would block the read forever, under check's lock.
            let eb = crate::fsx::read_regular_bytes(&ep).map_err(|e| Error::io(&ep, e))?;
            let ab = crate::fsx::read_regular_bytes(&ap).map_err(|e| Error::io(&ap, e))?;
            if eb != ab {
                let details = describe_change(
                    f,
                    &String::from_utf8_lossy(&eb),
                    &String::from_utf8_lossy(&ab),
                );
                diffs.push(Difference::Changed {
                    file: Path::new(id).join(f),
                    details,
                });
            }
        }
    }
    Ok(diffs)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_the_changed_csv_cell() {
        let d = describe_change(Path::new("a.csv"), "x,y\n1,2\n3,4\n", "x,y\n1,2\n3,5\n");
        assert_eq!(d, vec!["line 3, column y: expected 4, got 5".to_string()]);
    }

    #[test]
    fn finds_missing_extra_and_changed_files() {
        let (e, a) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
        for root in [e.path(), a.path()] {
            fs::create_dir_all(root.join("1")).unwrap();
            fs::write(root.join("1/same.txt"), "s").unwrap();
        }
        fs::write(e.path().join("1/gone.txt"), "g").unwrap();
        fs::write(a.path().join("1/new.txt"), "n").unwrap();
        fs::write(e.path().join("1/c.txt"), "old").unwrap();
        fs::write(a.path().join("1/c.txt"), "new").unwrap();
        let d = compare_dirs(e.path(), a.path(), &["1"]).unwrap();
        assert_eq!(d.len(), 3);
        assert!(matches!(&d[0], Difference::Missing(p) if p.ends_with("gone.txt")));
        assert!(matches!(&d[1], Difference::Extra(p) if p.ends_with("new.txt")));
        assert!(matches!(&d[2], Difference::Changed { file, .. } if file.ends_with("c.txt")));
    }
}
