//! `rlbook run --shard` and `rlbook run --resume`: runs whose records are kept on disk
//! ([`rlbook::section::shard`]), so that a cluster's tasks can each run a slice and a killed run
//! can be started again where it stopped.

use super::out::say;
use anyhow::{Context, Result, bail};
use rlbook::section::shard::{self, Plan, Slice};
use rlbook::section::{Ctx, Reproduction};

/// The sections of `all` whose runs can be kept as records, by id, for a refusal.
pub fn contract_ids(all: &[Reproduction]) -> String {
    all.iter()
        .filter(|r| r.records.is_some())
        .map(|r| r.id)
        .collect::<Vec<_>>()
        .join(", ")
}

/// Refuses, naming it, a section whose runs are not kept as records (`what` is the flag).
pub fn ensure_contract(list: &[&Reproduction], all: &[Reproduction], what: &str) -> Result<()> {
    for r in list {
        if r.records.is_none() {
            bail!(
                "{} is not on the section contract, so it cannot be run with {what} (sections that can: {})",
                r.id,
                contract_ids(all)
            );
        }
    }
    Ok(())
}

/// `NAME=VALUE` pairs of `--set`.
pub fn parse_sets(sets: &[String]) -> Result<Vec<(String, String)>> {
    sets.iter()
        .map(|s| {
            s.split_once('=')
                .map(|(n, v)| (n.trim().to_string(), v.to_string()))
                .with_context(|| format!("--set {s}: expected NAME=VALUE"))
        })
        .collect()
}

/// Refuses `out` when it is the committed results directory: its results are the chapter's
/// settings, and a changed setting belongs in a reader's own directory.
pub fn ensure_not_committed(out: &std::path::Path) -> Result<()> {
    let committed = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("results");
    let same = out == std::path::Path::new("results")
        || std::fs::canonicalize(out)
            .ok()
            .zip(std::fs::canonicalize(&committed).ok())
            .is_some_and(|(a, b)| a == b);
    if same {
        bail!(
            "--set is refused for the committed results directory {}: give another --out",
            out.display()
        );
    }
    Ok(())
}

/// Shard K of M from the environment a scheduler sets: a Slurm job array's
/// `SLURM_ARRAY_TASK_ID` (less `SLURM_ARRAY_TASK_MIN`, so `--array=1-4` works too) and
/// `SLURM_ARRAY_TASK_COUNT`, or a Kubernetes Indexed Job's `JOB_COMPLETION_INDEX` with the
/// count given (`--shard-count`), which also overrides Slurm's count.
pub fn slice_from_env(count: Option<usize>, env: impl Fn(&str) -> Option<String>) -> Result<Slice> {
    let number = |name: &str| -> Result<Option<usize>> {
        env(name)
            .map(|v| {
                v.trim()
                    .parse::<usize>()
                    .with_context(|| format!("{name}={v} is not a whole number"))
            })
            .transpose()
    };
    if let Some(id) = number("SLURM_ARRAY_TASK_ID")? {
        let min = number("SLURM_ARRAY_TASK_MIN")?.unwrap_or(0);
        let Some(count) = count.or(number("SLURM_ARRAY_TASK_COUNT")?) else {
            bail!(
                "SLURM_ARRAY_TASK_ID is set but SLURM_ARRAY_TASK_COUNT is not (give --shard-count)"
            );
        };
        let index = id.checked_sub(min).with_context(|| {
            format!("SLURM_ARRAY_TASK_ID={id} is below SLURM_ARRAY_TASK_MIN={min}")
        })?;
        return Ok(Slice::new(index, count)?);
    }
    if let Some(index) = number("JOB_COMPLETION_INDEX")? {
        let Some(count) = count else {
            bail!(
                "JOB_COMPLETION_INDEX is set: give the number of shards with --shard-count (the Job's completions)"
            );
        };
        return Ok(Slice::new(index, count)?);
    }
    bail!(
        "--shard-from-env: neither SLURM_ARRAY_TASK_ID (a Slurm job array) nor JOB_COMPLETION_INDEX (a Kubernetes Indexed Job) is set"
    )
}

/// Runs each of `list` as `plan` says (a shard or a resumable run) into `ctx.out`; a resumable
/// run writes its results as `rlbook run` does and then removes the records it kept.
pub fn run(list: &[&Reproduction], ctx: &Ctx, plan: &Plan) -> Result<()> {
    for r in list {
        if matches!(plan, Plan::Resume) {
            rlbook::report::ensure_writable(&ctx.out, r.id)
                .with_context(|| format!("writing results of {}", r.id))?;
        }
    }
    for r in list {
        let records = r.records.expect("ensure_contract was called");
        let ctx = Ctx {
            seeds_asked: Default::default(),
            ..ctx.clone()
        };
        let outcome = records(&ctx, plan).with_context(|| format!("reproduction {}", r.id))?;
        let done = format!(
            "{} of {} runs done ({} kept from before, {} run now)",
            outcome.asked,
            outcome.asked,
            outcome.kept,
            outcome.asked - outcome.kept
        );
        match (plan, outcome.report) {
            (Plan::Shard(s), _) => say!(
                "{:>16}  shard {}/{}: {done} -> {}",
                r.id,
                s.index,
                s.count,
                outcome.store.display()
            ),
            (_, Some(report)) => {
                let report = r
                    .with_derived(report)
                    .with_context(|| format!("reproduction {}", r.id))?;
                let dir = rlbook::report::write(&report, &ctx.out)
                    .with_context(|| format!("writing results of {}", r.id))?;
                shard::remove_store(&outcome.store)?;
                say!("{:>16}  {done} -> {}", r.id, dir.display());
            }
            (_, None) => bail!("{}: the run made no report", r.id),
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn env<'a>(vars: &'a [(&'a str, &'a str)]) -> impl Fn(&str) -> Option<String> + 'a {
        move |k| {
            vars.iter()
                .find(|(n, _)| *n == k)
                .map(|(_, v)| v.to_string())
        }
    }

    #[test]
    fn the_shard_comes_from_slurm_or_an_indexed_job() {
        let s = slice_from_env(
            None,
            env(&[
                ("SLURM_ARRAY_TASK_ID", "2"),
                ("SLURM_ARRAY_TASK_COUNT", "4"),
            ]),
        )
        .unwrap();
        assert_eq!((s.index, s.count), (2, 4));
        let s = slice_from_env(
            None,
            env(&[
                ("SLURM_ARRAY_TASK_ID", "4"),
                ("SLURM_ARRAY_TASK_MIN", "1"),
                ("SLURM_ARRAY_TASK_COUNT", "4"),
            ]),
        )
        .unwrap();
        assert_eq!((s.index, s.count), (3, 4));
        let s = slice_from_env(Some(3), env(&[("JOB_COMPLETION_INDEX", "0")])).unwrap();
        assert_eq!((s.index, s.count), (0, 3));
        let e = slice_from_env(None, env(&[("JOB_COMPLETION_INDEX", "0")])).unwrap_err();
        assert!(e.to_string().contains("--shard-count"), "{e}");
        let e = slice_from_env(None, env(&[])).unwrap_err();
        assert!(e.to_string().contains("SLURM_ARRAY_TASK_ID"), "{e}");
        let e = slice_from_env(Some(2), env(&[("JOB_COMPLETION_INDEX", "2")])).unwrap_err();
        assert!(format!("{e:#}").contains("shard 2 of 2"), "{e:#}");
    }
}
