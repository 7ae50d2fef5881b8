//! The section contract: what every reproduction is, below both the reproductions and the
//! pages that show them.
//!
//! A section that runs over seeds is an [`Experiment`]: its config (the one record of what ran,
//! written whole as the summary's `config` and read back typed), its variants (a typed enum),
//! a per-seed function returning a typed [`Experiment::Record`] plus the curves its figures fold,
//! a [`Reduction`] that folds the runs in seed order into the section's other tables and
//! figures, and a derivation of values and checks from typed data ([`Data`]). The generic
//! [`run`] and [`derive`] do the rest: the per-seed table `per_seed.csv` is written from the
//! records and read back into them through serde ([`rows`]), so no section reads its own output
//! by a column name. A [`Reproduction`] is one entry of a registry; nothing in `src/` names a
//! section: the registry is handed in by the binary (`src/main.rs`) and the tests.

pub mod baselines;
pub mod compare;
pub mod fold;
pub mod header;
pub mod page;
pub mod peer;
pub mod per_seed;
pub mod registry;
pub mod rows;
pub mod run_config;
pub mod sb3_peer;
pub mod settings;
pub mod shard;
pub mod solve;
pub mod spooled;
pub mod tables;
pub mod values;

pub use header::header;
pub use registry::{GeneratedPage, Registry, Reproduction, SeedCounts};

use crate::report::{Report, Table};
use crate::results::{Derived, Section};
use crate::{Error, Result};
use serde::Serialize;
use serde::de::DeserializeOwned;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};

/// The most seeds a multi-seed experiment may be asked for with `--seeds`.
///
/// Runs reach their section through [`crate::seeds::Grid`], which hands each over in seed order
/// as soon as its predecessors are done, and sections reduce them on arrival: a table with a row
/// per episode, update or rollout of every seed (13.7.2's and 13.8.3's curves, 13.8.2's
/// progress) is spooled to an anonymous file in the system temporary directory
/// ([`crate::report::Table::spooled`]), and per-seed curves are folded into their bands as they
/// arrive ([`crate::stats::CurveBands`], which spools them for its second pass). What stays in
/// memory per seed is the per-seed summary (`tests/memory.rs` checks it with a counting
/// allocator). What grows is disk: the spooled curve tables, in the spool and again in the
/// results directory.
pub const MAX_SEEDS: usize = 1_000;

/// The largest base seed. Reproductions derive their run seeds by adding the run's index (and,
/// for some, a fixed offset below 2^32) to the base; keeping the base this far from `u64::MAX`
/// means no derived seed wraps around onto the default seeds 0, 1, 2, ...
pub const MAX_BASE_SEED: u64 = u64::MAX - (1 << 32);

/// How much work a run does.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Scale {
    /// The chapter's settings: what `regenerate` writes into `results/`.
    Full,
    /// A reduced run for tests (fewer episodes or seeds), where a reproduction has one; the
    /// same code path, so it exercises everything the full run does.
    Smoke,
}

impl Scale {
    /// `full` at the chapter's scale, `smoke` at the smoke scale: how a section's config
    /// chooses between its two settings.
    pub fn pick<T>(self, full: T, smoke: T) -> T {
        match self {
            Scale::Full => full,
            Scale::Smoke => smoke,
        }
    }
}

/// What a reproduction is asked to do.
#[derive(Debug, Clone, PartialEq)]
pub struct Ctx {
    /// Base seed; run `i` of a multi-seed experiment uses [`crate::rng::run_seed`]`(seed, i)`.
    pub seed: u64,
    /// Number of seeds for multi-seed experiments (`None`: the reproduction's default).
    pub seeds: Option<usize>,
    /// Full or smoke scale.
    pub scale: Scale,
    /// The results directory the report will be written under (reproductions never write).
    pub out: PathBuf,
    /// Set when the reproduction asks for its seed count, so that a caller can tell a user
    /// whose `--seeds` or `--seed` a deterministic reproduction did not use.
    pub seeds_asked: SeedsAsked,
    /// Config fields to override (`--set NAME=VALUE`), applied in order through the config's
    /// serde schema by sections of the contract ([`configured`]).
    pub sets: Vec<(String, String)>,
}

/// Whether a reproduction has called [`Ctx::seed_count`] (shared by the threads of a run).
#[derive(Debug, Default)]
pub struct SeedsAsked(AtomicBool);

impl SeedsAsked {
    /// Whether [`Ctx::seed_count`] was called.
    pub fn get(&self) -> bool {
        self.0.load(Ordering::Relaxed)
    }
}

impl Clone for SeedsAsked {
    fn clone(&self) -> Self {
        SeedsAsked(AtomicBool::new(self.get()))
    }
}

impl PartialEq for SeedsAsked {
    fn eq(&self, other: &Self) -> bool {
        self.get() == other.get()
    }
}

impl Default for Ctx {
    fn default() -> Self {
        Ctx {
            seed: 0,
            seeds: None,
            scale: Scale::Full,
            out: PathBuf::from("results"),
            seeds_asked: SeedsAsked::default(),
            sets: Vec::new(),
        }
    }
}

impl Ctx {
    /// The number of seeds to run: the caller's choice, else `default`. Zero, more than
    /// [`MAX_SEEDS`], or a base seed above [`MAX_BASE_SEED`] is an error.
    pub fn seed_count(&self, default: usize) -> Result<usize> {
        self.seeds_asked.0.store(true, Ordering::Relaxed);
        self.check_seeds()?;
        Ok(self.seeds.unwrap_or(default))
    }

    /// Fails if `seeds` or `seed` is outside its allowed range (see [`Ctx::seed_count`]).
    pub fn check_seeds(&self) -> Result<()> {
        match self.seeds {
            Some(0) => {
                return Err(Error::InvalidConfig {
                    field: "seeds",
                    reason: "at least one seed is needed".to_string(),
                });
            }
            Some(n) if n > MAX_SEEDS => {
                return Err(Error::InvalidConfig {
                    field: "seeds",
                    reason: format!("{n} is more than the {MAX_SEEDS} allowed"),
                });
            }
            _ => {}
        }
        if self.seed > MAX_BASE_SEED {
            return Err(Error::InvalidConfig {
                field: "seed",
                reason: format!(
                    "{} is above the largest base seed {MAX_BASE_SEED} (2^64 - 1 - 2^32), past which derived seeds would wrap around to 0",
                    self.seed
                ),
            });
        }
        Ok(())
    }
}

/// The name of the per-seed table an [`Experiment`] writes (`per_seed.csv`): one row per
/// (variant, seed) run, columns `variant`, `seed`, then the record's fields.
pub const PER_SEED: &str = "per_seed";

/// A section that runs its variants over seeds (see the module doc).
pub trait Experiment: Sized + 'static {
    /// The chapter's section number, with a suffix where a section holds two experiments.
    const ID: &'static str;
    /// Short title, as the summary and the listings show it.
    const TITLE: &'static str;
    /// The settings: serialized whole as the summary's `config`, read back by [`derive`].
    type Config: Serialize + DeserializeOwned + Clone + Send + Sync;
    /// What is compared: a unit enum, written in the `variant` column by its serde name.
    type Variant: Serialize + DeserializeOwned + Copy + PartialEq + Send + Sync + std::fmt::Debug;
    /// One run's numbers: a flat struct, one row of `per_seed.csv` after `variant` and `seed`.
    type Record: Serialize + DeserializeOwned + Send;
    /// One run's curves (per episode), which the reduction folds and no table keeps per seed.
    /// Typed through serde so that a run kept on disk ([`shard`]: a shard of a cluster job, a
    /// resumable run) can be folded later, by another process, into the same bytes.
    type Curves: Serialize + DeserializeOwned + Send;
    /// Numbers of the known model the derivation needs (exact optima), computed once per run
    /// and written as the summary's `exact`; `()` for none, which the provided
    /// [`Experiment::exact`] gives (its `Default`).
    type Exact: Serialize + DeserializeOwned + Default;
    /// The fold over runs in seed order that writes the section's other tables and figures,
    /// begun empty ([`Start`]: its `Default`, unless it needs the config).
    type Reduction: Reduction<Self> + Start<Self::Config> + Send;
    /// The per-seed table's name: [`PER_SEED`], unless the section's committed files named it
    /// otherwise before the contract (they stay byte-identical).
    const PER_SEED_TABLE: &'static str = PER_SEED;
    /// The per-seed table's first column, which names the variant: `variant`, unless the
    /// section's committed files named it otherwise before the contract.
    const VARIANT_COLUMN: &'static str = "variant";

    /// The config's field that holds the number of seeds per variant, which `--seeds`
    /// replaces (an unsigned integer, by its serde name).
    const SEEDS: &'static str = "seeds";

    /// The chapter's settings at `scale`.
    fn config(scale: Scale) -> Self::Config;
    /// The variants, in the order the tables list them, where the config does not choose
    /// them: what the provided [`Experiment::variants`] returns.
    const VARIANTS: &'static [Self::Variant] = &[];

    /// The variants, in the order the tables list them: [`Experiment::VARIANTS`], unless the
    /// config chooses them.
    fn variants(_config: &Self::Config) -> Vec<Self::Variant> {
        Self::VARIANTS.to_vec()
    }
    /// Checks the config before any run starts (a clear error rather than a failed run).
    fn validate(_config: &Self::Config) -> Result<()> {
        Ok(())
    }
    /// One run: `variant` with the run seed `seed`.
    fn run_seed(
        config: &Self::Config,
        variant: Self::Variant,
        seed: u64,
    ) -> Result<(Self::Record, Self::Curves)>;
    /// The known model's numbers: none (`Default`, i.e. `()`), unless the section has some.
    fn exact(_config: &Self::Config) -> Result<Self::Exact> {
        Ok(Self::Exact::default())
    }
    /// The page's values and checks, from typed data only.
    fn derive(data: &Data<'_, Self>) -> Result<Derived>;
}

/// How a reduction begins, before any run: empty for one that is `Default`, from the config for
/// one that is not (a reduction that keeps a setting, such as its figures' smoothing window).
pub trait Start<C> {
    /// The reduction of no run yet, for `config`.
    fn start(config: &C) -> Self;
}

impl<C, T: Default> Start<C> for T {
    fn start(_: &C) -> T {
        T::default()
    }
}

/// The fold of an [`Experiment`]'s runs, handed over variant by variant, seed by seed.
pub trait Reduction<E: Experiment> {
    /// Takes one run.
    fn add(&mut self, run: &Seeded<E>, curves: E::Curves) -> Result<()>;
    /// Writes the folded tables and figures into `report`.
    fn finish(self, config: &E::Config, report: &mut Report) -> Result<()>;
}

/// An experiment without curves folds nothing: its only table is the per-seed one.
impl<E: Experiment<Curves = ()>> Reduction<E> for () {
    fn add(&mut self, _: &Seeded<E>, _: ()) -> Result<()> {
        Ok(())
    }
    fn finish(self, _: &E::Config, _: &mut Report) -> Result<()> {
        Ok(())
    }
}

/// One run's record, with the variant and seed it ran.
#[derive(Debug)]
pub struct Seeded<E: Experiment> {
    /// The variant.
    pub variant: E::Variant,
    /// The run seed ([`crate::rng::run_seed`] of the base seed and the seed's index).
    pub seed: u64,
    /// Its numbers.
    pub record: E::Record,
}

/// What a derivation reads: the config that ran, the known model's numbers and every run's
/// record, typed, whether from the run just made or from the committed files.
pub struct Data<'a, E: Experiment> {
    /// The settings that ran (with the seed count actually run).
    pub config: E::Config,
    /// The known model's numbers.
    pub exact: E::Exact,
    /// The base seed the run's seeds were derived from (`--seed`).
    pub base_seed: u64,
    /// Every run, variant by variant in [`Experiment::variants`] order, seed by seed.
    pub runs: Vec<Seeded<E>>,
    /// The rest of the results (tables the reduction wrote), for figures drawn from them.
    pub section: &'a Section,
}

impl<E: Experiment> Data<'_, E> {
    /// Reads `section` (a run's report or its committed files) into typed data.
    pub fn load(section: &Section) -> Result<Data<'_, E>> {
        let typed = |key: &str, e: serde_json::Error| {
            Error::format(format!("summary of {}", section.id), format!("{key}: {e}"))
        };
        let scalar = |key: &str| section.scalars.get(key).cloned().unwrap_or_default();
        let config: E::Config =
            serde_json::from_value(scalar("config")).map_err(|e| typed("config", e))?;
        let exact: E::Exact =
            serde_json::from_value(scalar("exact")).map_err(|e| typed("exact", e))?;
        let run: RunRecord = serde_json::from_value(scalar(RUN)).map_err(|e| typed(RUN, e))?;
        let t = section.table(E::PER_SEED_TABLE)?;
        let table = format!("{}.csv of {}", E::PER_SEED_TABLE, section.id);
        if t.columns.len() < 2 || t.columns[0] != E::VARIANT_COLUMN || t.columns[1] != "seed" {
            return Err(Error::format(
                table,
                format!("the first columns must be {}, seed", E::VARIANT_COLUMN),
            ));
        }
        let fields = &t.columns[2..];
        let mut runs: Vec<Seeded<E>> = Vec::new();
        let mut seen = std::collections::BTreeSet::new();
        for (i, row) in t.all_rows()?.iter().enumerate() {
            let at = |e: Error| Error::format(&table, format!("row {}: {e}", i + 2));
            let cells: Vec<&str> = row.iter().map(String::as_str).collect();
            let variant = E::Variant::deserialize(serde::de::value::StrDeserializer::<
                serde::de::value::Error,
            >::new(cells[0]))
            .map_err(|e| at(Error::format("variant", e.to_string())))?;
            let seed = cells[1]
                .parse::<u64>()
                .map_err(|e| at(Error::format("seed", e.to_string())))?;
            let record = rows::from_row(fields, &cells[2..]).map_err(at)?;
            // A run listed twice would be counted twice by every statistic over seeds.
            if !seen.insert((cells[0].to_string(), seed)) {
                return Err(at(Error::format(
                    "seed",
                    format!("{} seed {seed} is listed twice", cells[0]),
                )));
            }
            runs.push(Seeded {
                variant,
                seed,
                record,
            });
        }
        Ok(Data {
            config,
            exact,
            base_seed: run.base_seed,
            runs,
            section,
        })
    }

    /// A scalar of the summary that the reduction wrote with [`Report::scalar`] under `key`,
    /// read back typed: what a page quotes of one run (seed 0's) that no per-seed column holds.
    pub fn scalar<T: DeserializeOwned>(&self, key: &str) -> Result<T> {
        let j = self.section.scalars.get(key).cloned().unwrap_or_default();
        serde_json::from_value(j).map_err(|e| {
            Error::format(
                format!("summary of {}", self.section.id),
                format!("{key}: {e}"),
            )
        })
    }

    /// The records of `variant`, in seed order.
    pub fn of(&self, variant: E::Variant) -> impl Iterator<Item = &E::Record> {
        self.runs
            .iter()
            .filter(move |r| r.variant == variant)
            .map(|r| &r.record)
    }

    /// One number per seed of `variant`.
    pub fn column(&self, variant: E::Variant, f: impl Fn(&E::Record) -> f64) -> Vec<f64> {
        self.of(variant).map(f).collect()
    }

    /// How many of `variant`'s seeds have `property`, and how many seeds it has.
    pub fn count(
        &self,
        variant: E::Variant,
        property: impl Fn(&E::Record) -> bool,
    ) -> (usize, usize) {
        let (mut k, mut n) = (0, 0);
        for r in self.of(variant) {
            k += usize::from(property(r));
            n += 1;
        }
        (k, n)
    }
}

use serde::Deserialize as _;

/// Runs experiment `E` as `ctx` asks: every (variant, seed) run on the pool, handed to the
/// reduction in seed order, the per-seed table written from the records.
pub fn run<E: Experiment>(ctx: &Ctx) -> Result<Report> {
    let config = configured::<E>(ctx)?;
    let n = seed_count::<E>(&config)?;
    let variants = E::variants(&config);
    let mut folding = Folding::<E>::new(&config);
    crate::seeds::Grid::new(E::ID, ctx.seed, &variants, n).run(
        |&v, r| E::run_seed(&config, v, r.seed),
        |&variant, r, run| folding.add(variant, r.seed, run),
    )?;
    folding.finish(&config, ctx.seed)
}

/// The config `ctx` asks for: the chapter's at its scale with `--seeds` applied, validated.
pub(crate) fn configured<E: Experiment>(ctx: &Ctx) -> Result<E::Config> {
    let mut config = E::config(ctx.scale);
    if !ctx.sets.is_empty() {
        config = with_sets(&config, &ctx.sets)?;
    }
    let n = ctx.seed_count(seed_count::<E>(&config)?)?;
    let config = with_seed_count::<E>(&config, n)?;
    E::validate(&config)?;
    Ok(config)
}

/// `config` with each `(name, value)` of `sets` replacing its top-level field `name`: the value
/// is read as JSON (a number, a flag, a list), else taken as text, and the whole config is read
/// back through its serde schema, so an unknown name or a value of the wrong type is refused,
/// naming the valid fields.
pub fn with_sets<C: Serialize + DeserializeOwned>(
    config: &C,
    sets: &[(String, String)],
) -> Result<C> {
    let mut value = serde_json::to_value(config).map_err(|e| Error::format("config", e))?;
    let fields = value
        .as_object_mut()
        .ok_or_else(|| Error::format("config", "is not a struct of fields"))?;
    let valid = fields.keys().cloned().collect::<Vec<_>>().join(", ");
    for (name, text) in sets {
        let Some(slot) = fields.get_mut(name) else {
            return Err(Error::InvalidConfig {
                field: "set",
                reason: format!("`{name}` is not a field of the config; valid fields: {valid}"),
            });
        };
        *slot =
            serde_json::from_str(text).unwrap_or_else(|_| serde_json::Value::String(text.clone()));
    }
    serde_json::from_value(value).map_err(|e| Error::InvalidConfig {
        field: "set",
        reason: format!("{e} (valid fields: {valid})"),
    })
}

/// The per-seed table, built from the records as they are handed over in seed order.
struct PerSeed<E: Experiment> {
    table: Option<Table>,
    of: std::marker::PhantomData<fn() -> E>,
}

impl<E: Experiment> Default for PerSeed<E> {
    fn default() -> Self {
        PerSeed {
            table: None,
            of: std::marker::PhantomData,
        }
    }
}

impl<E: Experiment> PerSeed<E> {
    /// Appends `run`'s row (its columns name the table on the first run).
    fn push(&mut self, run: &Seeded<E>) -> Result<()> {
        let (columns, cells) = rows::to_row(&run.record)?;
        let t = self.table.get_or_insert_with(|| {
            let mut all = vec![E::VARIANT_COLUMN.to_string(), "seed".to_string()];
            all.extend(columns.iter().cloned());
            let refs: Vec<&str> = all.iter().map(String::as_str).collect();
            Table::new(E::PER_SEED_TABLE, &refs)
        });
        let (_, mut row) = rows::to_row(&VariantCell {
            variant: run.variant,
        })?;
        row.push(run.seed.into());
        row.extend(cells);
        t.push(row);
        Ok(())
    }
}

/// The fold of an experiment's runs as they are handed over in seed order: each run goes to
/// the per-seed table and to the reduction, the one path of a run just made, a run resumed
/// and a merge of shards, so that all three write the same bytes.
pub(crate) struct Folding<E: Experiment> {
    reduction: E::Reduction,
    per_seed: PerSeed<E>,
}

impl<E: Experiment> Folding<E> {
    /// An empty fold for `config`.
    pub(crate) fn new(config: &E::Config) -> Self {
        Folding {
            reduction: E::Reduction::start(config),
            per_seed: PerSeed::default(),
        }
    }

    /// Takes the run of `variant` with run seed `seed`.
    pub(crate) fn add(
        &mut self,
        variant: E::Variant,
        seed: u64,
        (record, curves): (E::Record, E::Curves),
    ) -> Result<()> {
        let run = Seeded::<E> {
            variant,
            seed,
            record,
        };
        self.per_seed.push(&run)?;
        self.reduction.add(&run, curves)
    }

    /// The report of the finished fold ([`report`]).
    pub(crate) fn finish(self, config: &E::Config, base_seed: u64) -> Result<Report> {
        report::<E>(config, base_seed, self.reduction, self.per_seed)
    }
}

/// The report of a finished fold: the config and how the run was asked for, the known
/// model's numbers, the reduction's tables and figures, and the per-seed table.
fn report<E: Experiment>(
    config: &E::Config,
    base_seed: u64,
    reduction: E::Reduction,
    per_seed: PerSeed<E>,
) -> Result<Report> {
    let mut report = Report::new(E::ID, E::TITLE);
    report.scalar("config", config);
    report.scalar(RUN, RunRecord { base_seed });
    let exact = E::exact(config)?;
    if !matches!(serde_json::to_value(&exact), Ok(serde_json::Value::Null)) {
        report.scalar("exact", &exact);
    }
    reduction.finish(config, &mut report)?;
    report.table(
        per_seed
            .table
            .ok_or_else(|| Error::format(E::ID, "no runs"))?,
    );
    Ok(report)
}

/// The summary's key for how the run was asked for ([`RunRecord`]).
pub const RUN: &str = "run";

/// How a run was asked for, beside its config: what a reader needs to run it again.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, serde::Deserialize)]
pub struct RunRecord {
    /// The base seed (`--seed`); run `i` used [`crate::rng::run_seed`]`(base_seed, i)`.
    pub base_seed: u64,
}

/// A variant's name as the `variant` column writes it (its serde name).
pub fn variant_name<V: Serialize>(variant: V) -> Result<String> {
    let (_, cells) = rows::to_row(&VariantCell { variant })?;
    Ok(cells[0].to_csv())
}

/// A variant as the one-column row the per-seed table starts with.
#[derive(Serialize)]
struct VariantCell<V> {
    variant: V,
}

/// The number of seeds per variant that `config` runs: its [`Experiment::SEEDS`] field.
pub fn seed_count<E: Experiment>(config: &E::Config) -> Result<usize> {
    let value = serde_json::to_value(config)
        .map_err(|e| Error::format(format!("config of {}", E::ID), e.to_string()))?;
    value
        .get(E::SEEDS)
        .and_then(serde_json::Value::as_u64)
        .and_then(|n| usize::try_from(n).ok())
        .ok_or_else(|| {
            Error::format(
                format!("config of {}", E::ID),
                format!("no seed count: `{}` is not an unsigned field", E::SEEDS),
            )
        })
}

/// `config` with `n` seeds per variant: itself if it has them, else its
/// [`Experiment::SEEDS`] field replaced as `--set` replaces a field ([`with_sets`]).
pub fn with_seed_count<E: Experiment>(config: &E::Config, n: usize) -> Result<E::Config> {
    if seed_count::<E>(config)? == n {
        return Ok(config.clone());
    }
    with_sets(config, &[(E::SEEDS.to_string(), n.to_string())])
}

/// The number of seeds per variant that `config` (a summary's recorded `config`) ran.
pub fn recorded_seed_count<E: Experiment>(config: &serde_json::Value) -> Result<usize> {
    let c: E::Config = serde_json::from_value(config.clone())
        .map_err(|e| Error::format(format!("config of {}", E::ID), e.to_string()))?;
    seed_count::<E>(&c)
}

/// The number of seeds per variant of `E`'s chapter settings.
pub fn default_seed_count<E: Experiment>() -> Result<usize> {
    seed_count::<E>(&E::config(Scale::Full))
}

/// Derives experiment `E`'s values and claims from its results.
pub fn derive<E: Experiment>(section: &Section) -> Result<Derived> {
    E::derive(&Data::<E>::load(section)?)
}
