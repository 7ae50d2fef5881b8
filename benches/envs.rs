//! Environment speed: steps per second of every env under uniformly random actions, resetting
//! at the end of each episode (as `tools/peer_envs.py` times Gymnasium). The actions are drawn
//! before the timed loop so that only the env is measured.

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use rand::RngExt;
use rlbook::env::{
    Blackjack, CartPole, CliffWalking, Env, GaussianBandit, MountainCar, Pendulum, ShapingGrid,
    Taxi,
};
use rlbook::rng;
use std::hint::black_box;

const STEPS: usize = 10_000;

fn run<E: Env>(env: &mut E, actions: &[E::Action], r: &mut rng::Rng) -> f64 {
    let mut total = 0.0;
    for &a in actions {
        let s = env.step(a).expect("valid action");
        total += s.reward;
        black_box(&s.obs);
        if s.done() {
            env.reset(r).expect("reset");
        }
    }
    total
}

fn bench_env<E: Env>(c: &mut Criterion, mut env: E, actions: Vec<E::Action>) {
    let name = env.id();
    let mut r = rng::stream(0, "bench-env");
    env.reset(&mut r).expect("reset");
    let mut g = c.benchmark_group("env_step");
    g.throughput(Throughput::Elements(actions.len() as u64));
    g.bench_function(name, |b| {
        b.iter(|| run(&mut env, black_box(&actions), &mut r))
    });
    g.finish();
}

fn discrete(n: usize) -> Vec<usize> {
    let mut r = rng::stream(0, "bench-actions");
    (0..STEPS).map(|_| r.random_range(0..n)).collect()
}

fn envs(c: &mut Criterion) {
    bench_env(c, CartPole::new(), discrete(2));
    bench_env(c, MountainCar::new(), discrete(3));
    let mut r = rng::stream(0, "bench-torques");
    let torques = (0..STEPS).map(|_| r.random_range(-2.0f32..2.0)).collect();
    bench_env(c, Pendulum::new(), torques);
    bench_env(c, Taxi::new(), discrete(6));
    bench_env(c, CliffWalking::new(), discrete(4));
    bench_env(c, Blackjack::new(), discrete(2));
    bench_env(c, ShapingGrid::new(), discrete(4));
    bench_env(c, GaussianBandit::chapter(), discrete(5));
}

criterion_group!(benches, envs);
criterion_main!(benches);
