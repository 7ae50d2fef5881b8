//! Every figure reaches what its caption names: a caption that names a reference line, a
//! limit or a threshold declares the values behind it (`lines=` of its `{{#figure}}` tag, read
//! from the section's `values.json`), and the figure's vertical axis reaches each of them. The
//! figures are read as the book reads them (`book::figures::expand_page` over every page), so
//! a figure a page adds is checked without a change here.

use super::figures::{Element, attr, elements, is_chart, points, root};
use rlbook::book::figures::{Figure, expand_page};

/// Words by which a caption names a line, limit or threshold the figure must show. "each
/// threshold" and "thresholds" (a performance profile's horizontal axis is every threshold)
/// name no one value.
const NAMES_A_LINE: [&str; 9] = [
    "exact line",
    "exact reference",
    "exact return",
    "reference line",
    "limit",
    "threshold",
    "clipped at",
    "cut below",
    "exceeds",
];

/// The words of [`NAMES_A_LINE`] that `caption` uses.
fn named_lines(caption: &str) -> Vec<&'static str> {
    let text = caption.to_lowercase();
    NAMES_A_LINE
        .into_iter()
        .filter(|w| {
            text.match_indices(w).any(|(at, _)| {
                let every = *w == "threshold" && text[at + w.len()..].starts_with('s');
                !every && !text[..at].ends_with("each ")
            })
        })
        .collect()
}

/// Whether tick pixels `ys` of values `vs` lie on one straight map from value to pixel
/// (through the first and last tick), within 1.5 px.
fn fits(ys: &[f64], vs: &[f64]) -> bool {
    let (n, (y0, v0)) = (ys.len() - 1, (ys[0], vs[0]));
    let slope = (ys[n] - y0) / (vs[n] - v0);
    ys.iter()
        .zip(vs)
        .all(|(y, v)| (y0 + (v - v0) * slope - y).abs() <= 1.5)
}

/// The range of a chart's vertical axis, as drawn: the values at the two ends of the axis line
/// (the longest black vertical stroke), read from the tick labels' values at their heights,
/// on a linear scale or, where the ticks are spaced so, a logarithmic one.
fn y_range(els: &[Element]) -> Result<(f64, f64), String> {
    let mut ticks: Vec<(f64, f64)> = els
        .iter()
        .filter(|e| e.kind == "text" && attr(e.tag, "text-anchor") == Some("end"))
        .filter_map(|e| {
            let v = e.text.replace('−', "-").parse::<f64>().ok()?;
            Some((attr(e.tag, "y")?.parse::<f64>().ok()?, v))
        })
        .collect();
    ticks.sort_by(|a, b| a.0.total_cmp(&b.0));
    if ticks.len() < 2 {
        return Err(format!("{} tick labels on its vertical axis", ticks.len()));
    }
    let axis = els
        .iter()
        .filter(|e| e.kind == "polyline" && attr(e.tag, "stroke") == Some("#000000"))
        .map(|e| points(e.tag))
        .filter(|p| p.len() == 2 && p[0].0 == p[1].0)
        .max_by_key(|p| (p[0].1 - p[1].1).abs())
        .ok_or("no vertical axis line")?;
    let (ys, vs): (Vec<f64>, Vec<f64>) = ticks.into_iter().unzip();
    let logs: Vec<f64> = vs.iter().map(|v| v.log10()).collect();
    let (scale, log): (&[f64], bool) = if fits(&ys, &vs) {
        (vs.as_slice(), false)
    } else if vs.iter().all(|v| *v > 0.0) && fits(&ys, &logs) {
        (logs.as_slice(), true)
    } else {
        return Err("tick labels on neither a linear nor a logarithmic scale".into());
    };
    let n = ys.len() - 1;
    let at = |pixel: f64| {
        let s = scale[0] + (pixel - ys[0]) * (scale[n] - scale[0]) / (ys[n] - ys[0]);
        if log { 10f64.powf(s) } else { s }
    };
    let (a, b) = (at(axis[0].1 as f64), at(axis[1].1 as f64));
    Ok((a.min(b), a.max(b)))
}

/// Problems of figure `fig` (drawn as `svg`) against its caption: a caption that names a line,
/// limit or threshold without declaring its value, a declared value `value` does not know, and
/// one outside the vertical axis.
fn caption_problems(fig: &Figure, svg: &str, value: impl Fn(&str) -> Option<f64>) -> Vec<String> {
    let mut out = Vec::new();
    let named = named_lines(&fig.caption);
    if !named.is_empty() && fig.lines.is_empty() {
        out.push(format!(
            "its caption names {named:?} but its tag declares no lines=… for the axis to reach"
        ));
    }
    if fig.lines.is_empty() {
        return out;
    }
    let els = elements(svg);
    let range = if is_chart(&els) {
        y_range(&els)
    } else {
        Err("not a chart with a vertical axis".into())
    };
    let (low, high) = match range {
        Ok(r) => r,
        Err(e) => {
            out.push(format!("lines={}: {e}", fig.lines.join(",")));
            return out;
        }
    };
    for name in &fig.lines {
        match value(name) {
            None => out.push(format!("lines=: no value {name} in results/{}/", fig.id)),
            Some(v) if !(low..=high).contains(&v) => out.push(format!(
                "{name} = {v} lies outside its vertical axis, {low:.4} to {high:.4}"
            )),
            Some(_) => {}
        }
    }
    out
}

/// The estimate of every value of section `id`, by name.
fn values(id: &str) -> std::collections::BTreeMap<String, f64> {
    let path = root().join(format!("results/{id}/values.json"));
    let Ok(text) = std::fs::read_to_string(&path) else {
        return Default::default();
    };
    let list: Vec<serde_json::Value> = serde_json::from_str(&text).unwrap();
    list.iter()
        .filter_map(|v| Some((v["name"].as_str()?.to_string(), v["estimate"].as_f64()?)))
        .collect()
}

/// Every figure the book's pages declare, as the book numbers them.
fn declared() -> Vec<Figure> {
    let src = root().join("book/src");
    let mut pages: Vec<_> = std::fs::read_dir(&src)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "md"))
        .collect();
    pages.sort();
    let mut out = Vec::new();
    for p in pages {
        let text = std::fs::read_to_string(&p).unwrap();
        let name = p.file_name().unwrap().to_string_lossy().into_owned();
        let key = name.trim_end_matches(".md");
        let (_, figs) =
            expand_page(&text, key, &name, &src).unwrap_or_else(|e| panic!("{name}: {e}"));
        out.extend(figs);
    }
    out
}

#[test]
fn every_figure_declares_and_reaches_the_lines_its_caption_names() {
    let figures = declared();
    assert!(figures.len() > 40, "only {} figures", figures.len());
    let mut failing = Vec::new();
    let mut reached = 0;
    for fig in &figures {
        let svg = std::fs::read_to_string(root().join(format!("results/{}/{}", fig.id, fig.svg)))
            .unwrap();
        let known = values(&fig.id);
        let found = caption_problems(fig, &svg, |n| known.get(n).copied());
        reached += fig.lines.len();
        failing.extend(
            found
                .into_iter()
                .map(|m| format!("figure {} ({}): {m}", fig.number, fig.svg)),
        );
    }
    assert!(reached >= 6, "only {reached} declared lines");
    assert!(failing.is_empty(), "{}", failing.join("\n"));
}

/// The check fails on 13.7.2's committed episode-length figure declared wrongly: a caption
/// naming the time limit without declaring it, and a limit above the axis; it reads the
/// figure's logarithmic axis as reaching the 500-step limit, and 13.6.4's linear one as
/// reaching both exact returns.
#[test]
fn the_caption_check_catches_an_undeclared_or_unreached_line() {
    let svg = std::fs::read_to_string(root().join("results/13.7.2/lengths.svg")).unwrap();
    let (low, high) = y_range(&elements(&svg)).unwrap();
    assert!(
        low < 20.0 && (500.0..2000.0).contains(&high),
        "{low} {high}"
    );
    let fig = |lines: &[&str]| Figure {
        number: "13.7.2-2".into(),
        page: "13.7.2.md".into(),
        summary: String::new(),
        id: "13.7.2".into(),
        svg: "lengths.svg".into(),
        caption: "Episode length: the faithful loop ignores the time limit.".into(),
        lines: lines.iter().map(|s| s.to_string()).collect(),
    };
    let limit = |v: f64| move |n: &str| (n == "env.limit").then_some(v);
    assert!(caption_problems(&fig(&["env.limit"]), &svg, limit(500.0)).is_empty());
    let undeclared = caption_problems(&fig(&[]), &svg, limit(500.0));
    assert_eq!(undeclared.len(), 1, "{undeclared:?}");
    assert!(undeclared[0].contains("\"limit\""), "{undeclared:?}");
    let above = caption_problems(&fig(&["env.limit"]), &svg, limit(5000.0));
    assert_eq!(above.len(), 1, "{above:?}");
    assert!(above[0].contains("outside its vertical axis"), "{above:?}");
    let unknown = caption_problems(&fig(&["env.limits"]), &svg, limit(500.0));
    assert!(unknown[0].contains("no value env.limits"), "{unknown:?}");
    let taxi =
        std::fs::read_to_string(root().join("results/13.6.4/learning_curve_seeds.svg")).unwrap();
    let (low, high) = y_range(&elements(&taxi)).unwrap();
    let known = values("13.6.4");
    for name in ["exact.optimal_return", "exact.eps_greedy_return"] {
        assert!((low..=high).contains(&known[name]), "{name} {low} {high}");
    }
    // A performance profile's "each threshold" names no one line.
    assert!(named_lines("the share above each threshold, over a range of thresholds").is_empty());
    assert_eq!(named_lines("below the threshold"), ["threshold"]);
    assert_eq!(
        named_lines("Points whose error exceeds 0.7 are left out"),
        ["exceeds"]
    );
}
