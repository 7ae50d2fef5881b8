//! The evidence beside a claim the page writes: the sentence, then a small "checked" mark that
//! opens, in place, the check in words, the numbers and seed counts it used, the test and its
//! Holm-adjusted p-value where there is one, the verdict, and a link to the stored claim. All
//! of it is inline HTML (spans, a checkbox and its label, styled in `book/theme/rlbook.css`), so
//! the sentence stays in its paragraph and the page needs no script.

use crate::report::claims::{ALPHA, Claim, Decided};

/// The sentence `sentence` (Markdown, already expanded) of claim `claim` of section `section`,
/// followed by its evidence. `anchor` is unique within the page (the checkbox's id).
pub fn render(section: &str, claim: &Claim, sentence: &str, anchor: &str) -> String {
    let mut body = vec![format!("<strong>Check:</strong> {}", check_words(claim))];
    if let Some(test) = test_words(claim) {
        body.push(format!("<strong>Test:</strong> {test}"));
    }
    let verdict = match claim.verdict {
        None => "It holds on the committed results.".to_string(),
        Some(true) => "It holds on the committed results, so the page gives the first of its \
                       two sentences."
            .to_string(),
        Some(false) => "It does not hold on the committed results, so the page gives the \
                        second of its two sentences."
            .to_string(),
    };
    body.push(format!(
        "{verdict} Stored as <code>{}</code> in <a href=\"results/{section}/claims.json\">results/{section}/claims.json</a>.",
        claim.id
    ));
    let lines: String = body
        .iter()
        .map(|l| format!("<span class=\"rlbook-evidence-line\">{l}</span>"))
        .collect();
    format!(
        "<span class=\"rlbook-claim\">{sentence}</span><span class=\"rlbook-evidence\">\
         <input type=\"checkbox\" class=\"rlbook-evidence-toggle\" id=\"{anchor}\">\
         <label for=\"{anchor}\" title=\"How this sentence is checked\">checked</label>\
         <span class=\"rlbook-evidence-body\">{lines}</span></span>"
    )
}

/// The checkbox id of a claim on its page: `evidence-<section>-<claim>` with every character
/// other than a letter, digit, `-` or `_` made a `-`.
pub fn anchor(section: &str, claim: &str) -> String {
    format!("evidence-{section}-{claim}")
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '-' || c == '_' {
                c
            } else {
                '-'
            }
        })
        .collect()
}

fn number(claim: &Claim, key: &str) -> Option<f64> {
    claim.numbers.get(key).copied()
}

/// The named number, or a question mark (a stored claim missing it is shown, not hidden).
fn n(claim: &Claim, key: &str) -> String {
    number(claim, key).map_or_else(|| "?".into(), fmt)
}

/// What the check compares, in words, with its numbers.
fn check_words(claim: &Claim) -> String {
    match claim.decided_by() {
        Some(Decided::Compare { rel }) => format!(
            "two exact numbers, {} {} {}.",
            n(claim, "left"),
            relation(rel),
            n(claim, "right")
        ),
        Some(Decided::Exact) => format!(
            "agreement with an exact reference: {} against {}, within {}.",
            n(claim, "value"),
            n(claim, "reference"),
            n(claim, "tolerance")
        ),
        Some(Decided::Count) => count_words(claim),
        Some(Decided::Pairs) => format!(
            "every member of one group ({}) below every member of the other ({}): in {} of \
             the {} pairs the first is below the second, and the sentence needs all {}.",
            n(claim, "n_a"),
            n(claim, "n_b"),
            n(claim, "k"),
            n(claim, "n"),
            n(claim, "n")
        ),
        Some(Decided::Trend { shape, .. }) => trend_words(claim, shape),
        Some(Decided::Test { what, .. }) => test_subject(claim, what),
        None => format!("{}.", escape(&claim.test)),
    }
}

fn count_words(claim: &Claim) -> String {
    let (k, total) = (n(claim, "k"), n(claim, "n"));
    let (lo, hi, all) = (
        number(claim, "at_least"),
        number(claim, "at_most"),
        number(claim, "n"),
    );
    let needs = match (lo, hi) {
        (Some(a), Some(b)) if a == b && Some(a) == all => format!("all {}", fmt(a)),
        (Some(0.0), Some(0.0)) => "none".into(),
        (Some(a), Some(b)) if a == b => format!("exactly {}", fmt(a)),
        (Some(a), Some(b)) if Some(b) == all => format!("at least {}", fmt(a)),
        (Some(0.0), Some(b)) => format!("at most {}", fmt(b)),
        (Some(a), Some(b)) => format!("between {} and {}", fmt(a), fmt(b)),
        _ => "?".into(),
    };
    // A count may be of seeds, states, pairs or steps of a grid; the sentence says which.
    format!("a count: {k} of {total} have the property, and the sentence needs {needs}.")
}

fn trend_words(claim: &Claim, shape: &str) -> String {
    let claimed = match shape {
        "falls" => "below zero (the curves fall)".to_string(),
        "rises" => "above zero (the curves rise)".to_string(),
        "flat" => format!(
            "within ±{} (the curves are level; a margin fixed in the section's code)",
            n(claim, "margin")
        ),
        other => escape(other),
    };
    format!(
        "a trend over {} seeds' curves from point {} to point {}: each seed's least-squares \
         change over that window, whose mean, {}, is claimed {claimed}.",
        n(claim, "n"),
        n(claim, "from"),
        n(claim, "to"),
        n(claim, "change")
    )
}

fn test_subject(claim: &Claim, what: &str) -> String {
    let shift = match number(claim, "shift") {
        Some(s) if s != 0.0 => format!(" by more than {}", fmt(s)),
        _ => String::new(),
    };
    match what {
        "paired order (differences by seed)" => format!(
            "an order over {} seeds paired by seed: the mean {} is claimed above the mean {}{shift}.",
            n(claim, "n"),
            n(claim, "mean_a"),
            n(claim, "mean_b")
        ),
        "order" => format!(
            "an order over seeds: the mean {} ({} seeds) is claimed above the mean {} ({} seeds){shift}.",
            n(claim, "mean_a"),
            n(claim, "n_a"),
            n(claim, "mean_b"),
            n(claim, "n_b")
        ),
        "one-sample order" => format!(
            "the mean over {} seeds, {}, against the reference {}.",
            n(claim, "n"),
            n(claim, "mean"),
            n(claim, "reference")
        ),
        "equivalence (TOST)" => format!(
            "equivalence: the means {} and {} are claimed within ±{} of each other ({}).",
            n(claim, "mean_a"),
            n(claim, "mean_b"),
            n(claim, "margin"),
            match claim.margin_basis() {
                Some(basis) => format!("the margin: {}", escape(basis)),
                None => "a margin fixed in the section's code, which names no source for it".into(),
            }
        ),
        other => format!("{}.", escape(other)),
    }
}

/// The statistical test and its p-values, for a check that is one.
fn test_words(claim: &Claim) -> Option<String> {
    let method = match claim.decided_by() {
        Some(Decided::Test { method, .. } | Decided::Trend { method, .. }) => method,
        _ => return None,
    };
    let family = number(claim, "family").unwrap_or(f64::NAN);
    let tests = if family == 1.0 { "test" } else { "tests" };
    let p_holm = number(claim, "p_holm").unwrap_or(f64::NAN);
    let side = if p_holm < ALPHA { "below" } else { "not below" };
    Some(format!(
        "{}, one-sided, p = {}; Holm-adjusted over this page's {} {tests}, p = {}, {side} α = {}.",
        escape(method),
        n(claim, "p"),
        fmt(family),
        fmt(p_holm),
        fmt(ALPHA)
    ))
}

fn relation(symbol: &str) -> &'static str {
    match symbol {
        "<" => "&lt;",
        "<=" => "≤",
        ">" => "&gt;",
        ">=" => "≥",
        "==" => "=",
        _ => "?",
    }
}

/// A number for a reader: an integer as it is, a very small or large one as `m × 10^e`, others
/// to four significant digits, with a true minus sign.
pub fn fmt(x: f64) -> String {
    if !x.is_finite() {
        return "?".into();
    }
    let text = if x == x.trunc() && x.abs() < 1e15 {
        format!("{x:.0}")
    } else if x.abs() < 1e-3 || x.abs() >= 1e6 {
        let s = format!("{x:.2e}");
        let (m, e) = s.split_once('e').unwrap_or((&s, "0"));
        format!("{m} × 10<sup>{}</sup>", e.replace('-', "−"))
    } else {
        let digits = (3 - x.abs().log10().floor() as i32).clamp(0, 6) as usize;
        let s = format!("{x:.digits$}");
        if s.contains('.') {
            s.trim_end_matches('0').trim_end_matches('.').to_string()
        } else {
            s
        }
    };
    text.replacen('-', "−", 1)
}

fn escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::report::claims::{Check, Claims, Rel, Shape};

    fn claims() -> Vec<Claim> {
        let mut c = Claims::new(&[]);
        c.check(
            "count",
            Check::Count {
                k: 100,
                n: 100,
                at_least: 100,
                at_most: 100,
            },
        );
        c.check(
            "cmp",
            Check::Compare {
                left: 35.474,
                rel: Rel::Greater,
                right: 18.58933000000001,
            },
        );
        c.check(
            "order",
            Check::Greater {
                a: vec![10.0, 11.0, 12.0, 13.0],
                b: vec![1.0, 2.0, 3.0, 4.0],
                shift: 0.0,
                paired: false,
            },
        );
        c.either(
            "pair",
            Check::Compare {
                left: 1.0,
                rel: Rel::AtLeast,
                right: 2.0,
            },
        );
        c.finish().unwrap()
    }

    fn new_kinds() -> Vec<Claim> {
        let mut c = Claims::new(&[]);
        c.check("pairs", Check::every_below(&[1.0, 2.0], &[3.0, 4.0, 5.0]));
        c.check(
            "trend",
            Check::Trend {
                curves: vec![
                    vec![3.0, 2.0, 1.0],
                    vec![3.5, 2.0, 1.5],
                    vec![3.0, 2.5, 1.0],
                ],
                from: 0,
                to: 2,
                shape: Shape::Falls,
            },
        );
        c.check(
            "same",
            Check::Indistinguishable {
                a: vec![1.0, 1.1, 0.9],
                b: vec![1.0, 1.05, 0.95],
                margin: 0.5,
                basis: "half a step".into(),
            },
        );
        c.finish().unwrap()
    }

    #[test]
    fn numbers_read_as_a_reader_writes_them() {
        assert_eq!(fmt(100.0), "100");
        assert_eq!(fmt(-13.0), "−13");
        assert_eq!(fmt(18.58933000000001), "18.59");
        assert_eq!(fmt(-55.692720000000016), "−55.69");
        assert_eq!(fmt(0.05), "0.05");
        assert_eq!(fmt(2.8448432080263352e-105), "2.84 × 10<sup>−105</sup>");
        assert_eq!(fmt(f64::NAN), "?");
    }

    #[test]
    fn the_evidence_says_the_check_its_numbers_and_its_test() {
        let c = claims();
        let count = render("13.9.2", &c[0], "S", &anchor("13.9.2", "count"));
        assert!(
            count.starts_with("<span class=\"rlbook-claim\">S</span>"),
            "{count}"
        );
        assert!(count.contains("100 of 100 have the property, and the sentence needs all 100"));
        assert!(count.contains("id=\"evidence-13-9-2-count\""));
        assert!(count.contains("href=\"results/13.9.2/claims.json\""));
        assert!(!count.contains("Test:"));
        let cmp = render("x", &c[1], "S", "a");
        assert!(
            cmp.contains("two exact numbers, 35.47 &gt; 18.59."),
            "{cmp}"
        );
        let order = render("x", &c[2], "S", "a");
        assert!(order.contains("the mean 11.5 (4 seeds) is claimed above the mean 2.5 (4 seeds)."));
        assert!(
            order.contains("Holm-adjusted over this page's 1 test, p = "),
            "{order}"
        );
        assert!(order.contains("below α = 0.05"));
        let pair = render("x", &c[3], "S", "a");
        assert!(pair.contains("second of its two sentences"));
        let c = new_kinds();
        let pairs = render("x", &c[0], "S", "a");
        assert!(
            pairs.contains("group (2) below every member of the other (3): in 6 of the 6 pairs"),
            "{pairs}"
        );
        assert!(!pairs.contains("Test:"));
        let trend = render("x", &c[1], "S", "a");
        assert!(
            trend.contains("a trend over 3 seeds' curves from point 0 to point 2"),
            "{trend}"
        );
        assert!(trend.contains("is claimed below zero (the curves fall)"));
        assert!(trend.contains("Test:</strong> exact sign-flip"), "{trend}");
        let same = render("x", &c[2], "S", "a");
        assert!(
            same.contains("within ±0.5 of each other (the margin: half a step)"),
            "{same}"
        );
        // Inline HTML only: a block element would end the sentence's paragraph.
        for block in ["<div", "<p", "<details", "<table", "<ul"] {
            assert!(!count.contains(block) && !order.contains(block));
        }
    }
}
