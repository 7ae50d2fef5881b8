//! Writing a [`Report`] to disk so that a failed, interrupted or concurrent run never leaves a
//! half-written results directory: everything goes into a staging directory beside the target,
//! which then replaces the old one in one step ([`crate::fsx`]).

use super::Report;
use crate::fsx::{self, DirLock};
use crate::{Error, Result};
use std::fs;
use std::path::{Path, PathBuf};

/// Writes `report` into `<out>/<report.id>/`, replacing what was there. Returns that directory.
///
/// A directory already at `<out>/<id>` is replaced only if it is an earlier result of the same
/// reproduction (its `summary.json` names the id) or empty; anything else is left alone and
/// reported as an error.
pub fn write(report: &Report, out: &Path) -> Result<PathBuf> {
    let lock = DirLock::acquire(out)?;
    recover_legacy(out, &report.id)?;
    let target = out.join(&report.id);
    ensure_replaceable(&target, &report.id)?;
    let staged = lock.stage_dir(&report.id)?;
    write_into(report, staged.path())?;
    lock.replace_dir(staged)
}

/// Rewrites `values.json`, `claims.json` and the derived figures in the existing results
/// directory `dir`, each file whole or not at all, holding the directory's lock.
pub fn write_derived(derived: &crate::results::Derived, dir: &Path) -> Result<()> {
    let id = dir
        .file_name()
        .map(|f| f.to_string_lossy().to_string())
        .unwrap_or_default();
    let lock = DirLock::acquire(dir)?;
    lock.write_file(
        crate::results::VALUES_FILE,
        &pretty_json(&derived.values, &id, "values")?,
    )?;
    lock.write_file(
        crate::results::CLAIMS_FILE,
        &pretty_json(&derived.claims, &id, "claims")?,
    )?;
    for f in &derived.figures {
        lock.write_file(&format!("{}.svg", f.name), f.svg.as_bytes())?;
    }
    Ok(())
}

/// Fails unless `target` is absent, an empty directory, or an earlier result of `id`.
fn ensure_replaceable(target: &Path, id: &str) -> Result<()> {
    let Ok(meta) = fs::symlink_metadata(target) else {
        return Ok(());
    };
    let refuse = |why: &str| {
        Err(Error::io(
            target,
            std::io::Error::new(
                std::io::ErrorKind::AlreadyExists,
                format!(
                    "{why}; rlbook replaces only its own results (move it away or choose another --out)"
                ),
            ),
        ))
    };
    if !meta.is_dir() {
        return refuse("exists and is not a directory");
    }
    let empty = fs::read_dir(target)
        .map_err(|e| Error::io(target, e))?
        .next()
        .is_none();
    if empty {
        return Ok(());
    }
    let summary = fs::read_to_string(target.join("summary.json")).unwrap_or_default();
    let ours = serde_json::from_str::<serde_json::Value>(&summary)
        .ok()
        .is_some_and(|v| v["id"] == id);
    if ours {
        Ok(())
    } else {
        refuse(&format!("holds files but no summary.json of {id}"))
    }
}

/// Earlier versions of rlbook staged into `.staging-<id>-XXXXXX` and moved the old copy to
/// `.old-<id>-<pid>`, and a kill left them behind; they are cleaned up here like
/// [`fsx::DirLock`]'s own leftovers (the old copy goes back if `<id>` is missing).
fn recover_legacy(out: &Path, id: &str) -> Result<()> {
    let staging = format!(".staging-{id}-");
    let old = format!(".old-{id}-");
    let entries = fs::read_dir(out).map_err(|e| Error::io(out, e))?;
    let mut names: Vec<String> = entries
        .filter_map(|e| e.ok())
        .filter(|e| e.file_type().is_ok_and(|t| t.is_dir()))
        .filter_map(|e| e.file_name().into_string().ok())
        .collect();
    names.sort();
    for n in names {
        let path = out.join(&n);
        let is_staging = n
            .strip_prefix(&staging)
            .is_some_and(|r| r.len() == 6 && r.chars().all(|c| c.is_ascii_alphanumeric()));
        let is_old = n
            .strip_prefix(&old)
            .is_some_and(|r| !r.is_empty() && r.chars().all(|c| c.is_ascii_digit()));
        if is_old && !out.join(id).exists() {
            fs::rename(&path, out.join(id)).map_err(|e| Error::io(&path, e))?;
        } else if is_staging || is_old {
            fs::remove_dir_all(&path).map_err(|e| Error::io(&path, e))?;
        }
    }
    Ok(())
}

/// Writes the files of `report` into the existing directory `dir`, each synced to disk (the
/// directory as a whole is not atomic: [`write`] stages into one).
pub fn write_into(report: &Report, dir: &Path) -> Result<()> {
    let put = |name: &str, bytes: &[u8]| fsx::write_synced(&dir.join(name), bytes);
    let mut summary = serde_json::to_string_pretty(&report.summary())
        .map_err(|e| Error::format(format!("{}/summary.json", report.id), e))?;
    summary.push('\n');
    put("summary.json", summary.as_bytes())?;
    put(
        crate::results::VALUES_FILE,
        &pretty_json(&report.values, &report.id, "values")?,
    )?;
    put(
        crate::results::CLAIMS_FILE,
        &pretty_json(&report.claims, &report.id, "claims")?,
    )?;
    for t in &report.tables {
        if let Some(spool) = t.spool() {
            // The spool already holds the file's text, header first.
            fsx::write_synced_from(&dir.join(format!("{}.csv", t.name)), spool.reader()?)?;
            continue;
        }
        let mut w = csv::Writer::from_writer(Vec::new());
        let ctx = || format!("{}/{}.csv", report.id, t.name);
        w.write_record(&t.columns)
            .map_err(|e| Error::format(ctx(), e))?;
        for row in &t.rows {
            w.write_record(row.iter().map(|c| c.to_csv()))
                .map_err(|e| Error::format(ctx(), e))?;
        }
        let bytes = w.into_inner().map_err(|e| Error::format(ctx(), e))?;
        put(&format!("{}.csv", t.name), &bytes)?;
    }
    for (name, text) in &report.texts {
        put(name, text.as_bytes())?;
    }
    for f in report.figures.iter().chain(&report.derived_figures) {
        put(&format!("{}.svg", f.name), f.svg.as_bytes())?;
    }
    Ok(())
}

fn pretty_json(v: &impl serde::Serialize, id: &str, what: &str) -> Result<Vec<u8>> {
    let mut text = serde_json::to_string_pretty(v)
        .map_err(|e| Error::format(format!("{id}/{what}.json"), e))?;
    text.push('\n');
    Ok(text.into_bytes())
}
