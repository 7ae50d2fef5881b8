//! Heap bytes charged to the account of the thread that allocates or frees them.
//!
//! Reproductions sharing one process share its resident memory, so the process's peak says
//! nothing about any one of them. [`Counting`], installed as the global allocator (the
//! `rlbook` binary does), adds every allocation's size to the heap of the account whose charge
//! is open on the allocating thread ([`super::charge`]) and takes every free off the account
//! open on the freeing thread, keeping each account's live bytes and their highest value.
//! Work a reproduction starts on other threads is charged to it there ([`super::current`]),
//! so its peak includes all of its seeds running at once.
//!
//! Exactness: every byte requested from the allocator is counted once, when it is requested
//! and when it is returned. A block freed under another account than the one that allocated
//! it (a value handed between reproductions, which the scheduler does not do) is taken off the
//! freeing account; live bytes are signed for that reason. Allocator overhead (headers,
//! rounding to size classes) and memory outside the heap (stacks, the binary) are not counted.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::sync::atomic::{AtomicI64, AtomicU64, Ordering};

/// One account's heap: bytes live now and the most that were live at once.
#[derive(Debug, Default)]
pub(super) struct Heap {
    /// Bytes allocated minus bytes freed under this account (negative if it freed more
    /// than it allocated: blocks it received from elsewhere).
    live: AtomicI64,
    /// The highest value `live` has had (bytes; 0 if it never rose above 0).
    peak: AtomicU64,
}

impl Heap {
    /// Bytes live under this account now.
    pub(super) fn live(&self) -> i64 {
        self.live.load(Ordering::Relaxed)
    }

    /// The most bytes live under this account at once.
    pub(super) fn peak(&self) -> u64 {
        self.peak.load(Ordering::Relaxed)
    }

    #[inline]
    fn add(&self, bytes: i64) {
        let now = self.live.fetch_add(bytes, Ordering::Relaxed) + bytes;
        // One read on the common path; the read-modify-write only when a new peak is reached.
        if now > 0 && now as u64 > self.peak.load(Ordering::Relaxed) {
            self.peak.fetch_max(now as u64, Ordering::Relaxed);
        }
    }
}

thread_local! {
    /// The heap of the charge open on this thread (null: none). [`super::charge`] points it at
    /// its account's heap, which that open charge keeps alive, and restores the outer one when
    /// it closes. A raw pointer in a const-initialised cell: the allocator may neither
    /// allocate nor run a lazy initialiser to find it.
    static CURRENT: Cell<*const Heap> = const { Cell::new(std::ptr::null()) };
}

/// Points this thread's allocations at `heap` (null: none); returns the previous one.
pub(super) fn set_current(heap: *const Heap) -> *const Heap {
    CURRENT.with(|c| c.replace(heap))
}

#[inline]
fn charge_bytes(bytes: i64) {
    // During thread teardown the slot may be gone: those bytes belong to nobody.
    let _ = CURRENT.try_with(|c| {
        let h = c.get();
        if !h.is_null() {
            // SAFETY: a non-null pointer is the heap of an account that the charge open on
            // this thread holds (see `CURRENT`).
            unsafe { &*h }.add(bytes);
        }
    });
}

/// The system allocator, counting each block's bytes to the current account's heap (see the
/// module). Install it with `#[global_allocator] static A: Counting = Counting;`; without it
/// every account's heap stays at zero.
#[derive(Debug, Clone, Copy, Default)]
pub struct Counting;

// SAFETY: every call is passed to `System` unchanged; the counting touches no allocation.
unsafe impl GlobalAlloc for Counting {
    #[inline]
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        // SAFETY: the caller's guarantees are `System`'s.
        let p = unsafe { System.alloc(layout) };
        if !p.is_null() {
            charge_bytes(layout.size() as i64);
        }
        p
    }

    #[inline]
    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        // SAFETY: as for `alloc`.
        let p = unsafe { System.alloc_zeroed(layout) };
        if !p.is_null() {
            charge_bytes(layout.size() as i64);
        }
        p
    }

    #[inline]
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: as for `alloc`.
        unsafe { System.dealloc(ptr, layout) };
        charge_bytes(-(layout.size() as i64));
    }

    #[inline]
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        // SAFETY: as for `alloc`.
        let p = unsafe { System.realloc(ptr, layout, new_size) };
        if !p.is_null() {
            charge_bytes(new_size as i64 - layout.size() as i64);
        }
        p
    }
}
