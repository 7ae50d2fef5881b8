//! Runs kept on disk as records: a shard of a cluster job, a resumable run, and the merge of
//! shards into the bytes one process would have written.
//!
//! An [`Experiment`]'s results are a fold of its (variant, seed) runs in seed order, so a set of
//! runs is a partition of the records: each run kept as one file (its record and its curves,
//! typed through serde) can be folded later, by another process, exactly as if it had just
//! finished. A *store* is the directory `<out>/<id>.runs/` holding
//!
//! - `shard.json`, the [`Manifest`]: the id, the config's hash, the base seed and seed count,
//!   which runs this process was asked for, and the build that made them ([`Build`]);
//! - `config.json`, the config itself;
//! - `runs/<variant>-<index>.json`, one [`RunFile`] per finished run, each written whole or
//!   not at all ([`crate::fsx::DirLock::write_file`]).
//!
//! A shard ([`Plan::Shard`]) runs its slice into its store and folds nothing; a resumable run
//! ([`Plan::Resume`]) keeps every run it finishes and reuses those already there, then folds
//! them all; a merge ([`Plan::Merge`]) runs nothing and folds the records of several stores,
//! after refusing stores that disagree on config, build or seeds. Curves pass through JSON with
//! round-trip floats, so a folded record is bit for bit the one that was run.

use super::{Ctx, Experiment, Folding, variant_name};
use crate::fsx::{self, DirLock};
use crate::report::Report;
use crate::{Error, Result};
use serde::{Deserialize, Serialize};
use std::collections::{BTreeMap, BTreeSet};
use std::ops::Range;
use std::path::{Path, PathBuf};

/// The ending of a store's directory name: `<out>/<id>.runs`.
pub const STORE_SUFFIX: &str = ".runs";
/// The store's manifest.
pub const MANIFEST_FILE: &str = "shard.json";
/// The store's config.
pub const CONFIG_FILE: &str = "config.json";
/// The store's directory of run files.
pub const RUNS_DIR: &str = "runs";

/// Where the runs of `id` are kept under the out directory `out`.
pub fn store_dir(out: &Path, id: &str) -> PathBuf {
    out.join(format!("{id}{STORE_SUFFIX}"))
}

/// Shard `index` of `count` (from 0): a contiguous slice of the runs in grid order (variant by
/// variant, seed by seed), the same slice on every machine.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct Slice {
    /// Which shard, `0..count`.
    pub index: usize,
    /// How many shards the runs are split into.
    pub count: usize,
}

impl Slice {
    /// Shard `index` of `count`; `index` must be below `count`.
    pub fn new(index: usize, count: usize) -> Result<Slice> {
        if count == 0 || index >= count {
            return Err(Error::InvalidConfig {
                field: "shard",
                reason: format!(
                    "shard {index} of {count}: shards are numbered from 0 to one less than their count"
                ),
            });
        }
        Ok(Slice { index, count })
    }

    /// Reads `K/M`.
    pub fn parse(text: &str) -> Result<Slice> {
        let bad = || Error::InvalidConfig {
            field: "shard",
            reason: format!("`{text}` is not K/M (shard K of M, K from 0 to M - 1)"),
        };
        let (k, m) = text.split_once('/').ok_or_else(bad)?;
        Slice::new(
            k.trim().parse().map_err(|_| bad())?,
            m.trim().parse().map_err(|_| bad())?,
        )
    }

    /// The positions (in grid order) of this shard's runs among `total`.
    pub fn positions(&self, total: usize) -> Range<usize> {
        (self.index * total / self.count)..((self.index + 1) * total / self.count)
    }
}

/// What to do with the runs of an experiment.
#[derive(Debug, Clone, PartialEq)]
pub enum Plan {
    /// Every run, keeping each as it finishes in the store under `ctx.out` and reusing those
    /// already kept there; then the fold.
    Resume,
    /// Only this shard's runs, kept in the store under `ctx.out`; no fold.
    Shard(Slice),
    /// No run: the fold of the runs kept in the stores under these directories.
    Merge(Vec<PathBuf>),
}

/// What an [`execute`] did.
#[derive(Debug)]
pub struct Outcome {
    /// The fold's report (none for a shard).
    pub report: Option<Report>,
    /// Runs asked for.
    pub asked: usize,
    /// Of those, runs found already kept (not run again).
    pub kept: usize,
    /// The store the runs are kept in (for a merge, the first store read).
    pub store: PathBuf,
}

/// The build that made a set of runs: runs of different builds may differ in their bits, so a
/// merge refuses to mix them.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Build {
    /// rlbook's version.
    pub version: String,
    /// The commit of the source tree the binary was built from (`git rev-parse HEAD` there,
    /// `+dirty` if tracked files outside `results/` differ from it; `unknown` without git).
    pub commit: String,
    /// What else changes the numbers: the profile, the libm, the target.
    pub flags: Vec<String>,
}

impl Build {
    /// This binary's build.
    pub fn current() -> Build {
        let mut flags = vec![
            format!(
                "profile={}",
                if cfg!(debug_assertions) {
                    "debug-assertions"
                } else {
                    "release"
                }
            ),
            format!(
                "libm={}",
                if cfg!(feature = "platform-libm") {
                    "platform"
                } else {
                    "portable"
                }
            ),
            format!("target={}-{}", std::env::consts::ARCH, std::env::consts::OS),
        ];
        if cfg!(feature = "polars") {
            flags.push("feature=polars".into());
        }
        Build {
            version: env!("CARGO_PKG_VERSION").to_string(),
            commit: source_commit(Path::new(env!("CARGO_MANIFEST_DIR"))),
            flags,
        }
    }
}

/// The commit checked out at `repo`, `+dirty` when tracked code differs from it.
fn source_commit(repo: &Path) -> String {
    let git = |args: &[&str]| -> Option<String> {
        let o = std::process::Command::new("git")
            .arg("-C")
            .arg(repo)
            .args(args)
            .output()
            .ok()?;
        o.status
            .success()
            .then(|| String::from_utf8_lossy(&o.stdout).trim().to_string())
    };
    let Some(head) = git(&["rev-parse", "HEAD"]) else {
        return "unknown".into();
    };
    // Results written into the tree do not change the code that made them.
    let status = git(&[
        "status",
        "--porcelain",
        "--untracked-files=no",
        "--",
        ":(top)",
        ":(top,exclude)results",
    ]);
    match status {
        Some(s) if s.is_empty() => head,
        _ => format!("{head}+dirty"),
    }
}

/// One seed range of one variant: seed indices `from..to`.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct SeedRange {
    /// The variant's serde name.
    pub variant: String,
    /// First seed index.
    pub from: usize,
    /// One past the last seed index.
    pub to: usize,
}

/// A store's manifest (`shard.json`).
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Manifest {
    /// The experiment's id.
    pub id: String,
    /// FNV-1a (64 bits) of the config's JSON: equal configs, equal hashes.
    pub config_hash: String,
    /// The base seed (`--seed`).
    pub base_seed: u64,
    /// Seeds per variant of the whole experiment.
    pub seeds: usize,
    /// The shard this store holds, or none for a resumable run of every seed.
    pub shard: Option<Slice>,
    /// The runs the store was asked for.
    pub runs: Vec<SeedRange>,
    /// The build that made them.
    pub build: Build,
}

/// One kept run (`runs/<variant>-<index>.json`).
#[derive(Debug, Serialize, Deserialize)]
pub struct RunFile<V, R, C> {
    /// The variant.
    pub variant: V,
    /// The seed's index, `0..seeds`.
    pub index: usize,
    /// The run seed ([`crate::rng::run_seed`] of the base seed and the index).
    pub seed: u64,
    /// The run's record.
    pub record: R,
    /// The run's curves, for the fold.
    pub curves: C,
}

/// [`RunFile`] by reference, for writing.
#[derive(Serialize)]
struct RunFileRef<'a, V, R, C> {
    variant: V,
    index: usize,
    seed: u64,
    record: &'a R,
    curves: &'a C,
}

/// The file name of run `index` of the variant named `variant`.
fn run_file_name(variant: &str, index: usize) -> String {
    format!("{variant}-{index}.json")
}

/// The hash a manifest records of `config`.
pub fn config_hash<C: Serialize>(config: &C) -> Result<String> {
    // Through a JSON value, so that the typed config and the one read back from its file (in
    // whatever key order) hash alike.
    let value = serde_json::to_value(config).map_err(|e| Error::format("config", e))?;
    let bytes = serde_json::to_vec(&value).map_err(|e| Error::format("config", e))?;
    // FNV-1a: an identity check between shards, not a defence against forgery.
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in bytes {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    Ok(format!("{h:016x}"))
}

/// The seed ranges of the grid positions `range` (variant-major, `seeds` per variant).
fn seed_ranges(names: &[String], seeds: usize, range: &Range<usize>) -> Vec<SeedRange> {
    let mut out = Vec::new();
    for (v, name) in names.iter().enumerate() {
        let from = range.start.clamp(v * seeds, (v + 1) * seeds) - v * seeds;
        let to = range.end.clamp(v * seeds, (v + 1) * seeds) - v * seeds;
        if from < to {
            out.push(SeedRange {
                variant: name.clone(),
                from,
                to,
            });
        }
    }
    out
}

/// Compact ranges of sorted indices: `0-4, 7, 9-10`.
fn ranges_text(indices: &[usize]) -> String {
    let mut parts = Vec::new();
    let mut i = 0;
    while i < indices.len() {
        let mut j = i;
        while j + 1 < indices.len() && indices[j + 1] == indices[j] + 1 {
            j += 1;
        }
        parts.push(if i == j {
            indices[i].to_string()
        } else {
            format!("{}-{}", indices[i], indices[j])
        });
        i = j + 1;
    }
    parts.join(", ")
}

/// Reads the manifest of the store `store`, if it has one.
pub fn read_manifest(store: &Path) -> Result<Option<Manifest>> {
    let path = store.join(MANIFEST_FILE);
    match fsx::read_regular(&path) {
        Ok(text) => serde_json::from_str(&text)
            .map(Some)
            .map_err(|e| Error::format(path.display().to_string(), e)),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
        Err(e) => Err(Error::io(path, e)),
    }
}

/// The runs kept in `store`: (variant position, seed index) of every run file whose name is
/// one of `names`' runs; other names (temporary files of a killed writer) are passed over.
fn kept_runs(store: &Path, names: &[String]) -> Result<BTreeSet<(usize, usize)>> {
    let dir = store.join(RUNS_DIR);
    let mut out = BTreeSet::new();
    let entries = match std::fs::read_dir(&dir) {
        Ok(e) => e,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(out),
        Err(e) => return Err(Error::io(dir, e)),
    };
    for e in entries {
        let e = e.map_err(|e| Error::io(&dir, e))?;
        let name = e.file_name().to_string_lossy().to_string();
        let Some(stem) = name.strip_suffix(".json") else {
            continue;
        };
        let Some((variant, index)) = stem.rsplit_once('-') else {
            continue;
        };
        let (Some(v), Ok(i)) = (names.iter().position(|n| n == variant), index.parse()) else {
            continue;
        };
        out.insert((v, i));
    }
    Ok(out)
}

/// Reads one kept run, checking that it is the run its name says.
fn load_run<E: Experiment>(
    path: &Path,
    variant: E::Variant,
    index: usize,
    seed: u64,
) -> Result<(E::Record, E::Curves)> {
    let text = fsx::read_regular(path).map_err(|e| Error::io(path, e))?;
    let f: RunFile<E::Variant, E::Record, E::Curves> =
        serde_json::from_str(&text).map_err(|e| Error::format(path.display().to_string(), e))?;
    if f.variant != variant || f.index != index || f.seed != seed {
        return Err(Error::format(
            path.display().to_string(),
            format!(
                "holds {:?} seed index {} (seed {}), not {variant:?} seed index {index} (seed {seed})",
                f.variant, f.index, f.seed
            ),
        ));
    }
    Ok((f.record, f.curves))
}

/// Runs experiment `E` as `plan` says (see the module doc).
pub fn execute<E: Experiment>(ctx: &Ctx, plan: &Plan) -> Result<Outcome> {
    match plan {
        Plan::Merge(dirs) => merge::<E>(dirs),
        Plan::Resume => keep::<E>(ctx, None),
        Plan::Shard(slice) => keep::<E>(ctx, Some(*slice)),
    }
}

/// A resumable run (`slice` none) or a shard: runs what the store lacks, keeping each run.
fn keep<E: Experiment>(ctx: &Ctx, slice: Option<Slice>) -> Result<Outcome> {
    let config = super::configured::<E>(ctx)?;
    let n = super::seed_count::<E>(&config)?;
    let variants = E::variants(&config);
    let names = variants
        .iter()
        .map(|v| variant_name(*v))
        .collect::<Result<Vec<_>>>()?;
    let total = variants.len() * n;
    let range = slice.map_or(0..total, |s| s.positions(total));
    let manifest = Manifest {
        id: E::ID.to_string(),
        config_hash: config_hash(&config)?,
        base_seed: ctx.seed,
        seeds: n,
        shard: slice,
        runs: seed_ranges(&names, n, &range),
        build: Build::current(),
    };
    let store = store_dir(&ctx.out, E::ID);
    // One writer per store; a killed writer's temporary files are removed here.
    let lock = DirLock::acquire(&store)?;
    if let Some(old) = read_manifest(&store)?
        && old != manifest
    {
        return Err(Error::format(
            store.display().to_string(),
            format!(
                "holds runs made {}; this run would make {}: remove the directory or choose another --out",
                describe(&old),
                describe(&manifest)
            ),
        ));
    }
    lock.write_file(CONFIG_FILE, &pretty(&config)?)?;
    lock.write_file(MANIFEST_FILE, &pretty(&manifest)?)?;
    let runs = DirLock::acquire(&store.join(RUNS_DIR))?;
    let have = kept_runs(&store, &names)?;
    let kept = range
        .clone()
        .filter(|j| have.contains(&(j / n, j % n)))
        .count();
    let fold = slice.is_none();
    let mut folding = Folding::<E>::new(&config);
    // The bar shows the runs done of the runs asked for (this shard's, or all), kept ones
    // counted as done when they are read back or passed over.
    let asked = |r: crate::seeds::Run| range.contains(&(r.variant * n + r.index));
    crate::seeds::Grid::new(E::ID, ctx.seed, &variants, n)
        .counting(&asked)
        .run(
            |&v, r| {
                let j = r.variant * n + r.index;
                if !range.contains(&j) {
                    return Ok(None);
                }
                let name = run_file_name(&names[r.variant], r.index);
                if have.contains(&(r.variant, r.index)) {
                    return if fold {
                        load_run::<E>(&runs.dir().join(&name), v, r.index, r.seed).map(Some)
                    } else {
                        Ok(None)
                    };
                }
                let (record, curves) = E::run_seed(&config, v, r.seed)?;
                let file = RunFileRef {
                    variant: v,
                    index: r.index,
                    seed: r.seed,
                    record: &record,
                    curves: &curves,
                };
                let bytes = serde_json::to_vec(&file).map_err(|e| Error::format(&name, e))?;
                runs.write_file(&name, &bytes)?;
                Ok(fold.then_some((record, curves)))
            },
            |&variant, r, got| match got {
                Some(run) => folding.add(variant, r.seed, run),
                None => Ok(()),
            },
        )?;
    let report = if fold {
        Some(folding.finish(&config, ctx.seed)?)
    } else {
        None
    };
    drop(runs);
    drop(lock);
    Ok(Outcome {
        report,
        asked: range.len(),
        kept,
        store,
    })
}

/// A manifest's settings in words, for a refusal.
fn describe(m: &Manifest) -> String {
    let shard = m.shard.map_or("every seed".to_string(), |s| {
        format!("shard {}/{}", s.index, s.count)
    });
    format!(
        "with config {} (base seed {}, {} seeds, {shard}) by rlbook {} at {} [{}]",
        m.config_hash,
        m.base_seed,
        m.seeds,
        m.build.version,
        m.build.commit,
        m.build.flags.join(" ")
    )
}

/// Removes the store of a resumable run that has written its results: only the files a store
/// holds ([`MANIFEST_FILE`], [`CONFIG_FILE`], the run files), then its directories if empty.
pub fn remove_store(store: &Path) -> Result<()> {
    let runs = store.join(RUNS_DIR);
    if let Ok(entries) = std::fs::read_dir(&runs) {
        for e in entries {
            let e = e.map_err(|e| Error::io(&runs, e))?;
            let name = e.file_name().to_string_lossy().to_string();
            if name.ends_with(".json") && !name.starts_with('.') {
                std::fs::remove_file(e.path()).map_err(|err| Error::io(e.path(), err))?;
            }
        }
    }
    for f in [MANIFEST_FILE, CONFIG_FILE] {
        match std::fs::remove_file(store.join(f)) {
            Err(e) if e.kind() != std::io::ErrorKind::NotFound => {
                return Err(Error::io(store.join(f), e));
            }
            _ => {}
        }
    }
    // Anything else there (a file rlbook did not write) keeps the directories.
    let _ = std::fs::remove_dir(&runs);
    let _ = std::fs::remove_dir(store);
    Ok(())
}

/// A store read for a merge.
struct Source {
    store: PathBuf,
    manifest: Manifest,
    config: serde_json::Value,
}

/// Folds the runs kept in the stores under `dirs`, after every check of [`check_sources`].
fn merge<E: Experiment>(dirs: &[PathBuf]) -> Result<Outcome> {
    let mut sources = Vec::new();
    for d in dirs {
        let store = store_dir(d, E::ID);
        let manifest = read_manifest(&store)?.ok_or_else(|| {
            Error::format(
                d.display().to_string(),
                format!(
                    "holds no runs of {} (no {})",
                    E::ID,
                    store.join(MANIFEST_FILE).display()
                ),
            )
        })?;
        let path = store.join(CONFIG_FILE);
        let text = fsx::read_regular(&path).map_err(|e| Error::io(&path, e))?;
        let config: serde_json::Value = serde_json::from_str(&text)
            .map_err(|e| Error::format(path.display().to_string(), e))?;
        sources.push(Source {
            store,
            manifest,
            config,
        });
    }
    let first = sources
        .first()
        .ok_or_else(|| Error::format("merge", "no shard directories given"))?;
    let config: E::Config = serde_json::from_value(first.config.clone())
        .map_err(|e| Error::format(first.store.join(CONFIG_FILE).display().to_string(), e))?;
    E::validate(&config)?;
    let n = super::seed_count::<E>(&config)?;
    let variants = E::variants(&config);
    let names = variants
        .iter()
        .map(|v| variant_name(*v))
        .collect::<Result<Vec<_>>>()?;
    let owner = check_sources::<E>(&sources, &names, n)?;
    let base = first.manifest.base_seed;
    let mut folding = Folding::<E>::new(&config);
    crate::seeds::Grid::new(E::ID, base, &variants, n).run(
        |&v, r| {
            let store = &sources[owner[&(r.variant, r.index)]].store;
            let path = store
                .join(RUNS_DIR)
                .join(run_file_name(&names[r.variant], r.index));
            load_run::<E>(&path, v, r.index, r.seed)
        },
        |&variant, r, run| folding.add(variant, r.seed, run),
    )?;
    Ok(Outcome {
        report: Some(folding.finish(&config, base)?),
        asked: variants.len() * n,
        kept: variants.len() * n,
        store: first.store.clone(),
    })
}

/// Refuses, naming every problem, stores that do not make one experiment: a config that does
/// not match its manifest, different configs, base seeds, builds; a run kept in two stores; a
/// run kept in none. Returns which store holds each (variant position, seed index).
fn check_sources<E: Experiment>(
    sources: &[Source],
    names: &[String],
    seeds: usize,
) -> Result<BTreeMap<(usize, usize), usize>> {
    let mut problems = Vec::new();
    let first = &sources[0];
    for s in sources {
        let shown = s.store.display();
        let m = &s.manifest;
        if m.id != E::ID {
            problems.push(format!("{shown} holds runs of {}, not {}", m.id, E::ID));
        }
        match config_hash(&s.config) {
            Ok(h) if h == m.config_hash => {}
            _ => problems.push(format!(
                "{shown}: {CONFIG_FILE} is not the config its {MANIFEST_FILE} names ({})",
                m.config_hash
            )),
        }
        if s.store == first.store {
            continue;
        }
        let f = &first.manifest;
        if m.config_hash != f.config_hash || m.seeds != f.seeds {
            problems.push(format!(
                "different configs: {} has {} and {shown} has {}{}",
                first.store.display(),
                f.config_hash,
                m.config_hash,
                config_differences(&first.config, &s.config)
            ));
        }
        if m.base_seed != f.base_seed {
            problems.push(format!(
                "different base seeds: {} has {} and {shown} has {}",
                first.store.display(),
                f.base_seed,
                m.base_seed
            ));
        }
        if m.build.commit != f.build.commit || m.build.version != f.build.version {
            problems.push(format!(
                "different commits: {} was made by rlbook {} at {} and {shown} by rlbook {} at {}",
                first.store.display(),
                f.build.version,
                f.build.commit,
                m.build.version,
                m.build.commit
            ));
        }
        if m.build.flags != f.build.flags {
            problems.push(format!(
                "different build flags: {} was built with [{}] and {shown} with [{}]",
                first.store.display(),
                f.build.flags.join(" "),
                m.build.flags.join(" ")
            ));
        }
    }
    if !problems.is_empty() {
        return Err(refusal(problems));
    }
    let mut owner: BTreeMap<(usize, usize), usize> = BTreeMap::new();
    let mut overlaps: BTreeMap<(usize, usize, usize), Vec<usize>> = BTreeMap::new();
    for (k, s) in sources.iter().enumerate() {
        for run in kept_runs(&s.store, names)? {
            if run.1 >= seeds {
                problems.push(format!(
                    "{} holds {} seed index {}, beyond the config's {seeds} seeds",
                    s.store.display(),
                    names[run.0],
                    run.1
                ));
            } else if let Some(&other) = owner.get(&run) {
                overlaps.entry((other, k, run.0)).or_default().push(run.1);
            } else {
                owner.insert(run, k);
            }
        }
    }
    for ((a, b, v), indices) in overlaps {
        problems.push(format!(
            "overlapping seeds: {} and {} both hold {} seed indices {}",
            sources[a].store.display(),
            sources[b].store.display(),
            names[v],
            ranges_text(&indices)
        ));
    }
    let mut missing = Vec::new();
    for (v, name) in names.iter().enumerate() {
        let lacking: Vec<usize> = (0..seeds)
            .filter(|i| !owner.contains_key(&(v, *i)))
            .collect();
        if !lacking.is_empty() {
            missing.push(format!("{name} seed indices {}", ranges_text(&lacking)));
        }
    }
    if !missing.is_empty() {
        problems.push(format!(
            "missing seeds (no shard holds them): {}",
            missing.join("; ")
        ));
    }
    if problems.is_empty() {
        Ok(owner)
    } else {
        Err(refusal(problems))
    }
}

/// The fields in which two configs differ, as ` (field: a vs b, ...)`.
fn config_differences(a: &serde_json::Value, b: &serde_json::Value) -> String {
    let (Some(a), Some(b)) = (a.as_object(), b.as_object()) else {
        return String::new();
    };
    let keys: BTreeSet<&String> = a.keys().chain(b.keys()).collect();
    let diffs: Vec<String> = keys
        .into_iter()
        .filter(|k| a.get(*k) != b.get(*k))
        .map(|k| {
            let show = |v: Option<&serde_json::Value>| v.map_or("absent".into(), |v| v.to_string());
            format!("{k}: {} vs {}", show(a.get(k)), show(b.get(k)))
        })
        .collect();
    if diffs.is_empty() {
        String::new()
    } else {
        format!(" ({})", diffs.join(", "))
    }
}

/// The error of a refused merge, one problem a line.
fn refusal(problems: Vec<String>) -> Error {
    Error::format(
        "merge refused, nothing written",
        format!("\n  {}", problems.join("\n  ")),
    )
}

/// `value` as pretty JSON with a final line break.
fn pretty<T: Serialize>(value: &T) -> Result<Vec<u8>> {
    let mut v = serde_json::to_vec_pretty(value).map_err(|e| Error::format("json", e))?;
    v.push(b'\n');
    Ok(v)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shards_partition_the_runs_in_contiguous_slices() {
        for total in [0, 1, 5, 12, 40] {
            for count in 1..7 {
                let mut next = 0;
                for index in 0..count {
                    let r = Slice::new(index, count).unwrap().positions(total);
                    assert_eq!(r.start, next);
                    next = r.end;
                }
                assert_eq!(next, total);
            }
        }
        assert!(Slice::parse("4/4").is_err());
        assert!(Slice::parse("1-4").is_err());
        assert_eq!(Slice::parse("3/4").unwrap(), Slice { index: 3, count: 4 });
    }

    #[test]
    fn seed_ranges_split_a_slice_by_variant() {
        let names = vec!["a".to_string(), "b".to_string()];
        let r = seed_ranges(&names, 5, &(3..7));
        assert_eq!(
            r,
            vec![
                SeedRange {
                    variant: "a".into(),
                    from: 3,
                    to: 5
                },
                SeedRange {
                    variant: "b".into(),
                    from: 0,
                    to: 2
                }
            ]
        );
        assert_eq!(ranges_text(&[0, 1, 2, 5, 7, 8]), "0-2, 5, 7-8");
    }
}
