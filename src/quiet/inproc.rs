//! The quiet gate for work timed on this thread rather than in a child process (a sitting's
//! bandwidth probe and FMA peak): the machine's busy time over the window, less this thread's
//! own CPU time, as a share of one core ([`super::other_share`]). Other threads of this
//! process count as others: whatever else runs beside the timed work slows it alike.

use super::window::measure_window;
use crate::Result;

pub use super::window::Window;

/// Runs `work` on this thread and measures the window around it; the window is padded to
/// [`super::MIN_WINDOW_S`] by sleeping, so that `/proc/stat`'s ticks resolve a small share.
pub fn measure<T>(work: impl FnOnce() -> T) -> Result<(T, Window)> {
    let cpu_before = thread_cpu_s();
    measure_window(|| {
        let out = work();
        Ok((out, thread_cpu_s() - cpu_before))
    })
}

/// This thread's CPU seconds since it started.
fn thread_cpu_s() -> f64 {
    let t = rustix::time::clock_gettime(rustix::time::ClockId::ThreadCPUTime);
    t.tv_sec as f64 + t.tv_nsec as f64 * 1e-9
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Work done beside a busy loop in another process is refused: the spinner's CPU time is
    /// another's, and the thread's own time is not counted against it. No timing is asserted,
    /// only whose time the share counts.
    #[test]
    fn work_beside_a_busy_loop_is_refused() {
        let spinner = super::super::window::spinner::spin();
        let (x, w) = measure(|| 7).unwrap();
        drop(spinner);
        assert_eq!(x, 7);
        assert!(w.window_s >= super::super::MIN_WINDOW_S, "{w:?}");
        assert!(w.other_share >= 0.5 && !w.quiet(), "{w:?}");
    }
}
