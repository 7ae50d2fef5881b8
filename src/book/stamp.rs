//! The version stamp at the foot of every page: the commit the book was built from, that
//! commit's date and the Rust compiler on the machine. It depends only on the repository and
//! the toolchain, not on the clock, so `rlbook book` and plain `mdbook build` (which run the
//! same preprocessor) still write identical pages.

use std::path::Path;
use std::process::Command;

/// The stamp's HTML for a book whose sources are under `dir` (inside the repository).
pub fn stamp(dir: &Path) -> String {
    let git = output(
        Command::new("git")
            .arg("-C")
            .arg(dir)
            .args(["log", "-1", "--format=%h %cs"]),
    );
    let (commit, date) = git
        .as_deref()
        .and_then(|s| s.split_once(' '))
        .map_or(("unknown".into(), "unknown".into()), |(c, d)| {
            (c.to_string(), d.to_string())
        });
    let rustc = output(Command::new("rustc").arg("--version"))
        .and_then(|v| v.split_whitespace().nth(1).map(str::to_string))
        .unwrap_or_else(|| "unknown".into());
    render(&commit, &date, &rustc)
}

/// The stamp for the given commit, date and rustc version.
pub fn render(commit: &str, date: &str, rustc: &str) -> String {
    format!(
        "<footer class=\"rlbook-stamp\">Built from commit <code>{commit}</code> of {date}, \
         rustc {rustc}.</footer>"
    )
}

fn output(cmd: &mut Command) -> Option<String> {
    let out = cmd.output().ok()?;
    out.status
        .success()
        .then(|| String::from_utf8_lossy(&out.stdout).trim().to_string())
        .filter(|s| !s.is_empty())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_stamp_names_the_commit_its_date_and_rustc() {
        let s = stamp(Path::new(env!("CARGO_MANIFEST_DIR")));
        assert!(s.starts_with("<footer class=\"rlbook-stamp\">Built from commit <code>"));
        assert!(
            !s.contains("unknown"),
            "git and rustc are on every build machine: {s}"
        );
        assert_eq!(
            render("abc1234", "2026-01-02", "1.90.0"),
            "<footer class=\"rlbook-stamp\">Built from commit <code>abc1234</code> of \
             2026-01-02, rustc 1.90.0.</footer>"
        );
    }
}
