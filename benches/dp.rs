//! Dynamic-programming speed: one in-place value-iteration sweep on generated n × n gridworlds
//! (10^2 to 10^6 states, reported as state updates per second), and the chapter's whole 3x3
//! policy-iteration solve, and the machine's memory bandwidth (a STREAM-style triad and a
//! read-only sum over arrays far larger than the last-level cache) for the performance page to
//! set the sweeps against.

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

/// 2^25 f64 = 256 MiB per array: 32 times the 8 MiB L3 of the machine the book was measured on,
/// so every pass goes to DRAM.
const BANDWIDTH_LEN: usize = 1 << 25;

fn memory_bandwidth(c: &mut Criterion) {
    let mut group = c.benchmark_group("memory_bandwidth");
    group.sample_size(10);
    let b: Vec<f64> = (0..BANDWIDTH_LEN).map(|i| i as f64).collect();
    let cv: Vec<f64> = (0..BANDWIDTH_LEN).map(|i| (i % 7) as f64).collect();
    let mut a = vec![0.0f64; BANDWIDTH_LEN];
    // STREAM counts a triad as two reads and one write (the write-allocate read is not counted).
    group.throughput(Throughput::Bytes((3 * 8 * BANDWIDTH_LEN) as u64));
    group.bench_function("triad_f64_3x256MiB", |bch| {
        bch.iter(|| {
            let s = black_box(3.0);
            for ((x, y), z) in a.iter_mut().zip(&b).zip(&cv) {
                *x = y + s * z;
            }
            black_box(a[BANDWIDTH_LEN / 2])
        })
    });
    group.throughput(Throughput::Bytes((8 * BANDWIDTH_LEN) as u64));
    group.bench_function("read_f64_256MiB", |bch| {
        bch.iter(|| {
            // Eight independent sums so the loop is limited by loads, not by add latency.
            let mut acc = [0.0f64; 8];
            for chunk in b.chunks_exact(8) {
                for (s, x) in acc.iter_mut().zip(chunk) {
                    *s += x;
                }
            }
            black_box(acc.iter().sum::<f64>())
        })
    });
    group.finish();
}

criterion_group!(
    benches,
    value_iteration_sweeps,
    chapter_policy_iteration,
    memory_bandwidth
);
criterion_main!(benches);
