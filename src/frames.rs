//! Results as polars DataFrames, and Parquet export (cargo feature `polars`).
//!
//! The default build writes CSV and JSON only; this module reads any results directory back as
//! DataFrames for analysis, and converts every CSV in it to Parquet.

use crate::{Error, Result};
use polars::prelude::*;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

fn csv_files(results: &Path) -> Result<Vec<PathBuf>> {
    let mut out = Vec::new();
    let rd = std::fs::read_dir(results).map_err(|e| Error::io(results, e))?;
    for entry in rd {
        let dir = entry.map_err(|e| Error::io(results, e))?.path();
        if !dir.is_dir()
            || dir
                .file_name()
                .is_some_and(|n| n.to_string_lossy().starts_with('.'))
        {
            continue;
        }
        for f in std::fs::read_dir(&dir).map_err(|e| Error::io(&dir, e))? {
            let p = f.map_err(|e| Error::io(&dir, e))?.path();
            if p.extension().is_some_and(|e| e == "csv") {
                out.push(p);
            }
        }
    }
    out.sort();
    Ok(out)
}

/// Reads one results CSV as a DataFrame.
pub fn read_csv(path: &Path) -> Result<DataFrame> {
    CsvReadOptions::default()
        .with_has_header(true)
        .try_into_reader_with_file_path(Some(path.to_path_buf()))
        .and_then(|r| r.finish())
        .map_err(|e| Error::format(path.display().to_string(), e))
}

/// Every CSV table under `results/<id>/`, keyed `"<id>/<table>"` (e.g. `13.5/policy_iteration`).
pub fn load_results(results: &Path) -> Result<BTreeMap<String, DataFrame>> {
    let mut out = BTreeMap::new();
    for p in csv_files(results)? {
        let id = p
            .parent()
            .and_then(|d| d.file_name())
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        let stem = p
            .file_stem()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        out.insert(format!("{id}/{stem}"), read_csv(&p)?);
    }
    Ok(out)
}

/// Writes `<table>.parquet` beside every CSV under `results`; returns the files written.
pub fn export_parquet(results: &Path) -> Result<Vec<PathBuf>> {
    let mut written = Vec::new();
    for p in csv_files(results)? {
        let mut df = read_csv(&p)?;
        let target = p.with_extension("parquet");
        // Whole or not at all, like every file rlbook writes.
        let mut bytes = Vec::new();
        ParquetWriter::new(&mut bytes)
            .finish(&mut df)
            .map_err(|e| Error::format(target.display().to_string(), e))?;
        written.push(crate::fsx::write_file_atomically(&target, &bytes)?);
    }
    Ok(written)
}
