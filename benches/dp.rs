//! Dynamic-programming speed: one in-place value-iteration sweep on generated n × n gridworlds
//! (10^2 to 10^6 states, reported as state updates per second), and the chapter's whole 3x3
//! policy-iteration solve.

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use rlbook::env::gridworld::Gridworld;
use rlbook::mdp::dp;
use std::hint::black_box;

fn value_iteration_sweeps(c: &mut Criterion) {
    let mut group = c.benchmark_group("vi_sweep");
    for side in [10usize, 32, 100, 316, 1000] {
        let world = Gridworld::generated(side);
        let mdp = world.to_mdp().expect("generated grid is a valid MDP");
        let n = mdp.n_states();
        let mut v = vec![0.0; n];
        // Start from a partly converged V so the sweep does representative work.
        for _ in 0..3 {
            dp::value_iteration_sweep(&mdp, &mut v, 0.9);
        }
        group.throughput(Throughput::Elements(n as u64));
        if n >= 100_000 {
            group.sample_size(10);
        }
        group.bench_with_input(BenchmarkId::from_parameter(n), &n, |b, _| {
            b.iter(|| black_box(dp::value_iteration_sweep(&mdp, &mut v, black_box(0.9))))
        });
    }
    group.finish();
}

fn chapter_policy_iteration(c: &mut Criterion) {
    let mdp = Gridworld::chapter()
        .to_mdp()
        .expect("chapter grid is valid");
    c.bench_function("policy_iteration_3x3", |b| {
        b.iter(|| {
            dp::policy_iteration(&mdp, black_box(&[0; 9]), 0.9, 1e-4, 100).expect("converges")
        })
    });
}

criterion_group!(benches, value_iteration_sweeps, chapter_policy_iteration);
criterion_main!(benches);
