//! Sharded and resumable runs (`rlbook run --shard`, `rlbook merge`, `rlbook run --resume`):
//! the merged or resumed results are byte for byte those of one uninterrupted run, and a merge
//! of shards that do not make one experiment is refused, naming what is wrong, with nothing
//! written.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// The binary under test (`RLBOOK_TEST_BIN` runs these against another, e.g. an older one).
fn bin() -> PathBuf {
    super::ownership::bin()
}

fn rlbook(args: &[&str]) -> Output {
    Command::new(bin()).args(args).output().unwrap()
}

fn ok(args: &[&str]) -> Output {
    let out = rlbook(args);
    assert!(
        out.status.success(),
        "rlbook {args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

fn refused(args: &[&str]) -> String {
    let out = rlbook(args);
    assert!(!out.status.success(), "rlbook {args:?} succeeded");
    String::from_utf8(out.stderr).unwrap()
}

/// Every file under `dir`, by relative path, with its bytes.
fn tree(dir: &Path) -> BTreeMap<PathBuf, Vec<u8>> {
    fn walk(root: &Path, dir: &Path, into: &mut BTreeMap<PathBuf, Vec<u8>>) {
        for e in std::fs::read_dir(dir).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                walk(root, &p, into);
            } else {
                into.insert(
                    p.strip_prefix(root).unwrap().to_path_buf(),
                    std::fs::read(&p).unwrap(),
                );
            }
        }
    }
    let mut t = BTreeMap::new();
    walk(dir, dir, &mut t);
    t
}

/// Asserts that the two trees hold the same files with the same bytes, naming the first that
/// differs.
fn assert_same_tree(a: &Path, b: &Path) {
    let (ta, tb) = (tree(a), tree(b));
    assert_eq!(
        ta.keys().collect::<Vec<_>>(),
        tb.keys().collect::<Vec<_>>(),
        "{} and {} hold different files",
        a.display(),
        b.display()
    );
    for (name, bytes) in &ta {
        assert!(bytes == &tb[name], "{} differs", name.display());
    }
    assert!(
        ta.len() > 5,
        "{} holds only {} files",
        a.display(),
        ta.len()
    );
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

const ID: &str = "13.6.3";

/// Runs the four shards of 13.6.3 at 7 seeds (base seed 3) into `root/s0` ... `root/s3`.
fn four_shards(root: &Path) -> Vec<PathBuf> {
    (0..4)
        .map(|k| {
            let d = root.join(format!("s{k}"));
            ok(&[
                "run",
                ID,
                "--seeds",
                "7",
                "--seed",
                "3",
                "--shard",
                &format!("{k}/4"),
                "--out",
                s(&d),
            ]);
            d
        })
        .collect()
}

fn merge(dirs: &[&Path], out: &Path) -> Output {
    let mut args = vec!["merge"];
    args.extend(dirs.iter().map(|d| s(d)));
    args.extend(["--out", s(out)]);
    rlbook(&args)
}

/// Edits one field of a shard's manifest, as a shard of another build would have it.
fn edit_manifest(dir: &Path, edit: impl FnOnce(&mut serde_json::Value)) {
    let path = dir.join(format!("{ID}.runs/shard.json"));
    let mut m: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
    edit(&mut m);
    std::fs::write(&path, serde_json::to_string_pretty(&m).unwrap()).unwrap();
}

#[test]
fn four_shards_merged_are_the_bytes_of_one_run() {
    let root = tempfile::tempdir().unwrap();
    let single = root.path().join("single");
    ok(&[
        "run",
        ID,
        "--seeds",
        "7",
        "--seed",
        "3",
        "--out",
        s(&single),
    ]);
    let shards = four_shards(root.path());
    // Each shard holds its slice and no results.
    for d in &shards {
        assert!(d.join(format!("{ID}.runs/shard.json")).is_file());
        assert!(d.join(format!("{ID}.runs/config.json")).is_file());
        assert!(!d.join(ID).exists());
    }
    let merged = root.path().join("merged");
    let dirs: Vec<&Path> = shards.iter().map(PathBuf::as_path).collect();
    let out = merge(&dirs, &merged);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert_same_tree(&single, &merged);
    // The order the shards are named in does not matter.
    let again = root.path().join("again");
    let reversed: Vec<&Path> = dirs.iter().rev().copied().collect();
    assert!(merge(&reversed, &again).status.success());
    assert_same_tree(&single, &again);
}

#[test]
fn a_merge_refuses_shards_that_are_not_one_experiment_and_writes_nothing() {
    let root = tempfile::tempdir().unwrap();
    let shards = four_shards(root.path());
    let d: Vec<&Path> = shards.iter().map(PathBuf::as_path).collect();
    let out = root.path().join("out");
    let refuse = |dirs: &[&Path], names: &[&str]| {
        let o = merge(dirs, &out);
        assert!(!o.status.success());
        let err = String::from_utf8(o.stderr).unwrap();
        for n in names {
            assert!(err.contains(n), "`{n}` not in: {err}");
        }
        assert!(!out.exists(), "a refused merge wrote {}", out.display());
    };
    // Missing seeds: shard 2 of 4 holds q_learning's first seeds (7 seeds, 14 runs).
    refuse(
        &[d[0], d[1], d[3]],
        &["missing seeds", "q_learning seed indices 0-2"],
    );
    // Overlapping seeds: the same shard twice.
    refuse(
        &[d[0], d[1], d[1], d[2], d[3]],
        &["overlapping seeds", "sarsa seed indices 3-6"],
    );
    // Another config: a shard of an 8-seed run.
    let other = root.path().join("other");
    ok(&[
        "run",
        ID,
        "--seeds",
        "8",
        "--seed",
        "3",
        "--shard",
        "3/4",
        "--out",
        s(&other),
    ]);
    refuse(
        &[d[0], d[1], d[2], &other],
        &["different configs", "seeds: 7 vs 8"],
    );
    // Another base seed.
    let base = root.path().join("base");
    ok(&[
        "run",
        ID,
        "--seeds",
        "7",
        "--seed",
        "4",
        "--shard",
        "3/4",
        "--out",
        s(&base),
    ]);
    refuse(
        &[d[0], d[1], d[2], &base],
        &["different base seeds", "3", "4"],
    );
    // Another commit, other build flags.
    let copy = root.path().join("copy");
    copy_tree(d[3], &copy);
    edit_manifest(&copy, |m| m["build"]["commit"] = "0123abc".into());
    refuse(
        &[d[0], d[1], d[2], &copy],
        &["different commits", "0123abc"],
    );
    edit_manifest(&copy, |m| {
        m["build"] = serde_json::from_str::<serde_json::Value>(
            &std::fs::read_to_string(d[0].join(format!("{ID}.runs/shard.json"))).unwrap(),
        )
        .unwrap()["build"]
            .clone();
        m["build"]["flags"][0] = "profile=release".into();
    });
    refuse(
        &[d[0], d[1], d[2], &copy],
        &["different build flags", "profile=release"],
    );
    // A directory with no shard in it.
    let empty = root.path().join("empty");
    std::fs::create_dir(&empty).unwrap();
    refuse(&[d[0], &empty], &["holds no shards", "empty"]);
}

fn copy_tree(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for e in std::fs::read_dir(from).unwrap() {
        let p = e.unwrap().path();
        let dest = to.join(p.file_name().unwrap());
        if p.is_dir() {
            copy_tree(&p, &dest);
        } else {
            std::fs::copy(&p, &dest).unwrap();
        }
    }
}

#[test]
fn a_section_off_the_contract_refuses_shards_and_resumes_by_name() {
    let out = tempfile::tempdir().unwrap();
    for flag in [&["--shard", "0/2"][..], &["--resume"][..]] {
        let mut args = vec!["run", "13.5", "--out", s(out.path())];
        args.extend(flag);
        let err = refused(&args);
        assert!(
            err.contains("13.5 is not on the section contract") && err.contains(ID),
            "{err}"
        );
    }
    assert_eq!(std::fs::read_dir(out.path()).unwrap().count(), 0);
    let err = refused(&["run", ID, "--shard", "4/4", "--out", s(out.path())]);
    assert!(err.contains("shard 4 of 4"), "{err}");
}

/// The whole run files kept in `store`'s runs directory (every one must parse: a run file is
/// written whole or not at all).
fn kept_runs(store: &Path) -> usize {
    let Ok(entries) = std::fs::read_dir(store.join("runs")) else {
        return 0;
    };
    let mut n = 0;
    for e in entries {
        let p = e.unwrap().path();
        let name = p.file_name().unwrap().to_str().unwrap().to_string();
        if name.starts_with('.') {
            continue;
        }
        // A file seen between its rename and the listing is whole; a temporary one is hidden.
        if let Ok(text) = std::fs::read_to_string(&p) {
            serde_json::from_str::<serde_json::Value>(&text)
                .unwrap_or_else(|e| panic!("{name} is not whole: {e}"));
            n += 1;
        }
    }
    n
}

/// The resumable section of the tests below (Taxi: 40 runs at 20 seeds).
const TAXI: &str = "13.6.4";

/// The uninterrupted run, at `root/whole`, that each resumed run must end equal to.
fn taxi_whole(root: &Path) -> PathBuf {
    let whole = root.join("whole");
    ok(&["run", TAXI, "--seeds", "20", "--out", s(&whole)]);
    whole
}

/// Waits until `child` has kept at least `at` runs in `store`; fails if it ends first or
/// makes no progress for five minutes.
fn wait_until_kept(child: &mut std::process::Child, store: &Path, at: usize) {
    let started = std::time::Instant::now();
    while kept_runs(store) < at {
        assert!(
            child.try_wait().unwrap().is_none(),
            "the run ended before {at} runs were kept"
        );
        assert!(started.elapsed().as_secs() < 300, "no progress");
        std::thread::sleep(std::time::Duration::from_millis(1));
    }
}

/// Resumes the stopped run at `out` to its end: it says it kept `kept` runs from before, and
/// its results are the bytes of `whole`. Returns what it said.
fn resume_to_the_end(out: &Path, whole: &Path, kept: usize) -> String {
    let args = taxi_resume(out);
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    let said = String::from_utf8(ok(&args).stdout).unwrap();
    assert!(
        said.contains(&format!("({kept} kept from before")),
        "{said}"
    );
    assert_same_tree(whole, out);
    said
}

#[test]
fn a_resumed_run_killed_at_several_points_writes_the_bytes_of_an_uninterrupted_one() {
    let root = tempfile::tempdir().unwrap();
    let whole = taxi_whole(root.path());
    let out = root.path().join("resumed");
    let store = out.join(format!("{TAXI}.runs"));
    // Killed (SIGKILL) once at least 2, 12 and 25 of the 40 runs are kept: each time the
    // records already kept stay whole and are not lost.
    let mut before = 0;
    for at in [2, 12, 25] {
        let mut child = Command::new(bin())
            .args(taxi_resume(&out))
            .stdout(std::process::Stdio::null())
            .stderr(std::process::Stdio::null())
            .spawn()
            .unwrap();
        wait_until_kept(&mut child, &store, at);
        assert!(
            child.try_wait().unwrap().is_none(),
            "finished before the kill"
        );
        child.kill().unwrap();
        child.wait().unwrap();
        let now = kept_runs(&store);
        assert!(
            now >= before && now < 40,
            "{now} runs kept after a kill at {at}"
        );
        before = now;
        assert!(!out.join(TAXI).exists(), "a killed run wrote results");
    }
    let said = resume_to_the_end(&out, &whole, before);
    assert!(
        said.contains(&format!("40 of 40 runs done ({before} kept from before")),
        "{said}"
    );
    assert!(
        !store.exists(),
        "the records were not removed after the results were written"
    );
}

/// `rlbook run <ID> --seeds 2 --set episodes=60 --out <out>`, which must succeed.
fn run_at_60_episodes(out: &Path) {
    ok(&[
        "run",
        ID,
        "--seeds",
        "2",
        "--set",
        "episodes=60",
        "--out",
        s(out),
    ]);
}

#[test]
fn a_setting_from_the_command_line_is_typed_recorded_and_refused_where_it_must_be() {
    let root = tempfile::tempdir().unwrap();
    let out = root.path().join("set");
    run_at_60_episodes(&out);
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join(ID).join("summary.json")).unwrap())
            .unwrap();
    assert_eq!(summary["scalars"]["config"]["episodes"], 60);
    let other = root.path().join("other");
    for bad in ["nope=1", "episodes=many"] {
        let err = refused(&["run", ID, "--set", bad, "--out", s(&other)]);
        assert!(
            err.contains("valid fields") && err.contains("episodes"),
            "{err}"
        );
    }
    let err = refused(&["run", ID, "--set", "episodes=60", "--out", "results"]);
    assert!(err.contains("committed results directory"), "{err}");
    let err = refused(&["run", "13.5", "--set", "x=1", "--out", s(&other)]);
    assert!(err.contains("13.5 is not on the section contract"), "{err}");
}

#[test]
fn a_sweep_runs_each_setting_into_its_own_directory_and_its_shards_merge_to_its_bytes() {
    let root = tempfile::tempdir().unwrap();
    let sweep = ["--seeds", "3", "--seed", "2", "--set", "episodes=40,60"];
    let run = |out: &Path, extra: &[&str]| {
        let mut args = vec!["run", ID];
        args.extend(sweep);
        args.extend(extra);
        args.extend(["--out", s(out)]);
        ok(&args);
    };
    let single = root.path().join("single");
    run(&single, &[]);
    // Each setting's directory holds what a run of that one setting writes.
    for episodes in ["40", "60"] {
        let alone = root.path().join(format!("alone-{episodes}"));
        let set = format!("episodes={episodes}");
        ok(&[
            "run",
            ID,
            "--seeds",
            "3",
            "--seed",
            "2",
            "--set",
            &set,
            "--out",
            s(&alone),
        ]);
        assert_same_tree(&alone, &single.join(&set));
    }
    assert_eq!(
        std::fs::read_dir(&single).unwrap().count(),
        2,
        "a sweep of two settings writes two directories"
    );
    // Three tasks, each its slice of every setting, merged: the sweep's bytes, setting by
    // setting.
    let tasks: Vec<PathBuf> = (0..3)
        .map(|k| {
            let d = root.path().join(format!("task{k}"));
            run(&d, &["--shard", &format!("{k}/3")]);
            d
        })
        .collect();
    let t: Vec<&Path> = tasks.iter().map(PathBuf::as_path).collect();
    let merged = root.path().join("merged");
    let out = merge(&t, &merged);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert_same_tree(&single, &merged);
    // A task that lost one setting's runs: the merge names the setting and its missing seeds,
    // and writes no setting.
    std::fs::remove_dir_all(tasks[1].join("episodes=60")).unwrap();
    let refused_out = root.path().join("refused");
    let out = merge(&t, &refused_out);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("setting episodes=60") && err.contains("missing seeds"),
        "{err}"
    );
    assert!(!refused_out.exists(), "a refused merge wrote {err}");
    let err = refused(&["run", ID, "--set", "episodes=40,60", "--out", "results"]);
    assert!(err.contains("committed results directory"), "{err}");
}

#[test]
fn check_reruns_a_directory_written_with_settings_at_those_settings() {
    let root = tempfile::tempdir().unwrap();
    let dir = root.path().join("set");
    run_at_60_episodes(&dir);
    // Claims may not hold at two seeds of 60 episodes; what matters is that the rerun writes
    // the same files, which it does only at the recorded episodes.
    let out = rlbook(&["check", "--results", s(&dir), ID]);
    let said = String::from_utf8_lossy(&out.stdout);
    assert!(
        said.contains("check: 0 differences") || said.contains("match"),
        "{said}"
    );
}

#[test]
fn a_sweep_with_a_bad_value_in_any_setting_is_refused_before_anything_runs_or_is_written() {
    let root = tempfile::tempdir().unwrap();
    let out = root.path().join("sweep");
    let bad: [&[&str]; 3] = [
        // The second setting of a sweep.
        &["--set", "episodes=60,many"],
        // The second field's second value.
        &["--set", "episodes=40,60", "--set", "alpha=0.1,fast"],
        // The same, each task running its slice of every setting.
        &["--set", "episodes=60,many", "--shard", "0/2"],
    ];
    for flags in bad {
        let mut args = vec!["run", ID, "--seeds", "2", "--out", s(&out)];
        args.extend(flags);
        let err = refused(&args);
        assert!(
            err.contains("nothing was run") && err.contains("valid fields"),
            "{flags:?}: {err}"
        );
        assert!(
            err.contains("episodes=many") || err.contains("alpha=fast"),
            "{flags:?}: the refusal does not name the setting: {err}"
        );
        assert!(
            !out.exists(),
            "{flags:?}: a refused sweep wrote {}",
            out.display()
        );
    }
}

/// `rlbook run 13.6.4 --seeds 20 --resume --out <out>`, the resumable run of the tests below.
fn taxi_resume(out: &Path) -> Vec<String> {
    ["run", "13.6.4", "--seeds", "20", "--resume", "--out"]
        .iter()
        .map(|a| a.to_string())
        .chain([s(out).to_string()])
        .collect()
}

#[test]
fn a_resumed_run_stopped_by_sigint_or_a_full_disk_keeps_whole_records_and_ends_the_same() {
    use std::os::unix::process::CommandExt;
    let root = tempfile::tempdir().unwrap();
    let whole = taxi_whole(root.path());

    // SIGINT (Ctrl-C) once at least 10 of the 40 runs are kept.
    let out = root.path().join("interrupted");
    let store = out.join(format!("{TAXI}.runs"));
    let mut cmd = Command::new(bin());
    cmd.args(taxi_resume(&out))
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null());
    // A shell without job control starts its background jobs with SIGINT ignored, and the
    // child would inherit that.
    unsafe {
        cmd.pre_exec(|| {
            libc::signal(libc::SIGINT, libc::SIG_DFL);
            Ok(())
        });
    }
    let mut child = cmd.spawn().unwrap();
    wait_until_kept(&mut child, &store, 10);
    assert_eq!(unsafe { libc::kill(child.id() as i32, libc::SIGINT) }, 0);
    let status = child.wait().unwrap();
    assert!(!status.success(), "the interrupted run succeeded");
    let kept = kept_runs(&store);
    assert!((10..40).contains(&kept), "{kept} runs kept after SIGINT");
    assert!(!out.join(TAXI).exists(), "an interrupted run wrote results");
    resume_to_the_end(&out, &whole, kept);

    // A full disk: two writes part way through the runs fail with ENOSPC (the error itself,
    // written later, reaches stderr).
    if !super::crash_safety::strace_available() {
        return;
    }
    let out = root.path().join("full");
    let store = out.join(format!("{TAXI}.runs"));
    let o = Command::new("strace")
        .args(["-f", "-qq", "-o", "/dev/null", "-e"])
        .arg("inject=write:error=ENOSPC:when=15..16")
        .arg(bin())
        .args(taxi_resume(&out))
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success(), "a run on a full disk succeeded");
    assert!(err.contains("No space left on device"), "{err}");
    assert!(!err.contains("panicked"), "{err}");
    let kept = kept_runs(&store);
    assert!((1..40).contains(&kept), "{kept} runs kept on a full disk");
    assert!(
        !out.join(TAXI).exists(),
        "a run on a full disk wrote results"
    );
    resume_to_the_end(&out, &whole, kept);
}
