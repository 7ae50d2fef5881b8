//! The `{{#regenerate <id>}}` tag: the command that makes section `<id>`'s results as the book
//! shows them, so a page's "Regenerate" line never names another run than the one beside it.

use crate::section::Reproduction;
use std::path::Path;

/// `cargo run --release -- run <id>` as inline code, with `--seed B` when the results record
/// a base seed other than 0 and `--seeds N` when they ran another seed count than the
/// chapter's settings (read from `<results>/<id>/summary.json`).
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
        if n != (counts.default)() {
            cmd += &format!(" --seeds {n}");
        }
    }
    Ok(format!("`{cmd}`"))
}

#[cfg(test)]
mod tests {
    use super::command;

    /// Section 13.9.1's committed summary with its base seed and seed count (`runs`) changed.
    fn results_with(base: u64, runs: Option<u64>) -> tempfile::TempDir {
        let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("results/13.9.1");
        let text = std::fs::read_to_string(root.join("summary.json")).unwrap();
        let mut summary: serde_json::Value = serde_json::from_str(&text).unwrap();
        summary["scalars"]["run"]["base_seed"] = base.into();
        if let Some(n) = runs {
            summary["scalars"]["config"]["runs"] = n.into();
        }
        let dir = tempfile::tempdir().unwrap();
        std::fs::create_dir(dir.path().join("13.9.1")).unwrap();
        std::fs::write(
            dir.path().join("13.9.1/summary.json"),
            serde_json::to_string(&summary).unwrap(),
        )
        .unwrap();
        dir
    }

    #[test]
    fn the_command_names_the_seed_and_count_the_results_ran() {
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
        let missing = tempfile::tempdir().unwrap();
        assert!(
            command(missing.path(), r)
                .unwrap_err()
                .contains("summary.json")
        );
    }
}
