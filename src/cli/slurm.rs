//! `rlbook slurm-task` (internal, for `tools/slurm/submit.sh`): the time and memory one task of
//! a sharded run asks the scheduler for, from what the section's last full-scale run cost
//! (`results/perf/sections.json`), after refusing the run's settings as every task would, so
//! that a bad setting is refused before anything is submitted.

use super::perf::sections::{self, SectionCost};
use anyhow::{Context, Result, bail};
use rlbook::section::shard::Slice;
use rlbook::section::{Ctx, Registry, Scale};
use std::path::Path;

/// What one task asks for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Ask {
    /// Wall minutes (`sbatch --time`).
    pub minutes: u64,
    /// Megabytes of memory (`sbatch --mem`).
    pub megabytes: u64,
}

/// Asked for a section with no recorded cost.
const UNKNOWN: Ask = Ask {
    minutes: 60,
    megabytes: 2048,
};

/// The time asked is this many times the task's share of the measured CPU time: the measuring
/// machine may be faster than a cluster's node, and a task that runs out of time is lost.
const TIME_MARGIN: f64 = 3.0;
/// The least time asked, in minutes: a scheduler's granularity, and room for a cold start.
const MIN_MINUTES: u64 = 10;
/// The least memory asked, in megabytes: the binary and its thread pool.
const MIN_MEGABYTES: u64 = 512;

/// What one of `shards` tasks asks for when the section ran `cost` at its chapter's
/// `default_seeds` seeds per variant and each task runs its slice of `seeds` seeds of each of
/// `settings` settings: the measured CPU seconds per seed (every variant's run of one seed)
/// times the task's seeds, with [`TIME_MARGIN`]; and twice the section's peak heap at its
/// chapter's seeds (which bounds a slice's: runs are folded as they finish) plus 256 MB.
pub fn ask(
    cost: Option<&SectionCost>,
    default_seeds: usize,
    seeds: usize,
    shards: usize,
    settings: usize,
) -> Ask {
    let Some(cost) = cost else {
        return UNKNOWN;
    };
    let per_seed = cost.cpu_s / default_seeds.max(1) as f64;
    let task_seeds = seeds.div_ceil(shards.max(1)) * settings;
    let minutes = (TIME_MARGIN * per_seed * task_seeds as f64 / 60.0).ceil() as u64;
    let megabytes = match cost.peak_heap_bytes.or(cost.peak_rss_bytes) {
        Some(bytes) => (2 * bytes).div_ceil(1 << 20) + 256,
        None => UNKNOWN.megabytes,
    };
    Ask {
        minutes: minutes.max(MIN_MINUTES),
        megabytes: megabytes.max(MIN_MEGABYTES),
    }
}

/// The run a task of `tools/slurm/submit.sh` makes: `rlbook run <id> --seeds N --seed S
/// [--smoke] [--set ...]` split into `shards` shards.
pub struct Task<'a> {
    /// The section.
    pub id: &'a str,
    /// Seeds per variant.
    pub seeds: usize,
    /// The base seed.
    pub seed: u64,
    /// How many tasks.
    pub shards: usize,
    /// The `--set` options, as given.
    pub sets: &'a [String],
    /// Whether the tasks run at smoke scale.
    pub smoke: bool,
}

/// What each task of `task` asks for, with the costs under `results`; refuses, as each task
/// would, a section off the contract, a shard count of 0 and settings its config refuses.
pub fn task_ask(registry: &'static Registry, task: &Task, results: &Path) -> Result<Ask> {
    let r = registry.find(task.id)?;
    super::kept::ensure_contract(&[r], registry.sections, "--shard")?;
    Slice::new(0, task.shards).context("--shards")?;
    let sets = super::kept::parse_sets(task.sets)?;
    let settings = super::sweep::settings(&sets)?;
    let ctx = Ctx {
        seed: task.seed,
        seeds: Some(task.seeds),
        scale: if task.smoke {
            Scale::Smoke
        } else {
            Scale::Full
        },
        ..Ctx::default()
    };
    ctx.check_seeds()?;
    super::sweep::check_all(&[r], &settings, &ctx)?;
    let Some(counts) = r.seed_count else {
        bail!("{} has no seed count", r.id);
    };
    let costs = sections::load(results)?;
    Ok(ask(
        costs.sections.get(r.id),
        (counts.default)()?,
        task.seeds,
        task.shards,
        settings.len(),
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cost(cpu_s: f64, heap: Option<u64>) -> SectionCost {
        SectionCost {
            cpu_s,
            wall_s: cpu_s,
            flops_fused: 0,
            flops_separate: 0,
            peak_rss_bytes: None,
            peak_heap_bytes: heap,
            date: "2026-12-21".into(),
            products: Vec::new(),
            transposed: Vec::new(),
            products_alone: None,
            elements: Default::default(),
        }
    }

    #[test]
    fn a_task_asks_for_its_share_of_the_measured_seconds_per_seed() {
        // 150 CPU-s at 10 seeds: 15 s a seed; 100 seeds in 2 tasks, 50 seeds each: 750 s,
        // three times that is 37.5 minutes. Twice a 200 MB heap, and 256 MB.
        let c = cost(150.0, Some(200 << 20));
        assert_eq!(
            ask(Some(&c), 10, 100, 2, 1),
            Ask {
                minutes: 38,
                megabytes: 656
            }
        );
        // Two settings: twice the seeds; a seed count that does not split evenly rounds up.
        assert_eq!(ask(Some(&c), 10, 101, 2, 2).minutes, 77);
        // The same section measured at 1,000 runs costs a thousandth as much per run.
        assert_eq!(ask(Some(&cost(2.2, None)), 1000, 1000, 2, 1).minutes, 10);
        assert_eq!(
            ask(Some(&cost(2.2, None)), 1000, 1000, 2, 1).megabytes,
            2048
        );
        assert_eq!(ask(None, 10, 100, 2, 1), UNKNOWN);
        assert_eq!(ask(Some(&cost(1.0, Some(1))), 10, 10, 1, 1).megabytes, 512);
    }
}
