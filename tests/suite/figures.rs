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
