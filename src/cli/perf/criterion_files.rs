//! The parts of criterion's own output files (`<bench>/new/benchmark.json`, `estimates.json`,
//! `sample.json`, criterion 0.8's layout) that `rlbook perf` reads, as types: a file that lacks
//! one of them fails to parse and names itself.

use serde::{Deserialize, Serialize};

/// criterion's throughput declaration of a benchmark, as criterion writes it into
/// `benchmark.json` (`{"Elements": n}`, `{"Bytes": n}`, ...) and `rlbook perf` copies it into
/// the collected file: what one iteration processes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Throughput {
    /// Bits per iteration.
    Bits(u64),
    /// Bytes per iteration (reported in binary multiples).
    Bytes(u64),
    /// Bytes per iteration (reported in decimal multiples).
    BytesDecimal(u64),
    /// Elements per iteration (steps, FLOPs, states: the benchmark says).
    Elements(u64),
    /// Elements and bytes per iteration.
    ElementsAndBytes {
        /// Elements per iteration.
        elements: u64,
        /// Bytes per iteration.
        bytes: u64,
    },
}

impl Throughput {
    /// The elements per iteration of a plain `Elements` declaration (a benchmark's FLOP count
    /// where it declares one), as the page's reader takes it.
    pub fn elements(self) -> Option<u64> {
        match self {
            Throughput::Elements(n) => Some(n),
            _ => None,
        }
    }
}

/// The parts of criterion's `<bench>/new/benchmark.json` that are read.
#[derive(Debug, Deserialize)]
pub(super) struct BenchmarkJson {
    /// The benchmark's id, `group/function[/value]`.
    pub(super) full_id: String,
    /// Its throughput declaration (null when it makes none).
    #[serde(default)]
    pub(super) throughput: Option<Throughput>,
}

/// The parts of criterion's `<bench>/new/estimates.json` that are read.
#[derive(Debug, Deserialize)]
pub(super) struct EstimatesJson {
    /// The median time per iteration.
    pub(super) median: EstimateJson,
}

/// One of criterion's estimates (ns per iteration) with its confidence interval.
#[derive(Debug, Deserialize)]
pub(super) struct EstimateJson {
    pub(super) point_estimate: f64,
    pub(super) confidence_interval: IntervalJson,
}

/// A confidence interval in criterion's estimates (ns per iteration).
#[derive(Debug, Deserialize)]
pub(super) struct IntervalJson {
    pub(super) lower_bound: f64,
    pub(super) upper_bound: f64,
}

/// criterion's `<bench>/new/sample.json`: each sample's total time (ns) and iteration count.
#[derive(Debug, Deserialize)]
pub(super) struct SampleJson {
    pub(super) iters: Vec<f64>,
    pub(super) times: Vec<f64>,
}
