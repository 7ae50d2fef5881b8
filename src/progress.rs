//! Progress bars for long runs: drawn on stderr when stdout is a terminal, silent otherwise
//! (so CI logs and redirected output stay clean).

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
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
