//! Claims as data: each quantitative or comparative sentence of a page is a [`Claim`], with the
//! check that decides it. A reproduction builds them with [`Claims`]; they are written to
//! `results/<id>/claims.json`, a claim that does not hold fails `rlbook check` and the tests, and
//! the book refuses to render it.
//!
//! The sentence lives in the page, `{{#claim <id> <name>}}…{{/claim}}` ([`Claims::check`]; the
//! code holds only the check, and the stored claim has no `text`), or, for a page offering one
//! sentence for each verdict, `{{#claim <id> <name>}}…{{#else}}…{{/claim}}` ([`Claims::either`]).
//! Sections not yet moved to that shape keep a template in code ([`Claims::add`]), rendered into
//! `text` and shown by `{{#claim <id> <name>}}` alone. Templates name values as `{name}` (the
//! whole value with its interval) or `{name:part}` (`estimate`, `low`, `high`, `n`, `abs`),
//! optionally with decimals, `{name:estimate:2}`.

use super::values::{Part, Value};
use crate::stats::onesided::{self, PValue};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// The significance level of every ordering claim, after Holm's adjustment within the page.
pub const ALPHA: f64 = 0.05;

/// A sentence's check and its verdict (and, for a sentence still written in code, the sentence
/// and the values it uses).
#[derive(Debug, Clone, PartialEq, Deserialize)]
pub struct Claim {
    /// Name, unique within its reproduction, e.g. `sarsa_safer_than_needed`.
    pub id: String,
    /// The rendered sentence (markdown) of a claim whose sentence is written in code; empty (and
    /// absent from `claims.json`) when the page holds the sentence.
    #[serde(default)]
    pub text: String,
    /// Whether the page's sentence is backed by the check on these results: the check's verdict,
    /// or always true for a claim with a sentence for either verdict ([`Claim::verdict`]).
    pub holds: bool,
    /// For a claim whose page gives one sentence for each verdict
    /// (`{{#claim}}…{{#else}}…{{/claim}}`), the check's verdict: `true` picks the first
    /// sentence. `None` for a claim with one sentence, which must hold.
    #[serde(default)]
    pub verdict: Option<bool>,
    /// The check, e.g. `order: exact permutation test, Holm-adjusted` or `exact within 1e-9`.
    pub test: String,
    /// Names of the values a sentence written in code quotes (empty, and absent from
    /// `claims.json`, when the page holds the sentence).
    #[serde(default)]
    pub values: Vec<String>,
    /// The numbers the check used (estimates, references, tolerances, p-values); NaN where a
    /// run has none (too few seeds for a test), written as `null`.
    #[serde(deserialize_with = "numbers_with_null")]
    pub numbers: BTreeMap<String, f64>,
}

/// Reads a claim's numbers, a `null` (JSON has no NaN; serde_json writes NaN so) as NaN.
fn numbers_with_null<'de, D: serde::Deserializer<'de>>(
    d: D,
) -> Result<BTreeMap<String, f64>, D::Error> {
    let raw = BTreeMap::<String, Option<f64>>::deserialize(d)?;
    Ok(raw
        .into_iter()
        .map(|(k, v)| (k, v.unwrap_or(f64::NAN)))
        .collect())
}

impl Claim {
    /// Where the margin of an equivalence check comes from, as the section declared it
    /// ([`Check::Indistinguishable`]); `None` for a check that names no source.
    pub fn margin_basis(&self) -> Option<&str> {
        self.test.split_once(MARGIN_FROM).map(|(_, basis)| basis)
    }

    /// Whether the page holds this claim's sentence (`{{#claim}}…{{/claim}}`) rather than the
    /// code.
    pub fn in_page(&self) -> bool {
        self.text.is_empty()
    }

    /// The kind of check that decided the claim, read back from [`Claim::test`] (whose formats
    /// [`Claims::finish`] writes); `None` for a test text no check of this module writes.
    pub fn decided_by(&self) -> Option<Decided<'_>> {
        let t = self.test.as_str();
        if let Some(rel) = t
            .strip_prefix("compare: left ")
            .and_then(|r| r.strip_suffix(" right"))
        {
            return Some(Decided::Compare { rel });
        }
        if t.starts_with("exact reference within ") {
            return Some(Decided::Exact);
        }
        if t.starts_with("count: ") {
            return Some(Decided::Count);
        }
        if t.starts_with(PAIRS_TEST) {
            return Some(Decided::Pairs);
        }
        if let Some(rest) = t.strip_prefix("trend (") {
            let (shape, rest) = rest.split_once("): ")?;
            let method = rest.split(", one-sided").next()?;
            return Some(Decided::Trend { shape, method });
        }
        let (what, rest) = t.split_once(": ")?;
        let method = rest.split(", one-sided").next()?;
        Some(Decided::Test { what, method })
    }
}

/// The kind of check behind a stored claim (see [`Claim::decided_by`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Decided<'a> {
    /// Two deterministic numbers, `left` and `right` in `numbers`, in the relation `rel`
    /// (`<`, `<=`, `>`, `>=`, `==`).
    Compare {
        /// The relation's symbol.
        rel: &'a str,
    },
    /// Agreement with an exact reference (`value`, `reference`, `tolerance`).
    Exact,
    /// A count `k` of `n` within `at_least..=at_most`.
    Count,
    /// Every member of one group below every member of another: `k` of the `n` pairs are
    /// ([`Check::EveryBelow`]).
    Pairs,
    /// A trend over a window of per-seed curves, tested over seeds and Holm-adjusted within
    /// the page ([`Check::Trend`]; `change`, `from`, `to`, `n`, `p`, `p_holm`, `family`).
    Trend {
        /// `falls`, `rises` or `flat` ([`Shape::word`]).
        shape: &'a str,
        /// The test over seeds.
        method: &'a str,
    },
    /// A one-sided test over seeds, Holm-adjusted within the page (`p`, `p_holm`, `family`).
    Test {
        /// What is compared: `order`, `paired order (differences by seed)`, `one-sample
        /// order` or `equivalence (TOST)`.
        what: &'a str,
        /// The test, e.g. `Welch t-test` or `exact permutation test`.
        method: &'a str,
    },
}

/// `claims.json`'s form of a claim: a claim whose sentence is in the page has no `text` and no
/// `values`, and only a claim with a sentence for either verdict has a `verdict`; the other
/// fields keep their order.
#[derive(Serialize)]
struct Stored<'a> {
    id: &'a str,
    #[serde(skip_serializing_if = "Option::is_none")]
    text: Option<&'a str>,
    holds: bool,
    #[serde(skip_serializing_if = "Option::is_none")]
    verdict: Option<bool>,
    test: &'a str,
    #[serde(skip_serializing_if = "Option::is_none")]
    values: Option<&'a [String]>,
    numbers: &'a BTreeMap<String, f64>,
}

impl Serialize for Claim {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let code = !self.in_page();
        Stored {
            id: &self.id,
            text: code.then_some(self.text.as_str()),
            holds: self.holds,
            verdict: self.verdict,
            test: &self.test,
            values: code.then_some(self.values.as_slice()),
            numbers: &self.numbers,
        }
        .serialize(s)
    }
}

/// How two deterministic numbers relate.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Rel {
    /// left < right
    Less,
    /// left <= right
    AtMost,
    /// left > right
    Greater,
    /// left >= right
    AtLeast,
    /// left == right (exactly)
    Equal,
}

impl Rel {
    fn holds(self, l: f64, r: f64) -> bool {
        match self {
            Rel::Less => l < r,
            Rel::AtMost => l <= r,
            Rel::Greater => l > r,
            Rel::AtLeast => l >= r,
            Rel::Equal => l == r,
        }
    }
    fn symbol(self) -> &'static str {
        match self {
            Rel::Less => "<",
            Rel::AtMost => "<=",
            Rel::Greater => ">",
            Rel::AtLeast => ">=",
            Rel::Equal => "==",
        }
    }
}

/// What decides a claim.
#[derive(Debug, Clone, PartialEq)]
pub enum Check {
    /// Two deterministic numbers (exact solutions, counts, one seed's figures) in a relation.
    Compare {
        /// Left-hand side.
        left: f64,
        /// The relation.
        rel: Rel,
        /// Right-hand side.
        right: f64,
    },
    /// Agreement with an exact reference: |value − reference| <= tol.
    Exact {
        /// The computed number.
        value: f64,
        /// The exact reference.
        reference: f64,
        /// Absolute tolerance.
        tol: f64,
    },
    /// A count of runs out of n, within an inclusive range.
    Count {
        /// Runs with the property.
        k: u64,
        /// All runs.
        n: u64,
        /// Smallest k for which the sentence holds.
        at_least: u64,
        /// Largest k for which the sentence holds.
        at_most: u64,
    },
    /// mean(a) > mean(b) + shift over seeds (one number per seed), one-sided, Holm-adjusted
    /// within the page. `paired` when the two share seeds or common random numbers.
    Greater {
        /// Per-seed numbers of the side claimed larger.
        a: Vec<f64>,
        /// Per-seed numbers of the other side.
        b: Vec<f64>,
        /// The difference claimed at least.
        shift: f64,
        /// Paired by seed.
        paired: bool,
    },
    /// mean(a) > reference over seeds (one-sample, one-sided, Holm-adjusted within the page).
    Above {
        /// Per-seed numbers.
        a: Vec<f64>,
        /// The reference.
        reference: f64,
    },
    /// mean(a) < reference over seeds (one-sample, one-sided, Holm-adjusted within the page).
    Below {
        /// Per-seed numbers.
        a: Vec<f64>,
        /// The reference.
        reference: f64,
    },
    /// |mean(a) − mean(b)| < margin, by two one-sided tests (margin fixed before looking).
    Equivalent {
        /// One sample.
        a: Vec<f64>,
        /// The other.
        b: Vec<f64>,
        /// The equivalence margin.
        margin: f64,
    },
    /// [`Check::Equivalent`] ("indistinguishable", "no better than") with the margin's source
    /// said: the same test, and the evidence names where the margin comes from.
    Indistinguishable {
        /// One sample.
        a: Vec<f64>,
        /// The other.
        b: Vec<f64>,
        /// The equivalence margin.
        margin: f64,
        /// Where the margin comes from (the chapter, a published spread, an exact bound), in
        /// words, e.g. `a tenth of a step, whose cost is one reward unit`.
        basis: String,
    },
    /// "Every a in A below every b in B": the pairs (a_i, b_j) with a_i < b_j, counted out of
    /// |A|·|B|; it holds when every pair is. Build it with [`Check::every_below`].
    EveryBelow {
        /// The members claimed below.
        a: Vec<f64>,
        /// The members claimed above.
        b: Vec<f64>,
    },
    /// A trend over a window of per-seed curves: each seed's least-squares change over points
    /// `from..=to` of its curve (slope times the window's length), tested over seeds:
    /// "falls" / "still falling at the end" (mean change below zero), "rises", or "levels
    /// off" / "no trend" (mean change within ±margin, two one-sided tests). One-sided,
    /// Holm-adjusted within the page like the other tests.
    Trend {
        /// One curve per seed, all at least `to + 1` long.
        curves: Vec<Vec<f64>>,
        /// First point of the window.
        from: usize,
        /// Last point of the window (inclusive).
        to: usize,
        /// What the sentence says the curves do over the window.
        shape: Shape,
    },
}

/// What a [`Check::Trend`] claims its curves do over the window.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Shape {
    /// They fall: the mean change over the window is below zero.
    Falls,
    /// They rise: the mean change over the window is above zero.
    Rises,
    /// They level off: the mean change over the window is within ±margin.
    Flat {
        /// The largest change over the whole window that still counts as level.
        margin: f64,
    },
}

impl Shape {
    /// The word stored in the claim's test, `trend (<word>)`.
    pub fn word(self) -> &'static str {
        match self {
            Shape::Falls => "falls",
            Shape::Rises => "rises",
            Shape::Flat { .. } => "flat",
        }
    }
}

/// The opening of the stored test of a [`Check::EveryBelow`].
const PAIRS_TEST: &str = "count of pairs: ";

/// What separates an equivalence test from its margin's source in the stored test.
const MARGIN_FROM: &str = "; margin from: ";

impl Check {
    /// "Every a in `a` below every b in `b`" ([`Check::EveryBelow`]).
    pub fn every_below(a: &[f64], b: &[f64]) -> Check {
        Check::EveryBelow {
            a: a.to_vec(),
            b: b.to_vec(),
        }
    }

    /// "All n", "every", "each", "always": `k` of `n` have the property, and all must.
    pub fn all(k: usize, n: usize) -> Check {
        Check::count(k, n, n, n)
    }

    /// "None", "never", "no …": `k` of `n` have the property, and none may.
    pub fn none(k: usize, n: usize) -> Check {
        Check::count(k, n, 0, 0)
    }

    /// "Most": `k` of `n` have the property, and more than half must.
    pub fn most(k: usize, n: usize) -> Check {
        Check::count(k, n, n / 2 + 1, n)
    }

    /// `k` of `n` have the property, and the sentence holds for `at_least..=at_most` of them
    /// ([`Check::Count`]).
    pub fn count(k: usize, n: usize, at_least: usize, at_most: usize) -> Check {
        Check::Count {
            k: k as u64,
            n: n as u64,
            at_least: at_least as u64,
            at_most: at_most as u64,
        }
    }

    /// `left rel right`, two deterministic numbers ([`Check::Compare`]).
    pub fn compare(left: f64, rel: Rel, right: f64) -> Check {
        Check::Compare { left, rel, right }
    }

    /// `value` within `tol` of the exact `reference` ([`Check::Exact`]).
    pub fn exact(value: f64, reference: f64, tol: f64) -> Check {
        Check::Exact {
            value,
            reference,
            tol,
        }
    }

    /// mean(a) > mean(b) over seeds, `paired` when they share seeds ([`Check::Greater`]
    /// with no shift).
    pub fn greater(a: &[f64], b: &[f64], paired: bool) -> Check {
        Check::Greater {
            a: a.to_vec(),
            b: b.to_vec(),
            shift: 0.0,
            paired,
        }
    }

    /// mean(a) > `reference` over seeds ([`Check::Above`]).
    pub fn above(a: &[f64], reference: f64) -> Check {
        Check::Above {
            a: a.to_vec(),
            reference,
        }
    }

    /// mean(a) < `reference` over seeds ([`Check::Below`]).
    pub fn below(a: &[f64], reference: f64) -> Check {
        Check::Below {
            a: a.to_vec(),
            reference,
        }
    }
}

/// Each curve's least-squares change over points `from..=to`: its slope per point times
/// `to − from`. NaN for a curve too short for the window or a window of one point.
pub fn window_changes(curves: &[Vec<f64>], from: usize, to: usize) -> Vec<f64> {
    curves
        .iter()
        .map(|c| {
            if to <= from || c.len() <= to {
                return f64::NAN;
            }
            let ys = &c[from..=to];
            let m = ys.len() as f64;
            let x_mean = (m - 1.0) / 2.0;
            let y_mean = ys.iter().sum::<f64>() / m;
            let (mut sxy, mut sxx) = (0.0, 0.0);
            for (i, y) in ys.iter().enumerate() {
                let dx = i as f64 - x_mean;
                sxy += dx * (y - y_mean);
                sxx += dx * dx;
            }
            sxy / sxx * (to - from) as f64
        })
        .collect()
}

/// The one-sided p-value of a trend: a test over seeds of the per-seed changes.
fn trend_p(changes: &[f64], shape: Shape) -> PValue {
    if changes.iter().any(|d| d.is_nan()) {
        // A window the curves do not cover supports nothing.
        let mut p = onesided::greater_than(&[0.0, 0.0], 0.0);
        p.p = 1.0;
        return p;
    }
    let neg: Vec<f64> = changes.iter().map(|x| -x).collect();
    match shape {
        Shape::Falls => onesided::greater_than(&neg, 0.0),
        Shape::Rises => onesided::greater_than(changes, 0.0),
        Shape::Flat { margin } => {
            // mean > −margin and mean < margin: the larger of the two one-sided p-values.
            let lower = onesided::greater_than(changes, -margin);
            let upper = onesided::greater_than(&neg, -margin);
            if lower.p >= upper.p { lower } else { upper }
        }
    }
}

/// Where a pending claim's sentence is.
enum Sentence {
    /// A template in code, rendered into [`Claim::text`].
    Code(String),
    /// In the page, which must hold.
    Page,
    /// In the page, one sentence for each verdict.
    Either,
}

struct Pending {
    id: String,
    sentence: Sentence,
    check: Check,
}

/// Collects a page's claims, decides them, applies Holm's adjustment across the page's tests,
/// and renders their sentences from the page's values.
pub struct Claims<'a> {
    values: &'a [Value],
    pending: Vec<Pending>,
}

impl<'a> Claims<'a> {
    /// A builder whose sentences quote `values`.
    pub fn new(values: &'a [Value]) -> Self {
        Claims {
            values,
            pending: Vec::new(),
        }
    }

    /// Adds a claim whose sentence is written in code: `template` is the sentence (see the
    /// module doc for `{name}` fields). Sections moving to the page's own sentences use
    /// [`Claims::check`] instead.
    pub fn add(&mut self, id: &str, template: &str, check: Check) {
        self.pending.push(Pending {
            id: id.to_string(),
            sentence: Sentence::Code(template.to_string()),
            check,
        });
    }

    /// Adds the check of a sentence the page writes, `{{#claim <section> <id>}}…{{/claim}}`:
    /// the book fails to build when it does not hold.
    pub fn check(&mut self, id: &str, check: Check) {
        self.pending.push(Pending {
            id: id.to_string(),
            sentence: Sentence::Page,
            check,
        });
    }

    /// Adds the check of a page's pair of sentences, `{{#claim <section> <id>}}…{{#else}}…
    /// {{/claim}}`: the first is shown when the check holds, the second (which says only what
    /// a failed check supports, e.g. "these seeds do not show …") when it does not.
    pub fn either(&mut self, id: &str, check: Check) {
        self.pending.push(Pending {
            id: id.to_string(),
            sentence: Sentence::Either,
            check,
        });
    }

    /// Decides every claim and renders it. Fails on a template naming an unknown value or a
    /// duplicate claim id (bugs in the reproduction, not in the data).
    pub fn finish(self) -> crate::Result<Vec<Claim>> {
        // The raw one-sided p-values of the statistical claims, in order.
        let mut raw: Vec<(usize, PValue)> = Vec::new();
        for (i, c) in self.pending.iter().enumerate() {
            let p = match &c.check {
                Check::Greater {
                    a,
                    b,
                    shift,
                    paired,
                } => Some(if *paired {
                    let d: Vec<f64> = a.iter().zip(b).map(|(x, y)| x - y).collect();
                    onesided::greater_than(&d, *shift)
                } else {
                    onesided::greater(a, b, *shift)
                }),
                Check::Above { a, reference } => Some(onesided::greater_than(a, *reference)),
                Check::Below { a, reference } => {
                    let neg: Vec<f64> = a.iter().map(|x| -x).collect();
                    Some(onesided::greater_than(&neg, -reference))
                }
                Check::Equivalent { a, b, margin }
                | Check::Indistinguishable { a, b, margin, .. } => {
                    Some(onesided::equivalent(a, b, *margin))
                }
                Check::Trend {
                    curves,
                    from,
                    to,
                    shape,
                } => Some(trend_p(&window_changes(curves, *from, *to), *shape)),
                _ => None,
            };
            if let Some(p) = p {
                raw.push((i, p));
            }
        }
        let adjusted = onesided::holm(&raw.iter().map(|(_, p)| p.p).collect::<Vec<_>>());
        let family = raw.len();
        let mut out = Vec::new();
        let mut seen = std::collections::BTreeSet::new();
        for (i, c) in self.pending.into_iter().enumerate() {
            if !seen.insert(c.id.clone()) {
                return Err(crate::Error::format(
                    format!("claim {}", c.id),
                    "duplicate claim id",
                ));
            }
            let (text, used) = match &c.sentence {
                Sentence::Code(template) => render(template, self.values)
                    .map_err(|e| crate::Error::format(format!("claim {}", c.id), e))?,
                Sentence::Page | Sentence::Either => (String::new(), Vec::new()),
            };
            let mut numbers = BTreeMap::new();
            let (holds, test) = match &c.check {
                Check::Compare { left, rel, right } => {
                    numbers.insert("left".into(), *left);
                    numbers.insert("right".into(), *right);
                    (
                        rel.holds(*left, *right),
                        format!("compare: left {} right", rel.symbol()),
                    )
                }
                Check::Exact {
                    value,
                    reference,
                    tol,
                } => {
                    numbers.insert("value".into(), *value);
                    numbers.insert("reference".into(), *reference);
                    numbers.insert("tolerance".into(), *tol);
                    (
                        (value - reference).abs() <= *tol,
                        format!("exact reference within {tol:e}"),
                    )
                }
                Check::Count {
                    k,
                    n,
                    at_least,
                    at_most,
                } => {
                    numbers.insert("k".into(), *k as f64);
                    numbers.insert("n".into(), *n as f64);
                    numbers.insert("at_least".into(), *at_least as f64);
                    numbers.insert("at_most".into(), *at_most as f64);
                    (
                        k >= at_least && k <= at_most && k <= n,
                        format!("count: {at_least} <= k <= {at_most} of n"),
                    )
                }
                Check::EveryBelow { a, b } => {
                    let k = a
                        .iter()
                        .map(|x| b.iter().filter(|y| x < *y).count())
                        .sum::<usize>();
                    let n = a.len() * b.len();
                    numbers.insert("k".into(), k as f64);
                    numbers.insert("n".into(), n as f64);
                    numbers.insert("at_least".into(), n as f64);
                    numbers.insert("at_most".into(), n as f64);
                    numbers.insert("n_a".into(), a.len() as f64);
                    numbers.insert("n_b".into(), b.len() as f64);
                    (
                        n > 0 && k == n,
                        format!("{PAIRS_TEST}every a below every b, all n pairs"),
                    )
                }
                check => {
                    let j = raw
                        .iter()
                        .position(|(idx, _)| *idx == i)
                        .expect("every statistical claim has a p-value");
                    let p = raw[j].1;
                    numbers.insert("p".into(), p.p);
                    numbers.insert("p_holm".into(), adjusted[j]);
                    numbers.insert("family".into(), family as f64);
                    let what = match check {
                        Check::Greater {
                            a,
                            b,
                            shift,
                            paired: true,
                        } => {
                            numbers.insert("mean_a".into(), crate::stats::mean(a));
                            numbers.insert("mean_b".into(), crate::stats::mean(b));
                            numbers.insert("shift".into(), *shift);
                            numbers.insert("n".into(), a.len() as f64);
                            "paired order (differences by seed)".to_string()
                        }
                        Check::Greater { a, b, shift, .. } => {
                            numbers.insert("mean_a".into(), crate::stats::mean(a));
                            numbers.insert("mean_b".into(), crate::stats::mean(b));
                            numbers.insert("shift".into(), *shift);
                            numbers.insert("n_a".into(), a.len() as f64);
                            numbers.insert("n_b".into(), b.len() as f64);
                            "order".to_string()
                        }
                        Check::Above { a, reference } | Check::Below { a, reference } => {
                            numbers.insert("mean".into(), crate::stats::mean(a));
                            numbers.insert("reference".into(), *reference);
                            numbers.insert("n".into(), a.len() as f64);
                            "one-sample order".to_string()
                        }
                        Check::Equivalent { a, b, margin }
                        | Check::Indistinguishable { a, b, margin, .. } => {
                            numbers.insert("mean_a".into(), crate::stats::mean(a));
                            numbers.insert("mean_b".into(), crate::stats::mean(b));
                            numbers.insert("margin".into(), *margin);
                            "equivalence (TOST)".to_string()
                        }
                        Check::Trend {
                            curves,
                            from,
                            to,
                            shape,
                        } => {
                            let changes = window_changes(curves, *from, *to);
                            numbers.insert("change".into(), crate::stats::mean(&changes));
                            numbers.insert("from".into(), *from as f64);
                            numbers.insert("to".into(), *to as f64);
                            numbers.insert("n".into(), curves.len() as f64);
                            if let Shape::Flat { margin } = shape {
                                numbers.insert("margin".into(), *margin);
                            }
                            format!("trend ({})", shape.word())
                        }
                        _ => unreachable!("deterministic checks are handled above"),
                    };
                    let basis = match check {
                        Check::Indistinguishable { basis, .. } => format!("{MARGIN_FROM}{basis}"),
                        _ => String::new(),
                    };
                    (
                        adjusted[j] < ALPHA,
                        format!(
                            "{what}: {}, one-sided, Holm-adjusted over {family} tests, alpha {ALPHA}{basis}",
                            p.method.label()
                        ),
                    )
                }
            };
            let either = matches!(c.sentence, Sentence::Either);
            out.push(Claim {
                id: c.id,
                text,
                holds: holds || either,
                verdict: either.then_some(holds),
                test,
                values: used,
                numbers,
            });
        }
        Ok(out)
    }
}

/// Renders a template's `{name[:part[:digits]]}` fields from `values`; returns the text and the
/// value names used. `{{` and `}}` stand for literal braces (for TeX).
pub fn render(template: &str, values: &[Value]) -> Result<(String, Vec<String>), String> {
    let mut out = String::new();
    let mut used = Vec::new();
    let mut rest = template;
    while let Some(pos) = rest.find(['{', '}']) {
        out += &rest[..pos];
        let tail = &rest[pos..];
        if let Some(after) = tail.strip_prefix("{{") {
            out.push('{');
            rest = after;
            continue;
        }
        if let Some(after) = tail.strip_prefix("}}") {
            out.push('}');
            rest = after;
            continue;
        }
        if tail.starts_with('}') {
            return Err(format!("unmatched '}}' in {template:?}"));
        }
        let end = tail
            .find('}')
            .ok_or_else(|| format!("unclosed field in {template:?}"))?;
        let field = &tail[1..end];
        out += &render_field(field, values)?;
        let name = field.split(':').next().unwrap_or_default().to_string();
        if !used.contains(&name) {
            used.push(name);
        }
        rest = &tail[end + 1..];
    }
    out += rest;
    Ok((out, used))
}

/// Renders one `name[:part[:digits]]` field.
pub fn render_field(field: &str, values: &[Value]) -> Result<String, String> {
    let mut words = field.split(':');
    let name = words.next().unwrap_or_default();
    let part = match words.next() {
        None | Some("") => Part::Full,
        Some(w) => Part::parse(w).ok_or_else(|| format!("unknown part {w:?} in {{{field}}}"))?,
    };
    let digits = match words.next() {
        None => None,
        Some(d) => Some(
            d.parse::<u8>()
                .map_err(|_| format!("bad digits {d:?} in {{{field}}}"))?,
        ),
    };
    let v = values
        .iter()
        .find(|v| v.name == name)
        .ok_or_else(|| format!("no value named {name:?}"))?;
    v.render(part, digits)
        .ok_or_else(|| format!("value {name:?} has no {part:?}"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_constructors_build_the_checks_they_name() {
        let count = |k, n, at_least, at_most| Check::Count {
            k,
            n,
            at_least,
            at_most,
        };
        assert_eq!(Check::all(4, 5), count(4, 5, 5, 5));
        assert_eq!(Check::none(1, 5), count(1, 5, 0, 0));
        // "Most" is more than half: 3 of 5, 3 of 4.
        assert_eq!(Check::most(3, 5), count(3, 5, 3, 5));
        assert_eq!(Check::most(2, 4), count(2, 4, 3, 4));
        assert_eq!(Check::count(1, 9, 2, 8), count(1, 9, 2, 8));
        let (a, b) = (vec![1.0, 2.0], vec![0.5]);
        let greater = Check::Greater {
            a: a.clone(),
            b: b.clone(),
            shift: 0.0,
            paired: true,
        };
        assert_eq!(Check::greater(&a, &b, true), greater);
        let above = Check::Above {
            a: a.clone(),
            reference: 0.25,
        };
        assert_eq!(Check::above(&a, 0.25), above);
        let below = Check::Below {
            a: a.clone(),
            reference: 3.0,
        };
        assert_eq!(Check::below(&a, 3.0), below);
        let compare = Check::Compare {
            left: 1.0,
            rel: Rel::AtMost,
            right: 2.0,
        };
        assert_eq!(Check::compare(1.0, Rel::AtMost, 2.0), compare);
        let exact = Check::Exact {
            value: 1.0,
            reference: 1.5,
            tol: 0.5,
        };
        assert_eq!(Check::exact(1.0, 1.5, 0.5), exact);
    }

    fn values() -> Vec<Value> {
        vec![
            Value::number("a", 2.5, "", "test", 1),
            Value::count("k", 7, "seeds", "test"),
        ]
    }

    #[test]
    fn templates_render_values_and_literal_braces() {
        let (t, used) = render("x {a} and {k} of {{n}}, {a:estimate:3}", &values()).unwrap();
        assert_eq!(t, "x 2.5 and 7 of {n}, 2.500");
        assert_eq!(used, vec!["a".to_string(), "k".to_string()]);
        assert!(render("{missing}", &values()).is_err());
        assert!(render("{a:bogus}", &values()).is_err());
    }

    #[test]
    fn false_claims_are_decided_false_and_holm_applies() {
        let v = values();
        let mut c = Claims::new(&v);
        c.add(
            "cmp",
            "{a} is above 3",
            Check::Compare {
                left: 2.5,
                rel: Rel::Greater,
                right: 3.0,
            },
        );
        c.add(
            "count",
            "{k} of 10",
            Check::Count {
                k: 7,
                n: 10,
                at_least: 7,
                at_most: 7,
            },
        );
        let big = [10.0, 11.0, 12.0, 13.0, 14.0, 15.0];
        let small = [1.0, 2.0, 3.0, 4.0, 5.0, 6.0];
        c.add(
            "order",
            "bigger",
            Check::Greater {
                a: big.to_vec(),
                b: small.to_vec(),
                shift: 0.0,
                paired: false,
            },
        );
        c.add(
            "wrong_way",
            "smaller",
            Check::Greater {
                a: small.to_vec(),
                b: big.to_vec(),
                shift: 0.0,
                paired: false,
            },
        );
        let out = c.finish().unwrap();
        assert!(!out[0].holds);
        assert!(out[1].holds);
        assert!(out[2].holds, "{:?}", out[2]);
        assert!(!out[3].holds);
        // Two tests in the family: the smaller p is doubled.
        assert_eq!(out[2].numbers["p_holm"], 2.0 * out[2].numbers["p"]);
    }

    #[test]
    fn a_page_sentence_stores_only_its_check() {
        let v = values();
        let mut c = Claims::new(&v);
        c.add(
            "code",
            "{a} here",
            Check::Exact {
                value: 2.5,
                reference: 2.5,
                tol: 0.0,
            },
        );
        c.check(
            "page",
            Check::Exact {
                value: 2.5,
                reference: 2.5,
                tol: 0.0,
            },
        );
        c.either(
            "pair",
            Check::Compare {
                left: 1.0,
                rel: Rel::Greater,
                right: 2.0,
            },
        );
        let out = c.finish().unwrap();
        let json: Vec<String> = out
            .iter()
            .map(|c| serde_json::to_string(c).unwrap())
            .collect();
        // A sentence in code keeps the fields (and their order) every claims.json has.
        assert!(
            json[0].starts_with(r#"{"id":"code","text":"2.5 here","holds":true,"test":"#),
            "{}",
            json[0]
        );
        assert!(json[0].contains(r#""values":["a"],"numbers""#));
        assert!(
            !json[1].contains("text") && !json[1].contains("values"),
            "{}",
            json[1]
        );
        assert!(!json[1].contains("verdict"));
        // A pair of sentences always has one that holds; the verdict says which.
        assert!(out[2].holds);
        assert_eq!(out[2].verdict, Some(false));
        assert!(
            json[2].contains(r#""holds":true,"verdict":false"#),
            "{}",
            json[2]
        );
        for (j, c) in json.iter().zip(&out) {
            assert_eq!(&serde_json::from_str::<Claim>(j).unwrap(), c);
        }
    }

    #[test]
    fn a_number_a_run_could_not_give_reads_back_from_null() {
        let j = r#"{"id":"a","holds":false,"test":"t","numbers":{"left":null,"right":1.5}}"#;
        let c: Claim = serde_json::from_str(j).unwrap();
        assert!(c.numbers["left"].is_nan());
        assert_eq!(c.numbers["right"], 1.5);
    }

    #[test]
    fn the_kind_of_check_reads_back_from_the_stored_test() {
        let v = values();
        let mut c = Claims::new(&v);
        c.check(
            "cmp",
            Check::Compare {
                left: 1.0,
                rel: Rel::AtMost,
                right: 2.0,
            },
        );
        c.check(
            "exact",
            Check::Exact {
                value: 1.0,
                reference: 1.0,
                tol: 1e-9,
            },
        );
        c.check(
            "count",
            Check::Count {
                k: 1,
                n: 2,
                at_least: 1,
                at_most: 2,
            },
        );
        c.check(
            "above",
            Check::Above {
                a: vec![1.0, 2.0, 3.0],
                reference: 0.0,
            },
        );
        let out = c.finish().unwrap();
        assert_eq!(out[0].decided_by(), Some(Decided::Compare { rel: "<=" }));
        assert_eq!(out[1].decided_by(), Some(Decided::Exact));
        assert_eq!(out[2].decided_by(), Some(Decided::Count));
        match out[3].decided_by() {
            Some(Decided::Test { what, method }) => {
                assert_eq!(what, "one-sample order");
                assert!(
                    !method.is_empty() && !method.contains("one-sided"),
                    "{method}"
                );
            }
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn every_below_counts_every_pair() {
        let mut c = Claims::new(&[]);
        c.check("all", Check::every_below(&[1.0, 2.0, 3.0], &[4.0, 5.0]));
        // Only the largest of A against the smallest of B fails: one pair of six.
        c.check(
            "one_pair",
            Check::every_below(&[1.0, 2.0, 4.5], &[4.0, 5.0]),
        );
        c.check("empty", Check::every_below(&[], &[4.0]));
        let out = c.finish().unwrap();
        assert!(out[0].holds);
        assert_eq!((out[0].numbers["k"], out[0].numbers["n"]), (6.0, 6.0));
        assert!(!out[1].holds);
        assert_eq!(out[1].numbers["k"], 5.0);
        assert!(!out[2].holds, "no pairs is no evidence");
        assert_eq!(out[0].decided_by(), Some(Decided::Pairs));
    }

    #[test]
    fn quantifier_constructors_demand_all_or_none() {
        assert_eq!(
            Check::all(3, 4),
            Check::Count {
                k: 3,
                n: 4,
                at_least: 4,
                at_most: 4
            }
        );
        assert_eq!(
            Check::none(0, 4),
            Check::Count {
                k: 0,
                n: 4,
                at_least: 0,
                at_most: 0
            }
        );
    }

    #[test]
    fn a_trend_is_tested_over_seeds_on_its_window() {
        // Ten seeds falling until point 5, then flat with a little noise.
        let curves: Vec<Vec<f64>> = (0..10)
            .map(|s| {
                (0..10)
                    .map(|t| {
                        let wiggle = 0.001 * (((s * 7 + t * 3) % 5) as f64 - 2.0);
                        (5.0 - t.min(5) as f64) + wiggle
                    })
                    .collect()
            })
            .collect();
        let changes = window_changes(&curves, 0, 5);
        assert!(
            changes.iter().all(|d| (d + 5.0).abs() < 0.01),
            "{changes:?}"
        );
        let trend = |from, to, shape| Check::Trend {
            curves: curves.clone(),
            from,
            to,
            shape,
        };
        let mut c = Claims::new(&[]);
        c.check("falls_early", trend(0, 5, Shape::Falls));
        c.check("still_falling", trend(5, 9, Shape::Falls));
        c.check("levels_off", trend(5, 9, Shape::Flat { margin: 0.1 }));
        c.check("rises", trend(0, 9, Shape::Rises));
        c.check("too_long", trend(5, 10, Shape::Falls));
        let out = c.finish().unwrap();
        assert!(out[0].holds, "{:?}", out[0]);
        assert!(!out[1].holds, "flat at the end is not still falling");
        assert!(out[2].holds, "{:?}", out[2]);
        assert!(!out[3].holds);
        assert!(!out[4].holds, "a window past the curves decides nothing");
        assert_eq!(out[0].numbers["family"], 5.0);
        match out[2].decided_by() {
            Some(Decided::Trend { shape, method }) => {
                assert_eq!(shape, "flat");
                assert!(!method.is_empty() && !method.contains("one-sided"));
            }
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn an_equivalence_keeps_where_its_margin_comes_from() {
        let (a, b) = (vec![1.0, 1.1, 0.9, 1.0], vec![1.0, 1.05, 0.95, 1.0]);
        let mut c = Claims::new(&[]);
        c.check(
            "said",
            Check::Indistinguishable {
                a: a.clone(),
                b: b.clone(),
                margin: 0.5,
                basis: "the chapter's tolerance".into(),
            },
        );
        c.check("unsaid", Check::Equivalent { a, b, margin: 0.5 });
        let out = c.finish().unwrap();
        assert_eq!(out[0].margin_basis(), Some("the chapter's tolerance"));
        assert_eq!(out[1].margin_basis(), None);
        assert_eq!(out[0].numbers["p"], out[1].numbers["p"]);
        assert_eq!(out[0].decided_by(), out[1].decided_by());
    }
}
