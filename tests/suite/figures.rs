//! Every committed figure is legible in the book: no tick label is float noise (such as
//! `-1.1102230246251565e-16` for zero), and all text is at least 11 px as displayed in the
//! book's text column (a figure wider than the column is scaled down to it).

use std::path::{Path, PathBuf};

/// Smallest text size, in CSS px as displayed.
const MIN_PX: f64 = 11.0;

/// Figures drawn before the type was enlarged, by reproductions too long to rerun with the
/// change (the full regeneration redraws them). A directory leaves this list as soon as its
/// figures pass; the test fails if a listed one already passes.
const AWAITING_FULL_RERUN: &[&str] = &[];

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

fn svgs(dir: &Path, out: &mut Vec<PathBuf>) {
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            svgs(&p, out);
        } else if p.extension().is_some_and(|x| x == "svg") {
            out.push(p);
        }
    }
}

/// The text column's width: `--content-max-width` of the book's stylesheet.
fn column_px() -> f64 {
    let css = std::fs::read_to_string(root().join("book/theme/rlbook.css")).unwrap();
    let at = css
        .find("--content-max-width:")
        .expect("the column width is set");
    let rest = &css[at + "--content-max-width:".len()..];
    let px = rest.trim_start().split("px").next().unwrap().trim();
    px.parse().unwrap()
}

/// The value of `attr="…"` in the first tag of `svg` that has it.
fn attr<'a>(tag: &'a str, name: &str) -> Option<&'a str> {
    let pat = format!(" {name}=\"");
    let i = tag.find(&pat)? + pat.len();
    tag[i..].split('"').next()
}

/// `(font-size, text)` of every `<text>` element.
fn texts(svg: &str) -> Vec<(f64, String)> {
    let mut out = Vec::new();
    let mut rest = svg;
    while let Some(i) = rest.find("<text") {
        let tail = &rest[i..];
        let open_end = tail.find('>').unwrap();
        let tag = &tail[..open_end];
        let close = tail.find("</text>").unwrap();
        let size = attr(tag, "font-size").map_or(f64::NAN, |s| s.parse().unwrap());
        out.push((size, tail[open_end + 1..close].trim().to_string()));
        rest = &tail[close..];
    }
    out
}

/// Why a tick label reads as float noise: an exponent far below the axis (`1e-16`) or more
/// significant digits than an axis label needs.
fn noise(label: &str) -> Option<&'static str> {
    let v: f64 = label.replace('−', "-").parse().ok()?;
    if v != 0.0 && v.abs() < 1e-9 {
        return Some("a zero written as float noise");
    }
    let digits = label
        .split(['e', 'E'])
        .next()
        .unwrap()
        .chars()
        .filter(char::is_ascii_digit)
        .collect::<String>();
    let significant = digits.trim_start_matches('0').trim_end_matches('0').len();
    (label.contains('.') && significant > 8).then_some("more digits than a tick needs")
}

/// Problems of one figure.
fn problems(path: &Path, column: f64) -> Vec<String> {
    let svg = std::fs::read_to_string(path).unwrap();
    let head = &svg[..svg.find('>').unwrap()];
    let width: f64 = attr(head, "width").unwrap().parse().unwrap();
    let view_w: f64 = attr(head, "viewBox")
        .and_then(|v| v.split_whitespace().nth(2))
        .map_or(width, |w| w.parse().unwrap());
    // The image is shown at its width, scaled down to the column when wider (max-width: 100%);
    // text is in viewBox units.
    let scale = width.min(column) / view_w;
    let mut out = Vec::new();
    let mut small: Option<(f64, String)> = None;
    for (size, text) in texts(&svg) {
        if let Some(why) = noise(&text) {
            out.push(format!("tick label {text:?}: {why}"));
        }
        let shown = size * scale;
        // A size that is missing (NaN) counts as too small.
        let legible = shown >= MIN_PX;
        if !legible && small.as_ref().is_none_or(|s| shown < s.0) {
            small = Some((shown, text));
        }
    }
    if let Some((px, text)) = small {
        out.push(format!(
            "text shown at {px:.1} px (< {MIN_PX}) in a {column} px column, e.g. {text:?}"
        ));
    }
    out
}

#[test]
fn every_figure_has_plain_tick_labels_and_legible_text() {
    let column = column_px();
    assert_eq!(
        column,
        f64::from(rlbook::report::plot::COLUMN_PX),
        "plot::COLUMN_PX must follow the stylesheet's column width"
    );
    let mut files = Vec::new();
    svgs(&root().join("results"), &mut files);
    files.sort();
    assert!(files.len() > 30, "only {} figures", files.len());
    let mut failing = Vec::new();
    let mut pending_clean: Vec<&str> = AWAITING_FULL_RERUN.to_vec();
    for f in &files {
        let rel = f
            .strip_prefix(root())
            .unwrap()
            .to_string_lossy()
            .into_owned();
        let dir = rel.rsplit_once('/').unwrap().0.to_string();
        let p = problems(f, column);
        if AWAITING_FULL_RERUN.contains(&dir.as_str()) {
            if !p.is_empty() {
                pending_clean.retain(|d| *d != dir);
            }
            continue;
        }
        for m in p {
            failing.push(format!("{rel}: {m}"));
        }
    }
    for d in pending_clean {
        failing.push(format!(
            "{d}: its figures pass now: remove it from AWAITING_FULL_RERUN"
        ));
    }
    assert!(failing.is_empty(), "{}", failing.join("\n"));
}

#[test]
fn the_checks_catch_noise_and_small_type() {
    assert!(noise("-1.1102230246251565e-16").is_some());
    assert!(noise("0.30000000000000004").is_some());
    assert!(noise("-0.15").is_none() && noise("1000").is_none() && noise("1e-7").is_none());
    let dir = tempfile::tempdir().unwrap();
    let f = dir.path().join("a.svg");
    std::fs::write(
        &f,
        "<svg width=\"2300\" height=\"10\" viewBox=\"0 0 2300 10\"><text font-size=\"14\">\n\
         x\n</text></svg>",
    )
    .unwrap();
    // 14 px in a figure twice the column's width shows at 7 px.
    assert_eq!(problems(&f, 1150.0).len(), 1);
    std::fs::write(
        &f,
        "<svg width=\"700\" height=\"10\"><text font-size=\"11.3\">0</text></svg>",
    )
    .unwrap();
    assert!(problems(&f, 1150.0).is_empty());
}

/// One drawing element of a figure: its tag name, its opening tag and, for `<text>`, the text.
struct Element<'a> {
    kind: &'a str,
    tag: &'a str,
    text: String,
}

fn elements(svg: &str) -> Vec<Element<'_>> {
    let mut out = Vec::new();
    let mut rest = svg;
    while let Some(i) = rest.find('<') {
        let tail = &rest[i + 1..];
        let end = tail.find('>').unwrap();
        let tag = &tail[..end];
        let kind = tag.split([' ', '/']).next().unwrap_or("");
        let text = if kind == "text" {
            let close = tail.find("</text>").unwrap();
            tail[end + 1..close].trim().to_string()
        } else {
            String::new()
        };
        out.push(Element { kind, tag, text });
        rest = &tail[end..];
    }
    out
}

/// The distinct points of a polyline.
fn points(tag: &str) -> Vec<(i64, i64)> {
    let mut p: Vec<(i64, i64)> = attr(tag, "points")
        .unwrap_or("")
        .split_whitespace()
        .filter_map(|xy| {
            let (x, y) = xy.split_once(',')?;
            Some((x.parse::<f64>().ok()? as i64, y.parse::<f64>().ok()? as i64))
        })
        .collect();
    p.dedup();
    p
}

/// Why a legend label reads as a program's name rather than a reader's: snake_case, or a
/// dotted identifier such as `ours.A`.
fn raw_identifier(label: &str) -> Option<&'static str> {
    let words = label.split(|c: char| c.is_whitespace() || "()[],;:=".contains(c));
    for w in words {
        let parts: Vec<&str> = w.split('_').collect();
        if parts.len() > 1 && parts.iter().all(|p| !p.is_empty()) {
            return Some("snake_case");
        }
        let dotted: Vec<&str> = w.split('.').collect();
        if dotted.len() > 1
            && dotted
                .iter()
                .all(|p| p.chars().next().is_some_and(char::is_alphabetic))
        {
            return Some("a dotted identifier");
        }
    }
    None
}

/// Problems of one figure's legend and series: a legend entry whose colour draws nothing in
/// the chart, a legend label that is an identifier, and a chart whose series are all single
/// points without a marker (which draw nothing visible).
fn series_problems(svg: &str) -> Vec<String> {
    let els = elements(svg);
    let mut legend: Vec<(String, String)> = Vec::new();
    let mut sample = vec![false; els.len()];
    for (i, e) in els.iter().enumerate() {
        if e.kind != "text" || attr(e.tag, "text-anchor") != Some("start") {
            continue;
        }
        let y = attr(e.tag, "y")
            .and_then(|y| y.parse::<f64>().ok())
            .map(|y| y as i64);
        // The legend's sample: the horizontal strokes (and marker) just before its label.
        let mut colour = None;
        let mut j = i;
        while j > 0 {
            let p = &els[j - 1];
            let on_row = match p.kind {
                "polyline" => {
                    let pts = points(p.tag);
                    pts.len() == 2 && pts.iter().all(|q| Some(q.1) == y)
                }
                "circle" => {
                    attr(p.tag, "cy")
                        .and_then(|c| c.parse::<f64>().ok())
                        .map(|c| c as i64)
                        == y
                }
                _ => false,
            };
            if !on_row {
                break;
            }
            if p.kind == "polyline" {
                colour = attr(p.tag, "stroke").map(str::to_string);
            }
            sample[j - 1] = true;
            j -= 1;
        }
        if let Some(c) = colour {
            legend.push((e.text.clone(), c));
        }
    }
    let mut out = Vec::new();
    // Colours that draw something in the chart itself, and whether anything is more than a
    // single unmarked point.
    let mut drawn = std::collections::BTreeSet::new();
    let mut visible_series = false;
    let mut series = false;
    for (e, is_sample) in els.iter().zip(&sample) {
        if *is_sample {
            continue;
        }
        match e.kind {
            "polyline" => {
                series = true;
                if points(e.tag).len() > 1 {
                    visible_series = true;
                    drawn.extend(attr(e.tag, "stroke").map(str::to_string));
                }
            }
            "circle" | "polygon" | "path" => {
                visible_series = true;
                drawn.extend(attr(e.tag, "fill").map(str::to_string));
                drawn.extend(attr(e.tag, "stroke").map(str::to_string));
            }
            _ => {}
        }
    }
    for (label, colour) in &legend {
        if !drawn.contains(colour) {
            out.push(format!(
                "legend entry {label:?} ({colour}) draws nothing in the chart"
            ));
        }
        if let Some(why) = raw_identifier(label) {
            out.push(format!("legend entry {label:?} is {why}, not words"));
        }
    }
    if series && !visible_series {
        out.push("every series is a single point without a marker".to_string());
    }
    out
}

#[test]
fn every_legend_entry_draws_a_series_named_in_words() {
    let mut files = Vec::new();
    svgs(&root().join("results"), &mut files);
    files.sort();
    let mut failing = Vec::new();
    let mut entries = 0;
    for f in &files {
        let svg = std::fs::read_to_string(f).unwrap();
        entries += svg.matches("text-anchor=\"start\"").count();
        let rel = f.strip_prefix(root()).unwrap().display().to_string();
        failing.extend(
            series_problems(&svg)
                .into_iter()
                .map(|m| format!("{rel}: {m}")),
        );
    }
    assert!(
        entries > 30,
        "only {entries} legend-like labels in {} figures",
        files.len()
    );
    assert!(failing.is_empty(), "{}", failing.join("\n"));
}

/// The check fails on doctored figures: a legend entry whose series is gone, a label that is
/// an identifier, and a chart of single unmarked points.
#[test]
fn the_series_check_catches_an_empty_legend_entry_an_identifier_and_lone_points() {
    let entry = |colour: &str, label: &str| {
        format!(
            "<polyline fill=\"none\" stroke=\"{colour}\" points=\"70,436 96,436 \"/>\n\
             <text x=\"102\" y=\"436\" dy=\"0.5ex\" text-anchor=\"start\" font-size=\"11.3\">\n{label}\n</text>\n"
        )
    };
    let line = |colour: &str, pts: &str| {
        format!("<polyline fill=\"none\" stroke=\"{colour}\" points=\"{pts}\"/>\n")
    };
    let svg = |body: String| format!("<svg width=\"720\" height=\"476\">\n{body}</svg>");
    let good = svg(line("#1F77B4", "10,10 20,30 ") + &entry("#1F77B4", "λ=0.9"));
    assert!(
        series_problems(&good).is_empty(),
        "{:?}",
        series_problems(&good)
    );
    let gone = svg(line("#1F77B4", "10,10 20,30 ")
        + &entry("#1F77B4", "λ=0.9")
        + &entry("#FF7F0E", "λ=1"));
    assert_eq!(
        series_problems(&gone).len(),
        1,
        "{:?}",
        series_problems(&gone)
    );
    for raw in ["ours.A", "td_lambda", "mean (ours.B)"] {
        let named = svg(line("#1F77B4", "10,10 20,30 ") + &entry("#1F77B4", raw));
        assert_eq!(series_problems(&named).len(), 1, "{raw}");
    }
    let lone = svg(line("#1F77B4", "10,10 ") + &line("#FF7F0E", "40,12 "));
    assert_eq!(
        series_problems(&lone).len(),
        1,
        "{:?}",
        series_problems(&lone)
    );
    let marked = lone.replace(
        "</svg>",
        "<circle cx=\"10\" cy=\"10\" r=\"3\" fill=\"#1F77B4\"/>\n</svg>",
    );
    assert!(series_problems(&marked).is_empty());
    assert!(raw_identifier("λ=0.975").is_none() && raw_identifier("Q-learning, α=0.5").is_none());
}
