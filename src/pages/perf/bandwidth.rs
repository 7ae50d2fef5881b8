//! A sitting's read-bandwidth probe as `results/perf/sections.json` records it (its
//! `bandwidth` field): the caches, the array each level was probed on, how busy the rest of
//! the machine was meanwhile, and the rates only when it was quiet. A probe taken on a loaded
//! machine is kept as refused, with the share of a core the others used, and gives no figure;
//! so is a quiet probe whose rates do not fall from each level to the next ([`falls`]), with the
//! rates it read in its reason.

use super::roofline::LEVELS;
use crate::quiet::{MAX_OTHER_SHARE, is_quiet};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// How much faster each level must read than the next (L1 than L2, L2 than L3, L3 than
/// memory) for a probe's rates to be believed: 1.1, ten percent. On the cores we know a level
/// reads at least half again as fast as the one below it; a probe held back by something other
/// than its loads (its accumulators spilled to the stack, so that every add waits on a store)
/// reads nearly alike at two levels, as one sitting did (L1 47.6 and L2 47.0 GB/s).
pub const MIN_FALL: f64 = 1.1;

/// Whether `rates` (bytes per second by level) fall from each level present to the next by at
/// least [`MIN_FALL`]; otherwise why not, naming every rate.
pub fn falls(rates: &BTreeMap<String, f64>) -> Result<(), String> {
    let ordered: Vec<(&str, f64)> = LEVELS
        .iter()
        .filter_map(|l| rates.get(*l).map(|r| (*l, *r)))
        .collect();
    let ok = ordered.windows(2).all(|w| w[0].1 >= MIN_FALL * w[1].1);
    if ok {
        return Ok(());
    }
    let read: Vec<String> = ordered
        .iter()
        .map(|(l, r)| format!("{l} {} GB/s", super::sig3(r / 1e9)))
        .collect();
    Err(format!(
        "its rates ({}) do not fall from each level to the next by at least {:.0}%, so the probe was held back by something other than its loads",
        read.join(", "),
        100.0 * (MIN_FALL - 1.0)
    ))
}

/// Why a window is refused: "other processes used X% of a core during its W s (the limit is
/// L%)".
pub fn busy(other_share: f64, window_s: f64, threshold: f64) -> String {
    format!(
        "other processes used {:.1}% of a core during its {:.1} s (the limit is {:.1}%)",
        100.0 * other_share,
        window_s,
        100.0 * threshold
    )
}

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
    /// Why a quiet probe's rates were not kept ([`falls`]); absent when they were, or when
    /// the probe was refused as not quiet.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rejected: Option<String>,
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
    /// when it was quiet and they fall from level to level ([`falls`]; otherwise the reason is
    /// kept instead).
    pub fn judged(
        sitting: Sitting,
        rates: &[(&str, f64, f64)],
        window_s: f64,
        other_share: f64,
    ) -> Probe {
        let quiet = is_quiet(other_share);
        let read: BTreeMap<String, f64> =
            rates.iter().map(|(l, _, r)| (l.to_string(), *r)).collect();
        let rejected = if quiet { falls(&read).err() } else { None };
        let keep = quiet && rejected.is_none();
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
            bytes_per_s: if keep { read } else { BTreeMap::new() },
            rejected,
        }
    }

    /// The measured read bandwidths by level, bytes per second: only from a quiet probe that
    /// has a rate for every level it probed, falling from level to level ([`falls`]).
    pub fn bandwidths(&self) -> Option<&BTreeMap<String, f64>> {
        let whole = !self.array_bytes.is_empty()
            && self
                .array_bytes
                .keys()
                .all(|l| self.bytes_per_s.get(l).is_some_and(|r| *r > 0.0));
        let believed = self.rejected.is_none() && falls(&self.bytes_per_s).is_ok();
        (self.quiet && is_quiet(self.other_share) && whole && believed).then_some(&self.bytes_per_s)
    }

    /// Why the probe gives no figures, for the reader; `None` when it gives them.
    pub fn refusal(&self) -> Option<String> {
        if self.bandwidths().is_some() {
            return None;
        }
        if let Some(why) = &self.rejected {
            return Some(why.clone());
        }
        Some(if !self.quiet || !is_quiet(self.other_share) {
            busy(self.other_share, self.window_s, self.threshold)
        } else if let Err(why) = falls(&self.bytes_per_s) {
            why
        } else {
            "it did not measure every level it probed".to_string()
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

    /// A quiet probe whose rates do not fall from L1 to L2 to L3 to memory, each by at least
    /// ten percent, is recorded as not measured, its reason naming what it read (last
    /// session's broken probe: L1 47.6, L2 47.0, L3 40.1, memory 15.6 GB/s); one whose L3
    /// reads faster than its L2 likewise; a file carrying such rates as kept is not believed.
    /// Rates that fall by more than that pass.
    #[test]
    fn a_probe_whose_rates_do_not_fall_level_by_level_is_not_measured() {
        let rates = |r: [f64; 4]| -> Vec<(&'static str, f64, f64)> {
            LEVELS
                .iter()
                .zip(r)
                .map(|(l, g)| (*l, 1024.0, g * 1e9))
                .collect()
        };
        let broken = Probe::judged(sitting(), &rates([47.6, 47.0, 40.1, 15.6]), 2.0, 0.0046);
        assert!(broken.quiet && broken.bytes_per_s.is_empty() && broken.bandwidths().is_none());
        let why = broken.refusal().unwrap();
        assert!(
            why.contains("L1 47.6 GB/s, L2 47.0 GB/s, L3 40.1 GB/s, memory 15.6 GB/s")
                && why.contains("by at least 10%"),
            "{why}"
        );
        assert_eq!(broken.rejected.as_deref(), Some(why.as_str()));
        let json = serde_json::to_string(&broken).unwrap();
        assert_eq!(serde_json::from_str::<Probe>(&json).unwrap(), broken);
        let inverted = Probe::judged(sitting(), &rates([195.0, 33.0, 73.0, 10.1]), 2.0, 0.0);
        assert!(inverted.bandwidths().is_none() && inverted.rejected.is_some());
        let good = Probe::judged(sitting(), &rates([195.2, 73.0, 33.1, 10.1]), 2.0, 0.0);
        assert!(good.rejected.is_none() && good.refusal().is_none());
        assert_eq!(good.bandwidths().unwrap()["L2"], 73e9);
        let mut forged = good.clone();
        forged.bytes_per_s.insert("L2".into(), 190e9);
        assert!(forged.bandwidths().is_none());
        assert!(forged.refusal().unwrap().contains("do not fall"));
        assert!(falls(&[("L1".to_string(), 112.0), ("L2".to_string(), 100.0)].into()).is_ok());
        assert!(falls(&[("L1".to_string(), 108.0), ("L2".to_string(), 100.0)].into()).is_err());
        // A loaded probe is refused for its load, and its rates are not judged.
        let loaded = Probe::judged(sitting(), &rates([47.6, 47.0, 40.1, 15.6]), 2.0, 0.3);
        assert!(loaded.rejected.is_none() && loaded.refusal().unwrap().contains("30.0%"));
    }
}
