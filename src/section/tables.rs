//! Typed tables beside the per-seed one: a section whose reduction writes a second table of
//! records (runs of a second horizon on seeds of their own, say) writes it from the records and
//! its derivation reads it back into them, through serde as [`super::rows`] does, so no
//! derivation reads such a table by a column name.

use super::rows;
use crate::report::Table;
use crate::results::{CsvTable, Section};
use crate::{Error, Result};
use serde::Serialize;
use serde::de::DeserializeOwned;

/// The table `name` with one row per record, columns in field order (no rows: no columns).
pub fn write<T: Serialize>(name: &str, records: &[T]) -> Result<Table> {
    let mut table: Option<Table> = None;
    for record in records {
        let (columns, cells) = rows::to_row(record)?;
        table
            .get_or_insert_with(|| {
                let refs: Vec<&str> = columns.iter().map(String::as_str).collect();
                Table::new(name, &refs)
            })
            .push(cells);
    }
    Ok(table.unwrap_or_else(|| Table::new(name, &[])))
}

/// Every row of `section`'s table `name` as a record, in file order.
pub fn read<T: DeserializeOwned>(section: &Section, name: &str) -> Result<Vec<T>> {
    records(
        section.table(name)?,
        &format!("{name}.csv of {}", section.id),
    )
}

/// Every row of `table` as a record, in file order; `file` names the table in errors. This is
/// also how a section reads a peer's committed file (stable-baselines3's runs, say): by the
/// fields of a record, so a renamed or missing column is an error naming the file and row, and
/// columns the record does not name are ignored.
pub fn records<T: DeserializeOwned>(table: &CsvTable, file: &str) -> Result<Vec<T>> {
    table
        .all_rows()?
        .iter()
        .enumerate()
        .map(|(i, row)| {
            let cells: Vec<&str> = row.iter().map(String::as_str).collect();
            rows::from_row(&table.columns, &cells)
                .map_err(|e| Error::format(file, format!("row {}: {e}", i + 2)))
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::report::{Cell, Report};

    #[derive(Debug, PartialEq, serde::Serialize, serde::Deserialize)]
    #[serde(rename_all = "snake_case")]
    enum Kind {
        Long,
    }

    #[derive(Debug, PartialEq, serde::Serialize, serde::Deserialize)]
    struct Row {
        kind: Kind,
        seed: u64,
        regret: f64,
        arm: usize,
    }

    #[test]
    fn a_table_written_from_records_has_the_cells_and_reads_back_into_them() {
        let records = vec![
            Row {
                kind: Kind::Long,
                seed: 1_000_000,
                regret: 0.1 + 0.2,
                arm: 4,
            },
            Row {
                kind: Kind::Long,
                seed: 7,
                regret: 13.0,
                arm: 0,
            },
        ];
        let t = write("runs", &records).unwrap();
        let mut by_hand = Table::new("runs", &["kind", "seed", "regret", "arm"]);
        for r in &records {
            by_hand.push(vec![
                "long".into(),
                Cell::from(r.seed),
                r.regret.into(),
                r.arm.into(),
            ]);
        }
        assert_eq!(t.columns, by_hand.columns);
        assert_eq!(t.csv_rows().unwrap(), by_hand.csv_rows().unwrap());
        let mut report = Report::new("x", "x");
        report.table(t);
        let back: Vec<Row> = read(&Section::of(&report), "runs").unwrap();
        assert_eq!(back, records);
    }

    /// A peer's table: columns the record does not name are ignored, a column it names and the
    /// file lacks is an error naming the file and row.
    #[test]
    fn a_peer_table_reads_into_records_by_their_fields() {
        #[derive(Debug, PartialEq, serde::Deserialize)]
        struct Peer {
            seed: u64,
            cpu_seconds: Option<f64>,
        }
        let t = CsvTable::new(
            "peer",
            vec!["setting".into(), "seed".into(), "cpu_seconds".into()],
            vec![
                vec!["zoo".into(), "3".into(), "".into()],
                vec!["zoo".into(), "4".into(), "1.5".into()],
            ],
        );
        let got: Vec<Peer> = records(&t, "peer.csv").unwrap();
        assert_eq!(
            got,
            [
                Peer {
                    seed: 3,
                    cpu_seconds: None
                },
                Peer {
                    seed: 4,
                    cpu_seconds: Some(1.5)
                }
            ]
        );
        #[derive(Debug, serde::Deserialize)]
        #[allow(dead_code)]
        struct Missing {
            greedy_success: f64,
        }
        let e = records::<Missing>(&t, "peer.csv").unwrap_err().to_string();
        assert!(e.contains("peer.csv") && e.contains("row 2"), "{e}");
    }

    #[test]
    fn a_row_that_is_not_a_record_names_its_table_and_row() {
        let mut t = Table::new("runs", &["kind", "seed", "regret", "arm"]);
        t.push(vec![
            "long".into(),
            Cell::from(1u64),
            1.0.into(),
            "left".into(),
        ]);
        let mut report = Report::new("x", "x");
        report.table(t);
        let e = read::<Row>(&Section::of(&report), "runs")
            .unwrap_err()
            .to_string();
        assert!(e.contains("runs.csv of x") && e.contains("row 2"), "{e}");
    }
}
