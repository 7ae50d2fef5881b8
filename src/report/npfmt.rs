//! NumPy's `str()` of one-dimensional arrays, so that traces read exactly as the chapter's
//! notebooks printed them (NumPy ≥ 1.14 defaults: precision 8, `floatmode='maxprec'`, line
//! width 75, one space between elements).

const LINE_WIDTH: usize = 75;

/// Joins already-formatted, equal-width elements the way NumPy's `_formatArray` wraps a 1-D
/// array: a hanging indent of one space, wrap before an element that would pass column 74.
fn wrap(words: &[String]) -> String {
    let hanging = " ";
    let elem_width = LINE_WIDTH - 1; // max(len(separator.rstrip()), len(']'))
    let mut s = String::new();
    let mut line = hanging.to_string();
    for (i, w) in words.iter().enumerate() {
        let needs_wrap = line.len() + w.len() > elem_width && line.len() > hanging.len();
        if needs_wrap {
            s.push_str(line.trim_end());
            s.push('\n');
            line = hanging.to_string();
        }
        line.push_str(w);
        if i + 1 < words.len() {
            line.push(' ');
        }
    }
    s.push_str(&line);
    format!("[{}]", &s[hanging.len()..])
}

/// `str(np.array(values))` for an integer array.
pub fn int_array(values: &[i64]) -> String {
    let strs: Vec<String> = values.iter().map(|v| v.to_string()).collect();
    let width = strs.iter().map(String::len).max().unwrap_or(0);
    let words: Vec<String> = strs.iter().map(|s| format!("{s:>width$}")).collect();
    wrap(&words)
}

/// One float in NumPy's positional `maxprec` form before padding: at most 8 fractional digits,
/// trailing zeros trimmed, the point kept (`0.`, `0.89`).
fn positional(x: f64) -> String {
    let s = format!("{x:.8}");
    let s = s.trim_end_matches('0');
    // Rust prints -0.0 as "-0.00000000"; NumPy prints "-0." too, so the sign stays.
    s.to_string()
}

/// `str(np.array(values))` for a float64 array, or `None` where NumPy would switch to
/// scientific notation (largest |x| ≥ 1e8, smallest non-zero |x| < 1e-4, or their ratio > 1000),
/// which these traces never need.
pub fn float_array(values: &[f64]) -> Option<String> {
    let abs: Vec<f64> = values
        .iter()
        .map(|v| v.abs())
        .filter(|v| *v != 0.0)
        .collect();
    if let (Some(max), Some(min)) = (
        abs.iter().cloned().reduce(f64::max),
        abs.iter().cloned().reduce(f64::min),
    ) && (max >= 1e8 || min < 1e-4 || max / min > 1000.0)
    {
        return None;
    }
    if values.iter().any(|v| !v.is_finite()) {
        return None;
    }
    let strs: Vec<String> = values.iter().map(|&v| positional(v)).collect();
    let split: Vec<(&str, &str)> = strs
        .iter()
        .map(|s| s.split_once('.').expect("positional has a point"))
        .collect();
    let pad_left = split.iter().map(|(i, _)| i.len()).max().unwrap_or(0);
    let pad_right = split.iter().map(|(_, f)| f.len()).max().unwrap_or(0);
    let words: Vec<String> = split
        .iter()
        .map(|(i, f)| format!("{i:>pad_left$}.{f:<pad_right$}"))
        .collect();
    Some(wrap(&words))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn matches_numpy_for_the_chapter_trace() {
        let v = [
            -0.0991272,
            -0.0991272,
            -0.0991272,
            -0.09921448,
            0.0,
            -0.09921448,
            -0.09929303,
            -1.0,
            0.0,
        ];
        assert_eq!(
            float_array(&v).unwrap(),
            "[-0.0991272  -0.0991272  -0.0991272  -0.09921448  0.         -0.09921448\n -0.09929303 -1.          0.        ]"
        );
        let v = [0.7019, 0.791, 0.89, 0.791, 0.0, 1.0, 0.89, 1.0, 0.0];
        assert_eq!(
            float_array(&v).unwrap(),
            "[0.7019 0.791  0.89   0.791  0.     1.     0.89   1.     0.    ]"
        );
        assert_eq!(
            int_array(&[1, 3, 1, 1, 0, 1, 3, 3, 0]),
            "[1 3 1 1 0 1 3 3 0]"
        );
        assert_eq!(int_array(&[10, 3]), "[10  3]");
    }

    #[test]
    fn declines_scientific_cases() {
        assert!(float_array(&[1e-5, 1.0]).is_none());
        assert!(float_array(&[1.0, 5000.0]).is_none());
    }
}
