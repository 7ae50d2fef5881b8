//! The settings a results directory was written with, so that `rlbook check` reruns each
//! section as it was run rather than at the defaults.

use anyhow::{Context, Result};
use rlbook::section::{Ctx, Reproduction};
use std::path::Path;

/// `ctx` with the base seed, seed count and config that `<results>/<id>/summary.json` records
/// (its `run.base_seed`, the seed count of its `config` as the section's typed config reads it:
/// [`rlbook::section::Reproduction::seed_count`], and every field of its `config`, applied as
/// `--set` applies one). A section whose summary records no base seed
/// (one not on the section contract) was run at the defaults, and keeps `ctx` as it is.
pub fn ctx_for(results: &Path, r: &Reproduction, ctx: &Ctx) -> Result<Ctx> {
    let path = results.join(r.id).join("summary.json");
    let text =
        rlbook::fsx::read_regular(&path).with_context(|| format!("reading {}", path.display()))?;
    let summary = rlbook::report::strict_json::parse(&text)
        .with_context(|| format!("parsing {}", path.display()))?;
    let scalars = &summary["scalars"];
    let Some(base_seed) = scalars["run"]["base_seed"].as_u64() else {
        return Ok(ctx.clone());
    };
    let seeds = r
        .seed_count
        .map(|count| (count.recorded)(&scalars["config"]))
        .transpose()
        .with_context(|| format!("{}: reading its config's seed count", path.display()))?;
    // The whole recorded config, field by field, through the same typed path as `--set`: a
    // directory written with settings of its own is rerun with them, not the chapter's.
    let sets = match &scalars["config"] {
        serde_json::Value::Object(fields) => fields
            .iter()
            .map(|(name, value)| (name.clone(), value.to_string()))
            .collect(),
        _ => ctx.sets.clone(),
    };
    Ok(Ctx {
        seed: base_seed,
        seeds: seeds.or(ctx.seeds),
        sets,
        ..ctx.clone()
    })
}
