//! The check itself: every page at a phone and a desktop width, then screenshots at the
//! desktop width.

use crate::checks::{CHECKS_JS, PageReport, event_problems};
use crate::devtools::{Browser, TIMEOUT};
use anyhow::{Context, Result};
use base64::Engine;
use serde_json::{Value, json};
use std::path::{Path, PathBuf};
use std::process::ExitCode;

const DESKTOP: (u32, u32) = (1280, 900);
const PHONE: (u32, u32) = (390, 844);
const TILE_HEIGHT: f64 = 1800.0;
// print.html holds every chapter: its first screens are enough to review.
const MAX_SHOT_HEIGHT: f64 = 18000.0;

struct Args {
    book: PathBuf,
    screenshots: PathBuf,
    chromium: PathBuf,
}

fn parse_args() -> Result<Args> {
    let mut positional = Vec::new();
    let mut chromium = None;
    let mut args = std::env::args_os().skip(1);
    while let Some(a) = args.next() {
        if a == "--chromium" {
            chromium = Some(PathBuf::from(
                args.next().context("--chromium needs a path")?,
            ));
        } else {
            positional.push(PathBuf::from(a));
        }
    }
    let [book, screenshots] = <[PathBuf; 2]>::try_from(positional).map_err(|_| {
        anyhow::anyhow!("usage: browser_check BOOK_HTML_DIR SCREENSHOT_DIR [--chromium PATH]")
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

fn check_page(
    browser: &mut Browser,
    session: &str,
    page: &Path,
) -> Result<(Vec<String>, PageReport)> {
    let url = file_url(page)?;
    let mut found = Vec::new();
    let mut last = None;
    for (width, height) in [PHONE, DESKTOP] {
        browser.events.clear();
        let s = Some(session);
        browser.send(
            "Emulation.setDeviceMetricsOverride",
            json!({"width": width, "height": height, "deviceScaleFactor": 1, "mobile": width < 600}),
            s,
            TIMEOUT,
        )?;
        browser.send("Page.navigate", json!({"url": url}), s, TIMEOUT)?;
        browser.wait_event("Page.loadEventFired", session)?;
        browser.send(
            "Runtime.evaluate",
            json!({"expression": "document.fonts.ready.then(() => true)", "awaitPromise": true}),
            s,
            TIMEOUT,
        )?;
        let res = browser.send(
            "Runtime.evaluate",
            json!({"expression": CHECKS_JS, "returnByValue": true}),
            s,
            TIMEOUT,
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
    Ok((found, last.expect("two widths were checked")))
}

/// Full-page screenshots of the page last loaded (at the desktop width), in tiles of one tall
/// screen each: easier to review than one very long image.
fn screenshots(browser: &mut Browser, session: &str, shots: &Path, stem: &str) -> Result<()> {
    let metrics = browser.send("Page.getLayoutMetrics", json!({}), Some(session), TIMEOUT)?;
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
            TIMEOUT,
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

fn check(book: &Path, shots: &Path, chromium: &Path) -> Result<(Vec<String>, Vec<String>)> {
    let pages = pages(book)?;
    if pages.is_empty() {
        return Ok((vec![format!("no pages in {}", book.display())], Vec::new()));
    }
    std::fs::create_dir_all(shots)?;
    let mut browser = Browser::launch(chromium)?;
    let target = browser.send(
        "Target.createTarget",
        json!({"url": "about:blank"}),
        None,
        TIMEOUT,
    )?;
    let target = target.get("targetId").cloned().context("no target id")?;
    let attached = browser.send(
        "Target.attachToTarget",
        json!({"targetId": target, "flatten": true}),
        None,
        TIMEOUT,
    )?;
    let session = attached
        .get("sessionId")
        .and_then(Value::as_str)
        .context("no session id")?
        .to_owned();
    for domain in ["Page", "Runtime", "Log", "Network"] {
        browser.send(
            &format!("{domain}.enable"),
            json!({}),
            Some(&session),
            TIMEOUT,
        )?;
    }
    let (mut problems, mut lines) = (Vec::new(), Vec::new());
    for rel in &pages {
        let rel_str = rel.to_str().context("a page path that is not UTF-8")?;
        let (mut found, report) = check_page(&mut browser, &session, &book.join(rel))?;
        let stem = rel_str.replace('/', "_");
        screenshots(
            &mut browser,
            &session,
            shots,
            stem.strip_suffix(".html").unwrap_or(&stem),
        )?;
        let mut seen = std::collections::HashSet::new();
        found.retain(|p| seen.insert(p.clone()));
        let verdict = if found.is_empty() { "ok" } else { "PROBLEMS" };
        lines.push(format!(
            "{rel_str}: {} formulas, {} figures, {verdict}",
            report.formulas, report.figures
        ));
        problems.extend(found.into_iter().map(|p| format!("{rel_str}: {p}")));
    }
    Ok((problems, lines))
}

/// Runs the check on the command line's book and screenshot directories.
pub fn main() -> ExitCode {
    let outcome = parse_args().and_then(|a| {
        let (problems, lines) = check(&a.book, &a.screenshots, &a.chromium)?;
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
