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

pub(super) fn root() -> &'static Path {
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
pub(super) fn attr<'a>(tag: &'a str, name: &str) -> Option<&'a str> {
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
pub(super) struct Element<'a> {
    pub(super) kind: &'a str,
    pub(super) tag: &'a str,
    pub(super) text: String,
}

pub(super) fn elements(svg: &str) -> Vec<Element<'_>> {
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

/// The value of a numeric attribute, rounded down to a whole pixel.
pub(super) fn px(tag: &str, name: &str) -> Option<i64> {
    attr(tag, name)?.parse::<f64>().ok().map(|v| v as i64)
}

/// The distinct points of a polyline.
pub(super) fn points(tag: &str) -> Vec<(i64, i64)> {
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

/// Whether a figure is a chart (axes with numbered ticks) rather than a grid or heat map: its
/// vertical axis has tick labels that are numbers, right-aligned against it.
pub(super) fn is_chart(els: &[Element]) -> bool {
    els.iter().any(|e| {
        e.kind == "text"
            && attr(e.tag, "text-anchor") == Some("end")
            && e.text.replace('−', "-").parse::<f64>().is_ok()
    })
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

/// A chart's legend: each entry's label and colour, and which elements are the entries'
/// samples (the short strokes and marker drawn just before each label) rather than the chart.
struct Legend {
    entries: Vec<(String, String)>,
    sample: Vec<bool>,
}

fn legend(els: &[Element]) -> Legend {
    let mut entries = Vec::new();
    let mut sample = vec![false; els.len()];
    for (i, e) in els.iter().enumerate() {
        if e.kind != "text" || attr(e.tag, "text-anchor") != Some("start") {
            continue;
        }
        let y = px(e.tag, "y");
        let mut colour = None;
        let mut j = i;
        while j > 0 {
            let p = &els[j - 1];
            let on_row = match p.kind {
                "polyline" => {
                    let pts = points(p.tag);
                    pts.len() == 2 && pts.iter().all(|q| Some(q.1) == y)
                }
                "circle" => px(p.tag, "cy") == y,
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
            entries.push((e.text.clone(), c));
        }
    }
    Legend { entries, sample }
}

/// Problems of one figure's legend: an entry whose colour draws nothing in the chart, and a
/// label that is an identifier.
fn series_problems(svg: &str) -> Vec<String> {
    let els = elements(svg);
    let legend = legend(&els);
    // Colours that draw something in the chart itself.
    let mut drawn = std::collections::BTreeSet::new();
    for (e, is_sample) in els.iter().zip(&legend.sample) {
        if *is_sample {
            continue;
        }
        match e.kind {
            "polyline" if points(e.tag).len() > 1 => {
                drawn.extend(attr(e.tag, "stroke").map(str::to_string));
            }
            "circle" | "polygon" | "path" => {
                drawn.extend(attr(e.tag, "fill").map(str::to_string));
                drawn.extend(attr(e.tag, "stroke").map(str::to_string));
            }
            _ => {}
        }
    }
    let mut out = Vec::new();
    for (label, colour) in &legend.entries {
        if !drawn.contains(colour) {
            out.push(format!(
                "legend entry {label:?} ({colour}) draws nothing in the chart"
            ));
        }
        if let Some(why) = raw_identifier(label) {
            out.push(format!("legend entry {label:?} is {why}, not words"));
        }
    }
    out
}

/// What a chart draws in one colour outside its legend: the distinct points of its lines and
/// the distinct centres of its markers.
#[derive(Default)]
struct Drawn {
    points: std::collections::BTreeSet<(i64, i64)>,
    markers: std::collections::BTreeSet<(i64, i64)>,
}

/// Problems of one chart's series, each series being what one colour draws (black is the
/// axes'): a series of a single point without a marker (a line through one point draws
/// nothing), a chart whose every series is a single point, marked or not (a figure drawn from
/// one point shows no curve), and a chart that draws no series at all. A grid or heat map has
/// no series and is not checked.
fn one_point_problems(svg: &str) -> Vec<String> {
    let els = elements(svg);
    if !is_chart(&els) {
        return Vec::new();
    }
    let legend = legend(&els);
    let mut series: std::collections::BTreeMap<&str, Drawn> = Default::default();
    for (e, is_sample) in els.iter().zip(&legend.sample) {
        if *is_sample {
            continue;
        }
        match e.kind {
            "polyline" => {
                let Some(colour) = attr(e.tag, "stroke").filter(|c| *c != "#000000") else {
                    continue;
                };
                series
                    .entry(colour)
                    .or_default()
                    .points
                    .extend(points(e.tag));
            }
            "circle" => {
                let (Some(colour), Some(x), Some(y)) =
                    (attr(e.tag, "fill"), px(e.tag, "cx"), px(e.tag, "cy"))
                else {
                    continue;
                };
                series.entry(colour).or_default().markers.insert((x, y));
            }
            _ => {}
        }
    }
    let mut out = Vec::new();
    if series.is_empty() {
        out.push("a chart that draws no series".to_string());
    }
    let mut longest = 0;
    for (colour, d) in &series {
        let n = d.points.len().max(d.markers.len());
        longest = longest.max(n);
        if d.points.len() < 2 && d.markers.is_empty() {
            out.push(format!(
                "the series drawn in {colour} is a single point without a marker"
            ));
        }
    }
    if !series.is_empty() && longest < 2 {
        out.push(format!(
            "every one of its {} series is a single point: a figure drawn from one point",
            series.len()
        ));
    }
    out
}

/// Every committed figure with its path from the repository root, sorted.
fn committed() -> Vec<(String, String)> {
    let mut files = Vec::new();
    svgs(&root().join("results"), &mut files);
    files.sort();
    files
        .iter()
        .map(|f| {
            let rel = f.strip_prefix(root()).unwrap().display().to_string();
            (rel, std::fs::read_to_string(f).unwrap())
        })
        .collect()
}

#[test]
fn no_committed_figure_is_drawn_from_one_point() {
    let figures = committed();
    let charts = figures
        .iter()
        .filter(|(_, svg)| is_chart(&elements(svg)))
        .count();
    assert!(
        charts > 25,
        "only {charts} charts in {} figures",
        figures.len()
    );
    let failing: Vec<String> = figures
        .iter()
        .flat_map(|(rel, svg)| {
            one_point_problems(svg)
                .into_iter()
                .map(move |m| format!("{rel}: {m}"))
        })
        .collect();
    assert!(failing.is_empty(), "{}", failing.join("\n"));
}

/// The check fails on committed charts broken on purpose: one series cut to its first point,
/// every series cut so, and the same with markers; 13.6.2's sweep, whose λ = 1 is one marked
/// point beside longer curves, passes.
#[test]
fn the_one_point_check_catches_a_committed_chart_cut_to_single_points() {
    let read = |rel: &str| std::fs::read_to_string(root().join(rel)).unwrap();
    let curves = read("results/13.7.2/curves.svg");
    assert!(one_point_problems(&curves).is_empty());
    assert!(one_point_problems(&read("results/13.6.2/td_lambda_sweep.svg")).is_empty());
    // Each series line (stroke width 2) keeps only its first point.
    let cut = |svg: &str, colours: &[&str]| -> String {
        let mut out = String::new();
        for line in svg.lines() {
            let series = colours
                .iter()
                .any(|c| line.contains(&format!("stroke=\"{c}\" stroke-width=\"2\"")));
            match line.find("points=\"") {
                Some(at) if series => {
                    let first = line[at + 8..].split(' ').next().unwrap();
                    out += &format!("{}points=\"{first} \"/>\n", &line[..at]);
                }
                _ => out += &format!("{line}\n"),
            }
        }
        out
    };
    let all = ["#1F77B4", "#D62728", "#2CA02C", "#9467BD"];
    let one = one_point_problems(&cut(&curves, &all[..1]));
    assert_eq!(one.len(), 1, "{one:?}");
    assert!(
        one[0].contains("#1F77B4 is a single point without a marker"),
        "{one:?}"
    );
    let every = one_point_problems(&cut(&curves, &all));
    assert_eq!(every.len(), 5, "{every:?}");
    assert!(
        every[4].contains("a figure drawn from one point"),
        "{every:?}"
    );
    // Markers make each point visible, but the figure still shows no curve.
    let markers: String = all
        .iter()
        .map(|c| format!("<circle cx=\"90\" cy=\"90\" r=\"3\" fill=\"{c}\"/>\n"))
        .collect();
    let marked = cut(&curves, &all).replace("</svg>", &format!("{markers}</svg>"));
    let marked = one_point_problems(&marked);
    assert_eq!(marked.len(), 1, "{marked:?}");
    assert!(
        marked[0].contains("every one of its 4 series"),
        "{marked:?}"
    );
    // A grid figure has no series and is not a chart.
    assert!(one_point_problems(&read("results/13.5/pi_initial.svg")).is_empty());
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

/// The checks fail on doctored figures: a legend entry whose series is gone, a label that is
/// an identifier, and a chart of single points, unmarked or marked.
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
    // A tick label on the vertical axis makes it a chart, whose series the one-point check reads.
    let tick = "<text x=\"72\" y=\"351\" text-anchor=\"end\">\n20\n</text>\n";
    let lone = svg(tick.to_string() + &line("#1F77B4", "10,10 ") + &line("#FF7F0E", "40,12 "));
    let found = one_point_problems(&lone);
    assert_eq!(found.len(), 3, "{found:?}");
    let marked = lone.replace(
        "</svg>",
        "<circle cx=\"10\" cy=\"10\" r=\"3\" fill=\"#1F77B4\"/>\n</svg>",
    );
    // The orange point still has no marker, and the chart is still two single points.
    assert_eq!(one_point_problems(&marked).len(), 2);
    let with_curve = marked.replace("</svg>", &(line("#2CA02C", "10,10 20,30 ") + "</svg>"));
    assert_eq!(one_point_problems(&with_curve).len(), 1);
    assert!(raw_identifier("λ=0.975").is_none() && raw_identifier("Q-learning, α=0.5").is_none());
}
