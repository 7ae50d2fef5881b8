//! Results as DataFrames and Parquet export (only with `--features polars`).
#![cfg(feature = "polars")]

use rlbook::reproductions::{Ctx, find};

#[test]
fn results_load_as_dataframes_and_round_trip_through_parquet() {
    let dir = tempfile::tempdir().unwrap();
    let report = (find("13.5").unwrap().run)(&Ctx::default()).unwrap();
    rlbook::report::write(&report, dir.path()).unwrap();
    let frames = rlbook::frames::load_results(dir.path()).unwrap();
    let pi = &frames["13.5/policy_iteration"];
    assert_eq!(pi.shape(), (45, 4));
    let names: Vec<String> = pi
        .get_column_names()
        .iter()
        .map(|n| n.to_string())
        .collect();
    assert_eq!(names, ["iteration", "state", "action", "value"]);
    let written = rlbook::frames::export_parquet(dir.path()).unwrap();
    assert_eq!(written.len(), report.tables.len());
    let file = std::fs::File::open(dir.path().join("13.5/policy_iteration.parquet")).unwrap();
    use polars::prelude::SerReader;
    let back = polars::prelude::ParquetReader::new(file).finish().unwrap();
    assert!(back.equals(pi), "Parquet round trip changes nothing");
}
