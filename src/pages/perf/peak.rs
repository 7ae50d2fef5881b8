//! A sitting's FMA peak (`rlbook::nn::peak`) as `results/perf/sections.json` records it: the
//! window of the quiet gate it was timed in (its `fma_peak` field) beside the rate
//! (`fma_peak_flops_per_s`), which is kept only when the window was quiet. A refused peak keeps
//! the date, the share of a core the others used and the window, and gives no figure. A file
//! written before the peak was gated has a rate and no window: of a load nobody measured.

use super::bandwidth::busy;
use crate::quiet::{MAX_OTHER_SHARE, is_quiet};
use serde::{Deserialize, Serialize};

/// The gate's judgement of one sitting's peak.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PeakSitting {
    /// The date of the sitting (UTC, YYYY-MM-DD).
    pub date: String,
    /// The processor model (`/proc/cpuinfo`).
    pub cpu: String,
    /// Trials of the FMA chains; the best was kept.
    pub trials: usize,
    /// The width of the chains, bits: 512 on a CPU with AVX-512F (the width of the kernel's
    /// column tiles there), 256 otherwise and in files written before the field.
    #[serde(default = "bits_256")]
    pub vector_bits: u32,
    /// The seconds the other processes were measured over (the trials, padded).
    pub window_s: f64,
    /// Every other thread's and process's CPU time over the window, as a share of one core.
    pub other_share: f64,
    /// The share the others were allowed (`rlbook::quiet::MAX_OTHER_SHARE` when recorded).
    pub threshold: f64,
    /// Whether the others stayed at or under `threshold`.
    pub quiet: bool,
}

/// A peak as measured: the gate's judgement and the rate it lets through.
#[derive(Debug, Clone, PartialEq)]
pub struct Peak {
    /// The window and its verdict.
    pub sitting: PeakSitting,
    /// The best rate, FLOP/s; `None` when refused.
    pub flops_per_s: Option<f64>,
}

/// The chains' width in a file written before it was recorded.
fn bits_256() -> u32 {
    256
}

impl Peak {
    /// The record of a peak of `rate` FLOP/s (best of `trials` of `vector_bits`-wide chains)
    /// measured on `date` on `cpu` over a window of `window_s` seconds in which the others
    /// used `other_share` of a core: judged against [`MAX_OTHER_SHARE`], the rate kept only
    /// when it was quiet.
    pub fn judged(
        (date, cpu): (&str, &str),
        (trials, vector_bits): (usize, u32),
        rate: f64,
        window_s: f64,
        other_share: f64,
    ) -> Peak {
        let quiet = is_quiet(other_share);
        Peak {
            sitting: PeakSitting {
                date: date.to_string(),
                cpu: cpu.to_string(),
                trials,
                vector_bits,
                window_s,
                other_share,
                threshold: MAX_OTHER_SHARE,
                quiet,
            },
            flops_per_s: quiet.then_some(rate),
        }
    }
}

impl PeakSitting {
    /// Whether the window lets a rate through: marked quiet, and its share within today's
    /// threshold (a file cannot claim quiet over a busy window).
    pub fn passes(&self) -> bool {
        self.quiet && is_quiet(self.other_share)
    }

    /// Why the peak gives no figure, for the reader; `None` when it passed.
    pub fn refusal(&self) -> Option<String> {
        (!self.passes()).then(|| busy(self.other_share, self.window_s, self.threshold))
    }
}

/// The peak a page may quote from a file's `fma_peak_flops_per_s` and `fma_peak`: the rate of
/// a quiet window, or of a file written before the gate (no window); none from a refused one.
pub fn usable(rate: Option<f64>, sitting: Option<&PeakSitting>) -> Option<f64> {
    match sitting {
        Some(s) if !s.passes() => None,
        _ => rate,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A quiet peak keeps its rate; a loaded one keeps the window and the share, no rate, and
    /// says why; a record that claims quiet over a busy share gives no rate either; a file
    /// without a window (before the gate) keeps its rate.
    #[test]
    fn a_loaded_peak_is_recorded_as_refused_without_a_rate() {
        let q = Peak::judged(("2026-12-24", "AMD EPYC"), (50, 256), 1e11, 2.0, 0.01);
        assert!(q.sitting.quiet && q.sitting.refusal().is_none());
        assert_eq!(q.flops_per_s, Some(1e11));
        assert_eq!(usable(q.flops_per_s, Some(&q.sitting)), Some(1e11));
        let r = Peak::judged(("2026-12-24", "AMD EPYC"), (50, 512), 1e11, 2.5, 0.42);
        assert!(!r.sitting.quiet && r.flops_per_s.is_none());
        let why = r.sitting.refusal().unwrap();
        assert!(
            why.contains("42.0% of a core during its 2.5 s (the limit is 5.0%)"),
            "{why}"
        );
        let mut forged = q.sitting.clone();
        forged.other_share = 0.3;
        assert_eq!(usable(Some(1e11), Some(&forged)), None);
        assert_eq!(usable(Some(1e11), None), Some(1e11));
        let json = serde_json::to_string(&r.sitting).unwrap();
        let back: PeakSitting = serde_json::from_str(&json).unwrap();
        assert_eq!(back, r.sitting);
    }
}
