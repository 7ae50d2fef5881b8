//! The typed results reader: one reproduction's output, read either from the [`Report`] a run
//! just produced or from its directory under `results/`, through the same accessors. A
//! section's values and claims are derived from this view, so deriving them after the run from
//! the committed files gives exactly what the run wrote (a float cell is the shortest
//! round-trip text in both cases).

use crate::report::Report;
use crate::report::claims::Claim;
use crate::report::values::Value;
use crate::{Error, Result};
use serde_json::Value as Json;
use std::collections::BTreeMap;
use std::path::Path;

/// File name of a reproduction's values.
pub const VALUES_FILE: &str = "values.json";
/// File name of a reproduction's claims.
pub const CLAIMS_FILE: &str = "claims.json";

/// One CSV table as text cells, with typed column accessors.
#[derive(Debug, Clone, PartialEq)]
pub struct CsvTable {
    /// File stem.
    pub name: String,
    /// Header.
    pub columns: Vec<String>,
    /// Rows of cells as written in the CSV.
    pub rows: Vec<Vec<String>>,
}

impl CsvTable {
    fn column(&self, col: &str) -> Result<usize> {
        self.columns.iter().position(|c| c == col).ok_or_else(|| {
            Error::format(
                format!("{}.csv", self.name),
                format!("no column {col:?} (columns: {})", self.columns.join(", ")),
            )
        })
    }

    /// Every cell of `col` as f64.
    pub fn f64s(&self, col: &str) -> Result<Vec<f64>> {
        let j = self.column(col)?;
        self.rows
            .iter()
            .enumerate()
            .map(|(i, r)| {
                r[j].parse::<f64>().map_err(|e| {
                    Error::format(format!("{}.csv row {} column {col}", self.name, i + 1), e)
                })
            })
            .collect()
    }

    /// Every cell of `col` as a flag (`true`/`false`).
    pub fn bools(&self, col: &str) -> Result<Vec<bool>> {
        let j = self.column(col)?;
        self.rows
            .iter()
            .enumerate()
            .map(|(i, r)| match r[j].as_str() {
                "true" => Ok(true),
                "false" => Ok(false),
                other => Err(Error::format(
                    format!("{}.csv row {} column {col}", self.name, i + 1),
                    format!("{other:?} is not a flag"),
                )),
            })
            .collect()
    }

    /// Every cell of `col` as text.
    pub fn strs(&self, col: &str) -> Result<Vec<&str>> {
        let j = self.column(col)?;
        Ok(self.rows.iter().map(|r| r[j].as_str()).collect())
    }

    /// `col` split into runs of consecutive rows with the same `key` (e.g. one series per seed,
    /// in the table's order).
    pub fn f64s_by(&self, key: &str, col: &str) -> Result<Vec<Vec<f64>>> {
        let (keys, ys) = (self.strs(key)?, self.f64s(col)?);
        let mut out: Vec<(&str, Vec<f64>)> = Vec::new();
        for (k, y) in keys.into_iter().zip(ys) {
            match out.last_mut() {
                Some((last, xs)) if *last == k => xs.push(y),
                _ => out.push((k, vec![y])),
            }
        }
        Ok(out.into_iter().map(|(_, xs)| xs).collect())
    }

    /// `col` of the rows whose `key` is `a`, and of those whose `key` is `b`: one per-seed column
    /// for two variants that a page compares.
    pub fn f64s_pair(
        &self,
        key: &str,
        (a, b): (&str, &str),
        col: &str,
    ) -> Result<(Vec<f64>, Vec<f64>)> {
        Ok((
            self.filter(key, a)?.f64s(col)?,
            self.filter(key, b)?.f64s(col)?,
        ))
    }

    /// The rows whose `col` equals `value`, as a table of their own.
    pub fn filter(&self, col: &str, value: &str) -> Result<CsvTable> {
        let j = self.column(col)?;
        Ok(CsvTable {
            name: self.name.clone(),
            columns: self.columns.clone(),
            rows: self
                .rows
                .iter()
                .filter(|r| r[j] == value)
                .cloned()
                .collect(),
        })
    }
}

/// One reproduction's results: the summary's named results and every CSV table.
#[derive(Debug, Clone, PartialEq)]
pub struct Section {
    /// The reproduction id.
    pub id: String,
    /// `summary.json`'s `scalars`.
    pub scalars: BTreeMap<String, Json>,
    /// Tables by file stem.
    pub tables: BTreeMap<String, CsvTable>,
}

impl Section {
    /// The view of a report that a run just produced.
    pub fn of(report: &Report) -> Section {
        let tables = report
            .tables
            .iter()
            .map(|t| {
                (
                    t.name.clone(),
                    CsvTable {
                        name: t.name.clone(),
                        columns: t.columns.clone(),
                        rows: t
                            .rows
                            .iter()
                            .map(|r| r.iter().map(|c| c.to_csv()).collect())
                            .collect(),
                    },
                )
            })
            .collect();
        Section {
            id: report.id.clone(),
            scalars: report.scalars.clone(),
            tables,
        }
    }

    /// Reads `<results>/<id>/`: its summary and every CSV it lists.
    pub fn load(results: &Path, id: &str) -> Result<Section> {
        let dir = results.join(id);
        let path = dir.join("summary.json");
        let text = std::fs::read_to_string(&path).map_err(|e| Error::io(&path, e))?;
        let summary: Json = serde_json::from_str(&text)
            .map_err(|e| Error::format(path.display().to_string(), e))?;
        let scalars: BTreeMap<String, Json> = summary
            .get("scalars")
            .and_then(Json::as_object)
            .map(|m| m.iter().map(|(k, v)| (k.clone(), v.clone())).collect())
            .unwrap_or_default();
        let mut tables = BTreeMap::new();
        for file in summary
            .get("files")
            .and_then(Json::as_array)
            .into_iter()
            .flatten()
            .filter_map(Json::as_str)
            .filter(|f| f.ends_with(".csv"))
        {
            let p = dir.join(file);
            let mut r = csv::Reader::from_path(&p)
                .map_err(|e| Error::format(p.display().to_string(), e))?;
            let columns: Vec<String> = r
                .headers()
                .map_err(|e| Error::format(p.display().to_string(), e))?
                .iter()
                .map(str::to_string)
                .collect();
            let mut rows = Vec::new();
            for rec in r.records() {
                let rec = rec.map_err(|e| Error::format(p.display().to_string(), e))?;
                rows.push(rec.iter().map(str::to_string).collect());
            }
            let name = file.trim_end_matches(".csv").to_string();
            tables.insert(
                name.clone(),
                CsvTable {
                    name,
                    columns,
                    rows,
                },
            );
        }
        Ok(Section {
            id: id.to_string(),
            scalars,
            tables,
        })
    }

    /// The table `name`.
    pub fn table(&self, name: &str) -> Result<&CsvTable> {
        self.tables.get(name).ok_or_else(|| {
            Error::format(
                format!("results of {}", self.id),
                format!("no table {name}.csv"),
            )
        })
    }

    /// The number at `path` (dot-separated keys) inside the summary's named results.
    pub fn number(&self, path: &str) -> Result<f64> {
        self.json(path)?.as_f64().ok_or_else(|| {
            Error::format(
                format!("summary of {}", self.id),
                format!("{path} is not a number"),
            )
        })
    }

    /// The JSON at `path` (dot-separated keys) inside the summary's named results.
    pub fn json(&self, path: &str) -> Result<&Json> {
        let mut keys = path.split('.');
        let first = keys.next().unwrap_or_default();
        let mut v = self.scalars.get(first);
        for k in keys {
            v = v.and_then(|x| x.get(k));
        }
        v.ok_or_else(|| {
            Error::format(
                format!("summary of {}", self.id),
                format!("no named result {path}"),
            )
        })
    }

    /// The settings the run used (`summary.json`'s `config`), flattened into values named
    /// `config.<field>`, shown with as many decimals as they have.
    pub fn config_values(&self) -> Vec<Value> {
        let mut out = Vec::new();
        if let Some(Json::Object(cfg)) = self.scalars.get("config") {
            flatten_config("config", cfg, &mut out);
        }
        out
    }
}

fn flatten_config(prefix: &str, map: &serde_json::Map<String, Json>, out: &mut Vec<Value>) {
    for (k, v) in map {
        let name = format!("{prefix}.{k}");
        match v {
            Json::Number(n) => {
                let x = n.as_f64().unwrap_or(f64::NAN);
                // Decimals of the shortest round-trip text: 0.5 shows as 0.5, 1e-4 as 0.0001.
                let digits = if n.is_f64() {
                    let s = format!("{x}");
                    s.split_once('.').map_or(0, |(_, f)| f.len()) as u8
                } else {
                    0
                };
                out.push(Value::number(&name, x, "", "setting", digits));
            }
            Json::Object(m) => flatten_config(&name, m, out),
            _ => {}
        }
    }
}

/// What a section derives from its results: the values a page may quote, the claims it may
/// make and the figures drawn from them.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Derived {
    /// Named values, settings first.
    pub values: Vec<Value>,
    /// Decided claims.
    pub claims: Vec<Claim>,
    /// Figures drawn from the results (performance profiles), one `<name>.svg` each.
    pub figures: Vec<crate::report::Figure>,
}

/// Reads `<results>/<id>/values.json`.
pub fn load_values(results: &Path, id: &str) -> Result<Vec<Value>> {
    load_json(&results.join(id).join(VALUES_FILE))
}

/// Reads `<results>/<id>/claims.json`.
pub fn load_claims(results: &Path, id: &str) -> Result<Vec<Claim>> {
    load_json(&results.join(id).join(CLAIMS_FILE))
}

fn load_json<T: serde::de::DeserializeOwned>(path: &Path) -> Result<T> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
    serde_json::from_str(&text).map_err(|e| Error::format(path.display().to_string(), e))
}

#[cfg(test)]
mod tests {
    use super::CsvTable;

    #[test]
    fn columns_split_into_consecutive_runs_of_a_key() {
        let t = CsvTable {
            name: "t".into(),
            columns: vec!["seed".into(), "y".into()],
            rows: [("0", "1"), ("0", "2"), ("1", "3"), ("0", "4")]
                .iter()
                .map(|(a, b)| vec![a.to_string(), b.to_string()])
                .collect(),
        };
        let runs = t.f64s_by("seed", "y").unwrap();
        assert_eq!(runs, vec![vec![1.0, 2.0], vec![3.0], vec![4.0]]);
        assert!(t.f64s_by("nope", "y").is_err());
        let (zeros, ones) = t.f64s_pair("seed", ("0", "1"), "y").unwrap();
        assert_eq!((zeros, ones), (vec![1.0, 2.0, 4.0], vec![3.0]));
    }
}
