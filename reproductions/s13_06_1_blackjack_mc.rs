//! 13.6.1: every-visit Monte-Carlo control on `Blackjack-v1` (in progress).

use super::Ctx;
use crate::Result;
use crate::report::Report;

/// Runs 13.6.1.
pub fn run(_ctx: &Ctx) -> Result<Report> {
    Err(crate::Error::InvalidConfig {
        field: "13.6.1",
        reason: "not yet implemented".into(),
    })
}
