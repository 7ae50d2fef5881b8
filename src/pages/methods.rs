//! The measured method table of 13.10.1: one row per method, declared by its section beside
//! its config ([`crate::section::Reproduction::methods`]), each cell naming one of the
//! section's values, rendered from the committed results at build time.

use super::threshold::Spec;
use crate::report::values::{Part, Value};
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

impl MethodRow {
    /// A row of `method`, of the chapter's `kind` (model, gradients, data), whose measured
    /// cell is the section's value `value` (what it measures: `metric`), with its interval over
    /// seeds, no reference and the experience to reach `threshold`; [`MethodRow::over`] and
    /// [`MethodRow::against`] change the defaults.
    pub const fn new(
        method: &'static str,
        kind: [&'static str; 3],
        metric: &'static str,
        value: &'static str,
        threshold: Spec,
    ) -> MethodRow {
        MethodRow {
            method,
            kind,
            metric,
            value,
            over: Over::Seeds,
            reference: Reference::None,
            threshold,
        }
    }

    /// The same row with its value's interval taken over `over`.
    pub const fn over(mut self, over: Over) -> MethodRow {
        self.over = over;
        self
    }

    /// The same row read against `reference`.
    pub const fn against(mut self, reference: Reference) -> MethodRow {
        self.reference = reference;
        self
    }
}

impl Reference {
    /// The section's value `name`, which is `label` for the reader.
    pub const fn value(name: &'static str, label: &'static str) -> Reference {
        Reference::Value { name, label }
    }
}

/// The table's columns, as its header and as each cell's label in the narrow-screen layout.
pub const COLUMNS: [&str; 12] = [
    "section",
    "method",
    "model",
    "gradients",
    "data",
    "measured quantity",
    "measured (95% CI over seeds unless pooled)",
    "best trivial baseline, same evaluation",
    "reference (exact where the model is known)",
    "threshold",
    "experience to reach it",
    "wall time of the section",
];

/// The columns whose text, when a row repeats the row above it of the same section, is shown
/// as "as above": the section's shared baseline, reference, threshold and experience would
/// otherwise fill a phone's screen four times over (13.9.1's four strategies).
const DITTO: [usize; 4] = [7, 8, 9, 10];

/// Cells longer than this are shortened to "as above" when they repeat (see [`DITTO`]).
const DITTO_MIN_CHARS: usize = 24;

/// The value `name` of section `id`, or an error naming both.
fn value<'a>(values: &'a [Value], id: &str, name: &str) -> Result<&'a Value> {
    values.iter().find(|v| v.name == name).ok_or_else(|| {
        Error::format(
            format!("13.10.1 row of {id}"),
            format!("no value named {name:?} in its values.json"),
        )
    })
}

/// The name of the best trivial baseline beside a row's value `value`: a deep section writes
/// a variant's number as `<variant>.<key>` (`faithful.eval`, `ours.A.eval`) and the best of
/// its trivial policies under the same evaluation as `baseline.best.<key>`
/// (the reproductions' trivial baselines), so the key is what follows the first dot.
pub fn baseline_of(value: &str) -> Option<String> {
    let (_, key) = value.split_once('.')?;
    Some(format!("baseline.best.{key}"))
}

/// A value as the table shows it: with its interval, a count with what it counts out of, and
/// a statistic whose interval its section declined (its values say why) with that said, so a
/// bare mean is never read as a count or as exact.
fn render(v: &Value) -> String {
    let shown = v.render(Part::Full, None).unwrap_or_else(|| "–".into());
    match (v.interval, v.n) {
        (None, Some(n)) if v.method.starts_with("count") => format!("{shown} of {n}"),
        (None, Some(n)) => format!("{shown} (mean of {n}, no interval)"),
        _ => shown,
    }
}

/// The cells of one section's `rows`, from its results and values, in [`COLUMNS`] order (the
/// first is the section's id; the page links it); `wall` is its wall-time cell.
pub fn section_rows(
    section: &Section,
    values: &[Value],
    rows: &[MethodRow],
    wall: &str,
) -> Result<Vec<[String; 12]>> {
    let id = section.id.as_str();
    let mut out = Vec::new();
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
        // A section without trivial baselines (a tabular one, an exact model) shows none.
        let baseline = baseline_of(row.value)
            .and_then(|name| values.iter().find(|v| v.name == name))
            .map_or_else(|| "–".to_string(), render);
        let reach = row.threshold.measure(section).map_err(|e| {
            Error::format(format!("threshold of {id} ({})", row.method), e.to_string())
        })?;
        let [model, grads, data] = row.kind;
        out.push([
            id.to_string(),
            row.method.to_string(),
            model.to_string(),
            grads.to_string(),
            data.to_string(),
            row.metric.to_string(),
            measured,
            baseline,
            reference,
            row.threshold.describe(),
            reach,
            wall.to_string(),
        ]);
    }
    Ok(out)
}

fn escape(text: &str) -> String {
    text.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// The table as HTML: a header row of [`COLUMNS`], then one row per method, each cell labelled
/// with its column (`data-label`), so that on a narrow screen the stylesheet can show every
/// method as a card of labelled lines instead of twelve columns of which a phone shows four.
pub fn html(rows: &[[String; 12]]) -> String {
    let mut out = String::from("<div class=\"rlbook-methods\">\n<table>\n<thead><tr>");
    for c in COLUMNS {
        out += &format!("<th>{}</th>", escape(c));
    }
    out += "</tr></thead>\n<tbody>\n";
    for (i, row) in rows.iter().enumerate() {
        out += "<tr>";
        for (j, cell) in row.iter().enumerate() {
            let label = escape(COLUMNS[j]);
            let above = i.checked_sub(1).map(|k| &rows[k]);
            let repeated = DITTO.contains(&j)
                && cell.chars().count() > DITTO_MIN_CHARS
                && above.is_some_and(|a| a[0] == row[0] && a[j] == *cell);
            let shown = if j == 0 {
                format!(
                    "<a href=\"{}\">{}</a>",
                    escape(&page_of(cell)),
                    escape(cell)
                )
            } else if repeated {
                "<span class=\"rlbook-ditto\">as above</span>".to_string()
            } else {
                escape(cell)
            };
            out += &format!("<td data-label=\"{label}\">{shown}</td>");
        }
        out += "</tr>\n";
    }
    out += "</tbody>\n</table>\n</div>\n";
    out
}

/// The built page of reproduction `id`: every reproduction has a page named after its id
/// (tests/suite/claims.rs checks it). An `.html` link, since mdBook rewrites `.md` links in
/// Markdown only, and the table is HTML.
fn page_of(id: &str) -> String {
    format!("{id}.html")
}

/// The whole table of `sections` from the results in `results` (the directory of `<id>/`), as
/// HTML ([`html`]), each row linking to its section's page. Sections without results are left
/// out; a damaged result is an error.
pub fn table(results: &Path, sections: &[crate::section::Reproduction]) -> Result<String> {
    let timings = super::timings::read(&results.join(super::timings::TIMINGS)).unwrap_or_default();
    let mut rows = Vec::new();
    for r in sections.iter().filter(|r| !r.methods.is_empty()) {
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
        rows.extend(section_rows(&section, &values, r.methods, &wall)?);
    }
    Ok(html(&rows))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::reproductions::REGISTRY;
    use crate::results::CsvTable;

    fn root() -> &'static Path {
        Path::new(env!("CARGO_MANIFEST_DIR"))
    }

    /// Every section declares rows, and every row's cells name values its committed results
    /// have: the table renders whole from `results/`.
    #[test]
    fn the_table_renders_from_the_committed_results_with_every_section() {
        let html = table(&root().join("results"), REGISTRY).unwrap();
        for r in REGISTRY {
            assert!(!r.methods.is_empty(), "{} declares no 13.10.1 rows", r.id);
            assert!(
                html.contains(&format!("<a href=\"{}.html\">{}</a>", r.id, r.id)),
                "{} missing:\n{html}",
                r.id
            );
        }
        let rows = REGISTRY.iter().map(|r| r.methods.len()).sum::<usize>();
        assert_eq!(html.matches("<tr>").count(), rows + 1);
        // Every cell carries its column's label, for the narrow-screen layout.
        assert_eq!(
            html.matches("<td data-label=").count(),
            rows * COLUMNS.len()
        );
        // A measured cell is the value's own rendering, never a placeholder.
        let measured = format!("<td data-label=\"{}\">", escape(COLUMNS[6]));
        for cell in html.split(&measured).skip(1) {
            let text = &cell[..cell.find("</td>").unwrap()];
            assert!(text != "–" && !text.is_empty(), "{text}");
        }
        // 13.9.1's four strategies share one long reference text: shown once.
        assert!(html.contains("as above"), "{html}");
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
            texts: Default::default(),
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
        let rows = section_rows(&s, &v, &[ROW], "1.0 s").unwrap();
        assert_eq!(
            rows[0].to_vec(),
            [
                "9.9",
                "m",
                "model-free",
                "none",
                "on-policy",
                "share",
                "0.25",
                "–",
                "0.50 (exact)",
                "y ≥ 4 (mean curve over seeds)",
                "episode 1",
                "1.0 s"
            ]
        );
        let pooled = MethodRow {
            over: Over::PooledEpisodes,
            ..ROW
        };
        let rows = section_rows(&s, &v, &[pooled], "–").unwrap();
        assert_eq!(rows[0][6], "0.25 (pooled over episodes)");
    }

    #[test]
    fn a_count_says_what_it_counts_out_of_and_a_mean_without_interval_says_so() {
        let count = Value::count("m.share", 7, "seeds", "count over seeds").with_n(10);
        assert_eq!(render(&count), "7 of 10");
        let mean = Value::number(
            "m.share",
            499.151,
            "return",
            "mean over seeds; no interval",
            0,
        )
        .with_n(10);
        assert_eq!(render(&mean), "499 (mean of 10, no interval)");
    }

    #[test]
    fn a_repeated_long_cell_of_one_section_reads_as_above_and_cells_are_escaped() {
        let long = "a reference text longer than the ditto limit".to_string();
        let row = |id: &str, method: &str| -> [String; 12] {
            let mut r: [String; 12] = Default::default();
            r[0] = id.into();
            r[1] = method.into();
            r[8] = long.clone();
            r
        };
        let html = html(&[row("1.1", "a<b"), row("1.1", "c"), row("1.2", "d")]);
        assert_eq!(html.matches("as above").count(), 1, "{html}");
        assert_eq!(html.matches(long.as_str()).count(), 2, "{html}");
        assert!(html.contains(">a&lt;b<"), "{html}");
    }

    #[test]
    fn a_row_shows_its_sections_best_trivial_baseline_beside_its_value() {
        let (s, v) = section_with(&[
            ("m.share", 0.25),
            ("exact.share", 0.5),
            ("baseline.best.share", 0.125),
        ]);
        let rows = section_rows(&s, &v, &[ROW], "–").unwrap();
        assert_eq!(rows[0][6], "0.25");
        assert_eq!(rows[0][7], "0.12");
        assert_eq!(baseline_of("ours.A.eval").unwrap(), "baseline.best.A.eval");
        assert_eq!(baseline_of("eval"), None);
    }

    /// The deep sections with trivial baselines show the best of them in every row, from the
    /// committed results.
    #[test]
    fn every_deep_row_has_its_baseline_in_the_committed_results() {
        for r in REGISTRY
            .iter()
            .filter(|r| ["13.7.2", "13.8.2-reinforce", "13.8.2-ppo", "13.8.3"].contains(&r.id))
        {
            let s = Section::load(&root().join("results"), r.id).unwrap();
            let values = results::load_values(&root().join("results"), r.id).unwrap();
            for row in section_rows(&s, &values, r.methods, "–").unwrap() {
                assert_ne!(row[7], "–", "{} {}: no baseline", r.id, row[1]);
            }
        }
    }

    #[test]
    fn a_row_naming_a_missing_value_is_an_error_naming_it() {
        let (s, v) = section_with(&[("m.share", 0.25)]);
        let e = section_rows(&s, &v, &[ROW], "–").unwrap_err();
        assert!(e.to_string().contains("\"exact.share\""), "{e}");
    }
}
