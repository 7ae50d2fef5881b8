//! A section's matrix products timed alone (`rlbook::cost::alone`), as
//! `results/perf/sections.json` records them (a section's `products_alone`): every shape the
//! section ran, in the layout it ran it, timed on one core after the section's run, and
//! charged with its calls. The time is kept only when the quiet gate's window around the
//! timings was quiet, with the window either way.

use super::bandwidth::busy;
use crate::quiet::{MAX_OTHER_SHARE, is_quiet};
use serde::{Deserialize, Serialize};

/// The gate's judgement of one section's products timed alone.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Alone {
    /// The processor model (`/proc/cpuinfo`).
    pub cpu: String,
    /// Distinct shapes and layouts timed.
    pub shapes: usize,
    /// Trials of each shape; the best was kept.
    pub trials: usize,
    /// The shortest trial, seconds (`rlbook::cost::alone::MIN_TRIAL_S`).
    pub min_trial_s: f64,
    /// The seconds the other processes were measured over.
    pub window_s: f64,
    /// Every other thread's and process's CPU time over the window, as a share of one core.
    pub other_share: f64,
    /// The share the others were allowed (`rlbook::quiet::MAX_OTHER_SHARE` when recorded).
    pub threshold: f64,
    /// Whether the others stayed at or under `threshold`.
    pub quiet: bool,
    /// The section's products at their timed speeds, each shape's seconds per product times
    /// its calls, summed (seconds of one core); absent when refused.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub seconds: Option<f64>,
}

impl Alone {
    /// The record of `seconds` (the section's products at their timed speeds) over `shapes`
    /// shapes, best of `trials` trials of at least `min_trial_s`, timed on `cpu` in a window of
    /// `window_s` seconds in which the others used `other_share` of a core: the time kept only
    /// when it was quiet.
    pub fn judged(
        cpu: &str,
        (shapes, trials, min_trial_s): (usize, usize, f64),
        seconds: f64,
        window_s: f64,
        other_share: f64,
    ) -> Alone {
        let quiet = is_quiet(other_share);
        Alone {
            cpu: cpu.to_string(),
            shapes,
            trials,
            min_trial_s,
            window_s,
            other_share,
            threshold: MAX_OTHER_SHARE,
            quiet,
            seconds: quiet.then_some(seconds),
        }
    }

    /// The time a page may use: that of a quiet window (a file cannot claim quiet over a
    /// busy share); `None` when refused.
    pub fn usable(&self) -> Option<f64> {
        self.seconds
            .filter(|_| self.quiet && is_quiet(self.other_share))
    }

    /// Why the timings give no figure, for the reader; `None` when they passed.
    pub fn refusal(&self) -> Option<String> {
        self.usable()
            .is_none()
            .then(|| busy(self.other_share, self.window_s, self.threshold))
    }
}

/// One shape in one layout with its calls: `([m, k, n], transposed, calls)`.
pub type ShapeCalls = ([u64; 3], bool, u64);

/// Each shape of `products` (`[m, k, n, calls]`) split by layout with `transposed` (the same
/// rows for the calls whose left operand was given transposed): `([m, k, n], transposed,
/// calls)` for every layout with calls, in shape order, rows first.
pub fn by_layout(products: &[[u64; 4]], transposed: &[[u64; 4]]) -> Vec<ShapeCalls> {
    let mut out = Vec::new();
    for [m, k, n, calls] in products {
        let t = transposed
            .iter()
            .find(|[tm, tk, tn, _]| [tm, tk, tn] == [m, k, n])
            .map_or(0, |row| row[3].min(*calls));
        for (is_t, c) in [(false, calls - t), (true, t)] {
            if c > 0 {
                out.push(([*m, *k, *n], is_t, c));
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A shape whose calls are all transposed has one entry, a shape with both has two, and a
    /// transposed count can never exceed the shape's calls.
    #[test]
    fn shapes_split_by_layout() {
        let p = [[1, 2, 3, 10], [4, 5, 6, 7], [7, 8, 9, 2]];
        let t = [[4, 5, 6, 7], [7, 8, 9, 1], [9, 9, 9, 5]];
        assert_eq!(
            by_layout(&p, &t),
            vec![
                ([1, 2, 3], false, 10),
                ([4, 5, 6], true, 7),
                ([7, 8, 9], false, 1),
                ([7, 8, 9], true, 1)
            ]
        );
    }

    /// A loaded window keeps its share and drops the time; a quiet one keeps both.
    #[test]
    fn only_a_quiet_window_keeps_its_time() {
        let quiet = Alone::judged("AMD EPYC", (3, 3, 0.002), 12.5, 4.0, 0.01);
        assert_eq!(quiet.usable(), Some(12.5));
        assert!(quiet.refusal().is_none());
        let busy = Alone::judged("AMD EPYC", (3, 3, 0.002), 12.5, 4.0, 0.4);
        assert_eq!(busy.seconds, None);
        assert!(busy.usable().is_none());
        assert!(busy.refusal().unwrap().contains("40.0% of a core"));
    }
}
