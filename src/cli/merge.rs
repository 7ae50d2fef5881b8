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

/// The merges that `dirs` ask for: `(setting, shard directories)`, one with no setting when
/// the directories hold shards themselves; for the directories of a sweep's tasks (which hold
/// one directory per setting, `NAME=V`, see `rlbook run --set`), one per setting found in any
/// of them, with the tasks' directories of that setting that exist (a task that never ran a
/// setting leaves its seeds missing, and the merge of that setting names them).
fn groups(dirs: &[PathBuf]) -> Result<Vec<(Option<String>, Vec<PathBuf>)>> {
    let mut flat = Vec::new();
    let mut settings = std::collections::BTreeSet::new();
    for d in dirs {
        if !ids_in(d)?.is_empty() {
            flat.push(d);
            continue;
        }
        let mut found = false;
        for e in std::fs::read_dir(d).with_context(|| format!("reading {}", d.display()))? {
            let e = e.with_context(|| format!("reading {}", d.display()))?;
            let name = e.file_name().to_string_lossy().to_string();
            if name.contains('=') && e.path().is_dir() && !ids_in(&e.path())?.is_empty() {
                settings.insert(name);
                found = true;
            }
        }
        if !found {
            bail!(
                "{} holds no shards (no <id>{}/{} in it, nor in a setting's directory NAME=V of a sweep); nothing written",
                d.display(),
                shard::STORE_SUFFIX,
                shard::MANIFEST_FILE
            );
        }
    }
    if !flat.is_empty() && !settings.is_empty() {
        bail!(
            "{} holds shards of one setting and {} those of a sweep: merge them separately; nothing written",
            flat[0].display(),
            dirs.iter()
                .find(|d| !flat.contains(d))
                .map_or(String::new(), |d| d.display().to_string())
        );
    }
    if settings.is_empty() {
        return Ok(vec![(None, dirs.to_vec())]);
    }
    Ok(settings
        .into_iter()
        .map(|name| {
            let of: Vec<PathBuf> = dirs
                .iter()
                .map(|d| d.join(&name))
                .filter(|d| d.is_dir())
                .collect();
            (Some(name), of)
        })
        .collect())
}

/// Merges the shards in `dirs` into `out` (for a sweep's tasks, each setting into
/// `out/NAME=V`): every experiment of every setting is folded first, and only when all of them
/// are sound is anything written.
pub fn merge(registry: &Registry, dirs: &[PathBuf], out: &Path) -> Result<()> {
    let mut folded = Vec::new();
    for (setting, dirs) in groups(dirs)? {
        let into = match &setting {
            Some(name) => out.join(name),
            None => out.to_path_buf(),
        };
        let reports = match &setting {
            Some(name) => {
                fold(registry, &dirs, &into).with_context(|| format!("setting {name}"))?
            }
            None => fold(registry, &dirs, &into)?,
        };
        folded.push((into, dirs.len(), reports));
    }
    for (into, shards, reports) in folded {
        for (id, runs, report) in reports {
            let dir = rlbook::report::write(&report, &into)
                .with_context(|| format!("writing results of {id}"))?;
            say!(
                "{id:>16}  {runs} runs from {shards} shards -> {}",
                dir.display()
            );
        }
    }
    Ok(())
}

/// The reports of every experiment whose shards `dirs` hold, to be written into `out`.
fn fold(
    registry: &Registry,
    dirs: &[PathBuf],
    out: &Path,
) -> Result<Vec<(&'static str, usize, rlbook::report::Report)>> {
    let mut ids = Vec::new();
    for d in dirs {
        ids.extend(ids_in(d)?);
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
    Ok(reports)
}
