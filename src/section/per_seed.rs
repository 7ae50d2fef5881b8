//! Per-seed curves read back from a long table (a row per update or episode of every run):
//! grouped by run, averaged over windows of updates, and compared seed by seed.

/// Per seed, in seed order: one number per update.
pub type PerSeed = Vec<Vec<f64>>;

/// `f` of `rows` grouped by consecutive `seed`: a long table lists every run's rows together.
pub fn by_seed<'a, T: 'a>(
    rows: impl Iterator<Item = &'a T>,
    seed: impl Fn(&T) -> u64,
    f: impl Fn(&T) -> f64,
) -> PerSeed {
    let mut out: PerSeed = Vec::new();
    let mut last = None;
    for r in rows {
        match out.last_mut() {
            Some(xs) if last == Some(seed(r)) => xs.push(f(r)),
            _ => {
                last = Some(seed(r));
                out.push(vec![f(r)]);
            }
        }
    }
    out
}

/// The mean of `xs` over positions `from..to`, both clamped to its length (NaN if empty).
pub fn window(xs: &[f64], from: usize, to: usize) -> f64 {
    crate::stats::mean(&xs[from.min(xs.len())..to.min(xs.len())])
}

/// [`window`] of every seed.
pub fn windows(m: &PerSeed, from: usize, to: usize) -> Vec<f64> {
    m.iter().map(|x| window(x, from, to)).collect()
}

/// Every seed's mean over its last `k` positions.
pub fn tails(m: &PerSeed, k: usize) -> Vec<f64> {
    m.iter()
        .map(|x| window(x, x.len().saturating_sub(k), x.len()))
        .collect()
}

/// Every seed's number at position `at`, if every seed reached it.
pub fn at(m: &PerSeed, at: usize) -> Option<Vec<f64>> {
    m.iter().map(|x| x.get(at).copied()).collect()
}

/// How many seeds of `a` are above the same seed of `b`.
pub fn wins(a: &[f64], b: &[f64]) -> usize {
    a.iter().zip(b).filter(|(x, y)| x > y).count()
}

/// Paired differences `a - b`, seed by seed.
pub fn diff(a: &[f64], b: &[f64]) -> Vec<f64> {
    a.iter().zip(b).map(|(x, y)| x - y).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn groups_consecutive_seeds_and_averages_their_windows() {
        let rows = [(0, 1.0), (0, 3.0), (1, 5.0), (1, 7.0), (1, 9.0)];
        let m = by_seed(rows.iter(), |r| r.0, |r| r.1);
        assert_eq!(m, [vec![1.0, 3.0], vec![5.0, 7.0, 9.0]]);
        assert_eq!(windows(&m, 1, 9), [3.0, 8.0]);
        assert_eq!(tails(&m, 1), [3.0, 9.0]);
        assert_eq!(at(&m, 1), Some(vec![3.0, 7.0]));
        assert_eq!(at(&m, 2), None);
        assert_eq!(wins(&[1.0, 5.0], &[2.0, 4.0]), 1);
        assert_eq!(diff(&[1.0, 5.0], &[2.0, 4.0]), [-1.0, 1.0]);
    }
}
