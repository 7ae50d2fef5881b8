//! Running several reproductions at once on one thread pool, longest expected first.
//!
//! Run one after another, each reproduction leaves a core idle while its last runs finish.
//! Here every reproduction is started on one rayon pool in order of its expected cost (the
//! CPU times of the last full run, read from the output directory, or from `results/` when
//! it has none), and its (variant, seed) runs are single tasks of that pool
//! (`seeds::run_parallel`), so a thread that runs out of work takes the next reproduction or
//! any unstarted run of another: both cores stay busy until the last run. The reproductions
//! are spawned from outside the pool, so they wait in its shared queue, which a rayon thread
//! reads only after finding no unstarted run of a started reproduction to take (in its own
//! queue, then in the other threads'): the runs of the reproductions already begun, which are
//! the longest, go first. Each reproduction still collects its runs in seed order, so its
//! results do not depend on the thread count or on what else is running.
//!
//! Because reproductions overlap, a reproduction's wall time (its start to its finish) says
//! when its results were ready, not what it cost: the cost is its CPU time, charged to it on
//! whichever thread did its work (`rlbook::cost`).

use anyhow::{Context, Result};
use rlbook::cost::{self, Account, Arith};
use rlbook::section::{Ctx, Reproduction};
use std::collections::BTreeMap;
use std::path::PathBuf;
use std::sync::Mutex;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

/// What one reproduction of a scheduled run took.
#[derive(Debug, Clone)]
pub struct Finished {
    /// The reproduction.
    pub id: &'static str,
    /// Where its results were written.
    pub dir: PathBuf,
    /// From its start to its finish (other reproductions ran meanwhile).
    pub wall: Duration,
    /// The CPU time of its own work, on every thread.
    pub cpu: Duration,
    /// Its matrix-product FLOPs with fused multiply-adds.
    pub flops_fused: u64,
    /// Its matrix-product FLOPs with separate multiplies and adds.
    pub flops_separate: u64,
    /// The most heap bytes its own work held at once, on every thread (`rlbook::cost::heap`).
    pub peak_heap_bytes: u64,
    /// Its matrix products by shape `[m, k, n]`, with how many times each ran.
    pub products: BTreeMap<[u64; 3], u64>,
    /// Of those, the calls whose left operand was given transposed (`rlbook::cost`).
    pub transposed: BTreeMap<[u64; 3], u64>,
    /// Its element-wise work by kind (`rlbook::cost::Elementwise::name`).
    pub elements: BTreeMap<&'static str, u64>,
}

/// The order to start `list` in: highest `expected` cost first; a reproduction without an
/// expected cost first of all, since nothing says it is short.
pub fn start_order(list: &[&Reproduction], expected: &BTreeMap<String, f64>) -> Vec<usize> {
    let cost = |i: usize| expected.get(list[i].id).copied().unwrap_or(f64::INFINITY);
    let mut order: Vec<usize> = (0..list.len()).collect();
    // Stable: equal costs keep chapter order.
    order.sort_by(|&a, &b| cost(b).total_cmp(&cost(a)));
    order
}

/// Runs every reproduction of `list` with `run` on a pool of `threads` threads (`None`: one
/// per core), started in [`start_order`]; `on_finish` is called as each one ends, from any
/// thread. Returns what each took, in `list` order, or the first error in `list` order (after
/// one fails, reproductions not yet started are skipped).
pub fn run_scheduled(
    list: &[&'static Reproduction],
    ctx: &Ctx,
    expected: &BTreeMap<String, f64>,
    threads: Option<usize>,
    run: impl Fn(&Reproduction, &Ctx) -> Result<PathBuf> + Sync,
    on_finish: impl Fn(&Finished) + Sync,
) -> Result<Vec<Finished>> {
    let mut pool = rayon::ThreadPoolBuilder::new()
        // A thread waiting for one reproduction's run may take up a whole other reproduction,
        // so stacks nest a few reproductions deep.
        .stack_size(64 << 20)
        .thread_name(|i| format!("rlbook-{i}"));
    if let Some(n) = threads {
        pool = pool.num_threads(n);
    }
    let pool = pool.build().context("starting the thread pool")?;
    let slots: Vec<Mutex<Option<Result<Finished>>>> =
        list.iter().map(|_| Mutex::new(None)).collect();
    let failed = AtomicBool::new(false);
    let order = start_order(list, expected);
    pool.in_place_scope_fifo(|s| {
        for &i in &order {
            let (r, slot, failed, run, on_finish) = (list[i], &slots[i], &failed, &run, &on_finish);
            s.spawn_fifo(move |_| {
                if failed.load(Ordering::Relaxed) {
                    return;
                }
                let account = Account::new();
                let start = Instant::now();
                let outcome = cost::charge(Some(&account), || run(r, ctx)).map(|dir| Finished {
                    id: r.id,
                    dir,
                    wall: start.elapsed(),
                    cpu: account.total(),
                    flops_fused: account.flops(Arith::Fused),
                    flops_separate: account.flops(Arith::Separate),
                    peak_heap_bytes: account.heap_peak_bytes(),
                    products: account.products(),
                    transposed: account.transposed_products(),
                    elements: account.elements(),
                });
                match &outcome {
                    Ok(f) => on_finish(f),
                    Err(_) => failed.store(true, Ordering::Relaxed),
                }
                *slot.lock().unwrap_or_else(|e| e.into_inner()) = Some(outcome);
            });
        }
    });
    let mut done = Vec::with_capacity(list.len());
    let mut skipped = None;
    for (r, slot) in list.iter().zip(slots) {
        match slot.into_inner().unwrap_or_else(|e| e.into_inner()) {
            Some(outcome) => done.push(outcome?),
            None => skipped = skipped.or(Some(r.id)),
        }
    }
    if let Some(id) = skipped {
        anyhow::bail!("{id} was not run");
    }
    Ok(done)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rlbook::reproductions::{REGISTRY, Scale};

    fn ids(list: &[&Reproduction], order: &[usize]) -> Vec<&'static str> {
        order.iter().map(|&i| list[i].id).collect()
    }

    #[test]
    fn longest_expected_starts_first_and_unknown_before_all() {
        let list: Vec<&Reproduction> = REGISTRY.iter().take(4).collect();
        let expected: BTreeMap<String, f64> =
            [(list[0].id, 1.0), (list[1].id, 30.0), (list[3].id, 1.0)]
                .into_iter()
                .map(|(k, v)| (k.to_string(), v))
                .collect();
        let order = start_order(&list, &expected);
        assert_eq!(
            ids(&list, &order),
            [list[2].id, list[1].id, list[0].id, list[3].id]
        );
    }

    /// Every reproduction at smoke scale, all at once on one thread and on two: the same
    /// bytes in every results file.
    #[test]
    fn results_do_not_depend_on_the_thread_count() {
        let list: Vec<&'static Reproduction> = REGISTRY.iter().collect();
        let run_into = |threads| {
            let dir = tempfile::tempdir().unwrap();
            let ctx = Ctx {
                scale: Scale::Smoke,
                out: dir.path().to_path_buf(),
                ..Ctx::default()
            };
            let done = run_scheduled(
                &list,
                &ctx,
                &BTreeMap::new(),
                Some(threads),
                |r, ctx| {
                    let report = r.run_and_derive(ctx)?;
                    Ok(rlbook::report::write(&report, &ctx.out)?)
                },
                |_| {},
            )
            .unwrap();
            assert_eq!(done.len(), list.len());
            for (f, r) in done.iter().zip(&list) {
                assert_eq!(f.id, r.id);
                assert!(f.dir.join("summary.json").is_file(), "{}", f.dir.display());
            }
            dir
        };
        let (one, two) = (run_into(1), run_into(2));
        let ids: Vec<&str> = list.iter().map(|r| r.id).collect();
        let diffs = rlbook::report::compare::compare_dirs(one.path(), two.path(), &ids).unwrap();
        assert!(diffs.is_empty(), "{diffs:?}");
    }

    /// The binary installs the counting allocator, so its tests see it: each reproduction's
    /// peak is its own largest allocation, whatever the other held meanwhile.
    #[test]
    fn each_reproduction_has_its_own_heap_peak() {
        let list: Vec<&'static Reproduction> = REGISTRY.iter().take(2).collect();
        let mb = |id: &str| if id == list[0].id { 8 } else { 24 };
        let done = run_scheduled(
            &list,
            &Ctx::default(),
            &BTreeMap::new(),
            Some(2),
            |r, _| {
                let block = vec![1u8; mb(r.id) << 20];
                std::thread::sleep(Duration::from_millis(50));
                Ok(PathBuf::from(format!(
                    "{}",
                    block.iter().map(|&b| b as usize).sum::<usize>()
                )))
            },
            |_| {},
        )
        .unwrap();
        for f in &done {
            let want = (mb(f.id) << 20) as u64;
            // The block, plus whatever else the closure and the pool allocated for it.
            assert!(
                f.peak_heap_bytes >= want && f.peak_heap_bytes < want + (1 << 20),
                "{}: {}",
                f.id,
                f.peak_heap_bytes
            );
        }
    }

    /// The first reproduction's runs are one long and several short; a thread that finishes
    /// the second reproduction takes the first's unstarted runs before it starts the third, so
    /// no core idles at the end beside a reproduction that still has runs to give away.
    #[test]
    fn an_idle_thread_takes_started_runs_before_new_reproductions() {
        let list: Vec<&'static Reproduction> = REGISTRY.iter().take(3).collect();
        let expected: BTreeMap<String, f64> = list
            .iter()
            .enumerate()
            .map(|(i, r)| (r.id.to_string(), 10.0 - i as f64))
            .collect();
        let log = Mutex::new(Vec::new());
        let note = |what: String| log.lock().unwrap().push(what);
        run_scheduled(
            &list,
            &Ctx::default(),
            &expected,
            Some(2),
            |r, _| {
                if r.id == list[0].id {
                    rlbook::seeds::run_parallel(
                        0,
                        6,
                        |i, _| {
                            note(format!("first {i}"));
                            let ms = if i == 0 { 300 } else { 10 };
                            std::thread::sleep(Duration::from_millis(ms));
                            Ok(())
                        },
                        || {},
                    )?;
                } else {
                    note(r.id.to_string());
                    std::thread::sleep(Duration::from_millis(10));
                }
                Ok(PathBuf::from(r.id))
            },
            |_| {},
        )
        .unwrap();
        let log = log.into_inner().unwrap();
        let third = log.iter().position(|s| s == list[2].id).unwrap();
        let last_run = log.iter().position(|s| s == "first 5").unwrap();
        assert!(last_run < third, "{log:?}");
    }

    #[test]
    fn a_failure_is_reported_and_later_starts_are_skipped() {
        let list: Vec<&'static Reproduction> = REGISTRY.iter().take(3).collect();
        let ran = Mutex::new(Vec::new());
        let err = run_scheduled(
            &list,
            &Ctx::default(),
            &BTreeMap::new(),
            Some(1),
            |r, _| {
                ran.lock().unwrap().push(r.id);
                anyhow::bail!("{} broke", r.id)
            },
            |_| panic!("nothing finishes"),
        )
        .unwrap_err();
        assert!(format!("{err:#}").contains("broke"), "{err:#}");
        assert_eq!(ran.into_inner().unwrap().len(), 1);
    }
}
