//! Opens every page of a built book in headless Chromium and fails on what a reader would see
//! broken: KaTeX errors, visible raw TeX or unexpanded tags, broken images, any request that is
//! not file:// (the book must work offline), horizontal overflow of the page body (at a desktop
//! and a phone width), and console errors or uncaught exceptions. Keeps a full-page screenshot
//! of every page for review.
//!
//! ```text
//! cargo run --example browser_check -- BOOK_HTML_DIR SCREENSHOT_DIR [--chromium PATH]
//! ```
//!
//! Exit status 1 lists every problem; 0 prints one line per page. Linux only (the DevTools pipe
//! is set up with rustix), which is where `.ci/run` runs it.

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
