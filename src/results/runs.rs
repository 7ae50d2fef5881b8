//! Each run once: a table or list of a section's results that holds one entry per run (or per
//! step of a run) must not list one twice. Every statistic over seeds counts entries, so a row
//! copied into a per-seed table would be counted twice, and a reader that looks a seed up takes
//! whichever copy comes first; the readers of [`super::Section`] refuse such results instead,
//! whatever section they belong to.
//!
//! The rule is read from the results' own shape, the one every section writes:
//! - in a CSV table with a `seed` column, a row is one run of the groups named by the columns
//!   before `seed` (variant, config, policy): its key is its cells up to and including `seed`,
//!   and, in a table of one row per step, the step column right after `seed`
//!   ([`STEP_COLUMNS`]);
//! - in `summary.json`, a list of objects that carry a `seed` is one entry per seed.

use crate::{Error, Result};
use serde_json::Value as Json;
use std::collections::HashMap;

/// The column that names a run's seed.
const SEED: &str = "seed";

/// The names a table of one row per step gives the column after `seed`, which counts the steps
/// of a run (episodes, updates, environment steps): part of a row's key there.
pub const STEP_COLUMNS: &[&str] = &["episode", "update", "timesteps"];

/// Fails, naming the file, both rows and the run, when two rows of the table `file` share a
/// key (see the module's rules). Row numbers are the file's lines, the header being line 1.
pub fn each_row_once(file: &str, columns: &[String], rows: &[Vec<String>]) -> Result<()> {
    let Some(seed) = columns.iter().position(|c| c == SEED) else {
        return Ok(());
    };
    let step = columns
        .get(seed + 1)
        .is_some_and(|c| STEP_COLUMNS.contains(&c.as_str()));
    let width = seed + 1 + usize::from(step);
    let mut first: HashMap<&[String], usize> = HashMap::with_capacity(rows.len());
    for (i, row) in rows.iter().enumerate() {
        let key = &row[..width.min(row.len())];
        if let Some(earlier) = first.insert(key, i) {
            let named: Vec<String> = columns[..key.len()]
                .iter()
                .zip(key)
                .map(|(c, v)| format!("{c} {v}"))
                .collect();
            return Err(Error::format(
                file,
                format!(
                    "row {}: {} is listed twice (first at row {}); a run is counted once",
                    i + 2,
                    named.join(", "),
                    earlier + 2
                ),
            ));
        }
    }
    Ok(())
}

/// Fails, naming the list and the seed, when a list of objects that carry a `seed` anywhere
/// inside `summary` (a `summary.json`'s named results) holds one seed twice.
pub fn each_seed_once(file: &str, summary: &Json) -> Result<()> {
    walk(file, "", summary)
}

fn walk(file: &str, at: &str, v: &Json) -> Result<()> {
    match v {
        Json::Object(map) => {
            for (k, x) in map {
                let here = if at.is_empty() {
                    k.clone()
                } else {
                    format!("{at}.{k}")
                };
                walk(file, &here, x)?;
            }
        }
        Json::Array(items) => {
            let mut seen: Vec<&Json> = Vec::new();
            for (i, item) in items.iter().enumerate() {
                if let Some(seed) = item.get(SEED) {
                    if seen.contains(&seed) {
                        return Err(Error::format(
                            file,
                            format!(
                                "`{at}` lists seed {seed} twice (again at entry {i}); a run is counted once"
                            ),
                        ));
                    }
                    seen.push(seed);
                }
                walk(file, &format!("{at}[{i}]"), item)?;
            }
        }
        _ => {}
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn table(header: &str, rows: &[&str]) -> (Vec<String>, Vec<Vec<String>>) {
        let split = |l: &str| l.split(',').map(str::to_string).collect::<Vec<_>>();
        (split(header), rows.iter().map(|r| split(r)).collect())
    }

    #[test]
    fn a_run_listed_twice_is_refused_and_runs_of_other_groups_are_not() {
        let (c, r) = table(
            "config,seed,mean_reward",
            &["A,0,-150.5", "A,1,-140", "B,0,-160", "B,1,-170"],
        );
        each_row_once("eval.csv", &c, &r).unwrap();
        let (c, mut r) = table("config,seed,mean_reward", &["A,0,-150.5", "A,1,-140"]);
        r.push(vec!["A".into(), "0".into(), "-99".into()]);
        let e = each_row_once("eval.csv", &c, &r).unwrap_err().to_string();
        assert!(
            e.contains("eval.csv: row 4: config A, seed 0 is listed twice (first at row 2)"),
            "{e}"
        );
    }

    #[test]
    fn in_a_table_of_steps_a_step_is_listed_once_per_run() {
        let (c, r) = table(
            "variant,seed,update,avg_reward",
            &["f,0,0,1", "f,0,1,2", "f,1,0,3", "f,1,1,4"],
        );
        each_row_once("progress.csv", &c, &r).unwrap();
        let (c, r) = table(
            "variant,seed,update,avg_reward",
            &["f,0,0,1", "f,0,1,2", "f,0,1,2.5"],
        );
        let e = each_row_once("progress.csv", &c, &r)
            .unwrap_err()
            .to_string();
        assert!(e.contains("row 4: variant f, seed 0, update 1"), "{e}");
        // A table without seeds has no runs to count.
        let (c, r) = table("state,value", &["0,1", "0,1"]);
        each_row_once("v.csv", &c, &r).unwrap();
    }

    #[test]
    fn a_seed_listed_twice_in_a_summary_is_refused() {
        let mut s = serde_json::json!({
            "variants": {"faithful": {"per_seed": [
                {"seed": 0, "greedy": 1.0}, {"seed": 1, "greedy": 0.5}
            ]}},
            "other": [1, 1]
        });
        each_seed_once("summary.json", &s).unwrap();
        s["variants"]["faithful"]["per_seed"][1]["seed"] = 0.into();
        let e = each_seed_once("summary.json", &s).unwrap_err().to_string();
        assert!(
            e.contains("`variants.faithful.per_seed` lists seed 0 twice (again at entry 1)"),
            "{e}"
        );
    }
}
