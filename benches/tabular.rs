//! Tabular core loops of section 13.6, one chapter-sized training run each: MC control on
//! Blackjack (1000 episodes), TD(0) on the 5-state walk (100 episodes), SARSA and Q-learning on
//! CliffWalking (500 episodes), Q-learning on Taxi (1000 episodes, truncation ignored).

use criterion::{Criterion, criterion_group, criterion_main};
use rlbook::reproductions::{s13_06_1_blackjack_mc as bj, s13_06_2_td as td};
use rlbook::reproductions::{s13_06_3_cliff_sarsa as cliff, s13_06_4_taxi_q_learning as taxi};
use rlbook::tabular::mc::Indexing;
use std::hint::black_box;

fn loops(c: &mut Criterion) {
    let bj_cfg = bj::Config {
        episodes: 1000,
        ..bj::CONFIG
    };
    c.bench_function("blackjack_mc_1000_episodes", |b| {
        b.iter(|| bj::train(&bj_cfg, Indexing::Faithful, black_box(0)).expect("trains"))
    });
    let td_cfg = td::config();
    c.bench_function("random_walk_td0_mc_100_episodes_7_methods", |b| {
        b.iter(|| td::compare_run(&td_cfg, black_box(0)).expect("runs"))
    });
    c.bench_function("cliff_sarsa_500_episodes", |b| {
        b.iter(|| cliff::train(&cliff::CONFIG, cliff::Algo::Sarsa, black_box(0)).expect("trains"))
    });
    c.bench_function("cliff_q_learning_500_episodes", |b| {
        b.iter(|| {
            cliff::train(&cliff::CONFIG, cliff::Algo::QLearning, black_box(0)).expect("trains")
        })
    });
    c.bench_function("taxi_q_learning_1000_episodes", |b| {
        b.iter(|| {
            taxi::train(&taxi::CONFIG, taxi::Variant::Faithful, black_box(0)).expect("trains")
        })
    });
}

criterion_group!(benches, loops);
criterion_main!(benches);
