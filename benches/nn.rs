//! Network-core speed for the chapter's DQN network 4-64-64-2: forward at batch 1 and 64, one
//! whole DQN training step at batch 64 (target forward, online forward, MSE, backward, Adam),
//! and the machine's non-FMA f32 peak as this build compiles it, to compare the step with what
//! its FLOP count allows; one 128×64×64 matrix product with separate and with fused
//! multiply-adds; the narrow output layers of A2C and DQN. Elements per second are FLOP/s,
//! except in `dqn_training`: the chapter's whole DQN loop (faithful variant, 30 episodes,
//! seed 0), whose elements are environment steps, to compare with
//! `tools/peers/dqn_torch.py 30`.

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use rand::RngExt;
use rlbook::deep::dqn::{Batch, Head, Learner, LearnerConfig, TargetRule};
use rlbook::nn::kernels::{Accumulate, Start, gemm_from};
use rlbook::nn::{Activation, AdamConfig, Mlp, Tape};
use rlbook::rng;
use std::hint::black_box;

/// Multiply-adds of one forward pass of 4-64-64-2 per sample.
const MACS: u64 = 4 * 64 + 64 * 64 + 64 * 2;

fn forward(c: &mut Criterion) {
    let net: Mlp<f32> = Mlp::torch_default(
        &[4, 64, 64, 2],
        Activation::Relu,
        Activation::Identity,
        &mut rng::stream(0, "init"),
    )
    .unwrap();
    let mut group = c.benchmark_group("nn_forward_4_64_64_2");
    for batch in [1usize, 64] {
        let mut r = rng::stream(1, "x");
        let x: Vec<f32> = (0..batch * 4).map(|_| r.random::<f32>() - 0.5).collect();
        let mut tape = Tape::new();
        group.throughput(Throughput::Elements(2 * MACS * batch as u64));
        group.bench_function(format!("batch_{batch}"), |b| {
            b.iter(|| black_box(net.forward(black_box(&x), batch, &mut tape)[0]))
        });
    }
    group.finish();
}

fn dqn_step(c: &mut Criterion) {
    let cfg = LearnerConfig {
        obs_dim: 4,
        hidden: vec![64, 64],
        actions: 2,
        head: Head::Plain,
        target: TargetRule::Max,
        gamma: 0.99,
        adam: AdamConfig::adam(1e-3),
    };
    let mut learner = Learner::new(&cfg, &mut rng::stream(0, "init")).unwrap();
    let batch = Batch::synthetic(&mut rng::stream(2, "batch"), 64);
    // Target forward, online forward, weight gradients, input gradients of layers 2 and 3.
    let flops = 2 * 64 * (3 * MACS + (64 * 64 + 64 * 2));
    let mut group = c.benchmark_group("dqn_train_step_4_64_64_2");
    group.throughput(Throughput::Elements(flops));
    group.bench_function("batch_64_adam", |b| {
        b.iter(|| black_box(learner.train_step(black_box(&batch)).unwrap()))
    });
    group.finish();
}

/// The most f32 arithmetic per second one core issues: twelve independent 4-lane accumulators,
/// each stepped twice per iteration as `acc = acc·m + b` with a separate multiply and add (`f32_peak_no_fma`, the
/// ceiling of the separate kernel) and with one fused multiply-add (`f32_peak_fma`, the ceiling
/// of the fused kernel; x86-64 with FMA3 only). Written with explicit SSE/FMA intrinsics so
/// that the accumulators stay in registers; elements are FLOPs.
#[cfg(target_arch = "x86_64")]
fn peak(c: &mut Criterion) {
    use std::arch::x86_64::*;
    const ITERS: u64 = 10_000;
    // Twelve chains cover the latency of a multiply plus an add (or two fused steps) with two
    // pipes of each kind, and leave registers for the two constants.
    const ACC: usize = 12;

    fn separate(m: f32, b: f32) -> [f32; 4] {
        // SAFETY: SSE is part of baseline x86-64.
        unsafe {
            let (m, b) = (_mm_set1_ps(m), _mm_set1_ps(b));
            let mut acc = [_mm_set1_ps(1.0); ACC];
            for _ in 0..ITERS {
                for a in &mut acc {
                    *a = _mm_add_ps(_mm_mul_ps(*a, m), b);
                    *a = _mm_add_ps(_mm_mul_ps(*a, m), b);
                }
            }
            let mut out = [0.0f32; 4];
            _mm_storeu_ps(
                out.as_mut_ptr(),
                acc.iter().fold(_mm_setzero_ps(), |s, a| _mm_add_ps(s, *a)),
            );
            out
        }
    }

    #[target_feature(enable = "avx,fma")]
    fn fused(m: f32, b: f32) -> [f32; 4] {
        let (m, b) = (_mm_set1_ps(m), _mm_set1_ps(b));
        let mut acc = [_mm_set1_ps(1.0); ACC];
        for _ in 0..ITERS {
            for a in &mut acc {
                *a = _mm_fmadd_ps(*a, m, b);
                *a = _mm_fmadd_ps(*a, m, b);
            }
        }
        let mut out = [0.0f32; 4];
        // SAFETY: `out` holds four f32.
        unsafe {
            _mm_storeu_ps(
                out.as_mut_ptr(),
                acc.iter().fold(_mm_setzero_ps(), |s, a| _mm_add_ps(s, *a)),
            )
        };
        out
    }

    // Each accumulator does two multiplies and two adds (or two fused multiply-adds, 4 FLOPs)
    // per iteration on 4 lanes.
    let flops = ITERS * ACC as u64 * 4 * 4;
    let mut group = c.benchmark_group("f32_peak_no_fma");
    group.throughput(Throughput::Elements(flops));
    group.bench_function("mul_add_chains", |bench| {
        bench.iter(|| black_box(separate(black_box(-1e-7), black_box(1e-7))))
    });
    group.finish();
    if std::arch::is_x86_feature_detected!("fma") && std::arch::is_x86_feature_detected!("avx") {
        let mut group = c.benchmark_group("f32_peak_fma");
        group.throughput(Throughput::Elements(flops));
        group.bench_function("fma_chains", |bench| {
            // SAFETY: the CPU has the features `fused` is compiled for.
            bench.iter(|| black_box(unsafe { fused(black_box(-1e-7), black_box(1e-7)) }))
        });
        group.finish();
        // The 256-bit chains `rlbook regenerate` measures as the peak the deep reproductions'
        // rates are read against on a CPU without AVX-512F (`rlbook::nn::peak`; with it, the
        // peak is of 512-bit chains, as the kernel's column tiles are).
        const ITERS_256: u64 = 10_000;
        let mut group = c.benchmark_group("f32_peak_fma256");
        group.throughput(Throughput::Elements(
            ITERS_256 * rlbook::nn::peak::FLOPS_PER_ITERATION,
        ));
        group.bench_function("fma_chains", |bench| {
            bench.iter(|| {
                black_box(rlbook::nn::peak::fma256_flops_per_s(
                    1,
                    black_box(ITERS_256),
                ))
            })
        });
        group.finish();
    }
}

#[cfg(not(target_arch = "x86_64"))]
fn peak(_: &mut Criterion) {}

/// The dominant product of a PPO minibatch (batch 128 through a 64-wide hidden layer) with each
/// accumulation: separate multiply and add (every network but PPO's) and fused multiply-add
/// (PPO's). Elements are FLOPs.
fn matmul(c: &mut Criterion) {
    let (m, k, n) = (128, 64, 64);
    let a: Vec<f32> = (0..m * k).map(|i| (i % 7) as f32 * 0.1).collect();
    let b: Vec<f32> = (0..k * n).map(|i| (i % 5) as f32 * 0.1).collect();
    let mut out = vec![0.0f32; m * n];
    let mut group = c.benchmark_group("nn_matmul_128x64x64");
    group.throughput(Throughput::Elements((2 * m * k * n) as u64));
    for (name, acc) in [
        ("separate", Accumulate::Separate),
        ("fused", Accumulate::Fused),
    ] {
        group.bench_function(name, |bench| {
            bench.iter(|| {
                gemm_from(
                    acc,
                    Start::Current,
                    m,
                    k,
                    n,
                    black_box(&a),
                    black_box(&b),
                    &mut out,
                );
                black_box(&out);
            })
        });
    }
    group.finish();
}

/// Narrow output layers (fused, from a bias row): A2C's per-step policy and value heads on its
/// 256-wide trunk (batch 1) and over an episode (batch 200), and DQN's two Q-values at batch
/// 64. Elements are FLOPs.
fn narrow(c: &mut Criterion) {
    let mut group = c.benchmark_group("nn_matmul_narrow");
    group.warm_up_time(std::time::Duration::from_secs(1));
    group.measurement_time(std::time::Duration::from_secs(2));
    for (m, k, n) in [
        (1, 256, 3),
        (1, 256, 1),
        (200, 256, 3),
        (200, 256, 1),
        (64, 64, 2),
    ] {
        let a: Vec<f32> = (0..m * k).map(|i| (i % 7) as f32 * 0.1).collect();
        let b: Vec<f32> = (0..k * n).map(|i| (i % 5) as f32 * 0.1).collect();
        let bias: Vec<f32> = (0..n).map(|j| j as f32).collect();
        let mut out = vec![0.0f32; m * n];
        group.throughput(Throughput::Elements((2 * m * k * n) as u64));
        group.bench_function(format!("{m}x{k}x{n}"), |bench| {
            bench.iter(|| {
                gemm_from(
                    Accumulate::Fused,
                    Start::Row(&bias),
                    m,
                    k,
                    n,
                    black_box(&a),
                    black_box(&b),
                    &mut out,
                );
                black_box(&out);
            })
        });
    }
    group.finish();
}

fn dqn_training(c: &mut Criterion) {
    use rlbook::reproductions::Scale;
    use rlbook::reproductions::s13_07_2_dqn::{Config, Variant, run_one};
    // One greedy evaluation episode only: the peer does no evaluation.
    let cfg = Config {
        episodes: 30,
        eval_episodes: 1,
        ..Config::for_scale(Scale::Full)
    };
    // The run is deterministic, so every iteration takes exactly these steps.
    let steps: u64 = run_one(Variant::Faithful, 0, &cfg)
        .expect("DQN run")
        .lengths
        .iter()
        .map(|&l| u64::from(l))
        .sum();
    let mut group = c.benchmark_group("dqn_training");
    group.sample_size(10);
    group.throughput(Throughput::Elements(steps));
    group.bench_function("faithful_30_episodes", |b| {
        b.iter(|| black_box(run_one(Variant::Faithful, 0, &cfg).unwrap()))
    });
    group.finish();
}

criterion_group!(
    benches,
    forward,
    dqn_step,
    peak,
    matmul,
    narrow,
    dqn_training
);
criterion_main!(benches);
