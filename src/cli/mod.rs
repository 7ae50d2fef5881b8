//! Command-line interface (clap).

mod book;
mod instructions;
mod kept;
mod merge;
mod methods;
pub mod out;
mod perf;
mod recorded;
mod schedule;
mod slurm;
mod summary;
mod sweep;
mod trace;

use anyhow::{Context, Result, bail};
use clap::{Parser, Subcommand};
use out::say;
use rlbook::report::compare::compare_dirs;
use rlbook::section::shard::{Plan, Slice};
use rlbook::section::{Ctx, MAX_BASE_SEED, MAX_SEEDS, Registry, Reproduction, Scale};
use std::path::{Path, PathBuf};
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "rlbook",
    version,
    about = "Seeded reproductions of an RL-foundations chapter"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// List every reproduction id and its title.
    List,
    /// Run the given reproductions and write their results.
    Run {
        /// Reproduction ids, e.g. 13.5.
        #[arg(required = true)]
        ids: Vec<String>,
        /// Results directory.
        #[arg(long, default_value = "results")]
        out: PathBuf,
        /// Number of seeds for multi-seed experiments (default: each reproduction's own; at
        /// most 1000).
        #[arg(long, value_parser = clap::value_parser!(u64).range(1..=MAX_SEEDS as u64))]
        seeds: Option<u64>,
        /// Base seed (at most 2^64 - 1 - 2^32, so that no derived seed wraps around to 0).
        #[arg(long, default_value_t = 0, value_parser = clap::value_parser!(u64).range(..=MAX_BASE_SEED))]
        seed: u64,
        /// Run at the reduced scale of the tests (for comparing machines, not for results).
        #[arg(long, hide = true)]
        smoke: bool,
        /// Exit with status 1 when a claim of a page does not hold on this run's results (the
        /// summary on stderr names them either way).
        #[arg(long)]
        strict: bool,
        /// Run only shard K of M (K from 0 to M - 1) of each reproduction's (variant, seed)
        /// runs, keeping each run's record in <out>/<id>.runs for `rlbook merge` (sections of
        /// the section contract only). A shard started again reuses the runs it kept.
        #[arg(long, value_name = "K/M", conflicts_with = "shard_from_env")]
        shard: Option<String>,
        /// Take the shard from the scheduler's environment: SLURM_ARRAY_TASK_ID and
        /// SLURM_ARRAY_TASK_COUNT (a Slurm job array), or JOB_COMPLETION_INDEX with
        /// --shard-count (a Kubernetes Indexed Job).
        #[arg(long)]
        shard_from_env: bool,
        /// The number of shards, with --shard-from-env.
        #[arg(long, value_name = "M", requires = "shard_from_env")]
        shard_count: Option<usize>,
        /// Keep each finished run's record in <out>/<id>.runs and reuse those already there: a
        /// run started with --resume and killed part way, started again with --resume into the
        /// same directory, runs only the missing seeds and writes the same bytes as an
        /// uninterrupted run (sections of the section contract only).
        #[arg(long, conflicts_with_all = ["shard", "shard_from_env"])]
        resume: bool,
        /// Override one field of each section's config, NAME=VALUE, typed through the config's
        /// schema (an unknown name or a bad value is refused, naming the valid fields) and
        /// recorded in the results' config; repeatable. Refused for the committed results/
        /// directory (sections of the section contract only).
        ///
        /// A sweep: NAME=V1,V2,... runs the section once per value, each into its own
        /// directory <out>/NAME=V1/<id>, <out>/NAME=V2/<id>, ...; several such --set make every
        /// combination, named <out>/A=1,B=x/<id>. Commas inside a JSON list, object or string
        /// do not split: NAME=[1,2] is one value, NAME=[1,2],[3] two. With --shard K/M, each
        /// setting's (variant, seed) runs are split K/M, so every task runs its slice of every
        /// setting into <out>/NAME=V/<id>.runs, and `rlbook merge` of the tasks' directories
        /// writes each setting's directory; --resume resumes each setting.
        #[arg(long, value_name = "NAME=VALUE")]
        set: Vec<String>,
    },
    /// Merge the shards that `rlbook run --shard` wrote into the directories DIR... into the
    /// results one `rlbook run` with the same settings writes, byte for byte. Refuses, writing
    /// nothing, shards of different configs, commits or build flags, overlapping seeds and
    /// missing seeds.
    Merge {
        /// The shards' output directories.
        #[arg(required = true, value_name = "DIR")]
        dirs: Vec<PathBuf>,
        /// Results directory.
        #[arg(long)]
        out: PathBuf,
    },
    /// Run every reproduction at the chapter's scale, write results/, then build the book.
    Regenerate {
        /// Results directory.
        #[arg(long, default_value = "results")]
        out: PathBuf,
        /// Skip building the HTML book.
        #[arg(long)]
        no_book: bool,
    },
    /// Run everything into a temporary directory and compare with results/ (exit 1 on any
    /// difference).
    Check {
        /// The committed results to compare with.
        #[arg(long, default_value = "results")]
        results: PathBuf,
        /// Only these ids (default: all).
        ids: Vec<String>,
    },
    /// Step a Gymnasium port open-loop from a JSON request (file or stdin) and print the
    /// trajectory as JSON.
    Trace {
        /// The request file (`-` or absent: stdin).
        request: Option<PathBuf>,
    },
    /// Build the HTML book from book/ into book/build.
    Book {
        /// The book directory.
        #[arg(long, default_value = "book")]
        dir: PathBuf,
        /// Where to write the HTML (default: book.toml's build-dir, book/build).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Build the book from your own results directory (what `rlbook run --out DIR` or
        /// `rlbook merge --out DIR` wrote; for a sweep, one setting's DIR/NAME=V): every value,
        /// claim, figure, data page and download of a section that DIR holds reads DIR, and the
        /// sections DIR does not hold are shown from the book's own results/ (the build names
        /// both). Needs --out.
        #[arg(long, value_name = "DIR", requires = "out")]
        results: Option<PathBuf>,
    },
    /// Collect criterion's estimates (after `cargo bench`) into results/perf/criterion.json,
    /// append the sitting to results/perf/history.jsonl, and re-derive the performance page's
    /// values, claims and history charts (results/perf/) from them and the peer timings; the
    /// page itself is rendered when the book is built.
    Perf {
        /// criterion's output directory.
        #[arg(long, default_value = "target/criterion")]
        criterion: PathBuf,
        /// Results directory.
        #[arg(long, default_value = "results")]
        results: PathBuf,
        /// The Python peers' timing files.
        #[arg(long, default_value = "tools/peers/results")]
        peers: PathBuf,
        /// Instead of collecting, compare criterion's estimates with the newest record of the
        /// history from this CPU (or the record made at commit REV): each benchmark's fastest
        /// sample divided by the sitting's calibration (the fused multiply-add chains), with a
        /// noise band from criterion's intervals and the history; writes nothing. Exits 1 when a
        /// headline benchmark is slower by more than its noise band and by more than 25%: these
        /// 2-core machines are shared with other jobs, so the same code measured twice moves by
        /// tens of percent in the median and by up to a few percent (some benchmarks far more)
        /// in the normalised fastest sample. The deterministic check is `rlbook instructions`.
        #[arg(long, value_name = "REV", num_args = 0..=1, default_missing_value = "")]
        compare: Option<String>,
    },
    /// Count the instructions of each headline path's fixed small workload under valgrind
    /// (callgrind, --cache-sim=no) and compare with results/perf/instructions.json: exit 1 when
    /// a count rose by more than 2% (counts are exact run to run, so 2% only absorbs
    /// code-layout changes; an extra pass over a workload's data costs far more). A change meant
    /// to cost more re-records the counts with --update in the same commit.
    Instructions {
        /// Re-record the counts instead of comparing with them.
        #[arg(long)]
        update: bool,
        /// Results directory.
        #[arg(long, default_value = "results")]
        results: PathBuf,
        /// Run one workload natively (what valgrind runs; internal).
        #[arg(long, hide = true)]
        workload: Option<String>,
    },
    /// What one task of `tools/slurm/submit.sh` asks the scheduler for (internal): prints the
    /// minutes and megabytes of a task that runs its shard of `rlbook run <ID> --seeds N`, from
    /// the section's recorded cost, after refusing the settings as every task would.
    #[command(hide = true)]
    SlurmTask {
        /// The reproduction id.
        id: String,
        /// Seeds per variant.
        #[arg(long, value_parser = clap::value_parser!(u64).range(1..=MAX_SEEDS as u64))]
        seeds: u64,
        /// Base seed.
        #[arg(long, default_value_t = 0, value_parser = clap::value_parser!(u64).range(..=MAX_BASE_SEED))]
        seed: u64,
        /// The number of tasks.
        #[arg(long)]
        shards: usize,
        /// The tasks' `--set` options.
        #[arg(long, value_name = "NAME=VALUE")]
        set: Vec<String>,
        /// The tasks run at smoke scale.
        #[arg(long)]
        smoke: bool,
        /// The results directory whose perf/sections.json holds the costs.
        #[arg(long, default_value = "results")]
        results: PathBuf,
    },
    /// The book's mdbook preprocessor (book.toml runs it for plain `mdbook build`): expands the
    /// value, claim and chapter tags from results/ and pre-renders the math.
    #[command(hide = true)]
    Preprocess {
        /// `supports <renderer>`, as mdbook asks.
        args: Vec<String>,
    },
    /// Derive the values and claims of the given reproductions (default: all, and `perf`, the
    /// performance page's) again from their committed results, rewrite values.json and
    /// claims.json (for `perf` also its history charts), and report every claim that does not
    /// hold (exit 1 if any).
    Claims {
        /// Results directory.
        #[arg(long, default_value = "results")]
        results: PathBuf,
        /// The Python peers' timing files (for `perf`).
        #[arg(long, default_value = "tools/peers/results")]
        peers: PathBuf,
        /// Only these ids (default: all).
        ids: Vec<String>,
    },
    /// Export a results directory (every CSV) as Parquet files beside the CSVs (needs a build
    /// with `--features polars`).
    Export {
        /// Write Parquet (the only format so far).
        #[arg(long, required = true)]
        parquet: bool,
        /// Results directory.
        #[arg(long, default_value = "results")]
        results: PathBuf,
    },
}

fn run_one(r: &Reproduction, ctx: &Ctx) -> Result<PathBuf> {
    let ctx = &Ctx {
        seeds_asked: Default::default(),
        ..ctx.clone()
    };
    let report = r
        .run_and_derive(ctx)
        .with_context(|| format!("reproduction {}", r.id))?;
    if !ctx.seeds_asked.get() && (ctx.seeds.is_some() || ctx.seed != 0) {
        out::note!(
            "warning: {} is deterministic and uses no seeds: --seeds and --seed do not change it",
            r.id
        );
    }
    let dir = rlbook::report::write(&report, &ctx.out)
        .with_context(|| format!("writing results of {}", r.id))?;
    Ok(dir)
}

fn selected(ids: &[String]) -> Result<Vec<&'static Reproduction>> {
    if ids.is_empty() {
        return Ok(registry().sections.iter().collect());
    }
    ids.iter()
        .map(|id| registry().find(id).map_err(Into::into))
        .collect()
}

/// Each reproduction's expected cost for the start order: its CPU seconds in the last
/// recorded run, else its wall time in `timings.json` (recorded before CPU times were). Only
/// an ordering hint: files that cannot be read are passed over quietly (the commands that
/// write them report such files).
fn expected_costs(results: &Path) -> std::collections::BTreeMap<String, f64> {
    let mut costs: std::collections::BTreeMap<String, f64> =
        methods::read_timings(&results.join(methods::TIMINGS))
            .unwrap_or_default()
            .into_iter()
            .filter_map(|(id, v)| Some((id, v.as_f64()?)))
            .collect();
    if let Ok(c) = perf::sections::load(results) {
        costs.extend(c.sections.into_iter().map(|(id, s)| (id, s.cpu_s)));
    }
    costs
}

/// Runs `list` on one thread pool at once ([`schedule`]), a line per finished reproduction;
/// records the times of a full-scale run with each reproduction's own settings.
fn run_all(list: &[&'static Reproduction], ctx: &Ctx) -> Result<Vec<schedule::Finished>> {
    // A directory or a record file that would be refused at the end is refused before
    // anything trains.
    for r in list {
        rlbook::report::ensure_writable(&ctx.out, r.id)
            .with_context(|| format!("writing results of {}", r.id))?;
    }
    // A run with a setting of its own says nothing about the section's cost at the chapter's.
    let records = ctx.seeds.is_none() && ctx.scale == Scale::Full && ctx.sets.is_empty();
    if records {
        methods::read_timings(&ctx.out.join(methods::TIMINGS))?;
        perf::sections::load(&ctx.out)?;
    }
    let pb = rlbook::progress::bar(list.len() as u64, "reproductions");
    let expected = if list.len() > 1 {
        let own = expected_costs(&ctx.out);
        if own.is_empty() {
            expected_costs(&Ctx::default().out)
        } else {
            own
        }
    } else {
        Default::default()
    };
    // The peak before the run as well as after it, so that the page can say whether the
    // machine's speed held while the run's CPU time was measured (a host's other guests slow
    // a virtual machine's cores without any process of its own showing it).
    let peak_before = if records {
        perf::bandwidth::peak(&perf::today())?
    } else {
        None
    };
    let start = std::time::Instant::now();
    let done = schedule::run_scheduled(list, ctx, &expected, None, run_one, |f| {
        let title = list.iter().find(|r| r.id == f.id).map_or("", |r| r.title);
        let flops = (f.flops_fused + f.flops_separate) as f64;
        let rate = if flops > 0.0 {
            format!(
                " {:>6.1} GFLOP/s",
                flops / f.cpu.as_secs_f64().max(1e-9) / 1e9
            )
        } else {
            String::new()
        };
        let line = format!(
            "{:>16}  {:<60} {:>8.2}s wall {:>8.1}s CPU{rate}  -> {}",
            f.id,
            title,
            f.wall.as_secs_f64(),
            f.cpu.as_secs_f64(),
            f.dir.display()
        );
        pb.suspend(|| say!("{line}"));
        pb.inc(1);
    })?;
    pb.finish_and_clear();
    let wall = start.elapsed();
    let cpu: f64 = done.iter().map(|f| f.cpu.as_secs_f64()).sum();
    if list.len() > 1 {
        say!(
            "{} reproductions in {:.1}s wall, {:.1}s CPU ({:.2} cores busy on average)",
            done.len(),
            wall.as_secs_f64(),
            cpu,
            cpu / wall.as_secs_f64().max(1e-9)
        );
    }
    // Only runs with each reproduction's own settings say something about its cost.
    if records {
        let times: Vec<(&str, f64)> = done.iter().map(|f| (f.id, f.wall.as_secs_f64())).collect();
        methods::record_timings(&ctx.out, &times)?;
        let date = perf::today();
        let suite = (list.len() == registry().sections.len()).then(|| perf::sections::Suite {
            reproductions: list.len(),
            threads: rayon::current_num_threads(),
            wall_s: (wall.as_secs_f64() * 1000.0).round() / 1000.0,
            cpu_s: (cpu * 1000.0).round() / 1000.0,
            peak_rss_bytes: perf::sections::peak_rss_bytes(),
            date: date.clone(),
        });
        let sitting = perf::sections::record(&ctx.out, &done, suite, &date, peak_before.as_ref())?;
        if let Some(p) = sitting.peak {
            match p.sitting.refusal() {
                None => say!("FMA peak measured on a quiet machine (perf/sections.json)"),
                Some(why) => say!("FMA peak refused, recorded without its rate: {why}"),
            }
        }
        if let Some(p) = sitting.probe {
            match p.refusal() {
                None => say!("read bandwidths measured on a quiet machine (perf/sections.json)"),
                Some(why) => say!("read-bandwidth probe refused, recorded without figures: {why}"),
            }
        }
        if let Some(r) = sitting.rates {
            match r.refusal() {
                None => say!("element-wise rates measured on a quiet machine (perf/sections.json)"),
                Some(why) => say!("element-wise rates refused, recorded without figures: {why}"),
            }
        }
        for (id, a) in &sitting.alone {
            match a.refusal() {
                None => {
                    say!("{id}: its products timed alone on a quiet machine (perf/sections.json)")
                }
                Some(why) => say!(
                    "{id}: its products timed alone were refused, recorded without a time: {why}"
                ),
            }
        }
    }
    Ok(done)
}

/// `rlbook run` of `list` with one setting: as `plan` says (a shard or a resumable run), else
/// on the pool with a summary of what changed; returns how many claims do not hold.
fn run_setting(list: &[&'static Reproduction], ctx: &Ctx, plan: Option<&Plan>) -> Result<usize> {
    if let Some(plan) = plan {
        kept::run(list, ctx, plan)?;
        return Ok(0);
    }
    // Read before the run, which may replace them (a run into results/ itself).
    let committed = Ctx::default().out;
    let before: Vec<Option<summary::Snapshot>> = list
        .iter()
        .map(|r| summary::Snapshot::read(&committed, r.id))
        .collect();
    run_all(list, ctx)?;
    let mut failing = 0;
    for (r, old) in list.iter().zip(&before) {
        // What the run just wrote must read back; a failure is an error, not "nothing moved".
        let new = summary::Snapshot::load(&ctx.out, r.id)
            .with_context(|| format!("reading back the results of {}", r.id))?;
        let change = summary::change(r, old.as_ref(), &new);
        failing += change.failing.len();
        summary::tell(&change.lines());
    }
    Ok(failing)
}

fn check(results: &Path, ids: &[String]) -> Result<ExitCode> {
    let list = selected(ids)?;
    if !results.is_dir() {
        bail!(
            "{} is not a directory (run `rlbook regenerate` first)",
            results.display()
        );
    }
    // One generation of the committed side, from the read of the settings each section is
    // rerun with to the comparison with the rerun: a run that replaced a section in between
    // would have its files compared with another run's rerun. Runs into `results` wait.
    let one_generation = rlbook::fsx::ReadLock::acquire(results)?;
    // rlbook's own scratch directory: one left by a check that was interrupted or killed is
    // removed by the next.
    let tmp = rlbook::fsx::Scratch::create(&std::env::temp_dir())
        .context("creating a temporary results directory")?;
    let ctx = Ctx {
        out: tmp.path().to_path_buf(),
        ..Ctx::default()
    };
    // Each section is rerun with the seeds its results record, not the defaults.
    let rerun = |r: &Reproduction, ctx: &Ctx| run_one(r, &recorded::ctx_for(results, r, ctx)?);
    schedule::run_scheduled(&list, &ctx, &expected_costs(results), None, rerun, |f| {
        say!(
            "{:>16}  {:>8.2}s wall {:>8.1}s CPU",
            f.id,
            f.wall.as_secs_f64(),
            f.cpu.as_secs_f64()
        )
    })?;
    let ids: Vec<&str> = list.iter().map(|r| r.id).collect();
    let diffs = compare_dirs(results, tmp.path(), &ids)?;
    let false_claims = failing_claims(results, &ids)?;
    drop(one_generation);
    for f in &false_claims {
        say!("{f}");
    }
    if diffs.is_empty() && false_claims.is_empty() {
        say!(
            "check: {} reproductions match {} exactly",
            ids.len(),
            results.display()
        );
        Ok(ExitCode::SUCCESS)
    } else {
        for d in &diffs {
            say!("{d}");
        }
        say!(
            "check: {} differences and {} claims that do not hold in {}",
            diffs.len(),
            false_claims.len(),
            results.display()
        );
        Ok(ExitCode::FAILURE)
    }
}

/// The id under which `rlbook claims` re-derives the performance page's values and claims.
const PERF_ID: &str = "perf";

/// Rewrites values.json and claims.json of `ids` (and of the performance page, `perf`) from
/// the committed results.
fn claims(results: &Path, peers: &Path, ids: &[String]) -> Result<ExitCode> {
    let mut failing = 0;
    let sections: Vec<String> = ids.iter().filter(|i| *i != PERF_ID).cloned().collect();
    // With only `perf` asked for, no section is; with nothing asked for, all are.
    let reproductions = if ids.is_empty() || !sections.is_empty() {
        selected(&sections)?
    } else {
        Vec::new()
    };
    if ids.is_empty() || ids.len() != sections.len() {
        let lock = perf::lock(results)?;
        let (written, missing) = perf::write_derived(results, peers, &lock)?;
        drop(lock);
        let claims = rlbook::results::load_claims(results, PERF_ID).unwrap_or_default();
        let holding = claims.iter().filter(|c| c.holds).count();
        say!(
            "{:>16}  {} files rewritten, {} of {} claims hold",
            PERF_ID,
            written.len(),
            holding,
            claims.len()
        );
        for m in missing {
            say!("    missing: {m}");
        }
        for c in claims.iter().filter(|c| !c.holds) {
            say!("    does not hold: {} ({}): {}", c.id, c.test, c.text);
            failing += 1;
        }
    }
    for r in reproductions {
        // Held from the read to the write: the values and claims written are derived from the
        // data beside them, never from a run that a concurrent one has since replaced.
        let _one_generation = rlbook::fsx::ReadLock::acquire(results)?;
        let section = rlbook::results::Section::load(results, r.id)?;
        let derived = (r.derive)(&section).with_context(|| format!("deriving {}", r.id))?;
        rlbook::report::write_derived(&derived, &results.join(r.id))?;
        let holding = derived.claims.iter().filter(|c| c.holds).count();
        say!(
            "{:>16}  {} values, {} of {} claims hold",
            r.id,
            derived.values.len(),
            holding,
            derived.claims.len()
        );
        for c in derived.claims.iter().filter(|c| !c.holds) {
            say!("    does not hold: {} ({}): {}", c.id, c.test, c.text);
            failing += 1;
        }
    }
    Ok(if failing == 0 {
        ExitCode::SUCCESS
    } else {
        ExitCode::FAILURE
    })
}

/// The claims under `results` that do not hold, as messages.
fn failing_claims(results: &Path, ids: &[&str]) -> Result<Vec<String>> {
    let mut out = Vec::new();
    for id in ids {
        for c in rlbook::results::load_claims(results, id)? {
            if !c.holds {
                out.push(format!(
                    "claim does not hold: {id} {} ({}): {}",
                    c.id, c.test, c.text
                ));
            }
        }
    }
    Ok(out)
}

#[cfg(feature = "polars")]
fn export(results: &Path) -> Result<()> {
    for p in rlbook::frames::export_parquet(results)? {
        say!("{}", p.display());
    }
    Ok(())
}

#[cfg(not(feature = "polars"))]
fn export(_: &Path) -> Result<()> {
    bail!(
        "`export` needs rlbook built with `--features polars` (for example `cargo run --release --features polars -- export --parquet`)"
    )
}

fn perf_command(
    criterion: &Path,
    results: &Path,
    peers: &Path,
    compare: Option<&str>,
) -> Result<ExitCode> {
    use perf::history;
    let fresh = perf::read_criterion(criterion)?;
    let history_path = results.join(history::HISTORY_FILE);
    let repo = Path::new(".");
    let sitting = || -> Result<history::Record> {
        let (commit, dirty) = history::git_state(repo)?;
        history::record_of(&fresh, &perf::machine(), commit, dirty)
    };
    if let Some(rev) = compare {
        let record = sitting()?;
        let records = history::load(&history_path)?;
        let rev = match rev {
            "" => None,
            r => Some(history::resolve(repo, r)?),
        };
        let base = history::baseline(&records, &record, rev.as_deref())?;
        let c = perf::compare::compare(&record, base, &records, perf::compare::THRESHOLD);
        say!("{}", c.report().trim_end());
        return Ok(if c.failed() {
            ExitCode::FAILURE
        } else {
            ExitCode::SUCCESS
        });
    }
    // One sitting at a time, from the first read to the last write; and every file it rewrites
    // or derives from must parse before any of them is written.
    let lock = perf::lock(results)?;
    perf::measurements(results, peers)
        .context("nothing was written: the performance files must all parse first")?;
    let file = results.join(perf::CRITERION_FILE);
    match perf::collect(&fresh, &file, &lock)? {
        perf::Collected::Written { kept } => say!(
            "{} ({} benchmarks from {}, {kept} kept from before)",
            file.display(),
            fresh.len(),
            criterion.display()
        ),
        perf::Collected::Unchanged { theirs, ours } => say!(
            "{} unchanged: its benchmarks ran on {theirs}, this sitting measured only {} of them on {ours} (the whole `cargo bench` replaces it)",
            file.display(),
            fresh.len()
        ),
    }
    match sitting() {
        Ok(record) => match history::append(&history_path, &record, &lock)? {
            history::Appended::Added => say!(
                "{}: recorded {} benchmarks at {} (calibration {:.1} GFLOP/s)",
                history_path.display(),
                record.benches.len(),
                record.short_commit(),
                record.calibration.gflops
            ),
            history::Appended::AlreadyRecorded(at) => say!(
                "{}: this sitting is recorded already (at {at}); run the benchmarks again for a new record",
                history_path.display()
            ),
        },
        Err(e) => say!("{}: no record: {e:#}", history_path.display()),
    }
    let (written, missing) = perf::write_derived(results, peers, &lock)?;
    for p in written {
        say!("{}", p.display());
    }
    for m in missing {
        say!("missing: {m}");
    }
    Ok(ExitCode::SUCCESS)
}

fn instructions_command(update: bool, results: &Path, workload: Option<&str>) -> Result<ExitCode> {
    if let Some(name) = workload {
        instructions::run_workload(name)?;
        return Ok(ExitCode::SUCCESS);
    }
    let path = results.join(instructions::COUNTS_FILE);
    if update {
        let measured = instructions::measure()?;
        // Counts that are not exactly repeatable would make every later check a coin toss.
        let again = instructions::measure()?;
        if again != measured {
            bail!(
                "two counts of the same binary differ, nothing recorded:\n{:?}\n{:?}",
                measured.counts,
                again.counts
            );
        }
        instructions::save(&measured, &path)?;
        for (name, n) in &measured.counts {
            say!("{name:<26} {n:>14}");
        }
        say!("{} ({})", path.display(), measured.kernel_path);
        return Ok(ExitCode::SUCCESS);
    }
    // The committed counts are read before minutes of valgrind, so a file that cannot be
    // compared with is refused at once.
    let committed = instructions::load(&path)?;
    let measured = instructions::measure()?;
    let verdict = instructions::judge(&committed, &measured, instructions::TOLERANCE);
    say!("{}", verdict.report.trim_end());
    Ok(if verdict.passed {
        ExitCode::SUCCESS
    } else {
        ExitCode::FAILURE
    })
}

/// The sections this binary was built with, handed in by `main` ([`main`]'s argument).
static SECTIONS: std::sync::OnceLock<&'static Registry> = std::sync::OnceLock::new();

/// The registry `main` was given.
fn registry() -> &'static Registry {
    SECTIONS
        .get()
        .expect("cli::main sets the registry before any command runs")
}

/// Parses the command line and runs its command over the sections of `registry`; then reports
/// how writing to stdout went (see [`out::finish`]).
pub fn main(registry: &'static Registry) -> Result<ExitCode> {
    let _ = SECTIONS.set(registry);
    let code = command(Cli::parse().command);
    let stdout = out::finish();
    let code = code?;
    stdout?;
    Ok(code)
}

fn command(command: Command) -> Result<ExitCode> {
    match command {
        Command::List => {
            for r in registry().sections {
                say!("{:<12} {}", r.id, r.title);
            }
        }
        Command::Run {
            ids,
            out,
            seeds,
            seed,
            smoke,
            strict,
            shard,
            shard_from_env,
            shard_count,
            resume,
            set,
        } => {
            let list = selected(&ids)?;
            let sets = kept::parse_sets(&set)?;
            if !sets.is_empty() {
                kept::ensure_contract(&list, registry().sections, "--set")?;
                kept::ensure_not_committed(&out)?;
            }
            let settings = sweep::settings(&sets)?;
            let ctx = Ctx {
                seed,
                seeds: seeds.map(|n| n as usize),
                scale: if smoke { Scale::Smoke } else { Scale::Full },
                out,
                ..Ctx::default()
            };
            ctx.check_seeds()?;
            sweep::check_all(&list, &settings, &ctx)?;
            let plan = match (shard, shard_from_env, resume) {
                (Some(s), _, _) => Some(Plan::Shard(Slice::parse(&s)?)),
                (None, true, _) => Some(Plan::Shard(kept::slice_from_env(shard_count, |k| {
                    std::env::var(k).ok()
                })?)),
                (None, false, true) => Some(Plan::Resume),
                (None, false, false) => None,
            };
            if plan.is_some() {
                let flag = if resume { "--resume" } else { "--shard" };
                kept::ensure_contract(&list, registry().sections, flag)?;
            }
            let mut failing = 0;
            for setting in &settings {
                let ctx = Ctx {
                    out: match &setting.dir {
                        Some(d) => ctx.out.join(d),
                        None => ctx.out.clone(),
                    },
                    sets: setting.sets.clone(),
                    ..ctx.clone()
                };
                if let Some(d) = &setting.dir {
                    say!("setting {d} -> {}", ctx.out.display());
                }
                failing += run_setting(&list, &ctx, plan.as_ref())?;
            }
            if strict && failing > 0 {
                return Ok(ExitCode::FAILURE);
            }
        }
        Command::Regenerate { out, no_book } => {
            let ctx = Ctx {
                out,
                ..Ctx::default()
            };
            run_all(&selected(&[])?, &ctx)?;
            if !no_book {
                let dest = book::build(Path::new("book"), None, None)?;
                say!("book: {}", dest.display());
            }
        }
        Command::Check { results, ids } => return check(&results, &ids),
        Command::Merge { dirs, out } => merge::merge(registry(), &dirs, &out)?,
        Command::SlurmTask {
            id,
            seeds,
            seed,
            shards,
            set,
            smoke,
            results,
        } => {
            let task = slurm::Task {
                id: &id,
                seeds: seeds as usize,
                seed,
                shards,
                sets: &set,
                smoke,
            };
            let ask = slurm::task_ask(registry(), &task, &results)?;
            say!("{} {}", ask.minutes, ask.megabytes);
        }
        Command::Preprocess { args } => {
            return rlbook::book::preprocessor::run_protocol(&args, registry());
        }
        Command::Claims {
            results,
            peers,
            ids,
        } => return claims(&results, &peers, &ids),
        Command::Trace { request } => trace::run(request.as_deref())?,
        Command::Book { dir, out, results } => {
            let dest = book::build(&dir, out.as_deref(), results.as_deref())?;
            say!("book: {}", dest.display());
        }
        Command::Perf {
            criterion,
            results,
            peers,
            compare,
        } => return perf_command(&criterion, &results, &peers, compare.as_deref()),
        Command::Instructions {
            update,
            results,
            workload,
        } => return instructions_command(update, &results, workload.as_deref()),
        Command::Export {
            parquet: _,
            results,
        } => export(&results)?,
    }
    Ok(ExitCode::SUCCESS)
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::CommandFactory;

    /// The thresholds the help text states are the ones the code applies.
    #[test]
    fn help_states_the_thresholds_in_force() {
        let mut cmd = Cli::command();
        let perf = cmd.find_subcommand_mut("perf").unwrap().render_long_help();
        let pct = format!("{:.0}%", 100.0 * perf::compare::THRESHOLD);
        assert!(perf.to_string().contains(&pct), "{perf}");
        let ins = cmd
            .find_subcommand_mut("instructions")
            .unwrap()
            .render_long_help();
        let pct = format!("{:.0}%", 100.0 * instructions::TOLERANCE);
        assert!(ins.to_string().contains(&pct), "{ins}");
    }
}
