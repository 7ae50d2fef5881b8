//! The page tags that put results into prose:
//!
//! - `{{#value <id> <name>[:part[:digits]]}}` renders a value of `results/<id>/values.json`
//!   (the part is `full`, `estimate`, `low`, `high`, `n` or `abs`; see [`Part`]). Inside math
//!   it is written for TeX, and there the part `sci` writes it as a power of ten
//!   ([`Store::expand_at`]), so a setting shown in a formula comes from a tag too;
//! - `{{#claim <id> <name>}}…{{/claim}}` is a claim whose sentence is the page's text between
//!   the tags (with its own tags expanded); claim `<name>` of `results/<id>/claims.json` is its
//!   check, and the build fails when the check does not hold or there is none. The sentence is
//!   followed by its evidence ([`super::evidence`]). A claim with a sentence for either verdict
//!   writes both, `{{#claim <id> <name>}}…{{#else}}…{{/claim}}`, and its check's verdict picks
//!   one. A block stays within its paragraph. `{{#claim <id> <name>}}` alone renders the
//!   sentence of a claim still written in code (the sections not yet moved). Every claim's
//!   sentence passes the quantifier lint ([`super::wording`]) or the page fails;
//! - `{{#methods}}`, `{{#performance}}`, `{{#speed <id>}}` and `{{#ppo_vs_sb3}}` render the
//!   generated pages ([`crate::pages`]): the method table of 13.10.1, the performance page, a
//!   section's speed table and 13.8.2's comparison with stable-baselines3;
//! - `{{#chapter <words>}}` marks the chapter's words or numbers (in quotation marks when
//!   verbatim): they are the chapter's, not ours, and the prose scanner leaves them alone;
//! - `{{#cite <key>}}` and `{{#references}}` link to and list the references
//!   ([`super::references`]).
//!
//!
//! In the last pass over a page ([`expand_all`]) any other tag outside a listing is an error, as
//! is a malformed or unterminated one, with its place in the page ([`TagError`]).
//!
//! [`Part`]: crate::report::values::Part

use super::evidence;
use super::scan::{self, Tag, TagError};
use crate::pages::Sources;
use crate::report::claims::{Claim, render_field};
use crate::report::values::Value;
use crate::results;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// The opening of every tag this module expands.
/// (Sections add the tags of their generated pages, [`crate::section::Registry::pages`].)
pub const TAG_NAMES: [&str; 9] = [
    "value",
    "regenerate",
    "claim",
    "chapter",
    "methods",
    "performance",
    "speed",
    "cite",
    "references",
];

/// Refuses a section id that would name something other than a directory of `results/` (a
/// path, `..`, a hidden name): a tag reads only the results.
pub fn inside_results(id: &str) -> Result<(), String> {
    if id.is_empty() || id.starts_with('.') || id.contains(['/', '\\']) {
        return Err(format!(
            "{id:?} is not a section id (a tag reads only results/<id>/)"
        ));
    }
    Ok(())
}

/// Values and claims of the sections a page names, read once per build, the generated pages'
/// sources, and the evidence anchors used so far.
#[derive(Debug)]
pub struct Store {
    results: PathBuf,
    registry: &'static crate::section::Registry,
    values: BTreeMap<String, Vec<Value>>,
    claims: BTreeMap<String, Vec<Claim>>,
    pages: Sources,
    /// How often each evidence anchor has been used in this build: a claim quoted on two pages
    /// keeps distinct ids in the print page, which holds every page.
    anchors: BTreeMap<String, usize>,
    /// The sections read from a reader's own results (`rlbook book --results`): their claims
    /// are shown whether or not they hold there, marked when they do not.
    own: Vec<String>,
}

/// What follows the sentence of a claim that does not hold on a reader's own results.
pub const FAILS_MARK: &str =
    " <span class=\"claim-fails\"><strong>(does not hold on these results)</strong></span>";

impl Store {
    /// A store reading from `results` (the repository's `results/`, holding `<id>/values.json`)
    /// for the sections of `registry`; the peers' committed results are its sibling
    /// `tools/peers/results`.
    pub fn new(results: &Path, registry: &'static crate::section::Registry) -> Store {
        let peers = results.join("..").join(crate::pages::PEER_RESULTS);
        Store {
            registry,
            results: results.to_path_buf(),
            values: BTreeMap::new(),
            claims: BTreeMap::new(),
            pages: Sources::new(results, &peers, registry),
            anchors: BTreeMap::new(),
            own: Vec::new(),
        }
    }

    /// The store with the sections `own` read from a reader's own results: a claim of theirs
    /// that does not hold is shown with [`FAILS_MARK`] instead of failing the build.
    pub fn with_own(mut self, own: Vec<String>) -> Store {
        self.own = own;
        self
    }

    /// What follows claim `c` of section `id`: nothing when it holds, [`FAILS_MARK`] when it
    /// does not on a reader's results, else the refusal.
    fn mark(&self, id: &str, c: &Claim) -> Result<&'static str, String> {
        match refuse_unless_holds(id, c) {
            Ok(()) => Ok(""),
            Err(_) if self.own.iter().any(|o| o == id) => Ok(FAILS_MARK),
            Err(e) => Err(e),
        }
    }

    fn values(&mut self, id: &str) -> Result<&[Value], String> {
        inside_results(id)?;
        if !self.values.contains_key(id) {
            // The command line's own limits come from the code that enforces them.
            let v = match self.registry.source(id) {
                Some(v) => v,
                None => results::load_values(&self.results, id).map_err(|e| e.to_string())?,
            };
            self.values.insert(id.to_string(), v);
        }
        Ok(&self.values[id])
    }

    fn claims(&mut self, id: &str) -> Result<&[Claim], String> {
        inside_results(id)?;
        if !self.claims.contains_key(id) {
            let c = results::load_claims(&self.results, id).map_err(|e| e.to_string())?;
            self.claims.insert(id.to_string(), c);
        }
        Ok(&self.claims[id])
    }

    /// The claim `name` of section `id`.
    fn claim(&mut self, id: &str, name: &str) -> Result<Claim, String> {
        self.claims(id)?
            .iter()
            .find(|c| c.id == name)
            .cloned()
            .ok_or_else(|| format!("{id}: no claim named {name:?} (no check by that name)"))
    }

    /// Expands one tag, `{{#<kind> <args>}}`, in prose; a claim here is one whose sentence is
    /// in code.
    pub fn expand(&mut self, kind: &str, args: &str) -> Result<String, String> {
        self.expand_at(kind, args, false)
    }

    /// Expands one tag, `{{#<kind> <args>}}`, inside math (`in_math`) or in prose. In math a
    /// value is written for TeX ([`super::math::number_in_math`]), and the part `sci` writes
    /// it as a power of ten (`{{#value <id> <name>:sci[:digits]}}`: `3 \cdot 10^{−4}`), which
    /// only math can show.
    pub fn expand_at(&mut self, kind: &str, args: &str, in_math: bool) -> Result<String, String> {
        let rest = args.trim();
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
            "value" => {
                let (id, name) = id_and_name(kind, rest)?;
                let values = self.values(id)?;
                let mut words = name.split(':');
                let base = words.next().unwrap_or_default();
                if values.iter().any(|v| v.name == base && v.estimate.is_nan()) {
                    return Err(format!("{id}: {base} has no number in these results"));
                }
                if words.next() == Some("sci") {
                    if !in_math {
                        return Err(format!(
                            "{id}: {name} writes TeX (a power of ten): put the tag inside math"
                        ));
                    }
                    let digits = match words.next() {
                        None => None,
                        Some(d) => Some(
                            d.parse::<u8>()
                                .map_err(|_| format!("{id}: bad digits {d:?} in {name}"))?,
                        ),
                    };
                    let v = values
                        .iter()
                        .find(|v| v.name == base)
                        .ok_or_else(|| format!("{id}: no value named {base:?}"))?;
                    return super::math::power_of_ten(v.estimate, digits)
                        .map_err(|e| format!("{id}: {base}: {e}"));
                }
                let prose = render_field(name, values).map_err(|e| format!("{id}: {e}"))?;
                Ok(if in_math {
                    super::math::number_in_math(&prose)
                } else {
                    prose
                })
            }
            "claim" => {
                let (id, name) = id_and_name(kind, rest)?;
                let c = self.claim(id, name)?;
                if c.in_page() {
                    return Err(format!(
                        "{id}: claim {name:?} has its sentence in the page: write it as \
                         {{{{#claim {id} {name}}}}}…{{{{/claim}}}}"
                    ));
                }
                let mark = self.mark(id, &c)?;
                super::wording::check(id, &c, &c.text)?;
                Ok(format!("{}{mark}", c.text))
            }
            "regenerate" => {
                inside_results(rest)?;
                let r = self.registry.find(rest).map_err(|e| e.to_string())?;
                super::regenerate::command(&self.results, r)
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

/// The `<id> <name>` of a value or claim tag.
fn id_and_name<'a>(kind: &str, rest: &'a str) -> Result<(&'a str, &'a str), String> {
    let mut words = rest.split_whitespace();
    match (words.next(), words.next(), words.next()) {
        (Some(id), Some(name), None) => Ok((id, name)),
        _ => Err(format!("{{{{#{kind}}}}} takes <id> <name>, got {rest:?}")),
    }
}

fn refuse_unless_holds(id: &str, c: &Claim) -> Result<(), String> {
    if c.holds {
        return Ok(());
    }
    let sentence = if c.in_page() { "" } else { c.text.as_str() };
    Err(format!(
        "{id}: claim {:?} does not hold on the committed results ({}){}{sentence}",
        c.id,
        c.test,
        if sentence.is_empty() { "" } else { ": " }
    ))
}

/// Expands every tag of `text`: the last pass over a page. An unknown, malformed or
/// unterminated tag, a claim that does not hold or names no check, and a claim block that is
/// not closed (or a `{{/claim}}` that closes none) are errors, at the tag's place in `text`.
pub fn expand_all(text: &str, store: &mut Store) -> Result<String, TagError> {
    Expander::new(store).walk(text, true, &|_| true)
}

/// Expands the generated-page tags of `text` only ([`crate::pages::TAGS`]): the preprocessor
/// does this first, so that figures inside a generated page are numbered with the others.
/// Other tags are left for [`expand_all`].
pub fn expand_pages(text: &str, store: &mut Store) -> Result<String, TagError> {
    let tags: Vec<&'static str> = crate::pages::TAGS
        .iter()
        .copied()
        .chain(store.registry.pages.iter().map(|p| p.tag))
        .collect();
    Expander::new(store).walk(text, false, &|kind| tags.contains(&kind))
}

/// One page's expansion.
struct Expander<'s> {
    store: &'s mut Store,
}

impl<'s> Expander<'s> {
    fn new(store: &'s mut Store) -> Self {
        Expander { store }
    }

    /// Expands the tags of `text` that `wanted` names. `strict`: every tag outside a listing
    /// must be one of ours and well formed, and claim blocks are expanded; otherwise the other
    /// tags are left as they are.
    fn walk(
        &mut self,
        text: &str,
        strict: bool,
        wanted: &dyn Fn(&str) -> bool,
    ) -> Result<String, TagError> {
        let tags = scan::tags(text)?;
        let math = super::math::spans(text);
        let mut out = String::with_capacity(text.len());
        let mut last = 0;
        let mut i = 0;
        while i < tags.len() {
            let t = tags[i];
            let fail = |m: String| TagError::new(text, t.start, t.end, m);
            let ours = !t.close
                && (TAG_NAMES.contains(&t.kind) || self.store.registry.page(t.kind).is_some());
            if t.in_code || !strict {
                // Inside a listing (or before the last pass) a tag is expanded only when it is
                // one of ours, alone; anything else is the listing's own text.
                if ours && wanted(t.kind) {
                    out += &text[last..t.start];
                    let in_math = super::math::inside(&math, t.start);
                    out += &self
                        .store
                        .expand_at(t.kind, t.args, in_math)
                        .map_err(fail)?;
                    last = t.end;
                }
                i += 1;
                continue;
            }
            out += &text[last..t.start];
            match (t.close, t.kind) {
                (true, "claim") => {
                    return Err(fail(format!(
                        "{CLOSE} closes no claim block (a claim whose sentence is in code is \
                         written {{{{#claim <id> <name>}}}} alone)"
                    )));
                }
                (true, other) => return Err(fail(format!("unknown closing tag {other:?}"))),
                (false, "else") => {
                    return Err(fail(format!("{ELSE} outside a claim block")));
                }
                (false, "claim") => {
                    let (id, name) = id_and_name("claim", t.args).map_err(fail)?;
                    let claim = self.store.claim(id, name).map_err(fail)?;
                    if !claim.in_page() {
                        let mark = self.store.mark(id, &claim).map_err(fail)?;
                        super::wording::check(id, &claim, &claim.text).map_err(fail)?;
                        out += &claim.text;
                        out += mark;
                        last = t.end;
                        i += 1;
                        continue;
                    }
                    let block = block(text, &tags, i)?;
                    out += &self.claim_block(text, &block, id, &claim)?;
                    last = tags[block.close].end;
                    i = block.close + 1;
                    continue;
                }
                (false, kind) if ours => {
                    let in_math = super::math::inside(&math, t.start);
                    out += &self.store.expand_at(kind, t.args, in_math).map_err(fail)?;
                }
                (false, other) => return Err(fail(format!("unknown tag {other:?}"))),
            }
            last = t.end;
            i += 1;
        }
        out += &text[last..];
        Ok(out)
    }

    /// A claim block's sentence (the one its verdict picks), expanded, with its evidence.
    fn claim_block(
        &mut self,
        text: &str,
        b: &Block,
        id: &str,
        claim: &Claim,
    ) -> Result<String, TagError> {
        let open = b.open;
        let fail = |m: String| TagError::new(text, open.start, open.end, m);
        match (claim.verdict, b.split) {
            (None, Some(split)) => {
                return Err(TagError::new(
                    text,
                    split.0,
                    split.1,
                    format!(
                        "claim {:?} has one sentence, which its check must hold: {ELSE} needs \
                         a claim with a sentence for either verdict (`Claims::either`)",
                        claim.id
                    ),
                ));
            }
            (Some(_), None) => {
                return Err(fail(format!(
                    "claim {:?} has a sentence for either verdict: write the second after {ELSE}",
                    claim.id
                )));
            }
            _ => {}
        }
        let mark = self.store.mark(id, claim).map_err(fail)?;
        let parts = match b.split {
            Some((a, z)) => vec![(open.end, a), (z, b.close_start)],
            None => vec![(open.end, b.close_start)],
        };
        // Both sentences must expand, so that a broken tag in the one not shown fails too.
        let mut sentences = Vec::new();
        for (from, to) in parts {
            let raw = &text[from..to];
            super::wording::check(id, claim, raw).map_err(fail)?;
            let lead = raw.len() - raw.trim_start().len();
            let sentence = self
                .walk(raw.trim(), true, &|_| true)
                .map_err(|e| e.shifted(from + lead))?;
            if sentence.trim().is_empty() {
                return Err(fail(format!(
                    "claim {:?}: a claim block needs its sentence",
                    claim.id
                )));
            }
            sentences.push(sentence);
        }
        let shown = if claim.verdict == Some(false) {
            &sentences[1]
        } else {
            &sentences[0]
        };
        let mut anchor = evidence::anchor(id, &claim.id);
        let seen = self.store.anchors.entry(anchor.clone()).or_insert(0);
        *seen += 1;
        if *seen > 1 {
            anchor = format!("{anchor}-{seen}");
        }
        Ok(format!(
            "{}{mark}",
            evidence::render(id, claim, shown, &anchor)
        ))
    }
}

/// The closing tag of a claim block.
pub const CLOSE: &str = "{{/claim}}";
/// The tag that separates a claim's two sentences.
pub const ELSE: &str = "{{#else}}";

/// A claim block's tags: the opening, the `{{#else}}` (its start and end), the closing.
struct Block<'a> {
    open: Tag<'a>,
    split: Option<(usize, usize)>,
    close_start: usize,
    close: usize,
}

/// The block opened by `tags[i]`: its `{{/claim}}` must come before any other `{{#claim}}` and
/// within the paragraph (no blank line), with at most one `{{#else}}` between.
fn block<'a>(text: &str, tags: &[Tag<'a>], i: usize) -> Result<Block<'a>, TagError> {
    let open = tags[i];
    let unterminated = |why: &str| {
        TagError::new(
            text,
            open.start,
            open.end,
            format!("unterminated claim block: {why} (close it with {CLOSE})"),
        )
    };
    let mut split = None;
    for (j, t) in tags.iter().enumerate().skip(i + 1) {
        if has_blank_line(&text[open.end..t.start]) {
            return Err(unterminated("its paragraph ends first"));
        }
        match (t.close, t.kind) {
            (true, "claim") => {
                return Ok(Block {
                    open,
                    split,
                    close_start: t.start,
                    close: j,
                });
            }
            (false, "else") if split.is_some() => {
                return Err(TagError::new(
                    text,
                    t.start,
                    t.end,
                    format!("a claim block takes one {ELSE}"),
                ));
            }
            (false, "else") => split = Some((t.start, t.end)),
            (false, "claim") => return Err(unterminated("another {{#claim}} comes first")),
            _ => {}
        }
    }
    Err(unterminated(if has_blank_line(&text[open.end..]) {
        "its paragraph ends first"
    } else {
        "the page ends first"
    }))
}

/// Whether `s` holds a blank line (a paragraph's end) strictly inside it.
fn has_blank_line(s: &str) -> bool {
    let lines: Vec<&str> = s.split('\n').collect();
    lines.len() > 2
        && lines[1..lines.len() - 1]
            .iter()
            .any(|l| l.trim().is_empty())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::report::claims::{Check, Claims, Rel};

    /// A results directory with section `x`: value `a.b` and claims `yes` (holds, sentence in
    /// code), `no` (does not), `page` (holds, sentence in the page), `page_no` (does not) and
    /// `pair` (a sentence for either verdict, whose check fails).
    fn store() -> (tempfile::TempDir, Store) {
        let dir = tempfile::tempdir().unwrap();
        let sec = dir.path().join("x");
        std::fs::create_dir_all(&sec).unwrap();
        let values = vec![
            Value::number("a.b", -1.26, "", "test", 1),
            Value::number("big", 1234.0, "", "test", 0),
            Value::number("lr", 0.0003, "", "test", 4),
        ];
        std::fs::write(
            sec.join("values.json"),
            serde_json::to_string(&values).unwrap(),
        )
        .unwrap();
        let holds = || Check::Compare {
            left: 1.0,
            rel: Rel::Less,
            right: 2.0,
        };
        let fails = || Check::Compare {
            left: 3.0,
            rel: Rel::Less,
            right: 2.0,
        };
        let mut c = Claims::new(&values);
        c.add("yes", "it holds", holds());
        c.add("no", "it fails", fails());
        c.check("page", holds());
        c.check("page_no", fails());
        c.either("pair", fails());
        std::fs::write(
            sec.join("claims.json"),
            serde_json::to_string(&c.finish().unwrap()).unwrap(),
        )
        .unwrap();
        let store = Store::new(dir.path(), &crate::reproductions::BOOK);
        (dir, store)
    }

    fn error(page: &str) -> (usize, String) {
        let (_dir, mut store) = store();
        let e = expand_all(page, &mut store).expect_err(page);
        (scan::line_of(page, e.at), e.message)
    }

    #[test]
    fn expands_values_and_refuses_false_claims() {
        let (_dir, mut store) = store();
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

    #[test]
    fn values_inside_math_are_written_for_tex() {
        let (_dir, mut store) = store();
        let out = expand_all(
            "$n = {{#value x big}}$ of {{#value x big}}, $$\\eta = {{#value x lr:sci}}$$ \
             ({{#value x lr}}), `$code$ {{#value x big}}` and $x {{#value x lr:sci:1}}$",
            &mut store,
        )
        .unwrap();
        assert_eq!(
            out,
            "$n = 1{,}234$ of 1,234, $$\\eta = 3 \\cdot 10^{−4}$$ (0.0003), \
             `$code$ 1,234` and $x 3.0 \\cdot 10^{−4}$"
        );
        // A power of ten is TeX: in prose it would show as its source.
        let (_, message) = error("The rate {{#value x lr:sci}}.");
        assert!(message.contains("put the tag inside math"), "{message}");
        let (_, message) = error("$ {{#value x lr:sci:k}} $");
        assert!(message.contains("bad digits"), "{message}");
    }

    #[test]
    fn a_claim_block_is_the_pages_sentence_with_its_evidence() {
        let (_dir, mut store) = store();
        let out = expand_all(
            "Before. {{#claim x page}}\nThe value is {{#value x a.b}}.\n{{/claim}} After.",
            &mut store,
        )
        .unwrap();
        assert!(
            out.starts_with("Before. <span class=\"rlbook-claim\">The value is −1.3.</span>"),
            "{out}"
        );
        assert!(out.contains("two exact numbers, 1 &lt; 2."), "{out}");
        assert!(out.ends_with("</span></span> After."), "{out}");
        // The same claim twice in a build gets two anchors.
        let (_dir, mut store) = super::tests::store();
        let twice = expand_all(
            "{{#claim x page}}A{{/claim}} {{#claim x page}}B{{/claim}}",
            &mut store,
        )
        .unwrap();
        assert!(
            twice.contains("id=\"evidence-x-page\"") && twice.contains("id=\"evidence-x-page-2\"")
        );
    }

    #[test]
    fn the_verdict_picks_one_of_two_sentences() {
        let (_dir, mut store) = store();
        let out = expand_all(
            "{{#claim x pair}}It is.{{#else}}It is not shown.{{/claim}}",
            &mut store,
        )
        .unwrap();
        assert!(
            out.contains(">It is not shown.</span>") && !out.contains("It is."),
            "{out}"
        );
        assert!(out.contains("second of its two sentences"));
    }

    #[test]
    fn claim_blocks_fail_where_they_are_wrong() {
        let cases = [
            // A check that does not hold, and a name with no check.
            ("a\n{{#claim x page_no}}S{{/claim}}", 2, "does not hold"),
            (
                "{{#claim x nothing}}S{{/claim}}",
                1,
                "no check by that name",
            ),
            // Not closed: at the end of the page, of the paragraph, or before another claim.
            ("a\nb {{#claim x page}}S", 2, "the page ends first"),
            (
                "{{#claim x page}}S\n\nMore.\n",
                1,
                "its paragraph ends first",
            ),
            (
                "{{#claim x page}}S\n\nT{{/claim}}",
                1,
                "its paragraph ends first",
            ),
            (
                "{{#claim x page}}S {{#claim x page}}T{{/claim}}",
                1,
                "another {{#claim}}",
            ),
            // A closing or an else with no block, a stray closing after an inline claim.
            ("a\n\n{{/claim}}", 3, "closes no claim block"),
            (
                "{{#claim x yes}} more{{/claim}}",
                1,
                "closes no claim block",
            ),
            ("x {{#else}}", 1, "outside a claim block"),
            // An else for a one-sentence claim, none for a two-sentence one, or two.
            (
                "{{#claim x page}}S\n{{#else}}T{{/claim}}",
                2,
                "has one sentence",
            ),
            ("{{#claim x pair}}S{{/claim}}", 1, "either verdict"),
            (
                "{{#claim x pair}}S{{#else}}T{{#else}}U{{/claim}}",
                1,
                "takes one",
            ),
            // The page's sentence in a block, and a page sentence used inline.
            ("{{#claim x page}}{{/claim}}", 1, "needs its sentence"),
            ("{{#claim x page}} alone", 1, "unterminated"),
            // A broken tag inside the sentence, even the one not shown.
            (
                "{{#claim x page}}S\n{{#value x}}{{/claim}}",
                2,
                "takes <id> <name>",
            ),
            (
                "{{#claim x pair}}S{{#else}}T {{#valeu x a.b}}{{/claim}}",
                1,
                "unknown tag",
            ),
        ];
        for (page, line, what) in cases {
            let (l, message) = error(page);
            assert!(message.contains(what), "{page:?}: {message}");
            assert_eq!(l, line, "{page:?}: {message}");
        }
    }

    #[test]
    fn unknown_malformed_and_unterminated_tags_fail_at_their_line() {
        let cases = [
            (
                "one\n\nThe {{#valeu 13.9.2 config.seeds}} seeds.",
                3,
                "unknown tag \"valeu\"",
            ),
            ("one\n{{#value 13.9.2}}", 2, "takes <id> <name>"),
            ("one\ntwo\n{{#value x a.b and more", 3, "unterminated tag"),
            ("{{#value x a.b {{#value x a.b}}", 1, "unterminated tag"),
            ("a {{/value}}", 1, "unknown closing tag"),
            ("{{#figure x a.svg}} left over", 1, "unknown tag"),
        ];
        for (page, line, what) in cases {
            let (l, message) = error(page);
            assert!(message.contains(what), "{page:?}: {message}");
            assert_eq!(l, line, "{page:?}: {message}");
        }
        // A listing's own text is not a tag, and the generated-page pass leaves others alone.
        let (_dir, mut store) = store();
        let code = "```rust\nformat!(\"{{#{kind} {{/x}}\");\n```\n{{#value x a.b}}";
        assert!(expand_all(code, &mut store).unwrap().ends_with("−1.3"));
        let early = "{{#valeu x}} {{#claim x page}}S{{/claim}}";
        assert_eq!(expand_pages(early, &mut store).unwrap(), early);
    }
}
