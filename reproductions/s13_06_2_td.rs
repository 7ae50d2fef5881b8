//! 13.6.2: TD prediction on random walks (in progress).

use super::Ctx;
use crate::Result;
use crate::report::Report;

/// Runs 13.6.2.
pub fn run(_ctx: &Ctx) -> Result<Report> {
    Err(crate::Error::InvalidConfig {
        field: "13.6.2",
        reason: "not yet implemented".into(),
    })
}
