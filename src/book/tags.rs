//! The page tags that put results into prose:
//!
//! - `{{#value <id> <name>[:part[:digits]]}}` renders a value of `results/<id>/values.json`
//!   (the part is `full`, `estimate`, `low`, `high`, `n` or `abs`; see [`Part`]);
//! - `{{#claim <id> <name>}}` renders a claim of `results/<id>/claims.json`, and fails the build
//!   when the claim does not hold on the committed results;
//! - `{{#methods}}`, `{{#performance}}`, `{{#speed <id>}}` and `{{#ppo_vs_sb3}}` render the
//!   generated pages ([`crate::pages`]): the method table of 13.10.1, the performance page, a
//!   section's speed table and 13.8.2's comparison with stable-baselines3;
//! - `{{#chapter <words>}}` marks the chapter's words or numbers (in quotation marks when
//!   verbatim): they are the chapter's, not ours, and the prose scanner leaves them alone;
//! - `{{#cite <key>}}` and `{{#references}}` link to and list the references
//!   ([`super::references`]).
//!
//! [`Part`]: crate::report::values::Part

use crate::pages::Sources;
use crate::report::claims::{Claim, render_field};
use crate::report::values::Value;
use crate::results;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// The opening of every tag this module expands.
pub const TAG_NAMES: [&str; 9] = [
    "value",
    "claim",
    "chapter",
    "methods",
    "performance",
    "speed",
    "ppo_vs_sb3",
    "cite",
    "references",
];

/// Values and claims of the sections a page names, read once per build, and the generated
/// pages' sources.
#[derive(Debug)]
pub struct Store {
    results: PathBuf,
    values: BTreeMap<String, Vec<Value>>,
    claims: BTreeMap<String, Vec<Claim>>,
    pages: Sources,
}

impl Store {
    /// A store reading from `results` (the repository's `results/`, holding `<id>/values.json`);
    /// the peers' committed results are its sibling `tools/peers/results`.
    pub fn new(results: &Path) -> Store {
        let peers = results
            .join("..")
            .join(crate::reproductions::common::PEER_RESULTS);
        Store {
            results: results.to_path_buf(),
            values: BTreeMap::new(),
            claims: BTreeMap::new(),
            pages: Sources::new(results, &peers),
        }
    }

    fn values(&mut self, id: &str) -> Result<&[Value], String> {
        if !self.values.contains_key(id) {
            // The command line's own limits come from the code that enforces them.
            let v = if id == crate::reproductions::cli::SOURCE {
                crate::reproductions::cli::values()
            } else {
                results::load_values(&self.results, id).map_err(|e| e.to_string())?
            };
            self.values.insert(id.to_string(), v);
        }
        Ok(&self.values[id])
    }

    fn claims(&mut self, id: &str) -> Result<&[Claim], String> {
        if !self.claims.contains_key(id) {
            let c = results::load_claims(&self.results, id).map_err(|e| e.to_string())?;
            self.claims.insert(id.to_string(), c);
        }
        Ok(&self.claims[id])
    }

    /// Expands one tag body (the text between `{{#` and `}}`).
    pub fn expand(&mut self, body: &str) -> Result<String, String> {
        let body = body.trim();
        let (kind, rest) = body.split_once(char::is_whitespace).unwrap_or((body, ""));
        let rest = rest.trim();
        match kind {
            "chapter" => {
                if rest.is_empty() {
                    return Err("{{#chapter}} needs the quoted words".into());
                }
                // The author writes the quotation marks (a verbatim quote) or not (the chapter's
                // numbers, paraphrased); the mark says whose words and numbers they are.
                Ok(format!(
                    "<span class=\"chapter-quote\" title=\"from the chapter\">{rest}</span>"
                ))
            }
            "value" | "claim" => {
                let mut words = rest.split_whitespace();
                let (Some(id), Some(name), None) = (words.next(), words.next(), words.next())
                else {
                    return Err(format!("{{{{#{kind}}}}} takes <id> <name>, got {rest:?}"));
                };
                if kind == "value" {
                    let values = self.values(id)?;
                    let base = name.split(':').next().unwrap_or_default();
                    if values.iter().any(|v| v.name == base && v.estimate.is_nan()) {
                        return Err(format!("{id}: {base} has no number in these results"));
                    }
                    render_field(name, values).map_err(|e| format!("{id}: {e}"))
                } else {
                    let claims = self.claims(id)?;
                    let c = claims
                        .iter()
                        .find(|c| c.id == name)
                        .ok_or_else(|| format!("{id}: no claim named {name:?}"))?;
                    if !c.holds {
                        return Err(format!(
                            "{id}: claim {name:?} does not hold on the committed results ({}): {}",
                            c.test, c.text
                        ));
                    }
                    Ok(c.text.clone())
                }
            }
            "cite" => super::references::cite(rest),
            "references" => Ok(super::references::list()),
            other => self
                .pages
                .render(other, rest)
                .unwrap_or_else(|| Err(format!("unknown tag {other:?}"))),
        }
    }
}

/// The byte ranges of our tags in `text`: `(start, end, body)` with `text[start..end]` the
/// whole `{{#...}}`.
pub fn find_tags(text: &str) -> Vec<(usize, usize, &str)> {
    let mut out = Vec::new();
    let mut from = 0;
    while let Some(pos) = text[from..].find("{{#") {
        let start = from + pos;
        let Some(len) = text[start..].find("}}") else {
            break;
        };
        let end = start + len + 2;
        let body = &text[start + 3..end - 2];
        let kind = body.split_whitespace().next().unwrap_or_default();
        if TAG_NAMES.contains(&kind) {
            out.push((start, end, body));
        }
        from = end;
    }
    out
}

/// Expands every tag of `text`; the error names the first tag that fails.
pub fn expand_all(text: &str, store: &mut Store) -> Result<String, String> {
    expand_where(text, store, |_| true)
}

/// Expands the generated-page tags of `text` only ([`crate::pages::TAGS`]): the preprocessor
/// does this first, so that figures inside a generated page are numbered with the others.
pub fn expand_pages(text: &str, store: &mut Store) -> Result<String, String> {
    expand_where(text, store, |kind| crate::pages::TAGS.contains(&kind))
}

fn expand_where(
    text: &str,
    store: &mut Store,
    wanted: impl Fn(&str) -> bool,
) -> Result<String, String> {
    let mut out = String::with_capacity(text.len());
    let mut last = 0;
    for (start, end, body) in find_tags(text) {
        if !wanted(body.split_whitespace().next().unwrap_or_default()) {
            continue;
        }
        out += &text[last..start];
        out += &store
            .expand(body)
            .map_err(|e| format!("in {{{{#{}}}}}: {e}", body.trim()))?;
        last = end;
    }
    out += &text[last..];
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn finds_only_our_tags() {
        let t = "a {{#include x.md}} b {{#value 13.5 config.gamma}} c {{#chapter ~8–10}}";
        let tags = find_tags(t);
        assert_eq!(tags.len(), 2);
        assert_eq!(tags[0].2, "value 13.5 config.gamma");
    }

    #[test]
    fn expands_values_and_refuses_false_claims() {
        let dir = tempfile::tempdir().unwrap();
        let sec = dir.path().join("x");
        std::fs::create_dir_all(&sec).unwrap();
        let values = vec![Value::number("a.b", -1.26, "", "test", 1)];
        std::fs::write(
            sec.join("values.json"),
            serde_json::to_string(&values).unwrap(),
        )
        .unwrap();
        let claims = vec![
            Claim {
                id: "yes".into(),
                text: "it holds".into(),
                holds: true,
                test: "t".into(),
                values: vec![],
                numbers: Default::default(),
            },
            Claim {
                id: "no".into(),
                text: "it fails".into(),
                holds: false,
                test: "t".into(),
                values: vec![],
                numbers: Default::default(),
            },
        ];
        std::fs::write(
            sec.join("claims.json"),
            serde_json::to_string(&claims).unwrap(),
        )
        .unwrap();
        let mut store = Store::new(dir.path());
        let out = expand_all(
            "v={{#value x a.b}}, {{#value x a.b:abs:2}}; {{#claim x yes}}.",
            &mut store,
        )
        .unwrap();
        assert_eq!(out, "v=−1.3, 1.26; it holds.");
        assert!(expand_all("{{#claim x no}}", &mut store).is_err());
        assert!(expand_all("{{#value x missing}}", &mut store).is_err());
        assert!(expand_all("{{#value y a.b}}", &mut store).is_err());
    }
}
