//! Running one experiment over many seeds in parallel (rayon) with results in seed order, so
//! that the output does not depend on the number of threads.

use crate::Result;
use rayon::prelude::*;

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
    let account = crate::cost::current();
    let results: Vec<Result<T>> = (0..n)
        .into_par_iter()
        .with_max_len(1)
        .map(|i| {
            let r = crate::cost::charge(account.as_ref(), || f(i, crate::rng::run_seed(base, i)));
            on_done();
            r
        })
        .collect();
    results.into_iter().collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::RngExt;

    fn work(_: usize, seed: u64) -> Result<f64> {
        let mut rng = crate::rng::stream(seed, "work");
        Ok((0..1000).map(|_| rng.random::<f64>()).sum())
    }

    #[test]
    fn results_do_not_depend_on_the_thread_count() {
        let one = rayon::ThreadPoolBuilder::new()
            .num_threads(1)
            .build()
            .unwrap();
        let two = rayon::ThreadPoolBuilder::new()
            .num_threads(2)
            .build()
            .unwrap();
        let a = one.install(|| run_parallel(5, 16, work, || {})).unwrap();
        let b = two.install(|| run_parallel(5, 16, work, || {})).unwrap();
        assert_eq!(a, b);
        assert_eq!(a[3], work(3, 8).unwrap());
    }
}
