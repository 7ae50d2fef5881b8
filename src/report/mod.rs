//! What a reproduction returns, and how it becomes files.
//!
//! A [`Report`] holds named scalars (the summary), tables (written as CSV), text files (such as
//! the chapter-style trace) and figures (SVG, already rendered). [`write`] puts a report under
//! `<out>/<id>/` atomically; [`compare`] tells whether two results directories agree.

pub mod cells;
pub mod claims;
pub mod compare;
pub mod npfmt;
pub mod plot;
pub mod series;
pub mod spool;
pub mod strict_json;
pub mod values;
mod write;

pub use write::{ensure_writable, write, write_derived, write_into};

use serde::Serialize;
use serde_json::Value;
use std::collections::BTreeMap;

/// One cell of a [`Table`].
#[derive(Debug, Clone, PartialEq)]
pub enum Cell {
    /// An integer (counts, indices, actions).
    Int(i64),
    /// An unsigned integer above `i64::MAX` (seeds use the whole `u64` range); smaller ones
    /// convert to [`Cell::Int`], which writes the same text.
    UInt(u64),
    /// A float, written with Rust's shortest round-trip representation (full precision).
    Float(f64),
    /// Text.
    Str(String),
    /// A flag, written `true`/`false`.
    Bool(bool),
}

impl Cell {
    /// The cell as it appears in the CSV file.
    pub fn to_csv(&self) -> String {
        match self {
            Cell::Int(i) => i.to_string(),
            Cell::UInt(u) => u.to_string(),
            Cell::Float(x) => format!("{x:?}"),
            Cell::Str(s) => s.clone(),
            Cell::Bool(b) => b.to_string(),
        }
    }
}

impl From<i64> for Cell {
    fn from(v: i64) -> Self {
        Cell::Int(v)
    }
}
impl From<u64> for Cell {
    fn from(v: u64) -> Self {
        i64::try_from(v).map_or(Cell::UInt(v), Cell::Int)
    }
}
impl From<usize> for Cell {
    fn from(v: usize) -> Self {
        Cell::from(v as u64)
    }
}
impl From<f64> for Cell {
    fn from(v: f64) -> Self {
        Cell::Float(v)
    }
}
impl From<&str> for Cell {
    fn from(v: &str) -> Self {
        Cell::Str(v.to_string())
    }
}
impl From<String> for Cell {
    fn from(v: String) -> Self {
        Cell::Str(v)
    }
}
impl From<bool> for Cell {
    fn from(v: bool) -> Self {
        Cell::Bool(v)
    }
}

/// A table written as `<name>.csv` with a header row.
///
/// An in-memory table ([`Table::new`]) holds its rows in [`Table::rows`]; a spooled one
/// ([`Table::spooled`]), for rows that grow with the number of seeds, appends each row to a
/// temporary file as CSV text and holds none in memory. Both write the same bytes.
#[derive(Debug)]
pub struct Table {
    /// File stem, e.g. `policy_iteration`.
    pub name: String,
    /// Column names, in order.
    pub columns: Vec<String>,
    /// The rows held in memory, each with one cell per column: all of an in-memory table's,
    /// none of a spooled table's (read those with [`Table::csv_rows`]).
    pub rows: Vec<Vec<Cell>>,
    spool: Option<std::sync::Arc<spool::CsvSpool>>,
}

impl Table {
    /// An empty table with the given columns.
    pub fn new(name: &str, columns: &[&str]) -> Self {
        Table {
            name: name.to_string(),
            columns: columns.iter().map(|c| c.to_string()).collect(),
            rows: Vec::new(),
            spool: None,
        }
    }

    /// An empty table whose rows go to a temporary file as they are pushed, so that memory
    /// does not grow with them (see [`spool`]).
    pub fn spooled(name: &str, columns: &[&str]) -> crate::Result<Self> {
        let mut t = Table::new(name, columns);
        t.spool = Some(std::sync::Arc::new(spool::CsvSpool::new(&t.columns)?));
        Ok(t)
    }

    /// Appends a row. Panics if its length differs from the number of columns, which is a bug
    /// in the reproduction that builds the table, not a user error.
    pub fn push(&mut self, row: Vec<Cell>) {
        assert_eq!(
            row.len(),
            self.columns.len(),
            "row width of table {}",
            self.name
        );
        match &mut self.spool {
            Some(s) => s.push(row.iter().map(Cell::to_csv)),
            None => self.rows.push(row),
        }
    }

    /// Appends the rows of `part`, a table with the same columns (both spooled, or both in
    /// memory), after this table's rows: for a table whose parts arrive in another order than
    /// the one it is written in.
    pub fn append(&mut self, part: Table) -> crate::Result<()> {
        assert_eq!(self.columns, part.columns, "columns of table {}", self.name);
        match (&self.spool, &part.spool) {
            (Some(a), Some(b)) => a.append_rows_of(b),
            (None, None) => {
                self.rows.extend(part.rows);
                Ok(())
            }
            _ => panic!("table {}: a spooled and an in-memory part", self.name),
        }
    }

    /// The number of rows.
    pub fn len(&self) -> usize {
        self.spool.as_ref().map_or(self.rows.len(), |s| s.rows())
    }

    /// Whether the table has no rows.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The spool of a spooled table (shared with the results views made of it).
    pub fn spool(&self) -> Option<&std::sync::Arc<spool::CsvSpool>> {
        self.spool.as_ref()
    }

    /// Every row as the text of its CSV cells (read back from the file for a spooled table).
    pub fn csv_rows(&self) -> crate::Result<Vec<Vec<String>>> {
        match &self.spool {
            None => Ok(self
                .rows
                .iter()
                .map(|r| r.iter().map(Cell::to_csv).collect())
                .collect()),
            Some(s) => s
                .records()?
                .records()
                .map(|r| {
                    r.map(|r| r.iter().map(str::to_string).collect())
                        .map_err(|e| crate::Error::format(format!("{}.csv", self.name), e))
                })
                .collect(),
        }
    }
}

/// Two tables are equal when they have the same name, columns and CSV text, however held.
impl PartialEq for Table {
    fn eq(&self, other: &Self) -> bool {
        if self.spool.is_none() && other.spool.is_none() {
            return (&self.name, &self.columns, &self.rows)
                == (&other.name, &other.columns, &other.rows);
        }
        (&self.name, &self.columns) == (&other.name, &other.columns)
            && matches!((self.csv_rows(), other.csv_rows()), (Ok(a), Ok(b)) if a == b)
    }
}

/// A rendered figure written as `<name>.svg`.
#[derive(Debug, Clone, PartialEq)]
pub struct Figure {
    /// File stem.
    pub name: String,
    /// One-line caption, listed in the summary.
    pub caption: String,
    /// The SVG document.
    pub svg: String,
}

/// The significant digits floats keep in the snapshot tests (`Report::snapshot_view`).
pub const SNAPSHOT_DIGITS: usize = 10;

/// Everything a reproduction produces.
#[derive(Debug, PartialEq, Default)]
pub struct Report {
    /// The reproduction id (the chapter's section number, e.g. `13.5`).
    pub id: String,
    /// Human-readable title.
    pub title: String,
    /// Named results, in `summary.json` under `scalars`.
    pub scalars: BTreeMap<String, Value>,
    /// Tables, one CSV each.
    pub tables: Vec<Table>,
    /// Text files `(file name, contents)`, such as `trace.txt`.
    pub texts: Vec<(String, String)>,
    /// Figures, one SVG each.
    pub figures: Vec<Figure>,
    /// Named values the pages may quote, in `values.json`.
    pub values: Vec<values::Value>,
    /// Decided claims the pages may make, in `claims.json`.
    pub claims: Vec<claims::Claim>,
    /// Figures drawn by the derivation from the results (so `rlbook claims` redraws them from
    /// the committed files), written beside `values.json` and, like it, not listed in the
    /// summary.
    pub derived_figures: Vec<Figure>,
}

/// The JSON written as `summary.json`.
#[derive(Debug, Serialize)]
pub struct Summary<'a> {
    /// Reproduction id.
    pub id: &'a str,
    /// Title.
    pub title: &'a str,
    /// Named results.
    pub scalars: &'a BTreeMap<String, Value>,
    /// The files the report wrote, in order: CSV tables, text files, figures.
    pub files: Vec<String>,
}

impl Report {
    /// An empty report for `id`.
    pub fn new(id: &str, title: &str) -> Self {
        Report {
            id: id.to_string(),
            title: title.to_string(),
            ..Default::default()
        }
    }

    /// Records a named scalar (number, string, bool, list or object).
    pub fn scalar(&mut self, name: &str, value: impl Serialize) {
        let v = serde_json::to_value(value).expect("scalars are plain data");
        self.scalars.insert(name.to_string(), v);
    }

    /// Adds a table.
    pub fn table(&mut self, table: Table) {
        self.tables.push(table);
    }

    /// Adds a text file.
    pub fn text(&mut self, file: &str, contents: String) {
        self.texts.push((file.to_string(), contents));
    }

    /// Adds a figure.
    pub fn figure(&mut self, name: &str, caption: &str, svg: String) {
        self.figures.push(Figure {
            name: name.to_string(),
            caption: caption.to_string(),
            svg,
        });
    }

    /// The summary that `summary.json` holds.
    pub fn summary(&self) -> Summary<'_> {
        let mut files: Vec<String> = self
            .tables
            .iter()
            .map(|t| format!("{}.csv", t.name))
            .collect();
        files.extend(self.texts.iter().map(|(f, _)| f.clone()));
        files.extend(self.figures.iter().map(|f| format!("{}.svg", f.name)));
        Summary {
            id: &self.id,
            title: &self.title,
            scalars: &self.scalars,
            files,
        }
    }

    /// A JSON view for snapshot tests: the summary with every float rounded to `digits`
    /// significant digits, so that refactors which move the last bit do not churn snapshots
    /// (`results/` and `rlbook check` keep full precision).
    pub fn snapshot_view(&self, digits: usize) -> Value {
        let v = serde_json::to_value(self.summary()).expect("summary serialises");
        round_floats(v, digits)
    }
}

/// Rounds every float inside `v` to `digits` significant digits.
pub fn round_floats(v: Value, digits: usize) -> Value {
    match v {
        Value::Number(n) if n.is_f64() => {
            let x = n.as_f64().unwrap_or(f64::NAN);
            let r: f64 = format!("{x:.*e}", digits.saturating_sub(1))
                .parse()
                .unwrap_or(x);
            serde_json::Number::from_f64(r)
                .map(Value::Number)
                .unwrap_or(Value::Null)
        }
        Value::Array(a) => Value::Array(a.into_iter().map(|x| round_floats(x, digits)).collect()),
        Value::Object(o) => Value::Object(
            o.into_iter()
                .map(|(k, x)| (k, round_floats(x, digits)))
                .collect(),
        ),
        other => other,
    }
}
