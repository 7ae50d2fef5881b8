//! The typed results reader: one reproduction's output, read either from the [`Report`] a run
//! just produced or from its directory under `results/`, through the same accessors. A
//! section's values and claims are derived from this view, so deriving them after the run from
//! the committed files gives exactly what the run wrote (a float cell is the shortest
//! round-trip text in both cases).

use crate::report::Report;
use crate::report::claims::Claim;
use crate::report::spool::CsvSpool;
use crate::report::values::Value;
use crate::{Error, Result};
use serde_json::Value as Json;
use std::collections::BTreeMap;
use std::path::Path;
use std::sync::{Arc, OnceLock};

mod runs;

/// File name of a reproduction's values.
pub const VALUES_FILE: &str = "values.json";
/// File name of a reproduction's claims.
pub const CLAIMS_FILE: &str = "claims.json";

/// One CSV table as text cells, with typed column accessors.
///
/// A table read from disk, or from an in-memory table of a report, holds its rows in
/// [`CsvTable::rows`]. The view of a spooled table of a report (see [`crate::report::spool`])
/// holds none: its accessors read the spool's file each time, so a derivation holds only the
/// columns it asks for. Use [`CsvTable::len`] rather than `rows.len()` for a table that may be
/// spooled.
#[derive(Debug, Clone)]
pub struct CsvTable {
    /// File stem.
    pub name: String,
    /// Header.
    pub columns: Vec<String>,
    /// Rows of cells as written in the CSV (none for the view of a spooled table).
    pub rows: Vec<Vec<String>>,
    spooled: Option<Spooled>,
}

/// The rows of a spooled table that a view keeps: those whose cell in column `.0` is `.1` for
/// every filter, and the text columns [`CsvTable::strs`] has read.
#[derive(Debug, Clone)]
struct Spooled {
    spool: Arc<CsvSpool>,
    keep: Vec<(usize, String)>,
    text: Vec<OnceLock<std::result::Result<Vec<String>, String>>>,
}

/// The cells of one row, however the table holds it.
enum Row<'a> {
    Held(&'a [String]),
    Read(&'a csv::StringRecord),
}

impl Row<'_> {
    fn get(&self, j: usize) -> &str {
        match self {
            Row::Held(r) => r[j].as_str(),
            Row::Read(r) => r.get(j).unwrap_or_default(),
        }
    }
}

impl CsvTable {
    /// A table holding `rows`.
    pub fn new(name: &str, columns: Vec<String>, rows: Vec<Vec<String>>) -> CsvTable {
        CsvTable {
            name: name.to_string(),
            columns,
            rows,
            spooled: None,
        }
    }

    /// The view of a spooled table.
    fn of_spool(name: &str, columns: Vec<String>, spool: Arc<CsvSpool>) -> CsvTable {
        let text = columns.iter().map(|_| OnceLock::new()).collect();
        CsvTable {
            name: name.to_string(),
            columns,
            rows: Vec::new(),
            spooled: Some(Spooled {
                spool,
                keep: Vec::new(),
                text,
            }),
        }
    }

    fn column(&self, col: &str) -> Result<usize> {
        self.columns.iter().position(|c| c == col).ok_or_else(|| {
            Error::format(
                format!("{}.csv", self.name),
                format!("no column {col:?} (columns: {})", self.columns.join(", ")),
            )
        })
    }

    /// Calls `f(i, row)` for every row in order, `i` counting from 0.
    fn scan(&self, mut f: impl FnMut(usize, Row<'_>) -> Result<()>) -> Result<()> {
        let Some(sp) = &self.spooled else {
            for (i, r) in self.rows.iter().enumerate() {
                f(i, Row::Held(r))?;
            }
            return Ok(());
        };
        let mut reader = sp.spool.records()?;
        let mut rec = csv::StringRecord::new();
        let mut i = 0;
        let ctx = || format!("{}.csv", self.name);
        while reader
            .read_record(&mut rec)
            .map_err(|e| Error::format(ctx(), e))?
        {
            if sp.keep.iter().all(|(j, v)| rec.get(*j) == Some(v.as_str())) {
                f(i, Row::Read(&rec))?;
                i += 1;
            }
        }
        Ok(())
    }

    /// The number of rows.
    pub fn len(&self) -> usize {
        match &self.spooled {
            None => self.rows.len(),
            Some(sp) if sp.keep.is_empty() => sp.spool.rows(),
            Some(_) => {
                let mut n = 0;
                // A spool that cannot be read has no rows to count; every accessor reports
                // the error.
                let _ = self.scan(|_, _| {
                    n += 1;
                    Ok(())
                });
                n
            }
        }
    }

    /// Whether the table has no rows.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Every row as text cells (read into memory for a spooled table).
    pub fn all_rows(&self) -> Result<Vec<Vec<String>>> {
        if self.spooled.is_none() {
            return Ok(self.rows.clone());
        }
        let mut out = Vec::new();
        let width = self.columns.len();
        self.scan(|_, r| {
            out.push((0..width).map(|j| r.get(j).to_string()).collect());
            Ok(())
        })?;
        Ok(out)
    }

    /// Every cell of `col` as f64.
    pub fn f64s(&self, col: &str) -> Result<Vec<f64>> {
        let j = self.column(col)?;
        let mut out = Vec::new();
        self.scan(|i, r| {
            out.push(r.get(j).parse::<f64>().map_err(|e| {
                Error::format(format!("{}.csv row {} column {col}", self.name, i + 1), e)
            })?);
            Ok(())
        })?;
        Ok(out)
    }

    /// Every cell of `col` as a flag (`true`/`false`).
    pub fn bools(&self, col: &str) -> Result<Vec<bool>> {
        let j = self.column(col)?;
        let mut out = Vec::new();
        self.scan(|i, r| {
            out.push(match r.get(j) {
                "true" => true,
                "false" => false,
                other => {
                    return Err(Error::format(
                        format!("{}.csv row {} column {col}", self.name, i + 1),
                        format!("{other:?} is not a flag"),
                    ));
                }
            });
            Ok(())
        })?;
        Ok(out)
    }

    /// Every cell of `col` as text (a spooled table's column is read once and kept).
    pub fn strs(&self, col: &str) -> Result<Vec<&str>> {
        let j = self.column(col)?;
        let Some(sp) = &self.spooled else {
            return Ok(self.rows.iter().map(|r| r[j].as_str()).collect());
        };
        let cells = sp.text[j].get_or_init(|| {
            let mut out = Vec::new();
            self.scan(|_, r| {
                out.push(r.get(j).to_string());
                Ok(())
            })
            .map(|()| out)
            .map_err(|e| e.to_string())
        });
        match cells {
            Ok(v) => Ok(v.iter().map(String::as_str).collect()),
            Err(why) => Err(Error::format(format!("{}.csv", self.name), why)),
        }
    }

    /// `col` split into runs of consecutive rows with the same `key` (e.g. one series per seed,
    /// in the table's order).
    pub fn f64s_by(&self, key: &str, col: &str) -> Result<Vec<Vec<f64>>> {
        let (k, j) = (self.column(key)?, self.column(col)?);
        let mut out: Vec<Vec<f64>> = Vec::new();
        let mut last: Option<String> = None;
        self.scan(|i, r| {
            let y = r.get(j).parse::<f64>().map_err(|e| {
                Error::format(format!("{}.csv row {} column {col}", self.name, i + 1), e)
            })?;
            match (&last, out.last_mut()) {
                (Some(l), Some(xs)) if l == r.get(k) => xs.push(y),
                _ => {
                    last = Some(r.get(k).to_string());
                    out.push(vec![y]);
                }
            }
            Ok(())
        })?;
        Ok(out)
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
        if let Some(sp) = &self.spooled {
            let mut view = CsvTable::of_spool(&self.name, self.columns.clone(), sp.spool.clone());
            if let Some(v) = view.spooled.as_mut() {
                v.keep = sp.keep.clone();
                v.keep.push((j, value.to_string()));
            }
            return Ok(view);
        }
        Ok(CsvTable::new(
            &self.name,
            self.columns.clone(),
            self.rows
                .iter()
                .filter(|r| r[j] == value)
                .cloned()
                .collect(),
        ))
    }
}

/// Two tables are equal when they have the same name, columns and rows, however held.
impl PartialEq for CsvTable {
    fn eq(&self, other: &Self) -> bool {
        (&self.name, &self.columns) == (&other.name, &other.columns)
            && matches!((self.all_rows(), other.all_rows()), (Ok(a), Ok(b)) if a == b)
    }
}

/// The ending of the text files a [`Section`] holds.
const TEXT: &str = ".txt";

/// One reproduction's results: the summary's named results, every CSV table and every text
/// file.
#[derive(Debug, Clone, PartialEq)]
pub struct Section {
    /// The reproduction id.
    pub id: String,
    /// `summary.json`'s `scalars`.
    pub scalars: BTreeMap<String, Json>,
    /// Tables by file stem.
    pub tables: BTreeMap<String, CsvTable>,
    /// Text files by file name (`trace.txt`): those of the files ending in `.txt`, what a
    /// page includes verbatim and a derivation may check as shown.
    pub texts: BTreeMap<String, String>,
}

impl Section {
    /// The view of a report that a run just produced.
    pub fn of(report: &Report) -> Section {
        let tables = report
            .tables
            .iter()
            .map(|t| {
                let view = match t.spool() {
                    Some(spool) => CsvTable::of_spool(&t.name, t.columns.clone(), spool.clone()),
                    None => CsvTable::new(
                        &t.name,
                        t.columns.clone(),
                        t.rows
                            .iter()
                            .map(|r| r.iter().map(|c| c.to_csv()).collect())
                            .collect(),
                    ),
                };
                (t.name.clone(), view)
            })
            .collect();
        let texts = report
            .texts
            .iter()
            .filter(|(f, _)| f.ends_with(TEXT))
            .cloned()
            .collect();
        Section {
            id: report.id.clone(),
            scalars: report.scalars.clone(),
            tables,
            texts,
        }
    }

    /// Reads `<results>/<id>/`: its summary and every CSV it lists, all of one run (it holds
    /// the results directory's [`crate::fsx::ReadLock`] while it reads, so a run writing the
    /// section waits; a caller that derives from it and writes back holds one across both).
    pub fn load(results: &Path, id: &str) -> Result<Section> {
        let _one_generation = crate::fsx::ReadLock::acquire(results)?;
        let dir = results.join(id);
        let path = dir.join("summary.json");
        let text = crate::fsx::read_regular(&path).map_err(|e| Error::io(&path, e))?;
        let summary: Json = crate::report::strict_json::parse(&text)
            .map_err(|e| Error::format(path.display().to_string(), e))?;
        runs::each_seed_once(&path.display().to_string(), &summary)?;
        let scalars: BTreeMap<String, Json> = summary
            .get("scalars")
            .and_then(Json::as_object)
            .map(|m| m.iter().map(|(k, v)| (k.clone(), v.clone())).collect())
            .unwrap_or_default();
        let mut tables = BTreeMap::new();
        let mut texts = BTreeMap::new();
        for file in summary
            .get("files")
            .and_then(Json::as_array)
            .into_iter()
            .flatten()
            .filter_map(Json::as_str)
            .filter(|f| f.ends_with(".csv") || f.ends_with(TEXT))
        {
            let p = dir.join(file);
            // A name from the data must stay inside the section's directory.
            let plain = Path::new(file).components().count() == 1
                && matches!(
                    Path::new(file).components().next(),
                    Some(std::path::Component::Normal(_))
                );
            if !plain {
                return Err(Error::format(
                    path.display().to_string(),
                    format!("`files` names {file:?}, which is not a file of this directory"),
                ));
            }
            let text = crate::fsx::read_regular(&p).map_err(|e| Error::io(&p, e))?;
            if file.ends_with(TEXT) {
                texts.insert(file.to_string(), text);
                continue;
            }
            let mut r = csv::Reader::from_reader(text.as_bytes());
            let columns: Vec<String> = r
                .headers()
                .map_err(|e| Error::format(p.display().to_string(), e))?
                .iter()
                .map(str::to_string)
                .collect();
            let mut rows: Vec<Vec<String>> = Vec::new();
            for rec in r.records() {
                let rec = rec.map_err(|e| Error::format(p.display().to_string(), e))?;
                rows.push(rec.iter().map(str::to_string).collect());
            }
            runs::each_row_once(&p.display().to_string(), &columns, &rows)?;
            let name = file.trim_end_matches(".csv").to_string();
            tables.insert(name.clone(), CsvTable::new(&name, columns, rows));
        }
        Ok(Section {
            id: id.to_string(),
            scalars,
            tables,
            texts,
        })
    }

    /// The text file `file` (one ending in `.txt`), as written.
    pub fn text(&self, file: &str) -> Result<&str> {
        self.texts.get(file).map(String::as_str).ok_or_else(|| {
            Error::format(
                format!("results of {}", self.id),
                format!("no text file {file}"),
            )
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

/// Reads `<results>/<id>/values.json`; a name that appears twice is an error (a tag could
/// quote either).
pub fn load_values(results: &Path, id: &str) -> Result<Vec<Value>> {
    let path = results.join(id).join(VALUES_FILE);
    let values: Vec<Value> = load_json(&path)?;
    once_each(&path, "value", values.iter().map(|v| v.name.as_str()))?;
    Ok(values)
}

/// Reads `<results>/<id>/claims.json`; an id that appears twice is an error.
pub fn load_claims(results: &Path, id: &str) -> Result<Vec<Claim>> {
    let path = results.join(id).join(CLAIMS_FILE);
    let claims: Vec<Claim> = load_json(&path)?;
    once_each(&path, "claim", claims.iter().map(|c| c.id.as_str()))?;
    Ok(claims)
}

/// Fails, naming the first repeat, unless every name in `names` is different.
fn once_each<'a>(path: &Path, what: &str, names: impl Iterator<Item = &'a str>) -> Result<()> {
    let mut seen = std::collections::BTreeSet::new();
    for n in names {
        if !seen.insert(n) {
            return Err(Error::format(
                path.display().to_string(),
                format!("{what} `{n}` appears more than once"),
            ));
        }
    }
    Ok(())
}

/// `path` parsed as JSON into `T`; an object that repeats a key is an error naming the key.
fn load_json<T: serde::de::DeserializeOwned>(path: &Path) -> Result<T> {
    let text = crate::fsx::read_regular(path).map_err(|e| Error::io(path, e))?;
    let ctx = |e: serde_json::Error| Error::format(path.display().to_string(), e);
    let value = crate::report::strict_json::parse(&text).map_err(ctx)?;
    serde_json::from_value(value).map_err(ctx)
}

/// The path of one committed peer result, `what` naming it for the error when it is absent.
/// The derivations run from the repository root (`rlbook claims`, the tests); the checkout this
/// crate was built from is the fallback, so a run started elsewhere still finds the files.
pub fn peer_results_file(file: &str, what: &str) -> crate::Result<std::path::PathBuf> {
    let candidates = [
        std::path::Path::new(crate::pages::PEER_RESULTS).join(file),
        std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join(crate::pages::PEER_RESULTS)
            .join(file),
    ];
    candidates.into_iter().find(|p| p.is_file()).ok_or_else(|| {
        crate::Error::format(
            format!("{}/{file}", crate::pages::PEER_RESULTS),
            format!("missing: {what}"),
        )
    })
}

/// A whole CSV file as a [`crate::results::CsvTable`] of text cells.
pub fn read_csv_table(path: &std::path::Path) -> crate::Result<crate::results::CsvTable> {
    let ctx = || path.display().to_string();
    // Through the regular-file check: csv's `from_path` would wait forever on a FIFO.
    let text = crate::fsx::read_regular(path).map_err(|e| crate::Error::io(path, e))?;
    let mut rdr = csv::Reader::from_reader(text.as_bytes());
    let columns: Vec<String> = rdr
        .headers()
        .map_err(|e| crate::Error::format(ctx(), e))?
        .iter()
        .map(str::to_string)
        .collect();
    let mut rows: Vec<Vec<String>> = Vec::new();
    for rec in rdr.records() {
        let rec = rec.map_err(|e| crate::Error::format(ctx(), e))?;
        rows.push(rec.iter().map(str::to_string).collect());
    }
    runs::each_row_once(&ctx(), &columns, &rows)?;
    Ok(crate::results::CsvTable::new(
        &path
            .file_stem()
            .map_or_else(String::new, |f| f.to_string_lossy().to_string()),
        columns,
        rows,
    ))
}

#[cfg(test)]
mod tests {
    use super::CsvTable;

    /// The peers' CSVs (read by the PPO page) go through the regular-file check: a FIFO there
    /// is refused at once, where csv's own open waited for a writer forever.
    #[cfg(unix)]
    #[test]
    fn a_fifo_where_a_csv_table_belongs_is_refused_at_once() {
        let tmp = tempfile::tempdir().unwrap();
        let p = tmp.path().join("t.csv");
        rustix::fs::mkfifoat(rustix::fs::CWD, &p, rustix::fs::Mode::from_raw_mode(0o600)).unwrap();
        let (tx, rx) = std::sync::mpsc::channel();
        let q = p.clone();
        std::thread::spawn(move || tx.send(super::read_csv_table(&q).map(|_| ())));
        let got = rx
            .recv_timeout(std::time::Duration::from_secs(10))
            .expect("read_csv_table still waiting on a FIFO after 10 s");
        let e = got.unwrap_err().to_string();
        assert!(
            e.contains("t.csv") && e.contains("not a regular file"),
            "{e}"
        );
    }

    #[test]
    fn a_value_name_given_twice_is_refused() {
        let tmp = tempfile::tempdir().unwrap();
        let dir = tmp.path().join("x");
        std::fs::create_dir(&dir).unwrap();
        let v = crate::report::values::Value::number("a", 1.0, "", "exact", 0);
        let one = serde_json::to_string(&vec![v.clone()]).unwrap();
        std::fs::write(dir.join(super::VALUES_FILE), &one).unwrap();
        assert_eq!(super::load_values(tmp.path(), "x").unwrap().len(), 1);
        let two = serde_json::to_string(&vec![v.clone(), v]).unwrap();
        std::fs::write(dir.join(super::VALUES_FILE), two).unwrap();
        let e = super::load_values(tmp.path(), "x").unwrap_err();
        assert!(
            e.to_string().contains("value `a` appears more than once"),
            "{e}"
        );
    }

    /// A summary's list of its tables is data: a name in it that leaves the section's
    /// directory (`..`, an absolute path, a subdirectory) is refused, not read.
    #[test]
    fn a_summary_naming_a_file_outside_its_directory_is_refused() {
        let tmp = tempfile::tempdir().unwrap();
        let dir = tmp.path().join("results/x");
        std::fs::create_dir_all(dir.join("sub")).unwrap();
        let table = "seed,y\n0,1\n";
        for f in [
            "outside.csv",
            "results/x/sub/inner.csv",
            "results/x/mine.csv",
        ] {
            std::fs::write(tmp.path().join(f), table).unwrap();
        }
        let outside = tmp.path().join("outside.csv");
        let results = tmp.path().join("results");
        for name in [
            "../../outside.csv",
            outside.to_str().unwrap(),
            "sub/inner.csv",
        ] {
            let summary = serde_json::json!({"id": "x", "files": ["mine.csv", name]});
            std::fs::write(dir.join("summary.json"), summary.to_string()).unwrap();
            let e = super::Section::load(&results, "x").unwrap_err().to_string();
            assert!(
                e.contains("which is not a file of this directory"),
                "{name}: {e}"
            );
        }
        let summary = serde_json::json!({"id": "x", "files": ["mine.csv"]});
        std::fs::write(dir.join("summary.json"), summary.to_string()).unwrap();
        assert!(super::Section::load(&results, "x").is_ok());
    }

    #[test]
    fn columns_split_into_consecutive_runs_of_a_key() {
        let t = CsvTable::new(
            "t",
            vec!["seed".into(), "y".into()],
            [("0", "1"), ("0", "2"), ("1", "3"), ("0", "4")]
                .iter()
                .map(|(a, b)| vec![a.to_string(), b.to_string()])
                .collect(),
        );
        let runs = t.f64s_by("seed", "y").unwrap();
        assert_eq!(runs, vec![vec![1.0, 2.0], vec![3.0], vec![4.0]]);
        assert!(t.f64s_by("nope", "y").is_err());
        let (zeros, ones) = t.f64s_pair("seed", ("0", "1"), "y").unwrap();
        assert_eq!((zeros, ones), (vec![1.0, 2.0, 4.0], vec![3.0]));
    }
}
