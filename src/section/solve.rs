//! The section contract for a deterministic section: one that solves a known model once, with
//! no seeds and no variants to run over them (dynamic programming on a given MDP).
//!
//! A [`Solve`] has a typed config (written whole as the summary's `config` and read back
//! typed), a solve that writes its tables (through [`super::tables`], so they read back into
//! their records), text files and figures and returns one typed [`Solve::Solution`] (the
//! summary's `solution`: the numbers no table row holds), and a derivation that reads only
//! typed data ([`Solved`]). The generic [`run`] and [`derive`] do the rest, as
//! [`super::run`] and [`super::derive`] do for an [`super::Experiment`].

use super::{Ctx, tables};
use crate::report::Report;
use crate::results::{Derived, Section};
use crate::{Error, Result};
use serde::Serialize;
use serde::de::DeserializeOwned;

/// The summary's key for a [`Solve::Solution`].
pub const SOLUTION: &str = "solution";

/// A deterministic section (see the module doc).
pub trait Solve: Sized + 'static {
    /// The chapter's section number.
    const ID: &'static str;
    /// Short title, as the summary and the listings show it.
    const TITLE: &'static str;
    /// The settings: serialized whole as the summary's `config`, read back by [`derive`].
    type Config: Serialize + DeserializeOwned;
    /// The numbers of the solve that no table row holds, written as the summary's `solution`.
    type Solution: Serialize + DeserializeOwned;

    /// The chapter's settings.
    fn config() -> Self::Config;
    /// Solves the model: writes the tables, text files and figures into `report` and returns
    /// the rest of the numbers.
    fn solve(config: &Self::Config, report: &mut Report) -> Result<Self::Solution>;
    /// The page's values and checks, from typed data only.
    fn derive(data: &Solved<'_, Self>) -> Result<Derived>;
}

/// What a derivation of a [`Solve`] reads: the config that ran and the solution, typed, and
/// the tables and text files, read into records and as written, whether from the run just
/// made or from the committed files.
pub struct Solved<'a, S: Solve> {
    /// The settings that ran.
    pub config: S::Config,
    /// The numbers of the solve that no table row holds.
    pub solution: S::Solution,
    /// The results the tables and text files are read from.
    pub section: &'a Section,
}

impl<S: Solve> Solved<'_, S> {
    /// Reads `section` (a run's report or its committed files) into typed data.
    pub fn load(section: &Section) -> Result<Solved<'_, S>> {
        let scalar = |key: &str| section.scalars.get(key).cloned().unwrap_or_default();
        let wrong = |key: &str, e: serde_json::Error| {
            Error::format(format!("summary of {}", section.id), format!("{key}: {e}"))
        };
        Ok(Solved {
            config: serde_json::from_value(scalar("config")).map_err(|e| wrong("config", e))?,
            solution: serde_json::from_value(scalar(SOLUTION)).map_err(|e| wrong(SOLUTION, e))?,
            section,
        })
    }

    /// Every row of the table `name` as a record, in file order.
    pub fn table<T: DeserializeOwned>(&self, name: &str) -> Result<Vec<T>> {
        tables::read(self.section, name)
    }

    /// The text file `file` as written (what a page includes verbatim).
    pub fn text(&self, file: &str) -> Result<&str> {
        self.section.text(file)
    }
}

/// Runs the deterministic section `S` (no seeds: `ctx`'s seed and seed count are not used).
pub fn run<S: Solve>(_ctx: &Ctx) -> Result<Report> {
    let config = S::config();
    let mut report = Report::new(S::ID, S::TITLE);
    let solution = S::solve(&config, &mut report)?;
    report.scalar("config", &config);
    report.scalar(SOLUTION, &solution);
    Ok(report)
}

/// Derives the deterministic section `S`'s values and claims from its results.
pub fn derive<S: Solve>(section: &Section) -> Result<Derived> {
    S::derive(&Solved::<S>::load(section)?)
}
