//! Memory does not grow with the number of seeds beyond per-seed summaries: the peak heap of a
//! run and its derivation, measured by a counting allocator, grows by at most a small budget
//! per added seed, well below what holding every episode of every seed costs.
//!
//! The tests of this file take one lock, so nothing else allocates while one measures.

use rlbook::reproductions::{Ctx, REGISTRY, Scale, find};
use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};

static ONE_AT_A_TIME: Mutex<()> = Mutex::new(());

/// The system allocator, counting the bytes in use and their high-water mark.
struct Counting;

static IN_USE: AtomicUsize = AtomicUsize::new(0);
static PEAK: AtomicUsize = AtomicUsize::new(0);

fn grew(by: usize) {
    let now = IN_USE.fetch_add(by, Ordering::Relaxed) + by;
    PEAK.fetch_max(now, Ordering::Relaxed);
}

// SAFETY: every call is forwarded to `System` unchanged; only counters are updated.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        let p = unsafe { System.alloc(layout) };
        if !p.is_null() {
            grew(layout.size());
        }
        p
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) };
        IN_USE.fetch_sub(layout.size(), Ordering::Relaxed);
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        let p = unsafe { System.realloc(ptr, layout, new_size) };
        if !p.is_null() {
            IN_USE.fetch_sub(layout.size(), Ordering::Relaxed);
            grew(new_size);
        }
        p
    }
}

#[global_allocator]
static ALLOCATOR: Counting = Counting;

/// The peak heap, in bytes above what was in use before, of running `id` at smoke scale with
/// `seeds` seeds and deriving its values and claims.
fn smoke(seeds: usize) -> Ctx {
    Ctx {
        seeds: Some(seeds),
        scale: Scale::Smoke,
        ..Ctx::default()
    }
}

fn peak_bytes(id: &str, seeds: usize) -> usize {
    let ctx = smoke(seeds);
    let before = IN_USE.load(Ordering::SeqCst);
    PEAK.store(before, Ordering::SeqCst);
    let report = find(id).unwrap().run_and_derive(&ctx).unwrap();
    let peak = PEAK.load(Ordering::SeqCst) - before;
    drop(report);
    peak
}

#[test]
fn peak_memory_per_added_seed_stays_within_a_per_seed_summary() {
    let _one = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    // (section, bytes per added seed allowed). Holding every run's curves costs more per seed
    // than this even at smoke scale, where the runs are short: measured before the runs were
    // reduced on arrival, 13.9.3 took 3,848 bytes per added seed, 13.6.3 4,245 and 13.6.1
    // 19,332 (every run's curve and table); reduced, 2,689, 2,431 and 925.
    let budgets = [("13.9.3", 3_300), ("13.6.3", 3_300), ("13.6.1", 3_000)];
    let (few, many) = (4, 44);
    let mut seen = Vec::new();
    for (id, budget) in budgets {
        // A warm-up run first, so that one-off allocations (thread pools, caches) are not
        // counted against the first measurement.
        peak_bytes(id, few);
        let (a, b) = (peak_bytes(id, few), peak_bytes(id, many));
        let per_seed = b.saturating_sub(a) / (many - few);
        seen.push(format!(
            "{id}: {a} B at {few} seeds, {b} B at {many}: {per_seed} B per added seed"
        ));
        assert!(
            per_seed <= budget,
            "{id}: {per_seed} bytes of peak heap per added seed, more than {budget}\n{}",
            seen.join("\n")
        );
    }
    eprintln!("{}", seen.join("\n"));
}

#[test]
fn tables_with_many_rows_per_seed_hold_no_rows_in_memory() {
    let _one = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    // A per-seed table has one row per variant (its first column, with the trivial policy
    // where a baselines table has one beside a config) and seed; a table with several holds
    // episodes, updates or rollouts of every seed, and grows with them.
    let mut spooled = Vec::new();
    for r in REGISTRY {
        let report = (r.run)(&smoke(3)).unwrap();
        let view = rlbook::results::Section::of(&report);
        for t in &report.tables {
            let v = &view.tables[&t.name];
            if !t.columns.iter().any(|c| c == "seed") {
                continue;
            }
            let (first, seed) = (v.strs(&t.columns[0]).unwrap(), v.strs("seed").unwrap());
            let policy = match t.columns.iter().any(|c| c == "policy") {
                true => v.strs("policy").unwrap(),
                false => vec![""; seed.len()],
            };
            let mut keys: Vec<(&str, &str, &str)> = first
                .into_iter()
                .zip(policy)
                .zip(seed)
                .map(|((f, p), s)| (f, p, s))
                .collect();
            let rows = keys.len();
            keys.sort_unstable();
            keys.dedup();
            if rows > keys.len() {
                assert!(
                    t.rows.is_empty(),
                    "{}/{}.csv has {} rows per seed and holds {} in memory",
                    r.id,
                    t.name,
                    rows / keys.len(),
                    t.rows.len()
                );
                spooled.push(format!("{}/{}", r.id, t.name));
            }
        }
    }
    // The tables this applies to today; a new one is fine, a missing one means the check
    // stopped seeing them.
    for t in [
        "13.7.2/curves",
        "13.8.2-reinforce/progress",
        "13.8.2-reinforce/losses",
        "13.8.2-ppo/progress",
        "13.8.3/curves",
    ] {
        assert!(
            spooled.iter().any(|s| s == t),
            "{t} not checked: {spooled:?}"
        );
    }
}
