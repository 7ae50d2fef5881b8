//! What counts as broken on a page: what the page itself reports after load (`checks.js`) and
//! what the browser recorded while loading it (console errors, exceptions, requests that are
//! not file://, failed loads).

use serde::Deserialize;
use serde_json::Value;

/// Runs in the page after load and fonts; returns [`PageReport`] as a JSON string.
pub const CHECKS_JS: &str = include_str!("checks.js");

/// What [`CHECKS_JS`] found on one page.
#[derive(Debug, Deserialize)]
#[serde(rename_all = "camelCase")]
pub struct PageReport {
    /// The first KaTeX error messages (at most five).
    pub katex_errors: Vec<String>,
    /// Visible text outside code and formulas that looks like TeX.
    pub raw_tex: Vec<String>,
    /// Visible text holding a `{{#` tag the preprocessor left unexpanded.
    pub raw_tags: Vec<String>,
    /// `src` of every image that did not load.
    pub broken_images: Vec<Option<String>>,
    /// How far the page is wider than the viewport, in CSS pixels.
    pub overflow: f64,
    /// Numbered figures on the page.
    pub figures: u64,
    /// `src` of every figure image whose alt text is only its number (or missing).
    pub figures_without_alt: Vec<Option<String>>,
    /// `src` of every figure image whose alt text does not begin with its caption's words.
    pub alt_not_from_caption: Vec<Option<String>>,
    /// Every `file:` link of the page's text, resolved (see [`link_problems`]).
    pub links: Vec<String>,
    /// `src` of every figure image that is not a link to itself at full size.
    pub figures_without_full_size: Vec<Option<String>>,
    /// Rendered formulas on the page.
    pub formulas: u64,
    /// Tables and display equations (the start of their text) that run past the text column,
    /// or are wider than their box without scrolling inside it.
    pub wide_without_scroll: Vec<String>,
    /// Tables and display equations that scroll inside their box with no edge shadow to say so.
    pub scroll_without_cue: Vec<String>,
    /// `src` of every figure image wider than its figure.
    pub figures_too_wide: Vec<Option<String>>,
    /// Whether 13.10.1's method table scrolls sideways at a phone's width instead of showing a
    /// card per method.
    pub methods_scroll: bool,
    /// Figure and table source links that open a raw `.csv` or `.rs` file instead of its page.
    pub raw_links: Vec<String>,
    /// Page entries the sidebar shows (the open page's headings not counted).
    pub sidebar_links: u64,
    /// Entries the sidebar shows of a group of pages that should be folded: one that neither
    /// holds the page shown nor is the page shown.
    pub sidebar_unfolded: Vec<Option<String>>,
}

impl PageReport {
    /// The problems this report shows, each prefixed with `tag` (the viewport width).
    pub fn problems(&self, tag: &str) -> Vec<String> {
        let mut out = Vec::new();
        out.extend(
            self.katex_errors
                .iter()
                .map(|e| format!("{tag} KaTeX error: {e}")),
        );
        out.extend(
            self.raw_tex
                .iter()
                .take(3)
                .map(|t| format!("{tag} raw TeX in the text: {t:?}")),
        );
        out.extend(
            self.raw_tags
                .iter()
                .take(3)
                .map(|t| format!("{tag} unexpanded tag: {t:?}")),
        );
        out.extend(
            self.broken_images
                .iter()
                .map(|s| format!("{tag} broken image: {}", s.as_deref().unwrap_or("None"))),
        );
        out.extend(self.figures_without_alt.iter().map(|s| {
            format!(
                "{tag} figure without an alt text from its caption: {}",
                s.as_deref().unwrap_or("None")
            )
        }));
        out.extend(self.alt_not_from_caption.iter().map(|s| {
            format!(
                "{tag} figure whose alt text does not begin with its caption's words: {}",
                s.as_deref().unwrap_or("None")
            )
        }));
        out.extend(self.figures_without_full_size.iter().map(|s| {
            format!(
                "{tag} figure that does not open at full size: {}",
                s.as_deref().unwrap_or("None")
            )
        }));
        out.extend(
            self.wide_without_scroll.iter().take(3).map(|t| {
                format!("{tag} wider than the column and not scrolling in its box: {t:?}")
            }),
        );
        out.extend(
            self.scroll_without_cue
                .iter()
                .take(3)
                .map(|t| format!("{tag} scrolls with no shadow to say so: {t:?}")),
        );
        out.extend(self.figures_too_wide.iter().map(|s| {
            format!(
                "{tag} figure wider than its box: {}",
                s.as_deref().unwrap_or("None")
            )
        }));
        if self.methods_scroll {
            out.push(format!(
                "{tag} the method table scrolls sideways instead of showing a card per method"
            ));
        }
        out.extend(
            self.raw_links
                .iter()
                .take(3)
                .map(|h| format!("{tag} a link to a raw file instead of its page: {h}")),
        );
        if let Some(first) = self.sidebar_unfolded.first() {
            out.push(format!(
                "{tag} the sidebar shows {} of its {} entries from groups that should be folded, \
                 first {}",
                self.sidebar_unfolded.len(),
                self.sidebar_links,
                first.as_deref().unwrap_or("None")
            ));
        }
        if self.overflow > 1.0 {
            out.push(format!(
                "{tag} the page body overflows horizontally by {} px",
                self.overflow
            ));
        }
        out
    }
}

fn str_at<'a>(v: &'a Value, pointer: &str) -> &'a str {
    v.pointer(pointer).and_then(Value::as_str).unwrap_or("")
}

fn prefix(s: &str, chars: usize) -> String {
    s.chars().take(chars).collect()
}

fn shown(v: &Value) -> String {
    match v {
        Value::String(s) => s.clone(),
        other => other.to_string(),
    }
}

/// Console errors, uncaught exceptions, browser errors, requests that are not file:// (the book
/// must work offline) and failed loads among the DevTools `events` of `session`.
pub fn event_problems(events: &[Value], session: &str) -> Vec<String> {
    let mut out = Vec::new();
    for e in events {
        if e.get("sessionId").and_then(Value::as_str) != Some(session) {
            continue;
        }
        let null = Value::Null;
        let p = e.get("params").unwrap_or(&null);
        match e.get("method").and_then(Value::as_str).unwrap_or("") {
            "Runtime.consoleAPICalled" if matches!(str_at(p, "/type"), "error" | "assert") => {
                let args = p.get("args").and_then(Value::as_array).map(Vec::as_slice);
                let text = args
                    .unwrap_or_default()
                    .iter()
                    .map(|a| {
                        a.get("value")
                            .or(a.get("description"))
                            .map(shown)
                            .unwrap_or_default()
                    })
                    .collect::<Vec<_>>()
                    .join(" ");
                out.push(format!("console error: {}", prefix(&text, 200)));
            }
            "Runtime.exceptionThrown" => {
                let d = p.get("exceptionDetails").unwrap_or(&null);
                let what = d
                    .pointer("/exception/description")
                    .or(d.get("text"))
                    .map(shown)
                    .unwrap_or_default();
                out.push(prefix(&format!("uncaught exception: {what}"), 240));
            }
            "Log.entryAdded" if str_at(p, "/entry/level") == "error" => {
                out.push(format!(
                    "browser error: {} {}",
                    prefix(str_at(p, "/entry/text"), 200),
                    str_at(p, "/entry/url")
                ));
            }
            "Network.requestWillBeSent" => {
                let url = str_at(p, "/request/url");
                if !["file://", "data:", "about:"]
                    .iter()
                    .any(|s| url.starts_with(s))
                {
                    out.push(format!("request that is not file://: {url}"));
                }
            }
            "Network.loadingFailed" if p.get("canceled").and_then(Value::as_bool) != Some(true) => {
                out.push(format!(
                    "failed to load: {} ({})",
                    str_at(p, "/errorText"),
                    str_at(p, "/type")
                ));
            }
            _ => {}
        }
    }
    out
}

/// `%XX` escapes of a URL's path decoded (to bytes, then UTF-8, lossily).
fn percent_decoded(s: &str) -> String {
    let b = s.as_bytes();
    let mut out = Vec::with_capacity(b.len());
    let mut i = 0;
    while i < b.len() {
        let hex = b
            .get(i + 1..i + 3)
            .and_then(|h| std::str::from_utf8(h).ok())
            .and_then(|h| u8::from_str_radix(h, 16).ok());
        match (b[i], hex) {
            (b'%', Some(v)) => {
                out.push(v);
                i += 3;
            }
            (c, _) => {
                out.push(c);
                i += 1;
            }
        }
    }
    String::from_utf8_lossy(&out).into_owned()
}

/// Where `links` (resolved `file:` URLs) lead nowhere: a file or folder that does not exist,
/// or an anchor (`#name`) no element of the target page has. `pages` keeps the pages read,
/// by path, across the book's pages.
pub fn link_problems(
    links: &[String],
    pages: &mut std::collections::HashMap<String, String>,
) -> Vec<String> {
    let mut out = Vec::new();
    for link in links {
        let rest = link.strip_prefix("file://").unwrap_or(link);
        let (path, anchor) = match rest.split_once('#') {
            Some((p, a)) => (p, Some(percent_decoded(a))),
            None => (rest, None),
        };
        let path = percent_decoded(path.split('?').next().unwrap_or(path));
        if !std::path::Path::new(&path).exists() {
            out.push(format!("a link to a missing file: {link}"));
            continue;
        }
        let Some(anchor) = anchor.filter(|a| !a.is_empty()) else {
            continue;
        };
        if !path.ends_with(".html") {
            continue;
        }
        let page = pages
            .entry(path.clone())
            .or_insert_with(|| std::fs::read_to_string(&path).unwrap_or_default());
        let escaped = anchor.replace('&', "&amp;").replace('"', "&quot;");
        if !page.contains(&format!("id=\"{escaped}\"")) {
            out.push(format!("a link to a missing anchor: {link}"));
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_link_to_a_missing_file_or_anchor_is_a_problem() {
        let dir = tempfile::tempdir().unwrap();
        let page = dir.path().join("a b.html");
        std::fs::write(&page, "<h2 id=\"fig-13.6.1-1\">x</h2>").unwrap();
        let url = format!("file://{}", dir.path().display()).replace(' ', "%20");
        let links = [
            format!("{url}/a%20b.html#fig-13.6.1-1"),
            format!("{url}/a%20b.html"),
            format!("{url}/"),
            format!("{url}/a%20b.html#nowhere"),
            format!("{url}/gone.html"),
        ];
        let found = link_problems(&links, &mut Default::default());
        assert_eq!(found.len(), 2, "{found:?}");
        assert!(
            found[0].starts_with("a link to a missing anchor") && found[0].ends_with("#nowhere")
        );
        assert!(
            found[1].starts_with("a link to a missing file") && found[1].ends_with("gone.html")
        );
    }
}
