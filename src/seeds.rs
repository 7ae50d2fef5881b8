//! Running one experiment over a grid of variants × seeds on the rayon pool, with the results
//! handed over in a fixed order, so that the output depends on neither the number of threads
//! nor the order in which runs finish.
//!
//! [`run_grid`] hands each result to the caller as soon as every run before it has been handed
//! over (a reorder buffer): a section can fold per-seed data into running sums, and only the
//! results that finished ahead of a slower predecessor are held at any time, so memory does not
//! grow with the number of seeds.

use crate::Result;
use std::collections::BTreeMap;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Condvar, Mutex};

/// Which run of a grid a job or a result is: variant `variant`, seed number `index`, run with
/// `seed = rng::run_seed(base, index)`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Run {
    /// The variant's position in the grid's variant list.
    pub variant: usize,
    /// The seed's position, `0..seeds`.
    pub index: usize,
    /// The seed the run used.
    pub seed: u64,
}

/// A variant × seed grid: `variants` (any labels the job understands), `seeds` seeds per
/// variant from the base seed `base`, and the progress bar's `label`.
#[derive(Debug, Clone)]
pub struct Grid<'a, V> {
    label: &'a str,
    base: u64,
    variants: &'a [V],
    seeds: usize,
    order: Vec<usize>,
    group: Option<&'a indicatif::MultiProgress>,
    asked: Option<Asked<'a>>,
}

/// Which runs a [`Grid`]'s bar counts ([`Grid::counting`]).
#[derive(Clone, Copy)]
struct Asked<'a>(&'a (dyn Fn(Run) -> bool + Sync));

impl std::fmt::Debug for Asked<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("Asked(..)")
    }
}

impl<'a, V: Sync> Grid<'a, V> {
    /// `seeds` seeds of each of `variants`, seed number `i` being
    /// [`crate::rng::run_seed`]`(base, i)`, under a progress bar labelled `label`.
    pub fn new(label: &'a str, base: u64, variants: &'a [V], seeds: usize) -> Self {
        Grid {
            label,
            base,
            variants,
            seeds,
            order: (0..variants.len()).collect(),
            group: None,
            asked: None,
        }
    }

    /// Runs the variants in `order` (positions in the variant list), e.g. the longest first so
    /// that the short runs fill the cores at the end. Results are handed over in this order;
    /// within a variant, always in seed order.
    pub fn variant_order(mut self, order: &[usize]) -> Self {
        let mut sorted = order.to_vec();
        sorted.sort_unstable();
        assert!(
            sorted == (0..self.variants.len()).collect::<Vec<_>>(),
            "a variant order names every variant once"
        );
        self.order = order.to_vec();
        self
    }

    /// Draws the grid's bar in `group`, beside bars the jobs add for themselves.
    pub fn in_group(mut self, group: &'a indicatif::MultiProgress) -> Self {
        self.group = Some(group);
        self
    }

    /// Counts on the bar only the runs that `asked` names (a shard's slice, reused runs
    /// included): the bar shows the runs done of the runs asked for, not of the whole grid.
    pub fn counting(mut self, asked: &'a (dyn Fn(Run) -> bool + Sync)) -> Self {
        self.asked = Some(Asked(asked));
        self
    }

    /// The number of runs the bar counts: those [`Grid::counting`] names, else all.
    pub fn counted(&self) -> usize {
        match self.asked {
            Some(Asked(asked)) => (0..self.len()).filter(|&j| asked(self.run_at(j))).count(),
            None => self.len(),
        }
    }

    /// The number of runs.
    pub fn len(&self) -> usize {
        self.variants.len() * self.seeds
    }

    /// Whether the grid has no runs.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The `j`-th run in hand-over order: variant by variant, seeds in order within each.
    fn run_at(&self, j: usize) -> Run {
        let index = j % self.seeds;
        Run {
            variant: self.order[j / self.seeds],
            index,
            seed: crate::rng::run_seed(self.base, index),
        }
    }

    /// Runs `job(variant, run)` for every run of the grid on the rayon pool, with one progress
    /// bar, and hands each result to `take(variant, run, result)` in grid order (variant by
    /// variant in [`Grid::variant_order`], seed by seed), whatever order the runs finish in. The first error in grid
    /// order, from a job or from `take`, ends the grid; runs after it are not started.
    pub fn run<T: Send>(
        &self,
        job: impl Fn(&V, Run) -> Result<T> + Sync,
        take: impl FnMut(&V, Run, T) -> Result<()> + Send,
    ) -> Result<()> {
        let mut bar = crate::progress::bar(self.counted() as u64, self.label);
        if let Some(g) = self.group {
            bar = g.add(bar);
        }
        let out = run_ordered(
            self.len(),
            |j| job(&self.variants[self.run_at(j).variant], self.run_at(j)),
            {
                let mut take = take;
                move |j, t| take(&self.variants[self.run_at(j).variant], self.run_at(j), t)
            },
            |j| {
                if self.asked.is_none_or(|Asked(asked)| asked(self.run_at(j))) {
                    bar.inc(1);
                }
            },
        );
        bar.finish_and_clear();
        out
    }

    /// [`Grid::run`] keeping every result: one `Vec` per variant, in seed order. For results
    /// that are small (a per-seed summary) or that the caller needs whole.
    pub fn collect<T: Send>(
        &self,
        job: impl Fn(&V, Run) -> Result<T> + Sync,
    ) -> Result<Vec<Vec<T>>> {
        let mut out: Vec<Vec<T>> = self
            .variants
            .iter()
            .map(|_| Vec::with_capacity(self.seeds))
            .collect();
        self.run(job, |_, r, t| {
            out[r.variant].push(t);
            Ok(())
        })?;
        Ok(out)
    }
}

/// What the reorder buffer holds: the next position to hand over, the results that finished
/// ahead of it, and the consumer.
struct Ordered<T, C> {
    next: usize,
    waiting: BTreeMap<usize, Result<T>>,
    take: C,
    failed: Option<crate::Error>,
}

/// Runs `job(j)` for `j` in `0..n` on the rayon pool and calls `take(j, result)` in order of
/// `j`, and `on_done(j)` as each job ends (for a progress bar). Each worker claims the lowest position not yet started, and does not start a position
/// more than one worker's count ahead of the next to hand over, so at most that many results
/// are ever held, however uneven the runs.
fn run_ordered<T: Send, C: FnMut(usize, T) -> Result<()> + Send>(
    n: usize,
    job: impl Fn(usize) -> Result<T> + Sync,
    take: C,
    on_done: impl Fn(usize) + Sync,
) -> Result<()> {
    let next_job = AtomicUsize::new(0);
    // Positions above the first failure are not started.
    let stop_after = AtomicUsize::new(usize::MAX);
    let state = Mutex::new(Ordered {
        next: 0,
        waiting: BTreeMap::new(),
        take,
        failed: None,
    });
    let handed = Condvar::new();
    let workers = rayon::current_num_threads().min(n).max(1);
    let worker = || {
        loop {
            let j = next_job.fetch_add(1, Ordering::Relaxed);
            if j >= n || j > stop_after.load(Ordering::Relaxed) {
                return;
            }
            {
                // The worker holding position `next` never waits here, so this ends.
                let mut s = state.lock().expect("a job panicked");
                while j >= s.next + workers && s.failed.is_none() {
                    s = handed.wait(s).expect("a job panicked");
                }
                if s.failed.is_some() {
                    return;
                }
            }
            let r = job(j);
            on_done(j);
            let mut s = state.lock().expect("a job panicked");
            s.waiting.insert(j, r);
            while let Some(r) = {
                let at = s.next;
                s.waiting.remove(&at)
            } {
                let at = s.next;
                s.next += 1;
                if s.failed.is_some() {
                    continue;
                }
                if let Err(e) = r.and_then(|t| (s.take)(at, t)) {
                    s.failed = Some(e);
                    stop_after.fetch_min(at, Ordering::Relaxed);
                }
            }
            drop(s);
            handed.notify_all();
        }
    };
    // The calling thread works too (a scope runs spawned work while it waits), so a grid
    // started from inside the pool cannot starve it.
    // Each worker charges its CPU time to the caller's account (see `crate::cost`), on
    // whichever thread it runs.
    let account = crate::cost::current();
    let worker = || crate::cost::charge(account.as_ref(), worker);
    rayon::scope(|sc| {
        for _ in 1..workers {
            sc.spawn(|_| worker());
        }
        worker();
    });
    match state.into_inner().expect("a job panicked").failed {
        Some(e) => Err(e),
        None => Ok(()),
    }
}

/// Runs `f(index, seed)` for `index` in `0..n` with `seed = rng::run_seed(base, index)`, in
/// parallel, and returns the results in index order (the first error, by index, if any fails).
/// `on_done` is called once per finished run (for a progress bar), from any thread.
///
/// Every run is its own task, so an idle thread can take any single run that has not started
/// (rayon would otherwise hand out contiguous blocks and leave a core idle at the tail while
/// the other works through a block), and the CPU time of every run is charged to the caller's
/// [`crate::cost`] account.
pub fn run_parallel<T: Send>(
    base: u64,
    n: usize,
    f: impl Fn(usize, u64) -> Result<T> + Sync,
    on_done: impl Fn() + Sync,
) -> Result<Vec<T>> {
    let mut out = Vec::with_capacity(n);
    run_ordered(
        n,
        |i| f(i, crate::rng::run_seed(base, i)),
        |_, t| {
            out.push(t);
            Ok(())
        },
        |_| on_done(),
    )?;
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::RngExt;

    fn work(_: usize, seed: u64) -> Result<f64> {
        let mut rng = crate::rng::stream(seed, "work");
        Ok((0..1000).map(|_| rng.random::<f64>()).sum())
    }

    /// `draws` uniform draws of seed `seed`, summed: work of a chosen length.
    fn spin(seed: u64, draws: usize) -> f64 {
        let mut rng = crate::rng::stream(seed, "spin");
        (0..draws).map(|_| rng.random::<f64>()).sum()
    }

    fn pool(threads: usize) -> rayon::ThreadPool {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
    }

    #[test]
    fn the_bar_counts_the_runs_asked_for_only() {
        let variants = [0u8, 1];
        let all = Grid::new("t", 0, &variants, 5);
        assert_eq!(all.counted(), 10);
        // A shard's slice: the last three seeds of the first variant, the first of the second.
        let slice = |r: Run| (3..7).contains(&(r.variant * 5 + r.index));
        let shard = Grid::new("t", 0, &variants, 5).counting(&slice);
        assert_eq!(shard.counted(), 4);
        let mut taken = 0;
        shard
            .run(
                |_, _| Ok(()),
                |_, _, ()| {
                    taken += 1;
                    Ok(())
                },
            )
            .unwrap();
        // Every run still reaches the consumer (a resumed run folds them all).
        assert_eq!(taken, 10);
    }

    #[test]
    fn results_do_not_depend_on_the_thread_count() {
        let a = pool(1)
            .install(|| run_parallel(5, 16, work, || {}))
            .unwrap();
        let b = pool(2)
            .install(|| run_parallel(5, 16, work, || {}))
            .unwrap();
        assert_eq!(a, b);
        assert_eq!(a[3], work(3, 8).unwrap());
    }

    /// Every (variant, seed) result, in the order `take` saw it.
    fn grid_order(threads: usize) -> Vec<(usize, usize, u64, f64)> {
        let variants = ["a", "b", "c"];
        let grid = Grid::new("test", 40, &variants, 7).variant_order(&[2, 0, 1]);
        let mut seen = Vec::new();
        pool(threads)
            .install(|| {
                grid.run(
                    |v, r| {
                        // Uneven durations, so runs finish out of order on two threads.
                        let draws = if r.index % 3 == 0 { 200_000 } else { 10 };
                        Ok((v.len() as f64) * spin(r.seed, draws))
                    },
                    |_, r, x| {
                        seen.push((r.variant, r.index, r.seed, x));
                        Ok(())
                    },
                )
            })
            .unwrap();
        seen
    }

    #[test]
    fn a_grid_hands_results_over_in_grid_order_for_any_thread_count() {
        let one = grid_order(1);
        assert_eq!(one, grid_order(2));
        assert_eq!(one.len(), 21);
        for (k, &(v, i, seed, _)) in one.iter().enumerate() {
            assert_eq!((v, i, seed), ([2, 0, 1][k / 7], k % 7, 40 + (k % 7) as u64));
        }
    }

    #[test]
    fn a_result_waits_only_for_runs_under_way() {
        // Two workers: while a slow run is under way, the other worker finishes the next run
        // and then waits instead of running ahead, so at most two results are ever held.
        let held = std::sync::atomic::AtomicUsize::new(0);
        let most = std::sync::atomic::AtomicUsize::new(0);
        let started = std::sync::atomic::AtomicUsize::new(0);
        let grid = Grid::new("test", 0, &[()], 40);
        pool(2)
            .install(|| {
                grid.run(
                    |_, r| {
                        started.fetch_add(1, Ordering::SeqCst);
                        let x = spin(r.seed, if r.index % 5 == 0 { 1 << 20 } else { 10 });
                        let now = held.fetch_add(1, Ordering::SeqCst) + 1;
                        most.fetch_max(now, Ordering::SeqCst);
                        Ok(x)
                    },
                    |_, _, _| {
                        held.fetch_sub(1, Ordering::SeqCst);
                        Ok(())
                    },
                )
            })
            .unwrap();
        assert_eq!(started.load(Ordering::SeqCst), 40);
        assert!(most.load(Ordering::SeqCst) <= 2, "{most:?}");
    }

    #[test]
    fn the_first_error_in_grid_order_is_returned_and_later_runs_are_not_started() {
        let started = std::sync::atomic::AtomicUsize::new(0);
        let grid = Grid::new("test", 0, &[0, 1], 50);
        let mut taken = 0;
        let e = pool(2)
            .install(|| {
                grid.run(
                    |&v, r| {
                        started.fetch_add(1, Ordering::SeqCst);
                        if v == 0 && (r.index == 4 || r.index == 9) {
                            return Err(crate::Error::InvalidConfig {
                                field: "seeds",
                                reason: format!("run {}", r.index),
                            });
                        }
                        Ok(())
                    },
                    |_, _, ()| {
                        taken += 1;
                        Ok(())
                    },
                )
            })
            .unwrap_err();
        assert!(e.to_string().contains("run 4"), "{e}");
        assert_eq!(taken, 4);
        assert!(started.load(Ordering::SeqCst) < 100);
    }
}
