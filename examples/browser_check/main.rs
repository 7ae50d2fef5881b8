//! Opens every page of a built book in headless Chromium and fails on what a reader would see
//! broken: KaTeX errors, visible raw TeX or unexpanded tags, broken images, any request that is
//! not file:// (the book must work offline), horizontal overflow of the page body (at 390 and
//! 400 px, a phone's widths, and at 1280 px), tables and display equations that run past the
//! text column or scroll with no cue that they do, figures wider than their box, without a
//! full-size link or with an alt text that does not begin with the caption's words, 13.10.1's
//! method table scrolling on a phone instead of showing cards, data and code links to raw
//! files, links of the text to a missing file or anchor, a sidebar that lists the generated
//! pages unfolded, and console errors or uncaught exceptions. Keeps a full-page screenshot of
//! every page for review.
//!
//! ```text
//! cargo run --example browser_check -- BOOK_HTML_DIR SCREENSHOT_DIR [--chromium PATH] [--timeout SECONDS]
//! ```
//!
//! Each DevTools step (a command or the page's load) may take `--timeout` seconds, 120 by
//! default; a page Chromium does not answer for is tried once more in a fresh Chromium, and a
//! second silence ends the check naming the page. Exit status 1 lists every problem; 0 prints
//! one line per page; 2 is a check that could not run. Linux only (the DevTools pipe is set up
//! with rustix), which is where `.ci/run` runs it.

#[cfg(any(target_os = "linux", target_os = "android"))]
mod checks;
#[cfg(any(target_os = "linux", target_os = "android"))]
mod devtools;
#[cfg(any(target_os = "linux", target_os = "android"))]
mod run;

#[cfg(any(target_os = "linux", target_os = "android"))]
fn main() -> std::process::ExitCode {
    run::main()
}

#[cfg(not(any(target_os = "linux", target_os = "android")))]
fn main() {
    eprintln!("the browser check runs on Linux only");
    std::process::exit(2);
}
