//! The performance page's values and claims (`results/perf/values.json`, `claims.json`, quoted
//! as `{{#value perf …}}` and `{{#claim perf …}}`), computed from the same measurements as its
//! tables: criterion's estimates and the peers' timings.

use super::{Measurements, PPO_CONFIGS, SECTION_ROWS};
use crate::Result;
use crate::report::claims::{Check, Claims, Rel};
use crate::report::values::Value;
use crate::results::Derived;

/// Sections whose loops are tabular or bandit loops (no network).
fn is_tabular(section: &str) -> bool {
    !(section.starts_with("13.7") || section.starts_with("13.8"))
}

/// The middle value of `xs` (the mean of the two middle values for an even count).
pub fn median(xs: &[f64]) -> f64 {
    let mut v = xs.to_vec();
    v.sort_by(f64::total_cmp);
    match v.len() {
        0 => f64::NAN,
        n if n % 2 == 1 => v[n / 2],
        n => 0.5 * (v[n / 2 - 1] + v[n / 2]),
    }
}

/// The network rows of the kernel table (batch of one, batched, a whole DQN step).
const NET_ROWS: [&str; 3] = [
    "nn_forward_4_64_64_2/batch_1",
    "nn_forward_4_64_64_2/batch_64",
    "dqn_train_step_4_64_64_2/batch_64_adam",
];

/// Everything the page's prose quotes; `None` where a measurement is missing (the tables list
/// it).
pub fn derive(m: &Measurements) -> Result<Option<Derived>> {
    let (benches, peers, pairs) = (&m.benches, &m.peers, &m.pairs);
    let speedup = |id: &str| m.pair(id).map(|(ours, theirs)| theirs / ours);
    let mut tabular = Vec::new();
    let mut networks = Vec::new();
    for row in SECTION_ROWS {
        let Some(s) = speedup(row.bench) else {
            return Ok(None);
        };
        if is_tabular(row.section) {
            tabular.push(s);
        } else {
            networks.push(s);
        }
    }
    for (id, b) in benches.range("env_step/".to_string().."env_step0".to_string()) {
        if let (Some(p), Some(_)) = (peers.get(id), b.elements) {
            tabular.push(p.seconds / b.median_s);
        }
    }
    let mut net = Vec::new();
    for id in NET_ROWS {
        let Some(s) = speedup(id) else {
            return Ok(None);
        };
        net.push(s);
    }
    networks.extend(&net);
    let gflops = |id: &str| {
        benches
            .get(id)
            .and_then(|b| b.elements.map(|e| e / b.median_s / 1e9))
    };
    let (Some(step), Some(matmul), Some(no_fma), Some(fma256)) = (
        gflops("dqn_train_step_4_64_64_2/batch_64_adam"),
        gflops("nn_matmul_128x64x64/separate"),
        gflops("f32_peak_no_fma/mul_add_chains"),
        gflops("f32_peak_fma256/fma_chains"),
    ) else {
        return Ok(None);
    };
    let mut ppo = Vec::new();
    for (config, update) in PPO_CONFIGS {
        let (Some(ours), Some((sb3, ..))) =
            (m.ppo_speed(update), super::data::sb3_speed(&m.sb3, config))
        else {
            return Ok(None);
        };
        ppo.push((ours, sb3));
    }
    let (Some(ppo_a), Some(ppo_b)) = (pairs.get("ppo-A"), pairs.get("ppo-B")) else {
        return Ok(None);
    };
    let min = |xs: &[f64]| xs.iter().copied().fold(f64::INFINITY, f64::min);
    let max = |xs: &[f64]| xs.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let (tab_median, net_median) = (median(&tabular), median(&networks));
    let ratio = |name: &str, x: f64, method: &str| Value::number(name, x, "×", method, 0);
    let values = vec![
        ratio(
            "speedup.tabular_min",
            min(&tabular),
            "smallest speed-up of the tabular and bandit loops and the environment steps",
        ),
        ratio(
            "speedup.tabular_max",
            max(&tabular),
            "largest speed-up of the tabular and bandit loops and the environment steps",
        ),
        ratio(
            "speedup.tabular_median",
            tab_median,
            "median speed-up of the tabular and bandit loops and the environment steps",
        ),
        ratio(
            "speedup.networks_median",
            net_median,
            "median speed-up of the workloads with a network",
        ),
        ratio(
            "speedup.forward_batch_1",
            net[0],
            "criterion median against PyTorch",
        ),
        ratio(
            "speedup.forward_batch_64",
            net[1],
            "criterion median against PyTorch",
        ),
        Value::number(
            "dqn_step.share_of_fused_peak",
            100.0 * step / fma256,
            "%",
            "matrix-product GFLOP/s of the step (fused multiply-adds) over f32_peak_fma256",
            0,
        ),
        Value::number(
            "matmul.share_of_separate_peak",
            100.0 * matmul / no_fma,
            "%",
            "GFLOP/s of nn_matmul_128x64x64/separate over f32_peak_no_fma",
            0,
        ),
        Value::number(
            "ppo.ours_b_over_a",
            ppo[1].0 / ppo[0].0,
            "",
            "rlbook's steps/s of config B over config A",
            2,
        ),
        Value::number(
            "ppo.sb3_b_over_a",
            ppo[1].1 / ppo[0].1,
            "",
            "stable-baselines3's steps/CPU-s of config B over config A",
            2,
        ),
    ];
    let mut values = values;
    for (config, p) in [("A", ppo_a), ("B", ppo_b)] {
        let (m, lo, hi) = p.ratio;
        let what = format!(
            "stable-baselines3's CPU seconds over rlbook's for config {config}, whole processes alternated, over {} rounds",
            p.rounds
        );
        values.push(ratio(
            &format!("ppo.side_by_side_{config}"),
            m,
            &format!("median of {what}"),
        ));
        values.push(ratio(
            &format!("ppo.side_by_side_{config}_min"),
            lo,
            &format!("smallest of {what}"),
        ));
        values.push(ratio(
            &format!("ppo.side_by_side_{config}_max"),
            hi,
            &format!("largest of {what}"),
        ));
    }
    let mut claims = Claims::new(&values);
    claims.add(
        "tabular_gain_most",
        "the tabular and bandit loops and the environment steps gain the most: their median speed-up is {speedup.tabular_median}× (from {speedup.tabular_min}× to {speedup.tabular_max}×), against {speedup.networks_median}× for the workloads with a network",
        Check::Compare {
            left: tab_median,
            rel: Rel::Greater,
            right: net_median,
        },
    );
    claims.add(
        "batching_narrows_the_gap",
        "the forward pass gains {speedup.forward_batch_1}× at a batch of one state and only {speedup.forward_batch_64}× on a batch",
        Check::Compare {
            left: net[0],
            rel: Rel::Greater,
            right: net[1],
        },
    );
    claims.add(
        "ppo_b_costs_us_more_than_sb3",
        "config B takes ours to {ppo.ours_b_over_a} times config A's steps per second and stable-baselines3 to {ppo.sb3_b_over_a} times, so B costs ours relatively more",
        Check::Compare {
            left: ppo[1].0 / ppo[0].0,
            rel: Rel::Less,
            right: ppo[1].1 / ppo[0].1,
        },
    );
    // Config B was to run at least 20 times as fast as stable-baselines3; the sentence says
    // which side of that the side-by-side median fell on, and the check confirms it.
    let goal = 20.0;
    let b = ppo_b.ratio.0;
    // A range needs at least two rounds; one round is said as one.
    let spread = if ppo_b.rounds > 1 {
        "(from {ppo.side_by_side_B_min}× to {ppo.side_by_side_B_max}× over the rounds)"
    } else {
        "(in a single round, so without a range)"
    };
    let (side, rel) = if b >= goal {
        ("at least", Rel::AtLeast)
    } else {
        ("less than", Rel::Less)
    };
    claims.add(
        "ppo_b_side_by_side",
        &format!(
            "timed side by side, config B trains and evaluates {{ppo.side_by_side_B}}× faster than stable-baselines3 in CPU time {spread}, so {side} 20 times as fast"
        ),
        Check::Compare { left: b, rel, right: goal },
    );
    let claims = claims.finish()?;
    Ok(Some(Derived {
        values,
        claims,
        figures: Vec::new(),
    }))
}

#[cfg(test)]
mod tests {
    use std::path::Path;

    /// The committed `results/perf/values.json` and `claims.json` are what the committed
    /// measurements give, and every claim holds: a new peer or benchmark file without `rlbook
    /// perf` (or `rlbook claims perf`) fails here.
    #[test]
    fn the_committed_values_and_claims_are_derived_from_the_committed_measurements() {
        let root = Path::new(env!("CARGO_MANIFEST_DIR"));
        let results = root.join("results");
        let m = super::Measurements::load(&results, &root.join("tools/peers/results")).unwrap();
        let d = super::derive(&m)
            .unwrap()
            .expect("every measurement is committed");
        let values = crate::results::load_values(&results, "perf").unwrap();
        let claims = crate::results::load_claims(&results, "perf").unwrap();
        assert_eq!(
            serde_json::to_value(&d.values).unwrap(),
            serde_json::to_value(&values).unwrap(),
            "results/perf/values.json is stale: run `cargo run --release -- claims perf`"
        );
        assert_eq!(
            d.claims, claims,
            "results/perf/claims.json is stale: run `cargo run --release -- claims perf`"
        );
        assert!(d.claims.iter().all(|c| c.holds), "{:?}", d.claims);
    }

    #[test]
    fn median_of_odd_and_even_counts() {
        assert_eq!(super::median(&[3.0, 1.0, 2.0]), 2.0);
        assert_eq!(super::median(&[4.0, 1.0, 2.0, 3.0]), 2.5);
        assert!(super::median(&[]).is_nan());
    }
}
