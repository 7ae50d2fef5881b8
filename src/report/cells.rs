//! Cells of the tables a run writes: an interval as three CSV cells, and a small markdown
//! table of formatted cells.

use super::Cell;
use crate::stats::Interval;

/// An interval's mean and ends as three cells of a CSV row: a per-seed statistic's, or one
/// step of a curve band (`mean, low, high` columns).
pub fn interval_cells(i: &Interval) -> [Cell; 3] {
    [i.mean.into(), i.low.into(), i.high.into()]
}

/// A markdown table from a header and rows of already-formatted cells.
pub fn markdown_table(header: &[&str], rows: &[Vec<String>]) -> String {
    let mut md = format!(
        "| {} |\n|{}\n",
        header.join(" | "),
        "---|".repeat(header.len())
    );
    for r in rows {
        md += &format!("| {} |\n", r.join(" | "));
    }
    md
}
