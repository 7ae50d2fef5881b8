//! The quiet gate of the side-by-side timings (`examples/side_by_side.rs`): a timed process's
//! CPU seconds count only when the rest of the machine was idle while it ran. During each timed
//! process the machine's busy time is read from `/proc/stat` before and after; what the child
//! used itself (the kernel's account of the reaped child, `wait4`) is subtracted, and the rest,
//! the CPU time of every other process, is divided by the window's length: a share of one
//! core. A process whose share exceeds [`MAX_OTHER_SHARE`] is refused, and so is its round.
//!
//! Why a share of one core and not the load average: the load average counts waiting tasks
//! over the last minute, not the CPU they took during this process, and it moves too slowly to
//! say anything about a 5-ms process.
//!
//! Work timed on a thread of this process (a sitting's bandwidth probe and FMA peak) is judged
//! the same way, its own thread's CPU time taking the child's place ([`inproc`]); both go
//! through one window ([`window`]).

#[cfg(any(target_os = "linux", target_os = "android"))]
pub mod inproc;
pub mod record;
#[cfg(any(target_os = "linux", target_os = "android"))]
pub mod run;
pub mod stat;
#[cfg(any(target_os = "linux", target_os = "android"))]
pub mod window;

/// The largest CPU time every other process together may use during a timed process, as a
/// share of one core (0.05: five percent). Above it the process's CPU seconds are not
/// recorded as quiet: other work on the same cores slows the timed process through shared
/// caches, memory bandwidth and frequency, and by far more on one side (Python's larger
/// working set) than the other, so a loaded round moves the ratio, not just both times.
pub const MAX_OTHER_SHARE: f64 = 0.05;

/// The shortest window the other processes are measured over, in seconds. `/proc/stat`
/// counts in clock ticks (1/100 s); a 5-ms process alone would be judged on a fraction of a
/// tick, so a short process is measured over a window padded to this length (the padding
/// runs nothing of ours). At 2 s one tick is half a percent of a core, a tenth of the
/// threshold.
pub const MIN_WINDOW_S: f64 = 2.0;

/// The fewest quiet rounds of a workload on one processor model that the performance page
/// quotes a ratio from; with fewer, the figure is not measured.
pub const MIN_QUIET_ROUNDS: usize = 3;

/// The CPU time of every other process during a window, as a share of one core: the
/// machine's busy ticks over the window (`busy_after − busy_before`, at `ticks_per_s`) less
/// the timed child's own CPU seconds, over the window's seconds. Never below zero (the ticks
/// are sampled, so a child's own time can exceed the ticks charged to it).
pub fn other_share(
    busy_before: u64,
    busy_after: u64,
    ticks_per_s: f64,
    child_cpu_s: f64,
    window_s: f64,
) -> f64 {
    let busy_s = busy_after.saturating_sub(busy_before) as f64 / ticks_per_s;
    ((busy_s - child_cpu_s) / window_s).max(0.0)
}

/// Whether a process measured at `share` of one core used by others counts as quiet.
pub fn is_quiet(share: f64) -> bool {
    share.is_finite() && share <= MAX_OTHER_SHARE
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Two snapshots 2 s apart with 30 ticks of busy time, of which the child's own 0.25 s:
    /// 0.05 s of others over 2 s is 2.5% of a core, quiet; 0.15 s of others is 7.5%, refused.
    #[test]
    fn the_share_is_the_busy_time_less_the_childs_over_the_window() {
        let s = other_share(1_000, 1_030, 100.0, 0.25, 2.0);
        assert!((s - 0.025).abs() < 1e-12, "{s}");
        assert!(is_quiet(s));
        let s = other_share(1_000, 1_040, 100.0, 0.25, 2.0);
        assert!((s - 0.075).abs() < 1e-12, "{s}");
        assert!(!is_quiet(s));
        // Exactly at the threshold counts as quiet ("at most").
        assert!(is_quiet(MAX_OTHER_SHARE));
        assert!(!is_quiet(f64::NAN));
    }

    /// A child charged more than the ticks the machine counted (sampling) reads as nobody
    /// else, not as a negative share; a counter that went backwards reads as zero busy time.
    #[test]
    fn the_share_is_never_negative() {
        assert_eq!(other_share(500, 501, 100.0, 0.3, 2.0), 0.0);
        assert_eq!(other_share(500, 400, 100.0, 0.0, 2.0), 0.0);
    }
}
