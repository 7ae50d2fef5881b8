//! Running one timed process under the quiet gate: the kernel's account of the child (`wait4`:
//! CPU seconds over all its threads at microsecond resolution, peak resident memory) and the
//! CPU time every other process used meanwhile ([`super::other_share`]).

use super::is_quiet;
use super::window::measure_window;
use crate::{Error, Result};
use std::process::{Command, Stdio};
use std::time::Instant;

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
    /// [`super::MIN_WINDOW_S`]).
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

/// Runs `cmd` (stdout discarded) to its end and measures it: the child's own usage from
/// `wait4`, and the busy time of the whole machine from `/proc/stat` before the start and
/// after the end of a window of at least [`super::MIN_WINDOW_S`]
/// ([`super::window::measure_window`]). A child that fails is an error.
pub fn run_measured(cmd: &mut Command) -> Result<Measured> {
    let ((wall_s, max_rss_kib), w) = measure_window(|| {
        let (wall_s, ru) = wait_for(cmd)?;
        let secs = |t: libc::timeval| t.tv_sec as f64 + t.tv_usec as f64 * 1e-6;
        let cpu_s = secs(ru.ru_utime) + secs(ru.ru_stime);
        Ok(((wall_s, ru.ru_maxrss), cpu_s))
    })?;
    Ok(Measured {
        cpu_s: w.own_cpu_s,
        wall_s,
        max_rss_kib,
        window_s: w.window_s,
        other_share: w.other_share,
    })
}

/// Starts `cmd` and reaps it: its wall seconds from the start to the reaping and the kernel's
/// account of its usage. A child that cannot start or fails is an error.
fn wait_for(cmd: &mut Command) -> Result<(f64, libc::rusage)> {
    let what = format!("{cmd:?}");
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
    Ok((wall_s, ru))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// For real: a short timed process run while a child process spins beside it is refused,
    /// and the share measured is at least half a core (the spinner alone takes up to a whole
    /// one; on a machine loaded otherwise as well, the others take more). Without the spinner
    /// this test would pass only on a busy machine, so it says nothing about quiet rounds;
    /// that the arithmetic passes a quiet window is the unit tests' job.
    #[test]
    fn a_process_timed_beside_a_busy_loop_is_refused() {
        let spinner = super::super::window::spinner::spin();
        let m = run_measured(Command::new("sh").args(["-c", "exit 0"])).unwrap();
        drop(spinner);
        assert!(m.window_s >= super::super::MIN_WINDOW_S, "{m:?}");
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
