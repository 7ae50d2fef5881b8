//! The layering the architecture promises: the section contract (`src/section`) and everything
//! else in `src/` sit below the reproductions. Nothing in `src/` outside its two roots names the
//! reproductions or a section's module; the binary's `main` hands the registry in, and tests
//! take it from `rlbook::reproductions`.

use std::path::{Path, PathBuf};

fn sources(dir: &Path, out: &mut Vec<PathBuf>) {
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            sources(&p, out);
        } else if p.extension().is_some_and(|x| x == "rs") {
            out.push(p);
        }
    }
}

/// The lines of `text` that name the reproductions: a path through the module, or a section
/// module's name. A file's unit tests (from its first `#[cfg(test)]` on) may use the registry.
fn naming_lines(text: &str) -> Vec<(usize, &str)> {
    text.lines()
        .take_while(|l| l.trim() != "#[cfg(test)]")
        .enumerate()
        .filter(|(_, l)| {
            l.contains("reproductions::") || {
                let b = l.as_bytes();
                (0..b.len().saturating_sub(4)).any(|i| {
                    &b[i..i + 4] == b"s13_" && (i == 0 || !b[i - 1].is_ascii_alphanumeric())
                })
            }
        })
        .map(|(i, l)| (i + 1, l))
        .collect()
}

#[test]
fn nothing_in_src_names_the_reproductions() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut files = Vec::new();
    sources(&root.join("src"), &mut files);
    let roots = [root.join("src/lib.rs"), root.join("src/main.rs")];
    let mut found = Vec::new();
    for f in files.iter().filter(|f| !roots.contains(f)) {
        let text = std::fs::read_to_string(f).unwrap();
        for (line, l) in naming_lines(&text) {
            found.push(format!("{}:{line}: {}", f.display(), l.trim()));
        }
    }
    assert!(found.len() < files.len(), "the scan read nothing");
    assert!(
        found.is_empty(),
        "src/ names the reproductions:\n{}",
        found.join("\n")
    );
}

#[test]
fn the_scan_sees_a_path_a_module_name_and_skips_unit_tests() {
    let text = "use crate::reproductions::REGISTRY;\nlet x = s13_09_2_safety::run;\n\
                let ok = \"pass13_x\";\n#[cfg(test)]\nuse crate::reproductions::find;\n";
    let lines: Vec<usize> = naming_lines(text).into_iter().map(|(i, _)| i).collect();
    assert_eq!(lines, [1, 2]);
}
