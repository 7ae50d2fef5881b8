//! Values inside the pages' math: where a page's math is (the spans KaTeX renders, found the
//! way mdbook-katex finds them) and how a value is written there, so that a setting shown in a
//! formula comes from a tag like any other number.

/// The byte spans `(start, end)` of `text` that KaTeX renders: `$$…$$` and `$…$`, with their
/// delimiters, outside code spans and fenced blocks. As in mdbook-katex, a backslash escapes
/// the next byte and a delimiter preceded by an odd run of backslashes closes nothing.
pub fn spans(text: &str) -> Vec<(usize, usize)> {
    let b = text.as_bytes();
    let mut out = Vec::new();
    let mut i = 0;
    while i < b.len() {
        match b[i] {
            b'\\' => i += 2,
            b'`' => i = after_code(text, i),
            b'$' => {
                let delim = if b.get(i + 1) == Some(&b'$') {
                    "$$"
                } else {
                    "$"
                };
                let start = i;
                let mut from = i + delim.len();
                let end = loop {
                    let Some(k) = text[from..].find(delim).map(|k| from + k) else {
                        break None;
                    };
                    let slashes = b[..k].iter().rev().take_while(|&&c| c == b'\\').count();
                    if slashes % 2 == 0 {
                        break Some(k + delim.len());
                    }
                    from = k + delim.len();
                };
                match end {
                    Some(e) => {
                        out.push((start, e));
                        i = e;
                    }
                    // An unclosed delimiter opens nothing (KaTeX leaves it as text).
                    None => break,
                }
            }
            _ => i += 1,
        }
    }
    out
}

/// The end of the code span or fenced block whose backticks start at `i`: just after the
/// closing run of as many backticks, or the end of the text.
fn after_code(text: &str, i: usize) -> usize {
    let b = text.as_bytes();
    let n = b[i..].iter().take_while(|&&c| c == b'`').count();
    let fence = "`".repeat(n);
    let mut from = i + n;
    while let Some(k) = text[from..].find(&fence).map(|k| from + k) {
        let run = b[k..].iter().take_while(|&&c| c == b'`').count();
        if run == n {
            return k + n;
        }
        from = k + run;
    }
    text.len()
}

/// Whether byte `pos` of a text with math `spans` is inside math.
pub fn inside(spans: &[(usize, usize)], pos: usize) -> bool {
    spans.iter().any(|&(a, b)| a <= pos && pos < b)
}

/// A number rendered for prose, rewritten for math: TeX spaces a comma as punctuation, so a
/// thousands separator (`1,200`) is written `1{,}200`. The other characters of the prose form
/// (digits, the point, U+2212, brackets) read the same in math.
pub fn number_in_math(prose: &str) -> String {
    let chars: Vec<char> = prose.chars().collect();
    let mut out = String::with_capacity(prose.len() + 4);
    for (k, &c) in chars.iter().enumerate() {
        let digit_before = k > 0 && chars[k - 1].is_ascii_digit();
        let group_after = chars.len() >= k + 4
            && chars[k + 1..k + 4].iter().all(char::is_ascii_digit)
            && chars.get(k + 4).is_none_or(|d| !d.is_ascii_digit());
        if c == ',' && digit_before && group_after {
            out += "{,}";
        } else {
            out.push(c);
        }
    }
    out
}

/// `x` in TeX's power-of-ten notation, the way a formula writes a small setting: `10^{-3}`,
/// `3 \cdot 10^{-4}`, `2.5 \cdot 10^{-4}`; with `digits`, that many decimals of the mantissa,
/// otherwise the shortest that gives back `x`. An exponent of zero writes the mantissa alone.
pub fn power_of_ten(x: f64, digits: Option<u8>) -> Result<String, String> {
    if !x.is_finite() {
        return Err(format!("{x} has no power-of-ten form"));
    }
    let s = match digits {
        Some(d) => format!("{:.*e}", d as usize, x),
        None => format!("{x:e}"),
    };
    let (mantissa, exponent) = s.split_once('e').expect("LowerExp writes an exponent");
    let exponent: i32 = exponent
        .parse()
        .expect("LowerExp writes an integer exponent");
    let mantissa = mantissa.replace('-', "−");
    Ok(match (mantissa.as_str(), exponent) {
        (m, 0) => m.to_string(),
        ("1", e) => format!("10^{{{}}}", signed(e)),
        ("−1", e) => format!("−10^{{{}}}", signed(e)),
        (m, e) => format!("{m} \\cdot 10^{{{}}}", signed(e)),
    })
}

/// An exponent with a real minus sign, as the rest of the book writes negative numbers.
fn signed(e: i32) -> String {
    if e < 0 {
        format!("−{}", -e)
    } else {
        e.to_string()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn math_of(text: &str) -> Vec<&str> {
        spans(text).into_iter().map(|(a, b)| &text[a..b]).collect()
    }

    #[test]
    fn math_is_found_as_katex_finds_it() {
        assert_eq!(
            math_of("a $x = 1$ b $$y$$ c `$no$` d \\$5 and $z$"),
            vec!["$x = 1$", "$$y$$", "$z$"]
        );
        assert_eq!(math_of("```\n$code$\n```\n$m$"), vec!["$m$"]);
        assert_eq!(math_of("$a \\$ b$ $$c$$"), vec!["$a \\$ b$", "$$c$$"]);
        assert_eq!(math_of("costs $5 and more"), Vec::<&str>::new());
        let text = "x $a$ y";
        let s = spans(text);
        assert!(inside(&s, 2) && inside(&s, 4) && !inside(&s, 5) && !inside(&s, 0));
    }

    #[test]
    fn thousands_separators_are_braced_in_math_and_nothing_else_changes() {
        assert_eq!(number_in_math("1,200"), "1{,}200");
        assert_eq!(number_in_math("−1,234,567.5"), "−1{,}234{,}567.5");
        assert_eq!(number_in_math("0.99"), "0.99");
        assert_eq!(
            number_in_math("−28.1 [−29.0, −27.2]"),
            "−28.1 [−29.0, −27.2]"
        );
        assert_eq!(number_in_math("1,2345"), "1,2345");
    }

    #[test]
    fn small_settings_are_written_as_powers_of_ten() {
        assert_eq!(power_of_ten(0.001, None).unwrap(), "10^{−3}");
        assert_eq!(power_of_ten(0.0003, None).unwrap(), "3 \\cdot 10^{−4}");
        assert_eq!(power_of_ten(0.00025, None).unwrap(), "2.5 \\cdot 10^{−4}");
        assert_eq!(power_of_ten(1e-13, None).unwrap(), "10^{−13}");
        assert_eq!(power_of_ten(-0.01, None).unwrap(), "−10^{−2}");
        assert_eq!(power_of_ten(25000.0, Some(1)).unwrap(), "2.5 \\cdot 10^{4}");
        assert_eq!(power_of_ten(5.0, None).unwrap(), "5");
        assert!(power_of_ten(f64::NAN, None).is_err());
    }
}
