//! Running one timed process under the quiet gate: the kernel's account of the child (`wait4`:
//! CPU seconds over all its threads at microsecond resolution, peak resident memory) and the
//! CPU time every other process used meanwhile ([`super::other_share`]).

use super::{MIN_WINDOW_S, is_quiet, other_share, stat};
use crate::{Error, Result};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// One finished timed process and how busy the rest of the machine was meanwhile.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Measured {
    /// The child's CPU seconds (user plus system, all threads).
    pub cpu_s: f64,
    /// The child's wall seconds, from its start to its reaping.
    pub wall_s: f64,
    /// Peak resident memory of the child, KiB.
    pub max_rss_kib: i64,
    /// The seconds the other processes were measured over (the child's run, padded to
    /// [`MIN_WINDOW_S`]).
    pub window_s: f64,
    /// Every other process's CPU time over the window, as a share of one core.
    pub other_share: f64,
}

impl Measured {
    /// Whether the process ran on a quiet machine ([`super::MAX_OTHER_SHARE`]).
    pub fn quiet(&self) -> bool {
        is_quiet(self.other_share)
    }
}

impl From<Measured> for super::record::Side {
    fn from(m: Measured) -> Self {
        Self {
            cpu_s: m.cpu_s,
            wall_s: m.wall_s,
            max_rss_kib: m.max_rss_kib,
            window_s: m.window_s,
            other_share: m.other_share,
        }
    }
}

/// Clock ticks per second of `/proc/stat`'s counters.
pub fn ticks_per_s() -> f64 {
    // SAFETY: sysconf has no preconditions; it returns -1 for an unknown name.
    let t = unsafe { libc::sysconf(libc::_SC_CLK_TCK) };
    if t > 0 { t as f64 } else { 100.0 }
}

/// Runs `cmd` (stdout discarded) to its end and measures it: the child's own usage from
/// `wait4`, and the busy time of the whole machine from `/proc/stat` before the start and
/// after the end of a window of at least [`MIN_WINDOW_S`]. A child that fails is an error.
pub fn run_measured(cmd: &mut Command) -> Result<Measured> {
    let what = format!("{cmd:?}");
    let busy_before = stat::read_busy_ticks()?;
    let t0 = Instant::now();
    let child = cmd
        .stdout(Stdio::null())
        .spawn()
        .map_err(|e| Error::format(&what, format!("cannot start: {e}")))?;
    let pid = i32::try_from(child.id()).map_err(|e| Error::format(&what, e))?;
    let mut status = 0;
    // SAFETY: an all-zero rusage is a valid value of the plain C struct.
    let mut ru: libc::rusage = unsafe { std::mem::zeroed() };
    // SAFETY: `pid` is our own unreaped child; `status` and `ru` are valid for writes. The
    // `Child` is never waited on afterwards (dropping it does not wait).
    let r = unsafe { libc::wait4(pid, &mut status, 0, &mut ru) };
    let wall_s = t0.elapsed().as_secs_f64();
    if r != pid {
        return Err(Error::format(
            &what,
            format!("wait4: {}", std::io::Error::last_os_error()),
        ));
    }
    if !(libc::WIFEXITED(status) && libc::WEXITSTATUS(status) == 0) {
        return Err(Error::format(
            &what,
            format!("failed (wait status {status})"),
        ));
    }
    // The rest of a short window runs nothing of ours, so whatever is busy then is others'.
    if wall_s < MIN_WINDOW_S {
        std::thread::sleep(Duration::from_secs_f64(MIN_WINDOW_S - wall_s));
    }
    let window_s = t0.elapsed().as_secs_f64();
    let busy_after = stat::read_busy_ticks()?;
    let secs = |t: libc::timeval| t.tv_sec as f64 + t.tv_usec as f64 * 1e-6;
    let cpu_s = secs(ru.ru_utime) + secs(ru.ru_stime);
    Ok(Measured {
        cpu_s,
        wall_s,
        max_rss_kib: ru.ru_maxrss,
        window_s,
        other_share: other_share(busy_before, busy_after, ticks_per_s(), cpu_s, window_s),
    })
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

    /// For real: a short timed process run while a child process spins beside it is refused,
    /// and the share measured is at least half a core (the spinner alone takes up to a whole
    /// one; on a machine loaded otherwise as well, the others take more). Without the spinner
    /// this test would pass only on a busy machine, so it says nothing about quiet rounds;
    /// that the arithmetic passes a quiet window is the unit tests' job.
    #[test]
    fn a_process_timed_beside_a_busy_loop_is_refused() {
        let spinner = Spinner(
            Command::new("sh")
                .args(["-c", "while :; do :; done"])
                .spawn()
                .unwrap(),
        );
        // Give the spinner a moment to be scheduled before the window opens.
        std::thread::sleep(Duration::from_millis(100));
        let m = run_measured(Command::new("sh").args(["-c", "exit 0"])).unwrap();
        drop(spinner);
        assert!(m.window_s >= MIN_WINDOW_S, "{m:?}");
        assert!(m.other_share >= 0.5, "{m:?}");
        assert!(!m.quiet(), "{m:?}");
    }

    /// A child that fails is an error, not a round.
    #[test]
    fn a_failing_child_is_an_error() {
        assert!(run_measured(Command::new("sh").args(["-c", "exit 3"])).is_err());
        assert!(run_measured(&mut Command::new("/nonexistent/program")).is_err());
    }
}
