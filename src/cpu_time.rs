//! CPU time charged to accounts, so that work sharing one thread pool can still say what each
//! part of it cost.
//!
//! `rlbook regenerate` runs every reproduction's jobs on one pool at once, so a reproduction's
//! wall time no longer tells its cost. Each reproduction gets an [`Account`]; whatever a thread
//! does inside [`charge`] is added to that account, and work started from inside it (the seeds
//! of [`crate::seeds::run_parallel`]) is charged to the same account on whichever thread runs
//! it ([`current`] carries the account across). Charges nest exclusively: a thread that picks up
//! another account's job while waiting inside a charge pauses the outer account until the inner
//! job returns, so no CPU second is counted twice.
//!
//! The clock is the calling thread's CPU clock (`CLOCK_THREAD_CPUTIME_ID`); on systems without
//! one every account stays at zero.

use std::cell::RefCell;
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Duration;

/// A running total of CPU time, shared by every thread that works for it.
#[derive(Debug, Clone, Default)]
pub struct Account(Arc<AtomicU64>);

impl Account {
    /// A new account at zero.
    pub fn new() -> Self {
        Self::default()
    }

    /// The CPU time charged so far.
    pub fn total(&self) -> Duration {
        Duration::from_nanos(self.0.load(Ordering::Relaxed))
    }

    fn add(&self, nanos: u64) {
        self.0.fetch_add(nanos, Ordering::Relaxed);
    }
}

/// One open charge on this thread: its account (none: time that belongs to nobody) and the
/// thread's CPU clock when it last resumed.
struct Open {
    account: Option<Account>,
    since: u64,
}

thread_local! {
    static OPEN: RefCell<Vec<Open>> = const { RefCell::new(Vec::new()) };
}

/// The account this thread is working for, if any: pass it to [`charge`] on the thread that
/// runs work started from here.
pub fn current() -> Option<Account> {
    OPEN.with(|o| o.borrow().last().and_then(|c| c.account.clone()))
}

/// Runs `f`, charging the CPU time this thread spends in it to `account` (nothing for `None`),
/// and pausing whatever charge was open on this thread meanwhile.
pub fn charge<T>(account: Option<&Account>, f: impl FnOnce() -> T) -> T {
    let now = thread_clock_nanos();
    OPEN.with(|o| {
        let mut o = o.borrow_mut();
        if let Some(outer) = o.last_mut() {
            settle(outer, now);
        }
        o.push(Open {
            account: account.cloned(),
            since: now,
        });
    });
    // The charge closes even when `f` unwinds, so an outer account is not paused for good.
    struct Close;
    impl Drop for Close {
        fn drop(&mut self) {
            let now = thread_clock_nanos();
            OPEN.with(|o| {
                let mut o = o.borrow_mut();
                if let Some(mut inner) = o.pop() {
                    settle(&mut inner, now);
                }
                if let Some(outer) = o.last_mut() {
                    outer.since = now;
                }
            });
        }
    }
    let _close = Close;
    f()
}

fn settle(open: &mut Open, now: u64) {
    if let Some(a) = &open.account {
        a.add(now.saturating_sub(open.since));
    }
    open.since = now;
}

#[cfg(any(target_os = "linux", target_os = "android"))]
fn thread_clock_nanos() -> u64 {
    let t = rustix::time::clock_gettime(rustix::time::ClockId::ThreadCPUTime);
    t.tv_sec as u64 * 1_000_000_000 + t.tv_nsec as u64
}

#[cfg(not(any(target_os = "linux", target_os = "android")))]
fn thread_clock_nanos() -> u64 {
    0
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spin(d: Duration) {
        let start = thread_clock_nanos();
        let mut x = 0u64;
        while thread_clock_nanos() - start < d.as_nanos() as u64 {
            x = std::hint::black_box(x.wrapping_add(1));
        }
    }

    #[test]
    fn nested_charges_are_exclusive() {
        let (outer, inner) = (Account::new(), Account::new());
        charge(Some(&outer), || {
            spin(Duration::from_millis(20));
            assert!(current().is_some());
            charge(Some(&inner), || spin(Duration::from_millis(40)));
            spin(Duration::from_millis(20));
        });
        assert!(current().is_none());
        let (o, i) = (outer.total(), inner.total());
        assert!(i >= Duration::from_millis(40), "{i:?}");
        assert!(
            o >= Duration::from_millis(40) && o < Duration::from_millis(60),
            "{o:?}"
        );
    }

    #[test]
    fn work_on_other_threads_is_charged_through_current() {
        let a = Account::new();
        charge(Some(&a), || {
            let acc = current();
            std::thread::scope(|s| {
                s.spawn(|| charge(acc.as_ref(), || spin(Duration::from_millis(30))));
            });
        });
        assert!(a.total() >= Duration::from_millis(30), "{:?}", a.total());
    }
}
