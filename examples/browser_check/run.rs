//! The check itself: every page at two phone widths and a desktop width, and every link of
//! its text followed to its file and anchor, then screenshots at the desktop width. A page Chromium does not answer for is tried once more in a fresh Chromium
//! before the check gives up, naming the page.

use crate::checks::{CHECKS_JS, PageReport, event_problems, link_problems};
use crate::devtools::{Browser, NoAnswer, TIMEOUT};
use anyhow::{Context, Result};
use base64::Engine;
use serde_json::{Value, json};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Duration;

/// Tries per page: a Chromium that stops answering (a stalled renderer on a loaded machine) is
/// replaced once; a second silence is the check's failure.
const TRIES: usize = 2;

const DESKTOP: (u32, u32) = (1280, 900);
/// The widths a page is checked at, the desktop last (the screenshots are taken at it): 400 px
/// is the phone the book is read on, 390 px a slightly narrower one, which finds a table or
/// equation that only just fits.
const WIDTHS: [(u32, u32); 3] = [(390, 844), (400, 844), DESKTOP];
const TILE_HEIGHT: f64 = 1800.0;
// print.html holds every chapter: its first screens are enough to review.
const MAX_SHOT_HEIGHT: f64 = 18000.0;

struct Args {
    book: PathBuf,
    screenshots: PathBuf,
    chromium: PathBuf,
    timeout: Duration,
}

fn parse_args() -> Result<Args> {
    let mut positional = Vec::new();
    let mut chromium = None;
    let mut timeout = TIMEOUT;
    let mut args = std::env::args_os().skip(1);
    while let Some(a) = args.next() {
        if a == "--chromium" {
            chromium = Some(PathBuf::from(
                args.next().context("--chromium needs a path")?,
            ));
        } else if a == "--timeout" {
            let secs = args.next().context("--timeout needs a number of seconds")?;
            let secs: f64 = secs
                .to_str()
                .and_then(|s| s.parse().ok())
                .filter(|s: &f64| s.is_finite() && *s > 0.0)
                .with_context(|| format!("--timeout {secs:?}: not a positive number of seconds"))?;
            timeout = Duration::from_secs_f64(secs);
        } else {
            positional.push(PathBuf::from(a));
        }
    }
    let [book, screenshots] = <[PathBuf; 2]>::try_from(positional).map_err(|_| {
        anyhow::anyhow!(
            "usage: browser_check BOOK_HTML_DIR SCREENSHOT_DIR [--chromium PATH] [--timeout SECONDS]"
        )
    })?;
    let chromium = chromium.unwrap_or_else(|| {
        std::env::var_os("PATH")
            .into_iter()
            .flat_map(|p| std::env::split_paths(&p).collect::<Vec<_>>())
            .map(|dir| dir.join("chromium"))
            .find(|p| p.is_file())
            .unwrap_or_else(|| PathBuf::from("/usr/bin/chromium"))
    });
    Ok(Args {
        book,
        screenshots,
        chromium,
        timeout,
    })
}

/// Every page under `book`, sorted. 404.html is for a web server's missing paths: its links are
/// absolute from the site root, so it cannot load from a file. Files under code/ are the
/// crate's sources, not pages.
fn pages(book: &Path) -> Result<Vec<PathBuf>> {
    fn walk(dir: &Path, rel: &Path, out: &mut Vec<PathBuf>) -> Result<()> {
        for entry in std::fs::read_dir(dir).with_context(|| format!("reading {}", dir.display()))? {
            let entry = entry?;
            let rel = rel.join(entry.file_name());
            if entry.file_type()?.is_dir() {
                walk(&entry.path(), &rel, out)?;
            } else if rel.extension().is_some_and(|e| e == "html") {
                out.push(rel);
            }
        }
        Ok(())
    }
    let mut out = Vec::new();
    walk(book, Path::new(""), &mut out)?;
    out.retain(|rel| {
        let first = rel.components().next().map(|c| c.as_os_str().to_owned());
        !matches!(
            first.as_deref().and_then(|f| f.to_str()),
            Some("code" | "404.html")
        )
    });
    out.sort();
    Ok(out)
}

fn file_url(path: &Path) -> Result<String> {
    let abs = std::fs::canonicalize(path)?;
    let mut url = String::from("file://");
    for &b in abs
        .to_str()
        .context("a page path that is not UTF-8")?
        .as_bytes()
    {
        // What Python's Path.as_uri keeps as is; everything else is percent-encoded.
        if b.is_ascii_alphanumeric() || b"/-._~".contains(&b) {
            url.push(b as char);
        } else {
            url.push_str(&format!("%{b:02X}"));
        }
    }
    Ok(url)
}

/// One page of a headless Chromium, attached over DevTools with the domains the check reads.
struct Tab {
    browser: Browser,
    session: String,
}

impl Tab {
    /// Starts `chromium` and opens a blank page in it; every step may take `timeout`.
    fn open(chromium: &Path, timeout: Duration) -> Result<Tab> {
        let mut browser = Browser::launch(chromium, timeout)?;
        let target = browser.send("Target.createTarget", json!({"url": "about:blank"}), None)?;
        let target = target.get("targetId").cloned().context("no target id")?;
        let attached = browser.send(
            "Target.attachToTarget",
            json!({"targetId": target, "flatten": true}),
            None,
        )?;
        let session = attached
            .get("sessionId")
            .and_then(Value::as_str)
            .context("no session id")?
            .to_owned();
        for domain in ["Page", "Runtime", "Log", "Network"] {
            browser.send(&format!("{domain}.enable"), json!({}), Some(&session))?;
        }
        Ok(Tab { browser, session })
    }
}

fn check_page(tab: &mut Tab, page: &Path) -> Result<(Vec<String>, PageReport)> {
    let url = file_url(page)?;
    let mut found = Vec::new();
    let mut last = None;
    let (browser, session) = (&mut tab.browser, tab.session.as_str());
    for (width, height) in WIDTHS {
        browser.events.clear();
        let s = Some(session);
        browser.send(
            "Emulation.setDeviceMetricsOverride",
            json!({"width": width, "height": height, "deviceScaleFactor": 1, "mobile": width < 600}),
            s,
        )?;
        browser.send("Page.navigate", json!({"url": url}), s)?;
        browser.wait_event("Page.loadEventFired", session)?;
        browser.send(
            "Runtime.evaluate",
            json!({"expression": "document.fonts.ready.then(() => true)", "awaitPromise": true}),
            s,
        )?;
        let res = browser.send(
            "Runtime.evaluate",
            json!({"expression": CHECKS_JS, "returnByValue": true}),
            s,
        )?;
        let value = res.pointer("/result/value").and_then(Value::as_str);
        let report: PageReport =
            serde_json::from_str(value.context("the page checks returned nothing")?)?;
        let tag = format!("[{width}px]");
        found.extend(
            event_problems(&browser.events, session)
                .into_iter()
                .map(|p| format!("{tag} {p}")),
        );
        found.extend(report.problems(&tag));
        last = Some(report);
    }
    Ok((found, last.expect("every width was checked")))
}

/// Full-page screenshots of the page last loaded (at the desktop width), in tiles of one tall
/// screen each: easier to review than one very long image.
fn screenshots(tab: &mut Tab, shots: &Path, stem: &str) -> Result<()> {
    let (browser, session) = (&mut tab.browser, tab.session.as_str());
    let metrics = browser.send("Page.getLayoutMetrics", json!({}), Some(session))?;
    let size = metrics.get("cssContentSize").or(metrics.get("contentSize"));
    let height = size
        .and_then(|s| s.get("height"))
        .and_then(Value::as_f64)
        .context("no page height")?;
    let lock = rlbook::fsx::DirLock::acquire(shots)?;
    let limit = height.min(MAX_SHOT_HEIGHT).trunc();
    let mut y = 0.0;
    let mut k = 1;
    while y < limit {
        let clip = json!({"x": 0, "y": y, "width": DESKTOP.0, "height": TILE_HEIGHT.min(height - y), "scale": 1});
        let shot = browser.send(
            "Page.captureScreenshot",
            json!({"format": "png", "captureBeyondViewport": true, "clip": clip}),
            Some(session),
        )?;
        let data = shot
            .get("data")
            .and_then(Value::as_str)
            .context("a screenshot without data")?;
        let png = base64::engine::general_purpose::STANDARD.decode(data)?;
        lock.write_file(&format!("{stem}-{k:02}.png"), &png)?;
        y += TILE_HEIGHT;
        k += 1;
    }
    Ok(())
}

/// One page checked at every width and shot at the desktop width: its problems and the last
/// report.
fn check_and_shoot(
    tab: &mut Tab,
    book: &Path,
    rel: &Path,
    shots: &Path,
) -> Result<(Vec<String>, PageReport)> {
    let (found, report) = check_page(tab, &book.join(rel))?;
    let stem = rel.to_string_lossy().replace('/', "_");
    screenshots(tab, shots, stem.strip_suffix(".html").unwrap_or(&stem))?;
    Ok((found, report))
}

/// [`check_and_shoot`] in `tab`, opening a Chromium first when there is none.
fn open_and_check(
    tab: &mut Option<Tab>,
    chromium: &Path,
    timeout: Duration,
    book: &Path,
    rel: &Path,
    shots: &Path,
) -> Result<(Vec<String>, PageReport)> {
    if tab.is_none() {
        *tab = Some(Tab::open(chromium, timeout)?);
    }
    let t = tab.as_mut().expect("opened just above");
    check_and_shoot(t, book, rel, shots)
}

fn check(
    book: &Path,
    shots: &Path,
    chromium: &Path,
    timeout: Duration,
) -> Result<(Vec<String>, Vec<String>)> {
    let pages = pages(book)?;
    if pages.is_empty() {
        return Ok((vec![format!("no pages in {}", book.display())], Vec::new()));
    }
    std::fs::create_dir_all(shots)?;
    let mut tab: Option<Tab> = None;
    let (mut problems, mut lines) = (Vec::new(), Vec::new());
    // The pages read to find the anchors links point at.
    let mut targets = std::collections::HashMap::new();
    for rel in &pages {
        let rel_str = rel.to_str().context("a page path that is not UTF-8")?;
        let mut tries = 0;
        let (mut found, report) = loop {
            tries += 1;
            match open_and_check(&mut tab, chromium, timeout, book, rel, shots) {
                Ok(done) => break done,
                Err(e) if e.downcast_ref::<NoAnswer>().is_some() && tries < TRIES => {
                    eprintln!("browser check: {rel_str}: {e}; trying it again in a new Chromium");
                    // Dropped before the next launch: the stalled browser is closed or killed.
                    tab = None;
                }
                Err(e) if e.downcast_ref::<NoAnswer>().is_some() => {
                    return Err(e.context(format!(
                        "{rel_str}: chromium did not answer, {tries} times in a row (each step may \
                         take {} s: --timeout sets it)",
                        timeout.as_secs_f64()
                    )));
                }
                Err(e) => return Err(e.context(rel_str.to_string())),
            }
        };
        found.extend(link_problems(&report.links, &mut targets));
        let mut seen = std::collections::HashSet::new();
        found.retain(|p| seen.insert(p.clone()));
        let verdict = if found.is_empty() { "ok" } else { "PROBLEMS" };
        lines.push(format!(
            "{rel_str}: {} formulas, {} figures, {} sidebar entries, {verdict}",
            report.formulas, report.figures, report.sidebar_links
        ));
        problems.extend(found.into_iter().map(|p| format!("{rel_str}: {p}")));
    }
    Ok((problems, lines))
}

/// Runs the check on the command line's book and screenshot directories.
pub fn main() -> ExitCode {
    let outcome = parse_args().and_then(|a| {
        let (problems, lines) = check(&a.book, &a.screenshots, &a.chromium, a.timeout)?;
        Ok((a, problems, lines))
    });
    match outcome {
        Err(e) => {
            eprintln!("browser check: {e:#}");
            ExitCode::from(2)
        }
        Ok((a, problems, lines)) => {
            for line in &lines {
                println!("{line}");
            }
            if problems.is_empty() {
                println!(
                    "browser check: {} pages clean; screenshots in {}",
                    lines.len(),
                    a.screenshots.display()
                );
                return ExitCode::SUCCESS;
            }
            eprintln!("\n{} problems:", problems.len());
            for p in &problems {
                eprintln!("  {p}");
            }
            ExitCode::FAILURE
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::os::unix::fs::PermissionsExt;

    #[test]
    fn a_chromium_that_never_answers_is_tried_twice_and_the_error_names_the_page() {
        let dir = tempfile::tempdir().unwrap();
        let book = dir.path().join("book");
        std::fs::create_dir(&book).unwrap();
        std::fs::write(book.join("silent.html"), "<html></html>\n").unwrap();
        // Starts, holds the DevTools pipe open and never reads or writes it.
        let silent = dir.path().join("chromium");
        std::fs::write(&silent, "#!/bin/sh\nexec sleep 60\n").unwrap();
        std::fs::set_permissions(&silent, std::fs::Permissions::from_mode(0o755)).unwrap();
        let started = std::time::Instant::now();
        let timeout = Duration::from_millis(300);
        let e = check(&book, &dir.path().join("shots"), &silent, timeout).unwrap_err();
        let message = format!("{e:#}");
        assert!(message.starts_with("silent.html: "), "{message}");
        assert!(message.contains("2 times in a row"), "{message}");
        assert!(message.contains("--timeout"), "{message}");
        assert!(
            message.contains("no answer from chromium to Target.createTarget within 0.3 s"),
            "{message}"
        );
        // Each silent browser is killed rather than waited for.
        assert!(
            started.elapsed() < Duration::from_secs(10),
            "{:?}",
            started.elapsed()
        );
    }
}
