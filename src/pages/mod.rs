//! Generated pages: tables the book shows that are rendered at build time from the committed
//! results and measurements (through [`crate::results::Section`], each section's values and the
//! typed readers of [`perf::data`]), never typed and never written into the book's sources. The
//! book preprocessor expands their tags ([`expand`]) before it numbers the figures, so a
//! generated page may hold figures of its own.

pub mod methods;
pub mod perf;
pub mod threshold;
pub mod timings;

use std::path::{Path, PathBuf};

/// The tags of the generated pages every book has: `{{#methods}}` (13.10.1),
/// `{{#performance}}` (the performance page) and `{{#speed <id>}}` (a section's speed table).
/// Sections add their own ([`crate::section::Registry::pages`]).
pub const TAGS: [&str; 3] = ["methods", "performance", "speed"];

/// Where the Python peers' committed results are (`tools/peers/*.py` write them), relative to
/// the repository root, the parent of `results/`.
pub const PEER_RESULTS: &str = "tools/peers/results";

/// Where the generated pages read from, and the measurements read once per build.
#[derive(Debug)]
pub struct Sources {
    /// The repository's `results/`.
    pub results: PathBuf,
    /// The peers' committed results, `tools/peers/results`.
    pub peers: PathBuf,
    registry: &'static crate::section::Registry,
    measurements: Option<perf::Measurements>,
}

impl Sources {
    /// Pages read from `results` and `peers`, for the sections of `registry`.
    pub fn new(
        results: &Path,
        peers: &Path,
        registry: &'static crate::section::Registry,
    ) -> Sources {
        Sources {
            results: results.to_path_buf(),
            peers: peers.to_path_buf(),
            registry,
            measurements: None,
        }
    }

    /// Whether `kind` is the tag of a generated page (the book's own or a section's).
    pub fn is_page(&self, kind: &str) -> bool {
        TAGS.contains(&kind) || self.registry.page(kind).is_some()
    }

    fn measurements(&mut self) -> crate::Result<&perf::Measurements> {
        if self.measurements.is_none() {
            self.measurements = Some(perf::Measurements::load(&self.results, &self.peers)?);
        }
        Ok(self.measurements.as_ref().expect("just loaded"))
    }

    /// Renders the generated-page tag `kind` with its argument `rest`; `None` when `kind` is
    /// not a generated page's tag ([`Sources::is_page`]).
    pub fn render(&mut self, kind: &str, rest: &str) -> Option<Result<String, String>> {
        let no_argument = |out: crate::Result<String>| {
            if rest.is_empty() {
                out.map_err(|e| e.to_string())
            } else {
                Err(format!("{{{{#{kind}}}}} takes nothing, got {rest:?}"))
            }
        };
        Some(match kind {
            "methods" => no_argument(methods::table(&self.results, self.registry.sections)),
            "performance" => no_argument(
                self.measurements()
                    .and_then(perf::page)
                    .map(|(md, _missing)| md),
            ),
            "speed" => {
                let mut words = rest.split_whitespace();
                match (words.next(), words.next()) {
                    (Some(id), None) => self
                        .measurements()
                        .and_then(|m| perf::speed(m, id))
                        .map_err(|e| e.to_string()),
                    _ => Err(format!("{{{{#speed}}}} takes <id>, got {rest:?}")),
                }
            }
            _ => {
                let page = self.registry.page(kind)?;
                no_argument((page.render)(&self.results, &self.peers))
            }
        })
    }
}
