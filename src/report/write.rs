//! Writing a [`Report`] to disk so that a failed or interrupted run never leaves a half-written
//! results directory: everything goes into a temporary directory beside the target, which then
//! replaces the old one by rename.

use super::Report;
use crate::{Error, Result};
use std::fs;
use std::path::{Path, PathBuf};

/// Writes `report` into `<out>/<report.id>/`, replacing what was there. Returns that directory.
pub fn write(report: &Report, out: &Path) -> Result<PathBuf> {
    fs::create_dir_all(out).map_err(|e| Error::io(out, e))?;
    let target = out.join(&report.id);
    let staging = tempfile::Builder::new()
        .prefix(&format!(".staging-{}-", report.id))
        .tempdir_in(out)
        .map_err(|e| Error::io(out, e))?;
    write_into(report, staging.path())?;
    let staged = staging.keep();
    // Move the old directory aside first: rename cannot replace a non-empty directory. The
    // window in which neither exists is two renames wide; the old copy is only deleted once the
    // new one is in place.
    let old = if target.exists() {
        let aside = out.join(format!(".old-{}-{}", report.id, std::process::id()));
        fs::rename(&target, &aside).map_err(|e| Error::io(&target, e))?;
        Some(aside)
    } else {
        None
    };
    if let Err(e) = fs::rename(&staged, &target) {
        if let Some(aside) = &old {
            let _ = fs::rename(aside, &target);
        }
        let _ = fs::remove_dir_all(&staged);
        return Err(Error::io(&target, e));
    }
    if let Some(aside) = old {
        fs::remove_dir_all(&aside).map_err(|e| Error::io(&aside, e))?;
    }
    Ok(target)
}

/// Rewrites `values.json` and `claims.json` in the existing results directory `dir`, each file
/// whole or not at all (a temporary file in the same directory, then a rename).
pub fn write_derived(derived: &crate::results::Derived, dir: &Path) -> Result<()> {
    let id = dir
        .file_name()
        .map(|f| f.to_string_lossy().to_string())
        .unwrap_or_default();
    for (name, bytes) in [
        (
            crate::results::VALUES_FILE,
            pretty_json(&derived.values, &id, "values")?,
        ),
        (
            crate::results::CLAIMS_FILE,
            pretty_json(&derived.claims, &id, "claims")?,
        ),
    ] {
        let target = dir.join(name);
        let mut tmp = tempfile::NamedTempFile::new_in(dir).map_err(|e| Error::io(dir, e))?;
        std::io::Write::write_all(&mut tmp, &bytes).map_err(|e| Error::io(&target, e))?;
        tmp.as_file()
            .sync_all()
            .map_err(|e| Error::io(&target, e))?;
        tmp.persist(&target)
            .map_err(|e| Error::io(&target, e.error))?;
    }
    Ok(())
}

/// Writes the files of `report` into the existing directory `dir` (no atomicity).
pub fn write_into(report: &Report, dir: &Path) -> Result<()> {
    let put = |name: &str, bytes: &[u8]| {
        let p = dir.join(name);
        fs::write(&p, bytes).map_err(|e| Error::io(p, e))
    };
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
    for f in &report.figures {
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
