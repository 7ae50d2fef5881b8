//! 13.9 speed: one 1000-pull bandit run per strategy, and one 500-episode shaping learner,
//! the units that `tools/peers/s13_09_exploration.py` times in the chapter's Python.

use criterion::{Criterion, criterion_group, criterion_main};
use rlbook::reproductions::{Scale, s13_09_1_bandit as bandit, s13_09_3_shaping as shaping};
use std::hint::black_box;

fn bandit_runs(c: &mut Criterion) {
    let cfg = bandit::config(Scale::Full);
    let mut group = c.benchmark_group("bandit_1000_pulls");
    for s in cfg.strategies.clone() {
        group.bench_function(s.name(), |b| {
            let mut seed = 0;
            b.iter(|| {
                seed += 1;
                black_box(bandit::run_one(&cfg, s, seed, 1000, 1000).expect("bandit run"))
            })
        });
    }
    group.finish();
}

fn shaping_runs(c: &mut Criterion) {
    let cfg = shaping::config(Scale::Full);
    let mut group = c.benchmark_group("shaping_500_episodes");
    for (name, shaped) in [("baseline", false), ("shaped", true)] {
        group.bench_function(name, |b| {
            let mut seed = 0;
            b.iter(|| {
                seed += 1;
                black_box(shaping::learn(&cfg, shaped, seed).expect("shaping run"))
            })
        });
    }
    group.finish();
}

criterion_group!(benches, bandit_runs, shaping_runs);
criterion_main!(benches);
