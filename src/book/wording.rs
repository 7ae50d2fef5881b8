//! The quantifier lint: a claim's sentence may say only what the structure of its check
//! decides. A sentence that quantifies ("every", "all", "none", "never", "no run") needs a
//! count that demands all or none; one that describes a trend ("still falling", "levels off",
//! "no trend") needs a trend check over a window; one that says two things cannot be told apart
//! ("indistinguishable", "no better than") needs an equivalence test. The preprocessor asks
//! this of every claim it renders ([`super::tags`]), so a page whose words outrun their check
//! does not build.

use crate::report::claims::{Claim, Decided};
use std::fmt;

/// Words that quantify over a whole group: the sentence says something of every member (or of
/// none). Matched as whole words, so "overall", "allows", "eachother" never match, and "not",
/// "now", "nor" are not "no". "all" after "at", "after" or "above" is an idiom ("not optimal at
/// all"), and "no" before a comparative or "trend" is not a quantifier ("no better than" is an
/// equivalence, "no trend" a trend); see [`NOT_QUANTIFYING_AFTER_NO`].
pub const QUANTIFIERS: &[&str] = &[
    "every",
    "everywhere",
    "all",
    "each",
    "always",
    "none",
    "never",
    "nowhere",
    "nothing",
    "no",
];

/// Words after which "no" compares or describes a trend instead of counting ("no better than",
/// "no more than", "no longer", "no trend", "no clear trend").
pub const NOT_QUANTIFYING_AFTER_NO: &[&str] = &[
    "better", "worse", "more", "less", "fewer", "longer", "shorter", "larger", "smaller", "higher",
    "lower", "faster", "slower", "sooner", "later", "earlier", "than", "trend", "clear",
];

/// Words before which "all" is an idiom, not a quantifier ("at all", "after all").
const ALL_IDIOMS_AFTER: &[&str] = &["at", "after", "above"];

/// Trend words and phrases: what a curve does over a window. Each entry is a sequence of whole
/// words; `*` stands for any word in [`TREND_VERBS`]. "still" alone is not a trend ("still
/// holds the initial value", "still agree"); "still falling" and "still grows" are.
pub const TRENDS: &[&[&str]] = &[
    &["still", "*"],
    &["keeps", "*"],
    &["keep", "*"],
    &["kept", "*"],
    &["levels", "off"],
    &["level", "off"],
    &["levelled", "off"],
    &["leveled", "off"],
    &["levelling", "off"],
    &["leveling", "off"],
    &["plateau"],
    &["plateaus"],
    &["plateaued"],
    &["flat"],
    &["flattens"],
    &["flattened"],
    &["trend"],
    &["rising"],
    &["falling"],
    &["monotone"],
    &["monotonic"],
    &["monotonically"],
    &["steadily"],
];

/// The verbs that make "still …" and "keeps …" a trend.
pub const TREND_VERBS: &[&str] = &[
    "falling",
    "falls",
    "fall",
    "rising",
    "rises",
    "rise",
    "improving",
    "improves",
    "improve",
    "growing",
    "grows",
    "grow",
    "decreasing",
    "decreases",
    "increasing",
    "increases",
    "dropping",
    "climbing",
    "shrinking",
    "learning",
    "changing",
];

/// Phrases that say two quantities cannot be told apart; a sequence of whole words each.
pub const EQUIVALENCES: &[&[&str]] = &[
    &["indistinguishable"],
    &["not", "distinguishable"],
    &["no", "better", "than"],
    &["no", "worse", "than"],
    &["cannot", "be", "told", "apart"],
    &["can't", "be", "told", "apart"],
    &["told", "apart"],
];

/// Claims whose sentences the lint refuses but which are let through for now (none today):
/// each is skipped and is listed by the test `claims::known_lint_exceptions_are_still_refused`,
/// which fails once an entry is no longer refused, so that the entry is removed. A comment
/// above each group says the word and what its check lacks.
pub const KNOWN_EXCEPTIONS: &[(&str, &str)] = &[];

/// What structure a sentence's words need of its check.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Needs {
    /// A count that demands all or none (`Check::Count` with `at_least == n` or `at_most ==
    /// 0`, `Check::all`, `Check::none`), or `Check::EveryBelow`.
    Quantifier,
    /// `Check::Trend`.
    Trend,
    /// An equivalence test (`Check::Equivalent`, `Check::Indistinguishable`).
    Equivalence,
}

impl Needs {
    fn kind(self) -> &'static str {
        match self {
            Needs::Quantifier => {
                "a quantifier check (Check::all / Check::none: a Count with at_least = n or \
                 at_most = 0, or Check::every_below)"
            }
            Needs::Trend => "a trend check (Check::Trend over a stated window)",
            Needs::Equivalence => {
                "an equivalence check (Check::Indistinguishable or Check::Equivalent)"
            }
        }
    }
}

/// A sentence whose words its check does not decide.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Refusal {
    /// The word or phrase, as matched (lower case).
    pub word: String,
    /// What it needs.
    pub needs: Needs,
    /// The check the claim has, as stored (`Claim::test`).
    pub has: String,
}

impl fmt::Display for Refusal {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "the sentence says {:?}, which needs {}, but its check is {:?}: change the \
             sentence to what the check decides, or give the check that structure",
            self.word,
            self.needs.kind(),
            self.has
        )
    }
}

/// The words of a sentence as the reader reads them, lower case: tags (whose values are numbers
/// and whose chapter quotes are the chapter's words), math, inline code and HTML left out.
pub fn words(sentence: &str) -> Vec<String> {
    tokens(sentence, false)
}

/// What a `{{#value …}}` tag becomes among [`tokens`] that keep them: not a word of any page.
const VALUE: &str = "value\u{b7}tag";

/// What the end of a clause (`.`, `;`, `:`) becomes among [`tokens`] that keep value tags.
const BREAK: &str = "clause\u{b7}break";

/// [`words`], with each `{{#value …}}` tag kept as the token [`VALUE`] and each end of a clause
/// as [`BREAK`] when `values` is set.
fn tokens(sentence: &str, values: bool) -> Vec<String> {
    let mut prose = String::with_capacity(sentence.len());
    let mut rest = sentence;
    while let Some(c) = rest.chars().next() {
        let skip_to = |open: &str, close: &str| -> Option<usize> {
            rest.strip_prefix(open)?
                .find(close)
                .map(|i| open.len() + i + close.len())
        };
        let skipped = if rest.starts_with("{{") {
            skip_to("{{", "}}")
        } else if rest.starts_with("$$") {
            skip_to("$$", "$$")
        } else if c == '$' {
            skip_to("$", "$")
        } else if c == '`' {
            skip_to("`", "`")
        } else if c == '<' {
            skip_to("<", ">")
        } else {
            None
        };
        match skipped {
            Some(n) => {
                prose.push(' ');
                if values && rest.starts_with("{{#value ") {
                    prose.push_str(VALUE);
                    prose.push(' ');
                }
                rest = &rest[n..];
            }
            None if values && matches!(c, '.' | ';' | ':') => {
                prose.push(' ');
                prose.push_str(BREAK);
                prose.push(' ');
                rest = &rest[c.len_utf8()..];
            }
            None => {
                prose.push(c);
                rest = &rest[c.len_utf8()..];
            }
        }
    }
    prose
        .split(|c: char| !(c.is_alphanumeric() || c == '\'' || c == '’' || c == '\u{b7}'))
        .filter(|w| !w.is_empty())
        .map(|w| w.replace('’', "'").to_lowercase())
        .collect()
}

/// Where `phrase` (whole words, `*` any trend verb) occurs in `words`.
fn find_phrase(words: &[String], phrase: &[&str]) -> Option<usize> {
    (0..words.len()).find(|&i| {
        phrase.len() + i <= words.len()
            && phrase.iter().enumerate().all(|(j, p)| {
                let w = words[i + j].as_str();
                if *p == "*" {
                    TREND_VERBS.contains(&w)
                } else {
                    w == *p
                }
            })
    })
}

/// Words that may stand between "of" and the total of a count ("3 of the 10", "3 of its 10").
const COUNT_ARTICLES: &[&str] = &["the", "its", "their"];

/// The most words between a count's total and a quantifier that describes what it counts
/// ("3 of 10 seeds never …", "3 of the 10, the greedy policy never …").
const COUNTED_REACH: usize = 4;

/// Whether the quantifier at `i` of `tokens` (words with [`VALUE`] tokens) describes the members
/// a count of value tags counts, "k of [the] n seeds never reach …": the count is a value
/// computed from those members, so the quantifier is its definition, not a statement about the
/// whole group that the claim's check must decide.
fn counted(tokens: &[String], i: usize) -> bool {
    let is = |j: usize, w: &str| tokens.get(j).is_some_and(|t| t == w);
    (i.saturating_sub(COUNTED_REACH + 1)..i).any(|n| {
        let between = &tokens[n + 1..i];
        let of = if n >= 1 && is(n - 1, "of") {
            Some(n - 1)
        } else if n >= 2 && is(n - 2, "of") && COUNT_ARTICLES.contains(&tokens[n - 1].as_str()) {
            Some(n - 2)
        } else {
            None
        };
        is(n, VALUE)
            && of.is_some_and(|of| of >= 1 && is(of - 1, VALUE))
            && !between
                .iter()
                .any(|t| t == VALUE || t == BREAK || QUANTIFIERS.contains(&t.as_str()))
    })
}

/// The first quantifier of `tokens` (words with [`VALUE`] tokens) that does not describe what a
/// count counts ([`counted`]), if any.
fn quantifier(tokens: &[String]) -> Option<String> {
    let words: Vec<&str> = tokens
        .iter()
        .map(String::as_str)
        .filter(|t| *t != VALUE && *t != BREAK)
        .collect();
    let mut at = 0usize;
    tokens.iter().enumerate().find_map(|(k, w)| {
        if w == VALUE || w == BREAK {
            return None;
        }
        let i = at;
        at += 1;
        if !QUANTIFIERS.contains(&w.as_str()) || counted(tokens, k) {
            return None;
        }
        let before = i.checked_sub(1).map(|j| words[j]);
        let after = words.get(i + 1).copied();
        match w.as_str() {
            "all" if before.is_some_and(|b| ALL_IDIOMS_AFTER.contains(&b)) => None,
            "no" if after.is_none_or(|a| NOT_QUANTIFYING_AFTER_NO.contains(&a)) => None,
            "no" => Some(format!("no {}", after.unwrap_or_default())),
            _ => Some(w.clone()),
        }
    })
}

/// The first phrase of `phrases` in `words`, as matched.
fn first_phrase(words: &[String], phrases: &[&[&str]]) -> Option<String> {
    phrases
        .iter()
        .filter_map(|p| find_phrase(words, p).map(|i| (i, p.len())))
        .min()
        .map(|(i, n)| words[i..i + n].join(" "))
}

/// Whether the claim's check has the structure `needs` asks for.
fn has(claim: &Claim, needs: Needs) -> bool {
    let num = |k: &str| claim.numbers.get(k).copied();
    match (needs, claim.decided_by()) {
        (Needs::Quantifier, Some(Decided::Pairs)) => true,
        (Needs::Quantifier, Some(Decided::Count)) => {
            num("at_least") == num("n") || num("at_most") == Some(0.0)
        }
        (Needs::Trend, Some(Decided::Trend { .. })) => true,
        (Needs::Equivalence, Some(Decided::Test { what, .. })) => what == "equivalence (TOST)",
        _ => false,
    }
}

/// Refuses `sentence` (a claim's sentence as the page or the code writes it) when a word of it
/// needs a structure `claim`'s check lacks: the first such word, equivalence phrases first
/// (they contain "no"), then trends, then quantifiers.
pub fn lint(sentence: &str, claim: &Claim) -> Result<(), Refusal> {
    let words = words(sentence);
    let found = [
        (first_phrase(&words, EQUIVALENCES), Needs::Equivalence),
        (first_phrase(&words, TRENDS), Needs::Trend),
        (quantifier(&tokens(sentence, true)), Needs::Quantifier),
    ];
    for (word, needs) in found {
        if let Some(word) = word
            && !has(claim, needs)
        {
            return Err(Refusal {
                word,
                needs,
                has: claim.test.clone(),
            });
        }
    }
    Ok(())
}

/// Whether claim `claim` of section `section` is one of the [`KNOWN_EXCEPTIONS`].
pub fn excepted(section: &str, claim: &str) -> bool {
    KNOWN_EXCEPTIONS.contains(&(section, claim))
}

/// The lint as the preprocessor runs it: [`lint`], unless the claim is a known exception; the
/// error names the claim, the word and the check kind.
pub fn check(section: &str, claim: &Claim, sentence: &str) -> Result<(), String> {
    if excepted(section, &claim.id) {
        return Ok(());
    }
    lint(sentence, claim).map_err(|r| format!("{section}: claim {:?}: {r}", claim.id))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::report::claims::{Check, Claims, Rel, Shape};

    fn decided(check: Check) -> Claim {
        let mut c = Claims::new(&[]);
        c.check("x", check);
        c.finish().unwrap().remove(0)
    }

    fn compare() -> Claim {
        decided(Check::Compare {
            left: 1.0,
            rel: Rel::Less,
            right: 2.0,
        })
    }

    #[test]
    fn words_leave_out_tags_math_and_code() {
        assert_eq!(
            words("In {{#value 13.9.2 all.seeds}} of $\\forall n$ `every` <b>runs</b>, Never"),
            vec!["in", "of", "runs", "never"]
        );
        assert_eq!(
            words("{{#chapter “always converges”}} it doesn’t"),
            vec!["it", "doesn't"]
        );
    }

    #[test]
    fn a_quantifier_needs_a_count_of_all_or_none() {
        let s = "The shielded learner never falls ({{#value 13.9.2 k}} of 100 seeds).";
        let refused = lint(s, &compare()).unwrap_err();
        assert_eq!(refused.word, "never");
        assert_eq!(refused.needs, Needs::Quantifier);
        assert!(
            refused.to_string().contains("Check::all / Check::none"),
            "{refused}"
        );
        assert!(lint(s, &decided(Check::none(0, 100))).is_ok());
        assert!(lint(s, &decided(Check::all(100, 100))).is_ok());
        // "most" is not "all": a count between bounds does not decide "every".
        let most = decided(Check::Count {
            k: 70,
            n: 100,
            at_least: 51,
            at_most: 100,
        });
        assert_eq!(lint("in every seed", &most).unwrap_err().word, "every");
        assert!(lint("in most seeds", &most).is_ok());
        let pairs = decided(Check::every_below(&[1.0], &[2.0]));
        assert!(lint("Every TD step size ends below every MC step size", &pairs).is_ok());
        assert_eq!(
            lint("No run diverges", &compare()).unwrap_err().word,
            "no run"
        );
    }

    #[test]
    fn a_quantifier_that_says_what_a_count_counts_needs_no_count_of_all() {
        // "k of n seeds never reach …": "never" defines the seeds the value k counts.
        for s in [
            "{{#value s a}} of its {{#value s a:n}} seeds never reach a 500-step episode",
            "in most seeds, {{#value s k}} of the {{#value s k:n}}, the greedy policy never \
             reaches the flag",
            "{{#value s k}} of {{#value s n}} runs have no fall",
        ] {
            assert!(
                lint(s, &compare()).is_ok(),
                "{s}: {:?}",
                lint(s, &compare())
            );
        }
        // Not a count of value tags, the quantifier before it or too far from it: still refused.
        for (s, word) in [
            ("{{#value s k}} seeds never reach it", "never"),
            ("3 of 10 seeds never reach it", "never"),
            (
                "every one of {{#value s k}} of {{#value s n}} seeds",
                "every",
            ),
            (
                "{{#value s k}} of {{#value s n}} seeds reach it in training but the policy \
                 never does",
                "never",
            ),
            (
                "{{#value s k}} of {{#value s n}} seeds do; all others",
                "all",
            ),
        ] {
            assert_eq!(lint(s, &compare()).unwrap_err().word, word, "{s}");
        }
    }

    #[test]
    fn words_that_only_look_like_quantifiers_pass() {
        for s in [
            "Overall, the error is lower, and it is not above the other; allows a margin",
            "they are not optimal at all here, after all",
            "it is no better than chance",
            "a difference no larger than 0.1",
            "the policy still holds the initial value",
            "the values still agree with the chapter",
        ] {
            let c = if s.contains("no better") {
                decided(Check::Equivalent {
                    a: vec![1.0, 1.0, 1.1],
                    b: vec![1.0, 1.0, 1.05],
                    margin: 1.0,
                })
            } else {
                compare()
            };
            assert!(lint(s, &c).is_ok(), "{s}: {:?}", lint(s, &c));
        }
    }

    #[test]
    fn a_trend_needs_a_trend_check() {
        let s = "the smallest step sizes are still falling at the end";
        let refused = lint(s, &compare()).unwrap_err();
        assert_eq!(
            (refused.word.as_str(), refused.needs),
            ("still falling", Needs::Trend)
        );
        assert!(refused.to_string().contains("Check::Trend"));
        let trend = decided(Check::Trend {
            curves: vec![vec![2.0, 1.0]; 3],
            from: 0,
            to: 1,
            shape: Shape::Falls,
        });
        assert!(lint(s, &trend).is_ok());
        for s in [
            "each curve levels off",
            "no clear trend",
            "a plateau",
            "keeps improving",
        ] {
            assert_eq!(lint(s, &compare()).unwrap_err().needs, Needs::Trend, "{s}");
        }
    }

    #[test]
    fn indistinguishable_needs_an_equivalence_test() {
        let s = "the two are indistinguishable on these seeds";
        let refused = lint(s, &compare()).unwrap_err();
        assert_eq!(
            (refused.word.as_str(), refused.needs),
            ("indistinguishable", Needs::Equivalence)
        );
        let tost = decided(Check::Indistinguishable {
            a: vec![1.0, 1.0, 1.1],
            b: vec![1.0, 1.0, 1.05],
            margin: 1.0,
            basis: "test".into(),
        });
        assert!(lint(s, &tost).is_ok());
        assert_eq!(
            lint("it is no better than the baseline", &compare())
                .unwrap_err()
                .needs,
            Needs::Equivalence
        );
        assert_eq!(
            lint("they cannot be told apart", &compare())
                .unwrap_err()
                .word,
            "cannot be told apart"
        );
    }
}
