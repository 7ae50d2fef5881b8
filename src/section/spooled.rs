//! A long table of typed records (a row per episode or update of every run), written as the
//! runs arrive: spooled to a temporary file ([`Table::spooled`]) so that memory does not grow
//! with the seeds, its columns named by the record's fields as [`super::rows`] writes them, and
//! read back with [`super::tables::read`].

use super::rows;
use crate::report::Table;
use crate::{Error, Result};
use serde::Serialize;

/// A spooled table of records, its columns taken from the first record.
#[derive(Debug)]
pub struct Spooled {
    name: &'static str,
    table: Option<Table>,
}

impl Spooled {
    /// An empty table `name`.
    pub fn new(name: &'static str) -> Self {
        Spooled { name, table: None }
    }

    /// Appends `record` as one row.
    pub fn push<T: Serialize>(&mut self, record: &T) -> Result<()> {
        let (columns, cells) = rows::to_row(record)?;
        let table = match &mut self.table {
            Some(t) => t,
            None => {
                let refs: Vec<&str> = columns.iter().map(String::as_str).collect();
                self.table.insert(Table::spooled(self.name, &refs)?)
            }
        };
        table.push(cells);
        Ok(())
    }

    /// The table; an error if no record was pushed.
    pub fn finish(self) -> Result<Table> {
        self.table
            .ok_or_else(|| Error::format(self.name, "no rows"))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Serialize)]
    struct Row {
        seed: u64,
        #[serde(rename = "return")]
        ret: f64,
    }

    #[test]
    fn a_spooled_table_has_the_records_cells_and_none_is_an_error() {
        let mut s = Spooled::new("curves");
        s.push(&Row { seed: 3, ret: 0.5 }).unwrap();
        s.push(&Row { seed: 4, ret: 2.0 }).unwrap();
        let t = s.finish().unwrap();
        assert_eq!(t.columns, ["seed", "return"]);
        assert_eq!(t.csv_rows().unwrap(), [["3", "0.5"], ["4", "2.0"]]);
        assert!(Spooled::new("curves").finish().is_err());
    }
}
