//! Progress bars for long runs: drawn on stderr when stdout is a terminal, silent otherwise
//! (so CI logs and redirected output stay clean).

use indicatif::{MultiProgress, ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::io::IsTerminal;

/// A progress bar over `len` units of work labelled `label`; hidden unless stdout is a terminal.
pub fn bar(len: u64, label: &str) -> ProgressBar {
    let pb = ProgressBar::new(len);
    if std::io::stdout().is_terminal() {
        pb.set_draw_target(ProgressDrawTarget::stderr());
    } else {
        pb.set_draw_target(ProgressDrawTarget::hidden());
    }
    pb.set_style(
        ProgressStyle::with_template(
            "{prefix:>12} [{bar:30}] {pos}/{len} {msg} ({elapsed}, eta {eta})",
        )
        .expect("progress template is valid")
        .progress_chars("=> "),
    );
    pb.set_prefix(label.to_string());
    pb
}

/// A group of bars drawn together (one per parallel run); hidden unless stdout is a terminal.
pub fn multi() -> MultiProgress {
    if std::io::stdout().is_terminal() {
        MultiProgress::with_draw_target(ProgressDrawTarget::stderr())
    } else {
        MultiProgress::with_draw_target(ProgressDrawTarget::hidden())
    }
}

/// A bar over `len` env steps of one training run inside `group`, showing the steps done and
/// the message (the caller puts the latest ep_rew_mean there).
pub fn run_bar(group: &MultiProgress, len: u64, label: &str) -> ProgressBar {
    let pb = group.add(ProgressBar::new(len));
    pb.set_style(
        ProgressStyle::with_template("{prefix:>10} [{bar:25}] {pos}/{len} steps {msg} ({elapsed})")
            .expect("progress template is valid")
            .progress_chars("=> "),
    );
    pb.set_prefix(label.to_string());
    pb
}
