//! `tools/slurm/submit.sh`: each task of the job array asks for the time and memory of its
//! share of the seeds at the section's recorded cost per seed (`results/perf/sections.json`,
//! measured at the chapter's seed count, whatever the config calls that count), and a setting
//! the section refuses is refused before anything is submitted. These read the script's
//! `--dry-run`, which needs no Slurm; `tools/slurm/ci.sh` runs it on a real cluster.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

/// `submit.sh --dry-run` of `id` at `seeds` seeds in `shards` tasks, working in `work`.
fn dry_run(id: &str, seeds: usize, shards: usize, work: &Path, extra: &[&str]) -> Output {
    Command::new("bash")
        .arg(root().join("tools/slurm/submit.sh"))
        .args(["--id", id, "--seeds", &seeds.to_string()])
        .args(["--shards", &shards.to_string(), "--dry-run", "--bin"])
        .arg(super::ownership::bin())
        .arg("--work")
        .arg(work)
        .args(extra)
        .output()
        .unwrap()
}

/// The number in the `--<name>=N` option of the job array's `sbatch` line.
fn option(out: &Output, name: &str) -> u64 {
    assert!(
        out.status.success(),
        "submit.sh: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8_lossy(&out.stdout);
    let line = text.lines().next().unwrap_or_default();
    let prefix = format!("--{name}=");
    let value = line
        .split_whitespace()
        .find_map(|w| w.strip_prefix(&prefix))
        .unwrap_or_else(|| panic!("no {prefix} in {line}"));
    value.trim_end_matches('M').parse().unwrap()
}

#[test]
fn each_task_asks_for_its_share_of_the_sections_recorded_cost_per_seed() {
    let costs: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(root().join("results/perf/sections.json")).unwrap(),
    )
    .unwrap();
    let tmp = tempfile::tempdir().unwrap();
    let (seeds, shards): (usize, usize) = (1000, 2);
    let mut checked = 0;
    for r in rlbook::reproductions::REGISTRY {
        let Some(counts) = r.seed_count else { continue };
        let cost = &costs["sections"][r.id];
        let per_seed = cost["cpu_s"].as_f64().unwrap() / (counts.default)().unwrap() as f64;
        let task_s = per_seed * seeds.div_ceil(shards) as f64;
        let work: PathBuf = tmp.path().join(r.id);
        let out = dry_run(r.id, seeds, shards, &work, &[]);
        let minutes = option(&out, "time");
        assert!(
            minutes as f64 * 60.0 >= task_s,
            "{}: {minutes} minutes asked for a task of {task_s:.0} CPU-s",
            r.id
        );
        // A few times the task's measured cost at most (or the least a task asks for).
        let most = 10.max((4.0 * task_s / 60.0).ceil() as u64);
        assert!(
            minutes <= most,
            "{}: {minutes} minutes asked for a task of {task_s:.0} CPU-s (at most {most})",
            r.id
        );
        let heap_mb = cost["peak_heap_bytes"].as_u64().unwrap() >> 20;
        assert!(option(&out, "mem") > heap_mb, "{}", r.id);
        checked += 1;
    }
    assert!(checked >= 5, "only {checked} sections are on the contract");
    // A task of a sweep of two settings runs its slice of both.
    let one = option(
        &dry_run("13.7.2", 100, 2, &tmp.path().join("a"), &[]),
        "time",
    );
    let two = option(
        &dry_run(
            "13.7.2",
            100,
            2,
            &tmp.path().join("b"),
            &["--set", "lr=0.001,0.0005"],
        ),
        "time",
    );
    assert!(one > 10 && two.abs_diff(2 * one) <= 1, "{one} and {two}");
}

#[test]
fn a_setting_the_section_refuses_is_refused_before_anything_is_submitted() {
    let tmp = tempfile::tempdir().unwrap();
    let work = tmp.path().join("work");
    for (id, extra, says) in [
        ("13.6.3", &["--set", "episodes=many"][..], "valid fields"),
        (
            "13.6.3",
            &["--set", "episodes=60,many"][..],
            "episodes=many",
        ),
        ("13.6.3", &["--set", "nope=1"][..], "valid fields"),
        ("13.5", &[][..], "not on the section contract"),
    ] {
        let out = dry_run(id, 10, 2, &work, extra);
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success(), "{id} {extra:?} was submitted");
        assert!(err.contains(says), "{id} {extra:?}: {err}");
        assert!(!work.exists(), "{id} {extra:?}: a refused submission wrote");
    }
}
