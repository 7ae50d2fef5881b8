//! Finds result-like numbers typed into a page's prose: every number a page states must come
//! from a `{{#value}}` or `{{#claim}}` tag. Not counted: math (`$…$`, `$$…$$`), code, headings,
//! tags and includes, link targets and HTML tags, marked chapter quotes (`{{#chapter …}}`),
//! section numbers (`13.6.3`), environment versions (`CliffWalking-v1`), software versions
//! (`1.2.3`), labels (`Figure 3`, `seed 0`) and the nominal level of an interval (`95%`).
//! Math is read by its own rule, [`typed_settings`]: the settings a formula types.

/// A typed number on a page.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Typed {
    /// 1-based line number.
    pub line: usize,
    /// The number as written.
    pub number: String,
    /// The line, for the message.
    pub context: String,
}

/// Blanks out (with spaces, keeping line structure) every region that may hold digits.
fn blank_exempt(page: &str) -> String {
    let mut out: Vec<char> = page.chars().collect();
    let n = out.len();
    let mut i = 0;
    let starts = |i: usize, pat: &str, s: &[char]| {
        let p: Vec<char> = pat.chars().collect();
        i + p.len() <= s.len() && s[i..i + p.len()] == p[..]
    };
    let src: Vec<char> = page.chars().collect();
    let blank = |out: &mut Vec<char>, a: usize, b: usize| {
        for c in &mut out[a..b.min(n)] {
            if *c != '\n' {
                *c = ' ';
            }
        }
    };
    let find =
        |from: usize, pat: &str| -> Option<usize> { (from..n).find(|&j| starts(j, pat, &src)) };
    let mut line_start = true;
    while i < n {
        let c = src[i];
        if line_start {
            // Headings and fenced code.
            let mut j = i;
            while j < n && src[j] == ' ' {
                j += 1;
            }
            if j < n && src[j] == '#' {
                let end = find(j, "\n").unwrap_or(n);
                blank(&mut out, i, end);
                i = end;
                continue;
            }
            if starts(j, "```", &src) {
                let close = find(j + 3, "\n```").map(|k| k + 4).unwrap_or(n);
                let end = find(close, "\n").unwrap_or(n);
                blank(&mut out, i, end);
                i = end;
                continue;
            }
        }
        line_start = c == '\n';
        let region_end = if starts(i, "$$", &src) {
            find(i + 2, "$$").map(|k| k + 2)
        } else if c == '$' {
            // A formula that is only a number (`$-13$`) is a typed result, not an equation: it
            // stays visible to the scan, and its closing `$` opens nothing.
            match find(i + 1, "$") {
                Some(k) if is_bare_number(&src[i + 1..k].iter().collect::<String>()) => {
                    i = k + 1;
                    continue;
                }
                other => other.map(|k| k + 1),
            }
        } else if c == '`' {
            find(i + 1, "`").map(|k| k + 1)
        } else if starts(i, "{{", &src) {
            find(i + 2, "}}").map(|k| k + 2)
        } else if starts(i, "](", &src) {
            find(i + 2, ")").map(|k| k + 1)
        } else if c == '<' && i + 1 < n && (src[i + 1].is_ascii_alphabetic() || src[i + 1] == '/') {
            find(i + 1, ">").map(|k| k + 1)
        } else {
            None
        };
        match region_end {
            Some(end) => {
                blank(&mut out, i, end);
                i = end;
            }
            None => i += 1,
        }
    }
    out.into_iter().collect()
}

/// Whether inline math holds nothing but a number, e.g. `-13`, `\approx 45.8`, `-1{,}800`.
fn is_bare_number(math: &str) -> bool {
    let mut t = math.to_string();
    // Exponents (`10^{-3}`) are a setting's notation, not a bare number.
    for w in [
        r"\approx", r"\sim", r"\,", r"\!", "{,}", "-", "+", "−", ".", ",",
    ] {
        t = t.replace(w, "");
    }
    let t: String = t.chars().filter(|c| !c.is_whitespace()).collect();
    !t.is_empty() && t.chars().all(|c| c.is_ascii_digit())
}

/// Names after which a number is a software version.
const SOFTWARE: [&str; 7] = [
    "PyTorch",
    "Python",
    "Gymnasium",
    "torch",
    "mdBook",
    "rustc",
    "NumPy",
];

/// Words after which a number is a label, not a result.
const LABELS: [&str; 10] = [
    "Figure", "Table", "figure", "table", "Section", "section", "Chapter", "chapter", "seed",
    "Seed",
];

/// Every result-like number in `page`.
pub fn typed_numbers(page: &str) -> Vec<Typed> {
    let text = blank_exempt(page);
    let mut out = Vec::new();
    for (ln, (line, orig)) in text.lines().zip(page.lines()).enumerate() {
        let chars: Vec<char> = line.chars().collect();
        let mut i = 0;
        while i < chars.len() {
            if !chars[i].is_ascii_digit() {
                i += 1;
                continue;
            }
            let start = i;
            while i < chars.len()
                && (chars[i].is_ascii_digit()
                    || ((chars[i] == '.' || chars[i] == ',')
                        && i + 1 < chars.len()
                        && chars[i + 1].is_ascii_digit()))
            {
                i += 1;
            }
            let number: String = chars[start..i].iter().collect();
            let before: String = chars[..start].iter().collect();
            let prev = before.chars().last();
            // Identifiers such as CliffWalking-v1, Taxi-v3, x86_64, f32, 3x3.
            // Function-like names such as TD(0) are names, not results.
            let call = before.ends_with('(')
                && before[..before.len() - 1]
                    .chars()
                    .last()
                    .is_some_and(char::is_alphanumeric);
            // An ordered-list marker (`1. `) numbers the text, it does not state a result.
            let marker = before.trim().is_empty() && chars.get(i) == Some(&'.');
            let in_word = call
                || marker
                || before.ends_with("x86-")
                || prev.is_some_and(|p| p.is_alphanumeric() || p == '_')
                || before.ends_with("-v")
                || chars
                    .get(i)
                    .is_some_and(|c| c.is_alphabetic() && *c != 'x' && *c != '×');
            let section = number.starts_with("13.");
            let version = number.matches('.').count() >= 2
                || SOFTWARE
                    .iter()
                    .any(|w| before.trim_end().ends_with(w) && before.ends_with(' '));
            let label = LABELS
                .iter()
                .any(|w| before.trim_end().ends_with(w) && before.ends_with(' '));
            // The nominal level of an interval is part of its method, not a result.
            let level = number == "95" && chars.get(i) == Some(&'%');
            if !(in_word || section || version || label || level) {
                out.push(Typed {
                    line: ln + 1,
                    number,
                    context: orig.trim().to_string(),
                });
            }
        }
    }
    out
}

/// The symbols the chapter's settings go by in formulas: a discount, step sizes, exploration
/// rates, trace decay, coefficients, thresholds, temperatures and a bandit's means.
const SETTING_SYMBOLS: [&str; 11] = [
    r"\gamma",
    r"\mu",
    r"\alpha",
    r"\lambda",
    r"\varepsilon",
    r"\epsilon",
    r"\beta",
    r"\theta",
    r"\eta",
    r"\tau_0",
    r"\tau_{0}",
];

/// Settings typed into a page's math instead of coming from a `{{#value}}` tag: a setting's
/// symbol set to a number (`$\gamma = 0.99$`), a layer width of a network (`$4 \to 64$`) and
/// a formula that is only a power of ten (`$10^{-3}$`, `$3\cdot10^{-4}$`), the way a
/// learning rate or a tolerance is written. A tag inside the formula is not typed.
pub fn typed_settings(page: &str) -> Vec<Typed> {
    let mut out = Vec::new();
    for (a, b) in super::math::spans(page) {
        let math = without_tags(&page[a..b]);
        let inner = math.trim_matches('$');
        let mut found = Vec::new();
        for sym in SETTING_SYMBOLS {
            let mut from = 0;
            while let Some(k) = inner[from..].find(sym).map(|k| from + k) {
                from = k + sym.len();
                if inner[from..].starts_with(|c: char| c.is_ascii_alphabetic()) {
                    continue;
                }
                let rest = inner[from..].trim_start();
                // A list of settings, `\mu = (0.1, 0.5, …)`, counts by its first.
                if let Some(value) = rest.strip_prefix('=').map(str::trim_start)
                    && let Some(lit) = literal(value.strip_prefix('(').unwrap_or(value))
                {
                    found.push(format!("{sym} = {lit}"));
                }
            }
        }
        let mut from = 0;
        while let Some(k) = inner[from..].find(r"\to").map(|k| from + k) {
            from = k + 3;
            if let Some(lit) = literal(inner[from..].trim_start())
                && !inner[from..].starts_with(|c: char| c.is_ascii_alphabetic())
            {
                found.push(format!(r"\to {lit}"));
            }
        }
        if is_power_of_ten(inner) {
            found.push(inner.trim().to_string());
        }
        let line = line_of(page, a);
        for number in found {
            out.push(Typed {
                line,
                number,
                context: page
                    .lines()
                    .nth(line - 1)
                    .unwrap_or_default()
                    .trim()
                    .to_string(),
            });
        }
    }
    out
}

fn line_of(text: &str, pos: usize) -> usize {
    text[..pos].matches('\n').count() + 1
}

/// The formula with every tag replaced by `\tag`, which no rule reads as a number.
fn without_tags(math: &str) -> String {
    let mut out = String::with_capacity(math.len());
    let mut rest = math;
    while let Some(k) = rest.find("{{") {
        out += &rest[..k];
        match rest[k..].find("}}") {
            Some(e) => {
                out += r"\tag ";
                rest = &rest[k + e + 2..];
            }
            None => {
                rest = &rest[k..];
                break;
            }
        }
    }
    out + rest
}

/// The number a formula's text starts with (`0.99`, `-2`, `1{,}000`, `10^{-3}`), if it does.
fn literal(text: &str) -> Option<String> {
    let t = text.strip_prefix(['-', '−']).unwrap_or(text);
    if !t.starts_with(|c: char| c.is_ascii_digit()) {
        return None;
    }
    let sign = text.len() - t.len();
    let end = t
        .find(|c: char| !(c.is_ascii_digit() || c == '.' || c == '{' || c == '}' || c == ','))
        .map_or(text.len(), |e| sign + e);
    // A power of ten continues past the digits: `10^{-3}`; one whose exponent is a tag is not
    // typed.
    if text[end..].starts_with('^') {
        let close = text[end..].find('}').map_or(text.len(), |c| end + c + 1);
        let exponent = text[end + 1..close].trim_matches(['{', '}', ' ']);
        let digits = exponent.trim_start_matches(['-', '−']);
        if digits.is_empty() || !digits.chars().all(|c| c.is_ascii_digit()) {
            return None;
        }
        return Some(text[..close].to_string());
    }
    Some(text[..end].trim_end_matches([',', '.']).to_string())
}

/// Whether a formula is only a number in power-of-ten notation, `10^{-3}` or `3 \cdot 10^{-4}`.
fn is_power_of_ten(math: &str) -> bool {
    let t: String = math.chars().filter(|c| !c.is_whitespace()).collect();
    let Some(k) = t.find("10^") else {
        return false;
    };
    let (mantissa, exponent) = (&t[..k], &t[k + 3..]);
    let mantissa = mantissa
        .strip_suffix(r"\cdot")
        .or_else(|| mantissa.strip_suffix(r"\times"))
        .unwrap_or(mantissa);
    let exponent = exponent.trim_start_matches('{').trim_end_matches('}');
    let number = |s: &str, sign: bool| {
        let s = if sign {
            s.trim_start_matches(['-', '−'])
        } else {
            s
        };
        !s.is_empty() && s.chars().all(|c| c.is_ascii_digit() || c == '.')
    };
    (mantissa.is_empty() || number(mantissa, false)) && number(exponent, true)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn settings_typed_into_math_are_found_and_tags_are_not() {
        let found = |page: &str| -> Vec<String> {
            typed_settings(page).into_iter().map(|t| t.number).collect()
        };
        assert_eq!(found("with $\\gamma = 0.99$ and"), vec!["\\gamma = 0.99"]);
        assert_eq!(
            found("a\nrate $10^{-3}$, $3\\cdot10^{-4}$ and $5 \\times 10^{-7}$"),
            vec!["10^{-3}", "3\\cdot10^{-4}", "5 \\times 10^{-7}"]
        );
        assert_eq!(typed_settings("a\nrate $10^{-3}$")[0].line, 2);
        assert_eq!(
            found("$4 \\to 64 \\to {{#value x h}} \\to 2$"),
            vec!["\\to 64", "\\to 2"]
        );
        assert_eq!(
            found("$\\theta = 10^{-13}$, $\\varepsilon = -1{,}000$, $\\mu = (0.1, 0.5)$"),
            vec![
                "\\theta = 10^{-13}",
                "\\varepsilon = -1{,}000",
                "\\mu = 0.1"
            ]
        );
        // From tags, symbols without a number, and numbers that are not settings.
        for clean in [
            "$\\gamma = {{#value x g}}$",
            "$\\theta = 10^{ {{#value x t}} }$",
            "$\\eta = {{#value x lr:sci}}$",
            "$\\gamma\\lambda e(s) + 1$ and $\\lambda$ and $\\gamma < 1$",
            "$\\alphabet = 3$ and $\\betax = 1$ and $d = 1$ and $V(s) = 1/6$",
            "`$\\gamma = 0.99$` and $x \\times 10^{-4}$, $2^{32}$",
            "$\\tau_0/\\ln(t+1)$ and $\\tau_0 = $ {{#value x t}}",
            "$\\mu(s) = 2\\tanh(u)$ and $\\mu^* = \\max_a \\mu_a$ and $\\mu = (\\tag, \\tag)$",
        ] {
            assert_eq!(found(clean), Vec::<String>::new(), "{clean}");
        }
    }

    #[test]
    fn exempt_regions_hide_their_digits() {
        let page = "# 13.6.3 Heading 5\n\n\
            Math $\\alpha = 0.5$ and $$x^2$$, code `run 13.5`, a tag {{#value 13.5 a.b}},\n\
            a [link](results/13.5/x.svg), <img width=\"300\">, CliffWalking-v1, Gymnasium 1.2.3,\n\
            section 13.6.2, Figure 4, {{#chapter about 8–10}}.\n\
            ```\nlet x = 42;\n```\n";
        assert_eq!(typed_numbers(page), vec![]);
    }

    #[test]
    fn typed_results_are_found() {
        let page = "The mean is −28.1 over 100 seeds.\nThree of twenty: 2 of 20.";
        let found: Vec<String> = typed_numbers(page).into_iter().map(|t| t.number).collect();
        assert_eq!(found, vec!["28.1", "100", "2", "20"]);
        assert_eq!(typed_numbers("a 4 × 12 grid")[0].number, "4");
        assert_eq!(typed_numbers("a return of $-13$ here")[0].number, "13");
        assert_eq!(typed_numbers("$-1$ and $x = 0.5$, $-2$").len(), 2);
        assert!(typed_numbers("TD(0) and TD(λ)").is_empty());
        assert!(typed_numbers("1. First, on x86-64.\n  2. Second.").is_empty());
        let found: Vec<String> = typed_numbers("$-1{,}800$ and $10^{-3}$")
            .into_iter()
            .map(|t| t.number)
            .collect();
        assert_eq!(found, vec!["1", "800"]);
        assert!(typed_numbers("with $\\gamma = 0.9$").is_empty());
    }
}
