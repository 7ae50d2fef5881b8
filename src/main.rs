//! The `rlbook` command: list, run, regenerate and check the reproductions.

mod cli;

/// Every heap block counted to the reproduction that allocates it, for its peak memory in a
/// shared-pool run (`rlbook::cost`).
#[global_allocator]
static HEAP: rlbook::cost::Counting = rlbook::cost::Counting;

fn main() -> std::process::ExitCode {
    match cli::main(&rlbook::reproductions::BOOK) {
        Ok(code) => code,
        Err(e) => {
            // Not eprintln!, which panics when stderr itself cannot be written.
            use std::io::Write;
            let _ = writeln!(std::io::stderr(), "error: {e:#}");
            std::process::ExitCode::FAILURE
        }
    }
}
