#!/usr/bin/env python3
"""Opens every page of a built book in headless Chromium and fails on what a reader would see
broken: KaTeX errors, visible raw TeX or unexpanded tags, broken images, any request that is
not file:// (the book must work offline), horizontal overflow of the page body (at a desktop and
a phone width), and console errors or uncaught exceptions. Keeps a full-page screenshot of every
page for review.

    python3 tools/browser_check.py BOOK_HTML_DIR SCREENSHOT_DIR [--chromium PATH]

Chromium is driven over the DevTools protocol on a pipe (--remote-debugging-pipe), so nothing
beyond the Python standard library and the chromium package is needed. Exit status 1 lists
every problem; 0 prints one line per page.
"""

import argparse
import base64
import fcntl
import json
import os
import pathlib
import shutil
import subprocess
import sys
import tempfile
import time

DESKTOP = (1280, 900)
PHONE = (390, 844)
PAGE_TIMEOUT_S = 30.0
TILE_HEIGHT = 1800
# print.html holds every chapter: its first screens are enough to review.
MAX_SHOT_HEIGHT = 18000

# What the page itself reports: runs in the page after load and fonts.
CHECKS_JS = r"""
(() => {
  const out = {};
  out.katexErrors = Array.from(document.querySelectorAll('.katex-error'))
    .map(e => e.getAttribute('title') || e.textContent).slice(0, 5);
  const skip = el => el.closest('code, pre, script, style, .katex, .katex-display, noscript, #searchresults-outer, #mdbook-help-container');
  const walker = document.createTreeWalker(document.querySelector('main') || document.body, NodeFilter.SHOW_TEXT);
  const tex = /\$[^$\s][^$]*\$|\\\(|\\\[|\\(frac|mathbb|mathcal|sum|alpha|gamma|varepsilon|theta|lambda|max|arg|left|right|text)\b/;
  out.rawTex = [];
  out.rawTags = [];
  for (let n = walker.nextNode(); n; n = walker.nextNode()) {
    if (!n.parentElement || skip(n.parentElement)) continue;
    const t = n.textContent;
    if (tex.test(t)) out.rawTex.push(t.trim().slice(0, 120));
    if (t.includes('{{#')) out.rawTags.push(t.trim().slice(0, 120));
  }
  out.brokenImages = Array.from(document.images)
    .filter(i => !i.complete || i.naturalWidth === 0).map(i => i.getAttribute('src'));
  const doc = document.documentElement;
  out.overflow = Math.max(doc.scrollWidth, document.body.scrollWidth) - doc.clientWidth;
  out.figures = document.querySelectorAll('figure.rlbook-figure').length;
  out.formulas = document.querySelectorAll('.katex').length;
  return JSON.stringify(out);
})()
"""


class Browser:
    """One headless Chromium and its DevTools pipe."""

    def __init__(self, chromium):
        self.profile = tempfile.mkdtemp(prefix="rlbook-browser-")
        to_browser_r, to_browser_w = os.pipe()
        from_browser_r, from_browser_w = os.pipe()
        # Chromium reads commands on fd 3 and writes replies on fd 4; move our ends out of the
        # way first so that the dup2 calls in the child cannot overwrite one another.
        child_in = fcntl.fcntl(to_browser_r, fcntl.F_DUPFD, 10)
        child_out = fcntl.fcntl(from_browser_w, fcntl.F_DUPFD, 10)
        os.close(to_browser_r)
        os.close(from_browser_w)

        def wire():
            os.dup2(child_in, 3)
            os.dup2(child_out, 4)

        args = [
            chromium,
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--disable-quic",
            "--no-first-run",
            "--no-default-browser-check",
            "--disable-background-networking",
            "--disable-component-update",
            "--disable-sync",
            "--disable-extensions",
            "--allow-file-access-from-files",
            "--hide-scrollbars",
            "--remote-debugging-pipe",
            f"--user-data-dir={self.profile}",
            "about:blank",
        ]
        self.proc = subprocess.Popen(
            args,
            stdin=subprocess.DEVNULL,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
            close_fds=False,
            preexec_fn=wire,
        )
        os.close(child_in)
        os.close(child_out)
        self.w = to_browser_w
        self.r = from_browser_r
        self.buf = b""
        self.next_id = 0
        self.events = []

    def _read_message(self, deadline):
        while b"\0" not in self.buf:
            if time.monotonic() > deadline:
                raise TimeoutError("no answer from chromium")
            chunk = os.read(self.r, 1 << 16)
            if not chunk:
                raise RuntimeError("chromium closed the DevTools pipe")
            self.buf += chunk
        msg, self.buf = self.buf.split(b"\0", 1)
        return json.loads(msg)

    def send(self, method, params=None, session=None, timeout=PAGE_TIMEOUT_S):
        self.next_id += 1
        msg = {"id": self.next_id, "method": method, "params": params or {}}
        if session:
            msg["sessionId"] = session
        os.write(self.w, json.dumps(msg).encode() + b"\0")
        deadline = time.monotonic() + timeout
        while True:
            m = self._read_message(deadline)
            if m.get("id") == self.next_id:
                if "error" in m:
                    raise RuntimeError(f"{method}: {m['error']}")
                return m.get("result", {})
            self.events.append(m)

    def wait_event(self, method, session, timeout=PAGE_TIMEOUT_S):
        deadline = time.monotonic() + timeout
        for i, e in enumerate(self.events):
            if e.get("method") == method and e.get("sessionId") == session:
                del self.events[i]
                return e
        while True:
            m = self._read_message(deadline)
            if m.get("method") == method and m.get("sessionId") == session:
                return m
            self.events.append(m)

    def close(self):
        try:
            self.send("Browser.close", timeout=5)
        except Exception:
            pass
        try:
            self.proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            self.proc.kill()
        shutil.rmtree(self.profile, ignore_errors=True)


def page_problems(events, session):
    """Console errors, exceptions and non-file requests among the recorded events."""
    out = []
    for e in events:
        if e.get("sessionId") != session:
            continue
        m, p = e.get("method"), e.get("params", {})
        if m == "Runtime.consoleAPICalled" and p.get("type") in ("error", "assert"):
            text = " ".join(str(a.get("value", a.get("description", ""))) for a in p.get("args", []))
            out.append(f"console error: {text[:200]}")
        elif m == "Runtime.exceptionThrown":
            d = p.get("exceptionDetails", {})
            out.append(f"uncaught exception: {d.get('exception', {}).get('description', d.get('text'))}"[:240])
        elif m == "Log.entryAdded" and p.get("entry", {}).get("level") == "error":
            out.append(f"browser error: {p['entry'].get('text', '')[:200]} {p['entry'].get('url', '')}")
        elif m == "Network.requestWillBeSent":
            url = p.get("request", {}).get("url", "")
            if not url.startswith(("file://", "data:", "about:")):
                out.append(f"request that is not file://: {url}")
        elif m == "Network.loadingFailed" and not p.get("canceled"):
            out.append(f"failed to load: {p.get('errorText')} ({p.get('type')})")
    return out


def check(book, shots, chromium):
    # 404.html is for a web server's missing paths: its links are absolute from the site root,
    # so it cannot load from a file. Files under code/ are the crate's sources, not pages.
    pages = sorted(
        p
        for p in book.rglob("*.html")
        if p.relative_to(book).parts[0] not in ("code", "404.html")
    )
    if not pages:
        return [f"no pages in {book}"], []
    shots.mkdir(parents=True, exist_ok=True)
    browser = Browser(chromium)
    problems, lines = [], []
    try:
        target = browser.send("Target.createTarget", {"url": "about:blank"})["targetId"]
        session = browser.send("Target.attachToTarget", {"targetId": target, "flatten": True})["sessionId"]
        for domain in ("Page", "Runtime", "Log", "Network"):
            browser.send(f"{domain}.enable", session=session)
        for page in pages:
            rel = page.relative_to(book).as_posix()
            found = []
            for width, height in (PHONE, DESKTOP):
                browser.events.clear()
                browser.send(
                    "Emulation.setDeviceMetricsOverride",
                    {"width": width, "height": height, "deviceScaleFactor": 1, "mobile": width < 600},
                    session=session,
                )
                browser.send("Page.navigate", {"url": page.resolve().as_uri()}, session=session)
                browser.wait_event("Page.loadEventFired", session)
                browser.send(
                    "Runtime.evaluate",
                    {"expression": "document.fonts.ready.then(() => true)", "awaitPromise": True},
                    session=session,
                )
                res = browser.send("Runtime.evaluate", {"expression": CHECKS_JS, "returnByValue": True}, session=session)
                info = json.loads(res["result"]["value"])
                found += [f"[{width}px] {p}" for p in page_problems(browser.events, session)]
                found += [f"[{width}px] KaTeX error: {e}" for e in info["katexErrors"]]
                found += [f"[{width}px] raw TeX in the text: {t!r}" for t in info["rawTex"][:3]]
                found += [f"[{width}px] unexpanded tag: {t!r}" for t in info["rawTags"][:3]]
                found += [f"[{width}px] broken image: {s}" for s in info["brokenImages"]]
                if info["overflow"] > 1:
                    found.append(f"[{width}px] the page body overflows horizontally by {info['overflow']} px")
            # The last pass was at the desktop width: keep screenshots of the whole page, in
            # tiles of one tall screen each (easier to review than one very long image).
            metrics = browser.send("Page.getLayoutMetrics", session=session)
            height = (metrics.get("cssContentSize") or metrics["contentSize"])["height"]
            stem = rel.replace("/", "_").removesuffix(".html")
            for k, y in enumerate(range(0, int(min(height, MAX_SHOT_HEIGHT)), TILE_HEIGHT)):
                shot = browser.send(
                    "Page.captureScreenshot",
                    {
                        "format": "png",
                        "captureBeyondViewport": True,
                        "clip": {"x": 0, "y": y, "width": DESKTOP[0], "height": min(TILE_HEIGHT, height - y), "scale": 1},
                    },
                    session=session,
                )
                (shots / f"{stem}-{k + 1:02d}.png").write_bytes(base64.b64decode(shot["data"]))
            problems += [f"{rel}: {p}" for p in dict.fromkeys(found)]
            lines.append(f"{rel}: {info['formulas']} formulas, {info['figures']} figures, {'ok' if not found else 'PROBLEMS'}")
    finally:
        browser.close()
    return problems, lines


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("book", type=pathlib.Path)
    ap.add_argument("screenshots", type=pathlib.Path)
    ap.add_argument("--chromium", default=shutil.which("chromium") or "/usr/bin/chromium")
    a = ap.parse_args()
    problems, lines = check(a.book, a.screenshots, a.chromium)
    for line in lines:
        print(line)
    if problems:
        print(f"\n{len(problems)} problems:", file=sys.stderr)
        for p in problems:
            print(f"  {p}", file=sys.stderr)
        return 1
    print(f"browser check: {len(lines)} pages clean; screenshots in {a.screenshots}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
