//! `rlbook merge`: the shards that `rlbook run --shard` wrote, folded in seed order into the
//! results one `rlbook run` with the same settings writes, byte for byte.

use super::out::say;
use anyhow::{Context, Result, bail};
use rlbook::section::Registry;
use rlbook::section::shard::{self, Plan};
use std::path::{Path, PathBuf};

/// The ids of the experiments whose shards `dir` holds (`<id>.runs/shard.json`).
fn ids_in(dir: &Path) -> Result<Vec<String>> {
    let mut ids = Vec::new();
    for e in std::fs::read_dir(dir).with_context(|| format!("reading {}", dir.display()))? {
        let e = e.with_context(|| format!("reading {}", dir.display()))?;
        let name = e.file_name().to_string_lossy().to_string();
        if let Some(id) = name.strip_suffix(shard::STORE_SUFFIX)
            && e.path().join(shard::MANIFEST_FILE).is_file()
        {
            ids.push(id.to_string());
        }
    }
    Ok(ids)
}

/// Merges the shards in `dirs` into `out`: every experiment found is folded first, and only
/// when all of them are sound is anything written.
pub fn merge(registry: &Registry, dirs: &[PathBuf], out: &Path) -> Result<()> {
    let mut ids = Vec::new();
    for d in dirs {
        let found = ids_in(d)?;
        if found.is_empty() {
            bail!(
                "{} holds no shards (no <id>{}/{} in it); nothing written",
                d.display(),
                shard::STORE_SUFFIX,
                shard::MANIFEST_FILE
            );
        }
        ids.extend(found);
    }
    let mut list = Vec::new();
    for r in registry.sections {
        if ids.iter().any(|i| i == r.id) {
            list.push(r);
        }
    }
    for id in &ids {
        registry.find(id)?;
    }
    super::kept::ensure_contract(&list, registry.sections, "merge")?;
    let plan = Plan::Merge(dirs.to_vec());
    let mut reports = Vec::new();
    for r in &list {
        rlbook::report::ensure_writable(out, r.id)
            .with_context(|| format!("writing results of {}", r.id))?;
        let records = r.records.expect("ensure_contract was called");
        let outcome = records(&Default::default(), &plan)
            .with_context(|| format!("merging the shards of {}", r.id))?;
        let report = outcome
            .report
            .with_context(|| format!("{}: the merge made no report", r.id))?;
        let report = r
            .with_derived(report)
            .with_context(|| format!("reproduction {}", r.id))?;
        reports.push((r.id, outcome.asked, report));
    }
    for (id, runs, report) in reports {
        let dir = rlbook::report::write(&report, out)
            .with_context(|| format!("writing results of {id}"))?;
        say!(
            "{id:>16}  {runs} runs from {} shards -> {}",
            dirs.len(),
            dir.display()
        );
    }
    Ok(())
}
