//! The roofline bound of a matrix product: the larger of the time its FLOPs need at the fused
//! multiply-add peak and the time its operand bytes need at the read bandwidth of the cache
//! level they live in. A product at batch 1 (a forward pass of one state) does two FLOPs per
//! weight it reads, so it is bound by the bytes; a batched product reuses each weight across
//! the batch and is bound by the FLOPs. The levels' bandwidths are measured once per sitting
//! on arrays sized from the machine's own caches ([`probe_bytes`]); until a quiet sitting has
//! measured them, the page says the bound is not measured. A section's bound adds to its
//! products' bounds the time its counted element-wise work needs at the sitting's measured
//! rate of each kind ([`super::elementwise`]).

use super::bandwidth::Probe;
use super::data::Costs;
use std::collections::BTreeMap;

/// An `m × k` by `k × n` product of f32 matrices.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shape {
    /// Rows of the left operand (the batch).
    pub m: u64,
    /// The shared dimension (inputs).
    pub k: u64,
    /// Columns of the right operand (outputs).
    pub n: u64,
}

impl Shape {
    /// A multiply and an add per term: 2·m·k·n.
    pub fn flops(&self) -> f64 {
        2.0 * (self.m * self.k * self.n) as f64
    }

    /// Bytes of the three operands, each read or written once (f32): 4·(m·k + k·n + m·n).
    pub fn operand_bytes(&self) -> f64 {
        4.0 * (self.m * self.k + self.k * self.n + self.m * self.n) as f64
    }
}

/// The cache levels in order, then main memory.
pub const LEVELS: [&str; 4] = ["L1", "L2", "L3", "memory"];

/// The smallest level of `caches` (bytes of one core's data or unified cache by "L1", "L2",
/// "L3") that holds `bytes`; "memory" when none does.
pub fn home_level(bytes: f64, caches: &BTreeMap<String, f64>) -> &'static str {
    LEVELS[..3]
        .iter()
        .find(|l| caches.get(**l).is_some_and(|c| bytes <= *c))
        .copied()
        .unwrap_or("memory")
}

/// The array each level's read-bandwidth probe sums over: half the level's capacity (so that
/// it stays resident beside the probe's own stack and code), and for memory eight times the
/// last level or 256 MiB, whichever is larger (so that no cache holds it). Levels the machine
/// does not report are left out.
pub fn probe_bytes(caches: &BTreeMap<String, f64>) -> Vec<(&'static str, f64)> {
    let mut out: Vec<(&'static str, f64)> = LEVELS[..3]
        .iter()
        .filter_map(|l| caches.get(*l).map(|c| (*l, c / 2.0)))
        .collect();
    let last = LEVELS[..3]
        .iter()
        .filter_map(|l| caches.get(*l))
        .copied()
        .fold(0.0, f64::max);
    out.push(("memory", (8.0 * last).max(256.0 * 1024.0 * 1024.0)));
    out
}

/// The bound of one product and what sets it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bound {
    /// Seconds its FLOPs need at the peak.
    pub flop_s: f64,
    /// Seconds its operand bytes need at its level's bandwidth.
    pub byte_s: f64,
    /// The level the operands live in.
    pub level: &'static str,
}

impl Bound {
    /// The roofline bound: the larger of the two.
    pub fn seconds(&self) -> f64 {
        self.flop_s.max(self.byte_s)
    }

    /// Whether the bytes, not the FLOPs, set the bound.
    pub fn memory_bound(&self) -> bool {
        self.byte_s > self.flop_s
    }
}

/// The bound of `calls` products of `shape` at `peak` FLOP/s, with `bandwidth` (bytes/s by
/// level name) and `caches` placing the operands; `None` when the operands' level has no
/// measured bandwidth.
pub fn bound(
    shape: Shape,
    calls: f64,
    peak: f64,
    caches: &BTreeMap<String, f64>,
    bandwidth: &BTreeMap<String, f64>,
) -> Option<Bound> {
    let level = home_level(shape.operand_bytes(), caches);
    let bw = *bandwidth.get(level)?;
    Some(Bound {
        flop_s: calls * shape.flops() / peak,
        byte_s: calls * shape.operand_bytes() / bw,
        level,
    })
}

/// A section's bound: the sum of its products' bounds; `None` when one of them has none.
pub fn section_bound(
    products: &[(Shape, f64)],
    peak: f64,
    caches: &BTreeMap<String, f64>,
    bandwidth: &BTreeMap<String, f64>,
) -> Option<f64> {
    products
        .iter()
        .map(|(s, calls)| bound(*s, *calls, peak, caches, bandwidth).map(|b| b.seconds()))
        .sum()
}

/// The most CPU time a deep reproduction may take over its roofline bound and still count as
/// close to what the machine allows: 1.5 times.
pub const TARGET: f64 = 1.5;

/// A section's recorded products (`[m, k, n, calls]`) as shapes with their calls.
pub fn shapes(products: &[[u64; 4]]) -> Vec<(Shape, f64)> {
    products
        .iter()
        .map(|[m, k, n, calls]| {
            (
                Shape {
                    m: *m,
                    k: *k,
                    n: *n,
                },
                *calls as f64,
            )
        })
        .collect()
}

/// One deep reproduction (one with matrix-product FLOPs) against its two bounds on one core.
#[derive(Debug, Clone, PartialEq)]
pub struct DeepRow<'a> {
    /// The reproduction id.
    pub id: &'a str,
    /// Its CPU seconds, on every thread.
    pub cpu_s: f64,
    /// Its FLOPs at the peak, seconds; `None` without a measured peak.
    pub flop_s: Option<f64>,
    /// Its products' roofline bound ([`section_bound`]), seconds; `None` without the peak,
    /// the shapes of its products or a quiet probe's bandwidths.
    pub products_s: Option<f64>,
    /// Its counted element-wise work at the sitting's rates ([`super::elementwise::seconds`]),
    /// seconds; `None` without counts, or without a quiet rate for every counted kind.
    pub elementwise_s: Option<f64>,
    /// Its roofline bound: the two above added; `None` without either.
    pub roofline_s: Option<f64>,
    /// Its products timed alone after its run ([`super::alone`]), seconds of one core; `None`
    /// where they were not timed or the timing was refused.
    pub alone_s: Option<f64>,
}

impl DeepRow<'_> {
    /// Its CPU time over its roofline bound, where it has one.
    pub fn over_roofline(&self) -> Option<f64> {
        self.roofline_s.map(|b| self.cpu_s / b)
    }

    /// Its products timed alone over their roofline bound, where both are measured.
    pub fn alone_over_bound(&self) -> Option<f64> {
        self.alone_s.zip(self.products_s).map(|(a, b)| a / b)
    }

    /// Its CPU time beyond its products timed alone and its element-wise work at its rates:
    /// the work the counts leave out and what the counted work loses inside the loop against
    /// its time alone, where all three are measured.
    pub fn uncounted_s(&self) -> Option<f64> {
        self.alone_s
            .zip(self.elementwise_s)
            .filter(|_| self.roofline_s.is_some())
            .map(|(a, e)| self.cpu_s - a - e)
    }

    /// Of its CPU time beyond its roofline bound, the share its products lose against their
    /// bound even alone (the rest is [`DeepRow::uncounted_s`]), where all are measured.
    pub fn shortfall_share(&self) -> Option<f64> {
        let distance = self.cpu_s - self.roofline_s?;
        Some((self.alone_s? - self.products_s?) / distance)
    }
}

/// Every deep reproduction of `costs`, in id order, with its bounds from the recorded peak,
/// its recorded products and the bandwidths of the recorded probe (placed by the probe's own
/// caches), when that probe was quiet, and its counted element-wise work at the recorded
/// rates, when they were quiet.
pub fn deep_rows(costs: &Costs) -> Vec<DeepRow<'_>> {
    let peak = costs.fma_peak();
    let probe = costs.bandwidth.as_ref();
    let bw = probe.and_then(Probe::bandwidths);
    let rates = costs
        .elementwise
        .as_ref()
        .and_then(super::elementwise::Rates::usable);
    costs
        .sections
        .iter()
        .filter(|(_, s)| s.flops_fused + s.flops_separate > 0)
        .map(|(id, s)| {
            let flops = (s.flops_fused + s.flops_separate) as f64;
            let products_s = match (peak, probe, bw) {
                (Some(p), Some(probe), Some(bw)) if !s.products.is_empty() => {
                    section_bound(&shapes(&s.products), p, &probe.cache_bytes, bw)
                }
                _ => None,
            };
            let elementwise_s = rates
                .filter(|_| !s.elements.is_empty())
                .and_then(|r| super::elementwise::seconds(&s.elements, r));
            DeepRow {
                id,
                cpu_s: s.cpu_s,
                flop_s: peak.map(|p| flops / p),
                products_s,
                elementwise_s,
                roofline_s: products_s.zip(elementwise_s).map(|(a, b)| a + b),
                alone_s: s
                    .products_alone
                    .as_ref()
                    .and_then(super::alone::Alone::usable),
            }
        })
        .collect()
}

/// Bytes as the shortest readable binary unit ("16 KiB").
fn fmt_bytes(b: f64) -> String {
    let (v, unit) = if b >= 1024.0 * 1024.0 * 1024.0 {
        (b / (1024.0 * 1024.0 * 1024.0), "GiB")
    } else if b >= 1024.0 * 1024.0 {
        (b / (1024.0 * 1024.0), "MiB")
    } else if b >= 1024.0 {
        (b / 1024.0, "KiB")
    } else {
        (b, "B")
    };
    // A power-of-two size reads as a whole number ("16 KiB", not "16.0 KiB").
    if v.fract() == 0.0 {
        format!("{v:.0} {unit}")
    } else {
        format!("{} {unit}", super::sig3(v))
    }
}

/// Bytes per second as GB/s, three significant digits.
fn fmt_rate(bytes_per_s: f64) -> String {
    format!("{} GB/s", super::sig3(bytes_per_s / 1e9))
}

/// The page's paragraph on the roofline bound: what it is, the probe sizes this processor's
/// caches give, and the levels' bandwidths where a quiet sitting measured them (`probe`);
/// otherwise that they are not measured (and why, for a refused probe), so that the sections'
/// times stand against their FLOP bound only.
pub fn note(caches: &BTreeMap<String, f64>, probe: Option<&Probe>) -> String {
    let caches = probe.map_or(caches, |p| &p.cache_bytes);
    let sizes: Vec<String> = probe_bytes(caches)
        .into_iter()
        .map(|(l, b)| format!("{l} {}", fmt_bytes(b)))
        .collect();
    let mut md = format!(
        "\n**Memory traffic.** A matrix product cannot run faster than the larger of two times: its FLOPs at the fused multiply-add peak, and its operands' bytes at the read bandwidth of the cache level they fit in (the roofline bound). A forward pass of one state does two FLOPs per weight it reads, so its bytes set the bound; a batched product reuses each weight across the batch, so its FLOPs do. The bound needs the read bandwidth of each level, measured on arrays sized from the processor's caches ({}): one core sums each array with many independent accumulators, pass after pass, best of several trials, in the same sitting as the peak, and only while the rest of the machine stays under a small share of one core.",
        sizes.join(", ")
    );
    match probe.map(|p| (p, p.bandwidths())) {
        Some((p, Some(bw))) => {
            let rates: Vec<String> = LEVELS
                .iter()
                .filter_map(|l| bw.get(*l).map(|r| format!("{l} {}", fmt_rate(*r))))
                .collect();
            md += &format!(
                " Measured on {} ({}), best of {} trials of at least {} ms each, while other processes used {:.1}% of a core: {}.",
                p.date,
                p.cpu,
                p.trials,
                (p.min_trial_s * 1e3).round(),
                100.0 * p.other_share,
                rates.join(", ")
            );
            md += " The first table sets each deep reproduction's CPU time against both bounds on one core; a reproduction whose run predates the counting of its products' shapes or of its element-wise work has no roofline bound until its next full-scale run.";
        }
        Some((p, None)) => {
            md += &format!(
                " The last sitting's probe ({}, {}) was refused: {}. So the bandwidths are not measured, each section's time above stands against its FLOP bound only, and the distance from the roofline bound is not measured.",
                p.date,
                p.cpu,
                p.refusal().unwrap_or_default()
            );
        }
        None => {
            md += " Those bandwidths have not been measured on a quiet machine yet, so each section's time above stands against its FLOP bound only; the distance from the roofline bound is not measured.";
        }
    }
    md + "\n"
}

#[cfg(test)]
mod tests {
    use super::*;

    /// This machine's kind: 32 KiB L1, 512 KiB L2, 32 MiB L3.
    fn caches() -> BTreeMap<String, f64> {
        [("L1", 32768.0), ("L2", 524_288.0), ("L3", 33_554_432.0)]
            .into_iter()
            .map(|(k, v)| (k.to_string(), v))
            .collect()
    }

    fn bandwidths() -> BTreeMap<String, f64> {
        [("L1", 200e9), ("L2", 100e9), ("L3", 50e9), ("memory", 10e9)]
            .into_iter()
            .map(|(k, v)| (k.to_string(), v))
            .collect()
    }

    /// A2C's 256×256 layer at batch 1: 131,072 FLOPs on 264,192 bytes, which live in L2;
    /// at 100 GFLOP/s and 100 GB/s the bytes take twice the FLOPs' time, so they set the bound.
    #[test]
    fn a_batch_of_one_is_bound_by_its_bytes() {
        let s = Shape {
            m: 1,
            k: 256,
            n: 256,
        };
        assert_eq!(s.flops(), 131_072.0);
        assert_eq!(s.operand_bytes(), 264_192.0);
        let b = bound(s, 1.0, 100e9, &caches(), &bandwidths()).unwrap();
        assert_eq!(b.level, "L2");
        assert!((b.flop_s - 1.31072e-6).abs() < 1e-15, "{b:?}");
        assert!((b.byte_s - 2.64192e-6).abs() < 1e-15, "{b:?}");
        assert!(b.memory_bound() && b.seconds() == b.byte_s);
    }

    /// PPO's 128×64×64 product reuses each weight 128 times: its operands (81,920 bytes) live
    /// in L2 and the FLOPs set the bound.
    #[test]
    fn a_batched_product_is_bound_by_its_flops() {
        let s = Shape {
            m: 128,
            k: 64,
            n: 64,
        };
        let b = bound(s, 10.0, 100e9, &caches(), &bandwidths()).unwrap();
        assert_eq!(b.level, "L2");
        assert!(!b.memory_bound());
        assert!((b.seconds() - 10.0 * 1_048_576.0 / 100e9).abs() < 1e-15);
        let sum = section_bound(
            &[
                (s, 10.0),
                (
                    Shape {
                        m: 1,
                        k: 256,
                        n: 256,
                    },
                    1.0,
                ),
            ],
            100e9,
            &caches(),
            &bandwidths(),
        )
        .unwrap();
        assert!((sum - (b.seconds() + 2.64192e-6)).abs() < 1e-15);
    }

    /// Without a measured bandwidth for the operands' level there is no bound, rather than
    /// one from the FLOPs alone.
    #[test]
    fn an_unmeasured_level_gives_no_bound() {
        let mut bw = bandwidths();
        bw.remove("L2");
        assert!(
            bound(
                Shape {
                    m: 1,
                    k: 256,
                    n: 256
                },
                1.0,
                100e9,
                &caches(),
                &bw
            )
            .is_none()
        );
        assert_eq!(home_level(1e9, &caches()), "memory");
        assert_eq!(home_level(100.0, &caches()), "L1");
    }

    /// Each level's probe array is half the level; memory's is beyond every cache.
    #[test]
    fn probe_sizes_follow_the_caches() {
        let p = probe_bytes(&caches());
        assert_eq!(
            p,
            vec![
                ("L1", 16384.0),
                ("L2", 262_144.0),
                ("L3", 16_777_216.0),
                ("memory", 268_435_456.0)
            ]
        );
        assert_eq!(
            probe_bytes(&BTreeMap::new()),
            vec![("memory", 268_435_456.0)]
        );
        let n = note(&caches(), None);
        assert!(
            n.contains("(L1 16 KiB, L2 256 KiB, L3 16 MiB, memory 256 MiB)")
                && n.contains("not measured"),
            "{n}"
        );
    }

    fn probe(other_share: f64) -> Probe {
        let rates: Vec<(&str, f64, f64)> = probe_bytes(&caches())
            .into_iter()
            .zip([2.0e11, 1.0e11, 5.0e10, 1.25e10])
            .map(|((l, b), r)| (l, b, r))
            .collect();
        Probe::judged(
            super::super::bandwidth::Sitting {
                date: "2026-12-24".into(),
                cpu: "AMD EPYC".into(),
                cache_bytes: caches(),
                trials: 5,
                min_trial_s: 0.05,
            },
            &rates,
            2.0,
            other_share,
        )
    }

    /// A quiet probe's rates are on the page with where, when and how; a refused one and
    /// none at all say the bandwidths are not measured, the refused one why, and neither
    /// quotes a rate.
    #[test]
    fn the_note_quotes_only_a_quiet_probe() {
        let q = note(&BTreeMap::new(), Some(&probe(0.01)));
        assert!(
            q.contains("(L1 16 KiB, L2 256 KiB, L3 16 MiB, memory 256 MiB)")
                && q.contains("Measured on 2026-12-24 (AMD EPYC), best of 5 trials of at least 50 ms each, while other processes used 1.0% of a core: L1 200 GB/s, L2 100 GB/s, L3 50.0 GB/s, memory 12.5 GB/s.")
                && !q.contains("not measured"),
            "{q}"
        );
        let r = note(&caches(), Some(&probe(0.3)));
        assert!(
            r.contains("was refused: other processes used 30.0% of a core")
                && r.contains("not measured")
                && !r.contains("GB/s"),
            "{r}"
        );
        let none = note(&caches(), None);
        assert!(
            none.contains("not measured") && !none.contains("GB/s"),
            "{none}"
        );
    }
}
