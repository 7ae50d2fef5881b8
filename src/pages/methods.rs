//! The measured method table of 13.10.1: one row per method, declared by its section beside
//! its config ([`crate::reproductions::Reproduction::methods`]), each cell naming one of the
//! section's values, rendered from the committed results at build time.

use super::threshold::Spec;
use crate::report::values::{Part, Value};
use crate::reproductions::REGISTRY;
use crate::results::{self, Section};
use crate::{Error, Result};
use std::path::Path;

/// What a row's interval is taken over.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Over {
    /// One number per seed: the interval is over seeds.
    Seeds,
    /// Episodes pooled across seeds: the row says "pooled".
    PooledEpisodes,
    /// An exact computation: no interval.
    Exact,
}

/// The exact or known reference a row's number is read against.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Reference {
    /// Nothing to compare with.
    None,
    /// A reference stated in words (e.g. "0 (exact values)").
    Text(&'static str),
    /// One of the section's values, and what it is.
    Value {
        /// The value's name in the section's `values.json`.
        name: &'static str,
        /// What the reference is, for the reader.
        label: &'static str,
    },
}

/// One method's row of the 13.10.1 table.
#[derive(Debug, Clone, Copy)]
pub struct MethodRow {
    /// The method, as the table names it.
    pub method: &'static str,
    /// The chapter's qualitative columns: model, gradients, data.
    pub kind: [&'static str; 3],
    /// What the measured number is.
    pub metric: &'static str,
    /// The measured number: a value name in the section's `values.json`.
    pub value: &'static str,
    /// What the value's interval is over.
    pub over: Over,
    /// The reference.
    pub reference: Reference,
    /// How much experience the method needed to reach a stated level.
    pub threshold: Spec,
}

const HEADER: &str = "| section | method | model | gradients | data | measured quantity | measured (95% CI over seeds unless pooled) | reference (exact where the model is known) | threshold | experience to reach it | wall time of the section |\n|---|---|---|---|---|---|---|---|---|---|---|\n";

/// The value `name` of section `id`, or an error naming both.
fn value<'a>(values: &'a [Value], id: &str, name: &str) -> Result<&'a Value> {
    values.iter().find(|v| v.name == name).ok_or_else(|| {
        Error::format(
            format!("13.10.1 row of {id}"),
            format!("no value named {name:?} in its values.json"),
        )
    })
}

/// A value as the table shows it: with its interval, and a count with what it counts out of.
fn render(v: &Value) -> String {
    let shown = v.render(Part::Full, None).unwrap_or_else(|| "–".into());
    match (v.interval, v.n) {
        (None, Some(n)) => format!("{shown} of {n}"),
        _ => shown,
    }
}

/// The table's markdown rows for one section's `rows`, from its results and values; `page`
/// is the book page the section links to and `wall` its wall-time cell.
pub fn section_rows(
    section: &Section,
    values: &[Value],
    rows: &[MethodRow],
    page: &str,
    wall: &str,
) -> Result<String> {
    let id = section.id.as_str();
    let mut md = String::new();
    for row in rows {
        let mut measured = render(value(values, id, row.value)?);
        if row.over == Over::PooledEpisodes {
            measured += " (pooled over episodes)";
        }
        let reference = match row.reference {
            Reference::None => "–".to_string(),
            Reference::Text(t) => t.to_string(),
            Reference::Value { name, label } => {
                format!("{} ({label})", render(value(values, id, name)?))
            }
        };
        let reach = row.threshold.measure(section).map_err(|e| {
            Error::format(format!("threshold of {id} ({})", row.method), e.to_string())
        })?;
        let [model, grads, data] = row.kind;
        md += &format!(
            "| [{id}]({page}) | {} | {model} | {grads} | {data} | {} | {measured} | {reference} | {} | {reach} | {wall} |\n",
            row.method,
            row.metric,
            row.threshold.describe(),
        );
    }
    Ok(md)
}

/// The book page of reproduction `id`: every reproduction has a page named after its id
/// (tests/suite/claims.rs checks it).
fn page_of(id: &str) -> String {
    format!("{id}.md")
}

/// The whole table from the results in `results` (the directory of `<id>/`), each row linking
/// to its section's page. Sections without results are left out; a damaged result is an error.
pub fn table(results: &Path) -> Result<String> {
    let timings = super::timings::read(&results.join(super::timings::TIMINGS)).unwrap_or_default();
    let mut md = String::from(HEADER);
    for r in REGISTRY.iter().filter(|r| !r.methods.is_empty()) {
        if !results.join(r.id).join("summary.json").is_file() {
            continue;
        }
        let section = Section::load(results, r.id)?;
        let values = results::load_values(results, r.id)?;
        let wall = match timings.get(r.id).and_then(serde_json::Value::as_f64) {
            None => "–".to_string(),
            // timings.json keeps tenths of a second.
            Some(s) if s < 0.05 => "< 0.1 s".to_string(),
            Some(s) => format!("{s:.1} s"),
        };
        md += &section_rows(&section, &values, r.methods, &page_of(r.id), &wall)?;
    }
    Ok(md)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::results::CsvTable;

    fn root() -> &'static Path {
        Path::new(env!("CARGO_MANIFEST_DIR"))
    }

    /// Every section declares rows, and every row's cells name values its committed results
    /// have: the table renders whole from `results/`.
    #[test]
    fn the_table_renders_from_the_committed_results_with_every_section() {
        let md = table(&root().join("results")).unwrap();
        for r in REGISTRY {
            assert!(!r.methods.is_empty(), "{} declares no 13.10.1 rows", r.id);
            assert!(
                md.contains(&format!("| [{}](", r.id)),
                "{} missing:\n{md}",
                r.id
            );
        }
        let rows = REGISTRY.iter().map(|r| r.methods.len()).sum::<usize>();
        assert_eq!(md.lines().count(), rows + 2);
        // A measured cell is the value's own rendering, never a placeholder.
        for line in md.lines().skip(2) {
            let cells: Vec<&str> = line.split(" | ").collect();
            assert!(cells[6] != "–" && !cells[6].is_empty(), "{line}");
        }
        // 13.7.2 is told on the page of 13.7.
        assert!(md.contains("[13.7.2](13.7.2.md)"));
    }

    fn section_with(values: &[(&str, f64)]) -> (Section, Vec<Value>) {
        let section = Section {
            id: "9.9".into(),
            scalars: Default::default(),
            tables: [(
                "curve".to_string(),
                CsvTable::new(
                    "curve",
                    vec!["episode".into(), "y".into()],
                    vec![vec!["0".into(), "1".into()], vec!["1".into(), "5".into()]],
                ),
            )]
            .into_iter()
            .collect(),
        };
        let values = values
            .iter()
            .map(|&(n, x)| Value::number(n, x, "", "test", 2))
            .collect();
        (section, values)
    }

    const ROW: MethodRow = MethodRow {
        method: "m",
        kind: ["model-free", "none", "on-policy"],
        metric: "share",
        value: "m.share",
        over: Over::Seeds,
        reference: Reference::Value {
            name: "exact.share",
            label: "exact",
        },
        threshold: Spec::MeanCurve {
            file: "curve",
            filter: None,
            y: "y",
            what: "y",
            skip: 0,
            level: 4.0,
            above: true,
        },
    };

    #[test]
    fn a_row_renders_its_values_and_says_when_it_is_pooled() {
        let (s, v) = section_with(&[("m.share", 0.25), ("exact.share", 0.5)]);
        let md = section_rows(&s, &v, &[ROW], "9.9.md", "1.0 s").unwrap();
        assert_eq!(
            md,
            "| [9.9](9.9.md) | m | model-free | none | on-policy | share | 0.25 | 0.50 (exact) | y ≥ 4 (mean curve over seeds) | episode 1 | 1.0 s |\n"
        );
        let pooled = MethodRow {
            over: Over::PooledEpisodes,
            ..ROW
        };
        let md = section_rows(&s, &v, &[pooled], "9.9.md", "–").unwrap();
        assert!(md.contains("| 0.25 (pooled over episodes) |"), "{md}");
    }

    #[test]
    fn a_row_naming_a_missing_value_is_an_error_naming_it() {
        let (s, v) = section_with(&[("m.share", 0.25)]);
        let e = section_rows(&s, &v, &[ROW], "9.9.md", "–").unwrap_err();
        assert!(e.to_string().contains("\"exact.share\""), "{e}");
    }
}
