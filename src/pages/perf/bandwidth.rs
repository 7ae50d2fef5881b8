//! A sitting's read-bandwidth probe as `results/perf/sections.json` records it (its
//! `bandwidth` field): the caches, the array each level was probed on, how busy the rest of
//! the machine was meanwhile, and the rates only when it was quiet. A probe taken on a loaded
//! machine is kept as refused, with the share of a core the others used, and gives no figure.

use crate::quiet::{MAX_OTHER_SHARE, is_quiet};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// One sitting's probe of L1, L2, L3 and memory read bandwidth (`rlbook::nn::bandwidth`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Probe {
    /// The date of the sitting (UTC, YYYY-MM-DD).
    pub date: String,
    /// The processor model (`/proc/cpuinfo`).
    pub cpu: String,
    /// cpu0's data or unified cache sizes by level ("L1", "L2", "L3"), bytes.
    pub cache_bytes: BTreeMap<String, f64>,
    /// The array each level was probed on, bytes, by level ("memory" included): the sizes
    /// `super::roofline::probe_bytes` gives for `cache_bytes`.
    pub array_bytes: BTreeMap<String, f64>,
    /// Trials per array; the best was kept.
    pub trials: usize,
    /// The shortest trial, seconds.
    pub min_trial_s: f64,
    /// The seconds the other processes were measured over (the whole probe, padded).
    pub window_s: f64,
    /// Every other thread's and process's CPU time over the window, as a share of one core.
    pub other_share: f64,
    /// The share the others were allowed (`rlbook::quiet::MAX_OTHER_SHARE` when recorded).
    pub threshold: f64,
    /// Whether the others stayed at or under `threshold`.
    pub quiet: bool,
    /// The best read rate of each level, bytes per second; empty when the probe was refused.
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub bytes_per_s: BTreeMap<String, f64>,
}

/// Where and how a probe ran, for [`Probe::judged`].
#[derive(Debug, Clone, PartialEq)]
pub struct Sitting {
    /// The date (YYYY-MM-DD).
    pub date: String,
    /// The processor model.
    pub cpu: String,
    /// The caches by level, bytes.
    pub cache_bytes: BTreeMap<String, f64>,
    /// Trials per array.
    pub trials: usize,
    /// The shortest trial, seconds.
    pub min_trial_s: f64,
}

impl Probe {
    /// The record of a probe that measured `rates` (bytes per second of each probed level,
    /// with the array's bytes) over a window of `window_s` seconds in which the others used
    /// `other_share` of a core: judged against [`MAX_OTHER_SHARE`], and the rates kept only
    /// when it was quiet.
    pub fn judged(
        sitting: Sitting,
        rates: &[(&str, f64, f64)],
        window_s: f64,
        other_share: f64,
    ) -> Probe {
        let quiet = is_quiet(other_share);
        Probe {
            date: sitting.date,
            cpu: sitting.cpu,
            cache_bytes: sitting.cache_bytes,
            array_bytes: rates
                .iter()
                .map(|(l, bytes, _)| (l.to_string(), *bytes))
                .collect(),
            trials: sitting.trials,
            min_trial_s: sitting.min_trial_s,
            window_s,
            other_share,
            threshold: MAX_OTHER_SHARE,
            quiet,
            bytes_per_s: if quiet {
                rates.iter().map(|(l, _, r)| (l.to_string(), *r)).collect()
            } else {
                BTreeMap::new()
            },
        }
    }

    /// The measured read bandwidths by level, bytes per second: only from a quiet probe that
    /// has a rate for every level it probed.
    pub fn bandwidths(&self) -> Option<&BTreeMap<String, f64>> {
        let whole = !self.array_bytes.is_empty()
            && self
                .array_bytes
                .keys()
                .all(|l| self.bytes_per_s.get(l).is_some_and(|r| *r > 0.0));
        (self.quiet && is_quiet(self.other_share) && whole).then_some(&self.bytes_per_s)
    }

    /// Why the probe gives no figures, for the reader; `None` when it gives them.
    pub fn refusal(&self) -> Option<String> {
        if self.bandwidths().is_some() {
            return None;
        }
        Some(if self.quiet {
            "it did not measure every level it probed".to_string()
        } else {
            format!(
                "other processes used {:.1}% of a core during its {:.1} s (the limit is {:.1}%)",
                100.0 * self.other_share,
                self.window_s,
                100.0 * self.threshold
            )
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sitting() -> Sitting {
        Sitting {
            date: "2026-12-24".into(),
            cpu: "AMD EPYC".into(),
            cache_bytes: [("L1".to_string(), 32768.0)].into_iter().collect(),
            trials: 5,
            min_trial_s: 0.05,
        }
    }

    const RATES: [(&str, f64, f64); 2] = [("L1", 16384.0, 2e11), ("memory", 268_435_456.0, 1e10)];

    /// A quiet probe keeps its rates; a loaded one keeps the sizes and the share, never a
    /// rate, and says why; so does one whose file claims quiet over a share above the limit.
    #[test]
    fn a_loaded_probe_is_recorded_as_refused_without_figures() {
        let q = Probe::judged(sitting(), &RATES, 2.0, 0.01);
        assert!(q.quiet && q.refusal().is_none());
        assert_eq!(q.bandwidths().unwrap()["memory"], 1e10);
        let r = Probe::judged(sitting(), &RATES, 2.5, 0.42);
        assert!(!r.quiet && r.bytes_per_s.is_empty() && r.bandwidths().is_none());
        assert_eq!(r.array_bytes["L1"], 16384.0);
        let why = r.refusal().unwrap();
        assert!(
            why.contains("42.0% of a core during its 2.5 s (the limit is 5.0%)"),
            "{why}"
        );
        let json = serde_json::to_string(&r).unwrap();
        assert!(!json.contains("bytes_per_s"), "{json}");
        let back: Probe = serde_json::from_str(&json).unwrap();
        assert_eq!(back, r);
        let mut forged = q.clone();
        forged.other_share = 0.3;
        assert!(forged.bandwidths().is_none());
        let mut partial = q;
        partial.bytes_per_s.remove("L1");
        assert!(partial.bandwidths().is_none() && partial.refusal().is_some());
    }
}
