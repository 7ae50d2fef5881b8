//! stable-baselines3's own runs of a published setting, as a peer script in `tools/peers`
//! recorded them (one row per seed: `setting`, `seed`, `mean_greedy_return`, `eval_episodes`,
//! …), and the test over seeds a reference of ours is set beside them by.
//!
//! Both sides are evaluated by the section's own protocol (its greedy episodes from the start
//! states of its `eval-env` stream of each seed), but their training shares no random numbers,
//! so the comparison is of two samples, not of pairs.

use crate::Result;
use crate::report::values::Value;
use crate::results::CsvTable;
use crate::stats::{self, twosample};

/// Random relabellings of the permutation tests against stable-baselines3's runs: at ten seeds
/// a side their p-values are within ±0.003 (two standard errors at p = 0.5) of the exact ones.
pub const PERMUTATIONS: usize = 100_000;

/// The seed of the permutation tests' stream, fixed so the same runs give the same p-values.
const PERMUTATION_SEED: u64 = 29;

/// The columns of a peer file's row that [`Peer`] reads; the scripts write more (training
/// steps and CPU time, a section's own measures), which are ignored here.
#[derive(Debug, Clone, serde::Deserialize)]
struct PeerRow {
    /// The published setting the run used ("zoo", …).
    setting: String,
    /// The run's seed.
    seed: u64,
    /// The mean return of its greedy evaluation episodes.
    mean_greedy_return: f64,
    /// How many evaluation episodes it played.
    eval_episodes: f64,
}

/// stable-baselines3's runs of one setting, as the peer script recorded them.
#[derive(Debug, Clone, PartialEq)]
pub struct Peer {
    /// The seed of each run (SB3's `seed=`, and the `eval-env` stream its evaluation starts from).
    pub seeds: Vec<u64>,
    /// The mean return of each run's greedy evaluation episodes.
    pub evals: Vec<f64>,
    /// How many evaluation episodes each run played.
    pub episodes: Vec<f64>,
}

impl Peer {
    /// The rows of `setting` in the committed peer file `file` (`what` says whose runs they
    /// are, for the error when the file is missing).
    pub fn read(file: &str, setting: &str, what: &str) -> Result<Peer> {
        use crate::results::{peer_results_file, read_csv_table};
        let table = read_csv_table(&peer_results_file(file, what)?)?;
        Peer::of_table(&table, setting, file)
    }

    /// The rows of `setting` in `table` (read from `file`, which errors name).
    pub fn of_table(table: &CsvTable, setting: &str, file: &str) -> Result<Peer> {
        let rows: Vec<PeerRow> = crate::section::tables::records(table, file)?;
        let rows: Vec<PeerRow> = rows.into_iter().filter(|r| r.setting == setting).collect();
        Ok(Peer {
            seeds: rows.iter().map(|r| r.seed).collect(),
            evals: rows.iter().map(|r| r.mean_greedy_return).collect(),
            episodes: rows.iter().map(|r| r.eval_episodes).collect(),
        })
    }

    /// Whether these runs were evaluated as ours: the same seeds (in any order), each with
    /// `episodes` evaluation episodes.
    pub fn same_evaluation(&self, our_seeds: &[u64], episodes: usize) -> bool {
        let mut a = our_seeds.to_vec();
        let mut b = self.seeds.clone();
        a.sort_unstable();
        b.sort_unstable();
        a == b && self.episodes.iter().all(|&e| e == episodes as f64)
    }
}

/// The two-sided test over seeds of whether ours and stable-baselines3's runs differ: a
/// permutation test of the difference of means ([`twosample::permutation_test`], seeded;
/// `salt` gives each test of a page a stream of its own).
///
/// Why this test: a seed's greedy return is bounded by the time limit and can be lumpy, most
/// seeds at one end and a few far from it, so neither sample need be near normal and Welch's t
/// would lean on an approximation ten seeds cannot support. Under the null hypothesis that both
/// sides draw their seeds from one distribution the labels are exchangeable, so the permutation
/// p-value is valid whatever that distribution's shape, ties included. It keeps the size of a
/// failure, which a rank test would discard, and on success flags (1 for a solved seed) it is
/// the permutation form of Fisher's exact test.
pub fn differ_p(ours: &[f64], sb3: &[f64], salt: u64) -> f64 {
    twosample::permutation_test(ours, sb3, PERMUTATIONS, PERMUTATION_SEED + salt)
}

/// The method of a permutation test's p-value against stable-baselines3's runs, on `what`.
pub fn permutation_method(what: &str) -> String {
    format!(
        "two-sided permutation test over seeds of the difference of means, {PERMUTATIONS} \
         seeded relabellings, {what}"
    )
}

/// The values that set our reference's greedy returns `ours` beside `sb3`'s: the evaluation
/// episodes of each SB3 run (`sb3.zoo.eval_episodes`), the difference of the means, ours −
/// SB3's (`zoo_vs_sb3.eval_diff`, shown with `diff_digits` decimals), and the permutation
/// test's p on the returns (`zoo_vs_sb3.eval_p`, stream salt 0).
pub fn comparison_values(ours: &[f64], sb3: &Peer, diff_digits: u8) -> Vec<Value> {
    let episodes = sb3.episodes.first().copied().unwrap_or(f64::NAN);
    let what = "greedy evaluation episodes of each stable-baselines3 run";
    let gap = stats::mean(ours) - stats::mean(&sb3.evals);
    let diff = "difference of the means over seeds, ours − stable-baselines3's";
    let p = differ_p(ours, &sb3.evals, 0);
    let test = permutation_method("greedy returns");
    vec![
        Value::number("sb3.zoo.eval_episodes", episodes, "episodes", what, 0),
        Value::number("zoo_vs_sb3.eval_diff", gap, "return", diff, diff_digits),
        Value::number("zoo_vs_sb3.eval_p", p, "", &test, 2),
    ]
}

/// An anchor's published figure for its one trained agent (rl-baselines3-zoo's
/// `benchmark.md`): the mean and standard deviation of the return over its evaluation
/// episodes, how many there were, and the env steps it trained for.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Published {
    /// Mean return per episode.
    pub mean: f64,
    /// Standard deviation of one episode's return.
    pub sd: f64,
    /// Evaluation episodes.
    pub episodes: usize,
    /// Training env steps.
    pub steps: u64,
}

impl Published {
    /// The figure as page values `<prefix>.published_mean`, `_sd`, `_episodes` and `_steps`,
    /// each citing `cite`.
    pub fn values(&self, prefix: &str, cite: &str) -> Vec<Value> {
        let name = |what: &str| format!("{prefix}.published_{what}");
        vec![
            Value::number(&name("mean"), self.mean, "return", cite, 3),
            Value::number(&name("sd"), self.sd, "return", cite, 3),
            Value::number(&name("episodes"), self.episodes as f64, "episodes", cite, 0),
            Value::number(&name("steps"), self.steps as f64, "steps", cite, 0),
        ]
    }
}

/// How far `published` lies from the mean of `xs`, and the half of the validity table's 95%
/// interval over seeds on its side (NaN where the table allows no interval): it lies inside the
/// interval when the first is at most the second.
pub fn gap_and_half(xs: &[f64], published: f64) -> (f64, f64) {
    let mean = stats::mean(xs);
    let half = stats::interval::seed_interval(xs).map_or(f64::NAN, |si| {
        let i = si.interval;
        if published < mean {
            mean - i.low
        } else {
            i.high - mean
        }
    });
    ((published - mean).abs(), half)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn table(rows: &[[&str; 4]]) -> CsvTable {
        let columns = ["setting", "seed", "mean_greedy_return", "eval_episodes"];
        CsvTable::new(
            "peer",
            columns.iter().map(|c| c.to_string()).collect(),
            rows.iter()
                .map(|r| r.iter().map(|c| c.to_string()).collect())
                .collect(),
        )
    }

    #[test]
    fn a_peer_is_the_rows_of_its_setting_and_checks_its_evaluation() {
        let t = table(&[
            ["zoo", "1", "-110.5", "100"],
            ["other", "0", "-200.0", "100"],
            ["zoo", "0", "-120.25", "100"],
        ]);
        let p = Peer::of_table(&t, "zoo", "peer.csv").unwrap();
        assert_eq!(p.seeds, [1, 0]);
        assert_eq!(p.evals, [-110.5, -120.25]);
        assert!(p.same_evaluation(&[0, 1], 100));
        assert!(!p.same_evaluation(&[0, 1], 50));
        assert!(!p.same_evaluation(&[0, 1, 2], 100));
        let bad = table(&[["zoo", "x", "-1", "100"]]);
        assert!(Peer::of_table(&bad, "zoo", "peer.csv").is_err());
    }

    #[test]
    fn the_permutation_test_separates_far_samples_and_not_equal_ones() {
        let ours = [
            500.0, 500.0, 500.0, 18.0, 500.0, 500.0, 191.0, 500.0, 302.0, 500.0,
        ];
        let low: Vec<f64> = (0..10).map(|i| 9.0 + f64::from(i)).collect();
        assert!(differ_p(&ours, &low, 0) < 0.001);
        assert!(differ_p(&ours, &ours, 0) > 0.99);
        // Three failures among twenty: all three on one side is rare, not rare enough.
        let all = [500.0; 10];
        let p = differ_p(&all, &ours, 0);
        assert!(p > 0.15 && p < 0.3, "{p}");
    }
}
