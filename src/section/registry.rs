//! The registry's entries and the registry itself: what the binary, the book and the tests are
//! handed, so that nothing in `src/` names a section.

use super::{Ctx, Experiment};
use crate::report::Report;
use crate::report::values::Value;
use crate::results::{Derived, Section};
use crate::{Error, Result};
use std::path::Path;

/// One entry of the registry.
#[derive(Debug, Clone, Copy)]
pub struct Reproduction {
    /// The chapter's section number, e.g. `13.5`, with a suffix where a section holds two
    /// experiments (`13.8.2-ppo`).
    pub id: &'static str,
    /// Short title.
    pub title: &'static str,
    /// Runs the reproduction.
    pub run: fn(&Ctx) -> Result<Report>,
    /// Derives the values and claims the section's page uses from its results (the run's own
    /// report, or the committed files: the same view either way).
    pub derive: fn(&Section) -> Result<Derived>,
    /// The section's rows of the 13.10.1 method table.
    pub methods: &'static [crate::pages::methods::MethodRow],
    /// Whether a full-scale run takes under a few seconds, so tests can run it and compare it
    /// with the committed `results/` byte for byte.
    pub cheap: bool,
    /// For a section of the contract: runs it as a shard, a resumable run or a merge of
    /// shards ([`super::shard`]); none for a section whose runs are not kept as records.
    pub records: Option<fn(&Ctx, &super::shard::Plan) -> Result<super::shard::Outcome>>,
    /// For a section of the contract: its seed counts, read through its typed config whatever
    /// the field is named (`seeds`, `runs`), and the settings of its config as the command line
    /// gives them; none for a section without one.
    pub seed_count: Option<SeedCounts>,
}

/// What the command line needs of a contract section's typed config: how many seeds per
/// variant it runs, whether the settings asked for make a config it accepts, and which
/// settings a recorded config changed.
#[derive(Debug, Clone, Copy)]
pub struct SeedCounts {
    /// The count a recorded config (a summary's `config`) ran.
    pub recorded: fn(&serde_json::Value) -> Result<usize>,
    /// The count of the chapter's settings (what `run` does without `--seeds`).
    pub default: fn() -> Result<usize>,
    /// Refuses, as the run would, the config that a context asks for (its `--seeds` and its
    /// `--set` pairs), without running anything: a sweep checks every setting before its
    /// first run.
    pub check: fn(&Ctx) -> Result<()>,
    /// The fields in which a recorded config differs from the chapter's settings, the seed
    /// count aside, as the `--set NAME=VALUE` pairs that make it again
    /// ([`super::settings::changed`]).
    pub changed: fn(&serde_json::Value) -> Result<super::settings::Sets>,
}

impl Reproduction {
    /// The entry of an experiment of the section contract: its id and title are the
    /// experiment's, its run and derivation the generic ones.
    pub const fn experiment<E: Experiment>(
        methods: &'static [crate::pages::methods::MethodRow],
        cheap: bool,
    ) -> Reproduction {
        Reproduction {
            id: E::ID,
            title: E::TITLE,
            run: super::run::<E>,
            derive: super::derive::<E>,
            methods,
            cheap,
            records: Some(super::shard::execute::<E>),
            seed_count: Some(SeedCounts {
                recorded: super::recorded_seed_count::<E>,
                default: super::default_seed_count::<E>,
                check: check_config::<E>,
                changed: super::settings::changed::<E>,
            }),
        }
    }

    /// The entry of a deterministic section of the section contract ([`super::solve`]): its
    /// id and title are the section's, its run and derivation the generic ones.
    pub const fn solve<S: super::solve::Solve>(
        methods: &'static [crate::pages::methods::MethodRow],
        cheap: bool,
    ) -> Reproduction {
        Reproduction {
            id: S::ID,
            title: S::TITLE,
            run: super::solve::run::<S>,
            derive: super::solve::derive::<S>,
            methods,
            cheap,
            // A deterministic section has no seeds to shard, resume or count.
            records: None,
            seed_count: None,
        }
    }

    /// Runs the reproduction and attaches the values and claims derived from its report.
    pub fn run_and_derive(&self, ctx: &Ctx) -> Result<Report> {
        self.with_derived((self.run)(ctx)?)
    }

    /// `report` (a run's, or a merge's) with the values and claims derived from it attached.
    pub fn with_derived(&self, mut report: Report) -> Result<Report> {
        let derived = (self.derive)(&Section::of(&report))?;
        report.values = derived.values;
        report.claims = derived.claims;
        report.derived_figures = derived.figures;
        Ok(report)
    }
}

/// Refuses the config `ctx` asks of `E` as a run of it would ([`super::configured`]).
fn check_config<E: Experiment>(ctx: &Ctx) -> Result<()> {
    super::configured::<E>(ctx).map(|_| ())
}

/// A page a section adds to the book, rendered at build time from a tag `{{#<tag>}}` (no
/// arguments) out of the committed results and the peers' committed results.
#[derive(Debug, Clone, Copy)]
pub struct GeneratedPage {
    /// The tag's name.
    pub tag: &'static str,
    /// Renders the page's markdown from `results/` and `tools/peers/results`.
    pub render: fn(results: &Path, peers: &Path) -> Result<String>,
}

/// A source of values that is not a section: its name (as tags write it) and its values.
pub type ValueSource = (&'static str, fn() -> Vec<Value>);

/// Everything the binary and the book need to know about the sections.
#[derive(Debug)]
pub struct Registry {
    /// Every section, in chapter order.
    pub sections: &'static [Reproduction],
    /// Values a page may quote that belong to no section (`{{#value <source> <name>}}`): the
    /// source's name and the function that gives its values.
    pub sources: &'static [ValueSource],
    /// The generated pages the sections add.
    pub pages: &'static [GeneratedPage],
}

impl Registry {
    /// The entry for `id`, or an error listing the valid ids.
    pub fn find(&self, id: &str) -> Result<&'static Reproduction> {
        self.sections
            .iter()
            .find(|r| r.id == id)
            .ok_or_else(|| Error::UnknownId {
                id: id.to_string(),
                valid: self.sections.iter().map(|r| r.id.to_string()).collect(),
            })
    }

    /// The values of the non-section source `name`, if there is one.
    pub fn source(&self, name: &str) -> Option<Vec<Value>> {
        self.sources
            .iter()
            .find(|(n, _)| *n == name)
            .map(|(_, f)| f())
    }

    /// The generated page with tag `tag`, if a section adds one.
    pub fn page(&self, tag: &str) -> Option<&GeneratedPage> {
        self.pages.iter().find(|p| p.tag == tag)
    }
}
