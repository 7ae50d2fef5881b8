//! The settings a results directory was written with, so that `rlbook check` reruns each
//! section as it was run rather than at the defaults.

use anyhow::{Context, Result};
use rlbook::section::Ctx;
use std::path::Path;

/// `ctx` with the base seed and seed count that `<results>/<id>/summary.json` records (its
/// `run.base_seed` and `config.seeds`). A section whose summary records no base seed (one
/// not yet on the section contract) was run at the defaults, and keeps `ctx` as it is.
pub fn ctx_for(results: &Path, id: &str, ctx: &Ctx) -> Result<Ctx> {
    let path = results.join(id).join("summary.json");
    let text =
        rlbook::fsx::read_regular(&path).with_context(|| format!("reading {}", path.display()))?;
    let summary = rlbook::report::strict_json::parse(&text)
        .with_context(|| format!("parsing {}", path.display()))?;
    let scalars = &summary["scalars"];
    let Some(base_seed) = scalars["run"]["base_seed"].as_u64() else {
        return Ok(ctx.clone());
    };
    let seeds = scalars["config"]["seeds"]
        .as_u64()
        .map(usize::try_from)
        .transpose()
        .with_context(|| format!("{}: config.seeds is out of range", path.display()))?;
    Ok(Ctx {
        seed: base_seed,
        seeds: seeds.or(ctx.seeds),
        ..ctx.clone()
    })
}
