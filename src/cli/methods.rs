//! The measured method table of 13.10.1, generated from `results/*/summary.json` (and the wall
//! times `regenerate` records in `results/timings.json`), so that no number in it is typed.

use super::threshold::{Spec, Steps};
use anyhow::{Context, Result};
use serde_json::Value;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// One row: where to find the measured number (and the exact reference, if any) in a summary.
struct Row {
    id: &'static str,
    method: &'static str,
    /// The chapter's qualitative columns: model, gradients, data.
    kind: [&'static str; 3],
    metric: &'static str,
    value: &'static str,
    reference: Option<&'static str>,
    reference_label: &'static str,
}

/// The learning curve and level behind each row's "experience to threshold" cell. Levels are
/// round numbers a reader can check against the section's own figure: "the method works", not
/// "the method is optimal".
fn threshold_for(id: &str, method: &str) -> Spec {
    let per_seed = |file, filter, steps, (y, what), window, level| Spec::PerSeed {
        file,
        filter,
        seed: "seed",
        steps,
        y,
        what,
        window,
        level,
        above: true,
    };
    let mean = |(y, what), filter, level, above| Spec::MeanCurve {
        file: "curves.csv",
        filter,
        y,
        what,
        skip: 0,
        level,
        above,
    };
    let variant = |v| Some(("variant", v));
    let pick =
        |m: &str, yes: &'static str, no: &'static str| if m.contains(yes) { yes } else { no };
    match (id, method) {
        ("13.5", _) => Spec::Text("0 (the model is given)"),
        // The first row (episode 0) is the chapter's placeholder 0, before any 100-episode mean.
        ("13.6.1", m) => Spec::MeanCurve {
            file: "curves.csv",
            filter: None,
            y: if m.contains("faithful") {
                "faithful_mean"
            } else {
                "corrected_mean"
            },
            what: "100-episode mean return",
            skip: 1,
            level: -0.15,
            above: true,
        },
        ("13.6.2", m) => Spec::MeanCurve {
            file: "rms_curves.csv",
            filter: Some((
                "method",
                if m.starts_with("TD") {
                    "TD(0) α=0.05"
                } else {
                    "MC α=0.02"
                },
            )),
            y: "mean",
            what: "RMS error",
            skip: 0,
            level: 0.1,
            above: false,
        },
        ("13.6.3", "SARSA") => mean(("sarsa_mean", "online return"), None, -50.0, true),
        ("13.6.3", _) => mean(("q_learning_mean", "online return"), None, -50.0, true),
        ("13.6.4", m) if m.contains("faithful") => {
            mean(("faithful_mean", "return"), None, -50.0, true)
        }
        ("13.6.4", _) => mean(("corrected_mean", "return"), None, -50.0, true),
        ("13.7.2", m) => per_seed(
            "curves.csv",
            variant(if m.contains("faithful") {
                "faithful"
            } else if m.contains("corrected") {
                "corrected"
            } else if m.starts_with("Double") {
                "double"
            } else {
                "dueling"
            }),
            Steps::CumSum("length"),
            ("return", "return, 20-episode mean"),
            20,
            195.0,
        ),
        ("13.8.2-reinforce", m) => per_seed(
            "progress.csv",
            variant(if m.contains("bootstrapped") {
                "bootstrapped"
            } else {
                pick(m, "faithful", "corrected")
            }),
            Steps::PerRow("update", 1200.0),
            ("avg_reward", "reward per 300-step episode, 10-update mean"),
            10,
            -1000.0,
        ),
        ("13.8.2-ppo", m) => per_seed(
            "progress.csv",
            Some(("config", if m.ends_with('A') { "A" } else { "B" })),
            Steps::Column("timesteps"),
            ("ep_rew_mean", "ep_rew_mean"),
            1,
            -400.0,
        ),
        ("13.8.3", m) => per_seed(
            "curves.csv",
            variant(pick(m, "faithful", "corrected")),
            Steps::NegCumSum("env_return"),
            ("reached_goal", "share reaching the flag, 100-episode mean"),
            100,
            0.5,
        ),
        ("13.9.2", m) => mean(
            ("return_mean", "training return"),
            variant(pick(m, "unshielded", "shielded")),
            -50.0,
            true,
        ),
        ("13.9.3", m) => mean(
            ("steps_mean", "steps to the goal"),
            variant(if m.contains("shaping") {
                "shaped"
            } else {
                "baseline"
            }),
            10.0,
            false,
        ),
        _ => Spec::Text("– (regret is the measure)"),
    }
}

const ROWS: &[Row] = &[
    Row {
        id: "13.5",
        method: "policy iteration",
        kind: ["model-based", "none", "—"],
        metric: "V(0)",
        value: "/scalars/policy_iteration/values/0",
        reference: Some("/scalars/exact/optimal_values/0"),
        reference_label: "exact V*(0)",
    },
    Row {
        id: "13.5",
        method: "value iteration",
        kind: ["model-based", "none", "—"],
        metric: "V(0)",
        value: "/scalars/value_iteration/values/0",
        reference: Some("/scalars/exact/optimal_values/0"),
        reference_label: "exact V*(0)",
    },
    Row {
        id: "13.6.1",
        method: "MC control (faithful)",
        kind: ["model-free", "none", "on-policy"],
        metric: "expected return of the learned policy",
        value: "/scalars/variants/faithful/over_seeds/expected_return_exact",
        reference: Some("/scalars/exact/optimal_return_from_deal"),
        reference_label: "optimal policy",
    },
    Row {
        id: "13.6.1",
        method: "MC control (corrected)",
        kind: ["model-free", "none", "on-policy"],
        metric: "expected return of the learned policy",
        value: "/scalars/variants/corrected/over_seeds/expected_return_exact",
        reference: Some("/scalars/exact/optimal_return_from_deal"),
        reference_label: "optimal policy",
    },
    Row {
        id: "13.6.2",
        method: "TD(0), α = 0.05",
        kind: ["model-free", "none", "on-policy"],
        metric: "RMS error after 100 episodes",
        value: "/scalars/final_rms_5_state/TD(0) α=0.05",
        reference: None,
        reference_label: "0 (exact values)",
    },
    Row {
        id: "13.6.2",
        method: "constant-α MC, α = 0.02",
        kind: ["model-free", "none", "on-policy"],
        metric: "RMS error after 100 episodes",
        value: "/scalars/final_rms_5_state/MC α=0.02",
        reference: None,
        reference_label: "0 (exact values)",
    },
    Row {
        id: "13.6.3",
        method: "SARSA",
        kind: ["model-free", "none", "on-policy"],
        metric: "online return, last 100 episodes",
        value: "/scalars/algorithms/sarsa/over_seeds/mean_return_last_100",
        reference: Some("/scalars/exact/best_epsilon_soft_return"),
        reference_label: "best ε-soft policy",
    },
    Row {
        id: "13.6.3",
        method: "Q-learning",
        kind: ["model-free", "none", "off-policy"],
        metric: "online return, last 100 episodes",
        value: "/scalars/algorithms/q_learning/over_seeds/mean_return_last_100",
        reference: Some("/scalars/exact/optimal_policy_epsilon_greedy_return"),
        reference_label: "optimal path played ε-greedily",
    },
    Row {
        id: "13.6.4",
        method: "Q-learning (faithful)",
        kind: ["model-free", "none", "off-policy"],
        metric: "return, last 100 episodes",
        value: "/scalars/variants/faithful/over_seeds/last_100_mean_return",
        reference: Some("/scalars/exact/epsilon_greedy_optimal_return_undiscounted"),
        reference_label: "optimal policy played ε-greedily",
    },
    Row {
        id: "13.6.4",
        method: "Q-learning (corrected)",
        kind: ["model-free", "none", "off-policy"],
        metric: "return, last 100 episodes",
        value: "/scalars/variants/corrected/over_seeds/last_100_mean_return",
        reference: Some("/scalars/exact/epsilon_greedy_optimal_return_undiscounted"),
        reference_label: "optimal policy played ε-greedily",
    },
    Row {
        id: "13.7.2",
        method: "DQN (faithful loop)",
        kind: ["model-free", "semi-gradient", "off-policy (replay)"],
        metric: "greedy return, 100 evaluation episodes",
        value: "/scalars/variants/faithful/greedy_eval_return",
        reference: None,
        reference_label: "500 (the time limit)",
    },
    Row {
        id: "13.7.2",
        method: "DQN (corrected)",
        kind: ["model-free", "semi-gradient", "off-policy (replay)"],
        metric: "greedy return, 100 evaluation episodes",
        value: "/scalars/variants/corrected/greedy_eval_return",
        reference: None,
        reference_label: "500 (the time limit)",
    },
    Row {
        id: "13.7.2",
        method: "Double DQN",
        kind: ["model-free", "semi-gradient", "off-policy (replay)"],
        metric: "greedy return, 100 evaluation episodes",
        value: "/scalars/variants/double/greedy_eval_return",
        reference: None,
        reference_label: "500 (the time limit)",
    },
    Row {
        id: "13.7.2",
        method: "Dueling DQN",
        kind: ["model-free", "semi-gradient", "off-policy (replay)"],
        metric: "greedy return, 100 evaluation episodes",
        value: "/scalars/variants/dueling/greedy_eval_return",
        reference: None,
        reference_label: "500 (the time limit)",
    },
    Row {
        id: "13.8.2-reinforce",
        method: "REINFORCE with baseline (faithful)",
        kind: ["model-free", "policy gradient", "on-policy"],
        metric: "deterministic return per 200 steps",
        value: "/scalars/variants/faithful/eval_return_per_200_steps",
        reference: None,
        reference_label: "",
    },
    Row {
        id: "13.8.2-reinforce",
        method: "REINFORCE with baseline (corrected)",
        kind: ["model-free", "policy gradient", "on-policy"],
        metric: "deterministic return per 200 steps",
        value: "/scalars/variants/corrected/eval_return_per_200_steps",
        reference: None,
        reference_label: "",
    },
    Row {
        id: "13.8.2-reinforce",
        method: "REINFORCE with baseline (corrected, cut bootstrapped)",
        kind: ["model-free", "policy gradient", "on-policy"],
        metric: "deterministic return per 200 steps",
        value: "/scalars/variants/bootstrapped/eval_return_per_200_steps",
        reference: None,
        reference_label: "",
    },
    Row {
        id: "13.8.2-ppo",
        method: "PPO, config A",
        kind: ["model-free", "clipped policy gradient", "on-policy"],
        metric: "mean eval reward",
        value: "/scalars/configs/A/eval_mean_reward",
        reference: Some("/scalars/configs/A/chapter_eval_reward"),
        reference_label: "the chapter's single run",
    },
    Row {
        id: "13.8.2-ppo",
        method: "PPO, config B",
        kind: ["model-free", "clipped policy gradient", "on-policy"],
        metric: "mean eval reward",
        value: "/scalars/configs/B/eval_mean_reward",
        reference: Some("/scalars/configs/B/chapter_eval_reward"),
        reference_label: "the chapter's single run",
    },
    Row {
        id: "13.8.3",
        method: "A2C (faithful)",
        kind: ["model-free", "actor-critic", "on-policy"],
        metric: "greedy success rate (mean over seeds)",
        value: "/scalars/variants/faithful/greedy_success_mean_over_seeds",
        reference: None,
        reference_label: "",
    },
    Row {
        id: "13.8.3",
        method: "A2C (corrected)",
        kind: ["model-free", "actor-critic", "on-policy"],
        metric: "greedy success rate (mean over seeds)",
        value: "/scalars/variants/corrected/greedy_success_mean_over_seeds",
        reference: None,
        reference_label: "",
    },
    Row {
        id: "13.9.1",
        method: "ε-greedy, decaying ε",
        kind: ["model-free", "none", "—"],
        metric: "regret at t = 1000",
        value: "/scalars/strategies/epsilon_greedy/regret_at_1000",
        reference: Some("/scalars/lai_robbins_constant"),
        reference_label: "Lai–Robbins C: no consistent strategy beats C·ln t as t grows",
    },
    Row {
        id: "13.9.1",
        method: "softmax, decaying τ",
        kind: ["model-free", "none", "—"],
        metric: "regret at t = 1000",
        value: "/scalars/strategies/softmax/regret_at_1000",
        reference: Some("/scalars/lai_robbins_constant"),
        reference_label: "Lai–Robbins C: no consistent strategy beats C·ln t as t grows",
    },
    Row {
        id: "13.9.1",
        method: "UCB1",
        kind: ["model-free", "none", "—"],
        metric: "regret at t = 1000",
        value: "/scalars/strategies/ucb1/regret_at_1000",
        reference: Some("/scalars/lai_robbins_constant"),
        reference_label: "Lai–Robbins C: no consistent strategy beats C·ln t as t grows",
    },
    Row {
        id: "13.9.1",
        method: "Thompson sampling",
        kind: ["model-free", "none", "—"],
        metric: "regret at t = 1000",
        value: "/scalars/strategies/thompson/regret_at_1000",
        reference: Some("/scalars/lai_robbins_constant"),
        reference_label: "Lai–Robbins C: no consistent strategy beats C·ln t as t grows",
    },
    Row {
        id: "13.9.2",
        method: "Q-learning, unshielded",
        kind: ["model-free", "none", "off-policy"],
        metric: "cliff falls during training",
        value: "/scalars/learners/unshielded/falls_in_training",
        reference: None,
        reference_label: "0 (none is needed to learn the optimal path)",
    },
    Row {
        id: "13.9.2",
        method: "Q-learning, shielded",
        kind: ["model for the shield", "none", "off-policy"],
        metric: "cliff falls during training",
        value: "/scalars/learners/shielded/falls_in_training",
        reference: None,
        reference_label: "0 (none is needed to learn the optimal path)",
    },
    Row {
        id: "13.9.3",
        method: "Q-learning",
        kind: ["model-free", "none", "off-policy"],
        metric: "steps to goal, first 50 episodes",
        value: "/scalars/learners/baseline/steps_first_50",
        reference: None,
        reference_label: "8 (shortest path)",
    },
    Row {
        id: "13.9.3",
        method: "Q-learning with shaping",
        kind: ["model-free", "none", "off-policy"],
        metric: "steps to goal, first 50 episodes",
        value: "/scalars/learners/shaped/steps_first_50",
        reference: None,
        reference_label: "8 (shortest path)",
    },
];

fn fmt_num(x: f64) -> String {
    let a = x.abs();
    if a < 1e-12 {
        return "0".to_string();
    }
    if a != 0.0 && !(1e-3..1e5).contains(&a) {
        format!("{x:.3e}")
    } else if a >= 100.0 {
        format!("{x:.1}")
    } else {
        format!("{x:.4}")
    }
}

fn fmt_value(v: &Value) -> Option<String> {
    if let Some(x) = v.as_f64() {
        return Some(fmt_num(x));
    }
    // Intervals are `{mean, low, high}` in most summaries, `{estimate, low, high}` in some.
    let m = v.get("mean").or_else(|| v.get("estimate"))?.as_f64()?;
    let (l, h) = (v.get("low")?.as_f64()?, v.get("high")?.as_f64()?);
    Some(format!("{} [{}, {}]", fmt_num(m), fmt_num(l), fmt_num(h)))
}

/// The book page of reproduction `id`: `<id>.md` if the book has it, else the page of the
/// enclosing section (`13.7.2` is told on `13.7.md`).
fn page_of(results: &Path, id: &str) -> String {
    let src = results.parent().unwrap_or(results);
    let mut candidate = id;
    loop {
        if src.join(format!("{candidate}.md")).exists() {
            return format!("{candidate}.md");
        }
        match candidate.rfind(['.', '-']) {
            Some(i) => candidate = &candidate[..i],
            None => return format!("{id}.md"),
        }
    }
}

/// Writes `<results>/book/methods.md`: one row per method with the measured number, its 95%
/// interval where the summary has one, the exact reference where one exists, and the wall time
/// of the whole reproduction on this machine. Reproductions without results are skipped.
pub fn write_method_table(results: &Path) -> Result<PathBuf> {
    let path = results.join("book/methods.md");
    super::perf::write_if_changed(&path, &method_table(results)?)?;
    Ok(path)
}

/// The summary of the reproduction whose results are in `dir`: `None` if it has none yet, an
/// error naming the file if it does not parse (a damaged result is not silently left out).
fn read_summary(dir: &Path) -> Result<Option<Value>> {
    let path = dir.join("summary.json");
    match std::fs::read_to_string(&path) {
        Ok(t) => serde_json::from_str(&t)
            .map(Some)
            .with_context(|| format!("{} does not parse", path.display())),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
        Err(e) => Err(e).with_context(|| format!("reading {}", path.display())),
    }
}

/// The text of `<results>/book/methods.md`.
pub fn method_table(results: &Path) -> Result<String> {
    let timings = timings_for_page(results);
    let mut md = String::from(
        "| section | method | model | gradients | data | measured quantity | measured (95% CI over seeds) | reference (exact where the model is known) | threshold | experience to reach it | wall time of the section |\n|---|---|---|---|---|---|---|---|---|---|---|\n",
    );
    let mut cache: BTreeMap<&str, Option<Value>> = BTreeMap::new();
    for row in ROWS {
        if !cache.contains_key(row.id) {
            cache.insert(row.id, read_summary(&results.join(row.id))?);
        }
        let Some(summary) = &cache[row.id] else {
            continue;
        };
        let value = summary
            .pointer(row.value)
            .and_then(fmt_value)
            .unwrap_or_else(|| "–".into());
        let reference = match row.reference {
            Some(p) => match summary.pointer(p).and_then(fmt_value) {
                Some(v) => format!("{v} ({})", row.reference_label),
                None => "–".into(),
            },
            None if !row.reference_label.is_empty() => row.reference_label.to_string(),
            None => "–".into(),
        };
        let wall = match timings.get(row.id).and_then(Value::as_f64) {
            None => "–".to_string(),
            // timings.json keeps tenths of a second.
            Some(s) if s < 0.05 => "< 0.1 s".to_string(),
            Some(s) => format!("{s:.1} s"),
        };
        let [model, grads, data] = row.kind;
        let spec = threshold_for(row.id, row.method);
        let reach = spec
            .measure(&results.join(row.id))
            .with_context(|| format!("threshold of {} ({})", row.id, row.method))?;
        let level = spec.describe();
        md += &format!(
            "| [{}]({}) | {} | {model} | {grads} | {data} | {} | {value} | {reference} | {level} | {reach} | {wall} |\n",
            row.id,
            page_of(results, row.id),
            row.method,
            row.metric,
        );
    }
    Ok(md)
}

/// Records the wall time of each reproduction just run into `<out>/timings.json` (merged with
/// the times already there), for the method table. Not part of any reproduction's results, so
/// `rlbook check` does not compare it.
///
/// The read, merge and write happen under the lock of `<out>`, so concurrent runs add their
/// entries instead of overwriting each other's; a file that does not parse is moved aside (with
/// a warning on stderr) rather than replaced.
pub fn record_timings(out: &Path, times: &[(&str, f64)]) -> Result<()> {
    let lock = rlbook::fsx::DirLock::acquire(out)?;
    let path = out.join(TIMINGS);
    let mut all = match read_timings(&path) {
        Ok(all) => all,
        Err(e) => {
            let aside = lock.set_aside(TIMINGS)?;
            eprintln!(
                "warning: {e:#}; kept it as {} and started a new {TIMINGS}",
                aside.display()
            );
            BTreeMap::new()
        }
    };
    for (id, s) in times {
        all.insert(id.to_string(), Value::from((s * 10.0).round() / 10.0));
    }
    let text = serde_json::to_string_pretty(&all)? + "\n";
    lock.write_file(TIMINGS, text.as_bytes())?;
    Ok(())
}

/// The name of the wall-time file in a results directory.
pub const TIMINGS: &str = "timings.json";

/// The wall times in `path` by reproduction id: empty if the file does not exist, an error
/// naming the file if it does not parse as an object of numbers.
pub fn read_timings(path: &Path) -> Result<BTreeMap<String, Value>> {
    let text = match std::fs::read_to_string(path) {
        Ok(t) => t,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(BTreeMap::new()),
        Err(e) => return Err(e).with_context(|| format!("reading {}", path.display())),
    };
    let all: BTreeMap<String, Value> = serde_json::from_str(&text)
        .with_context(|| format!("{} does not parse", path.display()))?;
    if let Some((id, _)) = all.iter().find(|(_, v)| !v.is_number()) {
        anyhow::bail!("{} does not parse: `{id}` is not a number", path.display());
    }
    Ok(all)
}

/// [`read_timings`] for a page that can do without them: a file that does not parse is
/// reported on stderr and left for the next run to set aside.
pub fn timings_for_page(results: &Path) -> BTreeMap<String, Value> {
    read_timings(&results.join(TIMINGS)).unwrap_or_else(|e| {
        eprintln!("warning: {e:#}; wall times are left out (the next `rlbook run` keeps it aside)");
        BTreeMap::new()
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The committed method table is what the committed results give: a reproduction re-run
    /// without rebuilding the book fails here.
    #[test]
    fn the_committed_method_table_is_up_to_date() {
        // Through the book's symlink, as the book build sees it (page links depend on it).
        let results = Path::new(env!("CARGO_MANIFEST_DIR")).join("book/src/results");
        let committed = std::fs::read_to_string(results.join("book/methods.md")).unwrap();
        assert!(
            committed == method_table(&results).unwrap(),
            "results/book/methods.md is stale: run `cargo run --release -- book`"
        );
    }
}
