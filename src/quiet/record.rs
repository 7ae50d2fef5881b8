//! One side-by-side round as `tools/peers/results/side_by_side.json` keeps it (under
//! `rounds`, quiet and refused alike), and the loop that runs rounds until enough are quiet or
//! too many were refused.

use super::{MAX_OTHER_SHARE, is_quiet};
use crate::Result;
use serde::{Deserialize, Serialize};

/// One timed process of a round as recorded.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Side {
    /// CPU seconds (user plus system) of the process.
    pub cpu_s: f64,
    /// Wall seconds of the process.
    pub wall_s: f64,
    /// Peak resident memory, KiB.
    pub max_rss_kib: i64,
    /// Seconds the other processes were measured over.
    pub window_s: f64,
    /// Every other process's CPU time over the window, as a share of one core.
    pub other_share: f64,
}

/// One round: rlbook's process, then the Python peer's for the same workload.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Round {
    /// The workload's name (`examples/peer_workload.rs`, `tools/peers/workload.py`).
    pub workload: String,
    /// Both processes ran with the others at or under `threshold`.
    pub quiet: bool,
    /// rlbook's process.
    pub rlbook: Side,
    /// The Python peer's process; absent when rlbook's was already refused (the peer's
    /// minutes would have been spent on a round that cannot count).
    pub python: Option<Side>,
    /// The share of one core the others were allowed ([`MAX_OTHER_SHARE`] when recorded).
    pub threshold: f64,
    /// When (UTC, `YYYY-MM-DD HH:MM`).
    pub date: String,
    /// The processor model (`/proc/cpuinfo`); rounds of different models are never compared.
    pub cpu: String,
    /// Logical cores of the machine.
    pub logical_cores: usize,
    /// The command that ran the batch, from the repository's root.
    pub command: String,
    /// The code rlbook's fused matrix products ran on
    /// ([`crate::nn::kernels::fused_kernel_path`]); absent in rounds recorded before it was
    /// kept, all of which ran [`AVX2_KERNELS`].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub kernels: Option<String>,
}

/// The kernel path of every round recorded before [`Round::kernels`] was kept: each ran on a
/// CPU with FMA3 and AVX2, before the 512-bit tiles existed.
pub const AVX2_KERNELS: &str = "x86-64 FMA3+AVX2";

impl Round {
    /// A round from its measured processes, judged against [`MAX_OTHER_SHARE`].
    pub fn new(
        workload: &str,
        rlbook: Side,
        python: Option<Side>,
        where_when: (&str, &str, usize),
        command: &str,
    ) -> Round {
        let (cpu, date, logical_cores) = where_when;
        Round {
            workload: workload.to_string(),
            quiet: is_quiet(rlbook.other_share) && python.is_some_and(|p| is_quiet(p.other_share)),
            rlbook,
            python,
            threshold: MAX_OTHER_SHARE,
            date: date.to_string(),
            cpu: cpu.to_string(),
            logical_cores,
            command: command.to_string(),
            kernels: None,
        }
    }

    /// The round with the kernel path rlbook's process ran on.
    pub fn on_kernels(self, path: &str) -> Round {
        Round {
            kernels: Some(path.to_string()),
            ..self
        }
    }

    /// What the round's ratio belongs to: the processor, and the kernel path where it is not
    /// [`AVX2_KERNELS`] (the path of every earlier round), since the same processor runs
    /// rlbook's products at another speed on another path.
    pub fn machine(&self) -> String {
        match self.kernels.as_deref() {
            None | Some(AVX2_KERNELS) => self.cpu.clone(),
            Some(path) => format!("{}, {path}", self.cpu),
        }
    }

    /// The Python side's CPU seconds over rlbook's, where both ran.
    pub fn ratio(&self) -> Option<f64> {
        self.python.map(|p| p.cpu_s / self.rlbook.cpu_s)
    }

    /// Why the round was refused, for the user; `None` for a quiet round.
    pub fn refusal(&self) -> Option<String> {
        if self.quiet {
            return None;
        }
        let pct = |s: f64| format!("{:.1}%", 100.0 * s);
        let limit = pct(self.threshold);
        let over = |who: &str, s: &Side| {
            (s.other_share > self.threshold).then(|| {
                format!(
                    "other processes used {} of a core during {who}'s {:.1} s (limit {limit})",
                    pct(s.other_share),
                    s.window_s
                )
            })
        };
        let mut why: Vec<String> = over("rlbook", &self.rlbook).into_iter().collect();
        match &self.python {
            Some(p) => why.extend(over("Python", p)),
            None => why.push("the Python side was not run".into()),
        }
        Some(why.join("; "))
    }
}

/// How a batch of rounds of one workload ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Batch {
    /// Quiet rounds run.
    pub quiet: usize,
    /// Refused rounds run.
    pub refused: usize,
}

impl Batch {
    /// Whether the batch stopped at its refusal limit before reaching its quiet rounds.
    pub fn gave_up(&self, wanted: usize) -> bool {
        self.quiet < wanted
    }
}

/// Runs `round` until `wanted` rounds were quiet or `max_refusals` were refused, whichever
/// comes first, handing every round, quiet or refused, to `keep` as it finishes (so that a
/// batch cut short keeps what it ran). Bounded: at most `wanted + max_refusals` rounds.
pub fn run_batch(
    wanted: usize,
    max_refusals: usize,
    mut round: impl FnMut() -> Result<Round>,
    mut keep: impl FnMut(&Round, &Batch) -> Result<()>,
) -> Result<Batch> {
    let mut b = Batch {
        quiet: 0,
        refused: 0,
    };
    while b.quiet < wanted && b.refused < max_refusals {
        let r = round()?;
        if r.quiet {
            b.quiet += 1;
        } else {
            b.refused += 1;
        }
        keep(&r, &b)?;
    }
    Ok(b)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn measured(cpu_s: f64, other_share: f64) -> Side {
        Side {
            cpu_s,
            wall_s: cpu_s,
            max_rss_kib: 1,
            window_s: 2.0,
            other_share,
        }
    }

    fn round(ours: f64, theirs: Option<f64>, share: f64) -> Round {
        Round::new(
            "13.6.4",
            measured(ours, share),
            theirs.map(|t| measured(t, share)),
            ("AMD EPYC", "2026-12-24 02:30", 2),
            "run it",
        )
    }

    /// A round is quiet only when both processes were; a refusal says whose window was busy
    /// and by how much; a round whose Python side did not run is refused.
    #[test]
    fn a_round_is_quiet_only_when_both_sides_were() {
        let q = round(0.01, Some(4.0), 0.01);
        assert!(q.quiet && q.refusal().is_none());
        assert_eq!(q.ratio(), Some(400.0));
        let r = Round::new(
            "13.6.4",
            measured(0.01, 0.01),
            Some(measured(4.0, 0.4)),
            ("AMD EPYC", "d", 2),
            "c",
        );
        assert!(!r.quiet);
        let why = r.refusal().unwrap();
        assert!(
            why.contains("40.0% of a core during Python's") && !why.contains("rlbook's"),
            "{why}"
        );
        let skipped = round(0.01, None, 0.2);
        assert!(!skipped.quiet && skipped.ratio().is_none());
        assert!(skipped.refusal().unwrap().contains("not run"));
    }

    /// A batch stops at its quiet rounds, or at its refusal limit when the machine stays
    /// busy, and every round reaches `keep`.
    #[test]
    fn a_batch_stops_at_its_quiet_rounds_or_its_refusal_limit() {
        let mut kept = Vec::new();
        let b = run_batch(
            3,
            4,
            || Ok(round(0.01, Some(1.0), 0.5)),
            |r, _| {
                kept.push(r.clone());
                Ok(())
            },
        )
        .unwrap();
        assert_eq!(
            b,
            Batch {
                quiet: 0,
                refused: 4
            }
        );
        assert!(b.gave_up(3) && kept.len() == 4);
        // Quiet, busy, quiet, quiet: three quiet rounds after four.
        let mut shares = [0.0, 0.5, 0.0, 0.0, 0.5].into_iter();
        let b = run_batch(
            3,
            4,
            || Ok(round(0.01, Some(1.0), shares.next().unwrap())),
            |_, _| Ok(()),
        )
        .unwrap();
        assert_eq!(
            b,
            Batch {
                quiet: 3,
                refused: 1
            }
        );
        assert!(!b.gave_up(3));
    }
}
