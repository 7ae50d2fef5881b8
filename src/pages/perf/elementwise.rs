//! A sitting's element-wise rates (`rlbook::cost::rates`) as `results/perf/sections.json`
//! records them (its `elementwise` field): the rate of each kind of element-wise work on one
//! core, kept only when the quiet gate's window around them was quiet, with the window either
//! way. The roofline bound charges each section's counted elements at these rates.

use super::bandwidth::busy;
use crate::quiet::{MAX_OTHER_SHARE, is_quiet};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// The gate's judgement of one sitting's element-wise rates.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Rates {
    /// The date of the sitting (UTC, YYYY-MM-DD).
    pub date: String,
    /// The processor model (`/proc/cpuinfo`).
    pub cpu: String,
    /// Trials of each kind; the best was kept.
    pub trials: usize,
    /// Elements of one pass of the array kinds (`rlbook::cost::rates::ELEMENTS`).
    pub elements: usize,
    /// The seconds the other processes were measured over.
    pub window_s: f64,
    /// Every other thread's and process's CPU time over the window, as a share of one core.
    pub other_share: f64,
    /// The share the others were allowed (`rlbook::quiet::MAX_OTHER_SHARE` when recorded).
    pub threshold: f64,
    /// Whether the others stayed at or under `threshold`.
    pub quiet: bool,
    /// Elements (parameters, environment steps) per second by kind
    /// (`rlbook::cost::Elementwise::name`); empty when refused.
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub elements_per_s: BTreeMap<String, f64>,
}

impl Rates {
    /// The record of `rates` (per second, by kind) measured on `date` on `cpu`, best of
    /// `trials` over passes of `elements`, in a window of `window_s` seconds in which the
    /// others used `other_share` of a core: the rates kept only when it was quiet.
    pub fn judged(
        (date, cpu): (&str, &str),
        (trials, elements): (usize, usize),
        rates: BTreeMap<String, f64>,
        window_s: f64,
        other_share: f64,
    ) -> Rates {
        let quiet = is_quiet(other_share);
        Rates {
            date: date.to_string(),
            cpu: cpu.to_string(),
            trials,
            elements,
            window_s,
            other_share,
            threshold: MAX_OTHER_SHARE,
            quiet,
            elements_per_s: if quiet { rates } else { BTreeMap::new() },
        }
    }

    /// The rates a page may use: those of a quiet window (a file cannot claim quiet over a
    /// busy share); `None` when refused.
    pub fn usable(&self) -> Option<&BTreeMap<String, f64>> {
        (self.quiet && is_quiet(self.other_share) && !self.elements_per_s.is_empty())
            .then_some(&self.elements_per_s)
    }

    /// Why the rates give no figures, for the reader; `None` when they passed.
    pub fn refusal(&self) -> Option<String> {
        self.usable()
            .is_none()
            .then(|| busy(self.other_share, self.window_s, self.threshold))
    }
}

/// The seconds `elements` (counts by kind) need at `rates` (per second by kind); `None` when a
/// counted kind has no rate.
pub fn seconds(elements: &BTreeMap<String, u64>, rates: &BTreeMap<String, f64>) -> Option<f64> {
    elements
        .iter()
        .map(|(kind, n)| rates.get(kind).map(|r| *n as f64 / r))
        .sum()
}

/// What each kind is as the page names it, and what one of its elements is, in
/// [`crate::cost::Elementwise::ALL`]'s order.
const KINDS: [(&str, &str, &str); 11] = [
    ("tanh", "tanh", "per element"),
    ("relu", "ReLU", "per element"),
    ("tanh_grad", "tanh's gradient", "per element"),
    ("relu_grad", "ReLU's gradient", "per element"),
    ("adam", "an Adam step", "per parameter"),
    ("rmsprop", "an RMSprop step", "per parameter"),
    (
        "grad_norm",
        "the gradient-norm clip in one running sum",
        "per parameter",
    ),
    (
        "grad_norm_interleaved",
        "the same in eight interleaved sums",
        "per parameter",
    ),
    ("cartpole_step", "CartPole-v1", "per step"),
    ("mountaincar_step", "MountainCar-v0", "per step"),
    ("pendulum_step", "Pendulum-v1", "per step"),
];

/// The page's paragraph on the element-wise term of the roofline bound: what is counted, at
/// which rates (nanoseconds per element of a quiet sitting), and what is not counted; a
/// refused or missing sitting says the term, and with it the bound, is not measured.
pub fn note(rates: Option<&Rates>) -> String {
    let mut md = String::from(
        "\n**Element-wise work.** Around the products, each deep reproduction counts its element-wise work by kind as it runs: elements through each activation and its gradient, parameters through each optimiser step and each gradient-norm clip, and steps of each environment. The roofline bound charges every counted element at the rate the same code reaches on one core with its operands in the nearest caches, measured in the same sitting as the peak and under the same rule for the rest of the machine: the best of several trials over arrays of",
    );
    match rates.map(|r| (r, r.usable())) {
        Some((r, Some(per_s))) => {
            let each: Vec<String> = KINDS
                .iter()
                .filter_map(|(k, words, per)| {
                    per_s
                        .get(*k)
                        .map(|v| format!("{words} {} ns {per}", super::sig3(1e9 / v)))
                })
                .collect();
            md += &format!(
                " {} elements, each environment stepped in a loop. Measured on {} ({}), best of {} trials, while other processes used {:.1}% of a core: {}.",
                crate::pages::threshold::thousands(r.elements as f64),
                r.date,
                r.cpu,
                r.trials,
                100.0 * r.other_share,
                each.join("; ")
            );
        }
        Some((r, None)) => {
            md += &format!(
                " {} elements. The last sitting's rates ({}, {}) were refused: {}. So the element-wise term, and with it each section's roofline bound, is not measured.",
                crate::pages::threshold::thousands(r.elements as f64),
                r.date,
                r.cpu,
                r.refusal().unwrap_or_default()
            );
        }
        None => {
            md += " a few thousand elements. Those rates have not been measured on a quiet machine yet, so the element-wise term, and with it each section's roofline bound, is not measured.";
        }
    }
    md += " Losses, the policy heads' sampling and log-probabilities, returns and advantages, copies, transposes and the loops' own bookkeeping are not counted, so they stand between a section's time and its bound.\n";
    md
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rates() -> BTreeMap<String, f64> {
        [("adam", 2e9), ("cartpole_step", 2e7)]
            .into_iter()
            .map(|(k, v)| (k.to_string(), v))
            .collect()
    }

    /// Quiet rates are kept and charge each kind at its own rate; loaded ones keep the window
    /// and no rate, and say why; a record that claims quiet over a busy share gives none.
    #[test]
    fn a_loaded_sitting_keeps_no_rates_and_counts_charge_at_their_own_rate() {
        let q = Rates::judged(("2026-12-25", "AMD EPYC"), (10, 16384), rates(), 1.0, 0.01);
        assert!(q.refusal().is_none());
        let counts: BTreeMap<String, u64> = [("adam", 4_000_000_000u64), ("cartpole_step", 20)]
            .into_iter()
            .map(|(k, v)| (k.to_string(), v))
            .collect();
        let s = seconds(&counts, q.usable().unwrap()).unwrap();
        assert!((s - (2.0 + 1e-6)).abs() < 1e-12, "{s}");
        let mut unknown = counts.clone();
        unknown.insert("pendulum_step".into(), 1);
        assert_eq!(seconds(&unknown, q.usable().unwrap()), None);
        let r = Rates::judged(("2026-12-25", "AMD EPYC"), (10, 16384), rates(), 1.0, 0.3);
        assert!(r.usable().is_none() && r.elements_per_s.is_empty());
        assert!(r.refusal().unwrap().contains("30.0% of a core"));
        let mut forged = q.clone();
        forged.other_share = 0.3;
        assert!(forged.usable().is_none());
        let json = serde_json::to_string(&r).unwrap();
        assert!(!json.contains("elements_per_s"), "{json}");
        assert_eq!(serde_json::from_str::<Rates>(&json).unwrap(), r);
    }

    /// Every kind the counters name has words on the page, in the counters' order.
    #[test]
    fn every_counted_kind_is_named_on_the_page() {
        let names: Vec<&str> = crate::cost::Elementwise::ALL
            .iter()
            .map(|k| k.name())
            .collect();
        let page: Vec<&str> = KINDS.iter().map(|(k, _, _)| *k).collect();
        assert_eq!(names, page);
    }

    /// A quiet sitting's rates are quoted as nanoseconds per element with where and when; a
    /// refused one and none at all quote no rate and say the bound is not measured.
    #[test]
    fn the_note_quotes_only_quiet_rates() {
        let q = Rates::judged(("2026-12-25", "AMD EPYC"), (10, 16384), rates(), 1.0, 0.01);
        let n = note(Some(&q));
        assert!(
            n.contains("16,384 elements")
                && n.contains("Measured on 2026-12-25 (AMD EPYC), best of 10 trials")
                && n.contains("an Adam step 0.50 ns per parameter; CartPole-v1 50.0 ns per step.")
                && !n.contains("not measured"),
            "{n}"
        );
        let r = Rates::judged(("2026-12-25", "AMD EPYC"), (10, 16384), rates(), 1.0, 0.3);
        let n = note(Some(&r));
        assert!(
            n.contains("were refused") && n.contains("not measured") && !n.contains(" ns"),
            "{n}"
        );
        let n = note(None);
        assert!(n.contains("not measured") && !n.contains(" ns,"), "{n}");
    }
}
