//! Numbered figures with captions and their sources, the list of figures, and the source line
//! beside a table:
//!
//! - `{{#figure <id> <file.svg> data=<file>[,<file>…] code=<path> [lines=<value>[,<value>…]]}}`
//!   … caption … `{{#endfigure}}` draws `results/<id>/<file.svg>` as "Figure <page>-<n>" with
//!   the caption (Markdown, tags allowed) and links to the data it was drawn from and the code
//!   that drew it; `lines=` names the values of section `<id>` (`values.json`) behind the
//!   reference lines, limits and thresholds the caption names, which the figure's axis must
//!   reach (`tests/suite/figure_captions.rs` checks every committed figure);
//! - `{{#sources <id> data=<file>[,<file>…] code=<path>}}` is that link line alone, for a table;
//! - `{{#figures}}` is replaced by the list of every figure of the book.
//!
//! A data file without a `/` lives in `results/<id>/`; one with a `/` is a path from the book's
//! source directory. Code paths are from the repository root and served under `code/` (links in
//! book/src). Every named file must exist, so a figure cannot point at a stale or missing file.

use std::path::Path;

/// One numbered figure, for the list of figures.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Figure {
    /// "13.6.1-1": the page's section, then the figure's place on the page.
    pub number: String,
    /// The page's source path (`13.6.1.md`), for links.
    pub page: String,
    /// The first sentence of the caption (Markdown, tags unexpanded).
    pub summary: String,
    /// The section whose results hold the figure.
    pub id: String,
    /// The figure's file in `results/<id>/`.
    pub svg: String,
    /// The whole caption as written (Markdown, tags unexpanded).
    pub caption: String,
    /// The values of section `id` behind the lines, limits and thresholds the caption names
    /// (`lines=`), in the tag's order.
    pub lines: Vec<String>,
}

impl Figure {
    /// The HTML id of the figure on its page.
    pub fn anchor(&self) -> String {
        format!("fig-{}", self.number)
    }
}

/// The tag that closes a figure's caption.
pub const END: &str = "{{#endfigure}}";

/// Where a tag's file arguments point.
struct Sources {
    data: Vec<String>,
    code: Option<String>,
    lines: Vec<String>,
}

/// Parses `data=a,b code=path` (and, for a figure, `lines=v,w`) and checks every file exists
/// under the book's source `src`.
fn sources(id: &str, args: &[&str], src: &Path, figure: bool) -> Result<Sources, String> {
    let mut out = Sources {
        data: Vec::new(),
        code: None,
        lines: Vec::new(),
    };
    super::tags::inside_results(id)?;
    for arg in args {
        if let Some(list) = arg.strip_prefix("data=") {
            for f in list.split(',').filter(|f| !f.is_empty()) {
                within_book(f)?;
                let path = if f.contains('/') {
                    f.to_string()
                } else {
                    format!("results/{id}/{f}")
                };
                if !src.join(&path).is_file() {
                    return Err(format!("no data file {path}"));
                }
                out.data.push(path);
            }
        } else if let Some(code) = arg.strip_prefix("code=") {
            within_book(code)?;
            if !src.join("code").join(code).is_file() {
                return Err(format!("no source file {code} (served as code/{code})"));
            }
            out.code = Some(code.to_string());
        } else if let Some(list) = arg.strip_prefix("lines=") {
            if !figure {
                return Err(
                    "lines=… names what a figure's axis must reach: a table has none".into(),
                );
            }
            for name in list.split(',') {
                if name.is_empty() || !name.chars().all(value_name_char) {
                    return Err(format!("lines={list}: {name:?} is not a value's name"));
                }
                out.lines.push(name.to_string());
            }
        } else {
            return Err(format!(
                "unknown argument {arg:?} (data=…, code=… or, for a figure, lines=…)"
            ));
        }
    }
    if out.data.is_empty() {
        return Err("name the data it was drawn from (data=…)".into());
    }
    if out.code.is_none() {
        return Err("name the code that made it (code=…)".into());
    }
    Ok(out)
}

/// Whether `c` may be part of a value's name (`exact.optimal_return`, `td0.15.final`).
fn value_name_char(c: char) -> bool {
    c.is_ascii_alphanumeric() || "._-:".contains(c)
}

/// Refuses a file argument that leaves the book's sources (`..`, an absolute path): a figure
/// or table links only to files the book serves.
fn within_book(path: &str) -> Result<(), String> {
    let p = Path::new(path);
    if p.is_absolute()
        || p.components()
            .any(|c| matches!(c, std::path::Component::ParentDir))
    {
        return Err(format!("{path:?} leaves the book's sources"));
    }
    Ok(())
}

/// How a data link reads: the file's name for a file of the tag's own section, with the
/// section in front for another's (`13.5/values.json`), so a line citing several sections'
/// files of one name tells them apart, and with `peers/` in front for a peer tool's file
/// (`peers/ppo_sb3_progress.csv`, as its page is `data/peers/…`), not the path the book serves
/// it under, which is too long for a phone's line.
fn data_label(id: &str, path: &str) -> String {
    let own = format!("results/{id}/");
    let peers = format!("{}/", super::data_pages::PEERS_DIR);
    if let Some(name) = path.strip_prefix(&own) {
        name.to_string()
    } else if let Some(name) = path.strip_prefix(&peers) {
        format!("peers/{name}")
    } else {
        path.strip_prefix("results/").unwrap_or(path).to_string()
    }
}

/// The "Data: … · Code: …" line of section `id`'s tag, as inline HTML.
fn source_line(id: &str, s: &Sources) -> String {
    let data: Vec<String> = s
        .data
        .iter()
        .map(|p| {
            let target = super::data_pages::view_link(p).unwrap_or_else(|| p.clone());
            format!("<a href=\"{target}\">{}</a>", data_label(id, p))
        })
        .collect();
    let code = s.code.as_deref().unwrap_or_default();
    format!(
        "Data: {} · Code: <a href=\"{}\"><code>{code}</code></a>",
        data.join(", "),
        super::code_pages::view_link(code)
    )
}

/// The TeX commands captions use, as the characters a screen reader says.
const TEX_WORDS: [(&str, &str); 12] = [
    ("^*", "∗"),
    ("\\Phi", "Φ"),
    ("\\alpha", "α"),
    ("\\gamma", "γ"),
    ("\\lambda", "λ"),
    ("\\epsilon", "ε"),
    ("\\varepsilon", "ε"),
    ("\\theta", "θ"),
    ("\\pi", "π"),
    ("\\max", "max"),
    ("\\mathbb{E}", "E"),
    ("\\approx", "≈"),
];

/// The alt text of figure `number`: its caption's first sentence as plain text (math without
/// its dollar signs and TeX commands, Markdown emphasis and links dropped, the chapter's words
/// kept, citations and claims left out), with `{{#value}}` tags kept for the tag pass to
/// render as plain numbers; escaped for an HTML attribute.
pub fn alt_text(number: &str, caption: &str) -> String {
    let sentence = first_sentence(caption);
    let mut out = String::new();
    let mut rest = sentence.as_str();
    while let Some(start) = rest.find("{{#") {
        out += &plain(&rest[..start]);
        let Some(len) = rest[start..].find("}}") else {
            rest = &rest[start..];
            break;
        };
        let body = &rest[start + 3..start + len];
        let (kind, words) = body.split_once(char::is_whitespace).unwrap_or((body, ""));
        match kind {
            "value" => out += &rest[start..start + len + 2],
            "chapter" => out += &plain(words.trim()),
            _ => {}
        }
        rest = &rest[start + len + 2..];
    }
    out += &plain(rest);
    // A dropped citation leaves a space before the punctuation that followed it.
    let words = out.split_whitespace().collect::<Vec<_>>().join(" ");
    let words = words
        .replace(" .", ".")
        .replace(" ,", ",")
        .replace(" ;", ";");
    format!("Figure {number}: {words}")
}

/// Caption text without its markup, escaped for an HTML attribute.
fn plain(text: &str) -> String {
    let mut t = text.to_string();
    for (tex, word) in TEX_WORDS {
        t = t.replace(tex, word);
    }
    t.chars()
        .filter(|c| !matches!(c, '$' | '*' | '`' | '\\' | '[' | ']' | '{' | '}'))
        .collect::<String>()
        .replace('&', "&amp;")
        .replace('"', "&quot;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}

/// The first sentence of `caption`: up to the first full stop that ends a sentence outside
/// math and tags.
pub fn first_sentence(caption: &str) -> String {
    let chars: Vec<char> = caption.chars().collect();
    let (mut in_math, mut depth) = (false, 0usize);
    let mut i = 0;
    while i < chars.len() {
        match chars[i] {
            '$' => in_math = !in_math,
            '{' if chars.get(i + 1) == Some(&'{') => {
                depth += 1;
                i += 1;
            }
            '}' if chars.get(i + 1) == Some(&'}') => {
                depth = depth.saturating_sub(1);
                i += 1;
            }
            '.' if !in_math && depth == 0 && chars.get(i + 1).is_none_or(|c| c.is_whitespace()) => {
                return chars[..=i].iter().collect::<String>().trim().to_string();
            }
            _ => {}
        }
        i += 1;
    }
    caption.trim().to_string()
}

/// Numbers the figures of one page (`key` is its section, e.g. `13.6.1`; `page` its source
/// path) and expands its `{{#figure}}` and `{{#sources}}` tags; `src` is the book's source
/// directory. Returns the page and its figures in order.
pub fn expand_page(
    text: &str,
    key: &str,
    page: &str,
    src: &Path,
) -> Result<(String, Vec<Figure>), String> {
    let mut out = String::with_capacity(text.len());
    let mut figures = Vec::new();
    let mut rest = text;
    while let Some(start) = rest.find("{{#") {
        let Some(len) = rest[start..].find("}}") else {
            break;
        };
        let body = &rest[start + 3..start + len];
        let mut words = body.split_whitespace();
        let kind = words.next().unwrap_or_default();
        if kind != "figure" && kind != "sources" && kind != "endfigure" {
            out += &rest[..start + len + 2];
            rest = &rest[start + len + 2..];
            continue;
        }
        if kind == "endfigure" {
            return Err(format!("{END} without a figure before it"));
        }
        out += &rest[..start];
        let after = &rest[start + len + 2..];
        let (Some(id), Some(first)) = (words.next(), words.clone().next()) else {
            return Err(format!("{{{{#{}}}}} takes <id> …", body.trim()));
        };
        match kind {
            "sources" => {
                let args: Vec<&str> = words.collect();
                let s = sources(id, &args, src, false)
                    .map_err(|e| format!("{{{{#sources {id}}}}}: {e}"))?;
                out += &format!("<p class=\"rlbook-sources\">{}</p>", source_line(id, &s));
                rest = after;
            }
            "figure" => {
                let svg = first;
                let args: Vec<&str> = words.skip(1).collect();
                let number = format!("{key}-{}", figures.len() + 1);
                let what = format!("figure {number} ({svg})");
                if svg.contains(['/', '\\']) {
                    return Err(format!("{what}: a figure is a file of results/{id}/"));
                }
                let svg_path = format!("results/{id}/{svg}");
                if !svg.ends_with(".svg") || !src.join(&svg_path).is_file() {
                    return Err(format!("{what}: no figure {svg_path}"));
                }
                let s = sources(id, &args, src, true).map_err(|e| format!("{what}: {e}"))?;
                let end = after
                    .find(END)
                    .ok_or_else(|| format!("{what}: no {END} after it"))?;
                let caption = after[..end].trim();
                if caption.is_empty() {
                    return Err(format!("{what}: a figure needs a caption"));
                }
                let fig = Figure {
                    number: number.clone(),
                    page: page.to_string(),
                    summary: first_sentence(caption),
                    id: id.to_string(),
                    svg: svg.to_string(),
                    caption: caption.to_string(),
                    lines: s.lines.clone(),
                };
                // Blank lines around the caption let Markdown (and the tags in it) render
                // inside the HTML block.
                out += &format!(
                    "<figure class=\"rlbook-figure\" id=\"{}\">\n<a class=\"rlbook-full-size\" href=\"{svg_path}\" title=\"open the figure at full size\"><img src=\"{svg_path}\" alt=\"{}\"></a>\n<figcaption>\n\n**Figure {number}.** {caption}\n\n<span class=\"rlbook-sources\">{}</span>\n\n</figcaption>\n</figure>",
                    fig.anchor(),
                    alt_text(&number, caption),
                    source_line(id, &s)
                );
                figures.push(fig);
                rest = &after[end + END.len()..];
            }
            _ => unreachable!("only figure and sources reach here"),
        }
    }
    out += rest;
    Ok((out, figures))
}

/// The Markdown list of every figure, for the `{{#figures}}` tag.
pub fn list(figures: &[Figure]) -> String {
    figures
        .iter()
        .map(|f| {
            format!(
                "- [Figure {}]({}#{}): {}\n",
                f.number,
                f.page,
                f.anchor(),
                f.summary
            )
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn book() -> tempfile::TempDir {
        let dir = tempfile::tempdir().unwrap();
        let res = dir.path().join("results/x");
        std::fs::create_dir_all(&res).unwrap();
        std::fs::write(res.join("a.svg"), "<svg/>").unwrap();
        std::fs::write(res.join("a.csv"), "x\n1\n").unwrap();
        std::fs::create_dir_all(dir.path().join("code/src")).unwrap();
        std::fs::write(dir.path().join("code/src/p.rs"), "fn main() {}").unwrap();
        dir
    }

    #[test]
    fn tags_cannot_point_outside_the_results_or_the_book() {
        let dir = book();
        let src = dir.path();
        for page in [
            "{{#sources ../x data=a.csv code=src/p.rs}}",
            "{{#sources x data=../../../etc/passwd code=src/p.rs}}",
            "{{#sources x data=a.csv code=../Cargo.toml}}",
            "{{#figure x ../x/a.svg data=a.csv code=src/p.rs}}\nc\n{{#endfigure}}",
        ] {
            let e = expand_page(page, "x", "x.md", src).unwrap_err();
            assert!(
                e.contains("leaves")
                    || e.contains("not a section id")
                    || e.contains("a file of results"),
                "{page}: {e}"
            );
        }
        assert!(super::super::tags::inside_results("13.5").is_ok());
        assert!(super::super::tags::inside_results("..").is_err());
    }

    #[test]
    fn data_links_name_the_section_of_another_sections_file() {
        assert_eq!(
            data_label("13.5", "results/13.5/values.json"),
            "values.json"
        );
        assert_eq!(
            data_label("13.10.1", "results/13.5/values.json"),
            "13.5/values.json"
        );
        assert_eq!(
            data_label("13.10.1", "results/timings.json"),
            "timings.json"
        );
        assert_eq!(
            data_label(
                "13.8.2-ppo",
                "code/tools/peers/results/ppo_sb3_progress.csv"
            ),
            "peers/ppo_sb3_progress.csv"
        );
    }

    #[test]
    fn alt_text_is_the_captions_first_sentence_in_plain_words() {
        let alt = alt_text(
            "13.6.2-1",
            "RMS error against $\\alpha$ over {{#value 13.6.2 config.runs}} runs, *see* \
             {{#chapter \"the curve\"}} {{#cite sutton2018}}. Second sentence.",
        );
        assert_eq!(
            alt,
            "Figure 13.6.2-1: RMS error against α over {{#value 13.6.2 config.runs}} runs, see \
             &quot;the curve&quot;."
        );
    }

    #[test]
    fn figures_are_numbered_in_page_order_with_their_sources() {
        let dir = book();
        let page = "A {{#value x v}}.\n\n{{#figure x a.svg data=a.csv code=src/p.rs}}\nLook at \
                    the dip. Then the rest.\n{{#endfigure}}\n\n{{#figure x a.svg data=a.csv \
                    code=src/p.rs}}\nSecond $a.b$ one.\n{{#endfigure}}\n{{#sources x data=a.csv \
                    code=src/p.rs}}";
        let (out, figs) = expand_page(page, "13.9", "13.9.md", dir.path()).unwrap();
        assert_eq!(figs.len(), 2);
        assert_eq!(figs[1].number, "13.9-2");
        assert_eq!(figs[0].summary, "Look at the dip.");
        assert_eq!(figs[1].summary, "Second $a.b$ one.");
        assert!(
            out.starts_with("A {{#value x v}}."),
            "other tags stay: {out}"
        );
        assert!(out.contains("id=\"fig-13.9-1\""));
        assert!(out.contains("**Figure 13.9-2.** Second"));
        // A CSV links to its page in the book, not to the raw file.
        assert!(out.contains("<a href=\"data/x/a.csv.html\">a.csv</a>"));
        assert!(out.contains("<a href=\"source/src/p.rs.html\">"));
        assert!(!out.contains("endfigure"));
        assert!(list(&figs).contains("[Figure 13.9-1](13.9.md#fig-13.9-1): Look at the dip."));
    }

    #[test]
    fn missing_files_captions_and_sources_are_errors() {
        let dir = book();
        let d = dir.path();
        let bad = [
            "{{#figure x b.svg data=a.csv code=src/p.rs}}c{{#endfigure}}",
            "{{#figure x a.svg data=b.csv code=src/p.rs}}c{{#endfigure}}",
            "{{#figure x a.svg data=a.csv code=src/q.rs}}c{{#endfigure}}",
            "{{#figure x a.svg data=a.csv}}c{{#endfigure}}",
            "{{#figure x a.svg data=a.csv code=src/p.rs}}\n{{#endfigure}}",
            "{{#figure x a.svg data=a.csv code=src/p.rs}} no end",
            "{{#sources x code=src/p.rs}}",
            "text {{#endfigure}}",
        ];
        for page in bad {
            assert!(expand_page(page, "1", "1.md", d).is_err(), "{page}");
        }
    }
}
