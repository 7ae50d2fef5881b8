//! The performance page's values and claims (`results/perf/values.json`, `claims.json`, quoted
//! as `{{#value perf …}}` and `{{#claim perf …}}`), computed from the same measurements as its
//! tables: criterion's estimates and the peers' timings.

use super::Measurements;
use super::roofline::{self, TARGET};
use super::side_by_side::{PER_STEP, WORK};
use crate::Result;
use crate::quiet::MIN_QUIET_ROUNDS;
use crate::report::claims::{Check, Claims, Rel};
use crate::report::values::Value;
use crate::results::Derived;

/// Side-by-side workloads with a network (the rest are tabular or bandit loops).
fn has_network(workload: &str) -> bool {
    ["13.7", "13.8", "ppo-"]
        .iter()
        .any(|p| workload.starts_with(p))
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

/// Everything the page's prose quotes; `None` where a measurement is missing (the tables list
/// it). Every speed-up against a peer comes from quiet side-by-side rounds only
/// (`m.pairs`); a sentence whose ratios have too few quiet rounds says that they are not
/// measured, and its check is the count of quiet rounds that makes it so.
pub fn derive(m: &Measurements) -> Result<Option<Derived>> {
    let benches = &m.benches;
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
    let need = MIN_QUIET_ROUNDS as u64;
    let names: Vec<&str> = WORK.iter().map(|(n, _)| *n).collect();
    let measured = names.iter().filter(|n| m.pairs.contains_key(**n)).count();
    let ratio = |name: &str, x: f64, method: &str| Value::number(name, x, "×", method, 0);
    let count = |name: &str, x: usize, method: &str| Value::number(name, x as f64, "", method, 0);
    let mut values = vec![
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
        count(
            "quiet.min_rounds",
            MIN_QUIET_ROUNDS,
            "quiet rounds on one processor model a side-by-side ratio needs (rlbook::quiet::MIN_QUIET_ROUNDS)",
        ),
        count("quiet.workloads", names.len(), "side-by-side workloads"),
        count(
            "quiet.workloads_measured",
            measured,
            "side-by-side workloads with enough quiet rounds on the page's processor",
        ),
    ];
    for config in ["A", "B"] {
        let w = format!("ppo-{config}");
        values.push(count(
            &format!("ppo.quiet_rounds_{config}"),
            m.side_by_side.quiet_rounds(&w),
            &format!("quiet side-by-side rounds of {w} on the page's processor"),
        ));
    }
    let mut add_later: Vec<(&str, String, Check)> = Vec::new();

    // The tabular loops against the networks, from the quiet ratios alone.
    let (tab, net): (Vec<&str>, Vec<&str>) = names.iter().partition(|n| !has_network(n));
    let ratios = |ws: &[&str]| -> Option<Vec<f64>> {
        ws.iter()
            .map(|w| m.pairs.get(*w).map(|p| p.ratio.0))
            .collect()
    };
    match (ratios(&tab), ratios(&net)) {
        (Some(t), Some(n)) => {
            let min = t.iter().copied().fold(f64::INFINITY, f64::min);
            let max = t.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            let (tm, nm) = (median(&t), median(&n));
            let what = "of the quiet side-by-side medians of the tabular and bandit workloads";
            values.push(ratio("speedup.tabular_min", min, &format!("smallest {what}")));
            values.push(ratio("speedup.tabular_max", max, &format!("largest {what}")));
            values.push(ratio("speedup.tabular_median", tm, &format!("median {what}")));
            values.push(ratio(
                "speedup.networks_median",
                nm,
                "median of the quiet side-by-side medians of the workloads with a network",
            ));
            add_later.push((
                "tabular_gain_most",
                "timed side by side on a quiet machine, the tabular and bandit loops gain more than the workloads with a network: their median speed-up is {speedup.tabular_median}× (from {speedup.tabular_min}× to {speedup.tabular_max}×), against {speedup.networks_median}× for the workloads with a network".into(),
                Check::Compare { left: tm, rel: Rel::Greater, right: nm },
            ));
        }
        _ => add_later.push((
            "tabular_gain_most",
            "whether the tabular and bandit loops gain more than the workloads with a network is not measured yet: {quiet.workloads_measured} of the {quiet.workloads} side-by-side workloads have the {quiet.min_rounds} quiet rounds a ratio needs".into(),
            Check::Count {
                k: measured as u64,
                n: names.len() as u64,
                at_least: 0,
                at_most: names.len() as u64 - 1,
            },
        )),
    }

    // PPO: what config B costs each side relative to A, and B's speed-up.
    let (rounds_a, rounds_b) = (
        m.side_by_side.quiet_rounds("ppo-A"),
        m.side_by_side.quiet_rounds("ppo-B"),
    );
    match (m.pairs.get("ppo-A"), m.pairs.get("ppo-B")) {
        (Some(a), Some(b)) => {
            let ours = median(&b.ours) / median(&a.ours);
            let sb3 = median(&b.theirs) / median(&a.theirs);
            values.push(Value::number(
                "ppo.ours_b_over_a",
                ours,
                "",
                "rlbook's median CPU seconds of config B over config A, quiet side-by-side rounds",
                2,
            ));
            values.push(Value::number(
                "ppo.sb3_b_over_a",
                sb3,
                "",
                "stable-baselines3's median CPU seconds of config B over config A, quiet side-by-side rounds",
                2,
            ));
            add_later.push((
                "ppo_b_costs_us_more_than_sb3",
                "timed side by side on a quiet machine, config B takes ours {ppo.ours_b_over_a} times config A's CPU time and stable-baselines3 {ppo.sb3_b_over_a} times, so B costs ours relatively more".into(),
                Check::Compare { left: ours, rel: Rel::Greater, right: sb3 },
            ));
        }
        _ => add_later.push((
            "ppo_b_costs_us_more_than_sb3",
            "what config B costs ours and stable-baselines3 relative to config A is not measured yet: configs A and B have {ppo.quiet_rounds_A} and {ppo.quiet_rounds_B} of the {quiet.min_rounds} quiet side-by-side rounds a ratio needs".into(),
            Check::Count {
                k: rounds_a.min(rounds_b) as u64,
                n: need,
                at_least: 0,
                at_most: need - 1,
            },
        )),
    }
    // Config B was to run at least 20 times as fast as stable-baselines3; the sentence says
    // which side of that the quiet median fell on, or that it is not measured.
    let goal = 20.0;
    match m.pairs.get("ppo-B") {
        Some(p) => {
            let (b, lo, hi) = p.ratio;
            let what = format!(
                "stable-baselines3's CPU seconds over rlbook's for config B, whole processes alternated, over {} quiet rounds on {}",
                p.rounds, p.cpu
            );
            // One decimal, not whole numbers: the sentence sets these beside 20×, and a
            // median of 19.8 shown as "20×" would read as reaching it.
            let near = |name: &str, x: f64, method: &str| Value::number(name, x, "×", method, 1);
            values.push(near("ppo.side_by_side_B", b, &format!("median of {what}")));
            values.push(near("ppo.side_by_side_B_min", lo, &format!("smallest of {what}")));
            values.push(near("ppo.side_by_side_B_max", hi, &format!("largest of {what}")));
            // "At least" and "less than" must hold in every quiet round, not just the median.
            let per_round: Vec<f64> = p.theirs.iter().zip(&p.ours).map(|(t, o)| t / o).collect();
            let fast = per_round.iter().filter(|r| **r >= goal).count();
            let n = per_round.len();
            values.push(Value::number(
                "ppo.side_by_side_B_fast",
                fast as f64,
                "",
                &format!("rounds in which config B ran at least 20 times as fast, of {what}"),
                0,
            ));
            values.push(Value::number(
                "ppo.side_by_side_B_rounds",
                n as f64,
                "",
                &format!("quiet rounds: {what}"),
                0,
            ));
            let (side, check) = if lo >= goal {
                ("at least 20 times as fast in every round", Check::all(fast, n))
            } else if hi < goal {
                ("less than 20 times as fast in every round", Check::none(fast, n))
            } else {
                (
                    "at least 20 times as fast in {ppo.side_by_side_B_fast} of the {ppo.side_by_side_B_rounds} rounds and not in the others",
                    Check::Count { k: fast as u64, n: n as u64, at_least: 1, at_most: n as u64 - 1 },
                )
            };
            add_later.push((
                "ppo_b_side_by_side",
                format!("timed side by side on a quiet machine, config B trains and evaluates {{ppo.side_by_side_B}}× faster than stable-baselines3 in CPU time (from {{ppo.side_by_side_B_min}}× to {{ppo.side_by_side_B_max}}× over the rounds), so {side}"),
                check,
            ));
        }
        None => add_later.push((
            "ppo_b_side_by_side",
            "config B's speed against stable-baselines3 is not measured yet: it has {ppo.quiet_rounds_B} of the {quiet.min_rounds} quiet side-by-side rounds a ratio needs, so whether it runs at least 20 times as fast is open".into(),
            Check::Count {
                k: rounds_b as u64,
                n: need,
                at_least: 0,
                at_most: need - 1,
            },
        )),
    }
    add_later.push(roofline_claim(m, &mut values));
    let rows = m
        .costs
        .as_ref()
        .map(roofline::deep_rows)
        .unwrap_or_default();
    add_later.extend(super::distance::claims(&rows, &mut values));
    add_later.push(env_claim(m, &mut values));
    add_later.push(dqn_claim(m, &mut values));
    let mut claims = Claims::new(&values);
    for (id, template, check) in add_later {
        claims.add(id, &template, check);
    }
    let claims = claims.finish()?;
    Ok(Some(Derived {
        values,
        claims,
        figures: Vec::new(),
    }))
}

/// The decimals a speed-up is shown with: whole numbers from 10× up, so that a ratio near or
/// below one (a slower side) still reads as what it is.
fn ratio_digits(x: f64) -> u8 {
    if x >= 10.0 {
        0
    } else if x >= 1.0 {
        1
    } else {
        2
    }
}

/// The environments' steps against Gymnasium's, from the quiet per-step rounds: with every
/// environment measured, how many step faster in rlbook (by their median ratio) and the range
/// of those ratios; otherwise that they are not measured, with how many are.
fn env_claim(m: &Measurements, values: &mut Vec<Value>) -> (&'static str, String, Check) {
    let envs: Vec<&str> = PER_STEP
        .iter()
        .map(|(n, _, _)| *n)
        .filter(|n| n.starts_with("env-"))
        .collect();
    let n = envs.len();
    let ratios: Vec<f64> = envs
        .iter()
        .filter_map(|w| m.pairs.get(*w).map(|p| p.ratio.0))
        .collect();
    let count = |name: &str, x: usize, method: &str| Value::number(name, x as f64, "", method, 0);
    values.push(count(
        "quiet.env_workloads",
        n,
        "environments timed side by side against Gymnasium",
    ));
    values.push(count(
        "quiet.env_measured",
        ratios.len(),
        "of those, the ones with enough quiet rounds on the page's processor",
    ));
    let id = "env_steps_side_by_side";
    if ratios.len() < n {
        return (
            id,
            "how fast our environments step against Gymnasium 1.2.3 is not measured yet: {quiet.env_measured} of the {quiet.env_workloads} environments have the {quiet.min_rounds} quiet side-by-side rounds a ratio needs".into(),
            Check::Count {
                k: ratios.len() as u64,
                n: n as u64,
                at_least: 0,
                at_most: n as u64 - 1,
            },
        );
    }
    let faster = ratios.iter().filter(|r| **r > 1.0).count();
    let what = "of the environments' median speed-ups per step against Gymnasium, quiet side-by-side rounds";
    let lo = ratios.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = ratios.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    values.push(count(
        "speedup.env_faster",
        faster,
        "environments whose median speed-up per step is above 1",
    ));
    let ratio =
        |name: &str, x: f64, method: &str| Value::number(name, x, "×", method, ratio_digits(x));
    values.push(ratio("speedup.env_min", lo, &format!("smallest {what}")));
    values.push(ratio("speedup.env_max", hi, &format!("largest {what}")));
    values.push(ratio(
        "speedup.env_median",
        median(&ratios),
        &format!("median {what}"),
    ));
    if faster == n {
        (
            id,
            "timed side by side on a quiet machine, every one of the {quiet.env_workloads} environments takes its steps faster in rlbook than in Gymnasium 1.2.3, from {speedup.env_min}× to {speedup.env_max}× in CPU time per step with start-up included ({speedup.env_median}× for the median environment)".into(),
            Check::all(faster, n),
        )
    } else {
        (
            id,
            "timed side by side on a quiet machine, {speedup.env_faster} of the {quiet.env_workloads} environments take their steps faster in rlbook than in Gymnasium 1.2.3 and the others do not, from {speedup.env_min}× to {speedup.env_max}× in CPU time per step with start-up included".into(),
            Check::Count {
                k: faster as u64,
                n: n as u64,
                at_least: 0,
                at_most: n as u64 - 1,
            },
        )
    }
}

/// The chapter's DQN loop against the chapter's PyTorch loop per environment step, from its
/// quiet rounds: faster in every round, slower in every round, or either depending on the
/// round; or not measured, with its quiet rounds.
fn dqn_claim(m: &Measurements, values: &mut Vec<Value>) -> (&'static str, String, Check) {
    let w = "13.7.2";
    let rounds = m.side_by_side.quiet_rounds(w);
    values.push(Value::number(
        "dqn.quiet_rounds",
        rounds as f64,
        "",
        &format!("quiet side-by-side rounds of the DQN loop ({w}) on the page's processor"),
        0,
    ));
    let id = "dqn_side_by_side";
    let need = MIN_QUIET_ROUNDS as u64;
    let Some(p) = m.pairs.get(w) else {
        return (
            id,
            "how fast the chapter's DQN loop runs per environment step against the chapter's PyTorch loop is not measured yet: it has {dqn.quiet_rounds} of the {quiet.min_rounds} quiet side-by-side rounds a ratio needs".into(),
            Check::Count {
                k: rounds as u64,
                n: need,
                at_least: 0,
                at_most: need - 1,
            },
        );
    };
    let (mid, lo, hi) = p.ratio;
    let what = format!(
        "the chapter's PyTorch loop's CPU seconds over rlbook's for the same environment steps of the DQN loop, over {} quiet rounds on {}",
        p.rounds, p.cpu
    );
    let ratio =
        |name: &str, x: f64, method: &str| Value::number(name, x, "×", method, ratio_digits(x));
    values.push(ratio("speedup.dqn", mid, &format!("median of {what}")));
    values.push(ratio("speedup.dqn_min", lo, &format!("smallest of {what}")));
    values.push(ratio("speedup.dqn_max", hi, &format!("largest of {what}")));
    let per_round: Vec<f64> = p.theirs.iter().zip(&p.ours).map(|(t, o)| t / o).collect();
    let n = per_round.len();
    let faster = per_round.iter().filter(|r| **r > 1.0).count();
    let (side, check) = if faster == n {
        ("faster in every round", Check::all(faster, n))
    } else if faster == 0 {
        ("slower in every round", Check::none(faster, n))
    } else {
        (
            "faster or not, depending on the round",
            Check::Count {
                k: faster as u64,
                n: n as u64,
                at_least: 1,
                at_most: n as u64 - 1,
            },
        )
    };
    (
        id,
        format!(
            "timed side by side on a quiet machine, the chapter's DQN loop in PyTorch takes {{speedup.dqn}}× rlbook's CPU time for the same environment steps, start-up included (from {{speedup.dqn_min}}× to {{speedup.dqn_max}}× over the rounds), so rlbook's is {side}"
        ),
        check,
    )
}

/// The deep reproductions against their roofline bound: the values it quotes (pushed onto
/// `values`) and its claim. With a bound for every deep reproduction the sentence says how
/// many run within [`TARGET`] of it, and whether every one does; otherwise that the distance
/// is not measured, with how many have a bound.
fn roofline_claim(m: &Measurements, values: &mut Vec<Value>) -> (&'static str, String, Check) {
    let rows = m
        .costs
        .as_ref()
        .map(roofline::deep_rows)
        .unwrap_or_default();
    let n = rows.len();
    let over: Vec<f64> = rows.iter().filter_map(|r| r.over_roofline()).collect();
    let count = |name: &str, x: usize, method: &str| Value::number(name, x as f64, "", method, 0);
    values.push(count(
        "roofline.deep_sections",
        n,
        "reproductions with matrix-product FLOPs in results/perf/sections.json",
    ));
    values.push(count(
        "roofline.sections_bounded",
        over.len(),
        "of those, the ones with a roofline bound (their products' shapes and element-wise work recorded, and a quiet bandwidth probe and element-wise rates)",
    ));
    values.push(Value::number(
        "roofline.target",
        TARGET,
        "×",
        "CPU time over the roofline bound that counts as close to it (rlbook::pages::perf::roofline::TARGET)",
        1,
    ));
    let id = "deep_within_roofline";
    if n == 0 || over.len() < n {
        return (
            id,
            "how far the deep reproductions are from their roofline bound is not measured yet: {roofline.sections_bounded} of the {roofline.deep_sections} have a bound, which needs the shapes of their products and their element-wise work counted by a full-scale run, and the read bandwidths and element-wise rates of a quiet sitting".into(),
            Check::Count {
                k: over.len() as u64,
                n: n as u64,
                at_least: 0,
                at_most: (n as u64).saturating_sub(1),
            },
        );
    }
    let within = over.iter().filter(|r| **r <= TARGET).count();
    let lo = over.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = over.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let what = "of the deep reproductions' CPU time over their roofline bound";
    values.push(count(
        "roofline.within_target",
        within,
        "deep reproductions whose CPU time is within roofline.target of their roofline bound",
    ));
    values.push(Value::number(
        "roofline.over_min",
        lo,
        "×",
        &format!("smallest {what}"),
        2,
    ));
    values.push(Value::number(
        "roofline.over_max",
        hi,
        "×",
        &format!("largest {what}"),
        2,
    ));
    if within == n {
        (
            id,
            "every one of the {roofline.deep_sections} deep reproductions runs within {roofline.target}× of its roofline bound in CPU time (from {roofline.over_min}× to {roofline.over_max}×)".into(),
            Check::all(within, n),
        )
    } else if within == 0 {
        (
            id,
            "none of the {roofline.deep_sections} deep reproductions runs within {roofline.target}× of its roofline bound in CPU time (from {roofline.over_min}× to {roofline.over_max}× over the reproductions)".into(),
            Check::none(within, n),
        )
    } else {
        (
            id,
            "{roofline.within_target} of the {roofline.deep_sections} deep reproductions run within {roofline.target}× of their roofline bound in CPU time, and the others do not (from {roofline.over_min}× to {roofline.over_max}× over the reproductions)".into(),
            Check::count(within, n, 1, n - 1),
        )
    }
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

    /// With three quiet rounds of every workload on one processor, every speed sentence is
    /// asserted from them; with two quiet rounds of config B, its sentence says it is not
    /// measured instead and its check counts the rounds.
    #[test]
    fn quiet_rounds_make_the_speed_sentences() {
        use crate::quiet::record::{Round, Side};
        let root = Path::new(env!("CARGO_MANIFEST_DIR"));
        let mut m =
            super::Measurements::load(&root.join("results"), &root.join("tools/peers/results"))
                .unwrap();
        let side = |cpu_s: f64| Side {
            cpu_s,
            wall_s: cpu_s,
            max_rss_kib: 1,
            window_s: 2.0,
            other_share: 0.0,
        };
        // Config B's rounds take SB3 the given CPU seconds each (ours 10 s each).
        let rounds_of_b = |b_theirs: &[f64]| {
            let mut rounds = Vec::new();
            for (w, _) in crate::pages::perf::side_by_side::all_work() {
                let n = if w == "ppo-B" { b_theirs.len() } else { 3 };
                for i in 0..n {
                    let (ours, theirs) = match w {
                        "ppo-A" => (4.0, 160.0),
                        "ppo-B" => (10.0, b_theirs[i]),
                        "13.7.2" => (0.1, 4.0 + i as f64),
                        w if w.starts_with("env-") => (0.01, 2.0),
                        w if super::has_network(w) => (1.0, 30.0),
                        _ => (0.01, 3.0),
                    };
                    let when = format!("2026-12-30 0{i}:00");
                    rounds.push(Round::new(
                        w,
                        side(ours),
                        Some(side(theirs)),
                        ("EPYC", &when, 2),
                        "c",
                    ));
                }
            }
            rounds
        };
        let with = |m: &mut super::Measurements, rounds: &[Round]| {
            let by_cpu = crate::pages::perf::side_by_side::gather(rounds);
            m.side_by_side = crate::pages::perf::side_by_side::SideBySide {
                cpu: Some("EPYC".into()),
                by_cpu,
                unknown_load: Vec::new(),
            };
            m.pairs = m.side_by_side.pairs();
            super::derive(m).unwrap().unwrap()
        };
        let rounds_of = |b_rounds: usize| rounds_of_b(&vec![250.0; b_rounds]);
        let d = with(&mut m, &rounds_of(3));
        let text = |d: &crate::results::Derived, id: &str| {
            let c = d.claims.iter().find(|c| c.id == id).unwrap();
            assert!(c.holds, "{c:?}");
            c.text.clone()
        };
        assert!(text(&d, "tabular_gain_most").contains("300× (from 300× to 300×), against 30×"));
        assert!(
            text(&d, "env_steps_side_by_side").contains(
                "every one of the 6 environments takes its steps faster in rlbook than in Gymnasium 1.2.3, from 200× to 200×"
            ),
            "{}",
            text(&d, "env_steps_side_by_side")
        );
        assert!(
            text(&d, "dqn_side_by_side")
                .contains("takes 50× rlbook's CPU time for the same environment steps, start-up included (from 40× to 60× over the rounds), so rlbook's is faster in every round"),
            "{}",
            text(&d, "dqn_side_by_side")
        );
        assert!(text(&d, "ppo_b_side_by_side").contains("25.0× faster"));
        assert!(
            text(&d, "ppo_b_side_by_side").contains("so at least 20 times as fast in every round")
        );
        // A median above 20× with one round below it claims neither side.
        let d = with(&mut m, &rounds_of_b(&[150.0, 250.0, 300.0]));
        assert!(text(&d, "ppo_b_side_by_side").contains("25.0× faster"));
        assert!(
            text(&d, "ppo_b_side_by_side")
                .contains("at least 20 times as fast in 2 of the 3 rounds and not in the others"),
            "{}",
            text(&d, "ppo_b_side_by_side")
        );
        assert!(
            text(&d, "ppo_b_costs_us_more_than_sb3")
                .contains("2.50 times config A's CPU time and stable-baselines3 1.56 times")
        );
        let d = with(&mut m, &rounds_of(2));
        assert!(text(&d, "ppo_b_side_by_side").contains("it has 2 of the 3 quiet"));
        assert!(text(&d, "tabular_gain_most").contains("11 of the 12"));
        // The per-step workloads have their own sentences; without their rounds, each says
        // it is not measured and the others still hold.
        let few: Vec<Round> = rounds_of(3)
            .into_iter()
            .filter(|r| r.workload != "13.7.2" && r.workload != "env-Taxi-v3")
            .collect();
        let d = with(&mut m, &few);
        assert!(
            text(&d, "env_steps_side_by_side")
                .contains("is not measured yet: 5 of the 6 environments")
        );
        assert!(text(&d, "dqn_side_by_side").contains("is not measured yet: it has 0 of the 3"));
        assert!(text(&d, "tabular_gain_most").contains("300×"));
        // An environment slower in rlbook is named as such, and the DQN loop slower in some
        // rounds claims neither side.
        let mixed: Vec<Round> = rounds_of(3)
            .into_iter()
            .map(|mut r| {
                if r.workload == "env-Taxi-v3" {
                    r.rlbook.cpu_s = 4.0;
                    r.python.as_mut().unwrap().cpu_s = 2.0;
                }
                if r.workload == "13.7.2" && r.date.ends_with("00:00") {
                    r.rlbook.cpu_s = 10.0;
                }
                r
            })
            .collect();
        let d = with(&mut m, &mixed);
        assert!(
            text(&d, "env_steps_side_by_side").contains("5 of the 6 environments take their steps faster in rlbook than in Gymnasium 1.2.3 and the others do not, from 0.50× to 200×"),
            "{}",
            text(&d, "env_steps_side_by_side")
        );
        assert!(text(&d, "dqn_side_by_side").contains("faster or not, depending on the round"));
    }

    /// The roofline sentence: not measured while a deep reproduction lacks a bound (here: the
    /// committed measurements without their probe), and re-derived from the bounds once every
    /// one has one, saying whether every one is within 1.5× of it.
    #[test]
    fn the_roofline_sentence_follows_the_bounds() {
        use crate::pages::perf::bandwidth::{Probe, Sitting};
        let root = Path::new(env!("CARGO_MANIFEST_DIR"));
        let mut m =
            super::Measurements::load(&root.join("results"), &root.join("tools/peers/results"))
                .unwrap();
        let claim = |m: &super::Measurements| {
            let d = super::derive(m).unwrap().unwrap();
            let c = d
                .claims
                .into_iter()
                .find(|c| c.id == "deep_within_roofline")
                .unwrap();
            assert!(c.holds, "{c:?}");
            c.text
        };
        m.costs.as_mut().unwrap().bandwidth = None;
        assert!(
            claim(&m).contains("is not measured yet: 0 of the"),
            "{}",
            claim(&m)
        );
        let costs = m.costs.as_mut().unwrap();
        let caches: std::collections::BTreeMap<String, f64> =
            [("L1".to_string(), 32768.0)].into_iter().collect();
        costs.bandwidth = Some(Probe::judged(
            Sitting {
                date: "2026-12-30".into(),
                cpu: "EPYC".into(),
                cache_bytes: caches,
                trials: 5,
                min_trial_s: 0.05,
            },
            &[("L1", 16384.0, 1e11), ("memory", 268_435_456.0, 1e10)],
            2.0,
            0.0,
        ));
        // Element-wise rates of a quiet sitting, and no element-wise time in any section, so
        // that the products alone set each bound below.
        costs.elementwise = Some(crate::pages::perf::elementwise::Rates::judged(
            ("2026-12-30", "EPYC"),
            (10, 16384),
            [("adam".to_string(), 1e9)].into_iter().collect(),
            1.0,
            0.0,
        ));
        let peak = costs.fma_peak_flops_per_s.unwrap();
        // Products of 1×1×1 (12 bytes, in L1, bound by their bytes at 100 GB/s): as many as
        // puts each section's bound at a given share of its CPU time.
        let set = |costs: &mut crate::pages::perf::data::Costs, over: &dyn Fn(&str) -> f64| {
            for (id, s) in costs.sections.iter_mut() {
                if s.flops_fused + s.flops_separate > 0 {
                    let calls = (s.cpu_s / over(id) / (12.0 / 1e11)).round() as u64;
                    s.products = vec![[1, 1, 1, calls]];
                    s.elements = [("adam".to_string(), 0)].into_iter().collect();
                }
            }
        };
        assert!(12.0 / 1e11 > 2.0 / peak);
        set(costs, &|_| 1.2);
        let t = claim(&m);
        assert!(
            t.starts_with("every one of the") && t.contains("(from 1.20× to 1.20×)"),
            "{t}"
        );
        set(m.costs.as_mut().unwrap(), &|id| {
            if id == "13.8.3" { 3.0 } else { 1.2 }
        });
        let t = claim(&m);
        assert!(
            t.contains("and the others do not (from 1.20× to 3.00× over the reproductions)"),
            "{t}"
        );
        set(m.costs.as_mut().unwrap(), &|_| 2.0);
        let t = claim(&m);
        assert!(
            t.starts_with("none of the") && t.contains("(from 2.00× to 2.00×"),
            "{t}"
        );
    }

    #[test]
    fn median_of_odd_and_even_counts() {
        assert_eq!(super::median(&[3.0, 1.0, 2.0]), 2.0);
        assert_eq!(super::median(&[4.0, 1.0, 2.0, 3.0]), 2.5);
        assert!(super::median(&[]).is_nan());
    }
}
