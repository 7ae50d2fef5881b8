//! The quiet gate for work timed on this thread rather than in a child process (the bandwidth
//! probe of a sitting): the machine's busy time over the window, less this thread's own CPU
//! time, as a share of one core ([`super::other_share`]). Other threads of this process count
//! as others: whatever else runs beside the timed work slows it alike.

use super::run::ticks_per_s;
use super::{MIN_WINDOW_S, is_quiet, other_share, stat};
use crate::Result;
use std::time::{Duration, Instant};

/// How busy the rest of the machine was while this thread did the timed work.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Window {
    /// This thread's CPU seconds over the window.
    pub own_cpu_s: f64,
    /// The seconds the others were measured over (the work, padded to [`MIN_WINDOW_S`]).
    pub window_s: f64,
    /// Every other thread's and process's CPU time over the window, as a share of one core.
    pub other_share: f64,
}

impl Window {
    /// Whether the work ran on a quiet machine ([`super::MAX_OTHER_SHARE`]).
    pub fn quiet(&self) -> bool {
        is_quiet(self.other_share)
    }
}

/// Runs `work` on this thread and measures the window around it; the window is padded to
/// [`MIN_WINDOW_S`] by sleeping, so that `/proc/stat`'s ticks resolve a small share.
pub fn measure<T>(work: impl FnOnce() -> T) -> Result<(T, Window)> {
    let busy_before = stat::read_busy_ticks()?;
    let cpu_before = thread_cpu_s();
    let t0 = Instant::now();
    let out = work();
    let ran = t0.elapsed().as_secs_f64();
    if ran < MIN_WINDOW_S {
        std::thread::sleep(Duration::from_secs_f64(MIN_WINDOW_S - ran));
    }
    let window_s = t0.elapsed().as_secs_f64();
    let own_cpu_s = thread_cpu_s() - cpu_before;
    let busy_after = stat::read_busy_ticks()?;
    let other_share = other_share(busy_before, busy_after, ticks_per_s(), own_cpu_s, window_s);
    Ok((
        out,
        Window {
            own_cpu_s,
            window_s,
            other_share,
        },
    ))
}

/// This thread's CPU seconds since it started.
fn thread_cpu_s() -> f64 {
    let t = rustix::time::clock_gettime(rustix::time::ClockId::ThreadCPUTime);
    t.tv_sec as f64 + t.tv_nsec as f64 * 1e-9
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Kills and reaps the spinning child however the test ends.
    struct Spinner(std::process::Child);

    impl Drop for Spinner {
        fn drop(&mut self) {
            let _ = self.0.kill();
            let _ = self.0.wait();
        }
    }

    /// Work done beside a busy loop in another process is refused: the spinner's CPU time is
    /// another's, and the thread's own time is not counted against it. No timing is asserted,
    /// only whose time the share counts.
    #[test]
    fn work_beside_a_busy_loop_is_refused() {
        let spinner = Spinner(
            std::process::Command::new("sh")
                .args(["-c", "while :; do :; done"])
                .spawn()
                .unwrap(),
        );
        std::thread::sleep(Duration::from_millis(100));
        let (x, w) = measure(|| 7).unwrap();
        drop(spinner);
        assert_eq!(x, 7);
        assert!(w.window_s >= MIN_WINDOW_S, "{w:?}");
        assert!(w.other_share >= 0.5 && !w.quiet(), "{w:?}");
    }
}
