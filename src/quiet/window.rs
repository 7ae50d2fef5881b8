//! One window of the quiet gate, shared by a timed child process ([`super::run`]) and work
//! timed on this thread ([`super::inproc`]): the machine's busy ticks read before the work and
//! after a window padded to [`MIN_WINDOW_S`], less the timed work's own CPU seconds, as a
//! share of one core ([`super::other_share`]).

use super::{MIN_WINDOW_S, is_quiet, other_share, stat};
use crate::Result;
use std::time::{Duration, Instant};

/// How busy the rest of the machine was while the timed work ran.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Window {
    /// The timed work's own CPU seconds (the child's, or this thread's).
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

/// Clock ticks per second of `/proc/stat`'s counters.
pub fn ticks_per_s() -> f64 {
    // SAFETY: sysconf has no preconditions; it returns -1 for an unknown name.
    let t = unsafe { libc::sysconf(libc::_SC_CLK_TCK) };
    if t > 0 { t as f64 } else { 100.0 }
}

/// Runs `work`, which returns its result and its own CPU seconds, inside one window: the busy
/// ticks are read before it starts and after the window, padded by sleeping to
/// [`MIN_WINDOW_S`] (the padding runs nothing of ours, so whatever is busy then is others'),
/// so that `/proc/stat`'s ticks resolve a small share. An error of `work` is returned as is.
pub fn measure_window<T>(work: impl FnOnce() -> Result<(T, f64)>) -> Result<(T, Window)> {
    let busy_before = stat::read_busy_ticks()?;
    let t0 = Instant::now();
    let (out, own_cpu_s) = work()?;
    let ran = t0.elapsed().as_secs_f64();
    if ran < MIN_WINDOW_S {
        std::thread::sleep(Duration::from_secs_f64(MIN_WINDOW_S - ran));
    }
    let window_s = t0.elapsed().as_secs_f64();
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

/// A busy loop in another process, for the tests that the gate refuses work beside one.
#[cfg(test)]
pub(crate) mod spinner {
    /// Kills and reaps the spinning child however the test ends.
    pub(crate) struct Spinner(std::process::Child);

    impl Drop for Spinner {
        fn drop(&mut self) {
            let _ = self.0.kill();
            let _ = self.0.wait();
        }
    }

    /// Starts a shell spinning in a loop and gives it a moment to be scheduled before a
    /// window opens.
    pub(crate) fn spin() -> Spinner {
        let s = Spinner(
            std::process::Command::new("sh")
                .args(["-c", "while :; do :; done"])
                .spawn()
                .unwrap(),
        );
        std::thread::sleep(std::time::Duration::from_millis(100));
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A short piece of work is measured over a padded window, and the CPU seconds it reports
    /// as its own are left out of the share: a work that claims more CPU time than the whole
    /// machine was busy reads as nobody else (never negative). An error of the work is the
    /// window's error.
    #[test]
    fn the_window_is_padded_and_the_works_own_time_is_left_out() {
        let (x, w) = measure_window(|| Ok((3, 1e6))).unwrap();
        assert_eq!(x, 3);
        assert!(w.window_s >= MIN_WINDOW_S, "{w:?}");
        assert_eq!((w.own_cpu_s, w.other_share), (1e6, 0.0));
        assert!(w.quiet());
        let failed = measure_window::<()>(|| Err(crate::Error::format("work", "failed")));
        assert!(failed.is_err());
    }
}
