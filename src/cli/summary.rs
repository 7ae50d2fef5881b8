//! What a `run` changed, told on stderr when it ends: for each reproduction, the settings that
//! differ from the committed run, the headline values that moved (old → new, with their
//! intervals) and every claim of its page that no longer holds.
//!
//! The committed run is `results/<id>/` as it was before this run started (read first, so a run
//! into `results/` itself is compared with what it replaced). The headline values are the ones
//! the section's rows of the 13.10.1 method table name: the numbers a reader compares across
//! methods.

use rlbook::report::claims::Claim;
use rlbook::report::values::{Part, Value};
use rlbook::section::Reproduction;
use std::collections::BTreeMap;
use std::io::Write;
use std::path::Path;

/// The prefix of the values that are settings (`config.*`, read from the recorded config).
const SETTING: &str = "config.";

/// One reproduction's values and claims, read from a results directory.
#[derive(Debug, Clone, Default)]
pub struct Snapshot {
    values: BTreeMap<String, Value>,
    claims: Vec<Claim>,
}

impl Snapshot {
    /// `results/<id>/`'s values and claims, or `None` when it has none (a new output
    /// directory: the summary then says there is nothing to compare with).
    pub fn read(results: &Path, id: &str) -> Option<Snapshot> {
        Snapshot::load(results, id).ok()
    }

    /// `results/<id>/`'s values and claims, or the error that stopped their reading.
    pub fn load(results: &Path, id: &str) -> rlbook::Result<Snapshot> {
        let values = rlbook::results::load_values(results, id)?;
        let claims = rlbook::results::load_claims(results, id)?;
        Ok(Snapshot {
            values: values.into_iter().map(|v| (v.name.clone(), v)).collect(),
            claims,
        })
    }
}

/// What one reproduction's run changed against the committed run.
#[derive(Debug, Clone, PartialEq)]
pub struct Change {
    /// The reproduction's id.
    pub id: String,
    /// Settings whose value differs: (name, committed, this run), rendered.
    pub settings: Vec<(String, String, String)>,
    /// Headline values whose estimate or interval moved: (name, committed, this run).
    pub moved: Vec<(String, String, String)>,
    /// Claims of this run, and how many hold.
    pub claims: usize,
    /// The claims of this run that do not hold: (id, its test).
    pub failing: Vec<(String, String)>,
    /// Whether there was a committed run to compare with.
    pub compared: bool,
}

fn rendered(v: Option<&Value>) -> String {
    v.and_then(|v| v.render(Part::Full, None))
        .unwrap_or_else(|| "(none)".into())
}

/// Compares this run's `new` snapshot of `r` with the committed `old` one.
pub fn change(r: &Reproduction, old: Option<&Snapshot>, new: &Snapshot) -> Change {
    let failing = new
        .claims
        .iter()
        .filter(|c| !c.holds)
        .map(|c| (c.id.clone(), c.test.clone()))
        .collect();
    let mut out = Change {
        id: r.id.to_string(),
        settings: Vec::new(),
        moved: Vec::new(),
        claims: new.claims.len(),
        failing,
        compared: old.is_some(),
    };
    let Some(old) = old else { return out };
    let names: std::collections::BTreeSet<&String> =
        old.values.keys().chain(new.values.keys()).collect();
    for name in names.into_iter().filter(|n| n.starts_with(SETTING)) {
        let (a, b) = (
            rendered(old.values.get(name)),
            rendered(new.values.get(name)),
        );
        if a != b {
            out.settings.push((name.clone(), a, b));
        }
    }
    let mut headline: Vec<&str> = r.methods.iter().map(|m| m.value).collect();
    headline.sort_unstable();
    headline.dedup();
    for name in headline {
        let (a, b) = (old.values.get(name), new.values.get(name));
        let same = match (a, b) {
            (Some(a), Some(b)) => {
                // Compared as JSON, so that NaN (a run without the number) equals NaN.
                serde_json::to_value(a).ok() == serde_json::to_value(b).ok()
            }
            (None, None) => true,
            _ => false,
        };
        if !same {
            out.moved.push((name.to_string(), rendered(a), rendered(b)));
        }
    }
    out
}

impl Change {
    /// The lines told on stderr.
    pub fn lines(&self) -> Vec<String> {
        let mut out = Vec::new();
        let holding = self.claims - self.failing.len();
        if !self.compared {
            out.push(format!(
                "{}: no committed run to compare with; {holding} of {} claims of its page hold",
                self.id, self.claims
            ));
        } else if self.settings.is_empty() && self.moved.is_empty() {
            out.push(format!(
                "{}: the committed run's settings, no headline value moved; {holding} of {} claims hold",
                self.id, self.claims
            ));
        } else {
            out.push(format!(
                "{}: against the committed run; {holding} of {} claims hold",
                self.id, self.claims
            ));
        }
        for (name, a, b) in &self.settings {
            out.push(format!("    setting {name}: {a} -> {b}"));
        }
        for (name, a, b) in &self.moved {
            out.push(format!("    moved {name}: {a} -> {b}"));
        }
        for (id, test) in &self.failing {
            out.push(format!("    no longer holds: claim {id} ({test})"));
        }
        out
    }
}

/// Writes `lines` to stderr; a stderr that cannot be written loses them, never the run.
pub fn tell(lines: &[String]) {
    let mut err = std::io::stderr().lock();
    for l in lines {
        if writeln!(err, "{l}").is_err() {
            return;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rlbook::report::values::Bounds;

    fn value(name: &str, estimate: f64, interval: Option<(f64, f64)>) -> Value {
        let mut v = Value::number(name, estimate, "", "test", 1);
        v.interval = interval.map(|(low, high)| Bounds {
            low,
            high,
            level: 0.95,
        });
        v
    }

    fn claim(id: &str, holds: bool) -> Claim {
        Claim {
            id: id.into(),
            text: String::new(),
            holds,
            verdict: None,
            test: "a test".into(),
            values: Vec::new(),
            numbers: BTreeMap::new(),
        }
    }

    fn snapshot(values: Vec<Value>, claims: Vec<Claim>) -> Snapshot {
        Snapshot {
            values: values.into_iter().map(|v| (v.name.clone(), v)).collect(),
            claims,
        }
    }

    fn repro() -> &'static Reproduction {
        rlbook::reproductions::find("13.9.2").unwrap()
    }

    #[test]
    fn names_changed_settings_moved_headlines_and_failing_claims() {
        let r = repro();
        let headline = r.methods[0].value;
        let old = snapshot(
            vec![
                value("config.seeds", 100.0, None),
                value("config.alpha", 0.5, None),
                value(headline, 10.0, Some((9.0, 11.0))),
                value("not.headline", 1.0, None),
            ],
            vec![claim("a", true), claim("b", true)],
        );
        let new = snapshot(
            vec![
                value("config.seeds", 3.0, None),
                value("config.alpha", 0.5, None),
                value(headline, 12.0, Some((5.0, 19.0))),
                value("not.headline", 2.0, None),
            ],
            vec![claim("a", true), claim("b", false)],
        );
        let c = change(r, Some(&old), &new);
        assert_eq!(
            c.settings,
            vec![("config.seeds".into(), "100.0".into(), "3.0".into())]
        );
        assert_eq!(
            c.moved,
            vec![(
                headline.to_string(),
                "10.0 [9.0, 11.0]".into(),
                "12.0 [5.0, 19.0]".into()
            )]
        );
        assert_eq!(c.failing, vec![("b".into(), "a test".into())]);
        let lines = c.lines().join("\n");
        assert!(lines.contains("1 of 2 claims hold"), "{lines}");
        assert!(lines.contains("no longer holds: claim b"), "{lines}");
    }

    #[test]
    fn an_unchanged_run_says_so_and_a_new_directory_has_nothing_to_compare() {
        let r = repro();
        let s = snapshot(
            vec![value("config.seeds", 100.0, None)],
            vec![claim("a", true)],
        );
        let same = change(r, Some(&s), &s);
        assert!(same.settings.is_empty() && same.moved.is_empty() && same.failing.is_empty());
        assert!(same.lines()[0].contains("no headline value moved"));
        let fresh = change(r, None, &s);
        assert!(fresh.lines()[0].contains("no committed run to compare with"));
    }

    #[test]
    fn the_committed_results_read_back_and_compare_equal_to_themselves() {
        let results = Path::new(env!("CARGO_MANIFEST_DIR")).join("results");
        for r in rlbook::reproductions::REGISTRY {
            let s = Snapshot::read(&results, r.id).unwrap_or_else(|| panic!("{}", r.id));
            assert!(!s.claims.is_empty(), "{}", r.id);
            let c = change(r, Some(&s), &s);
            assert!(c.moved.is_empty() && c.settings.is_empty(), "{}", r.id);
        }
    }
}
