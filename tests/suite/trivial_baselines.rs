//! The deep sections' committed trivial baselines (`results/<id>/baselines.csv`: 13.7.2,
//! 13.8.2-reinforce, 13.8.2-ppo and 13.8.3) are what a fresh evaluation of the trivial policies gives on the seeds of the committed runs:
//! the policies need no training, so this is checked without rerunning a section.

use rlbook::reproductions::{Scale, s13_07_2_dqn, s13_08_2_ppo, s13_08_2_reinforce, s13_08_3_a2c};
use rlbook::results::Section;
use std::path::Path;

fn section(id: &str) -> Section {
    Section::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join("results"), id).unwrap()
}

/// The distinct seeds of `table`'s rows whose `key` is `value`, in order.
fn seeds(s: &Section, table: &str, key: &str, value: &str) -> Vec<u64> {
    let mut out: Vec<u64> = Vec::new();
    for x in s
        .table(table)
        .unwrap()
        .filter(key, value)
        .unwrap()
        .strs("seed")
        .unwrap()
    {
        let x: u64 = x.parse().unwrap();
        if !out.contains(&x) {
            out.push(x);
        }
    }
    out
}

/// The committed baselines table of `s`, as its rows of cells.
fn committed(s: &Section) -> Vec<Vec<String>> {
    s.table("baselines").unwrap().rows.clone()
}

#[test]
fn dqn_baselines_are_a_fresh_evaluation() {
    let s = section("13.7.2");
    let seeds = seeds(&s, "per_seed", "variant", "corrected");
    let cfg = s13_07_2_dqn::Config::for_scale(Scale::Full);
    let t = s13_07_2_dqn::baselines(&cfg, &seeds).unwrap();
    assert_eq!(t.csv_rows().unwrap(), committed(&s));
}

#[test]
fn reinforce_baselines_are_a_fresh_evaluation() {
    let s = section("13.8.2-reinforce");
    let seeds = seeds(&s, "progress", "variant", "corrected");
    let cfg = s13_08_2_reinforce::Config::for_scale(Scale::Full);
    let t = s13_08_2_reinforce::baselines(&cfg, &seeds).unwrap();
    assert_eq!(t.csv_rows().unwrap(), committed(&s));
}

#[test]
fn a2c_baselines_are_a_fresh_evaluation() {
    let s = section("13.8.3");
    let seeds = seeds(&s, "per_seed", "variant", "faithful");
    let cfg = s13_08_3_a2c::Config::for_scale(Scale::Full);
    let t = s13_08_3_a2c::baselines(&cfg, &seeds).unwrap();
    assert_eq!(t.csv_rows().unwrap(), committed(&s));
}

#[test]
fn a_reinforce_baseline_on_other_seeds_is_caught() {
    let s = section("13.8.2-reinforce");
    let other: Vec<u64> = seeds(&s, "progress", "variant", "corrected")
        .iter()
        .map(|x| x + 1)
        .collect();
    let cfg = s13_08_2_reinforce::Config::for_scale(Scale::Full);
    let t = s13_08_2_reinforce::baselines(&cfg, &other).unwrap();
    assert_ne!(t.csv_rows().unwrap(), committed(&s));
}

#[test]
fn ppo_baselines_are_a_fresh_evaluation() {
    let s = section("13.8.2-ppo");
    let seeds = seeds(&s, "eval", "config", "A");
    let cfg = s13_08_2_ppo::Config::for_scale(Scale::Full);
    let t = s13_08_2_ppo::baselines(&cfg, &seeds).unwrap();
    assert_eq!(t.csv_rows().unwrap(), committed(&s));
}

#[test]
fn a_changed_baseline_cell_is_caught() {
    let s = section("13.7.2");
    let seeds = seeds(&s, "per_seed", "variant", "corrected");
    let cfg = s13_07_2_dqn::Config {
        eval_episodes: 99,
        ..s13_07_2_dqn::Config::for_scale(Scale::Full)
    };
    let t = s13_07_2_dqn::baselines(&cfg, &seeds).unwrap();
    assert_ne!(t.csv_rows().unwrap(), committed(&s));
}
