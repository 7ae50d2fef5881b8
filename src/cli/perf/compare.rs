//! `rlbook perf --compare`: the fresh sitting against a recorded one, each benchmark's time
//! divided by its sitting's calibration, with a noise band per benchmark. A headline benchmark
//! fails the comparison only when it is slower by more than its noise band *and* by more than
//! [`THRESHOLD`].

use super::history::{HEADLINE, Record};
use std::fmt::Write as _;

/// The smallest normalised slow-down of a headline benchmark that fails `--compare`, as a
/// fraction. On the 2-core machines this project is measured on, which other jobs share, one
/// benchmark's median moves by tens of percent between sittings of the same code. The
/// comparison is therefore on the fastest sample over the calibration's fastest sample (load
/// only adds time): between two sittings of the same code at a load average of 8 to 9, that
/// moved by at most 6% for eight of the twelve headline benchmarks and by 28% to 69% for the
/// other four, which the noise band from the history then covers. 25% is four times the first
/// figure; a change that makes a kernel 30% slower still shows.
pub const THRESHOLD: f64 = rlbook::pages::perf::COMPARE_THRESHOLD;

/// One benchmark's change between the two sittings.
#[derive(Debug, Clone, PartialEq)]
pub struct Row {
    /// criterion id.
    pub id: String,
    /// Whether it is one of [`HEADLINE`] (only those fail the comparison).
    pub headline: bool,
    /// Raw change of the median, as a fraction (+0.3 = 30% slower).
    pub raw: f64,
    /// Change of the fastest sample divided by the calibration's fastest sample, as a
    /// fraction: what the verdict is on.
    pub change: f64,
    /// Noise band of `change`: the larger of the criterion intervals' combined half-width and
    /// the median step between successive records in the history.
    pub band: f64,
}

impl Row {
    /// Slower beyond both the noise band and `threshold`.
    pub fn slower(&self, threshold: f64) -> bool {
        self.change > self.band && self.change > threshold
    }

    /// Faster beyond both.
    pub fn faster(&self, threshold: f64) -> bool {
        -self.change > self.band && -self.change > threshold
    }
}

/// The comparison of two sittings.
#[derive(Debug, Clone, PartialEq)]
pub struct Comparison {
    /// The baseline's commit (short) and date.
    pub baseline: String,
    /// Change of the calibration's time, as a fraction (how much busier the fresh sitting was).
    pub calibration: f64,
    /// Every benchmark measured in both, headline ones first.
    pub rows: Vec<Row>,
    /// Headline benchmarks the fresh sitting did not measure (or the baseline lacks).
    pub unmeasured: Vec<String>,
    /// The threshold applied.
    pub threshold: f64,
    /// Why the normalised changes say less than usual, if they do (another CPU, say).
    pub caveat: Option<String>,
}

impl Comparison {
    /// Whether any headline benchmark is slower beyond its band and the threshold.
    pub fn failed(&self) -> bool {
        self.rows
            .iter()
            .any(|r| r.headline && r.slower(self.threshold))
    }

    /// The table for the terminal.
    pub fn report(&self) -> String {
        let mut out = String::new();
        let _ = writeln!(
            out,
            "against {}; calibration {:+.1}% (fastest sample of the fused multiply-add chains)",
            self.baseline,
            100.0 * self.calibration
        );
        let _ = writeln!(
            out,
            "{:<44} {:>8} {:>11} {:>8}  verdict",
            "benchmark", "median", "normalised", "noise"
        );
        for r in &self.rows {
            let verdict = if r.slower(self.threshold) {
                if r.headline { "SLOWER" } else { "slower" }
            } else if r.faster(self.threshold) {
                "faster"
            } else {
                "within noise"
            };
            let _ = writeln!(
                out,
                "{:<44} {:>+7.1}% {:>+10.1}% {:>7.1}%  {verdict}",
                if r.headline {
                    format!("* {}", r.id)
                } else {
                    format!("  {}", r.id)
                },
                100.0 * r.raw,
                100.0 * r.change,
                100.0 * r.band,
            );
        }
        if let Some(c) = &self.caveat {
            let _ = writeln!(out, "note: {c}");
        }
        if !self.unmeasured.is_empty() {
            let _ = writeln!(out, "not in both sittings: {}", self.unmeasured.join(", "));
        }
        let _ = writeln!(
            out,
            "median: raw change of criterion's median; normalised: change of the fastest sample over the calibration's\n* headline: fails when slower (normalised) by more than its noise band and {:.0}%",
            100.0 * self.threshold
        );
        if self.failed() {
            let _ = writeln!(
                out,
                "FAIL: a headline benchmark is slower beyond its noise band and the threshold"
            );
        }
        out
    }
}

/// The median of the relative steps `|x[i+1]/x[i] − 1|` of benchmark `id`'s normalised time
/// over the comparable records of `history`, if it has two or more.
fn history_band(history: &[Record], fresh: &Record, id: &str) -> Option<f64> {
    let xs: Vec<f64> = history
        .iter()
        .filter(|r| r.comparable(fresh) && r.measured_unix != fresh.measured_unix)
        .filter_map(|r| r.normalised(id))
        .collect();
    let mut steps: Vec<f64> = xs.windows(2).map(|w| (w[1] / w[0] - 1.0).abs()).collect();
    if steps.is_empty() {
        return None;
    }
    steps.sort_by(f64::total_cmp);
    let m = steps.len() / 2;
    Some(if steps.len() % 2 == 1 {
        steps[m]
    } else {
        (steps[m - 1] + steps[m]) / 2.0
    })
}

/// Sets `fresh` against `base`; `history` supplies each benchmark's spread between records.
pub fn compare(fresh: &Record, base: &Record, history: &[Record], threshold: f64) -> Comparison {
    let cal = |r: &Record| r.calibration.estimate;
    let (cf, cb) = (cal(fresh), cal(base));
    let mut rows = Vec::new();
    let mut unmeasured = Vec::new();
    let headline = |id: &str| HEADLINE.iter().any(|t| t.id == id);
    for t in HEADLINE {
        if !(fresh.benches.contains_key(t.id) && base.benches.contains_key(t.id)) {
            unmeasured.push(t.id.to_string());
        }
    }
    let comparable = fresh.same_calibration(base);
    for (id, f) in &fresh.benches {
        let Some(b) = base.benches.get(id) else {
            continue;
        };
        if fresh.calibration.bench == *id {
            continue;
        }
        let raw = f.median_ns / b.median_ns - 1.0;
        let change = if comparable {
            (f.typical_ns() / cf.typical_ns()) / (b.typical_ns() / cb.typical_ns()) - 1.0
        } else {
            f.typical_ns() / b.typical_ns() - 1.0
        };
        let ci = [f, b, &cf, &cb]
            .iter()
            .map(|e| e.relative_half_width().powi(2))
            .sum::<f64>()
            .sqrt();
        let band = history_band(history, fresh, id).map_or(ci, |h| h.max(ci));
        rows.push(Row {
            id: id.clone(),
            headline: headline(id),
            raw,
            change,
            band,
        });
    }
    // Headline benchmarks first, each group in id order.
    rows.sort_by(|a, b| b.headline.cmp(&a.headline).then(a.id.cmp(&b.id)));
    Comparison {
        baseline: format!("{} ({})", base.short_commit(), base.date),
        calibration: cf.typical_ns() / cb.typical_ns() - 1.0,
        rows,
        unmeasured,
        threshold,
        caveat: if fresh.machine.cpu != base.machine.cpu {
            Some(format!(
                "the baseline ran on {}, this sitting on {}: the changes include the difference between the CPUs",
                base.machine.cpu, fresh.machine.cpu
            ))
        } else if !comparable {
            Some(format!(
                "the sittings have different calibrations ({} and {}): changes are raw",
                base.calibration.bench, fresh.calibration.bench
            ))
        } else {
            None
        },
    }
}

#[cfg(test)]
mod tests {
    use super::super::history::tests::record;
    use super::*;

    const DQN: &str = "dqn_train_step_4_64_64_2/batch_64_adam";
    const PPO: &str = "ppo_update/config_A";

    /// A sitting on a machine twice as busy (calibration and every benchmark take twice as
    /// long) is no regression; the same sitting with the DQN kernel 40% slower on top is.
    #[test]
    fn a_slowed_kernel_is_flagged_and_a_busy_machine_is_not() {
        let base = record(
            "base",
            1_000,
            100.0,
            &[(DQN, 120_000.0), (PPO, 2e8), ("other", 5.0)],
        );
        let busy = record(
            "busy",
            90_000,
            200.0,
            &[(DQN, 240_000.0), (PPO, 4e8), ("other", 50.0)],
        );
        let c = compare(&busy, &base, std::slice::from_ref(&base), THRESHOLD);
        assert!(!c.failed(), "{}", c.report());
        let dqn = c.rows.iter().find(|r| r.id == DQN).unwrap();
        assert!((dqn.raw - 1.0).abs() < 1e-12 && dqn.change.abs() < 1e-12);
        // A non-headline benchmark ten times slower is reported, not failed on.
        assert!(c.report().contains("  other"), "{}", c.report());

        let slowed = record("slow", 90_000, 200.0, &[(DQN, 1.4 * 240_000.0), (PPO, 4e8)]);
        let c = compare(&slowed, &base, std::slice::from_ref(&base), THRESHOLD);
        assert!(c.failed(), "{}", c.report());
        let row = c.rows.iter().find(|r| r.id == DQN).unwrap();
        assert!((row.change - 0.4).abs() < 1e-9);
        assert!(c.report().contains("SLOWER") && c.report().contains("FAIL"));
        assert!(c.rows[0].headline);
    }

    /// Below the threshold, or inside a wide noise band, a slow-down passes.
    #[test]
    fn the_threshold_and_the_band_both_gate() {
        let base = record("a", 1_000, 100.0, &[(DQN, 100.0)]);
        let small = record("b", 90_000, 100.0, &[(DQN, 120.0)]);
        assert!(!compare(&small, &base, &[], THRESHOLD).failed());
        // The history moved by 50% from one record to the next: a 40% change is noise.
        let noisy = [
            record("h1", 10, 100.0, &[(DQN, 100.0)]),
            record("h2", 20, 100.0, &[(DQN, 150.0)]),
        ];
        let slowed = record("c", 90_000, 100.0, &[(DQN, 140.0)]);
        let c = compare(&slowed, &base, &noisy, THRESHOLD);
        assert!(!c.failed(), "{}", c.report());
        assert!((c.rows[0].band - 0.5).abs() < 1e-9);
        assert!(compare(&slowed, &base, &[], THRESHOLD).failed());
        assert!(c.unmeasured.iter().any(|u| u == PPO));
    }
}
