//! The `{{#regenerate <id>}}` tag: the command that makes section `<id>`'s results as the book
//! shows them, so a page's "Regenerate" line never names another run than the one beside it.

use crate::section::Reproduction;
use std::path::Path;

/// `cargo run --release -- run <id>` as inline code, with `--seed B` when the results record
/// a base seed other than 0, `--seeds N` when they ran another seed count than the chapter's
/// settings, and a `--set NAME=VALUE` for every other field of the recorded config that is not
/// the chapter's (read from `<results>/<id>/summary.json`).
pub fn command(results: &Path, r: &Reproduction) -> Result<String, String> {
    let path = results.join(r.id).join("summary.json");
    let text = crate::fsx::read_regular(&path).map_err(|e| format!("{}: {e}", path.display()))?;
    let summary =
        crate::report::strict_json::parse(&text).map_err(|e| format!("{}: {e}", path.display()))?;
    let scalars = &summary["scalars"];
    let mut cmd = format!("cargo run --release -- run {}", r.id);
    if let Some(base) = scalars["run"]["base_seed"].as_u64()
        && base != 0
    {
        cmd += &format!(" --seed {base}");
    }
    if let Some(counts) = r.seed_count {
        let n = (counts.recorded)(&scalars["config"]).map_err(|e| e.to_string())?;
        if n != (counts.default)().map_err(|e| e.to_string())? {
            cmd += &format!(" --seeds {n}");
        }
        for (name, value) in (counts.changed)(&scalars["config"]).map_err(|e| e.to_string())? {
            cmd += &format!(" --set {}", shell_word(&format!("{name}={value}")));
        }
    }
    Ok(format!("`{cmd}`"))
}

/// `word` as one word of a POSIX shell: as it is when it holds only characters no shell treats
/// specially, else in single quotes.
fn shell_word(word: &str) -> String {
    let plain = |c: char| c.is_ascii_alphanumeric() || "_-.,=+:@%/".contains(c);
    if !word.is_empty() && word.chars().all(plain) {
        word.to_string()
    } else {
        format!("'{}'", word.replace('\'', "'\\''"))
    }
}

#[cfg(test)]
mod tests {
    use super::command;

    /// Section `id`'s committed summary.
    fn summary_of(id: &str) -> serde_json::Value {
        let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("results");
        let text = std::fs::read_to_string(root.join(id).join("summary.json")).unwrap();
        serde_json::from_str(&text).unwrap()
    }

    /// A results directory holding `summary` as section `id`'s.
    fn results_of(id: &str, summary: &serde_json::Value) -> tempfile::TempDir {
        let dir = tempfile::tempdir().unwrap();
        std::fs::create_dir(dir.path().join(id)).unwrap();
        std::fs::write(
            dir.path().join(id).join("summary.json"),
            serde_json::to_string(summary).unwrap(),
        )
        .unwrap();
        dir
    }

    /// Section 13.9.1's committed summary with its base seed and seed count (`runs`) changed.
    fn results_with(base: u64, runs: Option<u64>) -> tempfile::TempDir {
        let mut summary = summary_of("13.9.1");
        summary["scalars"]["run"]["base_seed"] = base.into();
        if let Some(n) = runs {
            summary["scalars"]["config"]["runs"] = n.into();
        }
        results_of("13.9.1", &summary)
    }

    #[test]
    fn the_committed_results_are_the_chapters_settings_and_need_no_set() {
        let results = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("results");
        for r in crate::reproductions::REGISTRY {
            let cmd = command(&results, r).unwrap();
            assert!(!cmd.contains("--set"), "{cmd}");
        }
    }

    #[test]
    fn the_command_names_the_seed_count_and_settings_the_results_ran() {
        let r = crate::reproductions::find("13.9.1").unwrap();
        let plain = results_with(0, None);
        assert_eq!(
            command(plain.path(), r).unwrap(),
            "`cargo run --release -- run 13.9.1`"
        );
        let other = results_with(7, Some(50));
        assert_eq!(
            command(other.path(), r).unwrap(),
            "`cargo run --release -- run 13.9.1 --seed 7 --seeds 50`"
        );
        let mut summary = summary_of("13.6.3");
        summary["scalars"]["config"]["episodes"] = 60.into();
        summary["scalars"]["config"]["seeds"] = 2.into();
        summary["scalars"]["config"]["alpha"] = 0.25.into();
        let set = results_of("13.6.3", &summary);
        let r = crate::reproductions::find("13.6.3").unwrap();
        assert_eq!(
            command(set.path(), r).unwrap(),
            "`cargo run --release -- run 13.6.3 --seeds 2 --set alpha=0.25 --set episodes=60`"
        );
        let mut summary = summary_of("13.9.1");
        summary["scalars"]["config"]["means"] = serde_json::json!([0.5, 0.25]);
        let list = results_of("13.9.1", &summary);
        let r = crate::reproductions::find("13.9.1").unwrap();
        assert_eq!(
            command(list.path(), r).unwrap(),
            "`cargo run --release -- run 13.9.1 --set 'means=[0.5,0.25]'`"
        );
        let missing = tempfile::tempdir().unwrap();
        assert!(
            command(missing.path(), r)
                .unwrap_err()
                .contains("summary.json")
        );
    }
}
